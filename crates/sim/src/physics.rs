//! The structure of the physics, randomized: how a rotor fails, which controller flies, which
//! aerodynamic effects act, and the named members of that family for leave-one-out checks.
//!
//! # Why a family and not one model
//! A detector trained on one simulator learns that simulator's quirks. The first shipped
//! locators told the top rotor of an arm from the bottom one by the yaw kick of a motor
//! braking its rotor to a stop through its spin inertia (`J_r·ω̇`, ten times the steady drag
//! torque lost): a property of our motor model, not of multirotors. On another simulator's
//! flights the coaxial partner became the most common wrong answer. So the things that
//! differ between simulators and vehicles are drawn per flight (and the failure mode per
//! failure), not fixed:
//!
//! - **How a stopped rotor stops** ([`StopMode`]): spin-down through the motor lag (the
//!   commanded speed goes to zero, the motor drives the rotor down), coasting (an ESC or
//!   motor electrical failure: no motor torque at once, so the rotor's reaction torque on the
//!   body vanishes and it spins down on its own drag, `J_r·ω̇ = −k_q·ω²`, thrust lingering for
//!   tenths of a second), propeller loss (thrust and torque gone at once) and active braking
//!   (the ESC brakes with a time constant of its own).
//! - **The motors**: spin inertia down to none at all (no `J_r·ω̇` coupling), a reaction-torque
//!   coefficient per rotor, spin-down slower or faster than spin-up.
//! - **Coaxial pairs**: the bottom rotor's efficiency in the top rotor's wake (0.75–0.95 of
//!   an isolated rotor's thrust) and how much of the loss returns when the top rotor stops
//!   (0–100 %, a documented coaxial effect).
//! - **Aerodynamics and the vehicle**: rotor drag (blade flapping: a horizontal force
//!   against the air-relative velocity, proportional to thrust, at each hub, so it also
//!   makes a moment), a centre of gravity away from the geometric centre, battery sag (over
//!   the flight and under load), thrust fluctuation, ground effect near the ground.
//! - **The controller**: PX4's cascade or ArduPilot's (square-root attitude controller with
//!   input shaping and attitude-to-rate feed-forward, D on the rate error through its own
//!   filter), see [`crate::control`] and [`crate::control_ardupilot`].
//!
//! Every draw comes from streams of their own (see [`crate::flight`]), so a seed's mission,
//! vehicle, sensors and wind are the ones it always had.
//!
//! # Members and leave-one-out
//! [`PhysicsMember`] names one value of one axis (a stop mode, a controller, no spin inertia,
//! strong aerodynamics, ...). [`PhysicsMember::restrict`] turns a family into that member only
//! (what `rotorfdi eval --physics NAME` flies) and [`PhysicsMember::exclude`] removes it
//! (what a leave-one-out training run learns from), so "trained without it, evaluated on it"
//! measures whether a detector learned multirotors or our simulator.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::airframe::Airframe;
use crate::scenario::Range;

/// How a stopped rotor stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopMode {
    /// The commanded speed goes to zero and the motor drives the rotor down through its lag
    /// (spin-down time constant): the motor's braking torque kicks the body in yaw.
    SpinDown,
    /// No motor torque at once: no reaction torque on the body, the rotor spins down on its
    /// own aerodynamic drag, thrust lingering.
    Coast,
    /// The propeller is gone: thrust and reaction torque vanish at once.
    PropellerLoss,
    /// The ESC brakes the rotor to a stop with a time constant of its own.
    Brake,
}

impl StopMode {
    /// Every mode, in the order of [`StopModeWeights`].
    pub const ALL: [StopMode; 4] = [
        StopMode::SpinDown,
        StopMode::Coast,
        StopMode::PropellerLoss,
        StopMode::Brake,
    ];
}

/// Relative weights of the stop modes a failure is drawn from (they need not sum to 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StopModeWeights {
    /// Spin-down through the motor lag.
    pub spin_down: f64,
    /// Coasting.
    pub coast: f64,
    /// Propeller loss.
    pub propeller_loss: f64,
    /// Active braking.
    pub brake: f64,
}

impl Default for StopModeWeights {
    fn default() -> Self {
        Self {
            spin_down: 1.0,
            coast: 1.0,
            propeller_loss: 1.0,
            brake: 1.0,
        }
    }
}

