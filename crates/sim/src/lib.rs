//! Rigid-body multirotor simulator for training and testing actuator fault detection.
//!
//! placeholder essay (rewritten below once the crate settles)
#![forbid(unsafe_code)]

pub mod airframe;
pub mod allocation;
pub mod control;
pub mod dynamics;
pub mod effectiveness;
pub mod faults;
pub mod flight;
pub mod mission;
pub mod randomize;
pub mod scenario;
pub mod sensors;
pub mod wind;

use std::path::{Path, PathBuf};

pub use airframe::{Airframe, Rotor, Spin};
pub use effectiveness::{Effectiveness, Partition, Region};
pub use faults::{Fault, FaultKind};
pub use flight::{Flight, GroundTruth, Published, SimOptions, Simulation};
pub use scenario::{Randomization, Range, Scenario};

/// Standard gravity, m/s².
pub const GRAVITY: f64 = 9.80665;

/// Everything that can go wrong setting up a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// TOML that does not parse or does not match the schema.
    #[error("{}: {message}", path.as_ref().map_or("<input>".to_string(), |p| p.display().to_string()))]
    Toml {
        /// The file, when known.
        path: Option<PathBuf>,
        /// The parser's message (with line and column).
        message: String,
    },
    /// Values that parse but make no sense.
    #[error("{0}")]
    Invalid(String),
    /// A flight log could not be written.
    #[error("writing flight log: {0}")]
    Log(String),
}

impl SimError {
    /// Attaches the file name to an error from parsing that file's text.
    pub fn in_file(self, path: &Path) -> Self {
        match self {
            SimError::Toml { message, .. } => SimError::Toml {
                path: Some(path.to_path_buf()),
                message,
            },
            SimError::Invalid(m) => SimError::Invalid(format!("{}: {m}", path.display())),
            other => other,
        }
    }
}
