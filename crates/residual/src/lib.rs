#![forbid(unsafe_code)]
//! Attitude residual features on a fixed-rate grid, and the sliding windows
//! the fault classifiers read.
//!
//! # Why one definition
//!
//! The classifiers learn what a fault looks like in the residual between the
//! attitude the controller asked for and the attitude the vehicle has. If
//! training, log replay and the live daemon computed that residual even
//! slightly differently (another interpolation, another wrap, another
//! derivative on the first step) the model would be judged on features it
//! never saw. So there is exactly one implementation, the streaming
//! [`ResidualPipeline`]; the offline helpers [`residuals_of`] and
//! [`residuals_with_counters`] only merge two recorded streams by time (clock
//! epoch by clock epoch, so a log spanning a reboot replays like the live
//! link saw it) and push them through that same pipeline, sample by sample.
//!
//! # Features
//!
//! Per grid step, fourteen numbers in [`Feature::ALL`] order: roll, pitch and yaw
//! residuals `setpoint − measured`, each wrapped to (−π, π] (so a setpoint of
//! 179° against a measured −179° is −2°, not 358°), and the three Euler-rate
//! residuals `d/dt(setpoint angle) − measured Euler rate`. The measured Euler
//! rates come from the gyro through the standard kinematic transform
//! ([`attitude::euler_rates_from_body`], paper eq. 10-11, with `|cos θ|`
//! clamped to [`attitude::COS_PITCH_MIN`]). The setpoint has no rate signal,
//! so its derivative is the backward difference of its resampled angles on
//! the grid (difference wrapped, i.e. unwrapped across ±π).
//!
//! Three more columns carry the setpoint's own Euler rates (that same backward
//! difference), not a residual. A residual alone cannot tell a vehicle that
//! left its setpoint from a setpoint that left the vehicle: a failure tips the
//! vehicle away, while a commanded step, a yaw-setpoint jump or the feed-forward
//! tilt of a jerk-limited path moves the setpoint first and leaves the same
//! residual behind. The setpoint rate says which of the two moved, so a model
//! may read it beside the residuals; each model names the columns it reads in
//! its metadata, so models trained on the six residuals alone keep working.
//!
//! The next three columns are the angle residuals' *innovations*: what is left
//! of each after an online fit, per flight, of how this vehicle's controller
//! lags its own moving setpoint ([`tracking`]). Two controllers leave different
//! residuals behind the same manoeuvre (PX4 lags the raw setpoint, ArduPilot
//! publishes the target it already shaped); the innovation takes out what the
//! fit explains, whichever controller flies, and keeps what a failure pushes in.
//!
//! The last two carry the setpoint's own roll and pitch, the tilt the vehicle is
//! asked to hold. Rotor drag acts at each hub against the air-relative
//! velocity, so when one rotor stops, the drag it no longer makes turns the
//! vehicle in yaw by an amount set by the airspeed and its direction, up to
//! several times the reaction torque the rotor took with it; the yaw that
//! tells a rotor from its coaxial partner is read against it. Holding position
//! in wind or flying forward, the tilt is what says where the air comes from.
//!
//! Steps with motor commands ([`commands`]) also carry each rotor's command spread and its
//! change, and, when the pipeline was given the airframe's [`TorqueModel`]
//! ([`ResidualPipeline::set_torque_model`]), three *torque mismatches*: the angular
//! acceleration the commands asked for and the gyro did not see ([`torque`]). Newton holds on
//! every vehicle under every controller, so a manoeuvre leaves none and a lost rotor leaves its
//! own torque: its arm's direction in roll and pitch, its spin's sign in yaw. Beside them, three
//! *torque innovations*: the same difference against the law this vehicle's flight has shown
//! so far (how much of `α_cmd` it gets and how late), which no airframe file describes exactly.
//!
//! **Fallback:** when a measured source carries no body rates (either of the
//! two samples bracketing a grid point lacks them), the measured Euler rates
//! are computed exactly like the setpoint's: the backward difference of the
//! resampled measured angles. Both differences are defined as 0 on a stream's
//! first grid point in a segment, which has no predecessor to difference
//! against; a gyro-derived rate needs no predecessor and is used as is.
//!
//! # The grid
//!
//! Measured attitude (10-250 Hz) and setpoints arrive independently, with
//! jitter and drops. Features are produced on the absolute grid `t_k = k /
//! rate_hz` of the sample clock (50 Hz by default), so two replays of the same
//! log, or a replay and the live run, put steps at identical times whatever
//! the first sample's phase. Each stream is interpolated onto the grid on its
//! own: attitude by slerp between the two bracketing samples (quaternions, so
//! there is no Euler seam to mishandle), gyro rates linearly. A stream keeps
//! only its previous sample; each new sample yields the grid values it now
//! brackets into a small fixed-capacity ring. A grid step is emitted when both
//! rings hold the same index; values the other stream can no longer reach are
//! discarded. Every buffer is sized from [`PipelineConfig`] and allocated in
//! [`ResidualPipeline::new`]: pushing, polling and windowing never allocate,
//! so the daemon's latency does not depend on the allocator.
//!
//! # Segments
//!
//! Windows must only ever contain uniformly spaced, contiguous steps. Anything
//! that would break that ends the current *segment*: a gap longer than
//! `max_gap_s` in either stream (including one stream running so far ahead of
//! the other that its buffer fills), a timestamp going back by `max_gap_s` or
//! more (an autopilot reboot), or a non-finite, out-of-range or degenerate
//! value. The pipeline then emits one [`PipelineEvent::SegmentReset`] (only if
//! the segment emitted steps, so an outage yields one event, not a burst),
//! forgets both streams' interpolation state and starts again from the next
//! valid samples of both; consumers reset their [`Window`]s on that event. Minor
//! faults of a link do not end segments: a repeated timestamp is dropped as a
//! duplicate, a sample less than `max_gap_s` late as reordered, both counted
//! in [`Counters`]. Within a segment, step times strictly increase by one
//! grid period. The pipeline never panics, whatever it is fed.
//!
//! # Windows
//!
//! [`Window`] keeps the newest `length` steps of the features a model wants,
//! normalised with the model's mean and std, in a buffer of twice that length
//! where each row is written twice; the newest `length` rows are therefore
//! always one contiguous, oldest-first slice for the model, at O(1) per push.

