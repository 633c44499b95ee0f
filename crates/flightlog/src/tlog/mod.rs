//! MAVLink telemetry logs (`.tlog`): attitude and attitude setpoint of one vehicle.
//!
//! # Which vehicle
//!
//! A tlog holds everything on the link: the vehicle, the ground station's own heartbeats,
//! sometimes other vehicles. The vehicle is the sender (system and component id) of the first
//! `HEARTBEAT` whose autopilot is not `MAV_AUTOPILOT_INVALID` (ground stations send that);
//! frames from every other sender are counted in [`FlightData::ignored`] and never mixed in.
//! Without such a heartbeat, the sender of the most attitude messages is taken, with a warning.
//!
//! # Which messages
//!
//! Attitude: `ATTITUDE_QUATERNION` (singularity-free) when the vehicle sends at least as many
//! of those as `ATTITUDE`, else `ATTITUDE` (Euler angles and rates). Setpoint: `ATTITUDE_TARGET`
//! `q` (PX4 sends it; frames flagged "attitude ignored" are dropped); without it,
//! `NAV_CONTROLLER_OUTPUT` `nav_roll`/`nav_pitch` (ArduPilot's desired attitude, in degrees,
//! converted to rad), with yaw NaN because the message has none.
//!
//! # Time base
//!
//! Everything is put on the vehicle's boot clock: `time_boot_ms` × 1000 for the messages that
//! carry it. `NAV_CONTROLLER_OUTPUT` has no timestamp, so its record time (when the ground
//! station received it) is mapped onto the boot clock through the chosen attitude messages:
//! it is interpolated, on record time, between the boot times of the attitude messages just
//! before and just after it *in the file*; before the first or after the last one, the nearest
//! one's offset `boot − record` is applied. File order is the vehicle's send order (a MAVLink
//! link is first-in first-out), which stays true when a radio link delivers in bursts: in
//! `vtol.tlog` a quarter second of vehicle time can arrive within 40 ms, and one global offset
//! (or any offset fitted on record time alone) would put neighbouring messages at the same
//! instant. Bracketing also survives vehicle reboots and ground-station clock drift.

mod frames;
mod outputs;
mod params;

use std::collections::BTreeMap;

use mavlink::Message;
use mavlink::dialects::common::{
    ACTUATOR_OUTPUT_STATUS_DATA, ATTITUDE_DATA, ATTITUDE_QUATERNION_DATA, ATTITUDE_TARGET_DATA,
    AttitudeTargetTypemask, MavAutopilot, MavMessage, NAV_CONTROLLER_OUTPUT_DATA,
    SERVO_OUTPUT_RAW_DATA,
};

use crate::error::LogError;
use crate::flight::{
    AttitudeRecord, FlightData, LogDetails, LogFormat, SetpointRecord, available_list,
    plausible_quaternion,
};
pub use frames::TlogStats;
pub(crate) use frames::looks_like_tlog;
pub use outputs::{ServoPortWidth, place_servo_outputs, unwrap_u32 as unwrap_wrapped_us};
pub use params::decode_param_value;

/// A backwards jump in `time_boot_ms` larger than this is taken as a vehicle reboot.
const REBOOT_JUMP_US: u64 = 1_000_000;
const MICROS_PER_MILLI: u64 = 1000;
const MICROS_PER_SECOND: f64 = 1e6;

/// A message with its position in the file, tlog record time and sender.
struct Sent<T> {
    seq: u64,
    record_us: u64,
    sender: (u8, u8),
    message: T,
}

#[derive(Default)]
struct Collected {
    names: BTreeMap<&'static str, u64>,
    vehicle: Option<(u8, u8)>,
    frames_by_sender: BTreeMap<(u8, u8), u64>,
    attitude: Vec<Sent<ATTITUDE_DATA>>,
    quaternion: Vec<Sent<ATTITUDE_QUATERNION_DATA>>,
    target: Vec<Sent<ATTITUDE_TARGET_DATA>>,
    nav: Vec<Sent<NAV_CONTROLLER_OUTPUT_DATA>>,
    actuator_status: Vec<Sent<ACTUATOR_OUTPUT_STATUS_DATA>>,
    servo: Vec<Sent<SERVO_OUTPUT_RAW_DATA>>,
    /// First heartbeat of each sender: `MAV_TYPE` and autopilot.
    heartbeats: BTreeMap<(u8, u8), (u8, MavAutopilot)>,
    parameters: Vec<params::SentParameter>,
    first_record_us: Option<u64>,
    last_record_us: u64,
    decoded: u64,
}

