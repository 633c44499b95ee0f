//! Properties over arbitrary input: the monitor and the detector never panic, never flag
//! without full windows, and a region model that always says "no fault" never flags anything.

use crate::detector_support as support;

use proptest::prelude::*;
use rotorfdi::detector::{
    Detector, DetectorConfig, DetectorEvent, DetectorStatus, Monitor, MonitorEvent,
};
use rotorfdi_lstm::{Model, ModelRole};
use rotorfdi_residual::{
    Attitude, MeasuredSample, PipelineConfig, PipelineEvent, ResetReason, ResidualStep,
    SetpointSample, Stream,
};
use support::*;

/// A disturbance applied to the first sample of a segment.
#[derive(Debug, Clone)]
enum Glitch {
    None,
    NanTime,
    NanAngle,
    ZeroQuaternion,
    InfiniteRate,
    ClockBack(f64),
    Gap(f64),
    Duplicate,
    /// The setpoint stream stops for this segment.
    SetpointSilent,
}

fn glitch() -> impl Strategy<Value = Glitch> {
    prop_oneof![
        12 => Just(Glitch::None),
        1 => Just(Glitch::NanTime),
        1 => Just(Glitch::NanAngle),
        1 => Just(Glitch::ZeroQuaternion),
        1 => Just(Glitch::InfiniteRate),
        1 => (0.05f64..5.0).prop_map(Glitch::ClockBack),
        1 => (0.05f64..2.0).prop_map(Glitch::Gap),
        1 => Just(Glitch::Duplicate),
        1 => Just(Glitch::SetpointSilent),
    ]
}

/// `steps` samples per stream holding one residual, so the code models see steady inputs and
/// votes, confirmations and decisions do happen.
#[derive(Debug, Clone)]
struct Segment {
    steps: usize,
    roll: f64,
    pitch: f64,
    body_rates: bool,
    jitter_s: f64,
    glitch: Glitch,
}

fn segment() -> impl Strategy<Value = Segment> {
    (
        1usize..25,
        -0.8f64..0.8,
        -0.5f64..0.5,
        any::<bool>(),
        0.0f64..0.004,
        glitch(),
    )
        .prop_map(
            |(steps, roll, pitch, body_rates, jitter_s, glitch)| Segment {
                steps,
                roll,
                pitch,
                body_rates,
                jitter_s,
                glitch,
            },
        )
}

#[derive(Debug, Clone, Copy)]
enum Sample {
    Measured(MeasuredSample),
    Setpoint(SetpointSample),
}

fn expand(segments: &[Segment]) -> Vec<Sample> {
    let mut samples = Vec::new();
    let mut t = 12.345;
    for segment in segments {
        match segment.glitch {
            Glitch::ClockBack(by) => t -= by,
            Glitch::Gap(gap) => t += gap,
            _ => {}
        }
        for i in 0..segment.steps {
            t += 0.02;
            let first = i == 0;
            let jitter = if i % 2 == 0 {
                segment.jitter_s
            } else {
                -segment.jitter_s
            };
            let mut measured = MeasuredSample {
                time_s: t + jitter,
                attitude: Attitude::Euler {
                    roll: 0.01,
                    pitch: -0.02,
                    yaw: 1.0,
                },
                body_rates: segment.body_rates.then_some([0.01, 0.0, -0.01]),
            };
            let setpoint = SetpointSample {
                time_s: t,
                attitude: Attitude::Euler {
                    roll: 0.01 + segment.roll,
                    pitch: -0.02 + segment.pitch,
                    yaw: 1.0,
                },
                thrust: None,
            };
            if first {
                match segment.glitch {
                    Glitch::NanTime => measured.time_s = f64::NAN,
                    Glitch::NanAngle => {
                        measured.attitude = Attitude::Euler {
                            roll: f64::NAN,
                            pitch: 0.0,
                            yaw: 0.0,
                        }
                    }
                    Glitch::ZeroQuaternion => measured.attitude = Attitude::Quaternion([0.0; 4]),
                    Glitch::InfiniteRate => measured.body_rates = Some([f64::INFINITY, 0.0, 0.0]),
                    Glitch::Duplicate => samples.push(Sample::Measured(measured)),
                    _ => {}
                }
            }
            samples.push(Sample::Measured(measured));
            if !matches!(segment.glitch, Glitch::SetpointSilent) {
                samples.push(Sample::Setpoint(setpoint));
            }
        }
    }
    samples
}

