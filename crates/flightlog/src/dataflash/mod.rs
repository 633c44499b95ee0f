//! ArduPilot DataFlash logs (`.BIN`, what the autopilot writes to its SD card).
//!
//! # Why our own reader
//!
//! The one crate for the format, `ardupilot-binlog` 0.2, read the three shared ArduCopter
//! logs correctly (about 25 ms per 1.9 MB file), but it panics on a four-byte-short input: an
//! `FMT` declaring a length under 3 makes it allocate `length - 3` wrapped to `usize::MAX`
//! ("capacity overflow"), and a garbage `A3 95 80` inside a damaged log is enough. It also
//! reports no offsets or skip counts, and stops silently after 256 consecutive bad records.
//! The format is small: [`parse`] frames records by the log's own `FMT` definitions and
//! [`fields`] reads the format characters, every read bounds-checked.
//!
//! # Messages used
//!
//! - attitude: `ATT` `Roll`, `Pitch`, `Yaw` (degrees, Euler ZYX of body FRD in NED, already
//!   the convention [`FlightData`] uses) converted to radians, yaw wrapped to ±π;
//! - body rates: `RATE` `R`, `P`, `Y` (gyro, deg/s) → rad/s, from the `RATE` record the same
//!   logging pass wrote: ArduCopter writes it right after `ATT`, 10–160 µs later, so "the
//!   latest rate at or before the attitude" would pick the previous pass's;
//! - setpoint: `ATT` `DesRoll`, `DesPitch`, `DesYaw` (degrees → radians); no thrust, which
//!   `ATT` does not carry. `RATE`'s `RDes`/`PDes`/`YDes` have no place in [`FlightData`];
//! - outputs: `RCOU` `C1`..`C14` (PWM µs, 0 for an unused output → NaN) as one PWM stream;
//! - parameters: `PARM` values of the airframe and logging settings ([`KEPT_PARAMETERS`]);
//! - fault markers: a `SERVOn_FUNCTION` that changes in flight from a motor function to
//!   something else, which is how ArduPilot SITL disables a motor (the output stops driving
//!   it). The autopilot's own reactions (`ERR`, `MSG` "Potential Thrust Loss") are its
//!   detection, not ground truth, and are listed in [`DataFlashStats::errors`] and warnings.
//!
//! # Attitude rate
//!
//! ArduCopter logs `ATT` at 10 Hz unless `LOG_BITMASK` bit 0 (`ATTITUDE_FAST`) is set, when it
//! logs at the main loop rate. 10 Hz cannot fill the detector's 50 Hz grid, so a replay would
//! produce no residual steps; [`read_flight`](crate::read_flight) refuses such a log with
//! [`LogError::DataFlashAttitudeTooSlow`], which names the rate and the bit to set.
//! [`read_dataflash`] itself reads whatever is there.

mod fields;
mod outputs;
mod parse;

use std::collections::BTreeMap;
use std::f32::consts::PI;

use crate::error::LogError;
use crate::flight::{
    AttitudeRecord, FaultMarker, FlightData, LogDetails, LogFormat, SetpointRecord, available_list,
};
use fields::Layout;
use parse::DataFlashFile;
pub(crate) use parse::starts_with_fmt;

const MICROS_PER_SECOND: f64 = 1e6;
/// A `RATE` record this close after an `ATT` (or before it) belongs to the same logging pass:
/// well under half of a 400 Hz loop period, well over the 160 µs seen in real logs.
const SAME_PASS_US: u64 = 1000;
/// The lowest median `ATT` rate [`check_attitude_rate`] accepts: the detector runs at 50 Hz,
/// and a log a fifth slower still fills most grid steps.
pub const DATAFLASH_MIN_ATTITUDE_HZ: f64 = 40.0;
/// ArduCopter's `LOG_BITMASK` bit that logs `ATT` and `RATE` at the main loop rate.
pub const LOG_BITMASK_ATTITUDE_FAST: u32 = 1 << 0;

