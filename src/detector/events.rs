//! What the detector reports: its status, its events and the fault decision.

use serde::{Deserialize, Serialize};

use super::flags::FaultFlags;

/// Where the detector stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum DetectorStatus {
    /// Some window is not full (after start, a segment reset or [`super::Detector::reset`]);
    /// nothing is classified and nothing can be decided.
    NoData,
    /// Every window is full: the cascade is watching (and possibly locating).
    Ready,
    /// A fault was decided; flags stay set and nothing more is decided until
    /// [`super::Detector::reset`].
    Latched,
}

/// Which rule produced a [`FaultDecision`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum DecisionBasis {
    /// The locator named the motor with enough confidence on `locator_consecutive` consecutive
    /// runs.
    ConsecutiveVotes,
    /// The locator named the same motor as its top class with `locator_steady_confidence` on
    /// `locator_steady_consecutive` consecutive runs.
    SteadyVotes,
    /// No motor was confident enough in time: after `locator_max_wait_steps` runs the motor
    /// with the highest mean probability was taken.
    MeanProbability,
    /// The confirmed region has one rotor (a quadrotor's regions, a hexa's rotors on the
    /// y axis): the region model named it, and no locator exists for it.
    OnlyRotorInRegion,
    /// The cascade was silent, and the torque the commands asked beyond what turned the body
    /// pointed at this rotor for long enough ([`super::TorqueBalanceCheck`]).
    TorqueBalance,
}

/// The one decision a detector makes before it latches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultDecision {
    /// Confirmed region number (as in the partition, 1-based).
    pub region: usize,
    /// The region's name in the partition, e.g. "front-right".
    pub region_name: String,
    /// The failed motor, 1-based.
    pub motor: usize,
    /// The flags after the decision: `motor`, and any motor flagged before a rearm
    /// ([`super::Detector::rearm`]).
    pub mask: FaultFlags,
    /// Which rule decided the motor.
    pub basis: DecisionBasis,
    /// Region-model probabilities of the run that confirmed the region, in the model's class
    /// order (see its metadata's `labels`).
    pub region_probabilities: Vec<f32>,
    /// The locator probabilities the decision rests on, in the locator's class order: those of
    /// the last run for [`DecisionBasis::ConsecutiveVotes`] and [`DecisionBasis::SteadyVotes`],
    /// the mean over all runs since the confirmation for [`DecisionBasis::MeanProbability`].
    pub locator_probabilities: Vec<f32>,
    /// Time of the first region vote of the run of votes that confirmed the region.
    pub first_evidence_time_s: f64,
    /// Time of the step whose vote confirmed the region.
    pub region_confirmed_time_s: f64,
    /// Time of the step on which the motor was decided.
    pub decision_time_s: f64,
    /// Locator runs (with finite output) from confirmation to decision, inclusive.
    pub locator_runs: u32,
}

/// How much thrust the flagged rotor has left ([`super::SeverityEstimator`]), estimated
/// [`super::SEVERITY_SETTLE_S`] after the decision, once the controller has caught the lost
/// torque, or as soon as the vehicle stops commanding the rotor (it reallocated on the flag).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SeverityEstimate {
    /// The flagged motor, 1-based.
    pub motor: usize,
    /// Its estimated remaining effectiveness: 0 = no thrust (a stop), 0.4 = 40 % of its
    /// thrust left.
    pub remaining: f32,
    /// Time of the decision it qualifies.
    pub decision_time_s: f64,
    /// Time of the step the estimate was made on.
    pub time_s: f64,
}

impl SeverityEstimate {
    /// Below this share left a rotor counts as stopped ("failed"), above as "degraded".
    pub const STOPPED_BELOW: f32 = 0.15;

    /// Whether the rotor still makes a useful share of its thrust.
    pub fn is_degraded(&self) -> bool {
        self.remaining >= Self::STOPPED_BELOW
    }

    /// `motor 5 degraded, 40 % left` / `motor 5 stopped, 0 % left`: the words of the events.
    pub fn describe(&self) -> String {
        format!(
            "motor {} {}, {:.0} % left",
            self.motor,
            if self.is_degraded() {
                "degraded"
            } else {
                "stopped"
            },
            100.0 * self.remaining
        )
    }
}

