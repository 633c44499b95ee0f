//! A failure the models missed, found from the torque balance once the controller has settled.
//!
//! The LSTM cascade reads windows of a few seconds and features detrended over two, so it sees a
//! failure's *transient*: a rotor that stops during a stick slam, whose transient the manoeuvre
//! hid, is never flagged, although the vehicle flies on without it for as long as the flight
//! lasts. What stays is Newton's: the autopilot does not know the rotor is gone, its rate loops'
//! integrators ask for the lost torque, and the commands keep asking the rotors for more torque
//! than turns the body:
//!
//! ```text
//! α_cmd − ω̇  =  (1 − e_i) · a_i u_i        α_cmd = Σ_j a_j u_j,  a_j = J⁻¹ b_j
//! ```
//!
//! (`u_j` thrust shares through the thrust curve, `b_j` the rotor's torque column of `B`, `e_i`
//! what rotor `i` has left). That holds for any multirotor and any autopilot whose loops have an
//! integral, whatever the fault's transient looked like. A healthy vehicle has an offset of its
//! own (centre of gravity, motors that differ, the thrust curve), so the check learns it while
//! nothing is amiss and tests the difference:
//!
//! 1. each step's `α_cmd − ω̇` (all three axes, body rates from the measured attitude) is
//!    low-passed over [`TorqueBalanceConfig::lowpass_s`];
//! 2. a baseline follows it over [`TorqueBalanceConfig::baseline_s`] while no rotor is
//!    suspected, and stands still while one is;
//! 3. the deviation's roll/pitch part must point along one rotor's column (within
//!    [`TorqueBalanceConfig::max_angle_deg`]) with a lost share in
//!    [`TorqueBalanceConfig::lost_share`]; rotors that share that direction (a coaxial pair)
//!    are told apart by the yaw part's sign, which must be at least
//!    [`TorqueBalanceConfig::min_yaw_ratio`] of what that share of the rotor's reaction torque
//!    would be;
//! 4. the same rotor for [`TorqueBalanceConfig::persist_s`] decides it; with
//!    [`TorqueBalanceConfig::weak_lost_share`] set, a smaller lost share also makes a suspect,
//!    decided only after [`TorqueBalanceConfig::weak_persist_s`] (a rotor left with 50–70 %:
//!    a manoeuvre's deviation of that size does not last 2 s, a derated rotor's does), and
//!    not after a rearm.
//!
//! It is slow by design (seconds): the cascade decides first wherever it can, and this check
//! only speaks where it stayed silent. Flagged rotors are never suspects, and the check starts
//! over (baseline included) on a segment reset and a gap in the commands. A rearm keeps the
//! baseline: a vehicle that reallocated no longer commands the flagged rotor, so its deficit is
//! gone from the commands too, while the vehicle's own offset is still its own (starting over
//! there left the gate silent for the warm-up, when 16 of 19 wrong second decisions came).
//!
//! The same deviation is also a *gate* on the cascade ([`TorqueBalanceCheck::bears_out`]): with
//! [`TorqueBalanceConfig::confirm_lost_share`] set, the monitor holds a cascade decision until
//! the deviation gives the decided rotor that lost share, within
//! [`TorqueBalanceConfig::confirm_max_angle_deg`] of its column and (with
//! [`TorqueBalanceConfig::confirm_yaw`]) with the yaw of its reaction torque's sign, and takes
//! it back after [`TorqueBalanceConfig::confirm_within_s`] if that never comes. What the models
//! mistake for a failure in a manoeuvre unlike their training is rarely a rotor's worth of
//! missing torque, and a coaxial partner named for the failed rotor has the wrong yaw. Measured
//! in `docs/torque-balance.md`: on the 16-rotor's report seed the with-commands set went from
//! 97.46 % and 2 false flags in 10 h to 99.80 % and none.

use rotorfdi_residual::{Feature, ResidualStep};
use rotorfdi_sim::{Airframe, TorqueInputs};
use serde::{Deserialize, Serialize};

use super::flags::FaultFlags;

