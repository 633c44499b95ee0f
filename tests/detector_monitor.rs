//! The monitor end to end: samples in, events out, every time on the samples' clock.

use crate::detector_support as support;

use rotorfdi::detector::{DetectorConfig, DetectorStatus, FaultDecision, Monitor, MonitorEvent};
use rotorfdi_residual::{Attitude, MeasuredSample, PipelineConfig, SetpointSample};
use support::*;

#[derive(Debug, Clone, Copy)]
enum Sample {
    Measured(MeasuredSample),
    Setpoint(SetpointSample),
}

/// Samples of both streams exactly on the 50 Hz grid, from grid index `first`: for each
/// `(steps, roll, pitch)` segment, `steps` grid points where the setpoint is tilted by `roll`
/// and `pitch` from a level measured attitude, so the roll and pitch residuals are those values.
fn flight(first: i64, segments: &[(usize, f32, f32)]) -> Vec<Sample> {
    let mut samples = Vec::new();
    let mut k = first;
    for &(steps, roll, pitch) in segments {
        for _ in 0..steps {
            let time_s = k as f64 / RATE_HZ;
            samples.push(Sample::Measured(MeasuredSample {
                time_s,
                attitude: Attitude::Euler {
                    roll: 0.0,
                    pitch: 0.0,
                    yaw: 0.3,
                },
                body_rates: Some([0.0; 3]),
            }));
            samples.push(Sample::Setpoint(SetpointSample {
                time_s,
                attitude: Attitude::Euler {
                    roll: f64::from(roll),
                    pitch: f64::from(pitch),
                    yaw: 0.3,
                },
                thrust: None,
            }));
            k += 1;
        }
    }
    samples
}

/// Pushes every sample, polling until `None` after each push, as front ends must.
fn run(monitor: &mut Monitor, samples: &[Sample]) -> Vec<MonitorEvent> {
    let mut events = Vec::new();
    for sample in samples {
        match sample {
            Sample::Measured(m) => monitor.push_measured(m),
            Sample::Setpoint(s) => monitor.push_setpoint(s),
        }
        while let Some(event) = monitor.poll() {
            events.push(event);
        }
    }
    events
}

fn monitor(rig: &Rig) -> Monitor {
    Monitor::new(
        rig.detector(DetectorConfig::default()),
        PipelineConfig::default(),
    )
    .unwrap()
}

fn decisions(events: &[MonitorEvent]) -> Vec<FaultDecision> {
    events
        .iter()
        .filter_map(|e| match e {
            MonitorEvent::FaultDetected(d) => Some(d.clone()),
            _ => None,
        })
        .collect()
}

#[test]
fn a_fault_is_detected_with_times_on_the_vehicle_clock() {
    let rig = Rig::hexadecarotor();
    let motor = 10;
    let (roll, pitch) = rig.failure_of(motor);
    let first = 123_456;
    let quiet_steps = 50;
    let samples = flight(
        first,
        &[(quiet_steps, rig.roll_for(None), 0.0), (40, roll, pitch)],
    );
    let mut monitor = monitor(&rig);
    let events = run(&mut monitor, &samples);
    let found = decisions(&events);
    assert_eq!(found.len(), 1, "{events:?}");
    let decision = &found[0];
    assert_eq!(decision.motor, motor);
    assert_eq!(monitor.flags().mask_bits(), 1 << (motor - 1));
    assert_eq!(monitor.status(), DetectorStatus::Latched);
    let onset = first + quiet_steps as i64;
    let grid = |k: i64| k as f64 / RATE_HZ;
    assert_eq!(decision.first_evidence_time_s, grid(onset));
    assert_eq!(decision.region_confirmed_time_s, grid(onset + 4));
    assert_eq!(decision.decision_time_s, grid(onset + 6));
    // Ready came first, on the vehicle clock, once the longest window was full.
    let MonitorEvent::Ready { time_s } = events[0] else {
        panic!("{events:?}");
    };
    assert!(time_s >= grid(first + LOCATOR_WINDOW as i64 - 1));
    assert!(time_s < grid(first + LOCATOR_WINDOW as i64 + 2));
    let counters = monitor.counters();
    assert_eq!(counters.pipeline.steps, counters.detector.steps);
    assert_eq!(counters.detector.decisions, 1);
}

#[test]
fn replays_are_identical_and_a_shifted_clock_shifts_every_time() {
    let rig = Rig::hexadecarotor();
    let motor = 5;
    let (roll, pitch) = rig.failure_of(motor);
    let segments = [
        (30, rig.roll_for(None), 0.0),
        (3, roll, pitch),
        (10, rig.roll_for(None), 0.0),
        (30, roll, pitch),
    ];
    let base = run(&mut monitor(&rig), &flight(1_000, &segments));
    let again = run(&mut monitor(&rig), &flight(1_000, &segments));
    assert_eq!(base, again, "the same samples give the same events");
    // Five minutes later on the vehicle clock: same decisions, times shifted by exactly that.
    let shift_steps = 15_000;
    let shifted = run(&mut monitor(&rig), &flight(1_000 + shift_steps, &segments));
    let (a, b) = (decisions(&base), decisions(&shifted));
    assert_eq!(a.len(), 1);
    assert_eq!(b.len(), 1);
    assert_eq!(a[0].motor, b[0].motor);
    let shift_s = shift_steps as f64 / RATE_HZ;
    for (x, y) in [
        (a[0].first_evidence_time_s, b[0].first_evidence_time_s),
        (a[0].region_confirmed_time_s, b[0].region_confirmed_time_s),
        (a[0].decision_time_s, b[0].decision_time_s),
    ] {
        assert!((y - x - shift_s).abs() < 1e-9, "{x} -> {y}");
    }
    // The three-step blip did not count: evidence starts with the long fault segment.
    assert_eq!(a[0].first_evidence_time_s, (1_000 + 43) as f64 / RATE_HZ);
}

