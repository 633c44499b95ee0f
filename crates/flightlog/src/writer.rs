//! Deterministic MCAP writer for PX4 ROS 2 topics and JSON side channels.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use serde::Serialize;

use crate::codec;
use crate::error::LogError;
use crate::msgs::{
    ActuatorMotors, ActuatorOutputs, Px4Message, VehicleAngularVelocity, VehicleAttitude,
    VehicleAttitudeSetpoint, VehicleRatesSetpoint, VehicleThrustSetpoint, VehicleTorqueSetpoint,
};

/// The MCAP profile for ROS 2 data (schema encoding `ros2msg`, message encoding `cdr`).
pub const ROS2_PROFILE: &str = "ros2";
/// Schema encoding of PX4 channels.
pub const ROS2MSG_SCHEMA_ENCODING: &str = "ros2msg";
/// Message encoding of PX4 channels.
pub const CDR_MESSAGE_ENCODING: &str = "cdr";
/// Schema encoding of JSON channels.
pub const JSON_SCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of JSON channels.
pub const JSON_MESSAGE_ENCODING: &str = "json";
/// The library string in the MCAP header: fixed per crate version, so output is reproducible.
pub const LIBRARY: &str = concat!("rotorfdi-flightlog/", env!("CARGO_PKG_VERSION"));
/// Default topic prefix, as PX4's uXRCE-DDS bridge publishes.
pub const DEFAULT_TOPIC_PREFIX: &str = "/fmu/out";
/// Default uncompressed chunk size target (1 MiB, the `mcap` crate's default).
pub const DEFAULT_CHUNK_SIZE: u64 = 1024 * 1024;

const NANOS_PER_MICRO: u64 = 1000;

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    /// Zstandard (best ratio; what rosbag2 uses by default for MCAP).
    #[default]
    Zstd,
    /// LZ4 (faster to write).
    Lz4,
    /// Uncompressed chunks.
    None,
}

/// How a [`LogWriter`] lays out its file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WriterOptions {
    /// Chunk compression (ignored when `chunk_size` is `None`).
    pub compression: Compression,
    /// Target uncompressed chunk size in bytes; `None` writes messages straight into the data
    /// section without chunks (no index, no compression).
    pub chunk_size: Option<u64>,
    /// Prefix of PX4 topic names, e.g. `/fmu/out` gives `/fmu/out/vehicle_attitude`.
    pub topic_prefix: String,
}

impl Default for WriterOptions {
    fn default() -> Self {
        Self {
            compression: Compression::default(),
            chunk_size: Some(DEFAULT_CHUNK_SIZE),
            topic_prefix: DEFAULT_TOPIC_PREFIX.to_owned(),
        }
    }
}

/// A registered channel: its id and next sequence number.
#[derive(Debug)]
struct ChannelSlot {
    id: u16,
    topic: String,
    next_sequence: u32,
}

#[derive(Debug)]
struct JsonSlot {
    schema_name: String,
    schema_text: String,
    channel: ChannelSlot,
}

/// Writes PX4 messages (CDR, newest layouts) and JSON records into an MCAP file.
///
/// Channels are registered lazily on first use, so the schema and channel ids follow the order
/// of the first calls; identical call sequences therefore give byte-identical files.
pub struct LogWriter<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    topic_prefix: String,
    px4: BTreeMap<Px4Message, ChannelSlot>,
    json: BTreeMap<String, JsonSlot>,
}

impl<W: Write + Seek> LogWriter<W> {
    /// Starts an MCAP file on `w` (writes the header immediately).
    pub fn new(w: W, options: WriterOptions) -> Result<Self, LogError> {
        let compression = match options.compression {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        };
        let mcap_options = mcap::WriteOptions::new()
            .profile(ROS2_PROFILE)
            .library(LIBRARY)
            .compression(compression)
            .use_chunks(options.chunk_size.is_some())
            .chunk_size(options.chunk_size)
            // Multi-threaded zstd frames differ from single-threaded ones, and the default
            // thread count is the machine's core count: pin it so files do not depend on the host.
            .compression_threads(0);
        let mcap = mcap_options.create(w).map_err(LogError::Create)?;
        Ok(Self {
            mcap,
            topic_prefix: options.topic_prefix.trim_end_matches('/').to_owned(),
            px4: BTreeMap::new(),
            json: BTreeMap::new(),
        })
    }

