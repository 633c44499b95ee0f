//! Which candidate windows a class keeps: uniform, with a share from a subset (the onset
//! windows, the hardest negatives), ranked.
//!
//! Every choice draws from the seeded generator it is given and sorts what it returns, so a
//! dataset never depends on the order candidates were found in.

use crate::seeds;

/// `want` of `pool_len` candidates: `fraction` of them from `subset` (indices into the pool:
/// the windows ending soon after the failure, the hardest negatives), the rest uniformly
/// from all. The uniform part is drawn first.
pub(crate) fn choose_with_share(
    pool_len: usize,
    subset: &[usize],
    want: usize,
    fraction: f64,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Vec<usize> {
    let share = (want as f64 * fraction).round() as usize;
    let mut chosen = seeds::choose(pool_len, want.saturating_sub(share), rng);
    chosen.extend(
        seeds::choose(subset.len(), share, rng)
            .into_iter()
            .map(|i| subset[i]),
    );
    chosen.sort_unstable();
    chosen
}

/// Indices ordered by descending score; ties broken by index, so the order (and the dataset)
/// never depends on the sort.
pub(crate) fn rank_descending(mut scored: Vec<(f64, usize)>) -> Vec<usize> {
    scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    scored.into_iter().map(|(_, i)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_early_share_comes_from_the_early_windows_and_the_rest_from_all() {
        // 1,000 candidates of which the first 50 end early: uniformly, ~5 % of a choice would
        // be early; with half drawn from them, at least half is.
        let early: Vec<usize> = (0..50).collect();
        let mut rng = seeds::rng(3, &[]);
        let chosen = choose_with_share(1000, &early, 200, 0.5, &mut rng);
        assert_eq!(chosen.len(), 200);
        let early_chosen = chosen.iter().filter(|&&i| i < 50).count();
        assert!(early_chosen >= 100, "{early_chosen} early of 200");
        assert!(
            chosen.iter().any(|&i| i >= 50),
            "the rest is uniform over all"
        );
        assert!(chosen.windows(2).all(|w| w[0] <= w[1]), "sorted");
        assert!(chosen.iter().all(|&i| i < 1000));
    }

    #[test]
    fn no_early_share_is_the_uniform_choice() {
        let early = [1, 2, 3];
        let uniform = seeds::choose(100, 30, &mut seeds::rng(5, &[]));
        let chosen = choose_with_share(100, &early, 30, 0.0, &mut seeds::rng(5, &[]));
        assert_eq!(chosen, uniform);
    }

    #[test]
    fn ranking_is_by_score_then_index() {
        let ranked = rank_descending(vec![(1.0, 0), (3.0, 1), (1.0, 2), (2.0, 3)]);
        assert_eq!(ranked, vec![1, 3, 0, 2]);
    }
}
