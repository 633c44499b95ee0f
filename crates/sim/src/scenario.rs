//! Scenario files: what a flight does and how broadly its vehicle and world are randomized.
//!
//! A number in a scenario may be written as a value (`3.0`) or as a range (`[2.0, 5.0]`) from
//! which each flight draws uniformly. That one rule covers both the manoeuvre itself (orbit
//! radius, step amplitude, ...) and the domain randomization in `[randomization]`.

use std::path::Path;

use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::physics::PhysicsFamily;

/// The most gusts per minute a scenario may ask for: one a second is already a storm.
pub const MAX_GUSTS_PER_MINUTE: f64 = 60.0;

/// A value or a uniform range `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Range {
    /// Always this value.
    Fixed(f64),
    /// Uniform in `[lo, hi]`.
    Between([f64; 2]),
}

impl std::fmt::Display for Range {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Range::Fixed(v) => write!(f, "{v}"),
            Range::Between([lo, hi]) => write!(f, "{lo}-{hi}"),
        }
    }
}

impl Range {
    /// Draws a value.
    pub fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match *self {
            Range::Fixed(v) => v,
            Range::Between([lo, hi]) if hi > lo => rng.random_range(lo..=hi),
            Range::Between([lo, _]) => lo,
        }
    }

    /// The middle of the range (the nominal value).
    pub fn nominal(&self) -> f64 {
        match *self {
            Range::Fixed(v) => v,
            Range::Between([lo, hi]) => 0.5 * (lo + hi),
        }
    }

    /// Lowest and highest value it can draw.
    pub fn bounds(&self) -> (f64, f64) {
        match *self {
            Range::Fixed(v) => (v, v),
            Range::Between([lo, hi]) => (lo, hi),
        }
    }

    /// Finite, and `lo <= hi`.
    pub fn is_valid(&self) -> bool {
        self.valid()
    }

    fn valid(&self) -> bool {
        match *self {
            Range::Fixed(v) => v.is_finite(),
            Range::Between([lo, hi]) => lo.is_finite() && hi.is_finite() && lo <= hi,
        }
    }
}

