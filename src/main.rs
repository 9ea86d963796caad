//! The `autopen` binary: parse the command line, run it, report errors.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = autopen_cli::cli::Cli::parse();
    match autopen_cli::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("autopen: {e}");
            if let Some(help) = autopen_cli::cli::help::help(&e) {
                eprintln!("  help: {help}");
            }
            std::process::ExitCode::FAILURE
        }
    }
}
