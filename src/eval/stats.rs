//! Summary figures of an evaluation: accuracy, latency percentiles, false-flag rate.

use serde::Serialize;

use super::{FlightResult, Outcome, OutcomeKind};

/// Latency percentiles, seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Latency {
    /// Median.
    pub p50_s: f64,
    /// 95th percentile.
    pub p95_s: f64,
    /// Worst.
    pub max_s: f64,
}

/// One detector's end-to-end figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DetectorSummary {
    /// Flights with a failure.
    pub failure_flights: usize,
    /// Right motor flagged after the failure.
    pub correct: usize,
    /// Wrong motor flagged after the failure.
    pub wrong_motor: usize,
    /// Nothing flagged after the failure.
    pub missed: usize,
    /// Flagged after the failure without naming a motor (PX4's attitude check).
    pub unlocated: usize,
    /// Failure flights flagged before the failure happened.
    pub early_false_alarms: usize,
    /// `correct / failure_flights`.
    pub motor_accuracy: f64,
    /// From the failure to the first correct flag.
    pub latency: Option<Latency>,
    /// Fault-free flights.
    pub fault_free_flights: usize,
    /// Their total duration, hours.
    pub fault_free_hours: f64,
    /// Fault-free flights with a flag.
    pub false_flags: usize,
    /// `false_flags / fault_free_hours`.
    pub false_flags_per_hour: f64,
}

/// Where the cascade's latency goes, over the failure flights it got right: percentiles of
/// the three times each decision reports, from the failure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StageLatencies {
    /// To the first vote of the confirming run of region votes (the region model's own delay).
    pub first_evidence: Latency,
    /// To the region confirmation (plus the region votes).
    pub region_confirmed: Latency,
    /// To the decision (plus the locator votes not already cast ahead of the confirmation).
    pub decided: Latency,
}

/// The cascade's [`StageLatencies`], `None` without a correct flight.
pub fn stage_latencies(results: &[FlightResult]) -> Option<StageLatencies> {
    let stages: Vec<_> = results
        .iter()
        .filter(|r| r.cascade.kind == OutcomeKind::Correct)
        .filter_map(|r| r.cascade_stages)
        .collect();
    let latency = |pick: fn(&super::StageTimes) -> f64| {
        let mut values: Vec<f64> = stages.iter().map(pick).collect();
        values.sort_by(f64::total_cmp);
        latency_of(&values)
    };
    Some(StageLatencies {
        first_evidence: latency(|s| s.first_evidence_s)?,
        region_confirmed: latency(|s| s.region_confirmed_s)?,
        decided: latency(|s| s.decided_s)?,
    })
}

/// Percentiles of sorted values, `None` if there are none.
pub(super) fn latency_of(sorted: &[f64]) -> Option<Latency> {
    let last = *sorted.last()?;
    Some(Latency {
        p50_s: percentile(sorted, 50.0),
        p95_s: percentile(sorted, 95.0),
        max_s: last,
    })
}

/// Nearest-rank percentile of sorted values.
pub(super) fn percentile(sorted: &[f64], p: f64) -> f64 {
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// Summarizes one detector's outcomes (`pick` chooses cascade or baseline).
pub fn summarize(
    results: &[FlightResult],
    pick: impl Fn(&FlightResult) -> Outcome,
) -> DetectorSummary {
    let (failures, fault_free): (Vec<&FlightResult>, Vec<&FlightResult>) =
        results.iter().partition(|r| r.fault.is_some());
    let count = |set: &[&FlightResult], kind| set.iter().filter(|r| pick(r).kind == kind).count();
    // A check that names no motor is timed on its unlocated flags: how soon it would have
    // told the pilot that something failed.
    let timed = |kind: OutcomeKind| kind == OutcomeKind::Correct || kind == OutcomeKind::Unlocated;
    let mut latencies: Vec<f64> = failures
        .iter()
        .filter(|r| timed(pick(r).kind))
        .filter_map(|r| pick(r).latency_s)
        .collect();
    latencies.sort_by(f64::total_cmp);
    let latency = latency_of(&latencies);
    // Folded from +0.0: an empty float `sum` is -0.0, which the report printed as "-0.0 hours".
    let hours = fault_free.iter().fold(0.0, |h, r| h + r.duration_s) / 3600.0;
    let correct = count(&failures, OutcomeKind::Correct);
    let false_flags = count(&fault_free, OutcomeKind::FalseAlarm);
    DetectorSummary {
        failure_flights: failures.len(),
        correct,
        wrong_motor: count(&failures, OutcomeKind::WrongMotor),
        missed: count(&failures, OutcomeKind::Missed),
        unlocated: count(&failures, OutcomeKind::Unlocated),
        early_false_alarms: count(&failures, OutcomeKind::FalseAlarm),
        motor_accuracy: if failures.is_empty() {
            0.0
        } else {
            correct as f64 / failures.len() as f64
        },
        latency,
        fault_free_flights: fault_free.len(),
        fault_free_hours: hours,
        false_flags,
        false_flags_per_hour: if hours > 0.0 {
            false_flags as f64 / hours
        } else {
            0.0
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(percentile(&v, 50.0), 10.0);
        assert_eq!(percentile(&v, 95.0), 19.0);
        assert_eq!(percentile(&v, 100.0), 20.0);
        assert_eq!(percentile(&[3.0], 95.0), 3.0);
    }

    fn flight(kind: OutcomeKind, stages: Option<(f64, f64, f64)>) -> FlightResult {
        let outcome = Outcome {
            kind,
            motor: Some(3),
            latency_s: stages.map(|s| s.2),
        };
        FlightResult {
            seed: 1,
            scenario: "hover".into(),
            duration_s: 30.0,
            fault: Some(rotorfdi_sim::Fault::stop(3, 10.0)),
            controller: rotorfdi_sim::ControllerKind::Px4,
            cascade: outcome,
            baseline: outcome,
            attitude_only: None,
            ardupilot_check: outcome,
            px4_check: outcome,
            decision_time_s: stages.map(|s| 10.0 + s.2),
            cascade_stages: stages.map(|(first, confirmed, decided)| super::super::StageTimes {
                first_evidence_s: first,
                region_confirmed_s: confirmed,
                decided_s: decided,
            }),
            remaining_estimate: None,
            remaining_truth: None,
        }
    }

    #[test]
    fn stage_latencies_cover_correct_flights_only() {
        let results = [
            flight(OutcomeKind::Correct, Some((0.10, 0.24, 0.26))),
            flight(OutcomeKind::Correct, Some((0.14, 0.28, 0.38))),
            flight(OutcomeKind::WrongMotor, Some((0.02, 0.16, 0.18))),
            flight(OutcomeKind::Missed, None),
        ];
        let stages = stage_latencies(&results).unwrap();
        assert_eq!(stages.first_evidence.p50_s, 0.10);
        assert_eq!(stages.first_evidence.max_s, 0.14);
        assert_eq!(stages.region_confirmed.p50_s, 0.24);
        assert_eq!(stages.decided.p95_s, 0.38);
        assert!(stage_latencies(&results[2..]).is_none());
    }

    #[test]
    fn no_fault_free_flights_are_zero_hours_not_minus_zero() {
        let results = [flight(OutcomeKind::Correct, Some((0.1, 0.2, 0.3)))];
        let summary = summarize(&results, |r| r.cascade);
        assert!(summary.fault_free_hours.is_sign_positive());
        assert_eq!(format!("{:.1}", summary.fault_free_hours), "0.0");
    }
}
