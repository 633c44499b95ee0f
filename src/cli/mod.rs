//! Subcommand implementations. They are thin: parse, call the library, report.

pub mod airframe;
pub mod common;
#[cfg(feature = "lab")]
pub mod demo;
#[cfg(feature = "lab")]
pub mod eval;
pub mod replay;
pub mod run;
#[cfg(feature = "lab")]
pub mod sim;
#[cfg(feature = "lab")]
pub mod sim_mavlink;
