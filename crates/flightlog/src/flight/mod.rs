//! One flight, whatever the file: attitude, attitude setpoint and fault markers on the vehicle
//! clock, plus what the reader saw on the way.
//!
//! Each format reader fills a [`FlightData`] with what its source *carries* and nothing it would
//! have to derive: a tlog `ATTITUDE` gives Euler angles and rates but no quaternion, ULog gives
//! quaternions, and so on. Conversions (and their conventions) belong to the caller, which
//! already has the attitude math; doing them here would mean two places that must agree.

pub(crate) mod from_mcap;

use std::collections::BTreeMap;
use std::fmt;

use crate::dataflash::{self, DataFlashStats};
use crate::error::LogError;
use crate::tlog::{self, TlogStats};
use crate::ulog::{self, UlogStats};

/// The container formats [`read_flight`] understands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LogFormat {
    /// MCAP with PX4 ROS 2 messages (rosbag2, or our simulator).
    Mcap,
    /// MAVLink telemetry log: 8-byte big-endian UNIX µs timestamp before every frame.
    Tlog,
    /// PX4 ULog.
    Ulog,
    /// ArduPilot DataFlash (`.BIN`): `A3 95` records framed by the log's own `FMT` records.
    DataFlash,
}

impl fmt::Display for LogFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Mcap => "MCAP",
            Self::Tlog => "MAVLink tlog",
            Self::Ulog => "ULog",
            Self::DataFlash => "ArduPilot DataFlash",
        })
    }
}

/// The 7 magic bytes every ULog file starts with (the 8th is the format version).
pub const ULOG_MAGIC: [u8; 7] = *b"ULog\x01\x12\x35";

/// Tells the format from the leading bytes: the MCAP and ULog magics; for ArduPilot DataFlash
/// a complete first `FMT` record (`A3 95 80`, then a definition with a printable name and a
/// length of at least the header); for tlogs the first few records (a plausible UNIX
/// timestamp, then a MAVLink 1 or 2 frame start, with the frame lengths leading exactly to the
/// next record). Anything else gives `None`.
pub fn detect_format(bytes: &[u8]) -> Option<LogFormat> {
    if bytes.starts_with(mcap::MAGIC) {
        Some(LogFormat::Mcap)
    } else if bytes.starts_with(&ULOG_MAGIC) {
        Some(LogFormat::Ulog)
    } else if dataflash::starts_with_fmt(bytes) {
        Some(LogFormat::DataFlash)
    } else if tlog::looks_like_tlog(bytes) {
        Some(LogFormat::Tlog)
    } else {
        None
    }
}

/// Detects the format and reads the file with the matching reader.
///
/// Errors: [`LogError::UnrecognisedFormat`] when [`detect_format`] gives `None`; otherwise
/// whatever the format's reader reports for a damaged container. A readable file without
/// attitude data is not an error: see [`FlightData::missing`]. A DataFlash log whose `ATT` is
/// too slow for the detector is: [`LogError::DataFlashAttitudeTooSlow`] (see
/// [`dataflash::check_attitude_rate`]), because its fix is known and lies with whoever
/// configures the vehicle's logging, not with the replay.
pub fn read_flight(bytes: &[u8]) -> Result<FlightData, LogError> {
    match detect_format(bytes) {
        Some(LogFormat::Mcap) => from_mcap::read(bytes),
        Some(LogFormat::Ulog) => ulog::read_ulog(bytes),
        Some(LogFormat::Tlog) => tlog::read_tlog(bytes),
        Some(LogFormat::DataFlash) => {
            let data = dataflash::read_dataflash(bytes)?;
            dataflash::check_attitude_rate(&data)?;
            Ok(data)
        }
        None => Err(LogError::UnrecognisedFormat {
            leading_bytes: bytes.iter().take(8).copied().collect(),
        }),
    }
}

/// One attitude estimate. Fields the source does not carry are `None`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeRecord {
    /// Vehicle clock (time since boot), µs.
    pub time_us: u64,
    /// Quaternion (w, x, y, z), body FRD to NED.
    pub q: Option<[f32; 4]>,
    /// Roll, pitch, yaw, rad.
    pub euler: Option<[f32; 3]>,
    /// Body rates p, q, r, rad/s.
    pub rates: Option<[f32; 3]>,
}

