//! Every fuzz target, for a fixed number of executions from the committed corpus (plus the
//! real logs of `shared/` when present), as part of `cargo test`. Counts are sized for about a
//! second or two each in the test profile; the runner binary is for longer campaigns.

use rotorfdi_fuzz::corpus::{all_seeds, corpus_dir, crate_dir, load_dir};
use rotorfdi_fuzz::{Budget, Campaign, Target, fuzz, run_caught};

/// Fixed, so a failure here is replayed exactly by the same test or by
/// `cargo run --release -p rotorfdi-fuzz -- --seed 20261212 --executions N --target T`.
const SEED: u64 = 20_261_212;

fn campaign(target: Target, executions: u64) {
    let (seeds, notes) = all_seeds(target).unwrap();
    for note in notes {
        println!("{note}");
    }
    let report = fuzz(
        target,
        seeds,
        &Campaign {
            seed: SEED,
            budget: Budget {
                executions: Some(executions),
                time: None,
            },
            crash_dir: Some(crate_dir().join("crashes")),
            ..Campaign::default()
        },
    );
    println!(
        "{}: {} executions, {} truncations, {} outcomes, corpus {}",
        target.name(),
        report.executions,
        report.truncations,
        report.outcomes,
        report.corpus
    );
    let crashes: Vec<String> = report
        .crashes
        .iter()
        .map(|c| format!("{} (saved: {:?})", c.message, c.saved))
        .collect();
    assert!(
        crashes.is_empty(),
        "{} panicked:\n{}",
        target.name(),
        crashes.join("\n")
    );
    assert_eq!(report.executions, executions);
    // The mutants must reach more than the seeds' own outcome, or nothing was fuzzed.
    assert!(
        report.outcomes >= 2,
        "{}: {} outcomes",
        target.name(),
        report.outcomes
    );
    assert!(report.truncations > 0);
}

#[test]
fn fuzz_tlog() {
    campaign(Target::Tlog, 3_000);
}

#[test]
fn fuzz_mcap() {
    campaign(Target::Mcap, 12_000);
}

#[test]
fn fuzz_px4_msgs() {
    campaign(Target::Px4Msgs, 400_000);
}

#[test]
fn fuzz_ulog() {
    campaign(Target::Ulog, 1_500);
}

#[test]
fn fuzz_weights() {
    campaign(Target::Weights, 150_000);
}

#[test]
fn fuzz_airframe() {
    campaign(Target::Airframe, 50_000);
}

#[test]
fn fuzz_scenario() {
    campaign(Target::Scenario, 50_000);
}

/// The committed seeds are what they claim: each is accepted by its reader, so the campaigns
/// start from inputs that reach deep into the parsers rather than from early rejections.
#[test]
fn every_committed_seed_is_accepted() {
    for target in Target::ALL {
        let seeds = load_dir(&corpus_dir(target)).unwrap();
        assert!(!seeds.is_empty(), "{}: no committed seeds", target.name());
        for (name, bytes) in seeds {
            let outcome = run_caught(target, &bytes).unwrap();
            assert!(
                outcome.starts_with("ok") || outcome.starts_with("schema ok Some"),
                "{}/{name}: {outcome}",
                target.name()
            );
        }
    }
}

/// Inputs that once made a target panic (`fuzz/regressions/<target>/`) run cleanly.
#[test]
fn past_crashes_stay_fixed() {
    let mut checked = 0;
    for target in Target::ALL {
        let dir = crate_dir().join("regressions").join(target.name());
        if !dir.is_dir() {
            continue;
        }
        for (name, bytes) in load_dir(&dir).unwrap() {
            if let Err(message) = run_caught(target, &bytes) {
                panic!("{}/{name} panics again: {message}", target.name());
            }
            checked += 1;
        }
    }
    assert!(checked > 0, "no regression inputs found");
}

#[test]
fn the_committed_corpus_stays_small() {
    let mut total = 0;
    for target in Target::ALL {
        total += load_dir(&corpus_dir(target))
            .unwrap()
            .iter()
            .map(|(_, bytes)| bytes.len())
            .sum::<usize>();
    }
    assert!(total < 2_000_000, "{total} bytes");
}
