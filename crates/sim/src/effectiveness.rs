//! What the actuators can do: the control-effectiveness matrix `B` and the regional partition
//! derived from it.
//!
//! `B` is 4×N. Column `i` is what rotor `i` contributes, per unit of normalized thrust
//! (`u_i = T_i / T_max,i` in [0, 1]), to the control vector
//! `[collective thrust (N, up positive), roll torque, pitch torque, yaw torque (N·m, body FRD)]`.
//! With thrust `T` along body −z at hub position `r = (x, y, z)`, the torque is
//! `r × (0, 0, −T) = (−y·T, x·T, 0)`, and the reaction torque adds `s·c·T` about body +z.
//! Allocation works in this normalized-thrust space, which is linear; motor commands are
//! `sqrt(u_i)` because commands map linearly to rotor speed and thrust goes with speed squared.

use nalgebra::{DMatrix, Vector4};
use serde::Serialize;

use crate::airframe::Airframe;

/// Row of `B` holding collective thrust.
pub const THRUST: usize = 0;
/// Row of `B` holding roll torque.
pub const ROLL: usize = 1;
/// Row of `B` holding pitch torque.
pub const PITCH: usize = 2;
/// Row of `B` holding yaw torque.
pub const YAW: usize = 3;

/// What the detector's torque-mismatch columns need from an airframe (the arguments of
/// `rotorfdi_residual::TorqueModel::new`), derived in this one place so that training and the
/// detector build the same model ([`TorqueInputs::of`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueInputs {
    /// Each rotor's `[roll, pitch, yaw]` angular acceleration at full thrust share, rad/s²:
    /// its torque column of `B` divided by the airframe's principal inertia (`J⁻¹·B`, `J`
    /// diagonal as the airframe file gives it).
    pub accel: Vec<[f64; 3]>,
    /// The airframe file's thrust curve of the commands: the nominal one, not a flight's or a
    /// vehicle's own (training cannot know the vehicle's either).
    pub thrust_expo: f64,
    /// The rotors' mean motor time constant, seconds (0 without rotors).
    pub motor_time_constant_s: f64,
}

impl TorqueInputs {
    /// The inputs for `airframe`.
    pub fn of(airframe: &Airframe) -> TorqueInputs {
        let b = Effectiveness::from_airframe(airframe);
        let [jx, jy, jz] = airframe.inertia_kg_m2;
        let accel = (0..b.rotor_count())
            .map(|i| {
                [
                    b.matrix[(ROLL, i)] / jx,
                    b.matrix[(PITCH, i)] / jy,
                    b.matrix[(YAW, i)] / jz,
                ]
            })
            .collect();
        let n = airframe.rotor.len().max(1) as f64;
        TorqueInputs {
            accel,
            thrust_expo: airframe.outputs.thrust_expo,
            motor_time_constant_s: airframe
                .rotor
                .iter()
                .map(|r| r.time_constant_s)
                .sum::<f64>()
                / n,
        }
    }
}

/// The 4×N control-effectiveness matrix of an airframe.
#[derive(Debug, Clone, PartialEq)]
pub struct Effectiveness {
    matrix: DMatrix<f64>,
}

impl Effectiveness {
    /// Builds `B` from the airframe geometry (eq. 7–8 of the paper).
    pub fn from_airframe(airframe: &Airframe) -> Self {
        let n = airframe.rotor_count();
        let mut matrix = DMatrix::zeros(4, n);
        for (i, rotor) in airframe.rotor.iter().enumerate() {
            let t = rotor.max_thrust_n();
            let [x, y, _] = rotor.position_m;
            matrix[(THRUST, i)] = t;
            matrix[(ROLL, i)] = -y * t;
            matrix[(PITCH, i)] = x * t;
            matrix[(YAW, i)] = rotor.spin.yaw_sign() * rotor.yaw_moment_ratio_m * t;
        }
        Self { matrix }
    }

    /// The matrix itself.
    pub fn matrix(&self) -> &DMatrix<f64> {
        &self.matrix
    }

    /// Number of rotors (columns).
    pub fn rotor_count(&self) -> usize {
        self.matrix.ncols()
    }

    /// Column of rotor `index` (0-based).
    pub fn column(&self, index: usize) -> Vector4<f64> {
        Vector4::new(
            self.matrix[(THRUST, index)],
            self.matrix[(ROLL, index)],
            self.matrix[(PITCH, index)],
            self.matrix[(YAW, index)],
        )
    }

    /// The faulted matrix `B_f = B·diag(¬f)` (eq. 15): failed rotors' columns are zero.
    /// `failed` must have one entry per rotor; missing entries count as healthy.
    pub fn faulted(&self, failed: &[bool]) -> Self {
        let mut matrix = self.matrix.clone();
        for (i, mut column) in matrix.column_iter_mut().enumerate() {
            if failed.get(i).copied().unwrap_or(false) {
                column.fill(0.0);
            }
        }
        Self { matrix }
    }

