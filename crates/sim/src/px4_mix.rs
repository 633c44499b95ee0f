//! PX4's normalised control allocation: from the `vehicle_torque_setpoint` and
//! `vehicle_thrust_setpoint` a PX4 rate controller publishes to the per-motor thrust its
//! control allocator asks for, and back.
//!
//! # Why
//!
//! PX4 (1.14 and later) logs `actuator_motors` at 10 Hz in its default logging profile, but the
//! torque and thrust setpoints at 50 Hz: a with-commands model reading 50 Hz windows gets its
//! commands from the setpoints, allocated the way PX4's allocator allocates them. (Measured on
//! the real PX4 log `pyulog/sample_px4_events.ulg` in `../shared/data/real`: `actuator_motors`
//! every 100 ms, both setpoints every 20 ms.)
//!
//! # What PX4 does, and what this reproduces
//!
//! `ControlAllocationPseudoInverse` takes the pseudo-inverse of the effectiveness matrix (rows
//! roll, pitch, yaw torque, thrust x, y, z) and divides its columns by scales chosen so that
//! the setpoints are unit-free:
//!
//! - roll and pitch share one scale, the larger of `‖col‖ / sqrt(n / 2)` over the two, `n` the
//!   motors with a non-zero entry in that column (a quad X's roll column becomes ±0.707);
//! - yaw: the column's largest entry (a quad X's yaw column becomes ±1);
//! - thrust z: the mean magnitude of the column's entries (a full thrust setpoint of −1 asks
//!   every motor of a symmetric vehicle for 1);
//!
//! and sets entries below 1e-3 to zero. The motors' thrust is then `mix · setpoint`. Scaling a
//! row of the effectiveness matrix scales the matching pseudo-inverse column inversely, which
//! the normalisation takes out again, so the mix depends only on the geometry, the spin
//! directions and the rotors' relative thrust and moment coefficients, which is what the
//! airframe file holds: [`Effectiveness`] (thrust up, roll, pitch, yaw in FRD) gives the same
//! normalised mix as PX4's matrix of the same vehicle (thrust along −z). Desaturation, which
//! PX4 runs after the mix, is not reproduced: in the flight envelope the detector watches,
//! nothing saturates on a redundant vehicle, and a saturated command is clipped to 0–1.

use nalgebra::DMatrix;

use crate::effectiveness::{Effectiveness, PITCH, ROLL, THRUST, YAW};

/// Entries of the normalised mix below this are zero, as in PX4.
const SMALL_ENTRY: f64 = 1e-3;

/// A column entry counts as non-zero (for the roll/pitch scale) above this fraction of the
/// column's largest magnitude: PX4 compares against 1e-3 in its own units, which would depend on
/// ours.
const NON_ZERO_FRACTION: f64 = 1e-3;

/// The normalised mix of one airframe: per motor, the thrust share asked for per unit of
/// normalised roll, pitch, yaw torque and collective thrust (`−thrust_z`).
#[derive(Debug, Clone, PartialEq)]
pub struct Px4Mix {
    /// Per motor: `[roll, pitch, yaw, thrust]` coefficients.
    rows: Vec<[f64; 4]>,
    /// PX4's normalisation scales of the pseudo-inverse's `[roll, pitch, yaw, thrust]` columns
    /// (thrust share per N·m or N): the normalised setpoint is the physical demand times these.
    scales: [f64; 4],
}

impl Px4Mix {
    /// The mix PX4's pseudo-inverse allocator would use for `effectiveness`.
    pub fn from_effectiveness(effectiveness: &Effectiveness) -> Px4Mix {
        let b: &DMatrix<f64> = effectiveness.matrix();
        let n = b.ncols();
        let pinv = b
            .clone()
            .pseudo_inverse(1e-9)
            .unwrap_or_else(|_| DMatrix::zeros(n, 4));
        let column = |axis: usize| -> Vec<f64> { (0..n).map(|i| pinv[(i, axis)]).collect() };
        let (roll, pitch, yaw, thrust) = (column(ROLL), column(PITCH), column(YAW), column(THRUST));
        let rp_scale = |c: &[f64]| {
            let largest = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let non_zero = c
                .iter()
                .filter(|v| v.abs() > NON_ZERO_FRACTION * largest)
                .count();
            if non_zero == 0 {
                return 1.0;
            }
            (c.iter().map(|v| v * v).sum::<f64>() / (non_zero as f64 / 2.0)).sqrt()
        };
        let rp = rp_scale(&roll).max(rp_scale(&pitch));
        let yaw_scale = yaw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let thrust_scale = {
            let non_zero: Vec<f64> = thrust
                .iter()
                .map(|v| v.abs())
                .filter(|v| *v > 0.0)
                .collect();
            non_zero.iter().sum::<f64>() / non_zero.len().max(1) as f64
        };
        let scales = [rp, rp, yaw_scale, thrust_scale].map(|s| if s > 0.0 { s } else { 1.0 });
        let small = |v: f64| if v.abs() < SMALL_ENTRY { 0.0 } else { v };
        let rows = (0..n)
            .map(|i| {
                [
                    small(roll[i] / scales[0]),
                    small(pitch[i] / scales[1]),
                    small(yaw[i] / scales[2]),
                    small(thrust[i] / scales[3]),
                ]
            })
            .collect();
        Px4Mix { rows, scales }
    }

