//! Dataset generation: reproducibility, thread independence, split by flight, balance,
//! labelling against ground truth and normalization.

use crate::common;
use common::flights;

use std::collections::BTreeSet;

use rotorfdi_train::{
    DatasetConfig, FlightSet, Miner, Split, TaskDataset, locator_dataset, locator_dataset_mined,
    region_dataset, region_dataset_mined,
};

fn all_tasks(set: &FlightSet, config: &DatasetConfig) -> Vec<TaskDataset> {
    let mut tasks = vec![region_dataset(set, config)];
    tasks.extend(
        set.partition
            .regions
            .iter()
            .map(|r| locator_dataset(set, r, config)),
    );
    tasks
}

#[test]
fn same_seed_gives_identical_bytes_for_any_thread_count() {
    let one_thread = DatasetConfig {
        threads: 1,
        ..common::tiny_config(11)
    };
    let two_threads = DatasetConfig {
        threads: 2,
        ..common::tiny_config(11)
    };
    let (a, b) = (flights(&one_thread), flights(&two_threads));
    assert_eq!(a.flights, b.flights, "flight features are bit-identical");
    assert_eq!(a.splits, b.splits);
    let tasks_a = all_tasks(&a, &one_thread);
    let tasks_b = all_tasks(&b, &two_threads);
    for (ta, tb) in tasks_a.iter().zip(&tasks_b) {
        for split in Split::ALL {
            assert_eq!(
                ta.split(split),
                tb.split(split),
                "{} {}",
                ta.name(),
                split.name()
            );
        }
        assert_eq!(ta.digest(), tb.digest());
        assert_eq!((&ta.mean, &ta.std), (&tb.mean, &tb.std));
    }

    let other = flights(&common::tiny_config(12));
    let other_region = region_dataset(&other, &common::tiny_config(12));
    assert_ne!(
        other_region.digest(),
        tasks_a[0].digest(),
        "the seed matters"
    );
}

#[test]
fn no_flight_contributes_to_two_splits() {
    let config = common::tiny_config(5);
    let set = flights(&config);
    for task in all_tasks(&set, &config) {
        let sets: Vec<BTreeSet<u64>> = Split::ALL
            .iter()
            .map(|&s| task.split(s).flights())
            .collect();
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            assert!(
                sets[i].is_disjoint(&sets[j]),
                "{}: a flight is in both {} and {}",
                task.name(),
                Split::ALL[i].name(),
                Split::ALL[j].name()
            );
        }
        // Each window sits in the split its flight was assigned to.
        for split in Split::ALL {
            for seed in task.split(split).flights() {
                let index = set
                    .flights
                    .iter()
                    .position(|f| f.spec.seed == seed)
                    .unwrap();
                assert_eq!(set.splits[index], split);
            }
        }
        assert!(!task.train.is_empty() && !task.validation.is_empty() && !task.test.is_empty());
    }
    // Every class stratum puts flights in every split.
    for motor in 1..=set.rotor_count() {
        let splits: BTreeSet<_> = set
            .flights
            .iter()
            .zip(&set.splits)
            .filter(|(f, _)| f.spec.fault_motor == Some(motor))
            .map(|(_, s)| s.name())
            .collect();
        assert_eq!(splits.len(), 3, "motor {motor} flights in {splits:?}");
    }
}

#[test]
fn classes_are_balanced_to_their_targets() {
    let config = common::tiny_config(5);
    let set = flights(&config);
    let region = region_dataset(&set, &config);
    let want = |total: usize, fraction: f64| (total as f64 * fraction).round() as usize;
    let train_counts = region.train.class_counts(region.classes.len());
    assert_eq!(train_counts[0], want(config.targets.region_no_fault, 0.7));
    for &count in &train_counts[1..] {
        assert_eq!(count, want(config.targets.region_per_region, 0.7));
    }
    assert_eq!(region.classes[0].target, None);
    let targets: Vec<_> = region.classes[1..].iter().map(|c| c.target).collect();
    let numbers: Vec<_> = set
        .partition
        .regions
        .iter()
        .map(|r| Some(r.number as u32))
        .collect();
    assert_eq!(targets, numbers);
    // Enough candidates here, so nothing is repeated.
    assert!(
        region
            .summary
            .iter()
            .all(|s| s.repeated.iter().all(|&r| r == 0))
    );

    let locator = locator_dataset(&set, &set.partition.regions[0], &config);
    let counts = locator.validation.class_counts(locator.classes.len());
    assert!(
        counts
            .iter()
            .all(|&c| c == want(config.targets.locator_per_motor, 0.15))
    );
    assert_eq!(locator.features.len(), 6);
    assert_eq!(locator.window, config.locator_window);
    assert_eq!(
        locator.test.data.len(),
        locator.test.len() * config.locator_window * 6
    );
}