/// The parameters kept in [`DataFlashStats::parameters`]: the airframe (frame class and type,
/// which output drives which motor) and how the log was written.
pub const KEPT_PARAMETERS: &[&str] = &[
    "FRAME_CLASS",
    "FRAME_TYPE",
    "LOG_BITMASK",
    "SCHED_LOOP_RATE",
];
/// The `SERVOn_FUNCTION` parameters, n = 1..=32, are kept too.
const SERVO_FUNCTIONS: std::ops::RangeInclusive<u32> = 1..=32;

/// A kept parameter whose value changed during the log.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterChange {
    /// Vehicle clock, µs.
    pub time_us: u64,
    /// e.g. `SERVO1_FUNCTION`.
    pub name: String,
    /// Value before.
    pub from: f32,
    /// Value after.
    pub to: f32,
}

/// An `ERR` record: the autopilot reporting a subsystem error or failsafe.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AutopilotError {
    /// Vehicle clock, µs.
    pub time_us: u64,
    /// `Subsys` (ArduPilot's `LogErrorSubsystem`: 25 is the thrust-loss check, 24 the EKF
    /// primary lane).
    pub subsystem: u8,
    /// `ECode`, whose meaning depends on the subsystem (for those two, 1 means it happened).
    pub code: u8,
}

/// DataFlash framing statistics and what the log says about the vehicle.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DataFlashStats {
    /// Message types defined by `FMT` records.
    pub formats: u64,
    /// `FMT` records not used: malformed, or redefining a type differently (skipped).
    pub rejected_formats: u64,
    /// Data records framed (`FMT` records not included).
    pub records: u64,
    /// Records of a type whose `FMT` does not decode (skipped).
    pub undecodable: u64,
    /// Headers with a type no `FMT` defined (skipped, then resynchronised).
    pub unknown_type: u64,
    /// Stretches of bytes that were not records.
    pub garbage_regions: u64,
    /// Total bytes in those stretches.
    pub garbage_bytes: u64,
    /// Whether the file ends inside a record.
    pub truncated_tail: bool,
    /// Offset of the first damage of any kind, if any.
    pub first_damage_offset: Option<u64>,
    /// [`KEPT_PARAMETERS`] and `SERVOn_FUNCTION`, as first logged (the configuration the log
    /// starts with); later changes are in `parameter_changes`.
    pub parameters: BTreeMap<String, f32>,
    /// Changes of those parameters after their first record, in time order.
    pub parameter_changes: Vec<ParameterChange>,
    /// The firmware line of the log's `MSG` records, e.g. `ArduCopter V4.1.3 (2fb939a1)`.
    pub firmware: Option<String>,
    /// `ERR` records, in time order.
    pub errors: Vec<AutopilotError>,
    /// Median `ATT` rate, Hz (the inverse of the median interval); `None` below two records.
    pub attitude_rate_hz: Option<f64>,
}

impl DataFlashStats {
    /// Records skipped for any reason at the framing level.
    pub fn skipped(&self) -> u64 {
        self.rejected_formats
            + self.undecodable
            + self.unknown_type
            + self.garbage_regions
            + u64::from(self.truncated_tail)
    }

    /// A kept parameter's value as first logged.
    pub fn parameter(&self, name: &str) -> Option<f32> {
        self.parameters.get(name).copied()
    }
}

/// The decodable records named `name`, each with its layout, in file order per type.
fn records<'f>(file: &'f DataFlashFile<'_>, name: &str) -> Vec<(&'f Layout, &'f [u8])> {
    file.types
        .values()
        .filter(|t| t.name == name)
        .filter_map(|t| Some((t.layout.as_ref().ok()?, &t.records)))
        .flat_map(|(layout, records)| records.iter().map(move |p| (layout, *p)))
        .collect()
}

