//! A scenario's manoeuvre with every range drawn: the setpoint generator for one flight.

use nalgebra::Vector3;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::control::{Setpoint, wrap_pi};
use crate::scenario::{Scenario, Trajectory, YawMode};

/// Acceleration used to ramp path speed up from rest, m/s².
const RAMP_ACCEL_M_S2: f64 = 1.5;

/// One attitude step of the direct attitude mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AttitudeStep {
    /// Start, flight seconds.
    pub start_s: f64,
    /// End, flight seconds.
    pub end_s: f64,
    /// Roll setpoint during the step, rad.
    pub roll: f64,
    /// Pitch setpoint during the step, rad.
    pub pitch: f64,
    /// Heading change during the step, rad.
    pub yaw: f64,
}

/// The manoeuvre of one flight, every range drawn.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Mission {
    /// Hold the start position, rotating at `yaw_rate` rad/s.
    Hold {
        /// Yaw rate, rad/s.
        yaw_rate: f64,
    },
    /// Polyline through absolute NED points at `speed` m/s.
    Waypoints {
        /// Absolute NED points, start first.
        points: Vec<[f64; 3]>,
        /// Path speed, m/s.
        speed: f64,
        /// Face the direction of travel.
        tangent_yaw: bool,
    },
    /// Circle of `radius` m around `centre` at `speed` m/s.
    Orbit {
        /// Centre, NED.
        centre: [f64; 3],
        /// Radius, m.
        radius: f64,
        /// Speed, m/s.
        speed: f64,
        /// Face the direction of travel.
        tangent_yaw: bool,
    },
    /// Lemniscate of Gerono through the start.
    FigureEight {
        /// Half-length, m.
        half_length: f64,
        /// Period, s.
        period: f64,
    },
    /// Attitude steps with altitude hold.
    AttitudeSteps {
        /// The steps in time order.
        steps: Vec<AttitudeStep>,
        /// Each change of setpoint is a linear ramp of this length, seconds (0: a step).
        ramp_s: f64,
        /// The setpoint is sampled and held every this many seconds (0: continuous), as an
        /// offboard stream of attitude targets arrives.
        hold_period_s: f64,
    },
}

/// A drawn mission plus where and how it starts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MissionPlan {
    /// Start position, NED, m.
    pub start: [f64; 3],
    /// Start heading, rad.
    pub start_yaw: f64,
    /// Flight length, s.
    pub duration_s: f64,
    /// The manoeuvre.
    pub mission: Mission,
    /// Width of the moving average the path setpoint passes through, seconds (0 = none): the
    /// trajectory generator's jerk limit. Speed ramps and rest-to-rest segments change the
    /// acceleration in steps; averaging over `τ` turns each step of `Δa` into a ramp of `τ`
    /// (jerk `Δa/τ`), as PX4's and ArduPilot's jerk-limited trajectories do.
    pub smoothing_s: f64,
}

impl MissionPlan {
    /// Draws every range of `scenario`.
    pub fn draw(scenario: &Scenario, rng: &mut ChaCha8Rng) -> Self {
        let duration_s = scenario.duration_s.sample(rng);
        let altitude = scenario.altitude_m.sample(rng);
        let start_yaw = scenario.start_yaw_deg.sample(rng).to_radians();
        let start = [0.0, 0.0, -altitude];
        let mission = match &scenario.trajectory {
            Trajectory::Hold { yaw_rate_deg_s } => Mission::Hold {
                yaw_rate: yaw_rate_deg_s.sample(rng).to_radians(),
            },
            Trajectory::Waypoints {
                points_m,
                speed_m_s,
                yaw,
            } => {
                let mut points = vec![start];
                points.extend(
                    points_m
                        .iter()
                        .map(|p| [start[0] + p[0], start[1] + p[1], start[2] + p[2]]),
                );
                Mission::Waypoints {
                    points,
                    speed: speed_m_s.sample(rng),
                    tangent_yaw: *yaw == YawMode::Tangent,
                }
            }
            Trajectory::Orbit {
                radius_m,
                speed_m_s,
                yaw,
            } => {
                let radius = radius_m.sample(rng);
                Mission::Orbit {
                    centre: [start[0] - radius, start[1], start[2]],
                    radius,
                    speed: speed_m_s.sample(rng),
                    tangent_yaw: *yaw == YawMode::Tangent,
                }
            }
            Trajectory::FigureEight {
                half_length_m,
                period_s,
            } => Mission::FigureEight {
                half_length: half_length_m.sample(rng),
                period: period_s.sample(rng),
            },
            Trajectory::AttitudeSteps {
                amplitude_deg,
                hold_s,
                rest_s,
                ramp_s,
                yaw_deg,
                hold_hz,
            } => {
                let ramp_s = ramp_s.sample(rng);
                // Drawn only when asked for, so the other scenarios' flights stay as they were.
                let hold_period_s = hold_hz.map_or(0.0, |hz| 1.0 / hz.sample(rng));
                let with_yaw = yaw_deg.bounds() != (0.0, 0.0);
                let mut steps = Vec::new();
                let mut t = 2.0 + rest_s.sample(rng);
                while t < duration_s {
                    let amplitude = amplitude_deg.sample(rng).to_radians();
                    let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                    let (roll, pitch) = match rng.random_range(0..3) {
                        0 => (sign * amplitude, 0.0),
                        1 => (0.0, sign * amplitude),
                        _ => {
                            let other = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                            (sign * amplitude * 0.7, other * amplitude * 0.7)
                        }
                    };
                    let yaw = if with_yaw {
                        let size = yaw_deg.sample(rng).to_radians();
                        if rng.random_bool(0.5) { size } else { -size }
                    } else {
                        0.0
                    };
                    let hold = hold_s.sample(rng);
                    // A step is followed by its mirror image so the vehicle does not run away.
                    steps.push(AttitudeStep {
                        start_s: t,
                        end_s: t + hold,
                        roll,
                        pitch,
                        yaw,
                    });
                    steps.push(AttitudeStep {
                        start_s: t + hold,
                        end_s: t + 2.0 * hold,
                        roll: -roll,
                        pitch: -pitch,
                        yaw: -yaw,
                    });
                    t += 2.0 * hold + rest_s.sample(rng);
                }
                Mission::AttitudeSteps {
                    steps,
                    ramp_s,
                    hold_period_s,
                }
            }
        };
        Self {
            start,
            start_yaw,
            duration_s,
            mission,
            smoothing_s: 0.0,
        }
    }

