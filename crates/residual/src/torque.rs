//! The torque mismatch: how much of the angular acceleration the motor commands asked for the
//! vehicle did not get.
//!
//! # Why
//!
//! A manoeuvre moves the attitude residual and the commands together, so both the attitude
//! columns and the command spreads rise in a stick slam or an aggressive step as they do after
//! a failure: a model has to learn every controller's shape of both to tell them apart. Newton
//! does not care about the controller. With the airframe's geometry and inertia, the commands
//! say which angular acceleration the rotors should produce, `α_cmd = J⁻¹·B·u(c)`; the gyro says
//! which one the vehicle had, `ω̇`. On a healthy vehicle the two agree up to model error (a
//! slowly changing bias: CG offset, thrust curve, rotor drag), whatever it is asked to do. When
//! a rotor stops, `ω̇ − α_cmd` is the torque that rotor no longer makes: in roll and pitch it
//! points at the rotor's arm, and in yaw its sign is the rotor's spin, which is exactly what
//! tells a rotor from its coaxial partner. On the physics family's flights the direction of the
//! roll/pitch mismatch over the first 0.2 s names the failed rotor's side in 26 of 30 stick-slam
//! flights and 30 of 30 on every other scenario (throwaway program:
//! `crates/train/examples/scratch_pair.rs` of the commit that added this module).
//!
//! # What is computed, per grid step with commands
//!
//! - `u(c) = (1 − e)·c + e·c²`, each command through the airframe's thrust curve `e`;
//! - `α_cmd = Σ_i a_i·u_i`, `a_i` rotor i's angular acceleration per unit thrust share
//!   ([`TorqueModel::new`]), then a first-order lag by the motors' time constant (the rotors
//!   reach a new command that much later);
//! - `d = (ω_k − ω_{k−1})/Δt − α_cmd`, body rates from the measured Euler angles and rates,
//!   low-passed over [`MISMATCH_TAU_S`] against gyro noise;
//! - the column is that minus its own average over [`crate::commands::COMMAND_CHANGE_TAU_S`],
//!   so the bias of a vehicle the model does not describe exactly drops out, as in
//!   `command_change_N`.
//!
//! # The torque innovation: the same question asked of this vehicle's own law
//!
//! On healthy stick slams and attitude steps of the physics family the mismatch is as large as
//! a lost rotor's torque (its 99th percentile 6–16 rad/s², `docs/commands.md`). A least-squares
//! fit of the gyro's angular acceleration on the airframe's `α_cmd` over such flights says
//! why: the vehicle gets 0.5–0.9 of it, and later than one motor time constant (the gyro's
//! filtering, spin-up against spin-down, the command's curve, the bottom rotors' wake), and
//! none of that is the same on two vehicles. So each axis also keeps a fit, learned during the
//! flight, of `ω̇` on the last [`INNOVATION_TAPS`] steps of `α_cmd` and a bias (the fit of
//! [`crate::tracking`], `src/fit.rs`), that starts at the airframe's model (a first-order lag
//! by the motor time constant) and is pulled back to it by a ridge where the flight has not
//! shown otherwise. The column is `ω̇` minus the fit's prediction before the step is folded
//! in, low-passed over [`MISMATCH_TAU_S`]. On fault-free flights of the physics family its 99th
//! percentile is about half the mismatch's in every scenario (stick slams 10.9 → 5.2 rad/s² in
//! roll/pitch, 2.3 → 1.0 in yaw); a lost rotor's first 0.3 s peak at a median of 2.3–6.9.
//!
//! The gyroscopic term `ω × Jω` is left out: at the body rates of attitude flight it is two
//! orders below one rotor's torque. A step without commands, or with commands for a different
//! rotor count, restarts the filters (its columns are 0); the fits are kept until the pipeline
//! is reset for another flight.

use crate::commands::{COMMAND_CHANGE_TAU_S, MAX_COMMANDS};
use crate::fit::OnlineFit;

/// Low-pass time constant of the mismatch against gyro noise, seconds: shorter than a failure's
/// onset, long enough to average five 50 Hz differences.
pub const MISMATCH_TAU_S: f64 = 0.1;

/// Commanded-acceleration taps of the torque innovation's fit: 0.16 s at 50 Hz, longer than
/// any motor lag plus the publication delay between a command and the gyro sample it moves.
pub const INNOVATION_TAPS: usize = 8;
/// Forgetting time of the torque innovation's fit, seconds.
pub const INNOVATION_FORGETTING_S: f64 = 10.0;
/// Regressors of the torque innovation's fit: the taps and a bias.
const INNOVATION_N: usize = INNOVATION_TAPS + 1;

