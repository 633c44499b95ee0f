//! ArduPilot's multirotor frames: `FRAME_CLASS` / `FRAME_TYPE` and the motor tables of
//! `AP_MotorsMatrix`.
//!
//! Each table lists, motor `MOT_1` first, the angle from the nose (degrees, positive towards
//! the right, i.e. from body +x towards +y) and the spin (ArduPilot's yaw factor: CCW = +1,
//! CW = −1, propeller seen from above). The tables are copied from `AP_MotorsMatrix.cpp`
//! (ArduPilot master, commit 0189a4b1) for the frames built from angles; the frames ArduPilot
//! defines by raw roll/pitch factors (quad V, VTAIL, ATAIL, Y4, hexa H, octa V/H/I, Y6 and
//! the octa-quad V) have no positions to import and are refused by name.
//!
//! Two motors at one angle are a coaxial pair. The tables do not say which is on top; the
//! lower-numbered one is taken as the upper rotor, as ArduPilot's frame diagrams draw them
//! (octa-quad X: 1-4 top, 5-8 bottom; dodeca-hexa: odd top), and the import says so.

use super::{Assumed, ImportError, Imported, Parameters, integer};
use crate::{OutputMap, Rotor, Spin};

const CCW: Spin = Spin::Ccw;
const CW: Spin = Spin::Cw;

/// A motor table: angle (degrees) and spin per motor, `MOT_1` first.
pub type MotorTable = &'static [(f64, Spin)];

/// `FRAME_CLASS` values (`AP_Motors_Class.h`).
pub mod class {
    /// Quadrotor.
    pub const QUAD: i64 = 1;
    /// Hexarotor.
    pub const HEXA: i64 = 2;
    /// Octorotor.
    pub const OCTA: i64 = 3;
    /// Coaxial octo-quad (X8).
    pub const OCTAQUAD: i64 = 4;
    /// Y6 (coaxial tricopter).
    pub const Y6: i64 = 5;
    /// Coaxial hexa (12 rotors).
    pub const DODECAHEXA: i64 = 12;
    /// Decarotor.
    pub const DECA: i64 = 14;
}

/// `FRAME_TYPE` values (`AP_Motors_Class.h`).
pub mod frame_type {
    /// Plus.
    pub const PLUS: i64 = 0;
    /// X.
    pub const X: i64 = 1;
    /// V.
    pub const V: i64 = 2;
    /// H.
    pub const H: i64 = 3;
    /// Plus, reversed spins.
    pub const PLUSREV: i64 = 6;
    /// Betaflight X.
    pub const BF_X: i64 = 12;
    /// DJI X.
    pub const DJI_X: i64 = 13;
    /// Clockwise X.
    pub const CW_X: i64 = 14;
    /// Betaflight X, reversed spins.
    pub const BF_X_REV: i64 = 18;
}

use class::*;
use frame_type::*;

