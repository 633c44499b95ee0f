//! End-to-end evaluation: fresh simulated flights through the full cascade, streaming, on the
//! injected (vehicle) clock, exactly as the daemon runs it — and the non-learned baseline beside
//! it on the same residual steps.
//!
//! Flights are planned from an evaluation seed space that training never uses (see
//! [`EVAL_SEED_BASE`]): failure flights cycle through every motor and every scenario, and
//! fault-free flights are added until the requested flight-hours are reached. Each flight is
//! simulated, its published samples are pushed through a fresh [`Monitor`] one by one, and the
//! first decision is compared with the ground truth.
//!
//! The window tables ([`window_tables`]) score each model on freshly generated labelled
//! windows, by default labelled as the models were trained (faulty from a few steps after the
//! failure, which is what the cascade must classify to decide in tenths of a second) and on
//! request by majority, as the paper labels them ([`WindowLabelling`]), to compare with its
//! per-class figures. The targets ([`check_targets`]) are judged on the training labelling
//! only: the majority labelling drops the first half-window after each failure, the hardest
//! windows, and would flatter the models.

mod partial;
mod report;
mod second;
mod stats;
mod targets;
mod windows;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rotorfdi_residual::PipelineEvent;
use rotorfdi_sim::{
    Airframe, ControllerKind, Effectiveness, Fault, PartialFailureFamily, Scenario, SimOptions,
    Simulation,
};
use serde::Serialize;

use crate::autopilot_checks::{
    ArduPilotCheckConfig, ArduPilotMotorCheck, Px4AttitudeCheck, Px4CheckConfig,
};
use crate::baseline::{Baseline, BaselineConfig};
use crate::feed::{Sample, drive, merge, seconds, sim_command_samples, sim_samples};
use crate::{Monitor, MonitorEvent};

pub use partial::{
    SEVERITY_BINS, SeverityAccuracy, is_partial, partial_markdown, severity_accuracy,
    severity_accuracy_of, severity_bin,
};
pub use report::{detector_rows, markdown, stop_mode_name};
pub use second::{
    REARM_AFTER_S, SecondResult, evaluate_reallocated_partial, evaluate_second,
    reallocated_partial_markdown, second_markdown,
};
pub use stats::{DetectorSummary, Latency, StageLatencies, stage_latencies, summarize};
pub use targets::{TargetCheck, check_targets, targets_markdown};
pub use windows::{WindowLabelling, WindowTable, window_markdown, window_tables};

/// Evaluation seeds live in their own space: training derives its flight seeds by hashing
/// with this bit cleared (`rotorfdi_train::training_flight_seed`), evaluation always sets it.
pub const EVAL_SEED_BASE: u64 = rotorfdi_train::EVALUATION_SEED_BIT;

/// What to fly.
#[derive(Debug, Clone, Serialize)]
pub struct EvalPlan {
    /// Number of flights with one motor stop.
    pub failure_flights: usize,
    /// Fault-free flight time to accumulate, hours.
    pub fault_free_hours: f64,
    /// Offset into the evaluation seed space (different runs, different flights).
    pub seed: u64,
    /// Earliest failure time, flight seconds (after the windows have filled).
    pub earliest_fault_s: f64,
    /// Failures happen no later than this before the end of the flight, seconds.
    pub latest_fault_margin_s: f64,
    /// Flights with one partial failure (a loss of effectiveness drawn from `partial`),
    /// flown after the others from seeds of their own, so asking for them changes no other
    /// flight.
    pub partial_failure_flights: usize,
    /// What those partial failures are drawn from.
    pub partial: PartialFailureFamily,
}

impl Default for EvalPlan {
    fn default() -> Self {
        Self {
            failure_flights: 512,
            fault_free_hours: 10.0,
            seed: 0,
            earliest_fault_s: 5.0,
            latest_fault_margin_s: 5.0,
            partial_failure_flights: 0,
            partial: PartialFailureFamily::default(),
        }
    }
}

/// How one detector did on one flight.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OutcomeKind {
    /// The failed motor was flagged after the failure.
    Correct,
    /// Another motor was flagged after the failure.
    WrongMotor,
    /// Nothing was flagged after the failure.
    Missed,
    /// A failure was flagged after it happened, but no motor named (PX4's attitude check).
    Unlocated,
    /// A flag before the failure, or on a fault-free flight.
    FalseAlarm,
    /// Fault-free flight, nothing flagged.
    Quiet,
}