/// Fully arbitrary samples: any f64 anywhere (NaN, infinities, subnormals, huge values),
/// with times that are sometimes sane so that some segments form.
fn chaos() -> impl Strategy<Value = Vec<Sample>> {
    let value = prop_oneof![3 => -1.0f64..1.0, 1 => any::<f64>()];
    let sample = (
        any::<bool>(),
        prop_oneof![4 => Just(None), 1 => any::<f64>().prop_map(Some)],
        [value.clone(), value.clone(), value.clone(), value.clone()],
        prop::option::of([value.clone(), value.clone(), value]),
        any::<bool>(),
    );
    prop::collection::vec(sample, 0..400).prop_map(|raw| {
        raw.into_iter()
            .enumerate()
            .map(|(i, (measured, time, q, rates, euler))| {
                let time_s = time.unwrap_or(i as f64 * 0.01);
                let attitude = if euler {
                    Attitude::Euler {
                        roll: q[0],
                        pitch: q[1],
                        yaw: q[2],
                    }
                } else {
                    Attitude::Quaternion(q)
                };
                if measured {
                    Sample::Measured(MeasuredSample {
                        time_s,
                        attitude,
                        body_rates: rates,
                    })
                } else {
                    Sample::Setpoint(SetpointSample {
                        time_s,
                        attitude,
                        thrust: None,
                    })
                }
            })
            .collect()
    })
}

/// What the invariants checker has seen since the last segment reset.
#[derive(Default)]
struct Tracker {
    ready_at: Option<f64>,
    decisions: usize,
    confirmations: usize,
}

/// Feeds `samples`, polling after every push, and checks the invariants after every poll.
fn drive(monitor: &mut Monitor, samples: &[Sample]) -> Result<Tracker, TestCaseError> {
    let mut tracker = Tracker::default();
    for sample in samples {
        match sample {
            Sample::Measured(m) => monitor.push_measured(m),
            Sample::Setpoint(s) => monitor.push_setpoint(s),
        }
        while let Some(event) = monitor.poll() {
            check_event(monitor, &event, &mut tracker)?;
        }
        let status = monitor.status();
        prop_assert_eq!(monitor.flags().any(), status == DetectorStatus::Latched);
        prop_assert!(monitor.flags().failed_motors().count() <= 1);
        if status == DetectorStatus::NoData {
            prop_assert!(!monitor.flags().any());
        }
    }
    Ok(tracker)
}

fn check_event(
    monitor: &Monitor,
    event: &MonitorEvent,
    tracker: &mut Tracker,
) -> Result<(), TestCaseError> {
    match event {
        MonitorEvent::SegmentReset { time_s, .. } => {
            prop_assert!(time_s.is_finite());
            tracker.ready_at = None;
        }
        MonitorEvent::Ready { time_s } => {
            prop_assert!(time_s.is_finite());
            prop_assert!(tracker.ready_at.is_none(), "Ready twice in one segment");
            tracker.ready_at = Some(*time_s);
        }
        MonitorEvent::InputsChanged { .. } => {
            prop_assert!(false, "no commands are pushed, so the inputs never change");
        }
        MonitorEvent::RegionConfirmed {
            first_evidence_time_s,
            time_s,
            ..
        } => {
            let ready = tracker.ready_at;
            prop_assert!(ready.is_some(), "confirmed without full windows");
            prop_assert!(ready <= Some(*first_evidence_time_s));
            prop_assert!(first_evidence_time_s <= time_s);
            tracker.confirmations += 1;
        }
        MonitorEvent::RegionReleased { time_s, .. } => {
            prop_assert!(tracker.ready_at.is_some(), "released without full windows");
            prop_assert!(
                tracker.confirmations > 0,
                "released before any confirmation"
            );
            prop_assert!(time_s.is_finite());
            prop_assert!(!monitor.detector().flags().any(), "a release flags nothing");
        }
        MonitorEvent::FaultDetected(decision) => {
            let ready = tracker.ready_at;
            prop_assert!(ready.is_some(), "decided without full windows");
            prop_assert!(ready <= Some(decision.first_evidence_time_s));
            prop_assert!(decision.first_evidence_time_s <= decision.region_confirmed_time_s);
            prop_assert!(decision.region_confirmed_time_s <= decision.decision_time_s);
            prop_assert_eq!(monitor.status(), DetectorStatus::Latched);
            prop_assert_eq!(decision.mask.mask_bits(), 1u64 << (decision.motor - 1));
            prop_assert_eq!(
                monitor
                    .detector()
                    .partition()
                    .region_of(decision.motor)
                    .map(|r| r.number),
                Some(decision.region)
            );
            tracker.decisions += 1;
            prop_assert_eq!(tracker.decisions, 1, "latched: one decision only");
        }
        MonitorEvent::Step(step) => {
            prop_assert!(step.time_s.is_finite());
        }
        MonitorEvent::SeverityEstimated(_) => {
            prop_assert!(false, "no commands are pushed, so nothing is estimated");
        }
    }
    Ok(())
}

fn code_monitor(config: DetectorConfig) -> Monitor {
    let rig = Rig::hexadecarotor();
    let mut monitor = Monitor::new(rig.detector(config), PipelineConfig::default()).unwrap();
    monitor.set_step_events(true);
    monitor
}

