//! What the device tests share: a G-code job of real handwriting, and `autopen plot` on a
//! port as a child process. (Each test file that needs it says `mod common;`; not every
//! file uses every item.)
#![allow(dead_code)]

use autopen::geom::{Affine, Point};
use autopen::machine::Machine;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// A G-code job of real handwriting (the first `strokes` strokes of a UNIPEN writer) for
/// grbl-servo, written to `dir/name`: the machine, the file and its text; None when the
/// shared data is absent (`test` names the test in the message that says so).
pub fn handwriting_job(
    test: &str,
    dir: &Path,
    strokes: usize,
    name: &str,
) -> Option<(Machine, PathBuf, String)> {
    let data = autopen_eval::data::for_test(test)?;
    let read = autopen::ink::unipen::read_file(
        &data.join("unipen/data/8/ceb/Butsch.dat"),
        &Default::default(),
    )
    .unwrap();
    let mut ink = read.inks[0].clone();
    ink.strokes.truncate(strokes);
    let b = ink.bounds();
    ink.transform(&Affine::translate(Point::new(-b.min.x, -b.min.y)));
    let m = Machine::load("grbl-servo").unwrap();
    let opts = autopen::gcode::EmitOptions {
        offset: Point::new(20.0, 20.0),
        ..Default::default()
    };
    let program = autopen::gcode::emit(&ink, &m, &opts).unwrap();
    let path = dir.join(name);
    program.write(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    Some((m, path, text))
}

/// `autopen plot GCODE --port PORT` (with `--resume`), as a child process with no
/// terminal: its output piped.
pub fn plot(gcode: &Path, port: &str, resume: bool) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_autopen"));
    c.arg("plot").arg(gcode).arg("--port").arg(port);
    if resume {
        c.arg("--resume");
    }
    c.stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}
