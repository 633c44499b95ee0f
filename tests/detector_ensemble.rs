//! The region model and a region's locator may each be an ensemble of models trained apart:
//! the detector runs every member on its own window (each normalises with its own
//! statistics) and votes on the mean of their probabilities. Members must agree on role,
//! classes, features and window length; `load_dir` reads them from `region-2.safetensors`,
//! `locator-rN-2.safetensors`, `-3`, … next to the plain files.

use crate::detector_support as support;

use rotorfdi::detector::{
    Detector, DetectorConfig, DetectorError, DetectorEvent, locator_file_name,
    locator_member_file_name, region_member_file_name,
};
use rotorfdi_lstm::{Model, ModelMeta, ModelRole};
use support::*;

/// A change to a model's metadata.
type MetaEdit = Box<dyn FnOnce(&mut ModelMeta)>;

/// A second member for `locator`: the same code model, normalising with its mean moved by
/// `shift` (raw units), so the same raw input gives it another output.
fn member_like(locator: &Model, shift: f32, edit: impl FnOnce(&mut ModelMeta)) -> Model {
    let mut meta = locator.meta().clone();
    meta.mean[0] += shift;
    edit(&mut meta);
    locator_model_with(meta)
}

/// The rig's locators as one-member groups, with `extra` added to the group of `region`.
fn groups_with(rig: &Rig, region: usize, extra: Model) -> Vec<Vec<Model>> {
    let mut groups: Vec<Vec<Model>> = rig.locators.iter().map(|m| vec![m.clone()]).collect();
    let index = rig
        .locators
        .iter()
        .position(|m| {
            m.meta().role
                == ModelRole::Locator {
                    region: region as u32,
                }
        })
        .unwrap();
    groups[index].push(extra);
    groups
}

fn build(
    rig: &Rig,
    groups: Vec<Vec<Model>>,
    config: DetectorConfig,
) -> Result<Detector, DetectorError> {
    Detector::with_ensembles(
        vec![rig.region.clone()],
        groups,
        &rig.partition,
        &rig.airframe,
        config,
    )
}

/// The detector `dir` holds, for `rig`'s airframe, with the default thresholds.
fn load_with_defaults(dir: &std::path::Path, rig: &Rig) -> Result<Detector, DetectorError> {
    Detector::load_dir(
        dir,
        &rig.partition,
        &rig.airframe,
        DetectorConfig::default(),
    )
}

/// What `model` outputs on a window of the raw pitch residual `pitch`, normalised its own way.
fn output_of(model: &Model, pitch: f32) -> Vec<f32> {
    let meta = model.meta();
    let x = (pitch - meta.mean[0]) / meta.std[0];
    let mut model = model.clone();
    model
        .classify_window(&[x; LOCATOR_WINDOW])
        .unwrap()
        .to_vec()
}

#[test]
fn the_locator_votes_on_the_mean_of_its_members() {
    let rig = Rig::hexadecarotor();
    let motor = 11;
    let region = rig.region_of(motor);
    let (roll, pitch) = rig.failure_of(motor);
    let lead = rig.locator_of_motor(motor).clone();
    // Shifted far enough that the second member is confident about another motor.
    let second = member_like(&lead, 0.4 * LOCATOR_STD, |_| {});
    let (a, b) = (output_of(&lead, pitch), output_of(&second, pitch));
    assert_ne!(
        argmax(&a),
        argmax(&b),
        "the members must disagree: {a:?} {b:?}"
    );
    let mean: Vec<f32> = a.iter().zip(&b).map(|(x, y)| (x + y) / 2.0).collect();

    let config = DetectorConfig {
        locator_confidence: 1.0,
        locator_max_wait_steps: u32::MAX,
        ..DetectorConfig::default()
    };
    let mut detector = build(&rig, groups_with(&rig, region, second), config).unwrap();
    assert_eq!(detector.locator_models(region).count(), 2);
    assert_eq!(detector.locator_model(region).unwrap().meta(), lead.meta());
    let events = feed_range(&mut detector, 0..READY_STEP + 20, roll, pitch);
    let confirmed: Vec<usize> = confirmations(&events).iter().map(|c| c.1).collect();
    assert_eq!(confirmed, [region]);
    let seen = detector.locator_probabilities();
    assert_eq!(seen.len(), mean.len());
    for (got, want) in seen.iter().zip(&mean) {
        assert!(
            (got - want).abs() < 1e-6,
            "{seen:?} against the mean {mean:?}"
        );
    }
    assert!(
        decision_of(&events).is_empty(),
        "no mean reaches probability 1"
    );
    assert!(detector.counters().locator_runs > 10);
}

