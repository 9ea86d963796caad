//! Paper sizes by name (`a4`, `a5`, `a6`, `letter`) or as `WxH` in millimetres, for
//! `--paper` options of synthesis and plotting.

use crate::error::{Error, Result};
use crate::ink::Page;

/// The named sizes, portrait, mm.
pub const NAMED: &[(&str, f64, f64)] = &[
    ("a3", 297.0, 420.0),
    ("a4", 210.0, 297.0),
    ("a5", 148.0, 210.0),
    ("a6", 105.0, 148.0),
    ("letter", 215.9, 279.4),
];

/// A page size from a name (case-insensitive; portrait) or `WxH` in mm (`148x105`,
/// `100.5X80`). A `-landscape` suffix on a name swaps width and height (`a5-landscape`).
pub fn parse(s: &str) -> Result<Page> {
    let t = s.trim().to_ascii_lowercase();
    let (base, landscape) = match t.strip_suffix("-landscape") {
        Some(b) => (b, true),
        None => (t.as_str(), false),
    };
    if let Some(&(_, w, h)) = NAMED.iter().find(|(n, _, _)| *n == base) {
        let (width, height) = if landscape { (h, w) } else { (w, h) };
        return Ok(Page { width, height });
    }
    let bad = || {
        let names: Vec<&str> = NAMED.iter().map(|(n, _, _)| *n).collect();
        Error::Invalid(format!(
            "paper \"{s}\": expected one of {} (optionally -landscape) or WIDTHxHEIGHT in mm",
            names.join(", ")
        ))
    };
    if landscape {
        return Err(bad());
    }
    let (w, h) = t.split_once('x').ok_or_else(bad)?;
    let num = |v: &str| -> Result<f64> {
        let x: f64 = v.trim().trim_end_matches("mm").parse().map_err(|_| bad())?;
        if x.is_finite() && x > 0.0 {
            Ok(x)
        } else {
            Err(Error::Invalid(format!(
                "paper \"{s}\": sizes must be positive millimetres"
            )))
        }
    };
    Ok(Page {
        width: num(w)?,
        height: num(h)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_sizes() {
        let a5 = parse("A5").unwrap();
        assert_eq!((a5.width, a5.height), (148.0, 210.0));
        let l = parse("a5-landscape").unwrap();
        assert_eq!((l.width, l.height), (210.0, 148.0));
        assert_eq!(parse("letter").unwrap().width, 215.9);
        let c = parse("100.5x80mm").unwrap();
        assert_eq!((c.width, c.height), (100.5, 80.0));
        for bad in [
            "b5",
            "10x",
            "x10",
            "0x10",
            "-1x5",
            "10x5-landscape",
            "nanxnan",
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }
}
