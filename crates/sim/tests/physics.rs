//! The physics family: each stop mode's rotor and body physics against its closed form, the
//! coaxial wake, ground effect, rotor drag, the members used for leave-one-out checks, and
//! flights under the ArduPilot-like controller.

use crate::common;

use common::{airframe, clean_hover, euler};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rotorfdi_sim::dynamics::{BodyState, Dynamics, RotorDrive, VehicleParams};
use rotorfdi_sim::physics::{
    CoaxialPair, DrawnAero, PhysicsFamily, PhysicsMember, StopMode, coaxial_pairs, draw_controller,
};
use rotorfdi_sim::randomize::draw_world;
use rotorfdi_sim::{
    ControllerKind, Fault, FaultKind, Randomization, Range, SimOptions, Simulation,
};

const DT: f64 = 0.001;
const OMEGA0: f64 = 700.0;

/// The nominal reference vehicle (no randomization).
fn reference_params() -> VehicleParams {
    let mut world = draw_world(
        &airframe("hexadecarotor"),
        &Randomization::none(),
        10.0,
        &mut ChaCha8Rng::seed_from_u64(1),
    );
    world.vehicle.spin_down_time_constant_s = world.vehicle.time_constant_s.clone();
    world.vehicle
}

/// Only rotor 0 spinning, at `OMEGA0`, the others at rest (so they add nothing).
fn one_rotor(params: VehicleParams) -> Dynamics {
    let n = params.thrust_coefficient.len();
    let mut speeds = vec![0.0; n];
    speeds[0] = OMEGA0;
    Dynamics::new(
        params,
        BodyState::at_rest(Vector3::new(0.0, 0.0, -10.0), 0.0),
        speeds,
    )
}

/// Runs rotor 0 in `drive` with `effectiveness` for `steps` steps (commands all zero), returning
/// the wrench after each step.
fn run_rotor(
    dynamics: &mut Dynamics,
    drive: RotorDrive,
    effectiveness: f64,
    steps: usize,
) -> Vec<rotorfdi_sim::dynamics::RotorWrench> {
    let n = dynamics.rotor_speed.len();
    let mut drives = vec![RotorDrive::Driven; n];
    drives[0] = drive;
    let mut e = vec![1.0; n];
    e[0] = effectiveness;
    (0..steps)
        .map(|_| {
            dynamics.update_motors(&vec![0.0; n], &drives, &e, 1.0, DT);
            dynamics.rotor_wrench(&e, &Vector3::zeros())
        })
        .collect()
}

#[test]
fn a_coasting_rotor_leaves_the_body_no_reaction_torque_and_spins_down_on_its_drag() {
    let params = reference_params();
    let (k_t, c, j) = (
        params.thrust_coefficient[0],
        params.yaw_moment_ratio_m[0],
        params.spin_inertia_kg_m2[0],
    );
    assert!(j > 0.0);
    let mut dynamics = one_rotor(params);
    let wrenches = run_rotor(&mut dynamics, RotorDrive::Coasting, 1.0, 300);
    for (step, w) in wrenches.iter().enumerate() {
        assert_eq!(
            w.torque.z, 0.0,
            "step {step}: a coasting motor applies no torque"
        );
        let t = (step + 1) as f64 * DT;
        // J·ω̇ = −k_q·ω² has ω(t) = ω0 / (1 + k_q·ω0·t / J).
        let omega = OMEGA0 / (1.0 + c * k_t * OMEGA0 * t / j);
        let thrust = k_t * omega * omega;
        assert!(
            (-w.force.z - thrust).abs() < 1e-9 * thrust,
            "step {step}: thrust {} vs closed form {thrust}",
            -w.force.z
        );
    }
    // Tenths of a second, with thrust lingering: more than half of it after 0.1 s.
    let initial = k_t * OMEGA0 * OMEGA0;
    assert!(-wrenches[99].force.z > 0.5 * initial);
}

#[test]
fn a_lost_propeller_makes_no_thrust_and_no_torque_at_once() {
    let mut dynamics = one_rotor(reference_params());
    let w = run_rotor(&mut dynamics, RotorDrive::Coasting, 0.0, 1);
    assert_eq!(w[0].force, Vector3::zeros());
    assert_eq!(w[0].torque, Vector3::zeros());
}

#[test]
fn a_braked_rotor_follows_the_brake_lag_and_kicks_the_body_against_its_spin() {
    let params = reference_params();
    let sign = params.yaw_sign[0];
    let mut dynamics = one_rotor(params);
    let tau = 0.01;
    let w = run_rotor(
        &mut dynamics,
        RotorDrive::Braking {
            time_constant_s: tau,
        },
        1.0,
        10,
    );
    let expected = OMEGA0 * (-10.0 * DT / tau).exp();
    assert!((dynamics.rotor_speed[0] - expected).abs() < 1e-9 * OMEGA0);
    // The braking torque J·ω̇ outweighs the drag reaction: the body turns with the rotor.
    assert!(w[0].torque.z * sign < 0.0, "yaw torque {}", w[0].torque.z);
}

