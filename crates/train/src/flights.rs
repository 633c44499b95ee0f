//! Which flights make up a dataset, simulating them, and turning each into residual features
//! through the detector's own pipeline.
//!
//! A flight is the plan's entry flown once: a scenario, a seed, and at most one labelled
//! failure. With [`DatasetConfig::reallocated_share`] some flights are flown on a vehicle that
//! lost another rotor first and was reallocated (the second-failure case); that first stop
//! stays out of every window and every label.

use std::sync::Mutex;

use indicatif::ProgressBar;
use rand::RngExt;
use rotorfdi_residual::{
    Attitude, COLUMN_COUNT, CommandSample, MeasuredSample, PipelineConfig, PipelineEvent,
    SetpointSample, TorqueModel, residuals_with_commands,
};
use rotorfdi_sim::{
    Airframe, Effectiveness, FaultKind, Flight, Partition, Scenario, SimOptions, TorqueInputs,
};
use rotorfdi_sim::{Simulation, flight};
use serde::Serialize;

use crate::config::DatasetConfig;
use crate::seeds::{self, tag};
use crate::{Split, TrainError};

/// Top bit of every simulation seed that the evaluation uses; training seeds never have it.
pub const EVALUATION_SEED_BIT: u64 = 1 << 63;

/// The simulation seed of training flight `index` under dataset seed `seed`: derived by hashing,
/// with [`EVALUATION_SEED_BIT`] cleared so no training flight can ever be an evaluation flight.
pub fn training_flight_seed(seed: u64, index: usize) -> u64 {
    seeds::derive(seed, &[tag::FLIGHT, index as u64]) & !EVALUATION_SEED_BIT
}

/// One planned flight: its seed, scenario and (optionally) the motor that will stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct FlightSpec {
    /// Position in the plan; flights are always kept in this order.
    pub index: usize,
    /// Simulator seed; also the flight's identity in the datasets.
    pub seed: u64,
    /// Index into the scenario list.
    pub scenario: usize,
    /// 1-based motor that stops during the flight, if any.
    pub fault_motor: Option<usize>,
}

/// When the planned fault happened.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FaultTiming {
    /// 1-based motor.
    pub motor: usize,
    /// Flight time of the stop, seconds.
    pub flight_time_s: f64,
    /// The same instant on the vehicle clock the residual grid uses, seconds.
    pub clock_time_s: f64,
    /// What failed: a stop (of its drawn mode) or a partial loss of effectiveness.
    pub kind: rotorfdi_sim::FaultKind,
}

/// Contiguous residual steps between two segment resets.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Grid time of each step, vehicle clock seconds.
    pub times_s: Vec<f64>,
    /// Every column of each step, in `Feature::column` order (the command columns are 0 on
    /// steps without commands).
    pub steps: Vec<[f32; COLUMN_COUNT]>,
}

/// One simulated flight reduced to what dataset building needs.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightFeatures {
    /// The plan entry.
    pub spec: FlightSpec,
    /// The fault as injected, if any.
    pub fault: Option<FaultTiming>,
    /// A stop the simulator's fault manager had already reallocated before the first window
    /// (a second-failure flight: [`DatasetConfig::reallocated_share`]); the labelled `fault`,
    /// if any, is the second one.
    pub reallocated: Option<FaultTiming>,
    /// Windows must not start before this vehicle-clock time (end of the warm-up, or the
    /// reallocated vehicle settled).
    pub usable_from_s: f64,
    /// Residual segments in time order.
    pub segments: Vec<Segment>,
}

/// All flights of a dataset with their split assignment.
#[derive(Debug, Clone)]
pub struct FlightSet {
    /// The dataset seed everything was derived from.
    pub seed: u64,
    /// Airframe name.
    pub airframe: String,
    /// The airframe's regions.
    pub partition: Partition,
    /// Grid rate of the features, Hz.
    pub rate_hz: f64,
    /// Flights in plan order.
    pub flights: Vec<FlightFeatures>,
    /// Split of each flight, same order.
    pub splits: Vec<Split>,
}

impl FlightSet {
    /// Number of rotors.
    pub fn rotor_count(&self) -> usize {
        self.partition.rotor_count
    }
}

