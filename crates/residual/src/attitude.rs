//! Hand-written attitude math in `f64`: the handful of quaternion and Euler
//! operations the residual pipeline needs, nothing more.
//!
//! Conventions (shared with PX4): body frame FRD, world frame NED, Euler angles
//! in ZYX order (yaw about down, then pitch about the new right axis, then roll
//! about the nose). Roll positive = right side down, pitch positive = nose up.
//! Quaternions are `[w, x, y, z]`, Hamilton product, and rotate body vectors
//! into the world frame: `v_ned = q ⊗ v_frd ⊗ q*`.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use thiserror::Error;

/// A quaternion `[w, x, y, z]`.
pub type Quaternion = [f64; 4];

/// Quaternions whose norm is below this are rejected as invalid: a real
/// attitude estimate is (close to) unit, so a near-zero one is garbage and
/// normalising it would only amplify noise into an arbitrary attitude.
pub const QUATERNION_MIN_NORM: f64 = 1e-6;

/// Lower bound applied to `|cos θ|` in the Euler-rate transform. The transform
/// is singular at pitch ±90°; clamping keeps it finite (θ within ~0.057° of
/// vertical is treated as exactly that close) at the cost of accuracy there,
/// where Euler angles are meaningless anyway.
pub const COS_PITCH_MIN: f64 = 1e-3;

/// Below this angle between the two quaternions (as 4-vectors) slerp's
/// `sin Ω` denominator is too small to divide by; plain linear weights are
/// then exact to O(Ω²), far below f64 resolution of the angles.
const SLERP_LINEAR_BELOW_RAD: f64 = 1e-9;

/// An attitude as it arrives from a log or a link: either form is accepted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Attitude {
    /// `[w, x, y, z]`, not necessarily unit; it is normalised on arrival.
    Quaternion(Quaternion),
    /// ZYX Euler angles in radians.
    Euler { roll: f64, pitch: f64, yaw: f64 },
}

/// Why an [`Attitude`] could not be turned into a rotation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum AttitudeError {
    /// A component is NaN or infinite.
    #[error("attitude has a non-finite component")]
    NonFinite,
    /// The quaternion's norm is below [`QUATERNION_MIN_NORM`].
    #[error("quaternion norm is zero or nearly zero")]
    ZeroNorm,
}

impl Attitude {
    /// The attitude as a unit quaternion, or why it is not one.
    pub fn to_unit_quaternion(&self) -> Result<Quaternion, AttitudeError> {
        match *self {
            Attitude::Quaternion(q) => normalize_quaternion(q),
            Attitude::Euler { roll, pitch, yaw } => {
                if roll.is_finite() && pitch.is_finite() && yaw.is_finite() {
                    Ok(euler_to_quaternion(roll, pitch, yaw))
                } else {
                    Err(AttitudeError::NonFinite)
                }
            }
        }
    }
}

/// Normalise `q` to unit length. Scales by the largest component first so that
/// huge (1e300) or tiny components neither overflow nor underflow the norm.
pub fn normalize_quaternion(q: Quaternion) -> Result<Quaternion, AttitudeError> {
    if q.iter().any(|c| !c.is_finite()) {
        return Err(AttitudeError::NonFinite);
    }
    let largest = q.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
    if largest == 0.0 {
        return Err(AttitudeError::ZeroNorm);
    }
    let scaled = q.map(|c| c / largest);
    let scaled_norm = scaled.iter().map(|c| c * c).sum::<f64>().sqrt();
    // scaled_norm is in [1, 2], so this product cannot overflow to a false pass.
    if largest * scaled_norm < QUATERNION_MIN_NORM {
        return Err(AttitudeError::ZeroNorm);
    }
    Ok(scaled.map(|c| c / scaled_norm))
}