#[test]
fn spin_down_has_its_own_time_constant() {
    let mut params = reference_params();
    let tau_down = 2.5 * params.time_constant_s[0];
    params.spin_down_time_constant_s[0] = tau_down;
    let mut dynamics = one_rotor(params);
    let steps = (tau_down / DT).round() as usize;
    run_rotor(&mut dynamics, RotorDrive::Driven, 1.0, steps);
    let expected = OMEGA0 * (-(steps as f64) * DT / tau_down).exp();
    assert!((dynamics.rotor_speed[0] - expected).abs() < 1e-6 * OMEGA0);
}

#[test]
fn without_spin_inertia_a_stop_gives_no_yaw_kick_and_a_coast_is_instant() {
    let mut params = reference_params();
    params.spin_inertia_kg_m2.fill(0.0);
    let sign = params.yaw_sign[0];
    let mut dynamics = one_rotor(params.clone());
    let w = run_rotor(&mut dynamics, RotorDrive::Driven, 1.0, 5);
    // Only the (shrinking) drag reaction is left: same sign as the rotor's.
    assert!(w.iter().all(|w| w.torque.z * sign > 0.0));
    let mut coasting = one_rotor(params);
    run_rotor(&mut coasting, RotorDrive::Coasting, 1.0, 1);
    assert_eq!(coasting.rotor_speed[0], 0.0);
}

#[test]
fn a_stopped_top_rotor_gives_its_bottom_rotor_the_share_of_the_wake_loss_it_recovers() {
    let pair = |recovery| CoaxialPair {
        top: 0,
        bottom: 8,
        efficiency: 0.8,
        recovery,
    };
    assert_eq!(pair(1.0).bottom_factor(700.0, 700.0), 1.0);
    assert_eq!(pair(1.0).bottom_factor(900.0, 700.0), 1.0);
    assert!((pair(1.0).bottom_factor(0.0, 700.0) - 1.25).abs() < 1e-12);
    assert!((pair(0.5).bottom_factor(0.0, 700.0) - 1.125).abs() < 1e-12);
    assert_eq!(pair(0.0).bottom_factor(0.0, 700.0), 1.0);
    // In the dynamics: the bottom rotor's thrust rises as its top rotor is cut.
    let mut params = reference_params();
    params.coaxial = vec![pair(1.0)];
    let n = params.thrust_coefficient.len();
    let mut speeds = vec![0.0; n];
    speeds[0] = OMEGA0;
    speeds[8] = OMEGA0;
    let k_bottom = params.thrust_coefficient[8];
    let mut dynamics = Dynamics::new(params, BodyState::at_rest(Vector3::zeros(), 0.0), speeds);
    let mut commands = vec![0.0; n];
    commands[8] = OMEGA0 / 1100.0;
    let mut e = vec![1.0; n];
    e[0] = 0.0;
    dynamics.update_motors(&commands, &vec![RotorDrive::Driven; n], &e, 1.0, DT);
    let thrust = -dynamics.rotor_wrench(&e, &Vector3::zeros()).force.z;
    let bottom_alone = k_bottom * dynamics.rotor_speed[8].powi(2);
    assert!(
        (thrust - 1.25 * bottom_alone).abs() < 1e-9 * thrust,
        "{thrust} vs {bottom_alone}"
    );
}

#[test]
fn the_reference_airframes_coaxial_pairs_are_arm_k_over_k_plus_8() {
    let pairs = coaxial_pairs(&airframe("hexadecarotor"));
    let expected: Vec<(usize, usize)> = (0..8).map(|k| (k, k + 8)).collect();
    assert_eq!(pairs, expected);
    assert!(coaxial_pairs(&airframe("octax")).is_empty());
}

#[test]
fn the_octaquads_coaxial_pairs_follow_ardupilots_table() {
    // Top rotor first: 1/6 front-right, 2/5 front-left, 3/8 rear-left, 4/7 rear-right.
    let mut pairs = coaxial_pairs(&airframe("octaquad"));
    pairs.sort_unstable();
    assert_eq!(pairs, vec![(0, 5), (1, 4), (2, 7), (3, 6)]);
    let dodeca = coaxial_pairs(&airframe("dodecarotor"));
    assert_eq!(dodeca.len(), 6);
    assert!(
        dodeca
            .iter()
            .all(|&(top, bottom)| top % 2 == 0 && bottom == top + 1)
    );
}

