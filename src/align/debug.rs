//! Pictures of an alignment for `--debug`: every letter's ink in its own colour, so that a
//! wrong cut shows at a glance.
