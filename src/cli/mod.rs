//! Subcommand implementations. They are thin: parse, call the library, report.

pub mod sim;
