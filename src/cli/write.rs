//! `autopen write`: text in a learned hand, as SVG, PNG, JSON or G-code.

use crate::cli::layout::LayoutArgs;
use crate::cli::values::MissingPolicy;
use autopen::error::{Error, Result};
use autopen::ink::Ink;
use autopen::render::{Format, RenderOptions};
use autopen::style::Style;
use autopen::synth::page::{PageOptions, PageProgress};
use autopen::synth::{WriteOptions, write_into};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// Arguments of `autopen write`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples:\n  autopen write \"Dear Ada, thank you.\" -o card.svg\n  autopen write --file letter.txt --paper a4 --size 3.5 -o letter.png\n  echo hello | autopen write - -o - > hello.svg\n  autopen write \"Hi\" --style my-style.json -o hi.gcode --machine grbl-servo"
)]
pub struct WriteArgs {
    /// The text to write; `-` reads standard input. Line breaks and blank lines are kept.
    pub text: Option<String>,
    /// Read the text from a UTF-8 file instead.
    #[arg(long, value_name = "PATH", conflicts_with = "text")]
    pub file: Option<PathBuf>,
    /// Output file: .svg, .png, .json (autopen-ink) or .gcode; `-` writes SVG to standard
    /// output. A text longer than a page writes one file per page (name-2.svg, …).
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    /// Style, seed, paper, margins, size, joining, missing characters.
    #[command(flatten)]
    pub layout: LayoutArgs,
    /// Distance between lines in mm (default: the writer's, relative to --size).
    #[arg(long, value_name = "MM")]
    pub line_spacing: Option<f64>,
    /// Mean space between words in mm (default: the writer's, relative to --size); the
    /// spaces still vary around it as the writer's do.
    #[arg(long, value_name = "MM")]
    pub word_spacing: Option<f64>,
    /// Pen width for SVG and PNG, mm.
    #[arg(long, default_value_t = 0.4)]
    pub pen_width: f64,
    /// PNG resolution.
    #[arg(long, default_value_t = 200.0)]
    pub dpi: f64,
    /// Machine (for .gcode output and --plot), port, baud, unlock.
    #[command(flatten)]
    pub port: crate::cli::plot::PortArgs,
    /// After writing the .gcode file(s), stream them to the plotter on --port, page by page
    /// (asking for the next sheet of paper in between).
    #[arg(long, requires = "output")]
    pub plot: bool,
    /// With --plot: rehearse on the simulated plotter instead of a real one.
    #[arg(long, requires = "plot")]
    pub sim: bool,
}

/// Load a style: a built-in hand by name (`autopen style list`), or a style file.
pub fn load_style(spec: &str) -> Result<Style> {
    autopen::style::builtin::load_spec(spec)
}

/// The text to write, from the argument, a file or standard input.
fn input_text(a: &WriteArgs) -> Result<String> {
    match (&a.text, &a.file) {
        (_, Some(f)) => autopen::error::read_text(f),
        (Some(t), None) if t == "-" => {
            let mut s = String::new();
            std::io::stdin()
                .read_to_string(&mut s)
                .map_err(|e| Error::io("<stdin>", e))?;
            Ok(s)
        }
        (Some(t), None) => Ok(t.clone()),
        (None, None) => Err(Error::Invalid(
            "nothing to write: give the text, --file PATH, or - for standard input".into(),
        )),
    }
}

