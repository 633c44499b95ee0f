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

use serde::{Deserialize, Serialize};

use crate::dynamics::RotorDrive;
use crate::physics::StopMode;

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
    /// Thrust and torque scaled to `remaining` (0..1) of healthy.
    LossOfEffectiveness {
        /// Remaining effectiveness.
        remaining: f64,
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

    /// True for the kinds that end with the rotor making no thrust at all.
    pub fn is_stop(&self) -> bool {
        matches!(
            self,
            FaultKind::Stop | FaultKind::Coast | FaultKind::PropellerLoss | FaultKind::Brake { .. }
        )
    }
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

    /// Parses `MOTOR@SECONDS` (a stop), `MOTOR@SECONDS:REMAINING` (loss of effectiveness) or
    /// `MOTOR@SECONDS:MODE` with MODE one of `coast`, `propeller_loss`, `brake` (brake time
    /// constant 0.015 s) or `spin_down` (the same as no mode).
    pub fn parse(text: &str) -> Result<Self, String> {
        let (motor, rest) = text
            .split_once('@')
            .ok_or_else(|| format!("fault {text:?}: expected MOTOR@SECONDS, e.g. 8@12.5"))?;
        let motor: usize = motor
            .trim()
            .parse()
            .map_err(|_| format!("fault {text:?}: motor {motor:?} is not a motor number"))?;
        let (time, remaining) = match rest.split_once(':') {
            Some((t, r)) => (t, Some(r)),
            None => (rest, None),
        };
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
                FaultKind::LossOfEffectiveness { remaining }
            }
        };
        Ok(Self {
            motor,
            time_s,
            kind,
        })
    }

    /// What this fault does to its rotor at time `t`.
    pub fn effect(&self, t: f64) -> FaultEffect {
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
            FaultKind::LossOfEffectiveness { remaining } => {
                with(1.0, remaining, RotorDrive::Driven)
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
