//! The examples are part of the documentation: run them so they cannot rot.

#[path = "../examples/write_letter.rs"]
#[allow(dead_code)]
mod write_letter;

#[test]
fn the_write_letter_example_writes_an_svg_letter() {
    let out = std::env::temp_dir().join(format!("autopen-letter-{}.svg", std::process::id()));
    let pages = write_letter::write_letter(&out, None).unwrap();
    assert_eq!(pages, 1);
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.contains("width=\"148mm\"") && svg.contains("height=\"210mm\""));
    let paths = svg.matches("<path").count();
    assert!(paths > 20, "only {paths} strokes");
    assert!(!svg.contains("fill=\"black\""), "single-line strokes only");
    std::fs::remove_file(&out).ok();
}
