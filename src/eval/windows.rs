//! Window-level tables in the paper's Table 4 / Table 5 layout: each model on labelled test
//! windows built by the training crate's own dataset code (same features, same labelling), from
//! flights of a dataset seed the weights were not trained on.

use rotorfdi_lstm::{Model, ModelMeta};
use rotorfdi_residual::Feature;
use rotorfdi_sim::{Airframe, Scenario};
use rotorfdi_train::{
    Augmentation, Dataset, DatasetConfig, Metrics, TaskDataset, TrainError, generate_flights,
    locator_dataset, region_dataset,
};
use serde::Serialize;
use std::collections::HashMap;

use crate::Detector;

/// How the scored windows are labelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WindowLabelling {
    /// As the models were trained: a window is faulty from a few steps after the failure (the
    /// dataset defaults: 5 steps for the region model, 10 for the locators), which is what the
    /// cascade has to classify to decide within tenths of a second.
    #[default]
    Training,
    /// As the paper labels (its Tables 2–3): by majority, a window is faulty only once the
    /// failure is in more than half of its steps. Windows with the failure in fewer are left
    /// out, as the training labelling leaves out its first steps. For comparing with the
    /// paper's per-class figures, not for the targets, which are set on the training labelling.
    PaperMajority,
}

impl WindowLabelling {
    /// The post-fault steps a `window`-step window needs to count as faulty, or `None` for the
    /// dataset default.
    fn min_post_fault_steps(self, window: usize) -> Option<usize> {
        match self {
            WindowLabelling::Training => None,
            WindowLabelling::PaperMajority => Some(window / 2 + 1),
        }
    }
}

/// One model's table.
#[derive(Debug, Clone, Serialize)]
pub struct WindowTable {
    /// "region" or "locator R2 (rear-right)", with " (mean of N models)" for an ensemble.
    pub model: String,
    /// Class labels in model order.
    pub labels: Vec<String>,
    /// Scores over every window of the fresh dataset.
    pub metrics: Metrics,
    /// The same windows by the scenario of the flight they were cut from, in scenario order:
    /// where the wrong ones come from (a class's misses are seldom spread evenly).
    pub by_scenario: Vec<ScenarioWindows>,
    /// How its windows were labelled.
    pub labelling: WindowLabelling,
}

/// One scenario's share of a table's windows.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ScenarioWindows {
    /// Scenario name.
    pub scenario: String,
    /// Windows from its flights.
    pub windows: usize,
    /// Of them, classified wrong.
    pub wrong: usize,
}

impl WindowTable {
    /// Whether this is the region model's table (the others are locators').
    pub fn is_region(&self) -> bool {
        self.model.starts_with("region")
    }
}

/// Every window of all three splits: none of these flights was seen in training.
fn all_windows(task: &TaskDataset) -> impl Iterator<Item = (&[f32], u32, u64)> {
    [&task.train, &task.validation, &task.test]
        .into_iter()
        .flat_map(|d: &Dataset| {
            (0..d.len())
                .filter_map(move |i| Some((d.window_data(i)?, d.labels[i], *d.flight_ids.get(i)?)))
        })
}

/// Counts windows and wrong ones per scenario; `scenario_of` maps a flight seed to its
/// scenario's index in `names`.
fn by_scenario(
    names: &[String],
    scenario_of: &HashMap<u64, usize>,
    outcomes: &[(u64, bool)],
) -> Vec<ScenarioWindows> {
    let mut rows: Vec<ScenarioWindows> = names
        .iter()
        .map(|name| ScenarioWindows {
            scenario: name.clone(),
            windows: 0,
            wrong: 0,
        })
        .collect();
    for (flight, right) in outcomes {
        if let Some(row) = scenario_of.get(flight).and_then(|&k| rows.get_mut(k)) {
            row.windows += 1;
            row.wrong += usize::from(!right);
        }
    }
    rows.retain(|row| row.windows > 0);
    rows
}

