//! Flight logs: a simulated flight as an MCAP file in the PX4 ROS 2 message layouts, or as
//! the ULog a PX4 SITL run would write ([`write_ulog`]).
//!
//! Attitude, attitude setpoint, angular velocity, rates setpoint, motor outputs and the torque
//! and thrust setpoints the outputs were allocated from go out as
//! `px4_msgs` CDR on the topics a ROS 2 bag of a real PX4 vehicle would use, so one reader
//! serves both. Ground truth (the seed, everything drawn, the faults) goes on JSON channels
//! that Foxglove shows beside them: `/rotorfdi/ground_truth` once at the start and
//! `/rotorfdi/fault_events` at each fault's onset.

use std::io::{Seek, Write};

use rotorfdi_flightlog::msgs::{
    ACTUATOR_OUTPUTS_NUM_OUTPUTS, ActuatorMotors, ActuatorOutputs, VehicleAngularVelocity,
    VehicleAttitude, VehicleAttitudeSetpoint, VehicleRatesSetpoint, VehicleThrustSetpoint,
    VehicleTorqueSetpoint,
};
use rotorfdi_flightlog::{LOG_LEVEL_CRITICAL, LogWriter, UlogWriter, WriterOptions};

use crate::SimError;
use crate::airframe::Airframe;
use crate::faults::Fault;
use crate::flight::{AttitudeSample, Flight, MotorSample, SetpointSample};
use crate::import::px4::Px4Value;

/// Topic of the one-off ground-truth record.
pub const GROUND_TRUTH_TOPIC: &str = "/rotorfdi/ground_truth";
/// Topic of fault onsets.
pub const FAULT_EVENTS_TOPIC: &str = "/rotorfdi/fault_events";

const GROUND_TRUTH_SCHEMA: &str = r#"{"title":"rotorfdi.GroundTruth","type":"object","description":"Seed, drawn vehicle/world parameters, mission and injected faults of a simulated flight","properties":{"seed":{"type":"integer"},"airframe":{"type":"string"},"scenario":{"type":"string"},"boot_offset_us":{"type":"integer"},"faults":{"type":"array"}}}"#;
const FAULT_EVENT_SCHEMA: &str = r#"{"title":"rotorfdi.FaultEvent","type":"object","properties":{"motor":{"type":"integer"},"time_s":{"type":"number"},"timestamp_us":{"type":"integer"},"kind":{"type":"object"}}}"#;

fn f32x<const N: usize>(v: &[f64]) -> [f32; N] {
    let mut out = [f32::NAN; N];
    for (o, x) in out.iter_mut().zip(v) {
        *o = *x as f32;
    }
    out
}

