//! Sample messages and a raw-MCAP helper shared by the integration tests.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::io::Cursor;

use rotorfdi_flightlog::{
    ACTUATOR_MOTORS_NUM_CONTROLS, ACTUATOR_OUTPUTS_NUM_OUTPUTS, ActuatorMotors, ActuatorOutputs,
    VehicleAngularVelocity, VehicleAttitude, VehicleAttitudeSetpoint, VehicleRatesSetpoint,
};

/// Deterministic, non-trivial values: each message of index `i` differs from every other.
pub fn attitude(i: u64) -> VehicleAttitude {
    let a = i as f32 * 0.01;
    VehicleAttitude {
        timestamp: 1_000_000 + i * 20_000,
        timestamp_sample: 999_500 + i * 20_000,
        q: [a.cos(), a.sin(), -0.5 * a, 0.25],
        delta_q_reset: [1.0, 0.0, 0.0, -a],
        quat_reset_counter: (i % 7) as u8,
    }
}

pub fn setpoint(i: u64) -> VehicleAttitudeSetpoint {
    let a = i as f32 * 0.02;
    VehicleAttitudeSetpoint {
        timestamp: 1_000_100 + i * 20_000,
        yaw_sp_move_rate: -a,
        q_d: [1.0, a, -a, 0.5 * a],
        thrust_body: [0.0, a * 0.1, -0.6],
    }
}

pub fn angular_velocity(i: u64) -> VehicleAngularVelocity {
    let a = i as f32;
    VehicleAngularVelocity {
        timestamp: 1_000_200 + i * 4_000,
        timestamp_sample: 1_000_150 + i * 4_000,
        xyz: [0.1 * a, -0.2 * a, 0.3],
        xyz_derivative: [a, -a, 1e-3 * a],
    }
}

pub fn rates_setpoint(i: u64) -> VehicleRatesSetpoint {
    let a = i as f32;
    VehicleRatesSetpoint {
        timestamp: 1_000_300 + i * 4_000,
        roll: 0.01 * a,
        pitch: -0.02 * a,
        yaw: 0.5,
        thrust_body: [0.0, 0.0, -0.55 - 0.001 * a],
        reset_integral: i.is_multiple_of(3),
    }
}

pub fn actuator_motors(i: u64) -> ActuatorMotors {
    let mut control = [0.0_f32; ACTUATOR_MOTORS_NUM_CONTROLS];
    for (k, c) in control.iter_mut().enumerate().take(8) {
        *c = 0.4 + 0.01 * k as f32 + 0.001 * i as f32;
    }
    ActuatorMotors {
        timestamp: 1_000_400 + i * 4_000,
        timestamp_sample: 1_000_350 + i * 4_000,
        reversible_flags: (i as u16) << 3,
        control,
    }
}

pub fn actuator_outputs(i: u64) -> ActuatorOutputs {
    let mut output = [0.0_f32; ACTUATOR_OUTPUTS_NUM_OUTPUTS];
    for (k, o) in output.iter_mut().enumerate() {
        *o = 0.3 + 0.02 * k as f32 - 0.0005 * i as f32;
    }
    ActuatorOutputs {
        timestamp: 1_000_500 + i * 4_000,
        noutputs: ACTUATOR_OUTPUTS_NUM_OUTPUTS as u32,
        output,
    }
}

/// One channel for [`raw_mcap`]: topic, schema name, schema text, and (log time ns, payload).
pub struct RawChannel<'a> {
    pub topic: &'a str,
    pub schema_name: &'a str,
    pub schema_text: &'a str,
    pub messages: Vec<(u64, Vec<u8>)>,
}

/// Writes ROS 2 style channels with the `mcap` crate directly, bypassing our writer, to
/// imitate files recorded by other tools.
pub fn raw_mcap(channels: &[RawChannel<'_>], options: mcap::WriteOptions) -> Vec<u8> {
    let mut writer = options
        .profile("ros2")
        .create(Cursor::new(Vec::new()))
        .unwrap();
    for channel in channels {
        let schema_id = writer
            .add_schema(
                channel.schema_name,
                "ros2msg",
                channel.schema_text.as_bytes(),
            )
            .unwrap();
        let channel_id = writer
            .add_channel(schema_id, channel.topic, "cdr", &BTreeMap::new())
            .unwrap();
        for (sequence, (log_time, payload)) in channel.messages.iter().enumerate() {
            let header = mcap::records::MessageHeader {
                channel_id,
                sequence: sequence as u32,
                log_time: *log_time,
                publish_time: *log_time,
            };
            writer.write_to_known_channel(&header, payload).unwrap();
        }
    }
    writer.finish().unwrap();
    writer.into_inner().into_inner()
}