pub mod attitude;
pub mod commands;
mod fit;
mod offline;
mod pipeline;
mod resample;
mod ring;
pub mod torque;
pub mod tracking;
mod window;

pub use attitude::{Attitude, AttitudeError, Quaternion};
pub use commands::{CommandColumns, CommandError, CommandSample, MAX_COMMANDS};
pub use offline::{residuals_of, residuals_with_commands, residuals_with_counters};
pub use pipeline::{
    ConfigError, Counters, MAX_BODY_RATE_RAD_S, MAX_BUFFER_GRID_POINTS, MAX_GRID_INDEX,
    MAX_RATE_HZ, MeasuredSample, PipelineConfig, PipelineEvent, ResetReason, ResidualPipeline,
    SetpointSample, Stream,
};
pub use torque::{TorqueModel, TorqueModelError};
pub use window::{SpecError, Window, WindowSpec, reads_commands};

use serde::{Deserialize, Serialize};
use std::fmt;

/// Number of attitude features per [`ResidualStep`] ([`Feature::ALL`]).
pub const FEATURE_COUNT: usize = 14;

/// One model input column. The attitude features' discriminant order is the column order of
/// [`ResidualStep::features`]; the command columns ([`commands`]) name a rotor (0-based here,
/// 1-based in their names, like the motor numbering).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Feature {
    Roll,
    Pitch,
    Yaw,
    RollRate,
    PitchRate,
    YawRate,
    RollSetpointRate,
    PitchSetpointRate,
    YawSetpointRate,
    RollInnovation,
    PitchInnovation,
    YawInnovation,
    RollSetpoint,
    PitchSetpoint,
    /// `command_N`: rotor N's command spread, `(c − c̄) / c̄`.
    Command(u8),
    /// `command_change_N`: rotor N's spread minus its recent average.
    CommandChange(u8),
    /// `torque_mismatch_roll/pitch/yaw` (axis 0, 1, 2): the angular acceleration the commands
    /// asked for and the vehicle did not get ([`torque`]).
    TorqueMismatch(u8),
    /// `torque_innovation_roll/pitch/yaw` (axis 0, 1, 2): the angular acceleration that this
    /// vehicle's own commanded-to-measured law, learned during the flight, does not explain
    /// ([`torque`]).
    TorqueInnovation(u8),
}

