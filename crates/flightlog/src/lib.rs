//! Flight-log formats shared by the rotorfdi simulator (writer) and replay tool (reader).
//!
//! The simulator writes MCAP ([`LogWriter`]) or PX4 ULog ([`UlogWriter`], the topics and
//! layouts a PX4 SITL run logs); the replay tool reads MCAP ([`read_mcap`]), PX4
//! ULog ([`read_ulog`]), MAVLink telemetry logs ([`read_tlog`]) and ArduPilot DataFlash logs
//! ([`read_dataflash`]). [`read_flight`] tells them apart by their leading bytes
//! ([`detect_format`]) and returns one shape for all four, [`FlightData`]: see "One shape for
//! every format" below.
//!
//! # Why PX4's ROS 2 messages in MCAP
//!
//! The detector must run unchanged on simulated flights and on logs from real PX4 vehicles.
//! Real vehicles reach ROS 2 through PX4's uXRCE-DDS bridge, and `ros2 bag record /fmu/out/*`
//! stores those topics as CDR-encoded `px4_msgs` in MCAP. If the simulator writes *the same*
//! thing, one reader serves both, and every sim log is also a file Foxglove Studio opens
//! natively (profile `ros2`, schema encoding `ros2msg`, message encoding `cdr`). Inventing a
//! private format would have meant two readers and no off-the-shelf viewer.
//!
//! Ground truth the vehicle cannot know (injected faults, true motor efficiencies) goes on a
//! separate JSON channel (message encoding `json`, schema encoding `jsonschema`): it is
//! self-describing, Foxglove plots it, and it keeps truth strictly apart from the PX4 topics
//! the detector is allowed to see.
//!
//! # Layouts are data, not topic names
//!
//! CDR has no field names or tags: the struct order *is* the wire format, and a payload decoded
//! with the wrong layout usually decodes "successfully" into nonsense. PX4 changed
//! `VehicleAttitudeSetpoint` twice (v1.14/v1.15 with Euler angles, v1.16 `MESSAGE_VERSION = 0`
//! without them, `main` `MESSAGE_VERSION = 1` without the flags), and topic names are not a
//! reliable guide (namespaces such as `/px4_1/`, `_v1` suffixes, renamed recordings). So the
//! reader recognises a channel by its schema *name* and then checks the schema *text*: it
//! parses the `ros2msg` field list ([`schema`]) and decodes only if it equals one of the
//! layouts in [`msgs`] exactly. Anything else is listed in [`Px4Log::topics`] with a warning and
//! left alone. The same mechanism absorbs the `ActuatorOutputs.noutputs` type change.
//!
//! # Robustness over strictness
//!
//! A single corrupt message should not cost a whole flight: messages that fail to decode are
//! counted ([`Px4Log::skipped`], [`TopicInfo::skipped`]) and skipped, with the first failure per
//! topic described in [`Px4Log::warnings`]. A damaged *container* (bad magic, a chunk whose
//! records do not fit it) is an error, because then we cannot know what is missing. A file
//! that is merely *cut* (no footer: a recording whose writer was killed, a partial copy)
//! reads up to the cut with a `truncated` warning, because everything before it is whole;
//! the chunk a writer was filling when it died (its length still the placeholder) ends the
//! file the same way. Nothing here panics on input,
//! which took two workarounds for mcap 0.26: its `MessageStream` sets no record length limit
//! (a corrupt length inside a compressed chunk aborts the process on allocation), so the
//! reader drives the sans-io `MessageReader` with a limit instead; and it trusts the lengths
//! of records inside uncompressed chunks (overflow panic), so `guard` checks their framing
//! first. `tests/robustness.rs` truncates files at every byte and corrupts them at random.
//! A file with no PX4 topics is a valid, empty log; deciding that "no attitude" is fatal is the
//! caller's business.
//!
//! # Determinism
//!
//! Sim logs are test fixtures and experiment artefacts, so the same calls must yield the same
//! bytes: no wall clock is read (MCAP log and publish time are the message's own `timestamp`
//! in µs × 1000), the library string is fixed per crate version, channels are registered
//! lazily in call order, and zstd runs single-threaded (multi-threaded zstd frames depend on
//! the host's core count).
//!
//! # One shape for every format
//!
//! The detector needs attitude and attitude setpoint on the vehicle clock, nothing more, and it
//! should not care where a flight came from. [`FlightData`] is that common denominator: records
//! carry what the source carries (`Option` fields, no conversions that would hide a convention
//! choice), the `*_source` strings say which topic or message they came from, and
//! [`FlightData::missing`] turns "this log cannot be used" into a sentence listing what the file
//! does have. Fault ground truth recorded in a log ([`FaultMarker`]: RflyMAD's `rfly_ctrl_lxl`
//! topic, our simulator's fault-event channel) rides along so that replays can be scored.
//!
//! The readers share the crate's robustness rule: a damaged container header is an error, but
//! damage inside a log costs only the records it covers, counted in `skipped` and described in
//! `warnings`. The ULog parser is our own (`ulog` explains why the two ULog crates on crates.io
//! were not used); tlog frames are checked and decoded by the `mavlink` crate (`common`
//! dialect), with record framing done here because a tlog pairs every frame with a timestamp
//! that the crate's stream reader would lose on resynchronisation.
//!
//! # ArduPilot DataFlash
//!
//! A `.BIN` log is self-describing: `FMT` records give each message type its id, length, name,
//! field labels and format characters, and every record is `A3 95`, the type id and a packed
//! payload, with no length or checksum of its own. The reader (`dataflash`) is ours because
//! the registry's `ardupilot-binlog` 0.2, which reads the shared logs correctly, panics on a
//! definition shorter than its header and keeps no offsets or skip counts. It frames records
//! by the definitions and believes a record only when the next one starts right after it, so
//! damage costs the records it covers and a definition found in garbage cannot displace a
//! good one. ArduPilot logs Euler angles in degrees (`ATT`, the same ZYX, FRD-in-NED
//! convention as [`AttitudeRecord::euler`]) and gyro rates in deg/s (`RATE`); they become
//! radians, with the `RATE` of the same logging pass attached. `RCOU` is the PWM output
//! stream, the airframe parameters (`FRAME_CLASS`, `FRAME_TYPE`, `SERVOn_FUNCTION`) and
//! `LOG_BITMASK` are kept in [`DataFlashStats`], and an output reassigned away from a motor in
//! flight (how ArduPilot SITL fails a motor) is a [`FaultMarker`]. One policy lives here rather
//! than in the caller: ArduCopter logs `ATT` at 10 Hz unless `LOG_BITMASK` bit 0 is set, far
//! too slow for the 50 Hz detector, so [`read_flight`] refuses such a log with
//! [`LogError::DataFlashAttitudeTooSlow`], which names the measured rate and the bit to set;
//! a replay that silently produced no residual steps would look like a healthy flight.
//!
//! # CDR
//!
//! [`codec`] wraps the `cdr` crate, which was checked to follow ROS 2's rules: encapsulation
//! header `00 01 00 00` and alignment counted from the byte after it (see `tests/cdr_layout.rs`
//! for hand-computed byte sequences).
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod codec;
mod dataflash;
mod error;
mod flight;
mod guard;
pub mod mavlink_header;
pub mod msgs;
mod params_file;
mod reader;
pub mod schema;
mod tlog;
mod ulog;
mod writer;

