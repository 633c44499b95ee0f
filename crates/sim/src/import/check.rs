//! Does a vehicle (what its log or its link says about itself) match the weights' airframe?

use super::{Assumed, Parameters, ardupilot, import};
use crate::Airframe;

/// Two rotors' angles around the centre agree within this, degrees, and they must lie in the
/// same quadrant or on the same axis (what the region partition is made of). Real frames are
/// not square: PX4's SITL quad puts its rotors at ±58° and ±129°, not ±45° and ±135°; an
/// H-frame further still. 20° takes those and still tells apart any two rotors of one
/// quadrant in the shipped airframes (45° apart at least, 36° in ArduPilot's deca).
pub const ANGLE_TOLERANCE_DEG: f64 = 20.0;
/// A hub closer to an axis than this share of its radius is on that axis.
const ON_AXIS_SHARE: f64 = 0.1;
/// Rotors closer to the centre than this have no meaningful angle, metres.
const CENTRE_RADIUS_M: f64 = 0.01;

/// What a vehicle says about its airframe, strongest evidence first.
#[derive(Debug, Clone, PartialEq)]
pub enum Claim {
    /// Its rotor geometry (PX4 `CA_ROTOR*`, an ArduPilot frame table).
    Geometry {
        /// The geometry, in the autopilot's motor numbering.
        airframe: Box<Airframe>,
        /// Whether the parameters placed every motor on an output.
        outputs_known: bool,
        /// Where it came from, in words.
        source: String,
    },
    /// Only how many rotors it may have.
    RotorCount {
        /// The possible counts.
        counts: Vec<usize>,
        /// Where that came from, in words.
        source: String,
    },
    /// It is not a multirotor (a plane, a rover, a helicopter).
    NotMultirotor {
        /// What it said, in words.
        source: String,
    },
    /// Nothing.
    Silent,
}

/// The rotor counts a `MAV_TYPE` allows; `Some(empty)` for types that are not multirotors,
/// `None` for the generic multirotor (any count).
pub fn rotor_counts_of_mav_type(mav_type: u8) -> Option<Vec<usize>> {
    Some(match mav_type {
        2 => vec![4],      // QUADROTOR
        13 => vec![6],     // HEXAROTOR (flat or Y6)
        14 => vec![8, 16], // OCTOROTOR: flat octo, coaxial X8, or a coaxial octo of 16
        15 => vec![3, 6],  // TRICOPTER
        29 => vec![12],    // DODECAROTOR
        35 => vec![10],    // DECAROTOR
        43 => return None, // GENERIC_MULTIROTOR
        _ => Vec::new(),
    })
}

/// What `params` (and the heartbeat's `mav_type`, when there is one) say about the airframe.
pub fn claim(params: &Parameters, mav_type: Option<u8>) -> Claim {
    let assumed = Assumed::default();
    // PX4 keeps CA_ROTOR_COUNT = 0 on frames that do not use control allocation.
    let px4_rotors = params.get("CA_ROTOR_COUNT").copied().filter(|&n| n >= 1.0);
    let frame_class = params.get("FRAME_CLASS").copied();
    if (px4_rotors.is_some() || frame_class.is_some())
        && let Ok(imported) = import(params, "log", &assumed)
    {
        return Claim::Geometry {
            airframe: Box::new(imported.airframe),
            outputs_known: imported.outputs_known,
            source: imported.source,
        };
    }
    if let Some(count) = px4_rotors {
        return Claim::RotorCount {
            counts: vec![count as usize],
            source: format!("PX4 CA_ROTOR_COUNT = {count}"),
        };
    }
    if let Some(frame_class) = frame_class {
        let class = frame_class as i64;
        let source = format!("ArduPilot FRAME_CLASS = {class}");
        return match ardupilot::rotor_count(class) {
            Some(count) => Claim::RotorCount {
                counts: vec![count],
                source,
            },
            // 0 is "undefined" (not configured yet): say nothing rather than refuse.
            None if class == 0 => Claim::Silent,
            None => Claim::NotMultirotor { source },
        };
    }
    let (mav_type, source) = match (mav_type, params.get("MAV_TYPE")) {
        (Some(t), _) => (t, format!("HEARTBEAT type {t} ({})", mav_type_name(t))),
        (None, Some(&t)) if (0.0..=255.0).contains(&t) => {
            let t = t as u8;
            (t, format!("MAV_TYPE = {t} ({})", mav_type_name(t)))
        }
        _ => return Claim::Silent,
    };
    match rotor_counts_of_mav_type(mav_type) {
        None => Claim::Silent,
        Some(counts) if counts.is_empty() => Claim::NotMultirotor { source },
        Some(counts) => Claim::RotorCount { counts, source },
    }
}

