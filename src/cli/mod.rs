//! The command line: thin wrappers that parse arguments and call the library.

pub mod batch;
pub mod batch_plot;
pub mod coverage;
pub mod ebb_plot;
pub mod fleet;
pub mod gcode;
pub mod help;
pub mod import;
pub mod layout;
pub mod machine_cmds;
pub mod machine_profiles;
pub mod plot;
pub mod scan;
pub mod sheet;
pub mod sim;
pub mod train;
pub mod values;
pub mod write;

use clap::{Parser, Subcommand};

/// autopen: learn a handwriting style from samples and write new text in it on a pen plotter.
#[derive(Debug, Parser)]
#[command(name = "autopen", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Learn a handwriting style from samples (UNIPEN, UJI Pen Characters, InkML, autopen-ink
    /// JSON, or scans and photos of the filled sample sheet).
    Train(train::TrainArgs),
    /// Write text in a learned hand (SVG, PNG, JSON or G-code).
    Write(write::WriteArgs),
    /// Mail merge: one letter (and envelope) per recipient of a CSV or JSON Lines list.
    Batch(batch::BatchArgs),
    /// Inspect styles.
    #[command(subcommand)]
    Style(StyleCommand),
    /// Convert or preview an ink file (native JSON) as SVG, PNG or JSON.
    Render(RenderArgs),
    /// Read handwriting samples (UNIPEN, UJI Pen Characters, InkML, autopen-ink JSON) and
    /// report or save them.
    Import(import::ImportArgs),
    /// Make the printable sample sheet (SVG or PDF) a writer fills in by hand.
    Sheet(sheet::SheetArgs),
    /// Report which letter pairs a text covers (or rebuild the pair table).
    Coverage(coverage::CoverageArgs),
    /// Read scanned sample-sheet pages (PNG/JPEG) into ink files.
    Scan(scan::ScanArgs),
    /// Many plotters on one batch through NATS JetStream: submit, worker, status, redo.
    #[command(subcommand)]
    Fleet(fleet::FleetCommand),
    /// Stream a G-code file to the plotter (or --sim, or --dry-run to estimate).
    Plot(plot::PlotArgs),
    /// Run the simulated GRBL plotter on a pseudo-terminal (--pty).
    Sim(sim::SimArgs),
    /// List serial ports (with USB vendor/product ids).
    Ports,
    /// Show the controller's state and position.
    Status(machine_cmds::ConnArgs),
    /// Lift or lower the pen.
    Pen(machine_cmds::PenArgs),
    /// Move the head: arrow keys (or --x/--y once), GRBL $J= jogging.
    Jog(machine_cmds::JogArgs),
    /// Run the homing cycle ($H) on machines that have one.
    Home(machine_cmds::ConnArgs),
    /// Make the current position the work origin (G10 L20 P1 X0 Y0).
    Origin(machine_cmds::ConnArgs),
    /// Convert an ink file or a single-line SVG into G-code for a machine profile.
    Gcode(gcode::GcodeArgs),
    /// The machine profiles: list the built-in ones, show one.
    #[command(subcommand)]
    Machine(machine_profiles::MachineCommand),
}

/// `autopen style …`
#[derive(Debug, Subcommand)]
pub enum StyleCommand {
    /// Print a style's summary: characters, samples, control points and modes, joins,
    /// layout, and where its data came from.
    Show(train::StyleShowArgs),
    /// List the built-in hands: name, writer, where the samples come from, and the credit.
    List,
}

/// Arguments of `autopen render`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// Ink file (autopen-ink JSON).
    pub input: std::path::PathBuf,
    /// Output file; the extension picks the format (.svg, .png, .json).
    #[arg(short, long)]
    pub output: std::path::PathBuf,
    /// Pen width in millimetres.
    #[arg(long, default_value_t = 0.4)]
    pub pen_width: f64,
    /// Resolution of PNG output.
    #[arg(long, default_value_t = 150.0)]
    pub dpi: f64,
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> autopen::Result<()> {
    match cli.command {
        Command::Train(a) => train::run(a),
        Command::Write(a) => write::run(a),
        Command::Batch(a) => batch::run(a),
        Command::Style(StyleCommand::Show(a)) => train::show(a),
        Command::Style(StyleCommand::List) => train::list(),
        Command::Import(a) => import::run(&a),
        Command::Render(a) => {
            let ink = autopen::ink::json::read(&a.input)?;
            let opts = autopen::render::RenderOptions {
                pen_width: a.pen_width,
                dpi: a.dpi,
                ..Default::default()
            };
            autopen::render::save(&ink, &a.output, &opts)
        }
        Command::Sheet(a) => sheet::run(&a),
        Command::Coverage(a) => coverage::run(&a),
        Command::Scan(a) => scan::run(&a),
        Command::Fleet(c) => fleet::run(c),
        Command::Plot(a) => plot::run(a),
        Command::Sim(a) => sim::run(a),
        Command::Ports => machine_cmds::ports(),
        Command::Status(a) => machine_cmds::status(a),
        Command::Pen(a) => machine_cmds::pen(a),
        Command::Jog(a) => machine_cmds::jog(a),
        Command::Home(a) => machine_cmds::home(a),
        Command::Origin(a) => machine_cmds::origin(a),
        Command::Gcode(a) => gcode::run(&a),
        Command::Machine(c) => machine_profiles::run(&c),
    }
}
