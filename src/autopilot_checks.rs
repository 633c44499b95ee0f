//! What our users have today: the motor-failure checks their autopilots run themselves,
//! re-implemented as each autopilot documents them, so `rotorfdi eval` can put them beside the
//! cascade on the same flights.
//!
//! - **ArduPilot** (`AP_MotorsMatrix::check_for_failed_motor`): every motor's output is
//!   low-pass filtered with a 0.5 s time constant (`alpha = dt / (dt + 0.5)`); the *thrust
//!   balance* is the highest filtered output times the number of motors over their sum; on a
//!   frame of at least six motors a balance of 1.5 or more declares the vehicle unbalanced, and
//!   the motor with the highest filtered output is the lost one (its "motor lost index"). The
//!   check reads the motor commands, so it only runs where the stream carries them. ArduPilot
//!   filters its own thrust-space outputs; here it reads the commands as received, in whatever
//!   thrust curve the autopilot publishes them (what a ground station could run).
//! - **PX4** (`FailureDetector`, attitude failure): roll beyond `FD_FAIL_R` (default 60°) for
//!   `FD_FAIL_R_TTRI` (0.3 s), or pitch beyond `FD_FAIL_P` (60°) for `FD_FAIL_P_TTRI` (0.3 s),
//!   triggers the failsafe. It names no motor. It reads the measured attitude, which each
//!   residual step carries as setpoint minus residual.
//!
//! Both latch at their first decision, like the cascade.

use rotorfdi_residual::{Feature, ResidualStep};
use serde::Serialize;

/// ArduPilot's thresholds (fixed in its source).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ArduPilotCheckConfig {
    /// Filter time constant, seconds.
    pub filter_time_constant_s: f64,
    /// Balance at or above which the vehicle is unbalanced.
    pub unbalanced_at: f64,
    /// Fewest motors the check runs on.
    pub min_motors: usize,
}

impl Default for ArduPilotCheckConfig {
    fn default() -> Self {
        Self {
            filter_time_constant_s: 0.5,
            unbalanced_at: 1.5,
            min_motors: 6,
        }
    }
}

/// ArduPilot's `check_for_failed_motor`, on the received motor commands.
#[derive(Debug, Clone)]
pub struct ArduPilotMotorCheck {
    config: ArduPilotCheckConfig,
    filtered: Vec<f64>,
    last_time_s: Option<f64>,
    decision: Option<(usize, f64)>,
}

impl ArduPilotMotorCheck {
    /// A check for `rotors` motors.
    pub fn new(rotors: usize, config: ArduPilotCheckConfig) -> Self {
        Self {
            config,
            filtered: vec![0.0; rotors],
            last_time_s: None,
            decision: None,
        }
    }

    /// Feeds one motor-command sample (rotor 1 first); returns the decision, once: the lost
    /// motor (1-based) and the time.
    pub fn update(&mut self, time_s: f64, commands: &[f32]) -> Option<(usize, f64)> {
        if self.decision.is_some()
            || commands.len() != self.filtered.len()
            || !time_s.is_finite()
            || commands.iter().any(|c| !c.is_finite())
        {
            return None;
        }
        let dt = match self.last_time_s {
            None => {
                // ArduPilot's filter starts from the outputs it already has.
                for (f, &c) in self.filtered.iter_mut().zip(commands) {
                    *f = f64::from(c);
                }
                self.last_time_s = Some(time_s);
                return None;
            }
            Some(last) if time_s > last => time_s - last,
            Some(_) => return None,
        };
        self.last_time_s = Some(time_s);
        let alpha = dt / (dt + self.config.filter_time_constant_s);
        for (f, &c) in self.filtered.iter_mut().zip(commands) {
            *f += alpha * (f64::from(c) - *f);
        }
        let (lost, high) =
            self.filtered
                .iter()
                .copied()
                .enumerate()
                .fold(
                    (0, 0.0),
                    |best, (i, f)| if f > best.1 { (i, f) } else { best },
                );
        let sum: f64 = self.filtered.iter().sum();
        let n = self.filtered.len();
        let balance = if sum > 0.1 {
            high * n as f64 / sum
        } else {
            1.0
        };
        if n >= self.config.min_motors && balance >= self.config.unbalanced_at {
            self.decision = Some((lost + 1, time_s));
            return self.decision;
        }
        None
    }

    /// Forgets the filter (a gap in the commands); a decision stays.
    pub fn restart(&mut self) {
        self.last_time_s = None;
    }
}

/// PX4's attitude-failure thresholds (its parameter defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Px4CheckConfig {
    /// `FD_FAIL_R`, degrees.
    pub max_roll_deg: f64,
    /// `FD_FAIL_P`, degrees.
    pub max_pitch_deg: f64,
    /// `FD_FAIL_R_TTRI`, seconds.
    pub roll_trigger_s: f64,
    /// `FD_FAIL_P_TTRI`, seconds.
    pub pitch_trigger_s: f64,
}

