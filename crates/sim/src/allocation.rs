//! The allocation algorithm: from a demanded control vector to per-rotor normalized thrust.
//!
//! The pseudo-inverse `P = B⁺` (N×4) maps a demand `[T, τx, τy, τz]` to normalized rotor
//! thrusts. Raw pseudo-inverse output often leaves [0, 1]; like PX4's sequential
//! desaturation (airmode off), we then shift the solution along one column of `P` at a time,
//! giving up the least important axis first: collective thrust is moved (up or down) to fit
//! roll and pitch, roll and pitch are only reduced if thrust could not make room, and yaw is
//! added last and cut back to whatever room is left (it may borrow 15 % head-room above the
//! top, which a final thrust-only reduction then takes back).
//!
//! Reallocation after a fault recomputes `P` from the faulted matrix `B_f = B·diag(¬f)`,
//! whose failed rows in `P` are then exactly zero.

use nalgebra::DMatrix;

use crate::effectiveness::{Effectiveness, PITCH, ROLL, THRUST, YAW};

/// Sequential-desaturation allocator. Sized once for the airframe; `allocate` does not allocate.
#[derive(Debug, Clone)]
pub struct Allocator {
    healthy: Effectiveness,
    /// Rows of the pseudo-inverse of the matrix in use: rotor `i` gets `pinv[i] · demand`.
    pinv: Vec<[f64; 4]>,
    failed: Vec<bool>,
    scratch: Vec<f64>,
}

/// What an allocation achieved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocation {
    /// Control vector the clipped output actually produces on the matrix in use.
    pub achieved: [f64; 4],
    /// True if any output had to be changed to respect the [0, 1] limits.
    pub saturated: bool,
}

impl Allocator {
    /// Allocator on the healthy matrix.
    pub fn new(effectiveness: Effectiveness) -> Self {
        let n = effectiveness.rotor_count();
        let mut allocator = Self {
            pinv: vec![[0.0; 4]; n],
            failed: vec![false; n],
            scratch: vec![0.0; n],
            healthy: effectiveness,
        };
        allocator.recompute();
        allocator
    }

    /// Number of rotors.
    pub fn rotor_count(&self) -> usize {
        self.pinv.len()
    }

    /// Tells the allocator which rotors have failed; it reallocates on `B_f`.
    pub fn set_failed(&mut self, failed: &[bool]) {
        for (slot, i) in self.failed.iter_mut().zip(0..) {
            *slot = failed.get(i).copied().unwrap_or(false);
        }
        self.recompute();
    }

    /// The failed-rotor mask the allocator currently uses.
    pub fn failed(&self) -> &[bool] {
        &self.failed
    }

    fn in_use(&self) -> Effectiveness {
        self.healthy.faulted(&self.failed)
    }

    fn recompute(&mut self) {
        let b: DMatrix<f64> = self.in_use().matrix().clone();
        // SVD-based pseudo-inverse; a zero column (failed rotor) gives an exactly zero row.
        let columns = b.ncols();
        let pinv = b
            .pseudo_inverse(1e-9)
            .unwrap_or_else(|_| DMatrix::zeros(columns, 4));
        for (i, row) in self.pinv.iter_mut().enumerate() {
            *row = [pinv[(i, 0)], pinv[(i, 1)], pinv[(i, 2)], pinv[(i, 3)]];
            if self.failed[i] {
                *row = [0.0; 4];
            }
        }
    }

    /// Allocates `demand = [T, τx, τy, τz]` into normalized thrusts `out` (one per rotor, in [0, 1]).
    pub fn allocate(&mut self, demand: [f64; 4], out: &mut [f64]) -> Allocation {
        let n = self.pinv.len().min(out.len());
        let out = &mut out[..n];
        // Roll, pitch and thrust first; yaw is added after they have been made to fit.
        for (u, p) in out.iter_mut().zip(&self.pinv) {
            *u = p[THRUST] * demand[THRUST] + p[ROLL] * demand[ROLL] + p[PITCH] * demand[PITCH];
        }
        let raw_rp_ok = out.iter().all(|u| (0.0..=1.0).contains(u));
        self.desaturate(out, THRUST, 1.0, false);
        self.desaturate(out, ROLL, 1.0, false);
        self.desaturate(out, PITCH, 1.0, false);
        for (u, p) in out.iter_mut().zip(&self.pinv) {
            *u += p[YAW] * demand[YAW];
        }
        let raw_yaw_ok = out.iter().all(|u| (0.0..=1.0).contains(u));
        self.desaturate(out, YAW, 1.15, false);
        self.desaturate(out, THRUST, 1.0, true);
        let mut clipped = false;
        for u in out.iter_mut() {
            let c = u.clamp(0.0, 1.0);
            clipped |= c != *u;
            *u = if c.is_finite() { c } else { 0.0 };
        }
        let achieved = self.achieved(out);
        Allocation {
            achieved,
            saturated: clipped || !raw_rp_ok || !raw_yaw_ok,
        }
    }

    /// Control vector that `thrusts` produce on the matrix in use.
    pub fn achieved(&self, thrusts: &[f64]) -> [f64; 4] {
        let b = self.healthy.matrix();
        let mut v = [0.0; 4];
        for (i, &u) in thrusts.iter().enumerate().take(b.ncols()) {
            if self.failed[i] {
                continue;
            }
            for (axis, slot) in v.iter_mut().enumerate() {
                *slot += b[(axis, i)] * u;
            }
        }
        v
    }

    /// Shifts `out` along column `axis` of the pseudo-inverse to bring it inside [0, max].
    /// `reduce_only` allows only a negative shift (used to take thrust back).
    fn desaturate(&mut self, out: &mut [f64], axis: usize, max: f64, reduce_only: bool) {
        for (d, p) in self.scratch.iter_mut().zip(&self.pinv) {
            *d = p[axis];
        }
        let direction = &self.scratch[..out.len()];
        let gain = desaturation_gain(direction, out, max);
        if reduce_only && gain > 0.0 {
            return;
        }
        for (u, d) in out.iter_mut().zip(direction) {
            *u += gain * d;
        }
        // A second, half step splits any remaining overflow between both limits.
        let gain = desaturation_gain(direction, out, max);
        if reduce_only && gain > 0.0 {
            return;
        }
        for (u, d) in out.iter_mut().zip(direction) {
            *u += 0.5 * gain * d;
        }
    }
}

/// The shift `k` along `direction` that moves the worst outputs back to their limits.
fn desaturation_gain(direction: &[f64], out: &[f64], max: f64) -> f64 {
    let (mut k_min, mut k_max) = (0.0_f64, 0.0_f64);
    for (&d, &u) in direction.iter().zip(out) {
        if d.abs() < 1e-12 {
            continue;
        }
        let limit = if u < 0.0 {
            0.0
        } else if u > max {
            max
        } else {
            continue;
        };
        let k = (limit - u) / d;
        k_min = k_min.min(k);
        k_max = k_max.max(k);
    }
    k_min + k_max
}