impl Feature {
    /// The attitude features in [`ResidualStep::features`] order.
    pub const ALL: [Feature; FEATURE_COUNT] = [
        Feature::Roll,
        Feature::Pitch,
        Feature::Yaw,
        Feature::RollRate,
        Feature::PitchRate,
        Feature::YawRate,
        Feature::RollSetpointRate,
        Feature::PitchSetpointRate,
        Feature::YawSetpointRate,
        Feature::RollInnovation,
        Feature::PitchInnovation,
        Feature::YawInnovation,
        Feature::RollSetpoint,
        Feature::PitchSetpoint,
    ];

    /// The six residuals `setpoint − measured` (angles, then Euler rates): the paper's inputs,
    /// the first six of [`Feature::ALL`].
    pub const RESIDUALS: [Feature; 6] = *Feature::ALL.first_chunk::<6>().unwrap();

    /// The command columns of an airframe with `rotors` rotors: every spread, then every change.
    pub fn commands(rotors: usize) -> Vec<Feature> {
        let rotors = rotors.min(MAX_COMMANDS) as u8;
        (0..rotors)
            .map(Feature::Command)
            .chain((0..rotors).map(Feature::CommandChange))
            .collect()
    }

    /// The three torque-mismatch columns, roll first.
    pub const TORQUE_MISMATCH: [Feature; 3] = [
        Feature::TorqueMismatch(0),
        Feature::TorqueMismatch(1),
        Feature::TorqueMismatch(2),
    ];

    /// The three torque-innovation columns, roll first.
    pub const TORQUE_INNOVATION: [Feature; 3] = [
        Feature::TorqueInnovation(0),
        Feature::TorqueInnovation(1),
        Feature::TorqueInnovation(2),
    ];

    /// Whether the column exists only on steps with motor commands.
    pub const fn needs_commands(self) -> bool {
        matches!(
            self,
            Feature::Command(_)
                | Feature::CommandChange(_)
                | Feature::TorqueMismatch(_)
                | Feature::TorqueInnovation(_)
        )
    }

    /// Whether the column is computed only by a pipeline given the airframe's [`TorqueModel`]
    /// (the torque mismatches and innovations; without one they are 0).
    pub const fn needs_torque_model(self) -> bool {
        matches!(
            self,
            Feature::TorqueMismatch(_) | Feature::TorqueInnovation(_)
        )
    }

    /// The rotor (0-based) a command column reads, `None` for the attitude features.
    pub const fn rotor(self) -> Option<usize> {
        match self {
            Feature::Command(i) | Feature::CommandChange(i) => Some(i as usize),
            _ => None,
        }
    }

