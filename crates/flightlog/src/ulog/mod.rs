//! PX4 ULog reader (attitude, attitude setpoint, motor outputs and RflyMAD fault markers),
//! and the writer the simulator logs PX4-SITL-style files with ([`UlogWriter`]).
//!
//! # Why our own parser
//!
//! Two crates were tried on the twelve real logs in `shared/data/real` while this was written.
//! Both read all of them with the same sample counts as pyulog, but neither met the crate's
//! rules. `px4-ulog` 0.6 indexes message bodies without length checks and panics on a short
//! `A` or `P` message; it also drives appended sections only from a `File`. `yule_log` 0.4
//! stops at the first appended-data offset (so appended sections are dropped), prints to
//! stdout from library code, and pulls in a logger and a regex engine. The format is small
//! and well specified (docs.px4.io, "ULog File Format"), so [`parse`] implements it over a
//! byte slice with every read bounds-checked, and [`layout`] flattens formats the way pyulog
//! names fields. `tests/real_logs.rs` checks the counts against pyulog's.
//!
//! # Topics used
//!
//! - attitude: `vehicle_attitude` (`q`); rates from `vehicle_angular_velocity` (`xyz`), or in
//!   old logs from `vehicle_attitude` itself (`rollspeed`, `pitchspeed`, `yawspeed`);
//! - setpoint: `vehicle_attitude_setpoint` `q_d`, plus `roll_body`/`pitch_body`/`yaw_body`
//!   where the log has them; when `q_d_valid` is false or `q_d` is absent or zero, the Euler
//!   fields alone;
//! - motor outputs: `actuator_motors`, `actuator_outputs`; the allocator's input:
//!   `vehicle_torque_setpoint` with `vehicle_thrust_setpoint` ([`crate::ControlSetpointRecord`]);
//! - fault markers: `rfly_ctrl_lxl` (RflyMAD fault injection), one marker where `mode` goes
//!   from 0 to 1.
//!
//! Multi-instance topics use instance 0. Times are the messages' `timestamp` fields (µs
//! since boot).

mod layout;
mod outputs;
mod parse;
mod writer;

use std::collections::BTreeMap;

use crate::error::LogError;
use crate::flight::{
    AttitudeRecord, FaultMarker, FlightData, LogDetails, LogFormat, SetpointRecord, attach_rates,
    available_list, plausible_quaternion, thrust_norm,
};
use layout::{FlatField, Layout};
use parse::UlogFile;
pub use writer::{LOG_LEVEL_CRITICAL, LOG_LEVEL_INFO, UlogWriter};

const MICROS_PER_SECOND: f64 = 1e6;
const QUATERNION_LEN: usize = 4;
const VECTOR_LEN: usize = 3;
/// RflyMAD's quadrotor cases put the per-motor efficiencies in `controls[0..4]`.
const RFLY_CONTROLS_SHOWN: usize = 4;

/// ULog parsing statistics.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct UlogStats {
    /// Plain logged strings (`L`).
    pub logged_strings: u64,
    /// Tagged logged strings (`C`).
    pub tagged_strings: u64,
    /// Appended-data sections reached.
    pub appended_sections: u64,
    /// Dropout markers (`O`) and their total duration, ms.
    pub dropouts: u64,
    /// Sum of the dropout durations, ms.
    pub dropout_ms: u64,
    /// Subscriptions (`A` messages), all topics and instances.
    pub subscriptions: u64,
}

/// Reads a PX4 ULog file.
///
/// Errors: [`LogError::NotUlog`] without the magic, [`LogError::UlogHeader`] for a truncated
/// header or unknown incompatible flags. Damage after the header (truncation, corrupt
/// messages) costs only what it covers: counted in `skipped`, described in `warnings`.
pub fn read_ulog(bytes: &[u8]) -> Result<FlightData, LogError> {
    let file = parse::parse(bytes)?;
    let mut data = FlightData::new(LogFormat::Ulog);
    data.log_start_us = Some(file.start_us);
    data.skipped = file.skipped;
    data.warnings.clone_from(&file.warnings);
    data.available = available(&file);
    data.duration_s = last_timestamp(&file).map_or(0.0, |last| {
        last.saturating_sub(file.start_us) as f64 / MICROS_PER_SECOND
    });
    read_attitude(&file, &mut data);
    read_setpoint(&file, &mut data);
    outputs::read_outputs(&file, &mut data);
    outputs::read_control_setpoints(&file, &mut data);
    data.fault_markers = rfly_markers(&file, &mut data);
    data.parameters.clone_from(&file.parameters);
    data.details = LogDetails::Ulog(UlogStats {
        logged_strings: file.logged_strings,
        tagged_strings: file.tagged_strings,
        appended_sections: file.appended_sections,
        dropouts: file.dropouts,
        dropout_ms: file.dropout_ms,
        subscriptions: file.subscriptions.len() as u64,
    });
    if file.dropouts > 0 {
        data.warnings.push(format!(
            "{} logger dropouts, {} ms in all",
            file.dropouts, file.dropout_ms
        ));
    }
    Ok(data.finish())
}

