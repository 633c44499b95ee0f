//! The whole job the binary runs: flights, the region model, one locator per region, files
//! and the model card.

use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use rotorfdi_lstm::ModelRole;
use rotorfdi_sim::{Airframe, Scenario};
use serde::Serialize;

use crate::config::DatasetConfig;
use crate::dataset::{
    Miner, SplitSummary, TaskDataset, locator_dataset_mined, region_dataset_mined,
};
use crate::export::{digest_hex, export_model, git_commit, model_meta};
use crate::flights::{FlightSet, generate_flights};
use crate::metrics::Metrics;
use crate::progress::Progress;
use crate::train::{EpochReport, TrainConfig, train};
use crate::{Split, TrainError};

/// Dataset and both models' hyperparameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunConfig {
    /// Flights, windows, labels, balance, augmentation.
    pub dataset: DatasetConfig,
    /// Region model training.
    pub region: TrainConfig,
    /// Locator training (each region's locator).
    pub locator: TrainConfig,
}

impl RunConfig {
    /// The paper's sizes: hidden 130 (region) and 150 (locators), full datasets.
    pub fn paper(seed: u64) -> Self {
        Self {
            dataset: DatasetConfig {
                seed,
                ..DatasetConfig::default()
            },
            region: TrainConfig::with_hidden(130, seed),
            locator: TrainConfig::with_hidden(150, seed),
        }
    }

    /// A run that finishes in minutes on a laptop: small datasets, narrow models, few epochs.
    /// For checking the pipeline end to end, not for flying.
    pub fn quick(seed: u64) -> Self {
        let small = |hidden| TrainConfig {
            max_epochs: 5,
            patience: 3,
            batch_size: 16,
            learning_rate: 3e-3,
            ..TrainConfig::with_hidden(hidden, seed)
        };
        Self {
            dataset: DatasetConfig::quick(seed),
            region: small(32),
            locator: small(32),
        }
    }
}

/// Windows per class in each split.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DatasetSizes {
    /// Train, validation, test availability and selection.
    pub train: SplitSummary,
    /// Validation.
    pub validation: SplitSummary,
    /// Test.
    pub test: SplitSummary,
    /// Digest of all windows, labels and normalization; equal means identical data.
    pub digest: String,
}

/// One model file's entry in the card (also stored as its metadata provenance).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelEntry {
    /// File name inside the output directory.
    pub file: String,
    /// Region or locator.
    pub role: ModelRole,
    /// Class labels.
    pub labels: Vec<String>,
    /// Input features.
    pub features: Vec<String>,
    /// Window length, steps.
    pub window: usize,
    /// Dataset seed.
    pub dataset_seed: u64,
    /// Dataset sizes per split and class.
    pub dataset: DatasetSizes,
    /// Hyperparameters.
    pub hyperparameters: TrainConfig,
    /// Always true since one-rotor regions get no locator at all; kept so that older cards
    /// (which listed an untrained locator for such regions) still read.
    pub trained: bool,
    /// Best (restored) epoch.
    pub best_epoch: usize,
    /// Epochs run.
    pub epochs_run: usize,
    /// Whether early stopping ended the run.
    pub stopped_early: bool,
    /// Training wall time, seconds.
    pub training_time_s: f64,
    /// Validation scores of the exported weights.
    pub validation: Option<Metrics>,
    /// Test scores of the exported weights.
    pub test: Option<Metrics>,
    /// Source commit.
    pub git_commit: String,
    /// For a further member of an ensemble (`locator-r2-2.safetensors`), the file of the
    /// ensemble's first member (`locator-r2.safetensors`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub member_of: Option<String>,
}

