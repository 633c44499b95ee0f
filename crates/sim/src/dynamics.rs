//! The 6-DOF rigid body and its motors (eq. 1 of the paper).
//!
//! State: NED position and velocity, body→NED attitude quaternion, body rates, rotor speeds.
//! A driven rotor's speed follows a first-order lag (spin-up and spin-down time constants of
//! their own), a braked one the brake's lag, a coasting one its own drag
//! (`J_r·ω̇ = −k_q·ω²`), each integrated exactly per step; they are then held for the step
//! while RK4 integrates the rigid body (forces from the rotors are constant over one
//! millisecond, body drag is re-evaluated at each RK4 stage because it depends on velocity).
//!
//! The body feels a rotor's thrust along body −z at its hub (the hub positions are relative
//! to the true centre of gravity), the reaction of the torque its motor applies (drag plus
//! what changed the rotor's speed; none while it coasts), rotor drag at the hub, ground
//! effect near the ground, and the coaxial wake: a bottom rotor gets part of its wake loss
//! back as its top rotor's thrust goes away (see [`crate::physics`]).

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde::Serialize;

use crate::GRAVITY;
use crate::physics::{CoaxialPair, DrawnAero};

/// How a rotor is driven at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum RotorDrive {
    /// The motor drives the rotor towards its command through the motor lag.
    Driven,
    /// The ESC brakes the rotor to zero with its own time constant.
    Braking {
        /// Brake time constant, s.
        time_constant_s: f64,
    },
    /// No motor torque: the rotor coasts down on its drag, the body feels no reaction.
    Coasting,
}

/// Physical parameters of one flight's vehicle (the airframe after randomization).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VehicleParams {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Principal inertia, kg·m².
    pub inertia_kg_m2: [f64; 3],
    /// Linear drag per body axis, N/(m/s).
    pub drag_n_per_m_s: [f64; 3],
    /// Per rotor: thrust coefficient.
    pub thrust_coefficient: Vec<f64>,
    /// Per rotor: yaw-moment ratio, m.
    pub yaw_moment_ratio_m: Vec<f64>,
    /// Per rotor: maximum speed, rad/s.
    pub max_speed_rad_s: Vec<f64>,
    /// Per rotor: motor time constant spinning up, s.
    pub time_constant_s: Vec<f64>,
    /// Per rotor: motor time constant spinning down, s.
    pub spin_down_time_constant_s: Vec<f64>,
    /// Per rotor: spin-axis inertia of propeller and bell, kg·m².
    pub spin_inertia_kg_m2: Vec<f64>,
    /// Per rotor: hub position, body FRD, m.
    pub position_m: Vec<[f64; 3]>,
    /// Per rotor: reaction-torque sign (+1 CCW from above).
    pub yaw_sign: Vec<f64>,
    /// Coaxial pairs and their wake.
    pub coaxial: Vec<CoaxialPair>,
    /// Rotor drag, centre of gravity, supply and ground effect.
    pub aero: DrawnAero,
}

/// Rigid-body state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Position, NED, m.
    pub position: Vector3<f64>,
    /// Velocity, NED, m/s.
    pub velocity: Vector3<f64>,
    /// Attitude, body FRD → NED.
    pub attitude: UnitQuaternion<f64>,
    /// Body rates p, q, r, rad/s.
    pub rates: Vector3<f64>,
}

impl BodyState {
    /// At rest at `position` with heading `yaw`.
    pub fn at_rest(position: Vector3<f64>, yaw: f64) -> Self {
        Self {
            position,
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            rates: Vector3::zeros(),
        }
    }
}

/// Body-frame force and torque from the rotors, held over one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorWrench {
    /// Force, body FRD, N.
    pub force: Vector3<f64>,
    /// Torque, body FRD, N·m.
    pub torque: Vector3<f64>,
}

/// The vehicle's physics: body, motors and the constant parameters they need.
#[derive(Debug, Clone)]
pub struct Dynamics {
    params: VehicleParams,
    inertia: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
    /// Current rotor speeds, rad/s.
    pub rotor_speed: Vec<f64>,
    /// Rotor angular accelerations over the last motor update, rad/s².
    rotor_acceleration: Vec<f64>,
    /// Whether each rotor's motor applies torque (false while coasting).
    driven: Vec<bool>,
    /// Per-rotor thrust factor of the coaxial wake, refreshed by each motor update.
    wake_factor: Vec<f64>,
    /// Current body state.
    pub body: BodyState,
}

