//! The product's accuracy, latency and false-alarm targets, checked against one evaluation.
//!
//! The targets are the issue's, written once here so the report, the JSON and the model card
//! all say the same thing; a target without the data to check it (no window tables, no
//! fault-free hours) is reported as not checked rather than as met.

use std::fmt::Write;

use serde::Serialize;

use super::{DetectorSummary, WindowLabelling, WindowTable};

/// One target and how the evaluation did against it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetCheck {
    /// What is measured.
    pub name: String,
    /// The goal, in words (e.g. "≥ 99.5 %").
    pub goal: String,
    /// The measured value, in the goal's unit; `None` when this evaluation cannot say.
    pub measured: Option<f64>,
    /// Whether the goal is met (`None`: not checked).
    pub met: Option<bool>,
}

fn at_least(name: &str, goal: f64, unit: &str, measured: Option<f64>) -> TargetCheck {
    TargetCheck {
        name: name.into(),
        goal: format!("≥ {goal} {unit}"),
        measured,
        met: measured.map(|m| m >= goal),
    }
}

fn at_most(name: &str, goal: f64, unit: &str, measured: Option<f64>) -> TargetCheck {
    TargetCheck {
        name: name.into(),
        goal: format!("≤ {goal} {unit}"),
        measured,
        met: measured.map(|m| m <= goal),
    }
}

/// Every target, in the order.
pub fn check_targets(tables: &[WindowTable], cascade: &DetectorSummary) -> Vec<TargetCheck> {
    // The window targets are set on the windows the models were trained to classify; tables
    // labelled the paper's way are for comparison and leave them unchecked.
    let training = || {
        tables
            .iter()
            .filter(|t| t.labelling == WindowLabelling::Training)
    };
    let region = training()
        .find(|t| t.is_region())
        .map(|t| 100.0 * t.metrics.accuracy);
    let worst_locator_class = training()
        .filter(|t| !t.is_region())
        .flat_map(|t| t.metrics.per_class.iter().map(|c| 100.0 * c.recall))
        .reduce(f64::min);
    let latency = cascade.latency;
    let mut checks = vec![
        at_least("region model window accuracy", 99.5, "%", region),
        at_least(
            "worst locator class (recall)",
            99.0,
            "%",
            worst_locator_class,
        ),
        at_least(
            "end-to-end motor accuracy",
            99.0,
            "%",
            (cascade.failure_flights > 0).then_some(100.0 * cascade.motor_accuracy),
        ),
        at_least(
            "failure flights evaluated",
            500.0,
            "flights",
            Some(cascade.failure_flights as f64),
        ),
        at_most("latency p50", 0.15, "s", latency.map(|l| l.p50_s)),
        at_most("latency p95", 0.3, "s", latency.map(|l| l.p95_s)),
    ];
    let hours = cascade.fault_free_hours;
    // A flag before the failure on a failure flight is a false flag too.
    let flags = cascade.false_flags + cascade.early_false_alarms;
    checks.push(TargetCheck {
        name: "false flags (fault-free flights ≥ 10 h, and before failures)".into(),
        goal: "0 in ≥ 10 h".into(),
        measured: Some(flags as f64),
        met: Some(flags == 0 && hours >= 10.0),
    });
    checks
}

/// The targets as a Markdown table.
pub fn targets_markdown(checks: &[TargetCheck]) -> String {
    let mut out =
        String::from("### Targets\n\n| target | goal | measured | met |\n|---|---|---|---|\n");
    for c in checks {
        let measured = c.measured.map_or("–".to_string(), |m| format!("{m:.3}"));
        let met = match c.met {
            Some(true) => "yes",
            Some(false) => "**no**",
            None => "not checked",
        };
        let _ = writeln!(out, "| {} | {} | {measured} | {met} |", c.name, c.goal);
    }
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::Latency;
    use rotorfdi_train::{ClassSpec, Metrics};

    fn summary(correct: usize, flights: usize, false_flags: usize, hours: f64) -> DetectorSummary {
        DetectorSummary {
            failure_flights: flights,
            correct,
            wrong_motor: flights - correct,
            missed: 0,
            unlocated: 0,
            early_false_alarms: 0,
            motor_accuracy: correct as f64 / flights as f64,
            latency: Some(Latency {
                p50_s: 0.1,
                p95_s: 0.4,
                max_s: 0.9,
            }),
            fault_free_flights: 10,
            fault_free_hours: hours,
            false_flags,
            false_flags_per_hour: false_flags as f64 / hours,
        }
    }

    #[test]
    fn each_target_is_judged_on_its_own_figure() {
        let checks = check_targets(&[], &summary(995, 1000, 0, 12.0));
        let met = |name: &str| {
            checks
                .iter()
                .find(|c| c.name.starts_with(name))
                .unwrap()
                .met
        };
        assert_eq!(met("region model"), None, "no window tables: not checked");
        assert_eq!(met("end-to-end"), Some(true));
        assert_eq!(met("failure flights"), Some(true));
        assert_eq!(met("latency p50"), Some(true));
        assert_eq!(met("latency p95"), Some(false));
        assert_eq!(met("false flags"), Some(true));
        let short = check_targets(&[], &summary(995, 1000, 0, 2.0));
        let flags = short.iter().find(|c| c.name.starts_with("false")).unwrap();
        assert_eq!(
            flags.met,
            Some(false),
            "zero flags in 2 h does not show the 10 h goal"
        );
        let md = targets_markdown(&checks);
        assert!(
            md.contains("| latency p95 | ≤ 0.3 s | 0.400 | **no** |"),
            "{md}"
        );
    }

    /// A two-class table whose every window is right.
    fn perfect_table(model: &str, labelling: WindowLabelling) -> WindowTable {
        let classes: Vec<ClassSpec> = ["no_fault", "M1"]
            .iter()
            .zip([None, Some(1)])
            .map(|(label, target)| ClassSpec {
                label: label.to_string(),
                target,
            })
            .collect();
        WindowTable {
            model: model.into(),
            labels: classes.iter().map(|c| c.label.clone()).collect(),
            metrics: Metrics::from_predictions(&classes, &[0, 1, 1], &[0, 1, 1], 0.0),
            by_scenario: Vec::new(),
            labelling,
        }
    }

    #[test]
    fn window_targets_are_checked_on_the_training_labelling_only() {
        let met = |labelling| {
            let tables = [
                perfect_table("region", labelling),
                perfect_table("locator R1", labelling),
            ];
            let checks = check_targets(&tables, &summary(995, 1000, 0, 12.0));
            [checks[0].met, checks[1].met]
        };
        assert_eq!(met(WindowLabelling::Training), [Some(true), Some(true)]);
        assert_eq!(met(WindowLabelling::PaperMajority), [None, None]);
    }
}