    /// Number of motors.
    pub fn rotor_count(&self) -> usize {
        self.rows.len()
    }

    /// Motor `i`'s coefficients `[roll, pitch, yaw, thrust]` (0-based).
    pub fn row(&self, i: usize) -> Option<[f64; 4]> {
        self.rows.get(i).copied()
    }

    /// The thrust share each motor is asked for, clipped to 0–1, from PX4's normalised torque
    /// setpoint `torque` (roll, pitch, yaw) and thrust setpoint `thrust` (x, y, z; z is up
    /// negative). Returns false, leaving `out` as it was, if `out` is not one per motor or a
    /// setpoint is not finite.
    pub fn commands(&self, torque: [f64; 3], thrust: [f64; 3], out: &mut [f64]) -> bool {
        if out.len() != self.rows.len() || !torque.iter().chain(&thrust).all(|v| v.is_finite()) {
            return false;
        }
        let setpoint = [torque[0], torque[1], torque[2], -thrust[2]];
        for (u, row) in out.iter_mut().zip(&self.rows) {
            let raw: f64 = row.iter().zip(&setpoint).map(|(a, b)| a * b).sum();
            *u = raw.clamp(0.0, 1.0);
        }
        true
    }

    /// The normalised setpoints a PX4 rate controller would publish for the physical demand
    /// `[T (N, up), τx, τy, τz (N·m, FRD)]`: `(torque, thrust)` with thrust along −z, such that
    /// [`Px4Mix::commands`] gives back the pseudo-inverse allocation of `demand`.
    pub fn setpoints_of(&self, demand: [f64; 4]) -> ([f64; 3], [f64; 3]) {
        let [rp, _, yaw, thrust] = self.scales;
        (
            [demand[ROLL] * rp, demand[PITCH] * rp, demand[YAW] * yaw],
            [0.0, 0.0, -demand[THRUST] * thrust],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Airframe;

    fn airframe(name: &str) -> Airframe {
        let path = format!(
            "{}/../../sim/airframes/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        Airframe::from_file(std::path::Path::new(&path)).unwrap()
    }

    #[test]
    fn quad_x_mix_is_the_hand_computed_px4_one() {
        // Rotors at ±45° on a quad X: PX4's normalised mix has roll and pitch ±1/√2 (the
        // legacy quad_x mixer's 0.707), yaw ±1 and thrust 1 on every motor.
        let mix = Px4Mix::from_effectiveness(&Effectiveness::from_airframe(&airframe("quadx")));
        let frame = airframe("quadx");
        let h = std::f64::consts::FRAC_1_SQRT_2;
        for (i, rotor) in frame.rotor.iter().enumerate() {
            let [x, y, _] = rotor.position_m;
            let want = [-y.signum() * h, x.signum() * h, rotor.spin.yaw_sign(), 1.0];
            let got = mix.row(i).unwrap();
            for (g, w) in got.iter().zip(want) {
                assert!(
                    (g - w).abs() < 1e-9,
                    "motor {}: {got:?} against {want:?}",
                    i + 1
                );
            }
        }
    }

    #[test]
    fn setpoints_of_a_demand_allocate_back_to_its_pseudo_inverse() {
        for name in ["hexadecarotor", "octaquad", "dodecarotor", "hexax"] {
            let b = Effectiveness::from_airframe(&airframe(name));
            let mix = Px4Mix::from_effectiveness(&b);
            let pinv = b.matrix().clone().pseudo_inverse(1e-9).unwrap();
            let hover: f64 = (0..b.rotor_count()).map(|i| b.matrix()[(THRUST, i)]).sum();
            let demand = [0.5 * hover, 0.3, -0.2, 0.05];
            let (torque, thrust) = mix.setpoints_of(demand);
            let mut got = vec![0.0; b.rotor_count()];
            assert!(mix.commands(torque, thrust, &mut got));
            for (i, g) in got.iter().enumerate() {
                let want: f64 = (0..4).map(|a| pinv[(i, a)] * demand[a]).sum();
                // Entries PX4 zeroes (below 1e-3 of a unit setpoint) are all the difference.
                assert!(
                    (g - want).abs() < 2e-3,
                    "{name} motor {}: {g} against {want}",
                    i + 1
                );
            }
            assert!(thrust[2] < 0.0 && thrust[2] > -1.0, "{name}: {thrust:?}");
        }
    }

    #[test]
    fn bad_setpoints_and_sizes_give_no_commands() {
        let mix = Px4Mix::from_effectiveness(&Effectiveness::from_airframe(&airframe("quadx")));
        let mut out = [0.25; 4];
        assert!(!mix.commands([f64::NAN, 0.0, 0.0], [0.0, 0.0, -0.5], &mut out));
        assert!(!mix.commands([0.0; 3], [0.0, 0.0, -0.5], &mut [0.0; 3]));
        assert_eq!(out, [0.25; 4]);
        assert!(mix.commands([0.0; 3], [0.0, 0.0, -2.0], &mut out));
        assert_eq!(out, [1.0; 4], "clipped");
    }
}
