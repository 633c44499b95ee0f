//! The region model's staggered-stream mode (`region_stream_spacing`) inside the cascade:
//! spacing 1 must be the window mode exactly, and any spacing must restart cleanly.

use crate::detector_support as support;

use rotorfdi::detector::{Detector, DetectorConfig, DetectorEvent};
use support::*;

fn with_spacing(spacing: u32) -> DetectorConfig {
    DetectorConfig {
        region_stream_spacing: spacing,
        ..DetectorConfig::default()
    }
}

/// A wavering fault-free stretch, then a failure of `motor` held to the end. The roll wobbles
/// between "no fault" and a weak region so the region model's outputs differ step to step.
fn residuals(rig: &Rig, motor: usize, steps: usize, fail_at: usize) -> Vec<(f32, f32)> {
    let region = rig.region_of(motor);
    let quiet = rig.roll_for(None);
    let weak = rig.roll_between(region, 0.4);
    (0..steps)
        .map(|k| {
            if k >= fail_at {
                (rig.roll_for(Some(region)), rig.pitch_for(motor))
            } else {
                let wobble = ((k as f32) * 0.37).sin() * 0.5 + 0.5;
                (quiet + (weak - quiet) * wobble * 0.3, 0.0)
            }
        })
        .collect()
}

/// Every event, and the region probabilities after every step.
fn run(
    detector: &mut Detector,
    residuals: &[(f32, f32)],
) -> (Vec<(usize, DetectorEvent)>, Vec<Vec<f32>>) {
    let mut events = Vec::new();
    let mut probabilities = Vec::new();
    for (k, &(roll, pitch)) in residuals.iter().enumerate() {
        for event in feed(detector, k, roll, pitch) {
            events.push((k, event));
        }
        probabilities.push(detector.region_probabilities().to_vec());
    }
    (events, probabilities)
}

fn decided_motor(events: &[(usize, DetectorEvent)]) -> Option<(usize, usize)> {
    events.iter().find_map(|(k, e)| match e {
        DetectorEvent::FaultDetected(d) => Some((*k, d.motor)),
        _ => None,
    })
}

#[test]
fn spacing_one_makes_the_window_modes_decisions_bit_for_bit() {
    let rig = Rig::hexadecarotor();
    let flight = residuals(&rig, 7, 420, 300);
    let (window_events, window_probabilities) = run(&mut rig.detector(with_spacing(0)), &flight);
    let (stream_events, stream_probabilities) = run(&mut rig.detector(with_spacing(1)), &flight);
    assert_eq!(decided_motor(&window_events).map(|(_, m)| m), Some(7));
    assert_eq!(stream_events, window_events);
    assert_eq!(stream_probabilities, window_probabilities);
}

#[test]
fn lstm_steps_count_what_each_mode_computes() {
    let rig = Rig::hexadecarotor();
    // Fault-free, so the region model runs on every ready step and no locator runs.
    let quiet = vec![(rig.roll_for(None), 0.0); 400];
    let mut window = rig.detector(with_spacing(0));
    let mut streams = rig.detector(with_spacing(26));
    run(&mut window, &quiet);
    run(&mut streams, &quiet);
    let (w, s) = (window.counters(), streams.counters());
    assert_eq!(w.region_runs, s.region_runs);
    assert_eq!(w.lstm_steps, w.region_runs * REGION_WINDOW as u64);
    // Streams advance on every step (filling included), ⌈(W + 25) / 26⌉ of them.
    let per_step = (REGION_WINDOW as u64 + 25).div_ceil(26);
    assert_eq!(s.lstm_steps, 400 * per_step);
    // The test models' window is short (4 steps), so the saving here is only 2 vs 4 per step;
    // with the shipped 130-step window and spacing 26 it is 6 vs 130.
    assert!(s.lstm_steps < w.lstm_steps, "{s:?} vs {w:?}");
}

#[test]
fn wide_spacing_still_decides_and_restarts_with_the_segment() {
    let rig = Rig::hexadecarotor();
    let flight = residuals(&rig, 3, 420, 300);
    let mut detector = rig.detector(with_spacing(26));
    let (events, _) = run(&mut detector, &flight);
    let (step, motor) = decided_motor(&events).expect("a decision");
    assert_eq!(motor, 3);
    assert!(step >= 300, "decided at step {step}, before the failure");

    // After a reset the streams start over: the same flight gives the same events again.
    detector.reset();
    let (again, _) = run(&mut detector, &flight);
    assert_eq!(again, events);
}

#[test]
fn set_config_switches_between_window_and_streams() {
    let rig = Rig::hexadecarotor();
    let flight = residuals(&rig, 12, 420, 300);
    let (reference, _) = run(&mut rig.detector(with_spacing(1)), &flight);
    let mut detector = rig.detector(with_spacing(0));
    detector.set_config(with_spacing(1)).unwrap();
    assert_eq!(run(&mut detector, &flight).0, reference);
    detector.set_config(with_spacing(0)).unwrap();
    assert_eq!(run(&mut detector, &flight).0, reference);
}