/// Domain randomization ranges. Every field is drawn once per flight (per rotor or per axis
/// where the name says so). Defaults are the ranges the product is trained on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Randomization {
    /// Mass scale factor.
    pub mass_scale: Range,
    /// Inertia scale factor, drawn per axis.
    pub inertia_scale: Range,
    /// Thrust-coefficient scale factor, drawn per rotor.
    pub thrust_coefficient_scale: Range,
    /// Motor time constant in seconds, drawn per rotor; absent = the airframe's own values.
    pub motor_time_constant_s: Option<Range>,
    /// Yaw-moment ratio scale factor (one per flight: same propellers).
    pub yaw_moment_ratio_scale: Range,
    /// Rotor spin-inertia scale factor (one per flight: same propellers).
    pub spin_inertia_scale: Range,
    /// Controller gain scale factor, drawn per gain.
    pub gain_scale: Range,
    /// Attitude estimate noise σ, degrees, per axis.
    pub attitude_noise_deg: Range,
    /// Correlation time of the attitude estimate error, seconds (0 = white).
    pub attitude_noise_correlation_s: Range,
    /// Gyro white noise σ, degrees per second.
    pub gyro_noise_deg_s: Range,
    /// Gyro bias magnitude per axis, degrees per second (random sign).
    pub gyro_bias_deg_s: Range,
    /// Mean wind speed, m/s, from a uniformly random direction.
    pub wind_mean_m_s: Range,
    /// Turbulence σ, m/s, per axis.
    pub turbulence_sigma_m_s: Range,
    /// Discrete gusts per minute.
    pub gusts_per_minute: Range,
    /// Peak gust speed, m/s.
    pub gust_peak_m_s: Range,
    /// Attitude (and gyro) publication rate, Hz.
    pub attitude_rate_hz: Range,
    /// Attitude-setpoint publication rate, Hz.
    pub setpoint_rate_hz: Range,
    /// Timestamp jitter, seconds (uniform ± this).
    pub timestamp_jitter_s: Range,
    /// Probability that a published sample is dropped.
    pub drop_probability: Range,
    /// Abrupt yaw-setpoint steps per minute (Poisson arrivals; 0 = none). Stands in for what a
    /// slewed mission never produces but real vehicles do: an estimator heading reset the
    /// controller does not absorb, an operator or companion computer commanding a new heading
    /// without a slew. The setpoint jumps, then the position loop slews it back.
    pub yaw_setpoint_steps_per_minute: Range,
    /// Size of each yaw-setpoint step, degrees (random sign).
    pub yaw_setpoint_step_deg: Range,
    /// Moving-average width of the position setpoint path, seconds: the trajectory
    /// generator's jerk limit (0.2-1.5 s is 1-7.5 m/s³ at the missions' 1.5 m/s², the span of
    /// PX4's and ArduPilot's defaults). 0 = the raw path, whose acceleration steps at every
    /// ramp end and waypoint with no feed-forward of it (a companion computer sending bare
    /// position setpoints). The default spans both kinds of autopilot, 0-1.5 s.
    pub trajectory_smoothing_s: Range,
    /// Probability that a flight's autopilot stamps attitude setpoints at sending rather than
    /// at computing, re-sending an unchanged one at every publication (ArduPilot does; PX4
    /// does not). Their finite-difference rates then saw-tooth wherever the publication rate
    /// does not divide the position loop's (30-58 °/s around a steady 42 °/s on an orbit), a
    /// stream the detector must tolerate from a real ArduPilot. Default 0: PX4's stamps.
    pub setpoint_stamped_at_send: f64,
    /// The thrust curve of the published motor commands: the command `c` of a rotor asked for
    /// thrust share `u` solves `u = (1 − e)·c + e·c²` (ArduPilot's `MOT_THST_EXPO`; PX4's
    /// `actuator_motors` are thrust, e = 0; e = 1 is rotor speed, what this simulator's
    /// motors take). Drawn per flight, default 0–1, so no model learns one autopilot's curve.
    pub command_thrust_expo: Range,
    /// Probability that a flight's published commands are PWM-quantised (1000 steps over the
    /// range, what `SERVO_OUTPUT_RAW` and `actuator_outputs` carry). Default 0.5.
    pub command_pwm_probability: f64,
    /// The structure of the physics: stop modes, motors, coaxial wake, aerodynamics and the
    /// controller (`[randomization.physics]`, see [`crate::physics`]).
    pub physics: PhysicsFamily,
}

impl Default for Randomization {
    fn default() -> Self {
        use Range::{Between, Fixed};
        Self {
            mass_scale: Between([0.85, 1.15]),
            inertia_scale: Between([0.8, 1.2]),
            thrust_coefficient_scale: Between([0.9, 1.1]),
            motor_time_constant_s: Some(Between([0.02, 0.06])),
            yaw_moment_ratio_scale: Between([0.8, 1.2]),
            spin_inertia_scale: Between([0.5, 2.0]),
            gain_scale: Between([0.8, 1.2]),
            attitude_noise_deg: Between([0.05, 0.3]),
            attitude_noise_correlation_s: Between([0.0, 0.5]),
            gyro_noise_deg_s: Between([0.2, 1.0]),
            gyro_bias_deg_s: Between([0.0, 0.3]),
            wind_mean_m_s: Between([0.0, 6.0]),
            turbulence_sigma_m_s: Between([0.0, 3.0]),
            gusts_per_minute: Between([0.0, 2.0]),
            gust_peak_m_s: Between([0.0, 5.0]),
            attitude_rate_hz: Fixed(50.0),
            setpoint_rate_hz: Fixed(50.0),
            timestamp_jitter_s: Between([0.0, 0.003]),
            drop_probability: Between([0.0, 0.01]),
            yaw_setpoint_steps_per_minute: Fixed(0.0),
            yaw_setpoint_step_deg: Fixed(0.0),
            trajectory_smoothing_s: Between([0.0, 1.5]),
            setpoint_stamped_at_send: 0.0,
            command_thrust_expo: Between([0.0, 1.0]),
            command_pwm_probability: 0.5,
            physics: PhysicsFamily::default(),
        }
    }
}

