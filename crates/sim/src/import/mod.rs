//! Airframes from the autopilot's own parameters, and whether a vehicle is the airframe a set of
//! weights was trained for.
//!
//! # Two autopilots, two kinds of evidence
//! A PX4 vehicle with dynamic control allocation states its geometry outright: `CA_ROTOR_COUNT`
//! and, per rotor `n` (0-based, motor `n + 1`), its position `CA_ROTORn_PX/PY/PZ` (metres, body
//! FRD), its thrust coefficient `CA_ROTORn_CT` (newtons at full command: thrust = CT·u²) and its
//! moment ratio `CA_ROTORn_KM` (positive for a CCW rotor). [`px4`] turns those into an
//! [`Airframe`] rotor for rotor. ArduPilot states a frame *name*: `FRAME_CLASS` and
//! `FRAME_TYPE` pick one of the motor tables compiled into `AP_MotorsMatrix`, which give each
//! motor's angle from the nose (positive towards the right) and spin, nothing else; [`ardupilot`]
//! holds those tables and places the rotors on an assumed arm. Both read `SERVOn_FUNCTION` /
//! `PWM_MAIN_FUNCn` for which output drives which motor.
//!
//! Where the parameters are silent (mass, inertia, arm length, motor speed and lag), the import
//! assumes and says so: every assumption is a line in [`Imported::assumptions`], printed by
//! `rotorfdi airframe import` and written into the file's header, so nobody mistakes a guess
//! for a measurement. The assumptions matter less than they seem: the detector is trained on a
//! randomized physics family around the file, and the check below reads only the geometry.
//!
//! # The check
//! Weights name the motors of one airframe. A log of another vehicle answered with them gets a
//! motor number that means nothing (a quadrotor told "motor 2, region 1" of a 16-rotor). So
//! [`check`] compares what a log or a vehicle says about itself with the weights' airframe:
//! - full geometry (PX4 `CA_ROTOR*`, or an ArduPilot frame table): the rotor count, and per
//!   motor its spin and its angle around the centre (to within [`ANGLE_TOLERANCE_DEG`]), so a
//!   different numbering is caught as surely as a different frame;
//! - a vehicle type only (`MAV_TYPE`, from the heartbeat or PX4's parameter): the rotor counts
//!   that type can have;
//! - nothing (a ROS 2 bag, our simulator's MCAP): [`Verdict::Unknown`], which the caller reports.
//!
//! Everything here is pure: parameters in ([`Parameters`]), an airframe or a verdict out. The
//! log readers and the daemon's parameter requests are the I/O around it.

pub mod ardupilot;
mod check;
mod mass;
pub mod px4;

use std::collections::BTreeMap;

pub use check::{ANGLE_TOLERANCE_DEG, Claim, Verdict, check, claim, rotor_counts_of_mav_type};

use crate::Airframe;

/// Autopilot parameters by name, integers as `f64`.
pub type Parameters = BTreeMap<String, f64>;

/// An airframe made from parameters, with what it rests on.
#[derive(Debug, Clone, PartialEq)]
pub struct Imported {
    /// The airframe (validated).
    pub airframe: Airframe,
    /// The parameters it came from, in words (e.g. `ArduPilot FRAME_CLASS 4 (OCTAQUAD), FRAME_TYPE 1 (X)`).
    pub source: String,
    /// Every value the parameters did not give, and what was taken instead.
    pub assumptions: Vec<String>,
    /// Whether the parameters placed every motor on an output (else `airframe.outputs` is the
    /// default, motor i on output i, and says nothing about the vehicle).
    pub outputs_known: bool,
}

/// What the import assumes where the parameters are silent. The defaults are a mid-size
/// multirotor's, the family the simulator randomizes around.
#[derive(Debug, Clone, PartialEq)]
pub struct Assumed {
    /// Arm length (centre to rotor hub), metres: ArduPilot's tables give angles only.
    pub arm_length_m: f64,
    /// Vertical distance between the rotors of a coaxial pair, metres.
    pub coaxial_spacing_m: f64,
    /// Full-command thrust of a rotor, newtons (ArduPilot has no thrust parameter).
    pub max_thrust_n: f64,
    /// Thrust of a coaxial pair's lower rotor as a share of the upper one's.
    pub coaxial_bottom_share: f64,
    /// Rotor speed at full command, rad/s.
    pub max_speed_rad_s: f64,
    /// Motor time constant, seconds.
    pub time_constant_s: f64,
    /// Reaction torque per newton of thrust, metres (ArduPilot has none; PX4's `KM` wins).
    pub yaw_moment_ratio_m: f64,
    /// Hover thrust share, where neither `MPC_THR_HOVER` nor `MOT_THST_HOVER` is set.
    pub hover_share: f64,
}

