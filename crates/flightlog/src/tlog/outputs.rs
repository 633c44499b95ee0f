//! The motor outputs of a tlog: `ACTUATOR_OUTPUT_STATUS` (PX4, up to 32 actuators, flagged by
//! its `active` mask) first, then `SERVO_OUTPUT_RAW` (PWM µs; a 0 is an unused output).
//!
//! `SERVO_OUTPUT_RAW` has eight fields plus eight more in its MAVLink 2 extension, and senders
//! use its `port` two ways. ArduPilot fills all sixteen (outputs 1–16 on port 0, 17–32 on port
//! 1); PX4 on a Pixhawk sends MAIN on port 0 and AUX on port 1, eight each, so AUX 1 is output
//! 9. A stream is read as sixteen wide once any message of it carries outputs 9–16 in the
//! extension ([`ServoPortWidth::observe`]), and eight wide until then: the extension is empty
//! in every eight-wide sender, and a sixteen-wide sender with a motor on 9–16 fills it.
//!
//! `SERVO_OUTPUT_RAW.time_usec` is 32 bits and wraps after 71 minutes; each is placed on the
//! boot clock at the wrap nearest to where the attitude stream's clock puts its record.

use std::collections::BTreeMap;

use mavlink::dialects::common::{ACTUATOR_OUTPUT_STATUS_DATA, SERVO_OUTPUT_RAW_DATA};

use super::{BootClock, Sent};
use crate::flight::{FlightData, OutputRecord, OutputStream, OutputUnit};

/// Outputs placed from `SERVO_OUTPUT_RAW` (32, `ACTUATOR_OUTPUT_STATUS`'s width).
const MAX_SERVO_OUTPUTS: usize = 32;

/// How many outputs one `SERVO_OUTPUT_RAW` port holds in a stream (see the module essay).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ServoPortWidth {
    /// Eight per port, the extension unused (PX4's MAIN and AUX; MAVLink 1 senders).
    #[default]
    Eight,
    /// Sixteen per port, 9–16 in the extension (ArduPilot).
    Sixteen,
}

impl ServoPortWidth {
    /// Sixteen from the first message that carries an output in the extension on; never back.
    pub fn observe(&mut self, m: &SERVO_OUTPUT_RAW_DATA) {
        if extension(m).iter().any(|&pwm| pwm != 0) {
            *self = ServoPortWidth::Sixteen;
        }
    }