/// Thresholds of the torque-balance check ([`TorqueBalanceCheck`]); part of a set's
/// `detector.json` as `torque_balance` (absent: the check is off).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TorqueBalanceConfig {
    /// Low-pass time constant of `α_cmd − ω̇`, seconds.
    pub lowpass_s: f64,
    /// Time constant of the healthy baseline, seconds.
    pub baseline_s: f64,
    /// Seconds of steps with commands before the check may suspect a rotor (the baseline's
    /// first estimate).
    pub warm_up_s: f64,
    /// Largest angle between the deviation's roll/pitch part and a rotor's column, degrees.
    pub max_angle_deg: f64,
    /// Lost share of the rotor's torque `1 − e` that counts: (lowest, highest).
    pub lost_share: (f64, f64),
    /// A coaxial pair is told apart by the yaw deviation's sign only if it is at least this
    /// share of the suspected loss's reaction torque.
    pub min_yaw_ratio: f64,
    /// Seconds the same rotor must be suspected on every step to be decided.
    pub persist_s: f64,
    /// A weaker lost share that also makes a suspect (0: none), decided only after
    /// [`TorqueBalanceConfig::weak_persist_s`]: a rotor left with 50–70 % of its thrust, whose
    /// deviation is no larger than what a manoeuvre leaves for a second, but lasts. Not after a
    /// rearm ([`TorqueBalanceCheck::rearm`]).
    pub weak_lost_share: f64,
    /// Seconds a suspect that fell short of [`TorqueBalanceConfig::lost_share`] must last to be
    /// decided.
    pub weak_persist_s: f64,
    /// Lowest mean command (0–1) at which the balance is read: below it the vehicle is on the
    /// ground or idling, and the ground holds what the commands ask.
    pub min_mean_command: f64,
    /// A decision of the cascade stands only once the deviation gives its rotor at least this
    /// lost share along its roll/pitch column (0: every decision stands at once). Until then it
    /// is held, and taken back after [`TorqueBalanceConfig::confirm_within_s`].
    pub confirm_lost_share: f64,
    /// Seconds a held decision waits for the balance to bear it out.
    pub confirm_within_s: f64,
    /// Largest angle between the deviation's roll/pitch part and the decided rotor's column
    /// that bears the decision out, degrees (180: any direction with the lost share).
    pub confirm_max_angle_deg: f64,
    /// A decision is borne out only if the yaw deviation also has the sign of the decided
    /// rotor's reaction torque.
    pub confirm_yaw: bool,
}

impl Default for TorqueBalanceConfig {
    fn default() -> Self {
        TorqueBalanceConfig {
            lowpass_s: 0.5,
            baseline_s: 20.0,
            warm_up_s: 5.0,
            max_angle_deg: 12.0,
            lost_share: (0.4, 1.6),
            min_yaw_ratio: 0.3,
            persist_s: 1.0,
            weak_lost_share: 0.0,
            weak_persist_s: 2.0,
            min_mean_command: 0.15,
            confirm_lost_share: 0.0,
            confirm_within_s: 1.0,
            confirm_max_angle_deg: 180.0,
            confirm_yaw: false,
        }
    }
}

/// What the check decided: the rotor and its lost share when it was decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalanceDecision {
    /// 1-based.
    pub motor: usize,
    /// The step the rotor was first suspected on (the decision's first evidence).
    pub first_evidence_time_s: f64,
    /// Lost share of its torque, 1 − remaining effectiveness.
    pub lost_share: f64,
}

/// The deviation from the baseline read as a loss of one rotor ([`TorqueBalanceCheck::reading`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalanceReading {
    /// Lost share of the rotor's torque along its roll/pitch column.
    pub lost_share: f64,
    /// Cosine of the angle between the roll/pitch deviation and the column.
    pub cos: f64,
    /// The yaw deviation over the reaction torque of that lost share (positive: the sign of a
    /// loss of this rotor).
    pub yaw_ratio: f64,
}

