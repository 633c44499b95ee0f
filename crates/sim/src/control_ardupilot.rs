//! An ArduPilot-like attitude controller, drawn for a share of flights beside the PX4-like one
//! ([`crate::control`]), after `AC_AttitudeControl`:
//!
//! - **Input shaping.** The attitude the outer loops ask for is not flown directly: a *target*
//!   attitude chases it with a target angular velocity from the square-root controller at
//!   `1 / ATC_INPUT_TC`, acceleration-limited (`ATC_ACCEL_R/P/Y_MAX`), and the target is
//!   integrated from that velocity. ATTITUDE_TARGET carries this shaped target, so its
//!   residual against the measured attitude is smaller and smoother than PX4's in a step.
//! - **Square-root attitude controller** on the error between target and measured attitude:
//!   linear (`ATC_ANG_*_P`) near zero, square root beyond, so a large error asks for no more
//!   than the acceleration limit can stop in time.
//! - **Attitude-to-rate feed-forward**: the target's angular velocity is added to the rate
//!   setpoint.
//! - The rate loop is the shared rate PID run ArduPilot's way: D on the filtered rate error
//!   (`ATC_RAT_*_FLTD`), the target through its own filter (`FLTT`), see
//!   [`crate::control::RateStyle`].
//!
//! Simplified: the thrust-vector-then-heading decomposition and the heading-error limits of
//! the real controller are one rotation vector here; the structure (shaping, square root,
//! feed-forward, D on error) is what differs from PX4 and what the detector must not learn.

use nalgebra::{UnitQuaternion, Vector3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::control::{AttitudeTarget, Gains, RateStyle};

/// One flight's ArduPilot attitude-controller parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArduPilotParams {
    /// `ATC_INPUT_TC`, seconds.
    pub input_tc_s: f64,
    /// `ATC_ANG_RLL_P`, `ATC_ANG_PIT_P`, `ATC_ANG_YAW_P`, 1/s.
    pub angle_p: [f64; 3],
    /// `ATC_ACCEL_R/P/Y_MAX`, rad/s².
    pub accel_max_rad_s2: [f64; 3],
    /// `ATC_RAT_*_FLTD`, Hz.
    pub d_filter_hz: f64,
    /// `ATC_RAT_*_FLTT`, Hz.
    pub target_filter_hz: f64,
}

impl ArduPilotParams {
    /// Draws a flight's parameters around ArduPilot's defaults for a large copter.
    pub fn draw(rng: &mut ChaCha8Rng) -> Self {
        let rp_p = rng.random_range(3.5..=9.0);
        let rp_accel = rng.random_range(6.0..=19.0);
        Self {
            input_tc_s: rng.random_range(0.08..=0.3),
            angle_p: [
                rp_p,
                rp_p * rng.random_range(0.9..=1.1),
                rng.random_range(3.0..=6.0),
            ],
            accel_max_rad_s2: [
                rp_accel,
                rp_accel * rng.random_range(0.9..=1.1),
                rng.random_range(2.0..=5.0),
            ],
            d_filter_hz: rng.random_range(10.0..=40.0),
            target_filter_hz: rng.random_range(10.0..=40.0),
        }
    }

    /// The rate-loop style that goes with them.
    pub fn rate_style(&self) -> RateStyle {
        RateStyle {
            d_on_error: true,
            d_filter_hz: self.d_filter_hz,
            target_filter_hz: Some(self.target_filter_hz),
        }
    }
}

/// ArduPilot's `sqrt_controller`: `p·error` within `accel / p²` of zero, the square root of
/// twice the acceleration times the distance beyond; never more than closes the error in `dt`.
pub fn sqrt_controller(error: f64, p: f64, accel_max: f64, dt: f64) -> f64 {
    let correction = if accel_max <= 0.0 || p <= 0.0 {
        error * p.max(0.0)
    } else {
        let linear = accel_max / (p * p);
        if error > linear {
            (2.0 * accel_max * (error - 0.5 * linear)).sqrt()
        } else if error < -linear {
            -(2.0 * accel_max * (-error - 0.5 * linear)).sqrt()
        } else {
            error * p
        }
    };
    if dt > 0.0 {
        let most = error.abs() / dt;
        correction.clamp(-most, most)
    } else {
        correction
    }
}

/// The shaped-target attitude controller.
#[derive(Debug, Clone)]
pub struct ArduPilotAttitude {
    params: ArduPilotParams,
    max_rate: Vector3<f64>,
    /// The shaped target attitude (what ATTITUDE_TARGET reports).
    target: Option<UnitQuaternion<f64>>,
    /// The target's angular velocity, target body frame, rad/s.
    target_rate: Vector3<f64>,
}