    /// The name used in model metadata and logs.
    pub fn name(self) -> std::borrow::Cow<'static, str> {
        let fixed = match self {
            Feature::Roll => "roll",
            Feature::Pitch => "pitch",
            Feature::Yaw => "yaw",
            Feature::RollRate => "roll_rate",
            Feature::PitchRate => "pitch_rate",
            Feature::YawRate => "yaw_rate",
            Feature::RollSetpointRate => "roll_setpoint_rate",
            Feature::PitchSetpointRate => "pitch_setpoint_rate",
            Feature::YawSetpointRate => "yaw_setpoint_rate",
            Feature::RollInnovation => "roll_innovation",
            Feature::PitchInnovation => "pitch_innovation",
            Feature::YawInnovation => "yaw_innovation",
            Feature::RollSetpoint => "roll_setpoint",
            Feature::PitchSetpoint => "pitch_setpoint",
            Feature::Command(i) => return format!("command_{}", i as usize + 1).into(),
            Feature::CommandChange(i) => {
                return format!("command_change_{}", i as usize + 1).into();
            }
            Feature::TorqueMismatch(0) => "torque_mismatch_roll",
            Feature::TorqueMismatch(1) => "torque_mismatch_pitch",
            Feature::TorqueMismatch(_) => "torque_mismatch_yaw",
            Feature::TorqueInnovation(0) => "torque_innovation_roll",
            Feature::TorqueInnovation(1) => "torque_innovation_pitch",
            Feature::TorqueInnovation(_) => "torque_innovation_yaw",
        };
        fixed.into()
    }

    /// Inverse of [`Feature::name`].
    pub fn from_name(name: &str) -> Option<Feature> {
        let rotor = |digits: &str| {
            let n: usize = digits.parse().ok()?;
            // No leading zeros or signs: exactly one spelling per column.
            (digits == n.to_string() && (1..=MAX_COMMANDS).contains(&n)).then(|| (n - 1) as u8)
        };
        if let Some(digits) = name.strip_prefix("command_change_") {
            return rotor(digits).map(Feature::CommandChange);
        }
        if let Some(digits) = name.strip_prefix("command_") {
            return rotor(digits).map(Feature::Command);
        }
        Feature::ALL
            .into_iter()
            .chain(Feature::TORQUE_MISMATCH)
            .chain(Feature::TORQUE_INNOVATION)
            .find(|f| f.name() == name)
    }

    /// [`Feature::from_name`] for names read from metadata or a command line: an unknown name
    /// is an error that lists the known ones.
    pub fn parse(name: &str) -> Result<Feature, SpecError> {
        Feature::from_name(name).ok_or_else(|| SpecError::UnknownFeature(name.to_owned()))
    }

    /// Every feature name, comma-separated, in [`Feature::ALL`] order, then the command columns.
    pub fn known_names() -> String {
        let mut names: Vec<String> = Feature::ALL.iter().map(|f| f.name().into_owned()).collect();
        names.push(format!(
            "command_N, command_change_N (N = 1..={MAX_COMMANDS})"
        ));
        names.extend(Feature::TORQUE_MISMATCH.map(|f| f.name().into_owned()));
        names.extend(Feature::TORQUE_INNOVATION.map(|f| f.name().into_owned()));
        names.join(", ")
    }

    /// Column of an attitude feature in [`ResidualStep::features`]; `None` for command columns.
    pub const fn index(self) -> Option<usize> {
        match self {
            Feature::Command(_)
            | Feature::CommandChange(_)
            | Feature::TorqueMismatch(_)
            | Feature::TorqueInnovation(_) => None,
            // Fieldless variants come first, so the discriminant is the column.
            Feature::Roll => Some(0),
            Feature::Pitch => Some(1),
            Feature::Yaw => Some(2),
            Feature::RollRate => Some(3),
            Feature::PitchRate => Some(4),
            Feature::YawRate => Some(5),
            Feature::RollSetpointRate => Some(6),
            Feature::PitchSetpointRate => Some(7),
            Feature::YawSetpointRate => Some(8),
            Feature::RollInnovation => Some(9),
            Feature::PitchInnovation => Some(10),
            Feature::YawInnovation => Some(11),
            Feature::RollSetpoint => Some(12),
            Feature::PitchSetpoint => Some(13),
        }
    }

    /// The flat column of this feature in [`ResidualStep::columns`]: the attitude features,
    /// then [`MAX_COMMANDS`] spreads, then as many changes, then the three torque mismatches and
    /// the three torque innovations.
    pub const fn column(self) -> usize {
        match self {
            Feature::Command(i) => FEATURE_COUNT + i as usize,
            Feature::CommandChange(i) => FEATURE_COUNT + MAX_COMMANDS + i as usize,
            Feature::TorqueMismatch(axis) => FEATURE_COUNT + 2 * MAX_COMMANDS + torque_axis(axis),
            Feature::TorqueInnovation(axis) => {
                FEATURE_COUNT + 2 * MAX_COMMANDS + 3 + torque_axis(axis)
            }
            other => match other.index() {
                Some(i) => i,
                None => 0,
            },
        }
    }
}

/// A torque column's axis (0 roll, 1 pitch, 2 yaw; a larger number, which no name parses to,
/// reads as yaw as its name does).
const fn torque_axis(axis: u8) -> usize {
    if axis < 2 { axis as usize } else { 2 }
}

/// Width of [`ResidualStep::columns`].
pub const COLUMN_COUNT: usize = FEATURE_COUNT + 2 * MAX_COMMANDS + 6;

impl TryFrom<String> for Feature {
    type Error = SpecError;
    fn try_from(name: String) -> Result<Self, SpecError> {
        Feature::parse(&name)
    }
}

impl From<Feature> for String {
    fn from(feature: Feature) -> String {
        feature.name().into_owned()
    }
}

