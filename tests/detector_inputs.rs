//! The monitor with two model sets: the with-commands set decides while every step carries
//! motor commands for every rotor, the attitude-only set otherwise, and the switch is an event.
//!
//! The attitude rig's models read the roll and pitch residuals, the commands rig's read the
//! spreads of rotors 1 and 2 (`command_1`, `command_2`), so a test can make the two sets
//! disagree and see which one decided.

use crate::detector_support as support;

use rotorfdi::detector::{DetectorConfig, InputSet, Monitor, MonitorEvent};
use rotorfdi_residual::{Attitude, CommandSample, MeasuredSample, PipelineConfig, SetpointSample};
use support::*;

const ROTORS: usize = 16;

fn rigs() -> (Rig, Rig) {
    (
        Rig::hexadecarotor(),
        Rig::reading("hexadecarotor", "command_1", "command_2"),
    )
}

fn monitor(attitude: &Rig, commands: &Rig) -> Monitor {
    Monitor::new(
        attitude.detector(DetectorConfig::default()),
        PipelineConfig::default(),
    )
    .unwrap()
    .with_commands(commands.detector(DetectorConfig::default()))
    .unwrap()
}

/// One grid step's samples: level measured attitude, a setpoint tilted by the attitude
/// residuals, and (optionally) the commands.
fn push_step(monitor: &mut Monitor, k: usize, (roll, pitch): (f32, f32), commands: Option<&[f64]>) {
    let time_s = k as f64 / RATE_HZ;
    monitor.push_measured(&MeasuredSample {
        time_s,
        attitude: Attitude::Euler {
            roll: 0.0,
            pitch: 0.0,
            yaw: 0.3,
        },
        body_rates: Some([0.0; 3]),
    });
    monitor.push_setpoint(&SetpointSample {
        time_s,
        attitude: Attitude::Euler {
            roll: f64::from(roll),
            pitch: f64::from(pitch),
            yaw: 0.3,
        },
        thrust: None,
    });
    if let Some(c) = commands {
        monitor.push_commands(&CommandSample::new(time_s, c).unwrap());
    }
}

fn drain(monitor: &mut Monitor, events: &mut Vec<MonitorEvent>) {
    while let Some(event) = monitor.poll() {
        events.push(event);
    }
}

fn decided(events: &[MonitorEvent]) -> Vec<usize> {
    events
        .iter()
        .filter_map(|e| match e {
            MonitorEvent::FaultDetected(d) => Some(d.motor),
            _ => None,
        })
        .collect()
}

fn input_changes(events: &[MonitorEvent]) -> Vec<InputSet> {
    events
        .iter()
        .filter_map(|e| match e {
            MonitorEvent::InputsChanged { inputs, .. } => Some(*inputs),
            _ => None,
        })
        .collect()
}

#[test]
fn commands_decide_while_they_arrive_even_against_a_quiet_attitude() {
    let (attitude, commands) = rigs();
    let mut monitor = monitor(&attitude, &commands);
    let quiet = (attitude.roll_for(None), 0.0);
    let motor = 7;
    let healthy = commands_with_spreads(ROTORS, commands.roll_for(None), 0.0);
    let failed = commands_with_spreads(
        ROTORS,
        commands.roll_for(Some(commands.region_of(motor))),
        commands.pitch_for(motor),
    );
    let mut events = Vec::new();
    for k in 0..40 {
        push_step(&mut monitor, k, quiet, Some(&healthy));
        drain(&mut monitor, &mut events);
    }
    assert_eq!(input_changes(&events), [InputSet::Commands]);
    assert_eq!(monitor.inputs(), InputSet::Commands);
    assert!(decided(&events).is_empty(), "healthy commands flag nothing");
    for k in 40..80 {
        push_step(&mut monitor, k, quiet, Some(&failed));
        drain(&mut monitor, &mut events);
    }
    assert_eq!(decided(&events), [motor], "the commands named the motor");
    assert!(monitor.flags().is_failed(motor));
}

#[test]
fn attitude_takes_over_with_an_event_when_the_commands_stop() {
    let (attitude, commands) = rigs();
    let mut monitor = monitor(&attitude, &commands);
    let quiet = (attitude.roll_for(None), 0.0);
    let healthy = commands_with_spreads(ROTORS, commands.roll_for(None), 0.0);
    let mut events = Vec::new();
    for k in 0..40 {
        push_step(&mut monitor, k, quiet, Some(&healthy));
        drain(&mut monitor, &mut events);
    }
    // The commands stop; the attitude says motor 12 failed.
    let motor = 12;
    for k in 40..80 {
        push_step(&mut monitor, k, attitude.failure_of(motor), None);
        drain(&mut monitor, &mut events);
    }
    assert_eq!(
        input_changes(&events),
        [InputSet::Commands, InputSet::Attitude]
    );
    let back = events
        .iter()
        .find_map(|e| match e {
            MonitorEvent::InputsChanged {
                time_s,
                inputs: InputSet::Attitude,
            } => Some(*time_s),
            _ => None,
        })
        .unwrap();
    assert!(
        (back - 40.0 / RATE_HZ).abs() < 0.1,
        "falls back within max_gap of the last command: {back}"
    );
    assert_eq!(decided(&events), [motor], "the warm attitude set decided");
}

