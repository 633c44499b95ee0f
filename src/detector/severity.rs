//! How much thrust a flagged rotor has left, from the motor commands and the airframe's `B`.
//!
//! The flight controller does not know a rotor is weak: it keeps asking every rotor for the
//! torque it needs, and whatever torque the weak rotor fails to make shows up as an attitude
//! error that the rate loop answers by asking the other rotors (and the weak one) for more.
//! The torque the commands *ask for* is the torque the weak rotor *does not make* plus the
//! torque that accelerated the body:
//!
//! ```text
//! Σ_j b_j u_j  =  (1 − e_i) · b_i u_i  +  J ω̇      (roll and pitch rows of B, u the thrust shares)
//! ```
//!
//! so the lost share `1 − e_i` is what is left of the commanded torque once `J ω̇` is taken
//! off, projected on the rotor's own column, over `|b_i|² u_i`: a least-squares fit over the
//! last [`SEVERITY_STEPS`] steps. A healthy vehicle asks for some torque too (its centre of
//! gravity is never exactly on the rotors' centre: 3 cm on a 16-rotor asks for as much roll
//! torque as losing a rotor), so the commanded torque of a healthy stretch before the fault
//! ([`BASELINE_S`]) is subtracted first. The yaw row is left out: its reaction-torque
//! coefficient is the least known number of an airframe, and a stopping rotor hands its spin
//! to the body in yaw.
//!
//! # When it is made
//!
//! [`SEVERITY_SETTLE_S`] after the decision, once the rate loop has caught the lost torque and
//! `J ω̇` is small: the estimate then rests on the geometry alone, not on the rotors' absolute
//! thrust, the vehicle's inertia or any controller gain, which is what holds for any multirotor
//! and any autopilot. But a vehicle that acts on the flag at once (its fault manager drops the
//! rotor from the allocation on `FDI_MASK`) stops commanding that rotor, and then nothing says
//! what it still makes. So after a decision the estimator watches the flagged rotor's command:
//! once it falls below [`REALLOCATED_BELOW`] of what it was, the steps before are the last
//! evidence, and the estimate is made from them on the spot. Those steps are the transient, in
//! which the body still accelerates: the `J ω̇` term (the airframe file's inertia, the body
//! rates of the measured attitude) is what makes them usable. On `rotorfdi eval`'s octo-X
//! stops reallocated at the decision, seed 1, 40 % of the estimates were within ±15 points
//! without the term and 88 % with it; half a second after the decision it still helps (stops
//! 88 → 93 %, partial failures 94 → 97 %, open loop), because the loop is rarely settled then.
//! Euler rates standing in for the body rates did as well on the simulator's flights but read
//! a stop on a real quad that tilted far (RflyMAD) as 35 % left; with body rates, 2 %.
//!
//! Commands are thrust shares only through the autopilot's thrust curve: the command `c` of a
//! share `u` solves `u = (1 − e)·c + e·c²` (ArduPilot's `MOT_THST_EXPO`, PX4's
//! `actuator_motors` e = 0), so the estimate needs the vehicle's `e` ([`OutputMap::thrust_expo`]
//! of the airframe file). Without commands there is no estimate.
//!
//! [`OutputMap::thrust_expo`]: rotorfdi_sim::OutputMap::thrust_expo

use rotorfdi_residual::{CommandColumns, ResidualStep};
use rotorfdi_sim::effectiveness::{PITCH, ROLL};
use rotorfdi_sim::{Airframe, Effectiveness};

/// Seconds after the decision the estimate is made, unless the rotor is reallocated away
/// sooner: by then the rate loop has caught most of the lost torque (at the decision itself,
/// 0.1–0.3 s after a stop, it has not: on `rotorfdi eval`'s quad flights, before the `J ω̇`
/// term, 17 % of stops were estimated within ±15 points at the decision, 88 % half a second
/// later).
pub const SEVERITY_SETTLE_S: f64 = 0.5;