/// A region model whose fc ignores the LSTM: constant logits with "no fault" far ahead, so it
/// says "no fault" (p ≈ 0.97) whatever the input.
fn always_no_fault(rig: &Rig) -> Model {
    let meta = rig.region.meta().clone();
    let mut weights = code_weights(meta.class_targets.len());
    weights.fc_w.fill(0.0);
    weights.fc_b = meta
        .class_targets
        .iter()
        .map(|t| if t.is_none() { 5.0 } else { 0.0 })
        .collect();
    Model::from_weights(meta, &weights).unwrap()
}

fn quiet_monitor() -> Monitor {
    let rig = Rig::hexadecarotor();
    let detector = Detector::new(
        always_no_fault(&rig),
        rig.locators.clone(),
        &rig.partition,
        &rig.airframe,
        // The most eager thresholds: a single vote would confirm and decide.
        DetectorConfig {
            region_consecutive: 1,
            locator_consecutive: 1,
            locator_max_wait_steps: 1,
            ..DetectorConfig::default()
        },
    )
    .unwrap();
    Monitor::new(detector, PipelineConfig::default()).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn glitchy_flights_keep_every_invariant(
        segments in prop::collection::vec(segment(), 1..30),
        eager in any::<bool>(),
    ) {
        let config = if eager {
            DetectorConfig { region_consecutive: 2, locator_consecutive: 1, ..Default::default() }
        } else {
            DetectorConfig::default()
        };
        let mut monitor = code_monitor(config);
        drive(&mut monitor, &expand(&segments))?;
        monitor.reset();
        prop_assert!(!monitor.flags().any());
        prop_assert_eq!(monitor.status(), DetectorStatus::NoData);
        // After a reset the same flight is handled like the first time.
        drive(&mut monitor, &expand(&segments))?;
    }

    #[test]
    fn arbitrary_samples_never_panic_or_flag_without_data(samples in chaos()) {
        let mut monitor = code_monitor(DetectorConfig {
            region_consecutive: 1,
            locator_consecutive: 1,
            ..Default::default()
        });
        drive(&mut monitor, &samples)?;
    }

    #[test]
    fn a_region_model_that_always_says_no_fault_never_flags(
        segments in prop::collection::vec(segment(), 1..30),
        samples in chaos(),
    ) {
        let mut monitor = quiet_monitor();
        let mut flight = expand(&segments);
        flight.extend(samples);
        let tracker = drive(&mut monitor, &flight)?;
        prop_assert_eq!(tracker.confirmations, 0);
        prop_assert_eq!(tracker.decisions, 0);
        prop_assert!(!monitor.flags().any());
        prop_assert_eq!(monitor.counters().detector.region_votes, 0);
    }

    #[test]
    fn arbitrary_pipeline_events_never_panic_the_detector(
        events in prop::collection::vec(
            prop_oneof![
                8 => (any::<f64>(), prop::array::uniform14(prop_oneof![
                    4 => -1.0f32..1.0,
                    1 => any::<f32>(),
                ])).prop_map(|(time_s, features)| Some((time_s, features))),
                1 => Just(None),
            ],
            0..300,
        ),
    ) {
        let rig = Rig::hexadecarotor();
        let mut detector = rig.detector(DetectorConfig {
            region_consecutive: 1,
            locator_consecutive: 1,
            ..Default::default()
        });
        let mut ready = false;
        for (i, event) in events.into_iter().enumerate() {
            let event = match event {
                Some((time_s, features)) => {
                    // Mostly a sane clock, so windows do fill.
                    let time_s = if i % 7 == 0 { time_s } else { i as f64 * 0.02 };
                    PipelineEvent::Step(ResidualStep::new(time_s, features))
                }
                None => PipelineEvent::SegmentReset {
                    time_s: i as f64 * 0.02,
                    reason: ResetReason::NonFinite { stream: Stream::Setpoint },
                },
            };
            let was_latched = detector.status() == DetectorStatus::Latched;
            for out in detector.update(&event) {
                match out {
                    DetectorEvent::Ready { .. } => ready = true,
                    DetectorEvent::RegionConfirmed { .. }
                    | DetectorEvent::RegionReleased { .. } => prop_assert!(ready),
                    DetectorEvent::FaultDetected(d) => {
                        prop_assert!(ready && !was_latched);
                        prop_assert!(d.region_probabilities.iter().all(|p| p.is_finite()));
                    }
                }
            }
            if detector.status() == DetectorStatus::NoData {
                ready = false;
                prop_assert!(!detector.flags().any());
            }
        }
        let role = detector.locator_model(1).map(|m| m.meta().role.clone());
        prop_assert_eq!(role, Some(ModelRole::Locator { region: 1 }));
    }
}