#[test]
fn faulty_windows_show_the_fault_and_no_fault_windows_do_not() {
    // Uniform no-fault windows: this is about the labels, not the hard-negative share.
    let config = uniform_negatives_config();
    let set = flights(&config);
    let region = region_dataset(&set, &config);
    // A stopped rotor tips the vehicle: the roll/pitch residual at the end of a faulty window
    // is far larger than in fault-free windows.
    let no_fault = mean_end_magnitude(&region, &region.validation, 0);
    for class in 1..region.classes.len() as u32 {
        let faulty = mean_end_magnitude(&region, &region.validation, class);
        assert!(
            faulty > 3.0 * no_fault,
            "class {class}: {faulty} vs {no_fault}"
        );
    }
}

#[test]
fn normalization_is_fitted_on_the_training_split() {
    let config = common::tiny_config(5);
    let set = flights(&config);
    let region = region_dataset(&set, &config);
    let (mean, std) = rotorfdi_train::feature_stats(&region.train);
    assert_eq!((mean, std), (region.mean.clone(), region.std.clone()));
    let normalized = region.normalized(&region.train);
    let f = region.features.len();
    for k in 0..f {
        let column: Vec<f64> = normalized
            .iter()
            .skip(k)
            .step_by(f)
            .map(|&v| f64::from(v))
            .collect();
        let m = column.iter().sum::<f64>() / column.len() as f64;
        let v = column.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / column.len() as f64;
        assert!(
            m.abs() < 1e-3 && (v.sqrt() - 1.0).abs() < 1e-3,
            "feature {k}: {m} {v}"
        );
    }
    // The validation split was not used: its own statistics differ.
    assert_ne!(
        rotorfdi_train::feature_stats(&region.validation).0,
        region.mean
    );
}

/// A tiny set's configuration with every no-fault window drawn uniformly and no augmentation:
/// the baseline the hard-negative tests compare against.
fn uniform_negatives_config() -> DatasetConfig {
    DatasetConfig {
        augmentation: rotorfdi_train::Augmentation {
            enabled: false,
            ..Default::default()
        },
        hard_negative_fraction: 0.0,
        ..common::tiny_config(5)
    }
}

/// Mean over the windows of `class` in `d` (a split of `task`) of the last step's larger
/// roll/pitch residual, the first two features.
fn mean_end_magnitude(task: &TaskDataset, d: &rotorfdi_train::Dataset, class: u32) -> f32 {
    let f = task.features.len();
    let ends: Vec<f32> = (0..d.len())
        .filter(|&i| d.labels[i] == class)
        .map(|i| {
            let last = &d.window_data(i).unwrap()[(task.window - 1) * f..];
            last[0].abs().max(last[1].abs())
        })
        .collect();
    ends.iter().sum::<f32>() / ends.len() as f32
}

/// Number of no-fault training windows of `task` and the mean of `score` over them.
fn no_fault_mean(task: &TaskDataset, mut score: impl FnMut(&[f32]) -> f64) -> (usize, f64) {
    let d = &task.train;
    let scores: Vec<f64> = (0..d.len())
        .filter(|&i| d.labels[i] == 0)
        .map(|i| score(d.window_data(i).unwrap()))
        .collect();
    (
        scores.len(),
        scores.iter().sum::<f64>() / scores.len() as f64,
    )
}

/// A random (fixed-seed) model shaped and labelled for `task`.
fn random_model_for(task: &TaskDataset, seed: u64) -> rotorfdi_lstm::Model {
    let meta = rotorfdi_train::model_meta(task, "octax", 8, serde_json::json!({}));
    let weights =
        rotorfdi_lstm::ModelWeights::random(task.features.len(), &[8], task.classes.len(), seed);
    rotorfdi_lstm::Model::from_weights(meta, &weights).unwrap()
}

