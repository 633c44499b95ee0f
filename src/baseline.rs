//! The non-learned baseline the evaluation runs beside the cascade.
//!
//! The paper's "simple" approach: threshold the roll/pitch residual and read the region off its
//! signs. To name a motor without learning, we use what the effectiveness matrix says a loss
//! does: the residual points along the lost rotor's (roll, pitch) moment column, so the motor
//! is the region member whose column is best aligned with the smoothed residual, and among
//! rotors sharing a direction (coaxial pairs) the sign of the yaw-rate residual picks the one
//! whose yaw column has that sign.

use rotorfdi_residual::{Feature, PipelineEvent};
use rotorfdi_sim::{Effectiveness, Partition};
use serde::Serialize;

/// Baseline thresholds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BaselineConfig {
    /// Residual magnitude threshold on the smoothed (roll, pitch) residual, radians.
    pub threshold_rad: f32,
    /// Steps the threshold must hold.
    pub consecutive: u32,
    /// Moving-average length, steps.
    pub smoothing: usize,
}

impl Default for BaselineConfig {
    fn default() -> Self {
        Self {
            threshold_rad: 1.5f32.to_radians(),
            consecutive: 5,
            smoothing: 5,
        }
    }
}

/// A decision of the baseline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BaselineDecision {
    /// Region number.
    pub region: usize,
    /// Motor, 1-based.
    pub motor: usize,
    /// Vehicle time of the decision, seconds.
    pub decision_time_s: f64,
}

/// Residual-sign region rule plus moment-alignment motor rule; latches like the cascade.
#[derive(Debug, Clone)]
pub struct Baseline {
    config: BaselineConfig,
    partition: Partition,
    /// Per motor (0-based): unit (roll, pitch) direction and yaw sign of its B column.
    columns: Vec<([f32; 2], f32)>,
    history: Vec<[f32; 3]>,
    next: usize,
    filled: usize,
    over: u32,
    decision: Option<BaselineDecision>,
}

impl Baseline {
    /// Baseline for the airframe with effectiveness `b`.
    pub fn new(b: &Effectiveness, config: BaselineConfig) -> Self {
        let columns = (0..b.rotor_count())
            .map(|i| {
                let c = b.column(i);
                let (roll, pitch) = (c[1] as f32, c[2] as f32);
                let norm = (roll * roll + pitch * pitch).sqrt().max(f32::MIN_POSITIVE);
                ([roll / norm, pitch / norm], (c[3] as f32).signum())
            })
            .collect();
        Self {
            partition: b.partition(),
            columns,
            history: vec![[0.0; 3]; config.smoothing.max(1)],
            next: 0,
            filled: 0,
            over: 0,
            decision: None,
            config,
        }
    }

    /// The latched decision, if any.
    pub fn decision(&self) -> Option<BaselineDecision> {
        self.decision
    }

    /// Feeds one pipeline event; returns the decision on the step it is made.
    pub fn update(&mut self, event: &PipelineEvent) -> Option<BaselineDecision> {
        let step = match event {
            PipelineEvent::SegmentReset { .. } => {
                self.filled = 0;
                self.over = 0;
                return None;
            }
            PipelineEvent::Step(step) => step,
        };
        if self.decision.is_some() {
            return None;
        }
        let sample = [
            step.get(Feature::Roll),
            step.get(Feature::Pitch),
            step.get(Feature::YawRate),
        ];
        if sample.iter().any(|x| !x.is_finite()) {
            self.filled = 0;
            self.over = 0;
            return None;
        }
        let n = self.history.len();
        self.history[self.next] = sample;
        self.next = (self.next + 1) % n;
        self.filled = (self.filled + 1).min(n);
        if self.filled < n {
            return None;
        }
        let mut mean = [0.0f32; 3];
        for h in &self.history {
            for (m, x) in mean.iter_mut().zip(h) {
                *m += x / n as f32;
            }
        }
        let magnitude = (mean[0] * mean[0] + mean[1] * mean[1]).sqrt();
        if magnitude < self.config.threshold_rad {
            self.over = 0;
            return None;
        }
        self.over += 1;
        if self.over < self.config.consecutive {
            return None;
        }
        let (region, motor) = self.locate(mean, magnitude)?;
        let decision = BaselineDecision {
            region,
            motor,
            decision_time_s: step.time_s,
        };
        self.decision = Some(decision);
        Some(decision)
    }

    fn locate(&self, mean: [f32; 3], magnitude: f32) -> Option<(usize, usize)> {
        let direction = [mean[0] / magnitude, mean[1] / magnitude];
        let sign = |x: f32| if x.abs() < 0.2 { 0 } else { x.signum() as i8 };
        let wanted = (sign(direction[0]), sign(direction[1]));
        let region = self
            .partition
            .regions
            .iter()
            .find(|r| r.residual_signs() == wanted)
            .or_else(|| {
                // No group with exactly these signs (e.g. a near-zero component): take the region
                // whose members are best aligned overall.
                self.partition.regions.iter().max_by(|a, b| {
                    self.alignment(a, direction)
                        .total_cmp(&self.alignment(b, direction))
                })
            })?;
        let yaw_sign = mean[2].signum();
        let motor = region.motors.iter().copied().max_by(|&a, &b| {
            let score = |m: usize| {
                let (d, s) = self.columns[m - 1];
                d[0] * direction[0] + d[1] * direction[1] + if s == yaw_sign { 1e-3 } else { 0.0 }
            };
            score(a).total_cmp(&score(b))
        })?;
        Some((region.number, motor))
    }

    fn alignment(&self, region: &rotorfdi_sim::Region, direction: [f32; 2]) -> f32 {
        region
            .motors
            .iter()
            .map(|&m| {
                let (d, _) = self.columns[m - 1];
                d[0] * direction[0] + d[1] * direction[1]
            })
            .fold(f32::MIN, f32::max)
    }
}
