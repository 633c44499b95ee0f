//! The optional third stream: the motor commands the autopilot sends, per rotor, and the
//! columns the with-commands models read from them.
//!
//! # Why commands, and which numbers
//!
//! The attitude residual says *where* thrust went missing; it says little about which of two
//! coaxial rotors took it, because both sit at the same arm and push the same way. Their yaw
//! moments are opposite, though, and the autopilot's yaw loop answers the lost reaction torque
//! by raising every rotor that spins like the failed one and lowering the others: the failed
//! rotor's command climbs (roll/pitch *and* yaw ask more of it), its partner's is held back.
//! The commands carry that sign directly, and every autopilot already streams them.
//!
//! Commands are the allocation's output normalised to 0–1 (PX4 `actuator_motors`, or a PWM
//! output mapped through the airframe's range), so their absolute level depends on the
//! vehicle's weight, battery and thrust curve. What survives those is the *spread*: each rotor's
//! command relative to the mean of all, `(c_i − c̄) / c̄`, the column `command_N` (rotor N,
//! 1-based like the motor numbering). A CG offset or a weak motor leaves a constant spread
//! pattern behind; `command_change_N` is the spread minus its own exponential average over
//! [`COMMAND_CHANGE_TAU_S`], so a model can read what changed, whatever the trim.
//!
//! # Timing
//!
//! Commands are step-wise outputs of a control loop, not a continuous signal, so they are not
//! interpolated: a grid step carries the newest command sample received at most `max_gap_s`
//! away from its time (sample-and-hold). A step with no such sample, or with invalid commands,
//! carries none ([`CommandColumns::count`] 0), and the change filter starts again from the next
//! one that does. In the order of one control cycle (attitude, then setpoint, then the outputs
//! computed from them) a step is out before its cycle's commands arrive and carries the
//! previous cycle's: commands lag by up to one period, the same in training, replay and live,
//! since all three push in that order. Commands never end an attitude segment: they are
//! optional, and a model that reads them is paired with one that does not (the detector
//! switches between the two).

use serde::{Deserialize, Serialize};

/// The most rotors a command sample can carry: MAVLink `ACTUATOR_OUTPUT_STATUS`'s 32 outputs.
/// The airframe says how many are used.
pub const MAX_COMMANDS: usize = 32;

/// Time constant of the average `command_change_N` is taken against, seconds: longer than a
/// failure's transient (a model window is 2.6–3 s), shorter than a flight's slow trim changes.
pub const COMMAND_CHANGE_TAU_S: f64 = 2.0;

/// Mean command below which the spread means nothing (motors idling or stopped).
pub const MIN_MEAN_COMMAND: f64 = 0.05;

/// Commands outside this range are not a normalised command (a PWM value not mapped, a
/// reversible motor's −1..1 range): the sample is rejected.
pub const COMMAND_RANGE: (f64, f64) = (-0.05, 1.05);

/// One sample of per-rotor motor commands, normalised 0–1, rotor 1 first.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CommandSample {
    /// Vehicle clock, seconds (the attitude streams' clock).
    pub time_s: f64,
    count: u8,
    values: [f32; MAX_COMMANDS],
}

/// Why a command sample cannot be built.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CommandError {
    #[error("{0} motor commands, but a sample holds 1 to {MAX_COMMANDS}")]
    Count(usize),
}

impl CommandSample {
    /// A sample of `commands` (rotor 1 first). Values are checked when pushed, not here, so a
    /// bad value reaches the pipeline's counters.
    pub fn new(time_s: f64, commands: &[f64]) -> Result<CommandSample, CommandError> {
        if commands.is_empty() || commands.len() > MAX_COMMANDS {
            return Err(CommandError::Count(commands.len()));
        }
        let mut values = [0.0; MAX_COMMANDS];
        for (slot, c) in values.iter_mut().zip(commands) {
            *slot = *c as f32;
        }
        Ok(CommandSample {
            time_s,
            count: commands.len() as u8,
            values,
        })
    }

