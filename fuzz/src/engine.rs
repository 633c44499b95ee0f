//! The campaign loop: seeds first, then systematic truncations interleaved with random
//! mutations, every run inside `catch_unwind`, crashing inputs saved.

use std::cell::RefCell;
use std::collections::BTreeSet;
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::Once;
use std::time::{Duration, Instant};

use crate::mutate::{Entry, Mutator};
use crate::rng::Rng;
use crate::targets::Target;

/// How long a campaign may run: whichever limit comes first.
#[derive(Debug, Clone, Copy, Default)]
pub struct Budget {
    /// At most this many executions (seeds included).
    pub executions: Option<u64>,
    /// At most this much wall time.
    pub time: Option<Duration>,
}

/// Settings of one campaign.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// Seeds the stream of mutations, so a campaign can be replayed exactly.
    pub seed: u64,
    /// When to stop.
    pub budget: Budget,
    /// Inputs are cut to this length after mutation.
    pub max_input_len: usize,
    /// Where crashing inputs go (`<dir>/<target>/`); `None` keeps them in memory only.
    pub crash_dir: Option<PathBuf>,
    /// The corpus grows by at most this many mutants (inputs that reached a new outcome).
    pub max_new_entries: usize,
    /// Write every input here before running it, so an input that aborts the process (memory
    /// exhaustion, stack overflow: nothing `catch_unwind` can stop) is left behind. Slow.
    pub last_input: Option<PathBuf>,
}

impl Default for Campaign {
    fn default() -> Self {
        Self {
            seed: 1,
            budget: Budget::default(),
            max_input_len: 1 << 20,
            crash_dir: None,
            max_new_entries: 256,
            last_input: None,
        }
    }
}

/// One input that made the target panic.
#[derive(Debug, Clone)]
pub struct Crash {
    /// The panic message with its source location.
    pub message: String,
    /// The input.
    pub input: Vec<u8>,
    /// Where it was saved, when the campaign has a crash folder.
    pub saved: Option<PathBuf>,
    /// Why saving failed, if it did.
    pub save_error: Option<String>,
}

/// What a campaign did.
#[derive(Debug, Clone)]
pub struct Report {
    /// The target.
    pub target: Target,
    /// Executions, seeds included.
    pub executions: u64,
    /// Seeds the campaign started from.
    pub seeds: usize,
    /// Systematic truncations (every record boundary and mid-record) that were run.
    pub truncations: u64,
    /// Distinct outcomes (`ok`, error classes) seen.
    pub outcomes: usize,
    /// Corpus size at the end (seeds plus kept mutants).
    pub corpus: usize,
    /// Crashes, one per distinct panic location.
    pub crashes: Vec<Crash>,
    /// Wall time spent.
    pub elapsed: Duration,
}

thread_local! {
    /// Set while a target runs on this thread; the panic hook then records instead of printing.
    static CAPTURE: RefCell<Option<Option<String>>> = const { RefCell::new(None) };
}

/// Installs (once per process) a panic hook that, on threads running a target, stores the
/// message instead of printing it, and leaves every other panic to the previous hook.
fn install_panic_hook() {
    static INSTALL: Once = Once::new();
    INSTALL.call_once(|| {
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            let captured = CAPTURE.with(|slot| {
                let mut slot = slot.borrow_mut();
                match slot.as_mut() {
                    Some(message) => {
                        *message = Some(info.to_string());
                        true
                    }
                    None => false,
                }
            });
            if !captured {
                previous(info);
            }
        }));
    });
}

/// Runs `target` once; `Err` carries the panic message.
pub fn run_caught(target: Target, input: &[u8]) -> Result<String, String> {
    install_panic_hook();
    CAPTURE.with(|slot| *slot.borrow_mut() = Some(None));
    let result = panic::catch_unwind(AssertUnwindSafe(|| target.run(input)));
    let message = CAPTURE.with(|slot| slot.borrow_mut().take().flatten());
    result.map_err(|_| message.unwrap_or_else(|| "panic without a message".into()))
}

/// Where the panic happened, for deduplication: the `at file:line:col` part if present.
fn panic_location(message: &str) -> &str {
    message
        .lines()
        .next()
        .and_then(|first| first.rsplit_once(" at "))
        .map_or(message, |(_, location)| location)
}

/// FNV-1a, for stable crash file names.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xCBF2_9CE4_8422_2325, |hash, &b| {
        (hash ^ u64::from(b)).wrapping_mul(0x0100_0000_01B3)
    })
}

fn save_crash(dir: &Path, target: Target, crash: &mut Crash) {
    let folder = dir.join(target.name());
    let path = folder.join(format!("crash-{:016x}", fnv1a(&crash.input)));
    let written = std::fs::create_dir_all(&folder)
        .and_then(|()| std::fs::write(&path, &crash.input))
        .and_then(|()| std::fs::write(path.with_extension("txt"), &crash.message));
    match written {
        Ok(()) => crash.saved = Some(path),
        Err(e) => crash.save_error = Some(format!("cannot save to {}: {e}", path.display())),
    }
}

