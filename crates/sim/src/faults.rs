//! Actuator faults: what can go wrong with a rotor, and when.
//!
//! The paper's case is a complete stop. A rotor stops in one of four ways (see
//! [`crate::physics`] for why all four are drawn): the motor's commanded speed goes to zero and
//! the rotor spins down through its time constant ([`FaultKind::Stop`]), the motor loses its
//! drive and the rotor coasts down on its own drag ([`FaultKind::Coast`]), the propeller comes
//! off ([`FaultKind::PropellerLoss`]) or the ESC brakes it ([`FaultKind::Brake`]). The same data
//! model also holds a partial loss of effectiveness (a damaged propeller: thrust and reaction
//! torque scaled), an intermittent fault (periodic cut-outs), and any number of faults in one
//! flight.

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::dynamics::RotorDrive;
use crate::physics::StopMode;
use crate::scenario::Range;

/// How a rotor fails.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FaultKind {
    /// Motor stops: commanded speed forced to zero, the rotor driven down through the
    /// motor's spin-down lag.
    Stop,
    /// Motor drive lost (ESC or motor electrical failure): no motor torque, so no reaction
    /// torque on the body; the rotor coasts down on its aerodynamic drag, still making thrust.
    Coast,
    /// Propeller lost: thrust and reaction torque gone at once.
    PropellerLoss,
    /// The ESC actively brakes the rotor to a stop.
    Brake {
        /// Brake time constant, seconds.
        time_constant_s: f64,
    },
    /// Thrust and torque scaled to `remaining` (0..1) of healthy: a chipped or cut propeller,
    /// a derated ESC, a hot motor. The loss comes as a step (`ramp_s` 0) or linearly over
    /// `ramp_s`; a cut propeller also shakes: thrust fluctuates by ±`vibration` of its
    /// value once per revolution.
    LossOfEffectiveness {
        /// Remaining effectiveness once the loss is complete.
        remaining: f64,
        /// Seconds from healthy to `remaining` (0: a step).
        #[serde(default)]
        ramp_s: f64,
        /// Amplitude of the once-per-revolution thrust fluctuation, a fraction of thrust.
        #[serde(default)]
        vibration: f64,
    },
    /// Motor cuts out for `off_fraction` of every `period_s`.
    Intermittent {
        /// Period, seconds.
        period_s: f64,
        /// Fraction of each period the motor is off.
        off_fraction: f64,
    },
}

/// One fault: motor (1-based), start time and kind.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fault {
    /// 1-based motor number.
    pub motor: usize,
    /// Flight time at which it starts, seconds.
    pub time_s: f64,
    /// What happens.
    pub kind: FaultKind,
}

impl FaultKind {
    /// The stop of `mode` (a brake with `brake_time_constant_s`).
    pub fn stop(mode: StopMode, brake_time_constant_s: f64) -> Self {
        match mode {
            StopMode::SpinDown => FaultKind::Stop,
            StopMode::Coast => FaultKind::Coast,
            StopMode::PropellerLoss => FaultKind::PropellerLoss,
            StopMode::Brake => FaultKind::Brake {
                time_constant_s: brake_time_constant_s,
            },
        }
    }

    /// The effectiveness the rotor is left with once the fault is complete: 0 for a stop, 1 for
    /// an intermittent fault (between its cut-outs).
    pub fn remaining(&self) -> f64 {
        match *self {
            FaultKind::LossOfEffectiveness { remaining, .. } => remaining,
            FaultKind::Intermittent { .. } => 1.0,
            _ => 0.0,
        }
    }

    /// True for the kinds that end with the rotor making no thrust at all.
    pub fn is_stop(&self) -> bool {
        matches!(
            self,
            FaultKind::Stop | FaultKind::Coast | FaultKind::PropellerLoss | FaultKind::Brake { .. }
        )
    }
}