fn mav_type_name(mav_type: u8) -> &'static str {
    match mav_type {
        1 => "fixed wing",
        2 => "quadrotor",
        4 => "helicopter",
        10 => "ground rover",
        13 => "hexarotor",
        14 => "octorotor",
        15 => "tricopter",
        19..=22 => "VTOL",
        29 => "dodecarotor",
        35 => "decarotor",
        43 => "generic multirotor",
        _ => "not a multirotor type",
    }
}

/// The outcome of comparing a claim with the weights' airframe.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// The vehicle is the weights' airframe, as far as `evidence` goes.
    Match {
        /// What was compared, in words.
        evidence: String,
    },
    /// It is not: flags from these weights would name the wrong rotors.
    Mismatch {
        /// What differs, in words.
        reason: String,
    },
    /// It says nothing about itself.
    Unknown,
}

/// Compares `claim` with `weights`, the airframe the weights were trained for.
pub fn check(weights: &Airframe, claim: &Claim) -> Verdict {
    let ours = format!("{} ({} rotors)", weights.name, weights.rotor_count());
    match claim {
        Claim::Silent => Verdict::Unknown,
        Claim::NotMultirotor { source } => Verdict::Mismatch {
            reason: format!(
                "the vehicle is not a multirotor ({source}); the weights are for {ours}"
            ),
        },
        Claim::RotorCount { counts, source } => {
            if counts.contains(&weights.rotor_count()) {
                Verdict::Match {
                    evidence: format!("{source}: a rotor count of {}", weights.rotor_count()),
                }
            } else {
                let counts: Vec<String> = counts.iter().map(usize::to_string).collect();
                Verdict::Mismatch {
                    reason: format!(
                        "the vehicle has {} rotors ({source}); the weights are for {ours}",
                        counts.join(" or ")
                    ),
                }
            }
        }
        Claim::Geometry {
            airframe,
            outputs_known,
            source,
        } => match geometry_difference(weights, airframe, *outputs_known) {
            Some(difference) => Verdict::Mismatch {
                reason: format!("{difference} ({source}); the weights are for {ours}"),
            },
            None => Verdict::Match {
                evidence: format!(
                    "{source}: {} rotors, each motor's spin and angle as in {}",
                    weights.rotor_count(),
                    weights.name
                ),
            },
        },
    }
}

/// The first way `vehicle` differs from `weights`, motor by motor, in words.
fn geometry_difference(
    weights: &Airframe,
    vehicle: &Airframe,
    outputs_known: bool,
) -> Option<String> {
    if weights.rotor_count() != vehicle.rotor_count() {
        return Some(format!("the vehicle has {} rotors", vehicle.rotor_count()));
    }
    for (i, (ours, theirs)) in weights.rotor.iter().zip(&vehicle.rotor).enumerate() {
        let motor = i + 1;
        if ours.spin != theirs.spin {
            let word = |spin: crate::Spin| match spin {
                crate::Spin::Ccw => "CCW",
                crate::Spin::Cw => "CW",
            };
            return Some(format!(
                "motor {motor} spins {} on the vehicle, {} in the weights' airframe",
                word(theirs.spin),
                word(ours.spin)
            ));
        }
        let (a, b) = (angle_deg(ours.position_m), angle_deg(theirs.position_m));
        if let (Some(a), Some(b)) = (a, b) {
            let difference = (a - b + 540.0).rem_euclid(360.0) - 180.0;
            let same_side = side(ours.position_m) == side(theirs.position_m);
            if difference.abs() > ANGLE_TOLERANCE_DEG || !same_side {
                return Some(format!(
                    "motor {motor} sits at {b:.1}° from the nose on the vehicle, {a:.1}° in the \
                     weights' airframe"
                ));
            }
        } else if a.is_some() != b.is_some() {
            return Some(format!(
                "motor {motor} is at the centre on one and on an arm on the other"
            ));
        }
        if outputs_known {
            let (c_ours, c_theirs) = (weights.outputs.channel_of(i), vehicle.outputs.channel_of(i));
            if c_ours != c_theirs {
                return Some(format!(
                    "motor {motor} is driven by output {} on the vehicle, by output {} in the \
                     airframe file (its [outputs] table)",
                    c_theirs + 1,
                    c_ours + 1
                ));
            }
        }
    }
    None
}

/// Which side of each body axis a hub is on: −1, 0 (on the axis) or +1, for x and y.
fn side([x, y, _]: [f64; 3]) -> (i8, i8) {
    let radius = x.hypot(y);
    let of = |v: f64| {
        if v.abs() < ON_AXIS_SHARE * radius {
            0
        } else if v > 0.0 {
            1
        } else {
            -1
        }
    };
    (of(x), of(y))
}

/// Angle from the nose towards the right, degrees; `None` at the centre.
fn angle_deg([x, y, _]: [f64; 3]) -> Option<f64> {
    (x.hypot(y) >= CENTRE_RADIUS_M).then(|| y.atan2(x).to_degrees())
}
