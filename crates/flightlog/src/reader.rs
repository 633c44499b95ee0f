//! MCAP reader: picks PX4 channels by schema, verifies their layout, decodes CDR.

use std::collections::BTreeMap;

use mcap::sans_io::{LinearReaderOptions, MessageReadEvent, MessageReader};

use crate::codec::{self, DecodeError};
use crate::error::LogError;
use crate::guard;
use crate::msgs::{
    ACTUATOR_OUTPUTS_NARROW_SCHEMA, ActuatorMotors, ActuatorOutputs, ActuatorOutputsNarrow,
    AttitudeSetpoint, Px4Message, SetpointLayout, VehicleAngularVelocity, VehicleAttitude,
    VehicleAttitudeSetpoint, VehicleAttitudeSetpointUnversioned, VehicleAttitudeSetpointV0,
    VehicleRatesSetpoint, VehicleThrustSetpoint, VehicleTorqueSetpoint,
};
use crate::schema::MsgDefinition;
use crate::writer::{CDR_MESSAGE_ENCODING, JSON_MESSAGE_ENCODING, ROS2MSG_SCHEMA_ENCODING};

const NANOS_PER_MICRO: u64 = 1000;

/// The smallest record length limit the reader applies; the actual limit is the larger of this
/// and the file size. A record longer than both can only come from a damaged length field (or a
/// single message of more than 64 MiB that compresses below the file size, which flight logs do
/// not contain).
pub const RECORD_LENGTH_LIMIT_FLOOR: usize = 64 * 1024 * 1024;

/// One channel of the file, as the reader saw it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// Topic name, e.g. `/fmu/out/vehicle_attitude`.
    pub topic: String,
    /// Schema name, e.g. `px4_msgs/msg/VehicleAttitude`; empty when the channel has no schema.
    pub schema_name: String,
    /// Message encoding, e.g. `cdr` or `json`.
    pub message_encoding: String,
    /// Messages on this channel.
    pub message_count: u64,
    /// Messages on this channel that failed to decode (only counted for decoded channels).
    pub skipped: u64,
    /// Whether this channel's messages went into [`Px4Log`].
    pub used: bool,
}

/// The PX4 topics of one log, decoded. Each vector is sorted by its `timestamp` field (µs),
/// stably, so equal timestamps keep file order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Px4Log {
    /// `VehicleAttitude`.
    pub attitude: Vec<VehicleAttitude>,
    /// `VehicleAttitudeSetpoint`, normalised over the layouts.
    pub attitude_setpoint: Vec<AttitudeSetpoint>,
    /// `VehicleAngularVelocity`.
    pub angular_velocity: Vec<VehicleAngularVelocity>,
    /// `VehicleRatesSetpoint`.
    pub rates_setpoint: Vec<VehicleRatesSetpoint>,
    /// `ActuatorMotors`.
    pub actuator_motors: Vec<ActuatorMotors>,
    /// `ActuatorOutputs` (the `uint8 noutputs` revision is widened to `u32`).
    pub actuator_outputs: Vec<ActuatorOutputs>,
    /// `VehicleTorqueSetpoint`.
    pub torque_setpoint: Vec<VehicleTorqueSetpoint>,
    /// `VehicleThrustSetpoint`.
    pub thrust_setpoint: Vec<VehicleThrustSetpoint>,
    /// Every message of every `json` channel: (topic, log time µs, value), sorted by time.
    pub json: Vec<(String, u64, serde_json::Value)>,
    /// All channels, sorted by topic name.
    pub topics: Vec<TopicInfo>,
    /// The layout of the attitude-setpoint channel that was used, if any.
    pub setpoint_layout: Option<SetpointLayout>,
    /// Messages on used channels that failed to decode and were left out.
    pub skipped: u64,
    /// Human-readable notes: unrecognised layouts, duplicate channels, first decode failure
    /// per channel, an unreadable summary section.
    pub warnings: Vec<String>,
}

