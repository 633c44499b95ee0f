//! Closed-loop flight behaviour: hover quality, failure signatures, controllability, determinism.

use crate::common;

use common::{airframe, clean_hover, euler, residuals, setpoint_euler_rates, sim_dir};
use rotorfdi_sim::{Effectiveness, Fault, Scenario, SimOptions, Simulation};

const FAULT_TIME_S: f64 = 8.0;

fn fly(motor: Option<usize>, duration_s: f64, options: SimOptions) -> rotorfdi_sim::Flight {
    let faults = motor
        .map(|m| vec![Fault::stop(m, FAULT_TIME_S)])
        .unwrap_or_default();
    Simulation::new(
        &airframe("hexadecarotor"),
        &clean_hover(duration_s),
        faults,
        7,
        options,
    )
    .expect("valid flight")
    .run()
}

/// A fault-free flight of `scenario` on the reference airframe under `seed`.
fn fly_scenario(scenario: &Scenario, seed: u64) -> rotorfdi_sim::Flight {
    Simulation::new(
        &airframe("hexadecarotor"),
        scenario,
        vec![],
        seed,
        SimOptions::default(),
    )
    .expect("valid flight")
    .run()
}

/// [`fly_scenario`] stepped by hand, with the largest altitude error from the 10 m hover
/// `clean_hover` holds.
fn fly_hover_watching_altitude(scenario: &Scenario, seed: u64) -> (rotorfdi_sim::Flight, f64) {
    let mut sim = Simulation::new(
        &airframe("hexadecarotor"),
        scenario,
        vec![],
        seed,
        SimOptions::default(),
    )
    .expect("valid flight");
    let mut worst_altitude_error: f64 = 0.0;
    while !sim.finished() {
        sim.step();
        worst_altitude_error = worst_altitude_error.max((sim.body().position.z + 10.0).abs());
    }
    (sim.run(), worst_altitude_error)
}

#[test]
fn hover_without_wind_holds_altitude_and_attitude() {
    let mut scenario = clean_hover(30.0);
    // Realistic but small estimator and gyro noise, still no wind.
    scenario.randomization.attitude_noise_deg = rotorfdi_sim::Range::Fixed(0.05);
    scenario.randomization.gyro_noise_deg_s = rotorfdi_sim::Range::Fixed(0.2);
    let (flight, worst_altitude_error) = fly_hover_watching_altitude(&scenario, 3);
    assert!(
        worst_altitude_error < 0.1,
        "altitude error {worst_altitude_error} m"
    );
    let r = residuals(&flight);
    assert!(
        r.len() > 1400,
        "expected 30 s of paired 50 Hz samples, got {}",
        r.len()
    );
    let mean_square: f64 = r
        .iter()
        .map(|(_, e)| e.iter().map(|x| x * x).sum::<f64>())
        .sum::<f64>()
        / r.len() as f64;
    let rms_deg = mean_square.sqrt().to_degrees();
    assert!(rms_deg < 0.2, "attitude residual RMS {rms_deg}°");
}

/// Regression: the flight started with the rate and thrust integrators at zero, so a vehicle
/// whose randomized rotors and mass differ from the controller's belief held a steady residual
/// of a few degrees for its first seconds, as a partially failed rotor would, just when the
/// detector's windows fill (two false flags in 20 evaluated hours).
#[test]
fn a_vehicle_unlike_its_controllers_belief_starts_trimmed_without_a_startup_residual() {
    let mut scenario = clean_hover(4.0);
    scenario.randomization.thrust_coefficient_scale = rotorfdi_sim::Range::Between([0.9, 1.1]);
    scenario.randomization.mass_scale = rotorfdi_sim::Range::Between([0.85, 1.15]);
    for seed in [1, 2, 3] {
        let (flight, worst_altitude_error) = fly_hover_watching_altitude(&scenario, seed);
        let worst_deg = residuals(&flight)
            .iter()
            .flat_map(|(_, e)| e.map(f64::abs))
            .fold(0.0, f64::max)
            .to_degrees();
        assert!(
            worst_deg < 0.05,
            "seed {seed}: residual up to {worst_deg}° in a still-air hover"
        );
        assert!(
            worst_altitude_error < 0.01,
            "seed {seed}: altitude off by {worst_altitude_error} m"
        );
    }
}

