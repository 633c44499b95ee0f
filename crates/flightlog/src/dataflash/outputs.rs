//! `RCOU`: the PWM pulse width ArduPilot wrote to each servo output, `C1`..`C14` (µs), one
//! stream as logged, before any airframe mapping (which output drives which motor is the
//! airframe's business; the log's `SERVOn_FUNCTION` parameters say it for ArduPilot).

use super::fields::Layout;
use crate::flight::{FlightData, OutputRecord, OutputStream, OutputUnit};

/// The most channels looked for (`C1`..`C32`; ArduCopter 4.x logs 14 in `RCOU`).
const MAX_CHANNELS: usize = 32;

pub(super) fn read_outputs(rcou: &[(&Layout, &[u8])], data: &mut FlightData) {
    let mut unusable = 0_u64;
    let mut records = Vec::with_capacity(rcou.len());
    for (layout, payload) in rcou {
        let values: Vec<f32> = (1..=MAX_CHANNELS)
            .map_while(|c| layout.field(&format!("C{c}")))
            .map(|field| match field.number(payload) {
                // 0 µs is an output that is not driven, as in `SERVO_OUTPUT_RAW`.
                Some(pwm) if pwm > 0.0 => pwm as f32,
                _ => f32::NAN,
            })
            .collect();
        match layout.time_us(payload) {
            Some(time_us) if !values.is_empty() => records.push(OutputRecord { time_us, values }),
            _ => unusable += 1,
        }
    }
    if unusable > 0 {
        data.skipped += unusable;
        data.warnings.push(format!(
            "{unusable} RCOU records without a time or C1.. channels were skipped"
        ));
    }
    let channels = records.iter().map(|r| r.values.len()).max().unwrap_or(0);
    if channels > 0 {
        data.outputs.push(OutputStream {
            source: format!("RCOU (C1..C{channels})"),
            unit: OutputUnit::Pwm,
            records,
        });
    }
}