    /// The setpoint at flight time `t`: the path's, through the moving average of
    /// [`smoothing_s`](Self::smoothing_s). Before take-off (t < 0) the vehicle is at rest.
    pub fn setpoint(&self, t: f64) -> Setpoint {
        let tau = self.smoothing_s;
        let raw = self.path_setpoint(t);
        let Setpoint::Position { yaw, yaw_rate, .. } = raw else {
            return raw;
        };
        if tau <= 0.0 {
            return raw;
        }
        let path = |s: f64| match self.path_setpoint(s.max(0.0)) {
            Setpoint::Position {
                position, velocity, ..
            } => (position, velocity),
            Setpoint::Attitude { .. } => (Vector3::from(self.start), Vector3::zeros()),
        };
        // Mean position over [t - τ, t] by Simpson's rule; velocity and acceleration are the
        // exact derivatives of the moving average.
        const INTERVALS: usize = 8;
        let h = tau / INTERVALS as f64;
        let mut sum = Vector3::zeros();
        for i in 0..=INTERVALS {
            let weight = match i {
                0 | INTERVALS => 1.0,
                i if i % 2 == 1 => 4.0,
                _ => 2.0,
            };
            sum += path(t - tau + i as f64 * h).0 * weight;
        }
        let (p_now, v_now) = path(t);
        let (p_then, v_then) = path(t - tau);
        Setpoint::Position {
            position: sum * (h / 3.0) / tau,
            velocity: (p_now - p_then) / tau,
            acceleration: (v_now - v_then) / tau,
            yaw,
            yaw_rate,
        }
    }

    /// The path's own setpoint at flight time `t`, before any smoothing.
    fn path_setpoint(&self, t: f64) -> Setpoint {
        let start = Vector3::from(self.start);
        let hold = |position: Vector3<f64>, yaw: f64, yaw_rate: f64| Setpoint::Position {
            position,
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            yaw,
            yaw_rate,
        };
        match &self.mission {
            Mission::Hold { yaw_rate } => {
                hold(start, wrap_pi(self.start_yaw + yaw_rate * t), *yaw_rate)
            }
            Mission::Waypoints {
                points,
                speed,
                tangent_yaw,
            } => {
                let (position, direction, along_speed) = along_polyline(points, *speed, t);
                let velocity = direction * along_speed;
                let yaw = if *tangent_yaw && direction.xy().norm() > 0.1 {
                    direction.y.atan2(direction.x)
                } else {
                    self.start_yaw
                };
                Setpoint::Position {
                    position,
                    velocity,
                    acceleration: Vector3::zeros(),
                    yaw,
                    yaw_rate: 0.0,
                }
            }
            Mission::Orbit {
                centre,
                radius,
                speed,
                tangent_yaw,
            } => {
                let phase = ramped_distance(*speed, t) / radius;
                let omega = ramped_speed(*speed, t) / radius;
                let (s, c) = phase.sin_cos();
                let centre = Vector3::from(*centre);
                let position = centre + Vector3::new(radius * c, radius * s, 0.0);
                let velocity = Vector3::new(-s, c, 0.0) * (radius * omega);
                let acceleration = -Vector3::new(c, s, 0.0) * (radius * omega * omega);
                let yaw = if *tangent_yaw {
                    wrap_pi(phase + std::f64::consts::FRAC_PI_2)
                } else {
                    self.start_yaw
                };
                let yaw_rate = if *tangent_yaw { omega } else { 0.0 };
                Setpoint::Position {
                    position,
                    velocity,
                    acceleration,
                    yaw,
                    yaw_rate,
                }
            }
            Mission::FigureEight {
                half_length,
                period,
            } => {
                let nominal_omega = std::f64::consts::TAU / period;
                let peak_speed = half_length * nominal_omega;
                let phase = ramped_distance(peak_speed, t) / half_length;
                let omega = ramped_speed(peak_speed, t) / half_length;
                let a = *half_length;
                let position =
                    start + Vector3::new(a * phase.sin(), 0.5 * a * (2.0 * phase).sin(), 0.0);
                let velocity = Vector3::new(
                    a * omega * phase.cos(),
                    a * omega * (2.0 * phase).cos(),
                    0.0,
                );
                let acceleration = Vector3::new(
                    -a * omega * omega * phase.sin(),
                    -2.0 * a * omega * omega * (2.0 * phase).sin(),
                    0.0,
                );
                Setpoint::Position {
                    position,
                    velocity,
                    acceleration,
                    yaw: self.start_yaw,
                    yaw_rate: 0.0,
                }
            }
            Mission::AttitudeSteps {
                steps,
                ramp_s,
                hold_period_s,
            } => {
                let held = if *hold_period_s > 0.0 {
                    (t / hold_period_s).floor() * hold_period_s
                } else {
                    t
                };
                let [roll, pitch, yaw] = ramped_steps(steps, *ramp_s, held);
                Setpoint::Attitude {
                    euler: Vector3::new(roll, pitch, wrap_pi(self.start_yaw + yaw)),
                    down: self.start[2],
                }
            }
        }
    }
}

