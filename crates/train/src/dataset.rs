//! Labelled, balanced, split, augmented window datasets for the region model and the locators.

use std::collections::BTreeSet;

use rotorfdi_lstm::ModelRole;
use rotorfdi_residual::Feature;
use rotorfdi_sim::Region;
use serde::Serialize;

use crate::augment::{augment, feature_stats};
use crate::config::{DatasetConfig, LabelRule};
use crate::flights::FlightSet;
pub use crate::mining::Miner;
use crate::mining::{HardShare, Suspicion, choose_with_hard_negatives};
use crate::sampling;
use crate::seeds::{self, tag};
use crate::windows::{WindowLabel, WindowRef, candidate_windows};

/// Which side of the train/validation/test divide a flight (and all its windows) is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Fitted on.
    Train,
    /// Early stopping and model selection.
    Validation,
    /// Reported once, never used for any decision.
    Test,
}

impl Split {
    /// All splits in order.
    pub const ALL: [Split; 3] = [Split::Train, Split::Validation, Split::Test];

    /// Lower-case name.
    pub const fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Validation => "validation",
            Split::Test => "test",
        }
    }

    fn slot(self) -> usize {
        self as usize
    }
}

/// One output class of a model.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ClassSpec {
    /// Label stored in the model metadata.
    pub label: String,
    /// Region number (region model; `None` = no fault) or 1-based motor (locator).
    pub target: Option<u32>,
}

/// Windows of one split, contiguous `[len x window x num_features]` f32, raw (unnormalized).
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Steps per window.
    pub window: usize,
    /// Features per step.
    pub num_features: usize,
    /// All windows back to back, each row-major `[window x num_features]`.
    pub data: Vec<f32>,
    /// Class index of each window.
    pub labels: Vec<u32>,
    /// Seed of the flight each window was cut from.
    pub flight_ids: Vec<u64>,
}

impl Dataset {
    fn empty(window: usize, num_features: usize) -> Self {
        Self {
            window,
            num_features,
            data: Vec::new(),
            labels: Vec::new(),
            flight_ids: Vec::new(),
        }
    }

    /// Number of windows.
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    /// True if there are no windows.
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    /// Values per window.
    pub fn window_len(&self) -> usize {
        self.window * self.num_features
    }

    /// Window `i`, row-major `[window x num_features]`.
    pub fn window_data(&self, i: usize) -> Option<&[f32]> {
        let n = self.window_len();
        self.data.get(i * n..(i + 1) * n)
    }

    /// Windows per class.
    pub fn class_counts(&self, num_classes: usize) -> Vec<usize> {
        let mut counts = vec![0; num_classes];
        for &label in &self.labels {
            if let Some(count) = counts.get_mut(label as usize) {
                *count += 1;
            }
        }
        counts
    }

    /// The distinct flights the windows come from.
    pub fn flights(&self) -> BTreeSet<u64> {
        self.flight_ids.iter().copied().collect()
    }

    /// FNV-1a over every value, label and flight id: equal digests mean equal datasets.
    pub fn digest(&self) -> u64 {
        let mut hash = Fnv1a::default();
        hash.write(&(self.window as u64).to_le_bytes());
        hash.write(&(self.num_features as u64).to_le_bytes());
        self.data.iter().for_each(|v| hash.write(&v.to_le_bytes()));
        self.labels
            .iter()
            .for_each(|v| hash.write(&v.to_le_bytes()));
        self.flight_ids
            .iter()
            .for_each(|v| hash.write(&v.to_le_bytes()));
        hash.0
    }

    fn push(&mut self, values: impl Iterator<Item = f32>, label: u32, flight: u64) {
        self.data.extend(values);
        self.labels.push(label);
        self.flight_ids.push(flight);
    }
}

struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Self(0xCBF2_9CE4_8422_2325)
    }
}

impl Fnv1a {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01B3);
        }
    }
}

/// How many windows were available and taken, per class, in one split.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SplitSummary {
    /// Labelled candidate windows per class.
    pub candidates: Vec<usize>,
    /// Windows taken per class.
    pub selected: Vec<usize>,
    /// Of those, how many repeat a window already taken (too few candidates for the target;
    /// repeats in the training split still differ by their augmentation).
    pub repeated: Vec<usize>,
}

/// A model's whole dataset: classes, splits and the normalization fitted on the train split.
#[derive(Debug, Clone)]
pub struct TaskDataset {
    /// Region model or the locator of one region.
    pub role: ModelRole,
    /// Input features in column order.
    pub features: Vec<Feature>,
    /// Output classes in order.
    pub classes: Vec<ClassSpec>,
    /// Window length, steps.
    pub window: usize,
    /// Grid rate, Hz.
    pub rate_hz: f64,
    /// Training windows (augmented if configured).
    pub train: Dataset,
    /// Validation windows.
    pub validation: Dataset,
    /// Test windows.
    pub test: Dataset,
    /// Per-feature mean of the training split.
    pub mean: Vec<f32>,
    /// Per-feature standard deviation of the training split.
    pub std: Vec<f32>,
    /// Availability and selection counts, train/validation/test.
    pub summary: [SplitSummary; 3],
}

