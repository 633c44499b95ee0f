//! Flight logs: determinism and reading our MCAP back with the `mcap` crate and our reader.

use crate::common;

use std::collections::BTreeMap;
use std::io::Cursor;

use common::{airframe, sim_dir};
use rotorfdi_sim::{Fault, Scenario, SimOptions, Simulation};

fn log_bytes(seed: u64) -> (rotorfdi_sim::Flight, Vec<u8>) {
    let scenario = Scenario::from_file(&sim_dir().join("scenarios/hover_yaw.toml")).unwrap();
    let flight = Simulation::new(
        &airframe("hexadecarotor"),
        &scenario,
        vec![Fault::stop(3, 6.0)],
        seed,
        SimOptions::default(),
    )
    .unwrap()
    .run();
    let bytes = rotorfdi_sim::log::write_mcap(&flight, Cursor::new(Vec::new()))
        .unwrap()
        .into_inner();
    (flight, bytes)
}

#[test]
fn same_seed_gives_byte_identical_log() {
    let (_, a) = log_bytes(5);
    let (_, b) = log_bytes(5);
    let (_, c) = log_bytes(6);
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn mcap_crate_reads_our_channels_and_schemas() {
    let (flight, bytes) = log_bytes(9);
    let mut counts: BTreeMap<(String, String, String), usize> = BTreeMap::new();
    let mut last_time = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let schema = message
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        assert!(
            !schema.data.is_empty(),
            "{} has empty schema text",
            message.channel.topic
        );
        let key = (
            message.channel.topic.clone(),
            schema.name.clone(),
            message.channel.message_encoding.clone(),
        );
        *counts.entry(key).or_default() += 1;
        let previous = last_time.insert(message.channel.topic.clone(), message.log_time);
        assert!(
            previous.is_none_or(|p| p <= message.log_time),
            "{} goes back in time",
            message.channel.topic
        );
    }
    let n_att = flight.attitude.len();
    let n_sp = flight.setpoint.len();
    let n_motors = flight.motors.len();
    let expected: BTreeMap<(String, String, String), usize> = [
        (
            "/fmu/out/vehicle_attitude",
            "px4_msgs/msg/VehicleAttitude",
            "cdr",
            n_att,
        ),
        (
            "/fmu/out/vehicle_angular_velocity",
            "px4_msgs/msg/VehicleAngularVelocity",
            "cdr",
            n_att,
        ),
        (
            "/fmu/out/vehicle_attitude_setpoint_v1",
            "px4_msgs/msg/VehicleAttitudeSetpoint",
            "cdr",
            n_sp,
        ),
        (
            "/fmu/out/vehicle_rates_setpoint",
            "px4_msgs/msg/VehicleRatesSetpoint",
            "cdr",
            n_sp,
        ),
        (
            "/fmu/out/actuator_motors",
            "px4_msgs/msg/ActuatorMotors",
            "cdr",
            n_motors,
        ),
        (
            "/fmu/out/actuator_outputs",
            "px4_msgs/msg/ActuatorOutputs",
            "cdr",
            n_motors,
        ),
        (
            "/fmu/out/vehicle_torque_setpoint",
            "px4_msgs/msg/VehicleTorqueSetpoint",
            "cdr",
            n_motors,
        ),
        (
            "/fmu/out/vehicle_thrust_setpoint",
            "px4_msgs/msg/VehicleThrustSetpoint",
            "cdr",
            n_motors,
        ),
        ("/rotorfdi/ground_truth", "rotorfdi.GroundTruth", "json", 1),
        ("/rotorfdi/fault_events", "rotorfdi.FaultEvent", "json", 1),
    ]
    .into_iter()
    .map(|(t, s, e, n)| ((t.to_string(), s.to_string(), e.to_string()), n))
    .collect();
    assert_eq!(counts, expected);
}

#[test]
fn our_reader_gets_back_what_the_simulator_published() {
    let (flight, bytes) = log_bytes(10);
    let log = rotorfdi_flightlog::read_mcap(&bytes).unwrap();
    assert_eq!(log.skipped, 0);
    assert_eq!(log.torque_setpoint.len(), flight.motors.len());
    for (read, published) in log.torque_setpoint.iter().zip(&flight.motors) {
        assert_eq!(read.timestamp, published.timestamp_us);
        assert_eq!(read.xyz, published.torque_setpoint.map(|v| v as f32));
    }
    for (read, published) in log.thrust_setpoint.iter().zip(&flight.motors) {
        assert_eq!(read.xyz, published.thrust_setpoint.map(|v| v as f32));
    }
    assert_eq!(log.attitude.len(), flight.attitude.len());
    for (read, published) in log.attitude.iter().zip(&flight.attitude) {
        assert_eq!(read.timestamp, published.timestamp_us);
        for (r, p) in read.q.iter().zip(&published.q) {
            assert_eq!(*r, *p as f32);
        }
    }
    assert_eq!(log.attitude_setpoint.len(), flight.setpoint.len());
    for (read, published) in log.attitude_setpoint.iter().zip(&flight.setpoint) {
        assert_eq!(read.timestamp, published.timestamp_us);
        assert_eq!(read.q_d[0], published.q_d[0] as f32);
    }
    let motors = &log.actuator_outputs[0];
    assert_eq!(motors.noutputs, 16);
    let (_, _, truth) = log
        .json
        .iter()
        .find(|(topic, _, _)| topic == "/rotorfdi/ground_truth")
        .expect("ground truth");
    assert_eq!(truth["seed"], 10);
    assert_eq!(truth["faults"][0]["motor"], 3);
    let (_, t, event) = log
        .json
        .iter()
        .find(|(topic, _, _)| topic == "/rotorfdi/fault_events")
        .expect("fault event");
    assert_eq!(*t, flight.truth.timestamp_us(6.0));
    assert_eq!(event["motor"], 3);
}
