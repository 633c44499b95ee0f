//! Abrupt yaw-setpoint steps: the randomization that puts heading jumps into flights.

use crate::common;

use common::{clean_hover, euler, wrap};
use rotorfdi_sim::{Range, Scenario, SimOptions, Simulation};

fn fly(scenario: &Scenario) -> rotorfdi_sim::Flight {
    Simulation::new(
        &common::airframe("hexadecarotor"),
        scenario,
        Vec::new(),
        7,
        SimOptions::default(),
    )
    .expect("flight sets up")
    .run()
}

#[test]
fn yaw_setpoint_steps_jump_the_published_heading_and_leave_other_draws_alone() {
    let plain = clean_hover(20.0);
    let mut stepped = plain.clone();
    stepped.randomization.yaw_setpoint_steps_per_minute = Range::Fixed(6.0);
    stepped.randomization.yaw_setpoint_step_deg = Range::Fixed(60.0);
    let (a, b) = (fly(&plain), fly(&stepped));
    assert!(a.truth.world.yaw_setpoint_steps.is_empty());
    let steps = &b.truth.world.yaw_setpoint_steps;
    assert!(!steps.is_empty(), "6 per minute over 20 s drew no step");
    let first = steps[0];
    assert!((first.delta_rad.abs() - 60f64.to_radians()).abs() < 1e-12);
    assert_eq!(a.truth.boot_offset_us, b.truth.boot_offset_us);

    let flight_time = |t_us: u64| (t_us - b.truth.boot_offset_us) as f64 * 1e-6;
    let before: Vec<_> = b
        .setpoint
        .iter()
        .filter(|s| flight_time(s.timestamp_us) < first.time_s)
        .collect();
    let unstepped: Vec<_> = a.setpoint.iter().take(before.len()).collect();
    assert_eq!(before, unstepped, "setpoints before the first step changed");

    let yaw_at = |limit_s: f64| {
        let s = b
            .setpoint
            .iter()
            .find(|s| flight_time(s.timestamp_us) >= limit_s)
            .expect("a setpoint after the step");
        euler(s.q_d)[2]
    };
    let last_before = euler(before.last().expect("setpoints before the step").q_d)[2];
    let jump = wrap(yaw_at(first.time_s + 0.05) - last_before);
    assert!(
        (jump - first.delta_rad).abs() < 5f64.to_radians(),
        "setpoint yaw moved {jump} rad across the step, expected {}",
        first.delta_rad
    );
}

#[test]
fn yaw_setpoint_step_size_beyond_half_a_turn_is_rejected() {
    let text = "name = \"h\"\nduration_s = 10.0\naltitude_m = 10.0\n[trajectory]\nkind = \"hold\"\n\
                [randomization]\nyaw_setpoint_step_deg = [10.0, 200.0]\n";
    let error = Scenario::from_toml(text).expect_err("200 degrees accepted");
    assert!(
        error.to_string().contains("yaw_setpoint_step_deg"),
        "error does not name the field: {error}"
    );
}