/// One attitude setpoint. Fields the source does not carry are `None`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetpointRecord {
    /// Vehicle clock (time since boot), µs.
    pub time_us: u64,
    /// Desired quaternion (w, x, y, z).
    pub q: Option<[f32; 4]>,
    /// Desired roll, pitch, yaw, rad; yaw is NaN where the source has none (tlog
    /// `NAV_CONTROLLER_OUTPUT`): substitute the measured yaw.
    pub euler: Option<[f32; 3]>,
    /// Collective thrust setpoint, 0..1 (magnitude of PX4's normalized `thrust_body`, or
    /// MAVLink `ATTITUDE_TARGET.thrust`); `None` where the source has none.
    pub thrust: Option<f32>,
}

/// Magnitude of a normalized body thrust vector, if finite.
pub fn thrust_norm(thrust_body: [f32; 3]) -> Option<f32> {
    let norm = thrust_body.iter().map(|t| t * t).sum::<f32>().sqrt();
    norm.is_finite().then_some(norm)
}

/// One control cycle's torque and thrust setpoints as PX4's rate controller publishes them for
/// its control allocator (`vehicle_torque_setpoint`, `vehicle_thrust_setpoint`): normalised,
/// body FRD, the thrust of a multicopter along −z. The allocation of these is the motor
/// commands; a caller with the airframe turns them into commands (`rotorfdi_sim::Px4Mix`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlSetpointRecord {
    /// Vehicle clock (time since boot), µs: the torque setpoint's `timestamp`.
    pub time_us: u64,
    /// Normalised torque about body x, y, z.
    pub torque: [f32; 3],
    /// Normalised thrust along body x, y, z.
    pub thrust: [f32; 3],
}

/// Pairs each torque setpoint `(time, xyz)` with the newest thrust setpoint at or before it
/// (PX4's rate controller publishes both in one cycle); torque setpoints before the first
/// thrust setpoint are left out. Both sorted by time.
pub(crate) fn pair_control_setpoints(
    torque: &[(u64, [f32; 3])],
    thrust: &[(u64, [f32; 3])],
) -> Vec<ControlSetpointRecord> {
    let mut next = 0;
    let mut latest = None;
    let mut out = Vec::with_capacity(torque.len());
    for &(time_us, torque) in torque {
        while let Some(&(_, xyz)) = thrust.get(next).filter(|(t, _)| *t <= time_us) {
            latest = Some(xyz);
            next += 1;
        }
        if let Some(thrust) = latest {
            out.push(ControlSetpointRecord {
                time_us,
                torque,
                thrust,
            });
        }
    }
    out.dedup_by_key(|r| r.time_us);
    out
}

/// What an output stream's values are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputUnit {
    /// Normalised 0–1 (PX4 `actuator_motors`; NaN for a motor that is off).
    Normalized,
    /// PWM pulse width, µs (`SERVO_OUTPUT_RAW`).
    Pwm,
    /// Either, told per value by its size: PX4's `actuator_outputs` and
    /// `ACTUATOR_OUTPUT_STATUS` carry PWM for PWM outputs and 0–1 elsewhere (our simulator).
    Detect,
}

/// One sample of an output stream: the value of every output channel, channel 1 first; NaN
/// where the source carries no value for a channel.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputRecord {
    /// Vehicle clock (time since boot), µs.
    pub time_us: u64,
    /// Per output channel.
    pub values: Vec<f32>,
}

/// The motor outputs as one source carries them, before any airframe mapping (which output
/// drives which rotor is the airframe's business, see `rotorfdi_sim::OutputMap`).
#[derive(Debug, Clone, PartialEq)]
pub struct OutputStream {
    /// Where they came from, e.g. `actuator_motors (control)`, `SERVO_OUTPUT_RAW`.
    pub source: String,
    /// What the values are.
    pub unit: OutputUnit,
    /// Sorted by time, one per timestamp.
    pub records: Vec<OutputRecord>,
}

