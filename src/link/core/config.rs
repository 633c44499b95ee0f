//! What the daemon can be configured with, and what it refuses.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// `MAV_COMP_ID_ONBOARD_COMPUTER`: the component id a companion computer uses.
pub const DEFAULT_COMPONENT_ID: u8 = 191;

/// Timing and identity of the daemon. Every time is wall-clock seconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DaemonConfig {
    /// Take the vehicle with this system id (default: the first autopilot heard).
    pub vehicle_system_id: Option<u8>,
    /// Send as this system id (default: the vehicle's, as a component of the vehicle does;
    /// 1 until the vehicle is known).
    pub own_system_id: Option<u8>,
    /// Send as this component id (default 191, `MAV_COMP_ID_ONBOARD_COMPUTER`).
    pub component_id: u8,
    /// A stream that has not arrived for this long is stale (default 0.2 s).
    pub stale_after_s: f64,
    /// Rates below this fraction of the model grid rate are too low (default 0.8: 40 Hz for
    /// 50 Hz models).
    pub min_rate_fraction: f64,
    /// Window over which arrival rates are measured (default 2 s).
    pub rate_window_s: f64,
    /// While rates are low, request the intervals again this often (default 5 s).
    pub rerequest_every_s: f64,
    /// Own heartbeat period (default 1 s).
    pub heartbeat_every_s: f64,
    /// `FDI_MASK` period when unchanged (default 1 s).
    pub mask_every_s: f64,
    /// The vehicle clock going back by more than this is a reboot (default 3 s).
    pub reboot_threshold_s: f64,
    /// Rearm the detector this many vehicle seconds after each decision, to watch the
    /// reallocated vehicle for a second failure (flags kept; see [`crate::Monitor::rearm`]).
    /// Default: off. The shipped models were trained on healthy vehicles only: on
    /// `rotorfdi eval --second-failure-flights` they name 57 % of second failures (octo-X),
    /// with false second flags (docs/partial-failures.md).
    pub rearm_after_s: Option<f64>,
}

impl Default for DaemonConfig {
    fn default() -> Self {
        DaemonConfig {
            vehicle_system_id: None,
            own_system_id: None,
            component_id: DEFAULT_COMPONENT_ID,
            stale_after_s: 0.2,
            min_rate_fraction: 0.8,
            rate_window_s: 2.0,
            rerequest_every_s: 5.0,
            heartbeat_every_s: 1.0,
            mask_every_s: 1.0,
            reboot_threshold_s: 3.0,
            rearm_after_s: None,
        }
    }
}

/// A configuration or detector the daemon cannot run with.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DaemonError {
    /// A period, limit or fraction that is not finite and positive.
    #[error("daemon setting {field} must be finite and > 0 (got {value})")]
    InvalidSetting {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// `NAMED_VALUE_INT` carries 32 bits: one per rotor.
    #[error("FDI_MASK has {bits} bits but the airframe has {rotor_count} rotors")]
    TooManyRotors {
        /// Rotors of the airframe.
        rotor_count: usize,
        /// Bits available.
        bits: u32,
    },
}

pub(super) fn positive(field: &'static str, value: f64) -> Result<(), DaemonError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(DaemonError::InvalidSetting { field, value })
    }
}
