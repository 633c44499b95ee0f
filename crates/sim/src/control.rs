//! PX4-like cascaded flight control.
//!
//! position P → velocity PID → thrust vector + yaw → attitude-setpoint quaternion; attitude P
//! on the quaternion error (roll/pitch first, yaw weighted down, as PX4's AttitudeControl) →
//! body-rate setpoint; rate PID with anti-windup → torque demand for the allocator. Gains are
//! in physical units (rad/s² per rad/s for the rate loop) and scaled by the controller's own
//! nominal inertia, which after randomization differs from the true one, as on a real vehicle.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::GRAVITY;

/// Controller gains and limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// Position P gain (north/east, down), 1/s.
    pub position_p: [f64; 2],
    /// Velocity P gain (horizontal, vertical), 1/s.
    pub velocity_p: [f64; 2],
    /// Velocity I gain (horizontal, vertical), 1/s².
    pub velocity_i: [f64; 2],
    /// Velocity D gain (horizontal, vertical).
    pub velocity_d: [f64; 2],
    /// Attitude P gain (roll, pitch, yaw), 1/s.
    pub attitude_p: [f64; 3],
    /// Rate P gain (roll, pitch, yaw), 1/s.
    pub rate_p: [f64; 3],
    /// Rate I gain, 1/s².
    pub rate_i: [f64; 3],
    /// Rate D gain, dimensionless.
    pub rate_d: [f64; 3],
    /// Maximum tilt, degrees.
    pub max_tilt_deg: f64,
    /// Maximum horizontal and vertical speed, m/s.
    pub max_speed_m_s: [f64; 2],
    /// Maximum body rates (roll, pitch, yaw), degrees per second.
    pub max_rate_deg_s: [f64; 3],
    /// Fastest the yaw setpoint may turn in position control, degrees per second (PX4's
    /// MPC_YAWRAUTO_MAX): a mission's heading jumps are slewed, never stepped.
    pub max_yaw_slew_deg_s: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Self {
            position_p: [0.95, 1.0],
            velocity_p: [1.8, 4.0],
            velocity_i: [0.4, 2.0],
            velocity_d: [0.2, 0.0],
            attitude_p: [6.5, 6.5, 2.8],
            rate_p: [18.0, 18.0, 10.0],
            rate_i: [8.0, 8.0, 4.0],
            rate_d: [0.3, 0.3, 0.0],
            max_tilt_deg: 35.0,
            max_speed_m_s: [12.0, 4.0],
            max_rate_deg_s: [220.0, 220.0, 120.0],
            max_yaw_slew_deg_s: 45.0,
        }
    }
}

impl Gains {
    /// Every gain multiplied by its own factor drawn by `factor` (limits stay as they are).
    pub fn scaled(&self, mut factor: impl FnMut() -> f64) -> Self {
        let mut g = self.clone();
        for v in g
            .position_p
            .iter_mut()
            .chain(&mut g.velocity_p)
            .chain(&mut g.velocity_i)
            .chain(&mut g.velocity_d)
            .chain(&mut g.attitude_p)
            .chain(&mut g.rate_p)
            .chain(&mut g.rate_i)
            .chain(&mut g.rate_d)
        {
            *v *= factor();
        }
        g
    }
}

/// What the outer loop asks of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setpoint {
    /// Position control with feed-forward velocity and acceleration (NED) and yaw.
    Position {
        /// Position, NED, m.
        position: Vector3<f64>,
        /// Velocity feed-forward, NED, m/s.
        velocity: Vector3<f64>,
        /// Acceleration feed-forward, NED, m/s².
        acceleration: Vector3<f64>,
        /// Yaw, rad.
        yaw: f64,
        /// Yaw rate feed-forward, rad/s.
        yaw_rate: f64,
    },
    /// Direct attitude setpoint with altitude hold.
    Attitude {
        /// Roll, pitch, yaw (ZYX Euler), rad.
        euler: Vector3<f64>,
        /// Down position to hold, m.
        down: f64,
    },
}

/// Output of the outer loops: what is published as the attitude setpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeTarget {
    /// Attitude setpoint, body → NED.
    pub attitude: UnitQuaternion<f64>,
    /// Collective thrust, N (along body −z).
    pub thrust_n: f64,
    /// Yaw-rate feed-forward, rad/s.
    pub yaw_rate: f64,
}

