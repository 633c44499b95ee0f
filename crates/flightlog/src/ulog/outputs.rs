//! The motor outputs of a ULog: `actuator_motors` (normalised, what the allocation asked of
//! each motor) first, then `actuator_outputs` instance 0 (the values written to the outputs:
//! PWM µs on PWM outputs), each as logged, before any airframe mapping; and what the allocation
//! was asked for, `vehicle_torque_setpoint` and `vehicle_thrust_setpoint` instance 0 (PX4's
//! default logging profile writes these at 50 Hz and `actuator_motors` at 10 Hz).

use super::parse::UlogFile;
use super::{samples, timed_vectors};
use crate::flight::{FlightData, OutputRecord, OutputStream, OutputUnit, pair_control_setpoints};

/// The most array entries looked for (`ACTUATOR_OUTPUT_STATUS`'s width; PX4 logs 12 and 16).
const MAX_ENTRIES: usize = 32;

pub(super) fn read_outputs(file: &UlogFile<'_>, data: &mut FlightData) {
    let streams = [
        ("actuator_motors", "control", None, OutputUnit::Normalized),
        (
            "actuator_outputs",
            "output",
            Some("noutputs"),
            OutputUnit::Detect,
        ),
    ];
    for (topic, array, count_field, unit) in streams {
        let mut unusable = 0_u64;
        let mut records = Vec::new();
        for (layout, payload) in samples(file, topic) {
            let time = layout.timestamp_field().and_then(|f| f.unsigned(payload));
            let mut values: Vec<f32> = (0..MAX_ENTRIES)
                .map_while(|i| layout.field(&format!("{array}[{i}]")))
                .map(|field| field.float(payload).unwrap_or(f32::NAN))
                .collect();
            let count = count_field
                .and_then(|name| layout.field(name))
                .and_then(|f| f.unsigned(payload));
            if let Some(n) = count {
                let n = (n as usize).min(values.len());
                values[n..].fill(f32::NAN);
            }
            match time {
                Some(time_us) if !values.is_empty() => {
                    records.push(OutputRecord { time_us, values })
                }
                _ => unusable += 1,
            }
        }
        if unusable > 0 {
            data.skipped += unusable;
            data.warnings.push(format!(
                "{unusable} {topic} samples without a timestamp or a {array} array were skipped"
            ));
        }
        if !records.is_empty() {
            data.outputs.push(OutputStream {
                source: format!("{topic} ({array})"),
                unit,
                records,
            });
        }
    }
}

/// The torque setpoints paired with the thrust setpoints (see
/// [`crate::flight::pair_control_setpoints`]).
pub(super) fn read_control_setpoints(file: &UlogFile<'_>, data: &mut FlightData) {
    let (mut torque, bad_torque) = timed_vectors(file, "vehicle_torque_setpoint");
    let (mut thrust, bad_thrust) = timed_vectors(file, "vehicle_thrust_setpoint");
    torque.dedup_by_key(|(t, _)| *t);
    thrust.dedup_by_key(|(t, _)| *t);
    let unusable = bad_torque + bad_thrust;
    if unusable > 0 {
        data.skipped += unusable;
        data.warnings.push(format!(
            "{unusable} vehicle_torque_setpoint / vehicle_thrust_setpoint samples without a \
             timestamp or an xyz array were skipped"
        ));
    }
    data.control_setpoints = pair_control_setpoints(&torque, &thrust);
}