/// A layout the reader can decode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Decoder {
    Attitude,
    Setpoint(SetpointLayout),
    AngularVelocity,
    RatesSetpoint,
    ActuatorMotors,
    ActuatorOutputs,
    ActuatorOutputsNarrow,
    TorqueSetpoint,
    ThrustSetpoint,
}

impl Decoder {
    fn message(self) -> Px4Message {
        match self {
            Self::Attitude => Px4Message::Attitude,
            Self::Setpoint(_) => Px4Message::AttitudeSetpoint,
            Self::AngularVelocity => Px4Message::AngularVelocity,
            Self::RatesSetpoint => Px4Message::RatesSetpoint,
            Self::ActuatorMotors => Px4Message::ActuatorMotors,
            Self::ActuatorOutputs | Self::ActuatorOutputsNarrow => Px4Message::ActuatorOutputs,
            Self::TorqueSetpoint => Px4Message::TorqueSetpoint,
            Self::ThrustSetpoint => Px4Message::ThrustSetpoint,
        }
    }

    fn schema_text(self) -> &'static str {
        match self {
            Self::Setpoint(layout) => layout.schema_text(),
            Self::ActuatorOutputsNarrow => ACTUATOR_OUTPUTS_NARROW_SCHEMA,
            other => other.message().schema_text(),
        }
    }

    /// The layouts that may appear under a message type's schema name.
    fn candidates(message: Px4Message) -> Vec<Decoder> {
        match message {
            Px4Message::Attitude => vec![Self::Attitude],
            Px4Message::AttitudeSetpoint => SetpointLayout::ALL
                .into_iter()
                .map(Self::Setpoint)
                .collect(),
            Px4Message::AngularVelocity => vec![Self::AngularVelocity],
            Px4Message::RatesSetpoint => vec![Self::RatesSetpoint],
            Px4Message::ActuatorMotors => vec![Self::ActuatorMotors],
            Px4Message::ActuatorOutputs => {
                vec![Self::ActuatorOutputs, Self::ActuatorOutputsNarrow]
            }
            Px4Message::TorqueSetpoint => vec![Self::TorqueSetpoint],
            Px4Message::ThrustSetpoint => vec![Self::ThrustSetpoint],
        }
    }

    fn decode(self, payload: &[u8]) -> Result<Decoded, DecodeError> {
        Ok(match self {
            Self::Attitude => Decoded::Attitude(codec::decode(payload)?),
            Self::Setpoint(SetpointLayout::Unversioned) => Decoded::Setpoint(
                codec::decode::<VehicleAttitudeSetpointUnversioned>(payload)?.into(),
            ),
            Self::Setpoint(SetpointLayout::MessageVersion0) => {
                Decoded::Setpoint(codec::decode::<VehicleAttitudeSetpointV0>(payload)?.into())
            }
            Self::Setpoint(SetpointLayout::MessageVersion1) => {
                Decoded::Setpoint(codec::decode::<VehicleAttitudeSetpoint>(payload)?.into())
            }
            Self::AngularVelocity => Decoded::AngularVelocity(codec::decode(payload)?),
            Self::RatesSetpoint => Decoded::RatesSetpoint(codec::decode(payload)?),
            Self::ActuatorMotors => Decoded::ActuatorMotors(codec::decode(payload)?),
            Self::ActuatorOutputs => Decoded::ActuatorOutputs(codec::decode(payload)?),
            Self::ActuatorOutputsNarrow => {
                Decoded::ActuatorOutputs(codec::decode::<ActuatorOutputsNarrow>(payload)?.into())
            }
            Self::TorqueSetpoint => Decoded::TorqueSetpoint(codec::decode(payload)?),
            Self::ThrustSetpoint => Decoded::ThrustSetpoint(codec::decode(payload)?),
        })
    }
}