/// Reads an ArduPilot DataFlash (`.BIN`) log.
///
/// Errors: [`LogError::NotDataFlash`] unless the file starts with a usable `FMT` record.
/// Damage after it (garbage, unknown types, bad definitions, a truncated tail) costs only what
/// it covers: counted in `skipped` and [`DataFlashStats`], described in `warnings` with the
/// offset. A slow `ATT` is *not* an error here; see [`check_attitude_rate`].
pub fn read_dataflash(bytes: &[u8]) -> Result<FlightData, LogError> {
    if !starts_with_fmt(bytes) {
        return Err(LogError::NotDataFlash {
            leading_bytes: bytes.iter().take(8).copied().collect(),
        });
    }
    let file = parse::walk(bytes);
    let mut data = FlightData::new(LogFormat::DataFlash);
    data.warnings.clone_from(&file.warnings);
    let mut stats = DataFlashStats {
        formats: file.framing.formats,
        rejected_formats: file.framing.rejected_formats,
        records: file.framing.records,
        unknown_type: file.framing.unknown_type,
        garbage_regions: file.framing.garbage_regions,
        garbage_bytes: file.framing.garbage_bytes,
        truncated_tail: file.framing.truncated_tail,
        first_damage_offset: file.framing.first_damage_offset,
        ..DataFlashStats::default()
    };
    stats.undecodable = file
        .types
        .values()
        .filter(|t| t.layout.is_err())
        .map(|t| t.records.len() as u64)
        .sum();
    data.available = available_list(
        file.types
            .values()
            .filter(|t| !t.records.is_empty())
            .map(|t| (t.name.as_str(), t.records.len() as u64)),
    );
    let (first, last) = time_span(&file);
    data.log_start_us = first;
    data.duration_s = first.map_or(0.0, |f| last.saturating_sub(f) as f64 / MICROS_PER_SECOND);
    read_attitude(&file, &mut data);
    outputs::read_outputs(&records(&file, "RCOU"), &mut data);
    read_parameters(&file, &mut stats, &mut data);
    read_autopilot_reports(&file, &mut stats, &mut data);
    data.skipped += stats.skipped();
    let data = data.finish();
    stats.attitude_rate_hz = median_rate_hz(data.attitude.iter().map(|r| r.time_us));
    Ok(FlightData {
        details: LogDetails::DataFlash(stats),
        ..data
    })
}

/// Earliest and latest timestamp of any decodable record.
fn time_span(file: &DataFlashFile<'_>) -> (Option<u64>, u64) {
    let times = file
        .types
        .values()
        .filter_map(|t| Some((t.layout.as_ref().ok()?, t)));
    let mut span: (Option<u64>, u64) = (None, 0);
    for (layout, message) in times {
        for time in message.records.iter().filter_map(|p| layout.time_us(p)) {
            span.0 = Some(span.0.map_or(time, |t| t.min(time)));
            span.1 = span.1.max(time);
        }
    }
    span
}

/// The inverse of the median interval between distinct sorted times, Hz.
fn median_rate_hz(times: impl Iterator<Item = u64>) -> Option<f64> {
    let times: Vec<u64> = times.collect();
    let mut intervals: Vec<u64> = times
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|&d| d > 0)
        .collect();
    if intervals.is_empty() {
        return None;
    }
    let middle = intervals.len() / 2;
    let (_, median, _) = intervals.select_nth_unstable(middle);
    Some(MICROS_PER_SECOND / *median as f64)
}

/// Degrees to radians, wrapped to [-π, π) (ArduPilot logs yaw as 0..360°).
fn radians(degrees: f64) -> f32 {
    let r = degrees.to_radians() as f32;
    (r + PI).rem_euclid(2.0 * PI) - PI
}

fn three(layout: &Layout, payload: &[u8], names: [&str; 3]) -> Option<[f64; 3]> {
    let mut out = [0.0; 3];
    for (slot, name) in out.iter_mut().zip(names) {
        *slot = layout
            .field(name)?
            .number(payload)
            .filter(|v| v.is_finite())?;
    }
    Some(out)
}