/// The measured body rates (p, q, r), rad/s, of `step`: setpoint minus residual turned from
/// Euler rates into body rates (ZYX).
pub(super) fn body_rates(step: &ResidualStep) -> [f64; 3] {
    let measured =
        |setpoint: Feature, residual: Feature| f64::from(step.get(setpoint) - step.get(residual));
    let roll = measured(Feature::RollSetpoint, Feature::Roll);
    let pitch = measured(Feature::PitchSetpoint, Feature::Pitch);
    let roll_rate = measured(Feature::RollSetpointRate, Feature::RollRate);
    let pitch_rate = measured(Feature::PitchSetpointRate, Feature::PitchRate);
    let yaw_rate = measured(Feature::YawSetpointRate, Feature::YawRate);
    [
        roll_rate - yaw_rate * pitch.sin(),
        pitch_rate * roll.cos() + yaw_rate * roll.sin() * pitch.cos(),
        -pitch_rate * roll.sin() + yaw_rate * roll.cos() * pitch.cos(),
    ]
}

/// The rotor being suspected and since when.
#[derive(Debug, Clone, Copy)]
struct Suspect {
    rotor: usize,
    since_s: f64,
    /// The first step of the newest run of steps with at least the lost share of
    /// [`TorqueBalanceConfig::lost_share`] (a suspect from
    /// [`TorqueBalanceConfig::weak_lost_share`] on may fall short of it).
    strong_since_s: Option<f64>,
}

/// The torque-balance check for one airframe. Sized once; [`TorqueBalanceCheck::observe`]
/// never allocates.
#[derive(Debug, Clone)]
pub struct TorqueBalanceCheck {
    config: TorqueBalanceConfig,
    /// Each rotor's roll, pitch, yaw angular acceleration at full thrust share, rad/s².
    accel: Vec<[f64; 3]>,
    thrust_expo: f64,
    /// Each rotor's low-passed thrust share.
    shares: Vec<f64>,
    /// Low-passed `α_cmd − ω̇`.
    deficit: [f64; 3],
    baseline: [f64; 3],
    /// Previous step's time and body rates.
    previous: Option<(f64, [f64; 3])>,
    /// Seconds of steps read since the start.
    read_s: f64,
    suspect: Option<Suspect>,
    /// [`TorqueBalanceCheck::rearm`] was called since the check last started over.
    rearmed: bool,
}

impl TorqueBalanceCheck {
    /// A check for the rotors of `airframe`, commands following the thrust curve `thrust_expo`.
    pub fn new(airframe: &Airframe, config: TorqueBalanceConfig, thrust_expo: f64) -> Self {
        let accel = TorqueInputs::of(airframe).accel;
        let n = accel.len();
        TorqueBalanceCheck {
            config,
            accel,
            thrust_expo: thrust_expo.clamp(0.0, 1.0),
            shares: vec![0.0; n],
            deficit: [0.0; 3],
            baseline: [0.0; 3],
            previous: None,
            read_s: 0.0,
            suspect: None,
            rearmed: false,
        }
    }

    /// The thresholds.
    pub fn config(&self) -> &TorqueBalanceConfig {
        &self.config
    }

    /// The thrust curve of the vehicle's commands.
    pub fn set_thrust_expo(&mut self, thrust_expo: f64) {
        self.thrust_expo = thrust_expo.clamp(0.0, 1.0);
    }

    /// The detector was rearmed after a decision: forgets the rotor being suspected, keeping
    /// the baseline and filters, and suspects no more weak losses until the check starts over.
    /// A vehicle that reallocated flies its rotors on other shares than the baseline was
    /// learned on, and a third of a rotor's torque for 2 s is what that leaves (on seed 3's
    /// second failures weak suspects after the rearm flagged two flights that were not failing).
    pub fn rearm(&mut self) {
        self.suspect = None;
        self.rearmed = true;
    }

    /// Starts over: baseline, filters and suspect forgotten.
    pub fn reset(&mut self) {
        self.shares.fill(0.0);
        self.deficit = [0.0; 3];
        self.baseline = [0.0; 3];
        self.previous = None;
        self.read_s = 0.0;
        self.suspect = None;
        self.rearmed = false;
    }

