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

/// How much vehicle time a recording may hold in memory: the open chunk is closed and written
/// out at least this often, and at every decision. A daemon killed outright (SIGKILL, power)
/// loses at most this much; the rest replays (`tests/record_survives_sigkill.rs`). At the
/// daemon's ~12 kB/s a chunk of 0.5 s costs a few percent of compression, nothing else.
pub const RECORD_FLUSH_INTERVAL_US: u64 = 500_000;

/// Writes the daemon's inputs in the PX4 layouts, on the vehicle clock (µs since boot):
/// attitude as `VehicleAttitude` plus `VehicleAngularVelocity`, setpoints as
/// `VehicleAttitudeSetpoint`; and its `fault_detected` events on [`DECISIONS_TOPIC`].
/// Complete chunks reach the file every [`RECORD_FLUSH_INTERVAL_US`] of vehicle time.
pub struct Recorder<W: Write + Seek> {
    writer: LogWriter<W>,
    /// Vehicle time of the last flush; `None` until the first input.
    flushed_at_us: Option<u64>,
}

fn f32s<const N: usize>(values: [f64; N]) -> [f32; N] {
    values.map(|v| v as f32)
}

impl<W: Write + Seek> Recorder<W> {
    /// Starts a log on `w`.
    pub fn new(w: W) -> Result<Recorder<W>, LogError> {
        let mut writer = LogWriter::new(w, WriterOptions::default())?;
        // The header and schemas first, so even a recording killed in its first second is a
        // file replay recognises.
        writer.flush()?;
        Ok(Recorder {
            writer,
            flushed_at_us: None,
        })
    }

    /// Records one input sample.
    pub fn input(&mut self, input: &VehicleInput) -> Result<(), LogError> {
        let time_us = match *input {
            VehicleInput::Attitude { time_boot_ms, .. }
            | VehicleInput::Setpoint { time_boot_ms, .. } => u64::from(time_boot_ms) * 1000,
        };
        self.write_input(input)?;
        match self.flushed_at_us {
            // A vehicle clock that jumps back (a reboot) restarts the interval.
            Some(at) if time_us >= at && time_us - at < RECORD_FLUSH_INTERVAL_US => Ok(()),
            Some(_) => {
                self.flushed_at_us = Some(time_us);
                self.writer.flush()
            }
            None => {
                self.flushed_at_us = Some(time_us);
                Ok(())
            }
        }
    }

    fn write_input(&mut self, input: &VehicleInput) -> Result<(), LogError> {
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
        )?;
        // A decision is what the recording is kept for: on disk at once.
        self.writer.flush()
    }

    /// Finishes the file.
    pub fn finish(self) -> Result<W, LogError> {
        self.writer.finish()
    }
}