impl Randomization {
    /// No randomization at all: the nominal vehicle, still air, noise-free sensors at 50 Hz.
    pub fn none() -> Self {
        use Range::Fixed;
        Self {
            mass_scale: Fixed(1.0),
            inertia_scale: Fixed(1.0),
            thrust_coefficient_scale: Fixed(1.0),
            motor_time_constant_s: None,
            yaw_moment_ratio_scale: Fixed(1.0),
            spin_inertia_scale: Fixed(1.0),
            gain_scale: Fixed(1.0),
            attitude_noise_deg: Fixed(0.0),
            attitude_noise_correlation_s: Fixed(0.0),
            gyro_noise_deg_s: Fixed(0.0),
            gyro_bias_deg_s: Fixed(0.0),
            wind_mean_m_s: Fixed(0.0),
            turbulence_sigma_m_s: Fixed(0.0),
            gusts_per_minute: Fixed(0.0),
            gust_peak_m_s: Fixed(0.0),
            attitude_rate_hz: Fixed(50.0),
            setpoint_rate_hz: Fixed(50.0),
            timestamp_jitter_s: Fixed(0.0),
            drop_probability: Fixed(0.0),
            yaw_setpoint_steps_per_minute: Fixed(0.0),
            yaw_setpoint_step_deg: Fixed(0.0),
            trajectory_smoothing_s: Fixed(0.0),
            setpoint_stamped_at_send: 0.0,
            command_thrust_expo: Fixed(1.0),
            command_pwm_probability: 0.0,
            physics: PhysicsFamily::nominal(),
        }
    }

    /// Checks every range: non-negative where it must be, rates in bounds, gust and step
    /// rates bounded (what a scenario file is checked against when it loads).
    pub fn validate(&self) -> Result<(), String> {
        let fields = [
            ("mass_scale", self.mass_scale),
            ("inertia_scale", self.inertia_scale),
            ("thrust_coefficient_scale", self.thrust_coefficient_scale),
            ("yaw_moment_ratio_scale", self.yaw_moment_ratio_scale),
            ("spin_inertia_scale", self.spin_inertia_scale),
            ("gain_scale", self.gain_scale),
            ("attitude_noise_deg", self.attitude_noise_deg),
            (
                "attitude_noise_correlation_s",
                self.attitude_noise_correlation_s,
            ),
            ("gyro_noise_deg_s", self.gyro_noise_deg_s),
            ("gyro_bias_deg_s", self.gyro_bias_deg_s),
            ("wind_mean_m_s", self.wind_mean_m_s),
            ("turbulence_sigma_m_s", self.turbulence_sigma_m_s),
            ("gusts_per_minute", self.gusts_per_minute),
            ("gust_peak_m_s", self.gust_peak_m_s),
            ("timestamp_jitter_s", self.timestamp_jitter_s),
            ("drop_probability", self.drop_probability),
        ];
        for (name, range) in fields {
            if !range.valid() || range_lo(range) < 0.0 {
                return Err(format!(
                    "randomization.{name}: {range:?} is not a non-negative range"
                ));
            }
        }
        for (name, range) in [
            ("attitude_rate_hz", self.attitude_rate_hz),
            ("setpoint_rate_hz", self.setpoint_rate_hz),
        ] {
            if !range.valid() || range_lo(range) < 1.0 || range_hi(range) > 1000.0 {
                return Err(format!(
                    "randomization.{name}: {range:?} must lie in [1, 1000] Hz"
                ));
            }
        }
        if let Some(tau) = self.motor_time_constant_s
            && (!tau.valid() || range_lo(tau) <= 0.0)
        {
            return Err(format!(
                "randomization.motor_time_constant_s: {tau:?} must be positive"
            ));
        }
        for (name, range, most) in [
            (
                "yaw_setpoint_steps_per_minute",
                self.yaw_setpoint_steps_per_minute,
                MAX_GUSTS_PER_MINUTE,
            ),
            ("yaw_setpoint_step_deg", self.yaw_setpoint_step_deg, 180.0),
            ("trajectory_smoothing_s", self.trajectory_smoothing_s, 10.0),
        ] {
            if !range.valid() || range_lo(range) < 0.0 || range_hi(range) > most {
                return Err(format!(
                    "randomization.{name}: {range:?} must lie in [0, {most}]"
                ));
            }
        }
        if !(0.0..=1.0).contains(&self.setpoint_stamped_at_send) {
            return Err(format!(
                "randomization.setpoint_stamped_at_send: {} is not a probability in [0, 1]",
                self.setpoint_stamped_at_send
            ));
        }
        if !self.command_thrust_expo.valid()
            || range_lo(self.command_thrust_expo) < 0.0
            || range_hi(self.command_thrust_expo) > 1.0
        {
            return Err(format!(
                "randomization.command_thrust_expo: {:?} must lie in [0, 1]",
                self.command_thrust_expo
            ));
        }
        if !(0.0..=1.0).contains(&self.command_pwm_probability) {
            return Err(format!(
                "randomization.command_pwm_probability: {} is not a probability in [0, 1]",
                self.command_pwm_probability
            ));
        }
        self.physics.validate()?;
        if range_hi(self.drop_probability) >= 1.0 {
            return Err("randomization.drop_probability must be below 1".into());
        }
        // Gust arrivals are drawn one by one for the whole flight, so an unbounded rate is an
        // unbounded allocation (fuzzing found `gusts_per_minute = 1e300` exhausting memory).
        if range_hi(self.gusts_per_minute) > MAX_GUSTS_PER_MINUTE {
            return Err(format!(
                "randomization.gusts_per_minute: {:?} must lie in [0, {MAX_GUSTS_PER_MINUTE}]",
                self.gusts_per_minute
            ));
        }
        Ok(())
    }
}