impl StopModeWeights {
    /// Only `mode`.
    pub fn only(mode: StopMode) -> Self {
        let mut w = Self {
            spin_down: 0.0,
            coast: 0.0,
            propeller_loss: 0.0,
            brake: 0.0,
        };
        *w.weight_mut(mode) = 1.0;
        w
    }

    /// The weight of `mode`.
    pub fn weight(&self, mode: StopMode) -> f64 {
        match mode {
            StopMode::SpinDown => self.spin_down,
            StopMode::Coast => self.coast,
            StopMode::PropellerLoss => self.propeller_loss,
            StopMode::Brake => self.brake,
        }
    }

    fn weight_mut(&mut self, mode: StopMode) -> &mut f64 {
        match mode {
            StopMode::SpinDown => &mut self.spin_down,
            StopMode::Coast => &mut self.coast,
            StopMode::PropellerLoss => &mut self.propeller_loss,
            StopMode::Brake => &mut self.brake,
        }
    }

    fn total(&self) -> f64 {
        StopMode::ALL.iter().map(|&m| self.weight(m)).sum()
    }
}

/// Which attitude controller flies a flight.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// PX4's: attitude P on the quaternion error, rate PID with D on the measurement.
    Px4,
    /// ArduPilot's: input-shaped target, square-root attitude controller with rate
    /// feed-forward, rate PID with D on the error through its own filter.
    ArduPilot,
}

/// Relative weights of the controllers a flight is drawn from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerWeights {
    /// PX4-like.
    pub px4: f64,
    /// ArduPilot-like.
    pub ardupilot: f64,
}

impl Default for ControllerWeights {
    fn default() -> Self {
        Self {
            px4: 1.0,
            ardupilot: 1.0,
        }
    }
}

/// The family of physics a flight's structure is drawn from (`[randomization.physics]` in a
/// scenario file). Defaults are the family the product is trained on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsFamily {
    /// How a drawn stop stops.
    pub stop_modes: StopModeWeights,
    /// Time constant of an ESC's active brake, seconds.
    pub brake_time_constant_s: Range,
    /// Share of flights whose rotors have no spin inertia at all (no `J_r·ω̇` torque).
    pub zero_spin_inertia_probability: f64,
    /// Spin-down over spin-up time constant, per rotor.
    pub spin_down_time_constant_ratio: Range,
    /// Reaction-torque coefficient spread, a factor per rotor on the flight's `c`.
    pub yaw_moment_ratio_spread: Range,
    /// Thrust of a coaxial bottom rotor in the top rotor's wake, as a share of an isolated
    /// rotor's (drawn per flight; replaces the airframe's own ratio; absent: the airframe's).
    pub coaxial_efficiency: Option<Range>,
    /// Share of the wake loss that returns when the top rotor stops (0 none, 1 all).
    pub coaxial_recovery: Range,
    /// Which controller.
    pub controllers: ControllerWeights,
    /// Rotor drag: horizontal deceleration per m/s of air-relative velocity at hover thrust, 1/s.
    pub rotor_drag_per_s: Range,
    /// Horizontal centre-of-gravity offset from the geometric centre, metres (random direction).
    pub cg_offset_m: Range,
    /// Vertical centre-of-gravity offset, metres (signed: + is below the rotor plane).
    pub cg_offset_vertical_m: Range,
    /// Rotor speed lost to battery discharge by the end of the flight, share of full speed.
    pub battery_sag: Range,
    /// Rotor speed lost under load: share of full speed per unit of mean command above hover.
    pub battery_load_sag: Range,
    /// Thrust fluctuation σ per rotor, share of thrust (correlated over ~20 ms).
    pub thrust_noise: Range,
    /// Strength of ground effect (Cheeseman–Bennett, 1 the full model, 0 none).
    pub ground_effect: Range,
    /// Rotor radius for ground effect, metres.
    pub rotor_radius_m: f64,
}

