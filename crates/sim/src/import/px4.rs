//! PX4's control-allocation parameters (`CA_*`, PX4 v1.13 and later) as an airframe.
//!
//! `CA_ROTORn_*` is 0-based: `CA_ROTOR0` is motor 1. A rotor whose axis
//! (`CA_ROTORn_AX/AY/AZ`) is not straight up cannot be modelled by the simulator and is
//! refused. Output channels come from `PWM_MAIN_FUNCk` (function 101 + i is motor i + 1) when
//! every motor has one; other output drivers (`PWM_AUX`, UAVCAN, DShot) leave the default
//! mapping, which the replay does not need for PX4: its `actuator_motors` topic is in motor
//! order.

use super::mass;
use super::{Assumed, ImportError, Imported, Parameters, integer};
use crate::{Airframe, OutputMap, Rotor, Spin};

/// PX4's output function of motor 1; motor `i` is `MOTOR1_FUNCTION + i - 1`.
const MOTOR1_FUNCTION: i64 = 101;
/// Axes within this of straight up (unit vector components) count as untilted.
const AXIS_TOLERANCE: f64 = 1e-3;

/// The airframe `params` describe. Errors name the first parameter that is missing or unusable.
pub fn import(params: &Parameters, name: &str, assumed: &Assumed) -> Result<Imported, ImportError> {
    let count = integer(params, "CA_ROTOR_COUNT")?;
    if !(1..=32).contains(&count) {
        return Err(ImportError::Unsupported {
            name: "CA_ROTOR_COUNT".into(),
            value: count as f64,
            why: "expected 1 to 32 rotors".into(),
        });
    }
    let count = count as usize;
    let get = |n: usize, field: &str| -> Result<f64, ImportError> {
        let key = format!("CA_ROTOR{n}_{field}");
        params
            .get(&key)
            .copied()
            .filter(|v| v.is_finite())
            .ok_or(ImportError::Missing(key))
    };
    let mut assumptions = vec![
        format!(
            "rotor speed at full command {} rad/s and motor time constant {} s (PX4 has no \
             parameters for them)",
            assumed.max_speed_rad_s, assumed.time_constant_s
        ),
        "spin inertia 3e-5 kg m^2 per 8 N of rotor thrust".to_string(),
    ];
    let mut rotors = Vec::with_capacity(count);
    for n in 0..count {
        for (axis, upright) in [("AX", 0.0), ("AY", 0.0), ("AZ", -1.0)] {
            let key = format!("CA_ROTOR{n}_{axis}");
            if let Some(&value) = params.get(&key)
                && (value - upright).abs() > AXIS_TOLERANCE
            {
                return Err(ImportError::Unsupported {
                    name: key,
                    value,
                    why: "tilted rotor axes are not supported (axis must be 0, 0, -1)".into(),
                });
            }
        }
        let km = get(n, "KM")?;
        let ct = get(n, "CT")?;
        if ct <= 0.0 {
            return Err(ImportError::Unsupported {
                name: format!("CA_ROTOR{n}_CT"),
                value: ct,
                why: "the thrust coefficient must be positive".into(),
            });
        }
        // Parameters travel as f32: 0.1515 arrives as 0.15150000154972076. Micrometres and
        // six significant digits keep every digit anyone set.
        let (km, ct) = (significant(km), significant(ct));
        rotors.push(Rotor {
            position_m: [get(n, "PX")?, get(n, "PY")?, get(n, "PZ")?].map(micrometres),
            spin: if km >= 0.0 { Spin::Ccw } else { Spin::Cw },
            thrust_coefficient: ct / (assumed.max_speed_rad_s * assumed.max_speed_rad_s),
            yaw_moment_ratio_m: km.abs(),
            max_speed_rad_s: assumed.max_speed_rad_s,
            time_constant_s: assumed.time_constant_s,
            spin_inertia_kg_m2: 3.0e-5 * ct / 8.0,
        });
    }
    // Three decimals: parameters logged as f32 carry digits nobody set.
    let hover = match params.get("MPC_THR_HOVER") {
        Some(&h) if h > 0.0 && h < 1.0 => (h * 1000.0).round() / 1000.0,
        _ => {
            assumptions.push(format!(
                "hover thrust share {} (MPC_THR_HOVER not set)",
                assumed.hover_share
            ));
            assumed.hover_share
        }
    };
    let mass_kg = round_mass(mass::mass_kg(&rotors, hover));
    assumptions.push(format!(
        "mass {mass_kg} kg: the rotors' thrust at hover share {hover} (no mass parameter)"
    ));
    let inertia_kg_m2 = mass::inertia_kg_m2(&rotors, mass_kg);
    assumptions.push(format!(
        "inertia {inertia_kg_m2:?} kg m^2 from the mass and rotor positions (no parameter)"
    ));
    assumptions.push("body drag 0.4, 0.4, 0.6 N per m/s".into());
    let outputs_known = output_map(params, count);
    if outputs_known.is_none() {
        assumptions.push(OUTPUTS_ASSUMED.into());
    }
    let airframe = Airframe {
        name: name.into(),
        mass_kg,
        inertia_kg_m2,
        drag_n_per_m_s: [0.4, 0.4, 0.6],
        rotor: rotors,
        outputs: outputs_known.clone().unwrap_or_default(),
    };
    let airframe = super::validated(airframe)?;
    Ok(Imported {
        airframe,
        source: format!(
            "PX4 CA_ROTOR_COUNT = {count}, CA_ROTOR0..{}_PX/PY/PZ/KM/CT",
            count - 1
        ),
        assumptions,
        outputs_known: outputs_known.is_some(),
    })
}

fn micrometres(m: f64) -> f64 {
    (m * 1e6).round() / 1e6
}

/// Six significant digits.
fn significant(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(5 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

/// Two decimals: a mass estimate.
fn round_mass(kg: f64) -> f64 {
    (kg * 100.0).round() / 100.0
}

/// Channels from `PWM_MAIN_FUNCk`, when every motor is on one of them.
fn output_map(params: &Parameters, rotors: usize) -> Option<OutputMap> {
    let mut channels = vec![0usize; rotors];
    for (key, &value) in params {
        let Some(k) = key
            .strip_prefix("PWM_MAIN_FUNC")
            .and_then(|k| k.parse::<usize>().ok())
        else {
            continue;
        };
        let motor = value as i64 - MOTOR1_FUNCTION;
        if (0..rotors as i64).contains(&motor) {
            channels[motor as usize] = k;
        }
    }
    if channels.iter().all(|&c| c > 0) {
        let identity = channels.iter().enumerate().all(|(i, &c)| c == i + 1);
        return Some(OutputMap {
            channels: if identity { Vec::new() } else { channels },
            ..OutputMap::default()
        });
    }
    None
}

/// Said when the outputs are not all placed.
const OUTPUTS_ASSUMED: &str = "motor i on output i (PWM_MAIN_FUNCn does not place every motor; PX4's actuator_motors \
         topic is in motor order either way)";
