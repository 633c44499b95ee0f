//! The live daemon with a with-commands model set: it asks for the motor outputs, decides from
//! them while the vehicle sends them, and from attitude alone once it stops.

use crate::daemon_support as daemon;

use daemon::models::Rig;
use daemon::*;
use mavlink::dialects::common::{ACTUATOR_OUTPUT_STATUS_DATA, MavCmd, MavMessage};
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

/// Which message carries the outputs, laid out as which autopilot sends it.
#[derive(Debug, Clone, Copy)]
enum Outputs {
    /// `ACTUATOR_OUTPUT_STATUS`, normalised (PX4).
    Status,
    /// `SERVO_OUTPUT_RAW` ports 0 and 1, eight each, the extension empty (PX4's MAIN and AUX).
    ServoMainAux,
    /// `SERVO_OUTPUT_RAW` port 0 with all sixteen, 9–16 in the MAVLink 2 extension (ArduPilot).
    ServoSixteen,
}

/// One 50 Hz step with these attitude residuals and, when given, the outputs of the same
/// instant in that layout.
fn step(h: &mut Harness, (roll, pitch): (f32, f32), outputs: Option<(&[f32], Outputs)>) {
    let t_ms = h.vehicle_ms;
    h.step(roll, pitch);
    let Some((commands, layout)) = outputs else {
        return;
    };
    let time_us = u64::from(t_ms) * 1000;
    let pwm: Vec<u16> = commands
        .iter()
        .map(|c| (1000.0 + 1000.0 * c).round() as u16)
        .collect();
    let servo =
        |port: u8, outputs: &[u16]| protocol::servo_output_raw(time_us as u32, port, outputs);
    match layout {
        Outputs::ServoMainAux => {
            h.vehicle_sends(&servo(0, &pwm[..8]));
            h.vehicle_sends(&servo(1, &pwm[8..16]));
        }
        Outputs::ServoSixteen => h.vehicle_sends(&servo(0, &pwm[..16])),
        Outputs::Status => {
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
    // ServoSixteen is the regression: outputs 9–16 in the extension were once dropped, so a
    // 16-rotor ArduPilot never delivered a complete set of commands.
    for layout in [
        Outputs::Status,
        Outputs::ServoMainAux,
        Outputs::ServoSixteen,
    ] {
        let (mut h, commands) = harness();
        let quiet = (h.rig.roll_for(None), 0.0);
        let motor = 7;
        let failed = commands_with_spreads(
            commands.roll_for(Some(commands.region_of(motor))),
            commands.pitch_for(motor),
        );
        for _ in 0..60 {
            step(&mut h, quiet, Some((&failed, layout)));
        }
        assert_eq!(motor_decided(&h), [motor], "{layout:?}: {:?}", h.events);
        assert_eq!(inputs(&h), [InputSet::Commands]);

        // A fresh flight on the same link: outputs first, then only attitude, which says 12.
        let (mut h, commands) = harness();
        let healthy = commands_with_spreads(commands.roll_for(None), 0.0);
        for _ in 0..40 {
            step(&mut h, quiet, Some((&healthy, layout)));
        }
        let failure = h.rig.failure_of(12);
        for _ in 0..40 {
            step(&mut h, failure, None);
        }
        assert_eq!(inputs(&h), [InputSet::Commands, InputSet::Attitude]);
        assert_eq!(motor_decided(&h), [12], "{layout:?}");
    }
}

#[test]
fn the_commands_rate_is_reported_with_the_streams() {
    let (mut h, commands) = harness();
    let quiet = (h.rig.roll_for(None), 0.0);
    let healthy = commands_with_spreads(commands.roll_for(None), 0.0);
    for _ in 0..150 {
        step(&mut h, quiet, Some((&healthy, Outputs::Status)));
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