/// Everything written next to the weights in `model-card.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ModelCard {
    /// Airframe name.
    pub airframe: String,
    /// Rotor count.
    pub rotor_count: usize,
    /// Region number, name and motors.
    pub regions: Vec<(usize, String, Vec<usize>)>,
    /// Scenario names, in the order flights cycle through them.
    pub scenarios: Vec<String>,
    /// Source commit.
    pub git_commit: String,
    /// Seconds since the Unix epoch when the run finished.
    pub created_unix_s: u64,
    /// The whole configuration.
    pub config: RunConfig,
    /// Flights simulated, and how many went to each split.
    pub flights: usize,
    /// Flights per split: train, validation, test.
    pub flights_per_split: [usize; 3],
    /// Wall time of flight simulation and feature extraction, seconds.
    pub dataset_generation_s: f64,
    /// One entry per model file.
    pub models: Vec<ModelEntry>,
    /// Per-epoch history of each model, by file name.
    pub history: Vec<(String, Vec<EpochReport>)>,
    /// Wall time of the whole run, seconds.
    pub total_time_s: f64,
}

/// Which models a run trains. Each model's dataset and initial weights come from the run seed
/// and its own task alone, so retraining one part (say the region model with other settings)
/// gives exactly the files a whole run with those settings would have written for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelSelection {
    /// The region model and every locator.
    All,
    /// Only the region model.
    Region,
    /// Only the locators.
    Locators,
}

/// Simulates the flights, trains the region model and every locator, writes
/// `region.safetensors`, `locator-r{N}.safetensors` and `model-card.json` into `out_dir`.
pub fn train_all(
    airframe: &Airframe,
    scenarios: &[Scenario],
    config: &RunConfig,
    out_dir: &Path,
    progress: &Progress,
) -> Result<ModelCard, TrainError> {
    train_models(
        airframe,
        scenarios,
        config,
        ModelSelection::All,
        out_dir,
        progress,
    )
}

/// [`train_all`] for a selection of the models; the card lists only those trained.
pub fn train_models(
    airframe: &Airframe,
    scenarios: &[Scenario],
    config: &RunConfig,
    selection: ModelSelection,
    out_dir: &Path,
    progress: &Progress,
) -> Result<ModelCard, TrainError> {
    train_members(airframe, scenarios, config, selection, 1, out_dir, progress)
}

/// [`train_models`] writing ensemble member `member` (2, 3, …): `region-{member}.safetensors`
/// and `locator-r{N}-{member}.safetensors`, the files the detector averages with the plain
/// ones beside them. Member 1 writes the plain files.
pub fn train_members(
    airframe: &Airframe,
    scenarios: &[Scenario],
    config: &RunConfig,
    selection: ModelSelection,
    member: usize,
    out_dir: &Path,
    progress: &Progress,
) -> Result<ModelCard, TrainError> {
    let started = Instant::now();
    std::fs::create_dir_all(out_dir).map_err(|source| TrainError::Io {
        path: out_dir.to_owned(),
        source,
    })?;
    let bar = progress.bar(0, "flights");
    let set = generate_flights(airframe, scenarios, &config.dataset, &bar)?;
    bar.finish_and_clear();
    let dataset_generation_s = started.elapsed().as_secs_f64();
    let commit = git_commit();

    let mut models = Vec::new();
    let mut history = Vec::new();
    if selection != ModelSelection::Locators {
        let miner = load_miner(
            config.dataset.hard_negative_model.as_deref(),
            "hard_negative_model",
        )?;
        let region = region_dataset_mined(&set, &config.dataset, miner.as_ref());
        let (entry, epochs) = train_and_export(
            &set,
            &region,
            &config.region,
            (out_dir, member),
            &commit,
            progress,
        )?;
        models.push(entry.clone());
        history.push((entry.file, epochs));
    }
    let locators = if selection == ModelSelection::Region {
        &[][..]
    } else {
        &set.partition.regions[..]
    };
    let locator_miner = match locators {
        [] => None,
        _ => load_miner(
            config.dataset.locator_hard_negative_model.as_deref(),
            "locator_hard_negative_model",
        )?,
    };
    // A region of one rotor (a quadrotor's, a hexa's rotor on the y axis) has nothing to
    // locate: the detector decides on the region alone, and no model is written for it.
    for region in locators.iter().filter(|r| r.motors.len() > 1) {
        let task = locator_dataset_mined(&set, region, &config.dataset, locator_miner.as_ref());
        let (entry, epochs) = train_and_export(
            &set,
            &task,
            &config.locator,
            (out_dir, member),
            &commit,
            progress,
        )?;
        models.push(entry.clone());
        history.push((entry.file, epochs));
    }

    let mut flights_per_split = [0; 3];
    for split in &set.splits {
        flights_per_split[Split::ALL.iter().position(|s| s == split).unwrap_or(0)] += 1;
    }
    let card = ModelCard {
        airframe: set.airframe.clone(),
        rotor_count: set.rotor_count(),
        regions: set
            .partition
            .regions
            .iter()
            .map(|r| (r.number, r.name.to_owned(), r.motors.clone()))
            .collect(),
        scenarios: scenarios.iter().map(|s| s.name.clone()).collect(),
        git_commit: commit,
        created_unix_s: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
        config: config.clone(),
        flights: set.flights.len(),
        flights_per_split,
        dataset_generation_s,
        models,
        history,
        total_time_s: started.elapsed().as_secs_f64(),
    };
    // A partial run's card describes only part of the set: the caller decides how it joins
    // the card already there (the binary merges it).
    if selection == ModelSelection::All {
        let card_path = out_dir.join("model-card.json");
        let json = serde_json::to_string_pretty(&card)?;
        std::fs::write(&card_path, json).map_err(|source| TrainError::Io {
            path: card_path,
            source,
        })?;
    }
    Ok(card)
}