/// A command's thrust share through the thrust curve `u = (1 − e)·c + e·c²` (PX4's
/// `actuator_motors` are thrust, `e` = 0; ArduPilot's PWM follows `MOT_THST_EXPO`). No clamping:
/// each caller decides what range of commands it trusts.
pub fn thrust_share(command: f64, thrust_expo: f64) -> f64 {
    (1.0 - thrust_expo) * command + thrust_expo * command * command
}

/// What each rotor's thrust does to the body's angular acceleration, from the airframe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueModel {
    count: u8,
    /// Roll, pitch and yaw angular acceleration (rad/s², body FRD) per unit thrust share.
    accel: [[f32; 3]; MAX_COMMANDS],
    thrust_expo: f64,
    motor_time_constant_s: f64,
}

/// Why a torque model cannot be built.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum TorqueModelError {
    #[error("{0} rotors, but a torque model holds 1 to {MAX_COMMANDS}")]
    Count(usize),
    #[error("a rotor's angular acceleration is not finite")]
    NonFinite,
    #[error("thrust curve {0}: must lie in [0, 1]")]
    ThrustExpo(f64),
    #[error("motor time constant {0} s: must be finite and >= 0")]
    TimeConstant(f64),
}

impl TorqueModel {
    /// `accel[i]`: rotor i's `[roll, pitch, yaw]` angular acceleration at full thrust share
    /// (`J⁻¹` times its column of the airframe's `B`); `thrust_expo`: the commands' thrust curve
    /// `e`; `motor_time_constant_s`: how long a rotor takes to follow its command.
    pub fn new(
        accel: &[[f64; 3]],
        thrust_expo: f64,
        motor_time_constant_s: f64,
    ) -> Result<TorqueModel, TorqueModelError> {
        if accel.is_empty() || accel.len() > MAX_COMMANDS {
            return Err(TorqueModelError::Count(accel.len()));
        }
        if !(0.0..=1.0).contains(&thrust_expo) {
            return Err(TorqueModelError::ThrustExpo(thrust_expo));
        }
        if !(motor_time_constant_s.is_finite() && motor_time_constant_s >= 0.0) {
            return Err(TorqueModelError::TimeConstant(motor_time_constant_s));
        }
        let mut table = [[0.0f32; 3]; MAX_COMMANDS];
        for (slot, a) in table.iter_mut().zip(accel) {
            if a.iter().any(|v| !v.is_finite()) {
                return Err(TorqueModelError::NonFinite);
            }
            *slot = a.map(|v| v as f32);
        }
        Ok(TorqueModel {
            count: accel.len() as u8,
            accel: table,
            thrust_expo,
            motor_time_constant_s,
        })
    }

    /// Rotors the model describes.
    pub fn rotor_count(&self) -> usize {
        self.count as usize
    }

    /// The angular acceleration the commands ask for, rad/s² (roll, pitch, yaw).
    fn commanded(&self, commands: &[f32]) -> [f64; 3] {
        let mut out = [0.0; 3];
        for (a, &c) in self.accel.iter().zip(commands) {
            let u = thrust_share(f64::from(c).clamp(0.0, 1.0), self.thrust_expo);
            for axis in 0..3 {
                out[axis] += f64::from(a[axis]) * u;
            }
        }
        out
    }
}

/// Filter state between steps.
#[derive(Debug, Clone, Copy)]
struct State {
    lagged: [f64; 3],
    previous_rates: [f64; 3],
    fast: [f64; 3],
    slow: [f64; 3],
    /// The commanded acceleration per axis over the last [`INNOVATION_TAPS`] steps, newest
    /// first.
    history: [[f64; INNOVATION_TAPS]; 3],
    /// The low-passed torque innovation.
    innovation: [f64; 3],
}

/// Runs a [`TorqueModel`] over the grid steps.
#[derive(Debug, Clone)]
pub(crate) struct TorqueTracker {
    model: Option<TorqueModel>,
    dt: f64,
    /// Per-step smoothing of the motor lag, the mismatch low-pass and its average.
    alphas: [f64; 3],
    state: Option<State>,
    /// Per axis: how this vehicle's angular acceleration follows its commanded one, learned
    /// during the flight (kept across a segment break, as the vehicle is the same).
    fits: [OnlineFit<INNOVATION_N>; 3],
    lambda: f64,
}

fn smoothing(dt: f64, tau: f64) -> f64 {
    if tau <= 0.0 {
        1.0
    } else {
        1.0 - (-dt / tau).exp()
    }
}

