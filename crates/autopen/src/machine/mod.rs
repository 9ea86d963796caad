//! Machine profiles: what the G-code emitter (and the time estimates) need to know about a
//! plotter — its work area and how machine coordinates sit on the page, feeds and limits,
//! the pen commands and their dwell, the G-code dialect. Profiles are TOML files; the ones
//! under `config/machines/` are embedded in the binary so `--machine grbl-servo` works
//! anywhere, and `--machine PATH` loads a user's file. Paper sizes live in [`paper`].

pub mod ebb;
pub mod paper;
pub mod pen;

pub use pen::PenModel;

use crate::error::{Error, Result};
use crate::geom::{Affine, Point, Rect};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The profiles shipped with autopen: `(name, TOML text)`.
const BUILTIN: &[(&str, &str)] = &[
    (
        "grbl-servo",
        include_str!("../../../../config/machines/grbl-servo.toml"),
    ),
    (
        "grbl-z",
        include_str!("../../../../config/machines/grbl-z.toml"),
    ),
    (
        "marlin-servo",
        include_str!("../../../../config/machines/marlin-servo.toml"),
    ),
    (
        "axidraw-v3",
        include_str!("../../../../config/machines/axidraw-v3.toml"),
    ),
    (
        "axidraw-se-a3",
        include_str!("../../../../config/machines/axidraw-se-a3.toml"),
    ),
    (
        "nextdraw-8511",
        include_str!("../../../../config/machines/nextdraw-8511.toml"),
    ),
];

/// GRBL's limit on the length of one line of G-code (characters, without the newline).
pub const MAX_LINE: usize = 80;

/// The largest tolerance (mm) the emitter accepts: fairing and simplification may move the
/// pen this far from the ink, so beyond half a millimetre letters of a few millimetres
/// lose their shape.
pub const MAX_TOLERANCE: f64 = 0.5;

/// The largest gap (mm) between one stroke's end and the next one's start that the
/// emitter draws over without lifting the pen: about the width of a fine pen's line, so
/// that the join is hidden in the line. Strokes further apart are always drawn apart,
/// whatever the tolerance.
pub const MAX_JOIN_GAP: f64 = 0.1;

/// Which firmware family reads the program; decides the few commands that differ.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dialect {
    /// GRBL 1.1: `G4 P<seconds>`, `G0` runs at the machine's maximum rate.
    Grbl,
    /// Marlin 2: `G4 P<milliseconds>`, `G0` uses the feed it is given.
    Marlin,
}

/// A corner of the work area, seen with the page upright on the bed (top = the page's top).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Corner {
    /// Top-left (the page's own origin).
    TopLeft,
    /// Top-right.
    TopRight,
    /// Bottom-left (the usual machine origin: +Y away from the user).
    BottomLeft,
    /// Bottom-right.
    BottomRight,
}

impl Corner {
    /// True for the two corners on the right.
    pub fn is_right(self) -> bool {
        matches!(self, Corner::TopRight | Corner::BottomRight)
    }

    /// True for the two corners at the bottom.
    pub fn is_bottom(self) -> bool {
        matches!(self, Corner::BottomLeft | Corner::BottomRight)
    }
}

/// The work area and how machine coordinates map onto it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Area {
    /// Width of the reachable area, mm (left to right with the page upright).
    pub width: f64,
    /// Height of the reachable area, mm (top to bottom with the page upright).
    pub height: f64,
    /// The corner where machine `X0 Y0` is.
    pub origin: Corner,
    /// Machine X grows towards the origin corner (negative X across the bed), as on GRBL
    /// machines homed to a right-hand corner.
    #[serde(default)]
    pub invert_x: bool,
    /// Machine Y grows towards the origin corner (negative Y across the bed).
    #[serde(default)]
    pub invert_y: bool,
}