/// Unit quaternion of the ZYX Euler angles (yaw, then pitch, then roll).
pub fn euler_to_quaternion(roll: f64, pitch: f64, yaw: f64) -> Quaternion {
    let (sr, cr) = (roll * 0.5).sin_cos();
    let (sp, cp) = (pitch * 0.5).sin_cos();
    let (sy, cy) = (yaw * 0.5).sin_cos();
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

/// ZYX Euler angles `[roll, pitch, yaw]` of a unit quaternion. Roll and yaw are
/// in (−π, π], pitch in [−π/2, π/2]. Near pitch ±90° roll and yaw are not
/// individually defined; the split returned there is whatever `atan2` gives.
pub fn quaternion_to_euler(q: Quaternion) -> [f64; 3] {
    let [w, x, y, z] = q;
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    // atan2 can return exactly −π; fold it onto +π so the range is (−π, π].
    [wrap_angle(roll), pitch, wrap_angle(yaw)]
}

/// Hamilton product `a ⊗ b`.
pub fn quaternion_multiply(a: Quaternion, b: Quaternion) -> Quaternion {
    let [aw, ax, ay, az] = a;
    let [bw, bx, by, bz] = b;
    [
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ]
}

/// Rotate a body-frame vector into the world frame with unit quaternion `q`.
pub fn rotate_vector(q: Quaternion, v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let rotated = quaternion_multiply(
        quaternion_multiply(q, [0.0, v[0], v[1], v[2]]),
        [w, -x, -y, -z],
    );
    [rotated[1], rotated[2], rotated[3]]
}

/// Spherical linear interpolation between unit quaternions, `t` in [0, 1]
/// (clamped). Takes the short way round (q and −q are the same attitude).
pub fn slerp(q0: Quaternion, q1: Quaternion, t: f64) -> Quaternion {
    let t = t.clamp(0.0, 1.0);
    let dot: f64 = q0.iter().zip(&q1).map(|(a, b)| a * b).sum();
    let q1 = if dot < 0.0 { q1.map(|c| -c) } else { q1 };
    // Ω from the half-angle formula 2·atan2(|q1 − q0|, |q1 + q0|), which is
    // accurate for small angles where acos(dot) loses half its digits.
    let difference = (0..4).map(|i| (q1[i] - q0[i]).powi(2)).sum::<f64>().sqrt();
    let sum = (0..4).map(|i| (q1[i] + q0[i]).powi(2)).sum::<f64>().sqrt();
    let omega = 2.0 * difference.atan2(sum);
    let (w0, w1) = if omega < SLERP_LINEAR_BELOW_RAD {
        (1.0 - t, t)
    } else {
        let sin_omega = omega.sin();
        (
            ((1.0 - t) * omega).sin() / sin_omega,
            (t * omega).sin() / sin_omega,
        )
    };
    let blended = [
        w0 * q0[0] + w1 * q1[0],
        w0 * q0[1] + w1 * q1[1],
        w0 * q0[2] + w1 * q1[2],
        w0 * q0[3] + w1 * q1[3],
    ];
    // After the hemisphere flip Ω ≤ π/2, so the blend of two unit quaternions
    // has norm ≥ 1/√2; the fallback to q0 is never taken.
    normalize_quaternion(blended).unwrap_or(q0)
}

/// Wrap an angle to (−π, π]. Non-finite input yields NaN.
pub fn wrap_angle(angle: f64) -> f64 {
    let folded = angle.rem_euclid(2.0 * PI);
    if folded > PI {
        folded - 2.0 * PI
    } else {
        folded
    }
}

/// Euler angle rates `[φ̇, θ̇, ψ̇]` from gyro body rates `[p, q, r]` (FRD) at
/// attitude (roll φ, pitch θ), eq. 10-11 of the paper:
///
/// φ̇ = p + sin φ tan θ q + cos φ tan θ r,
/// θ̇ = cos φ q − sin φ r,
/// ψ̇ = (sin φ q + cos φ r) / cos θ.
///
/// `|cos θ|` is clamped to at least [`COS_PITCH_MIN`] (keeping its sign) so the
/// result stays finite through pitch ±90°.
pub fn euler_rates_from_body(roll: f64, pitch: f64, body_rates: [f64; 3]) -> [f64; 3] {
    let [p, q, r] = body_rates;
    let (sin_roll, cos_roll) = roll.sin_cos();
    let (sin_pitch, cos_pitch_raw) = pitch.sin_cos();
    let cos_pitch = if cos_pitch_raw.abs() < COS_PITCH_MIN {
        COS_PITCH_MIN.copysign(cos_pitch_raw)
    } else {
        cos_pitch_raw
    };
    let tan_pitch = sin_pitch / cos_pitch;
    [
        p + sin_roll * tan_pitch * q + cos_roll * tan_pitch * r,
        cos_roll * q - sin_roll * r,
        (sin_roll * q + cos_roll * r) / cos_pitch,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn same_rotation(a: Quaternion, b: Quaternion) -> bool {
        let dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        (dot.abs() - 1.0).abs() < 1e-12
    }

    #[test]
    fn euler_quaternion_round_trip() {
        let angles = [-3.0, -1.2, -0.3, 0.0, 0.4, 1.1, 2.9];
        let pitches = [-1.5, -0.7, 0.0, 0.2, 1.0, 1.5];
        for &roll in &angles {
            for &pitch in &pitches {
                for &yaw in &angles {
                    let q = euler_to_quaternion(roll, pitch, yaw);
                    let [r2, p2, y2] = quaternion_to_euler(q);
                    assert!(wrap_angle(r2 - roll).abs() < 1e-9, "roll {roll} -> {r2}");
                    assert!((p2 - pitch).abs() < 1e-9, "pitch {pitch} -> {p2}");
                    assert!(wrap_angle(y2 - yaw).abs() < 1e-9, "yaw {yaw} -> {y2}");
                    let back = euler_to_quaternion(r2, p2, y2);
                    assert!(same_rotation(q, back));
                }
            }
        }
    }

    #[test]
    fn sign_conventions_match_frd_ned() {
        let ten = 10f64.to_radians();
        // Roll +: the right wing (body +y) points partly down (NED +z).
        let right = rotate_vector(euler_to_quaternion(ten, 0.0, 0.0), [0.0, 1.0, 0.0]);
        assert!((right[2] - ten.sin()).abs() < 1e-12);
        // Pitch +: the nose (body +x) points partly up (NED −z).
        let nose = rotate_vector(euler_to_quaternion(0.0, ten, 0.0), [1.0, 0.0, 0.0]);
        assert!((nose[2] + ten.sin()).abs() < 1e-12);
        // Yaw +: the nose turns from north towards east.
        let nose = rotate_vector(euler_to_quaternion(0.0, 0.0, ten), [1.0, 0.0, 0.0]);
        assert!((nose[1] - ten.sin()).abs() < 1e-12);
    }

    #[test]
    fn normalisation_accepts_scaled_and_rejects_degenerate() {
        let q = normalize_quaternion([2.0, 0.0, 0.0, 0.0]).unwrap();
        assert_eq!(q, [1.0, 0.0, 0.0, 0.0]);
        let huge = normalize_quaternion([1e300, 1e300, 0.0, 0.0]).unwrap();
        assert!((huge[0] - 0.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(normalize_quaternion([0.0; 4]), Err(AttitudeError::ZeroNorm));
        assert_eq!(
            normalize_quaternion([1e-9, 0.0, 0.0, 0.0]),
            Err(AttitudeError::ZeroNorm)
        );
        assert_eq!(
            normalize_quaternion([f64::NAN, 1.0, 0.0, 0.0]),
            Err(AttitudeError::NonFinite)
        );
        assert_eq!(
            Attitude::Euler {
                roll: 0.0,
                pitch: f64::INFINITY,
                yaw: 0.0
            }
            .to_unit_quaternion(),
            Err(AttitudeError::NonFinite)
        );
    }

    #[test]
    fn wrap_angle_range_is_half_open() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(-2f64.to_radians() - 2.0 * PI) + 2f64.to_radians()).abs() < 1e-12);
        assert!(wrap_angle(-1e-18).abs() < 1e-15);
        assert!(wrap_angle(1e300).abs() <= PI);
    }

    #[test]
    fn euler_rates_match_hand_values() {
        // φ = 30°, θ = 45°, (p, q, r) = (1, 2, 3) rad/s.
        let s = 0.5;
        let c = 3f64.sqrt() / 2.0;
        let rates = euler_rates_from_body(PI / 6.0, PI / 4.0, [1.0, 2.0, 3.0]);
        let expected = [
            1.0 + s * 1.0 * 2.0 + c * 1.0 * 3.0,
            c * 2.0 - s * 3.0,
            (s * 2.0 + c * 3.0) / 2f64.sqrt().recip(),
        ];
        for (got, want) in rates.iter().zip(expected) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        // Level attitude: Euler rates equal body rates.
        assert_eq!(
            euler_rates_from_body(0.0, 0.0, [0.1, -0.2, 0.3]),
            [0.1, -0.2, 0.3]
        );
    }

    #[test]
    fn euler_rates_stay_finite_at_vertical_pitch() {
        let rates = euler_rates_from_body(0.3, PI / 2.0, [1.0, 1.0, 1.0]);
        assert!(rates.iter().all(|r| r.is_finite()));
        let rates = euler_rates_from_body(0.3, -PI / 2.0, [1.0, 1.0, 1.0]);
        assert!(rates.iter().all(|r| r.is_finite()));
        assert!(rates[2].abs() <= (0.3f64.sin() + 0.3f64.cos()) / COS_PITCH_MIN + 1e-9);
    }

    #[test]
    fn slerp_is_linear_in_angle_about_one_axis() {
        let q0 = euler_to_quaternion(0.0, 0.0, 0.2);
        let q1 = euler_to_quaternion(0.0, 0.0, 1.4);
        for i in 0..=10 {
            let t = i as f64 / 10.0;
            let yaw = quaternion_to_euler(slerp(q0, q1, t))[2];
            assert!((yaw - (0.2 + 1.2 * t)).abs() < 1e-12);
        }
        // Small steps (a 20 Hz setpoint) stay exactly linear: no nlerp shortcut.
        let q0 = euler_to_quaternion(0.0, 0.0, 0.3);
        let q1 = euler_to_quaternion(0.0, 0.0, 0.325);
        for t in [0.1, 0.3, 0.77] {
            let yaw = quaternion_to_euler(slerp(q0, q1, t))[2];
            assert!((yaw - (0.3 + 0.025 * t)).abs() < 1e-14, "t {t}: {yaw}");
        }
        assert_eq!(slerp(q0, q0, 0.5), q0);
        // Across the ±π seam it takes the short way.
        let q0 = euler_to_quaternion(0.0, 0.0, 179f64.to_radians());
        let q1 = euler_to_quaternion(0.0, 0.0, -179f64.to_radians());
        let mid = quaternion_to_euler(slerp(q0, q1, 0.5))[2];
        assert!((mid.abs() - PI).abs() < 1e-9);
        // Negated endpoint is the same attitude: no detour.
        let q1_neg = q1.map(|c| -c);
        assert!(same_rotation(slerp(q0, q1_neg, 0.5), slerp(q0, q1, 0.5)));
    }
}
