//! One simulated flight: physics, control, sensors, faults and publication tied together.
//!
//! The loop runs at the physics rate (1 kHz by default). Every `control_divider` steps the
//! estimator and the rate/attitude loops run and anything due is published; every
//! `position_divider` steps the position loop runs. Published samples queue in an outbox the
//! caller drains, so the same simulation serves a log writer, the dataset generator and a live
//! MAVLink front end. Randomness comes from one seed split into independent streams, so a seed
//! reproduces a flight bit for bit.
//!
//! A flight starts in trimmed hover, integrators included ([`crate::trim`]). Each sample is
//! stamped with the time its value was computed, as a uORB message is: the attitude when the
//! estimator ran, the attitude setpoint when the position loop did (the publication schedule
//! only decides which values go out), so a held setpoint never reads as a rate sawtooth.

use nalgebra::{UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::airframe::Airframe;
use crate::allocation::Allocator;
use crate::control::{AttitudeController, AttitudeTarget, PositionController, RateController};
use crate::control_ardupilot::ArduPilotAttitude;
use crate::dynamics::{BodyState, Dynamics, RotorDrive};
use crate::effectiveness::Effectiveness;
use crate::faults::{Fault, FaultKind, PartialFailureFamily};
use crate::mission::MissionPlan;
use crate::physics::PhysicsFamily;
use crate::px4_mix::Px4Mix;
use crate::randomize::{DrawnWorld, draw_physics, draw_world, draw_yaw_setpoint_steps};
use crate::scenario::Scenario;
use crate::sensors::{Schedule, Sensors};
use crate::trim::trim_hover;
use crate::wind::Wind;
use crate::{GRAVITY, SimError};

/// Loop rates and fault management.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimOptions {
    /// Physics rate, Hz.
    pub physics_rate_hz: f64,
    /// Control loops run every this many physics steps.
    pub control_divider: u32,
    /// Position loop runs every this many physics steps.
    pub position_divider: u32,
    /// If set, the fault manager is told about each stopped motor this long after it stops
    /// (an oracle standing in for a detector), and reallocates on `B_f`.
    pub oracle_reallocation_delay_s: Option<f64>,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            physics_rate_hz: 1000.0,
            control_divider: 2,
            position_divider: 10,
            oracle_reallocation_delay_s: None,
        }
    }
}

/// Estimated attitude and gyro rates as published (PX4 `VehicleAttitude` + `VehicleAngularVelocity`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AttitudeSample {
    /// Vehicle clock, µs since boot.
    pub timestamp_us: u64,
    /// Estimated attitude, [w, x, y, z], body FRD → NED.
    pub q: [f64; 4],
    /// Gyro body rates, rad/s.
    pub rates: [f64; 3],
}

/// Attitude and rate setpoints as published (PX4 `VehicleAttitudeSetpoint` + `VehicleRatesSetpoint`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SetpointSample {
    /// Vehicle clock, µs since boot.
    pub timestamp_us: u64,
    /// Attitude setpoint, [w, x, y, z].
    pub q_d: [f64; 4],
    /// Body-rate setpoint, rad/s.
    pub rates: [f64; 3],
    /// Normalized thrust setpoint in body FRD (z negative up).
    pub thrust_body: [f64; 3],
}

impl SetpointSample {
    /// Collective thrust setpoint, 0..1 of full thrust: the magnitude of `thrust_body`.
    pub fn collective_thrust(&self) -> f64 {
        self.thrust_body.iter().map(|t| t * t).sum::<f64>().sqrt()
    }
}

/// Motor commands as published (PX4 `ActuatorMotors`/`ActuatorOutputs`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MotorSample {
    /// Vehicle clock, µs since boot.
    pub timestamp_us: u64,
    /// Commands in [0, 1], one per rotor.
    pub commands: Vec<f64>,
    /// The rate controller's torque demand of the cycle as PX4's normalised
    /// `vehicle_torque_setpoint` (roll, pitch, yaw; see [`crate::px4_mix`]).
    pub torque_setpoint: [f64; 3],
    /// The collective thrust demand as PX4's normalised `vehicle_thrust_setpoint` (z up
    /// negative).
    pub thrust_setpoint: [f64; 3],
}

