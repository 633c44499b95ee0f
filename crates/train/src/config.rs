//! Dataset configuration: how many flights, how windows are cut and labelled, how classes are
//! balanced and the training split augmented. Defaults reproduce the paper's dataset sizes.

use rotorfdi_residual::{Feature, PipelineConfig};
use rotorfdi_sim::{PartialFailureFamily, PhysicsMember, Randomization, Range};
use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::TrainError;

/// When a window counts as showing a fault (see the crate docs, "Labelling").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LabelRule {
    /// A window is faulty only once the failure happened at least this many grid steps before
    /// its last step. Windows ending earlier after the fault are ambiguous and left out.
    pub min_post_fault_steps: usize,
    /// ... and at most this long before its last step, seconds. Later windows are left out: by
    /// then the detector has fired and the vehicle is in a different regime.
    pub max_post_fault_s: f64,
    /// Share of each faulty class's windows drawn from those ending at most `early_s` after the
    /// failure; the rest stay uniform over the whole band (default 0: all uniform). Uniformly,
    /// the first few tenths of a second, where the detector has to decide, are a tenth of the
    /// band; this is how a model is shown more of them.
    #[serde(default)]
    pub early_fraction: f64,
    /// Where the early part of the band ends, seconds after the failure (default 0.5).
    #[serde(default = "default_early_s")]
    pub early_s: f64,
}

fn default_early_s() -> f64 {
    0.5
}

fn default_fault_warmup_s() -> f64 {
    1.0
}

/// With [`DatasetConfig::hard_negative_model`], the hard windows are the top 1 / this of a
/// uniform sample this many times their number.
pub const MINING_SAMPLE_FACTOR: usize = 20;

fn default_region_features() -> Vec<Feature> {
    crate::REGION_FEATURES.to_vec()
}

fn default_locator_features() -> Vec<Feature> {
    Feature::RESIDUALS.to_vec()
}

fn default_hard_negative_fraction() -> f64 {
    0.5
}

impl LabelRule {
    /// The locators' rule: from 10 steps (0.2 s) after the failure, the earliest the region
    /// votes let the cascade ask a locator.
    pub fn locator() -> Self {
        Self {
            min_post_fault_steps: 10,
            ..Self::default()
        }
    }
}

impl Default for LabelRule {
    fn default() -> Self {
        Self {
            min_post_fault_steps: 5,
            max_post_fault_s: 3.0,
            early_fraction: 0.0,
            early_s: default_early_s(),
        }
    }
}

/// Fractions of each stratum's flights that go to training and validation; the rest is test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SplitFractions {
    /// Training share, e.g. 0.7.
    pub train: f64,
    /// Validation share, e.g. 0.15.
    pub validation: f64,
}

impl SplitFractions {
    /// The test share, `1 - train - validation`.
    pub fn test(&self) -> f64 {
        (1.0 - self.train - self.validation).max(0.0)
    }
}

impl Default for SplitFractions {
    fn default() -> Self {
        Self {
            train: 0.7,
            validation: 0.15,
        }
    }
}

/// Windows per class over all splits together, shared out by [`SplitFractions`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct BalanceTargets {
    /// Region model, class `no_fault` (paper: 2,100).
    pub region_no_fault: usize,
    /// Region model, each region class (paper: 2,000).
    pub region_per_region: usize,
    /// Locator models, each motor class (paper: 600).
    pub locator_per_motor: usize,
    /// Locator models, a `no_fault` class (default 0: none, the paper's locators, which only
    /// ever see faulty windows). With one, a locator asked about a manoeuvre the region model
    /// took for a failure can say so, and the detector flags nothing; its no-fault windows are
    /// drawn like the region model's (`hard_negative_fraction` of them from the largest
    /// roll/pitch residuals).
    #[serde(default)]
    pub locator_no_fault: usize,
}

impl Default for BalanceTargets {
    fn default() -> Self {
        Self {
            region_no_fault: 2100,
            region_per_region: 2000,
            locator_per_motor: 600,
            locator_no_fault: 0,
        }
    }
}