impl Default for PhysicsFamily {
    fn default() -> Self {
        use Range::Between;
        Self {
            stop_modes: StopModeWeights::default(),
            brake_time_constant_s: Between([0.005, 0.03]),
            zero_spin_inertia_probability: 0.2,
            spin_down_time_constant_ratio: Between([0.7, 2.5]),
            yaw_moment_ratio_spread: Between([0.85, 1.15]),
            coaxial_efficiency: Some(Between([0.75, 0.95])),
            coaxial_recovery: Between([0.0, 1.0]),
            controllers: ControllerWeights::default(),
            rotor_drag_per_s: Between([0.0, 0.4]),
            cg_offset_m: Between([0.0, 0.03]),
            cg_offset_vertical_m: Between([-0.04, 0.04]),
            battery_sag: Between([0.0, 0.06]),
            battery_load_sag: Between([0.0, 0.1]),
            thrust_noise: Between([0.0, 0.03]),
            ground_effect: Between([0.5, 1.0]),
            rotor_radius_m: 0.15,
        }
    }
}

impl PhysicsFamily {
    /// The simulator before the family existed: every stop a spin-down, the airframe's own
    /// spin inertia, reaction torque and coaxial ratio, symmetric motor lag, PX4's controller,
    /// no rotor drag, CG offset, sag, thrust noise or ground effect.
    pub fn nominal() -> Self {
        use Range::Fixed;
        Self {
            stop_modes: StopModeWeights::only(StopMode::SpinDown),
            brake_time_constant_s: Fixed(0.01),
            zero_spin_inertia_probability: 0.0,
            spin_down_time_constant_ratio: Fixed(1.0),
            yaw_moment_ratio_spread: Fixed(1.0),
            coaxial_efficiency: None,
            coaxial_recovery: Fixed(0.0),
            controllers: ControllerWeights {
                px4: 1.0,
                ardupilot: 0.0,
            },
            rotor_drag_per_s: Fixed(0.0),
            cg_offset_m: Fixed(0.0),
            cg_offset_vertical_m: Fixed(0.0),
            battery_sag: Fixed(0.0),
            battery_load_sag: Fixed(0.0),
            thrust_noise: Fixed(0.0),
            ground_effect: Fixed(0.0),
            rotor_radius_m: 0.15,
        }
    }

    /// Checks every weight and range (what a scenario file is checked against).
    pub fn validate(&self) -> Result<(), String> {
        let weights = StopMode::ALL.map(|m| self.stop_modes.weight(m));
        if weights.iter().any(|w| !(w.is_finite() && *w >= 0.0)) || self.stop_modes.total() <= 0.0 {
            return Err(format!(
                "physics.stop_modes {:?}: weights must be non-negative with a positive sum",
                self.stop_modes
            ));
        }
        let c = self.controllers;
        if ![c.px4, c.ardupilot]
            .iter()
            .all(|w| w.is_finite() && *w >= 0.0)
            || c.px4 + c.ardupilot <= 0.0
        {
            return Err(format!(
                "physics.controllers {c:?}: weights must be non-negative with a positive sum"
            ));
        }
        if !(0.0..=1.0).contains(&self.zero_spin_inertia_probability) {
            return Err("physics.zero_spin_inertia_probability must lie in [0, 1]".into());
        }
        let efficiency = self.coaxial_efficiency.unwrap_or(Range::Fixed(0.5));
        let checks: [(&str, Range, f64, f64); 13] = [
            (
                "brake_time_constant_s",
                self.brake_time_constant_s,
                1e-4,
                1.0,
            ),
            (
                "spin_down_time_constant_ratio",
                self.spin_down_time_constant_ratio,
                0.1,
                10.0,
            ),
            (
                "yaw_moment_ratio_spread",
                self.yaw_moment_ratio_spread,
                0.0,
                3.0,
            ),
            ("coaxial_efficiency", efficiency, 0.05, 1.0),
            ("coaxial_recovery", self.coaxial_recovery, 0.0, 1.0),
            ("rotor_drag_per_s", self.rotor_drag_per_s, 0.0, 5.0),
            ("cg_offset_m", self.cg_offset_m, 0.0, 0.5),
            ("cg_offset_vertical_m", self.cg_offset_vertical_m, -0.5, 0.5),
            ("battery_sag", self.battery_sag, 0.0, 0.5),
            ("battery_load_sag", self.battery_load_sag, 0.0, 1.0),
            ("thrust_noise", self.thrust_noise, 0.0, 0.5),
            ("ground_effect", self.ground_effect, 0.0, 1.0),
            (
                "rotor_radius_m",
                Range::Fixed(self.rotor_radius_m),
                0.01,
                2.0,
            ),
        ];
        for (name, range, lo, hi) in checks {
            let (a, b) = range.bounds();
            if !range.is_valid() || a < lo || b > hi {
                return Err(format!(
                    "physics.{name}: {range:?} must lie in [{lo}, {hi}]"
                ));
            }
        }
        Ok(())
    }