#[derive(Debug)]
enum Decoded {
    Attitude(VehicleAttitude),
    Setpoint(AttitudeSetpoint),
    AngularVelocity(VehicleAngularVelocity),
    RatesSetpoint(VehicleRatesSetpoint),
    ActuatorMotors(ActuatorMotors),
    ActuatorOutputs(ActuatorOutputs),
    TorqueSetpoint(VehicleTorqueSetpoint),
    ThrustSetpoint(VehicleThrustSetpoint),
}

#[derive(Debug)]
enum Role {
    Ignored,
    Px4 {
        decoder: Decoder,
        decoded: Vec<Decoded>,
    },
    Json {
        records: Vec<(u64, serde_json::Value)>,
    },
}

#[derive(Debug)]
struct ChannelState {
    info: TopicInfo,
    role: Role,
}

impl ChannelState {
    fn new(channel: &mcap::Channel<'_>, warnings: &mut Vec<String>) -> Self {
        let schema_name = channel
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        let info = TopicInfo {
            topic: channel.topic.clone(),
            schema_name,
            message_encoding: channel.message_encoding.clone(),
            message_count: 0,
            skipped: 0,
            used: false,
        };
        let role = match classify(channel) {
            Ok(role) => role,
            Err(reason) => {
                warnings.push(format!("topic `{}`: {reason}; not used", channel.topic));
                Role::Ignored
            }
        };
        Self { info, role }
    }

    fn ingest(&mut self, log_time_ns: u64, payload: &[u8], warnings: &mut Vec<String>) {
        let index = self.info.message_count;
        self.info.message_count += 1;
        let failure = match &mut self.role {
            Role::Ignored => None,
            Role::Px4 { decoder, decoded } => match decoder.decode(payload) {
                Ok(value) => {
                    decoded.push(value);
                    None
                }
                Err(e) => Some(error_chain(&e)),
            },
            Role::Json { records } => match serde_json::from_slice(payload) {
                Ok(value) => {
                    records.push((log_time_ns / NANOS_PER_MICRO, value));
                    None
                }
                Err(e) => Some(e.to_string()),
            },
        };
        if let Some(reason) = failure {
            if self.info.skipped == 0 {
                warnings.push(format!(
                    "topic `{}` message #{index}: {reason}; skipped (further failures on this \
                     topic are only counted)",
                    self.info.topic
                ));
            }
            self.info.skipped += 1;
        }
    }
}

/// Decides what to do with a channel, or says why a PX4-typed channel cannot be used.
fn classify(channel: &mcap::Channel<'_>) -> Result<Role, String> {
    if channel.message_encoding == JSON_MESSAGE_ENCODING {
        return Ok(Role::Json {
            records: Vec::new(),
        });
    }
    let Some(schema) = channel.schema.as_ref() else {
        return Ok(Role::Ignored);
    };
    let Some(message) = Px4Message::from_schema_name(&schema.name) else {
        return Ok(Role::Ignored);
    };
    if channel.message_encoding != CDR_MESSAGE_ENCODING {
        return Err(format!(
            "{} with message encoding `{}` (expected `{CDR_MESSAGE_ENCODING}`)",
            schema.name, channel.message_encoding
        ));
    }
    if schema.encoding != ROS2MSG_SCHEMA_ENCODING {
        return Err(format!(
            "{} with schema encoding `{}`: the layout can only be verified from \
             `{ROS2MSG_SCHEMA_ENCODING}` text",
            schema.name, schema.encoding
        ));
    }
    let text = std::str::from_utf8(&schema.data)
        .map_err(|e| format!("{} schema text is not UTF-8 ({e})", schema.name))?;
    let definition =
        MsgDefinition::parse(text).map_err(|e| format!("{} schema: {e}", schema.name))?;
    Decoder::candidates(message)
        .into_iter()
        .find(|decoder| {
            MsgDefinition::parse(decoder.schema_text())
                .is_ok_and(|known| known.same_layout(&definition))
        })
        .map(|decoder| Role::Px4 {
            decoder,
            decoded: Vec::new(),
        })
        .ok_or_else(|| {
            format!(
                "{} layout not recognised (fields: {})",
                schema.name,
                definition.field_summary()
            )
        })
}