/// The outer loops: position and velocity.
#[derive(Debug, Clone)]
pub struct PositionController {
    gains: Gains,
    mass_kg: f64,
    velocity_integral: Vector3<f64>,
    last_velocity_error: Option<Vector3<f64>>,
    yaw_setpoint: Option<f64>,
    attitude_yaw_offset: f64,
}

impl PositionController {
    /// Controller for a vehicle the controller believes weighs `mass_kg`.
    pub fn new(gains: Gains, mass_kg: f64) -> Self {
        Self {
            gains,
            mass_kg,
            velocity_integral: Vector3::zeros(),
            last_velocity_error: None,
            yaw_setpoint: None,
            attitude_yaw_offset: 0.0,
        }
    }

    /// Starts the vertical integrator where it holds `thrust_n` at hover (a flight that starts
    /// trimmed, see [`crate::trim`]), within the anti-windup limit.
    pub fn preload_hover_thrust(&mut self, thrust_n: f64) {
        self.velocity_integral.z = (GRAVITY - thrust_n / self.mass_kg).clamp(-4.0, 4.0);
    }

    /// Steps the commanded heading by `delta` rad at once, bypassing the slew. In position
    /// control the slew then brings it back to the mission's yaw; in attitude control the
    /// offset stays, as a new heading would.
    pub fn step_yaw_setpoint(&mut self, delta: f64) {
        if let Some(yaw) = self.yaw_setpoint.as_mut() {
            *yaw = wrap_pi(*yaw + delta);
        }
        self.attitude_yaw_offset = wrap_pi(self.attitude_yaw_offset + delta);
    }

    /// Computes the attitude target for `setpoint` from the estimated position, velocity and attitude.
    pub fn update(
        &mut self,
        setpoint: &Setpoint,
        position: &Vector3<f64>,
        velocity: &Vector3<f64>,
        attitude: &UnitQuaternion<f64>,
        dt: f64,
    ) -> AttitudeTarget {
        let g = &self.gains;
        match *setpoint {
            Setpoint::Position {
                position: p_sp,
                velocity: v_ff,
                acceleration: a_ff,
                yaw,
                yaw_rate,
            } => {
                let e = p_sp - position;
                let mut v_sp = Vector3::new(
                    e.x * g.position_p[0],
                    e.y * g.position_p[0],
                    e.z * g.position_p[1],
                ) + v_ff;
                let horizontal = v_sp.xy().norm();
                if horizontal > g.max_speed_m_s[0] {
                    let s = g.max_speed_m_s[0] / horizontal;
                    v_sp.x *= s;
                    v_sp.y *= s;
                }
                v_sp.z = v_sp.z.clamp(-g.max_speed_m_s[1], g.max_speed_m_s[1]);
                let accel = self.velocity_loop(&v_sp, velocity, &a_ff, dt);
                let (yaw, yaw_rate) = self.slew_yaw(yaw, yaw_rate, attitude, dt);
                let (attitude_sp, thrust) = self.thrust_to_attitude(&accel, yaw, attitude);
                AttitudeTarget {
                    attitude: attitude_sp,
                    thrust_n: thrust,
                    yaw_rate,
                }
            }
            Setpoint::Attitude { euler, down } => {
                let v_sp_z = ((down - position.z) * g.position_p[1])
                    .clamp(-g.max_speed_m_s[1], g.max_speed_m_s[1]);
                let v_sp = Vector3::new(velocity.x, velocity.y, v_sp_z);
                let accel = self.velocity_loop(&v_sp, velocity, &Vector3::zeros(), dt);
                let yaw = wrap_pi(euler.z + self.attitude_yaw_offset);
                let attitude_sp = UnitQuaternion::from_euler_angles(euler.x, euler.y, yaw);
                let body_z = attitude.transform_vector(&Vector3::z());
                let specific = Vector3::new(0.0, 0.0, accel.z - GRAVITY);
                let thrust = (-self.mass_kg * specific.z / body_z.z.max(0.5)).max(0.0);
                AttitudeTarget {
                    attitude: attitude_sp,
                    thrust_n: thrust,
                    yaw_rate: 0.0,
                }
            }
        }
    }