/// Feeds and the limits a time estimate needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Motion {
    /// Feed of drawing moves (`G1`), mm/min.
    pub draw_feed: f64,
    /// Feed of pen-up travel, mm/min (GRBL's `G0` runs at `max_feed` instead; Marlin's at this).
    pub travel_feed: f64,
    /// Acceleration per axis `[x, y]`, mm/s².
    pub acceleration: [f64; 2],
    /// Maximum feed per axis `[x, y]`, mm/min.
    pub max_feed: [f64; 2],
    /// Junction deviation (GRBL `$11`), mm: how fast the planner takes corners.
    pub junction_deviation: f64,
}

/// How the pen is put down and lifted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pen {
    /// Lines that put the pen on the paper.
    pub down: Vec<String>,
    /// Lines that lift the pen.
    pub up: Vec<String>,
    /// Seconds to wait after putting the pen down (0 for none).
    #[serde(default)]
    pub down_dwell: f64,
    /// Seconds to wait after lifting the pen (0 for none).
    #[serde(default)]
    pub up_dwell: f64,
}

/// A plotter profile (one `config/machines/*.toml` file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Machine {
    /// Short name (`grbl-servo`).
    pub name: String,
    /// One line for people.
    #[serde(default)]
    pub description: String,
    /// Firmware family.
    pub dialect: Dialect,
    /// Serial speed, baud.
    pub baud: u32,
    /// Whether the machine has limit switches and can home (`$H` / `G28`).
    #[serde(default)]
    pub homing: bool,
    /// Decimals written for coordinates.
    pub precision: u8,
    /// Default deviation allowed when simplifying strokes and flattening curves, mm.
    pub tolerance: f64,
    /// Where the pen parks at the end of a program, machine coordinates; the origin when
    /// absent.
    #[serde(default)]
    pub park: Option<[f64; 2]>,
    /// Extra lines after the standard header (e.g. a tool setup), verbatim.
    #[serde(default)]
    pub start: Vec<String>,
    /// Extra lines at the very end of the program, verbatim.
    #[serde(default)]
    pub end: Vec<String>,
    /// Lines that load a fresh sheet on a machine with an automatic feeder, verbatim: a
    /// batch sends them between sheets instead of asking for a paper change (empty: ask).
    #[serde(default)]
    pub feeder: Vec<String>,
    /// Work area and coordinate mapping.
    pub area: Area,
    /// Feeds and limits.
    pub motion: Motion,
    /// Pen commands.
    pub pen: Pen,
    /// Driven directly over the EiBotBoard protocol (AxiDraw, NextDraw): its settings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ebb: Option<ebb::Ebb>,
}

/// Largest side of a work area, mm (10 m: beyond any pen plotter).
const MAX_AREA: f64 = 10_000.0;
/// Slowest feed a profile may set, mm/min: slower is not a working plotter, and a job's
/// time estimate would run to years.
const MIN_FEED: f64 = 1.0;
/// Fastest feed a profile may set, mm/min (100 m/min).
const MAX_FEED: f64 = 100_000.0;
/// Smallest acceleration, mm/s²: below this the estimator's acceleration ramps span whole
/// pages (real plotters use hundreds to thousands).
const MIN_ACCELERATION: f64 = 1.0;
/// Largest acceleration, mm/s².
const MAX_ACCELERATION: f64 = 1_000_000.0;
/// Longest pen dwell, seconds.
const MAX_DWELL: f64 = 60.0;