/// The paper's amplitude-scaling augmentation plus small Gaussian noise, training split only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Augmentation {
    /// Whether to augment at all.
    pub enabled: bool,
    /// Each training window is multiplied by a factor uniform in `[scale_min, scale_max]`.
    pub scale_min: f64,
    /// Upper end of the scale factor.
    pub scale_max: f64,
    /// Then Gaussian noise of this many (unaugmented training) standard deviations is added,
    /// per feature.
    pub noise_std_fraction: f64,
}

impl Default for Augmentation {
    fn default() -> Self {
        Self {
            enabled: true,
            scale_min: 0.8,
            scale_max: 1.2,
            noise_std_fraction: 0.02,
        }
    }
}

/// Abrupt yaw-setpoint steps put into every flight of a dataset, in place of the scenarios'
/// own `yaw_setpoint_steps_per_minute` / `yaw_setpoint_step_deg`.
///
/// Why: slewed missions never step the heading, so a model trained on them alone has never
/// seen the roll/pitch transient of a yaw-saturated vehicle with all rotors working, and takes
/// it for a failure. Until the simulator fixed its start-up yaw step, every tangent-yaw flight
/// happened to begin with one; retraining without it doubled the false flags.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct YawStepAugmentation {
    /// Steps per minute (Poisson), drawn per flight.
    pub per_minute: Range,
    /// Size of each step, degrees (random sign).
    pub step_deg: Range,
}

impl Default for YawStepAugmentation {
    fn default() -> Self {
        Self {
            per_minute: Range::Between([0.5, 3.0]),
            step_deg: Range::Between([10.0, 180.0]),
        }
    }
}

