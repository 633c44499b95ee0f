//! `locator_steady_consecutive`: a locator that names the same motor run after run without
//! ever reaching `locator_confidence` decides after that many runs instead of waiting for the
//! release. Pinned with the hand-made models of `detector_support.rs`.

use crate::detector_support as support;

use rotorfdi::detector::{DecisionBasis, DetectorConfig, LocatorUndecided};
use support::*;

#[test]
fn a_locator_steady_below_the_vote_threshold_decides_after_the_steady_runs() {
    let rig = Rig::hexadecarotor();
    let region = &rig.partition.regions[1];
    let motor = region.motors[2];
    let pitch = rig.pitch_for(motor);
    let top = rig
        .locator_output(motor, pitch)
        .into_iter()
        .fold(0.0, f32::max);
    let (steady, wait) = (4, 10);
    let config = |steady_consecutive, steady_confidence| DetectorConfig {
        // No run is ever confident enough for an ordinary vote.
        locator_confidence: top.next_up(),
        locator_steady_consecutive: steady_consecutive,
        locator_steady_confidence: steady_confidence,
        locator_max_wait_steps: wait,
        locator_undecided: LocatorUndecided::Release,
        ..DetectorConfig::default()
    };
    let roll = rig.roll_for(Some(region.number));
    let confirmed = READY_STEP + DetectorConfig::default().region_consecutive as usize - 1;
    let end = confirmed + 2 * wait as usize;

    let mut detector = rig.detector(config(steady, top));
    let events = feed_range(&mut detector, 0..end, roll, pitch);
    let decided = decision_of(&events);
    assert_eq!(decided.len(), 1, "{events:?}");
    let (k, decision) = &decided[0];
    // The locator runs on the confirming step, so the steady run ends steady - 1 steps later.
    assert_eq!(*k, confirmed + steady as usize - 1);
    assert_eq!(decision.motor, motor);
    assert_eq!(decision.basis, DecisionBasis::SteadyVotes);
    assert_eq!(decision.locator_runs, steady);
    assert_eq!(detector.flags().mask_bits(), 1u64 << (motor - 1));

    // The same locator one notch under the steady threshold, or with the rule off, is released
    // at the end of the wait and flags nothing.
    for (steady_consecutive, steady_confidence) in [(steady, top.next_up()), (0, top)] {
        let mut detector = rig.detector(config(steady_consecutive, steady_confidence));
        let events = feed_range(&mut detector, 0..end, roll, pitch);
        assert!(decision_of(&events).is_empty(), "{events:?}");
        assert!(detector.counters().regions_released >= 1);
        assert!(!detector.flags().any());
    }
}

#[test]
fn the_steady_rule_reads_from_the_thresholds_file_and_is_validated() {
    let config: DetectorConfig = serde_json::from_str(
        r#"{"locator_steady_consecutive": 12, "locator_steady_confidence": 0.7}"#,
    )
    .unwrap();
    assert_eq!(config.locator_steady_consecutive, 12);
    assert_eq!(config.locator_steady_confidence, 0.7);
    config.validate().unwrap();
    for bad in [0.0, 1.5, f32::NAN] {
        let config = DetectorConfig {
            locator_steady_confidence: bad,
            ..config
        };
        assert!(config.validate().is_err(), "{bad}");
    }
}
