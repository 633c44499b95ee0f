//! The partial-failure section of an evaluation: the cascade's figures against how much
//! thrust the failed rotor kept (the bins the targets are set on), against how the loss came
//! (a step, a ramp, a shaking cut propeller), and how close its severity estimates came.

use std::fmt::Write;

use rotorfdi_sim::FaultKind;

use super::report::breakdown;
use super::{FlightResult, OutcomeKind};

/// The bins of remaining effectiveness the targets are set on, as (upper bound, label).
pub const SEVERITY_BINS: [(f64, &str); 3] = [
    (0.5, "0–50 % left"),
    (0.7, "50–70 % left"),
    (1.0, "≥ 70 % left"),
];

/// The label of the bin `remaining` falls in.
pub fn severity_bin(remaining: f64) -> &'static str {
    SEVERITY_BINS
        .iter()
        .find(|(upper, _)| remaining < *upper)
        .map_or(SEVERITY_BINS[2].1, |(_, label)| label)
}

/// True for a flight whose failure is a loss of effectiveness.
pub fn is_partial(result: &FlightResult) -> bool {
    result
        .fault
        .is_some_and(|f| matches!(f.kind, FaultKind::LossOfEffectiveness { .. }))
}

fn onset(kind: &FaultKind) -> &'static str {
    match *kind {
        FaultKind::LossOfEffectiveness { vibration, .. } if vibration > 0.0 => {
            "cut propeller (shaking)"
        }
        FaultKind::LossOfEffectiveness { ramp_s, .. } if ramp_s > 0.0 => "ramp",
        _ => "step",
    }
}

/// How the severity estimates of the right decisions compare with the truth: how many were
/// within ±15 points, and the median and 90th-percentile error, in points.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SeverityAccuracy {
    /// Right decisions with an estimate.
    pub estimated: usize,
    /// Right decisions without one (no motor commands, or too few samples).
    pub unestimated: usize,
    /// Share of estimates within ±15 points of the truth.
    pub within_15_points: f64,
    /// Median absolute error, points.
    pub p50_error_points: f64,
    /// 90th-percentile absolute error, points.
    pub p90_error_points: f64,
}

/// The severity estimates of `results`' right decisions against their faults' truth.
pub fn severity_accuracy(results: &[FlightResult]) -> Option<SeverityAccuracy> {
    severity_accuracy_of(
        results
            .iter()
            .filter(|r| r.cascade.kind == OutcomeKind::Correct)
            .map(|r| Some((r.remaining_estimate?, r.remaining_truth?))),
    )
}

/// The same for any set of right decisions, one item each: its (estimate, truth), or `None`
/// without an estimate; `None` for no decision at all.
pub fn severity_accuracy_of(
    right: impl IntoIterator<Item = Option<(f64, f64)>>,
) -> Option<SeverityAccuracy> {
    let mut decisions = 0;
    let mut errors: Vec<f64> = right
        .into_iter()
        .inspect(|_| decisions += 1)
        .flatten()
        .map(|(estimate, truth)| 100.0 * (estimate - truth).abs())
        .collect();
    if decisions == 0 {
        return None;
    }
    errors.sort_by(f64::total_cmp);
    let at = |p: f64| {
        if errors.is_empty() {
            f64::NAN
        } else {
            super::stats::percentile(&errors, p)
        }
    };
    let within = errors.iter().filter(|e| **e <= 15.0).count();
    Some(SeverityAccuracy {
        estimated: errors.len(),
        unestimated: decisions - errors.len(),
        within_15_points: if errors.is_empty() {
            0.0
        } else {
            within as f64 / errors.len() as f64
        },
        p50_error_points: at(50.0),
        p90_error_points: at(90.0),
    })
}

impl SeverityAccuracy {
    /// How many estimates were within ±15 points.
    pub fn within_15_count(&self) -> usize {
        (self.within_15_points * self.estimated as f64).round() as usize
    }
}

