//! Rebuilds the built-in style, `config/styles/builtin.json`: the UNIPEN kai writer `scoh`
//! (isolated characters, printed and cursive sessions, and joined words), completed with the
//! digits and common punctuation of the UNIPEN art writer `writer01`, fitted to scoh's
//! x-height (both are normalized to x-height 1) and slant, and with the characters no writer
//! wrote (`&`) from the glyphs drawn by hand in `config/styles/drawn.json`.
//!
//! Run: `cargo run --release --example build_builtin_style [OUTPUT]` (the data are read from
//! `../shared/data` or `$AUTOPEN_DATA`).

use autopen::geom::{Affine, Point, Rect};
use autopen::ink::read::{ReadOptions, read_paths};
use autopen::style::Style;
use autopen::style::adopt::{DrawnGlyphs, Part, add_drawn, adopt, derive};
use autopen::style::model::ModelOptions;
use autopen::style::train::{TrainOptions, train};
use std::path::{Path, PathBuf};

/// The characters taken from the second writer.
const DONATED: &str = "0123456789.,;:!?'\"-()/&@";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = autopen::data::shared_data_dir()
        .ok_or("the shared data folder was not found (set AUTOPEN_DATA)")?;
    let unipen = data.join("unipen/data");
    let read = |writer: &str| {
        read_paths(
            std::slice::from_ref(&unipen),
            &ReadOptions {
                writer: Some(writer.into()),
                ..Default::default()
            },
        )
    };
    let main_ink = read("scoh")?;
    let donor_ink = read("writer01")?;
    let mut style = train(
        &main_ink.inks,
        &TrainOptions {
            name: Some("builtin".into()),
            ..Default::default()
        },
    )?;
    let donor = train(&donor_ink.inks, &TrainOptions::default())?;
    let adopted = adopt(&mut style, &donor, DONATED);
    derive_missing(&mut style);
    let drawn =
        DrawnGlyphs::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("config/styles/drawn.json"))?;
    add_drawn(&mut style, &drawn, &ModelOptions::default());
    let missing: String = DONATED
        .chars()
        .filter(|c| !adopted.contains(c) && !style.has(*c))
        .collect();
    if !missing.is_empty() {
        eprintln!("warning: the donor has no samples of {missing:?}");
    }
    let out = std::env::args().nth(1).map_or_else(
        || PathBuf::from("config/styles/builtin.json"),
        PathBuf::from,
    );
    style.save(Path::new(&out))?;
    print!("{}", autopen::style::summary::summary(&style));
    println!("wrote {}", out.display());
    Ok(())
}

/// Bounds of one component (or all) of a character's first variant's reference shape.
fn reference_bounds(style: &Style, c: char, component: Option<usize>) -> Option<Rect> {
    let v = style.char_model(c)?.variants.first()?;
    let range = match component {
        Some(k) => v.component_range(k),
        None => 0..v.reference.len(),
    };
    Some(autopen::geom::polyline::bounds(&v.reference[range]))
}

/// The donor never wrote `,` `"` `/` `7`: build them from pieces of what it did write, and
/// record how (the style's metadata names the construction).
fn derive_missing(style: &mut Style) {
    // Comma: the tail of the semicolon (its lowest component).
    if let Some(v) = style.char_model(';').and_then(|m| m.variants.first()) {
        let bottom = |k: usize| {
            autopen::geom::polyline::bounds(&v.reference[v.component_range(k)])
                .max
                .y
        };
        let lowest = (0..v.ctrl_counts.len())
            .max_by(|&a, &b| bottom(a).total_cmp(&bottom(b)))
            .unwrap_or(0);
        derive(
            style,
            ',',
            &[Part {
                from: ';',
                component: Some(lowest),
                map: Affine::IDENTITY,
            }],
            "writer01 (tail of ;)",
        );
    }
    // Double quote: two single quotes side by side.
    if let Some(b) = reference_bounds(style, '\'', None) {
        let dx = b.width().max(0.1) + 0.25;
        derive(
            style,
            '"',
            &[
                Part {
                    from: '\'',
                    component: None,
                    map: Affine::IDENTITY,
                },
                Part {
                    from: '\'',
                    component: None,
                    map: Affine::translate(Point::new(dx, 0.0)),
                },
            ],
            "writer01 (two single quotes)",
        );
    }
    // Slash: the stroke of the 1, leaned 30°.
    let lean = 30f64.to_radians().tan();
    derive(
        style,
        '/',
        &[Part {
            from: '1',
            component: Some(0),
            map: Affine::shear_x(-lean),
        }],
        "writer01 (1 leaned)",
    );
    // Seven: the dash raised to the top of the slash, and the slash.
    if let (Some(slash), Some(dash)) = (
        reference_bounds(style, '/', None),
        reference_bounds(style, '-', None),
    ) {
        let k = 0.7 / dash.width().max(0.1);
        let to_top = Affine::translate(Point::new(-dash.min.x, -dash.center().y))
            .then(&Affine::scale(k, 1.0))
            .then(&Affine::translate(Point::new(
                slash.max.x - 0.7,
                slash.min.y,
            )));
        derive(
            style,
            '7',
            &[
                Part {
                    from: '-',
                    component: None,
                    map: to_top,
                },
                Part {
                    from: '/',
                    component: None,
                    map: Affine::IDENTITY,
                },
            ],
            "writer01 (dash over a leaned 1)",
        );
    }
}