/// Run `autopen write`.
pub fn run(a: WriteArgs) -> Result<()> {
    let text = input_text(&a)?.replace("\r\n", "\n");
    let style = load_style(&a.layout.style)?;
    let fallback = if a.layout.missing == MissingPolicy::Fallback {
        Some(autopen::style::builtin::style()?)
    } else {
        None
    };
    let (opts, render) = options(&a)?;
    if a.plot && !is_gcode(&a.output) {
        return Err(Error::Invalid(
            "--plot streams G-code: give an output file ending in .gcode".into(),
        ));
    }
    let mut bar = PageBar::new(text.chars().count());
    if a.output.as_os_str() == "-" {
        let mut out = std::io::stdout().lock();
        let mut sink = |p: Ink, at| {
            bar.update(at);
            out.write_all(autopen::render::svg::to_string(&p, &render).as_bytes())
                .map_err(|e| Error::io("<stdout>", e))
        };
        return write_into(&text, &style, fallback.as_ref(), &opts, &mut sink);
    }
    let machine = if is_gcode(&a.output) {
        Some(autopen::machine::Machine::load(&a.port.machine)?)
    } else {
        None
    };
    let mut written = Vec::new();
    let mut sink = |p: Ink, at: PageProgress| {
        let path = autopen::render::page_path(&a.output, written.len());
        save_page(&p, &path, machine.as_ref(), &render)?;
        bar.println(&format!("wrote {}", path.display()));
        bar.update(at);
        written.push(path);
        Ok(())
    };
    write_into(&text, &style, fallback.as_ref(), &opts, &mut sink)?;
    bar.finish();
    if a.plot {
        plot_pages(&a, &written)?;
    }
    Ok(())
}

/// The synthesis and rendering options of the arguments, checked.
fn options(a: &WriteArgs) -> Result<(WriteOptions, RenderOptions)> {
    let page = PageOptions {
        line_spacing_mm: a.line_spacing,
        word_spacing_mm: a.word_spacing,
        ..a.layout.page_options()?
    };
    let render = RenderOptions {
        pen_width: a.pen_width,
        dpi: a.dpi,
        ..Default::default()
    };
    render.validate()?;
    Ok((
        WriteOptions {
            seed: a.layout.seed,
            page,
        },
        render,
    ))
}

/// `--plot`: stream the written G-code pages one after another, asking for fresh paper
/// between them on a real plotter.
fn plot_pages(a: &WriteArgs, written: &[PathBuf]) -> Result<()> {
    let n = written.len();
    for (k, path) in written.iter().enumerate() {
        if k > 0 && !a.sim {
            eprintln!(
                "page {} of {n}: put in a fresh sheet and press Enter",
                k + 1
            );
            let mut line = String::new();
            std::io::stdin()
                .read_line(&mut line)
                .map_err(|e| Error::io("<stdin>", e))?;
        }
        crate::cli::plot::run(crate::cli::plot::PlotArgs {
            input: path.clone(),
            port: a.port.clone(),
            send_wait: false,
            on_error: crate::cli::plot::OnErrorArg::Stop,
            resume: false,
            sim: a.sim,
            capture: None,
            sim_speed: None,
            dry_run: false,
            force: false,
        })?;
    }
    Ok(())
}

/// True when the file name asks for G-code.
fn is_gcode(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gcode") || e.eq_ignore_ascii_case("nc"))
}

/// Write one page to `path` in the format its extension asks for (G-code for `machine`).
fn save_page(
    p: &Ink,
    path: &Path,
    machine: Option<&autopen::machine::Machine>,
    render: &RenderOptions,
) -> Result<()> {
    if let Some(machine) = machine {
        let program =
            autopen::gcode::emit::emit(p, machine, &autopen::gcode::emit::EmitOptions::default())?;
        return autopen::error::write_file(path, program.to_string());
    }
    match Format::from_path(path) {
        Some(_) => autopen::render::save(p, path, render),
        None => Err(Error::Invalid(format!(
            "{}: unknown output format (use .svg, .png, .json or .gcode)",
            path.display()
        ))),
    }
}

/// Progress of a long text on a terminal: characters laid out, pages written, ETA.
/// Hidden when standard error is not a terminal, and for texts of a page or less.
struct PageBar {
    bar: Option<indicatif::ProgressBar>,
}

impl PageBar {
    /// Texts shorter than this are written without a bar.
    const MIN_CHARS: usize = 5_000;

    fn new(total: usize) -> PageBar {
        use std::io::IsTerminal;
        let bar = (total >= Self::MIN_CHARS && std::io::stderr().is_terminal()).then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {percent}% of the text, {msg} ETA {eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar
        });
        PageBar { bar }
    }

    fn update(&mut self, at: PageProgress) {
        if let Some(bar) = &self.bar {
            bar.set_position(at.chars_done as u64);
            bar.set_message(format!("{} pages", at.pages));
        }
    }

    fn println(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None => eprintln!("{line}"),
        }
    }

    fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}
