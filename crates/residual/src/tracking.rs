//! What the controller's tracking explains of the residual, learned online for each vehicle.
//!
//! # Why
//! A residual `setpoint − measured` holds two things: the lag with which this vehicle's
//! controller follows a moving setpoint, and what a disturbance (a failed rotor) pushes in.
//! The first is a property of the controller: PX4 flies the raw setpoint and lags it by about
//! `1 / attitude_p`, ArduPilot shapes the setpoint first and publishes the shaped target, so
//! its residual hardly moves in a manoeuvre. A model that learned one controller's lag reads
//! the other's manoeuvres as failures (the weights trained before the physics family raised
//! 180 false flags in 4 h on ArduPilot-controlled flights that were otherwise the same).
//!
//! So each axis keeps a small linear model, fitted on this flight, of the residual angle
//! from the setpoint's own Euler rates over the last [`TAPS`] grid steps (plus a bias):
//! exponentially weighted least squares with a forgetting time of [`FORGETTING_S`] and a
//! ridge floor so that directions a hover never excites stay at zero instead of winding up.
//! The *innovation*, the residual minus what the model predicts, is what the controller's
//! tracking does not explain; a failure's residual is in it for the seconds that matter,
//! while a manoeuvre's lag is not, whichever controller flies.
//!
//! # Cost and determinism
//! Fixed-size arrays, no allocation: per step and axis one rank-one update of a
//! `(TAPS + 1)²` matrix and one Cholesky solve (`src/fit.rs`, shared with the torque
//! innovation), under a microsecond for all three axes. The
//! fit only ever sees the samples of its own stream, so training, replay and the daemon get
//! the same innovations bit for bit. Across a segment reset the fit is kept (the vehicle is
//! the same) and only the setpoint-rate history is cleared.

use crate::fit::OnlineFit;

/// Setpoint-rate taps per axis: 0.16 s at 50 Hz, longer than either controller's lag.
pub const TAPS: usize = 8;
/// Forgetting time of the fit, seconds.
pub const FORGETTING_S: f64 = 20.0;
/// Regressors: the taps and a bias.
const N: usize = TAPS + 1;
/// Ridge floor on the normal matrix, relative to its forgetting sum (rad²/s² per tap):
/// a tap whose rate never exceeds ~0.03 rad/s carries less than the floor and stays near 0.
const RIDGE: f64 = 1e-3;

/// One axis's fit and its setpoint-rate history.
#[derive(Debug, Clone, PartialEq)]
struct AxisFit {
    fit: OnlineFit<N>,
    /// Setpoint rates, newest first.
    history: [f64; TAPS],
}

impl AxisFit {
    fn new() -> Self {
        Self {
            fit: OnlineFit::new([0.0; N], [RIDGE; N]),
            history: [0.0; TAPS],
        }
    }

    /// Pushes the step's setpoint rate, predicts the residual from the fit so far, folds the
    /// step into the fit and returns the innovation.
    fn step(&mut self, residual: f64, setpoint_rate: f64, lambda: f64) -> f64 {
        self.history.copy_within(0..TAPS - 1, 1);
        self.history[0] = setpoint_rate;
        let mut phi = [1.0; N];
        phi[..TAPS].copy_from_slice(&self.history);
        let innovation = residual - self.fit.predict(&phi);
        self.fit.update(&phi, residual, lambda, 1.0);
        innovation
    }
}

/// The three axes' fits.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingModel {
    axes: [AxisFit; 3],
    lambda: f64,
}

impl TrackingModel {
    /// A fresh model for a grid of `rate_hz`.
    pub fn new(rate_hz: f64) -> Self {
        Self {
            axes: [AxisFit::new(), AxisFit::new(), AxisFit::new()],
            lambda: (-1.0 / (FORGETTING_S * rate_hz.max(1.0))).exp(),
        }
    }

    /// One grid step: residual angles and setpoint Euler rates (roll, pitch, yaw) in, the
    /// innovations out.
    pub fn step(&mut self, residuals: [f64; 3], setpoint_rates: [f64; 3]) -> [f64; 3] {
        let lambda = self.lambda;
        let mut out = [0.0; 3];
        for (axis, fit) in self.axes.iter_mut().enumerate() {
            out[axis] = fit.step(residuals[axis], setpoint_rates[axis], lambda);
        }
        out
    }

    /// A new segment: the setpoint-rate history is not continuous across it, the fit is.
    pub fn break_history(&mut self) {
        for fit in &mut self.axes {
            fit.history = [0.0; TAPS];
        }
    }

    /// Forgets everything (a new vehicle or flight); the grid, and so the forgetting, stays.
    pub fn clear(&mut self) {
        self.axes = [AxisFit::new(), AxisFit::new(), AxisFit::new()];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A setpoint rate that excites every tap: a sum of incommensurate sines.
    fn rate(k: usize) -> f64 {
        let t = k as f64 / 50.0;
        0.4 * (1.3 * t).sin() + 0.3 * (3.7 * t).sin() + 0.2 * (7.1 * t).cos()
    }

    #[test]
    fn a_controller_lag_is_learned_and_leaves_no_innovation_while_a_disturbance_does() {
        let mut model = TrackingModel::new(50.0);
        // The residual a lag of 0.15 s leaves behind: 0.15 · (setpoint rate).
        let mut late = 0.0;
        for k in 0..1500 {
            let r = 0.15 * rate(k);
            let e = model.step([r, 0.0, 0.0], [rate(k), 0.0, 0.0]);
            if k >= 1000 {
                late = f64::max(late, e[0].abs());
            }
        }
        assert!(
            late < 1e-3,
            "innovation {late} rad after 20 s of a pure lag"
        );
        // A disturbance step the setpoint does not explain shows up in full at once.
        let e = model.step([0.15 * rate(1500) + 0.05, 0.0, 0.0], [rate(1500), 0.0, 0.0]);
        assert!((e[0] - 0.05).abs() < 2e-3, "innovation {}", e[0]);
    }

    #[test]
    fn a_hover_leaves_the_residual_as_it_is_apart_from_its_mean() {
        let mut model = TrackingModel::new(50.0);
        for _ in 0..500 {
            model.step([0.01, -0.02, 0.0], [0.0; 3]);
        }
        // The bias took the steady offset; an unexcited tap stays at zero, so a sudden
        // setpoint rate is not multiplied by a wound-up weight.
        let e = model.step([0.01, -0.02, 0.0], [0.5, 0.0, 0.0]);
        assert!(e.iter().all(|e| e.abs() < 2e-3), "{e:?}");
    }

    #[test]
    fn clearing_gives_a_fresh_model_and_breaking_keeps_the_fit() {
        let mut model = TrackingModel::new(50.0);
        for k in 0..200 {
            model.step([0.15 * rate(k); 3], [rate(k); 3]);
        }
        let mut broken = model.clone();
        broken.break_history();
        assert_ne!(broken, TrackingModel::new(50.0));
        model.clear();
        assert_eq!(model, TrackingModel::new(50.0));
    }
}
