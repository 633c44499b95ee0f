//! Rigid-body multirotor simulator for training and testing actuator fault detection.
//!
//! # Why a simulator of our own
//! The detector learns what a rotor failure does to the attitude residual (setpoint − measured)
//! of a vehicle under closed-loop control. To learn that robustly it needs many thousands of
//! flights across vehicles, controllers, winds and sensors, each reproducible from a seed; and
//! the tests need to fly a failure and check the physics. This crate is that simulator, small
//! enough to read in an afternoon and fast enough (over 1000× real time at 1 kHz physics on one
//! core) to generate a training set in minutes.
//!
//! # Layers, as in PX4's control allocator
//! - [`airframe`]: the vehicle as data (TOML in `sim/airframes/`). Nothing else in the code
//!   assumes a rotor count.
//! - [`import`]: airframes from the autopilot's own parameters (PX4 `CA_ROTOR*`, ArduPilot
//!   `FRAME_CLASS`/`FRAME_TYPE` motor tables), and the check that a vehicle is the airframe a
//!   set of weights was trained for. The shipped files other than the reference are numbered
//!   as ArduPilot's tables number them, and a test imports each from its table.
//! - [`outputs`]: which autopilot output drives which rotor (an airframe's optional
//!   `[outputs]` table: channel per motor, PWM range), so motor commands read from a log or a
//!   link reach the right rotor.
//! - [`effectiveness`]: what the actuators can do: the 4×N matrix `B` (thrust, roll, pitch, yaw
//!   per unit normalized thrust), the faulted `B_f = B·diag(¬f)`, and the regional partition
//!   derived from the signs of `B`'s roll and pitch columns.
//! - [`allocation`]: the algorithm: pseudo-inverse plus PX4-style sequential desaturation that
//!   keeps roll/pitch before yaw and thrust; reallocation on `B_f` when told of a failure.
//!   [`px4_mix`] is PX4's normalised form of the same pseudo-inverse: what turns the torque and
//!   thrust setpoints a PX4 log carries into motor commands, and our demand into those setpoints.
//! - [`dynamics`], [`control`], [`control_ardupilot`], [`sensors`], [`wind`], [`faults`]: the
//!   6-DOF body with motor lag, coasting and braking rotors, rotor drag and ground effect (RK4 at
//!   1 kHz), the PX4-like cascade (position → velocity → attitude → rate → torque) and an
//!   ArduPilot-like attitude loop beside it, the estimator/gyro model and publication schedule,
//!   turbulence and gusts, and the fault model.
//! - [`physics`]: the structure of the physics as a randomized family (how a rotor stops, the
//!   motors, the coaxial wake, aerodynamics, the controller), drawn per flight and per failure,
//!   and its named members for leave-one-out checks: one simulator's physics is one sample, and a
//!   detector trained on one sample learns its quirks.
//! - [`trim`]: the trimmed hover a flight starts from, integrators included.
//! - [`scenario`], [`mission`], [`randomize`]: flight types and domain-randomization ranges from
//!   `sim/scenarios/`, drawn per flight.
//! - [`flight`] ties them into a [`Simulation`] whose published samples queue in an outbox;
//!   [`log`] writes a flight as MCAP in the PX4 ROS 2 message layouts.
//!
//! # The reference vehicle and its conventions
//! Body frame FRD, world NED, Euler ZYX; roll + is right side down, pitch + is nose up; residual =
//! setpoint − measured. The reference airframe `sim/airframes/hexadecarotor.toml` is the paper's
//! 16-rotor coaxial octocopter: 8 arms `k = 1..8` at azimuth `22.5° + 45°·(k−1)` from +x towards
//! +y (clockwise seen from above), `L = 0.45 m`; top motor `k` at `z = −0.05 m`, bottom motor
//! `k + 8` at `z = +0.05 m` (motor 1 is top front-right, motor 8 top front-left). Top motors on
//! odd arms spin CCW seen from above, even arms CW, each bottom motor opposite to its top one.
//! Thrust `T = k_t·ω²` along body −z; reaction torque `s·c·T` about body +z with `s = +1` for
//! CCW rotors. Nominal: 5.0 kg, inertia diag(0.18, 0.18, 0.32) kg·m², 8 N per top rotor at
//! ω_max = 1100 rad/s, bottom rotors 0.85 of that, `c = 0.015 m`, motor time constant 0.04 s,
//! commands in [0, 1] linear in ω.
//!
//! Its derived regions are the paper's: R1 = {1, 2, 9, 10} front-right, R2 = {3, 4, 11, 12}
//! rear-right, R3 = {5, 6, 13, 14} rear-left, R4 = {7, 8, 15, 16} front-left. A failure pushes
//! the residual the way the lost moment pushed: R1 roll −, pitch +; R2 −, −; R3 +, −; R4 +, +.
//!
//! # Determinism
//! One seed drives every draw through independent ChaCha8 streams (world, sensors, wind,
//! publication, yaw-setpoint steps, the physics family, stop modes, thrust noise); the same seed
//! gives the same flight and the same log bytes, and turning the yaw-setpoint steps or the
//! physics family on leaves every other draw of that seed as it was.
#![forbid(unsafe_code)]

pub mod airframe;
pub mod allocation;
pub mod control;
pub mod control_ardupilot;
pub mod dynamics;
pub mod effectiveness;
pub mod faults;
pub mod flight;
pub mod import;
pub mod log;
pub mod mission;
pub mod outputs;
pub mod physics;
pub mod px4_mix;
pub mod randomize;
pub mod scenario;
pub mod sensors;
pub mod trim;
pub mod wind;

use std::path::{Path, PathBuf};

pub use airframe::{Airframe, Rotor, Spin};
pub use effectiveness::{Effectiveness, Partition, Region, TorqueInputs};
pub use faults::{Fault, FaultKind, PartialFailureFamily};
pub use flight::{Flight, GroundTruth, Published, SimOptions, Simulation};
pub use outputs::OutputMap;
pub use physics::{ControllerKind, PhysicsFamily, PhysicsMember, StopMode};
pub use px4_mix::Px4Mix;
pub use scenario::{Randomization, Range, Scenario};

/// Standard gravity, m/s².
pub const GRAVITY: f64 = 9.80665;

/// Everything that can go wrong setting up a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A file could not be read.
    #[error("cannot read {path}")]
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

/// Reads `path` and parses it with `parse`, naming the file in any error.
fn load_toml_file<T>(
    path: &Path,
    parse: impl FnOnce(&str) -> Result<T, SimError>,
) -> Result<T, SimError> {
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text).map_err(|e| e.in_file(path))
}

/// Deserializes TOML text, keeping the parser's line-and-column message.
fn parse_toml<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, SimError> {
    toml::from_str(text).map_err(|e| SimError::Toml {
        path: None,
        message: e.to_string(),
    })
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