    /// Moves the yaw setpoint towards `yaw` no faster than the slew limit; returns the new
    /// setpoint and the yaw-rate feed-forward that goes with it. The first setpoint slews from
    /// the vehicle's own heading, as PX4 starts a flight task from the current yaw: starting
    /// from the mission's yaw stepped the setpoint by up to 180° at take-off, which saturated
    /// the allocation and raised most of the evaluation's false alarms in the first window.
    fn slew_yaw(
        &mut self,
        yaw: f64,
        yaw_rate: f64,
        attitude: &UnitQuaternion<f64>,
        dt: f64,
    ) -> (f64, f64) {
        let limit = self.gains.max_yaw_slew_deg_s.to_radians();
        let previous = self
            .yaw_setpoint
            .unwrap_or_else(|| attitude.euler_angles().2);
        let error = wrap_pi(yaw - previous);
        let step = error.clamp(-limit * dt, limit * dt);
        let next = wrap_pi(previous + step);
        self.yaw_setpoint = Some(next);
        let rate = if step.abs() < error.abs() {
            step / dt
        } else {
            yaw_rate.clamp(-limit, limit)
        };
        (next, rate)
    }

    fn velocity_loop(
        &mut self,
        v_sp: &Vector3<f64>,
        v: &Vector3<f64>,
        a_ff: &Vector3<f64>,
        dt: f64,
    ) -> Vector3<f64> {
        let g = &self.gains;
        let e = v_sp - v;
        let gain = |k: [f64; 2]| Vector3::new(k[0], k[0], k[1]);
        let de = self
            .last_velocity_error
            .map_or(Vector3::zeros(), |last| (e - last) / dt);
        self.last_velocity_error = Some(e);
        self.velocity_integral += gain(g.velocity_i).component_mul(&e) * dt;
        // Anti-windup: the integral may hold the hover thrust error and a few m/s² of wind.
        self.velocity_integral = self.velocity_integral.map(|v| v.clamp(-4.0, 4.0));
        let mut accel = gain(g.velocity_p).component_mul(&e)
            + self.velocity_integral
            + gain(g.velocity_d).component_mul(&de)
            + a_ff;
        // Keep collective thrust between 30 % and 180 % of hover (PX4's MPC_THR_MIN and
        // MPC_ACC_UP_MAX play this part): near-zero thrust has no meaningful direction and
        // would swing the attitude setpoint around.
        accel.z = accel.z.clamp(-0.8 * GRAVITY, 0.7 * GRAVITY);
        accel
    }

    /// Thrust vector → body-z direction + yaw → attitude quaternion (PX4 bodyzToAttitude),
    /// with the tilt limited, and the collective thrust projected on the current body z.
    fn thrust_to_attitude(
        &self,
        accel: &Vector3<f64>,
        yaw: f64,
        attitude: &UnitQuaternion<f64>,
    ) -> (UnitQuaternion<f64>, f64) {
        let specific = accel - Vector3::new(0.0, 0.0, GRAVITY);
        let mut body_z = -specific;
        if body_z.z <= 1e-3 {
            body_z.z = 1e-3;
        }
        let max_tilt = self.gains.max_tilt_deg.to_radians();
        let horizontal = body_z.xy().norm();
        if horizontal > body_z.z * max_tilt.tan() {
            let s = body_z.z * max_tilt.tan() / horizontal;
            body_z.x *= s;
            body_z.y *= s;
        }
        let thrust_vector = body_z * (self.mass_kg * specific.norm() / body_z.norm());
        let body_z = body_z.normalize();
        let attitude_sp = body_z_to_attitude(&body_z, yaw);
        let current_z = attitude.transform_vector(&Vector3::z());
        let thrust = thrust_vector.dot(&current_z).max(0.0);
        (attitude_sp, thrust)
    }
}

/// `angle` wrapped to (−π, π].
pub(crate) fn wrap_pi(angle: f64) -> f64 {
    let a = angle.rem_euclid(std::f64::consts::TAU);
    if a > std::f64::consts::PI {
        a - std::f64::consts::TAU
    } else {
        a
    }
}