impl TaskDataset {
    /// `region` or `locator-r{N}`; also the stem of the weight file.
    pub fn name(&self) -> String {
        match self.role {
            ModelRole::Region => "region".into(),
            ModelRole::Locator { region } => format!("locator-r{region}"),
        }
    }

    /// The windows of `split`.
    pub fn split(&self, split: Split) -> &Dataset {
        match split {
            Split::Train => &self.train,
            Split::Validation => &self.validation,
            Split::Test => &self.test,
        }
    }

    /// Digest over all three splits and the normalization.
    pub fn digest(&self) -> u64 {
        let mut hash = Fnv1a::default();
        for split in Split::ALL {
            hash.write(&self.split(split).digest().to_le_bytes());
        }
        self.mean
            .iter()
            .chain(&self.std)
            .for_each(|v| hash.write(&v.to_le_bytes()));
        hash.0
    }

    /// Features of a window normalized with the training statistics, `(x - mean) / std`.
    pub fn normalized(&self, dataset: &Dataset) -> Vec<f32> {
        let f = self.features.len();
        dataset
            .data
            .iter()
            .enumerate()
            .map(|(i, &x)| (x - self.mean[i % f]) / self.std[i % f])
            .collect()
    }
}

/// The paper's region-model features (roll and pitch residuals and their rates), the default of
/// [`DatasetConfig::region_features`].
pub const REGION_FEATURES: [Feature; 4] = [
    Feature::Roll,
    Feature::Pitch,
    Feature::RollRate,
    Feature::PitchRate,
];

/// The region classifier's dataset: `no_fault` plus one class per region of the partition.
/// Hard no-fault windows by residual energy; see [`region_dataset_mined`] for mining them with
/// a model.
pub fn region_dataset(set: &FlightSet, config: &DatasetConfig) -> TaskDataset {
    region_dataset_mined(set, config, None)
}

/// [`region_dataset`] with the hard no-fault windows chosen by `miner`, a region model (see
/// [`DatasetConfig::hard_negative_model`]), when given.
pub fn region_dataset_mined(
    set: &FlightSet,
    config: &DatasetConfig,
    miner: Option<&Miner>,
) -> TaskDataset {
    let regions = &set.partition.regions;
    let mut classes = vec![ClassSpec {
        label: "no_fault".into(),
        target: None,
    }];
    classes.extend(regions.iter().map(|r| ClassSpec {
        label: format!("R{} {}", r.number, r.name),
        target: Some(r.number as u32),
    }));
    let mut targets = vec![config.targets.region_no_fault];
    targets.extend(regions.iter().map(|_| config.targets.region_per_region));
    let class_of = |label: WindowLabel| match label {
        WindowLabel::NoFault => Some(0),
        WindowLabel::Faulty { motor, .. } => regions
            .iter()
            .position(|r| r.motors.contains(&motor))
            .map(|i| i + 1),
        WindowLabel::Excluded => None,
    };
    let task = TaskShape {
        role: ModelRole::Region,
        task_id: 0,
        features: config.region_features.clone(),
        classes,
        targets,
        window: config.region_window,
        labels: config.labels,
        hard_negative_fraction: config.hard_negative_fraction,
        suspicion: Suspicion::AnyFault,
    };
    build(set, config, task, class_of, miner)
}

/// The locator dataset of `region`: one class per motor of the region from its post-fault
/// windows, after a `no_fault` class when
/// [`BalanceTargets::locator_no_fault`](crate::BalanceTargets::locator_no_fault) asks for one.
pub fn locator_dataset(set: &FlightSet, region: &Region, config: &DatasetConfig) -> TaskDataset {
    locator_dataset_mined(set, region, config, None)
}

/// [`locator_dataset`] with the hard windows of its `no_fault` class chosen by `miner`, a
/// region model (see [`DatasetConfig::locator_hard_negative_model`]): those it most believes
/// to be a failure in `region`.
pub fn locator_dataset_mined(
    set: &FlightSet,
    region: &Region,
    config: &DatasetConfig,
    miner: Option<&Miner>,
) -> TaskDataset {
    // With a no-fault class it comes first, as in the region model.
    let no_fault = config.targets.locator_no_fault > 0;
    let offset = usize::from(no_fault);
    let mut classes = Vec::new();
    let mut targets = Vec::new();
    if no_fault {
        classes.push(ClassSpec {
            label: "no_fault".into(),
            target: None,
        });
        targets.push(config.targets.locator_no_fault);
    }
    classes.extend(region.motors.iter().map(|&m| ClassSpec {
        label: format!("M{m}"),
        target: Some(m as u32),
    }));
    targets.extend(
        region
            .motors
            .iter()
            .map(|_| config.targets.locator_per_motor),
    );
    let class_of = |label: WindowLabel| match label {
        WindowLabel::Faulty { motor, .. } => region
            .motors
            .iter()
            .position(|&m| m == motor)
            .map(|i| i + offset),
        WindowLabel::NoFault => no_fault.then_some(0),
        WindowLabel::Excluded => None,
    };
    let task = TaskShape {
        role: ModelRole::Locator {
            region: region.number as u32,
        },
        task_id: region.number as u64,
        features: config.locator_features.clone(),
        classes,
        targets,
        window: config.locator_window,
        labels: config.locator_labels,
        hard_negative_fraction: if no_fault {
            config.hard_negative_fraction
        } else {
            0.0
        },
        suspicion: Suspicion::Region(region.number as u32),
    };
    build(set, config, task, class_of, miner)
}

