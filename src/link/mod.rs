//! The live link: MAVLink in, fault flags out, as a sans-I/O core inside a thin tokio shell.
//!
//! # Why sans-I/O
//!
//! The daemon's behaviour that matters (which vehicle it listens to, when a stream counts as
//! stale, what a reboot looks like, when the mask goes out) is timing logic. Tested through
//! sockets and sleeps it would be slow and flaky; so [`DaemonCore`] never reads a clock or
//! touches a socket. It takes bytes and a wall-clock instant (seconds, injected by the caller)
//! and leaves frames to send and [`DaemonEvent`]s in its [`Outbox`]; [`DaemonCore::tick`]
//! runs the timers. Tests drive it with a fake clock and forged frames, thousands of simulated
//! seconds in milliseconds. [`run_daemon`] is the only place with tokio in it: a [`Link`]
//! (UDP in/out, TCP with reconnect, serial on a blocking thread) feeding channels, a 20 ms
//! ticker and a shutdown future. [`SimVehicle`] and [`run_vehicle`] are the same split for
//! the simulator acting as a PX4 vehicle.
//!
//! # Two clocks
//!
//! The detector runs on the *vehicle* clock (`time_boot_ms`), exactly as in replay and
//! evaluation, so a recording made with `--record` replays to the same decisions. Link health
//! is judged on the *wall* clock: a stream that stopped arriving is stale after 200 ms of
//! wall time whatever its timestamps claim, and rates are arrivals per wall second. The two
//! meet only in a reboot, recognised by `time_boot_ms` going back by seconds.
//!
//! # Choosing the vehicle, and trusting nothing else
//!
//! The first heartbeat from an autopilot (not `MAV_AUTOPILOT_INVALID`, not a ground station
//! or onboard computer), or the one with `--system-id`, chooses the vehicle: its system and
//! component id. Telemetry from anything else is counted and dropped, so a second vehicle on
//! the same router, a gimbal reporting its own attitude or a replayed log on the network can
//! never feed the detector. Of `ATTITUDE` and `ATTITUDE_QUATERNION` the first one seen is used
//! from then on; mixing two estimators' timestamps in one stream would look like jitter.
//! Commands addressed to us from other systems are ignored; the vehicle's own components get
//! `MAV_RESULT_UNSUPPORTED` (nothing is commandable yet), at most one answer per 0.1 s so a
//! flood of commands cannot turn the daemon into an amplifier.
//!
//! An id in a header is not an identity, though: without a key, whoever spoofs the vehicle's
//! ids is the vehicle. [`DaemonCore::with_signing`] requires MAVLink 2 signing; the signature
//! is checked by the parser (bytes and key only) and the spec's timestamp rules against replay
//! by the core, on the injected clock like everything else (the caller ties it to Unix time
//! once with [`DaemonCore::set_unix_time`]), before a frame reaches the dispatch above. Every
//! queue is bounded and every drop is counted: the transport's queues, the rate meters, the
//! signing stream table, the list of unanswered requests.
//!
//! # Asking for the data it needs
//!
//! PX4's normal MAVLink mode streams `ATTITUDE` at 15 Hz and `ATTITUDE_TARGET` at 2 Hz; the
//! models need their grid rate (50 Hz). On choosing the vehicle, on every reconnect and after a
//! reboot the daemon sends `MAV_CMD_SET_MESSAGE_INTERVAL` for both, reports the `COMMAND_ACK`,
//! measures the rates over a sliding window and, while they stay below 80 % of the grid rate,
//! says so (`rate_low`) and asks again every 5 s.
//!
//! # Staleness, reboots and the latch
//!
//! A stale stream restarts the residual windows (nothing is ever decided on a window spanning
//! an outage) and `resumed` is reported when both streams flow again. A latched decision
//! survives an outage: a telemetry gap does not repair a motor, and withdrawing the mask would
//! make the allocator use a dead rotor again. A reboot clears everything, flags included: the
//! autopilot has forgotten its reallocation and a new flight starts.
//!
//! # Outputs
//!
//! On a decision: a `STATUSTEXT` with severity `MAV_SEVERITY_CRITICAL` ("FDI: motor 8 failed
//! (region 4)"), which ground stations display and speak; and the mask as `NAMED_VALUE_INT`
//! `FDI_MASK` (bit i-1 = motor i, stamped with the vehicle clock), immediately on every change
//! and at 1 Hz otherwise, so a fault manager on the vehicle can tell "healthy" from "daemon
//! gone". Frames are MAVLink 2 unless the vehicle speaks MAVLink 1.
//!
//! # Parsing
//!
//! [`FrameParser`] does its own framing with the mavlink crate's CRC and decoders, so that
//! losses are counted by cause ([`ParseCounters`]) instead of being skipped silently; see
//! its module for the resynchronisation rule.
mod address;
mod core;
mod events;
mod frame;
mod health;
pub mod protocol;
mod signing;

pub use address::{Address, AddressError};
pub use core::{
    AttitudeSource, DEFAULT_COMPONENT_ID, DaemonConfig, DaemonCore, DaemonError, Outbox,
    SIGNING_LINK_ID, VehicleId, VehicleInput,
};
pub use events::{DaemonCounters, DaemonEvent};
pub use frame::{
    FrameEncoder, FrameParser, MAX_FRAME_LEN, ParseCounters, ParsedFrame, encode_frame,
};
pub use signing::{
    FrameSignature, MAVLINK_EPOCH_UNIX_S, MAX_SIGNING_STREAMS, NEW_STREAM_TOLERANCE,
    SIGNING_KEY_LEN, SigningCounters, SigningKey, SigningKeyError, encode_signed_frame,
    signature_timestamp,
};
mod vehicle;
mod vehicle_events;
mod vehicle_params;
pub use vehicle::{
    DEFAULT_ACTUATOR_OUTPUT_HZ, DEFAULT_ATTITUDE_HZ, DEFAULT_ATTITUDE_TARGET_HZ, FAILURE_TYPE_OFF,
    FAILURE_TYPE_OK, FAILURE_UNIT_SYSTEM_MOTOR, INTERNAL_PUBLISH_RATE_HZ, SimVehicle, VehicleError,
    VehicleEvent, VehicleOutbox, publish_at_internal_rate,
};
mod record;
mod runtime;
mod transport;
pub use record::{DECISIONS_TOPIC, RECORD_FLUSH_INTERVAL_US, Recorder};
pub use runtime::{Pace, run_daemon, run_vehicle};
pub use transport::{Inbound, Link, LinkError};