fn available(file: &UlogFile<'_>) -> Vec<String> {
    let names: Vec<(String, u64)> = file
        .subscriptions
        .iter()
        .map(|s| {
            let name = match s.multi_id {
                0 => s.name.clone(),
                instance => format!("{}[{instance}]", s.name),
            };
            (name, s.samples.len() as u64)
        })
        .collect();
    available_list(names.iter().map(|(n, c)| (n.as_str(), *c)))
}

fn last_timestamp(file: &UlogFile<'_>) -> Option<u64> {
    file.subscriptions
        .iter()
        .filter_map(|s| {
            let field = s.layout.as_ref()?.timestamp_field()?;
            s.samples.iter().filter_map(|p| field.unsigned(p)).max()
        })
        .max()
}

/// The samples of instance 0 of `topic`, each with its layout (a topic re-subscribed after a
/// remove has several subscriptions).
fn samples<'f>(file: &'f UlogFile<'_>, topic: &str) -> Vec<(&'f Layout, &'f [u8])> {
    file.subscriptions
        .iter()
        .filter(|s| s.name == topic && s.multi_id == 0)
        .filter_map(|s| Some((s.layout.as_deref()?, &s.samples)))
        .flat_map(|(layout, samples)| samples.iter().map(move |p| (layout, *p)))
        .collect()
}

/// Fields `base[0]`..`base[N-1]`, all present, or `None`.
fn array_fields<const N: usize>(layout: &Layout, base: &str) -> Option<[FlatField; N]> {
    let fields: Vec<FlatField> = (0..N)
        .map(|i| layout.field(&format!("{base}[{i}]")))
        .collect::<Option<_>>()?;
    fields.try_into().ok()
}

fn named_fields<const N: usize>(layout: &Layout, names: [&str; N]) -> Option<[FlatField; N]> {
    let fields: Vec<FlatField> = names
        .iter()
        .map(|n| layout.field(n))
        .collect::<Option<_>>()?;
    fields.try_into().ok()
}

/// `(timestamp, xyz)` of every sample of `topic` (instance 0) that has both, sorted by time
/// (stably), and how many did not.
fn timed_vectors(file: &UlogFile<'_>, topic: &str) -> (Vec<(u64, [f32; VECTOR_LEN])>, u64) {
    let mut unusable = 0;
    let mut out = Vec::new();
    for (layout, payload) in samples(file, topic) {
        let time = layout.timestamp_field().and_then(|f| f.unsigned(payload));
        let xyz = array_fields::<VECTOR_LEN>(layout, "xyz").and_then(|f| read_floats(&f, payload));
        match (time, xyz) {
            (Some(t), Some(xyz)) => out.push((t, xyz)),
            _ => unusable += 1,
        }
    }
    out.sort_by_key(|(t, _)| *t);
    (out, unusable)
}

fn read_floats<const N: usize>(fields: &[FlatField; N], payload: &[u8]) -> Option<[f32; N]> {
    let mut out = [0.0; N];
    for (slot, field) in out.iter_mut().zip(fields) {
        *slot = field.float(payload)?;
    }
    Some(out)
}

fn read_attitude(file: &UlogFile<'_>, data: &mut FlightData) {
    let mut unusable = 0_u64;
    let mut rates_inline = false;
    for (layout, payload) in samples(file, "vehicle_attitude") {
        let time = layout.timestamp_field().and_then(|f| f.unsigned(payload));
        let q = array_fields::<QUATERNION_LEN>(layout, "q")
            .and_then(|f| read_floats(&f, payload))
            .and_then(plausible_quaternion);
        let rates = named_fields(layout, ["rollspeed", "pitchspeed", "yawspeed"])
            .and_then(|f| read_floats::<VECTOR_LEN>(&f, payload));
        let (Some(time_us), Some(q)) = (time, q) else {
            unusable += 1;
            continue;
        };
        rates_inline |= rates.is_some();
        data.attitude.push(AttitudeRecord {
            time_us,
            q: Some(q),
            euler: None,
            rates,
        });
    }
    if unusable > 0 {
        data.skipped += unusable;
        data.warnings.push(format!(
            "{unusable} vehicle_attitude samples without a timestamp or a usable q were skipped"
        ));
    }
    if data.attitude.is_empty() {
        return;
    }
    data.attitude.sort_by_key(|r| r.time_us);
    if rates_inline {
        data.attitude_source = Some("vehicle_attitude (q, rollspeed/pitchspeed/yawspeed)".into());
        return;
    }
    let (rates, _) = timed_vectors(file, "vehicle_angular_velocity");
    if rates.is_empty() {
        data.attitude_source = Some("vehicle_attitude (q, no rates)".into());
    } else {
        attach_rates(&mut data.attitude, &rates);
        data.attitude_source = Some("vehicle_attitude + vehicle_angular_velocity".into());
    }
}

