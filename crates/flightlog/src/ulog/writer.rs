//! PX4 ULog writer: a simulated flight as the file a PX4 SITL run would log.
//!
//! The topics and field layouts are PX4's (uORB order: fields by size, largest first, padded
//! to eight bytes; as PX4's logger does, a trailing `_padding0` is in the format but not in the
//! data), so what reads a PX4 log reads ours: our reader, pyulog, PlotJuggler, Flight Review. Formats are written up front, each topic is subscribed on first use, and every
//! message is written as it comes, so a cut file holds every whole message before the cut (the
//! reader skips the rest).

use std::io::Write;

use crate::error::LogError;
use crate::msgs::{
    ACTUATOR_MOTORS_NUM_CONTROLS, ACTUATOR_OUTPUTS_NUM_OUTPUTS, ActuatorMotors, ActuatorOutputs,
    VehicleAngularVelocity, VehicleAttitude, VehicleAttitudeSetpoint, VehicleRatesSetpoint,
    VehicleThrustSetpoint, VehicleTorqueSetpoint,
};

/// The file magic and version 1.
const MAGIC: &[u8; 8] = b"ULog\x01\x12\x35\x01";
/// PX4's `ULOG_LOG_LEVEL_*`: info.
pub const LOG_LEVEL_INFO: u8 = b'6';
/// PX4's `ULOG_LOG_LEVEL_*`: critical.
pub const LOG_LEVEL_CRITICAL: u8 = b'2';

/// The topics, in the order of [`FORMATS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Topic {
    Attitude,
    AngularVelocity,
    AttitudeSetpoint,
    RatesSetpoint,
    ActuatorMotors,
    ActuatorOutputs,
    TorqueSetpoint,
    ThrustSetpoint,
}

const TOPICS: [Topic; 8] = [
    Topic::Attitude,
    Topic::AngularVelocity,
    Topic::AttitudeSetpoint,
    Topic::RatesSetpoint,
    Topic::ActuatorMotors,
    Topic::ActuatorOutputs,
    Topic::TorqueSetpoint,
    Topic::ThrustSetpoint,
];

/// PX4 v1.15's definitions of the topics written.
const FORMATS: [&str; 8] = [
    "vehicle_attitude:uint64_t timestamp;uint64_t timestamp_sample;float[4] q;\
     float[4] delta_q_reset;uint8_t quat_reset_counter;uint8_t[7] _padding0;",
    "vehicle_angular_velocity:uint64_t timestamp;uint64_t timestamp_sample;float[3] xyz;\
     float[3] xyz_derivative;",
    "vehicle_attitude_setpoint:uint64_t timestamp;float yaw_sp_move_rate;float[4] q_d;\
     float[3] thrust_body;",
    "vehicle_rates_setpoint:uint64_t timestamp;float roll;float pitch;float yaw;\
     float[3] thrust_body;bool reset_integral;uint8_t[7] _padding0;",
    "actuator_motors:uint64_t timestamp;uint64_t timestamp_sample;float[12] control;\
     uint16_t reversible_flags;uint8_t[6] _padding0;",
    "actuator_outputs:uint64_t timestamp;uint32_t noutputs;float[16] output;\
     uint8_t[4] _padding0;",
    "vehicle_torque_setpoint:uint64_t timestamp;uint64_t timestamp_sample;float[3] xyz;\
     uint8_t[4] _padding0;",
    "vehicle_thrust_setpoint:uint64_t timestamp;uint64_t timestamp_sample;float[3] xyz;\
     uint8_t[4] _padding0;",
];

const _: () = assert!(ACTUATOR_MOTORS_NUM_CONTROLS == 12 && ACTUATOR_OUTPUTS_NUM_OUTPUTS == 16);

impl Topic {
    fn index(self) -> usize {
        TOPICS.iter().position(|t| *t == self).unwrap_or(0)
    }

    fn name(self) -> &'static str {
        let format = FORMATS[self.index()];
        format.split(':').next().unwrap_or(format)
    }
}

/// A ULog file being written into `W`.
#[derive(Debug)]
pub struct UlogWriter<W: Write> {
    out: W,
    /// Message id of each topic once subscribed.
    subscribed: [Option<u16>; TOPICS.len()],
    next_id: u16,
    /// Reused for every message body.
    body: Vec<u8>,
}

