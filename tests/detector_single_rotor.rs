//! Regions of one rotor (a quadrotor's four, a hexa's two on the y axis): no locator model
//! exists or is loaded for them, and confirming the region decides the rotor.

use crate::detector_support::*;

use rotorfdi::detector::locator_file_name;
use rotorfdi::detector::{DecisionBasis, Detector, DetectorConfig, DetectorError, REGION_FILE};
use rotorfdi_lstm::ModelRole;

/// `rig`'s region model and the locators of its regions of more than one rotor, in `dir`.
fn save_without_single_locators(rig: &Rig, dir: &std::path::Path) {
    std::fs::create_dir_all(dir).unwrap();
    save_model_as(dir, REGION_FILE, &rig.region);
    for locator in &rig.locators {
        let ModelRole::Locator { region } = locator.meta().role else {
            panic!("not a locator")
        };
        let part = rig
            .partition
            .regions
            .iter()
            .find(|r| r.number == region as usize)
            .unwrap();
        if part.motors.len() > 1 {
            save_model_as(dir, &locator_file_name(region as usize), locator);
        }
    }
}

fn decide(
    detector: &mut Detector,
    roll: f32,
    pitch: f32,
) -> (usize, rotorfdi::detector::FaultDecision) {
    let healthy = feed_range(detector, 0..200, 0.0, 0.0);
    assert!(decision_of(&healthy).is_empty());
    let events = feed_range(detector, 200..400, roll, pitch);
    decision_of(&events).into_iter().next().expect("a decision")
}

#[test]
fn a_quadrotor_set_is_a_region_model_alone_and_the_region_names_the_motor() {
    let rig = Rig::new("quadx");
    assert!(rig.partition.regions.iter().all(|r| r.motors.len() == 1));
    let guard = temp_dir("quad-set");
    save_without_single_locators(&rig, guard.path());
    let files: Vec<_> = std::fs::read_dir(guard.path()).unwrap().collect();
    assert_eq!(files.len(), 1, "the region model only");
    let mut detector = Detector::load_dir(
        guard.path(),
        &rig.partition,
        "quadx",
        DetectorConfig::default(),
    )
    .unwrap();
    for number in 1..=4 {
        assert!(detector.locator_model(number).is_none());
    }
    let motor = 3;
    let (step, decision) = decide(&mut detector, rig.roll_for(Some(rig.region_of(motor))), 0.0);
    assert_eq!(decision.motor, motor);
    assert_eq!(decision.basis, DecisionBasis::OnlyRotorInRegion);
    assert_eq!(decision.locator_probabilities, vec![1.0]);
    assert_eq!(decision.locator_runs, 0);
    // Decided right after the confirmation, not after locator votes.
    assert!(
        decision.decision_time_s - decision.region_confirmed_time_s <= 0.021,
        "{decision:?}"
    );
    assert!(step < 400);
    assert_eq!(detector.counters().locator_runs, 0);
    assert_eq!(
        detector.flags().failed_motors().collect::<Vec<_>>(),
        vec![motor]
    );
}

#[test]
fn a_hexas_on_axis_and_quadrant_rotors_decide_alone_and_a_missing_pair_locator_is_an_error() {
    // ArduPilot's hexa X: motor 1 at 90° is alone in the right-axis group, motor 5 (30°)
    // alone in the front-right quadrant; no region of the hexa has two rotors.
    let rig = Rig::new("hexax");
    assert!(rig.partition.regions.iter().all(|r| r.motors.len() == 1));
    let guard = temp_dir("hexa-set");
    save_without_single_locators(&rig, guard.path());
    let config = DetectorConfig::default();
    for motor in [1, 5] {
        let mut detector =
            Detector::load_dir(guard.path(), &rig.partition, "hexax", config).unwrap();
        let (_, decision) = decide(&mut detector, rig.roll_for(Some(rig.region_of(motor))), 0.0);
        assert_eq!(
            (decision.motor, decision.basis),
            (motor, DecisionBasis::OnlyRotorInRegion)
        );
    }
    // A region of two rotors (the flat octo's) without its locator is still an error.
    let octa = Rig::new("octax");
    let guard = temp_dir("octa-set");
    save_without_single_locators(&octa, guard.path());
    std::fs::remove_file(guard.path().join(locator_file_name(2))).unwrap();
    let err = Detector::load_dir(guard.path(), &octa.partition, "octax", config).unwrap_err();
    assert!(
        matches!(err, DetectorError::MissingLocatorFile { region: 2, .. }),
        "{err}"
    );
}
