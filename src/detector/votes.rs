//! Votes: runs of consecutive confident outputs, a locator's evidence, the top class of an
//! output.

/// A run of consecutive votes for one class (region index or locator class).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Run {
    pub(super) target: usize,
    pub(super) votes: u32,
    pub(super) first_time_s: f64,
}

impl Run {
    /// The run after one more classification: extended by a vote for the same target, restarted
    /// by a vote for another, ended by no vote.
    pub(super) fn after(run: Option<Run>, vote: Option<usize>, time_s: f64) -> Option<Run> {
        match (run, vote) {
            (Some(run), Some(target)) if run.target == target => Some(Run {
                votes: run.votes.saturating_add(1),
                ..run
            }),
            (_, Some(target)) => Some(Run {
                target,
                votes: 1,
                first_time_s: time_s,
            }),
            (_, None) => None,
        }
    }
}

/// What one region's locator has said so far (its probability sums live in
/// `Detector::locator_sums`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct LocatorEvidence {
    /// Index into `partition.regions` (and `locators`).
    pub(super) region: usize,
    /// Locator runs with finite output so far.
    pub(super) runs: u32,
    pub(super) streak: Option<Run>,
    /// Consecutive runs naming one motor with `locator_steady_confidence`.
    pub(super) steady: Option<Run>,
}

impl LocatorEvidence {
    pub(super) fn none(region: usize) -> Self {
        Self {
            region,
            runs: 0,
            streak: None,
            steady: None,
        }
    }
}

/// Index and value of the largest probability (first one on ties), or `None` when any is not
/// finite: such an output carries no evidence.
pub(super) fn top_class(probabilities: &[f32]) -> Option<(usize, f32)> {
    top_class_among(probabilities, |_| true)
}

/// [`top_class`] over the classes `eligible` keeps; still `None` when any output is not finite.
pub(super) fn top_class_among(
    probabilities: &[f32],
    eligible: impl Fn(usize) -> bool,
) -> Option<(usize, f32)> {
    let mut best: Option<(usize, f32)> = None;
    for (index, &p) in probabilities.iter().enumerate() {
        if !p.is_finite() {
            return None;
        }
        if eligible(index) && best.is_none_or(|(_, top)| p > top) {
            best = Some((index, p));
        }
    }
    best
}
