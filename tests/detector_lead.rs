//! `locator_lead_votes`: the voted region's locator runs ahead of the confirmation, its votes
//! count once the region is confirmed, and nothing is decided before that. Pinned with the
//! hand-made models of `detector_support.rs`.

use crate::detector_support as support;

use rotorfdi::detector::{DecisionBasis, DetectorConfig, DetectorEvent};
use support::*;

fn confirmation_steps(events: &[(usize, DetectorEvent)]) -> Vec<usize> {
    confirmations(events).into_iter().map(|(k, _)| k).collect()
}

fn lead_config(region_consecutive: u32, lead: u32, locator_consecutive: u32) -> DetectorConfig {
    DetectorConfig {
        region_consecutive,
        locator_lead_votes: lead,
        locator_consecutive,
        ..DetectorConfig::default()
    }
}

#[test]
fn a_full_lead_decides_on_the_confirming_step() {
    let rig = Rig::hexadecarotor();
    let motor = 11;
    let (roll, pitch) = rig.failure_of(motor);
    let (votes, lead) = (5, 4);
    let mut detector = rig.detector(lead_config(votes, lead, 5));
    let events = feed_range(&mut detector, 0..40, roll, pitch);
    let confirmed = READY_STEP + votes as usize - 1;
    assert_eq!(confirmation_steps(&events), vec![confirmed]);
    let decided = decision_of(&events);
    assert_eq!(decided.len(), 1, "{events:?}");
    let (k, decision) = &decided[0];
    assert_eq!(*k, confirmed, "decided with the confirmation, not after it");
    assert_eq!(decision.motor, motor);
    assert_eq!(decision.basis, DecisionBasis::ConsecutiveVotes);
    assert_eq!(
        decision.locator_runs,
        lead + 1,
        "lead runs plus the confirming one"
    );
    assert_eq!(decision.region_confirmed_time_s, decision.decision_time_s);
    assert_eq!(detector.counters().locator_runs, u64::from(lead + 1));

    // Without a lead the same flight decides locator_consecutive - 1 steps later.
    let mut paper = rig.detector(lead_config(votes, 0, 5));
    let events = feed_range(&mut paper, 0..40, roll, pitch);
    assert_eq!(decision_of(&events)[0].0, confirmed + 4);
}

#[test]
fn nothing_is_decided_before_the_region_is_confirmed() {
    let rig = Rig::hexadecarotor();
    let motor = 2;
    let (roll, pitch) = rig.failure_of(motor);
    // The locator's streak is long enough after its second run, the region's after its sixth.
    let mut detector = rig.detector(lead_config(6, 5, 2));
    let events = feed_range(&mut detector, 0..40, roll, pitch);
    let confirmed = READY_STEP + 5;
    assert_eq!(confirmation_steps(&events), vec![confirmed]);
    let decided = decision_of(&events);
    assert_eq!(decided.len(), 1);
    assert_eq!(decided[0].0, confirmed);
    assert_eq!(decided[0].1.motor, motor);
    assert_eq!(decided[0].1.locator_runs, 6);
}

#[test]
fn lead_evidence_of_a_broken_run_is_forgotten() {
    let rig = Rig::hexadecarotor();
    let region = &rig.partition.regions[1];
    let (a, b) = (region.motors[0], region.motors[2]);
    let fault = rig.roll_for(Some(region.number));
    let quiet = rig.roll_for(None);
    let (votes, lead) = (5, 4);
    let mut detector = rig.detector(lead_config(votes, lead, 3));
    let mut events = feed_range(&mut detector, 0..READY_STEP, quiet, 0.0);
    let mut k = READY_STEP;
    // Four region votes, all lead runs (5 - 4 = 1: from the first vote), naming a; a break.
    events.extend(feed_range(&mut detector, k..k + 4, fault, rig.pitch_for(a)));
    k += 4;
    events.extend(feed_range(&mut detector, k..k + 1, quiet, rig.pitch_for(a)));
    k += 1;
    assert!(confirmation_steps(&events).is_empty());
    assert_eq!(detector.counters().locator_runs, 4);
    // A new run: locator a, a, then b, b, and b with the confirming fifth vote. a's four old
    // votes must not carry over (with them the runs would be nine).
    let restart = k;
    events.extend(feed_range(&mut detector, k..k + 2, fault, rig.pitch_for(a)));
    k += 2;
    events.extend(feed_range(
        &mut detector,
        k..k + 20,
        fault,
        rig.pitch_for(b),
    ));
    let confirmed = restart + votes as usize - 1;
    assert_eq!(confirmation_steps(&events), vec![confirmed]);
    let decided = decision_of(&events);
    assert_eq!(decided.len(), 1, "{events:?}");
    let (step, decision) = &decided[0];
    assert_eq!(decision.motor, b);
    assert_eq!(
        *step, confirmed,
        "b's third consecutive vote is the confirming step's"
    );
    assert_eq!(decision.locator_runs, 5);
}

#[test]
fn a_lead_of_zero_is_the_paper_cascade() {
    let rig = Rig::hexadecarotor();
    let motor = 7;
    let (roll, pitch) = rig.failure_of(motor);
    let mut detector = rig.detector(lead_config(5, 0, 3));
    let events = feed_range(&mut detector, 0..40, roll, pitch);
    let confirmed = READY_STEP + 4;
    assert_eq!(confirmation_steps(&events), vec![confirmed]);
    assert_eq!(decision_of(&events)[0].0, confirmed + 2);
    assert_eq!(decision_of(&events)[0].1.locator_runs, 3);
}