/// Something the simulation published.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Published {
    /// An attitude estimate with gyro rates.
    Attitude(AttitudeSample),
    /// An attitude setpoint with rate setpoint.
    Setpoint(SetpointSample),
    /// Motor commands.
    Motors(MotorSample),
}

/// Ground truth of one flight: what was drawn and what happened.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroundTruth {
    /// The seed.
    pub seed: u64,
    /// Airframe name.
    pub airframe: String,
    /// Scenario name.
    pub scenario: String,
    /// Vehicle clock at flight time 0, µs.
    pub boot_offset_us: u64,
    /// The drawn mission.
    pub plan: MissionPlan,
    /// The drawn vehicle, gains, sensors and wind.
    pub world: DrawnWorld,
    /// Faults, in flight seconds.
    pub faults: Vec<Fault>,
    /// Loop rates and fault management.
    pub options: SimOptions,
}

impl GroundTruth {
    /// Vehicle-clock timestamp of flight time `t`.
    pub fn timestamp_us(&self, t: f64) -> u64 {
        self.boot_offset_us + (t.max(0.0) * 1e6).round() as u64
    }
}

/// A whole flight's published output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Flight {
    /// What was drawn and injected.
    pub truth: GroundTruth,
    /// Attitude estimates.
    pub attitude: Vec<AttitudeSample>,
    /// Setpoints.
    pub setpoint: Vec<SetpointSample>,
    /// Motor commands.
    pub motors: Vec<MotorSample>,
}

/// The attitude loop a flight runs: PX4's or ArduPilot's (see [`crate::physics`]).
#[derive(Debug, Clone)]
enum AttitudeLoop {
    Px4(Box<AttitudeController>),
    ArduPilot(Box<ArduPilotAttitude>),
}

/// Correlation time of the rotors' thrust fluctuation, seconds.
const THRUST_NOISE_CORRELATION_S: f64 = 0.02;

/// A running simulation.
#[derive(Debug, Clone)]
pub struct Simulation {
    truth: GroundTruth,
    dynamics: Dynamics,
    sensors: Sensors,
    wind: Wind,
    allocator: Allocator,
    position_controller: PositionController,
    attitude_controller: AttitudeLoop,
    rate_controller: RateController,
    /// The family failures are drawn from ([`Simulation::inject_drawn_stop`]).
    family: PhysicsFamily,
    /// Draws each failure's stop mode.
    stop_rng: ChaCha8Rng,
    /// Drives the rotors' thrust fluctuation.
    thrust_noise_rng: ChaCha8Rng,
    thrust_noise: Vec<f64>,
    /// Each rotor's angle in its revolution, radians (a cut propeller's fluctuation).
    rotor_phase: Vec<f64>,
    /// Mean motor command of the trimmed hover (the battery's load reference).
    hover_command: f64,
    drives: Vec<RotorDrive>,
    attitude_schedule: Schedule,
    setpoint_schedule: Schedule,
    publish_rng: ChaCha8Rng,
    step: u64,
    dt: f64,
    target: AttitudeTarget,
    /// Flight time the position loop computed `target` at: the attitude setpoint's timestamp.
    target_time_s: f64,
    /// `target_time_s` of the last published setpoint, so that none goes out twice.
    published_target_time_s: Option<f64>,
    rate_sp: Vector3<f64>,
    estimate: (UnitQuaternion<f64>, Vector3<f64>),
    thrusts: Vec<f64>,
    commands: Vec<f64>,
    applied: Vec<f64>,
    effectiveness: Vec<f64>,
    saturated: [bool; 3],
    reallocated: Vec<bool>,
    next_yaw_step: usize,
    outbox: Vec<Published>,
    /// PX4's normalised mix of the nominal vehicle: what the demand is published through.
    px4_mix: Px4Mix,
}