/// Attitude with body z axis along `body_z` (NED, unit, pointing down) and heading `yaw`.
pub fn body_z_to_attitude(body_z: &Vector3<f64>, yaw: f64) -> UnitQuaternion<f64> {
    let y_c = Vector3::new(-yaw.sin(), yaw.cos(), 0.0);
    let mut x_b = y_c.cross(body_z);
    if x_b.norm() < 1e-6 {
        x_b = Vector3::x();
    }
    let x_b = x_b.normalize();
    let y_b = body_z.cross(&x_b);
    let m = Matrix3::from_columns(&[x_b, y_b, *body_z]);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

/// Attitude P on the quaternion error, PX4 style.
#[derive(Debug, Clone)]
pub struct AttitudeController {
    gains: Gains,
}

impl AttitudeController {
    /// Attitude controller with these gains.
    pub fn new(gains: Gains) -> Self {
        Self { gains }
    }

    /// Body-rate setpoint that turns `attitude` towards `target`.
    pub fn update(&self, attitude: &UnitQuaternion<f64>, target: &AttitudeTarget) -> Vector3<f64> {
        let g = &self.gains;
        let q = attitude;
        let qd = target.attitude;
        // Reduced attitude: tilt the current body z onto the desired one first.
        let e_z = q.transform_vector(&Vector3::z());
        let e_z_d = qd.transform_vector(&Vector3::z());
        let q_red = UnitQuaternion::rotation_between(&e_z, &e_z_d)
            .unwrap_or_else(UnitQuaternion::identity)
            * q;
        // Mix in only part of the remaining yaw error, so yaw never steals tilt authority.
        let yaw_weight = (g.attitude_p[2] / g.attitude_p[0].max(1e-6)).clamp(0.0, 1.0);
        let mut q_mix = q_red.inverse() * qd;
        if q_mix.w < 0.0 {
            q_mix = UnitQuaternion::new_unchecked(-q_mix.into_inner());
        }
        let w = q_mix.w.clamp(-1.0, 1.0);
        let z = q_mix.k.clamp(-1.0, 1.0);
        let mixed = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
            (yaw_weight * w.acos()).cos(),
            0.0,
            0.0,
            (yaw_weight * z.asin()).sin(),
        ));
        let qd_used = q_red * mixed;
        let mut qe = q.inverse() * qd_used;
        if qe.w < 0.0 {
            qe = UnitQuaternion::new_unchecked(-qe.into_inner());
        }
        let e = 2.0 * qe.imag();
        let mut rate = Vector3::new(
            e.x * g.attitude_p[0],
            e.y * g.attitude_p[1],
            e.z * g.attitude_p[2],
        );
        // Yaw-rate feed-forward, expressed in the body frame.
        rate += q.inverse_transform_vector(&Vector3::z()) * target.yaw_rate;
        for (axis, limit) in g.max_rate_deg_s.iter().enumerate() {
            let l = limit.to_radians();
            rate[axis] = rate[axis].clamp(-l, l);
        }
        rate
    }
}

/// How the rate PID takes its D term and its target: PX4 differentiates the measured rate
/// (no kick when the setpoint moves), ArduPilot the rate error through `FLTD`, with the
/// target through `FLTT` first.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RateStyle {
    /// D on the rate error (ArduPilot) rather than on the measured rate (PX4).
    pub d_on_error: bool,
    /// Cut-off of the D term's low-pass, Hz.
    pub d_filter_hz: f64,
    /// Cut-off of the rate target's low-pass, Hz (none: the target as it comes).
    pub target_filter_hz: Option<f64>,
}

impl RateStyle {
    /// PX4's: D on the measured rate through a ~30 Hz filter, no target filter.
    pub const PX4: RateStyle = RateStyle {
        d_on_error: false,
        d_filter_hz: 30.0,
        target_filter_hz: None,
    };
}

/// Rate PID with anti-windup; output is a torque demand in N·m.
#[derive(Debug, Clone)]
pub struct RateController {
    gains: Gains,
    style: RateStyle,
    inertia: Vector3<f64>,
    integral: Vector3<f64>,
    last_rate: Option<Vector3<f64>>,
    last_error: Option<Vector3<f64>>,
    filtered_acceleration: Vector3<f64>,
    filtered_target: Option<Vector3<f64>>,
}

/// The factor of a first-order low-pass at `hz` run every `dt`.
fn low_pass_alpha(hz: f64, dt: f64) -> f64 {
    dt / (dt + 1.0 / (2.0 * std::f64::consts::PI * hz.max(1e-3)))
}

/// Largest angular acceleration the rate integrator may command, rad/s². It must cover the
/// torque lost with a stopped outer rotor (about 8 rad/s² on the reference airframe) with margin.
const RATE_INTEGRAL_LIMIT: f64 = 20.0;