/// The flight plan: first the fault-free flights, then `faulty_flights_per_motor` for motor 1,
/// motor 2, ... Scenarios rotate with the index through `rotation` (indices into the scenario
/// list, see [`scenario_rotation`]), so every motor sees every scenario.
pub fn plan_flights(
    config: &DatasetConfig,
    rotor_count: usize,
    rotation: &[usize],
) -> Vec<FlightSpec> {
    let faults = (1..=rotor_count)
        .flat_map(|m| std::iter::repeat_n(Some(m), config.faulty_flights_per_motor));
    std::iter::repeat_n(None, config.fault_free_flights)
        .chain(faults)
        .enumerate()
        .map(|(index, fault_motor)| FlightSpec {
            index,
            seed: training_flight_seed(config.seed, index),
            scenario: rotation
                .get(index % rotation.len().max(1))
                .copied()
                .unwrap_or(0),
            fault_motor,
        })
        .collect()
}

/// The scenario rotation: each scenario's index, repeated as often as
/// [`DatasetConfig::scenario_weights`] says (once by default), in scenario order. A weight
/// naming no scenario is an error rather than silently ignored: it would train a different
/// mix from the one asked for.
pub fn scenario_rotation(
    config: &DatasetConfig,
    scenarios: &[Scenario],
) -> Result<Vec<usize>, TrainError> {
    if let Some(unknown) = config
        .scenario_weights
        .keys()
        .find(|name| !scenarios.iter().any(|s| &s.name == *name))
    {
        let known: Vec<&str> = scenarios.iter().map(|s| s.name.as_str()).collect();
        return Err(TrainError::Config(format!(
            "scenario weight for {unknown:?}, which is not among the scenarios ({})",
            known.join(", ")
        )));
    }
    let rotation: Vec<usize> = scenarios
        .iter()
        .enumerate()
        .flat_map(|(index, s)| {
            let weight = config.scenario_weights.get(&s.name).copied().unwrap_or(1);
            std::iter::repeat_n(index, weight)
        })
        .collect();
    if rotation.is_empty() {
        return Err(TrainError::Config(
            "every scenario has weight 0: no flight to fly".into(),
        ));
    }
    Ok(rotation)
}

/// Assigns every flight to a split. Flights are grouped by fault motor (fault-free being its
/// own group) so each split sees every class; within a group the order is shuffled from the
/// seed and cut by the configured fractions. Groups of three or more flights always give
/// validation and test at least one flight each.
pub fn assign_splits(config: &DatasetConfig, specs: &[FlightSpec]) -> Vec<Split> {
    let mut splits = vec![Split::Train; specs.len()];
    let mut groups: Vec<(Option<usize>, Vec<usize>)> = Vec::new();
    for spec in specs {
        match groups.iter_mut().find(|(key, _)| *key == spec.fault_motor) {
            Some((_, members)) => members.push(spec.index),
            None => groups.push((spec.fault_motor, vec![spec.index])),
        }
    }
    for (key, mut members) in groups {
        let key_id = key.map_or(0, |m| m as u64);
        seeds::shuffle(
            &mut members,
            &mut seeds::rng(config.seed, &[tag::SPLIT, key_id]),
        );
        let n = members.len();
        let share = |fraction: f64| {
            let count = (n as f64 * fraction).round() as usize;
            if n >= 3 && fraction > 0.0 {
                count.max(1)
            } else {
                count
            }
        };
        let validation = share(config.split.validation).min(n);
        let test = share(config.split.test()).min(n - validation);
        let train = n - validation - test;
        for (position, &flight) in members.iter().enumerate() {
            splits[flight] = if position < train {
                Split::Train
            } else if position < train + validation {
                Split::Validation
            } else {
                Split::Test
            };
        }
    }
    splits
}