/// Independent random streams drawn from one seed.
fn stream(seed: u64, id: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(id);
    rng
}

impl Simulation {
    /// Sets up a flight of `scenario` on `airframe` with `faults`, every random draw from `seed`.
    pub fn new(
        airframe: &Airframe,
        scenario: &Scenario,
        faults: Vec<Fault>,
        seed: u64,
        options: SimOptions,
    ) -> Result<Self, SimError> {
        for f in &faults {
            if f.motor == 0 || f.motor > airframe.rotor_count() {
                return Err(SimError::Invalid(format!(
                    "fault on motor {} but airframe {:?} has motors 1..={}",
                    f.motor,
                    airframe.name,
                    airframe.rotor_count()
                )));
            }
        }
        if !(options.physics_rate_hz.is_finite()
            && (100.0..=10_000.0).contains(&options.physics_rate_hz))
            || options.control_divider == 0
            || options.position_divider == 0
        {
            return Err(SimError::Invalid(format!("bad loop rates {options:?}")));
        }
        let mut draw = stream(seed, 0);
        let mut plan = MissionPlan::draw(scenario, &mut draw);
        // Drawn from a stream of its own so that the draws before it stay as they were.
        plan.smoothing_s = scenario
            .randomization
            .trajectory_smoothing_s
            .sample(&mut stream(seed, 5));
        let mut world = draw_world(
            airframe,
            &scenario.randomization,
            plan.duration_s,
            &mut draw,
        );
        // Its own stream again, and no draw at all at probability 0, so PX4-stamped flights
        // are the flights they were.
        let stamped_at_send = scenario.randomization.setpoint_stamped_at_send;
        world.sensors.setpoint_stamped_at_send = stamped_at_send > 0.0
            && rand::RngExt::random_bool(&mut stream(seed, 6), stamped_at_send.min(1.0));
        // The published commands' thrust curve and quantisation: a stream of their own, and
        // what is drawn changes only what is published, never the flight.
        let mut command_draw = stream(seed, 8);
        world.sensors.command_thrust_expo = scenario
            .randomization
            .command_thrust_expo
            .sample(&mut command_draw);
        let pwm = scenario.randomization.command_pwm_probability;
        world.sensors.command_pwm_quantized =
            pwm > 0.0 && rand::RngExt::random_bool(&mut command_draw, pwm.min(1.0));
        world.yaw_setpoint_steps = draw_yaw_setpoint_steps(
            &scenario.randomization,
            plan.duration_s,
            &mut stream(seed, 4),
        );
        let family = scenario.randomization.physics.clone();
        draw_physics(airframe, &family, &mut world, &mut stream(seed, 7));
        let boot_offset_us = 10_000_000 + (rand::RngExt::random_range(&mut draw, 0..50_000_000u64));
        let dt = 1.0 / options.physics_rate_hz;
        let control_dt = dt * f64::from(options.control_divider);
        let nominal = Effectiveness::from_airframe(airframe);
        let px4_mix = Px4Mix::from_effectiveness(&nominal);
        let mut allocator = Allocator::new(nominal);
        let n = airframe.rotor_count();
        let body = BodyState::at_rest(Vector3::from(plan.start), plan.start_yaw);
        // Start in trimmed hover: the rotors already carry the vehicle and the integrators
        // already hold what the controller does not know about it (see `trim`).
        let trim = trim_hover(
            &mut allocator,
            &world.vehicle,
            body,
            world.vehicle.mass_kg * GRAVITY,
        );
        let thrusts = trim.thrusts.clone();
        let commands: Vec<f64> = thrusts.iter().map(|u| u.sqrt()).collect();
        let speeds = commands
            .iter()
            .zip(&world.vehicle.max_speed_rad_s)
            .map(|(c, w)| c * w)
            .collect();
        let sensor_params = world.sensors.clone();
        let truth = GroundTruth {
            seed,
            airframe: airframe.name.clone(),
            scenario: scenario.name.clone(),
            boot_offset_us,
            plan,
            faults,
            options,
            world,
        };
        let gains = truth.world.gains.clone();
        let mut position_controller = PositionController::new(gains.clone(), airframe.mass_kg);
        position_controller.preload_hover_thrust(trim.thrust_n);
        let mut rate_controller = RateController::new(gains.clone(), airframe.inertia_kg_m2);
        let attitude_controller = match &truth.world.ardupilot {
            Some(params) => {
                rate_controller = rate_controller.with_style(params.rate_style());
                AttitudeLoop::ArduPilot(Box::new(ArduPilotAttitude::new(params.clone(), &gains)))
            }
            None => AttitudeLoop::Px4(Box::new(AttitudeController::new(gains.clone()))),
        };
        rate_controller.preload_torque(&trim.torque_n_m);
        let hover_command = commands.iter().sum::<f64>() / n.max(1) as f64;
        Ok(Self {
            dynamics: Dynamics::new(truth.world.vehicle.clone(), body, speeds),
            sensors: Sensors::new(sensor_params.clone(), stream(seed, 1)),
            wind: Wind::new(truth.world.wind.clone(), stream(seed, 2)),
            allocator,
            position_controller,
            attitude_controller,
            rate_controller,
            family,
            stop_rng: stream(seed, 8),
            thrust_noise_rng: stream(seed, 9),
            thrust_noise: vec![0.0; n],
            rotor_phase: vec![0.0; n],
            hover_command,
            drives: vec![RotorDrive::Driven; n],
            attitude_schedule: Schedule::new(
                sensor_params.attitude_rate_hz,
                sensor_params.timestamp_jitter_s,
                sensor_params.drop_probability,
                control_dt,
            ),
            setpoint_schedule: Schedule::new(
                sensor_params.setpoint_rate_hz,
                sensor_params.timestamp_jitter_s,
                sensor_params.drop_probability,
                control_dt,
            ),
            publish_rng: stream(seed, 3),
            step: 0,
            dt,
            target: AttitudeTarget {
                attitude: body.attitude,
                thrust_n: trim.thrust_n,
                yaw_rate: 0.0,
            },
            target_time_s: 0.0,
            published_target_time_s: None,
            rate_sp: Vector3::zeros(),
            estimate: (body.attitude, Vector3::zeros()),
            thrusts,
            applied: commands.clone(),
            commands,
            effectiveness: vec![1.0; n],
            saturated: [false; 3],
            reallocated: vec![false; n],
            next_yaw_step: 0,
            outbox: Vec::new(),
            px4_mix,
            truth,
        })
    }

