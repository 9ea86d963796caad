//! Learning from paper: the printable sample sheet ([`layout`], [`sheet`]), the letter-pair
//! coverage that chooses its texts ([`pairs`]), and reading filled-in scans back into
//! [`crate::ink::Ink`].

pub mod layout;
pub mod pairs;
pub mod sheet;
