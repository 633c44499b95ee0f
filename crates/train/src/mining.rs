//! Hard no-fault windows: which of the many no-fault candidates a model is shown.
//!
//! Uniform sampling leaves the windows that look most like a failure (aggressive manoeuvres,
//! start-up and gust transients) too rare to be learned, so part of every no-fault class is
//! drawn from its hardest candidates. Without a miner, hard means large roll/pitch residual
//! energy. With one, a region model trained before scores a uniform sample and its most
//! suspicious windows are taken: for the region model, those it gives the highest fault
//! probability (1 − p(no fault)), so a previous model's false alarms are what the next one is
//! shown more of; for region R's locator, those it gives the highest probability of R, which
//! are the windows on which the cascade would confirm R and ask that locator about a motor
//! that has not failed.

use rotorfdi_lstm::{Model, ModelRole};
use rotorfdi_residual::Feature;

use crate::config::MINING_SAMPLE_FACTOR;
use crate::flights::FlightSet;
use crate::sampling;
use crate::seeds;
use crate::windows::WindowRef;

/// What a miner ranks candidates by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Suspicion {
    /// Any fault: 1 − p(no fault), for the region model's own no-fault class.
    AnyFault,
    /// This region: p(region), for the region's locator.
    Region(u32),
}

/// Where the hard windows are drawn from and how many.
pub(crate) struct HardShare<'a> {
    pub(crate) set: &'a FlightSet,
    /// The candidates, all `window` steps long.
    pub(crate) pool: &'a [WindowRef],
    pub(crate) window: usize,
    /// Share of the windows wanted that are hard.
    pub(crate) fraction: f64,
    pub(crate) suspicion: Suspicion,
}

/// `want` candidates of `share.pool`: `share.fraction` of them hard, the rest uniformly from
/// all. Hard means, without a miner, uniformly from the quarter with the largest roll/pitch
/// residual energy; with one, the windows it finds most suspicious in a uniform sample.
pub(crate) fn choose_with_hard_negatives(
    share: &HardShare<'_>,
    want: usize,
    miner: Option<&Miner>,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Vec<usize> {
    let HardShare {
        set,
        pool,
        window,
        fraction,
        suspicion,
    } = *share;
    let rows_of =
        |w: &WindowRef| &set.flights[w.flight].segments[w.segment].steps[w.start..][..window];
    let Some(miner) = miner else {
        let (roll, pitch) = (Feature::Roll.column(), Feature::Pitch.column());
        let energy = |w: &WindowRef| -> f64 {
            rows_of(w)
                .iter()
                .map(|r| f64::from(r[roll]).powi(2) + f64::from(r[pitch]).powi(2))
                .sum()
        };
        let ranked = sampling::rank_descending(pool.iter().map(energy).zip(0..).collect());
        let quarter = &ranked[..pool.len().div_ceil(4)];
        return sampling::choose_with_share(pool.len(), quarter, want, fraction, rng);
    };
    let hard_want = (want as f64 * fraction).round() as usize;
    let mut chosen = seeds::choose(pool.len(), want.saturating_sub(hard_want), rng);
    // Distinct candidates; a pool too small for the factor is scored whole.
    let sample_size = hard_want
        .saturating_mul(MINING_SAMPLE_FACTOR)
        .min(pool.len());
    let sample = seeds::choose(pool.len(), sample_size, rng);
    let class = match suspicion {
        Suspicion::AnyFault => None,
        Suspicion::Region(number) => miner.class_of(number),
    };
    let mut model = miner.model.clone();
    // The miner reads the most recent steps of a longer window (a locator's 150 against the
    // region model's 130), as the cascade does when both look at the same moment.
    let length = miner.model.meta().window.clamp(1, window);
    let mut buffer = Vec::with_capacity(length * miner.columns.len());
    let scored = sample
        .iter()
        .map(|&i| {
            buffer.clear();
            for row in &rows_of(&pool[i])[window - length..] {
                buffer.extend(miner.columns.iter().map(|&c| row[c]));
            }
            let score = model.classify_raw_window(&buffer).ok().and_then(|p| {
                Some(match class {
                    None => 1.0 - f64::from(*p.get(miner.no_fault_class)?),
                    Some(class) => f64::from(*p.get(class)?),
                })
            });
            (score.unwrap_or(0.0), i)
        })
        .collect();
    // A pool smaller than the hard windows wanted repeats them, hardest first.
    let ranked = sampling::rank_descending(scored);
    chosen.extend(ranked.iter().copied().cycle().take(hard_want));
    chosen.sort_unstable();
    chosen
}

/// A region model used to mine hard no-fault windows, with where its inputs and its no-fault
/// output are.
#[derive(Debug, Clone)]
pub struct Miner {
    model: Model,
    /// Step-row column of each model input, in the model's feature order.
    columns: Vec<usize>,
    no_fault_class: usize,
}

impl Miner {
    /// The class that stands for region `number`, if the model has one.
    fn class_of(&self, number: u32) -> Option<usize> {
        self.model
            .meta()
            .class_targets
            .iter()
            .position(|t| *t == Some(number))
    }

    /// Checks that `model` is a region model over residual features (any of them, in any
    /// order) with a no-fault class; the message says what is wrong otherwise.
    pub fn new(model: Model) -> Result<Miner, String> {
        let meta = model.meta();
        if meta.role != ModelRole::Region {
            return Err(format!("is a {:?} model, not a region model", meta.role));
        }
        let columns = meta
            .features
            .iter()
            .map(|name| {
                Feature::parse(name)
                    .map(Feature::column)
                    .map_err(|e| format!("has an input of another kind: {e}"))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let no_fault_class = meta
            .class_targets
            .iter()
            .position(Option::is_none)
            .ok_or("has no no-fault class")?;
        Ok(Miner {
            model,
            columns,
            no_fault_class,
        })
    }
}
