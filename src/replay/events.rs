//! What a replay reports, in the daemon's event shape.

use serde::{Deserialize, Serialize};

use crate::MonitorEvent;
use crate::detector::DecisionBasis;

/// One detector event of a replay, serialised with an `"event"` tag exactly like the daemon's
/// [`crate::link::DaemonEvent`] variants of the same name and fields, minus `wall_time_s`: a
/// replay has no wall clock worth reporting, every time here is the log's vehicle clock in
/// seconds. A consumer of the daemon's JSON lines therefore reads a replay's too.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum ReplayEvent {
    /// Residual windows are full: the detector is watching.
    Ready {
        /// Vehicle time of the step that filled them.
        vehicle_time_s: f64,
    },
    /// The model set that decides changed (the motor commands started or stopped).
    InputsChanged {
        /// Vehicle time of the first step the set decides.
        vehicle_time_s: f64,
        /// `attitude` or `commands`.
        inputs: crate::InputSet,
    },
    /// A region was confirmed; its locator runs.
    RegionConfirmed {
        /// Region number.
        region: usize,
        /// Vehicle time of the first vote.
        first_evidence_time_s: f64,
        /// Vehicle time of the confirming vote.
        vehicle_time_s: f64,
    },
    /// A confirmed region was let go without a flag: its locator named no motor in time.
    RegionReleased {
        /// Region number.
        region: usize,
        /// Vehicle time of the locator run that gave up.
        vehicle_time_s: f64,
    },
    /// A motor was decided failed (once; the detector then latches).
    FaultDetected {
        /// Region number.
        region: usize,
        /// Region name.
        region_name: String,
        /// Failed motor, 1-based.
        motor: usize,
        /// Mask bits (bit i-1 = motor i), as the daemon sends in `FDI_MASK`.
        mask: u64,
        /// Which rule decided.
        basis: DecisionBasis,
        /// Region probabilities of the confirming run, in the model's class order.
        region_probabilities: Vec<f32>,
        /// Locator probabilities the decision rests on.
        locator_probabilities: Vec<f32>,
        /// Vehicle time of the first evidence.
        first_evidence_time_s: f64,
        /// Vehicle time of the region confirmation.
        region_confirmed_time_s: f64,
        /// Vehicle time of the decision.
        decision_time_s: f64,
    },
    /// How much thrust the flagged motor has left, half a second after the decision (only
    /// with motor commands in the log).
    SeverityEstimated {
        /// The flagged motor, 1-based.
        motor: usize,
        /// Estimated remaining effectiveness, 0 (stopped) to 1 (healthy).
        remaining: f32,
        /// Whether it still makes a useful share of its thrust (≥ 15 %).
        degraded: bool,
        /// `motor 5 degraded, 40 % left`.
        text: String,
        /// Vehicle time of the decision.
        decision_time_s: f64,
        /// Vehicle time of the estimate.
        vehicle_time_s: f64,
    },
    /// The residual windows were restarted (a gap, clock jump or bad sample in the log).
    Reset {
        /// Vehicle time at which the pipeline ended the segment (the daemon's event has no
        /// vehicle time: there the wall clock says when).
        vehicle_time_s: f64,
        /// The pipeline's reason, formatted as the daemon formats it.
        reason: String,
        /// Always false in a replay: only a reboot seen live clears the flags.
        flags_cleared: bool,
    },
}

impl ReplayEvent {
    /// The event for a monitor event; residual steps are not events.
    pub fn from_monitor(event: &MonitorEvent) -> Option<ReplayEvent> {
        Some(match event {
            MonitorEvent::Step(_) => return None,
            MonitorEvent::SegmentReset { time_s, reason } => ReplayEvent::Reset {
                vehicle_time_s: *time_s,
                reason: format!("{reason:?}"),
                flags_cleared: false,
            },
            MonitorEvent::Ready { time_s } => ReplayEvent::Ready {
                vehicle_time_s: *time_s,
            },
            MonitorEvent::InputsChanged { time_s, inputs } => ReplayEvent::InputsChanged {
                vehicle_time_s: *time_s,
                inputs: *inputs,
            },
            MonitorEvent::RegionConfirmed {
                region,
                first_evidence_time_s,
                time_s,
            } => ReplayEvent::RegionConfirmed {
                region: *region,
                first_evidence_time_s: *first_evidence_time_s,
                vehicle_time_s: *time_s,
            },
            MonitorEvent::RegionReleased { region, time_s } => ReplayEvent::RegionReleased {
                region: *region,
                vehicle_time_s: *time_s,
            },
            MonitorEvent::FaultDetected(d) => ReplayEvent::FaultDetected {
                region: d.region,
                region_name: d.region_name.clone(),
                motor: d.motor,
                mask: d.mask.mask_bits(),
                basis: d.basis,
                region_probabilities: d.region_probabilities.clone(),
                locator_probabilities: d.locator_probabilities.clone(),
                first_evidence_time_s: d.first_evidence_time_s,
                region_confirmed_time_s: d.region_confirmed_time_s,
                decision_time_s: d.decision_time_s,
            },
            MonitorEvent::SeverityEstimated(e) => ReplayEvent::SeverityEstimated {
                motor: e.motor,
                remaining: e.remaining,
                degraded: e.is_degraded(),
                text: e.describe(),
                decision_time_s: e.decision_time_s,
                vehicle_time_s: e.time_s,
            },
        })
    }

    /// The vehicle time the event happened at.
    pub fn vehicle_time_s(&self) -> f64 {
        match self {
            ReplayEvent::Ready { vehicle_time_s }
            | ReplayEvent::InputsChanged { vehicle_time_s, .. }
            | ReplayEvent::RegionConfirmed { vehicle_time_s, .. }
            | ReplayEvent::RegionReleased { vehicle_time_s, .. }
            | ReplayEvent::SeverityEstimated { vehicle_time_s, .. }
            | ReplayEvent::Reset { vehicle_time_s, .. } => *vehicle_time_s,
            ReplayEvent::FaultDetected {
                decision_time_s, ..
            } => *decision_time_s,
        }
    }

    /// The `"event"` tag, e.g. `fault_detected`.
    pub fn kind(&self) -> &'static str {
        match self {
            ReplayEvent::Ready { .. } => "ready",
            ReplayEvent::InputsChanged { .. } => "inputs_changed",
            ReplayEvent::RegionConfirmed { .. } => "region_confirmed",
            ReplayEvent::RegionReleased { .. } => "region_released",
            ReplayEvent::FaultDetected { .. } => "fault_detected",
            ReplayEvent::SeverityEstimated { .. } => "severity_estimated",
            ReplayEvent::Reset { .. } => "reset",
        }
    }
}
