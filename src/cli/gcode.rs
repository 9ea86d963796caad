//! `autopen gcode`: convert a saved ink file or a single-line SVG into a G-code program for
//! a machine profile, and print the program's figures.

use autopen::error::{Error, Result};
use autopen::gcode::emit::{EmitOptions, emit};
use autopen::geom::Point;
use autopen::ink::Ink;
use autopen::machine::Machine;
use std::path::{Path, PathBuf};

/// Arguments of `autopen gcode`.
#[derive(Debug, clap::Args)]
pub struct GcodeArgs {
    /// Ink file (autopen-ink JSON) or single-line SVG.
    pub input: PathBuf,
    /// Output G-code file.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Machine profile: a built-in name (grbl-servo, grbl-z, marlin-servo) or a .toml file.
    #[arg(short, long, default_value = "grbl-servo")]
    pub machine: String,
    /// Where the page's top-left corner lies on the bed, "X,Y" in mm from the work area's
    /// top-left (page orientation).
    #[arg(long, value_parser = parse_offset, allow_hyphen_values = true)]
    pub offset: Option<Point>,
    /// Allowed deviation from the ink, mm (default: the profile's tolerance). For SVG input a
    /// quarter of it goes to flattening curves, the rest to simplification.
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// Fit circular arcs (G2/G3) where the strokes allow.
    #[arg(long)]
    pub arcs: bool,
    /// Write every input point (no simplification).
    #[arg(long)]
    pub no_simplify: bool,
    /// Do not fair the strokes for speed: simplify the ink as it is (corners and tablet
    /// jitter kept), optionally after --smooth.
    #[arg(long)]
    pub no_fair: bool,
    /// With --no-fair: share of the tolerance (0 to <1) spent smoothing each path first
    /// (gentler junctions plot faster on GRBL).
    #[arg(long, default_value_t = 0.0, requires = "no_fair")]
    pub smooth: f64,
}

/// Parse `X,Y` (mm).
pub fn parse_offset(s: &str) -> std::result::Result<Point, String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("\"{s}\": expected X,Y in mm"))?;
    let num = |v: &str| -> std::result::Result<f64, String> {
        v.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("\"{s}\": \"{v}\" is not a number"))
    };
    Ok(Point::new(num(x)?, num(y)?))
}

/// Read the input as ink: SVG by extension or content (then `true`), else native JSON.
pub fn read_input(path: &Path, flatten_tolerance: f64) -> Result<(Ink, bool)> {
    let is_svg = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    let text = autopen::error::read_text(path)?;
    if is_svg || (!autopen::ink::json::looks_like(&text) && autopen::ink::svg_in::looks_like(&text))
    {
        Ok((
            autopen::ink::svg_in::from_str(&text, path, flatten_tolerance)?,
            true,
        ))
    } else {
        Ok((autopen::ink::json::from_str(&text, path)?, false))
    }
}

/// Run `autopen gcode`.
pub fn run(a: &GcodeArgs) -> Result<()> {
    let machine = Machine::load(&a.machine)?;
    let tol = a.tolerance.unwrap_or(machine.tolerance);
    machine
        .check_tolerance(tol)
        .map_err(|m| Error::Invalid(format!("--tolerance {m}")))?;
    let (ink, is_svg) = read_input(&a.input, tol / 4.0)?;
    let emit_tol = if is_svg { tol * 0.75 } else { tol };
    let opts = EmitOptions {
        offset: a.offset.unwrap_or(Point::ZERO),
        tolerance: Some(emit_tol),
        simplify: !a.no_simplify,
        arcs: a.arcs,
        merge: true,
        smooth: a.smooth,
        fair: !a.no_fair,
    };
    let program = emit(&ink, &machine, &opts)?;
    program.write(&a.output)?;
    println!(
        "{}: {} ({} strokes) for {}",
        a.output.display(),
        program.stats,
        ink.strokes.len(),
        machine.name
    );
    Ok(())
}