    /// The full topic name a PX4 message type is written to.
    pub fn topic_for(&self, message: Px4Message) -> String {
        format!("{}/{}", self.topic_prefix, message.topic_suffix())
    }

    /// Writes a `VehicleAttitude` to `<prefix>/vehicle_attitude`.
    pub fn attitude(&mut self, m: &VehicleAttitude) -> Result<(), LogError> {
        self.write_px4(Px4Message::Attitude, m.timestamp, m)
    }

    /// Writes a `VehicleAttitudeSetpoint` (newest layout) to
    /// `<prefix>/vehicle_attitude_setpoint_v1`.
    pub fn attitude_setpoint(&mut self, m: &VehicleAttitudeSetpoint) -> Result<(), LogError> {
        self.write_px4(Px4Message::AttitudeSetpoint, m.timestamp, m)
    }

    /// Writes a `VehicleAngularVelocity` to `<prefix>/vehicle_angular_velocity`.
    pub fn angular_velocity(&mut self, m: &VehicleAngularVelocity) -> Result<(), LogError> {
        self.write_px4(Px4Message::AngularVelocity, m.timestamp, m)
    }

    /// Writes a `VehicleRatesSetpoint` to `<prefix>/vehicle_rates_setpoint`.
    pub fn rates_setpoint(&mut self, m: &VehicleRatesSetpoint) -> Result<(), LogError> {
        self.write_px4(Px4Message::RatesSetpoint, m.timestamp, m)
    }

    /// Writes an `ActuatorMotors` to `<prefix>/actuator_motors`.
    pub fn actuator_motors(&mut self, m: &ActuatorMotors) -> Result<(), LogError> {
        self.write_px4(Px4Message::ActuatorMotors, m.timestamp, m)
    }

    /// Writes an `ActuatorOutputs` to `<prefix>/actuator_outputs`.
    pub fn actuator_outputs(&mut self, m: &ActuatorOutputs) -> Result<(), LogError> {
        self.write_px4(Px4Message::ActuatorOutputs, m.timestamp, m)
    }

    /// Writes a `VehicleTorqueSetpoint` to `<prefix>/vehicle_torque_setpoint`.
    pub fn torque_setpoint(&mut self, m: &VehicleTorqueSetpoint) -> Result<(), LogError> {
        self.write_px4(Px4Message::TorqueSetpoint, m.timestamp, m)
    }

    /// Writes a `VehicleThrustSetpoint` to `<prefix>/vehicle_thrust_setpoint`.
    pub fn thrust_setpoint(&mut self, m: &VehicleThrustSetpoint) -> Result<(), LogError> {
        self.write_px4(Px4Message::ThrustSetpoint, m.timestamp, m)
    }

    /// Writes a JSON value to `topic` (e.g. `/rotorfdi/ground_truth`) at `time_us`.
    ///
    /// The first call for a topic registers its `jsonschema` schema; later calls must pass the
    /// same `schema_name` and `json_schema`, otherwise [`LogError::JsonSchemaConflict`].
    pub fn json(
        &mut self,
        topic: &str,
        schema_name: &str,
        json_schema: &str,
        time_us: u64,
        value: &serde_json::Value,
    ) -> Result<(), LogError> {
        let log_time = to_nanos(topic, time_us)?;
        let data = serde_json::to_vec(value).map_err(|source| LogError::JsonEncode {
            topic: topic.to_owned(),
            source,
        })?;
        let slot = match self.json.get_mut(topic) {
            Some(slot) => {
                if slot.schema_name != schema_name || slot.schema_text != json_schema {
                    return Err(LogError::JsonSchemaConflict {
                        topic: topic.to_owned(),
                        registered: slot.schema_name.clone(),
                        requested: schema_name.to_owned(),
                    });
                }
                slot
            }
            None => {
                let channel = register(
                    &mut self.mcap,
                    topic,
                    schema_name,
                    JSON_SCHEMA_ENCODING,
                    json_schema,
                    JSON_MESSAGE_ENCODING,
                )?;
                self.json.entry(topic.to_owned()).or_insert(JsonSlot {
                    schema_name: schema_name.to_owned(),
                    schema_text: json_schema.to_owned(),
                    channel,
                })
            }
        };
        write_message(&mut self.mcap, &mut slot.channel, log_time, &data)
    }