/// Scores `models` on every window of the task: one model, or an ensemble whose mean output is
/// its prediction, as the detector runs it; also returns each window's flight and whether it
/// was right. A window a model cannot take is an error, not a skip: skipping would report a
/// table over no windows for a model whose inputs the windows miss.
fn score(
    task: &TaskDataset,
    models: &mut [Model],
) -> Result<(Metrics, Vec<(u64, bool)>), TrainError> {
    let (mut truth, mut predicted) = (Vec::new(), Vec::new());
    let mut outcomes = Vec::new();
    let mut probabilities = Vec::new();
    for (window, label, flight) in all_windows(task) {
        probabilities.clear();
        for model in models.iter_mut() {
            let output = model.classify_raw_window(window).map_err(|e| {
                TrainError::Config(format!("{:?} model on its windows: {e}", task.role))
            })?;
            if probabilities.is_empty() {
                probabilities.extend_from_slice(output);
            } else {
                for (sum, p) in probabilities.iter_mut().zip(output) {
                    *sum += p;
                }
            }
        }
        let best = probabilities
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or(0, |(i, _)| i);
        truth.push(label);
        predicted.push(best as u32);
        outcomes.push((flight, best as u32 == label));
    }
    let metrics = Metrics::from_predictions(&task.classes, &truth, &predicted, 0.0);
    Ok((metrics, outcomes))
}

/// The residual features a model reads, from its metadata.
fn features_of(meta: &ModelMeta) -> Result<Vec<Feature>, TrainError> {
    meta.features
        .iter()
        .map(|name| Feature::parse(name).map_err(|e| TrainError::Config(e.to_string())))
        .collect()
}

/// Builds fresh labelled windows from `flights_per_motor` failure flights per motor (and twice
/// as many fault-free flights) under `dataset_seed`, labelled as `labelling` says, and scores
/// every model of `detector`.
pub fn window_tables(
    airframe: &Airframe,
    scenarios: &[Scenario],
    detector: &Detector,
    dataset_seed: u64,
    flights_per_motor: usize,
    labelling: WindowLabelling,
) -> Result<Vec<WindowTable>, TrainError> {
    let region_meta = detector.region_model().meta();
    let locator_window = detector
        .partition()
        .regions
        .iter()
        .filter_map(|r| detector.locator_model(r.number))
        .map(|m| m.meta().window)
        .max()
        .unwrap_or(DatasetConfig::default().locator_window);
    let mut config = DatasetConfig {
        seed: dataset_seed,
        // Each model is scored on the inputs and window length it was trained on.
        region_features: features_of(region_meta)?,
        region_window: region_meta.window,
        locator_window,
        faulty_flights_per_motor: flights_per_motor,
        fault_free_flights: 2 * flights_per_motor,
        augmentation: Augmentation {
            enabled: false,
            ..Augmentation::default()
        },
        // Scored on the natural mix of no-fault windows, not the training curriculum's.
        hard_negative_fraction: 0.0,
        ..DatasetConfig::default()
    };
    if let Some(steps) = labelling.min_post_fault_steps(config.region_window) {
        config.labels.min_post_fault_steps = steps;
    }
    let set = generate_flights(
        airframe,
        scenarios,
        &config,
        &indicatif::ProgressBar::hidden(),
    )?;
    let names: Vec<String> = scenarios.iter().map(|s| s.name.clone()).collect();
    let scenario_of: HashMap<u64, usize> = set
        .flights
        .iter()
        .map(|f| (f.spec.seed, f.spec.scenario))
        .collect();
    let table = |model: String, task: &TaskDataset, models: &mut [Model]| {
        let (metrics, outcomes) = score(task, models)?;
        Ok::<_, TrainError>(WindowTable {
            model,
            labels: task.classes.iter().map(|c| c.label.clone()).collect(),
            metrics,
            by_scenario: by_scenario(&names, &scenario_of, &outcomes),
            labelling,
        })
    };
    let mut tables = Vec::new();
    let region_task = region_dataset(&set, &config);
    let mut region_models: Vec<Model> = detector.region_models().cloned().collect();
    let title = format!("region{}", ensemble_note(region_models.len()));
    tables.push(table(title, &region_task, &mut region_models)?);
    for region in &set.partition.regions {
        let Some(model) = detector.locator_model(region.number) else {
            continue;
        };
        config.locator_features = features_of(model.meta())?;
        config.locator_window = model.meta().window;
        if let Some(steps) = labelling.min_post_fault_steps(config.locator_window) {
            config.locator_labels.min_post_fault_steps = steps;
        }
        // A locator with a no-fault class is scored on no-fault windows too, as many as per
        // motor.
        config.targets.locator_no_fault = if model.meta().class_targets.contains(&None) {
            config.targets.locator_per_motor
        } else {
            0
        };
        let task = locator_dataset(&set, region, &config);
        let mut members: Vec<Model> = detector.locator_models(region.number).cloned().collect();
        let ensemble = ensemble_note(members.len());
        let title = format!("locator R{} ({}){ensemble}", region.number, region.name);
        tables.push(table(title, &task, &mut members)?);
    }
    Ok(tables)
}