/// One detector's verdict on one flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Outcome {
    /// What happened.
    pub kind: OutcomeKind,
    /// The motor flagged, if any.
    pub motor: Option<usize>,
    /// Flag time minus failure time, seconds (failure flights with a flag after the failure).
    pub latency_s: Option<f64>,
}

/// One evaluated flight.
#[derive(Debug, Clone, Serialize)]
pub struct FlightResult {
    /// Simulation seed.
    pub seed: u64,
    /// Scenario name.
    pub scenario: String,
    /// Flight length, seconds.
    pub duration_s: f64,
    /// The injected failure (its kind names the stop mode), flight seconds.
    pub fault: Option<Fault>,
    /// The attitude controller that flew.
    pub controller: ControllerKind,
    /// The cascade's verdict.
    pub cascade: Outcome,
    /// The baseline's verdict.
    pub baseline: Outcome,
    /// The cascade on attitude alone, on the same flight, when the cascade has a
    /// with-commands set (then `cascade` is the verdict with the commands streamed).
    pub attitude_only: Option<Outcome>,
    /// ArduPilot's `check_for_failed_motor` on the flight's motor commands.
    pub ardupilot_check: Outcome,
    /// PX4's attitude-failure trigger (names no motor: a flag after the failure counts as
    /// [`OutcomeKind::Unlocated`]).
    pub px4_check: Outcome,
    /// Vehicle times of every cascade decision event (the first decides the outcome).
    pub decision_time_s: Option<f64>,
    /// When the cascade's decision stages came after the failure (failure flights flagged
    /// after the failure).
    pub cascade_stages: Option<StageTimes>,
    /// The cascade's estimate of the flagged rotor's remaining effectiveness (needs the
    /// motor commands, which every evaluated flight streams to the monitor).
    pub remaining_estimate: Option<f64>,
    /// The failed rotor's true effectiveness when the estimate was made (of a ramp, how far
    /// it had come; a cut propeller's shake left out).
    pub remaining_truth: Option<f64>,
}

/// The three times a cascade decision reports, relative to the failure, seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StageTimes {
    /// The first vote of the run of region votes that confirmed the region.
    pub first_evidence_s: f64,
    /// The region confirmation.
    pub region_confirmed_s: f64,
    /// The decision (the flag).
    pub decided_s: f64,
}

/// One planned flight.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Planned {
    seed: u64,
    scenario: usize,
    motor: Option<usize>,
    fault_fraction: f64,
    /// The failure is a drawn loss of effectiveness, not a stop.
    partial: bool,
}

/// Seeds of the partial-failure flights: a range of their own in the plan's seed space.
const PARTIAL_SEED_OFFSET: u64 = 1 << 31;

fn plan_flights(
    plan: &EvalPlan,
    airframe: &Airframe,
    scenarios: &[Scenario],
) -> Result<Vec<Planned>, rotorfdi_sim::SimError> {
    let n = airframe.rotor_count();
    let mut rng = ChaCha8Rng::seed_from_u64(EVAL_SEED_BASE ^ plan.seed);
    let mut flights = Vec::new();
    let mut next_seed = EVAL_SEED_BASE | (plan.seed << 32);
    for i in 0..plan.failure_flights {
        flights.push(Planned {
            seed: next_seed,
            scenario: (i / n) % scenarios.len(),
            motor: Some(i % n + 1),
            fault_fraction: rng.random_range(0.0..1.0),
            partial: false,
        });
        next_seed += 1;
    }
    let partial_seed = EVAL_SEED_BASE | (plan.seed << 32) | PARTIAL_SEED_OFFSET;
    let mut partial_rng = ChaCha8Rng::seed_from_u64(partial_seed);
    let partial = (0..plan.partial_failure_flights).map(|i| Planned {
        seed: partial_seed + i as u64,
        scenario: (i / n) % scenarios.len(),
        motor: Some(i % n + 1),
        fault_fraction: partial_rng.random_range(0.0..1.0),
        partial: true,
    });
    // Fault-free flights until the requested hours: the drawn durations decide how many.
    let mut hours = 0.0;
    let mut i = 0;
    while hours < plan.fault_free_hours {
        let scenario = i % scenarios.len();
        let sim = Simulation::new(
            airframe,
            &scenarios[scenario],
            vec![],
            next_seed,
            SimOptions::default(),
        )?;
        hours += sim.truth().plan.duration_s / 3600.0;
        flights.push(Planned {
            seed: next_seed,
            scenario,
            motor: None,
            fault_fraction: 0.0,
            partial: false,
        });
        next_seed += 1;
        i += 1;
    }
    flights.extend(partial);
    Ok(flights)
}

