//! Feature values: known attitudes, wrapping, rates, and resampling onto the grid.

use crate::common;

use common::*;
use rotorfdi_residual::{
    Attitude, Feature, MeasuredSample, PipelineConfig, ResidualStep, SetpointSample,
    attitude::euler_to_quaternion, residuals_of, residuals_with_counters,
};
use std::f64::consts::PI;

const RATE: f64 = 50.0;

/// Constant measured and setpoint attitudes for one second; the steps.
fn constant_pair(measured_att: Attitude, setpoint_att: Attitude) -> Vec<ResidualStep> {
    let m: Vec<MeasuredSample> = times(0.0, 1.0, 250.0, 0.0)
        .into_iter()
        .map(|t| measured(t, measured_att, Some([0.0; 3])))
        .collect();
    let s: Vec<SetpointSample> = times(0.0, 1.0, 50.0, 0.0)
        .into_iter()
        .map(|t| setpoint(t, setpoint_att))
        .collect();
    let events = residuals_of(&m, &s, PipelineConfig::default()).unwrap();
    assert!(resets(&events).is_empty());
    let steps = steps(&events);
    assert!(steps.len() >= 45, "only {} steps", steps.len());
    steps
}

/// Checks the six residual columns.
fn assert_features(step: &ResidualStep, want: [f64; 6], tolerance: f64) {
    for (feature, want) in Feature::RESIDUALS.into_iter().zip(want) {
        let got = step.get(feature) as f64;
        assert!(
            (got - want).abs() < tolerance,
            "{feature} at {}: got {got}, want {want}",
            step.time_s
        );
    }
}

#[test]
fn known_attitudes_give_signed_residuals() {
    let ten = 10f64.to_radians();
    let level = euler(0.0, 0.0, 0.0);
    // Rolled 10° right side down against a level setpoint: residual −10°.
    for step in constant_pair(euler(ten, 0.0, 0.0), level) {
        assert_features(&step, [-ten, 0.0, 0.0, 0.0, 0.0, 0.0], 1e-6);
    }
    // Nose 5° up against level: pitch residual −5°.
    let five = 5f64.to_radians();
    for step in constant_pair(euler(0.0, five, 0.0), level) {
        assert_features(&step, [0.0, -five, 0.0, 0.0, 0.0, 0.0], 1e-6);
    }
    // Setpoint asks for 10° right roll, vehicle level: +10°. Quaternion input.
    let asked = Attitude::Quaternion(euler_to_quaternion(ten, 0.0, 0.0).map(|c| 2.5 * c));
    for step in constant_pair(level, asked) {
        assert_features(&step, [ten, 0.0, 0.0, 0.0, 0.0, 0.0], 1e-6);
    }
}

#[test]
fn yaw_residual_wraps_across_pi() {
    let deg = |d: f64| d.to_radians();
    for step in constant_pair(euler(0.0, 0.0, deg(-179.0)), euler(0.0, 0.0, deg(179.0))) {
        assert_features(&step, [0.0, 0.0, deg(-2.0), 0.0, 0.0, 0.0], 1e-6);
    }
    for step in constant_pair(euler(0.0, 0.0, deg(179.0)), euler(0.0, 0.0, deg(-179.0))) {
        assert_features(&step, [0.0, 0.0, deg(2.0), 0.0, 0.0, 0.0], 1e-6);
    }
}

/// Body rates that produce Euler rates (0, 0, ψ̇) at constant roll and pitch
/// (inverse of eq. 10-11).
fn body_rates_for_yaw_rate(roll: f64, pitch: f64, yaw_rate: f64) -> [f64; 3] {
    [
        -pitch.sin() * yaw_rate,
        roll.sin() * pitch.cos() * yaw_rate,
        roll.cos() * pitch.cos() * yaw_rate,
    ]
}

/// Both streams follow the same constant-rate yaw (crossing ±π) at a constant
/// tilt; returns the steps.
fn same_motion(roll: f64, pitch: f64, with_gyro: bool) -> Vec<ResidualStep> {
    let (yaw0, yaw_rate) = (2.8, 0.8);
    let yaw_at = |t: f64| yaw0 + yaw_rate * t;
    let gyro = body_rates_for_yaw_rate(roll, pitch, yaw_rate);
    let m: Vec<MeasuredSample> = times(0.0, 2.0, 250.0, 0.0008)
        .into_iter()
        .map(|t| measured(t, euler(roll, pitch, yaw_at(t)), with_gyro.then_some(gyro)))
        .collect();
    let s: Vec<SetpointSample> = times(0.0, 2.0, 50.0, 0.005)
        .into_iter()
        .map(|t| setpoint(t, euler(roll, pitch, yaw_at(t))))
        .collect();
    let events = residuals_of(&m, &s, PipelineConfig::default()).unwrap();
    assert!(resets(&events).is_empty());
    let steps = steps(&events);
    assert!(steps.len() >= 95, "only {} steps", steps.len());
    assert!(
        steps.iter().any(|s| yaw_at(s.time_s) > PI),
        "the motion must cross the ±π seam"
    );
    steps
}