impl ArduPilotAttitude {
    /// A controller with these parameters and the flight's rate limits.
    pub fn new(params: ArduPilotParams, gains: &Gains) -> Self {
        Self {
            params,
            max_rate: Vector3::from(gains.max_rate_deg_s.map(f64::to_radians)),
            target: None,
            target_rate: Vector3::zeros(),
        }
    }

    /// The shaped target attitude, once the controller has run.
    pub fn shaped_target(&self) -> Option<UnitQuaternion<f64>> {
        self.target
    }

    /// Moves the shaped target towards `desired` by one step of `dt` and returns the body-rate
    /// setpoint that turns `attitude` towards the target.
    pub fn update(
        &mut self,
        attitude: &UnitQuaternion<f64>,
        desired: &AttitudeTarget,
        dt: f64,
    ) -> Vector3<f64> {
        let p = &self.params;
        let target = *self.target.get_or_insert(*attitude);
        // Input shaping: the target's rate from the square root of its error to the desired
        // attitude at 1/input_tc, plus the yaw-rate feed-forward, acceleration-limited.
        let shaping_error = (target.inverse() * desired.attitude).scaled_axis();
        let feed_forward = target.inverse_transform_vector(&Vector3::z()) * desired.yaw_rate;
        for axis in 0..3 {
            let accel = p.accel_max_rad_s2[axis];
            let wanted = (sqrt_controller(shaping_error[axis], 1.0 / p.input_tc_s, accel, dt)
                + feed_forward[axis])
                .clamp(-self.max_rate[axis], self.max_rate[axis]);
            let step = accel * dt;
            self.target_rate[axis] += (wanted - self.target_rate[axis]).clamp(-step, step);
        }
        let target = target * UnitQuaternion::from_scaled_axis(self.target_rate * dt);
        self.target = Some(target);
        // Square-root controller on the attitude error, plus the target's rate as feed-forward
        // (rotated from the target frame into the body frame).
        let error = (attitude.inverse() * target).scaled_axis();
        let mut rate = (attitude.inverse() * target).transform_vector(&self.target_rate);
        for axis in 0..3 {
            rate[axis] +=
                sqrt_controller(error[axis], p.angle_p[axis], p.accel_max_rad_s2[axis], 0.0);
            rate[axis] = rate[axis].clamp(-self.max_rate[axis], self.max_rate[axis]);
        }
        rate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sqrt_controller_is_linear_near_zero_and_a_square_root_beyond() {
        let (p, accel) = (4.5, 10.0);
        let linear = accel / (p * p);
        assert!((sqrt_controller(0.5 * linear, p, accel, 0.0) - 0.5 * linear * p).abs() < 1e-12);
        let far = 4.0 * linear;
        let expected = (2.0 * accel * (far - 0.5 * linear)).sqrt();
        assert!((sqrt_controller(far, p, accel, 0.0) - expected).abs() < 1e-12);
        assert!((sqrt_controller(-far, p, accel, 0.0) + expected).abs() < 1e-12);
        // Continuous at the knee.
        let knee = sqrt_controller(linear, p, accel, 0.0);
        assert!((knee - linear * p).abs() < 1e-9);
        // Never more than closes the error in one step.
        assert!((sqrt_controller(0.01, p, accel, 1.0) - 0.01).abs() < 1e-12);
    }

    #[test]
    fn the_shaped_target_lags_a_step_and_then_settles_on_it() {
        let params = ArduPilotParams {
            input_tc_s: 0.15,
            angle_p: [4.5, 4.5, 4.5],
            accel_max_rad_s2: [10.0, 10.0, 4.0],
            d_filter_hz: 20.0,
            target_filter_hz: 20.0,
        };
        let mut controller = ArduPilotAttitude::new(params, &Gains::default());
        let level = UnitQuaternion::identity();
        let step = AttitudeTarget {
            attitude: UnitQuaternion::from_euler_angles(0.3, 0.0, 0.0),
            thrust_n: 50.0,
            yaw_rate: 0.0,
        };
        let dt = 0.002;
        controller.update(&level, &step, dt);
        let early = controller.shaped_target().map(|q| q.euler_angles().0);
        assert!(early.is_some_and(|roll| roll < 0.01), "{early:?}");
        for _ in 0..1000 {
            controller.update(&level, &step, dt);
        }
        let late = controller.shaped_target().map(|q| q.euler_angles().0);
        assert!(
            late.is_some_and(|roll| (roll - 0.3).abs() < 1e-3),
            "{late:?}"
        );
    }
}