/// Flies and evaluates every planned flight; `monitor` is cloned fresh for each flight.
/// `progress` is called once per finished flight.
pub fn evaluate(
    plan: &EvalPlan,
    airframe: &Airframe,
    scenarios: &[Scenario],
    monitor: &Monitor,
    baseline: BaselineConfig,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<FlightResult>, rotorfdi_sim::SimError> {
    if scenarios.is_empty() {
        return Err(rotorfdi_sim::SimError::Invalid(
            "evaluation needs at least one scenario".into(),
        ));
    }
    let planned = plan_flights(plan, airframe, scenarios)?;
    let b = Effectiveness::from_airframe(airframe);
    fly_in_parallel(&planned, progress, |p| {
        fly_one(
            p,
            plan,
            airframe,
            &scenarios[p.scenario],
            monitor,
            &b,
            baseline,
        )
    })
}

/// `fly` on every planned flight, on every core, in plan order; `progress` is called once per
/// finished flight. A worker that died is an error, not a missing flight.
pub(super) fn fly_in_parallel<P: Sync, R: Send>(
    planned: &[P],
    progress: &(dyn Fn(usize, usize) + Sync),
    fly: impl Fn(&P) -> Result<R, rotorfdi_sim::SimError> + Sync,
) -> Result<Vec<R>, rotorfdi_sim::SimError> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(planned.len().max(1));
    let mut results: Vec<Option<Result<R, rotorfdi_sim::SimError>>> =
        (0..planned.len()).map(|_| None).collect();
    let done: Vec<(usize, Result<R, rotorfdi_sim::SimError>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(p) = planned.get(i) else { return mine };
                        mine.push((i, fly(p)));
                        progress(
                            next.load(std::sync::atomic::Ordering::Relaxed)
                                .min(planned.len()),
                            planned.len(),
                        );
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    });
    for (i, r) in done {
        results[i] = Some(r);
    }
    results
        .into_iter()
        .map(|r| {
            r.unwrap_or_else(|| {
                Err(rotorfdi_sim::SimError::Invalid(
                    "an evaluation worker died".into(),
                ))
            })
        })
        .collect()
}

