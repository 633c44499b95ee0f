//! Airframe files: the vehicle as data.
//!
//! Everything the simulator and the detector know about a vehicle's geometry comes from one
//! TOML file in `sim/airframes/`. Sizes (how many rotors, how many regions) are always taken
//! from here, never assumed.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::SimError;

/// Direction a rotor spins, seen from above the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Spin {
    /// Counter-clockwise seen from above: the reaction torque on the body is about body +z.
    Ccw,
    /// Clockwise seen from above: the reaction torque on the body is about body −z.
    Cw,
}

impl Spin {
    /// The sign `s` in the reaction yaw torque `s·c·T` about body +z.
    pub fn yaw_sign(self) -> f64 {
        match self {
            Spin::Ccw => 1.0,
            Spin::Cw => -1.0,
        }
    }
}

/// One rotor (motor + ESC + propeller) as the airframe file describes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rotor {
    /// Rotor hub position in the body FRD frame, metres.
    pub position_m: [f64; 3],
    /// Spin direction seen from above.
    pub spin: Spin,
    /// Thrust coefficient `k_t`: thrust in newtons is `k_t·ω²` along body −z.
    pub thrust_coefficient: f64,
    /// Yaw-moment ratio `c` in metres: reaction torque is `s·c·T`.
    pub yaw_moment_ratio_m: f64,
    /// Speed at full command, rad/s. Commands in [0, 1] map linearly to [0, ω_max].
    pub max_speed_rad_s: f64,
    /// First-order motor time constant, seconds.
    pub time_constant_s: f64,
    /// Moment of inertia of the spinning parts (propeller and motor bell) about the spin axis,
    /// kg·m². Accelerating a rotor takes torque from the body: `s·J_r·ω̇` joins the drag
    /// reaction `s·c·T`, so a rotor spinning down kicks the body in yaw. Absent = 0 (massless).
    #[serde(default)]
    pub spin_inertia_kg_m2: f64,
}

impl Rotor {
    /// Thrust at full command, newtons.
    pub fn max_thrust_n(&self) -> f64 {
        self.thrust_coefficient * self.max_speed_rad_s * self.max_speed_rad_s
    }

    /// Hub position as a vector.
    pub fn position(&self) -> Vector3<f64> {
        Vector3::from(self.position_m)
    }
}

/// A whole vehicle: rigid-body properties plus its rotors in motor-number order (motor 1 first).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Airframe {
    /// Short name, used in model metadata to tie weights to an airframe.
    pub name: String,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Principal moments of inertia about body x, y, z, kg·m².
    pub inertia_kg_m2: [f64; 3],
    /// Linear drag per body axis, N per m/s of air-relative velocity.
    pub drag_n_per_m_s: [f64; 3],
    /// The rotors; motor `i` (1-based) is `rotor[i - 1]`.
    pub rotor: Vec<Rotor>,
    /// Which autopilot output drives which rotor (`[outputs]`, optional).
    #[serde(default)]
    pub outputs: crate::OutputMap,
}

impl Airframe {
    /// Reads and validates an airframe file.
    pub fn from_file(path: &Path) -> Result<Self, SimError> {
        crate::load_toml_file(path, Self::from_toml)
    }

    /// Parses and validates airframe TOML text.
    pub fn from_toml(text: &str) -> Result<Self, SimError> {
        let airframe: Airframe = crate::parse_toml(text)?;
        airframe.validate()?;
        Ok(airframe)
    }

    /// Number of rotors.
    pub fn rotor_count(&self) -> usize {
        self.rotor.len()
    }

    /// Inertia as a diagonal matrix.
    pub fn inertia(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::from(self.inertia_kg_m2))
    }

    /// Sum of every rotor's maximum thrust, newtons.
    pub fn max_total_thrust_n(&self) -> f64 {
        self.rotor.iter().map(Rotor::max_thrust_n).sum()
    }

    pub(crate) fn validate(&self) -> Result<(), SimError> {
        let bad = |what: String| {
            Err(SimError::Invalid(format!(
                "airframe {:?}: {what}",
                self.name
            )))
        };
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if self.rotor.is_empty() {
            return bad("has no [[rotor]] entries".into());
        }
        if let Err(reason) = self.outputs.validate(self.rotor.len()) {
            return bad(reason);
        }
        if !positive(self.mass_kg) {
            return bad(format!("mass_kg must be positive, found {}", self.mass_kg));
        }
        if !self.inertia_kg_m2.iter().all(|&j| positive(j)) {
            return bad(format!(
                "inertia_kg_m2 must be positive, found {:?}",
                self.inertia_kg_m2
            ));
        }
        if !self
            .drag_n_per_m_s
            .iter()
            .all(|&d| d.is_finite() && d >= 0.0)
        {
            return bad(format!(
                "drag_n_per_m_s must be >= 0, found {:?}",
                self.drag_n_per_m_s
            ));
        }
        for (i, r) in self.rotor.iter().enumerate() {
            let motor = i + 1;
            if !r.position_m.iter().all(|p| p.is_finite()) {
                return bad(format!("motor {motor}: position_m is not finite"));
            }
            for (field, value) in [
                ("thrust_coefficient", r.thrust_coefficient),
                ("max_speed_rad_s", r.max_speed_rad_s),
                ("time_constant_s", r.time_constant_s),
            ] {
                if !positive(value) {
                    return bad(format!(
                        "motor {motor}: {field} must be positive, found {value}"
                    ));
                }
            }
            if !(r.yaw_moment_ratio_m.is_finite() && r.yaw_moment_ratio_m >= 0.0) {
                return bad(format!("motor {motor}: yaw_moment_ratio_m must be >= 0"));
            }
            if !(r.spin_inertia_kg_m2.is_finite() && r.spin_inertia_kg_m2 >= 0.0) {
                return bad(format!("motor {motor}: spin_inertia_kg_m2 must be >= 0"));
            }
        }
        if self.max_total_thrust_n() <= self.mass_kg * crate::GRAVITY {
            return bad("total maximum thrust cannot lift the vehicle".into());
        }
        Ok(())
    }
}
