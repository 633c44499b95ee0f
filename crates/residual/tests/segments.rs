//! Segment boundaries: gaps, clock jumps, reordering, duplicates, bad values.

use crate::common;

use common::*;
use rotorfdi_residual::{
    Attitude, ConfigError, MeasuredSample, PipelineConfig, PipelineEvent, ResetReason,
    ResidualPipeline, SetpointSample, Stream, residuals_with_counters,
};

const RATE: f64 = 50.0;

fn measured_over(ts: &[f64]) -> Vec<MeasuredSample> {
    ts.iter()
        .map(|&t| measured(t, euler(0.05 * t, 0.0, 0.0), Some([0.05, 0.0, 0.0])))
        .collect()
}

fn setpoints_over(ts: &[f64]) -> Vec<SetpointSample> {
    ts.iter()
        .map(|&t| setpoint(t, euler(0.0, 0.0, 0.1 * t)))
        .collect()
}

fn run(arrivals: &[Arrival]) -> (Vec<PipelineEvent>, ResidualPipeline) {
    let mut pipeline = ResidualPipeline::new(PipelineConfig::default()).unwrap();
    let events = drive(&mut pipeline, arrivals);
    (events, pipeline)
}

#[test]
fn gap_over_max_gap_resets_exactly_once_and_resumes() {
    let mut m_times = times(0.0, 1.0, 250.0, 0.0005);
    m_times.extend(times(1.15, 2.0, 250.0, 0.0005));
    let s_times = times(0.003, 2.0, 50.0, 0.002);
    let (events, counters) = residuals_with_counters(
        &measured_over(&m_times),
        &setpoints_over(&s_times),
        PipelineConfig::default(),
    )
    .unwrap();
    let resets = resets(&events);
    assert_eq!(resets.len(), 1, "{resets:?}");
    let (time, reason) = resets[0];
    assert_eq!(time, 1.15);
    match reason {
        ResetReason::Gap { stream, gap_s } => {
            assert_eq!(stream, Stream::Measured);
            assert!((gap_s - (1.15 - m_times[249])).abs() < 1e-12);
        }
        other => panic!("unexpected reason {other:?}"),
    }
    assert_eq!((counters.gaps, counters.resets), (1, 1));

    let segments = segments(&events);
    assert_eq!(segments.len(), 2);
    for segment in &segments {
        assert_contiguous(segment, RATE);
    }
    assert!(segments[0].len() > 40 && segments[0].last().unwrap().time_s < 1.0);
    assert!(segments[1].len() > 35 && segments[1][0].time_s > 1.15);
    assert_eq!(
        counters.steps as usize,
        segments[0].len() + segments[1].len()
    );
}

#[test]
fn silent_setpoint_stream_ends_segment_once_without_waiting_for_it() {
    let m_times = times(0.0, 4.0, 250.0, 0.0);
    let mut s_times = times(0.0, 1.0, 50.0, 0.0);
    s_times.extend(times(3.0, 4.0, 50.0, 0.0));
    let arrivals = by_time(&measured_over(&m_times), &setpoints_over(&s_times));
    let (events, pipeline) = run(&arrivals);
    let resets = resets(&events);
    assert_eq!(resets.len(), 1, "{resets:?}");
    let (time, reason) = resets[0];
    // Declared while the setpoint is still silent, not when it returns at 3 s.
    assert!(time < 2.0, "reset at {time}");
    assert!(matches!(
        reason,
        ResetReason::Gap { stream: Stream::Setpoint, gap_s } if gap_s > 0.1
    ));
    let segments = segments(&events);
    assert_eq!(segments.len(), 2);
    assert!(segments[1].first().unwrap().time_s >= 3.0);
    assert!(segments[1].len() > 45);
    assert_eq!(pipeline.counters().resets, 1);
}

#[test]
fn clock_going_back_resets_once_and_restarts_on_the_new_clock() {
    let before = by_time(
        &measured_over(&times(10.0, 12.0, 250.0, 0.0)),
        &setpoints_over(&times(10.0, 12.0, 50.0, 0.0)),
    );
    let after = by_time(
        &measured_over(&times(0.0, 1.0, 250.0, 0.0)),
        &setpoints_over(&times(0.0, 1.0, 50.0, 0.0)),
    );
    let arrivals: Vec<Arrival> = before.into_iter().chain(after).collect();
    let (events, pipeline) = run(&arrivals);
    let resets = resets(&events);
    assert_eq!(resets.len(), 1, "{resets:?}");
    assert!(matches!(
        resets[0].1,
        ResetReason::ClockWentBack { stream: Stream::Measured, by_s } if (by_s - 11.996).abs() < 1e-9
    ));
    assert_eq!(pipeline.counters().clock_jumps, 1);
    let segments = segments(&events);
    assert!(segments[0].len() > 90 && segments[1].len() > 45);
    assert!(segments[1][0].time_s < 0.05);
    assert_contiguous(&segments[1], RATE);
}