/// Body rates `[p, q, r]` from Euler angles `[φ, θ, ψ]` and their rates (ZYX).
fn body_rates(angles: [f64; 3], euler_rates: [f64; 3]) -> [f64; 3] {
    let (sin_roll, cos_roll) = angles[0].sin_cos();
    let (sin_pitch, cos_pitch) = angles[1].sin_cos();
    let [roll_rate, pitch_rate, yaw_rate] = euler_rates;
    [
        roll_rate - sin_pitch * yaw_rate,
        cos_roll * pitch_rate + sin_roll * cos_pitch * yaw_rate,
        -sin_roll * pitch_rate + cos_roll * cos_pitch * yaw_rate,
    ]
}

/// The fits' prior: the taps of a first-order lag by `tau` on a grid of `dt` (newest first)
/// and a bias of 0, what the airframe's model says before the flight has taught them anything.
fn lag_taps(tau: f64, dt: f64) -> [f64; INNOVATION_N] {
    let a = smoothing(dt, tau);
    let mut taps = [0.0; INNOVATION_N];
    let mut weight = a;
    for tap in taps.iter_mut().take(INNOVATION_TAPS) {
        *tap = weight;
        weight *= 1.0 - a;
    }
    taps
}

/// Ridge of each tap towards the prior, (rad/s²)²: about one second of a hover's commanded
/// acceleration, so the airframe's model holds until the flight has shown otherwise.
const TAP_RIDGE: f64 = 50.0;
/// Ridge of the bias: small, a vehicle's own offset (CG, rotor drag) is learned freely.
const BIAS_RIDGE: f64 = 1e-3;

/// Fits that know nothing of the flight yet: at the prior of a motor lag `motor_tau`.
fn fresh_fits(motor_tau: f64, dt: f64) -> [OnlineFit<INNOVATION_N>; 3] {
    let prior = lag_taps(motor_tau, dt);
    let mut ridge = [TAP_RIDGE; INNOVATION_N];
    ridge[INNOVATION_TAPS] = BIAS_RIDGE;
    [0; 3].map(|_| OnlineFit::new(prior, ridge))
}

impl TorqueTracker {
    pub(crate) fn new(rate_hz: f64) -> TorqueTracker {
        TorqueTracker {
            model: None,
            dt: 1.0 / rate_hz,
            alphas: [1.0; 3],
            state: None,
            fits: fresh_fits(0.0, 1.0 / rate_hz),
            lambda: (-1.0 / (INNOVATION_FORGETTING_S * rate_hz)).exp(),
        }
    }

    pub(crate) fn set_model(&mut self, model: Option<TorqueModel>) {
        self.model = model;
        let motor_tau = self.motor_time_constant_s();
        self.alphas =
            [motor_tau, MISMATCH_TAU_S, COMMAND_CHANGE_TAU_S].map(|tau| smoothing(self.dt, tau));
        self.state = None;
        self.fits = fresh_fits(motor_tau, self.dt);
    }

    pub(crate) fn model(&self) -> Option<&TorqueModel> {
        self.model.as_ref()
    }

    /// The columns of a step with `commands` (empty: none), measured `angles` and Euler rates:
    /// the torque mismatches, then the torque innovations.
    pub(crate) fn step(
        &mut self,
        commands: &[f32],
        angles: [f64; 3],
        euler_rates: [f64; 3],
    ) -> ([f32; 3], [f32; 3]) {
        let Some(model) = self.model.filter(|m| m.rotor_count() == commands.len()) else {
            self.state = None;
            return ([0.0; 3], [0.0; 3]);
        };
        let commanded = model.commanded(commands);
        let rates = body_rates(angles, euler_rates);
        let Some(mut state) = self.state else {
            let mut history = [[0.0; INNOVATION_TAPS]; 3];
            for (axis, h) in history.iter_mut().enumerate() {
                *h = [commanded[axis]; INNOVATION_TAPS];
            }
            self.state = Some(State {
                lagged: commanded,
                previous_rates: rates,
                fast: [0.0; 3],
                slow: [0.0; 3],
                history,
                innovation: [0.0; 3],
            });
            return ([0.0; 3], [0.0; 3]);
        };
        let [motor, fast, slow] = self.alphas;
        let mut mismatches = [0.0f32; 3];
        let mut innovations = [0.0f32; 3];
        for axis in 0..3 {
            let measured = (rates[axis] - state.previous_rates[axis]) / self.dt;
            state.lagged[axis] += motor * (commanded[axis] - state.lagged[axis]);
            let mismatch = measured - state.lagged[axis];
            state.fast[axis] += fast * (mismatch - state.fast[axis]);
            mismatches[axis] = (state.fast[axis] - state.slow[axis]) as f32;
            state.slow[axis] += slow * (state.fast[axis] - state.slow[axis]);

            let history = &mut state.history[axis];
            history.copy_within(0..INNOVATION_TAPS - 1, 1);
            history[0] = commanded[axis];
            let mut phi = [1.0; INNOVATION_N];
            phi[..INNOVATION_TAPS].copy_from_slice(history);
            let fit = &mut self.fits[axis];
            let innovation = measured - fit.predict(&phi);
            fit.update(&phi, measured, self.lambda, 1.0);
            state.innovation[axis] += fast * (innovation - state.innovation[axis]);
            innovations[axis] = state.innovation[axis] as f32;
        }
        state.previous_rates = rates;
        self.state = Some(state);
        (mismatches, innovations)
    }