/// A ground-truth fault instant recorded in the log itself.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultMarker {
    /// Vehicle clock, µs.
    pub time_us: u64,
    /// What happened, e.g. `rfly_ctrl_lxl mode 0→1: index 1000000000, controls[0..4] = [0, 1, 1, 1]`.
    pub description: String,
}

/// What the reader saw that is specific to one format.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum LogDetails {
    /// MCAP: everything is in the common fields.
    #[default]
    Mcap,
    /// MAVLink tlog framing statistics.
    Tlog(TlogStats),
    /// ULog parsing statistics.
    Ulog(UlogStats),
    /// DataFlash framing statistics, airframe parameters and autopilot reports.
    DataFlash(DataFlashStats),
}

/// A flight log reduced to what the detector needs, in one shape for every format.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightData {
    /// The container format.
    pub format: LogFormat,
    /// Attitude estimates, sorted by time, one per timestamp.
    pub attitude: Vec<AttitudeRecord>,
    /// Attitude setpoints, sorted by time, one per timestamp.
    pub setpoint: Vec<SetpointRecord>,
    /// Where `attitude` came from, e.g. `vehicle_attitude + vehicle_angular_velocity`, `ATTITUDE`.
    pub attitude_source: Option<String>,
    /// Where `setpoint` came from, e.g. `vehicle_attitude_setpoint (q_d)`, `ATTITUDE_TARGET (q)`.
    pub setpoint_source: Option<String>,
    /// Every topic or message present, as `name (count)`, sorted by name. ULog instances above
    /// 0 are `name[instance]`; tlog message ids the dialect does not know are `unknown id N`.
    pub available: Vec<String>,
    /// Ground-truth fault instants found in the log, sorted by time.
    pub fault_markers: Vec<FaultMarker>,
    /// Motor-output streams, best first (normalised motor commands before raw outputs).
    pub outputs: Vec<OutputStream>,
    /// ULog `vehicle_torque_setpoint` / MCAP `VehicleTorqueSetpoint`, each with the newest
    /// thrust setpoint at or before it, sorted by time, one per timestamp; empty where the log
    /// has none.
    pub control_setpoints: Vec<ControlSetpointRecord>,
    /// tlog: the system id taken as the vehicle.
    pub system_id: Option<u8>,
    /// tlog: the component id of the vehicle's autopilot.
    pub component_id: Option<u8>,
    /// The autopilot's parameters as the log starts: ULog `P` messages, tlog `PARAM_VALUE`
    /// from the vehicle, DataFlash `PARM` (the kept ones, see [`crate::KEPT_PARAMETERS`]).
    /// The first value of each; integers as `f64`. What the airframe checks read.
    pub parameters: BTreeMap<String, f64>,
    /// tlog: the vehicle's `HEARTBEAT.type` (`MAV_TYPE`, e.g. 2 quadrotor, 14 octorotor).
    pub vehicle_type: Option<u8>,
    /// Start of the log on the vehicle clock, µs: the ULog header timestamp; for MCAP and tlog
    /// the earliest attitude or setpoint time. `None` when there is none.
    pub log_start_us: Option<u64>,
    /// Span of the log, s: ULog last data timestamp minus header timestamp (as pyulog
    /// measures it), tlog last minus first record time, MCAP message time range.
    pub duration_s: f64,
    /// Records or messages that could not be used: corrupt, truncated, unknown or undecodable.
    pub skipped: u64,
    /// Valid messages deliberately left out: tlog frames from other senders than the vehicle.
    pub ignored: u64,
    /// Human-readable notes about anything unusual.
    pub warnings: Vec<String>,
    /// Format-specific statistics.
    pub details: LogDetails,
}

impl FlightData {
    /// An empty result for `format`, filled in by the readers (and by tests that build one).
    pub fn new(format: LogFormat) -> Self {
        Self {
            format,
            attitude: Vec::new(),
            setpoint: Vec::new(),
            attitude_source: None,
            setpoint_source: None,
            available: Vec::new(),
            fault_markers: Vec::new(),
            outputs: Vec::new(),
            control_setpoints: Vec::new(),
            system_id: None,
            component_id: None,
            parameters: BTreeMap::new(),
            vehicle_type: None,
            log_start_us: None,
            duration_s: 0.0,
            skipped: 0,
            ignored: 0,
            warnings: Vec::new(),
            details: LogDetails::default(),
        }
    }