fn read_attitude(file: &DataFlashFile<'_>, data: &mut FlightData) {
    let mut rates: Vec<(u64, [f32; 3])> = records(file, "RATE")
        .into_iter()
        .filter_map(|(layout, payload)| {
            let xyz = three(layout, payload, ["R", "P", "Y"])?;
            Some((layout.time_us(payload)?, xyz.map(|v| v.to_radians() as f32)))
        })
        .collect();
    rates.sort_by_key(|(t, _)| *t);
    let (mut unusable, mut with_rates) = (0_u64, 0_u64);
    for (layout, payload) in records(file, "ATT") {
        let Some(time_us) = layout.time_us(payload) else {
            unusable += 1;
            continue;
        };
        let measured = three(layout, payload, ["Roll", "Pitch", "Yaw"]);
        let desired = three(layout, payload, ["DesRoll", "DesPitch", "DesYaw"]);
        if measured.is_none() && desired.is_none() {
            unusable += 1;
            continue;
        }
        if let Some(angles) = measured {
            let rates = same_pass_rate(&rates, time_us);
            with_rates += u64::from(rates.is_some());
            data.attitude.push(AttitudeRecord {
                time_us,
                q: None,
                euler: Some(angles.map(radians)),
                rates,
            });
        }
        if let Some(angles) = desired {
            data.setpoint.push(SetpointRecord {
                time_us,
                q: None,
                euler: Some(angles.map(radians)),
                thrust: None,
            });
        }
    }
    if unusable > 0 {
        data.skipped += unusable;
        data.warnings.push(format!(
            "{unusable} ATT records without a time or finite angles were skipped"
        ));
    }
    if !data.attitude.is_empty() {
        data.attitude_source = Some(match with_rates {
            0 => "ATT (Roll/Pitch/Yaw, no RATE)".to_owned(),
            n if n == data.attitude.len() as u64 => {
                "ATT (Roll/Pitch/Yaw) + RATE (R/P/Y)".to_owned()
            }
            n => format!(
                "ATT (Roll/Pitch/Yaw) + RATE (R/P/Y) for {n} of {}",
                data.attitude.len()
            ),
        });
    }
    if !data.setpoint.is_empty() {
        data.setpoint_source = Some("ATT (DesRoll/DesPitch/DesYaw)".to_owned());
    }
}

/// The `RATE` record written in the same logging pass as an `ATT` at `time_us`: the nearest
/// one within [`SAME_PASS_US`]. `rates` is sorted by time.
fn same_pass_rate(rates: &[(u64, [f32; 3])], time_us: u64) -> Option<[f32; 3]> {
    let after = rates.partition_point(|(t, _)| *t < time_us);
    let candidates = [after.checked_sub(1), Some(after)];
    candidates
        .into_iter()
        .flatten()
        .filter_map(|i| rates.get(i))
        .filter(|(t, _)| t.abs_diff(time_us) <= SAME_PASS_US)
        .min_by_key(|(t, _)| t.abs_diff(time_us))
        .map(|(_, xyz)| *xyz)
}

fn kept(name: &str) -> bool {
    KEPT_PARAMETERS.contains(&name)
        || name
            .strip_prefix("SERVO")
            .and_then(|rest| rest.strip_suffix("_FUNCTION"))
            .and_then(|n| n.parse::<u32>().ok())
            .is_some_and(|n| SERVO_FUNCTIONS.contains(&n))
}

/// The ArduPilot motor a `SERVOn_FUNCTION` value drives (`SRV_Channel::is_motor`): 33–40 are
/// Motor1–8, 82–85 Motor9–12, 160–179 Motor13–32.
fn motor_of_function(function: f32) -> Option<u32> {
    let f = function as i64;
    if f as f32 != function {
        return None;
    }
    let motor = match f {
        33..=40 => f - 32,
        82..=85 => f - 82 + 9,
        160..=179 => f - 160 + 13,
        _ => return None,
    };
    u32::try_from(motor).ok()
}