impl<W: Write> UlogWriter<W> {
    /// Writes the header (`start_us`: the log's start on the boot clock), the flag bits and
    /// the topic formats.
    pub fn new(out: W, start_us: u64) -> Result<Self, LogError> {
        let mut writer = Self {
            out,
            subscribed: [None; TOPICS.len()],
            next_id: 0,
            body: Vec::with_capacity(128),
        };
        let mut header = MAGIC.to_vec();
        header.extend_from_slice(&start_us.to_le_bytes());
        writer.out.write_all(&header).map_err(io("the header"))?;
        // No compatible or incompatible flags, no appended data.
        writer.message(b'B', "the flag bits", |b| b.extend_from_slice(&[0; 40]))?;
        for format in FORMATS {
            writer.message(b'F', "a format", |b| b.extend_from_slice(format.as_bytes()))?;
        }
        Ok(writer)
    }

    /// An information message (`I`) with a string value, e.g. `sys_name`.
    pub fn info(&mut self, key: &str, value: &str) -> Result<(), LogError> {
        let key = format!("char[{}] {key}", value.len());
        let key_len = u8::try_from(key.len()).map_err(|_| too_long("an info key"))?;
        self.message(b'I', "an info message", |b| {
            b.push(key_len);
            b.extend_from_slice(key.as_bytes());
            b.extend_from_slice(value.as_bytes());
        })
    }

    /// A parameter (`P`) of type `int32_t`, e.g. `CA_ROTOR_COUNT`. Written before the first
    /// sample, it is one of the values the log starts with (what readers take as the
    /// vehicle's configuration).
    pub fn parameter_i32(&mut self, name: &str, value: i32) -> Result<(), LogError> {
        self.parameter(&format!("int32_t {name}"), &value.to_le_bytes())
    }

    /// A parameter (`P`) of type `float`, e.g. `CA_ROTOR0_PX`.
    pub fn parameter_f32(&mut self, name: &str, value: f32) -> Result<(), LogError> {
        self.parameter(&format!("float {name}"), &value.to_le_bytes())
    }

    fn parameter(&mut self, key: &str, value: &[u8]) -> Result<(), LogError> {
        let key_len = u8::try_from(key.len()).map_err(|_| too_long("a parameter name"))?;
        self.message(b'P', "a parameter", |b| {
            b.push(key_len);
            b.extend_from_slice(key.as_bytes());
            b.extend_from_slice(value);
        })
    }

    /// A logged string (`L`) at `timestamp_us`, as PX4's `mavlink_log_*` and `PX4_INFO` leave.
    pub fn logged_string(
        &mut self,
        level: u8,
        timestamp_us: u64,
        text: &str,
    ) -> Result<(), LogError> {
        self.message(b'L', "a logged string", |b| {
            b.push(level);
            b.extend_from_slice(&timestamp_us.to_le_bytes());
            b.extend_from_slice(text.as_bytes());
        })
    }

    /// `vehicle_attitude`.
    pub fn attitude(&mut self, m: &VehicleAttitude) -> Result<(), LogError> {
        self.data(Topic::Attitude, |b| {
            put_u64(b, &[m.timestamp, m.timestamp_sample]);
            put_f32(b, &m.q);
            put_f32(b, &m.delta_q_reset);
            b.push(m.quat_reset_counter);
        })
    }

    /// `vehicle_angular_velocity`.
    pub fn angular_velocity(&mut self, m: &VehicleAngularVelocity) -> Result<(), LogError> {
        self.data(Topic::AngularVelocity, |b| {
            put_u64(b, &[m.timestamp, m.timestamp_sample]);
            put_f32(b, &m.xyz);
            put_f32(b, &m.xyz_derivative);
        })
    }

    /// `vehicle_attitude_setpoint`.
    pub fn attitude_setpoint(&mut self, m: &VehicleAttitudeSetpoint) -> Result<(), LogError> {
        self.data(Topic::AttitudeSetpoint, |b| {
            put_u64(b, &[m.timestamp]);
            put_f32(b, &[m.yaw_sp_move_rate]);
            put_f32(b, &m.q_d);
            put_f32(b, &m.thrust_body);
        })
    }

