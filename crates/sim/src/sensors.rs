//! Sensors and publication: what the autopilot would log or stream.
//!
//! The attitude estimate is the truth rotated by a small error whose per-axis angles follow a
//! first-order Gauss–Markov process (an estimator's error is correlated, not white); the gyro
//! adds a constant bias and white noise. Each stream is published on its own schedule: nominal
//! period, uniform timestamp jitter (quantized to the physics step, so a timestamp is always the
//! instant its data was taken) and random drops.

use nalgebra::{UnitQuaternion, Vector3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

/// One flight's sensor parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorParams {
    /// Attitude error σ per axis, rad.
    pub attitude_noise_rad: f64,
    /// Attitude error correlation time, s (0 = white).
    pub attitude_noise_correlation_s: f64,
    /// Gyro white noise σ, rad/s.
    pub gyro_noise_rad_s: f64,
    /// Gyro bias, rad/s.
    pub gyro_bias_rad_s: [f64; 3],
    /// Attitude publication rate, Hz.
    pub attitude_rate_hz: f64,
    /// Setpoint publication rate, Hz.
    pub setpoint_rate_hz: f64,
    /// Timestamp jitter, s (uniform ±).
    pub timestamp_jitter_s: f64,
    /// Probability a sample is dropped.
    pub drop_probability: f64,
    /// The autopilot stamps each attitude setpoint when it sends it, and sends the latest one
    /// at every publication whether it changed or not (ArduPilot's ATTITUDE_TARGET stream),
    /// instead of stamping it when the position loop computed it and sending each once (a PX4
    /// uORB topic). Drawn per flight from [`crate::Randomization::setpoint_stamped_at_send`].
    pub setpoint_stamped_at_send: bool,
    /// Thrust curve of the published commands ([`crate::Randomization::command_thrust_expo`]).
    pub command_thrust_expo: f64,
    /// Whether the published commands are PWM-quantised (1000 steps).
    pub command_pwm_quantized: bool,
}

impl SensorParams {
    /// The command an autopilot with this flight's thrust curve publishes for thrust share
    /// `thrust` (0–1): the root of `u = (1 − e)·c + e·c²`, PWM-quantised where drawn so.
    pub fn published_command(&self, thrust: f64) -> f64 {
        let u = thrust.clamp(0.0, 1.0);
        let e = self.command_thrust_expo.clamp(0.0, 1.0);
        let c = if e < 1e-9 {
            u
        } else {
            let b = 1.0 - e;
            (-b + (b * b + 4.0 * e * u).sqrt()) / (2.0 * e)
        };
        if self.command_pwm_quantized {
            (c * 1000.0).round() / 1000.0
        } else {
            c
        }
    }
}

/// The attitude estimator and gyro.
#[derive(Debug, Clone)]
pub struct Sensors {
    params: SensorParams,
    attitude_error: Vector3<f64>,
    rng: ChaCha8Rng,
}

impl Sensors {
    /// Sensors with these parameters; `rng` drives the noise.
    pub fn new(params: SensorParams, rng: ChaCha8Rng) -> Self {
        Self {
            params,
            attitude_error: Vector3::zeros(),
            rng,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &SensorParams {
        &self.params
    }

    /// Advances the estimator error by `dt` and returns the estimated attitude and gyro rates.
    pub fn measure(
        &mut self,
        attitude: &UnitQuaternion<f64>,
        rates: &Vector3<f64>,
        dt: f64,
    ) -> (UnitQuaternion<f64>, Vector3<f64>) {
        let p = &self.params;
        if p.attitude_noise_rad > 0.0 {
            let a = if p.attitude_noise_correlation_s > 0.0 {
                (-dt / p.attitude_noise_correlation_s).exp()
            } else {
                0.0
            };
            let b = p.attitude_noise_rad * (1.0 - a * a).sqrt();
            for axis in 0..3 {
                let n: f64 = StandardNormal.sample(&mut self.rng);
                self.attitude_error[axis] = a * self.attitude_error[axis] + b * n;
            }
        }
        let estimate = attitude * UnitQuaternion::from_scaled_axis(self.attitude_error);
        let mut gyro = rates + Vector3::from(p.gyro_bias_rad_s);
        if p.gyro_noise_rad_s > 0.0 {
            for axis in 0..3 {
                let n: f64 = StandardNormal.sample(&mut self.rng);
                gyro[axis] += p.gyro_noise_rad_s * n;
            }
        }
        (estimate, gyro)
    }
}

/// When to publish the next sample of one stream.
#[derive(Debug, Clone)]
pub struct Schedule {
    period_s: f64,
    jitter_s: f64,
    drop_probability: f64,
    next_nominal_s: f64,
    next_actual_s: f64,
}

impl Schedule {
    /// A stream at `rate_hz` starting at `start_s`.
    pub fn new(rate_hz: f64, jitter_s: f64, drop_probability: f64, start_s: f64) -> Self {
        let period_s = 1.0 / rate_hz;
        // Jitter may never reorder samples: keep it under half a period.
        let jitter_s = jitter_s.min(0.45 * period_s);
        Self {
            period_s,
            jitter_s,
            drop_probability,
            next_nominal_s: start_s,
            next_actual_s: start_s,
        }
    }

    /// True if a sample is due at time `t`, in which case the schedule moves on. A due sample
    /// that is dropped still moves the schedule on but returns false.
    pub fn due(&mut self, t: f64, rng: &mut ChaCha8Rng) -> bool {
        if t + 1e-9 < self.next_actual_s {
            return false;
        }
        self.next_nominal_s += self.period_s;
        let jitter = if self.jitter_s > 0.0 {
            rng.random_range(-self.jitter_s..=self.jitter_s)
        } else {
            0.0
        };
        self.next_actual_s = self.next_nominal_s + jitter;
        !(self.drop_probability > 0.0 && rng.random_bool(self.drop_probability))
    }
}