struct TaskShape {
    role: ModelRole,
    task_id: u64,
    features: Vec<Feature>,
    classes: Vec<ClassSpec>,
    targets: Vec<usize>,
    window: usize,
    labels: LabelRule,
    /// Share of class 0 (no fault) drawn from its hardest candidates, see [`DatasetConfig`].
    hard_negative_fraction: f64,
    /// What a miner ranks the hard no-fault windows by.
    suspicion: Suspicion,
}

fn build(
    set: &FlightSet,
    config: &DatasetConfig,
    task: TaskShape,
    class_of: impl Fn(WindowLabel) -> Option<usize>,
    miner: Option<&Miner>,
) -> TaskDataset {
    let num_classes = task.classes.len();
    let mut pools: [Vec<Vec<WindowRef>>; 3] =
        std::array::from_fn(|_| vec![Vec::new(); num_classes]);
    // Per split and class, the indices into its pool of the windows ending early after the
    // failure (see `LabelRule::early_fraction`).
    let mut early: [Vec<Vec<usize>>; 3] = std::array::from_fn(|_| vec![Vec::new(); num_classes]);
    for (index, flight) in set.flights.iter().enumerate() {
        let split = set.splits.get(index).copied().unwrap_or(Split::Train);
        let windows = candidate_windows(
            index,
            flight,
            task.window,
            config.stride,
            &task.labels,
            set.rate_hz,
        );
        for (window, label) in windows {
            if let Some(class) = class_of(label).filter(|&c| c < num_classes) {
                let pool = &mut pools[split.slot()][class];
                if matches!(label, WindowLabel::Faulty { early: true, .. }) {
                    early[split.slot()][class].push(pool.len());
                }
                pool.push(window);
            }
        }
    }

    let columns: Vec<usize> = task.features.iter().map(|f| f.column()).collect();
    let mut splits = Split::ALL.map(|_| Dataset::empty(task.window, columns.len()));
    let mut summary = Split::ALL.map(|_| SplitSummary {
        candidates: vec![0; num_classes],
        selected: vec![0; num_classes],
        repeated: vec![0; num_classes],
    });
    for split in Split::ALL {
        let fraction = match split {
            Split::Train => config.split.train,
            Split::Validation => config.split.validation,
            Split::Test => config.split.test(),
        };
        let (dataset, summary) = (&mut splits[split.slot()], &mut summary[split.slot()]);
        for (class, pool) in pools[split.slot()].iter().enumerate() {
            let want = (task.targets[class] as f64 * fraction).round() as usize;
            let parts = [
                tag::BALANCE,
                task.task_id,
                split.slot() as u64,
                class as u64,
            ];
            let mut rng = seeds::rng(config.seed, &parts);
            let early = &early[split.slot()][class];
            let chosen = if class == 0 && task.hard_negative_fraction > 0.0 {
                let share = HardShare {
                    set,
                    pool,
                    window: task.window,
                    fraction: task.hard_negative_fraction,
                    suspicion: task.suspicion,
                };
                choose_with_hard_negatives(&share, want, miner, &mut rng)
            } else if task.labels.early_fraction > 0.0 && !early.is_empty() {
                sampling::choose_with_share(
                    pool.len(),
                    early,
                    want,
                    task.labels.early_fraction,
                    &mut rng,
                )
            } else {
                seeds::choose(pool.len(), want, &mut rng)
            };
            summary.candidates[class] = pool.len();
            summary.selected[class] = chosen.len();
            summary.repeated[class] = chosen.len().saturating_sub(pool.len());
            for &i in &chosen {
                let window = pool[i];
                let flight = &set.flights[window.flight];
                let rows = &flight.segments[window.segment].steps[window.start..][..task.window];
                let values = rows.iter().flat_map(|row| columns.iter().map(|&c| row[c]));
                dataset.push(values, class as u32, flight.spec.seed);
            }
        }
    }
    let [mut train, validation, test] = splits;
    if config.augmentation.enabled {
        augment(&mut train, config, task.task_id);
    }
    let (mean, std) = feature_stats(&train);
    TaskDataset {
        role: task.role,
        features: task.features,
        classes: task.classes,
        window: task.window,
        rate_hz: set.rate_hz,
        train,
        validation,
        test,
        mean,
        std,
        summary,
    }
}
