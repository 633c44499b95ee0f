//! PX4's control-allocation parameters (`CA_*`, PX4 v1.13 and later) as an airframe.
//!
//! `CA_ROTORn_*` is 0-based: `CA_ROTOR0` is motor 1. A rotor whose axis
//! (`CA_ROTORn_AX/AY/AZ`) is not straight up cannot be modelled by the simulator and is
//! refused. Output channels come from `PWM_MAIN_FUNCk` (function 101 + i is motor i + 1) when
//! every motor has one; other output drivers (`PWM_AUX`, UAVCAN, DShot) leave the default
//! mapping, which the replay does not need for PX4: its `actuator_motors` topic is in motor
//! order.

use super::{Assumed, ImportError, Imported, Parameters, integer};
use crate::{Airframe, OutputMap, Rotor, Spin};

/// The per-rotor parameters PX4 states and [`import`] reads: `CA_ROTORn_<field>`.
pub const ROTOR_FIELDS: [&str; 5] = ["PX", "PY", "PZ", "KM", "CT"];

/// A PX4 parameter's value as the autopilot holds it (they travel as 32 bits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Px4Value {
    /// `int32_t`.
    Int(i32),
    /// `float`.
    Float(f32),
}

impl Px4Value {
    /// The value as a number.
    pub fn as_f64(self) -> f64 {
        match self {
            Px4Value::Int(v) => f64::from(v),
            Px4Value::Float(v) => f64::from(v),
        }
    }
}

/// `airframe` as the control-allocation parameters a PX4 vehicle of it holds: `CA_ROTOR_COUNT`,
/// then each rotor's [`ROTOR_FIELDS`] (`KM` positive for CCW). What [`import`] reads back;
/// the simulator's ULogs and its MAVLink vehicle state them so.
pub fn parameters(airframe: &Airframe) -> Vec<(String, Px4Value)> {
    let count = i32::try_from(airframe.rotor_count()).unwrap_or(i32::MAX);
    let mut out = vec![("CA_ROTOR_COUNT".to_string(), Px4Value::Int(count))];
    for (n, rotor) in airframe.rotor.iter().enumerate() {
        let [x, y, z] = rotor.position_m;
        let km = rotor.spin.yaw_sign() * rotor.yaw_moment_ratio_m;
        for (field, value) in ROTOR_FIELDS
            .into_iter()
            .zip([x, y, z, km, rotor.max_thrust_n()])
        {
            out.push((
                format!("CA_ROTOR{n}_{field}"),
                Px4Value::Float(value as f32),
            ));
        }
    }
    out
}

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
        let (km, ct) = (super::significant(km, 6), super::significant(ct, 6));
        rotors.push(Rotor {
            position_m: [get(n, "PX")?, get(n, "PY")?, get(n, "PZ")?]
                .map(|m| super::rounded(m, 1e6)),
            spin: if km >= 0.0 { Spin::Ccw } else { Spin::Cw },
            thrust_coefficient: ct / (assumed.max_speed_rad_s * assumed.max_speed_rad_s),
            yaw_moment_ratio_m: km.abs(),
            max_speed_rad_s: assumed.max_speed_rad_s,
            time_constant_s: assumed.time_constant_s,
            spin_inertia_kg_m2: 3.0e-5 * ct / 8.0,
        });
    }
    let (airframe, outputs_known) = super::assemble(
        name,
        rotors,
        (params, "MPC_THR_HOVER", "THR_MDL_FAC"),
        (output_map(params, count), OUTPUTS_ASSUMED),
        assumed,
        &mut assumptions,
    )?;
    Ok(Imported {
        airframe,
        source: format!(
            "PX4 CA_ROTOR_COUNT = {count}, CA_ROTOR0..{}_PX/PY/PZ/KM/CT",
            count - 1
        ),
        assumptions,
        outputs_known,
    })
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
    let mut map = super::outputs_from(channels)?;
    if let Some(range) = super::pwm_range(params) {
        (map.pwm_min_us, map.pwm_max_us) = range;
    }
    Some(map)
}

/// Said when the outputs are not all placed.
const OUTPUTS_ASSUMED: &str = "motor i on output i (PWM_MAIN_FUNCn does not place every motor; PX4's actuator_motors \
         topic is in motor order either way)";