/// The partial failures an evaluation or a training run draws: how much thrust is left, and
/// how the loss comes. Defaults span what a chipped or cut propeller, a derated ESC and a hot
/// motor leave (0–80 % of thrust), half of them as a ramp of up to 2 s, a third of them
/// shaking as a cut propeller does.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PartialFailureFamily {
    /// Remaining effectiveness once the loss is complete.
    pub remaining: Range,
    /// Share of losses that ramp in rather than step.
    pub ramp_probability: f64,
    /// Length of a ramp, seconds.
    pub ramp_s: Range,
    /// Share of losses with a cut propeller's once-per-rev thrust fluctuation.
    pub vibration_probability: f64,
    /// That fluctuation's amplitude, a fraction of thrust.
    pub vibration: Range,
}

impl Default for PartialFailureFamily {
    fn default() -> Self {
        Self {
            remaining: Range::Between([0.0, 0.8]),
            ramp_probability: 0.5,
            ramp_s: Range::Between([0.1, 2.0]),
            vibration_probability: 0.3,
            vibration: Range::Between([0.05, 0.3]),
        }
    }
}

impl PartialFailureFamily {
    /// Checks every range and share.
    pub fn validate(&self) -> Result<(), String> {
        let ranges = [
            ("remaining", self.remaining, 0.0, 0.999),
            ("ramp_s", self.ramp_s, 0.0, 60.0),
            ("vibration", self.vibration, 0.0, 1.0),
        ];
        for (name, range, lo, hi) in ranges {
            let (a, b) = range.bounds();
            if !range.is_valid() || a < lo || b > hi {
                return Err(format!(
                    "partial failures: {name} {range:?} must lie in [{lo}, {hi}]"
                ));
            }
        }
        for (name, p) in [
            ("ramp_probability", self.ramp_probability),
            ("vibration_probability", self.vibration_probability),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(format!("partial failures: {name} {p} must lie in [0, 1]"));
            }
        }
        Ok(())
    }

    /// Draws one loss of effectiveness.
    pub fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> FaultKind {
        let remaining = self.remaining.sample(rng);
        let ramp_s = if rng.random_bool(self.ramp_probability) {
            self.ramp_s.sample(rng)
        } else {
            0.0
        };
        let vibration = if rng.random_bool(self.vibration_probability) {
            self.vibration.sample(rng)
        } else {
            0.0
        };
        FaultKind::LossOfEffectiveness {
            remaining,
            ramp_s,
            vibration,
        }
    }
}

/// Reads a loss of effectiveness's `ramp=S` and `vibration=V` options.
fn partial_options(text: &str, options: &[&str]) -> Result<(f64, f64), String> {
    let (mut ramp_s, mut vibration) = (0.0, 0.0);
    for option in options {
        let (key, value) = option.split_once('=').unwrap_or((option, ""));
        let number: f64 = value.trim().parse().map_err(|_| {
            format!("fault {text:?}: {option:?} is not KEY=NUMBER (ramp=S or vibration=V)")
        })?;
        match key.trim() {
            "ramp" if number.is_finite() && (0.0..=60.0).contains(&number) => ramp_s = number,
            "vibration" if number.is_finite() && (0.0..=1.0).contains(&number) => {
                vibration = number
            }
            "ramp" | "vibration" => {
                return Err(format!(
                    "fault {text:?}: {option:?} is out of range (ramp 0-60 s, vibration 0-1)"
                ));
            }
            other => {
                return Err(format!(
                    "fault {text:?}: unknown option {other:?} (ramp=S or vibration=V)"
                ));
            }
        }
    }
    Ok((ramp_s, vibration))
}

/// What a fault does to its rotor at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultEffect {
    /// Factor on the speed command.
    pub command_scale: f64,
    /// Factor on thrust and drag torque.
    pub effectiveness: f64,
    /// How the rotor is driven.
    pub drive: RotorDrive,
}

impl FaultEffect {
    const HEALTHY: FaultEffect = FaultEffect {
        command_scale: 1.0,
        effectiveness: 1.0,
        drive: RotorDrive::Driven,
    };
}

impl Fault {
    /// A complete stop of `motor` at `time_s`, spun down through the motor lag.
    pub fn stop(motor: usize, time_s: f64) -> Self {
        Self {
            motor,
            time_s,
            kind: FaultKind::Stop,
        }
    }