/// One record of a flight, in the order both log formats write them.
enum Record<'f> {
    /// A fault's onset.
    Fault(&'f Fault),
    Attitude(&'f AttitudeSample),
    Setpoint(&'f SetpointSample),
    /// The motor commands of one control cycle.
    Motors(&'f MotorSample),
}

/// The flight's records in time order: at each instant the faults up to it first, then its
/// attitude sample, its setpoint and its motor commands (one control cycle's order); faults
/// after the last sample at the end.
fn in_time_order(flight: &Flight) -> Vec<Record<'_>> {
    let truth = &flight.truth;
    let mut faults: Vec<&Fault> = truth.faults.iter().collect();
    faults.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    let mut faults = faults.into_iter().peekable();
    let mut a = flight.attitude.iter().peekable();
    let mut s = flight.setpoint.iter().peekable();
    let mut m = flight.motors.iter().peekable();
    let mut records =
        Vec::with_capacity(flight.attitude.len() + flight.setpoint.len() + flight.motors.len());
    loop {
        let heads = [
            a.peek().map(|x| x.timestamp_us),
            s.peek().map(|x| x.timestamp_us),
            m.peek().map(|x| x.timestamp_us),
        ];
        let Some(next) = heads.into_iter().flatten().min() else {
            break;
        };
        while let Some(f) = faults.next_if(|f| truth.timestamp_us(f.time_s) <= next) {
            records.push(Record::Fault(f));
        }
        if let Some(x) = a.next_if(|x| x.timestamp_us == next) {
            records.push(Record::Attitude(x));
        }
        if let Some(x) = s.next_if(|x| x.timestamp_us == next) {
            records.push(Record::Setpoint(x));
        }
        if let Some(x) = m.next_if(|x| x.timestamp_us == next) {
            records.push(Record::Motors(x));
        }
    }
    records.extend(faults.map(Record::Fault));
    records
}

/// Writes `flight` as MCAP into `w` and returns it. Same flight, same bytes.
pub fn write_mcap<W: Write + Seek>(flight: &Flight, w: W) -> Result<W, SimError> {
    let log = |e: rotorfdi_flightlog::LogError| SimError::Log(e.to_string());
    let mut writer = LogWriter::new(w, WriterOptions::default()).map_err(log)?;
    let truth = &flight.truth;
    let truth_json = serde_json::to_value(truth).map_err(|e| SimError::Log(e.to_string()))?;
    writer
        .json(
            GROUND_TRUTH_TOPIC,
            "rotorfdi.GroundTruth",
            GROUND_TRUTH_SCHEMA,
            truth.boot_offset_us,
            &truth_json,
        )
        .map_err(log)?;
    for record in in_time_order(flight) {
        match record {
            Record::Fault(f) => {
                let timestamp_us = truth.timestamp_us(f.time_s);
                let event = serde_json::json!({
                    "motor": f.motor, "time_s": f.time_s, "timestamp_us": timestamp_us, "kind": f.kind,
                });
                writer.json(
                    FAULT_EVENTS_TOPIC,
                    "rotorfdi.FaultEvent",
                    FAULT_EVENT_SCHEMA,
                    timestamp_us,
                    &event,
                )
            }
            Record::Attitude(x) => {
                let (attitude, rates) = attitude_messages(x);
                writer
                    .attitude(&attitude)
                    .and_then(|()| writer.angular_velocity(&rates))
            }
            Record::Setpoint(x) => {
                let (attitude, rates) = setpoint_messages(x);
                writer
                    .attitude_setpoint(&attitude)
                    .and_then(|()| writer.rates_setpoint(&rates))
            }
            Record::Motors(x) => {
                let (motors, outputs) = motor_messages(x);
                let (torque, thrust) = control_setpoints(x);
                writer
                    .thrust_setpoint(&thrust)
                    .and_then(|()| writer.torque_setpoint(&torque))
                    .and_then(|()| writer.actuator_motors(&motors))
                    .and_then(|()| writer.actuator_outputs(&outputs))
            }
        }
        .map_err(log)?;
    }
    writer.finish().map_err(log)
}

/// A control cycle's `vehicle_torque_setpoint` and `vehicle_thrust_setpoint`, for either format
/// (PX4's default `dds_topics.yaml` does not bridge them to ROS 2; many setups add them).
fn control_setpoints(m: &MotorSample) -> (VehicleTorqueSetpoint, VehicleThrustSetpoint) {
    (
        VehicleTorqueSetpoint {
            timestamp: m.timestamp_us,
            timestamp_sample: m.timestamp_us,
            xyz: f32x(&m.torque_setpoint),
        },
        VehicleThrustSetpoint {
            timestamp: m.timestamp_us,
            timestamp_sample: m.timestamp_us,
            xyz: f32x(&m.thrust_setpoint),
        },
    )
}

/// A sample's `vehicle_attitude` and `vehicle_angular_velocity`, for either format.
fn attitude_messages(s: &AttitudeSample) -> (VehicleAttitude, VehicleAngularVelocity) {
    (
        VehicleAttitude {
            timestamp: s.timestamp_us,
            timestamp_sample: s.timestamp_us,
            q: f32x(&s.q),
            delta_q_reset: [0.0; 4],
            quat_reset_counter: 0,
        },
        VehicleAngularVelocity {
            timestamp: s.timestamp_us,
            timestamp_sample: s.timestamp_us,
            xyz: f32x(&s.rates),
            xyz_derivative: [0.0; 3],
        },
    )
}

/// A setpoint's `vehicle_attitude_setpoint` and `vehicle_rates_setpoint`, for either format.
fn setpoint_messages(s: &SetpointSample) -> (VehicleAttitudeSetpoint, VehicleRatesSetpoint) {
    (
        VehicleAttitudeSetpoint {
            timestamp: s.timestamp_us,
            yaw_sp_move_rate: 0.0,
            q_d: f32x(&s.q_d),
            thrust_body: f32x(&s.thrust_body),
        },
        VehicleRatesSetpoint {
            timestamp: s.timestamp_us,
            roll: s.rates[0] as f32,
            pitch: s.rates[1] as f32,
            yaw: s.rates[2] as f32,
            thrust_body: f32x(&s.thrust_body),
            reset_integral: false,
        },
    )
}

/// A control cycle's `actuator_motors` and `actuator_outputs`, for either format.
/// `ActuatorMotors` has 12 slots; larger airframes are complete in `ActuatorOutputs` (16).
fn motor_messages(m: &MotorSample) -> (ActuatorMotors, ActuatorOutputs) {
    (
        ActuatorMotors {
            timestamp: m.timestamp_us,
            timestamp_sample: m.timestamp_us,
            reversible_flags: 0,
            control: f32x(&m.commands),
        },
        ActuatorOutputs {
            timestamp: m.timestamp_us,
            noutputs: m.commands.len().min(ACTUATOR_OUTPUTS_NUM_OUTPUTS) as u32,
            output: f32x(&m.commands),
        },
    )
}

/// The ULog info key holding the ground truth (JSON), beside PX4's `sys_name` and `ver_sw`.
pub const ULOG_GROUND_TRUTH_KEY: &str = "rotorfdi_ground_truth";

/// Writes `flight` as a PX4 ULog into `w` and returns it: the topics an MCAP of the flight
/// holds, under their uORB names and layouts; the ground truth as the info message
/// [`ULOG_GROUND_TRUTH_KEY`] and each fault onset as a critical logged string. Same flight,
/// same bytes.
pub fn write_ulog<W: Write>(flight: &Flight, w: W) -> Result<W, SimError> {
    write_ulog_with(flight, None, w)
}

/// [`write_ulog`] with `airframe`'s geometry as the parameters a PX4 log of it would start
/// with (`CA_ROTOR_COUNT`, `CA_ROTORn_PX/PY/PZ/KM/CT`), so that replay can check the log
/// against a set of weights as it checks a real PX4 log. Every sim ULog also carries the
/// flight's `THR_MDL_FAC`.
pub fn write_ulog_of<W: Write>(flight: &Flight, airframe: &Airframe, w: W) -> Result<W, SimError> {
    write_ulog_with(flight, Some(airframe), w)
}

fn write_ulog_with<W: Write>(
    flight: &Flight,
    airframe: Option<&Airframe>,
    w: W,
) -> Result<W, SimError> {
    let log = |e: rotorfdi_flightlog::LogError| SimError::Log(e.to_string());
    let truth = &flight.truth;
    let mut writer = UlogWriter::new(w, truth.boot_offset_us).map_err(log)?;
    writer.info("sys_name", "rotorfdi-sim").map_err(log)?;
    for (name, value) in airframe
        .map(crate::import::px4::parameters)
        .unwrap_or_default()
    {
        match value {
            Px4Value::Int(v) => writer.parameter_i32(&name, v),
            Px4Value::Float(v) => writer.parameter_f32(&name, v),
        }
        .map_err(log)?;
    }
    // The flight's thrust curve of its published commands, as the PX4 parameter a real log
    // carries: replay reads the motor outputs through it (the severity estimate).
    writer
        .parameter_f32(
            "THR_MDL_FAC",
            truth.world.sensors.command_thrust_expo as f32,
        )
        .map_err(log)?;
    let truth_json = serde_json::to_string(truth).map_err(|e| SimError::Log(e.to_string()))?;
    writer
        .info(ULOG_GROUND_TRUTH_KEY, &truth_json)
        .map_err(log)?;
    for record in in_time_order(flight) {
        match record {
            Record::Fault(f) => {
                let text = format!(
                    "rotorfdi-sim: motor {} failed at {:.3} s ({:?})",
                    f.motor, f.time_s, f.kind
                );
                writer.logged_string(LOG_LEVEL_CRITICAL, truth.timestamp_us(f.time_s), &text)
            }
            Record::Attitude(x) => {
                let (attitude, rates) = attitude_messages(x);
                writer
                    .attitude(&attitude)
                    .and_then(|()| writer.angular_velocity(&rates))
            }
            Record::Setpoint(x) => {
                let (attitude, rates) = setpoint_messages(x);
                writer
                    .attitude_setpoint(&attitude)
                    .and_then(|()| writer.rates_setpoint(&rates))
            }
            Record::Motors(x) => {
                let (motors, outputs) = motor_messages(x);
                let (torque, thrust) = control_setpoints(x);
                writer
                    .thrust_setpoint(&thrust)
                    .and_then(|()| writer.torque_setpoint(&torque))
                    .and_then(|()| writer.actuator_motors(&motors))
                    .and_then(|()| writer.actuator_outputs(&outputs))
            }
        }
        .map_err(log)?;
    }
    writer.finish().map_err(log)
}