impl Default for Px4CheckConfig {
    fn default() -> Self {
        Self {
            max_roll_deg: 60.0,
            max_pitch_deg: 60.0,
            roll_trigger_s: 0.3,
            pitch_trigger_s: 0.3,
        }
    }
}

/// PX4's attitude-failure trigger, on the measured attitude of each residual step.
#[derive(Debug, Clone)]
pub struct Px4AttitudeCheck {
    config: Px4CheckConfig,
    roll_since_s: Option<f64>,
    pitch_since_s: Option<f64>,
    decision: Option<f64>,
}

impl Px4AttitudeCheck {
    pub fn new(config: Px4CheckConfig) -> Self {
        Self {
            config,
            roll_since_s: None,
            pitch_since_s: None,
            decision: None,
        }
    }

    /// Feeds one residual step; returns the trigger time, once.
    pub fn update(&mut self, step: &ResidualStep) -> Option<f64> {
        if self.decision.is_some() {
            return None;
        }
        let measured = |setpoint: Feature, residual: Feature| {
            f64::from(step.get(setpoint) - step.get(residual)).to_degrees()
        };
        let roll = measured(Feature::RollSetpoint, Feature::Roll);
        let pitch = measured(Feature::PitchSetpoint, Feature::Pitch);
        let t = step.time_s;
        let held = |since: &mut Option<f64>, over: bool, trigger_s: f64| {
            if !over {
                *since = None;
                return false;
            }
            let start = *since.get_or_insert(t);
            t - start >= trigger_s
        };
        let roll_failed = held(
            &mut self.roll_since_s,
            roll.abs() > self.config.max_roll_deg,
            self.config.roll_trigger_s,
        );
        let pitch_failed = held(
            &mut self.pitch_since_s,
            pitch.abs() > self.config.max_pitch_deg,
            self.config.pitch_trigger_s,
        );
        if roll_failed || pitch_failed {
            self.decision = Some(t);
        }
        self.decision
    }

    /// Forgets the hysteresis (a segment reset); a decision stays.
    pub fn restart(&mut self) {
        self.roll_since_s = None;
        self.pitch_since_s = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ardupilot_names_the_highest_filtered_motor_once_the_balance_passes_1_5() {
        let mut check = ArduPilotMotorCheck::new(8, ArduPilotCheckConfig::default());
        let hover = [0.5f32; 8];
        for k in 0..100 {
            assert_eq!(check.update(k as f64 * 0.02, &hover), None);
        }
        // Motor 3 saturates, its neighbours come down: balance 1.0·8 / (1 + 7·0.45) ≈ 1.93.
        let mut failed = [0.45f32; 8];
        failed[2] = 1.0;
        let decision = (100..200).find_map(|k| check.update(k as f64 * 0.02, &failed));
        let (motor, time) = decision.expect("a decision");
        assert_eq!(motor, 3);
        // The 0.5 s filter takes several tenths of a second to get there.
        assert!(time > 2.0 + 0.2 && time < 2.0 + 1.5, "{time}");
        assert_eq!(check.update(5.0, &failed), None, "latched, reported once");
    }

    #[test]
    fn ardupilot_stays_quiet_on_small_frames_and_wrong_widths() {
        let mut check = ArduPilotMotorCheck::new(4, ArduPilotCheckConfig::default());
        let failed = [1.0f32, 0.2, 0.2, 0.2];
        assert!((0..200).all(|k| check.update(k as f64 * 0.02, &failed).is_none()));
        let mut check = ArduPilotMotorCheck::new(8, ArduPilotCheckConfig::default());
        assert!(
            check.update(0.0, &failed).is_none(),
            "4 commands for 8 motors"
        );
    }

    fn tilted(time_s: f64, roll_deg: f32) -> ResidualStep {
        let mut step = ResidualStep::new(time_s, [0.0; rotorfdi_residual::FEATURE_COUNT]);
        // Level setpoint, measured roll_deg: residual = setpoint − measured.
        step.features[Feature::Roll.column()] = -roll_deg.to_radians();
        step
    }

    #[test]
    fn px4_triggers_after_the_roll_limit_held_for_its_trigger_time() {
        let mut check = Px4AttitudeCheck::new(Px4CheckConfig::default());
        assert_eq!(check.update(&tilted(0.0, 59.0)), None);
        // Over the limit, interrupted once: the timer restarts.
        assert_eq!(check.update(&tilted(0.02, 61.0)), None);
        assert_eq!(check.update(&tilted(0.2, 40.0)), None);
        let fired = (0..30).find_map(|k| check.update(&tilted(0.3 + k as f64 * 0.02, -70.0)));
        let t = fired.expect("triggered");
        assert!((t - 0.6).abs() < 1e-9, "{t}");
    }
}
