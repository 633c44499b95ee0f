//! The live daemon with a with-commands model set: it asks for the motor outputs, decides from
//! them while the vehicle sends them, and from attitude alone once it stops.

use crate::daemon_support as daemon;

use daemon::models::Rig;
use daemon::*;
use mavlink::dialects::common::{
    ACTUATOR_OUTPUT_STATUS_DATA, MavCmd, MavMessage, SERVO_OUTPUT_RAW_DATA,
};
use rotorfdi::InputSet;
use rotorfdi::detector::DetectorConfig;
use rotorfdi::link::{DaemonConfig, DaemonEvent, protocol};

fn harness() -> (Harness, Rig) {
    let attitude = Rig::hexadecarotor();
    let commands = Rig::reading("hexadecarotor", "command_1", "command_2");
    let monitor = monitor(&attitude)
        .with_commands(commands.detector(DetectorConfig::default()))
        .unwrap();
    let mut h = Harness::with_monitor(DaemonConfig::default(), attitude, monitor);
    h.choose_vehicle();
    (h, commands)
}

/// The shared helper's commands as the f32 the MAVLink messages carry.
fn commands_with_spreads(s1: f32, s2: f32) -> Vec<f32> {
    daemon::models::commands_with_spreads(16, s1, s2)
        .into_iter()
        .map(|c| c as f32)
        .collect()
}

/// One 50 Hz step with these attitude residuals and, when given, the outputs of the same
/// instant: `ACTUATOR_OUTPUT_STATUS` (normalised) or `SERVO_OUTPUT_RAW` ports 0 and 1 (PWM).
fn step(h: &mut Harness, (roll, pitch): (f32, f32), outputs: Option<(&[f32], bool)>) {
    let t_ms = h.vehicle_ms;
    h.step(roll, pitch);
    let Some((commands, servo)) = outputs else {
        return;
    };
    let time_us = u64::from(t_ms) * 1000;
    if servo {
        for port in 0..2usize {
            let pwm = |i: usize| (1000.0 + 1000.0 * commands[port * 8 + i]).round() as u16;
            h.vehicle_sends(&MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
                time_usec: time_us as u32,
                port: port as u8,
                servo1_raw: pwm(0),
                servo2_raw: pwm(1),
                servo3_raw: pwm(2),
                servo4_raw: pwm(3),
                servo5_raw: pwm(4),
                servo6_raw: pwm(5),
                servo7_raw: pwm(6),
                servo8_raw: pwm(7),
            }));
        }
    } else {
        let mut actuator = [0.0f32; 32];
        actuator[..16].copy_from_slice(commands);
        h.vehicle_sends(&MavMessage::ACTUATOR_OUTPUT_STATUS(
            ACTUATOR_OUTPUT_STATUS_DATA {
                time_usec: time_us,
                active: 0xffff,
                actuator,
            },
        ));
    }
}

fn motor_decided(h: &Harness) -> Vec<usize> {
    h.events
        .iter()
        .filter_map(|e| match e {
            DaemonEvent::FaultDetected { motor, .. } => Some(*motor),
            _ => None,
        })
        .collect()
}

fn inputs(h: &Harness) -> Vec<InputSet> {
    h.events
        .iter()
        .filter_map(|e| match e {
            DaemonEvent::InputsChanged { inputs, .. } => Some(*inputs),
            _ => None,
        })
        .collect()
}

#[test]
fn the_daemon_asks_for_the_outputs_when_a_set_reads_them() {
    let (h, _) = harness();
    let requested: Vec<f32> = h
        .sent
        .iter()
        .filter_map(|f| match &f.message {
            MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
                Some(c.param1)
            }
            _ => None,
        })
        .collect();
    for id in [
        protocol::ACTUATOR_OUTPUT_STATUS_ID,
        protocol::SERVO_OUTPUT_RAW_ID,
    ] {
        assert!(requested.contains(&(id as f32)), "{requested:?}");
    }
}

#[test]
fn outputs_decide_while_sent_and_attitude_after_they_stop() {
    for servo in [false, true] {
        let (mut h, commands) = harness();
        let quiet = (h.rig.roll_for(None), 0.0);
        let motor = 7;
        let failed = commands_with_spreads(
            commands.roll_for(Some(commands.region_of(motor))),
            commands.pitch_for(motor),
        );
        for _ in 0..60 {
            step(&mut h, quiet, Some((&failed, servo)));
        }
        assert_eq!(motor_decided(&h), [motor], "servo {servo}: {:?}", h.events);
        assert_eq!(inputs(&h), [InputSet::Commands]);

        // A fresh flight on the same link: outputs first, then only attitude, which says 12.
        let (mut h, commands) = harness();
        let healthy = commands_with_spreads(commands.roll_for(None), 0.0);
        for _ in 0..40 {
            step(&mut h, quiet, Some((&healthy, servo)));
        }
        let failure = h.rig.failure_of(12);
        for _ in 0..40 {
            step(&mut h, failure, None);
        }
        assert_eq!(inputs(&h), [InputSet::Commands, InputSet::Attitude]);
        assert_eq!(motor_decided(&h), [12], "servo {servo}");
    }
}

#[test]
fn the_commands_rate_is_reported_with_the_streams() {
    let (mut h, commands) = harness();
    let quiet = (h.rig.roll_for(None), 0.0);
    let healthy = commands_with_spreads(commands.roll_for(None), 0.0);
    for _ in 0..150 {
        step(&mut h, quiet, Some((&healthy, false)));
    }
    let reported = h.events.iter().find_map(|e| match e {
        DaemonEvent::StreamOk {
            commands_hz,
            commands_message,
            ..
        } => Some((*commands_hz, commands_message.clone())),
        _ => None,
    });
    let (hz, message) = reported.expect("streams judged");
    assert!((hz.unwrap() - 50.0).abs() < 2.0, "{hz:?}");
    assert_eq!(message.as_deref(), Some("ACTUATOR_OUTPUT_STATUS"));
}