    /// Parses `MOTOR@SECONDS` (a stop), `MOTOR@SECONDS:REMAINING[:ramp=S][:vibration=V]` (loss
    /// of effectiveness, as a step or a ramp over S seconds, with an optional once-per-rev
    /// thrust fluctuation) or `MOTOR@SECONDS:MODE` with MODE one of `coast`, `propeller_loss`,
    /// `brake` (brake time constant 0.015 s) or `spin_down` (the same as no mode).
    pub fn parse(text: &str) -> Result<Self, String> {
        let (motor, rest) = text
            .split_once('@')
            .ok_or_else(|| format!("fault {text:?}: expected MOTOR@SECONDS, e.g. 8@12.5"))?;
        let motor: usize = motor
            .trim()
            .parse()
            .map_err(|_| format!("fault {text:?}: motor {motor:?} is not a motor number"))?;
        let mut parts = rest.split(':');
        let time = parts.next().unwrap_or_default();
        let remaining = parts.next();
        let options: Vec<&str> = parts.collect();
        let time_s: f64 = time
            .trim()
            .parse()
            .map_err(|_| format!("fault {text:?}: time {time:?} is not a number of seconds"))?;
        if !time_s.is_finite() || time_s < 0.0 {
            return Err(format!(
                "fault {text:?}: time must be a non-negative number of seconds"
            ));
        }
        let kind = match remaining.map(str::trim) {
            None | Some("spin_down") => FaultKind::Stop,
            Some("coast") => FaultKind::Coast,
            Some("propeller_loss") => FaultKind::PropellerLoss,
            Some("brake") => FaultKind::Brake {
                time_constant_s: 0.015,
            },
            Some(r) => {
                let remaining: f64 = r.parse().map_err(|_| {
                    format!(
                        "fault {text:?}: {r:?} is neither a remaining effectiveness nor a stop \
                         mode (spin_down, coast, propeller_loss, brake)"
                    )
                })?;
                if !(0.0..1.0).contains(&remaining) {
                    return Err(format!(
                        "fault {text:?}: remaining effectiveness must be in [0, 1)"
                    ));
                }
                let (ramp_s, vibration) = partial_options(text, &options)?;
                FaultKind::LossOfEffectiveness {
                    remaining,
                    ramp_s,
                    vibration,
                }
            }
        };
        if !options.is_empty() && !matches!(kind, FaultKind::LossOfEffectiveness { .. }) {
            return Err(format!(
                "fault {text:?}: ramp= and vibration= belong to a loss of effectiveness \
                 (MOTOR@SECONDS:REMAINING:ramp=S)"
            ));
        }
        Ok(Self {
            motor,
            time_s,
            kind,
        })
    }

    /// What this fault does to its rotor at time `t`, the rotor at angle `rotor_phase_rad`
    /// of its revolution (for a cut propeller's once-per-rev fluctuation).
    pub fn effect(&self, t: f64, rotor_phase_rad: f64) -> FaultEffect {
        if t < self.time_s {
            return FaultEffect::HEALTHY;
        }
        let with = |command_scale, effectiveness, drive| FaultEffect {
            command_scale,
            effectiveness,
            drive,
        };
        match self.kind {
            FaultKind::Stop => with(0.0, 1.0, RotorDrive::Driven),
            FaultKind::Coast => with(0.0, 1.0, RotorDrive::Coasting),
            FaultKind::PropellerLoss => with(0.0, 0.0, RotorDrive::Coasting),
            FaultKind::Brake { time_constant_s } => {
                with(0.0, 1.0, RotorDrive::Braking { time_constant_s })
            }
            FaultKind::LossOfEffectiveness {
                remaining,
                ramp_s,
                vibration,
            } => {
                let progress = if ramp_s > 0.0 {
                    ((t - self.time_s) / ramp_s).min(1.0)
                } else {
                    1.0
                };
                let left = 1.0 - progress * (1.0 - remaining);
                let shake = 1.0 + progress * vibration * rotor_phase_rad.sin();
                with(1.0, (left * shake).max(0.0), RotorDrive::Driven)
            }
            FaultKind::Intermittent {
                period_s,
                off_fraction,
            } => {
                let phase = ((t - self.time_s) / period_s.max(1e-3)).fract();
                let on = if phase < off_fraction { 0.0 } else { 1.0 };
                with(on, 1.0, RotorDrive::Driven)
            }
        }
    }
}
