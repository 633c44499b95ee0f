//! Second failures: a rotor stops, the autopilot reallocates on `B_f`, and a second rotor
//! stops 2–30 s later (or, on half the flights, nothing more happens). The monitor is rearmed
//! [`REARM_AFTER_S`] after its first decision ([`crate::Monitor::rearm`]) and judged on what
//! it decides next: the second motor, another one, nothing, or a flag on a reallocated
//! vehicle with no second failure (a false second flag).
//!
//! The loop is closed: the simulator's fault manager reallocates on the monitor's mask at
//! each decision, as the simulator flown as a MAVLink vehicle does on `FDI_MASK`. So the first
//! failure is found on the vehicle that lost it (not one already reallocated under the
//! detector), a late first decision leaves it unreallocated for longer, and a wrong one
//! reallocates a healthy rotor while the failed one stays in the allocation. The second
//! failure is scored on the flights whose first decision was right.
//!
//! The same loop flies partial failures ([`evaluate_reallocated_partial`]): one loss of
//! effectiveness, no second failure, and the question is the first decision's severity
//! estimate, which has to be made on a vehicle that stops commanding the flagged rotor as
//! soon as it is flagged. Every flight records that estimate and the truth it is judged
//! against.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rotorfdi_sim::{Airframe, Fault, PartialFailureFamily, Scenario, SimOptions, Simulation};
use serde::Serialize;

use super::{EVAL_SEED_BASE, Outcome, OutcomeKind, judge};
use crate::feed::{published_sample, push, seconds};
use crate::{Monitor, MonitorEvent};

/// Seconds after the first decision the monitor is rearmed: the reallocated vehicle has
/// settled by then (the simulator's reallocation settles within 2 s).
pub const REARM_AFTER_S: f64 = 2.0;

/// Seeds of the second-failure flights: a range of their own in the plan's seed space.
const SECOND_SEED_OFFSET: u64 = 3 << 30;
/// Seeds of the closed-loop partial-failure flights: another range of their own.
const PARTIAL_SEED_OFFSET: u64 = 5 << 29;

/// One second-failure flight.
#[derive(Debug, Clone, Serialize)]
pub struct SecondResult {
    /// Simulation seed.
    pub seed: u64,
    /// Scenario name.
    pub scenario: String,
    /// The first stop.
    pub first: Fault,
    /// The second stop, if this flight has one.
    pub second: Option<Fault>,
    /// The cascade's first decision, judged against the first stop.
    pub first_outcome: Outcome,
    /// What it decided after the rearm, judged against the second stop (a flag on a flight
    /// without one is a false alarm).
    pub second_outcome: Outcome,
    /// Seconds flown rearmed (from the rearm to the end, or to the second stop).
    pub rearmed_s: f64,
    /// The first decision's severity estimate, with the seconds from the decision to the
    /// estimate.
    pub first_severity: Option<(f32, f64)>,
    /// The first failure's true remaining effectiveness when that estimate was made (0 for a
    /// stop, whose every mode stops the rotor; of a ramp, how far it had come).
    pub first_truth_remaining: Option<f64>,
    /// The severity estimate of the decision after the rearm, if any, with the seconds from
    /// that decision to the estimate.
    pub second_severity: Option<(f32, f64)>,
}

/// Flies `flights` second-failure flights (motors and scenarios cycle; every other flight has
/// no second failure) from `seed`'s own seed range.
pub fn evaluate_second(
    flights: usize,
    seed: u64,
    airframe: &Airframe,
    scenarios: &[Scenario],
    monitor: &Monitor,
) -> Result<Vec<SecondResult>, rotorfdi_sim::SimError> {
    evaluate_closed_loop(flights, seed, airframe, scenarios, monitor, None)
}

/// Flies `flights` closed-loop flights whose one failure is a loss of effectiveness drawn
/// from `partial` (motors and scenarios cycle), from `seed`'s own seed range: the vehicle
/// reallocates on each decision, and the severity estimate has to be made on that vehicle.
pub fn evaluate_reallocated_partial(
    flights: usize,
    seed: u64,
    airframe: &Airframe,
    scenarios: &[Scenario],
    monitor: &Monitor,
    partial: &PartialFailureFamily,
) -> Result<Vec<SecondResult>, rotorfdi_sim::SimError> {
    evaluate_closed_loop(flights, seed, airframe, scenarios, monitor, Some(partial))
}