fn error_chain(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(inner) = source {
        text.push_str(": ");
        text.push_str(&inner.to_string());
        source = inner.source();
    }
    text
}

/// Reads an MCAP file (zstd, lz4 or uncompressed chunks, or no chunks at all).
///
/// PX4 channels are recognised by schema name (`px4_msgs/msg/X` or `px4_msgs/X`), never by
/// topic, and only decoded when the schema text has exactly one of the known layouts. Where
/// several channels carry the same type, the one with the most messages is used (ties: the
/// lowest channel id). A file without any PX4 channel is not an error.
///
/// A cut file (no footer: a recording whose writer was killed, a partial copy) reads up to the
/// cut, with a `truncated` warning: what was written whole is never thrown away.
///
/// Errors: [`LogError::NotMcap`] for input without the MCAP magic, [`LogError::Read`] for a
/// damaged container. Undecodable messages are counted, not fatal.
pub fn read_mcap(bytes: &[u8]) -> Result<Px4Log, LogError> {
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(LogError::NotMcap {
            checked: bytes.len().min(mcap::MAGIC.len()),
        });
    }
    let unfinished_chunk =
        guard::check_uncompressed_chunks(bytes).map_err(|bad| LogError::CorruptChunk {
            chunk_index: bad.chunk_index,
            reason: bad.reason,
        })?;
    let mut warnings = Vec::new();
    let mut channels: BTreeMap<u16, ChannelState> = BTreeMap::new();

    // The summary lists channels that have no messages; a file without one is still fine.
    match mcap::Summary::read(bytes) {
        Ok(Some(summary)) => {
            let mut listed: Vec<_> = summary.channels.values().collect();
            listed.sort_by_key(|c| c.id);
            for channel in listed {
                channels.insert(channel.id, ChannelState::new(channel, &mut warnings));
            }
        }
        Ok(None) => {}
        Err(e) => warnings.push(format!(
            "summary section unreadable ({}); channels without messages may be missing",
            error_chain(&e)
        )),
    }

    // `mcap::MessageStream` sets no record length limit, so one corrupt length field inside a
    // compressed chunk makes it allocate whatever that field says and abort the process (seen
    // with mcap 0.26). The sans-io reader with a limit has the same semantics and fails cleanly.
    let limit = bytes.len().max(RECORD_LENGTH_LIMIT_FLOOR);
    let mut reader = MessageReader::new_with_options(
        LinearReaderOptions::default().with_record_length_limit(limit),
    );
    // A recording whose writer was killed ends in the chunk it was filling; everything before
    // that chunk is whole and is read, the rest is reported, not fatal.
    let whole = match unfinished_chunk {
        Some(at) => {
            warnings.push(format!(
                "the file ends in an unfinished chunk at offset {at} (its writer stopped without \
                 closing it): the last {} bytes are not read",
                bytes.len() - at
            ));
            &bytes[..at]
        }
        None => bytes,
    };
    let mut unread = whole;
    let mut messages_read = 0_u64;
    while let Some(event) = reader.next_event() {
        let event = match event {
            Ok(event) => event,
            // Out of whole records where the unfinished chunk begins: that is the end.
            Err(_) if unread.is_empty() && whole.len() < bytes.len() => break,
            // The input ran out inside a record or before the footer, after messages: a cut
            // file (a writer killed between chunks, a copy that stopped). Everything whole
            // before the cut is read; a chunk the cut went through is lost, and the warning
            // says so.
            // Before any message there is nothing to keep, and garbage after the magic looks
            // the same: that stays an error.
            Err(mcap::McapError::UnexpectedEof) if unread.is_empty() && messages_read > 0 => {
                warnings.push(format!(
                    "truncated: the file ends at offset {} without its footer (a recording \
                     whose writer stopped, or a partial copy); {messages_read} messages read, a \
                     chunk cut short is lost",
                    whole.len()
                ));
                break;
            }
            Err(source) => {
                return Err(LogError::Read {
                    messages_read,
                    input_offset: (whole.len() - unread.len()) as u64,
                    source,
                });
            }
        };
        match event {
            MessageReadEvent::ReadRequest(wanted) => {
                let (now, later) = unread.split_at(wanted.min(unread.len()));
                reader.insert(now.len()).copy_from_slice(now);
                reader.notify_read(now.len());
                unread = later;
            }
            MessageReadEvent::Message(message) => {
                messages_read += 1;
                let state = channels
                    .entry(message.channel.id)
                    .or_insert_with(|| ChannelState::new(&message.channel, &mut warnings));
                state.ingest(message.log_time, &message.data, &mut warnings);
            }
        }
    }

    Ok(assemble(channels, warnings))
}