impl Collected {
    fn visit(&mut self, record: frames::TlogRecord) {
        let sender = (record.system, record.component);
        *self.names.entry(record.message.message_name()).or_default() += 1;
        *self.frames_by_sender.entry(sender).or_default() += 1;
        self.first_record_us.get_or_insert(record.time_us);
        self.last_record_us = self.last_record_us.max(record.time_us);
        let record_us = record.time_us;
        let seq = self.decoded;
        self.decoded += 1;
        match record.message {
            MavMessage::HEARTBEAT(hb) => {
                if self.vehicle.is_none() && hb.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID {
                    self.vehicle = Some(sender);
                }
                self.heartbeats
                    .entry(sender)
                    .or_insert((hb.mavtype as u8, hb.autopilot));
            }
            MavMessage::PARAM_VALUE(message) => {
                self.parameters
                    .extend(params::SentParameter::from_message(sender, &message));
            }
            MavMessage::ATTITUDE(message) => self.attitude.push(Sent {
                seq,
                record_us,
                sender,
                message,
            }),
            MavMessage::ATTITUDE_QUATERNION(message) => self.quaternion.push(Sent {
                seq,
                record_us,
                sender,
                message,
            }),
            MavMessage::ATTITUDE_TARGET(message) => self.target.push(Sent {
                seq,
                record_us,
                sender,
                message,
            }),
            MavMessage::NAV_CONTROLLER_OUTPUT(message) => self.nav.push(Sent {
                seq,
                record_us,
                sender,
                message,
            }),
            MavMessage::ACTUATOR_OUTPUT_STATUS(message) => self.actuator_status.push(Sent {
                seq,
                record_us,
                sender,
                message,
            }),
            MavMessage::SERVO_OUTPUT_RAW(message) => self.servo.push(Sent {
                seq,
                record_us,
                sender,
                message,
            }),
            _ => {}
        }
    }

    /// The sender of the most attitude messages, for logs without an autopilot heartbeat.
    fn busiest_attitude_sender(&self) -> Option<(u8, u8)> {
        let mut counts: BTreeMap<(u8, u8), u64> = BTreeMap::new();
        for sender in self.attitude.iter().map(|s| s.sender) {
            *counts.entry(sender).or_default() += 1;
        }
        for sender in self.quaternion.iter().map(|s| s.sender) {
            *counts.entry(sender).or_default() += 1;
        }
        counts
            .into_iter()
            .max_by_key(|&(sender, count)| (count, std::cmp::Reverse(sender)))
            .map(|(sender, _)| sender)
    }
}

fn boot_us(time_boot_ms: u32) -> u64 {
    u64::from(time_boot_ms) * MICROS_PER_MILLI
}

/// Reads a MAVLink tlog (MAVLink 1 and 2 frames, freely mixed).
///
/// Errors: [`LogError::NotTlog`] when not a single valid MAVLink record is found. Garbage,
/// bad CRCs, unknown message ids and a truncated tail are counted in `skipped` and in
/// [`TlogStats`].
pub fn read_tlog(bytes: &[u8]) -> Result<FlightData, LogError> {
    let mut data = FlightData::new(LogFormat::Tlog);
    let mut collected = Collected::default();
    let stats = frames::walk(bytes, &mut data.warnings, |r| collected.visit(r));
    if stats.frames == 0 {
        return Err(LogError::NotTlog {
            reason: format!(
                "no CRC-valid MAVLink record in {} bytes ({} garbage bytes, {} frames with \
                 unknown ids, {} bad CRCs)",
                bytes.len(),
                stats.garbage_bytes,
                stats.unknown_message_ids.values().sum::<u64>(),
                stats.bad_crc
            ),
        });
    }
    data.skipped = stats.skipped();
    data.duration_s = collected.first_record_us.map_or(0.0, |first| {
        collected.last_record_us.saturating_sub(first) as f64 / MICROS_PER_SECOND
    });
    let unknown: Vec<(String, u64)> = stats
        .unknown_message_ids
        .iter()
        .map(|(id, count)| (format!("unknown id {id}"), *count))
        .collect();
    data.available = available_list(
        collected
            .names
            .iter()
            .map(|(n, c)| (*n, *c))
            .chain(unknown.iter().map(|(n, c)| (n.as_str(), *c))),
    );
    describe_damage(&stats, &mut data.warnings);

    let vehicle = match collected.vehicle {
        Some(vehicle) => Some(vehicle),
        None => {
            let guess = collected.busiest_attitude_sender();
            if let Some((system, component)) = guess {
                data.warnings.push(format!(
                    "no HEARTBEAT from an autopilot; taking system {system} component \
                     {component}, the sender of the most attitude messages, as the vehicle"
                ));
            }
            guess
        }
    };
    if let Some(vehicle) = vehicle {
        data.system_id = Some(vehicle.0);
        data.component_id = Some(vehicle.1);
        let own = collected
            .frames_by_sender
            .get(&vehicle)
            .copied()
            .unwrap_or(0);
        data.ignored = stats.frames - own;
        if data.ignored > 0 {
            let others: Vec<String> = collected
                .frames_by_sender
                .iter()
                .filter(|(sender, _)| **sender != vehicle)
                .map(|((s, c), n)| format!("{s}/{c}: {n}"))
                .collect();
            data.warnings.push(format!(
                "vehicle is system {} component {}; {} frames from other senders ignored \
                 (system/component: frames — {})",
                vehicle.0,
                vehicle.1,
                data.ignored,
                others.join(", ")
            ));
        }
        let heartbeat = collected.heartbeats.get(&vehicle).copied();
        data.vehicle_type = heartbeat.map(|(mav_type, _)| mav_type);
        data.parameters = params::vehicle_parameters(
            &collected.parameters,
            vehicle,
            heartbeat.map(|(_, autopilot)| autopilot),
        );
        let clock = attitude(&collected, vehicle, &mut data);
        setpoint(&collected, vehicle, &clock, &mut data);
        let status: Vec<_> = collected
            .actuator_status
            .iter()
            .filter(|s| s.sender == vehicle)
            .collect();
        let servo: Vec<_> = collected
            .servo
            .iter()
            .filter(|s| s.sender == vehicle)
            .collect();
        outputs::read_outputs(&status, &servo, &clock, &mut data);
    }
    data.details = LogDetails::Tlog(stats);
    Ok(data.finish())
}