/// The closed-loop flights: the first failure a stop with every other flight a second one,
/// or (with `partial`) a drawn loss of effectiveness and nothing more.
fn evaluate_closed_loop(
    flights: usize,
    seed: u64,
    airframe: &Airframe,
    scenarios: &[Scenario],
    monitor: &Monitor,
    partial: Option<&PartialFailureFamily>,
) -> Result<Vec<SecondResult>, rotorfdi_sim::SimError> {
    let n = airframe.rotor_count();
    let offset = if partial.is_some() {
        PARTIAL_SEED_OFFSET
    } else {
        SECOND_SEED_OFFSET
    };
    let base = EVAL_SEED_BASE | (seed << 32) | offset;
    let mut rng = ChaCha8Rng::seed_from_u64(base);
    let plan: Vec<Planned> = (0..flights)
        .map(|i| {
            let first = i % n + 1;
            // The second rotor: any other one, drawn.
            let second = (first + rng.random_range(1..n)) % n;
            let at = rng.random_range(0.0..1.0);
            let gap = rng.random_range(0.0..1.0);
            Planned {
                seed: base + i as u64,
                scenario: (i / n) % scenarios.len().max(1),
                first: (first, at),
                // Every other flight has no second failure.
                second: (partial.is_none() && i.is_multiple_of(2))
                    .then_some((if second == 0 { n } else { second }, gap)),
            }
        })
        .collect();
    super::fly_in_parallel(&plan, &|_, _| {}, |p| {
        fly(
            p.seed,
            airframe,
            &scenarios[p.scenario],
            monitor,
            p.first,
            p.second,
            partial,
        )
    })
}

/// One planned second-failure flight: (motor, fraction of the first window) of the first
/// stop, (motor, fraction of the gap) of the second.
struct Planned {
    seed: u64,
    scenario: usize,
    first: (usize, f64),
    second: Option<(usize, f64)>,
}