/// Simulates every planned flight and reduces it to residual features. Flights are spread over
/// `config.threads` threads, but each depends only on its own seed and results are stored by
/// plan index, so the output is identical for any thread count.
pub fn generate_flights(
    airframe: &Airframe,
    scenarios: &[Scenario],
    config: &DatasetConfig,
    progress: &ProgressBar,
) -> Result<FlightSet, TrainError> {
    config.validate()?;
    if scenarios.is_empty() {
        return Err(TrainError::Config("no scenarios given".into()));
    }
    let partition = Effectiveness::from_airframe(airframe).partition();
    let rotation = scenario_rotation(config, scenarios)?;
    let specs = plan_flights(config, airframe.rotor_count(), &rotation);
    progress.set_length(specs.len() as u64);
    let slots: Vec<Mutex<Option<Result<FlightFeatures, TrainError>>>> =
        specs.iter().map(|_| Mutex::new(None)).collect();
    let threads = config.threads.min(specs.len()).max(1);
    std::thread::scope(|scope| {
        for worker in 0..threads {
            let (specs, slots) = (&specs, &slots);
            scope.spawn(move || {
                for spec in specs.iter().skip(worker).step_by(threads) {
                    let scenario = &scenarios[spec.scenario];
                    let result = simulate_flight(airframe, scenario, spec, config);
                    if let Ok(mut slot) = slots[spec.index].lock() {
                        *slot = Some(result);
                    }
                    progress.inc(1);
                }
            });
        }
    });
    let mut flights = Vec::with_capacity(specs.len());
    for (spec, slot) in specs.iter().zip(slots) {
        let result = slot.into_inner().ok().flatten().ok_or_else(|| {
            TrainError::Config(format!("flight {} produced no result", spec.index))
        })?;
        flights.push(result?);
    }
    Ok(FlightSet {
        seed: config.seed,
        airframe: airframe.name.clone(),
        partition,
        rate_hz: config.pipeline.rate_hz,
        splits: assign_splits(config, &specs),
        flights,
    })
}

/// Flies one planned flight and computes its residual features.
pub fn simulate_flight(
    airframe: &Airframe,
    scenario: &Scenario,
    spec: &FlightSpec,
    config: &DatasetConfig,
) -> Result<FlightFeatures, TrainError> {
    let sim_error = |source| TrainError::Simulation {
        flight: spec.index,
        seed: spec.seed,
        source,
    };
    let mut overridden;
    let scenario = if config.overrides_flights() {
        overridden = scenario.clone();
        config.override_randomization(&mut overridden.randomization);
        &overridden
    } else {
        scenario
    };
    // Drawn only when asked for, so a run without reallocated flights is the one it always was.
    let planned_first = (config.reallocated_share > 0.0)
        .then(|| reallocated_stop(airframe.rotor_count(), spec, config.reallocated_share))
        .flatten();
    let mut simulation = Simulation::new(
        airframe,
        scenario,
        Vec::new(),
        spec.seed,
        SimOptions::default(),
    )
    .map_err(sim_error)?;
    let first_stop = match planned_first {
        Some((motor, time_s)) => {
            let drawn = simulation.inject_drawn_stop(motor, time_s);
            Some((motor, time_s, drawn.map_err(sim_error)?.kind))
        }
        None => None,
    };
    // The duration is drawn inside the simulator, so the fault time is chosen after seeing it.
    let duration_s = simulation.truth().plan.duration_s;
    let fault = match spec.fault_motor {
        Some(motor) => {
            let time_s = fault_time(config, duration_s, spec.seed);
            // Drawn only when asked for, so a stops-only dataset is the one it always was.
            let partial = config.partial_failure_share > 0.0
                && seeds::rng(spec.seed, &[tag::PARTIAL]).random_bool(config.partial_failure_share);
            let drawn = if partial {
                simulation.inject_drawn_partial(motor, time_s, &config.partial)
            } else {
                simulation.inject_drawn_stop(motor, time_s)
            };
            Some((motor, time_s, drawn.map_err(sim_error)?.kind))
        }
        None => None,
    };
    if let Some((motor, time_s, _)) = first_stop {
        // The fault manager reallocates on the first stop only: the labelled one is the
        // detector's to find, and the vehicle flies on it unreallocated until then, as in
        // `rotorfdi eval --second-failure-flights`.
        while simulation.time_s() < time_s + REALLOCATION_DELAY_S && !simulation.finished() {
            simulation.step();
        }
        let mut failed = vec![false; airframe.rotor_count()];
        failed[motor - 1] = true;
        simulation.set_failed_mask(&failed);
    }
    let flight = simulation.run();
    let timing = |(motor, flight_time_s, kind): (usize, f64, FaultKind)| FaultTiming {
        motor,
        flight_time_s,
        kind,
        clock_time_s: clock_seconds(flight.truth.timestamp_us(flight_time_s)),
    };
    let usable_from_flight_s = match first_stop {
        Some((_, time_s, _)) => config.warmup_s.max(time_s + REALLOCATED_SETTLE_S),
        None => config.warmup_s,
    };
    Ok(FlightFeatures {
        spec: *spec,
        fault: fault.map(timing),
        reallocated: first_stop.map(timing),
        usable_from_s: clock_seconds(flight.truth.timestamp_us(usable_from_flight_s)),
        segments: flight_segments(&flight, config.pipeline, torque_model_of(airframe))?,
    })
}

