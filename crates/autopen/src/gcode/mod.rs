//! G-code: turning ink on a page into a plotter program ([`emit`](mod@emit)), with arc fitting
//! ([`arc`]), after fairing for speed ([`fair`], the default) or constrained smoothing
//! ([`smooth`]). The parser the simulator uses lives
//! beside them ([`parse`], device side), with the checks a file passes before it is
//! plotted ([`check`]).

pub mod arc;
pub mod check;
pub mod emit;
pub mod fair;
pub mod parse;
pub mod smooth;

pub use emit::{EmitOptions, Program, Stats, emit};
