//! End to end on a tiny dataset: training lowers the loss, is reproducible, and the exported
//! file loads in the inference engine and classifies windows.

use crate::common;

use indicatif::ProgressBar;
use rotorfdi_lstm::{Model, ModelRole};
use rotorfdi_train::{
    DatasetConfig, Progress, RunConfig, TrainConfig, export_model, generate_flights, model_meta,
    region_dataset, train, train_all,
};

fn tiny_training(seed: u64) -> TrainConfig {
    TrainConfig {
        max_epochs: 2,
        batch_size: 16,
        learning_rate: 5e-3,
        ..TrainConfig::with_hidden(12, seed)
    }
}

#[test]
fn two_epochs_lower_the_loss_and_export_loads() {
    let config = common::tiny_config(21);
    let airframe = common::airframe("octax");
    let set = generate_flights(
        &airframe,
        &[common::hover(12.0), common::orbit(12.0)],
        &config,
        &ProgressBar::hidden(),
    )
    .unwrap();
    let task = region_dataset(&set, &config);
    let outcome = train(&task, &tiny_training(3), &Progress::hidden()).unwrap();
    assert_eq!(outcome.history.len(), 2);
    let (first, second) = (&outcome.history[0], &outcome.history[1]);
    assert!(
        second.train_loss < first.train_loss,
        "train loss {} -> {}",
        first.train_loss,
        second.train_loss
    );
    // Better than guessing among the classes.
    let chance = (task.classes.len() as f64).ln();
    assert!(
        outcome.validation.loss < chance,
        "{} vs {chance}",
        outcome.validation.loss
    );
    assert_eq!(outcome.validation.per_class.len(), task.classes.len());
    assert_eq!(outcome.validation.windows, task.validation.len());

    let dir = std::env::temp_dir().join(format!("rotorfdi-train-smoke-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("region.safetensors");
    let meta = model_meta(
        &task,
        &set.airframe,
        set.rotor_count(),
        serde_json::json!({"test": 1}),
    );
    export_model(&path, &meta, &outcome.weights).unwrap();
    let mut model = Model::from_file(&path).unwrap();
    assert_eq!(model.meta().role, ModelRole::Region);
    assert_eq!(model.meta().window, config.region_window);
    assert_eq!(model.meta().mean, task.mean);
    assert_eq!(
        model.meta().features,
        ["roll", "pitch", "roll_rate", "pitch_rate"]
    );
    assert_eq!(model.weights(), outcome.weights);

    // Raw windows through the engine's own normalization reproduce the training-side accuracy.
    let mut correct = 0;
    for i in 0..task.validation.len() {
        let window = task.validation.window_data(i).unwrap();
        let probs = model.classify_raw_window(window).unwrap();
        let sum: f32 = probs.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5, "probabilities sum to {sum}");
        let best = (0..probs.len())
            .max_by(|&a, &b| probs[a].total_cmp(&probs[b]))
            .unwrap();
        correct += usize::from(best as u32 == task.validation.labels[i]);
    }
    let accuracy = correct as f64 / task.validation.len() as f64;
    assert!((accuracy - outcome.validation.accuracy).abs() < 1e-9);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_same_seed_trains_identical_weights() {
    let config = DatasetConfig {
        faulty_flights_per_motor: 3,
        fault_free_flights: 3,
        ..common::tiny_config(4)
    };
    let airframe = common::airframe("octax");
    let set = generate_flights(
        &airframe,
        &[common::hover(12.0)],
        &config,
        &ProgressBar::hidden(),
    )
    .unwrap();
    let task = region_dataset(&set, &config);
    let run = |seed| {
        let cfg = TrainConfig {
            max_epochs: 1,
            hidden: vec![6],
            ..tiny_training(seed)
        };
        train(&task, &cfg, &Progress::hidden()).unwrap().weights
    };
    let (a, b, c) = (run(8), run(8), run(9));
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn train_all_writes_every_model_and_the_card() {
    let mut config = RunConfig::quick(2);
    config.dataset = common::tiny_config(2);
    for model in [&mut config.region, &mut config.locator] {
        model.hidden = vec![8];
        model.max_epochs = 1;
    }
    let airframe = common::airframe("octax");
    let dir = std::env::temp_dir().join(format!("rotorfdi-train-all-{}", std::process::id()));
    let card = train_all(
        &airframe,
        &[common::hover(12.0)],
        &config,
        &dir,
        &Progress::hidden(),
    )
    .unwrap();
    assert_eq!(card.models.len(), 1 + card.regions.len());
    let region = Model::from_file(&dir.join("region.safetensors")).unwrap();
    assert_eq!(region.meta().provenance["dataset_seed"], 2);
    assert!(region.meta().provenance["validation"]["per_class"].is_array());
    for (number, _, motors) in &card.regions {
        let locator =
            Model::from_file(&dir.join(format!("locator-r{number}.safetensors"))).unwrap();
        assert_eq!(
            locator.meta().role,
            ModelRole::Locator {
                region: *number as u32
            }
        );
        let targets: Vec<_> = motors.iter().map(|&m| Some(m as u32)).collect();
        assert_eq!(locator.meta().class_targets, targets);
        assert_eq!(locator.meta().window, config.dataset.locator_window);
    }
    let card_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("model-card.json")).unwrap())
            .unwrap();
    assert_eq!(
        card_json["models"].as_array().unwrap().len(),
        card.models.len()
    );
    assert_eq!(card_json["config"]["dataset"]["seed"], 2);
    std::fs::remove_dir_all(&dir).ok();
}