/// The autopilot parameters that give the outputs' thrust curve `e`: PX4's `THR_MDL_FAC`,
/// ArduPilot's `MOT_THST_EXPO`. Front ends read them from the vehicle or the log and hand the
/// value to [`crate::Monitor::set_thrust_expo`]; the vehicle's own value beats the airframe
/// file's.
pub const THRUST_CURVE_PARAMETERS: [&str; 2] = ["THR_MDL_FAC", "MOT_THST_EXPO"];

/// The thrust curve among `parameters` (name, value), if one of
/// [`THRUST_CURVE_PARAMETERS`] is there with a value in [0, 1].
pub fn thrust_curve_of<'a>(
    parameters: impl IntoIterator<Item = (&'a String, &'a f64)>,
) -> Option<f64> {
    parameters
        .into_iter()
        .find(|(name, value)| {
            THRUST_CURVE_PARAMETERS.contains(&name.as_str()) && (0.0..=1.0).contains(*value)
        })
        .map(|(_, value)| *value)
}

/// Steps of commands the estimate reads, the newest first: 0.2 s at 50 Hz.
pub const SEVERITY_STEPS: usize = 10;

/// Fewest step-to-step differences with commands an estimate needs.
const MIN_STEPS: usize = 5;

/// The healthy baseline: the commanded torque from `BASELINE_S.0` to `BASELINE_S.1` seconds
/// before the first evidence of the fault. The first confident region vote comes 0.05–0.1 s
/// after a stop but up to 2 s into a ramp, so the baseline reaches back past that (on
/// `rotorfdi eval`'s octo-X partial failures, seed 0: 82.5 % within ±15 points with the
/// second before the evidence, 95.5 % with this).
pub const BASELINE_S: (f64, f64) = (4.0, 2.5);

/// Seconds of commanded torque kept for the baseline.
const HISTORY_S: f64 = 6.0;

/// A flagged rotor commanded below this share of what it was commanded before the decision
/// has been reallocated away by the autopilot (a failed rotor still in the allocation is asked
/// for *more* thrust, never for a fifth of it).
pub const REALLOCATED_BELOW: f64 = 0.2;

/// One step the fit reads.
#[derive(Debug, Clone, Copy)]
struct Recorded {
    time_s: f64,
    commands: CommandColumns,
    /// Measured roll and pitch rates, rad/s.
    rates: [f64; 2],
}

/// The measured roll and pitch body rates of `step`, rad/s ([`super::balance::body_rates`]:
/// Euler rates turned into body rates, which matters once a vehicle that lost a rotor tilts far).
fn body_rates(step: &ResidualStep) -> [f64; 2] {
    let [p, q, _] = super::balance::body_rates(step);
    [p, q]
}

/// The flagged rotor whose commands are watched for the autopilot's reallocation.
#[derive(Debug, Clone, Copy)]
struct Watch {
    /// 0-based.
    rotor: usize,
    /// Its mean thrust share over the steps before the decision.
    reference: f64,
    /// It was commanded below [`REALLOCATED_BELOW`] of `reference`: the recent steps stay
    /// those before.
    reallocated: bool,
}

/// The newest `capacity` items, the oldest overwritten: storage allocated once.
#[derive(Debug, Clone)]
struct Recent<T> {
    slots: Vec<T>,
    /// Next slot to write.
    head: usize,
    /// Valid entries, newest back from `head`.
    len: usize,
}

impl<T: Copy> Recent<T> {
    fn new(capacity: usize, filler: T) -> Recent<T> {
        Recent {
            slots: vec![filler; capacity.max(1)],
            head: 0,
            len: 0,
        }
    }

    fn push(&mut self, item: T) {
        let capacity = self.slots.len();
        self.slots[self.head] = item;
        self.head = (self.head + 1) % capacity;
        self.len = (self.len + 1).min(capacity);
    }

    fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    fn newest_first(&self) -> impl Iterator<Item = &T> {
        let capacity = self.slots.len();
        (0..self.len).map(move |k| &self.slots[(self.head + capacity - 1 - k) % capacity])
    }
}

