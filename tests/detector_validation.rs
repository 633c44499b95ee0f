//! Construction refuses model sets that do not fit the vehicle, and says which model and why.

use crate::detector_support as support;

use std::path::{Path, PathBuf};

use rotorfdi::detector::{
    Detector, DetectorConfig, DetectorError, DetectorEvent, Monitor, REGION_FILE,
};
use rotorfdi_lstm::ModelRole;
use rotorfdi_residual::PipelineConfig;
use rotorfdi_sim::Partition;
use support::*;

fn build(rig: &Rig) -> Result<Detector, DetectorError> {
    Detector::new(
        rig.region.clone(),
        rig.locators.clone(),
        &rig.partition,
        &rig.airframe,
        DetectorConfig::default(),
    )
}

/// `rig` with the region model's metadata changed by `edit`.
fn with_region(rig: &Rig, edit: impl FnOnce(&mut rotorfdi_lstm::ModelMeta)) -> Rig {
    let mut meta = rig.region.meta().clone();
    edit(&mut meta);
    Rig {
        region: region_model_with(meta),
        ..rig.clone()
    }
}

/// `rig` with the locator at `index` changed by `edit`.
fn with_locator(rig: &Rig, index: usize, edit: impl FnOnce(&mut rotorfdi_lstm::ModelMeta)) -> Rig {
    let mut rig = rig.clone();
    let mut meta = rig.locators[index].meta().clone();
    edit(&mut meta);
    rig.locators[index] = locator_model_with(meta);
    rig
}

#[test]
fn the_matching_set_builds_in_any_locator_order() {
    let mut rig = Rig::hexadecarotor();
    build(&rig).unwrap();
    rig.locators.reverse();
    build(&rig).unwrap();
}

#[test]
fn a_missing_locator_names_its_region() {
    let mut rig = Rig::hexadecarotor();
    rig.locators.remove(2);
    let err = build(&rig).unwrap_err();
    match &err {
        DetectorError::MissingLocator { region, motors, .. } => {
            assert_eq!(*region, 3);
            assert_eq!(motors, &vec![5, 6, 13, 14]);
        }
        other => panic!("{other:?}"),
    }
    assert!(err.to_string().contains("region 3"), "{err}");
}

#[test]
fn extra_and_duplicate_locators_are_refused() {
    let rig = Rig::hexadecarotor();
    let mut extra = rig.clone();
    let mut meta = rig.locators[0].meta().clone();
    meta.role = ModelRole::Locator { region: 9 };
    extra.locators.push(locator_model_with(meta));
    assert!(matches!(
        build(&extra),
        Err(DetectorError::UnexpectedLocator { region: 9, .. })
    ));
    let mut twice = rig.clone();
    twice.locators.push(rig.locators[1].clone());
    assert!(matches!(
        build(&twice),
        Err(DetectorError::DuplicateLocator { region: 2, .. })
    ));
}

#[test]
fn a_locator_for_the_wrong_motors_is_refused() {
    let rig = Rig::hexadecarotor();
    // Region 2's locator claiming region 1's motors.
    let wrong = with_locator(&rig, 1, |m| {
        m.class_targets = locator_targets(&[1, 2, 9, 10])
    });
    let err = build(&wrong).unwrap_err();
    match &err {
        DetectorError::LocatorMotorsMismatch {
            region, expected, ..
        } => {
            assert_eq!(*region, 2);
            assert_eq!(expected, &vec![3, 4, 11, 12]);
        }
        other => panic!("{other:?}"),
    }
    assert!(
        err.to_string().contains("locator model for region 2"),
        "{err}"
    );
    // A missing motor is as wrong as a foreign one.
    let short = with_locator(&rig, 1, |m| {
        m.class_targets = locator_targets(&[3, 4, 11]);
        m.labels.truncate(3);
    });
    assert!(matches!(
        Detector::new(
            short.region.clone(),
            short.locators.clone(),
            &short.partition,
            "hexadecarotor",
            DetectorConfig::default()
        ),
        Err(DetectorError::LocatorMotorsMismatch { region: 2, .. })
    ));
}

