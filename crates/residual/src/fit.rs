//! An online linear fit with forgetting: what the tracking innovations ([`crate::tracking`])
//! and the torque innovations ([`crate::torque`]) learn of each vehicle during its flight.
//!
//! Exponentially weighted least squares over a fixed regressor vector `φ` of `N` values,
//! with a ridge that pulls each weight towards a prior and is kept through the forgetting,
//! so that a direction the flight never excites stays at its prior instead of winding up:
//!
//! `normal = Σ λᵏ φφᵀ + ρ`, `moment = Σ λᵏ φy + ρ·w₀`, `w = normal⁻¹·moment`.
//!
//! Fixed-size arrays, no allocation: a step is one rank-one update of an `N × N` matrix and a
//! Cholesky solve. Every operation runs in one fixed order, so a stream of samples gives the
//! same weights bit for bit wherever it is replayed.

/// One fit of `N` weights.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct OnlineFit<const N: usize> {
    /// Normal matrix Σ λᵏ φφᵀ (+ ridge), row-major.
    normal: [[f64; N]; N],
    /// Σ λᵏ φ y (+ ridge · prior).
    moment: [f64; N],
    /// Each weight's ridge `ρᵢ` and the prior `ρᵢ·w₀ᵢ` it adds to the moment.
    ridge: [f64; N],
    ridge_prior: [f64; N],
}

impl<const N: usize> OnlineFit<N> {
    /// A fit that starts at `prior` and is pulled back to it with `ridge` per weight.
    pub(crate) fn new(prior: [f64; N], ridge: [f64; N]) -> Self {
        let mut normal = [[0.0; N]; N];
        let mut ridge_prior = [0.0; N];
        for i in 0..N {
            normal[i][i] = ridge[i];
            ridge_prior[i] = ridge[i] * prior[i];
        }
        Self {
            normal,
            moment: ridge_prior,
            ridge,
            ridge_prior,
        }
    }

    /// The prediction `w·φ` of the fit so far.
    pub(crate) fn predict(&self, phi: &[f64; N]) -> f64 {
        self.solve().iter().zip(phi).map(|(w, p)| w * p).sum()
    }

    /// Folds one sample in with forgetting `lambda` and `weight` (1 a full sample).
    pub(crate) fn update(&mut self, phi: &[f64; N], y: f64, lambda: f64, weight: f64) {
        for i in 0..N {
            let wphi = weight * phi[i];
            for (n, p) in self.normal[i].iter_mut().zip(phi) {
                *n = lambda * *n + wphi * p;
            }
            // The ridge, kept through the forgetting.
            self.normal[i][i] += (1.0 - lambda) * self.ridge[i];
            self.moment[i] = lambda * self.moment[i] + wphi * y;
            self.moment[i] += (1.0 - lambda) * self.ridge_prior[i];
        }
    }

    /// The weights `normal⁻¹ · moment`, by Cholesky; zero if the matrix is not positive
    /// definite (it always is with the ridge, unless values overflowed).
    pub(crate) fn solve(&self) -> [f64; N] {
        let mut l = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..=i {
                let mut sum = self.normal[i][j];
                // The same order as the textbook loop over k < j, so results stay bit-equal.
                for (a, b) in l[i][..j].iter().zip(&l[j][..j]) {
                    sum -= a * b;
                }
                if i == j {
                    if !(sum > 0.0 && sum.is_finite()) {
                        return [0.0; N];
                    }
                    l[i][i] = sum.sqrt();
                } else {
                    l[i][j] = sum / l[j][j];
                }
            }
        }
        let mut y = [0.0; N];
        for i in 0..N {
            let mut sum = self.moment[i];
            for k in 0..i {
                sum -= l[i][k] * y[k];
            }
            y[i] = sum / l[i][i];
        }
        let mut x = [0.0; N];
        for i in (0..N).rev() {
            let mut sum = y[i];
            for k in i + 1..N {
                sum -= l[k][i] * x[k];
            }
            x[i] = sum / l[i][i];
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fit_learns_a_linear_law_and_an_unexcited_weight_stays_at_its_prior() {
        let mut fit = OnlineFit::<3>::new([0.0, 0.0, 5.0], [1e-3, 1e-3, 1e-3]);
        let lambda = (-1.0f64 / 1000.0).exp();
        for k in 0..3000 {
            let x = (k as f64 * 0.37).sin();
            // y = 2·x + 0.5, the third regressor always 0 (never excited).
            fit.update(&[x, 1.0, 0.0], 2.0 * x + 0.5, lambda, 1.0);
        }
        let w = fit.solve();
        // Within the ridge's pull towards the prior of 0 (1e-3 against ~500 per weight).
        assert!(
            (w[0] - 2.0).abs() < 1e-4 && (w[1] - 0.5).abs() < 1e-4,
            "{w:?}"
        );
        assert!((w[2] - 5.0).abs() < 1e-9, "unexcited weight {}", w[2]);
        assert!((fit.predict(&[1.0, 1.0, 0.0]) - 2.5).abs() < 1e-4);
    }

    #[test]
    fn a_sample_of_weight_zero_changes_only_the_forgetting() {
        let mut fit = OnlineFit::<2>::new([1.0, 0.0], [10.0, 10.0]);
        fit.update(&[1.0, 1.0], 100.0, 1.0, 0.0);
        let w = fit.solve();
        assert!((w[0] - 1.0).abs() < 1e-12 && w[1].abs() < 1e-12, "{w:?}");
    }
}
