//! `Detector::rearm`: after a decision the detector can watch the reallocated vehicle for a
//! second failure. The flags stay, the windows refill, the known failure is let go rather than
//! decided again, and a failure of another rotor adds its flag. Pinned with the hand-made
//! models of `detector_support.rs`.

use crate::detector_support as support;

use rotorfdi::detector::{DetectorConfig, DetectorEvent, DetectorStatus};
use support::*;

#[test]
fn a_rearmed_detector_lets_the_known_failure_go_and_flags_a_second_one_beside_it() {
    let rig = Rig::hexadecarotor();
    let mut detector = rig.detector(DetectorConfig::default());
    let (first, second) = (4, 11);
    let (roll, pitch) = rig.failure_of(first);
    let events = feed_range(&mut detector, 0..200, roll, pitch);
    assert_eq!(decision_of(&events).len(), 1);
    assert_eq!(detector.status(), DetectorStatus::Latched);

    // Rearmed on the same evidence: confirmed, located, let go; no second flag of motor 4.
    detector.rearm();
    assert!(detector.flags().is_failed(first), "rearming keeps the flag");
    assert_eq!(
        detector.status(),
        DetectorStatus::NoData,
        "the windows refill"
    );
    let again = feed_range(&mut detector, 200..500, roll, pitch);
    assert!(decision_of(&again).is_empty(), "{again:?}");
    assert!(
        again
            .iter()
            .any(|(_, e)| matches!(e, DetectorEvent::RegionReleased { .. })),
        "{again:?}"
    );
    assert!(!detector.flags().is_failed(second));

    // A failure of another rotor: flagged beside the first.
    let (roll, pitch) = rig.failure_of(second);
    let events = feed_range(&mut detector, 500..800, roll, pitch);
    let decisions = decision_of(&events);
    assert_eq!(decisions.len(), 1, "{events:?}");
    let decision = &decisions[0].1;
    assert_eq!(decision.motor, second);
    assert!(decision.mask.is_failed(first) && decision.mask.is_failed(second));
    assert_eq!(detector.status(), DetectorStatus::Latched);

    // Rearming a detector that is not latched changes nothing; reset clears every flag.
    detector.rearm();
    detector.rearm();
    assert!(detector.flags().is_failed(first) && detector.flags().is_failed(second));
    detector.reset();
    assert!(!detector.flags().any());
}
