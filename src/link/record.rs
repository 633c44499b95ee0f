//! `--record`: what the daemon saw, as a flight log `rotorfdi replay` reads.

use std::io::{Seek, Write};

use rotorfdi_flightlog::msgs::{VehicleAngularVelocity, VehicleAttitude, VehicleAttitudeSetpoint};
use rotorfdi_flightlog::{LogError, LogWriter, WriterOptions};

use super::core::VehicleInput;
use super::events::DaemonEvent;

/// Topic of the daemon's decisions.
pub const DECISIONS_TOPIC: &str = "/rotorfdi/decisions";
const DECISION_SCHEMA_NAME: &str = "rotorfdi.Decision";
const DECISION_SCHEMA: &str = r#"{"title":"rotorfdi.Decision","type":"object","description":"A fault decision of the live daemon (its fault_detected event)","properties":{"event":{"type":"string"},"motor":{"type":"integer"},"region":{"type":"integer"},"mask":{"type":"integer"},"decision_time_s":{"type":"number"}}}"#;

/// Writes the daemon's inputs in the PX4 layouts, on the vehicle clock (µs since boot):
/// attitude as `VehicleAttitude` plus `VehicleAngularVelocity`, setpoints as
/// `VehicleAttitudeSetpoint`; and its `fault_detected` events on [`DECISIONS_TOPIC`].
pub struct Recorder<W: Write + Seek> {
    writer: LogWriter<W>,
}

fn f32s<const N: usize>(values: [f64; N]) -> [f32; N] {
    values.map(|v| v as f32)
}

impl<W: Write + Seek> Recorder<W> {
    /// Starts a log on `w`.
    pub fn new(w: W) -> Result<Recorder<W>, LogError> {
        Ok(Recorder {
            writer: LogWriter::new(w, WriterOptions::default())?,
        })
    }

    /// Records one input sample.
    pub fn input(&mut self, input: &VehicleInput) -> Result<(), LogError> {
        match *input {
            VehicleInput::Attitude {
                time_boot_ms,
                q,
                body_rates,
            } => {
                let timestamp = u64::from(time_boot_ms) * 1000;
                self.writer.attitude(&VehicleAttitude {
                    timestamp,
                    timestamp_sample: timestamp,
                    q: f32s(q),
                    delta_q_reset: [0.0; 4],
                    quat_reset_counter: 0,
                })?;
                self.writer.angular_velocity(&VehicleAngularVelocity {
                    timestamp,
                    timestamp_sample: timestamp,
                    xyz: f32s(body_rates),
                    xyz_derivative: [0.0; 3],
                })
            }
            VehicleInput::Setpoint {
                time_boot_ms,
                q,
                thrust,
                ..
            } => self.writer.attitude_setpoint(&VehicleAttitudeSetpoint {
                timestamp: u64::from(time_boot_ms) * 1000,
                yaw_sp_move_rate: 0.0,
                q_d: f32s(q),
                thrust_body: [0.0, 0.0, -thrust as f32],
            }),
        }
    }

    /// Records a `fault_detected` event (other events are not recorded).
    pub fn event(&mut self, event: &DaemonEvent) -> Result<(), LogError> {
        let DaemonEvent::FaultDetected {
            decision_time_s, ..
        } = event
        else {
            return Ok(());
        };
        let value = serde_json::to_value(event).unwrap_or(serde_json::Value::Null);
        let time_us = (decision_time_s.max(0.0) * 1e6).round() as u64;
        self.writer.json(
            DECISIONS_TOPIC,
            DECISION_SCHEMA_NAME,
            DECISION_SCHEMA,
            time_us,
            &value,
        )
    }

    /// Finishes the file.
    pub fn finish(self) -> Result<W, LogError> {
        self.writer.finish()
    }
}