    /// Takes one step; returns a decision once a rotor not in `flagged` has been suspected for
    /// [`TorqueBalanceConfig::persist_s`]. A step without commands for every rotor, or on the
    /// ground, starts the check over.
    pub fn observe(
        &mut self,
        step: &ResidualStep,
        flagged: &FaultFlags,
    ) -> Option<BalanceDecision> {
        let n = self.accel.len();
        let mean = f64::from(step.commands.mean);
        if !step.commands.covers(n) || mean < self.config.min_mean_command {
            self.reset();
            return None;
        }
        let rates = body_rates(step);
        let (previous_s, previous_rates) = self.previous.replace((step.time_s, rates))?;
        let dt = step.time_s - previous_s;
        if !(dt > 0.0 && dt < 0.5 && rates.iter().all(|r| r.is_finite())) {
            self.reset();
            return None;
        }
        let k = 1.0 - (-dt / self.config.lowpass_s.max(1e-3)).exp();
        let mut commanded = [0.0f64; 3];
        for (j, (a, share)) in self.accel.iter().zip(self.shares.iter_mut()).enumerate() {
            let command = (mean * (1.0 + f64::from(step.commands.spread[j]))).max(0.0);
            let u = rotorfdi_residual::torque::thrust_share(command, self.thrust_expo);
            for axis in 0..3 {
                commanded[axis] += a[axis] * u;
            }
            *share += k * (u - *share);
        }
        for axis in 0..3 {
            let turned = (rates[axis] - previous_rates[axis]) / dt;
            self.deficit[axis] += k * (commanded[axis] - turned - self.deficit[axis]);
        }
        self.read_s += dt;
        if self.read_s < self.config.warm_up_s {
            // The first estimate of the baseline: the mean so far.
            let w = dt / self.read_s;
            for axis in 0..3 {
                self.baseline[axis] += w * (self.deficit[axis] - self.baseline[axis]);
            }
            return None;
        }
        let suspect = self.suspect_of(flagged);
        match (suspect, self.suspect) {
            (None, _) => {
                self.suspect = None;
                let kb = 1.0 - (-dt / self.config.baseline_s.max(1e-3)).exp();
                for axis in 0..3 {
                    self.baseline[axis] += kb * (self.deficit[axis] - self.baseline[axis]);
                }
                None
            }
            (Some((rotor, lost)), Some(held)) if held.rotor == rotor => {
                let strong = lost >= self.config.lost_share.0;
                let held = Suspect {
                    strong_since_s: strong.then(|| held.strong_since_s.unwrap_or(step.time_s)),
                    ..held
                };
                self.suspect = Some(held);
                let persisted = held
                    .strong_since_s
                    .is_some_and(|since| step.time_s - since >= self.config.persist_s)
                    || step.time_s - held.since_s >= self.config.weak_persist_s;
                persisted.then(|| {
                    self.suspect = None;
                    BalanceDecision {
                        motor: rotor + 1,
                        first_evidence_time_s: held.since_s,
                        lost_share: lost,
                    }
                })
            }
            (Some((rotor, lost)), _) => {
                self.suspect = Some(Suspect {
                    rotor,
                    since_s: step.time_s,
                    strong_since_s: (lost >= self.config.lost_share.0).then_some(step.time_s),
                });
                None
            }
        }
    }

    /// Whether the deviation from the baseline bears out a loss of `motor` (1-based): a lost
    /// share of at least [`TorqueBalanceConfig::confirm_lost_share`] along its roll/pitch
    /// column. `None` while the check has no baseline yet (warming up, or no commands), or for
    /// a rotor without a roll/pitch arm: nothing to say either way.
    pub fn bears_out(&self, motor: usize) -> Option<bool> {
        if self.read_s < self.config.warm_up_s {
            return None;
        }
        let reading = self.reading(motor)?;
        let cos_limit = self.config.confirm_max_angle_deg.to_radians().cos();
        let yaw_agrees = !self.config.confirm_yaw || reading.yaw_ratio > 0.0;
        Some(
            reading.lost_share >= self.config.confirm_lost_share
                && reading.cos >= cos_limit
                && yaw_agrees,
        )
    }