/// Everything that determines a dataset. Same config, airframe and scenarios: same bytes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetConfig {
    /// Run seed; every flight seed, fault time, split and sample is derived from it.
    pub seed: u64,
    /// Flights without any fault.
    pub fault_free_flights: usize,
    /// Flights with a stop of one given motor, for each motor.
    pub faulty_flights_per_motor: usize,
    /// Region classifier window, steps (paper: 130).
    pub region_window: usize,
    /// Locator window, steps (paper: 150).
    pub locator_window: usize,
    /// Candidate windows start every `stride` steps within a segment.
    pub stride: usize,
    /// No window may start before this flight time, seconds. 0: the detector classifies from
    /// the first full window of a flight, start-up transient included, so it must have seen
    /// such windows (with 1 s, the first windows of fault-free flights were never trained on
    /// and raised three of five false alarms on a tuning run).
    pub warmup_s: f64,
    /// Failures are injected no earlier than this plus one longest window plus 0.5 s, so every
    /// failure flight has full fault-free windows before the failure.
    #[serde(default = "default_fault_warmup_s")]
    pub fault_warmup_s: f64,
    /// Inputs of the region model, in column order. Default: the paper's roll and pitch
    /// residuals and their rates ([`crate::REGION_FEATURES`]); a model names its inputs in its
    /// metadata, so the detector reads whichever columns it was trained on.
    #[serde(default = "default_region_features")]
    pub region_features: Vec<Feature>,
    /// Inputs of each locator, in column order. Default: the paper's six residuals
    /// ([`Feature::RESIDUALS`]).
    #[serde(default = "default_locator_features")]
    pub locator_features: Vec<Feature>,
    /// Window labelling for the region model.
    pub labels: LabelRule,
    /// Window labelling for the locators. They are only consulted once the region model has
    /// voted a fault for several steps, so windows ending sooner after the failure than that
    /// would teach them a case they never meet (and are the hardest to tell apart).
    #[serde(default = "LabelRule::locator")]
    pub locator_labels: LabelRule,
    /// Train/validation/test shares, by flight.
    pub split: SplitFractions,
    /// Windows per class.
    pub targets: BalanceTargets,
    /// Share of the region model's `no_fault` windows drawn from the hardest quarter of the
    /// candidates (largest roll/pitch residual energy: aggressive manoeuvres, start-up and gust
    /// transients) instead of uniformly; the rest stay uniform. Uniform sampling alone left
    /// the figure-eight's steady ±4° tracking lag rare enough to be taken for a failure.
    #[serde(default = "default_hard_negative_fraction")]
    pub hard_negative_fraction: f64,
    /// Mine the hard no-fault windows with this region model instead of by residual energy:
    /// of a uniform sample of [`MINING_SAMPLE_FACTOR`] times the hard windows wanted, those the
    /// model gives the highest fault probability (1 − p(no fault)). A previous model's false
    /// alarms are then exactly what the next one is shown more of.
    #[serde(default)]
    pub hard_negative_model: Option<PathBuf>,
    /// Mine each locator's hard no-fault windows (with a `no_fault` class, see
    /// [`BalanceTargets::locator_no_fault`]) with this region model: of a uniform sample, those
    /// it gives the highest probability of the locator's region. These are the moments the
    /// cascade would confirm that region on a healthy vehicle and ask its locator for a motor.
    #[serde(default)]
    pub locator_hard_negative_model: Option<PathBuf>,
    /// Training-split augmentation.
    pub augmentation: Augmentation,
    /// Yaw-setpoint steps in every flight (all splits: they change the flights, not the
    /// windows). None: the scenarios' own.
    #[serde(default)]
    pub yaw_steps: Option<YawStepAugmentation>,
    /// Path-setpoint smoothing (the trajectory generator's jerk limit, seconds) of every
    /// flight, in place of the scenarios' `trajectory_smoothing_s`. None: the scenarios' own.
    #[serde(default)]
    pub trajectory_smoothing_s: Option<Range>,
    /// Probability that a flight's setpoints are stamped at sending (ArduPilot's
    /// ATTITUDE_TARGET), in place of the scenarios' `setpoint_stamped_at_send`. None: the
    /// scenarios' own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub setpoint_stamped_at_send: Option<f64>,
    /// How many slots of the scenario rotation each scenario (by name) takes; unnamed ones take
    /// one. `{attitude_steps = 3}` flies three attitude-step flights for every other scenario's
    /// one, per motor. Why: the hardest flights are not spread evenly; on the fixed simulator
    /// most wrong locator windows and most of the latency tail came from attitude steps.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub scenario_weights: BTreeMap<String, usize>,
    /// Physics-family members every flight is restricted to (`rotorfdi eval --physics`);
    /// empty: the scenarios' whole family.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub physics_only: Vec<PhysicsMember>,
    /// Physics-family members left out of every flight (a leave-one-out training run,
    /// `--hold-out-physics`); empty: none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub physics_held_out: Vec<PhysicsMember>,
    /// Share of faulty flights whose failure is a partial loss of effectiveness drawn from
    /// `partial` instead of a stop (the rotor keeps some thrust); 0: stops only, as before.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub partial_failure_share: f64,
    /// What those partial failures are drawn from.
    #[serde(default, skip_serializing_if = "is_default_partial")]
    pub partial: PartialFailureFamily,
    /// Share of flights (faulty and fault-free) flown on a vehicle that has already lost one
    /// other rotor, reallocated by the simulator's fault manager before the first window: the
    /// models learn the reallocated vehicle healthy and its second failure (issue 25). The
    /// with-commands models see which rotor is gone in its command (the autopilot drives it
    /// to zero), so this is how they are conditioned on the failed set. 0: none, as before.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub reallocated_share: f64,
    /// The residual pipeline's grid, exactly as the detector runs it.
    pub pipeline: PipelineConfig,
    /// Threads simulating flights. The result does not depend on it.
    pub threads: usize,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn is_default_partial(family: &PartialFailureFamily) -> bool {
    *family == PartialFailureFamily::default()
}

impl Default for DatasetConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            fault_free_flights: 24,
            faulty_flights_per_motor: 12,
            region_window: 130,
            locator_window: 150,
            stride: 2,
            warmup_s: 0.0,
            fault_warmup_s: default_fault_warmup_s(),
            region_features: default_region_features(),
            locator_features: default_locator_features(),
            labels: LabelRule::default(),
            locator_labels: LabelRule::locator(),
            split: SplitFractions::default(),
            targets: BalanceTargets::default(),
            hard_negative_fraction: default_hard_negative_fraction(),
            hard_negative_model: None,
            locator_hard_negative_model: None,
            augmentation: Augmentation::default(),
            yaw_steps: None,
            trajectory_smoothing_s: None,
            setpoint_stamped_at_send: None,
            scenario_weights: BTreeMap::new(),
            physics_only: Vec::new(),
            physics_held_out: Vec::new(),
            partial_failure_share: 0.0,
            partial: PartialFailureFamily::default(),
            reallocated_share: 0.0,
            pipeline: PipelineConfig::default(),
            threads: 2,
        }
    }
}

