//! The motor outputs of a ULog: `actuator_motors` (normalised, what the allocation asked of
//! each motor) first, then `actuator_outputs` instance 0 (the values written to the outputs:
//! PWM µs on PWM outputs), each as logged, before any airframe mapping.

use super::parse::UlogFile;
use super::samples;
use crate::flight::{FlightData, OutputRecord, OutputStream, OutputUnit};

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
