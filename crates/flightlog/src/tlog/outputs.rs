//! The motor outputs of a tlog: `ACTUATOR_OUTPUT_STATUS` (PX4, up to 32 actuators, flagged by
//! its `active` mask) first, then `SERVO_OUTPUT_RAW` (PWM µs, eight per `port`: port 0 is
//! outputs 1–8, port 1 outputs 9–16, …; a 0 is an unused output).
//!
//! `SERVO_OUTPUT_RAW.time_usec` is 32 bits and wraps after 71 minutes; each is placed on the
//! boot clock at the wrap nearest to where the attitude stream's clock puts its record.

use std::collections::BTreeMap;

use mavlink::dialects::common::{ACTUATOR_OUTPUT_STATUS_DATA, SERVO_OUTPUT_RAW_DATA};

use super::{BootClock, Sent};
use crate::flight::{FlightData, OutputRecord, OutputStream, OutputUnit};

/// Outputs per `SERVO_OUTPUT_RAW` port (the fields this dialect decodes).
const SERVOS_PER_PORT: usize = 8;
/// Highest port placed (ports 0–3: 32 outputs, `ACTUATOR_OUTPUT_STATUS`'s width).
const MAX_PORT: usize = 3;

pub(super) fn read_outputs(
    status: &[&Sent<ACTUATOR_OUTPUT_STATUS_DATA>],
    servo: &[&Sent<SERVO_OUTPUT_RAW_DATA>],
    clock: &BootClock,
    data: &mut FlightData,
) {
    if !status.is_empty() {
        let records = status
            .iter()
            .map(|s| OutputRecord {
                time_us: s.message.time_usec,
                values: s
                    .message
                    .actuator
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| {
                        if s.message.active & (1 << i) != 0 {
                            v
                        } else {
                            f32::NAN
                        }
                    })
                    .collect(),
            })
            .collect();
        data.outputs.push(OutputStream {
            source: "ACTUATOR_OUTPUT_STATUS (actuator)".into(),
            unit: OutputUnit::Detect,
            records,
        });
    }
    let mut by_time: BTreeMap<u64, Vec<f32>> = BTreeMap::new();
    let mut unplaced = 0_u64;
    for s in servo {
        let m = &s.message;
        let time_us = unwrap_u32(m.time_usec, clock.boot_us(s.seq, s.record_us));
        let values = by_time
            .entry(time_us)
            .or_insert_with(|| vec![f32::NAN; (MAX_PORT + 1) * SERVOS_PER_PORT]);
        if !place_servo_outputs(m, values) {
            unplaced += 1;
        }
    }
    if unplaced > 0 {
        data.warnings.push(format!(
            "{unplaced} SERVO_OUTPUT_RAW messages of a port above {MAX_PORT} were left out"
        ));
    }
    if !by_time.is_empty() {
        data.outputs.push(OutputStream {
            source: "SERVO_OUTPUT_RAW (servoN_raw)".into(),
            unit: OutputUnit::Pwm,
            records: by_time
                .into_iter()
                .map(|(time_us, values)| OutputRecord { time_us, values })
                .collect(),
        });
    }
}

/// Writes one `SERVO_OUTPUT_RAW`'s eight PWM values into `values` (per output channel, channel
/// 1 first) at its port's place, NaN for an unused (0) output; `false`, writing nothing, when
/// the port lies beyond `values`. The one decoding of the message, for the log reader and the
/// live daemon alike.
pub fn place_servo_outputs(m: &SERVO_OUTPUT_RAW_DATA, values: &mut [f32]) -> bool {
    let base = usize::from(m.port) * SERVOS_PER_PORT;
    let Some(slots) = values.get_mut(base..base + SERVOS_PER_PORT) else {
        return false;
    };
    let raw = [
        m.servo1_raw,
        m.servo2_raw,
        m.servo3_raw,
        m.servo4_raw,
        m.servo5_raw,
        m.servo6_raw,
        m.servo7_raw,
        m.servo8_raw,
    ];
    for (slot, pwm) in slots.iter_mut().zip(raw) {
        *slot = if pwm == 0 { f32::NAN } else { f32::from(pwm) };
    }
    true
}

/// The 64-bit time of a wrapping 32-bit µs stamp (`SERVO_OUTPUT_RAW.time_usec`): the wrap
/// nearest `estimate_us`, or the stamp itself without an estimate.
pub fn unwrap_u32(stamp: u32, estimate_us: Option<u64>) -> u64 {
    let Some(estimate) = estimate_us else {
        return u64::from(stamp);
    };
    let period = 1u64 << 32;
    let base = estimate - estimate % period + u64::from(stamp);
    [
        base.checked_sub(period),
        Some(base),
        base.checked_add(period),
    ]
    .into_iter()
    .flatten()
    .min_by_key(|t| t.abs_diff(estimate))
    .unwrap_or(base)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wrapped_stamp_lands_next_to_the_attitude_clock() {
        let period = 1u64 << 32;
        assert_eq!(unwrap_u32(5, None), 5);
        assert_eq!(unwrap_u32(1000, Some(period + 900)), period + 1000);
        // Just before a wrap, the stamp still belongs to the period before the estimate's.
        assert_eq!(unwrap_u32(u32::MAX, Some(period + 10)), period - 1);
        assert_eq!(unwrap_u32(7, Some(3)), 7);
    }
}