fn fly(
    seed: u64,
    airframe: &Airframe,
    scenario: &Scenario,
    prototype: &Monitor,
    (first_motor, at): (usize, f64),
    second: Option<(usize, f64)>,
    partial: Option<&PartialFailureFamily>,
) -> Result<SecondResult, rotorfdi_sim::SimError> {
    let mut sim = Simulation::new(airframe, scenario, vec![], seed, SimOptions::default())?;
    let duration_s = sim.truth().plan.duration_s;
    let first_s = 5.0 + at * (0.3 * duration_s).max(1.0);
    let first = match partial {
        Some(family) => sim.inject_drawn_partial(first_motor, first_s, family)?,
        None => sim.inject_drawn_stop(first_motor, first_s)?,
    };
    let second = match second {
        Some((motor, gap)) => {
            let room = (duration_s - first_s - 5.0).clamp(2.0, 30.0);
            Some(sim.inject_drawn_stop(motor, first_s + 2.0 + gap * (room - 2.0))?)
        }
        None => None,
    };
    let mut monitor = prototype.clone();
    monitor.reset();
    monitor.set_thrust_expo(sim.truth().world.sensors.command_thrust_expo);
    let mut decisions: Vec<(usize, f64)> = Vec::new();
    let mut rearm_at: Option<f64> = None;
    let mut rearmed_from: Option<f64> = None;
    // Closed loop: the vehicle's fault manager reallocates on the monitor's mask as soon as
    // a decision comes, as the simulator flown as a MAVLink vehicle does on `FDI_MASK`.
    let mut mask: Option<Vec<bool>> = None;
    // (motor, decision time, remaining, estimate time) of every estimate.
    let mut severities: Vec<(usize, f64, f32, f64)> = Vec::new();
    loop {
        for published in sim.drain() {
            let Some(sample) = published_sample(&published) else {
                continue;
            };
            push(&mut monitor, &sample, |event| match event {
                MonitorEvent::FaultDetected(d) => {
                    decisions.push((d.motor, d.decision_time_s));
                    mask = Some(d.mask.as_slice().to_vec());
                }
                MonitorEvent::SeverityEstimated(e) => {
                    severities.push((e.motor, e.decision_time_s, e.remaining, e.time_s))
                }
                _ => {}
            });
            if rearmed_from.is_none()
                && let Some(&(_, t)) = decisions.first()
                && sample.time_s() >= *rearm_at.get_or_insert(t + REARM_AFTER_S)
            {
                monitor.rearm();
                rearmed_from = Some(sample.time_s());
            }
        }
        if let Some(failed) = mask.take() {
            sim.set_failed_mask(&failed);
        }
        if sim.finished() {
            break;
        }
        sim.step();
    }
    let truth = sim.truth();
    let clock = |f: &Fault| seconds(truth.timestamp_us(f.time_s));
    let end_s = seconds(truth.timestamp_us(duration_s));
    let second_time = second.as_ref().map(clock);
    let after_rearm: Option<(usize, f64)> =
        rearmed_from.and_then(|from| decisions.iter().skip(1).copied().find(|&(_, t)| t >= from));
    // The estimate of a decision: (remaining, estimate time).
    let estimate_of = |decision: Option<(usize, f64)>| {
        let (motor, decided_s) = decision?;
        severities
            .iter()
            .find(|&&(m, t, _, _)| m == motor && t == decided_s)
            .map(|&(_, decided_s, remaining, at_s)| (remaining, decided_s, at_s))
    };
    let after = |(remaining, decided_s, at_s): (f32, f64, f64)| (remaining, at_s - decided_s);
    let first_estimate = estimate_of(decisions.first().copied());
    Ok(SecondResult {
        seed,
        scenario: scenario.name.clone(),
        first,
        second,
        first_outcome: judge(
            Some(first.motor),
            Some(clock(&first)),
            decisions.first().copied(),
        ),
        second_outcome: judge(second.map(|f| f.motor), second_time, after_rearm),
        rearmed_s: rearmed_from.map_or(0.0, |from| (second_time.unwrap_or(end_s) - from).max(0.0)),
        first_severity: first_estimate.map(after),
        first_truth_remaining: first_estimate.map(|(_, _, at_s)| {
            if first.kind.is_stop() {
                return 0.0;
            }
            let flight_time_s = at_s - (clock(&first) - first.time_s);
            first.effect(flight_time_s, 0.0).effectiveness
        }),
        second_severity: estimate_of(after_rearm).map(after),
    })
}

