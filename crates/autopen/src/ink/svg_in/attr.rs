//! The attribute micro-syntaxes of SVG (number lists, `transform` lists, lengths), read by
//! `svgtypes` and turned into autopen's geometry here.

use crate::geom::{Affine, Point};
use svgtypes::{Length, LengthUnit, TransformListToken};

/// Millimetres per CSS pixel (SVG user unit without a viewBox).
pub(super) const MM_PER_PX: f64 = 25.4 / 96.0;

/// A list of numbers separated by commas and/or white space, in SVG's compact syntax
/// (`1-2.5.5e1` is 1, -2.5, 0.5e1).
pub(super) fn numbers(s: &str) -> Result<Vec<f64>, String> {
    svgtypes::NumberListParser::from(s)
        .collect::<Result<Vec<f64>, _>>()
        .map_err(|e| format!("\"{s}\": {e}"))
}

/// Parse a `transform` attribute (`matrix translate scale rotate skewX skewY`, in SVG's
/// order: in "A B", B applies to the points first).
pub(super) fn parse_transform(s: &str) -> Result<Affine, String> {
    let mut m = Affine::IDENTITY;
    for token in svgtypes::TransformListParser::from(s) {
        let token = token.map_err(|e| format!("\"{s}\": {e}"))?;
        m = affine(token).then(&m);
    }
    Ok(m)
}

/// One transform function as an [`Affine`] (whose `b` is the x coefficient of y, where
/// SVG's matrix `b` is the y coefficient of x).
fn affine(token: TransformListToken) -> Affine {
    use TransformListToken as T;
    match token {
        T::Matrix { a, b, c, d, e, f } => Affine {
            a,
            b: c,
            c: b,
            d,
            tx: e,
            ty: f,
        },
        T::Translate { tx, ty } => Affine::translate(Point::new(tx, ty)),
        T::Scale { sx, sy } => Affine::scale(sx, sy),
        T::Rotate { angle } => Affine::rotate(angle.to_radians()),
        T::SkewX { angle } => Affine::shear_x(angle.to_radians().tan()),
        T::SkewY { angle } => Affine {
            c: angle.to_radians().tan(),
            ..Affine::IDENTITY
        },
    }
}

/// A length, or why it is not one.
fn parse_length(s: &str) -> Result<Length, String> {
    s.trim()
        .parse::<Length>()
        .map_err(|_| format!("\"{s}\" is not a length"))
}

/// A length with a physical unit (`mm cm in pt pc px`), in mm (a bare number is CSS
/// pixels); it must be positive.
pub(super) fn physical(s: &str) -> Result<f64, String> {
    let l = parse_length(s)?;
    let k = match l.unit {
        LengthUnit::Mm => 1.0,
        LengthUnit::Cm => 10.0,
        LengthUnit::In => 25.4,
        LengthUnit::Pt => 25.4 / 72.0,
        LengthUnit::Pc => 25.4 / 6.0,
        LengthUnit::Px | LengthUnit::None => MM_PER_PX,
        LengthUnit::Em | LengthUnit::Ex | LengthUnit::Percent => {
            return Err(format!("\"{s}\" has no physical unit (mm cm in pt pc px)"));
        }
    };
    if !(l.number.is_finite() && l.number > 0.0) {
        return Err(format!("\"{s}\" must be a positive length"));
    }
    Ok(l.number * k)
}

/// A coordinate attribute in user units (`px` suffix allowed).
pub(super) fn user_units(s: &str) -> Result<f64, String> {
    match parse_length(s) {
        Ok(l) if matches!(l.unit, LengthUnit::None | LengthUnit::Px) && l.number.is_finite() => {
            Ok(l.number)
        }
        _ => Err(format!("\"{s}\" is not a number in user units")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compact_numbers_and_lengths() {
        assert_eq!(numbers("1-2.5.5e1").unwrap(), vec![1.0, -2.5, 5.0]);
        assert!(numbers("1 x").is_err());
        assert_eq!(physical("2in").unwrap(), 50.8);
        assert!((physical("96").unwrap() - 25.4).abs() < 1e-12);
        assert!(physical("2em").is_err());
        assert!(physical("-3mm").is_err());
        assert_eq!(user_units(" 4px ").unwrap(), 4.0);
        assert!(user_units("4mm").is_err());
    }

    #[test]
    fn rotate_about_a_centre_keeps_the_centre() {
        let m = parse_transform("rotate(90 10 20)").unwrap();
        let c = m.apply(Point::new(10.0, 20.0));
        assert!((c - Point::new(10.0, 20.0)).norm() < 1e-12);
        assert!(parse_transform("rotate(90").is_err());
        assert!(parse_transform("spin(3)").is_err());
    }
}
