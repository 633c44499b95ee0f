//! Numeric kernels: the dot product of the dense layer, the activations, and softmax (the gate
//! product itself is blocked by rows in `model.rs`).
//!
//! Written as plain safe loops shaped so LLVM vectorizes them without `unsafe` or intrinsics.

/// Accumulator lanes in [`dot`]. Eight f32 fill one AVX register (two SSE/NEON registers).
pub(crate) const LANES: usize = 8;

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

/// `e^x` for `f32`, branch-free so loops over it vectorize (the standard library's `exp` is an
/// opaque libm call, one element at a time, and was a third of an LSTM step at hidden 32).
///
/// Cody–Waite range reduction `x = n ln 2 + r`, `|r| <= ln 2 / 2`, then Cephes' degree-6
/// polynomial for `e^r` (relative error about 2e-7), scaled by `2^n` built in the exponent bits.
/// Inputs are clamped to `[-87, 88]`, where `2^n` stays a normal float: below, the result is
/// about 1.6e-38 rather than 0; above, about 1.65e38 rather than infinity. Both are far outside
/// what a gate needs. NaN stays NaN.
#[inline]
pub(crate) fn exp(x: f32) -> f32 {
    const LOG2_E: f32 = std::f32::consts::LOG2_E;
    // ln 2 split into a part exact in a few bits and the remainder, so `n * LN2_HI` is exact.
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // 1.5 * 2^23: adding it rounds to the nearest integer and leaves that integer in the low
    // mantissa bits.
    const SHIFTER: f32 = 12_582_912.0;
    // `f32::clamp` passes NaN through.
    let x = x.clamp(-87.0, 88.0);
    let shifted = x * LOG2_E + SHIFTER;
    let n = shifted - SHIFTER;
    let r = x - n * LN2_HI - n * LN2_LO;
    let mut p = 1.987_569_1e-4_f32;
    p = p * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 1.666_666_5e-1;
    p = p * r + 0.5;
    let e_r = p * r * r + r + 1.0;
    let n_int = (shifted.to_bits() as i32).wrapping_sub(SHIFTER.to_bits() as i32);
    let scale = f32::from_bits((n_int.wrapping_add(127) as u32) << 23);
    e_r * scale
}

/// Logistic sigmoid `1 / (1 + e^-x)`; NaN propagates.
#[inline]
pub(crate) fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// `tanh x = 2 sigmoid(2x) - 1`: absolute error about 1e-7 (relative error grows for
/// `|x| < 1e-3`, where the value itself is tiny), which is what the gates need.
#[inline]
pub(crate) fn tanh(x: f32) -> f32 {
    2.0 * sigmoid(2.0 * x) - 1.0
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
        assert!(sigmoid(-200.0) < 1e-37);
        assert_eq!(sigmoid(200.0), 1.0);
        assert!((sigmoid(0.0) - 0.5).abs() < 1e-7);
        assert!(sigmoid(f32::NAN).is_nan());
        assert!(tanh(f32::NAN).is_nan());
        assert_eq!(tanh(50.0), 1.0);
        assert_eq!(tanh(-50.0), -1.0);
    }

    #[test]
    fn exp_sigmoid_and_tanh_match_the_standard_library() {
        let mut worst_exp = 0.0f64;
        let mut worst_sigmoid = 0.0f64;
        let mut worst_tanh = 0.0f64;
        for i in -200_000..=200_000 {
            let x = i as f32 * 4e-4; // [-80, 80] in steps of 4e-4
            let reference = f64::from(x).exp();
            worst_exp = worst_exp.max(((f64::from(exp(x)) - reference) / reference).abs());
            let s = 1.0 / (1.0 + (-f64::from(x)).exp());
            worst_sigmoid = worst_sigmoid.max((f64::from(sigmoid(x)) - s).abs());
            worst_tanh = worst_tanh.max((f64::from(tanh(x)) - f64::from(x).tanh()).abs());
        }
        assert!(worst_exp < 5e-7, "exp relative error {worst_exp:e}");
        assert!(
            worst_sigmoid < 2e-7,
            "sigmoid absolute error {worst_sigmoid:e}"
        );
        assert!(worst_tanh < 4e-7, "tanh absolute error {worst_tanh:e}");
        // The clamps: tiny and huge but finite, and ordered.
        assert!(exp(-1000.0) > 0.0 && exp(-1000.0) < 2e-38);
        assert!(exp(1000.0).is_finite() && exp(1000.0) > 1e38);
        assert!(exp(f32::NAN).is_nan());
    }
}