#[test]
fn constant_rate_rotation_followed_by_setpoint_has_zero_rate_residual() {
    let steps = same_motion(0.1, 0.2, true);
    // First step of the segment: the setpoint derivative is defined as 0, the
    // gyro-derived measured yaw rate is not.
    assert_features(&steps[0], [0.0, 0.0, 0.0, 0.0, 0.0, -0.8], 1e-5);
    for step in &steps[1..] {
        assert_features(step, [0.0; 6], 1e-5);
    }
}

#[test]
fn setpoint_rate_columns_carry_the_setpoints_euler_rates_not_a_residual() {
    // Vehicle and setpoint turn together: every rate residual is 0, yet the
    // setpoint's own yaw rate is 0.8 rad/s (0 on the segment's first step, which
    // has no predecessor), also across the ±π seam.
    let steps = same_motion(0.1, 0.2, true);
    assert_eq!(steps[0].get(Feature::YawSetpointRate), 0.0);
    for step in &steps[1..] {
        let got = [
            Feature::RollSetpointRate,
            Feature::PitchSetpointRate,
            Feature::YawSetpointRate,
        ]
        .map(|f| step.get(f) as f64);
        for (got, want) in got.into_iter().zip([0.0, 0.0, 0.8]) {
            assert!(
                (got - want).abs() < 1e-5,
                "at {}: {got} vs {want}",
                step.time_s
            );
        }
    }
    // A vehicle held level against that turning setpoint: the yaw-rate residual
    // equals the setpoint rate, which only the setpoint column tells apart from
    // a vehicle that turned the other way under a still setpoint.
    let m: Vec<MeasuredSample> = times(0.0, 1.0, 250.0, 0.0)
        .into_iter()
        .map(|t| measured(t, euler(0.0, 0.0, 0.0), Some([0.0; 3])))
        .collect();
    let s: Vec<SetpointSample> = times(0.0, 1.0, 50.0, 0.0)
        .into_iter()
        .map(|t| setpoint(t, euler(0.0, 0.0, 0.5 * t)))
        .collect();
    let moved_setpoint = steps_of(&m, &s);
    let m: Vec<MeasuredSample> = times(0.0, 1.0, 250.0, 0.0)
        .into_iter()
        .map(|t| measured(t, euler(0.0, 0.0, -0.5 * t), Some([0.0, 0.0, -0.5])))
        .collect();
    let s: Vec<SetpointSample> = times(0.0, 1.0, 50.0, 0.0)
        .into_iter()
        .map(|t| setpoint(t, euler(0.0, 0.0, 0.0)))
        .collect();
    let moved_vehicle = steps_of(&m, &s);
    for (a, b) in moved_setpoint[1..].iter().zip(&moved_vehicle[1..]) {
        assert!((a.get(Feature::YawRate) - b.get(Feature::YawRate)).abs() < 1e-5);
        assert!((a.get(Feature::YawSetpointRate) - 0.5).abs() < 1e-5);
        assert_eq!(b.get(Feature::YawSetpointRate), 0.0);
    }
}

fn steps_of(m: &[MeasuredSample], s: &[SetpointSample]) -> Vec<ResidualStep> {
    let events = residuals_of(m, s, PipelineConfig::default()).unwrap();
    assert!(resets(&events).is_empty());
    steps(&events)
}

#[test]
fn without_gyro_measured_rates_fall_back_to_differencing() {
    let steps = same_motion(0.1, 0.2, false);
    // Both derivatives are backward differences, both 0 on the first step.
    for step in &steps {
        assert_features(step, [0.0; 6], 1e-5);
    }
}

#[test]
fn gyro_rates_are_transformed_not_copied() {
    // Tilted vehicle spinning about world down: the body rates differ from the
    // Euler rates, and only the correctly transformed ones cancel the setpoint.
    let (roll, pitch) = (0.4, -0.3);
    let gyro = body_rates_for_yaw_rate(roll, pitch, 0.8);
    assert!((gyro[2] - 0.8).abs() > 0.05 && gyro[0].abs() > 0.05);
    let steps = same_motion(roll, pitch, true);
    assert!(
        steps[1..]
            .iter()
            .all(|s| s.get(Feature::YawRate).abs() < 1e-5)
    );
}

