//! Subcommand implementations. They are thin: parse, call the library, report.

pub mod common;
pub mod eval;
pub mod sim;
