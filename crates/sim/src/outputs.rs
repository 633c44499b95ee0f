//! Which autopilot output drives which rotor, and what the output's values mean: the
//! airframe's `[outputs]` table. Every command source (MAVLink `SERVO_OUTPUT_RAW` and
//! `ACTUATOR_OUTPUT_STATUS`, PX4's `actuator_motors` and `actuator_outputs`) is mapped to
//! per-rotor normalised commands through it, so the detector never guesses a wiring.
//!
//! ```toml
//! [outputs]
//! channels = [1, 2, 3, 4]   # output channel (1-based) of motor 1, 2, …; default: motor i on i
//! pwm_min_us = 1000         # PWM at zero command (default 1000)
//! pwm_max_us = 2000         # PWM at full command (default 2000)
//! thrust_expo = 0.65        # thrust curve of the commands: u = (1 − e)·c + e·c² (default 0)
//! ```
//!
//! `thrust_expo` is ArduPilot's `MOT_THST_EXPO` (0.65 by default there); PX4's
//! `actuator_motors` are thrust already (0). Only the severity estimate of a degraded rotor
//! reads it.

use serde::{Deserialize, Serialize};

/// The airframe's output mapping. See the module documentation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputMap {
    /// Output channel (1-based) of each motor, motor 1 first; empty: motor i on output i.
    pub channels: Vec<usize>,
    /// PWM pulse at zero command, µs.
    pub pwm_min_us: f64,
    /// PWM pulse at full command, µs.
    pub pwm_max_us: f64,
    /// The commands' thrust curve `e`: a command `c` asks for thrust share
    /// `(1 − e)·c + e·c²`.
    pub thrust_expo: f64,
}

impl Default for OutputMap {
    fn default() -> Self {
        Self {
            channels: Vec::new(),
            pwm_min_us: 1000.0,
            pwm_max_us: 2000.0,
            thrust_expo: 0.0,
        }
    }
}

/// Values above this are PWM pulse widths, not normalised commands (for sources that carry
/// either).
pub const PWM_DETECT_ABOVE: f32 = 10.0;

impl OutputMap {
    /// Checks the table against an airframe of `rotors` rotors.
    pub fn validate(&self, rotors: usize) -> Result<(), String> {
        if !self.channels.is_empty() {
            if self.channels.len() != rotors {
                return Err(format!(
                    "outputs.channels names {} channels for {rotors} motors",
                    self.channels.len()
                ));
            }
            let mut seen = self.channels.clone();
            seen.sort_unstable();
            seen.dedup();
            if seen.len() != rotors || seen.first() == Some(&0) {
                return Err(format!(
                    "outputs.channels {:?}: each motor needs its own channel, numbered from 1",
                    self.channels
                ));
            }
        }
        let (lo, hi) = (self.pwm_min_us, self.pwm_max_us);
        if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && hi > lo + 100.0) {
            return Err(format!(
                "outputs.pwm_min_us {lo} / pwm_max_us {hi}: need 0 ≤ min and max ≥ min + 100"
            ));
        }
        if !(0.0..=1.0).contains(&self.thrust_expo) {
            return Err(format!(
                "outputs.thrust_expo {}: must lie in [0, 1]",
                self.thrust_expo
            ));
        }
        Ok(())
    }

    /// The output index (0-based) of motor `rotor` (0-based).
    pub fn channel_of(&self, rotor: usize) -> usize {
        self.channels
            .get(rotor)
            .map_or(rotor, |c| c.saturating_sub(1))
    }

    /// Per-rotor normalised commands from one output sample (`values` per channel, channel 1
    /// first, NaN where absent), writing `rotors` values into `out`. `pwm` says the values
    /// are PWM µs, `None` that each value's size says (see [`PWM_DETECT_ABOVE`]). Returns
    /// `false` if a rotor's channel is missing or NaN: the sample then carries no commands.
    pub fn commands(&self, values: &[f32], pwm: Option<bool>, out: &mut [f64]) -> bool {
        for (rotor, slot) in out.iter_mut().enumerate() {
            let Some(&v) = values.get(self.channel_of(rotor)) else {
                return false;
            };
            if !v.is_finite() {
                return false;
            }
            let is_pwm = pwm.unwrap_or(v > PWM_DETECT_ABOVE);
            *slot = if is_pwm {
                (f64::from(v) - self.pwm_min_us) / (self.pwm_max_us - self.pwm_min_us)
            } else {
                f64::from(v)
            };
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pwm_and_normalised_values_map_through_the_channels() {
        let map = OutputMap {
            channels: vec![3, 1, 2],
            ..OutputMap::default()
        };
        map.validate(3).unwrap();
        let mut out = [0.0; 3];
        assert!(map.commands(&[1500.0, 1250.0, 2000.0], Some(true), &mut out));
        assert_eq!(out, [1.0, 0.5, 0.25]);
        assert!(map.commands(&[0.5, 0.25, 1.0], None, &mut out));
        assert_eq!(out, [1.0, 0.5, 0.25]);
        assert!(!map.commands(&[0.5, f32::NAN, 1.0], None, &mut out));
        assert!(
            !map.commands(&[0.5, 0.4], None, &mut out),
            "channel 3 missing"
        );
    }

    #[test]
    fn bad_tables_are_refused_with_the_reason() {
        let twice = OutputMap {
            channels: vec![1, 1],
            ..OutputMap::default()
        };
        assert!(twice.validate(2).unwrap_err().contains("own channel"));
        assert!(OutputMap::default().validate(4).is_ok());
        let short = OutputMap {
            channels: vec![1],
            ..OutputMap::default()
        };
        assert!(short.validate(2).unwrap_err().contains("1 channels for 2"));
        let range = OutputMap {
            pwm_max_us: 1000.0,
            ..OutputMap::default()
        };
        assert!(range.validate(2).is_err());
        let curve = OutputMap {
            thrust_expo: 1.5,
            ..OutputMap::default()
        };
        assert!(curve.validate(2).unwrap_err().contains("thrust_expo"));
    }
}