#[derive(Clone, Copy)]
struct Derivative {
    velocity: Vector3<f64>,
    acceleration: Vector3<f64>,
    attitude_rate: Quaternion<f64>,
    angular_acceleration: Vector3<f64>,
}

impl Dynamics {
    /// A vehicle at `body` with rotors spinning at `rotor_speed`.
    pub fn new(params: VehicleParams, body: BodyState, rotor_speed: Vec<f64>) -> Self {
        let inertia = Matrix3::from_diagonal(&Vector3::from(params.inertia_kg_m2));
        let inertia_inv = Matrix3::from_diagonal(&inertia.diagonal().map(|j| 1.0 / j));
        let n = rotor_speed.len();
        let mut dynamics = Self {
            params,
            inertia,
            inertia_inv,
            rotor_speed,
            rotor_acceleration: vec![0.0; n],
            driven: vec![true; n],
            wake_factor: vec![1.0; n],
            body,
        };
        dynamics.update_wake(&vec![1.0; n]);
        dynamics
    }

    /// The vehicle parameters.
    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// Advances each motor towards its command (0..1 of max speed, times `supply`: the share
    /// of full speed the battery can give now) through its lag, or as `drives` says;
    /// `effectiveness` is each rotor's thrust factor (a coasting rotor's drag goes with it).
    pub fn update_motors(
        &mut self,
        commands: &[f64],
        drives: &[RotorDrive],
        effectiveness: &[f64],
        supply: f64,
        dt: f64,
    ) {
        let p = &self.params;
        for i in 0..self.rotor_speed.len() {
            let speed = self.rotor_speed[i];
            let drive = drives.get(i).copied().unwrap_or(RotorDrive::Driven);
            let next = match drive {
                RotorDrive::Driven => {
                    let target = commands.get(i).copied().unwrap_or(0.0).clamp(0.0, 1.0)
                        * p.max_speed_rad_s[i]
                        * supply;
                    let tau = if target < speed {
                        p.spin_down_time_constant_s[i]
                    } else {
                        p.time_constant_s[i]
                    };
                    speed + (1.0 - (-dt / tau).exp()) * (target - speed)
                }
                RotorDrive::Braking { time_constant_s } => {
                    speed * (-dt / time_constant_s.max(1e-4)).exp()
                }
                RotorDrive::Coasting => {
                    let j = p.spin_inertia_kg_m2[i];
                    let e = effectiveness.get(i).copied().unwrap_or(1.0);
                    let k_q = e * p.yaw_moment_ratio_m[i] * p.thrust_coefficient[i];
                    if j <= 0.0 {
                        // A massless rotor has nothing to keep it turning.
                        0.0
                    } else {
                        // Exact solution of J·ω̇ = −k_q·ω² over the step.
                        speed / (1.0 + k_q * speed * dt / j)
                    }
                }
            };
            self.rotor_acceleration[i] = (next - speed) / dt;
            self.rotor_speed[i] = next;
            self.driven[i] = drive != RotorDrive::Coasting;
        }
        self.update_wake(effectiveness);
    }

    /// Refreshes each bottom rotor's wake factor from its top rotor's thrust (its speed
    /// squared times its effectiveness, against the bottom rotor's speed squared: in a hover
    /// both turn alike and the factor is 1).
    fn update_wake(&mut self, effectiveness: &[f64]) {
        for pair in &self.params.coaxial {
            let e_top = effectiveness.get(pair.top).copied().unwrap_or(1.0).max(0.0);
            let top = self.rotor_speed[pair.top] * e_top.sqrt();
            self.wake_factor[pair.bottom] = pair.bottom_factor(top, self.rotor_speed[pair.bottom]);
        }
    }

