//! The `autopen` command line as a library: argument parsing ([`cli::Cli`]) and running a
//! parsed command ([`cli::run`]), with terminal progress bars and prompts. Everything it does
//! goes through the core `autopen` crate (and `autopen-fleet` for `autopen fleet`); this crate
//! adds only what a terminal needs: flags, help texts, progress bars, prompts and the advice
//! that names a flag.

pub mod cli;