fn fly_one(
    p: &Planned,
    plan: &EvalPlan,
    airframe: &Airframe,
    scenario: &Scenario,
    prototype: &Monitor,
    b: &Effectiveness,
    baseline_config: BaselineConfig,
) -> Result<FlightResult, rotorfdi_sim::SimError> {
    let mut sim = Simulation::new(airframe, scenario, vec![], p.seed, SimOptions::default())?;
    let duration_s = sim.truth().plan.duration_s;
    // The stop mode is drawn from the scenario's physics family, as training draws it.
    let fault = match p.motor {
        Some(motor) => {
            let latest = (duration_s - plan.latest_fault_margin_s).max(plan.earliest_fault_s);
            let time_s =
                plan.earliest_fault_s + p.fault_fraction * (latest - plan.earliest_fault_s);
            if p.partial {
                Some(sim.inject_drawn_partial(motor, time_s, &plan.partial)?)
            } else {
                Some(sim.inject_drawn_stop(motor, time_s)?)
            }
        }
        None => None,
    };
    let controller = sim.truth().world.controller;
    // The vehicle's thrust curve is one of its parameters: the severity estimate is told it,
    // as the daemon is told the airframe file's.
    let thrust_expo = sim.truth().world.sensors.command_thrust_expo;
    let flight = sim.run();
    let fault_time = fault.map(|f| seconds(flight.truth.timestamp_us(f.time_s)));
    let with_commands = prototype.commands_detector().is_some();
    let attitude_samples = sim_samples(&flight);
    let command_samples = sim_command_samples(&flight);
    // The commands go to every monitor: an attitude-only set does not read them, but the
    // severity estimate does.
    let samples = merge(attitude_samples.clone(), command_samples.clone());
    let mut monitor = prototype.clone();
    monitor.reset();
    monitor.set_thrust_expo(thrust_expo);
    monitor.set_step_events(true);
    let mut baseline = Baseline::new(b, baseline_config);
    let mut px4 = Px4AttitudeCheck::new(Px4CheckConfig::default());
    let mut cascade_decision = None;
    let mut severity = None;
    let mut baseline_decision = None;
    let mut px4_decision = None;
    drive(&mut monitor, &samples, |event| match event {
        MonitorEvent::Step(step) => {
            if let Some(d) = baseline.update(&PipelineEvent::Step(step)) {
                baseline_decision.get_or_insert((d.motor, d.decision_time_s));
            }
            if let Some(t) = px4.update(&step) {
                px4_decision.get_or_insert(t);
            }
        }
        MonitorEvent::SegmentReset { time_s, reason } => {
            baseline.update(&PipelineEvent::SegmentReset { time_s, reason });
            px4.restart();
        }
        MonitorEvent::FaultDetected(d) => {
            cascade_decision.get_or_insert(d);
        }
        MonitorEvent::SeverityEstimated(s) => {
            severity.get_or_insert(s);
        }
        MonitorEvent::Ready { .. }
        | MonitorEvent::InputsChanged { .. }
        | MonitorEvent::RegionConfirmed { .. }
        | MonitorEvent::RegionReleased { .. } => {}
    });
    let attitude_decision = with_commands.then(|| {
        let mut monitor = prototype.clone();
        monitor.reset();
        let mut decision = None;
        drive(&mut monitor, &attitude_samples, |event| {
            if let MonitorEvent::FaultDetected(d) = event {
                decision.get_or_insert((d.motor, d.decision_time_s));
            }
        });
        decision
    });
    // ArduPilot's check reads the commands the flight published, whether or not the cascade
    // is given them (the samples' copy, so it sees exactly what the cascade saw).
    let mut ardupilot = ArduPilotMotorCheck::new(b.rotor_count(), ArduPilotCheckConfig::default());
    let ardupilot_decision = command_samples.iter().find_map(|s| match s {
        Sample::Commands(c) => ardupilot.update(c.time_s, c.commands()),
        _ => None,
    });
    let judge =
        |decision: Option<(usize, f64)>| judge(fault.map(|f| f.motor), fault_time, decision);
    Ok(FlightResult {
        seed: p.seed,
        scenario: scenario.name.clone(),
        duration_s,
        fault,
        controller,
        cascade: judge(
            cascade_decision
                .as_ref()
                .map(|d| (d.motor, d.decision_time_s)),
        ),
        baseline: judge(baseline_decision),
        attitude_only: attitude_decision.map(judge),
        ardupilot_check: judge(ardupilot_decision),
        px4_check: {
            // Motor 0 names no rotor, so a flag after the failure judges as a wrong motor with
            // its latency; it is an unlocated detection.
            let mut outcome = judge(px4_decision.map(|t| (0, t)));
            if outcome.kind == OutcomeKind::WrongMotor {
                outcome.kind = OutcomeKind::Unlocated;
                outcome.motor = None;
            }
            outcome
        },
        decision_time_s: cascade_decision.as_ref().map(|d| d.decision_time_s),
        remaining_estimate: severity.map(|s| f64::from(s.remaining)),
        remaining_truth: fault.zip(severity).map(|(f, s)| {
            if f.kind.is_stop() {
                // Every stop mode has stopped the rotor half a second after the decision.
                return 0.0;
            }
            let flight_time_s = s.time_s - (fault_time.unwrap_or(0.0) - f.time_s);
            f.effect(flight_time_s, 0.0).effectiveness
        }),
        cascade_stages: fault_time
            .zip(cascade_decision)
            .filter(|(fault, d)| d.decision_time_s >= *fault)
            .map(|(fault, d)| StageTimes {
                first_evidence_s: d.first_evidence_time_s - fault,
                region_confirmed_s: d.region_confirmed_time_s - fault,
                decided_s: d.decision_time_s - fault,
            }),
    })
}

pub(super) fn judge(
    motor: Option<usize>,
    fault_time_s: Option<f64>,
    decision: Option<(usize, f64)>,
) -> Outcome {
    let flagged = decision.map(|(m, _)| m);
    let kind = match (motor.zip(fault_time_s), decision) {
        (None, None) => OutcomeKind::Quiet,
        (None, Some(_)) => OutcomeKind::FalseAlarm,
        (Some(_), None) => OutcomeKind::Missed,
        (Some((_, t_fault)), Some((_, t))) if t < t_fault => OutcomeKind::FalseAlarm,
        (Some((m, _)), Some((flagged, _))) if m == flagged => OutcomeKind::Correct,
        (Some(_), Some(_)) => OutcomeKind::WrongMotor,
    };
    let latency_s = match (kind, fault_time_s, decision) {
        (OutcomeKind::Correct | OutcomeKind::WrongMotor, Some(tf), Some((_, t))) => Some(t - tf),
        _ => None,
    };
    Outcome {
        kind,
        motor: flagged,
        latency_s,
    }
}