/// Something that happened on one [`super::Detector::update`]. All times are step times, on the
/// samples' own clock.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum DetectorEvent {
    /// Every window just became full: classification starts with this step.
    Ready {
        /// Time of the step that filled the last window.
        time_s: f64,
    },
    /// `region_consecutive` consecutive votes for one region: its locator runs from this step.
    RegionConfirmed {
        /// The region number.
        region: usize,
        /// Time of the first vote of the run.
        first_evidence_time_s: f64,
        /// Time of the confirming vote.
        time_s: f64,
    },
    /// The confirmed region's locator named no motor in `locator_max_wait_steps` runs and,
    /// with [`super::LocatorUndecided::Release`], the region was let go: nothing flagged,
    /// region votes start afresh from the next step.
    RegionReleased {
        /// The region number.
        region: usize,
        /// Time of the locator run that gave up.
        time_s: f64,
    },
    /// The motor was decided and the detector latched.
    FaultDetected(FaultDecision),
}

/// Most events one update can produce: the step that fills the windows can, with thresholds
/// of one vote, also confirm a region and decide a motor.
pub const MAX_EVENTS_PER_UPDATE: usize = 3;

/// The events of one [`super::Detector::update`], in the order they happened. A fixed-size
/// inline buffer, so updating never allocates (only building a [`FaultDecision`] does, once).
#[derive(Debug, Clone, PartialEq)]
pub struct DetectorEvents {
    slots: [Option<DetectorEvent>; MAX_EVENTS_PER_UPDATE],
    len: usize,
    next: usize,
}

impl DetectorEvents {
    pub(super) fn new() -> Self {
        DetectorEvents {
            slots: std::array::from_fn(|_| None),
            len: 0,
            next: 0,
        }
    }

    pub(super) fn push(&mut self, event: DetectorEvent) {
        // The state machine emits at most one event of each kind per update, so there is always
        // a slot; were there not, dropping is better than panicking in the control loop.
        if let Some(slot) = self.slots.get_mut(self.len) {
            *slot = Some(event);
            self.len += 1;
        }
    }

    /// Events not yet taken by iteration.
    pub fn remaining(&self) -> usize {
        self.len - self.next
    }

    /// Whether no events remain.
    pub fn is_empty(&self) -> bool {
        self.remaining() == 0
    }
}

impl Iterator for DetectorEvents {
    type Item = DetectorEvent;

    fn next(&mut self) -> Option<DetectorEvent> {
        if self.next >= self.len {
            return None;
        }
        let event = self.slots.get_mut(self.next).and_then(Option::take);
        self.next += 1;
        event
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.remaining(), Some(self.remaining()))
    }
}

impl ExactSizeIterator for DetectorEvents {}

/// Running totals, for diagnostics and evaluation. Kept across [`super::Detector::reset`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DetectorCounters {
    /// Step events received (including those ignored while latched).
    pub steps: u64,
    /// Steps with a non-finite time or feature; each restarted the windows.
    pub invalid_steps: u64,
    /// Segment resets received.
    pub segment_resets: u64,
    /// Region-model runs.
    pub region_runs: u64,
    /// Region-model runs that voted for a region.
    pub region_votes: u64,
    /// Regions confirmed.
    pub region_confirmations: u64,
    /// Locator runs.
    pub locator_runs: u64,
    /// Model runs whose probabilities were not all finite (no evidence either way).
    pub nonfinite_outputs: u64,
    /// Faults decided.
    pub decisions: u64,
    /// Confirmed regions released because their locator named no motor in time
    /// ([`super::LocatorUndecided::Release`]).
    #[serde(default)]
    pub regions_released: u64,
    /// LSTM time steps computed by all models together: the detector's inference cost (a
    /// window run costs its length, a staggered-stream update its live stream count).
    #[serde(default)]
    pub lstm_steps: u64,
    /// Decisions taken back because the torque balance did not bear them out
    /// ([`super::TorqueBalanceConfig::confirm_lost_share`]).
    #[serde(default)]
    pub retracted: u64,
}
