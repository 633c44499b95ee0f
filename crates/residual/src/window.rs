//! Sliding, normalised model-input windows over [`ResidualStep`]s.
//!
//! The buffer holds `2 × length` rows and every row is written twice, at `i`
//! and `i + length`. The newest `length` rows are then always the contiguous
//! slice starting at the oldest row, so the model gets one `&[f32]` without a
//! copy, and a push stays O(1) with no allocation.

use crate::{FEATURE_COUNT, Feature, ResidualStep};

/// Whether a spec reads motor-command columns (and so needs steps that carry them).
pub fn reads_commands(features: &[Feature]) -> bool {
    features.iter().any(|f| f.needs_commands())
}
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Which features, in which order, how many steps, and how to normalise them.
/// Usually read from a model's metadata.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowSpec {
    /// Steps per window.
    pub length: usize,
    /// Features per row, in column order.
    pub features: Vec<Feature>,
    /// Per-feature mean subtracted before scaling.
    pub mean: Vec<f32>,
    /// Per-feature standard deviation divided by (finite, > 0).
    pub std: Vec<f32>,
}

/// A window specification that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SpecError {
    #[error("unknown feature name {0:?} (known: {known})", known = Feature::known_names())]
    UnknownFeature(String),
    #[error("window length must be > 0")]
    ZeroLength,
    #[error("window needs at least one feature")]
    NoFeatures,
    #[error("{features} features but {mean} means and {std} standard deviations")]
    LengthMismatch {
        features: usize,
        mean: usize,
        std: usize,
    },
    #[error("std of feature {feature} must be finite and > 0 (got {value})")]
    InvalidStd { feature: Feature, value: f32 },
    #[error("mean of feature {feature} must be finite (got {value})")]
    InvalidMean { feature: Feature, value: f32 },
    #[error("window of {length} x {features} values is too large")]
    TooLarge { length: usize, features: usize },
}

impl WindowSpec {
    /// Build a spec from feature names as stored in model metadata.
    pub fn from_names(
        length: usize,
        names: &[String],
        mean: Vec<f32>,
        std: Vec<f32>,
    ) -> Result<Self, SpecError> {
        let features = names
            .iter()
            .map(|name| Feature::parse(name))
            .collect::<Result<Vec<_>, _>>()?;
        let spec = Self {
            length,
            features,
            mean,
            std,
        };
        spec.validate()?;
        Ok(spec)
    }

    pub fn validate(&self) -> Result<(), SpecError> {
        if self.length == 0 {
            return Err(SpecError::ZeroLength);
        }
        if self.features.is_empty() {
            return Err(SpecError::NoFeatures);
        }
        if self.mean.len() != self.features.len() || self.std.len() != self.features.len() {
            return Err(SpecError::LengthMismatch {
                features: self.features.len(),
                mean: self.mean.len(),
                std: self.std.len(),
            });
        }
        for ((&feature, &mean), &std) in self.features.iter().zip(&self.mean).zip(&self.std) {
            if !mean.is_finite() {
                return Err(SpecError::InvalidMean {
                    feature,
                    value: mean,
                });
            }
            if !(std.is_finite() && std > 0.0) {
                return Err(SpecError::InvalidStd {
                    feature,
                    value: std,
                });
            }
        }
        let too_large = SpecError::TooLarge {
            length: self.length,
            features: self.features.len(),
        };
        self.length
            .checked_mul(2)
            .and_then(|rows| rows.checked_mul(self.features.len()))
            .ok_or(too_large)?;
        Ok(())
    }

    /// Values per row.
    pub fn width(&self) -> usize {
        self.features.len()
    }
}

/// A sliding window of the most recent `spec.length` normalised rows.
#[derive(Debug, Clone)]
pub struct Window {
    spec: WindowSpec,
    /// The feature of each column (read with [`ResidualStep::get`]).
    columns: Vec<Feature>,
    /// `2 × length` rows of `width` values.
    buffer: Vec<f32>,
    /// Row (in `0..length`) the next push writes; once full, also the oldest.
    next_row: usize,
    filled: usize,
}