    /// Draws the stop mode of one failure (and its brake time constant).
    pub fn draw_stop(&self, rng: &mut ChaCha8Rng) -> (StopMode, f64) {
        let total = self.stop_modes.total();
        let mut pick = rng.random_range(0.0..total);
        let mut mode = StopMode::SpinDown;
        for m in StopMode::ALL {
            let w = self.stop_modes.weight(m);
            if w > 0.0 {
                mode = m;
                if pick < w {
                    break;
                }
                pick -= w;
            }
        }
        (mode, self.brake_time_constant_s.sample(rng))
    }
}

/// A coaxial pair: two rotors on one hub axis, the top one's wake over the bottom one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CoaxialPair {
    /// 0-based index of the top rotor (the one further up, more negative body z).
    pub top: usize,
    /// 0-based index of the bottom rotor.
    pub bottom: usize,
    /// Bottom rotor's thrust in the wake over its thrust in free air.
    pub efficiency: f64,
    /// Share of the wake loss that returns when the top rotor stops.
    pub recovery: f64,
}

impl CoaxialPair {
    /// Thrust factor of the bottom rotor given both rotors' speeds: 1 while the top rotor
    /// turns at least as fast as the bottom one, rising towards `1 + recovery·(1/η − 1)` as
    /// the top rotor's wake (its thrust, relative to the bottom rotor's) goes away.
    pub fn bottom_factor(&self, top_speed: f64, bottom_speed: f64) -> f64 {
        if self.efficiency <= 0.0 || self.recovery <= 0.0 {
            return 1.0;
        }
        let wake = if bottom_speed > 1e-9 {
            (top_speed / bottom_speed).powi(2).min(1.0)
        } else {
            1.0
        };
        1.0 + self.recovery * (1.0 / self.efficiency - 1.0) * (1.0 - wake)
    }
}

/// The rotors of `airframe` that share a hub axis (within 1 cm), top first.
pub fn coaxial_pairs(airframe: &Airframe) -> Vec<(usize, usize)> {
    let mut pairs = Vec::new();
    for (i, a) in airframe.rotor.iter().enumerate() {
        for (j, b) in airframe.rotor.iter().enumerate().skip(i + 1) {
            let [ax, ay, az] = a.position_m;
            let [bx, by, bz] = b.position_m;
            if (ax - bx).hypot(ay - by) < 0.01 && (az - bz).abs() > 1e-3 {
                pairs.push(if az < bz { (i, j) } else { (j, i) });
            }
        }
    }
    pairs
}

/// Aerodynamic and supply effects drawn for one flight.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DrawnAero {
    /// Rotor drag coefficient, 1/s.
    pub rotor_drag_per_s: f64,
    /// Centre-of-gravity offset, body FRD, metres (the rotor positions are shifted by it).
    pub cg_offset_m: [f64; 3],
    /// Speed share lost by the end of the flight.
    pub battery_sag: f64,
    /// Speed share lost per unit of mean command above hover.
    pub battery_load_sag: f64,
    /// Thrust fluctuation σ, share of thrust.
    pub thrust_noise: f64,
    /// Ground-effect strength.
    pub ground_effect: f64,
    /// Rotor radius for ground effect, metres.
    pub rotor_radius_m: f64,
}

impl DrawnAero {
    /// No effect at all.
    pub fn none() -> Self {
        Self {
            rotor_drag_per_s: 0.0,
            cg_offset_m: [0.0; 3],
            battery_sag: 0.0,
            battery_load_sag: 0.0,
            thrust_noise: 0.0,
            ground_effect: 0.0,
            rotor_radius_m: 0.15,
        }
    }