#[test]
fn a_window_never_mixes_steps_with_and_without_commands() {
    let (attitude, commands) = rigs();
    let mut monitor = monitor(&attitude, &commands);
    let quiet = (attitude.roll_for(None), 0.0);
    let healthy = commands_with_spreads(ROTORS, commands.roll_for(None), 0.0);
    let motor = 3;
    let failed = commands_with_spreads(
        ROTORS,
        commands.roll_for(Some(commands.region_of(motor))),
        commands.pitch_for(motor),
    );
    let mut events = Vec::new();
    for k in 0..100 {
        let sent = match k {
            0..40 => Some(healthy.as_slice()),
            40..60 => None,
            _ => Some(failed.as_slice()),
        };
        push_step(&mut monitor, k, quiet, sent);
        drain(&mut monitor, &mut events);
    }
    let changes: Vec<(f64, InputSet)> = events
        .iter()
        .filter_map(|e| match e {
            MonitorEvent::InputsChanged { time_s, inputs } => Some((*time_s, *inputs)),
            _ => None,
        })
        .collect();
    assert_eq!(changes.len(), 3, "{changes:?}");
    // Back on commands only once a whole window holds steps sent after the gap: none of the
    // held-over healthy steps before it counts. Step 60 is out before the commands of its
    // cycle arrive (they are pushed after its attitude), so step 61 is the first to carry them.
    let resumed = changes[2];
    assert_eq!(resumed.1, InputSet::Commands);
    let first_new = 61.0 / RATE_HZ;
    let full = first_new + (LOCATOR_WINDOW - 1) as f64 / RATE_HZ;
    assert!((resumed.0 - full).abs() < 1e-9, "{resumed:?}");
    assert_eq!(decided(&events), [motor]);
}

#[test]
fn commands_that_do_not_cover_every_rotor_are_no_commands() {
    let (attitude, commands) = rigs();
    let mut monitor = monitor(&attitude, &commands);
    let quiet = (attitude.roll_for(None), 0.0);
    let mut short = commands_with_spreads(
        ROTORS,
        commands.roll_for(Some(commands.region_of(3))),
        commands.pitch_for(3),
    );
    short.pop();
    let mut events = Vec::new();
    for k in 0..100 {
        push_step(&mut monitor, k, quiet, Some(&short));
        drain(&mut monitor, &mut events);
    }
    assert!(input_changes(&events).is_empty() && decided(&events).is_empty());
    assert_eq!(monitor.inputs(), InputSet::Attitude);
}

#[test]
fn without_commands_the_monitor_is_the_attitude_cascade() {
    let (attitude, commands) = rigs();
    let mut dual = monitor(&attitude, &commands);
    let mut single = Monitor::new(
        attitude.detector(DetectorConfig::default()),
        PipelineConfig::default(),
    )
    .unwrap();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for k in 0..60 {
        let residuals = if k < 30 {
            (attitude.roll_for(None), 0.0)
        } else {
            attitude.failure_of(9)
        };
        push_step(&mut dual, k, residuals, None);
        push_step(&mut single, k, residuals, None);
        drain(&mut dual, &mut a);
        drain(&mut single, &mut b);
    }
    assert_eq!(a, b);
    assert_eq!(decided(&a), [9]);
}

#[test]
fn a_commands_set_for_another_airframe_is_refused() {
    let attitude = Rig::hexadecarotor();
    let other = all_airframes()
        .into_iter()
        .find(|name| name != "hexadecarotor")
        .expect("a second airframe");
    let commands = Rig::reading(&other, "command_1", "command_2");
    let err = Monitor::new(
        attitude.detector(DetectorConfig::default()),
        PipelineConfig::default(),
    )
    .unwrap()
    .with_commands(commands.detector(DetectorConfig::default()))
    .unwrap_err();
    assert!(err.to_string().contains(&other), "{err}");
}