impl Window {
    /// Validate `spec` and allocate the window's storage (the only allocation).
    pub fn new(spec: WindowSpec) -> Result<Self, SpecError> {
        spec.validate()?;
        let columns = spec.features.clone();
        let buffer = vec![0.0; 2 * spec.length * spec.width()];
        Ok(Self {
            spec,
            columns,
            buffer,
            next_row: 0,
            filled: 0,
        })
    }

    /// Append one step: select the spec's features, normalise `(x − mean) / std`
    /// and store the row twice. O(1), no allocation.
    pub fn push(&mut self, step: &ResidualStep) {
        let width = self.spec.width();
        let length = self.spec.length;
        let first = self.next_row * width;
        let second = (self.next_row + length) * width;
        for (column, ((&feature, &mean), &std)) in self
            .columns
            .iter()
            .zip(&self.spec.mean)
            .zip(&self.spec.std)
            .enumerate()
        {
            let raw = step.get(feature);
            let value = (raw - mean) / std;
            if let Some(slot) = self.buffer.get_mut(first + column) {
                *slot = value;
            }
            if let Some(slot) = self.buffer.get_mut(second + column) {
                *slot = value;
            }
        }
        self.next_row = (self.next_row + 1) % length;
        self.filled = (self.filled + 1).min(length);
    }

    /// Empty the window (after a segment reset); storage is kept.
    pub fn reset(&mut self) {
        self.next_row = 0;
        self.filled = 0;
    }

    /// Rows pushed since the last reset, at most `length`.
    pub fn len(&self) -> usize {
        self.filled
    }

    pub fn is_empty(&self) -> bool {
        self.filled == 0
    }

    pub fn is_full(&self) -> bool {
        self.filled == self.spec.length
    }

    pub fn spec(&self) -> &WindowSpec {
        &self.spec
    }

    /// The most recently pushed (normalised) row, `None` while empty. Lets a consumer that
    /// carries its own state across rows (a streaming classifier) read each row once.
    pub fn latest_row(&self) -> Option<&[f32]> {
        if self.filled == 0 {
            return None;
        }
        let width = self.spec.width();
        let length = self.spec.length;
        let row = (self.next_row + length - 1) % length;
        self.buffer.get(row * width..(row + 1) * width)
    }

    /// Every row pushed since the last reset (at most `length`), oldest first, row-major, as
    /// one contiguous slice: empty while the window is. Lets a streaming consumer that fell
    /// behind catch up on what the window holds.
    pub fn rows(&self) -> &[f32] {
        let width = self.spec.width();
        let end = self.next_row + self.spec.length;
        self.buffer
            .get((end - self.filled) * width..end * width)
            .unwrap_or(&[])
    }

    /// The last `length` rows, oldest first, row-major `[length × width]`, as
    /// one contiguous slice. `None` until the window is full.
    pub fn as_contiguous(&self) -> Option<&[f32]> {
        self.is_full().then(|| self.rows())
    }
}

// Ensure the feature index space and FEATURE_COUNT agree (compile-time).
const _: () = assert!(Feature::ALL.len() == FEATURE_COUNT);

#[cfg(test)]
mod tests {
    use super::*;

    fn step(time_s: f64, base: f32) -> ResidualStep {
        ResidualStep::new(time_s, std::array::from_fn(|i| base + i as f32 * 0.1))
    }

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn spec_rejects_unknown_names_and_bad_statistics() {
        let err = WindowSpec::from_names(3, &names(&["roll", "bank"]), vec![0.0; 2], vec![1.0; 2])
            .unwrap_err();
        assert_eq!(err, SpecError::UnknownFeature("bank".into()));
        assert!(err.to_string().contains("bank"));
        let err =
            WindowSpec::from_names(3, &names(&["roll"]), vec![0.0; 2], vec![1.0]).unwrap_err();
        assert!(matches!(err, SpecError::LengthMismatch { .. }));
        let err = WindowSpec::from_names(3, &names(&["yaw"]), vec![0.0], vec![0.0]).unwrap_err();
        assert_eq!(
            err,
            SpecError::InvalidStd {
                feature: Feature::Yaw,
                value: 0.0
            }
        );
        let err = WindowSpec::from_names(0, &names(&["yaw"]), vec![0.0], vec![1.0]).unwrap_err();
        assert_eq!(err, SpecError::ZeroLength);
        let err = WindowSpec::from_names(2, &[], vec![], vec![]).unwrap_err();
        assert_eq!(err, SpecError::NoFeatures);
        let bad_mean = WindowSpec {
            length: 2,
            features: vec![Feature::Roll],
            mean: vec![f32::NAN],
            std: vec![1.0],
        };
        assert!(matches!(
            Window::new(bad_mean),
            Err(SpecError::InvalidMean { .. })
        ));
    }

