//! Deterministic randomness. Every random choice in the crate draws from a ChaCha8 stream whose
//! seed is derived from the run seed plus a tag naming the purpose and the indices of the thing
//! being drawn for. Nothing depends on the order in which threads finish, so a run reproduces
//! bit for bit whatever the thread count.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Purposes, mixed into derived seeds so different uses of one run seed never share a stream.
pub(crate) mod tag {
    pub const FLIGHT: u64 = 1;
    pub const FAULT: u64 = 2;
    pub const SPLIT: u64 = 3;
    pub const BALANCE: u64 = 4;
    pub const AUGMENT: u64 = 5;
    pub const PARTIAL: u64 = 8;
    pub const REALLOCATED: u64 = 9;
    #[cfg(feature = "training")]
    pub const INIT: u64 = 6;
    #[cfg(feature = "training")]
    pub const SHUFFLE: u64 = 7;
}

/// SplitMix64's finalizer: a bijection on u64 with good avalanche.
pub(crate) fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A seed for `parts` under `base`. For a fixed prefix the result is a bijection of the last
/// part, so e.g. the flight seeds of one dataset are all distinct.
pub(crate) fn derive(base: u64, parts: &[u64]) -> u64 {
    parts
        .iter()
        .fold(splitmix64(base), |h, &p| splitmix64(h ^ splitmix64(p)))
}

/// A generator for `parts` under `base`.
pub(crate) fn rng(base: u64, parts: &[u64]) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(derive(base, parts))
}

/// Fisher-Yates shuffle. Indices are drawn as u64 so the result does not depend on the
/// platform's pointer width.
pub(crate) fn shuffle<T>(items: &mut [T], rng: &mut ChaCha8Rng) {
    for i in (1..items.len()).rev() {
        let j = rng.random_range(0..=i as u64) as usize;
        items.swap(i, j);
    }
}

/// `count` indices from `0..n`: without replacement while possible, then (when `count > n`)
/// topped up by drawing with replacement. Returned in ascending order.
pub(crate) fn choose(n: usize, count: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    if n == 0 {
        return Vec::new();
    }
    let mut pool: Vec<usize> = (0..n).collect();
    let distinct = count.min(n);
    // Partial Fisher-Yates: the first `distinct` slots end up a uniform sample.
    for i in 0..distinct {
        let j = rng.random_range(i as u64..n as u64) as usize;
        pool.swap(i, j);
    }
    let mut chosen = pool[..distinct].to_vec();
    for _ in distinct..count {
        chosen.push(rng.random_range(0..n as u64) as usize);
    }
    chosen.sort_unstable();
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_seeds_differ_by_part_and_reproduce() {
        let seeds: Vec<u64> = (0..1000).map(|i| derive(7, &[tag::FLIGHT, i])).collect();
        let mut unique = seeds.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), seeds.len());
        assert_eq!(seeds[3], derive(7, &[tag::FLIGHT, 3]));
        assert_ne!(derive(7, &[tag::FLIGHT, 3]), derive(8, &[tag::FLIGHT, 3]));
        assert_ne!(derive(7, &[tag::FLIGHT, 3]), derive(7, &[tag::FAULT, 3]));
    }

    #[test]
    fn choose_is_distinct_until_exhausted() {
        let mut r = rng(1, &[]);
        let picked = choose(10, 6, &mut r);
        assert_eq!(picked.len(), 6);
        assert!(picked.windows(2).all(|w| w[0] < w[1]));
        let topped = choose(4, 9, &mut r);
        assert_eq!(topped.len(), 9);
        for i in 0..4 {
            assert!(
                topped.contains(&i),
                "every candidate is used before any repeats"
            );
        }
        assert!(choose(0, 5, &mut r).is_empty());
    }

    #[test]
    fn shuffle_is_a_permutation() {
        let mut items: Vec<u32> = (0..50).collect();
        shuffle(&mut items, &mut rng(3, &[]));
        assert_ne!(items, (0..50).collect::<Vec<_>>());
        items.sort_unstable();
        assert_eq!(items, (0..50).collect::<Vec<_>>());
    }
}
