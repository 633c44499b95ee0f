//! A simulated flight replayed from its MCAP file decides exactly what the in-memory flight
//! decides when fed the way `rotorfdi::eval` feeds it: one pipeline, whichever way in.

use crate::replay_support;

use std::io::Cursor;

use replay_support::*;
use rotorfdi::feed::{drive, seconds, sim_samples};
use rotorfdi::replay::{FileStatus, ReplayEvent, ReplayOptions, replay_bytes};
use rotorfdi::{Monitor, MonitorEvent};
use rotorfdi_sim::Flight;

const MOTOR: usize = 8;
const FAULT_S: f64 = 15.0;

/// Events and steps the way the evaluation harness gets them: the in-memory flight's samples.
fn in_memory(
    prototype: &Monitor,
    flight: &Flight,
) -> (
    Vec<ReplayEvent>,
    Vec<(f64, [f32; rotorfdi_residual::FEATURE_COUNT])>,
) {
    let mut monitor = prototype.clone();
    monitor.reset();
    monitor.set_step_events(true);
    let mut events = Vec::new();
    let mut steps = Vec::new();
    drive(&mut monitor, &sim_samples(flight), |event| {
        if let MonitorEvent::Step(step) = &event {
            steps.push((step.time_s, step.features));
        }
        events.extend(ReplayEvent::from_monitor(&event));
    });
    (events, steps)
}

fn decisions(events: &[ReplayEvent]) -> Vec<(usize, usize, f64, f64, f64)> {
    events
        .iter()
        .filter_map(|e| match e {
            ReplayEvent::FaultDetected {
                motor,
                region,
                first_evidence_time_s,
                region_confirmed_time_s,
                decision_time_s,
                ..
            } => Some((
                *motor,
                *region,
                *first_evidence_time_s,
                *region_confirmed_time_s,
                *decision_time_s,
            )),
            _ => None,
        })
        .collect()
}

#[test]
fn replayed_sim_log_decides_like_the_in_memory_flight() {
    let flight = orbit_with_stop(MOTOR, FAULT_S, 3);
    let bytes = rotorfdi_sim::log::write_mcap(&flight, Cursor::new(Vec::new()))
        .unwrap()
        .into_inner();
    let monitor = throwaway_monitor();

    let from_file = replay_bytes("sim.mcap", &bytes, &monitor, ReplayOptions::default()).unwrap();
    assert_eq!(from_file.summary.status, FileStatus::Replayed);
    let replay = from_file.replay.as_ref().unwrap();
    let (events, steps) = in_memory(&monitor, &flight);

    // The comparison must not be vacuous: these models do decide on this flight.
    let expected = decisions(&events);
    assert!(
        !expected.is_empty(),
        "the throwaway models never decided: {events:?}"
    );
    assert_eq!(decisions(&replay.events), expected);
    // Every event kind at the same vehicle time, in the same order.
    let kinds_times = |events: &[ReplayEvent]| {
        events
            .iter()
            .map(|e| (e.kind(), e.vehicle_time_s()))
            .collect::<Vec<_>>()
    };
    assert_eq!(kinds_times(&replay.events), kinds_times(&events));

    // The same grid steps; features differ only by the log's f32 storage.
    assert_eq!(replay.trace.steps.len(), steps.len());
    for (record, (time_s, features)) in replay.trace.steps.iter().zip(&steps) {
        assert_eq!(record.time_s, *time_s);
        for (a, b) in record.features.iter().zip(features) {
            assert!((a - b).abs() < 1e-4, "{time_s}: {a} vs {b}");
        }
    }

    // The log's fault event became a marker naming the motor, at the injected time.
    let marker = &from_file.summary.markers[..];
    assert_eq!(marker.len(), 1, "{marker:?}");
    assert_eq!(marker[0].motor, Some(MOTOR));
    let injected = seconds(flight.truth.timestamp_us(FAULT_S));
    assert!((marker[0].time_s - injected).abs() < 1e-9);
    let (before, after) = marker[0].jump_deg().unwrap();
    assert!(before.is_finite() && after.is_finite());

    // The sim publishes gyro rates with every attitude sample, and the conversion keeps them.
    assert_eq!(from_file.input.with_body_rates, flight.attitude.len());
    assert_eq!(from_file.input.attitude.samples, flight.attitude.len());
    assert_eq!(from_file.input.setpoint.samples, flight.setpoint.len());
}

#[test]
fn replay_is_far_faster_than_real_time() {
    let flight = orbit_with_stop(MOTOR, FAULT_S, 4);
    let bytes = rotorfdi_sim::log::write_mcap(&flight, Cursor::new(Vec::new()))
        .unwrap()
        .into_inner();
    let done = replay_bytes(
        "sim.mcap",
        &bytes,
        &throwaway_monitor(),
        ReplayOptions::default(),
    )
    .unwrap();
    let speed = done.summary.speed().unwrap();
    // Debug build of our own code on a shared machine: still far faster than the vehicle.
    assert!(speed > 20.0, "replayed at only {speed:.1}× real time");
}