    /// Why this log cannot feed the detector, naming what it has instead; `None` when it has
    /// both attitude and setpoint. E.g. `no attitude setpoint: file has ATTITUDE (888), ...`.
    pub fn missing(&self) -> Option<String> {
        let what = match (self.attitude.is_empty(), self.setpoint.is_empty()) {
            (false, false) => return None,
            (true, true) => "no attitude and no attitude setpoint",
            (true, false) => "no attitude",
            (false, true) => "no attitude setpoint",
        };
        if self.available.is_empty() {
            Some(format!("{what}: {} file has no messages", self.format))
        } else {
            Some(format!(
                "{what}: {} file has {}",
                self.format,
                self.available.join(", ")
            ))
        }
    }

    /// Sorts, drops repeated timestamps (keeping the first), and fills `log_start_us` from the
    /// records when the reader had nothing better.
    pub(crate) fn finish(mut self) -> Self {
        self.attitude.sort_by_key(|r| r.time_us);
        self.setpoint.sort_by_key(|r| r.time_us);
        self.fault_markers.sort_by_key(|m| m.time_us);
        for stream in &mut self.outputs {
            stream.records.sort_by_key(|r| r.time_us);
            stream.records.dedup_by_key(|r| r.time_us);
        }
        self.outputs.retain(|stream| !stream.records.is_empty());
        let before = (self.attitude.len(), self.setpoint.len());
        self.attitude.dedup_by_key(|r| r.time_us);
        self.setpoint.dedup_by_key(|r| r.time_us);
        let dropped = (
            before.0 - self.attitude.len(),
            before.1 - self.setpoint.len(),
        );
        if dropped != (0, 0) {
            self.warnings.push(format!(
                "dropped {} attitude and {} setpoint records that repeated a timestamp",
                dropped.0, dropped.1
            ));
        }
        if self.log_start_us.is_none() {
            let first_attitude = self.attitude.first().map(|r| r.time_us);
            let first_setpoint = self.setpoint.first().map(|r| r.time_us);
            self.log_start_us = match (first_attitude, first_setpoint) {
                (Some(a), Some(s)) => Some(a.min(s)),
                (a, s) => a.or(s),
            };
        }
        self
    }
}

/// Formats per-name counts as `name (count)`, in name order.
pub(crate) fn available_list<'a>(counts: impl IntoIterator<Item = (&'a str, u64)>) -> Vec<String> {
    let mut merged: BTreeMap<&str, u64> = BTreeMap::new();
    for (name, count) in counts {
        *merged.entry(name).or_default() += count;
    }
    merged
        .into_iter()
        .map(|(name, count)| format!("{name} ({count})"))
        .collect()
}

/// How stale a body-rate sample may be and still be attached to an attitude record. PX4 logs
/// `vehicle_angular_velocity` at 100 Hz or more, but low-rate logging profiles go down to about
/// 10 Hz; beyond that the rate would describe a different moment.
pub const RATE_MAX_AGE_US: u64 = 100_000;

/// Attaches to each attitude record the latest rate sample at or before it (causal, as a
/// real-time detector would see it), if no older than [`RATE_MAX_AGE_US`]. Both inputs must be
/// sorted by time.
pub(crate) fn attach_rates(attitude: &mut [AttitudeRecord], rates: &[(u64, [f32; 3])]) {
    let mut next = 0;
    for record in attitude.iter_mut() {
        while next < rates.len() && rates[next].0 <= record.time_us {
            next += 1;
        }
        record.rates = next
            .checked_sub(1)
            .map(|i| rates[i])
            .filter(|(t, _)| record.time_us - t <= RATE_MAX_AGE_US)
            .map(|(_, xyz)| xyz);
    }
}

/// A usable quaternion: finite and not far from unit length (all-zero means "not set" in PX4).
pub(crate) fn plausible_quaternion(q: [f32; 4]) -> Option<[f32; 4]> {
    let norm_sq: f32 = q.iter().map(|c| c * c).sum();
    (q.iter().all(|c| c.is_finite()) && (0.25..=2.25).contains(&norm_sq)).then_some(q)
}

#[cfg(test)]
mod tests;