/// `v` finite, above `lo` (exclusive when `lo` is 0, inclusive otherwise) and at most `hi`.
fn within(
    key: &'static str,
    v: f64,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<(), (&'static str, String)> {
    let above = if lo == 0.0 { v > 0.0 } else { v >= lo };
    if v.is_finite() && above && v <= hi {
        Ok(())
    } else if lo == 0.0 {
        Err((
            key,
            format!(
                "must be a positive number of {unit}, at most {hi} (got {})",
                crate::error::show_number(v)
            ),
        ))
    } else {
        Err((
            key,
            format!(
                "must be {lo} to {hi} {unit} (got {})",
                crate::error::show_number(v)
            ),
        ))
    }
}

/// A dwell: zero or a positive number of seconds up to [`MAX_DWELL`].
fn dwell(key: &'static str, v: f64) -> Result<(), (&'static str, String)> {
    if v.is_finite() && (0.0..=MAX_DWELL).contains(&v) {
        Ok(())
    } else {
        Err((
            key,
            format!(
                "must be zero or a positive number of seconds, at most {MAX_DWELL} (got {})",
                crate::error::show_number(v)
            ),
        ))
    }
}

/// Verbatim G-code lines: each one non-empty ASCII line of at most [`MAX_LINE`] characters.
fn gcode_lines(key: &'static str, ls: &[String]) -> Result<(), (&'static str, String)> {
    for line in ls {
        // Quote at most 40 characters: a line of a megabyte is not repeated in full.
        let mut shown: String = line.chars().take(40).collect();
        if shown.len() < line.len() {
            shown.push_str("...");
        }
        if line.contains(['\n', '\r']) || line.trim() != line || line.is_empty() {
            return Err((
                key,
                format!("\"{shown}\" must be one non-empty line without surrounding spaces"),
            ));
        }
        if line.len() > MAX_LINE {
            return Err((
                key,
                format!("\"{shown}\" is longer than {MAX_LINE} characters"),
            ));
        }
        if !line.is_ascii() {
            return Err((key, format!("\"{shown}\" is not plain ASCII")));
        }
    }
    Ok(())
}

impl Machine {
    /// The names of the embedded profiles.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTIN.iter().map(|(n, _)| *n).collect()
    }

    /// The TOML text of an embedded profile (for `autopen machine show`).
    pub fn builtin_text(name: &str) -> Option<&'static str> {
        BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
    }

    /// An embedded profile by name, `None` when there is none of that name.
    pub fn builtin(name: &str) -> Option<Result<Machine>> {
        BUILTIN.iter().find(|(n, _)| *n == name).map(|(n, text)| {
            let file = PathBuf::from(format!("config/machines/{n}.toml"));
            Machine::from_toml(text, &file)
        })
    }

    /// A profile by embedded name, or from a TOML file when `name_or_path` is a path
    /// (contains a path separator, ends in `.toml`, or names an existing file).
    pub fn load(name_or_path: &str) -> Result<Machine> {
        let looks_like_path = name_or_path.contains(['/', '\\'])
            || name_or_path.ends_with(".toml")
            || Path::new(name_or_path).is_file();
        if !looks_like_path && let Some(m) = Machine::builtin(name_or_path) {
            return m;
        }
        if looks_like_path {
            return Machine::read(Path::new(name_or_path));
        }
        Err(Error::Invalid(format!(
            "unknown machine \"{name_or_path}\" (built in: {}; or give the path of a .toml profile)",
            Machine::builtin_names().join(", ")
        )))
    }

    /// Read a profile file.
    pub fn read(path: &Path) -> Result<Machine> {
        let text = crate::error::read_text(path)?;
        Machine::from_toml(&text, path)
    }

    /// Parse and validate a profile's TOML text; `file` names it in errors.
    pub fn from_toml(text: &str, file: &Path) -> Result<Machine> {
        let m: Machine = toml::from_str(text).map_err(|e| {
            let offset = e.span().map(|s| s.start);
            let line = offset.map(|o| line_of(text, o)).unwrap_or_default();
            let message = e.message().trim();
            let message = match offset.and_then(|o| key_at(text, o)) {
                Some(key) if !message.contains(&format!("`{key}`")) => format!("{key}: {message}"),
                _ => message.to_string(),
            };
            Error::parse(file, line, message)
        })?;
        m.validate().map_err(|(key, msg)| {
            Error::parse(file, key_line(text, key), format!("{key}: {msg}"))
        })?;
        Ok(m)
    }

    /// Check every value: sizes, feeds, accelerations and dwells finite and within what a
    /// pen plotter can mean (a tiny acceleration would make time estimates crawl through
    /// hours of simulated ramps; a 1e308 work area would make every bound meaningless), pen
    /// lines that fit GRBL's line limit, a park point inside the work area. The error is
    /// `(dotted key, message)`.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        self.validate_header()?;
        self.validate_area()?;
        self.validate_motion()?;
        self.validate_pen()?;
        self.validate_park()?;
        self.ebb.as_ref().map_or(Ok(()), ebb::Ebb::validate)
    }

    /// Name, baud, precision and tolerance.
    fn validate_header(&self) -> Result<(), (&'static str, String)> {
        if self.name.trim().is_empty() {
            return Err(("name", "must not be empty".into()));
        }
        if self.baud == 0 {
            return Err(("baud", "must be positive".into()));
        }
        if self.precision > 6 {
            return Err((
                "precision",
                format!("must be 0 to 6 decimals (got {})", self.precision),
            ));
        }
        within("tolerance", self.tolerance, 0.0, 10.0, "mm")?;
        if self.tolerance <= self.rounding_error() {
            return Err((
                "tolerance",
                format!(
                    "{} mm is not larger than the rounding of {} decimals",
                    self.tolerance, self.precision
                ),
            ));
        }
        Ok(())
    }

    /// The work area: positive, at most [`MAX_AREA`] mm a side.
    fn validate_area(&self) -> Result<(), (&'static str, String)> {
        within("area.width", self.area.width, 0.0, MAX_AREA, "mm")?;
        within("area.height", self.area.height, 0.0, MAX_AREA, "mm")
    }

    /// Feeds, accelerations and the junction deviation in plotter ranges, the drawing feed
    /// within the axes' limits.
    fn validate_motion(&self) -> Result<(), (&'static str, String)> {
        let m = &self.motion;
        within(
            "motion.draw_feed",
            m.draw_feed,
            MIN_FEED,
            MAX_FEED,
            "mm/min",
        )?;
        within(
            "motion.travel_feed",
            m.travel_feed,
            MIN_FEED,
            MAX_FEED,
            "mm/min",
        )?;
        for a in m.acceleration {
            within(
                "motion.acceleration",
                a,
                MIN_ACCELERATION,
                MAX_ACCELERATION,
                "mm/s²",
            )?;
        }
        for f in m.max_feed {
            within("motion.max_feed", f, MIN_FEED, MAX_FEED, "mm/min")?;
        }
        within(
            "motion.junction_deviation",
            m.junction_deviation,
            0.0,
            10.0,
            "mm",
        )?;
        let max = m.max_feed[0].min(m.max_feed[1]);
        if m.draw_feed > max {
            return Err((
                "motion.draw_feed",
                format!(
                    "{} mm/min is faster than the axes' max_feed {max}",
                    m.draw_feed
                ),
            ));
        }
        Ok(())
    }

    /// Pen commands present and one GRBL line each, the extra lines too, dwells bounded.
    fn validate_pen(&self) -> Result<(), (&'static str, String)> {
        if self.pen.down.is_empty() {
            return Err(("pen.down", "needs at least one line".into()));
        }
        if self.pen.up.is_empty() {
            return Err(("pen.up", "needs at least one line".into()));
        }
        gcode_lines("pen.down", &self.pen.down)?;
        gcode_lines("pen.up", &self.pen.up)?;
        gcode_lines("start", &self.start)?;
        gcode_lines("end", &self.end)?;
        gcode_lines("feeder", &self.feeder)?;
        dwell("pen.down_dwell", self.pen.down_dwell)?;
        dwell("pen.up_dwell", self.pen.up_dwell)
    }

    /// The park point, when given: finite and inside the work area.
    fn validate_park(&self) -> Result<(), (&'static str, String)> {
        let Some(p) = self.park else {
            return Ok(());
        };
        let finite = p.iter().all(|v| v.is_finite());
        if !finite || !self.in_area(self.machine_to_bed(Point::new(p[0], p[1]))) {
            return Err((
                "park",
                format!(
                    "[{}, {}] is outside the work area (machine coordinates)",
                    p[0], p[1]
                ),
            ));
        }
        Ok(())
    }

    /// The largest error that rounding a point to `precision` decimals introduces, mm.
    pub fn rounding_error(&self) -> f64 {
        0.5 * 10f64.powi(-i32::from(self.precision)) * std::f64::consts::SQRT_2
    }

    /// The map from bed coordinates (page orientation: origin at the work area's top-left,
    /// x right, y down) to machine coordinates. It is an isometry (a reflection and a shift).
    pub fn bed_to_machine(&self) -> Affine {
        let a = &self.area;
        // Distance from the origin corner, measured into the work area.
        let (sx, tx) = if a.origin.is_right() {
            (-1.0, a.width)
        } else {
            (1.0, 0.0)
        };
        let (sy, ty) = if a.origin.is_bottom() {
            (-1.0, a.height)
        } else {
            (1.0, 0.0)
        };
        let fx = if a.invert_x { -1.0 } else { 1.0 };
        let fy = if a.invert_y { -1.0 } else { 1.0 };
        Affine {
            a: fx * sx,
            b: 0.0,
            c: 0.0,
            d: fy * sy,
            tx: fx * tx,
            ty: fy * ty,
        }
    }

    /// The map from page coordinates to machine coordinates when the page's top-left corner
    /// lies at `offset` in bed coordinates.
    pub fn page_to_machine(&self, offset: Point) -> Affine {
        Affine::translate(offset).then(&self.bed_to_machine())
    }

    /// The inverse of [`Machine::bed_to_machine`] (the map is its own kind of reflection, so
    /// this is cheap and exact).
    pub fn machine_to_bed(&self, p: Point) -> Point {
        let m = self.bed_to_machine();
        // m is diagonal with entries ±1: its inverse is x = (p - t) / s.
        Point::new((p.x - m.tx) / m.a, (p.y - m.ty) / m.d)
    }

    /// True when a bed point lies in the work area.
    pub fn in_area(&self, bed: Point) -> bool {
        bed.x >= 0.0 && bed.y >= 0.0 && bed.x <= self.area.width && bed.y <= self.area.height
    }

    /// The work area in machine coordinates: every move of a program must stay inside it.
    pub fn work_area(&self) -> Rect {
        let map = self.bed_to_machine();
        let mut r = Rect::EMPTY;
        r.include(map.apply(Point::ZERO));
        r.include(map.apply(Point::new(self.area.width, self.area.height)));
        r
    }

    /// Check a tolerance (mm) against what this profile allows: more than the rounding of
    /// its coordinates (or nothing would be left for simplification) and at most
    /// [`MAX_TOLERANCE`]. The error says what the range is.
    pub fn check_tolerance(&self, tol: f64) -> Result<(), String> {
        let slack = self.rounding_error();
        if tol.is_finite() && tol > slack && tol <= MAX_TOLERANCE {
            Ok(())
        } else {
            Err(format!(
                "{tol} mm is outside what {} allows: more than the coordinate rounding \
                 ({slack:.4} mm) and at most {MAX_TOLERANCE} mm",
                self.name
            ))
        }
    }

    /// The feed of pen-up travel, mm/min, bounded by the axes' `max_feed` (a profile may
    /// ask for more than the machine can do; the program never does).
    pub fn bounded_travel_feed(&self) -> f64 {
        let max = self.motion.max_feed[0].min(self.motion.max_feed[1]);
        self.motion.travel_feed.min(max)
    }

    /// The park point in machine coordinates (the origin unless the profile names one).
    pub fn park_point(&self) -> Point {
        self.park.map_or(Point::ZERO, |p| Point::new(p[0], p[1]))
    }
}