    /// Ground-effect thrust factor at `height_m` above the ground (Cheeseman–Bennett,
    /// `1 / (1 − (R/4h)²)`, capped at h = R/2, blended by the strength).
    pub fn ground_factor(&self, height_m: f64) -> f64 {
        if self.ground_effect <= 0.0 {
            return 1.0;
        }
        let h = height_m.max(0.5 * self.rotor_radius_m);
        let x = self.rotor_radius_m / (4.0 * h);
        1.0 + self.ground_effect * (1.0 / (1.0 - x * x) - 1.0)
    }
}

/// Draws the aerodynamic effects of one flight.
pub fn draw_aero(family: &PhysicsFamily, rng: &mut ChaCha8Rng) -> DrawnAero {
    let rotor_drag_per_s = family.rotor_drag_per_s.sample(rng);
    let radius = family.cg_offset_m.sample(rng);
    let heading: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    let vertical = family.cg_offset_vertical_m.sample(rng);
    DrawnAero {
        rotor_drag_per_s,
        cg_offset_m: [radius * heading.cos(), radius * heading.sin(), vertical],
        battery_sag: family.battery_sag.sample(rng),
        battery_load_sag: family.battery_load_sag.sample(rng),
        thrust_noise: family.thrust_noise.sample(rng),
        ground_effect: family.ground_effect.sample(rng),
        rotor_radius_m: family.rotor_radius_m,
    }
}

/// Draws the controller of one flight.
pub fn draw_controller(family: &PhysicsFamily, rng: &mut ChaCha8Rng) -> ControllerKind {
    let c = family.controllers;
    if rng.random_range(0.0..c.px4 + c.ardupilot) < c.px4 {
        ControllerKind::Px4
    } else {
        ControllerKind::ArduPilot
    }
}

/// One named value of one axis of the family, for `--physics NAME` and leave-one-out tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhysicsMember {
    /// Every stop a spin-down through the motor lag (the simulator's only stop before).
    SpinDown,
    /// Every stop a coast (ESC failure).
    Coast,
    /// Every stop a propeller loss.
    PropellerLoss,
    /// Every stop an active brake.
    Brake,
    /// No spin inertia at all: no `J_r·ω̇` torque in any manoeuvre or failure.
    NoSpinInertia,
    /// The ArduPilot-like controller on every flight.
    Ardupilot,
    /// The PX4-like controller on every flight.
    Px4,
    /// Strong aerodynamics and supply: rotor drag, CG offset, battery sag and thrust
    /// fluctuation all at the top of their ranges.
    StrongAero,
    /// Full wake recovery: a stopped top rotor gives its bottom rotor all its thrust back.
    FullWakeRecovery,
    /// The simulator before the family ([`PhysicsFamily::nominal`], spin inertia 0.5–2× the
    /// airframe's): a preset to compare with, not a member to hold out (holding it out
    /// changes nothing).
    Nominal,
}