    /// Force and torque the rotors make at their current speeds; `effectiveness[i]` scales
    /// rotor `i` (1 healthy, 0.3 a damaged propeller). The yaw torque is the reaction to what
    /// each motor applies: aerodynamic drag (`c·T`) plus the torque that changed its rotor's
    /// speed (`J_r·ω̇`), none for a coasting rotor. `wind` (NED, m/s) sets the air-relative
    /// velocity the rotor drag acts against.
    pub fn rotor_wrench(&self, effectiveness: &[f64], wind: &Vector3<f64>) -> RotorWrench {
        let p = &self.params;
        let aero = &p.aero;
        let ground = aero.ground_factor(-self.body.position.z);
        let air = self
            .body
            .attitude
            .inverse_transform_vector(&(self.body.velocity - wind));
        let drag_per_thrust = aero.rotor_drag_per_s / GRAVITY;
        let mut force = Vector3::zeros();
        let mut torque = Vector3::zeros();
        for (i, &w) in self.rotor_speed.iter().enumerate() {
            let e = effectiveness.get(i).copied().unwrap_or(1.0) * self.wake_factor[i];
            let thrust = e * ground * p.thrust_coefficient[i] * w * w;
            let hub = Vector3::from(p.position_m[i]);
            let mut f = Vector3::new(0.0, 0.0, -thrust);
            if drag_per_thrust > 0.0 {
                f.x -= drag_per_thrust * thrust * air.x;
                f.y -= drag_per_thrust * thrust * air.y;
            }
            force += f;
            torque += hub.cross(&f);
            if self.driven[i] {
                let spin_up = p.spin_inertia_kg_m2[i] * self.rotor_acceleration[i];
                torque.z += p.yaw_sign[i] * (p.yaw_moment_ratio_m[i] * thrust + spin_up);
            }
        }
        RotorWrench { force, torque }
    }

    /// One RK4 step of the rigid body under `wrench`, with air-relative drag in `wind` (NED, m/s).
    pub fn integrate(&mut self, wrench: &RotorWrench, wind: &Vector3<f64>, dt: f64) {
        let s0 = self.body;
        let k1 = self.derivative(&s0, wrench, wind);
        let k2 = self.derivative(&advance(&s0, &k1, 0.5 * dt), wrench, wind);
        let k3 = self.derivative(&advance(&s0, &k2, 0.5 * dt), wrench, wind);
        let k4 = self.derivative(&advance(&s0, &k3, dt), wrench, wind);
        let sixth = dt / 6.0;
        let q = s0.attitude.into_inner()
            + (k1.attitude_rate
                + k2.attitude_rate * 2.0
                + k3.attitude_rate * 2.0
                + k4.attitude_rate)
                * sixth;
        self.body = BodyState {
            position: s0.position
                + (k1.velocity + 2.0 * k2.velocity + 2.0 * k3.velocity + k4.velocity) * sixth,
            velocity: s0.velocity
                + (k1.acceleration
                    + 2.0 * k2.acceleration
                    + 2.0 * k3.acceleration
                    + k4.acceleration)
                    * sixth,
            attitude: UnitQuaternion::new_normalize(q),
            rates: s0.rates
                + (k1.angular_acceleration
                    + 2.0 * k2.angular_acceleration
                    + 2.0 * k3.angular_acceleration
                    + k4.angular_acceleration)
                    * sixth,
        };
    }

    fn derivative(&self, s: &BodyState, wrench: &RotorWrench, wind: &Vector3<f64>) -> Derivative {
        let p = &self.params;
        let air_body = s.attitude.inverse_transform_vector(&(s.velocity - wind));
        let drag_body = -Vector3::from(p.drag_n_per_m_s).component_mul(&air_body);
        let force_ned = s.attitude.transform_vector(&(wrench.force + drag_body));
        let acceleration = force_ned / p.mass_kg + Vector3::new(0.0, 0.0, GRAVITY);
        let w = s.rates;
        let angular_acceleration =
            self.inertia_inv * (wrench.torque - w.cross(&(self.inertia * w)));
        let attitude_rate = s.attitude.into_inner() * Quaternion::new(0.0, w.x, w.y, w.z) * 0.5;
        Derivative {
            velocity: s.velocity,
            acceleration,
            attitude_rate,
            angular_acceleration,
        }
    }
}

fn advance(s: &BodyState, d: &Derivative, h: f64) -> BodyState {
    BodyState {
        position: s.position + d.velocity * h,
        velocity: s.velocity + d.acceleration * h,
        // Stages use the un-normalized sum; normalizing here keeps the rotation valid.
        attitude: UnitQuaternion::new_normalize(s.attitude.into_inner() + d.attitude_rate * h),
        rates: s.rates + d.angular_acceleration * h,
    }
}