fn range_lo(r: Range) -> f64 {
    match r {
        Range::Fixed(v) => v,
        Range::Between([lo, _]) => lo,
    }
}

fn range_hi(r: Range) -> f64 {
    match r {
        Range::Fixed(v) => v,
        Range::Between([_, hi]) => hi,
    }
}

/// How the yaw setpoint is chosen along a path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum YawMode {
    /// Keep the start yaw.
    #[default]
    Fixed,
    /// Face the direction of travel.
    Tangent,
}

/// What the vehicle is asked to do.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Trajectory {
    /// Hold position, optionally rotating in yaw.
    Hold {
        /// Yaw rate while holding, degrees per second (0 = no rotation).
        #[serde(default = "zero")]
        yaw_rate_deg_s: Range,
    },
    /// Fly a polyline of waypoints (NED offsets from the start, metres) at a constant speed.
    Waypoints {
        /// Offsets from the start position, NED metres.
        points_m: Vec<[f64; 3]>,
        /// Path speed, m/s.
        speed_m_s: Range,
        /// Yaw along the path.
        #[serde(default)]
        yaw: YawMode,
    },
    /// Circle around a centre `radius_m` north of the start, at constant speed.
    Orbit {
        /// Radius, metres.
        radius_m: Range,
        /// Speed along the circle, m/s.
        speed_m_s: Range,
        /// Yaw along the circle.
        #[serde(default)]
        yaw: YawMode,
    },
    /// Lemniscate of Gerono through the start position.
    FigureEight {
        /// Half-length of the eight, metres.
        half_length_m: Range,
        /// Time for one full eight, seconds.
        period_s: Range,
    },
    /// Attitude setpoint steps with altitude hold (the direct attitude-setpoint mode).
    AttitudeSteps {
        /// Step amplitude, degrees (sign and axis drawn per step).
        amplitude_deg: Range,
        /// Time spent at each step, seconds.
        hold_s: Range,
        /// Time level between steps, seconds.
        rest_s: Range,
        /// Duration of the ramp at each change of setpoint, seconds (0: unshaped steps, a
        /// stick slammed or a scripted step).
        #[serde(default = "default_ramp")]
        ramp_s: Range,
        /// Heading change with each step, degrees (random sign; 0 = roll and pitch only).
        #[serde(default = "zero")]
        yaw_deg: Range,
        /// Rate at which the setpoint is sampled and held, Hz, as an offboard computer's
        /// SET_ATTITUDE_TARGET stream arrives (absent: continuous).
        #[serde(default)]
        hold_hz: Option<Range>,
    },
}