impl Default for Assumed {
    fn default() -> Self {
        Self {
            arm_length_m: 0.35,
            coaxial_spacing_m: 0.1,
            max_thrust_n: 8.0,
            coaxial_bottom_share: 0.85,
            max_speed_rad_s: 1100.0,
            time_constant_s: 0.04,
            yaw_moment_ratio_m: 0.015,
            hover_share: 0.5,
        }
    }
}

/// Why parameters make no airframe.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImportError {
    /// Neither `CA_ROTOR_COUNT` nor `FRAME_CLASS` is there.
    #[error(
        "the parameters name no multirotor geometry: neither PX4's CA_ROTOR_COUNT nor \
         ArduPilot's FRAME_CLASS is set ({0} parameters read)"
    )]
    NoGeometry(usize),
    /// A parameter the geometry needs is missing.
    #[error("{0} is missing (needed for the rotor geometry)")]
    Missing(String),
    /// A value the import cannot use.
    #[error("{name} = {value}: {why}")]
    Unsupported {
        /// The parameter.
        name: String,
        /// Its value.
        value: f64,
        /// Why it cannot be used.
        why: String,
    },
    /// The parameters made a vehicle that fails the airframe checks.
    #[error("the imported airframe is not valid: {0}")]
    Invalid(String),
}

/// Imports from whichever autopilot the parameters are from: PX4 when `CA_ROTOR_COUNT` is
/// set, ArduPilot when `FRAME_CLASS` is. `name` becomes the airframe's name.
pub fn import(params: &Parameters, name: &str, assumed: &Assumed) -> Result<Imported, ImportError> {
    if params.contains_key("CA_ROTOR_COUNT") {
        px4::import(params, name, assumed)
    } else if params.contains_key("FRAME_CLASS") {
        ardupilot::import(params, name, assumed)
    } else {
        Err(ImportError::NoGeometry(params.len()))
    }
}

/// An integer parameter, or an error naming it.
fn integer(params: &Parameters, name: &str) -> Result<i64, ImportError> {
    let value = *params
        .get(name)
        .ok_or_else(|| ImportError::Missing(name.into()))?;
    if value.fract() != 0.0 || !value.is_finite() {
        return Err(ImportError::Unsupported {
            name: name.into(),
            value,
            why: "expected an integer".into(),
        });
    }
    Ok(value as i64)
}

/// The airframe TOML for `imported`, its header listing the source and every assumption.
pub fn to_toml(imported: &Imported) -> String {
    let mut text = format!(
        "# Imported by `rotorfdi airframe import` from {}.\n",
        imported.source
    );
    if imported.assumptions.is_empty() {
        text.push_str("# Nothing assumed: every value is a parameter's.\n");
    } else {
        text.push_str("# Assumed where the parameters are silent:\n");
        for line in &imported.assumptions {
            text.push_str(&format!("# - {line}\n"));
        }
    }
    text.push('\n');
    // Serialising a validated airframe cannot fail: every field is a plain number, string,
    // enum or array.
    let body = toml::to_string(&imported.airframe).unwrap_or_default();
    let mut motor = 0;
    for line in body.lines() {
        text.push_str(line);
        if line == "[[rotor]]" {
            motor += 1;
            text.push_str(&format!(" # motor {motor}"));
        }
        text.push('\n');
    }
    text
}