    #[test]
    fn rows_are_selected_normalised_and_ordered_oldest_first() {
        let spec = WindowSpec::from_names(
            3,
            &names(&["yaw_rate", "roll"]),
            vec![1.0, 0.5],
            vec![2.0, 0.25],
        )
        .unwrap();
        let mut window = Window::new(spec).unwrap();
        assert!(window.is_empty());
        for i in 0..3 {
            assert!(
                window.as_contiguous().is_none(),
                "not full after {i} pushes"
            );
            window.push(&step(i as f64, i as f32));
        }
        assert!(window.is_full());
        let expect_row = |base: f32| [(base + 0.5 - 1.0) / 2.0, (base - 0.5) / 0.25];
        let flat: Vec<f32> = [0.0, 1.0, 2.0]
            .iter()
            .flat_map(|&b| expect_row(b))
            .collect();
        assert_slices_close(window.as_contiguous().unwrap(), &flat);
        // Keep sliding past several wraparounds.
        for i in 3..11 {
            window.push(&step(i as f64, i as f32));
            let flat: Vec<f32> = (i - 2..=i).flat_map(|b| expect_row(b as f32)).collect();
            assert_slices_close(window.as_contiguous().unwrap(), &flat);
            assert_eq!(window.len(), 3);
        }
    }

    #[test]
    fn latest_row_is_the_last_push_across_wraparounds_and_resets() {
        let spec = WindowSpec::from_names(3, &names(&["roll"]), vec![0.0], vec![1.0]).unwrap();
        let mut window = Window::new(spec).unwrap();
        assert!(window.latest_row().is_none());
        for i in 0..8 {
            window.push(&step(i as f64, i as f32));
            assert_slices_close(window.latest_row().unwrap(), &[i as f32]);
            if window.is_full() {
                let rows = window.as_contiguous().unwrap();
                assert_eq!(window.latest_row().unwrap(), &rows[rows.len() - 1..]);
            }
        }
        window.reset();
        assert!(window.latest_row().is_none());
        window.push(&step(9.0, 42.0));
        assert_slices_close(window.latest_row().unwrap(), &[42.0]);
    }

    #[test]
    fn rows_are_everything_since_the_reset_oldest_first_while_filling_and_after_wrapping() {
        let spec = WindowSpec::from_names(3, &names(&["roll"]), vec![0.0], vec![1.0]).unwrap();
        let mut window = Window::new(spec).unwrap();
        assert!(window.rows().is_empty());
        for i in 0..8usize {
            window.push(&step(i as f64, i as f32));
            let expected: Vec<f32> = (i.saturating_sub(2)..=i).map(|b| b as f32).collect();
            assert_slices_close(window.rows(), &expected);
        }
        assert_eq!(Some(window.rows()), window.as_contiguous());
        window.reset();
        assert!(window.rows().is_empty());
        window.push(&step(9.0, 42.0));
        assert_slices_close(window.rows(), &[42.0]);
    }

    #[test]
    fn reset_requires_a_full_length_again() {
        let spec = WindowSpec::from_names(4, &names(&["pitch"]), vec![0.0], vec![1.0]).unwrap();
        let mut window = Window::new(spec).unwrap();
        for i in 0..6 {
            window.push(&step(i as f64, i as f32));
        }
        window.reset();
        assert!(window.is_empty() && window.as_contiguous().is_none());
        for i in 0..4 {
            assert!(!window.is_full());
            window.push(&step(i as f64, 100.0 + i as f32));
            assert_eq!(window.len(), i + 1);
        }
        let expected: Vec<f32> = (0..4).map(|i| 100.0 + i as f32 + 0.1).collect();
        assert_slices_close(window.as_contiguous().unwrap(), &expected);
        assert_eq!(window.spec().length, 4);
    }

    fn assert_slices_close(got: &[f32], want: &[f32]) {
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-5, "{got:?} vs {want:?}");
        }
    }
}
