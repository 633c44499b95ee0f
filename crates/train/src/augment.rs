//! The training split's augmentation (the paper's amplitude scaling plus noise) and the
//! per-feature statistics that normalize every split.

use rand::RngExt;
use rand_distr::StandardNormal;

use crate::config::DatasetConfig;
use crate::dataset::Dataset;
use crate::seeds::{self, tag};

/// Scales each training window by its own factor and adds Gaussian noise, each window from its
/// own seed, so the result does not depend on processing order.
pub(crate) fn augment(train: &mut Dataset, config: &DatasetConfig, task_id: u64) {
    let aug = config.augmentation;
    let (_, raw_std) = feature_stats(train);
    let sigma: Vec<f64> = raw_std
        .iter()
        .map(|&s| f64::from(s) * aug.noise_std_fraction)
        .collect();
    let f = train.num_features;
    let n = train.window_len();
    if n == 0 {
        return;
    }
    for (i, window) in train.data.chunks_exact_mut(n).enumerate() {
        let mut rng = seeds::rng(config.seed, &[tag::AUGMENT, task_id, i as u64]);
        let scale = if aug.scale_max > aug.scale_min {
            rng.random_range(aug.scale_min..=aug.scale_max)
        } else {
            aug.scale_min
        };
        for (j, value) in window.iter_mut().enumerate() {
            let noise: f64 = rng.sample(StandardNormal);
            *value = (f64::from(*value) * scale + noise * sigma[j % f]) as f32;
        }
    }
}

/// Per-feature mean and standard deviation over every step of every window. A feature with no
/// spread (or no data) gets std 1 so normalization stays finite.
pub fn feature_stats(dataset: &Dataset) -> (Vec<f32>, Vec<f32>) {
    let f = dataset.num_features;
    let mut sum = vec![0.0f64; f];
    let mut sum_sq = vec![0.0f64; f];
    for row in dataset.data.chunks_exact(f.max(1)) {
        for ((s, q), &x) in sum.iter_mut().zip(&mut sum_sq).zip(row) {
            *s += f64::from(x);
            *q += f64::from(x) * f64::from(x);
        }
    }
    let rows = (dataset.data.len() / f.max(1)) as f64;
    let mut mean = vec![0.0f32; f];
    let mut std = vec![1.0f32; f];
    if rows > 0.0 {
        for k in 0..f {
            let m = sum[k] / rows;
            let var = (sum_sq[k] / rows - m * m).max(0.0);
            mean[k] = m as f32;
            let s = var.sqrt() as f32;
            std[k] = if s.is_finite() && s > 1e-9 { s } else { 1.0 };
        }
    }
    (mean, std)
}