impl DatasetConfig {
    /// A small configuration for smoke runs: few flights, a tenth of the paper's class sizes.
    pub fn quick(seed: u64) -> Self {
        Self {
            seed,
            fault_free_flights: 6,
            faulty_flights_per_motor: 3,
            targets: BalanceTargets {
                region_no_fault: 210,
                region_per_region: 200,
                locator_per_motor: 60,
                locator_no_fault: 0,
            },
            ..Self::default()
        }
    }

    /// Puts this dataset's yaw steps and path smoothing, where set, into a scenario's
    /// randomization (the evaluation applies its stress settings the same way).
    pub fn override_randomization(&self, randomization: &mut Randomization) {
        if let Some(steps) = self.yaw_steps {
            randomization.yaw_setpoint_steps_per_minute = steps.per_minute;
            randomization.yaw_setpoint_step_deg = steps.step_deg;
        }
        if let Some(smoothing) = self.trajectory_smoothing_s {
            randomization.trajectory_smoothing_s = smoothing;
        }
        if let Some(probability) = self.setpoint_stamped_at_send {
            randomization.setpoint_stamped_at_send = probability;
        }
        // Restricted first, so a member also held out is always left out (and a family left
        // with nothing to draw fails validation).
        for member in &self.physics_only {
            member.restrict(
                &mut randomization.physics,
                &mut randomization.spin_inertia_scale,
            );
        }
        for member in &self.physics_held_out {
            member.exclude(
                &mut randomization.physics,
                &mut randomization.spin_inertia_scale,
            );
        }
    }

    /// Whether any override is set (a scenario must then be copied and changed).
    pub fn overrides_flights(&self) -> bool {
        self.yaw_steps.is_some()
            || self.trajectory_smoothing_s.is_some()
            || self.setpoint_stamped_at_send.is_some()
            || !self.physics_only.is_empty()
            || !self.physics_held_out.is_empty()
    }

    /// Sets the overrides from command-line values, as `rotorfdi-train` and `rotorfdi eval`
    /// take them: a pair `[lo, hi]` is a range, a single value fixed (none: 0). Either yaw-step
    /// value turns the steps on, the other keeping its [`YawStepAugmentation::default`].
    pub fn set_flight_overrides(
        &mut self,
        yaw_steps_per_minute: Option<&[f64]>,
        yaw_step_deg: Option<&[f64]>,
        trajectory_smoothing_s: Option<&[f64]>,
        setpoint_stamped_at_send: Option<f64>,
    ) {
        if setpoint_stamped_at_send.is_some() {
            self.setpoint_stamped_at_send = setpoint_stamped_at_send;
        }
        let range = |values: &[f64]| match *values {
            [lo, hi, ..] => Range::Between([lo, hi]),
            [value] => Range::Fixed(value),
            [] => Range::Fixed(0.0),
        };
        if yaw_steps_per_minute.is_some() || yaw_step_deg.is_some() {
            let mut steps = YawStepAugmentation::default();
            if let Some(values) = yaw_steps_per_minute {
                steps.per_minute = range(values);
            }
            if let Some(values) = yaw_step_deg {
                steps.step_deg = range(values);
            }
            self.yaw_steps = Some(steps);
        }
        if let Some(values) = trajectory_smoothing_s {
            self.trajectory_smoothing_s = Some(range(values));
        }
    }

    /// Longest window any model reads, steps.
    pub fn longest_window(&self) -> usize {
        self.region_window.max(self.locator_window)
    }