#[test]
fn ground_effect_adds_thrust_near_the_ground_only() {
    let aero = DrawnAero {
        ground_effect: 1.0,
        rotor_radius_m: 0.2,
        ..DrawnAero::none()
    };
    // 1 / (1 − (R/4h)²) at h = R.
    assert!((aero.ground_factor(0.2) - 1.0 / (1.0 - 1.0 / 16.0)).abs() < 1e-12);
    assert!(aero.ground_factor(10.0) < 1.0001);
    assert!(aero.ground_factor(0.0).is_finite());
    assert_eq!(DrawnAero::none().ground_factor(0.1), 1.0);
}

#[test]
fn rotor_drag_opposes_the_air_relative_velocity_in_proportion_to_thrust() {
    let mut params = reference_params();
    params.aero.rotor_drag_per_s = 0.3;
    let n = params.thrust_coefficient.len();
    let mut body = BodyState::at_rest(Vector3::new(0.0, 0.0, -10.0), 0.0);
    body.velocity = Vector3::new(4.0, 0.0, 0.0);
    let dynamics = Dynamics::new(params, body, vec![OMEGA0; n]);
    let w = dynamics.rotor_wrench(&vec![1.0; n], &Vector3::new(1.0, 0.0, 0.0));
    let thrust = -w.force.z;
    let expected = -0.3 / rotorfdi_sim::GRAVITY * thrust * 3.0;
    assert!(
        (w.force.x - expected).abs() < 1e-9 * expected.abs(),
        "{} vs {expected}",
        w.force.x
    );
    assert!(w.force.y.abs() < 1e-12);
}

#[test]
fn every_member_parses_and_narrows_or_widens_a_family_that_still_validates() {
    for member in PhysicsMember::ALL {
        assert_eq!(PhysicsMember::parse(member.name()), Ok(member));
        for restrict in [true, false] {
            let mut family = PhysicsFamily::default();
            let mut spin = Range::Between([0.5, 2.0]);
            if restrict {
                member.restrict(&mut family, &mut spin);
            } else {
                member.exclude(&mut family, &mut spin);
            }
            family
                .validate()
                .unwrap_or_else(|e| panic!("{} ({restrict}): {e}", member.name()));
        }
    }
    assert!(PhysicsMember::parse("warp_drive").is_err_and(|e| e.contains("coast")));
}

#[test]
fn restricting_to_a_stop_mode_draws_only_it_and_excluding_it_never_does() {
    let members = [
        (PhysicsMember::SpinDown, StopMode::SpinDown),
        (PhysicsMember::Coast, StopMode::Coast),
        (PhysicsMember::PropellerLoss, StopMode::PropellerLoss),
        (PhysicsMember::Brake, StopMode::Brake),
    ];
    for (member, mode) in members {
        let mut spin = Range::Fixed(1.0);
        let (mut only, mut without) = (PhysicsFamily::default(), PhysicsFamily::default());
        member.restrict(&mut only, &mut spin);
        member.exclude(&mut without, &mut spin);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            assert_eq!(only.draw_stop(&mut rng).0, mode);
            assert_ne!(without.draw_stop(&mut rng).0, mode);
        }
    }
    // The default family draws all four.
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let drawn: std::collections::HashSet<StopMode> = (0..200)
        .map(|_| PhysicsFamily::default().draw_stop(&mut rng).0)
        .collect();
    assert_eq!(drawn.len(), 4);
}

#[test]
fn controller_members_pick_the_controller_of_every_flight() {
    let mut spin = Range::Fixed(1.0);
    let mut ardupilot = PhysicsFamily::default();
    PhysicsMember::Ardupilot.restrict(&mut ardupilot, &mut spin);
    let mut without = PhysicsFamily::default();
    PhysicsMember::Ardupilot.exclude(&mut without, &mut spin);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..100 {
        assert_eq!(
            draw_controller(&ardupilot, &mut rng),
            ControllerKind::ArduPilot
        );
        assert_eq!(draw_controller(&without, &mut rng), ControllerKind::Px4);
    }
}

/// A windless hover of the reference on `family`, motor 3 stopping at 5 s in the way `stop`
/// says (drawn from the family when `None`).
fn fly_hover(
    family: PhysicsFamily,
    spin: Range,
    stop: Option<FaultKind>,
    seed: u64,
) -> rotorfdi_sim::Flight {
    let mut scenario = clean_hover(12.0);
    scenario.randomization.physics = family;
    scenario.randomization.spin_inertia_scale = spin;
    let mut sim = Simulation::new(
        &airframe("hexadecarotor"),
        &scenario,
        vec![],
        seed,
        SimOptions::default(),
    )
    .expect("valid flight");
    match stop {
        Some(kind) => sim
            .inject_fault(Fault {
                motor: 3,
                time_s: 5.0,
                kind,
            })
            .expect("motor 3 exists"),
        None => {
            sim.inject_drawn_stop(3, 5.0).expect("motor 3 exists");
        }
    }
    sim.run()
}

