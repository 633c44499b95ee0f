//! What the simulated vehicle reports ([`super::SimVehicle`]'s outbox), as JSON lines in
//! `rotorfdi sim-mavlink`.

use serde::{Deserialize, Serialize};

/// What the simulated vehicle did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum VehicleEvent {
    /// A stream interval was set by `MAV_CMD_SET_MESSAGE_INTERVAL`.
    IntervalSet {
        /// Flight time, seconds.
        flight_time_s: f64,
        /// Message id.
        message_id: u32,
        /// New interval, µs (`None` = stream off).
        interval_us: Option<u64>,
    },
    /// `MAV_CMD_INJECT_FAILURE` stopped motors.
    Injected {
        /// Flight time, seconds.
        flight_time_s: f64,
        /// Vehicle time, seconds.
        vehicle_time_s: f64,
        /// Motors stopped.
        motors: Vec<usize>,
    },
    /// `MAV_CMD_INJECT_FAILURE` with `FAILURE_TYPE_OK` cleared motor failures.
    Cleared {
        /// Flight time, seconds.
        flight_time_s: f64,
        /// Motors repaired.
        motors: Vec<usize>,
    },
    /// A command was refused.
    Refused {
        /// Flight time, seconds.
        flight_time_s: f64,
        /// `MAV_CMD_*`.
        command: String,
        /// `MAV_RESULT_*`.
        result: String,
    },
    /// The fault manager reallocated on `B_f` after a new `FDI_MASK`.
    Reallocated {
        /// Flight time, seconds.
        flight_time_s: f64,
        /// Vehicle time, seconds.
        vehicle_time_s: f64,
        /// The mask received (bit i-1 = motor i).
        mask: u32,
        /// Motors the allocator now avoids.
        motors: Vec<usize>,
    },
    /// Once per second of flight: how well the vehicle tracks its setpoint.
    Status {
        /// Flight time, seconds.
        flight_time_s: f64,
        /// Largest angle between attitude setpoint and estimate over the last second, degrees.
        max_attitude_error_deg: f64,
        /// Motors with an active injected failure.
        failed_motors: Vec<usize>,
        /// Motors the allocator avoids.
        reallocated_motors: Vec<usize>,
    },
    /// The scenario's duration has been flown.
    Finished {
        /// Flight time, seconds.
        flight_time_s: f64,
    },
}