/// The motor table of `frame_class` / `frame_type`, with their names; `None` when ArduPilot
/// has no angle table for them.
pub fn table(
    frame_class: i64,
    frame_type: i64,
) -> Option<(&'static str, &'static str, MotorTable)> {
    let quad: MotorTable = &[(45.0, CCW), (-135.0, CCW), (-45.0, CW), (135.0, CW)];
    let found: (&str, &str, MotorTable) = match (frame_class, frame_type) {
        (QUAD, PLUS) => (
            "QUAD",
            "PLUS",
            &[(90.0, CCW), (-90.0, CCW), (0.0, CW), (180.0, CW)],
        ),
        (QUAD, X) => ("QUAD", "X", quad),
        (QUAD, H) => (
            "QUAD",
            "H",
            &[(45.0, CW), (-135.0, CW), (-45.0, CCW), (135.0, CCW)],
        ),
        (QUAD, PLUSREV) => (
            "QUAD",
            "PLUSREV",
            &[(90.0, CW), (-90.0, CW), (0.0, CCW), (180.0, CCW)],
        ),
        (QUAD, BF_X) => (
            "QUAD",
            "BF_X",
            &[(135.0, CW), (45.0, CCW), (-135.0, CCW), (-45.0, CW)],
        ),
        (QUAD, BF_X_REV) => (
            "QUAD",
            "BF_X_REV",
            &[(135.0, CCW), (45.0, CW), (-135.0, CW), (-45.0, CCW)],
        ),
        (QUAD, DJI_X) => (
            "QUAD",
            "DJI_X",
            &[(45.0, CCW), (-45.0, CW), (-135.0, CCW), (135.0, CW)],
        ),
        (QUAD, CW_X) => (
            "QUAD",
            "CW_X",
            &[(45.0, CCW), (135.0, CW), (-135.0, CCW), (-45.0, CW)],
        ),
        (HEXA, PLUS) => (
            "HEXA",
            "PLUS",
            &[
                (0.0, CW),
                (180.0, CCW),
                (-120.0, CW),
                (60.0, CCW),
                (-60.0, CCW),
                (120.0, CW),
            ],
        ),
        (HEXA, X) => (
            "HEXA",
            "X",
            &[
                (90.0, CW),
                (-90.0, CCW),
                (-30.0, CW),
                (150.0, CCW),
                (30.0, CCW),
                (-150.0, CW),
            ],
        ),
        (HEXA, DJI_X) => (
            "HEXA",
            "DJI_X",
            &[
                (30.0, CCW),
                (-30.0, CW),
                (-90.0, CCW),
                (-150.0, CW),
                (150.0, CCW),
                (90.0, CW),
            ],
        ),
        (HEXA, CW_X) => (
            "HEXA",
            "CW_X",
            &[
                (30.0, CCW),
                (90.0, CW),
                (150.0, CCW),
                (-150.0, CW),
                (-90.0, CCW),
                (-30.0, CW),
            ],
        ),
        (OCTA, PLUS) => (
            "OCTA",
            "PLUS",
            &[
                (0.0, CW),
                (180.0, CW),
                (45.0, CCW),
                (135.0, CCW),
                (-45.0, CCW),
                (-135.0, CCW),
                (-90.0, CW),
                (90.0, CW),
            ],
        ),
        (OCTA, X) => (
            "OCTA",
            "X",
            &[
                (22.5, CW),
                (-157.5, CW),
                (67.5, CCW),
                (157.5, CCW),
                (-22.5, CCW),
                (-112.5, CCW),
                (-67.5, CW),
                (112.5, CW),
            ],
        ),
        (OCTA, DJI_X) => (
            "OCTA",
            "DJI_X",
            &[
                (22.5, CCW),
                (-22.5, CW),
                (-67.5, CCW),
                (-112.5, CW),
                (-157.5, CCW),
                (157.5, CW),
                (112.5, CCW),
                (67.5, CW),
            ],
        ),
        (OCTA, CW_X) => (
            "OCTA",
            "CW_X",
            &[
                (22.5, CCW),
                (67.5, CW),
                (112.5, CCW),
                (157.5, CW),
                (-157.5, CCW),
                (-112.5, CW),
                (-67.5, CCW),
                (-22.5, CW),
            ],
        ),
        (OCTAQUAD, PLUS) => (
            "OCTAQUAD",
            "PLUS",
            &[
                (0.0, CCW),
                (-90.0, CW),
                (180.0, CCW),
                (90.0, CW),
                (-90.0, CCW),
                (0.0, CW),
                (90.0, CCW),
                (180.0, CW),
            ],
        ),
        (OCTAQUAD, X) => (
            "OCTAQUAD",
            "X",
            &[
                (45.0, CCW),
                (-45.0, CW),
                (-135.0, CCW),
                (135.0, CW),
                (-45.0, CCW),
                (45.0, CW),
                (135.0, CCW),
                (-135.0, CW),
            ],
        ),
        (OCTAQUAD, H) => (
            "OCTAQUAD",
            "H",
            &[
                (45.0, CW),
                (-45.0, CCW),
                (-135.0, CW),
                (135.0, CCW),
                (-45.0, CW),
                (45.0, CCW),
                (135.0, CW),
                (-135.0, CCW),
            ],
        ),
        (OCTAQUAD, CW_X) => (
            "OCTAQUAD",
            "CW_X",
            &[
                (45.0, CCW),
                (45.0, CW),
                (135.0, CW),
                (135.0, CCW),
                (-135.0, CCW),
                (-135.0, CW),
                (-45.0, CW),
                (-45.0, CCW),
            ],
        ),
        (OCTAQUAD, BF_X) => (
            "OCTAQUAD",
            "BF_X",
            &[
                (135.0, CW),
                (45.0, CCW),
                (-135.0, CCW),
                (-45.0, CW),
                (135.0, CCW),
                (45.0, CW),
                (-135.0, CW),
                (-45.0, CCW),
            ],
        ),
        (OCTAQUAD, BF_X_REV) => (
            "OCTAQUAD",
            "BF_X_REV",
            &[
                (135.0, CCW),
                (45.0, CW),
                (-135.0, CW),
                (-45.0, CCW),
                (135.0, CW),
                (45.0, CCW),
                (-135.0, CCW),
                (-45.0, CW),
            ],
        ),
        (DODECAHEXA, PLUS) => (
            "DODECAHEXA",
            "PLUS",
            &[
                (0.0, CCW),
                (0.0, CW),
                (60.0, CW),
                (60.0, CCW),
                (120.0, CCW),
                (120.0, CW),
                (180.0, CW),
                (180.0, CCW),
                (-120.0, CCW),
                (-120.0, CW),
                (-60.0, CW),
                (-60.0, CCW),
            ],
        ),
        (DODECAHEXA, X) => (
            "DODECAHEXA",
            "X",
            &[
                (30.0, CCW),
                (30.0, CW),
                (90.0, CW),
                (90.0, CCW),
                (150.0, CCW),
                (150.0, CW),
                (-150.0, CW),
                (-150.0, CCW),
                (-90.0, CCW),
                (-90.0, CW),
                (-30.0, CW),
                (-30.0, CCW),
            ],
        ),
        (DECA, PLUS) => (
            "DECA",
            "PLUS",
            &[
                (0.0, CCW),
                (36.0, CW),
                (72.0, CCW),
                (108.0, CW),
                (144.0, CCW),
                (180.0, CW),
                (-144.0, CCW),
                (-108.0, CW),
                (-72.0, CCW),
                (-36.0, CW),
            ],
        ),
        (DECA, X) | (DECA, CW_X) => (
            "DECA",
            "X",
            &[
                (18.0, CCW),
                (54.0, CW),
                (90.0, CCW),
                (126.0, CW),
                (162.0, CCW),
                (-162.0, CW),
                (-126.0, CCW),
                (-90.0, CW),
                (-54.0, CCW),
                (-18.0, CW),
            ],
        ),
        _ => return None,
    };
    Some(found)
}

