//! Drawing one flight's world from the scenario's randomization ranges.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::airframe::Airframe;
use crate::control::Gains;
use crate::control_ardupilot::ArduPilotParams;
use crate::dynamics::VehicleParams;
use crate::physics::{
    CoaxialPair, ControllerKind, DrawnAero, PhysicsFamily, coaxial_pairs, draw_aero,
    draw_controller,
};
use crate::scenario::Randomization;
use crate::sensors::SensorParams;
use crate::wind::{WindParams, draw_gusts};

/// Everything drawn for one flight, kept for the ground-truth channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DrawnWorld {
    /// The true vehicle.
    pub vehicle: VehicleParams,
    /// Controller gains.
    pub gains: Gains,
    /// Sensor parameters.
    pub sensors: SensorParams,
    /// Wind.
    pub wind: WindParams,
    /// Abrupt yaw-setpoint steps, in flight time order (drawn from a stream of their own, so
    /// turning them on leaves every other draw of a seed as it was).
    pub yaw_setpoint_steps: Vec<YawSetpointStep>,
    /// Which attitude controller flies.
    pub controller: ControllerKind,
    /// Its parameters, when it is ArduPilot's.
    pub ardupilot: Option<ArduPilotParams>,
}

/// One abrupt change of the commanded heading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct YawSetpointStep {
    /// Flight time, seconds.
    pub time_s: f64,
    /// Signed step, rad.
    pub delta_rad: f64,
}