#[test]
fn hard_negatives_bring_in_the_no_fault_windows_with_the_largest_residuals() {
    let uniform = uniform_negatives_config();
    let hard = DatasetConfig {
        hard_negative_fraction: 1.0,
        ..uniform.clone()
    };
    let set = flights(&uniform);
    let energy = |config: &DatasetConfig| {
        let region = region_dataset(&set, config);
        let f = region.features.len();
        no_fault_mean(&region, |w| {
            w.chunks_exact(f)
                .map(|r| f64::from(r[0]).powi(2) + f64::from(r[1]).powi(2))
                .sum::<f64>()
        })
    };
    let (n_uniform, e_uniform) = energy(&uniform);
    let (n_hard, e_hard) = energy(&hard);
    assert_eq!(n_uniform, n_hard, "same class size either way");
    assert!(e_hard > 1.5 * e_uniform, "{e_hard} vs {e_uniform}");
}

#[test]
fn a_miner_brings_in_the_no_fault_windows_it_finds_most_faulty() {
    let uniform = uniform_negatives_config();
    let mined_config = DatasetConfig {
        hard_negative_fraction: 0.5,
        ..uniform.clone()
    };
    let set = flights(&uniform);
    // Any region model over the region features will do: the test checks that the windows it
    // scores highest are the ones chosen, not that it is a good model.
    let reference = region_dataset(&set, &uniform);
    let model = random_model_for(&reference, 11);
    let miner = Miner::new(model.clone()).unwrap();
    let mined = region_dataset_mined(&set, &mined_config, Some(&miner));

    let mean_fault_score = |task: &TaskDataset| {
        let mut model = model.clone();
        no_fault_mean(task, |w| {
            1.0 - f64::from(model.classify_raw_window(w).unwrap()[0])
        })
    };
    let (n_uniform, s_uniform) = mean_fault_score(&reference);
    let (n_mined, s_mined) = mean_fault_score(&mined);
    assert_eq!(n_uniform, n_mined, "same class size either way");
    assert!(s_mined > s_uniform, "{s_mined} vs {s_uniform}");
    // Reproducible like every other dataset.
    let again = region_dataset_mined(&set, &mined_config, Some(&miner));
    assert_eq!(again.train.data, mined.train.data);

    // A locator is refused with a reason, not used.
    let locator = locator_dataset(&set, &set.partition.regions[0], &uniform);
    let reason = Miner::new(random_model_for(&locator, 12)).unwrap_err();
    assert!(reason.contains("not a region model"), "{reason}");
}

#[test]
fn a_locator_miner_brings_in_the_healthy_windows_it_most_takes_for_its_region() {
    let mut uniform = uniform_negatives_config();
    uniform.targets.locator_no_fault = 60;
    let mined_config = DatasetConfig {
        hard_negative_fraction: 0.5,
        ..uniform.clone()
    };
    let set = flights(&uniform);
    let model = random_model_for(&region_dataset(&set, &uniform), 13);
    let miner = Miner::new(model.clone()).unwrap();
    let region = &set.partition.regions[1];
    let class = model
        .meta()
        .class_targets
        .iter()
        .position(|t| *t == Some(region.number as u32))
        .unwrap();
    let reference = locator_dataset(&set, region, &uniform);
    let mined = locator_dataset_mined(&set, region, &mined_config, Some(&miner));
    // The region model reads its features from the most recent steps of the locator window.
    let columns: Vec<usize> = model
        .meta()
        .features
        .iter()
        .map(|name| {
            reference
                .features
                .iter()
                .position(|f| f.name() == name.as_str())
                .unwrap()
        })
        .collect();
    let steps = model.meta().window.min(reference.window);
    let region_score = |task: &TaskDataset| {
        let mut model = model.clone();
        let f = task.features.len();
        no_fault_mean(task, |w| {
            let recent = &w[(task.window - steps) * f..];
            let input: Vec<f32> = recent
                .chunks_exact(f)
                .flat_map(|row| columns.iter().map(|&c| row[c]))
                .collect();
            f64::from(model.classify_raw_window(&input).unwrap()[class])
        })
    };
    let (n_uniform, s_uniform) = region_score(&reference);
    let (n_mined, s_mined) = region_score(&mined);
    assert_eq!(n_uniform, n_mined, "same class size either way");
    assert!(s_mined > s_uniform, "{s_mined} vs {s_uniform}");
    let again = locator_dataset_mined(&set, region, &mined_config, Some(&miner));
    assert_eq!(again.train.data, mined.train.data);

    // Mining a class the locators do not have is refused up front.
    let pointless = DatasetConfig {
        locator_hard_negative_model: Some("weights/region.safetensors".into()),
        ..common::tiny_config(5)
    };
    let err = pointless.validate().unwrap_err().to_string();
    assert!(err.contains("locator_no_fault"), "{err}");
}

