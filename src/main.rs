//! The `autopen` binary: parse the command line, run it, report errors.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = autopen::cli::Cli::parse();
    match autopen::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("autopen: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