/// Draws the yaw-setpoint steps of a flight of `duration_s`: Poisson arrivals at the scenario's
/// rate, each of a drawn size and random sign. None at all when the rate or size is zero.
pub fn draw_yaw_setpoint_steps(
    r: &Randomization,
    duration_s: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<YawSetpointStep> {
    let rate = r.yaw_setpoint_steps_per_minute.sample(rng) / 60.0;
    let mut steps = Vec::new();
    if rate <= 0.0 || r.yaw_setpoint_step_deg.nominal() <= 0.0 {
        return steps;
    }
    let mut time_s = 0.0;
    loop {
        time_s = next_arrival(rng, time_s, rate);
        if time_s >= duration_s {
            return steps;
        }
        let size = r.yaw_setpoint_step_deg.sample(rng).to_radians();
        let delta_rad = if rng.random_bool(0.5) { size } else { -size };
        steps.push(YawSetpointStep { time_s, delta_rad });
    }
}

/// The next arrival of a Poisson process of `rate` per second after `time_s`.
pub(crate) fn next_arrival(rng: &mut ChaCha8Rng, time_s: f64, rate: f64) -> f64 {
    let u: f64 = rng.random_range(1e-12..1.0);
    time_s + -u.ln() / rate
}

/// Draws vehicle, gains, sensors and wind for a flight of `duration_s`.
pub fn draw_world(
    airframe: &Airframe,
    r: &Randomization,
    duration_s: f64,
    rng: &mut ChaCha8Rng,
) -> DrawnWorld {
    let inertia = airframe.inertia_kg_m2;
    let c_scale = r.yaw_moment_ratio_scale.sample(rng);
    let spin_inertia_scale = r.spin_inertia_scale.sample(rng);
    let vehicle = VehicleParams {
        mass_kg: airframe.mass_kg * r.mass_scale.sample(rng),
        inertia_kg_m2: [
            inertia[0] * r.inertia_scale.sample(rng),
            inertia[1] * r.inertia_scale.sample(rng),
            inertia[2] * r.inertia_scale.sample(rng),
        ],
        drag_n_per_m_s: airframe.drag_n_per_m_s,
        thrust_coefficient: airframe
            .rotor
            .iter()
            .map(|rotor| rotor.thrust_coefficient * r.thrust_coefficient_scale.sample(rng))
            .collect(),
        yaw_moment_ratio_m: airframe
            .rotor
            .iter()
            .map(|rotor| rotor.yaw_moment_ratio_m * c_scale)
            .collect(),
        max_speed_rad_s: airframe
            .rotor
            .iter()
            .map(|rotor| rotor.max_speed_rad_s)
            .collect(),
        time_constant_s: airframe
            .rotor
            .iter()
            .map(|rotor| {
                r.motor_time_constant_s
                    .map_or(rotor.time_constant_s, |tau| tau.sample(rng))
            })
            .collect(),
        // Set by `draw_physics`, from a stream of its own.
        spin_down_time_constant_s: Vec::new(),
        spin_inertia_kg_m2: airframe
            .rotor
            .iter()
            .map(|rotor| rotor.spin_inertia_kg_m2 * spin_inertia_scale)
            .collect(),
        position_m: airframe
            .rotor
            .iter()
            .map(|rotor| rotor.position_m)
            .collect(),
        yaw_sign: airframe
            .rotor
            .iter()
            .map(|rotor| rotor.spin.yaw_sign())
            .collect(),
        coaxial: Vec::new(),
        aero: DrawnAero::none(),
    };
    let gains = Gains::default().scaled(|| r.gain_scale.sample(rng));
    let mut bias = || {
        let magnitude = r.gyro_bias_deg_s.sample(rng).to_radians();
        if rng.random_bool(0.5) {
            magnitude
        } else {
            -magnitude
        }
    };
    let gyro_bias_rad_s = [bias(), bias(), bias()];
    let sensors = SensorParams {
        attitude_noise_rad: r.attitude_noise_deg.sample(rng).to_radians(),
        attitude_noise_correlation_s: r.attitude_noise_correlation_s.sample(rng),
        gyro_noise_rad_s: r.gyro_noise_deg_s.sample(rng).to_radians(),
        gyro_bias_rad_s,
        attitude_rate_hz: r.attitude_rate_hz.sample(rng),
        setpoint_rate_hz: r.setpoint_rate_hz.sample(rng),
        timestamp_jitter_s: r.timestamp_jitter_s.sample(rng),
        drop_probability: r.drop_probability.sample(rng),
        // Drawn by the simulation from a stream of its own (see `Simulation::new`).
        setpoint_stamped_at_send: false,
        command_thrust_expo: 1.0,
        command_pwm_quantized: false,
    };
    let speed = r.wind_mean_m_s.sample(rng);
    let heading: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    let turbulence_sigma_m_s = r.turbulence_sigma_m_s.sample(rng);
    let per_minute = r.gusts_per_minute.sample(rng);
    let peak = r.gust_peak_m_s.sample(rng);
    let (gust_times_s, gust_peaks_m_s, gust_durations_s) =
        draw_gusts(rng, duration_s, per_minute, peak);
    let wind = WindParams {
        mean_m_s: [speed * heading.cos(), speed * heading.sin(), 0.0],
        turbulence_sigma_m_s,
        gust_times_s,
        gust_peaks_m_s,
        gust_durations_s,
    };
    DrawnWorld {
        vehicle,
        gains,
        sensors,
        wind,
        yaw_setpoint_steps: Vec::new(),
        controller: ControllerKind::Px4,
        ardupilot: None,
    }
}

/// Draws the structure of a flight's physics from `family` into `world` (see
/// [`crate::physics`]): spin inertia (none at all on a share of flights), spin-down lag,
/// reaction torque per rotor, the coaxial wake, the centre of gravity, aerodynamics and the
/// controller. `rng` is a stream of its own, so every other draw of the seed stays as it was;
/// the nominal family draws nothing and changes nothing.
pub fn draw_physics(
    airframe: &Airframe,
    family: &PhysicsFamily,
    world: &mut DrawnWorld,
    rng: &mut ChaCha8Rng,
) {
    let v = &mut world.vehicle;
    v.spin_down_time_constant_s = v.time_constant_s.clone();
    if *family == PhysicsFamily::nominal() {
        return;
    }
    if family.zero_spin_inertia_probability > 0.0
        && rng.random_bool(family.zero_spin_inertia_probability)
    {
        v.spin_inertia_kg_m2.fill(0.0);
    }
    for (down, up) in v
        .spin_down_time_constant_s
        .iter_mut()
        .zip(&v.time_constant_s)
    {
        *down = up * family.spin_down_time_constant_ratio.sample(rng);
    }
    for c in &mut v.yaw_moment_ratio_m {
        *c *= family.yaw_moment_ratio_spread.sample(rng);
    }
    for (top, bottom) in coaxial_pairs(airframe) {
        let file_ratio =
            airframe.rotor[bottom].thrust_coefficient / airframe.rotor[top].thrust_coefficient;
        let efficiency = match family.coaxial_efficiency {
            Some(range) => {
                let drawn = range.sample(rng);
                v.thrust_coefficient[bottom] *= drawn / file_ratio;
                drawn
            }
            None => file_ratio,
        };
        v.coaxial.push(CoaxialPair {
            top,
            bottom,
            efficiency,
            recovery: family.coaxial_recovery.sample(rng),
        });
    }
    let aero = draw_aero(family, rng);
    for p in &mut v.position_m {
        for (axis, offset) in aero.cg_offset_m.iter().enumerate() {
            p[axis] -= offset;
        }
    }
    v.aero = aero;
    world.controller = draw_controller(family, rng);
    if world.controller == ControllerKind::ArduPilot {
        world.ardupilot = Some(ArduPilotParams::draw(rng));
    }
}