#[test]
fn jittered_250hz_and_20hz_streams_land_on_an_exact_50hz_grid() {
    let (roll0, roll_rate) = (0.1, 0.2);
    let (yaw0, yaw_rate) = (-0.3, 0.5);
    let m_times = times(0.0013, 3.0, 250.0, 0.0015);
    let s_times = times(0.0071, 3.0, 20.0, 0.01);
    let m: Vec<MeasuredSample> = m_times
        .iter()
        .map(|&t| {
            measured(
                t,
                euler(roll0 + roll_rate * t, 0.0, 0.0),
                Some([roll_rate, 0.0, 0.0]),
            )
        })
        .collect();
    // Setpoints as non-unit quaternions: normalised on arrival.
    let s: Vec<SetpointSample> = s_times
        .iter()
        .map(|&t| {
            let q = euler_to_quaternion(0.0, 0.0, yaw0 + yaw_rate * t);
            setpoint(t, Attitude::Quaternion(q.map(|c| 0.7 * c)))
        })
        .collect();
    let (events, counters) = residuals_with_counters(&m, &s, PipelineConfig::default()).unwrap();
    assert!(resets(&events).is_empty());
    let steps = steps(&events);

    let first_k = (m_times[0].max(s_times[0]) * RATE).ceil() as i64;
    let last_k = (m_times.last().unwrap().min(*s_times.last().unwrap()) * RATE).floor() as i64;
    assert_eq!(steps.len() as i64, last_k - first_k + 1);
    assert_eq!(counters.steps, steps.len() as u64);
    assert_eq!(grid_index(steps[0].time_s, RATE), first_k);
    assert_contiguous(&steps, RATE);

    for (i, step) in steps.iter().enumerate() {
        let t = step.time_s;
        assert_eq!(t, (first_k + i as i64) as f64 / RATE);
        let setpoint_yaw_rate = if i == 0 { 0.0 } else { yaw_rate };
        assert_features(
            step,
            [
                -(roll0 + roll_rate * t),
                0.0,
                yaw0 + yaw_rate * t,
                -roll_rate,
                0.0,
                setpoint_yaw_rate,
            ],
            2e-6,
        );
    }
}

#[test]
fn grid_is_aligned_to_absolute_time_not_first_sample() {
    let config = PipelineConfig {
        rate_hz: 40.0,
        max_gap_s: 0.2,
        ..PipelineConfig::default()
    };
    let m: Vec<MeasuredSample> = times(100.0123, 101.0, 130.0, 0.001)
        .into_iter()
        .map(|t| measured(t, euler(0.0, 0.0, 0.0), None))
        .collect();
    let s: Vec<SetpointSample> = times(100.0301, 101.0, 17.0, 0.002)
        .into_iter()
        .map(|t| setpoint(t, euler(0.0, 0.0, 0.0)))
        .collect();
    let steps = steps(&residuals_of(&m, &s, config).unwrap());
    assert_eq!(
        grid_index(steps[0].time_s, 40.0),
        (100.0301f64 * 40.0).ceil() as i64
    );
    assert_contiguous(&steps, 40.0);
}

#[test]
fn the_setpoint_tilt_columns_carry_the_asked_roll_and_pitch() {
    let (roll, pitch) = (12f64.to_radians(), -7f64.to_radians());
    for step in constant_pair(euler(0.0, 0.0, 0.0), euler(roll, pitch, 0.5)) {
        assert!((step.get(Feature::RollSetpoint) as f64 - roll).abs() < 1e-6);
        assert!((step.get(Feature::PitchSetpoint) as f64 - pitch).abs() < 1e-6);
    }
}

/// A vehicle that follows a sinusoidal roll setpoint `lag_s` late: the steps.
fn lagging_roll(lag_s: f64, disturbance_from_s: f64, seconds: f64) -> Vec<ResidualStep> {
    let angle = |t: f64| 0.3 * (0.9 * t).sin() + 0.2 * (2.3 * t).sin();
    let m: Vec<MeasuredSample> = times(0.0, seconds, 250.0, 0.0)
        .into_iter()
        .map(|t| {
            let push = if t >= disturbance_from_s { 0.05 } else { 0.0 };
            measured(t, euler(angle(t - lag_s) - push, 0.0, 0.0), None)
        })
        .collect();
    let s: Vec<SetpointSample> = times(0.0, seconds, 50.0, 0.0)
        .into_iter()
        .map(|t| setpoint(t, euler(angle(t), 0.0, 0.0)))
        .collect();
    steps(&residuals_of(&m, &s, PipelineConfig::default()).unwrap())
}

#[test]
fn the_innovation_drops_what_a_controller_lag_explains_and_keeps_a_disturbance() {
    let steps = lagging_roll(0.12, 40.0, 41.0);
    let late = |from: f64, to: f64, feature: Feature| {
        steps
            .iter()
            .filter(|s| (from..to).contains(&s.time_s))
            .map(|s| (s.get(feature) as f64).abs())
            .fold(0.0, f64::max)
    };
    // After the fit has seen half a minute of the lag, the residual swings by tenths of a
    // radian and its innovation by thousandths.
    let (residual, innovation) = (
        late(30.0, 40.0, Feature::Roll),
        late(30.0, 40.0, Feature::RollInnovation),
    );
    assert!(residual > 0.03, "residual {residual}");
    assert!(
        innovation < 0.1 * residual,
        "innovation {innovation} of {residual}"
    );
    // A 0.05 rad push the setpoint does not explain comes through nearly whole.
    let pushed = late(40.1, 40.5, Feature::RollInnovation);
    assert!(pushed > 0.04, "innovation after the push {pushed}");
}
