//! Single-line SVG input: autopen's own SVG output of real handwriting reads back as the
//! same strokes, and the `autopen gcode` command converts SVG and ink JSON files.

mod gcode_support;

use autopen::gcode::emit::{EmitOptions, emit};
use autopen::ink::{Page, svg_in};
use autopen::render::RenderOptions;
use autopen_cli::cli::{Cli, run};
use clap::Parser;
use gcode_support::{page_of_handwriting, replay};
use std::path::{Path, PathBuf};

const A5: Page = Page {
    width: 148.0,
    height: 210.0,
};

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("autopen-gcode-{}-{name}", std::process::id()))
}

#[test]
fn rendered_handwriting_reads_back_as_the_same_strokes() {
    let Some(data) = autopen_eval::data::for_test("gcode_svg round trip") else {
        return;
    };
    let ink = page_of_handwriting(&data, A5, 2.0);
    let text = autopen::render::svg::to_string(&ink, &RenderOptions::default());
    let back = svg_in::from_str(&text, Path::new("page.svg"), 0.01).unwrap();
    assert_eq!(back.page, Some(A5));
    assert_eq!(back.strokes.len(), ink.strokes.len());
    for (i, (a, b)) in ink.strokes.iter().zip(&back.strokes).enumerate() {
        assert_eq!(a.points.len(), b.points.len(), "stroke {i}");
        for (p, q) in a.points.iter().zip(&b.points) {
            assert!(p.dist(*q) <= 1e-3, "stroke {i}: {p:?} read back as {q:?}");
        }
    }
}

#[test]
fn the_gcode_command_converts_json_and_svg() {
    let Some(data) = autopen_eval::data::for_test("gcode command") else {
        return;
    };
    let ink = page_of_handwriting(&data, A5, 2.0);
    let json = temp("page.json");
    let svg = temp("page.svg");
    autopen::ink::json::write(&ink, &json).unwrap();
    autopen::render::save(&ink, &svg, &RenderOptions::default()).unwrap();
    let m = autopen::machine::Machine::load("grbl-servo").unwrap();
    let mut outputs = Vec::new();
    for (input, extra) in [
        (&json, vec![]),
        (
            &svg,
            vec!["--arcs", "--offset", "10,5", "--tolerance", "0.08"],
        ),
    ] {
        let out = temp(&format!(
            "{}.gcode",
            input.extension().unwrap().to_str().unwrap()
        ));
        let mut args = vec![
            "autopen".to_string(),
            "gcode".into(),
            input.display().to_string(),
            "-o".into(),
            out.display().to_string(),
            "--machine".into(),
            "grbl-servo".into(),
        ];
        args.extend(extra.iter().map(|s| s.to_string()));
        run(Cli::try_parse_from(args).unwrap()).unwrap();
        let text = std::fs::read_to_string(&out).unwrap();
        let lines: Vec<String> = text.lines().map(String::from).collect();
        let r = replay(&lines, &m);
        let downs = r.pen.iter().filter(|&&d| d).count();
        assert!(downs <= ink.strokes.len() && downs * 10 >= ink.strokes.len() * 9);
        if extra.is_empty() {
            // The command is the library call: same ink, same profile, same bytes.
            let again = autopen::ink::json::read(input).unwrap();
            let lib = emit(&again, &m, &EmitOptions::default()).unwrap();
            assert_eq!(lib.to_string(), text);
        }
        outputs.push(lines);
        let _ = std::fs::remove_file(&out);
    }
    // The offset shifted the SVG's drawing right by 10 mm and down (machine -Y) by 5 mm.
    let first = |lines: &[String]| {
        lines
            .iter()
            .find(|l| l.starts_with("G0 X"))
            .cloned()
            .unwrap()
    };
    let xy = |l: &str| -> (f64, f64) {
        let w: Vec<f64> = l
            .split_whitespace()
            .skip(1)
            .map(|w| w[1..].parse().unwrap())
            .collect();
        (w[0], w[1])
    };
    let (a, b) = (xy(&first(&outputs[0])), xy(&first(&outputs[1])));
    assert!((b.0 - a.0 - 10.0).abs() < 1e-3 && (a.1 - b.1 - 5.0).abs() < 1e-3);
    assert!(
        outputs[1]
            .iter()
            .any(|l| l.starts_with("G2 ") || l.starts_with("G3 "))
    );
    // Bad input names the file.
    let bad = temp("bad.svg");
    std::fs::write(
        &bad,
        "<svg width=\"10mm\" height=\"10mm\">\n<path d=\"M 1 1 Q\"/></svg>",
    )
    .unwrap();
    let args = ["autopen", "gcode", bad.to_str().unwrap(), "-o", "/dev/null"];
    let e = run(Cli::try_parse_from(args).unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.svg:2:"), "{e}");
    for f in [json, svg, bad] {
        let _ = std::fs::remove_file(f);
    }
}