#[test]
fn offline_replay_of_a_rebooted_log_matches_the_live_order() {
    let mut m_times = times(10.0, 12.0, 250.0, 0.0);
    m_times.extend(times(0.0, 1.0, 250.0, 0.0));
    let mut s_times = times(10.0, 12.0, 50.0, 0.0);
    s_times.extend(times(0.0, 1.0, 50.0, 0.0));
    let (events, counters) = residuals_with_counters(
        &measured_over(&m_times),
        &setpoints_over(&s_times),
        PipelineConfig::default(),
    )
    .unwrap();
    assert_eq!(counters.resets, 1);
    let segments = segments(&events);
    assert_eq!(segments.len(), 2);
    assert!(
        segments[1].len() > 45,
        "post-reboot part lost: {}",
        segments[1].len()
    );
}

#[test]
fn small_reordering_is_counted_not_reset() {
    let m = measured_over(&times(0.0, 2.0, 250.0, 0.0));
    let s = setpoints_over(&times(0.0, 2.0, 50.0, 0.0));
    let clean = run(&by_time(&m, &s)).0;
    let mut arrivals = by_time(&m, &s);
    // Swap five adjacent measured pairs: the later one now arrives first.
    let mut swapped = 0;
    let mut i = 100;
    while swapped < 5 {
        if let (Arrival::Measured(_), Arrival::Measured(_)) = (arrivals[i], arrivals[i + 1]) {
            arrivals.swap(i, i + 1);
            swapped += 1;
            i += 60;
        } else {
            i += 1;
        }
    }
    let (events, pipeline) = run(&arrivals);
    assert!(resets(&events).is_empty());
    assert_eq!(pipeline.counters().out_of_order, 5);
    let steps = steps(&events);
    assert_contiguous(&steps, RATE);
    assert_eq!(steps.len(), steps_of(&clean).len());
}

fn steps_of(events: &[PipelineEvent]) -> Vec<rotorfdi_residual::ResidualStep> {
    steps(events)
}

#[test]
fn duplicates_are_dropped_and_counted_without_changing_the_output() {
    let m = measured_over(&times(0.0, 1.0, 250.0, 0.0003));
    let s = setpoints_over(&times(0.0, 1.0, 50.0, 0.001));
    let clean = run(&by_time(&m, &s)).0;
    let mut doubled_m = Vec::new();
    for (i, sample) in m.iter().enumerate() {
        doubled_m.push(*sample);
        if i % 10 == 0 {
            // Same timestamp, different content: must be ignored entirely.
            doubled_m.push(measured(sample.time_s, euler(1.0, 1.0, 1.0), None));
        }
    }
    let mut doubled_s = s.clone();
    doubled_s.insert(7, s[6]);
    let (events, pipeline) = run(&by_time(&doubled_m, &doubled_s));
    assert_eq!(pipeline.counters().duplicates, 26);
    assert_eq!(events, clean);
}

#[test]
fn non_finite_values_reset_once_per_outage_and_are_counted() {
    let m_times = times(0.0, 2.0, 250.0, 0.0);
    let s = setpoints_over(&times(0.0, 2.0, 50.0, 0.0));
    let mut arrivals = by_time(&measured_over(&m_times), &s);
    // Three consecutive bad samples from 1 s (a setpoint arrives in between):
    // NaN roll, infinite gyro, NaN time.
    corrupt_measured(&mut arrivals, 250, |m| {
        m.attitude = euler(f64::NAN, 0.0, 0.0)
    });
    corrupt_measured(&mut arrivals, 251, |m| {
        m.body_rates = Some([0.0, f64::INFINITY, 0.0])
    });
    corrupt_measured(&mut arrivals, 252, |m| m.time_s = f64::NAN);
    let (events, pipeline) = run(&arrivals);
    let resets = resets(&events);
    assert_eq!(resets.len(), 1, "{resets:?}");
    assert_eq!(
        resets[0],
        (
            m_times[250],
            ResetReason::NonFinite {
                stream: Stream::Measured
            }
        )
    );
    assert_eq!(pipeline.counters().invalid, 3);
    let segments = segments(&events);
    assert_eq!(segments.len(), 2);
    assert!(segments[0].len() > 45 && segments[1].len() > 45);
    assert!(segments[1][0].time_s > m_times[252]);
    for segment in &segments {
        assert_contiguous(segment, RATE);
    }
}