pub use dataflash::{
    AutopilotError, DATAFLASH_MIN_ATTITUDE_HZ, DataFlashStats, KEPT_PARAMETERS,
    LOG_BITMASK_ATTITUDE_FAST, ParameterChange, check_attitude_rate, read_dataflash,
};
pub use error::LogError;
pub use flight::from_mcap::FAULT_EVENTS_TOPIC;
pub use flight::{
    AttitudeRecord, ControlSetpointRecord, FaultMarker, FlightData, LogDetails, LogFormat,
    OutputRecord, OutputStream, OutputUnit, RATE_MAX_AGE_US, SetpointRecord, ULOG_MAGIC,
    detect_format, read_flight, thrust_norm,
};
pub use msgs::{
    ACTUATOR_MOTORS_NUM_CONTROLS, ACTUATOR_MOTORS_SCHEMA, ACTUATOR_OUTPUTS_NUM_OUTPUTS,
    ACTUATOR_OUTPUTS_SCHEMA, ActuatorMotors, ActuatorOutputs, AttitudeSetpoint, Px4Message,
    SetpointLayout, VEHICLE_ANGULAR_VELOCITY_SCHEMA, VEHICLE_ATTITUDE_SCHEMA,
    VEHICLE_ATTITUDE_SETPOINT_SCHEMA, VEHICLE_ATTITUDE_SETPOINT_UNVERSIONED_SCHEMA,
    VEHICLE_ATTITUDE_SETPOINT_V0_SCHEMA, VEHICLE_RATES_SETPOINT_SCHEMA,
    VEHICLE_THRUST_SETPOINT_SCHEMA, VEHICLE_TORQUE_SETPOINT_SCHEMA, VehicleAngularVelocity,
    VehicleAttitude, VehicleAttitudeSetpoint, VehicleAttitudeSetpointUnversioned,
    VehicleAttitudeSetpointV0, VehicleRatesSetpoint, VehicleThrustSetpoint, VehicleTorqueSetpoint,
};
pub use params_file::{ParameterFile, ParameterFileError, parse_parameter_file};
pub use reader::{Px4Log, RECORD_LENGTH_LIMIT_FLOOR, TopicInfo, read_mcap};
pub use tlog::decode_param_value;
pub use tlog::{ServoPortWidth, TlogStats, place_servo_outputs, read_tlog, unwrap_wrapped_us};
pub use ulog::{LOG_LEVEL_CRITICAL, LOG_LEVEL_INFO, UlogStats, UlogWriter, read_ulog};
pub use writer::{
    CDR_MESSAGE_ENCODING, Compression, DEFAULT_CHUNK_SIZE, DEFAULT_TOPIC_PREFIX,
    JSON_MESSAGE_ENCODING, JSON_SCHEMA_ENCODING, LIBRARY, LogWriter, ROS2_PROFILE,
    ROS2MSG_SCHEMA_ENCODING, WriterOptions,
};