#[test]
fn step_events_come_first_and_see_the_state_after_their_step() {
    let rig = Rig::hexadecarotor();
    let motor = 2;
    let mut monitor = monitor(&rig);
    monitor.set_step_events(true);
    let samples = flight(
        0,
        &[
            (20, rig.roll_for(None), 0.0),
            (
                20,
                rig.roll_for(Some(rig.region_of(motor))),
                rig.pitch_for(motor),
            ),
        ],
    );
    let mut steps = 0;
    let mut last_step_time = None;
    let mut saw_ready = false;
    for sample in &samples {
        match sample {
            Sample::Measured(m) => monitor.push_measured(m),
            Sample::Setpoint(s) => monitor.push_setpoint(s),
        }
        while let Some(event) = monitor.poll() {
            match event {
                MonitorEvent::Step(step) => {
                    steps += 1;
                    last_step_time = Some(step.time_s);
                    let detector = monitor.detector();
                    if saw_ready && detector.status() == DetectorStatus::Ready {
                        // Watching: the region model ran on this step. Locating: the locator.
                        let ran = match detector.confirmed_region() {
                            None => detector.region_probabilities_time_s(),
                            Some(_) => detector.locator_probabilities_time_s(),
                        };
                        assert_eq!(ran, Some(step.time_s));
                    }
                }
                MonitorEvent::Ready { time_s } => {
                    assert_eq!(Some(time_s), last_step_time, "Ready follows its step");
                    saw_ready = true;
                }
                MonitorEvent::FaultDetected(d) => {
                    assert_eq!(Some(d.decision_time_s), last_step_time);
                    assert_eq!(d.motor, motor);
                }
                MonitorEvent::RegionConfirmed { time_s, .. }
                | MonitorEvent::InputsChanged { time_s, .. }
                | MonitorEvent::RegionReleased { time_s, .. } => {
                    assert_eq!(Some(time_s), last_step_time);
                }
                MonitorEvent::SegmentReset { .. } => panic!("no gaps in this flight"),
                MonitorEvent::SeverityEstimated(_) => {
                    panic!("no commands and no airframe: no severity estimate")
                }
            }
        }
    }
    assert!(saw_ready);
    assert_eq!(steps as u64, monitor.counters().pipeline.steps);
    assert!(monitor.flags().is_failed(motor));
}

#[test]
fn a_gap_resets_the_segment_and_the_windows_refill() {
    let rig = Rig::hexadecarotor();
    let motor = 15;
    let (roll, pitch) = rig.failure_of(motor);
    let mut monitor = monitor(&rig);
    // Four fault steps after the windows are full: one vote short of a confirmation.
    let mut samples = flight(0, &[(20, rig.roll_for(None), 0.0), (4, roll, pitch)]);
    // One second of silence on both streams, then the fault again.
    samples.extend(flight(24 + 50, &[(30, roll, pitch)]));
    let events = run(&mut monitor, &samples);
    let resets: Vec<usize> = events
        .iter()
        .enumerate()
        .filter(|(_, e)| matches!(e, MonitorEvent::SegmentReset { .. }))
        .map(|(i, _)| i)
        .collect();
    assert_eq!(resets.len(), 1, "{events:?}");
    let after = &events[resets[0] + 1..];
    let MonitorEvent::Ready { time_s: ready } = after[0] else {
        panic!("{after:?}");
    };
    let restart = (24 + 50) as f64 / RATE_HZ;
    assert!(ready >= restart + (LOCATOR_WINDOW - 1) as f64 / RATE_HZ - 1e-9);
    let found = decisions(after);
    assert_eq!(found.len(), 1);
    assert!(
        found[0].first_evidence_time_s >= ready,
        "votes from before the gap are forgotten"
    );
    assert_eq!(found[0].motor, motor);
}

#[test]
fn reset_clears_flags_and_streams() {
    let rig = Rig::hexadecarotor();
    let motor = 7;
    let (roll, pitch) = rig.failure_of(motor);
    let mut monitor = monitor(&rig);
    let events = run(&mut monitor, &flight(0, &[(30, roll, pitch)]));
    assert_eq!(decisions(&events).len(), 1);
    assert!(monitor.flags().any());
    let steps_before = monitor.counters().pipeline.steps;
    monitor.reset();
    assert!(!monitor.flags().any());
    assert_eq!(monitor.status(), DetectorStatus::NoData);
    assert_eq!(monitor.poll(), None);
    // Earlier timestamps are fine after a reset: the streams were forgotten.
    let events = run(&mut monitor, &flight(0, &[(30, roll, pitch)]));
    assert_eq!(decisions(&events).len(), 1);
    assert!(
        monitor.counters().pipeline.steps > steps_before,
        "counters are kept"
    );
    let detector = monitor.into_detector();
    assert!(detector.flags().is_failed(motor));
}