/// Picks one channel per PX4 type, moves its messages into the log, and lists all topics.
fn assemble(mut channels: BTreeMap<u16, ChannelState>, mut warnings: Vec<String>) -> Px4Log {
    let mut log = Px4Log::default();
    for message in Px4Message::ALL {
        let mut best: Option<(u16, u64)> = None;
        let mut candidates = 0_usize;
        for (&id, state) in &channels {
            if let Role::Px4 { decoder, .. } = state.role
                && decoder.message() == message
            {
                candidates += 1;
                if best.is_none_or(|(_, count)| state.info.message_count > count) {
                    best = Some((id, state.info.message_count));
                }
            }
        }
        let Some((id, count)) = best else { continue };
        let Some(state) = channels.get_mut(&id) else {
            continue;
        };
        if candidates > 1 {
            warnings.push(format!(
                "{candidates} channels carry {}; using `{}` ({count} messages)",
                message.type_name(),
                state.info.topic
            ));
        }
        state.info.used = true;
        log.skipped += state.info.skipped;
        let Role::Px4 { decoder, decoded } = &mut state.role else {
            continue;
        };
        if let Decoder::Setpoint(layout) = *decoder {
            log.setpoint_layout = Some(layout);
        }
        for value in decoded.drain(..) {
            match value {
                Decoded::Attitude(m) => log.attitude.push(m),
                Decoded::Setpoint(m) => log.attitude_setpoint.push(m),
                Decoded::AngularVelocity(m) => log.angular_velocity.push(m),
                Decoded::RatesSetpoint(m) => log.rates_setpoint.push(m),
                Decoded::ActuatorMotors(m) => log.actuator_motors.push(m),
                Decoded::ActuatorOutputs(m) => log.actuator_outputs.push(m),
                Decoded::TorqueSetpoint(m) => log.torque_setpoint.push(m),
                Decoded::ThrustSetpoint(m) => log.thrust_setpoint.push(m),
            }
        }
    }

    for state in channels.values_mut() {
        if let Role::Json { records } = &mut state.role {
            state.info.used = true;
            log.skipped += state.info.skipped;
            let topic = &state.info.topic;
            log.json.extend(
                records
                    .drain(..)
                    .map(|(time_us, value)| (topic.clone(), time_us, value)),
            );
        }
    }

    log.attitude.sort_by_key(|m| m.timestamp);
    log.attitude_setpoint.sort_by_key(|m| m.timestamp);
    log.angular_velocity.sort_by_key(|m| m.timestamp);
    log.rates_setpoint.sort_by_key(|m| m.timestamp);
    log.actuator_motors.sort_by_key(|m| m.timestamp);
    log.actuator_outputs.sort_by_key(|m| m.timestamp);
    log.torque_setpoint.sort_by_key(|m| m.timestamp);
    log.thrust_setpoint.sort_by_key(|m| m.timestamp);
    log.json.sort_by_key(|(_, time_us, _)| *time_us);

    log.topics = channels.into_values().map(|state| state.info).collect();
    log.topics.sort_by(|a, b| a.topic.cmp(&b.topic));
    log.warnings = warnings;
    log
}