#[test]
fn flight_overrides_change_the_flights_reproducibly_and_are_validated() {
    use rotorfdi_sim::Range;
    use rotorfdi_train::YawStepAugmentation;
    let stepped = DatasetConfig {
        yaw_steps: Some(YawStepAugmentation {
            per_minute: Range::Fixed(10.0),
            step_deg: Range::Fixed(90.0),
        }),
        ..common::tiny_config(11)
    };
    let plain = flights(&common::tiny_config(11));
    let (a, b) = (flights(&stepped), flights(&stepped));
    assert_eq!(a.flights, b.flights, "the steps reproduce from the seed");
    assert_ne!(a.flights, plain.flights, "the steps changed no flight");
    assert_eq!(
        a.splits, plain.splits,
        "the steps change flights, not the plan"
    );

    let too_big = DatasetConfig {
        yaw_steps: Some(YawStepAugmentation {
            per_minute: Range::Fixed(1.0),
            step_deg: Range::Between([10.0, 270.0]),
        }),
        ..common::tiny_config(11)
    };
    let error = too_big.validate().expect_err("270 degrees accepted");
    assert!(error.to_string().contains("yaw_steps"), "{error}");

    let not_a_probability = DatasetConfig {
        setpoint_stamped_at_send: Some(1.5),
        ..common::tiny_config(11)
    };
    let error = not_a_probability.validate().expect_err("p = 1.5 accepted");
    assert!(
        error.to_string().contains("setpoint_stamped_at_send"),
        "{error}"
    );
    let at_send = DatasetConfig {
        setpoint_stamped_at_send: Some(1.0),
        ..common::tiny_config(11)
    };
    let (a, b) = (flights(&at_send), flights(&at_send));
    assert_eq!(
        a.flights, b.flights,
        "the stamping reproduces from the seed"
    );
    assert_ne!(
        a.flights, plain.flights,
        "stamping at sending changed no feature"
    );
}

#[test]
fn region_features_choose_the_model_inputs_column_by_column() {
    use rotorfdi_residual::Feature;
    let paper = DatasetConfig {
        hard_negative_fraction: 0.0,
        ..common::tiny_config(13)
    };
    let with_setpoint_rate = DatasetConfig {
        region_features: [
            rotorfdi_train::REGION_FEATURES.as_slice(),
            &[Feature::RollSetpointRate],
        ]
        .concat(),
        ..paper.clone()
    };
    let set = flights(&paper);
    let (a, b) = (
        region_dataset(&set, &paper),
        region_dataset(&set, &with_setpoint_rate),
    );
    assert_eq!(a.features, rotorfdi_train::REGION_FEATURES.to_vec());
    assert_eq!(b.features, with_setpoint_rate.region_features);
    // Same windows (validation: never augmented), one more column; the paper's columns equal.
    assert_eq!(a.validation.len(), b.validation.len());
    let mut setpoint_moved = false;
    for i in 0..a.validation.len() {
        let (wa, wb) = (
            a.validation.window_data(i).unwrap(),
            b.validation.window_data(i).unwrap(),
        );
        for (ra, rb) in wa.chunks(4).zip(wb.chunks(5)) {
            assert_eq!(ra, &rb[..4]);
            setpoint_moved |= rb[4] != 0.0;
        }
    }
    assert!(setpoint_moved, "the roll setpoint never moved");
    // The locators keep the paper's six residuals unless told otherwise.
    let locator = locator_dataset(&set, &set.partition.regions[0], &paper);
    assert_eq!(locator.features, Feature::RESIDUALS.to_vec());

    let twice = DatasetConfig {
        region_features: vec![Feature::Roll, Feature::Roll],
        ..paper.clone()
    };
    let error = twice
        .validate()
        .expect_err("a feature named twice accepted");
    assert!(error.to_string().contains("region_features"), "{error}");
}

