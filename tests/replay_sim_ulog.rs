//! A PX4-SITL-style ULog of the simulator (`rotorfdi sim --out flight.ulg`), replayed end to
//! end: the same samples as the flight's MCAP, bit for bit, the outputs mapped onto every
//! rotor; the shipped with-commands set decides from it through the binary; and an independent
//! reader (pyulog) finds every topic and message we wrote.

use crate::replay_support;

use std::io::Cursor;
use std::process::Command;

use replay_support::*;
use rotorfdi::feed::Sample;
use rotorfdi::replay::{ALLOCATED_SETPOINTS, flight_samples_with_commands};
use rotorfdi_flightlog::read_flight;
use rotorfdi_sim::{Effectiveness, OutputMap, Px4Mix};

const MOTOR: usize = 5;
const FAULT_S: f64 = 12.0;

/// Every sample as text: `Sample` carries f64 times and f32 values, compared exactly.
fn samples_of(bytes: &[u8]) -> (Vec<String>, Option<String>) {
    let data = read_flight(bytes).unwrap();
    assert!(data.warnings.is_empty(), "{:?}", data.warnings);
    let converted = flight_samples_with_commands(&data, &OutputMap::default(), None, 16);
    assert_eq!(converted.commands.unmapped, 0);
    let samples = converted
        .samples
        .iter()
        .map(|s: &Sample| format!("{s:?}"))
        .collect();
    (samples, converted.commands.source)
}

#[test]
fn a_sim_ulog_holds_the_samples_of_its_mcap_bit_for_bit() {
    let flight = orbit_with_stop(MOTOR, FAULT_S, 3);
    let ulog = rotorfdi_sim::log::write_ulog(&flight, Vec::new()).unwrap();
    let mcap = rotorfdi_sim::log::write_mcap(&flight, Cursor::new(Vec::new()))
        .unwrap()
        .into_inner();
    let (from_ulog, ulog_source) = samples_of(&ulog);
    let (from_mcap, _) = samples_of(&mcap);
    // The torque and thrust setpoints too, in both formats.
    let ulog_setpoints = read_flight(&ulog).unwrap().control_setpoints;
    assert_eq!(ulog_setpoints.len(), flight.motors.len());
    assert_eq!(
        read_flight(&mcap).unwrap().control_setpoints,
        ulog_setpoints
    );
    assert_eq!(from_ulog.len(), from_mcap.len());
    assert_eq!(from_ulog, from_mcap);
    // actuator_motors has 12 slots, so for 16 rotors the 16-wide actuator_outputs is used.
    assert_eq!(ulog_source.as_deref(), Some("actuator_outputs (output)"));
    // Same flight, same bytes.
    assert_eq!(
        rotorfdi_sim::log::write_ulog(&flight, Vec::new()).unwrap(),
        ulog
    );
}

/// The thrust share a published command stands for: the flight's thrust curve undone.
fn thrust_of(command: f64, expo: f64) -> f64 {
    (1.0 - expo) * command + expo * command * command
}

#[test]
fn a_sim_ulog_s_torque_and_thrust_setpoints_allocate_to_its_motor_commands() {
    let flight = orbit_with_stop(MOTOR, FAULT_S, 3);
    let airframe = rotorfdi_sim::Airframe::from_file(&reference_airframe()).unwrap();
    let mix = Px4Mix::from_effectiveness(&Effectiveness::from_airframe(&airframe));
    let expo = flight.truth.world.sensors.command_thrust_expo;
    let data = read_flight(&rotorfdi_sim::log::write_ulog(&flight, Vec::new()).unwrap()).unwrap();
    assert_eq!(data.control_setpoints.len(), flight.motors.len());
    let mut allocated = vec![0.0; 16];
    let mut worst: f64 = 0.0;
    for (record, motors) in data.control_setpoints.iter().zip(&flight.motors) {
        assert_eq!(record.time_us, motors.timestamp_us);
        let torque = record.torque.map(f64::from);
        assert!(mix.commands(torque, record.thrust.map(f64::from), &mut allocated));
        for (a, &c) in allocated.iter().zip(&motors.commands) {
            worst = worst.max((a - thrust_of(c, expo)).abs());
        }
    }
    // What PX4's mix would ask of each motor is what our allocator gave it, to the PWM step
    // (1/1000 of the command), float32 and the entries PX4 zeroes; the failed rotor included,
    // since the allocator does not know it failed.
    assert!(worst < 5e-3, "worst difference {worst}");
}