fn describe_damage(stats: &TlogStats, warnings: &mut Vec<String>) {
    if !stats.unknown_message_ids.is_empty() {
        let ids: Vec<String> = stats
            .unknown_message_ids
            .iter()
            .map(|(id, n)| format!("{id} ({n})"))
            .collect();
        warnings.push(format!(
            "frames with message ids the common dialect does not define were skipped: {}",
            ids.join(", ")
        ));
    }
    if stats.bad_crc > 0 {
        warnings.push(format!(
            "{} frames with a bad CRC were skipped",
            stats.bad_crc
        ));
    }
    if stats.garbage_regions > 0 {
        warnings.push(format!(
            "{} bytes in {} stretches were not MAVLink records and were skipped",
            stats.garbage_bytes, stats.garbage_regions
        ));
    }
    if stats.truncated_tail {
        warnings.push("the file ends inside a record (truncated log)".to_owned());
    }
}

/// A point of the boot clock: a time-stamped message's file position, record and boot time.
#[derive(Debug, Clone, Copy)]
struct ClockPoint {
    seq: u64,
    record_us: u64,
    boot_us: u64,
}

/// Record time → boot time for untimed messages, from the time-stamped attitude stream.
struct BootClock {
    /// In file order.
    points: Vec<ClockPoint>,
}

impl BootClock {
    /// The boot time of an untimed message at file position `seq`, received at `record_us`.
    fn boot_us(&self, seq: u64, record_us: u64) -> Option<u64> {
        let after = self.points.partition_point(|p| p.seq < seq);
        let before = after.checked_sub(1).and_then(|i| self.points.get(i));
        let boot = |p: &ClockPoint, offset: i128| i128::from(p.boot_us) + offset;
        let estimate = match (before, self.points.get(after)) {
            (Some(b), Some(a)) if a.record_us > b.record_us => {
                let span = i128::from(a.record_us - b.record_us);
                let into = (i128::from(record_us) - i128::from(b.record_us)).clamp(0, span);
                boot(
                    b,
                    (i128::from(a.boot_us) - i128::from(b.boot_us)) * into / span,
                )
            }
            (Some(b), Some(a)) => boot(b, (i128::from(a.boot_us) - i128::from(b.boot_us)) / 2),
            (Some(b), None) => boot(b, i128::from(record_us) - i128::from(b.record_us)),
            (None, Some(a)) => boot(a, i128::from(record_us) - i128::from(a.record_us)),
            (None, None) => return None,
        };
        u64::try_from(estimate).ok()
    }
}

