//! Write the bench's page of real handwriting (A5, kai words at ~3 mm x-height) as an ink
//! file, for plotting experiments and comparisons with other tools:
//! `cargo run --release --example gcode_page -- page.json` (any render extension works).

#[path = "../tests/gcode_support/mod.rs"]
mod gcode_support;

fn main() -> autopen::Result<()> {
    let Some(out) = std::env::args().nth(1) else {
        eprintln!("usage: gcode_page OUT.json|OUT.svg|OUT.png");
        std::process::exit(2);
    };
    let Some(data) = autopen_eval::data::shared_data_dir() else {
        eprintln!("gcode_page: the shared data folder is missing (set AUTOPEN_DATA)");
        std::process::exit(2);
    };
    let page = autopen::ink::Page {
        width: 148.0,
        height: 210.0,
    };
    let ink = gcode_support::page_of_handwriting(&data, page, 2.0);
    autopen::render::save(&ink, std::path::Path::new(&out), &Default::default())
}