#[test]
fn a_ulog_whose_motor_outputs_come_at_a_fifth_of_the_rate_gives_the_setpoints_allocated() {
    let flight = orbit_with_stop(MOTOR, FAULT_S, 3);
    let airframe = rotorfdi_sim::Airframe::from_file(&reference_airframe()).unwrap();
    let mix = Px4Mix::from_effectiveness(&Effectiveness::from_airframe(&airframe));
    let mut data =
        read_flight(&rotorfdi_sim::log::write_ulog(&flight, Vec::new()).unwrap()).unwrap();
    let full = flight_samples_with_commands(&data, &OutputMap::default(), Some(&mix), 16);
    assert_eq!(
        full.commands.source.as_deref(),
        Some("actuator_outputs (output)")
    );
    // As PX4's default logging profile has them: motor outputs at a fifth of the setpoints'
    // rate (10 Hz against 50 Hz).
    for stream in &mut data.outputs {
        stream.records = stream.records.iter().step_by(5).cloned().collect();
    }
    let slow = flight_samples_with_commands(&data, &OutputMap::default(), None, 16);
    assert_eq!(
        slow.commands.source.as_deref(),
        Some("actuator_outputs (output)")
    );
    let allocated = flight_samples_with_commands(&data, &OutputMap::default(), Some(&mix), 16);
    assert_eq!(
        allocated.commands.source.as_deref(),
        Some(ALLOCATED_SETPOINTS)
    );
    assert!(allocated.commands.thrust_space);
    assert_eq!(allocated.commands.unmapped, 0);
    // Every control cycle's setpoints, at the rate the full outputs came (this flight's
    // attitude rate), not the decimated one.
    let rate = allocated.stats.commands.rate_hz.unwrap();
    let slow_rate = slow.stats.commands.rate_hz.unwrap();
    assert_eq!(Some(rate), full.stats.commands.rate_hz);
    assert!(slow_rate < rotorfdi::replay::MIN_OUTPUT_RATE_HZ && rate > 4.0 * slow_rate);
    assert_eq!(allocated.stats.commands.samples, flight.motors.len());
}

#[test]
fn the_binary_writes_a_ulog_that_replay_decides() {
    let dir = std::env::temp_dir().join(format!("rotorfdi-sim-ulog-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("flight.ulg");
    let exe = env!("CARGO_BIN_EXE_rotorfdi");
    output_ok(
        Command::new(exe)
            .arg("sim")
            .arg("--airframe")
            .arg(reference_airframe())
            .arg("--scenario")
            .arg(root().join("sim/scenarios/orbit.toml"))
            .args(["--fault", &format!("{MOTOR}@{FAULT_S}"), "--seed", "3"])
            .arg("--out")
            .arg(&log),
    );
    let bytes = std::fs::read(&log).unwrap();
    assert_eq!(&bytes[..7], b"ULog\x01\x12\x35", "a ULog, by its magic");
    assert!(!dir.join("flight.ulg.tmp").exists());

    if let Some(weights) = shipped_weights() {
        let out = output_ok(
            Command::new(exe)
                .arg("replay")
                .arg(&log)
                .arg("--airframe")
                .arg(reference_airframe())
                .arg("--weights")
                .arg(&weights)
                .arg("--json"),
        );
        let text = String::from_utf8_lossy(&out.stdout);
        let decided: Vec<u64> = text
            .lines()
            .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
            .filter(|v| v["event"] == "fault_detected")
            .filter_map(|v| v["motor"].as_u64())
            .collect();
        assert_eq!(decided, [MOTOR as u64], "{text}");
        // The ULog starts with the airframe's CA_ROTOR* parameters, as PX4's do: checked.
        let summary = text
            .lines()
            .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
            .find(|v| v["event"] == "summary")
            .unwrap();
        let check = summary["airframe_check"].as_str().unwrap_or_default();
        assert!(
            check.starts_with("match: PX4 CA_ROTOR_COUNT = 16"),
            "{check}"
        );
    }

    // pyulog, PX4's own reader, as the independent check of the format.
    let script = r#"
import sys
from pyulog import ULog
u = ULog(sys.argv[1])
for d in sorted(u.data_list, key=lambda d: d.name):
    print(d.name, d.multi_id, len(d.data['timestamp']))
print('sys_name', u.msg_info_dict['sys_name'])
print('logged', len(u.logged_messages))
print('CA_ROTOR_COUNT', u.initial_parameters['CA_ROTOR_COUNT'])
print('CA_ROTOR15_KM', round(u.initial_parameters['CA_ROTOR15_KM'], 4))
"#;
    match Command::new("python3")
        .args(["-c", script])
        .arg(&log)
        .output()
    {
        Ok(out) if out.status.success() => {
            let text = String::from_utf8_lossy(&out.stdout);
            let flight = orbit_with_stop(MOTOR, FAULT_S, 3);
            let (attitude, setpoints) = (flight.attitude.len(), flight.setpoint.len());
            let motors = flight.motors.len();
            for (topic, count) in [
                ("actuator_motors", motors),
                ("actuator_outputs", motors),
                ("vehicle_angular_velocity", attitude),
                ("vehicle_attitude", attitude),
                ("vehicle_attitude_setpoint", setpoints),
                ("vehicle_rates_setpoint", setpoints),
                ("vehicle_thrust_setpoint", motors),
                ("vehicle_torque_setpoint", motors),
            ] {
                let line = format!("{topic} 0 {count}");
                assert!(text.lines().any(|l| l == line), "{line} not in {text}");
            }
            assert!(text.contains("sys_name rotorfdi-sim"), "{text}");
            assert!(text.contains("logged 1"), "one fault onset: {text}");
            // Motor 16 is the bottom rotor of arm 8, which spins CCW: KM = +c.
            assert!(text.contains("CA_ROTOR_COUNT 16"), "{text}");
            assert!(text.contains("CA_ROTOR15_KM 0.015"), "{text}");
        }
        Ok(out) => {
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(
                stderr.contains("No module named 'pyulog'"),
                "pyulog failed on our ULog: {stderr}"
            );
            println!("skipping the pyulog check: pyulog is not installed");
        }
        Err(e) => println!("skipping the pyulog check: no python3 ({e})"),
    }
    std::fs::remove_dir_all(&dir).ok();
}