/// The region model at `path` as a miner; `field` names the setting in errors.
fn load_miner(path: Option<&Path>, field: &str) -> Result<Option<Miner>, TrainError> {
    let Some(path) = path else {
        return Ok(None);
    };
    let model = rotorfdi_lstm::Model::from_file(path)?;
    let miner = Miner::new(model)
        .map_err(|reason| TrainError::Config(format!("{field} {}: {reason}", path.display())))?;
    Ok(Some(miner))
}

fn train_and_export(
    set: &FlightSet,
    task: &TaskDataset,
    train_config: &TrainConfig,
    (out_dir, member): (&Path, usize),
    commit: &str,
    progress: &Progress,
) -> Result<(ModelEntry, Vec<EpochReport>), TrainError> {
    let first = format!("{}.safetensors", task.name());
    let (file, member_of) = match member {
        0 | 1 => (first, None),
        k => (format!("{}-{k}.safetensors", task.name()), Some(first)),
    };
    let path: PathBuf = out_dir.join(&file);
    let mut entry = ModelEntry {
        file,
        role: task.role.clone(),
        labels: task.classes.iter().map(|c| c.label.clone()).collect(),
        features: task
            .features
            .iter()
            .map(|f| f.name().into_owned())
            .collect(),
        window: task.window,
        dataset_seed: set.seed,
        dataset: DatasetSizes {
            train: task.summary[0].clone(),
            validation: task.summary[1].clone(),
            test: task.summary[2].clone(),
            digest: digest_hex(task.digest()),
        },
        hyperparameters: train_config.clone(),
        trained: false,
        best_epoch: 0,
        epochs_run: 0,
        stopped_early: false,
        training_time_s: 0.0,
        validation: None,
        test: None,
        git_commit: commit.to_owned(),
        member_of,
    };
    let (weights, epochs) = {
        let outcome = train(task, train_config, progress)?;
        entry.trained = true;
        entry.best_epoch = outcome.best_epoch;
        entry.epochs_run = outcome.epochs_run;
        entry.stopped_early = outcome.stopped_early;
        entry.training_time_s = outcome.training_time_s;
        entry.validation = Some(outcome.validation);
        entry.test = Some(outcome.test);
        (outcome.weights, outcome.history)
    };
    let provenance = serde_json::to_value(&entry)?;
    let meta = model_meta(task, &set.airframe, set.rotor_count(), provenance);
    export_model(&path, &meta, &weights)?;
    Ok((entry, epochs))
}