#[test]
fn an_ensemble_of_agreeing_members_decides_like_one_model() {
    let rig = Rig::hexadecarotor();
    let motor = 6;
    let region = rig.region_of(motor);
    let (roll, pitch) = rig.failure_of(motor);
    let twin = member_like(rig.locator_of_motor(motor), 0.0, |_| {});
    let mut single = rig.detector(DetectorConfig::default());
    let mut ensemble = build(
        &rig,
        groups_with(&rig, region, twin),
        DetectorConfig::default(),
    )
    .unwrap();
    let one = feed_range(&mut single, 0..READY_STEP + 20, roll, pitch);
    let two = feed_range(&mut ensemble, 0..READY_STEP + 20, roll, pitch);
    let decided = |events: &[(usize, DetectorEvent)]| {
        decision_of(events)
            .into_iter()
            .map(|(k, d)| (k, d.motor, d.locator_probabilities))
            .collect::<Vec<_>>()
    };
    assert_eq!(decided(&one), decided(&two));
    assert_eq!(decided(&one).len(), 1);
    assert_eq!(decided(&one)[0].1, motor);
    // The twin doubles the locator's LSTM steps and nothing else.
    let (c1, c2) = (single.counters(), ensemble.counters());
    assert_eq!(c1.locator_runs, c2.locator_runs);
    assert_eq!(
        c2.lstm_steps - c1.lstm_steps,
        c1.locator_runs * LOCATOR_WINDOW as u64
    );
}

#[test]
fn members_that_disagree_with_the_first_are_refused() {
    let rig = Rig::hexadecarotor();
    let region = rig.partition.regions[1].number;
    let lead = rig.locator_of_region(region).clone();
    let other_region = rig.partition.regions[2].number as u32;
    let cases: Vec<(&str, MetaEdit)> = vec![
        (
            "classes",
            Box::new(|m: &mut ModelMeta| m.class_targets.reverse()),
        ),
        (
            "features",
            Box::new(|m: &mut ModelMeta| m.features = vec!["roll".into()]),
        ),
        ("window length", Box::new(|m: &mut ModelMeta| m.window += 1)),
        (
            "region",
            Box::new(move |m: &mut ModelMeta| {
                m.role = ModelRole::Locator {
                    region: other_region,
                }
            }),
        ),
    ];
    for (what, edit) in cases {
        let member = member_like(&lead, 0.0, edit);
        let err = build(
            &rig,
            groups_with(&rig, region, member),
            DetectorConfig::default(),
        )
        .unwrap_err();
        assert!(
            matches!(&err, DetectorError::EnsembleMismatch { what: w, ensemble, .. }
                if w.starts_with(what) && *ensemble == format!("region {region}'s locator")),
            "{what}: {err:?}"
        );
        assert!(err.to_string().contains(what), "{err}");
    }
    // Member checks still apply to every member, not only the first.
    let foreign = member_like(&lead, 0.0, |m| m.airframe = "octax".into());
    let err = build(
        &rig,
        groups_with(&rig, region, foreign),
        DetectorConfig::default(),
    )
    .unwrap_err();
    assert!(
        matches!(err, DetectorError::AirframeMismatch { .. }),
        "{err:?}"
    );
}

#[test]
fn load_dir_reads_numbered_members_and_refuses_misnumbered_ones() {
    let rig = Rig::hexadecarotor();
    let dir = temp_dir("ensemble");
    let save = |file: &str, model: &Model| save_model_as(dir.path(), file, model);
    save_rig(&rig, dir.path());
    let region = rig.partition.regions[0].number;
    let lead = rig
        .locator_of_motor(rig.partition.regions[0].motors[0])
        .clone();
    save(
        &locator_member_file_name(region, 3),
        &member_like(&lead, 0.3, |_| {}),
    );
    save(
        &locator_member_file_name(region, 2),
        &member_like(&lead, 0.1, |_| {}),
    );
    assert_eq!(
        locator_member_file_name(region, 1),
        locator_file_name(region)
    );
    let load = || load_with_defaults(dir.path(), &rig);
    let detector = load().unwrap();
    // Members in their number order after the plain file.
    let means: Vec<f32> = detector
        .locator_models(region)
        .map(|m| m.meta().mean[0])
        .collect();
    let base = lead.meta().mean[0];
    assert_eq!(means, [base, base + 0.1, base + 0.3]);
    for other in &rig.partition.regions[1..] {
        assert_eq!(detector.locator_models(other.number).count(), 1);
    }
    assert_eq!(detector.locator_models(99).count(), 0);

    let misnumbered = dir.path().join(format!("locator-r{region}-1.safetensors"));
    save(&format!("locator-r{region}-1.safetensors"), &lead);
    let err = load().unwrap_err();
    assert!(
        matches!(&err, DetectorError::MemberNumber { path } if *path == misnumbered),
        "{err:?}"
    );
    assert!(err.to_string().contains("-1.safetensors"), "{err}");
    std::fs::remove_file(&misnumbered).unwrap();

    save("locator-r9-2.safetensors", &lead);
    let err = load().unwrap_err();
    assert!(
        matches!(err, DetectorError::UnexpectedFile { region: 9, .. }),
        "{err:?}"
    );
    std::fs::remove_file(dir.path().join("locator-r9-2.safetensors")).unwrap();

    // A member whose metadata claims another region is named by its file.
    let wrong = rig
        .locator_of_motor(rig.partition.regions[1].motors[0])
        .clone();
    save(&locator_member_file_name(region, 2), &wrong);
    let err = load().unwrap_err().to_string();
    assert!(err.contains(&locator_member_file_name(region, 2)), "{err}");
}