/// The partial-failure section: by remaining effectiveness, by onset, and the severity
/// estimates (of stops too: a stop is 0 % left). `results` holds every flight of the run.
pub fn partial_markdown(results: &[FlightResult], coaxial: &[(usize, usize)]) -> String {
    let partials: Vec<FlightResult> = results.iter().filter(|r| is_partial(r)).cloned().collect();
    let mut out = String::new();
    if !partials.is_empty() {
        let _ = writeln!(
            out,
            "\n### Partial failures ({} flights)\n\nLatency is from the start of the loss \
             (of a ramp, its first instant).",
            partials.len()
        );
        breakdown(
            &mut out,
            "remaining effectiveness",
            &partials,
            coaxial,
            |r| {
                r.fault
                    .map(|f| severity_bin(f.kind.remaining()).to_string())
            },
        );
        breakdown(&mut out, "onset", &partials, coaxial, |r| {
            r.fault.map(|f| onset(&f.kind).to_string())
        });
    }
    let stops: Vec<FlightResult> = results
        .iter()
        .filter(|r| r.fault.is_some_and(|f| f.kind.is_stop()))
        .cloned()
        .collect();
    let rows = [("stops", stops), ("partial failures", partials)];
    if rows
        .iter()
        .all(|(_, set)| severity_accuracy(set).is_none_or(|s| s.estimated == 0))
    {
        return out;
    }
    let _ = writeln!(
        out,
        "\n### Severity estimates (right decisions)\n\n| failures | estimated | not estimated | within ±15 points | error p50 / p90 (points) |\n|---|---|---|---|---|"
    );
    for (name, set) in &rows {
        if let Some(s) = severity_accuracy(set) {
            let _ = writeln!(
                out,
                "| {name} | {} | {} | {:.1} % | {:.1} / {:.1} |",
                s.estimated,
                s.unestimated,
                100.0 * s.within_15_points,
                s.p50_error_points,
                s.p90_error_points
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::Outcome;

    fn flight(kind: OutcomeKind, fault: &str, estimate: Option<(f64, f64)>) -> FlightResult {
        let outcome = Outcome {
            kind,
            motor: Some(2),
            latency_s: Some(0.2),
        };
        FlightResult {
            seed: 1,
            scenario: "hover".into(),
            duration_s: 30.0,
            fault: Some(rotorfdi_sim::Fault::parse(fault).expect("fault parses")),
            controller: rotorfdi_sim::ControllerKind::Px4,
            cascade: outcome,
            baseline: outcome,
            attitude_only: None,
            ardupilot_check: outcome,
            px4_check: outcome,
            decision_time_s: Some(10.2),
            cascade_stages: None,
            remaining_estimate: estimate.map(|e| e.0),
            remaining_truth: estimate.map(|e| e.1),
        }
    }

    #[test]
    fn severity_bins_split_at_50_and_70_percent_left() {
        assert_eq!(severity_bin(0.0), "0–50 % left");
        assert_eq!(severity_bin(0.499), "0–50 % left");
        assert_eq!(severity_bin(0.5), "50–70 % left");
        assert_eq!(severity_bin(0.75), "≥ 70 % left");
        assert!(is_partial(&flight(OutcomeKind::Correct, "2@10:0.4", None)));
        assert!(!is_partial(&flight(OutcomeKind::Correct, "2@10", None)));
    }

    #[test]
    fn severity_accuracy_scores_right_decisions_against_the_truth_at_the_estimate() {
        let results = [
            flight(OutcomeKind::Correct, "2@10:0.4", Some((0.45, 0.4))),
            flight(OutcomeKind::Correct, "2@10:0.4", Some((0.10, 0.4))),
            flight(OutcomeKind::Correct, "2@10:0.4", None),
            // A wrong motor's estimate is not scored.
            flight(OutcomeKind::WrongMotor, "2@10:0.4", Some((0.9, 0.4))),
        ];
        let s = severity_accuracy(&results).expect("right decisions");
        assert_eq!((s.estimated, s.unestimated), (2, 1));
        assert!((s.within_15_points - 0.5).abs() < 1e-9);
        assert!((s.p90_error_points - 30.0).abs() < 1e-6);
        let md = partial_markdown(&results, &[]);
        assert!(md.contains("| 0–50 % left | 4 |"), "{md}");
        assert!(md.contains("| partial failures | 2 | 1 | 50.0 % |"), "{md}");
    }
}