/// Mean residual over the first 0.3 s after the failure.
fn early_mean_residual(flight: &rotorfdi_sim::Flight) -> [f64; 3] {
    let r: Vec<_> = residuals(flight)
        .into_iter()
        .filter(|(t, _)| *t >= FAULT_TIME_S && *t < FAULT_TIME_S + 0.3)
        .map(|(_, e)| e)
        .collect();
    assert!(r.len() >= 14, "{} samples in the first 0.3 s", r.len());
    let mut mean = [0.0; 3];
    for e in &r {
        for axis in 0..3 {
            mean[axis] += e[axis] / r.len() as f64;
        }
    }
    mean
}

#[test]
fn each_failure_in_hover_has_its_regions_residual_signs() {
    // The table: R1 roll −, pitch +; R2 −, −; R3 +, −; R4 +, +.
    let table = [(-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (1.0, 1.0)];
    let partition = Effectiveness::from_airframe(&airframe("hexadecarotor")).partition();
    let mut yaw = Vec::new();
    for motor in 1..=16 {
        let mean =
            early_mean_residual(&fly(Some(motor), FAULT_TIME_S + 0.5, SimOptions::default()));
        let region = partition
            .region_of(motor)
            .expect("every motor has a region");
        let (roll_sign, pitch_sign) = table[region.number - 1];
        assert_eq!(
            mean[0].signum(),
            roll_sign,
            "motor {motor}: roll residual {mean:?}"
        );
        assert_eq!(
            mean[1].signum(),
            pitch_sign,
            "motor {motor}: pitch residual {mean:?}"
        );
        assert!(
            mean[0].abs().to_degrees() > 0.2 && mean[1].abs().to_degrees() > 0.2,
            "motor {motor}: {mean:?}"
        );
        yaw.push(mean[2]);
    }
    for k in 0..8 {
        assert!(
            yaw[k] * yaw[k + 8] < 0.0,
            "motors {} and {}: yaw residuals {} and {}",
            k + 1,
            k + 9,
            yaw[k],
            yaw[k + 8]
        );
    }
}

/// Peak |yaw rate| (rad/s, truth) in the first 0.2 s after motor 1 stops in hover.
fn early_peak_yaw_rate(airframe: &rotorfdi_sim::Airframe) -> f64 {
    let flight = Simulation::new(
        airframe,
        &clean_hover(FAULT_TIME_S + 0.2),
        vec![Fault::stop(1, FAULT_TIME_S)],
        7,
        SimOptions::default(),
    )
    .expect("valid flight")
    .run();
    flight
        .attitude
        .iter()
        .filter(|a| {
            let t = (a.timestamp_us - flight.truth.boot_offset_us) as f64 * 1e-6;
            t >= FAULT_TIME_S
        })
        .map(|a| a.rates[2].abs())
        .fold(0.0, f64::max)
}

#[test]
fn a_stopping_rotor_hands_its_spin_to_the_body_in_yaw() {
    // Braking a spinning rotor needs torque from the frame: the yaw kick comes on top of the
    // lost drag reaction and is what separates a top rotor from the bottom one on its arm.
    let with_inertia = airframe("hexadecarotor");
    assert!(
        with_inertia
            .rotor
            .iter()
            .all(|r| r.spin_inertia_kg_m2 > 0.0)
    );
    let mut massless = with_inertia.clone();
    for rotor in &mut massless.rotor {
        rotor.spin_inertia_kg_m2 = 0.0;
    }
    let (kicked, plain) = (
        early_peak_yaw_rate(&with_inertia),
        early_peak_yaw_rate(&massless),
    );
    assert!(
        kicked > 1.2 * plain,
        "peak yaw rate {kicked} rad/s with rotor inertia vs {plain} without"
    );
}

#[test]
fn any_single_failure_stays_controllable_without_reallocation() {
    for motor in 1..=16 {
        let flight = fly(Some(motor), FAULT_TIME_S + 10.0, SimOptions::default());
        for a in flight.attitude.iter() {
            let [roll, pitch, _] = euler(a.q);
            assert!(
                roll.abs().to_degrees() < 30.0 && pitch.abs().to_degrees() < 30.0,
                "motor {motor}: roll {roll} pitch {pitch}"
            );
        }
    }
}

#[test]
fn reallocation_on_faulted_matrix_settles_within_two_seconds() {
    let options = SimOptions {
        oracle_reallocation_delay_s: Some(0.25),
        ..SimOptions::default()
    };
    for motor in 1..=16 {
        let flight = fly(Some(motor), FAULT_TIME_S + 6.0, options.clone());
        let worst = residuals(&flight)
            .into_iter()
            .filter(|(t, _)| *t >= FAULT_TIME_S + 2.0)
            .map(|(_, e)| e.iter().map(|x| x * x).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        assert!(
            worst.to_degrees() < 1.0,
            "motor {motor}: residual {}° 2 s after the failure",
            worst.to_degrees()
        );
    }
}

#[test]
fn same_seed_same_flight_different_seed_different_flight() {
    let scenario = Scenario::from_file(&sim_dir().join("scenarios/orbit.toml")).unwrap();
    let a = airframe("hexadecarotor");
    let fly = |seed| {
        Simulation::new(
            &a,
            &scenario,
            vec![Fault::stop(8, 5.0)],
            seed,
            SimOptions::default(),
        )
        .unwrap()
        .run()
    };
    let (first, again, other) = (fly(11), fly(11), fly(12));
    assert_eq!(first, again);
    assert_ne!(first.attitude, other.attitude);
}

#[test]
fn every_shipped_scenario_flies_under_randomization() {
    let a = airframe("hexadecarotor");
    let mut names = Vec::new();
    for entry in std::fs::read_dir(sim_dir().join("scenarios")).unwrap() {
        let path = entry.unwrap().path();
        let scenario =
            Scenario::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        for seed in 0..2 {
            let flight = Simulation::new(&a, &scenario, vec![], seed, SimOptions::default())
                .unwrap()
                .run();
            let duration = flight.truth.plan.duration_s;
            assert!(
                (20.0..=60.0).contains(&duration),
                "{}: {duration} s",
                scenario.name
            );
            let worst_tilt = flight.attitude.iter().map(|s| {
                let [r, p, _] = euler(s.q);
                r.abs().max(p.abs()).to_degrees()
            });
            let worst_tilt = worst_tilt.fold(0.0, f64::max);
            assert!(
                worst_tilt < 45.0,
                "{} seed {seed}: tilt {worst_tilt}°",
                scenario.name
            );
        }
        names.push(scenario.name);
    }
    names.sort();
    assert_eq!(
        names,
        [
            "attitude_steps",
            "climb_descent",
            "figure_eight",
            "hover_high",
            "hover_low",
            "hover_yaw",
            "offboard_attitude",
            "orbit",
            "stick_slams",
            "takeoff_landing",
            "waypoints"
        ]
    );
}

/// Regression: waypoint corners and climb/descent reversals used to step the velocity
/// feed-forward and the yaw setpoint, and near-zero thrust demands swung the attitude
/// setpoint by up to 70° on fault-free flights.
#[test]
fn waypoint_corners_and_reversals_keep_fault_free_residuals_small() {
    let a = airframe("hexadecarotor");
    for name in ["waypoints", "climb_descent"] {
        let scenario =
            Scenario::from_file(&sim_dir().join(format!("scenarios/{name}.toml"))).unwrap();
        for seed in 0..4 {
            let flight = Simulation::new(&a, &scenario, vec![], seed, SimOptions::default())
                .unwrap()
                .run();
            let worst = residuals(&flight)
                .into_iter()
                .filter(|(t, _)| *t > 3.0)
                .map(|(_, e)| e[0].abs().max(e[1].abs()).to_degrees())
                .fold(0.0, f64::max);
            assert!(
                worst < 15.0,
                "{name} seed {seed}: roll/pitch residual {worst}° without a fault"
            );
        }
    }
}

/// Regression: attitude steps were discontinuities, whose backward-difference derivative put
/// 40 rad/s spikes into the setpoint-rate features.
#[test]
fn attitude_steps_are_ramped_not_stepped() {
    let scenario = Scenario::from_file(&sim_dir().join("scenarios/attitude_steps.toml")).unwrap();
    let flight = fly_scenario(&scenario, 2);
    let worst_rate = setpoint_euler_rates(&flight)
        .iter()
        .map(|(_, r)| r[0].abs().max(r[1].abs()))
        .fold(0.0, f64::max);
    // At most two 25° amplitudes in the shortest ramp (0.08 s), with timing jitter margin.
    assert!(
        worst_rate < 2.0 * 25f64.to_radians() / 0.08 * 1.5,
        "setpoint rate {worst_rate} rad/s"
    );
    assert!(
        worst_rate > 1.0,
        "the steps should still be aggressive: {worst_rate} rad/s"
    );
}

/// Regression: setpoints were stamped when published, not when the 100 Hz position loop
/// computed them. At a publication rate that does not divide 100 Hz each one held a value
/// up to 10 ms old, and the heading rate between publications read as a sawtooth (30 to
/// 58 °/s around a steady 42 °/s on an orbit), noise that drowned the yaw kick telling a top
/// rotor's failure from its bottom twin's.
#[test]
fn a_steady_turn_gives_a_steady_setpoint_heading_rate_at_any_publication_rate() {
    let flight = fly_orbit_publishing_setpoints_at_42_hz(0.0);
    let (mean, worst_jump) = setpoint_heading_rate_mean_and_worst_jump(&flight);
    assert!(
        mean.abs() > 5.0,
        "the orbit should turn the heading, mean rate {mean}°/s"
    );
    assert!(
        worst_jump < 2.0,
        "heading rate jumps {worst_jump}°/s between publications"
    );
}

#[test]
fn an_autopilot_stamping_setpoints_at_sending_gives_the_ardupilot_sawtooth_on_the_same_flight() {
    let px4 = fly_orbit_publishing_setpoints_at_42_hz(0.0);
    let ardupilot = fly_orbit_publishing_setpoints_at_42_hz(1.0);
    assert!(ardupilot.truth.world.sensors.setpoint_stamped_at_send);
    assert!(!px4.truth.world.sensors.setpoint_stamped_at_send);
    // Only the setpoint's stamps and repeats differ: the vehicle flew the same flight.
    assert_eq!(px4.attitude, ardupilot.attitude);
    // At 42 Hz each publication has a fresher 100 Hz setpoint, so none is re-sent here.
    assert_eq!(ardupilot.setpoint.len(), px4.setpoint.len());
    let (px4_mean, _) = setpoint_heading_rate_mean_and_worst_jump(&px4);
    let (mean, worst_jump) = setpoint_heading_rate_mean_and_worst_jump(&ardupilot);
    assert!(
        (mean - px4_mean).abs() < 1.0,
        "same turn on average: {mean} vs {px4_mean}°/s"
    );
    assert!(
        worst_jump > 5.0,
        "stamped at sending, the rate should saw-tooth; worst jump {worst_jump}°/s"
    );
}

/// The orbit, nominal vehicle, setpoints published at 42 Hz (which does not divide the
/// 100 Hz position loop), stamped at sending with probability `at_send`.
fn fly_orbit_publishing_setpoints_at_42_hz(at_send: f64) -> rotorfdi_sim::Flight {
    let mut scenario = Scenario::from_file(&sim_dir().join("scenarios/orbit.toml")).unwrap();
    scenario.randomization = rotorfdi_sim::Randomization::none();
    scenario.randomization.setpoint_rate_hz = rotorfdi_sim::Range::Fixed(42.0);
    scenario.randomization.setpoint_stamped_at_send = at_send;
    fly_scenario(&scenario, 5)
}

/// Mean and largest step-to-step change of the setpoint's finite-difference heading rate after
/// 10 s, °/s.
fn setpoint_heading_rate_mean_and_worst_jump(flight: &rotorfdi_sim::Flight) -> (f64, f64) {
    let rates: Vec<f64> = setpoint_euler_rates(flight)
        .iter()
        .filter(|(t, _)| *t > 10.0)
        .map(|(_, r)| r[2].to_degrees())
        .collect();
    assert!(rates.len() > 100, "only {} setpoint pairs", rates.len());
    let worst_jump = rates
        .windows(2)
        .map(|r| (r[1] - r[0]).abs())
        .fold(0.0, f64::max);
    (rates.iter().sum::<f64>() / rates.len() as f64, worst_jump)
}

/// Regression: the commands went out only with a new attitude setpoint, which the
/// publication jitter of a randomized flight skips whenever the position loop has not run
/// since the last one (about 25 Hz), so the with-commands models learned a staircase held
/// over two steps that no autopilot streams.
#[test]
fn motor_commands_go_out_every_control_cycle_not_only_with_a_new_setpoint() {
    let scenario = Scenario::from_file(&sim_dir().join("scenarios/hover_low.toml")).unwrap();
    let flight = fly_scenario(&scenario, 3);
    assert!(
        flight.setpoint.len() < flight.attitude.len() * 9 / 10,
        "{} setpoints, {} attitudes: the flight does not skip setpoints",
        flight.setpoint.len(),
        flight.attitude.len()
    );
    assert_eq!(flight.motors.len(), flight.attitude.len());
    for (m, a) in flight.motors.iter().zip(&flight.attitude) {
        assert_eq!(m.timestamp_us, a.timestamp_us);
    }
}