fn read_parameters(file: &DataFlashFile<'_>, stats: &mut DataFlashStats, data: &mut FlightData) {
    let mut values: Vec<(u64, String, f32)> = records(file, "PARM")
        .into_iter()
        .filter_map(|(layout, payload)| {
            let name = layout.field("Name")?.text(payload)?;
            let value = layout.field("Value")?.number(payload)? as f32;
            Some((layout.time_us(payload)?, name, value))
        })
        .collect();
    values.sort_by_key(|(t, _, _)| *t);
    for (time_us, name, value) in values {
        data.parameters
            .entry(name.clone())
            .or_insert(f64::from(value));
        if !kept(&name) {
            continue;
        }
        let Some(&before) = stats.parameters.get(&name) else {
            stats.parameters.insert(name, value);
            continue;
        };
        let current = stats
            .parameter_changes
            .iter()
            .rev()
            .find(|c| c.name == name)
            .map_or(before, |c| c.to);
        if current.to_bits() == value.to_bits() {
            continue;
        }
        let lost = motor_of_function(current).filter(|_| motor_of_function(value).is_none());
        if let (Some(motor), Some(output)) = (lost, servo_output(&name)) {
            data.fault_markers.push(FaultMarker {
                time_us,
                description: format!(
                    "PARM {name} {current} → {value}: output {output} no longer drives \
                     ArduPilot motor {motor}"
                ),
            });
        }
        stats.parameter_changes.push(ParameterChange {
            time_us,
            name,
            from: current,
            to: value,
        });
    }
}

fn servo_output(name: &str) -> Option<u32> {
    name.strip_prefix("SERVO")?
        .strip_suffix("_FUNCTION")?
        .parse()
        .ok()
}

/// `ERR` records, the firmware line, and the autopilot's thrust-loss messages as warnings.
fn read_autopilot_reports(
    file: &DataFlashFile<'_>,
    stats: &mut DataFlashStats,
    data: &mut FlightData,
) {
    for (layout, payload) in records(file, "ERR") {
        let byte = |name: &str| {
            layout
                .field(name)?
                .unsigned(payload)
                .and_then(|v| u8::try_from(v).ok())
        };
        if let (Some(time_us), Some(subsystem), Some(code)) =
            (layout.time_us(payload), byte("Subsys"), byte("ECode"))
        {
            stats.errors.push(AutopilotError {
                time_us,
                subsystem,
                code,
            });
        }
    }
    stats.errors.sort_by_key(|e| e.time_us);
    for (layout, payload) in records(file, "MSG") {
        let Some(text) = layout.field("Message").and_then(|f| f.text(payload)) else {
            continue;
        };
        let firmware = ["ArduCopter", "ArduPlane", "ArduRover", "ArduSub", "Blimp"];
        if stats.firmware.is_none() && firmware.iter().any(|f| text.starts_with(f)) {
            stats.firmware = Some(text.clone());
        }
        if text.contains("Thrust Loss") {
            let time = layout
                .time_us(payload)
                .map_or(f64::NAN, |t| t as f64 / MICROS_PER_SECOND);
            data.warnings
                .push(format!("autopilot message at {time:.3} s: {text}"));
        }
    }
}

/// The error [`crate::read_flight`] gives for a DataFlash log whose `ATT` is slower than
/// [`DATAFLASH_MIN_ATTITUDE_HZ`] (median), naming the `LOG_BITMASK` bit that fixes it.
/// `Ok` for other formats and for logs with fewer than two `ATT` records (those are
/// [`FlightData::missing`]'s business).
pub fn check_attitude_rate(data: &FlightData) -> Result<(), LogError> {
    let LogDetails::DataFlash(stats) = &data.details else {
        return Ok(());
    };
    let Some(rate_hz) = stats.attitude_rate_hz else {
        return Ok(());
    };
    if rate_hz >= DATAFLASH_MIN_ATTITUDE_HZ {
        return Ok(());
    }
    let bitmask = stats.parameter("LOG_BITMASK").map(|v| v as u32);
    Err(LogError::DataFlashAttitudeTooSlow {
        rate_hz,
        records: data.attitude.len() as u64,
        log_bitmask: bitmask,
        loop_rate_hz: stats.parameter("SCHED_LOOP_RATE").map(|v| v as u32),
    })
}

#[cfg(test)]
mod tests;