#[test]
fn a_decision_the_attitude_set_made_unheard_never_becomes_the_flags() {
    // Regression: while the commands decided, the attitude set latched on its own reading;
    // when the commands stopped, its flags became the monitor's without any FaultDetected.
    let (attitude, commands) = rigs();
    let mut monitor = monitor(&attitude, &commands);
    let healthy = commands_with_spreads(ROTORS, commands.roll_for(None), 0.0);
    let mut events = Vec::new();
    for k in 0..60 {
        push_step(&mut monitor, k, attitude.failure_of(12), Some(&healthy));
        drain(&mut monitor, &mut events);
    }
    assert!(decided(&events).is_empty(), "the commands say healthy");
    let quiet = (attitude.roll_for(None), 0.0);
    for k in 60..120 {
        push_step(&mut monitor, k, quiet, None);
        drain(&mut monitor, &mut events);
    }
    assert_eq!(
        input_changes(&events),
        [InputSet::Commands, InputSet::Attitude]
    );
    assert!(decided(&events).is_empty(), "{events:?}");
    assert!(!monitor.flags().any(), "no flag without its decision");
}

#[test]
fn the_attitude_set_on_standby_runs_no_model_and_votes_from_the_step_it_takes_over() {
    // The attitude set used to run its whole cascade beside the commands set (twice the cost
    // per step); on standby it only fills its windows, and its region streams catch up on
    // them in one burst when the commands stop.
    let (attitude, commands) = rigs();
    let config = DetectorConfig {
        region_stream_spacing: 2,
        ..DetectorConfig::default()
    };
    let mut monitor = Monitor::new(attitude.detector(config), PipelineConfig::default())
        .unwrap()
        .with_commands(commands.detector(config))
        .unwrap();
    let quiet = (attitude.roll_for(None), 0.0);
    let healthy = commands_with_spreads(ROTORS, commands.roll_for(None), 0.0);
    let motor = 12;
    let mut events = Vec::new();
    let mut standby_cost = None;
    let mut took_over = None;
    for k in 0..90 {
        let (residuals, sent) = if k < 40 {
            (quiet, Some(healthy.as_slice()))
        } else {
            (attitude.failure_of(motor), None)
        };
        push_step(&mut monitor, k, residuals, sent);
        let seen = events.len();
        drain(&mut monitor, &mut events);
        let detector = monitor.attitude_detector();
        let cost = detector.counters().lstm_steps;
        if monitor.inputs() == InputSet::Commands {
            // (The step it hands over on, it still ran: it decided until then.)
            if standby_cost.is_some() {
                assert!(detector.region_probabilities().is_empty(), "step {k}");
            }
            assert_eq!(
                *standby_cost.get_or_insert(cost),
                cost,
                "step {k}: a model ran"
            );
        }
        for event in &events[seen..] {
            if let MonitorEvent::InputsChanged {
                time_s,
                inputs: InputSet::Attitude,
            } = event
            {
                took_over = Some(*time_s);
                // Its windows were full: the region model classified this very step.
                assert_eq!(detector.region_probabilities_time_s(), Some(*time_s));
                assert!(cost > standby_cost.unwrap(), "the streams caught up");
            }
        }
    }
    assert!(standby_cost.is_some() && took_over.is_some(), "{events:?}");
    assert_eq!(
        input_changes(&events),
        [InputSet::Commands, InputSet::Attitude]
    );
    assert_eq!(decided(&events), [motor]);
}

#[test]
fn a_commands_set_reading_the_torque_mismatch_never_runs_without_the_airframe() {
    // Without the airframe's torque model the pipeline leaves the torque-mismatch columns at
    // 0, which such a set would read as "healthy" (or worse) whatever happened.
    for column in ["torque_mismatch_roll", "torque_innovation_yaw"] {
        commands_set_reading_runs_only_with_the_airframe(column);
    }
}

fn commands_set_reading_runs_only_with_the_airframe(column: &str) {
    let attitude = Rig::hexadecarotor();
    let commands = Rig::reading("hexadecarotor", column, "command_2");
    let healthy = commands_with_spreads(ROTORS, 0.0, 0.0);
    let quiet = (attitude.roll_for(None), 0.0);
    let run = |mut monitor: Monitor| {
        let mut events = Vec::new();
        for k in 0..40 {
            push_step(&mut monitor, k, quiet, Some(&healthy));
            drain(&mut monitor, &mut events);
        }
        (monitor.inputs(), input_changes(&events))
    };
    let blind = monitor(&attitude, &commands);
    assert_eq!(run(blind), (InputSet::Attitude, vec![]));
    let airframe = rotorfdi_sim::Airframe::from_file(&airframe_path("hexadecarotor")).unwrap();
    let seeing = monitor(&attitude, &commands).with_airframe(airframe);
    assert_eq!(run(seeing), (InputSet::Commands, vec![InputSet::Commands]));
}
