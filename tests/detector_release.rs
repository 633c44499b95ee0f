//! `locator_undecided: release`: a confirmed region whose locator names no motor in
//! `locator_max_wait_steps` runs is let go without a flag, and the cascade watches again from
//! fresh region votes; and locators with a `no_fault` class, whose "no fault" is never a vote
//! nor a guess. Pinned with the hand-made models of `detector_support.rs`.

use crate::detector_support as support;

use rotorfdi::detector::{DecisionBasis, DetectorConfig, DetectorEvent, LocatorUndecided};
use rotorfdi_lstm::ModelRole;
use support::*;

/// The hexadecarotor rig with every locator given a `no_fault` class first, then its motors.
fn rig_with_no_fault_locators() -> Rig {
    let mut rig = Rig::hexadecarotor();
    rig.locators = rig
        .partition
        .regions
        .iter()
        .map(|r| {
            let mut targets = vec![None];
            targets.extend(locator_targets(&r.motors));
            locator_model_with(meta(
                ModelRole::Locator {
                    region: r.number as u32,
                },
                &rig.airframe,
                rig.partition.rotor_count,
                "pitch",
                (LOCATOR_MEAN, LOCATOR_STD, LOCATOR_WINDOW),
                targets,
            ))
        })
        .collect();
    rig
}

/// Raw pitch residual for which every locator of `rig_with_no_fault_locators` says "no fault".
fn no_fault_pitch(classes: usize) -> f32 {
    code_input(centre(0, classes)) * LOCATOR_STD + LOCATOR_MEAN
}

fn releases(events: &[(usize, DetectorEvent)]) -> Vec<(usize, usize)> {
    events
        .iter()
        .filter_map(|(k, e)| match e {
            DetectorEvent::RegionReleased { region, time_s } => {
                assert_eq!(*time_s, time_of(*k), "the release carries its step's time");
                Some((*k, *region))
            }
            _ => None,
        })
        .collect()
}

#[test]
fn an_unconfident_locator_releases_the_region_instead_of_guessing() {
    let rig = Rig::hexadecarotor();
    let region = &rig.partition.regions[2];
    let motor = region.motors[0];
    let pitch = rig.pitch_for(motor);
    let top = rig
        .locator_output(motor, pitch)
        .into_iter()
        .fold(0.0, f32::max);
    let wait = 6;
    // No locator run is ever confident enough to vote.
    let config = |undecided| DetectorConfig {
        locator_confidence: top.next_up(),
        locator_max_wait_steps: wait,
        locator_undecided: undecided,
        ..DetectorConfig::default()
    };
    let roll = rig.roll_for(Some(region.number));
    let votes = DetectorConfig::default().region_consecutive as usize;
    let first_confirmation = READY_STEP + votes - 1;
    let end = first_confirmation + 3 * (wait as usize + votes);

    let mut guessing = rig.detector(config(LocatorUndecided::MeanProbability));
    let events = feed_range(&mut guessing, 0..end, roll, pitch);
    let decided = decision_of(&events);
    assert_eq!(decided.len(), 1);
    let gave_up = first_confirmation + wait as usize - 1;
    assert_eq!(
        decided[0].0, gave_up,
        "the fallback decides when the wait ends"
    );

    let mut releasing = rig.detector(config(LocatorUndecided::Release));
    let events = feed_range(&mut releasing, 0..end, roll, pitch);
    assert!(decision_of(&events).is_empty(), "{events:?}");
    assert!(!releasing.flags().any(), "a release flags nothing");
    // Released where the fallback would have guessed, confirmed again by a fresh run of votes
    // from the next step, released again after the same wait.
    let second_confirmation = gave_up + votes;
    assert_eq!(
        releases(&events)[..2],
        [
            (gave_up, region.number),
            (second_confirmation + wait as usize - 1, region.number)
        ]
    );
    assert_eq!(
        confirmations(&events)[..2],
        [
            (first_confirmation, region.number),
            (second_confirmation, region.number)
        ]
    );
    let released = releases(&events).len() as u64;
    assert_eq!(releasing.counters().regions_released, released);
    assert_eq!(releasing.counters().decisions, 0);
    assert_eq!(
        releasing.counters().region_confirmations,
        confirmations(&events).len() as u64
    );

    // A release is not a latch: a confident locator still decides afterwards.
    let mut detector = rig.detector(DetectorConfig {
        locator_max_wait_steps: wait,
        locator_undecided: LocatorUndecided::Release,
        ..DetectorConfig::default()
    });
    let events = feed_range(&mut detector, 0..end, roll, pitch);
    assert!(releases(&events).is_empty());
    assert_eq!(decision_of(&events)[0].1.motor, motor);
}

#[test]
fn the_undecided_rule_reads_from_the_thresholds_file() {
    let config: DetectorConfig =
        serde_json::from_str(r#"{"locator_undecided": "release"}"#).unwrap();
    assert_eq!(config.locator_undecided, LocatorUndecided::Release);
    let default: DetectorConfig = serde_json::from_str("{}").unwrap();
    assert_eq!(default.locator_undecided, LocatorUndecided::MeanProbability);
    assert!(serde_json::from_str::<DetectorConfig>(r#"{"locator_undecided": "veto"}"#).is_err());
}

#[test]
fn a_locator_that_says_no_fault_never_flags_and_lets_the_region_go() {
    let rig = rig_with_no_fault_locators();
    let region = &rig.partition.regions[1];
    let classes = region.motors.len() + 1;
    let roll = rig.roll_for(Some(region.number));
    let wait = 5;
    let config = |undecided| DetectorConfig {
        locator_max_wait_steps: wait,
        locator_undecided: undecided,
        ..DetectorConfig::default()
    };
    let end = READY_STEP + 40;

    // Confident "no fault" runs are no votes: released, nothing flagged.
    let mut detector = rig.detector(config(LocatorUndecided::Release));
    let events = feed_range(&mut detector, 0..end, roll, no_fault_pitch(classes));
    assert!(decision_of(&events).is_empty(), "{events:?}");
    assert!(!releases(&events).is_empty());
    assert!(!detector.flags().any());

    // The guess after the wait is the best *motor*, never "no fault": here the class next to
    // it, whose probability is second.
    let mut guessing = rig.detector(config(LocatorUndecided::MeanProbability));
    let events = feed_range(&mut guessing, 0..end, roll, no_fault_pitch(classes));
    let decided = decision_of(&events);
    assert_eq!(decided.len(), 1);
    let locator = rig.locator_of_motor(region.motors[0]);
    let second = locator.meta().class_targets[1].unwrap() as usize;
    assert_eq!(decided[0].1.motor, second);
    assert_eq!(decided[0].1.basis, DecisionBasis::MeanProbability);

    // A motor the locator names is still decided, past the no-fault class in class order.
    for &motor in &region.motors {
        let mut detector = rig.detector(config(LocatorUndecided::Release));
        let events = feed_range(&mut detector, 0..end, roll, rig.pitch_for(motor));
        let decided = decision_of(&events);
        assert_eq!(decided.len(), 1, "motor {motor}: {events:?}");
        assert_eq!(decided[0].1.motor, motor);
        assert_eq!(detector.flags().mask_bits(), 1u64 << (motor - 1));
    }
}