impl RateController {
    /// Controller that believes the vehicle's inertia is `inertia` (diagonal, kg·m²).
    pub fn new(gains: Gains, inertia: [f64; 3]) -> Self {
        Self {
            gains,
            style: RateStyle::PX4,
            inertia: Vector3::from(inertia),
            integral: Vector3::zeros(),
            last_rate: None,
            last_error: None,
            filtered_acceleration: Vector3::zeros(),
            filtered_target: None,
        }
    }

    /// The same controller run in `style`.
    pub fn with_style(mut self, style: RateStyle) -> Self {
        self.style = style;
        self
    }

    /// Starts the integrator holding `torque_n_m` (a flight that starts trimmed, see
    /// [`crate::trim`]), within its limit.
    pub fn preload_torque(&mut self, torque_n_m: &Vector3<f64>) {
        self.integral = torque_n_m
            .component_div(&self.inertia)
            .map(|a| a.clamp(-RATE_INTEGRAL_LIMIT, RATE_INTEGRAL_LIMIT));
    }

    /// Torque demand for `rate_sp` given the measured `rate`. `saturated` freezes integration
    /// in the direction that would wind up further (the allocator could not deliver last time).
    pub fn update(
        &mut self,
        rate_sp: &Vector3<f64>,
        rate: &Vector3<f64>,
        saturated: &[bool; 3],
        dt: f64,
    ) -> Vector3<f64> {
        let g = &self.gains;
        let style = self.style;
        let target = match style.target_filter_hz {
            Some(hz) => {
                let filtered = self.filtered_target.get_or_insert(*rate_sp);
                *filtered += (rate_sp - *filtered) * low_pass_alpha(hz, dt);
                *filtered
            }
            None => *rate_sp,
        };
        let e = target - rate;
        // The D term differentiates the measured rate (PX4: a moving setpoint gives no kick)
        // or the error (ArduPilot), low-passed either way; both enter as `−rate_d · D`.
        let raw_accel = if style.d_on_error {
            self.last_error
                .map_or(Vector3::zeros(), |last| (last - e) / dt)
        } else {
            self.last_rate
                .map_or(Vector3::zeros(), |last| (rate - last) / dt)
        };
        self.last_rate = Some(*rate);
        self.last_error = Some(e);
        let alpha = low_pass_alpha(style.d_filter_hz, dt);
        self.filtered_acceleration += (raw_accel - self.filtered_acceleration) * alpha;
        let mut accel = Vector3::zeros();
        for axis in 0..3 {
            let grow = g.rate_i[axis] * e[axis] * dt;
            let winding_up = saturated[axis] && grow.signum() == self.integral[axis].signum();
            if !winding_up {
                self.integral[axis] =
                    (self.integral[axis] + grow).clamp(-RATE_INTEGRAL_LIMIT, RATE_INTEGRAL_LIMIT);
            }
            accel[axis] = g.rate_p[axis] * e[axis] + self.integral[axis]
                - g.rate_d[axis] * self.filtered_acceleration[axis];
        }
        accel.component_mul(&self.inertia)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn heading_of(target: &AttitudeTarget) -> f64 {
        target.attitude.euler_angles().2
    }

    #[test]
    fn first_yaw_setpoint_slews_from_the_vehicle_heading_not_the_missions() {
        let gains = Gains::default();
        let limit = gains.max_yaw_slew_deg_s.to_radians();
        let mut controller = PositionController::new(gains, 5.0);
        let heading = 0.3;
        let attitude = UnitQuaternion::from_euler_angles(0.0, 0.0, heading);
        let setpoint = Setpoint::Position {
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            yaw: heading + 3.0,
            yaw_rate: 0.0,
        };
        let dt = 0.01;
        let zero = Vector3::zeros();
        let first = controller.update(&setpoint, &zero, &zero, &attitude, dt);
        assert!(
            (heading_of(&first) - (heading + limit * dt)).abs() < 1e-9,
            "first yaw setpoint {} should be one slew step from the heading {heading}",
            heading_of(&first)
        );
        assert!((first.yaw_rate - limit).abs() < 1e-9);
        let second = controller.update(&setpoint, &zero, &zero, &attitude, dt);
        assert!((heading_of(&second) - (heading + 2.0 * limit * dt)).abs() < 1e-9);
    }
}