impl PhysicsMember {
    /// Every member, in table order.
    pub const ALL: [PhysicsMember; 9] = [
        PhysicsMember::SpinDown,
        PhysicsMember::Coast,
        PhysicsMember::PropellerLoss,
        PhysicsMember::Brake,
        PhysicsMember::NoSpinInertia,
        PhysicsMember::Ardupilot,
        PhysicsMember::Px4,
        PhysicsMember::StrongAero,
        PhysicsMember::FullWakeRecovery,
    ];

    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PhysicsMember::SpinDown => "spin_down",
            PhysicsMember::Coast => "coast",
            PhysicsMember::PropellerLoss => "propeller_loss",
            PhysicsMember::Brake => "brake",
            PhysicsMember::NoSpinInertia => "no_spin_inertia",
            PhysicsMember::Ardupilot => "ardupilot",
            PhysicsMember::Px4 => "px4",
            PhysicsMember::StrongAero => "strong_aero",
            PhysicsMember::FullWakeRecovery => "full_wake_recovery",
            PhysicsMember::Nominal => "nominal",
        }
    }

    /// The member called `name`, or a message listing the names.
    pub fn parse(name: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .chain([PhysicsMember::Nominal])
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL
                    .iter()
                    .chain(&[PhysicsMember::Nominal])
                    .map(|m| m.name())
                    .collect();
                format!(
                    "unknown physics member {name:?}; known: {}",
                    names.join(", ")
                )
            })
    }

    /// Narrows the family (and the spin-inertia range) to this member only.
    pub fn restrict(self, family: &mut PhysicsFamily, spin_inertia_scale: &mut Range) {
        use Range::Fixed;
        match self {
            PhysicsMember::SpinDown
            | PhysicsMember::Coast
            | PhysicsMember::PropellerLoss
            | PhysicsMember::Brake => {
                family.stop_modes =
                    StopModeWeights::only(self.stop_mode().unwrap_or(StopMode::SpinDown));
            }
            PhysicsMember::NoSpinInertia => {
                family.zero_spin_inertia_probability = 1.0;
                *spin_inertia_scale = Fixed(0.0);
            }
            PhysicsMember::Ardupilot => {
                family.controllers = ControllerWeights {
                    px4: 0.0,
                    ardupilot: 1.0,
                }
            }
            PhysicsMember::Px4 => {
                family.controllers = ControllerWeights {
                    px4: 1.0,
                    ardupilot: 0.0,
                }
            }
            PhysicsMember::StrongAero => {
                family.rotor_drag_per_s = Fixed(family.rotor_drag_per_s.bounds().1.max(0.4));
                family.cg_offset_m = Fixed(family.cg_offset_m.bounds().1.max(0.03));
                family.battery_sag = Fixed(family.battery_sag.bounds().1.max(0.06));
                family.battery_load_sag = Fixed(family.battery_load_sag.bounds().1.max(0.1));
                family.thrust_noise = Fixed(family.thrust_noise.bounds().1.max(0.03));
            }
            PhysicsMember::FullWakeRecovery => family.coaxial_recovery = Fixed(1.0),
            PhysicsMember::Nominal => {
                *family = PhysicsFamily::nominal();
                *spin_inertia_scale = Range::Between([0.5, 2.0]);
            }
        }
    }

    /// Removes this member from the family (and the spin-inertia range): what a model
    /// trained without it learns from.
    pub fn exclude(self, family: &mut PhysicsFamily, spin_inertia_scale: &mut Range) {
        use Range::Between;
        match self {
            PhysicsMember::SpinDown
            | PhysicsMember::Coast
            | PhysicsMember::PropellerLoss
            | PhysicsMember::Brake => {
                if let Some(mode) = self.stop_mode() {
                    *family.stop_modes.weight_mut(mode) = 0.0;
                }
            }
            PhysicsMember::NoSpinInertia => {
                // Neither exactly none nor close to it: at least half the airframe's.
                family.zero_spin_inertia_probability = 0.0;
                let (lo, hi) = spin_inertia_scale.bounds();
                *spin_inertia_scale = Between([lo.max(0.5), hi.max(0.5)]);
            }
            PhysicsMember::Ardupilot => family.controllers.ardupilot = 0.0,
            PhysicsMember::Px4 => family.controllers.px4 = 0.0,
            PhysicsMember::StrongAero => {
                // The lower half of each range.
                let half = |r: Range| {
                    let (lo, hi) = r.bounds();
                    Between([lo, lo + 0.5 * (hi - lo)])
                };
                family.rotor_drag_per_s = half(family.rotor_drag_per_s);
                family.cg_offset_m = half(family.cg_offset_m);
                family.battery_sag = half(family.battery_sag);
                family.battery_load_sag = half(family.battery_load_sag);
                family.thrust_noise = half(family.thrust_noise);
            }
            PhysicsMember::FullWakeRecovery => {
                let (lo, hi) = family.coaxial_recovery.bounds();
                family.coaxial_recovery = if hi > lo {
                    Between([lo, lo + 0.5 * (hi - lo)])
                } else {
                    Range::Fixed(lo.min(0.5))
                };
            }
            PhysicsMember::Nominal => {}
        }
    }

    fn stop_mode(self) -> Option<StopMode> {
        match self {
            PhysicsMember::SpinDown => Some(StopMode::SpinDown),
            PhysicsMember::Coast => Some(StopMode::Coast),
            PhysicsMember::PropellerLoss => Some(StopMode::PropellerLoss),
            PhysicsMember::Brake => Some(StopMode::Brake),
            _ => None,
        }
    }
}