/// Speed along a path that accelerates from rest at `RAMP_ACCEL_M_S2` to `speed`.
fn ramped_speed(speed: f64, t: f64) -> f64 {
    (RAMP_ACCEL_M_S2 * t).min(speed)
}

/// Distance covered by `ramped_speed` after `t` seconds.
fn ramped_distance(speed: f64, t: f64) -> f64 {
    let t_ramp = speed / RAMP_ACCEL_M_S2;
    if t <= t_ramp {
        0.5 * RAMP_ACCEL_M_S2 * t * t
    } else {
        0.5 * speed * t_ramp + speed * (t - t_ramp)
    }
}

/// Where the setpoint is on a polyline flown segment by segment, each from rest to rest with a
/// trapezoidal speed profile (as a mission stops at sharp waypoints): position, unit direction
/// of the current segment and speed along it. After the last point: hold there.
fn along_polyline(
    points: &[[f64; 3]],
    speed: f64,
    mut t: f64,
) -> (Vector3<f64>, Vector3<f64>, f64) {
    let a = RAMP_ACCEL_M_S2;
    for w in points.windows(2) {
        let (start, end) = (Vector3::from(w[0]), Vector3::from(w[1]));
        let length = (end - start).norm();
        if length <= 1e-9 {
            continue;
        }
        let direction = (end - start) / length;
        // Cruise speed reachable on this segment, time to accelerate, and the whole duration.
        let cruise = speed.min((a * length).sqrt());
        let t_acc = cruise / a;
        let d_acc = 0.5 * a * t_acc * t_acc;
        let t_total = 2.0 * t_acc + (length - 2.0 * d_acc) / cruise;
        if t < t_total {
            let (s, v) = if t < t_acc {
                (0.5 * a * t * t, a * t)
            } else if t < t_total - t_acc {
                (d_acc + cruise * (t - t_acc), cruise)
            } else {
                let left = t_total - t;
                (length - 0.5 * a * left * left, a * left)
            };
            return (start + direction * s, direction, v);
        }
        t -= t_total;
    }
    let last = points
        .last()
        .map_or(Vector3::zeros(), |p| Vector3::from(*p));
    (last, Vector3::zeros(), 0.0)
}

/// Roll, pitch and heading change of piecewise-constant steps seen through a moving average
/// of `ramp_s`: every change of level becomes a linear ramp of that length.
fn ramped_steps(steps: &[AttitudeStep], ramp_s: f64, t: f64) -> [f64; 3] {
    let level = |t: f64| {
        steps
            .iter()
            .find(|s| (s.start_s..s.end_s).contains(&t))
            .map_or([0.0; 3], |s| [s.roll, s.pitch, s.yaw])
    };
    if ramp_s <= 0.0 {
        return level(t);
    }
    let (from, to) = (t - ramp_s, t);
    // Integrate the piecewise-constant level over [from, to] exactly, edge to edge.
    let mut edges = vec![from, to];
    edges.extend(
        steps
            .iter()
            .flat_map(|s| [s.start_s, s.end_s])
            .filter(|&e| e > from && e < to),
    );
    edges.sort_by(f64::total_cmp);
    let mut mean = [0.0; 3];
    for w in edges.windows(2) {
        let l = level(0.5 * (w[0] + w[1]));
        for (m, v) in mean.iter_mut().zip(l) {
            *m += v * (w[1] - w[0]);
        }
    }
    mean.map(|m| m / ramp_s)
}
