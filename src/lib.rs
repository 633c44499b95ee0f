//! rotorfdi: actuator fault detection and isolation for highly redundant multirotors.
//!
//! When a motor, ESC or propeller of an 8–16 rotor vehicle dies, the aircraft stays flyable
//! only if its controller learns which rotor is gone and reallocates thrust to the others.
//! rotorfdi tells it from the attitude and the attitude setpoint alone: the residual between
//! them (computed by `rotorfdi-residual` on a 50 Hz grid) feeds a region classifier LSTM, and
//! the region it names selects a fault-locator LSTM (`rotorfdi-lstm`) that names the motor.
//!
//! This library is the I/O-free core: [`detector`] holds the cascade ([`Detector`]) and the
//! one entry point every front end uses ([`Monitor`]: samples in, events out, on the samples'
//! own clock). The `rotorfdi` binary wraps it: the live MAVLink daemon, log replay, the
//! simulator front end and the evaluation all drive the same `Monitor`, so a decision seen in
//! replay is the decision the daemon would have made.
#![forbid(unsafe_code)]

pub mod autopilot_checks;
pub mod baseline;
pub mod detector;
#[cfg(feature = "lab")]
pub mod eval;
pub mod feed;
pub mod link;
pub mod replay;
pub use detector::{
    Detector, DetectorConfig, DetectorError, FaultDecision, FaultFlags, InputSet, Monitor,
    MonitorEvent,
};