#[test]
fn models_for_another_airframe_or_rotor_count_are_refused() {
    let rig = Rig::hexadecarotor();
    let err = Detector::new(
        rig.region.clone(),
        rig.locators.clone(),
        &rig.partition,
        "octax",
        DetectorConfig::default(),
    )
    .unwrap_err();
    assert!(
        matches!(&err, DetectorError::AirframeMismatch { expected, found, .. }
            if expected == "octax" && found == "hexadecarotor"),
        "{err:?}"
    );
    let locator_airframe = with_locator(&rig, 3, |m| m.airframe = "octax".into());
    assert!(matches!(
        build(&locator_airframe),
        Err(DetectorError::AirframeMismatch { .. })
    ));
    let rotors = with_region(&rig, |m| m.rotor_count = 8);
    let err = build(&rotors).unwrap_err();
    assert!(
        matches!(
            err,
            DetectorError::RotorCountMismatch {
                expected: 16,
                found: 8,
                ..
            }
        ),
        "{err:?}"
    );
    let locator_rotors = with_locator(&rig, 0, |m| m.rotor_count = 12);
    assert!(matches!(
        build(&locator_rotors),
        Err(DetectorError::RotorCountMismatch { found: 12, .. })
    ));
}

#[test]
fn region_model_classes_must_cover_the_partition_exactly() {
    let rig = Rig::hexadecarotor();
    let none_index = region_targets(&rig.partition)
        .iter()
        .position(Option::is_none)
        .unwrap();
    // No "no fault" class: the slot holds a fifth region instead.
    let no_none = with_region(&rig, |m| m.class_targets[none_index] = Some(5));
    assert!(matches!(
        build(&no_none),
        Err(DetectorError::NoFaultClassCount { found: 0, .. })
    ));
    // Region 4 missing (its class dropped).
    let missing = with_region(&rig, |m| {
        let at = m.class_targets.iter().position(|t| *t == Some(4)).unwrap();
        m.class_targets.remove(at);
        m.labels.remove(at);
    });
    assert!(matches!(
        build(&missing),
        Err(DetectorError::RegionClassCount {
            region: 4,
            found: 0,
            ..
        })
    ));
    // A class for a region the partition lacks.
    let unknown = with_region(&rig, |m| {
        m.class_targets.push(Some(7));
        m.labels.push("target_7".into());
    });
    assert!(matches!(
        build(&unknown),
        Err(DetectorError::RegionClassUnknown { region: 7, .. })
    ));
}

#[test]
fn roles_must_match_their_slots() {
    let rig = Rig::hexadecarotor();
    let err = Detector::new(
        rig.locators[0].clone(),
        rig.locators.clone(),
        &rig.partition,
        &rig.airframe,
        DetectorConfig::default(),
    )
    .unwrap_err();
    assert!(
        matches!(&err, DetectorError::WrongRole { model, .. } if model == "region model"),
        "{err:?}"
    );
    let mut region_as_locator = rig.clone();
    region_as_locator.locators.push(rig.region.clone());
    let err = build(&region_as_locator).unwrap_err();
    assert!(
        matches!(&err, DetectorError::WrongRole { model, found: ModelRole::Region, .. }
            if model == "locator model #4"),
        "{err:?}"
    );
}

#[test]
fn rates_must_agree_between_models_and_with_the_pipeline() {
    let rig = Rig::hexadecarotor();
    let fast = with_locator(&rig, 2, |m| m.rate_hz = 100.0);
    assert!(matches!(
        build(&fast),
        Err(DetectorError::RateMismatch { found_hz, expected_hz, .. })
            if found_hz == 100.0 && expected_hz == RATE_HZ
    ));
    let detector = build(&rig).unwrap();
    let pipeline = PipelineConfig {
        rate_hz: 100.0,
        ..PipelineConfig::default()
    };
    let err = Monitor::new(detector.clone(), pipeline).unwrap_err();
    assert!(err.to_string().contains("residual pipeline"), "{err}");
    let invalid = PipelineConfig {
        max_gap_s: -1.0,
        ..PipelineConfig::default()
    };
    assert!(matches!(
        Monitor::new(detector.clone(), invalid),
        Err(DetectorError::Pipeline(_))
    ));
    Monitor::new(detector, PipelineConfig::default()).unwrap();
}