/// 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// A key of a TOML document that holds a value (not a table): its dotted name, the
/// 1-based line of the key, and the bytes from the key to the end of its value.
struct KeySpan {
    dotted: String,
    line: usize,
    span: std::ops::Range<usize>,
}

/// Every key holding a value in `text`, found from the parser's spans (a document that
/// does not parse gives what could be recovered).
fn key_spans(text: &str) -> Vec<KeySpan> {
    let (doc, _) = toml::de::DeTable::parse_recoverable(text);
    let mut out = Vec::new();
    collect_keys(text, doc.get_ref(), "", &mut out);
    out
}

/// The keys of `table` (whose dotted name is `prefix`) into `out`, nested tables walked.
fn collect_keys(text: &str, table: &toml::de::DeTable, prefix: &str, out: &mut Vec<KeySpan>) {
    for (key, value) in table {
        let dotted = if prefix.is_empty() {
            key.get_ref().to_string()
        } else {
            format!("{prefix}.{}", key.get_ref())
        };
        match value.get_ref() {
            toml::de::DeValue::Table(inner) => collect_keys(text, inner, &dotted, out),
            _ => out.push(KeySpan {
                line: line_of(text, key.span().start),
                span: key.span().start..value.span().end,
                dotted,
            }),
        }
    }
}