/// How a table's title tells an ensemble's mean from one model.
fn ensemble_note(members: usize) -> String {
    match members {
        1 => String::new(),
        n => format!(" (mean of {n} models)"),
    }
}

/// Markdown: per class samples, correct, incorrect, accuracy, precision, recall, F1.
pub fn window_markdown(tables: &[WindowTable]) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    for t in tables {
        let labelling = match t.labelling {
            WindowLabelling::Training => "",
            WindowLabelling::PaperMajority => ", the paper's majority labelling",
        };
        let _ = writeln!(
            out,
            "### {} (window accuracy {:.2} %{labelling})\n",
            t.model,
            100.0 * t.metrics.accuracy
        );
        let _ = writeln!(
            out,
            "| class | samples | correct | incorrect | accuracy | precision | recall | F1 |"
        );
        let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
        for (k, c) in t.metrics.per_class.iter().enumerate() {
            let correct = t
                .metrics
                .confusion
                .get(k)
                .and_then(|row| row.get(k))
                .copied()
                .unwrap_or(0);
            let accuracy = if c.support == 0 {
                0.0
            } else {
                correct as f64 / c.support as f64
            };
            let _ = writeln!(
                out,
                "| {} | {} | {correct} | {} | {:.2} % | {:.4} | {:.4} | {:.4} |",
                c.label,
                c.support,
                c.support - correct,
                100.0 * accuracy,
                c.precision,
                c.recall,
                c.f1
            );
        }
        let _ = writeln!(out);
        if !t.by_scenario.is_empty() {
            let rows: Vec<String> = t
                .by_scenario
                .iter()
                .map(|r| format!("{} {}/{}", r.scenario, r.wrong, r.windows))
                .collect();
            let _ = writeln!(out, "Wrong windows by scenario: {}.\n", rows.join(", "));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_labelling_needs_the_failure_in_more_than_half_the_window() {
        assert_eq!(
            WindowLabelling::PaperMajority.min_post_fault_steps(150),
            Some(76)
        );
        assert_eq!(
            WindowLabelling::PaperMajority.min_post_fault_steps(130),
            Some(66)
        );
        assert_eq!(WindowLabelling::Training.min_post_fault_steps(150), None);
        // Still a band the dataset accepts: it must start before the 3 s it ends at.
        let config = DatasetConfig::default();
        let start_s = 76.0 / config.pipeline.rate_hz;
        assert!(start_s < config.locator_labels.max_post_fault_s);
    }

    #[test]
    fn wrong_windows_are_counted_against_their_flights_scenario() {
        let names = [
            "hover".to_string(),
            "steps".to_string(),
            "orbit".to_string(),
        ];
        let scenario_of = HashMap::from([(10, 0), (11, 1), (12, 1)]);
        // Flight 99 is in no plan: counted nowhere rather than against a wrong scenario.
        let outcomes = [
            (10, true),
            (11, false),
            (12, false),
            (12, true),
            (99, false),
        ];
        let rows = by_scenario(&names, &scenario_of, &outcomes);
        let counts: Vec<_> = rows
            .iter()
            .map(|r| (r.scenario.as_str(), r.windows, r.wrong))
            .collect();
        assert_eq!(
            counts,
            [("hover", 1, 0), ("steps", 3, 2)],
            "orbit had no window"
        );
    }
}