#[test]
fn degenerate_quaternions_and_absurd_values_reset() {
    let m = measured_over(&times(0.0, 1.0, 250.0, 0.0));
    let s = setpoints_over(&times(0.0, 1.0, 50.0, 0.0));
    let mut arrivals = by_time(&m, &s);
    corrupt_setpoint(&mut arrivals, 10, |s| {
        s.attitude = Attitude::Quaternion([0.0; 4])
    });
    corrupt_setpoint(&mut arrivals, 20, |s| s.time_s = 1e300);
    corrupt_setpoint(&mut arrivals, 30, |s| {
        s.attitude = Attitude::Quaternion([1e-300, 0.0, 0.0, 0.0])
    });
    // Huge but valid: normalised, not rejected.
    corrupt_setpoint(&mut arrivals, 40, |s| {
        s.attitude = Attitude::Quaternion([1e300, 0.0, 0.0, 0.0])
    });
    let (events, pipeline) = run(&arrivals);
    let reasons: Vec<ResetReason> = resets(&events).into_iter().map(|(_, r)| r).collect();
    assert_eq!(
        reasons,
        [
            ResetReason::InvalidQuaternion {
                stream: Stream::Setpoint
            },
            ResetReason::OutOfRange {
                stream: Stream::Setpoint
            },
            ResetReason::InvalidQuaternion {
                stream: Stream::Setpoint
            },
        ]
    );
    assert_eq!(pipeline.counters().invalid, 3);
    assert_eq!(segments(&events).len(), 4);
    assert!(segments(&events)[3].len() > 10);

    let s = setpoints_over(&times(0.0, 0.5, 50.0, 0.0));
    let mut arrivals = by_time(&measured_over(&times(0.0, 0.5, 250.0, 0.0)), &s);
    corrupt_measured(&mut arrivals, 60, |m| {
        m.body_rates = Some([1e300, 0.0, 0.0])
    });
    let (events, _) = run(&arrivals);
    assert_eq!(
        resets(&events)
            .into_iter()
            .map(|(_, r)| r)
            .collect::<Vec<_>>(),
        [ResetReason::OutOfRange {
            stream: Stream::Measured
        }]
    );
    assert!(
        steps(&events)
            .iter()
            .all(|s| s.features.iter().all(|f| f.is_finite()))
    );
}

#[test]
fn unpolled_events_are_dropped_oldest_first_and_counted() {
    let mut pipeline = ResidualPipeline::new(PipelineConfig::default()).unwrap();
    let arrivals = by_time(
        &measured_over(&times(0.0, 5.0, 250.0, 0.0)),
        &setpoints_over(&times(0.0, 5.0, 50.0, 0.0)),
    );
    for arrival in &arrivals {
        match arrival {
            Arrival::Measured(m) => pipeline.push_measured(m),
            Arrival::Setpoint(s) => pipeline.push_setpoint(s),
        }
    }
    let counters = *pipeline.counters();
    assert!(counters.events_dropped > 0);
    let mut kept = Vec::new();
    while let Some(event) = pipeline.poll() {
        kept.push(event);
    }
    assert_eq!(kept.len() as u64, counters.steps - counters.events_dropped);
    assert_contiguous(&steps(&kept), RATE);
    assert!(steps(&kept).last().unwrap().time_s > 4.9);
}

#[test]
fn reset_forgets_state_but_keeps_counters() {
    let arrivals = by_time(
        &measured_over(&times(0.0, 1.0, 250.0, 0.0)),
        &setpoints_over(&times(0.0, 1.0, 50.0, 0.0)),
    );
    let (_, mut pipeline) = run(&arrivals[..arrivals.len() / 2]);
    let before = *pipeline.counters();
    pipeline.reset();
    assert_eq!(pipeline.poll(), None);
    assert_eq!(*pipeline.counters(), before);
    // Replaying from the start is no longer "going back": no reset, no drops.
    let events = drive(&mut pipeline, &arrivals);
    assert!(resets(&events).is_empty());
    assert_eq!(pipeline.counters().out_of_order, before.out_of_order);
    assert!(steps(&events).len() > 45);
}