/// The last [`SEVERITY_STEPS`] steps' commands and rates, and what turns them into a
/// remaining effectiveness. Sized once from the airframe; [`SeverityEstimator::observe`],
/// [`SeverityEstimator::watch`] and [`SeverityEstimator::estimate`] never allocate.
#[derive(Debug, Clone)]
pub struct SeverityEstimator {
    /// Roll and pitch torque of each rotor at full thrust share (N·m), rotor 1 first.
    arms: Vec<[f64; 2]>,
    /// Roll and pitch moments of inertia, kg·m².
    inertia: [f64; 2],
    thrust_expo: f64,
    /// The last [`SEVERITY_STEPS`] + 1 steps (one more for the rates' differences).
    recent: Recent<Recorded>,
    /// (step time, commanded roll and pitch torque per unit thrust share) of the last
    /// [`HISTORY_S`].
    history: Recent<(f64, [f64; 2])>,
    watch: Option<Watch>,
}

impl SeverityEstimator {
    /// An estimator for the rotors of `airframe` at `rate_hz` steps per second, whose
    /// commands follow the thrust curve `thrust_expo`.
    pub fn new(airframe: &Airframe, rate_hz: f64, thrust_expo: f64) -> SeverityEstimator {
        let b = Effectiveness::from_airframe(airframe);
        let arms = (0..b.rotor_count())
            .map(|i| {
                let column = b.column(i);
                [column[ROLL], column[PITCH]]
            })
            .collect();
        let history_steps = (HISTORY_S * rate_hz).ceil().max(1.0) as usize;
        let filler = Recorded {
            time_s: f64::NAN,
            commands: CommandColumns::NONE,
            rates: [0.0; 2],
        };
        SeverityEstimator {
            arms,
            inertia: [airframe.inertia_kg_m2[0], airframe.inertia_kg_m2[1]],
            thrust_expo: thrust_expo.clamp(0.0, 1.0),
            recent: Recent::new(SEVERITY_STEPS + 1, filler),
            history: Recent::new(history_steps, (f64::NAN, [0.0; 2])),
            watch: None,
        }
    }

    /// The thrust curve of the vehicle's commands.
    pub fn set_thrust_expo(&mut self, thrust_expo: f64) {
        self.thrust_expo = thrust_expo.clamp(0.0, 1.0);
    }

    /// Takes one step; a step without commands for every rotor empties the history, so no
    /// estimate mixes a gap into its fit.
    pub fn observe(&mut self, step: &ResidualStep) {
        if !step.commands.covers(self.arms.len()) {
            self.reset();
            return;
        }
        let (torque, own) = self.torque(&step.commands, self.watch.map(|w| w.rotor));
        self.history.push((step.time_s, torque));
        if let Some(watch) = self.watch.as_mut()
            && (watch.reallocated || own < REALLOCATED_BELOW * watch.reference)
        {
            // The autopilot stopped asking the rotor for thrust: the steps before are the
            // last that say what it still makes.
            watch.reallocated = true;
            return;
        }
        self.recent.push(Recorded {
            time_s: step.time_s,
            commands: step.commands,
            rates: body_rates(step),
        });
    }

    /// Watches `motor` (1-based, just flagged) for the autopilot's reallocation: once it is
    /// commanded almost nothing, the recent steps stay those before
    /// ([`SeverityEstimator::reallocated`]) until [`SeverityEstimator::unwatch`].
    pub fn watch(&mut self, motor: usize) {
        let Some(rotor) = motor.checked_sub(1).filter(|&i| i < self.arms.len()) else {
            return;
        };
        let (mut sum, mut count) = (0.0, 0usize);
        for step in self.recent.newest_first() {
            sum += self.torque(&step.commands, Some(rotor)).1;
            count += 1;
        }
        self.watch = (count > 0 && sum > 0.0).then(|| Watch {
            rotor,
            reference: sum / count as f64,
            reallocated: false,
        });
    }

