//! Wind: a mean wind, turbulence and discrete gusts.
//!
//! Turbulence is a first-order Gauss–Markov process per axis (the low-order core of the Dryden
//! model) with correlation time `L/V` (scale length over airspeed, floored at 1 m/s); gusts are
//! "1 − cos" pulses at Poisson-distributed times from random directions.

use nalgebra::Vector3;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

use crate::randomize::next_arrival;

/// Turbulence scale length, metres (Dryden low-altitude order of magnitude).
const SCALE_LENGTH_M: f64 = 30.0;

/// One flight's wind parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WindParams {
    /// Mean wind, NED, m/s (the direction the air moves towards).
    pub mean_m_s: [f64; 3],
    /// Turbulence σ per axis, m/s.
    pub turbulence_sigma_m_s: f64,
    /// Gust start times, seconds.
    pub gust_times_s: Vec<f64>,
    /// Gust peak vectors, NED, m/s.
    pub gust_peaks_m_s: Vec<[f64; 3]>,
    /// Gust durations, seconds.
    pub gust_durations_s: Vec<f64>,
}

/// The wind field seen by the vehicle.
#[derive(Debug, Clone)]
pub struct Wind {
    params: WindParams,
    turbulence: Vector3<f64>,
    rng: ChaCha8Rng,
}

impl Wind {
    /// Wind with these parameters; `rng` drives the turbulence.
    pub fn new(params: WindParams, rng: ChaCha8Rng) -> Self {
        Self {
            params,
            turbulence: Vector3::zeros(),
            rng,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &WindParams {
        &self.params
    }

    /// Advances the turbulence by `dt` for a vehicle flying at `airspeed` and returns the wind
    /// at time `t`.
    pub fn update(&mut self, t: f64, airspeed: f64, dt: f64) -> Vector3<f64> {
        let sigma = self.params.turbulence_sigma_m_s;
        if sigma > 0.0 {
            let tau = SCALE_LENGTH_M / airspeed.max(1.0);
            let a = (-dt / tau).exp();
            let b = sigma * (1.0 - a * a).sqrt();
            for axis in 0..3 {
                let n: f64 = StandardNormal.sample(&mut self.rng);
                self.turbulence[axis] = a * self.turbulence[axis] + b * n;
            }
        }
        let mut wind = Vector3::from(self.params.mean_m_s) + self.turbulence;
        for ((&start, peak), &duration) in self
            .params
            .gust_times_s
            .iter()
            .zip(&self.params.gust_peaks_m_s)
            .zip(&self.params.gust_durations_s)
        {
            let phase = (t - start) / duration;
            if (0.0..1.0).contains(&phase) {
                let shape = 0.5 * (1.0 - (2.0 * std::f64::consts::PI * phase).cos());
                wind += Vector3::from(*peak) * shape;
            }
        }
        wind
    }
}

/// Draws gusts for a flight of `duration_s`: Poisson arrivals at `per_minute`, peaks up to `peak`.
pub fn draw_gusts(
    rng: &mut ChaCha8Rng,
    duration_s: f64,
    per_minute: f64,
    peak: f64,
) -> (Vec<f64>, Vec<[f64; 3]>, Vec<f64>) {
    let (mut times, mut peaks, mut durations) = (Vec::new(), Vec::new(), Vec::new());
    if per_minute <= 0.0 || peak <= 0.0 {
        return (times, peaks, durations);
    }
    let rate = per_minute / 60.0;
    let mut t = 0.0;
    loop {
        t = next_arrival(rng, t, rate);
        if t >= duration_s {
            break;
        }
        let heading: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let magnitude: f64 = rng.random_range(0.3..=1.0) * peak;
        let vertical: f64 = rng.random_range(-0.2..=0.2) * magnitude;
        times.push(t);
        peaks.push([
            magnitude * heading.cos(),
            magnitude * heading.sin(),
            vertical,
        ]);
        durations.push(rng.random_range(0.5..=3.0));
    }
    (times, peaks, durations)
}