/// The second-failure section: the second failure's accuracy and latency on the flights with
/// one (whose first decision was right), and false second flags on the reallocated flights
/// without one.
pub fn second_markdown(results: &[SecondResult]) -> String {
    use std::fmt::Write;
    let first_right = |r: &&SecondResult| r.first_outcome.kind == OutcomeKind::Correct;
    let with: Vec<&SecondResult> = results
        .iter()
        .filter(|r| r.second.is_some())
        .filter(first_right)
        .collect();
    let without: Vec<&SecondResult> = results
        .iter()
        .filter(|r| r.second.is_none())
        .filter(first_right)
        .collect();
    let count =
        |set: &[&SecondResult], kind| set.iter().filter(|r| r.second_outcome.kind == kind).count();
    let mut latencies: Vec<f64> = with
        .iter()
        .filter(|r| r.second_outcome.kind == OutcomeKind::Correct)
        .filter_map(|r| r.second_outcome.latency_s)
        .collect();
    latencies.sort_by(f64::total_cmp);
    let latency = super::stats::latency_of(&latencies).map_or("– / –".to_string(), |l| {
        format!("{:.3} / {:.3}", l.p50_s, l.p95_s)
    });
    let hours = without.iter().map(|r| r.rearmed_s).sum::<f64>() / 3600.0;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\n### Second failures ({} flights, rearmed {REARM_AFTER_S} s after the first decision)\n\n\
         {} of {} first decisions right. Of the flights with a right first decision:\n\n\
         | flights | second motor right | wrong | missed | flagged before it | latency p50 / p95 (s) |\n|---|---|---|---|---|---|\n\
         | {} with a second stop | {} ({:.1} %) | {} | {} | {} | {latency} |\n\n\
         False second flags on the {} reallocated flights without one: {} in {:.2} h rearmed.",
        results.len(),
        results.iter().filter(first_right).count(),
        results.len(),
        with.len(),
        count(&with, OutcomeKind::Correct),
        100.0 * count(&with, OutcomeKind::Correct) as f64 / with.len().max(1) as f64,
        count(&with, OutcomeKind::WrongMotor),
        count(&with, OutcomeKind::Missed),
        count(&with, OutcomeKind::FalseAlarm),
        without.len(),
        count(&without, OutcomeKind::FalseAlarm),
        hours
    );
    let second_right = with
        .iter()
        .filter(|r| r.second_outcome.kind == OutcomeKind::Correct);
    // Second failures are stops: 0 left.
    let s = estimated_of(second_right.map(|r| {
        r.second_severity
            .map(|(remaining, _)| (f64::from(remaining), 0.0))
    }));
    let _ = writeln!(
        out,
        "\nSeverity of the right second decisions (stops, on the vehicle reallocated twice): \
         {} of {} estimated, {} within ±15 points.",
        s.estimated,
        s.estimated + s.unestimated,
        s.within_15_count(),
    );
    let right: Vec<&SecondResult> = results.iter().filter(first_right).collect();
    let mut after: Vec<f64> = right
        .iter()
        .filter_map(|r| r.first_severity.map(|(_, after)| after))
        .collect();
    after.sort_by(f64::total_cmp);
    let s = estimated_of(right.iter().map(|r| first_estimate(r)));
    let _ = writeln!(
        out,
        "\nSeverity of the right first decisions (stops: 0 % left, on the reallocated vehicle): \
         {} of {} estimated, {} within ±15 points{}.",
        s.estimated,
        right.len(),
        s.within_15_count(),
        super::stats::latency_of(&after).map_or(String::new(), |l| format!(
            ", made {:.3} / {:.3} s (p50 / p95) after the decision",
            l.p50_s, l.p95_s
        ))
    );
    out
}

/// [`super::severity_accuracy_of`], with nothing estimated for no decision at all.
fn estimated_of(right: impl IntoIterator<Item = Option<(f64, f64)>>) -> super::SeverityAccuracy {
    super::severity_accuracy_of(right).unwrap_or(super::SeverityAccuracy {
        estimated: 0,
        unestimated: 0,
        within_15_points: 0.0,
        p50_error_points: f64::NAN,
        p90_error_points: f64::NAN,
    })
}

/// The first decision's (estimate, truth), if it was estimated.
fn first_estimate(r: &SecondResult) -> Option<(f64, f64)> {
    Some((f64::from(r.first_severity?.0), r.first_truth_remaining?))
}

/// The closed-loop partial-failure section: by bin of remaining effectiveness, how many first
/// decisions were right and how close their severity estimates, made on the vehicle that
/// reallocated on the decision, came to the truth.
pub fn reallocated_partial_markdown(results: &[SecondResult]) -> String {
    use std::fmt::Write;
    let mut out = format!(
        "\n### Partial failures on a vehicle that reallocates on the decision ({} flights)\n\n\
         | remaining effectiveness | flights | right motor | severity estimated | within ±15 points | error p50 / p90 (points) |\n|---|---|---|---|---|---|",
        results.len()
    );
    for (_, label) in super::SEVERITY_BINS {
        let mine: Vec<&SecondResult> = results
            .iter()
            .filter(|r| super::severity_bin(r.first.kind.remaining()) == label)
            .collect();
        if mine.is_empty() {
            continue;
        }
        let right: Vec<&&SecondResult> = mine
            .iter()
            .filter(|r| r.first_outcome.kind == OutcomeKind::Correct)
            .collect();
        let s = estimated_of(right.iter().map(|r| first_estimate(r)));
        let spread = if s.estimated == 0 {
            "– / –".to_string()
        } else {
            format!("{:.1} / {:.1}", s.p50_error_points, s.p90_error_points)
        };
        let _ = write!(
            out,
            "\n| {label} | {} | {} ({:.1} %) | {} | {} ({:.1} %) | {spread} |",
            mine.len(),
            right.len(),
            100.0 * right.len() as f64 / mine.len() as f64,
            s.estimated,
            s.within_15_count(),
            100.0 * s.within_15_points,
        );
    }
    out.push('\n');
    out
}