    /// Checks the values that would otherwise fail late or silently.
    pub fn validate(&self) -> Result<(), TrainError> {
        let fail = |m: String| Err(TrainError::Config(m));
        self.pipeline.validate()?;
        if self.region_window == 0 || self.locator_window == 0 || self.stride == 0 {
            return fail("window lengths and stride must be at least 1 step".into());
        }
        if self.threads == 0 {
            return fail("threads must be at least 1".into());
        }
        for (what, features) in [
            ("region_features", &self.region_features),
            ("locator_features", &self.locator_features),
        ] {
            if features.is_empty() {
                return fail(format!("{what} must name at least one feature"));
            }
            for (i, feature) in features.iter().enumerate() {
                if features[..i].contains(feature) {
                    return fail(format!("{what} names {feature} twice"));
                }
            }
        }
        if self.fault_free_flights + self.faulty_flights_per_motor == 0 {
            return fail("no flights requested".into());
        }
        if !(0.0..=1.0).contains(&self.partial_failure_share) {
            return fail(format!(
                "partial_failure_share {} must lie in [0, 1]",
                self.partial_failure_share
            ));
        }
        self.partial.validate().map_err(TrainError::Config)?;
        if !(0.0..=1.0).contains(&self.reallocated_share) {
            return fail(format!(
                "reallocated_share {} must lie in [0, 1]",
                self.reallocated_share
            ));
        }
        if !(self.warmup_s.is_finite() && self.warmup_s >= 0.0) {
            return fail(format!("warmup_s {} must be >= 0", self.warmup_s));
        }
        if !(self.fault_warmup_s.is_finite() && self.fault_warmup_s >= 0.0) {
            return fail(format!(
                "fault_warmup_s {} must be >= 0",
                self.fault_warmup_s
            ));
        }
        for rule in [self.labels, self.locator_labels] {
            let min_post_s = rule.min_post_fault_steps as f64 / self.pipeline.rate_hz;
            if !(rule.max_post_fault_s.is_finite() && rule.max_post_fault_s > min_post_s) {
                return fail(format!(
                    "max_post_fault_s {} must exceed min_post_fault_steps ({min_post_s} s)",
                    rule.max_post_fault_s
                ));
            }
            if !(0.0..=1.0).contains(&rule.early_fraction) {
                return fail(format!(
                    "early_fraction {} must be in [0, 1]",
                    rule.early_fraction
                ));
            }
            if rule.early_fraction > 0.0
                && !(rule.early_s.is_finite()
                    && rule.early_s >= min_post_s
                    && rule.early_s <= rule.max_post_fault_s)
            {
                return fail(format!(
                    "early_s {} must lie between min_post_fault_steps ({min_post_s} s) and max_post_fault_s ({} s)",
                    rule.early_s, rule.max_post_fault_s
                ));
            }
        }
        if !(0.0..=1.0).contains(&self.hard_negative_fraction) {
            return fail(format!(
                "hard_negative_fraction {} must be in [0, 1]",
                self.hard_negative_fraction
            ));
        }
        if self.locator_hard_negative_model.is_some() && self.targets.locator_no_fault == 0 {
            return fail(
                "locator_hard_negative_model mines the locators' no_fault class, but \
                 targets.locator_no_fault is 0 (no such class)"
                    .to_string(),
            );
        }
        // The overrides end up in a scenario's randomization: check them where scenario
        // files are checked, so the bounds live in one place.
        let mut overridden = Randomization::default();
        self.override_randomization(&mut overridden);
        if let Err(message) = overridden.validate() {
            return fail(format!(
                "yaw_steps / trajectory_smoothing_s / setpoint_stamped_at_send / physics: {message}"
            ));
        }
        let split = self.split;
        if !(split.train > 0.0 && split.validation >= 0.0 && split.train + split.validation <= 1.0)
        {
            return fail(format!(
                "split fractions {split:?} must be >= 0 with 0 < train and train + validation <= 1"
            ));
        }
        let aug = self.augmentation;
        if !(aug.scale_min.is_finite()
            && aug.scale_max.is_finite()
            && 0.0 < aug.scale_min
            && aug.scale_min <= aug.scale_max
            && aug.noise_std_fraction.is_finite()
            && aug.noise_std_fraction >= 0.0)
        {
            return fail(format!(
                "augmentation {aug:?} needs 0 < scale_min <= scale_max and noise >= 0"
            ));
        }
        Ok(())
    }
}