/// The rest of an imported airframe once its rotors are known: the mass from the hover thrust
/// share (`hover_parameter`, else the assumed one), the inertia, the drag, the outputs
/// `channels` placed (see [`outputs_from`]) with the thrust curve `expo_parameter` (PX4's
/// `THR_MDL_FAC`, ArduPilot's `MOT_THST_EXPO`), every guess added to `assumptions`. Returns the
/// validated airframe and whether the outputs were known.
fn assemble(
    name: &str,
    rotors: Vec<crate::Rotor>,
    (params, hover_parameter, expo_parameter): (&Parameters, &str, &str),
    outputs: (Option<crate::OutputMap>, &str),
    assumed: &Assumed,
    assumptions: &mut Vec<String>,
) -> Result<(Airframe, bool), ImportError> {
    // Three decimals: parameters logged as f32 carry digits nobody set.
    let hover = match params.get(hover_parameter) {
        Some(&h) if h > 0.0 && h < 1.0 => rounded(h, 1000.0),
        _ => {
            assumptions.push(format!(
                "hover thrust share {} ({hover_parameter} not set)",
                assumed.hover_share
            ));
            assumed.hover_share
        }
    };
    let mass_kg = rounded(mass::mass_kg(&rotors, hover), 100.0);
    assumptions.push(format!(
        "mass {mass_kg} kg: the rotors' thrust at hover share {hover} (no mass parameter)"
    ));
    let inertia_kg_m2 = mass::inertia_kg_m2(&rotors, mass_kg);
    assumptions.push(format!(
        "inertia {inertia_kg_m2:?} kg m^2 from the mass and rotor positions (no parameter)"
    ));
    assumptions.push("body drag 0.4, 0.4, 0.6 N per m/s".into());
    let (map, unplaced_note) = outputs;
    if map.is_none() {
        assumptions.push(unplaced_note.into());
    }
    let known = map.is_some();
    let mut map = map.unwrap_or_default();
    match params.get(expo_parameter) {
        Some(&e) if (0.0..=1.0).contains(&e) => map.thrust_expo = rounded(e, 1000.0),
        _ => assumptions.push(format!(
            "thrust curve 0 ({expo_parameter} not set): commands taken as thrust"
        )),
    }
    let airframe = validated(Airframe {
        name: name.into(),
        mass_kg,
        inertia_kg_m2,
        drag_n_per_m_s: [0.4, 0.4, 0.6],
        rotor: rotors,
        outputs: map,
    })?;
    Ok((airframe, known))
}

/// The motor outputs' PWM range a vehicle's parameters give, if they give one: ArduPilot's
/// `MOT_PWM_MIN/MAX`, PX4's `PWM_MAIN_MIN/MAX` (0 or −1 means "unset, the default range").
/// The importers write it into `[outputs]`. (Replay does not apply a log's: RflyMAD's HIL
/// logs say 1075–1950 µs and output up to 2000.)
pub fn pwm_range(params: &Parameters) -> Option<(f64, f64)> {
    ["MOT_PWM", "PWM_MAIN"].iter().find_map(|prefix| {
        let lo = *params.get(&format!("{prefix}_MIN"))?;
        let hi = *params.get(&format!("{prefix}_MAX"))?;
        (lo > 0.0 && hi > lo + 100.0 && hi <= 3000.0).then_some((lo, hi))
    })
}

/// The output table of `channels` (the 1-based output of each motor, 0 where none was found):
/// `None` unless every motor has one; empty channels when motor i is on output i.
fn outputs_from(channels: Vec<usize>) -> Option<crate::OutputMap> {
    if !channels.iter().all(|&c| c > 0) {
        return None;
    }
    let identity = channels.iter().enumerate().all(|(i, &c)| c == i + 1);
    Some(crate::OutputMap {
        channels: if identity { Vec::new() } else { channels },
        ..crate::OutputMap::default()
    })
}

/// `x` to the nearest 1 / `steps_per_unit` (100: hundredths): estimates and f32-borne values
/// without digits nobody set.
fn rounded(x: f64, steps_per_unit: f64) -> f64 {
    (x * steps_per_unit).round() / steps_per_unit
}

/// `x` to `digits` significant digits.
fn significant(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

/// `airframe` if it passes the airframe file's own checks.
fn validated(airframe: Airframe) -> Result<Airframe, ImportError> {
    airframe
        .validate()
        .map_err(|e| ImportError::Invalid(e.to_string()))?;
    Ok(airframe)
}