/// How many motors `frame_class` has, whatever its type; `None` for classes that are not
/// fixed-count multirotors (helicopters, scripting matrices, tailsitters).
pub fn rotor_count(frame_class: i64) -> Option<usize> {
    match frame_class {
        QUAD => Some(4),
        HEXA | Y6 => Some(6),
        OCTA | OCTAQUAD => Some(8),
        7 => Some(3),
        DODECAHEXA => Some(12),
        DECA => Some(10),
        _ => None,
    }
}

/// ArduPilot's `SERVOn_FUNCTION` of motor `i` (1-based): 33..=40 for motors 1-8, 82..=85 for
/// 9-12.
fn motor_function(motor: usize) -> i64 {
    if motor <= 8 {
        32 + motor as i64
    } else {
        73 + motor as i64
    }
}

/// The airframe of `params`' `FRAME_CLASS` / `FRAME_TYPE`, on the arm `assumed` gives.
pub fn import(params: &Parameters, name: &str, assumed: &Assumed) -> Result<Imported, ImportError> {
    let frame_class = integer(params, "FRAME_CLASS")?;
    let frame_type = integer(params, "FRAME_TYPE")?;
    let Some((class_name, type_name, motors)) = table(frame_class, frame_type) else {
        return Err(ImportError::Unsupported {
            name: "FRAME_CLASS / FRAME_TYPE".into(),
            value: frame_class as f64,
            why: format!(
                "FRAME_CLASS {frame_class}, FRAME_TYPE {frame_type} has no angle table to import \
                 (supported: quad, hexa, octa, octa-quad, dodeca-hexa and deca in PLUS, X and \
                 their DJI/CW/BF variants); write the airframe file by hand"
            ),
        });
    };
    let mut assumptions = vec![
        format!(
            "arm length {} m (ArduPilot's tables give angles only)",
            assumed.arm_length_m
        ),
        format!(
            "{} N full-command thrust per rotor at {} rad/s, motor time constant {} s, yaw \
             moment ratio {} m (no parameters for them)",
            assumed.max_thrust_n,
            assumed.max_speed_rad_s,
            assumed.time_constant_s,
            assumed.yaw_moment_ratio_m
        ),
    ];
    let mut rotors = Vec::with_capacity(motors.len());
    let mut coaxial = false;
    for (i, &(angle_deg, spin)) in motors.iter().enumerate() {
        let earlier = motors[..i].iter().any(|&(a, _)| a == angle_deg);
        let later = motors[i + 1..].iter().any(|&(a, _)| a == angle_deg);
        coaxial |= earlier || later;
        let (z, thrust) = if earlier {
            (
                assumed.coaxial_spacing_m / 2.0,
                assumed.max_thrust_n * assumed.coaxial_bottom_share,
            )
        } else if later {
            (-assumed.coaxial_spacing_m / 2.0, assumed.max_thrust_n)
        } else {
            (0.0, assumed.max_thrust_n)
        };
        let a = angle_deg.to_radians();
        // To the millimetre: the arm is assumed, more digits would claim precision.
        rotors.push(Rotor {
            position_m: [
                super::rounded(assumed.arm_length_m * a.cos(), 1000.0),
                super::rounded(assumed.arm_length_m * a.sin(), 1000.0),
                z,
            ],
            spin,
            thrust_coefficient: thrust / (assumed.max_speed_rad_s * assumed.max_speed_rad_s),
            yaw_moment_ratio_m: assumed.yaw_moment_ratio_m,
            max_speed_rad_s: assumed.max_speed_rad_s,
            time_constant_s: assumed.time_constant_s,
            spin_inertia_kg_m2: 3.0e-5 * thrust / 8.0,
        });
    }
    if coaxial {
        assumptions.push(format!(
            "coaxial pairs {} m apart, the lower-numbered motor on top, the lower rotor making \
             {} of the upper one's thrust",
            assumed.coaxial_spacing_m, assumed.coaxial_bottom_share
        ));
    }
    let (airframe, outputs_known) = super::assemble(
        name,
        rotors,
        (params, "MOT_THST_HOVER", "MOT_THST_EXPO"),
        (output_map(params, motors.len()), OUTPUTS_ASSUMED),
        assumed,
        &mut assumptions,
    )?;
    Ok(Imported {
        airframe,
        source: format!(
            "ArduPilot FRAME_CLASS {frame_class} ({class_name}), FRAME_TYPE {frame_type} ({type_name})"
        ),
        assumptions,
        outputs_known,
    })
}

/// Channels from `SERVOn_FUNCTION`, when every motor has an output.
fn output_map(params: &Parameters, rotors: usize) -> Option<OutputMap> {
    let mut channels = vec![0usize; rotors];
    for (key, &value) in params {
        let Some(n) = key
            .strip_prefix("SERVO")
            .and_then(|rest| rest.strip_suffix("_FUNCTION"))
            .and_then(|n| n.parse::<usize>().ok())
        else {
            continue;
        };
        if let Some(motor) = (1..=rotors).find(|&m| motor_function(m) == value as i64) {
            channels[motor - 1] = n;
        }
    }
    let mut map = super::outputs_from(channels)?;
    // MOT_PWM_MIN/MAX = 0 means "the throttle channel's range": left at the default.
    if let Some(range) = super::pwm_range(params) {
        (map.pwm_min_us, map.pwm_max_us) = range;
    }
    Some(map)
}

/// Said when the outputs are not all placed.
const OUTPUTS_ASSUMED: &str =
    "motor i on output i (the SERVOn_FUNCTION parameters do not place every motor)";