    /// Forget the filters (segment end or a step without commands); the model stays.
    pub(crate) fn break_history(&mut self) {
        self.state = None;
    }

    /// Forget the filters and what the fits learned (a new flight); the model stays.
    pub(crate) fn clear(&mut self) {
        self.state = None;
        self.fits = fresh_fits(self.motor_time_constant_s(), self.dt);
    }

    fn motor_time_constant_s(&self) -> f64 {
        self.model.map_or(0.0, |m| m.motor_time_constant_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4-rotor plus-frame: rotor 1 front rolls nothing, pitches up; rotor 2 right rolls left.
    fn quad() -> TorqueModel {
        TorqueModel::new(
            &[
                [0.0, 10.0, 1.0],
                [-10.0, 0.0, -1.0],
                [0.0, -10.0, 1.0],
                [10.0, 0.0, -1.0],
            ],
            0.0,
            0.0,
        )
        .unwrap()
    }

    #[test]
    fn a_vehicle_doing_what_it_was_told_shows_no_mismatch_and_a_lost_rotor_points_at_itself() {
        let mut tracker = TorqueTracker::new(50.0);
        tracker.set_model(Some(quad()));
        let dt = 0.02;
        // Asked for +2 rad/s² of pitch (front rotor higher), and getting it.
        let commands = [0.6, 0.5, 0.4, 0.5];
        let mut pitch_rate = 0.0;
        let mut last = [0.0f32; 3];
        for _ in 0..50 {
            last = tracker.step(&commands, [0.0; 3], [0.0, pitch_rate, 0.0]).0;
            pitch_rate += 2.0 * dt;
        }
        assert!(last.iter().all(|v| v.abs() < 1e-3), "{last:?}");
        // Rotor 1 (front, yaw +) stops: the vehicle gets 0.6·[0, 10, 1] less than asked.
        for _ in 0..15 {
            last = tracker.step(&commands, [0.0; 3], [0.0, pitch_rate, 0.0]).0;
            pitch_rate += (2.0 - 6.0) * dt;
        }
        assert!(last[1] < -3.0, "pitch mismatch {last:?}");
        assert!(last[0].abs() < 1e-3, "no roll mismatch {last:?}");
    }

    #[test]
    fn no_model_wrong_count_and_bad_models_give_zero_columns_or_errors() {
        let mut tracker = TorqueTracker::new(50.0);
        assert_eq!(
            tracker.step(&[0.5; 4], [0.0; 3], [1.0; 3]),
            ([0.0; 3], [0.0; 3])
        );
        tracker.set_model(Some(quad()));
        assert_eq!(
            tracker.step(&[0.5; 8], [0.0; 3], [1.0; 3]),
            ([0.0; 3], [0.0; 3])
        );
        assert!(TorqueModel::new(&[], 0.0, 0.0).is_err());
        assert!(TorqueModel::new(&[[f64::NAN, 0.0, 0.0]], 0.0, 0.0).is_err());
        assert!(TorqueModel::new(&[[0.0; 3]], 1.5, 0.0).is_err());
        assert!(TorqueModel::new(&[[0.0; 3]], 0.0, -1.0).is_err());
    }

    #[test]
    fn body_rates_are_euler_rates_when_level() {
        assert_eq!(body_rates([0.0; 3], [0.1, 0.2, 0.3]), [0.1, 0.2, 0.3]);
        // Rolled 90° right, a turn about the world's vertical is a turn about body y.
        let r = body_rates([std::f64::consts::FRAC_PI_2, 0.0, 0.0], [0.0, 0.0, 1.0]);
        assert!((r[1] - 1.0).abs() < 1e-12 && r[2].abs() < 1e-12, "{r:?}");
    }
}