#[test]
fn invalid_config_and_partition_are_refused() {
    let rig = Rig::hexadecarotor();
    let err = Detector::new(
        rig.region.clone(),
        rig.locators.clone(),
        &rig.partition,
        &rig.airframe,
        DetectorConfig {
            region_confidence: 1.1,
            ..DetectorConfig::default()
        },
    )
    .unwrap_err();
    assert!(matches!(
        err,
        DetectorError::InvalidConfig {
            field: "region_confidence",
            ..
        }
    ));
    let mut overlapping: Partition = rig.partition.clone();
    overlapping.regions[1].motors.push(1);
    let err = Detector::new(
        rig.region.clone(),
        rig.locators.clone(),
        &overlapping,
        &rig.airframe,
        DetectorConfig::default(),
    )
    .unwrap_err();
    assert!(
        matches!(&err, DetectorError::InvalidPartition { reason } if reason.contains("motor 1")),
        "{err:?}"
    );
}

fn scratch_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("rotorfdi-detector-{}-{name}", std::process::id()))
}

/// A fresh, empty directory for one test.
fn scratch_dir(name: &str) -> PathBuf {
    let dir = scratch_path(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn load(rig: &Rig, dir: &Path) -> Result<Detector, DetectorError> {
    Detector::load_dir(
        dir,
        &rig.partition,
        &rig.airframe,
        DetectorConfig::default(),
    )
}

#[test]
fn load_dir_loads_a_saved_set_that_detects() {
    let rig = Rig::hexadecarotor();
    let dir = scratch_dir("roundtrip");
    save_rig(&rig, &dir);
    std::fs::write(dir.join("README.txt"), "unrelated files are ignored").unwrap();
    let mut detector = load(&rig, &dir).unwrap();
    let motor = 12;
    let events = feed_range(
        &mut detector,
        0..30,
        rig.roll_for(Some(rig.region_of(motor))),
        rig.pitch_for(motor),
    );
    let motors: Vec<usize> = events
        .iter()
        .filter_map(|(_, e)| match e {
            DetectorEvent::FaultDetected(d) => Some(d.motor),
            _ => None,
        })
        .collect();
    assert_eq!(motors, [motor]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn load_dir_errors_name_the_file() {
    let rig = Rig::hexadecarotor();

    let dir = scratch_dir("no-region");
    save_rig(&rig, &dir);
    std::fs::remove_file(dir.join(REGION_FILE)).unwrap();
    let err = load(&rig, &dir).unwrap_err();
    assert!(err.to_string().contains(REGION_FILE), "{err}");

    let dir = scratch_dir("no-locator");
    save_rig(&rig, &dir);
    std::fs::remove_file(dir.join("locator-r3.safetensors")).unwrap();
    let err = load(&rig, &dir).unwrap_err();
    assert!(
        matches!(&err, DetectorError::MissingLocatorFile { region: 3, path, .. }
            if path.ends_with("locator-r3.safetensors")),
        "{err:?}"
    );
    assert!(err.to_string().contains("locator-r3.safetensors"), "{err}");

    let dir = scratch_dir("extra-locator");
    save_rig(&rig, &dir);
    save_model_as(&dir, "locator-r9.safetensors", &rig.locators[0]);
    let err = load(&rig, &dir).unwrap_err();
    assert!(
        matches!(&err, DetectorError::UnexpectedFile { region: 9, path }
            if path.ends_with("locator-r9.safetensors")),
        "{err:?}"
    );

    let dir = scratch_dir("swapped");
    save_rig(&rig, &dir);
    save_model_as(&dir, "locator-r2.safetensors", &rig.locators[2]);
    let err = load(&rig, &dir).unwrap_err();
    assert!(
        matches!(&err, DetectorError::WrongRole { model, .. } if model.contains("locator-r2.safetensors")),
        "{err:?}"
    );

    let dir = scratch_dir("foreign");
    save_rig(&rig, &dir);
    let foreign = with_locator(&rig, 0, |m| m.airframe = "octax".into());
    save_model_as(&dir, "locator-r1.safetensors", &foreign.locators[0]);
    let err = load(&rig, &dir).unwrap_err();
    assert!(
        err.to_string().contains("locator-r1.safetensors") && err.to_string().contains("octax"),
        "{err}"
    );

    let dir = scratch_dir("corrupt");
    save_rig(&rig, &dir);
    std::fs::write(dir.join("locator-r4.safetensors"), b"not a model").unwrap();
    let err = load(&rig, &dir).unwrap_err();
    assert!(err.to_string().contains("locator-r4.safetensors"), "{err}");

    for name in [
        "no-region",
        "no-locator",
        "extra-locator",
        "swapped",
        "foreign",
        "corrupt",
    ] {
        let _ = std::fs::remove_dir_all(scratch_path(name));
    }
}
