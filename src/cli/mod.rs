//! Subcommand implementations. They are thin: parse, call the library, report.

pub mod common;
pub mod demo;
pub mod eval;
pub mod replay;
pub mod run;
pub mod sim;
pub mod sim_mavlink;
