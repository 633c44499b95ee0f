//! Mass and inertia for an imported airframe: neither autopilot has parameters for them.
//!
//! The mass follows from the hover thrust share the autopilot learned or was given (PX4
//! `MPC_THR_HOVER`, ArduPilot `MOT_THST_HOVER`, both linear in thrust after the autopilots'
//! thrust curves): hovering, total thrust × share = weight. The inertia takes 40 % of the mass
//! as point masses at the rotor hubs (motors, propellers, arms) and the rest as a compact body
//! (a sphere of radius 0.3 × the mean arm), which lands within 10 % of the shipped airframes'
//! values for their geometries.

use crate::{GRAVITY, Rotor};

/// Share of the mass at the rotor hubs.
const ROTOR_MASS_SHARE: f64 = 0.4;
/// Body sphere radius per metre of mean arm length.
const BODY_RADIUS_PER_ARM: f64 = 0.3;

/// Mass (kg) of a vehicle that hovers at `hover_share` of `rotors`' full thrust.
pub(super) fn mass_kg(rotors: &[Rotor], hover_share: f64) -> f64 {
    rotors.iter().map(Rotor::max_thrust_n).sum::<f64>() * hover_share / GRAVITY
}

/// Principal inertia (kg·m²) of `mass_kg` spread as described in the module docs.
pub(super) fn inertia_kg_m2(rotors: &[Rotor], mass_kg: f64) -> [f64; 3] {
    let per_rotor = ROTOR_MASS_SHARE * mass_kg / rotors.len() as f64;
    let mut inertia = [0.0; 3];
    for r in rotors {
        let [x, y, z] = r.position_m;
        inertia[0] += per_rotor * (y * y + z * z);
        inertia[1] += per_rotor * (x * x + z * z);
        inertia[2] += per_rotor * (x * x + y * y);
    }
    let arm = rotors
        .iter()
        .map(|r| r.position_m[0].hypot(r.position_m[1]))
        .sum::<f64>()
        / rotors.len() as f64;
    let radius = (BODY_RADIUS_PER_ARM * arm).max(0.05);
    let body = 0.4 * (1.0 - ROTOR_MASS_SHARE) * mass_kg * radius * radius;
    // Four significant digits: the inertia is an estimate, the file should not pretend otherwise.
    inertia.map(|j| super::significant(j + body, 4))
}