impl fmt::Display for Feature {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// The features at one grid time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ResidualStep {
    /// Grid time `k / rate_hz`, seconds on the sample clock.
    pub time_s: f64,
    /// Values in [`Feature::ALL`] order: radians, then rad/s (rate residuals, then the
    /// setpoint's Euler rates).
    pub features: [f32; FEATURE_COUNT],
    /// The motor-command columns, when the step carries commands.
    #[serde(default)]
    pub commands: CommandColumns,
}

impl ResidualStep {
    /// A step without commands.
    pub fn new(time_s: f64, features: [f32; FEATURE_COUNT]) -> ResidualStep {
        ResidualStep {
            time_s,
            features,
            commands: CommandColumns::NONE,
        }
    }

    /// One column's value; a command column beyond the step's rotors is 0.
    pub fn get(&self, feature: Feature) -> f32 {
        let command = |values: &[f32; MAX_COMMANDS], i: u8| {
            if i < self.commands.count {
                values[i as usize]
            } else {
                0.0
            }
        };
        match feature {
            Feature::Command(i) => command(&self.commands.spread, i),
            Feature::CommandChange(i) => command(&self.commands.change, i),
            Feature::TorqueMismatch(axis) if self.commands.count > 0 => {
                self.commands.torque_mismatch[torque_axis(axis)]
            }
            Feature::TorqueInnovation(axis) if self.commands.count > 0 => {
                self.commands.torque_innovation[torque_axis(axis)]
            }
            other => other.index().map_or(0.0, |i| self.features[i]),
        }
    }

    /// Every column flat, in [`Feature::column`] order (what training stores per step).
    pub fn columns(&self) -> [f32; COLUMN_COUNT] {
        let mut out = [0.0; COLUMN_COUNT];
        out[..FEATURE_COUNT].copy_from_slice(&self.features);
        let n = self.commands.count as usize;
        out[FEATURE_COUNT..FEATURE_COUNT + n].copy_from_slice(&self.commands.spread[..n]);
        out[FEATURE_COUNT + MAX_COMMANDS..FEATURE_COUNT + MAX_COMMANDS + n]
            .copy_from_slice(&self.commands.change[..n]);
        if n > 0 {
            let first = Feature::TorqueMismatch(0).column();
            out[first..first + 3].copy_from_slice(&self.commands.torque_mismatch);
            let first = Feature::TorqueInnovation(0).column();
            out[first..first + 3].copy_from_slice(&self.commands.torque_innovation);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feature_names_round_trip_and_match_indices() {
        for (i, feature) in Feature::ALL.into_iter().enumerate() {
            assert_eq!(feature.index(), Some(i));
            assert_eq!(feature.column(), i);
            assert_eq!(Feature::from_name(&feature.name()), Some(feature));
            assert_eq!(feature.to_string(), feature.name());
        }
        assert_eq!(Feature::from_name("Roll"), None);
        assert_eq!(Feature::YawRate.name(), "yaw_rate");
    }

    #[test]
    fn command_columns_are_named_by_one_based_rotor_with_one_spelling() {
        for feature in Feature::commands(MAX_COMMANDS) {
            assert_eq!(Feature::from_name(&feature.name()), Some(feature));
            assert!(feature.column() >= FEATURE_COUNT && feature.column() < COLUMN_COUNT);
        }
        assert_eq!(Feature::from_name("command_1"), Some(Feature::Command(0)));
        assert_eq!(
            Feature::from_name("command_change_16"),
            Some(Feature::CommandChange(15))
        );
        for bad in [
            "command_0",
            "command_01",
            "command_33",
            "command_+1",
            "command_",
        ] {
            assert_eq!(Feature::from_name(bad), None, "{bad}");
        }
        let json = serde_json_like(Feature::Command(2));
        assert_eq!(json, "command_3");
    }

    fn serde_json_like(feature: Feature) -> String {
        String::from(feature)
    }

    #[test]
    fn a_step_reads_command_columns_only_up_to_its_rotor_count() {
        let mut step = ResidualStep::new(0.0, [1.0; FEATURE_COUNT]);
        step.commands.spread[3] = 0.5;
        assert_eq!(step.get(Feature::Command(3)), 0.0, "count 0: no commands");
        step.commands.count = 4;
        assert_eq!(step.get(Feature::Command(3)), 0.5);
        assert_eq!(step.columns()[Feature::Command(3).column()], 0.5);
        assert_eq!(step.get(Feature::Roll), 1.0);
    }
}