    /// Flight time, seconds.
    pub fn time_s(&self) -> f64 {
        self.step as f64 * self.dt
    }

    /// True once the scenario's duration has been flown.
    pub fn finished(&self) -> bool {
        self.time_s() >= self.truth.plan.duration_s
    }

    /// Ground truth so far.
    pub fn truth(&self) -> &GroundTruth {
        &self.truth
    }

    /// True body state.
    pub fn body(&self) -> &BodyState {
        &self.dynamics.body
    }

    /// Current rotor speeds, rad/s.
    pub fn rotor_speeds(&self) -> &[f64] {
        &self.dynamics.rotor_speed
    }

    /// Adds a fault while flying (e.g. MAV_CMD_INJECT_FAILURE). Its time is clamped to now or later.
    pub fn inject_fault(&mut self, mut fault: Fault) -> Result<(), SimError> {
        if fault.motor == 0 || fault.motor > self.allocator.rotor_count() {
            return Err(SimError::Invalid(format!(
                "no motor {} on this airframe",
                fault.motor
            )));
        }
        fault.time_s = fault.time_s.max(self.time_s());
        self.truth.faults.push(fault);
        Ok(())
    }

    /// Stops `motor` at `time_s` (clamped to now or later) in a way drawn from the flight's
    /// physics family: spin-down, coast, propeller loss or brake, named in the ground truth.
    pub fn inject_drawn_stop(&mut self, motor: usize, time_s: f64) -> Result<Fault, SimError> {
        let (mode, brake_time_constant_s) = self.family.draw_stop(&mut self.stop_rng);
        let fault = Fault {
            motor,
            time_s,
            kind: FaultKind::stop(mode, brake_time_constant_s),
        };
        self.inject_fault(fault)?;
        Ok(*self.truth.faults.last().unwrap_or(&fault))
    }