    /// `vehicle_rates_setpoint`.
    pub fn rates_setpoint(&mut self, m: &VehicleRatesSetpoint) -> Result<(), LogError> {
        self.data(Topic::RatesSetpoint, |b| {
            put_u64(b, &[m.timestamp]);
            put_f32(b, &[m.roll, m.pitch, m.yaw]);
            put_f32(b, &m.thrust_body);
            b.push(u8::from(m.reset_integral));
        })
    }

    /// `actuator_motors`.
    pub fn actuator_motors(&mut self, m: &ActuatorMotors) -> Result<(), LogError> {
        self.data(Topic::ActuatorMotors, |b| {
            put_u64(b, &[m.timestamp, m.timestamp_sample]);
            put_f32(b, &m.control);
            b.extend_from_slice(&m.reversible_flags.to_le_bytes());
        })
    }

    /// `actuator_outputs` (instance 0).
    pub fn actuator_outputs(&mut self, m: &ActuatorOutputs) -> Result<(), LogError> {
        self.data(Topic::ActuatorOutputs, |b| {
            put_u64(b, &[m.timestamp]);
            b.extend_from_slice(&m.noutputs.to_le_bytes());
            put_f32(b, &m.output);
        })
    }

    /// `vehicle_torque_setpoint` (instance 0).
    pub fn torque_setpoint(&mut self, m: &VehicleTorqueSetpoint) -> Result<(), LogError> {
        self.data(Topic::TorqueSetpoint, |b| {
            put_u64(b, &[m.timestamp, m.timestamp_sample]);
            put_f32(b, &m.xyz);
        })
    }

    /// `vehicle_thrust_setpoint` (instance 0).
    pub fn thrust_setpoint(&mut self, m: &VehicleThrustSetpoint) -> Result<(), LogError> {
        self.data(Topic::ThrustSetpoint, |b| {
            put_u64(b, &[m.timestamp, m.timestamp_sample]);
            put_f32(b, &m.xyz);
        })
    }

    /// Flushes and returns the output.
    pub fn finish(mut self) -> Result<W, LogError> {
        self.out.flush().map_err(io("the end of the file"))?;
        Ok(self.out)
    }

    /// A data message (`D`) of `topic`, subscribing it (`A`, instance 0) first if needed.
    fn data(&mut self, topic: Topic, fill: impl FnOnce(&mut Vec<u8>)) -> Result<(), LogError> {
        let slot = topic.index();
        let id = match self.subscribed[slot] {
            Some(id) => id,
            None => {
                let id = self.next_id;
                self.next_id += 1;
                self.message(b'A', topic.name(), |b| {
                    b.push(0);
                    b.extend_from_slice(&id.to_le_bytes());
                    b.extend_from_slice(topic.name().as_bytes());
                })?;
                self.subscribed[slot] = Some(id);
                id
            }
        };
        self.message(b'D', topic.name(), |b| {
            b.extend_from_slice(&id.to_le_bytes());
            fill(b);
        })
    }

    /// One message: `u16` body size, type, body.
    fn message(
        &mut self,
        kind: u8,
        what: &str,
        fill: impl FnOnce(&mut Vec<u8>),
    ) -> Result<(), LogError> {
        let mut body = std::mem::take(&mut self.body);
        body.clear();
        fill(&mut body);
        let result = match u16::try_from(body.len()) {
            Ok(size) => {
                let mut header = [0; 3];
                header[..2].copy_from_slice(&size.to_le_bytes());
                header[2] = kind;
                self.out
                    .write_all(&header)
                    .and_then(|()| self.out.write_all(&body))
                    .map_err(io(what))
            }
            Err(_) => Err(too_long(what)),
        };
        self.body = body;
        result
    }
}

fn put_u64(b: &mut Vec<u8>, values: &[u64]) {
    for v in values {
        b.extend_from_slice(&v.to_le_bytes());
    }
}

fn put_f32(b: &mut Vec<u8>, values: &[f32]) {
    for v in values {
        b.extend_from_slice(&v.to_le_bytes());
    }
}

fn io(what: &str) -> impl FnOnce(std::io::Error) -> LogError + '_ {
    move |source| LogError::UlogWrite {
        what: what.to_string(),
        source,
    }
}