#[test]
fn no_spin_inertia_member_flies_massless_rotors() {
    let mut family = PhysicsFamily::default();
    let mut spin = Range::Between([0.5, 2.0]);
    PhysicsMember::NoSpinInertia.restrict(&mut family, &mut spin);
    let flight = fly_hover(family, spin, Some(FaultKind::Stop), 1);
    assert!(
        flight
            .truth
            .world
            .vehicle
            .spin_inertia_kg_m2
            .iter()
            .all(|&j| j == 0.0)
    );
}

#[test]
fn a_drawn_stop_is_named_in_the_ground_truth_and_reproduced_by_its_seed() {
    let kinds: Vec<FaultKind> = (0..12)
        .map(|seed| {
            let flight = fly_hover(PhysicsFamily::default(), Range::Fixed(1.0), None, seed);
            assert_eq!(flight.truth.faults.len(), 1);
            flight.truth.faults[0].kind
        })
        .collect();
    assert!(kinds.iter().all(FaultKind::is_stop));
    assert!(kinds.iter().any(|k| *k != kinds[0]), "{kinds:?}");
    let again = fly_hover(PhysicsFamily::default(), Range::Fixed(1.0), None, 3);
    assert_eq!(again.truth.faults[0].kind, kinds[3]);
}

#[test]
fn every_stop_mode_under_either_controller_stays_flyable_and_settles() {
    let stops = [
        FaultKind::Stop,
        FaultKind::Coast,
        FaultKind::PropellerLoss,
        FaultKind::Brake {
            time_constant_s: 0.01,
        },
    ];
    for member in [PhysicsMember::Px4, PhysicsMember::Ardupilot] {
        for kind in stops {
            let mut family = PhysicsFamily::default();
            let mut spin = Range::Fixed(1.0);
            member.restrict(&mut family, &mut spin);
            let flight = fly_hover(family, spin, Some(kind), 2);
            let expected = match member {
                PhysicsMember::Ardupilot => ControllerKind::ArduPilot,
                _ => ControllerKind::Px4,
            };
            assert_eq!(flight.truth.world.controller, expected);
            for a in &flight.attitude {
                let [roll, pitch, _] = euler(a.q);
                assert!(
                    roll.abs().to_degrees() < 30.0 && pitch.abs().to_degrees() < 30.0,
                    "{member:?} {kind:?}: roll {roll} pitch {pitch}"
                );
            }
            let settled = flight
                .attitude
                .last()
                .map(|a| euler(a.q))
                .unwrap_or_default();
            assert!(
                settled[0].abs().to_degrees() < 3.0 && settled[1].abs().to_degrees() < 3.0,
                "{member:?} {kind:?}: still {settled:?} after 7 s"
            );
        }
    }
}

#[test]
fn the_ardupilot_setpoint_is_the_shaped_target_and_lags_a_step() {
    let scenario_text = "name = \"steps\"\nduration_s = 8.0\naltitude_m = 10.0\n\
        [trajectory]\nkind = \"attitude_steps\"\namplitude_deg = 20.0\nhold_s = 2.0\nrest_s = 1.0\nramp_s = 0.0\n";
    let scenario = rotorfdi_sim::Scenario::from_toml(scenario_text).expect("parses");
    let fly = |member: PhysicsMember| {
        let mut s = scenario.clone();
        s.randomization = Randomization::none();
        let mut spin = Range::Fixed(1.0);
        s.randomization.physics = PhysicsFamily::nominal();
        member.restrict(&mut s.randomization.physics, &mut spin);
        Simulation::new(
            &airframe("hexadecarotor"),
            &s,
            vec![],
            7,
            SimOptions::default(),
        )
        .expect("valid")
        .run()
    };
    // The largest setpoint change between two published setpoints: an unshaped step jumps
    // by its whole 20° at once in PX4's setpoint, ArduPilot's shaped target moves smoothly.
    let biggest_jump = |flight: &rotorfdi_sim::Flight| {
        flight
            .setpoint
            .windows(2)
            .map(|w| {
                let (a, b) = (euler(w[0].q_d), euler(w[1].q_d));
                (b[0] - a[0]).abs().max((b[1] - a[1]).abs()).to_degrees()
            })
            .fold(0.0, f64::max)
    };
    let px4 = biggest_jump(&fly(PhysicsMember::Px4));
    let ardupilot = biggest_jump(&fly(PhysicsMember::Ardupilot));
    assert!(px4 > 15.0, "PX4 setpoint jump {px4}°");
    assert!(ardupilot < 5.0, "ArduPilot shaped target jump {ardupilot}°");
}
