//! Numeric kernels: the dot product every gate row reduces to, the activations, and softmax.
//!
//! Written as plain safe loops shaped so LLVM vectorizes them without `unsafe` or intrinsics.

/// Accumulator lanes in [`dot`]. Eight f32 fill one AVX register (two SSE/NEON registers). Fused
/// rows are zero-padded to a multiple of this, so the hot loop has no scalar tail.
pub(crate) const LANES: usize = 8;

/// Rounds `len` up to a whole number of [`LANES`].
pub(crate) fn padded_len(len: usize) -> usize {
    len.div_ceil(LANES) * LANES
}

/// Dot product with `LANES` independent partial sums.
///
/// Floating-point addition is not associative, so LLVM may not vectorize a single running sum
/// (it would change the result). Keeping `LANES` explicit partial sums gives it permission: the
/// lane loop maps one-to-one onto a vector multiply-add. Operating on `[f32; LANES]` arrays from
/// `as_chunks` also removes every bounds check from the loop.
#[inline]
pub(crate) fn dot(a: &[f32], b: &[f32]) -> f32 {
    let (a_chunks, a_tail) = a.as_chunks::<LANES>();
    let (b_chunks, b_tail) = b.as_chunks::<LANES>();
    let mut partial = [0.0f32; LANES];
    for (a_chunk, b_chunk) in a_chunks.iter().zip(b_chunks) {
        for ((acc, x), y) in partial.iter_mut().zip(a_chunk).zip(b_chunk) {
            *acc += x * y;
        }
    }
    let tail: f32 = a_tail.iter().zip(b_tail).map(|(x, y)| x * y).sum();
    partial.iter().sum::<f32>() + tail
}

/// Logistic sigmoid. `exp(-x)` overflows to +inf for very negative `x`, giving exactly 0, which
/// is the correct limit; NaN propagates.
#[inline]
pub(crate) fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// Numerically stable softmax: subtracting the maximum keeps every `exp` argument <= 0, so no
/// term overflows however large the logits are. Non-finite logits yield NaN probabilities
/// rather than a panic.
pub(crate) fn softmax(logits: &[f32], probs: &mut [f32]) {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut sum = 0.0f32;
    for (p, &z) in probs.iter_mut().zip(logits) {
        *p = (z - max).exp();
        sum += *p;
    }
    // A NaN logit is skipped by `f32::max` but still poisons its own term and thus `sum`.
    let inv = 1.0 / sum;
    for p in probs.iter_mut() {
        *p *= inv;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dot_matches_naive_for_every_tail_length() {
        for len in 0..(3 * LANES + 1) {
            let a: Vec<f32> = (0..len).map(|i| (i as f32 * 0.37).sin()).collect();
            let b: Vec<f32> = (0..len).map(|i| (i as f32 * 0.91).cos()).collect();
            let naive: f64 = a.iter().zip(&b).map(|(x, y)| f64::from(x * y)).sum();
            assert!((f64::from(dot(&a, &b)) - naive).abs() < 1e-5, "len {len}");
        }
    }

    #[test]
    fn softmax_survives_huge_logits_and_sums_to_one() {
        let logits = [1000.0, 999.0, -1000.0];
        let mut probs = [0.0; 3];
        softmax(&logits, &mut probs);
        assert!(probs.iter().all(|p| p.is_finite()));
        assert!((probs.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        let e = (-1.0f32).exp();
        assert!((probs[0] - 1.0 / (1.0 + e)).abs() < 1e-6);
        assert_eq!(probs[2], 0.0);
    }

    #[test]
    fn softmax_propagates_nan_without_panicking() {
        let mut probs = [0.0; 2];
        softmax(&[f32::NAN, 1.0], &mut probs);
        assert!(probs.iter().all(|p| p.is_nan()));
    }

    #[test]
    fn sigmoid_limits() {
        assert_eq!(sigmoid(-200.0), 0.0);
        assert_eq!(sigmoid(200.0), 1.0);
        assert!((sigmoid(0.0) - 0.5).abs() < 1e-7);
        assert!(sigmoid(f32::NAN).is_nan());
    }
}
