//! The torque-mismatch and torque-innovation columns through the public pipeline: a vehicle
//! that does what its commands ask shows none, one that does less than the airframe's model
//! says shows a mismatch but, once its flight has taught the fit, no innovation; a lost rotor
//! shows its own torque in both, and without a torque model the columns stay 0.

use crate::common::*;
use rotorfdi_residual::{
    CommandSample, Feature, PipelineConfig, PipelineEvent, ResidualPipeline, ResidualStep,
    TorqueModel, reads_commands,
};

/// A plus-frame quad: rotor 1 front, 2 right, 3 rear, 4 left; 10 rad/s² per unit thrust share
/// in roll or pitch, ±1 in yaw.
fn quad() -> TorqueModel {
    let accel = [
        [0.0, 10.0, 1.0],
        [-10.0, 0.0, -1.0],
        [0.0, -10.0, 1.0],
        [10.0, 0.0, -1.0],
    ];
    TorqueModel::new(&accel, 0.0, 0.0).unwrap()
}

/// Flies 6 s of pitch oscillation asked by the commands; from `fail_at_s` rotor 1 makes
/// nothing. Integrated at 1 kHz, sampled at 50 Hz in one control cycle's order.
fn fly(model: Option<TorqueModel>, fail_at_s: f64) -> Vec<ResidualStep> {
    fly_vehicle(model, 1.0, fail_at_s, 6.0)
}

/// [`fly`] for `duration_s`, on a vehicle that gets `gain` times the angular acceleration the
/// airframe's model says its commands make (a heavier payload, a weaker battery).
fn fly_vehicle(
    model: Option<TorqueModel>,
    gain: f64,
    fail_at_s: f64,
    duration_s: f64,
) -> Vec<ResidualStep> {
    let mut pipeline = ResidualPipeline::new(PipelineConfig::default()).unwrap();
    pipeline.set_torque_model(model);
    let (mut pitch, mut pitch_rate) = (0.0f64, -2.0 / std::f64::consts::PI);
    let mut steps = Vec::new();
    let h = 0.001;
    for k in 0..(duration_s * 1000.0) as usize {
        let t = k as f64 * h;
        let wave = 0.1 * (std::f64::consts::PI * t).sin();
        let commands = [0.5 + wave, 0.5, 0.5 - wave, 0.5];
        if k % 20 == 0 {
            pipeline.push_measured(&measured(
                t,
                euler(0.0, pitch, 0.0),
                Some([0.0, pitch_rate, 0.0]),
            ));
            pipeline.push_setpoint(&setpoint(t, euler(0.0, pitch, 0.0)));
            pipeline.push_commands(&CommandSample::new(t, &commands).unwrap());
            while let Some(event) = pipeline.poll() {
                if let PipelineEvent::Step(step) = event {
                    steps.push(step);
                }
            }
        }
        let lost = if t >= fail_at_s {
            10.0 * commands[0]
        } else {
            0.0
        };
        let accel = gain * (10.0 * (commands[0] - commands[2]) - lost);
        pitch_rate += accel * h;
        pitch += pitch_rate * h;
    }
    steps
}

/// `feature` on the steps in `[from_s, to_s)`.
fn values(steps: &[ResidualStep], feature: Feature, from_s: f64, to_s: f64) -> Vec<f32> {
    steps
        .iter()
        .filter(|s| s.time_s >= from_s && s.time_s < to_s)
        .map(|s| s.get(feature))
        .collect()
}

fn largest(steps: &[ResidualStep], feature: Feature, from_s: f64, to_s: f64) -> f32 {
    values(steps, feature, from_s, to_s)
        .iter()
        .fold(0.0, |most, v| most.max(v.abs()))
}

#[test]
fn a_vehicle_that_does_what_it_is_told_shows_no_torque_mismatch() {
    let steps = fly(Some(quad()), f64::INFINITY);
    assert!(steps.len() > 250, "{} steps", steps.len());
    for feature in Feature::TORQUE_MISMATCH {
        // The commands are one cycle old and the Euler rates a difference: a little is left
        // of an oscillation of 2 rad/s² amplitude.
        let most = largest(&steps, feature, 0.5, 6.0);
        assert!(most < 0.3, "{feature}: {most}");
    }
}

#[test]
fn a_lost_rotor_shows_its_own_torque_in_the_pitch_mismatch() {
    let steps = fly(Some(quad()), 3.0);
    let after = values(&steps, Feature::TorqueMismatch(1), 3.3, 3.6);
    // Rotor 1 (front) at about half thrust: 5 rad/s² of pitch missing, nose down.
    assert!(after.iter().all(|&m| m < -3.0), "{after:?}");
    assert!(largest(&steps, Feature::TorqueMismatch(0), 3.0, 4.0) < 0.3);
}

#[test]
fn without_a_torque_model_the_columns_are_zero_and_they_count_as_command_columns() {
    let steps = fly(None, 3.0);
    assert!(steps.iter().all(|s| s.commands.count == 4));
    for feature in Feature::TORQUE_MISMATCH {
        assert_eq!(largest(&steps, feature, 0.0, 6.0), 0.0, "{feature}");
        assert_eq!(Feature::from_name(&feature.name()), Some(feature));
        assert!(reads_commands(&[Feature::Roll, feature]));
        assert_eq!(steps[10].columns()[feature.column()], 0.0);
    }
    assert_eq!(Feature::TorqueMismatch(2).name(), "torque_mismatch_yaw");
}

#[test]
fn a_vehicle_weaker_than_its_airframe_file_shows_a_mismatch_but_no_innovation_once_learned() {
    let steps = fly_vehicle(Some(quad()), 0.6, f64::INFINITY, 30.0);
    // 40 % of a 2 rad/s² oscillation is missing against the airframe's model...
    let mismatch = largest(&steps, Feature::TorqueMismatch(1), 20.0, 30.0);
    assert!(mismatch > 0.5, "mismatch {mismatch}");
    // ...which the flight's own fit has learned.
    let innovation = largest(&steps, Feature::TorqueInnovation(1), 20.0, 30.0);
    assert!(innovation < 0.1, "innovation {innovation}");
}

#[test]
fn a_lost_rotor_shows_its_own_torque_in_the_pitch_innovation_after_the_fit_has_learned() {
    let steps = fly_vehicle(Some(quad()), 0.6, 20.0, 21.0);
    let after = values(&steps, Feature::TorqueInnovation(1), 20.3, 20.6);
    // 0.6 · 10 · (rotor 1 at about half thrust): 3 rad/s² of pitch missing, nose down.
    assert!(after.iter().all(|&m| m < -2.0), "{after:?}");
    assert!(largest(&steps, Feature::TorqueInnovation(0), 20.0, 21.0) < 0.1);
}

#[test]
fn without_a_torque_model_the_innovations_are_zero_too() {
    let steps = fly(None, 3.0);
    for feature in Feature::TORQUE_INNOVATION {
        assert_eq!(largest(&steps, feature, 0.0, 6.0), 0.0, "{feature}");
        assert_eq!(Feature::from_name(&feature.name()), Some(feature));
        assert!(reads_commands(&[Feature::Roll, feature]));
    }
    assert_eq!(
        Feature::TorqueInnovation(0).name(),
        "torque_innovation_roll"
    );
}