    /// Outputs per port.
    pub fn outputs(self) -> usize {
        match self {
            ServoPortWidth::Eight => 8,
            ServoPortWidth::Sixteen => 16,
        }
    }
}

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
    // The whole log is at hand: its width is known before the first message is placed.
    let mut width = ServoPortWidth::default();
    for s in servo {
        width.observe(&s.message);
    }
    let mut by_time: BTreeMap<u64, Vec<f32>> = BTreeMap::new();
    let mut unplaced = 0_u64;
    for s in servo {
        let m = &s.message;
        let time_us = unwrap_u32(m.time_usec, clock.boot_us(s.seq, s.record_us));
        let values = by_time
            .entry(time_us)
            .or_insert_with(|| vec![f32::NAN; MAX_SERVO_OUTPUTS]);
        if !place_servo_outputs(m, width, values) {
            unplaced += 1;
        }
    }
    if unplaced > 0 {
        let last_port = MAX_SERVO_OUTPUTS / width.outputs() - 1;
        data.warnings.push(format!(
            "{unplaced} SERVO_OUTPUT_RAW messages of a port above {last_port} \
             ({} outputs per port) were left out",
            width.outputs()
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

/// Writes one `SERVO_OUTPUT_RAW`'s PWM values into `values` (per output channel, channel 1
/// first) at its port's place for a stream of this `width`, NaN for an unused (0) output;
/// `false`, writing nothing, when the port lies beyond `values`. The one decoding of the
/// message, for the log reader and the live daemon alike.
pub fn place_servo_outputs(
    m: &SERVO_OUTPUT_RAW_DATA,
    width: ServoPortWidth,
    values: &mut [f32],
) -> bool {
    let n = width.outputs();
    let base = usize::from(m.port) * n;
    let Some(slots) = values.get_mut(base..base + n) else {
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
    ]
    .into_iter()
    .chain(extension(m));
    for (slot, pwm) in slots.iter_mut().zip(raw) {
        *slot = if pwm == 0 { f32::NAN } else { f32::from(pwm) };
    }
    true
}

/// Outputs 9–16 of a message: its MAVLink 2 extension (all 0 when a sender left it out).
fn extension(m: &SERVO_OUTPUT_RAW_DATA) -> [u16; 8] {
    [
        m.servo9_raw,
        m.servo10_raw,
        m.servo11_raw,
        m.servo12_raw,
        m.servo13_raw,
        m.servo14_raw,
        m.servo15_raw,
        m.servo16_raw,
    ]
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

    fn servo(port: u8, first: u16, with_extension: bool) -> SERVO_OUTPUT_RAW_DATA {
        let ext = |i: u16| if with_extension { first + i } else { 0 };
        SERVO_OUTPUT_RAW_DATA {
            port,
            servo1_raw: first,
            servo2_raw: first + 1,
            servo3_raw: first + 2,
            servo4_raw: first + 3,
            servo5_raw: first + 4,
            servo6_raw: first + 5,
            servo7_raw: first + 6,
            servo8_raw: first + 7,
            servo9_raw: ext(8),
            servo10_raw: ext(9),
            servo11_raw: ext(10),
            servo12_raw: ext(11),
            servo13_raw: ext(12),
            servo14_raw: ext(13),
            servo15_raw: ext(14),
            servo16_raw: ext(15),
            ..SERVO_OUTPUT_RAW_DATA::DEFAULT
        }
    }

    #[test]
    fn the_width_turns_sixteen_on_a_filled_extension_and_stays() {
        let mut width = ServoPortWidth::default();
        width.observe(&servo(0, 1000, false));
        width.observe(&servo(1, 1000, false));
        assert_eq!(width, ServoPortWidth::Eight);
        width.observe(&servo(0, 1000, true));
        assert_eq!(width, ServoPortWidth::Sixteen);
        width.observe(&servo(1, 1000, false));
        assert_eq!(width, ServoPortWidth::Sixteen);
    }

    #[test]
    fn ports_are_placed_at_their_width() {
        let mut values = [f32::NAN; MAX_SERVO_OUTPUTS];
        // PX4's AUX port: outputs 9–16 of an eight-wide stream.
        assert!(place_servo_outputs(
            &servo(1, 1100, false),
            ServoPortWidth::Eight,
            &mut values
        ));
        assert_eq!(values[8], 1100.0);
        assert_eq!(values[15], 1107.0);
        assert!(values[7].is_nan() && values[16].is_nan());
        // ArduPilot's port 1: outputs 17–32 of a sixteen-wide stream; 0 is unused.
        let mut values = [f32::NAN; MAX_SERVO_OUTPUTS];
        assert!(place_servo_outputs(
            &servo(1, 1200, false),
            ServoPortWidth::Sixteen,
            &mut values
        ));
        assert_eq!((values[16], values[23]), (1200.0, 1207.0));
        assert!(values[24].is_nan() && values[15].is_nan());
        // Beyond 32 outputs: refused, nothing written.
        assert!(!place_servo_outputs(
            &servo(2, 1300, true),
            ServoPortWidth::Sixteen,
            &mut values
        ));
        assert!(!place_servo_outputs(
            &servo(4, 1300, false),
            ServoPortWidth::Eight,
            &mut values
        ));
        assert_eq!(values.iter().filter(|v| !v.is_nan()).count(), 8);
    }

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
