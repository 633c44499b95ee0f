//! MCAP to [`FlightData`]: the existing [`read_mcap`] does the work, this only reshapes it.

use crate::error::LogError;
use crate::flight::{
    AttitudeRecord, FaultMarker, FlightData, LogFormat, SetpointRecord, attach_rates,
    available_list, plausible_quaternion,
};
use crate::msgs::Px4Message;
use crate::reader::{Px4Log, read_mcap};

/// The JSON topic our simulator writes fault onsets to (ground truth, one message per fault).
pub const FAULT_EVENTS_TOPIC: &str = "/rotorfdi/fault_events";

const NANOS_PER_SECOND: f64 = 1e9;
const MICROS_PER_SECOND: f64 = 1e6;

pub(super) fn read(bytes: &[u8]) -> Result<FlightData, LogError> {
    let log = read_mcap(bytes)?;
    let mut data = FlightData::new(LogFormat::Mcap);
    data.duration_s = duration_s(bytes, &log);
    data.available = available_list(
        log.topics
            .iter()
            .map(|t| (t.topic.as_str(), t.message_count)),
    );
    data.skipped = log.skipped;
    data.warnings.clone_from(&log.warnings);

    let topic_of = |message: Px4Message| {
        log.topics
            .iter()
            .find(|t| t.used && Px4Message::from_schema_name(&t.schema_name) == Some(message))
            .map(|t| t.topic.clone())
    };

    let mut invalid = 0_u64;
    data.attitude = log
        .attitude
        .iter()
        .filter_map(|m| {
            let q = plausible_quaternion(m.q);
            invalid += u64::from(q.is_none());
            q.map(|q| AttitudeRecord {
                time_us: m.timestamp,
                q: Some(q),
                euler: None,
                rates: None,
            })
        })
        .collect();
    if !data.attitude.is_empty() {
        let attitude_topic = topic_of(Px4Message::Attitude).unwrap_or_default();
        data.attitude_source = Some(match topic_of(Px4Message::AngularVelocity) {
            Some(rates_topic) if !log.angular_velocity.is_empty() => {
                let rates: Vec<(u64, [f32; 3])> = log
                    .angular_velocity
                    .iter()
                    .map(|m| (m.timestamp, m.xyz))
                    .collect();
                attach_rates(&mut data.attitude, &rates);
                format!("{attitude_topic} + {rates_topic}")
            }
            _ => attitude_topic,
        });
    }

    let mut with_euler = false;
    data.setpoint = log
        .attitude_setpoint
        .iter()
        .filter_map(|m| {
            let euler = match (m.roll_body, m.pitch_body, m.yaw_body) {
                (Some(r), Some(p), Some(y)) => Some([r, p, y]),
                _ => None,
            };
            with_euler |= euler.is_some();
            let q = plausible_quaternion(m.q_d);
            invalid += u64::from(q.is_none() && euler.is_none());
            (q.is_some() || euler.is_some()).then_some(SetpointRecord {
                time_us: m.timestamp,
                q,
                euler,
                thrust: super::thrust_norm(m.thrust_body),
            })
        })
        .collect();
    if !data.setpoint.is_empty() {
        let topic = topic_of(Px4Message::AttitudeSetpoint).unwrap_or_default();
        let fields = if with_euler {
            "q_d, roll/pitch/yaw_body"
        } else {
            "q_d"
        };
        data.setpoint_source = Some(format!("{topic} ({fields})"));
    }
    if invalid > 0 {
        data.skipped += invalid;
        data.warnings.push(format!(
            "{invalid} attitude or setpoint messages without a usable quaternion were left out"
        ));
    }

    data.fault_markers = fault_markers(&log);
    data.outputs = outputs(&log, &topic_of);
    let torque: Vec<_> = log
        .torque_setpoint
        .iter()
        .map(|m| (m.timestamp, m.xyz))
        .collect();
    let thrust: Vec<_> = log
        .thrust_setpoint
        .iter()
        .map(|m| (m.timestamp, m.xyz))
        .collect();
    data.control_setpoints = super::pair_control_setpoints(&torque, &thrust);
    Ok(data.finish())
}

/// The motor outputs: `ActuatorMotors` (normalised, up to 12 motors) first, then
/// `ActuatorOutputs` (raw outputs, up to 16; PWM on a real PX4, 0–1 from our simulator).
fn outputs(
    log: &Px4Log,
    topic_of: &dyn Fn(Px4Message) -> Option<String>,
) -> Vec<super::OutputStream> {
    use super::{OutputRecord, OutputStream, OutputUnit};
    let mut streams = Vec::new();
    if !log.actuator_motors.is_empty() {
        streams.push(OutputStream {
            source: format!(
                "{} (control)",
                topic_of(Px4Message::ActuatorMotors).unwrap_or_default()
            ),
            unit: OutputUnit::Normalized,
            records: log
                .actuator_motors
                .iter()
                .map(|m| OutputRecord {
                    time_us: m.timestamp,
                    values: m.control.to_vec(),
                })
                .collect(),
        });
    }
    if !log.actuator_outputs.is_empty() {
        streams.push(OutputStream {
            source: format!(
                "{} (output)",
                topic_of(Px4Message::ActuatorOutputs).unwrap_or_default()
            ),
            unit: OutputUnit::Detect,
            records: log
                .actuator_outputs
                .iter()
                .map(|m| {
                    let n = (m.noutputs as usize).min(m.output.len());
                    let mut values = m.output.to_vec();
                    values[n..].fill(f32::NAN);
                    OutputRecord {
                        time_us: m.timestamp,
                        values,
                    }
                })
                .collect(),
        });
    }
    streams
}

/// Messages on [`FAULT_EVENTS_TOPIC`], at their `timestamp_us` field (else the log time).
fn fault_markers(log: &Px4Log) -> Vec<FaultMarker> {
    log.json
        .iter()
        .filter(|(topic, _, _)| topic == FAULT_EVENTS_TOPIC)
        .map(|(_, log_time_us, value)| FaultMarker {
            time_us: value
                .get("timestamp_us")
                .and_then(serde_json::Value::as_u64)
                .unwrap_or(*log_time_us),
            description: format!("fault event: {value}"),
        })
        .collect()
}

/// The summary's message time range when the file has one, else the span of the decoded
/// PX4 timestamps.
fn duration_s(bytes: &[u8], log: &Px4Log) -> f64 {
    if let Ok(Some(summary)) = mcap::Summary::read(bytes)
        && let Some(stats) = summary.stats
    {
        return stats
            .message_end_time
            .saturating_sub(stats.message_start_time) as f64
            / NANOS_PER_SECOND;
    }
    let times = log
        .attitude
        .iter()
        .map(|m| m.timestamp)
        .chain(log.attitude_setpoint.iter().map(|m| m.timestamp))
        .chain(log.angular_velocity.iter().map(|m| m.timestamp));
    let (min, max) = times.fold((u64::MAX, 0), |(lo, hi), t| (lo.min(t), hi.max(t)));
    max.saturating_sub(min) as f64 / MICROS_PER_SECOND
}