    /// The regional partition: rotors grouped by the signs of their roll and pitch columns.
    pub fn partition(&self) -> Partition {
        Partition::from_effectiveness(self)
    }
}

/// Sign of a moment, with a tolerance so on-axis rotors (zero moment) get their own sign.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum MomentSign {
    /// Negative moment.
    Negative,
    /// Zero moment: the rotor lies on that axis.
    Zero,
    /// Positive moment.
    Positive,
}

impl MomentSign {
    fn of(value: f64, scale: f64) -> Self {
        if value.abs() <= 1e-9 * scale {
            MomentSign::Zero
        } else if value < 0.0 {
            MomentSign::Negative
        } else {
            MomentSign::Positive
        }
    }

    /// −1, 0 or +1.
    pub fn signum(self) -> i8 {
        match self {
            MomentSign::Negative => -1,
            MomentSign::Zero => 0,
            MomentSign::Positive => 1,
        }
    }
}

/// One region: rotors whose loss pushes the attitude the same way.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Region {
    /// 1-based region number: R1..R4 are the quadrants (front-right, rear-right, rear-left,
    /// front-left), then any on-axis groups (front, right, rear, left).
    pub number: usize,
    /// Human name, e.g. "front-right".
    pub name: &'static str,
    /// Sign of the roll-moment column shared by the members.
    pub roll_sign: MomentSign,
    /// Sign of the pitch-moment column shared by the members.
    pub pitch_sign: MomentSign,
    /// 1-based motor numbers, ascending.
    pub motors: Vec<usize>,
}

impl Region {
    /// The sign of the roll and pitch residual (setpoint − measured) right after one of this
    /// region's rotors fails: the lost moment was pushing that way, so the vehicle tips the
    /// other way and the residual takes the sign of the lost moment.
    pub fn residual_signs(&self) -> (i8, i8) {
        (self.roll_sign.signum(), self.pitch_sign.signum())
    }
}

/// The regional partition of an airframe's rotors.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Partition {
    /// Regions in number order.
    pub regions: Vec<Region>,
    /// Rotor count of the airframe.
    pub rotor_count: usize,
}

/// Canonical order of the (roll sign, pitch sign) groups: quadrants first, then axes.
const GROUP_ORDER: [(MomentSign, MomentSign, &str); 8] = {
    use MomentSign::*;
    [
        (Negative, Positive, "front-right"),
        (Negative, Negative, "rear-right"),
        (Positive, Negative, "rear-left"),
        (Positive, Positive, "front-left"),
        (Zero, Positive, "front"),
        (Negative, Zero, "right"),
        (Zero, Negative, "rear"),
        (Positive, Zero, "left"),
    ]
};

impl Partition {
    /// Groups the rotors of `B` by the signs of their roll and pitch columns.
    pub fn from_effectiveness(b: &Effectiveness) -> Self {
        let m = b.matrix();
        let scale = m.rows(ROLL, 2).amax().max(f64::MIN_POSITIVE);
        let signs: Vec<_> = (0..b.rotor_count())
            .map(|i| {
                (
                    MomentSign::of(m[(ROLL, i)], scale),
                    MomentSign::of(m[(PITCH, i)], scale),
                )
            })
            .collect();
        let mut regions = Vec::new();
        for (roll_sign, pitch_sign, name) in GROUP_ORDER {
            let motors: Vec<usize> = signs
                .iter()
                .enumerate()
                .filter(|(_, s)| **s == (roll_sign, pitch_sign))
                .map(|(i, _)| i + 1)
                .collect();
            if !motors.is_empty() {
                regions.push(Region {
                    number: regions.len() + 1,
                    name,
                    roll_sign,
                    pitch_sign,
                    motors,
                });
            }
        }
        // A rotor at the centre (zero roll and zero pitch moment) cannot be told apart by
        // attitude: it gets a group of its own so nothing is silently dropped.
        let centre: Vec<usize> = signs
            .iter()
            .enumerate()
            .filter(|(_, s)| **s == (MomentSign::Zero, MomentSign::Zero))
            .map(|(i, _)| i + 1)
            .collect();
        if !centre.is_empty() {
            regions.push(Region {
                number: regions.len() + 1,
                name: "centre",
                roll_sign: MomentSign::Zero,
                pitch_sign: MomentSign::Zero,
                motors: centre,
            });
        }
        Self {
            regions,
            rotor_count: b.rotor_count(),
        }
    }

    /// The region containing 1-based `motor`.
    pub fn region_of(&self, motor: usize) -> Option<&Region> {
        self.regions.iter().find(|r| r.motors.contains(&motor))
    }

    /// Rotor counts of the four quadrant regions (front-right, rear-right, rear-left, front-left).
    pub fn quadrant_counts(&self) -> [usize; 4] {
        let mut counts = [0; 4];
        for (slot, (roll, pitch, _)) in counts.iter_mut().zip(GROUP_ORDER) {
            *slot = self
                .regions
                .iter()
                .find(|r| r.roll_sign == roll && r.pitch_sign == pitch)
                .map_or(0, |r| r.motors.len());
        }
        counts
    }
}
