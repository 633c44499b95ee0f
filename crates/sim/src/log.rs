//! Flight logs: a simulated flight as an MCAP file in the PX4 ROS 2 message layouts.
//!
//! Attitude, attitude setpoint, angular velocity, rates setpoint and motor outputs go out as
//! `px4_msgs` CDR on the topics a ROS 2 bag of a real PX4 vehicle would use, so one reader
//! serves both. Ground truth (the seed, everything drawn, the faults) goes on JSON channels
//! that Foxglove shows beside them: `/rotorfdi/ground_truth` once at the start and
//! `/rotorfdi/fault_events` at each fault's onset.

use std::io::{Seek, Write};

use rotorfdi_flightlog::msgs::{
    ACTUATOR_MOTORS_NUM_CONTROLS, ACTUATOR_OUTPUTS_NUM_OUTPUTS, ActuatorMotors, ActuatorOutputs,
    VehicleAngularVelocity, VehicleAttitude, VehicleAttitudeSetpoint, VehicleRatesSetpoint,
};
use rotorfdi_flightlog::{LogWriter, WriterOptions};

use crate::SimError;
use crate::flight::{AttitudeSample, Flight, MotorSample, SetpointSample};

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

    let mut faults: Vec<_> = truth.faults.iter().collect();
    faults.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    let mut faults = faults.into_iter().peekable();
    let (mut a, mut s) = (
        flight.attitude.iter().peekable(),
        flight.setpoint.iter().zip(&flight.motors).peekable(),
    );
    loop {
        let next_a = a.peek().map(|x| x.timestamp_us);
        let next_s = s.peek().map(|(x, _)| x.timestamp_us);
        let next = match (next_a, next_s) {
            (None, None) => break,
            (Some(t), None) | (None, Some(t)) => t,
            (Some(x), Some(y)) => x.min(y),
        };
        while let Some(f) = faults.next_if(|f| truth.timestamp_us(f.time_s) <= next) {
            let event = serde_json::json!({
                "motor": f.motor, "time_s": f.time_s, "timestamp_us": truth.timestamp_us(f.time_s), "kind": f.kind,
            });
            writer
                .json(
                    FAULT_EVENTS_TOPIC,
                    "rotorfdi.FaultEvent",
                    FAULT_EVENT_SCHEMA,
                    truth.timestamp_us(f.time_s),
                    &event,
                )
                .map_err(log)?;
        }
        if let Some(sample) = a.next_if(|x| x.timestamp_us == next) {
            write_attitude(&mut writer, sample).map_err(log)?;
        }
        if let Some((sp, motors)) = s.next_if(|(x, _)| x.timestamp_us == next) {
            write_setpoint(&mut writer, sp, motors).map_err(log)?;
        }
    }
    for f in faults {
        let event = serde_json::json!({"motor": f.motor, "time_s": f.time_s, "timestamp_us": truth.timestamp_us(f.time_s), "kind": f.kind});
        writer
            .json(
                FAULT_EVENTS_TOPIC,
                "rotorfdi.FaultEvent",
                FAULT_EVENT_SCHEMA,
                truth.timestamp_us(f.time_s),
                &event,
            )
            .map_err(log)?;
    }
    writer.finish().map_err(log)
}

fn write_attitude<W: Write + Seek>(
    writer: &mut LogWriter<W>,
    s: &AttitudeSample,
) -> Result<(), rotorfdi_flightlog::LogError> {
    writer.attitude(&VehicleAttitude {
        timestamp: s.timestamp_us,
        timestamp_sample: s.timestamp_us,
        q: f32x(&s.q),
        delta_q_reset: [0.0; 4],
        quat_reset_counter: 0,
    })?;
    writer.angular_velocity(&VehicleAngularVelocity {
        timestamp: s.timestamp_us,
        timestamp_sample: s.timestamp_us,
        xyz: f32x(&s.rates),
        xyz_derivative: [0.0; 3],
    })
}

fn write_setpoint<W: Write + Seek>(
    writer: &mut LogWriter<W>,
    s: &SetpointSample,
    motors: &MotorSample,
) -> Result<(), rotorfdi_flightlog::LogError> {
    writer.attitude_setpoint(&VehicleAttitudeSetpoint {
        timestamp: s.timestamp_us,
        yaw_sp_move_rate: 0.0,
        q_d: f32x(&s.q_d),
        thrust_body: f32x(&s.thrust_body),
    })?;
    writer.rates_setpoint(&VehicleRatesSetpoint {
        timestamp: s.timestamp_us,
        roll: s.rates[0] as f32,
        pitch: s.rates[1] as f32,
        yaw: s.rates[2] as f32,
        thrust_body: f32x(&s.thrust_body),
        reset_integral: false,
    })?;
    // ActuatorMotors has 12 slots; larger airframes are complete in ActuatorOutputs (16).
    let controls: [f32; ACTUATOR_MOTORS_NUM_CONTROLS] = f32x(&motors.commands);
    writer.actuator_motors(&ActuatorMotors {
        timestamp: motors.timestamp_us,
        timestamp_sample: motors.timestamp_us,
        reversible_flags: 0,
        control: controls,
    })?;
    let outputs: [f32; ACTUATOR_OUTPUTS_NUM_OUTPUTS] = f32x(&motors.commands);
    writer.actuator_outputs(&ActuatorOutputs {
        timestamp: motors.timestamp_us,
        noutputs: motors.commands.len().min(ACTUATOR_OUTPUTS_NUM_OUTPUTS) as u32,
        output: outputs,
    })
}