/// Fills the attitude and returns the boot clock measured on it.
fn attitude(collected: &Collected, vehicle: (u8, u8), data: &mut FlightData) -> BootClock {
    let euler: Vec<&Sent<ATTITUDE_DATA>> = collected
        .attitude
        .iter()
        .filter(|s| s.sender == vehicle)
        .collect();
    let quaternion: Vec<&Sent<ATTITUDE_QUATERNION_DATA>> = collected
        .quaternion
        .iter()
        .filter(|s| s.sender == vehicle)
        .collect();
    let points: Vec<ClockPoint>;
    if !quaternion.is_empty() && quaternion.len() >= euler.len() {
        let mut rejected = 0_u64;
        for s in &quaternion {
            let m = &s.message;
            match plausible_quaternion([m.q1, m.q2, m.q3, m.q4]) {
                Some(q) => data.attitude.push(AttitudeRecord {
                    time_us: boot_us(m.time_boot_ms),
                    q: Some(q),
                    euler: None,
                    rates: Some([m.rollspeed, m.pitchspeed, m.yawspeed]),
                }),
                None => rejected += 1,
            }
        }
        if rejected > 0 {
            data.skipped += rejected;
            data.warnings.push(format!(
                "{rejected} ATTITUDE_QUATERNION messages with an unusable quaternion skipped"
            ));
        }
        data.attitude_source = Some("ATTITUDE_QUATERNION".into());
        points = quaternion
            .iter()
            .map(|s| ClockPoint {
                seq: s.seq,
                record_us: s.record_us,
                boot_us: boot_us(s.message.time_boot_ms),
            })
            .collect();
    } else if !euler.is_empty() {
        for s in &euler {
            let m = &s.message;
            data.attitude.push(AttitudeRecord {
                time_us: boot_us(m.time_boot_ms),
                q: None,
                euler: Some([m.roll, m.pitch, m.yaw]),
                rates: Some([m.rollspeed, m.pitchspeed, m.yawspeed]),
            });
        }
        data.attitude_source = Some("ATTITUDE".into());
        points = euler
            .iter()
            .map(|s| ClockPoint {
                seq: s.seq,
                record_us: s.record_us,
                boot_us: boot_us(s.message.time_boot_ms),
            })
            .collect();
    } else {
        points = Vec::new();
    }
    let jumps = points
        .windows(2)
        .filter(|w| w[0].boot_us > w[1].boot_us + REBOOT_JUMP_US)
        .count();
    if jumps > 0 {
        data.warnings.push(format!(
            "time_boot_ms goes backwards by more than {} s {jumps} times in file order (late \
             delivery, or a vehicle reboot whose records are then sorted together)",
            REBOOT_JUMP_US as f64 / MICROS_PER_SECOND
        ));
    }
    BootClock { points }
}

fn setpoint(collected: &Collected, vehicle: (u8, u8), clock: &BootClock, data: &mut FlightData) {
    let ignore = AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE;
    let targets: Vec<&Sent<ATTITUDE_TARGET_DATA>> = collected
        .target
        .iter()
        .filter(|s| s.sender == vehicle)
        .collect();
    let mut unusable = 0_u64;
    for s in &targets {
        let m = &s.message;
        match plausible_quaternion(m.q).filter(|_| !m.type_mask.contains(ignore)) {
            Some(q) => data.setpoint.push(SetpointRecord {
                time_us: boot_us(m.time_boot_ms),
                q: Some(q),
                euler: None,
                thrust: Some(m.thrust).filter(|t| t.is_finite()),
            }),
            None => unusable += 1,
        }
    }
    if unusable > 0 {
        data.warnings.push(format!(
            "{unusable} ATTITUDE_TARGET messages flagged attitude-ignored or without a usable \
             quaternion were left out"
        ));
    }
    if !data.setpoint.is_empty() {
        data.setpoint_source = Some("ATTITUDE_TARGET (q)".into());
        return;
    }
    let nav: Vec<&Sent<NAV_CONTROLLER_OUTPUT_DATA>> = collected
        .nav
        .iter()
        .filter(|s| s.sender == vehicle)
        .collect();
    if nav.is_empty() {
        return;
    }
    let mut unmapped = 0_u64;
    for s in &nav {
        let Some(time_us) = clock.boot_us(s.seq, s.record_us) else {
            unmapped += 1;
            continue;
        };
        let m = &s.message;
        data.setpoint.push(SetpointRecord {
            time_us,
            q: None,
            euler: Some([m.nav_roll.to_radians(), m.nav_pitch.to_radians(), f32::NAN]),
            thrust: None,
        });
    }
    if unmapped > 0 {
        data.skipped += unmapped;
        data.warnings.push(format!(
            "{unmapped} NAV_CONTROLLER_OUTPUT messages could not be placed on the boot clock \
             (no attitude messages to measure it on)"
        ));
    }
    if !data.setpoint.is_empty() {
        data.setpoint_source =
            Some("NAV_CONTROLLER_OUTPUT (nav_roll/nav_pitch, yaw from measured)".into());
    }
}

#[cfg(test)]
mod tests;
