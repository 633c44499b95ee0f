//! Subcommand implementations. They are thin: parse, call the library, report.

pub mod common;
pub mod eval;
pub mod run;
pub mod sim;
pub mod sim_mavlink;
