//! `autopen machine list` and `autopen machine show NAME`: the built-in machine profiles
//! (GRBL, Marlin, and the AxiDraw/NextDraw boards driven over EBB).

use autopen::machine::Machine;

/// `autopen machine …`
#[derive(Debug, clap::Subcommand)]
pub enum MachineCommand {
    /// List the built-in profiles: name, how it is driven, work area, description.
    List,
    /// Print a profile (built-in name or TOML file) as TOML.
    Show {
        /// A built-in name or a profile file.
        name: String,
    },
}

/// How a profile's plotter is driven, in a word.
fn driven(m: &Machine) -> &'static str {
    match (&m.ebb, m.dialect) {
        (Some(_), _) => "EBB",
        (None, autopen::machine::Dialect::Grbl) => "GRBL",
        (None, autopen::machine::Dialect::Marlin) => "Marlin",
    }
}

/// Run `autopen machine …`.
pub fn run(c: &MachineCommand) -> autopen::Result<()> {
    match c {
        MachineCommand::List => {
            for name in Machine::builtin_names() {
                let m = Machine::load(name)?;
                println!(
                    "{name:<15} {:<6} {:>4.0} x {:<4.0} mm  {}",
                    driven(&m),
                    m.area.width,
                    m.area.height,
                    m.description
                );
            }
            Ok(())
        }
        MachineCommand::Show { name } => {
            // checked first, so a broken file is an error and not printed as if fine
            let m = Machine::load(name)?;
            match Machine::builtin_text(name) {
                Some(text) => print!("{text}"),
                None => print!("{}", autopen::error::read_text(std::path::Path::new(name))?),
            }
            eprintln!(
                "({} profile {}, driven over {})",
                if Machine::builtin_text(name).is_some() {
                    "built-in"
                } else {
                    "file"
                },
                m.name,
                driven(&m)
            );
            Ok(())
        }
    }
}