/// Systematic truncations of every seed: at each record boundary and halfway into each
/// record, as (seed index, length).
fn truncation_plan(corpus: &[Entry]) -> Vec<(usize, usize)> {
    let mut plan = Vec::new();
    for (index, entry) in corpus.iter().enumerate() {
        let len = entry.bytes.len();
        let offsets: Vec<usize> = entry.boundaries.iter().map(|b| b.offset).collect();
        for (i, &start) in offsets.iter().enumerate() {
            let end = offsets.get(i + 1).copied().unwrap_or(len);
            plan.push((index, start));
            if end > start + 1 {
                plan.push((index, start + (end - start) / 2));
            }
        }
    }
    plan.retain(|&(index, cut)| cut < corpus[index].bytes.len());
    plan
}

/// Fuzzes `target` from `seeds` (name, bytes) within the campaign's budget.
pub fn fuzz(target: Target, seeds: Vec<(String, Vec<u8>)>, campaign: &Campaign) -> Report {
    let started = Instant::now();
    let framing = target.framing();
    let mut corpus: Vec<Entry> = seeds
        .into_iter()
        .map(|(name, mut bytes)| {
            bytes.truncate(campaign.max_input_len);
            Entry {
                boundaries: framing.boundaries(&bytes),
                name,
                bytes,
            }
        })
        .collect();
    if corpus.is_empty() {
        corpus.push(Entry {
            name: "empty".into(),
            bytes: Vec::new(),
            boundaries: framing.boundaries(&[]),
        });
    }
    let seed_count = corpus.len();
    let plan = truncation_plan(&corpus);
    let mutator = Mutator::new(target.dictionary(), campaign.max_input_len);
    let mut rng = Rng::new(campaign.seed ^ fnv1a(target.name().as_bytes()));
    let mut outcomes = BTreeSet::new();
    let mut crash_sites = BTreeSet::new();
    let mut crashes = Vec::new();
    let mut executions = 0_u64;
    let mut truncations = 0_u64;
    let mut next_truncation = 0;
    let mut kept = 0;

    let out_of_budget = |executions: u64| {
        campaign.budget.executions.is_some_and(|n| executions >= n)
            || campaign.budget.time.is_some_and(|t| started.elapsed() >= t)
    };

    loop {
        if out_of_budget(executions) {
            break;
        }
        let (input, from_mutation) = if (executions as usize) < seed_count {
            (corpus[executions as usize].bytes.clone(), false)
        } else if next_truncation < plan.len() && rng.one_in(4) {
            let (index, cut) = plan[next_truncation];
            next_truncation += 1;
            truncations += 1;
            (corpus[index].bytes[..cut].to_vec(), false)
        } else {
            let entry = &corpus[rng.below(corpus.len())];
            let other = &corpus[rng.below(corpus.len())];
            (mutator.mutate(&mut rng, entry, other), true)
        };
        executions += 1;
        if let Some(path) = &campaign.last_input {
            // Best effort: a failed write must not stop the campaign it is meant to debug.
            let _ = std::fs::write(path, &input);
        }
        match run_caught(target, &input) {
            Ok(outcome) => {
                if outcomes.insert(outcome) && from_mutation && kept < campaign.max_new_entries {
                    kept += 1;
                    corpus.push(Entry {
                        name: format!("mutant-{executions}"),
                        boundaries: framing.boundaries(&input),
                        bytes: input,
                    });
                }
            }
            Err(message) => {
                if crash_sites.insert(panic_location(&message).to_string()) {
                    let mut crash = Crash {
                        message,
                        input,
                        saved: None,
                        save_error: None,
                    };
                    if let Some(dir) = &campaign.crash_dir {
                        save_crash(dir, target, &mut crash);
                    }
                    crashes.push(crash);
                }
            }
        }
    }

    Report {
        target,
        executions,
        seeds: seed_count,
        truncations,
        outcomes: outcomes.len(),
        corpus: corpus.len(),
        crashes,
        elapsed: started.elapsed(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panic_locations_are_the_text_after_the_last_at() {
        assert_eq!(
            panic_location("panicked at src/a.rs:3:9:\nindex out of bounds"),
            "src/a.rs:3:9:"
        );
        assert_eq!(panic_location("no location"), "no location");
    }

    #[test]
    fn a_budget_of_n_executions_runs_exactly_n() {
        let campaign = Campaign {
            budget: Budget {
                executions: Some(40),
                time: None,
            },
            ..Campaign::default()
        };
        let report = fuzz(
            Target::Airframe,
            vec![("a".into(), b"name = 1\n".to_vec())],
            &campaign,
        );
        assert_eq!(report.executions, 40);
        assert!(report.crashes.is_empty());
        assert!(report.outcomes >= 1);
    }
}