    /// Degrades `motor` from `time_s` (clamped to now or later) by a loss of effectiveness
    /// drawn from `family`, with this flight's failure stream: the same seed, the same loss.
    pub fn inject_drawn_partial(
        &mut self,
        motor: usize,
        time_s: f64,
        family: &PartialFailureFamily,
    ) -> Result<Fault, SimError> {
        family.validate().map_err(SimError::Invalid)?;
        let fault = Fault {
            motor,
            time_s,
            kind: family.draw(&mut self.stop_rng),
        };
        self.inject_fault(fault)?;
        Ok(*self.truth.faults.last().unwrap_or(&fault))
    }

    /// Clears every fault of `motor` from now on (FAILURE_TYPE_OK).
    pub fn clear_faults(&mut self, motor: usize) {
        let now = self.time_s();
        self.truth
            .faults
            .retain(|f| f.motor != motor || f.time_s > now);
    }

    /// Tells the fault manager which motors have failed: the allocator reallocates on `B_f`.
    pub fn set_failed_mask(&mut self, failed: &[bool]) {
        self.allocator.set_failed(failed);
    }

    /// The fault manager's current mask.
    pub fn failed_mask(&self) -> &[bool] {
        self.allocator.failed()
    }

    /// Takes everything published since the last call.
    pub fn drain(&mut self) -> std::vec::Drain<'_, Published> {
        self.outbox.drain(..)
    }

    /// Flies to the end and returns everything published (including anything not yet drained).
    pub fn run(mut self) -> Flight {
        let mut flight = Flight {
            truth: self.truth.clone(),
            attitude: Vec::new(),
            setpoint: Vec::new(),
            motors: Vec::new(),
        };
        loop {
            for p in self.outbox.drain(..) {
                match p {
                    Published::Attitude(a) => flight.attitude.push(a),
                    Published::Setpoint(s) => flight.setpoint.push(s),
                    Published::Motors(m) => flight.motors.push(m),
                }
            }
            if self.finished() {
                break;
            }
            self.step();
        }
        flight.truth = self.truth;
        flight
    }

    /// Advances one physics step.
    pub fn step(&mut self) {
        let t = self.time_s();
        let options = &self.truth.options;
        let control_tick = self.step.is_multiple_of(u64::from(options.control_divider));
        let position_tick = self
            .step
            .is_multiple_of(u64::from(options.position_divider));
        if control_tick {
            self.control(t, position_tick);
        }
        self.apply_faults(t);
        let supply = self.supply(t);
        self.dynamics.update_motors(
            &self.applied,
            &self.drives,
            &self.effectiveness,
            supply,
            self.dt,
        );
        for (phase, speed) in self.rotor_phase.iter_mut().zip(&self.dynamics.rotor_speed) {
            *phase = (*phase + speed * self.dt).rem_euclid(std::f64::consts::TAU);
        }
        let airspeed = self.dynamics.body.velocity.norm();
        let wind = self.wind.update(t, airspeed, self.dt);
        let wrench = self.dynamics.rotor_wrench(&self.effectiveness, &wind);
        self.dynamics.integrate(&wrench, &wind, self.dt);
        self.step += 1;
    }

    fn control(&mut self, t: f64, position_tick: bool) {
        let control_dt = self.dt * f64::from(self.truth.options.control_divider);
        let body = self.dynamics.body;
        self.estimate = self
            .sensors
            .measure(&body.attitude, &body.rates, control_dt);
        let (attitude, gyro) = self.estimate;
        if position_tick {
            let position_dt = self.dt * f64::from(self.truth.options.position_divider);
            let setpoint = self.truth.plan.setpoint(t);
            let steps = &self.truth.world.yaw_setpoint_steps;
            while let Some(step) = steps.get(self.next_yaw_step)
                && step.time_s <= t
            {
                self.position_controller.step_yaw_setpoint(step.delta_rad);
                self.next_yaw_step += 1;
            }
            self.target = self.position_controller.update(
                &setpoint,
                &body.position,
                &body.velocity,
                &attitude,
                position_dt,
            );
            self.target_time_s = t;
        }
        self.rate_sp = match &mut self.attitude_controller {
            AttitudeLoop::Px4(c) => c.update(&attitude, &self.target),
            AttitudeLoop::ArduPilot(c) => c.update(&attitude, &self.target, control_dt),
        };
        self.advance_thrust_noise(control_dt);
        let torque = self
            .rate_controller
            .update(&self.rate_sp, &gyro, &self.saturated, control_dt);
        let demand = [self.target.thrust_n, torque.x, torque.y, torque.z];
        let allocation = self.allocator.allocate(demand, &mut self.thrusts);
        for axis in 0..3 {
            let want = demand[axis + 1];
            self.saturated[axis] =
                (allocation.achieved[axis + 1] - want).abs() > 1e-3 * (1.0 + want.abs());
        }
        for (c, u) in self.commands.iter_mut().zip(&self.thrusts) {
            *c = u.sqrt();
        }
        self.publish(t, demand);
    }

    /// The share of full rotor speed the battery gives now: less as it discharges over the
    /// flight and while the motors draw more than in the hover.
    fn supply(&self, t: f64) -> f64 {
        let aero = &self.truth.world.vehicle.aero;
        if aero.battery_sag <= 0.0 && aero.battery_load_sag <= 0.0 {
            return 1.0;
        }
        let n = self.commands.len().max(1) as f64;
        let load = (self.applied.iter().sum::<f64>() / n - self.hover_command).max(0.0);
        let discharged = (t / self.truth.plan.duration_s.max(1.0)).clamp(0.0, 1.0);
        (1.0 - aero.battery_sag * discharged - aero.battery_load_sag * load).max(0.5)
    }

    /// Moves each rotor's thrust fluctuation on by `dt` (a first-order Gauss–Markov process).
    fn advance_thrust_noise(&mut self, dt: f64) {
        let sigma = self.truth.world.vehicle.aero.thrust_noise;
        if sigma <= 0.0 {
            return;
        }
        let a = (-dt / THRUST_NOISE_CORRELATION_S).exp();
        let b = sigma * (1.0 - a * a).sqrt();
        for x in &mut self.thrust_noise {
            let n: f64 = rand_distr::Distribution::sample(
                &rand_distr::StandardNormal,
                &mut self.thrust_noise_rng,
            );
            *x = a * *x + b * n;
        }
    }

    fn apply_faults(&mut self, t: f64) {
        self.applied.copy_from_slice(&self.commands);
        for (e, x) in self.effectiveness.iter_mut().zip(&self.thrust_noise) {
            *e = (1.0 + x).max(0.0);
        }
        self.drives.fill(RotorDrive::Driven);
        let mut newly_failed = false;
        for fault in &self.truth.faults {
            let i = fault.motor - 1;
            let effect = fault.effect(t, self.rotor_phase[i]);
            self.applied[i] *= effect.command_scale;
            self.effectiveness[i] *= effect.effectiveness;
            if effect.drive != RotorDrive::Driven {
                self.drives[i] = effect.drive;
            }
            if let Some(delay) = self.truth.options.oracle_reallocation_delay_s
                && fault.kind.is_stop()
                && t >= fault.time_s + delay
                && !self.reallocated[i]
            {
                self.reallocated[i] = true;
                newly_failed = true;
            }
        }
        if newly_failed {
            let mask = self.reallocated.clone();
            self.allocator.set_failed(&mask);
        }
    }

    /// Publishes what is due at `t`; `demand` is this cycle's `[T, τx, τy, τz]` to the
    /// allocator (the torque and thrust setpoints).
    fn publish(&mut self, t: f64, demand: [f64; 4]) {
        let timestamp_us = self.truth.timestamp_us(t);
        let attitude_due = self.attitude_schedule.due(t, &mut self.publish_rng);
        if attitude_due {
            let (q, gyro) = self.estimate;
            self.outbox.push(Published::Attitude(AttitudeSample {
                timestamp_us,
                q: [q.w, q.i, q.j, q.k],
                rates: [gyro.x, gyro.y, gyro.z],
            }));
        }
        // The attitude setpoint is stamped when the position loop computed it, as a uORB
        // message is, and a setpoint already out is not sent again: stamped at publication, a
        // setpoint held over one to two publications turns its finite-difference rate into a
        // sawtooth (±15 °/s of yaw rate on an orbit). Unless this flight's autopilot is one
        // that does exactly that (`setpoint_stamped_at_send`, ArduPilot's ATTITUDE_TARGET).
        let at_send = self.truth.world.sensors.setpoint_stamped_at_send;
        if self.setpoint_schedule.due(t, &mut self.publish_rng)
            && (at_send || self.published_target_time_s != Some(self.target_time_s))
        {
            self.published_target_time_s = Some(self.target_time_s);
            let stamp_us = if at_send {
                timestamp_us
            } else {
                self.truth.timestamp_us(self.target_time_s)
            };
            // ArduPilot's ATTITUDE_TARGET carries the shaped target, PX4's setpoint the
            // outer loops' own.
            let q = match &self.attitude_controller {
                AttitudeLoop::ArduPilot(c) => c.shaped_target().unwrap_or(self.target.attitude),
                AttitudeLoop::Px4(_) => self.target.attitude,
            };
            let max_thrust: f64 = self
                .truth
                .world
                .vehicle
                .thrust_coefficient
                .iter()
                .zip(&self.truth.world.vehicle.max_speed_rad_s)
                .map(|(k, w)| k * w * w)
                .sum();
            self.outbox.push(Published::Setpoint(SetpointSample {
                timestamp_us: stamp_us,
                q_d: [q.w, q.i, q.j, q.k],
                rates: [self.rate_sp.x, self.rate_sp.y, self.rate_sp.z],
                thrust_body: [0.0, 0.0, -self.target.thrust_n / max_thrust],
            }));
        }
        // The outputs go out every control cycle, after the attitude and setpoint they were
        // computed from (a PX4 `actuator_motors`, an `ACTUATOR_OUTPUT_STATUS` at 50 Hz), not
        // only with a new setpoint: held over steps they would teach the models the setpoint's
        // 20-50 Hz staircase, which no autopilot streaming them at 50 Hz sends.
        if attitude_due {
            let sensors = &self.truth.world.sensors;
            let (torque_setpoint, thrust_setpoint) = self.px4_mix.setpoints_of(demand);
            self.outbox.push(Published::Motors(MotorSample {
                timestamp_us,
                commands: self
                    .thrusts
                    .iter()
                    .map(|&u| sensors.published_command(u))
                    .collect(),
                torque_setpoint,
                thrust_setpoint,
            }));
        }
    }
}