/// Distinct windows of each faulty class in a split without augmentation.
fn distinct_faulty_windows(dataset: &rotorfdi_train::Dataset, classes: usize) -> Vec<usize> {
    (1..classes)
        .map(|class| {
            let windows: BTreeSet<Vec<u32>> = (0..dataset.len())
                .filter(|&i| dataset.labels[i] as usize == class)
                .filter_map(|i| dataset.window_data(i))
                .map(|w| w.iter().map(|v| v.to_bits()).collect())
                .collect();
            windows.len()
        })
        .collect()
}

#[test]
fn an_early_share_draws_the_faulty_windows_from_the_onset() {
    use rotorfdi_train::LabelRule;
    // Window ends every 4 steps (0.08 s); from 0.1 to 0.18 s after the failure at most two per
    // flight, against ~36 over the whole 0.1-3 s band.
    let onset = DatasetConfig {
        labels: LabelRule {
            early_fraction: 1.0,
            early_s: 0.18,
            ..LabelRule::default()
        },
        ..common::tiny_config(5)
    };
    let uniform = common::tiny_config(5);
    let set = flights(&uniform);
    let (early, spread) = (region_dataset(&set, &onset), region_dataset(&set, &uniform));
    let classes = early.classes.len();
    for split in [Split::Validation, Split::Test] {
        let faulty_flights = early.split(split).flights().len();
        let early_distinct = distinct_faulty_windows(early.split(split), classes);
        let spread_distinct = distinct_faulty_windows(spread.split(split), classes);
        assert!(
            early_distinct.iter().sum::<usize>() <= 2 * faulty_flights,
            "{}: {early_distinct:?} distinct onset windows from {faulty_flights} flights",
            split.name()
        );
        assert!(
            spread_distinct.iter().sum::<usize>() > early_distinct.iter().sum::<usize>() * 2,
            "{}: uniform {spread_distinct:?} vs onset {early_distinct:?}",
            split.name()
        );
    }
    assert_eq!(
        early.split(Split::Validation).class_counts(classes),
        spread.split(Split::Validation).class_counts(classes),
        "the share changes which windows, not how many"
    );

    let bad = DatasetConfig {
        labels: LabelRule {
            early_fraction: 0.5,
            early_s: 5.0,
            ..LabelRule::default()
        },
        ..common::tiny_config(5)
    };
    let error = bad
        .validate()
        .expect_err("early_s past max_post_fault_s accepted");
    assert!(error.to_string().contains("early_s"), "{error}");
}

#[test]
fn a_locator_no_fault_class_comes_first_and_holds_the_quiet_windows() {
    let base = uniform_negatives_config();
    let config = DatasetConfig {
        targets: rotorfdi_train::BalanceTargets {
            locator_no_fault: 40,
            ..base.targets
        },
        ..base.clone()
    };
    let set = flights(&config);
    for region in &set.partition.regions {
        let with = locator_dataset(&set, region, &config);
        let without = locator_dataset(&set, region, &base);
        assert_eq!(with.classes[0].label, "no_fault");
        assert_eq!(with.classes[0].target, None);
        assert_eq!(with.classes[1..], without.classes[..], "then the motors");
        let counts = with.validation.class_counts(with.classes.len());
        assert_eq!(counts[0], (40.0 * 0.15f64).round() as usize);
        assert_eq!(
            counts[1..],
            without.validation.class_counts(without.classes.len())[..]
        );
        // The no-fault windows are quiet: their last roll/pitch residual is far below the
        // faulty ones'.
        let end = |class: u32| mean_end_magnitude(&with, &with.validation, class);
        for class in 1..with.classes.len() as u32 {
            assert!(
                end(class) > 3.0 * end(0),
                "R{} class {class}",
                region.number
            );
        }
    }
}