#[test]
fn invalid_configurations_are_rejected() {
    let bad = |rate_hz, max_gap_s| {
        ResidualPipeline::new(PipelineConfig {
            rate_hz,
            max_gap_s,
            ..PipelineConfig::default()
        })
        .err()
    };
    assert_eq!(bad(0.0, 0.1), Some(ConfigError::InvalidRate(0.0)));
    assert!(matches!(
        bad(f64::NAN, 0.1),
        Some(ConfigError::InvalidRate(_))
    ));
    assert_eq!(bad(1e7, 0.1), Some(ConfigError::InvalidRate(1e7)));
    assert_eq!(bad(50.0, -1.0), Some(ConfigError::InvalidMaxGap(-1.0)));
    assert!(matches!(
        bad(50.0, f64::INFINITY),
        Some(ConfigError::InvalidMaxGap(_))
    ));
    assert!(matches!(
        bad(1e6, 10.0),
        Some(ConfigError::BufferTooLarge { .. })
    ));
    assert!(PipelineConfig::default().validate().is_ok());
}

/// Regression: a disarmed vehicle on the bench (PX4 logs with `thrust_body` = 0 while someone
/// handled the airframe) produced ±20° residuals that reached the detector and raised a fault.
#[test]
fn setpoints_without_thrust_end_the_segment_until_take_off() {
    let m_times = times(0.0, 6.0, 250.0, 0.0005);
    let s_times = times(0.003, 6.0, 50.0, 0.002);
    // Flying, then idle on the ground from 2 s to 4 s, then flying again.
    let thrust_at = |t: f64| if (2.0..4.0).contains(&t) { 0.0 } else { 0.45 };
    let setpoints: Vec<SetpointSample> = s_times
        .iter()
        .map(|&t| SetpointSample {
            thrust: Some(thrust_at(t)),
            ..setpoint(t, euler(0.0, 0.0, 0.1 * t))
        })
        .collect();
    let (events, counters) = residuals_with_counters(
        &measured_over(&m_times),
        &setpoints,
        PipelineConfig::default(),
    )
    .unwrap();
    let resets = resets(&events);
    assert_eq!(resets.len(), 1, "{resets:?}");
    assert!(matches!(resets[0].1, ResetReason::NotFlying { thrust } if thrust == 0.0));
    assert!((resets[0].0 - 2.0).abs() < 0.03, "reset at {}", resets[0].0);
    let steps = steps(&events);
    assert!(
        steps.iter().all(|s| !(2.0..4.0).contains(&s.time_s)),
        "no step while the vehicle is not flying"
    );
    assert!(
        steps.iter().any(|s| s.time_s > 4.5),
        "steps resume after take-off"
    );
    assert!(
        counters.not_flying >= 95,
        "{} idle setpoints",
        counters.not_flying
    );
    assert_eq!(counters.gaps, 0, "resuming is not a gap");
    for segment in &segments(&events) {
        assert_contiguous(segment, RATE);
    }
}

#[test]
fn a_setpoint_without_thrust_information_is_never_taken_for_idle() {
    let m_times = times(0.0, 2.0, 250.0, 0.0005);
    let s_times = times(0.003, 2.0, 50.0, 0.002);
    let setpoints: Vec<SetpointSample> = s_times
        .iter()
        .map(|&t| SetpointSample {
            thrust: if t < 1.0 { None } else { Some(f64::NAN) },
            ..setpoint(t, euler(0.0, 0.0, 0.0))
        })
        .collect();
    let (events, counters) = residuals_with_counters(
        &measured_over(&m_times),
        &setpoints,
        PipelineConfig::default(),
    )
    .unwrap();
    assert!(resets(&events).is_empty());
    assert_eq!(counters.not_flying, 0);
    assert!(steps(&events).len() > 90);
}

#[test]
fn min_thrust_outside_zero_to_one_is_a_config_error() {
    for min_thrust in [-0.1, 1.0, f64::NAN] {
        let config = PipelineConfig {
            min_thrust,
            ..PipelineConfig::default()
        };
        assert!(matches!(
            ResidualPipeline::new(config).err(),
            Some(ConfigError::InvalidMinThrust(_))
        ));
    }
}