    /// The commands, rotor 1 first.
    pub fn commands(&self) -> &[f32] {
        &self.values[..self.count as usize]
    }

    /// Whether every command is finite and in [`COMMAND_RANGE`] and the time is finite.
    pub fn is_valid(&self) -> bool {
        self.time_s.is_finite()
            && self.commands().iter().all(|&c| {
                let c = f64::from(c);
                c.is_finite() && (COMMAND_RANGE.0..=COMMAND_RANGE.1).contains(&c)
            })
    }
}

/// The command columns of one grid step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CommandColumns {
    /// Rotors with commands on this step; 0 when the step carries none.
    pub count: u8,
    /// `command_N`: `(c_N − c̄) / c̄`.
    pub spread: [f32; MAX_COMMANDS],
    /// `command_change_N`: the spread minus its average over [`COMMAND_CHANGE_TAU_S`].
    pub change: [f32; MAX_COMMANDS],
    /// The mean command `c̄` the spreads are relative to (0 without commands): not a model
    /// input, but what turns the spreads back into commands, e.g. for a severity estimate.
    #[serde(default)]
    pub mean: f32,
    /// `torque_mismatch_roll/pitch/yaw`, rad/s² ([`crate::torque`]); 0 without a torque model.
    #[serde(default)]
    pub torque_mismatch: [f32; 3],
    /// `torque_innovation_roll/pitch/yaw`, rad/s² ([`crate::torque`]); 0 without a torque model.
    #[serde(default)]
    pub torque_innovation: [f32; 3],
}

impl CommandColumns {
    /// A step without commands.
    pub const NONE: CommandColumns = CommandColumns {
        count: 0,
        spread: [0.0; MAX_COMMANDS],
        change: [0.0; MAX_COMMANDS],
        mean: 0.0,
        torque_mismatch: [0.0; 3],
        torque_innovation: [0.0; 3],
    };

    /// Whether the step carries commands for exactly `rotors` rotors.
    pub fn covers(&self, rotors: usize) -> bool {
        self.count as usize == rotors && rotors > 0
    }

    /// The commands themselves, rebuilt from the mean and the spreads, into `out` (rotor 1
    /// first); returns how many.
    pub fn commands_into(&self, out: &mut [f32; MAX_COMMANDS]) -> usize {
        let n = self.count as usize;
        for (slot, spread) in out.iter_mut().zip(&self.spread[..n]) {
            *slot = self.mean * (1.0 + spread);
        }
        n
    }
}

impl Default for CommandColumns {
    fn default() -> Self {
        Self::NONE
    }
}

/// Holds the newest command sample and turns it into each step's columns.
#[derive(Debug, Clone)]
pub(crate) struct CommandTracker {
    latest: Option<CommandSample>,
    /// Exponential average of each spread; `None` until a step carried commands.
    average: Option<[f64; MAX_COMMANDS]>,
    average_count: u8,
    alpha: f64,
}

impl CommandTracker {
    pub(crate) fn new(rate_hz: f64) -> CommandTracker {
        CommandTracker {
            latest: None,
            average: None,
            average_count: 0,
            alpha: 1.0 - (-1.0 / (rate_hz * COMMAND_CHANGE_TAU_S)).exp(),
        }
    }

    /// Takes a sample; returns whether it was valid (an invalid one also drops the held one,
    /// so no step carries commands the autopilot has since replaced with garbage).
    pub(crate) fn push(&mut self, sample: &CommandSample) -> bool {
        if sample.is_valid() {
            self.latest = Some(*sample);
            true
        } else {
            self.latest = None;
            false
        }
    }

