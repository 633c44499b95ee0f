//! Actuator faults: what can go wrong with a rotor, and when.
//!
//! The paper's case is a complete stop (the motor's commanded speed goes to zero and the rotor
//! spins down through its time constant). The same data model also holds a partial loss of
//! effectiveness (a damaged propeller: thrust and reaction torque scaled), an intermittent
//! fault (periodic cut-outs), and any number of faults in one flight.

use serde::{Deserialize, Serialize};

/// How a rotor fails.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FaultKind {
    /// Motor stops: commanded speed forced to zero.
    Stop,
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

impl Fault {
    /// A complete stop of `motor` at `time_s`.
    pub fn stop(motor: usize, time_s: f64) -> Self {
        Self {
            motor,
            time_s,
            kind: FaultKind::Stop,
        }
    }

    /// Parses `MOTOR@SECONDS` (a stop) or `MOTOR@SECONDS:REMAINING` (loss of effectiveness).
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
        let kind = match remaining {
            None => FaultKind::Stop,
            Some(r) => {
                let remaining: f64 = r.trim().parse().map_err(|_| {
                    format!("fault {text:?}: remaining effectiveness {r:?} is not a number")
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

    /// Speed-command multiplier and thrust effectiveness of this fault's rotor at time `t`.
    pub fn effect(&self, t: f64) -> (f64, f64) {
        if t < self.time_s {
            return (1.0, 1.0);
        }
        match self.kind {
            FaultKind::Stop => (0.0, 1.0),
            FaultKind::LossOfEffectiveness { remaining } => (1.0, remaining),
            FaultKind::Intermittent {
                period_s,
                off_fraction,
            } => {
                let phase = ((t - self.time_s) / period_s.max(1e-3)).fract();
                if phase < off_fraction {
                    (0.0, 1.0)
                } else {
                    (1.0, 1.0)
                }
            }
        }
    }
}
