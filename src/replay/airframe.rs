//! Is the log's vehicle the weights' airframe? The log's own parameters and heartbeat against
//! the monitor's airframe ([`rotorfdi_sim::import::check`]), turned into the words a replay
//! summary carries.

use rotorfdi_flightlog::FlightData;
use rotorfdi_sim::import::{Verdict, check, claim};

use crate::Monitor;

/// The outcome for one log.
#[derive(Debug, Clone, PartialEq)]
pub struct AirframeCheck {
    /// The comparison itself.
    pub verdict: Verdict,
    /// One line for the summary: `match: …`, `mismatch: …`, `unknown: …`.
    pub note: String,
    /// A warning for the summary, when the flags rest on an assumption (the log is silent) or
    /// on a forced mismatch.
    pub warning: Option<String>,
}

/// Compares `flight`'s description of its vehicle with `monitor`'s airframe. A monitor built
/// without one (hand-assembled in tests) checks nothing and says so.
pub fn check_flight(monitor: &Monitor, flight: &FlightData) -> AirframeCheck {
    let Some(airframe) = monitor.airframe() else {
        return AirframeCheck {
            verdict: Verdict::Unknown,
            note: "not checked: the detector was built without its airframe".into(),
            warning: None,
        };
    };
    let verdict = check(airframe, &claim(&flight.parameters, flight.vehicle_type));
    let ours = format!("{} ({} rotors)", airframe.name, airframe.rotor_count());
    let (note, warning) = match &verdict {
        Verdict::Match { evidence } => (format!("match: {evidence}"), None),
        Verdict::Mismatch { reason } => (
            format!("mismatch: {reason}"),
            Some(format!(
                "replayed although the log's vehicle is not the weights' airframe \
                 (--force-airframe): {reason}; motor numbers in its flags are {ours}'s"
            )),
        ),
        Verdict::Unknown => (
            format!("unknown: the log does not say which vehicle flew it; taken to be {ours}"),
            Some(format!(
                "the log names no airframe (no CA_ROTOR_COUNT, FRAME_CLASS, MAV_TYPE or \
                 heartbeat): its flags assume the vehicle is {ours}"
            )),
        ),
    };
    AirframeCheck {
        verdict,
        note,
        warning,
    }
}