fn read_setpoint(file: &UlogFile<'_>, data: &mut FlightData) {
    let (mut from_q, mut from_euler, mut unusable) = (0_u64, 0_u64, 0_u64);
    for (layout, payload) in samples(file, "vehicle_attitude_setpoint") {
        let time = layout.timestamp_field().and_then(|f| f.unsigned(payload));
        // `q_d_valid` only exists in old logs; absent means valid.
        let q_valid = layout
            .field("q_d_valid")
            .and_then(|f| f.unsigned(payload))
            .is_none_or(|v| v != 0);
        let q = array_fields::<QUATERNION_LEN>(layout, "q_d")
            .and_then(|f| read_floats(&f, payload))
            .filter(|_| q_valid)
            .and_then(plausible_quaternion);
        let euler = named_fields(layout, ["roll_body", "pitch_body", "yaw_body"])
            .and_then(|f| read_floats::<VECTOR_LEN>(&f, payload))
            .filter(|e| e[0].is_finite() && e[1].is_finite());
        let Some(time_us) = time.filter(|_| q.is_some() || euler.is_some()) else {
            unusable += 1;
            continue;
        };
        if q.is_some() {
            from_q += 1;
        } else {
            from_euler += 1;
        }
        // `thrust_body[3]` since PX4 1.9; older logs have a scalar `thrust`.
        let thrust = array_fields::<VECTOR_LEN>(layout, "thrust_body")
            .and_then(|f| read_floats(&f, payload))
            .and_then(thrust_norm)
            .or_else(|| {
                named_fields(layout, ["thrust"])
                    .and_then(|f| read_floats::<1>(&f, payload))
                    .map(|[t]| t.abs())
                    .filter(|t| t.is_finite())
            });
        data.setpoint.push(SetpointRecord {
            time_us,
            q,
            euler,
            thrust,
        });
    }
    if unusable > 0 {
        data.skipped += unusable;
        data.warnings.push(format!(
            "{unusable} vehicle_attitude_setpoint samples without a timestamp, a valid q_d or \
             finite roll/pitch_body were skipped"
        ));
    }
    let with_euler = data.setpoint.iter().any(|r| r.euler.is_some());
    data.setpoint_source = match (from_q > 0, from_euler > 0) {
        (false, false) => None,
        (true, false) if with_euler => {
            Some("vehicle_attitude_setpoint (q_d, roll/pitch/yaw_body)".into())
        }
        (true, false) => Some("vehicle_attitude_setpoint (q_d)".into()),
        (false, true) => Some("vehicle_attitude_setpoint (roll/pitch/yaw_body)".into()),
        (true, true) => Some(format!(
            "vehicle_attitude_setpoint (q_d; roll/pitch/yaw_body for {from_euler} samples \
             without a valid q_d)"
        )),
    };
}

/// RflyMAD ground truth: a marker at each sample of `rfly_ctrl_lxl` whose `mode` is 1 while
/// the previous sample's was 0.
fn rfly_markers(file: &UlogFile<'_>, data: &mut FlightData) -> Vec<FaultMarker> {
    let mut rows: Vec<(u64, f64, Option<f64>, Vec<f32>)> = Vec::new();
    for (layout, payload) in samples(file, "rfly_ctrl_lxl") {
        let time = layout.timestamp_field().and_then(|f| f.unsigned(payload));
        let mode = layout.field("mode").and_then(|f| f.number(payload));
        let (Some(time), Some(mode)) = (time, mode) else {
            continue;
        };
        let index = layout.field("index").and_then(|f| f.number(payload));
        let controls = (0..RFLY_CONTROLS_SHOWN)
            .map_while(|i| {
                layout
                    .field(&format!("controls[{i}]"))
                    .and_then(|f| f.float(payload))
            })
            .collect();
        rows.push((time, mode, index, controls));
    }
    rows.sort_by_key(|row| row.0);
    let markers: Vec<FaultMarker> = rows
        .windows(2)
        .filter(|pair| pair[0].1 == 0.0 && pair[1].1 == 1.0)
        .map(|pair| {
            let (time_us, _, index, controls) = &pair[1];
            let index = index.map_or_else(|| "?".to_owned(), |i| format!("{i}"));
            let controls: Vec<String> = controls.iter().map(|c| format!("{c}")).collect();
            FaultMarker {
                time_us: *time_us,
                description: format!(
                    "rfly_ctrl_lxl mode 0→1: index {index}, controls[0..{}] = [{}]",
                    controls.len(),
                    controls.join(", ")
                ),
            }
        })
        .collect();
    if !rows.is_empty() && markers.is_empty() {
        let modes: BTreeMap<String, u64> = rows.iter().fold(BTreeMap::new(), |mut m, row| {
            *m.entry(format!("{}", row.1)).or_default() += 1;
            m
        });
        data.warnings.push(format!(
            "rfly_ctrl_lxl present ({} samples, modes {modes:?}) but mode never goes 0→1",
            rows.len()
        ));
    }
    markers
}