    /// Whether the watched rotor has been reallocated away: nothing newer than the recent
    /// steps will say how much thrust it has left.
    pub fn reallocated(&self) -> bool {
        self.watch.is_some_and(|w| w.reallocated)
    }

    /// Stops watching; the recent steps follow the commands again.
    pub fn unwatch(&mut self) {
        self.watch = None;
    }

    /// Forgets the history.
    pub fn reset(&mut self) {
        self.recent.clear();
        self.history.clear();
        self.watch = None;
    }

    /// The commanded roll and pitch torque of one step per unit thrust share, and the thrust
    /// share of rotor `own` (0-based).
    fn torque(&self, columns: &CommandColumns, own: Option<usize>) -> ([f64; 2], f64) {
        let mean = f64::from(columns.mean);
        let mut torque = [0.0f64; 2];
        let mut own_share = 0.0;
        for (j, arm) in self.arms.iter().enumerate() {
            let u = self.thrust_share(mean * (1.0 + f64::from(columns.spread[j])));
            torque[0] += arm[0] * u;
            torque[1] += arm[1] * u;
            if Some(j) == own {
                own_share = u;
            }
        }
        (torque, own_share)
    }

    /// The mean commanded torque of the steps from `from_s` to `to_s`, if any.
    fn baseline(&self, from_s: f64, to_s: f64) -> Option<[f64; 2]> {
        let (mut sum, mut count) = ([0.0f64; 2], 0usize);
        for &(time_s, torque) in self.history.newest_first() {
            if (from_s..=to_s).contains(&time_s) {
                sum[0] += torque[0];
                sum[1] += torque[1];
                count += 1;
            }
        }
        // At least half the span's steps: a baseline from a few steps after a gap is noise.
        let expected = (to_s - from_s) * self.history.slots.len() as f64 / HISTORY_S;
        (count > 0 && count as f64 >= 0.5 * expected)
            .then(|| [sum[0] / count as f64, sum[1] / count as f64])
    }

    fn thrust_share(&self, command: f64) -> f64 {
        rotorfdi_residual::torque::thrust_share(command.max(0.0), self.thrust_expo)
    }

    /// The remaining effectiveness (0 = no thrust, 1 = healthy) of `motor` (1-based) from the
    /// history, clamped to [0, 1], for a fault whose first evidence came at
    /// `first_evidence_s`; `None` without enough steps with commands (now, and over the
    /// healthy baseline before the evidence) or for a rotor with no roll or pitch arm.
    pub fn estimate(&self, motor: usize, first_evidence_s: f64) -> Option<f32> {
        let i = motor.checked_sub(1)?;
        let arm = *self.arms.get(i)?;
        let arm_sq = arm[0] * arm[0] + arm[1] * arm[1];
        if self.recent.len <= MIN_STEPS || arm_sq < 1e-9 {
            return None;
        }
        let base = self.baseline(
            first_evidence_s - BASELINE_S.0,
            first_evidence_s - BASELINE_S.1,
        )?;
        let (mut projected, mut norm) = (0.0, 0.0);
        // Each step with the one before it, for the rates' difference.
        let pairs = self
            .recent
            .newest_first()
            .zip(self.recent.newest_first().skip(1));
        for (step, older) in pairs {
            let dt = step.time_s - older.time_s;
            if dt <= 0.0 {
                continue;
            }
            let (torque, own) = self.torque(&step.commands, Some(i));
            // What the commands asked beyond the healthy baseline and beyond what turned the
            // body: the torque the rotor did not make.
            let lost = [0, 1].map(|axis| {
                let angular_acceleration = (step.rates[axis] - older.rates[axis]) / dt;
                torque[axis] - base[axis] - self.inertia[axis] * angular_acceleration
            });
            projected += (arm[0] * lost[0] + arm[1] * lost[1]) * own;
            norm += arm_sq * own * own;
        }
        if norm <= 0.0 || !projected.is_finite() {
            return None;
        }
        let lost = projected / norm;
        Some((1.0 - lost).clamp(0.0, 1.0) as f32)
    }
}