/// A second region model like the rig's, normalising with its mean moved by `shift`.
fn region_member(rig: &Rig, shift: f32, edit: impl FnOnce(&mut ModelMeta)) -> Model {
    let mut meta = rig.region.meta().clone();
    meta.mean[0] += shift;
    edit(&mut meta);
    region_model_with(meta)
}

fn with_regions(
    rig: &Rig,
    regions: Vec<Model>,
    config: DetectorConfig,
) -> Result<Detector, DetectorError> {
    let groups = rig.locators.iter().map(|m| vec![m.clone()]).collect();
    Detector::with_ensembles(regions, groups, &rig.partition, &rig.airframe, config)
}

/// What a region `model` outputs on a window of the raw roll residual `roll`.
fn region_output_of(model: &Model, roll: f32) -> Vec<f32> {
    let meta = model.meta();
    let x = (roll - meta.mean[0]) / meta.std[0];
    let mut model = model.clone();
    model.classify_window(&[x; REGION_WINDOW]).unwrap().to_vec()
}

#[test]
fn the_region_stage_reports_the_mean_of_its_members_in_both_modes() {
    let rig = Rig::hexadecarotor();
    let region = rig.region_of(3);
    let roll = rig.roll_for(Some(region));
    let second = region_member(&rig, 0.3 * REGION_STD, |_| {});
    let (a, b) = (
        region_output_of(&rig.region, roll),
        region_output_of(&second, roll),
    );
    assert_ne!(
        argmax(&a),
        argmax(&b),
        "the members must disagree: {a:?} {b:?}"
    );
    let mean: Vec<f32> = a.iter().zip(&b).map(|(x, y)| (x + y) / 2.0).collect();
    for region_stream_spacing in [0, 2] {
        let config = DetectorConfig {
            region_stream_spacing,
            ..DetectorConfig::default()
        };
        let regions = vec![rig.region.clone(), second.clone()];
        let mut detector = with_regions(&rig, regions, config).unwrap();
        assert_eq!(detector.region_models().count(), 2);
        // Past the streams' first output (spacing 2 adds up to one step of history).
        let events = feed_range(&mut detector, 0..READY_STEP + 10, roll, 0.0);
        assert!(
            confirmations(&events).is_empty(),
            "no mean reaches the confidence"
        );
        let seen = detector.region_probabilities();
        assert_eq!(seen.len(), mean.len());
        for (got, want) in seen.iter().zip(&mean) {
            assert!(
                (got - want).abs() < 1e-6,
                "spacing {region_stream_spacing}: {seen:?} against the mean {mean:?}"
            );
        }
    }
    // Agreeing members confirm as one model does.
    let twin = region_member(&rig, 0.0, |_| {});
    let mut detector = with_regions(
        &rig,
        vec![rig.region.clone(), twin],
        DetectorConfig::default(),
    )
    .unwrap();
    let events = feed_range(&mut detector, 0..READY_STEP + 10, roll, 0.0);
    let confirmed: Vec<usize> = confirmations(&events).iter().map(|c| c.1).collect();
    assert_eq!(confirmed, [region]);
}

#[test]
fn region_members_that_disagree_are_refused_and_files_load_in_order() {
    let rig = Rig::hexadecarotor();
    let reversed = region_member(&rig, 0.0, |m| m.class_targets.reverse());
    let err = with_regions(
        &rig,
        vec![rig.region.clone(), reversed],
        DetectorConfig::default(),
    )
    .unwrap_err();
    assert!(
        matches!(&err, DetectorError::EnsembleMismatch { what, ensemble, .. }
            if what.starts_with("classes") && ensemble == "the region model"),
        "{err:?}"
    );
    let locator = rig.locators[0].clone();
    let err = with_regions(
        &rig,
        vec![rig.region.clone(), locator],
        DetectorConfig::default(),
    )
    .unwrap_err();
    assert!(matches!(err, DetectorError::WrongRole { .. }), "{err:?}");
    let err = with_regions(&rig, vec![], DetectorConfig::default()).unwrap_err();
    assert!(matches!(err, DetectorError::NoRegionModel), "{err:?}");

    let dir = temp_dir("region-ensemble");
    let save = |file: &str, model: &Model| save_model_as(dir.path(), file, model);
    save_rig(&rig, dir.path());
    save(
        &region_member_file_name(3),
        &region_member(&rig, 0.2, |_| {}),
    );
    save(
        &region_member_file_name(2),
        &region_member(&rig, 0.1, |_| {}),
    );
    let load = || load_with_defaults(dir.path(), &rig);
    let detector = load().unwrap();
    let base = rig.region.meta().mean[0];
    let means: Vec<f32> = detector.region_models().map(|m| m.meta().mean[0]).collect();
    assert_eq!(means, [base, base + 0.1, base + 0.2]);
    save("region-1.safetensors", &rig.region);
    let err = load().unwrap_err();
    assert!(matches!(err, DetectorError::MemberNumber { .. }), "{err:?}");
}