    /// How the deviation from the baseline reads as a loss of `motor` (1-based): for
    /// inspection, and what the gate reads. `None` for a rotor without a roll/pitch arm or
    /// without thrust.
    pub fn reading(&self, motor: usize) -> Option<BalanceReading> {
        let i = motor.checked_sub(1)?;
        let (a, u) = (self.accel.get(i)?, self.shares.get(i)?);
        let column = [a[0] * u, a[1] * u];
        let norm_sq = column[0] * column[0] + column[1] * column[1];
        if norm_sq <= 0.0 {
            return None;
        }
        let d = [0, 1, 2].map(|axis| self.deficit[axis] - self.baseline[axis]);
        let along = d[0] * column[0] + d[1] * column[1];
        let lost_share = along / norm_sq;
        let yaw_expected = a[2] * u * lost_share.abs().max(f64::MIN_POSITIVE);
        Some(BalanceReading {
            lost_share,
            cos: along / (norm_sq.sqrt() * d[0].hypot(d[1])).max(f64::MIN_POSITIVE),
            // A rotor without a reaction torque has no yaw side to agree with.
            yaw_ratio: if yaw_expected != 0.0 {
                d[2] / yaw_expected
            } else {
                0.0
            },
        })
    }

    /// The rotor the deviation from the baseline points at, with its lost share, if one does.
    fn suspect_of(&self, flagged: &FaultFlags) -> Option<(usize, f64)> {
        let d = [0, 1, 2].map(|axis| self.deficit[axis] - self.baseline[axis]);
        let d_norm = d[0].hypot(d[1]);
        if d_norm <= 0.0 {
            return None;
        }
        let cos_limit = self.config.max_angle_deg.to_radians().cos();
        let (lo, hi) = self.config.lost_share;
        let lo = match self.config.weak_lost_share {
            weak if weak > 0.0 && !self.rearmed => weak.min(lo),
            _ => lo,
        };
        // The best-aligned rotor by roll/pitch, then among those sharing its direction the one
        // the yaw deviation's sign agrees with.
        let mut best: Option<(usize, f64, f64)> = None;
        for (i, (a, u)) in self.accel.iter().zip(&self.shares).enumerate() {
            let column = [a[0] * u, a[1] * u];
            let norm = column[0].hypot(column[1]);
            if norm <= 0.0 || flagged.is_failed(i + 1) {
                continue;
            }
            let cos = (d[0] * column[0] + d[1] * column[1]) / (d_norm * norm);
            let lost = (d[0] * column[0] + d[1] * column[1]) / (norm * norm);
            if cos < cos_limit || !(lo..=hi).contains(&lost) {
                continue;
            }
            let yaw_expected = a[2] * u * lost;
            let yaw_agrees = d[2] * yaw_expected > 0.0
                && d[2].abs() >= self.config.min_yaw_ratio * yaw_expected.abs();
            // Score: alignment first; a rotor whose partner shares its direction wins only with
            // the yaw on its side.
            let score = cos + if yaw_agrees { 1.0 } else { 0.0 };
            if best.is_none_or(|(_, s, _)| score > s) {
                best = Some((i, score, lost));
            }
        }
        let (rotor, score, lost) = best?;
        // A rotor whose direction another rotor shares needs the yaw on its side, flagged or
        // not: a flagged top rotor's loss says nothing for its bottom partner.
        let shared = self.shares_direction(rotor);
        (!shared || score > 1.0).then_some((rotor, lost))
    }

    /// Whether another rotor's roll/pitch column points the same way as `rotor`'s.
    fn shares_direction(&self, rotor: usize) -> bool {
        let a = self.accel[rotor];
        let norm = a[0].hypot(a[1]);
        self.accel.iter().enumerate().any(|(j, b)| {
            j != rotor && (a[0] * b[0] + a[1] * b[1]) > 0.9998 * norm * b[0].hypot(b[1])
        })
    }
}