fn too_long(what: &str) -> LogError {
    LogError::UlogWrite {
        what: what.to_string(),
        source: std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "longer than a ULog message holds (65,535 bytes)",
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flight::OutputUnit;

    #[test]
    fn what_is_written_reads_back_field_for_field() {
        let mut w = UlogWriter::new(Vec::new(), 1_000).unwrap();
        w.info("sys_name", "rotorfdi-sim").unwrap();
        let q = [0.996_194_7, 0.087_155_75, 0.0, 0.0];
        for i in 0..5_u64 {
            let t = 2_000 + 20_000 * i;
            w.attitude(&VehicleAttitude {
                timestamp: t,
                timestamp_sample: t,
                q,
                delta_q_reset: [0.0; 4],
                quat_reset_counter: 0,
            })
            .unwrap();
            w.angular_velocity(&VehicleAngularVelocity {
                timestamp: t,
                timestamp_sample: t,
                xyz: [0.1, 0.2, 0.3],
                xyz_derivative: [0.0; 3],
            })
            .unwrap();
            w.attitude_setpoint(&VehicleAttitudeSetpoint {
                timestamp: t,
                yaw_sp_move_rate: 0.0,
                q_d: [1.0, 0.0, 0.0, 0.0],
                thrust_body: [0.0, 0.0, -0.5],
            })
            .unwrap();
            w.rates_setpoint(&VehicleRatesSetpoint {
                timestamp: t,
                roll: 0.0,
                pitch: 0.0,
                yaw: 0.0,
                thrust_body: [0.0, 0.0, -0.5],
                reset_integral: false,
            })
            .unwrap();
            let mut control = [f32::NAN; ACTUATOR_MOTORS_NUM_CONTROLS];
            control[..6].fill(0.5);
            w.actuator_motors(&ActuatorMotors {
                timestamp: t,
                timestamp_sample: t,
                reversible_flags: 0,
                control,
            })
            .unwrap();
            let mut output = [0.0; ACTUATOR_OUTPUTS_NUM_OUTPUTS];
            output[..6].fill(1500.0);
            w.actuator_outputs(&ActuatorOutputs {
                timestamp: t,
                noutputs: 6,
                output,
            })
            .unwrap();
            // The thrust setpoint of the first cycle is missing: that torque setpoint has no
            // thrust to pair with and is left out.
            if i > 0 {
                w.thrust_setpoint(&VehicleThrustSetpoint {
                    timestamp: t,
                    timestamp_sample: t,
                    xyz: [0.0, 0.0, -0.4 - 0.01 * i as f32],
                })
                .unwrap();
            }
            w.torque_setpoint(&VehicleTorqueSetpoint {
                timestamp: t,
                timestamp_sample: t,
                xyz: [0.01 * i as f32, -0.02, 0.03],
            })
            .unwrap();
        }
        w.logged_string(LOG_LEVEL_CRITICAL, 50_000, "motor 3 failed")
            .unwrap();
        let bytes = w.finish().unwrap();

        let data = crate::read_ulog(&bytes).unwrap();
        assert!(data.warnings.is_empty(), "{:?}", data.warnings);
        assert_eq!(data.skipped, 0);
        assert_eq!(data.log_start_us, Some(1_000));
        assert_eq!(data.attitude.len(), 5);
        assert_eq!(data.attitude[4].time_us, 82_000);
        assert_eq!(data.attitude[0].q, Some(q));
        assert_eq!(data.attitude[0].rates, Some([0.1, 0.2, 0.3]));
        assert_eq!(data.setpoint.len(), 5);
        let [motors, outputs] = &data.outputs[..] else {
            panic!("{:?}", data.outputs);
        };
        assert_eq!(motors.unit, OutputUnit::Normalized);
        assert_eq!(motors.records[0].values[5], 0.5);
        assert!(motors.records[0].values[6].is_nan());
        assert_eq!(outputs.records[3].values[..6], [1500.0; 6]);
        assert!(outputs.records[3].values[6].is_nan(), "beyond noutputs");
        let crate::LogDetails::Ulog(stats) = &data.details else {
            panic!("{:?}", data.details);
        };
        assert_eq!((stats.logged_strings, stats.subscriptions), (1, 8));
        let setpoints = &data.control_setpoints;
        assert_eq!(setpoints.len(), 4, "{setpoints:?}");
        assert_eq!(setpoints[0].time_us, 22_000);
        assert_eq!(setpoints[3].torque, [0.04, -0.02, 0.03]);
        assert_eq!(setpoints[3].thrust, [0.0, 0.0, -0.44]);
    }
}