fn default_ramp() -> Range {
    Range::Between([0.08, 0.2])
}

fn zero() -> Range {
    Range::Fixed(0.0)
}

/// A flight type: where it starts, what it does, for how long, and how it is randomized.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name.
    pub name: String,
    /// One line for humans.
    #[serde(default)]
    pub description: String,
    /// Flight length, seconds.
    pub duration_s: Range,
    /// Altitude above the start point, metres (positive up).
    pub altitude_m: Range,
    /// Initial heading, degrees (a range draws it per flight).
    #[serde(default = "zero")]
    pub start_yaw_deg: Range,
    /// The manoeuvre.
    pub trajectory: Trajectory,
    /// Domain randomization ranges.
    #[serde(default)]
    pub randomization: Randomization,
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn from_file(path: &Path) -> Result<Self, SimError> {
        crate::load_toml_file(path, Self::from_toml)
    }

    /// Parses and validates scenario TOML text.
    pub fn from_toml(text: &str) -> Result<Self, SimError> {
        let scenario: Scenario = crate::parse_toml(text)?;
        scenario
            .validate()
            .map_err(|m| SimError::Invalid(format!("scenario {:?}: {m}", scenario.name)))?;
        Ok(scenario)
    }

    fn validate(&self) -> Result<(), String> {
        if !self.duration_s.valid()
            || range_lo(self.duration_s) <= 0.0
            || range_hi(self.duration_s) > 3600.0
        {
            return Err(format!(
                "duration_s {:?} must lie in (0, 3600] s",
                self.duration_s
            ));
        }
        if !self.altitude_m.valid() || !self.start_yaw_deg.valid() {
            return Err("altitude_m and start_yaw_deg must be finite".into());
        }
        let positive = |name: &str, r: &Range| {
            if r.valid() && range_lo(*r) > 0.0 {
                Ok(())
            } else {
                Err(format!("trajectory.{name} must be positive"))
            }
        };
        match &self.trajectory {
            Trajectory::Hold { yaw_rate_deg_s } => {
                if !yaw_rate_deg_s.valid() {
                    return Err("trajectory.yaw_rate_deg_s must be finite".into());
                }
            }
            Trajectory::Waypoints {
                points_m,
                speed_m_s,
                ..
            } => {
                if points_m.is_empty() || points_m.iter().flatten().any(|v| !v.is_finite()) {
                    return Err("trajectory.points_m needs at least one finite point".into());
                }
                positive("speed_m_s", speed_m_s)?;
            }
            Trajectory::Orbit {
                radius_m,
                speed_m_s,
                ..
            } => {
                positive("radius_m", radius_m)?;
                positive("speed_m_s", speed_m_s)?;
            }
            Trajectory::FigureEight {
                half_length_m,
                period_s,
            } => {
                positive("half_length_m", half_length_m)?;
                positive("period_s", period_s)?;
            }
            Trajectory::AttitudeSteps {
                amplitude_deg,
                hold_s,
                rest_s,
                ramp_s,
                yaw_deg,
                hold_hz,
            } => {
                positive("amplitude_deg", amplitude_deg)?;
                positive("hold_s", hold_s)?;
                positive("rest_s", rest_s)?;
                if let Some(hz) = hold_hz
                    && (!hz.valid() || range_lo(*hz) < 1.0 || range_hi(*hz) > 1000.0)
                {
                    return Err(format!(
                        "trajectory.hold_hz {hz:?} must lie in [1, 1000] Hz"
                    ));
                }
                if !ramp_s.valid() || range_lo(*ramp_s) < 0.0 || !yaw_deg.valid() {
                    return Err("trajectory.ramp_s must be >= 0 and yaw_deg finite".into());
                }
                if range_hi(*yaw_deg).abs() > 180.0 || range_lo(*yaw_deg).abs() > 180.0 {
                    return Err("trajectory.yaw_deg must lie within 180 degrees".into());
                }
                if range_hi(*amplitude_deg) > 45.0 {
                    return Err(
                        "trajectory.amplitude_deg above 45 degrees is not flyable here".into(),
                    );
                }
            }
        }
        self.randomization.validate()
    }
}