#[test]
fn scenario_weights_fly_the_asked_mix_and_name_only_known_scenarios() {
    use rotorfdi_train::{plan_flights, scenario_rotation};
    let scenarios = [common::hover(12.0), common::orbit(12.0)];
    let (hover, orbit) = (scenarios[0].name.clone(), scenarios[1].name.clone());
    let mut config = DatasetConfig {
        fault_free_flights: 30,
        faulty_flights_per_motor: 30,
        ..common::tiny_config(3)
    };
    // Unweighted, the rotation is the scenario order: the plans of every earlier dataset.
    assert_eq!(scenario_rotation(&config, &scenarios).unwrap(), [0, 1]);

    config.scenario_weights.insert(orbit.clone(), 3);
    let rotation = scenario_rotation(&config, &scenarios).unwrap();
    let plan = plan_flights(&config, 8, &rotation);
    for fault in [None, Some(1), Some(8)] {
        let of_class: Vec<_> = plan.iter().filter(|s| s.fault_motor == fault).collect();
        let orbits = of_class.iter().filter(|s| s.scenario == 1).count();
        assert!(
            (orbits as f64 / of_class.len() as f64 - 0.75).abs() < 0.05,
            "{fault:?}: {orbits} orbits of {}",
            of_class.len()
        );
    }

    config.scenario_weights.insert(hover.clone(), 0);
    let rotation = scenario_rotation(&config, &scenarios).unwrap();
    assert!(
        plan_flights(&config, 8, &rotation)
            .iter()
            .all(|s| s.scenario == 1)
    );

    config.scenario_weights.insert(orbit, 0);
    assert!(
        scenario_rotation(&config, &scenarios).is_err(),
        "nothing left to fly"
    );
    config.scenario_weights.clear();
    config.scenario_weights.insert("atitude_steps".into(), 2);
    let error = scenario_rotation(&config, &scenarios)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("atitude_steps") && error.contains(&hover),
        "{error}"
    );
}

#[test]
fn a_held_out_physics_member_is_left_out_of_every_flight_and_a_contradiction_is_refused() {
    use rotorfdi_sim::{PhysicsMember, Randomization};
    let held_out = DatasetConfig {
        physics_held_out: vec![PhysicsMember::Coast, PhysicsMember::Ardupilot],
        ..common::tiny_config(12)
    };
    let mut randomization = Randomization::default();
    held_out.override_randomization(&mut randomization);
    assert_eq!(randomization.physics.stop_modes.coast, 0.0);
    assert_eq!(randomization.physics.controllers.ardupilot, 0.0);
    assert!(randomization.physics.stop_modes.spin_down > 0.0);
    assert!(held_out.overrides_flights());
    let (a, b) = (flights(&held_out), flights(&held_out));
    assert_eq!(
        a.flights, b.flights,
        "a held-out run reproduces from its seed"
    );
    assert_ne!(
        a.flights,
        flights(&common::tiny_config(12)).flights,
        "holding out changed no flight"
    );
    // Holding out the only member left is a family with nothing to draw.
    let contradiction = DatasetConfig {
        physics_only: vec![PhysicsMember::Coast],
        physics_held_out: vec![PhysicsMember::Coast],
        ..common::tiny_config(12)
    };
    let error = contradiction
        .validate()
        .expect_err("an empty family accepted");
    assert!(error.to_string().contains("stop_modes"), "{error}");
}

#[test]
fn a_partial_failure_share_degrades_that_share_of_rotors_and_leaves_stops_only_runs_as_they_were() {
    use rotorfdi_sim::FaultKind;
    let stops = common::tiny_config(12);
    let partial = DatasetConfig {
        partial_failure_share: 0.5,
        ..common::tiny_config(12)
    };
    partial.validate().expect("a valid share");
    let (a, b) = (flights(&partial), flights(&partial));
    assert_eq!(
        a.flights, b.flights,
        "a partial run reproduces from its seed"
    );
    let kinds: Vec<FaultKind> = a
        .flights
        .iter()
        .filter_map(|f| f.fault)
        .map(|f| f.kind)
        .collect();
    let degraded = kinds
        .iter()
        .filter(|k| matches!(k, FaultKind::LossOfEffectiveness { .. }))
        .count();
    assert!(
        degraded > 0 && degraded < kinds.len(),
        "{degraded} of {} faults partial",
        kinds.len()
    );
    assert!(kinds.iter().all(|k| k.is_stop() || k.remaining() <= 0.8));
    let plain = flights(&stops);
    assert!(
        plain
            .flights
            .iter()
            .filter_map(|f| f.fault)
            .all(|f| f.kind.is_stop()),
        "a stops-only run drew a partial failure"
    );
    // The flights without a partial failure are the stops-only run's own.
    for (p, s) in a.flights.iter().zip(&plain.flights) {
        if p.fault.is_none_or(|f| f.kind.is_stop()) {
            assert_eq!(p, s);
        }
    }
    let bad = DatasetConfig {
        partial_failure_share: 1.5,
        ..common::tiny_config(12)
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("partial_failure_share")
    );
}