/// The dotted key (`motion.draw_feed`) whose entry holds byte `offset`, or that is set on
/// the line of `offset`.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let keys = key_spans(text);
    let line = line_of(text, offset);
    keys.iter()
        .find(|k| k.span.contains(&offset))
        .or_else(|| keys.iter().find(|k| k.line == line))
        .map(|k| k.dotted.clone())
}

/// 1-based line where a dotted key (`motion.draw_feed`, `tolerance`) is set, 0 if not found.
fn key_line(text: &str, dotted: &str) -> usize {
    key_spans(text)
        .into_iter()
        .find(|k| k.dotted == dotted)
        .map_or(0, |k| k.line)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_lines_are_found_in_their_table() {
        let text = "tolerance = 1\n[motion]\ndraw_feed = 3\n[pen]\ndown = []\n";
        assert_eq!(key_line(text, "tolerance"), 1);
        assert_eq!(key_line(text, "motion.draw_feed"), 3);
        assert_eq!(key_line(text, "pen.down"), 5);
        assert_eq!(key_line(text, "pen.up"), 0);
        let at = |needle: &str| text.find(needle).unwrap();
        assert_eq!(key_at(text, at("3")).as_deref(), Some("motion.draw_feed"));
        assert_eq!(
            key_at(text, at("draw")).as_deref(),
            Some("motion.draw_feed")
        );
        assert_eq!(key_at(text, 0).as_deref(), Some("tolerance"));
        assert_eq!(key_at(text, at("[motion]")), None);
        // A value over several lines is found from any of them.
        let text = "[pen]\ndown = [\n  \"M3\",\n  4,\n]\n";
        assert_eq!(
            key_at(text, text.find('4').unwrap()).as_deref(),
            Some("pen.down")
        );
        assert_eq!(key_line(text, "pen.down"), 2);
    }

    #[test]
    fn corners_map_to_the_machine_origin() {
        let mut m = Machine::builtin("grbl-servo").unwrap().unwrap();
        let (w, h) = (m.area.width, m.area.height);
        let cases = [
            (Corner::TopLeft, Point::new(0.0, 0.0)),
            (Corner::TopRight, Point::new(w, 0.0)),
            (Corner::BottomLeft, Point::new(0.0, h)),
            (Corner::BottomRight, Point::new(w, h)),
        ];
        for (corner, bed_origin) in cases {
            m.area.origin = corner;
            let map = m.bed_to_machine();
            assert_eq!(map.apply(bed_origin), Point::ZERO, "{corner:?}");
            let inside = Point::new(w / 2.0, h / 2.0);
            let p = map.apply(inside);
            assert!(p.x > 0.0 && p.y > 0.0, "{corner:?}: {p:?}");
            assert_eq!(m.machine_to_bed(p), inside);
        }
    }
}