    /// Closes the open chunk and flushes the underlying writer, so everything written so far
    /// is on disk in complete records: a file whose writer is killed after this reads back to
    /// here without its summary (readers fall back to a linear scan).
    pub fn flush(&mut self) -> Result<(), LogError> {
        self.mcap.flush().map_err(LogError::Finish)
    }

    /// Writes the summary section and footer and returns the underlying writer.
    pub fn finish(self) -> Result<W, LogError> {
        let mut mcap = self.mcap;
        mcap.finish().map_err(LogError::Finish)?;
        Ok(mcap.into_inner())
    }

    fn write_px4<T: Serialize>(
        &mut self,
        message: Px4Message,
        timestamp_us: u64,
        value: &T,
    ) -> Result<(), LogError> {
        let topic = self.topic_for(message);
        let log_time = to_nanos(&topic, timestamp_us)?;
        let data = codec::encode(value).map_err(|source| LogError::CdrEncode {
            topic: topic.clone(),
            source,
        })?;
        let slot = match self.px4.entry(message) {
            std::collections::btree_map::Entry::Occupied(entry) => entry.into_mut(),
            std::collections::btree_map::Entry::Vacant(entry) => entry.insert(register(
                &mut self.mcap,
                &topic,
                &message.schema_name(),
                ROS2MSG_SCHEMA_ENCODING,
                message.schema_text(),
                CDR_MESSAGE_ENCODING,
            )?),
        };
        write_message(&mut self.mcap, slot, log_time, &data)
    }
}

fn to_nanos(topic: &str, timestamp_us: u64) -> Result<u64, LogError> {
    timestamp_us
        .checked_mul(NANOS_PER_MICRO)
        .ok_or_else(|| LogError::TimestampOverflow {
            topic: topic.to_owned(),
            timestamp_us,
        })
}

fn register<W: Write + Seek>(
    mcap: &mut mcap::Writer<W>,
    topic: &str,
    schema_name: &str,
    schema_encoding: &str,
    schema_text: &str,
    message_encoding: &str,
) -> Result<ChannelSlot, LogError> {
    let write_error = |source| LogError::Write {
        topic: topic.to_owned(),
        source,
    };
    let schema_id = mcap
        .add_schema(schema_name, schema_encoding, schema_text.as_bytes())
        .map_err(write_error)?;
    let id = mcap
        .add_channel(schema_id, topic, message_encoding, &BTreeMap::new())
        .map_err(write_error)?;
    Ok(ChannelSlot {
        id,
        topic: topic.to_owned(),
        next_sequence: 0,
    })
}

fn write_message<W: Write + Seek>(
    mcap: &mut mcap::Writer<W>,
    slot: &mut ChannelSlot,
    log_time: u64,
    data: &[u8],
) -> Result<(), LogError> {
    let header = mcap::records::MessageHeader {
        channel_id: slot.id,
        sequence: slot.next_sequence,
        log_time,
        publish_time: log_time,
    };
    mcap.write_to_known_channel(&header, data)
        .map_err(|source| LogError::Write {
            topic: slot.topic.clone(),
            source,
        })?;
    slot.next_sequence = slot.next_sequence.wrapping_add(1);
    Ok(())
}
