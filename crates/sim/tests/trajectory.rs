//! The path setpoint's moving average: the trajectory generator's jerk limit.

use crate::common;

use rotorfdi_sim::control::Setpoint;
use rotorfdi_sim::mission::MissionPlan;
use rotorfdi_sim::{Randomization, Scenario, SimOptions, Simulation};

fn waypoint_plan(smoothing_s: f64) -> MissionPlan {
    let mut scenario = Scenario::from_file(&common::sim_dir().join("scenarios/waypoints.toml"))
        .expect("shipped scenario loads");
    scenario.randomization = Randomization::none();
    let simulation = Simulation::new(
        &common::airframe("hexadecarotor"),
        &scenario,
        Vec::new(),
        3,
        SimOptions::default(),
    )
    .expect("flight sets up");
    let mut plan = simulation.truth().plan.clone();
    plan.smoothing_s = smoothing_s;
    plan
}

fn velocity_and_acceleration(plan: &MissionPlan, t: f64) -> (f64, f64) {
    match plan.setpoint(t) {
        Setpoint::Position {
            velocity,
            acceleration,
            ..
        } => (velocity.norm(), acceleration.norm()),
        Setpoint::Attitude { .. } => panic!("waypoints fly position setpoints"),
    }
}

/// Largest change of the setpoint speed and of the feed-forward acceleration between
/// consecutive 10 ms samples over the first 20 s.
fn largest_changes(plan: &MissionPlan) -> (f64, f64) {
    let samples: Vec<_> = (0..2000)
        .map(|i| velocity_and_acceleration(plan, i as f64 * 0.01))
        .collect();
    samples.windows(2).fold((0.0, 0.0), |(dv, da), w| {
        (
            f64::max(dv, (w[1].0 - w[0].0).abs()),
            f64::max(da, (w[1].1 - w[0].1).abs()),
        )
    })
}

#[test]
fn smoothing_limits_the_jerk_of_the_waypoint_path() {
    let tau = 0.5;
    let (_, da) = largest_changes(&waypoint_plan(tau));
    // 1.5 m/s² reached in τ: at most 1.5 / τ · 10 ms per sample (plus the corner's turn).
    assert!(
        da <= 2.0 * 1.5 / tau * 0.01 + 1e-6,
        "acceleration moved {da} m/s² in 10 ms"
    );
    // The raw path's speed has kinks, and its acceleration feed-forward is zero throughout.
    let raw = waypoint_plan(0.0);
    let (dv_raw, da_raw) = largest_changes(&raw);
    assert!(dv_raw > 0.0 && da_raw == 0.0, "raw path {dv_raw} {da_raw}");
}

#[test]
fn smoothed_path_follows_the_raw_one_a_half_width_behind() {
    let (raw, smooth) = (waypoint_plan(0.0), waypoint_plan(0.6));
    let position = |plan: &MissionPlan, t: f64| match plan.setpoint(t) {
        Setpoint::Position { position, .. } => position,
        Setpoint::Attitude { .. } => panic!("waypoints fly position setpoints"),
    };
    for t in [8.0, 12.0, 20.0] {
        let gap = (position(&smooth, t) - position(&raw, t - 0.3)).norm();
        assert!(gap < 0.1, "at {t} s the smoothed path is {gap} m off");
    }
}

fn shipped_plan(name: &str, seed: u64) -> MissionPlan {
    let scenario = Scenario::from_file(&common::sim_dir().join(format!("scenarios/{name}.toml")))
        .expect("shipped scenario loads");
    Simulation::new(
        &common::airframe("hexadecarotor"),
        &scenario,
        Vec::new(),
        seed,
        SimOptions::default(),
    )
    .expect("flight sets up")
    .truth()
    .plan
    .clone()
}

fn attitude_at(plan: &MissionPlan, t: f64) -> nalgebra::Vector3<f64> {
    match plan.setpoint(t) {
        Setpoint::Attitude { euler, .. } => euler,
        Setpoint::Position { .. } => panic!("attitude steps fly attitude setpoints"),
    }
}

#[test]
fn an_offboard_stream_is_sampled_and_held_and_its_steps_turn_the_heading() {
    let plan = shipped_plan("offboard_attitude", 4);
    let rotorfdi_sim::mission::Mission::AttitudeSteps { hold_period_s, .. } = plan.mission else {
        panic!("offboard_attitude flies attitude steps");
    };
    assert!((0.02..=0.2).contains(&hold_period_s), "{hold_period_s}");
    // Within one hold period the setpoint does not move; across the flight it does, in
    // heading too.
    let mut moved = 0;
    let mut headings = Vec::new();
    for k in 0..((plan.duration_s - 1.0) / hold_period_s) as usize {
        let start = k as f64 * hold_period_s;
        let a = attitude_at(&plan, start + 0.1 * hold_period_s);
        let b = attitude_at(&plan, start + 0.9 * hold_period_s);
        assert_eq!(a, b, "the held setpoint moved within period {k}");
        moved += usize::from(attitude_at(&plan, start + hold_period_s + 1e-6) != b);
        headings.push(a.z);
    }
    assert!(moved > 10, "only {moved} changes");
    let spread = headings.iter().fold(f64::MIN, |m, &h| m.max(h))
        - headings.iter().fold(f64::MAX, |m, &h| m.min(h));
    assert!(spread.to_degrees() > 5.0, "heading spread {spread} rad");
}

#[test]
fn a_stick_slam_is_a_step_not_a_ramp() {
    // Find a seed whose ramp is drawn at the short end, then look at one change of level.
    let plan = (0..20)
        .map(|seed| shipped_plan("stick_slams", seed))
        .find(|p| matches!(p.mission, rotorfdi_sim::mission::Mission::AttitudeSteps { ramp_s, .. } if ramp_s < 0.01))
        .expect("some seed draws a ramp under 10 ms");
    let rotorfdi_sim::mission::Mission::AttitudeSteps { steps, .. } = &plan.mission else {
        unreachable!()
    };
    let first = steps[0];
    let before = attitude_at(&plan, first.start_s - 0.02);
    let after = attitude_at(&plan, first.start_s + 0.02);
    let jump = (after.x - before.x).abs().max((after.y - before.y).abs());
    assert!(
        jump.to_degrees() >= 14.0,
        "a {jump} rad change in 40 ms is not a slam"
    );
}
