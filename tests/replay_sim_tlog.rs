//! A tlog of the simulator as a MAVLink vehicle (PX4-like streams at 50 Hz, the outputs
//! included, a motor failure injected as PX4 SITL takes it) replayed end to end: the reader
//! finds both output messages, the airframe maps them onto every rotor, and with the shipped
//! with-commands set the replay decides from the commands.

use crate::daemon_support::ground_command;
use crate::replay_support;

use mavlink::MessageData;
use mavlink::dialects::common::{
    ACTUATOR_OUTPUT_STATUS_DATA, ATTITUDE_DATA, ATTITUDE_TARGET_DATA, MavCmd, SERVO_OUTPUT_RAW_DATA,
};
use replay_support::*;
use rotorfdi::InputSet;
use rotorfdi::link::{FAILURE_TYPE_OFF, FAILURE_UNIT_SYSTEM_MOTOR, SimVehicle};
use rotorfdi::replay::{ReplayEvent, ReplayOptions, flight_samples_with_commands, replay_bytes};
use rotorfdi_flightlog::read_flight;
use rotorfdi_sim::{Airframe, OutputMap, Scenario, SimOptions, Simulation};

const MOTOR: usize = 5;

/// The vehicle's frames as a tlog: each record an 8-byte big-endian UNIX µs stamp, then the
/// frame.
fn sim_tlog() -> Vec<u8> {
    let airframe = Airframe::from_file(&reference_airframe()).unwrap();
    let scenario = Scenario::from_file(&root().join("sim/scenarios/hover_low.toml")).unwrap();
    let sim = Simulation::new(&airframe, &scenario, vec![], 21, SimOptions::default()).unwrap();
    let mut vehicle = SimVehicle::new(sim, 1).unwrap();
    for id in [
        ATTITUDE_DATA::ID,
        ATTITUDE_TARGET_DATA::ID,
        ACTUATOR_OUTPUT_STATUS_DATA::ID,
        SERVO_OUTPUT_RAW_DATA::ID,
    ] {
        vehicle.receive_datagram(&ground_command(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [id as f32, 20_000.0, 0.0],
            1,
        ));
    }
    let mut tlog = Vec::new();
    let unix_base_us = 1_760_000_000_000_000u64;
    let mut t: f64 = 0.0;
    while t < 16.0 {
        t += 0.01;
        if (t - 9.0).abs() < 0.005 {
            vehicle.receive_datagram(&ground_command(
                MavCmd::MAV_CMD_INJECT_FAILURE,
                [FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OFF, MOTOR as f32],
                1,
            ));
        }
        vehicle.advance_to(t);
        let stamp = unix_base_us + (t * 1e6) as u64;
        for frame in vehicle.outbox().frames.drain(..) {
            tlog.extend_from_slice(&stamp.to_be_bytes());
            tlog.extend_from_slice(&frame);
        }
        vehicle.outbox().events.clear();
    }
    tlog
}

#[test]
fn a_sim_vehicle_tlog_carries_both_output_messages_onto_every_rotor() {
    let bytes = sim_tlog();
    let data = read_flight(&bytes).unwrap();
    let sources: Vec<&str> = data.outputs.iter().map(|s| s.source.as_str()).collect();
    assert_eq!(
        sources,
        [
            "ACTUATOR_OUTPUT_STATUS (actuator)",
            "SERVO_OUTPUT_RAW (servoN_raw)"
        ]
    );
    let converted = flight_samples_with_commands(&data, &OutputMap::default(), None, 16);
    assert_eq!(converted.commands.unmapped, 0);
    // The simulator publishes its commands with each new attitude setpoint (the position
    // loop's rate, about 25 Hz), whatever rate the stream is asked for.
    let rate = converted.stats.commands.rate_hz.unwrap();
    assert!(rate > 20.0, "{rate}");
    // The PWM stream maps onto the same commands, to PWM's 1 µs resolution.
    let mut pwm_only = data.clone();
    pwm_only.outputs.remove(0);
    let from_pwm = flight_samples_with_commands(&pwm_only, &OutputMap::default(), None, 16);
    assert!(from_pwm.stats.commands.samples > 0);
    assert_eq!(
        from_pwm.commands.source.as_deref(),
        Some("SERVO_OUTPUT_RAW (servoN_raw)")
    );
}

#[test]
fn the_shipped_commands_set_decides_a_sim_vehicle_tlog() {
    let Some(weights) = shipped_weights() else {
        eprintln!("skipped: no shipped weights");
        return;
    };
    if !weights.join("commands").is_dir() {
        eprintln!("skipped: no with-commands set in {}", weights.display());
        return;
    }
    let airframe = Airframe::from_file(&reference_airframe()).unwrap();
    let monitor = rotorfdi::detector::load_monitor(&weights, &airframe).unwrap();
    let done = replay_bytes("sim.tlog", &sim_tlog(), &monitor, ReplayOptions::default()).unwrap();
    let events = done.replay.unwrap().events;
    let switched = events.iter().any(|e| {
        matches!(
            e,
            ReplayEvent::InputsChanged {
                inputs: InputSet::Commands,
                ..
            }
        )
    });
    assert!(switched, "{events:?}");
    let decided: Vec<usize> = events
        .iter()
        .filter_map(|e| match e {
            ReplayEvent::FaultDetected { motor, .. } => Some(*motor),
            _ => None,
        })
        .collect();
    assert_eq!(decided, [MOTOR], "{events:?}");
}