    /// The columns of the step at `time_s`: from the held sample if it is within `max_gap_s`.
    pub(crate) fn columns_at(&mut self, time_s: f64, max_gap_s: f64) -> CommandColumns {
        let Some(sample) = self
            .latest
            .filter(|s| (s.time_s - time_s).abs() <= max_gap_s)
        else {
            self.average = None;
            return CommandColumns::NONE;
        };
        let commands = sample.commands();
        let n = commands.len();
        let mean = commands.iter().map(|&c| f64::from(c)).sum::<f64>() / n as f64;
        if mean < MIN_MEAN_COMMAND {
            self.average = None;
            return CommandColumns::NONE;
        }
        let mut columns = CommandColumns {
            count: n as u8,
            mean: mean as f32,
            ..CommandColumns::NONE
        };
        let mut spread = [0.0f64; MAX_COMMANDS];
        for (s, &c) in spread.iter_mut().zip(commands) {
            *s = (f64::from(c) - mean) / mean;
        }
        let average = match self.average {
            Some(average) if self.average_count as usize == n => average,
            _ => spread,
        };
        let mut next = average;
        for i in 0..n {
            columns.spread[i] = spread[i] as f32;
            columns.change[i] = (spread[i] - average[i]) as f32;
            next[i] = average[i] + self.alpha * (spread[i] - average[i]);
        }
        self.average = Some(next);
        self.average_count = n as u8;
        columns
    }

    /// Forget the change filter (segment end); the held sample stays, its age decides.
    pub(crate) fn break_history(&mut self) {
        self.average = None;
    }

    /// Back to the freshly built state.
    pub(crate) fn clear(&mut self) {
        self.latest = None;
        self.average = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_is_relative_to_the_mean_and_change_starts_at_zero() {
        let mut tracker = CommandTracker::new(50.0);
        assert!(tracker.push(&CommandSample::new(1.0, &[0.5, 0.5, 0.6, 0.4]).unwrap()));
        let columns = tracker.columns_at(1.0, 0.1);
        assert_eq!(columns.count, 4);
        let expect = [0.0, 0.0, 0.2, -0.2];
        for (got, want) in columns.spread.iter().zip(expect) {
            assert!((got - want).abs() < 1e-6, "{:?}", columns.spread);
        }
        assert!(columns.change.iter().all(|&c| c == 0.0));
        // A jump of rotor 1 shows in the change column, then decays as the average follows.
        tracker.push(&CommandSample::new(1.02, &[0.9, 0.5, 0.6, 0.4]).unwrap());
        let jumped = tracker.columns_at(1.02, 0.1);
        assert!(jumped.change[0] > 0.4, "{:?}", jumped.change);
        let mut later = jumped;
        for k in 0..100 {
            let t = 1.04 + k as f64 * 0.02;
            tracker.push(&CommandSample::new(t, &[0.9, 0.5, 0.6, 0.4]).unwrap());
            later = tracker.columns_at(t, 0.1);
        }
        assert!(later.change[0] < 0.5 * jumped.change[0]);
        assert_eq!(later.spread, jumped.spread);
    }

    #[test]
    fn stale_invalid_and_idle_commands_give_no_columns() {
        let mut tracker = CommandTracker::new(50.0);
        tracker.push(&CommandSample::new(1.0, &[0.5; 8]).unwrap());
        assert_eq!(tracker.columns_at(1.2, 0.1).count, 0, "older than max_gap");
        assert_eq!(tracker.columns_at(1.05, 0.1).count, 8);
        assert!(!tracker.push(&CommandSample::new(1.1, &[0.5, f64::NAN]).unwrap()));
        assert_eq!(
            tracker.columns_at(1.1, 0.1).count,
            0,
            "garbage replaces the held sample"
        );
        assert!(!tracker.push(&CommandSample::new(1.1, &[1500.0, 1500.0]).unwrap()));
        tracker.push(&CommandSample::new(1.2, &[0.01; 8]).unwrap());
        assert_eq!(tracker.columns_at(1.2, 0.1).count, 0, "idling motors");
        assert!(CommandSample::new(0.0, &[]).is_err());
        assert!(CommandSample::new(0.0, &[0.5; MAX_COMMANDS + 1]).is_err());
    }
}