/// The fault manager of a reallocated flight reallocates on its first stop this long after
/// it (a detector's decision, p50).
pub const REALLOCATION_DELAY_S: f64 = 0.3;

/// A reallocated flight's windows start this long after its first stop: a monitor rearmed 2 s
/// after a decision (itself a few tenths after the stop) refills its windows from then on, so
/// no window it classifies holds the first stop's transient.
pub const REALLOCATED_SETTLE_S: f64 = 2.3;

/// The already-reallocated stop of a flight drawn into `share` (motor, flight time): any
/// rotor but the labelled one, early enough that the reallocated vehicle has settled before
/// the labelled failure's earliest time ([`fault_time`]).
fn reallocated_stop(rotors: usize, spec: &FlightSpec, share: f64) -> Option<(usize, f64)> {
    let mut rng = seeds::rng(spec.seed, &[tag::REALLOCATED]);
    if rotors < 2 || !rng.random_bool(share) {
        return None;
    }
    let motor = match spec.fault_motor {
        // Any other rotor: an offset of 1..rotors from the labelled one.
        Some(labelled) => (labelled - 1 + rng.random_range(1..rotors)) % rotors + 1,
        None => rng.random_range(1..=rotors),
    };
    Some((motor, rng.random_range(0.2..1.0)))
}

/// Fault time, uniform over the part of the flight that leaves a full pre-fault window after
/// the warm-up and the whole labelled post-fault band before the end. Short flights fall back
/// to mid-flight.
fn fault_time(config: &DatasetConfig, duration_s: f64, seed: u64) -> f64 {
    let window_s = config.longest_window() as f64 / config.pipeline.rate_hz;
    let earliest = config.fault_warmup_s + window_s + 0.5;
    let latest = duration_s - config.labels.max_post_fault_s - 0.2;
    if latest <= earliest {
        return 0.5 * duration_s;
    }
    seeds::rng(seed, &[tag::FAULT]).random_range(earliest..latest)
}

fn clock_seconds(timestamp_us: u64) -> f64 {
    timestamp_us as f64 * 1e-6
}

/// The torque model the detector builds from the same airframe file ([`TorqueInputs`]: the
/// airframe's nominal thrust curve, not the flight's drawn one).
pub fn torque_model_of(airframe: &Airframe) -> Option<TorqueModel> {
    let t = TorqueInputs::of(airframe);
    TorqueModel::new(&t.accel, t.thrust_expo, t.motor_time_constant_s).ok()
}

/// Converts the simulator's published streams and runs them through `residuals_of`, the same
/// pipeline the detector runs, cutting the result into segments at every reset. `torque`:
/// the airframe's torque model ([`torque_model_of`]) for the torque-mismatch columns.
pub fn flight_segments(
    flight: &Flight,
    pipeline: PipelineConfig,
    torque: Option<TorqueModel>,
) -> Result<Vec<Segment>, TrainError> {
    let measured: Vec<MeasuredSample> = flight
        .attitude
        .iter()
        .map(|a: &flight::AttitudeSample| MeasuredSample {
            time_s: clock_seconds(a.timestamp_us),
            attitude: Attitude::Quaternion(a.q),
            body_rates: Some(a.rates),
        })
        .collect();
    let setpoints: Vec<SetpointSample> = flight
        .setpoint
        .iter()
        .map(|s| SetpointSample {
            time_s: clock_seconds(s.timestamp_us),
            attitude: Attitude::Quaternion(s.q_d),
            thrust: Some(s.collective_thrust()),
        })
        .collect();
    let mut segments = Vec::new();
    let mut current = Segment {
        times_s: Vec::new(),
        steps: Vec::new(),
    };
    let commands: Vec<CommandSample> = flight
        .motors
        .iter()
        .filter_map(|m| CommandSample::new(clock_seconds(m.timestamp_us), &m.commands).ok())
        .collect();
    let (events, _) = residuals_with_commands(&measured, &setpoints, &commands, pipeline, torque)?;
    for event in events {
        match event {
            PipelineEvent::Step(step) => {
                current.times_s.push(step.time_s);
                current.steps.push(step.columns());
            }
            PipelineEvent::SegmentReset { .. } => {
                if !current.steps.is_empty() {
                    segments.push(std::mem::replace(
                        &mut current,
                        Segment {
                            times_s: Vec::new(),
                            steps: Vec::new(),
                        },
                    ));
                }
            }
        }
    }
    if !current.steps.is_empty() {
        segments.push(current);
    }
    Ok(segments)
}
