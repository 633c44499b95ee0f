//! The cascade's decision logic, pinned with hand-made models whose outputs the test controls
//! (see `detector_support.rs` for how they are built).

use crate::detector_support as support;

use rotorfdi::detector::{DecisionBasis, Detector, DetectorConfig, DetectorEvent, DetectorStatus};
use rotorfdi_residual::{PipelineEvent, ResetReason, ResidualStep, Stream};
use support::*;

fn config() -> DetectorConfig {
    DetectorConfig::default()
}

fn segment_reset(k: usize) -> PipelineEvent {
    PipelineEvent::SegmentReset {
        time_s: time_of(k),
        reason: ResetReason::Gap {
            stream: Stream::Measured,
            gap_s: 0.5,
        },
    }
}

#[test]
fn ready_once_the_longest_window_is_full_and_quiet_on_no_fault() {
    let rig = Rig::hexadecarotor();
    let mut detector = rig.detector(config());
    let quiet = rig.roll_for(None);
    assert_eq!(detector.steps_to_ready(), LOCATOR_WINDOW);
    for k in 0..READY_STEP {
        assert!(feed(&mut detector, k, quiet, 0.0).is_empty());
        assert_eq!(detector.status(), DetectorStatus::NoData);
        assert!(detector.region_probabilities().is_empty(), "step {k}");
    }
    let events = feed(&mut detector, READY_STEP, quiet, 0.0);
    assert_eq!(
        events,
        vec![DetectorEvent::Ready {
            time_s: time_of(READY_STEP)
        }]
    );
    assert_eq!(detector.status(), DetectorStatus::Ready);
    // The ready step itself is classified.
    assert_eq!(
        detector.region_probabilities_time_s(),
        Some(time_of(READY_STEP))
    );
    let none_class = rig
        .region
        .meta()
        .class_targets
        .iter()
        .position(Option::is_none)
        .unwrap();
    assert_eq!(argmax(detector.region_probabilities()), none_class);
    let later = feed_range(&mut detector, READY_STEP + 1..200, quiet, 0.0);
    assert!(later.is_empty(), "{later:?}");
    assert!(!detector.flags().any());
    assert_eq!(detector.counters().region_runs, (200 - READY_STEP) as u64);
    assert_eq!(detector.counters().region_votes, 0);
    assert!(detector.locator_probabilities().is_empty());
}

#[test]
fn every_motor_of_every_airframe_is_located_with_mask_and_times() {
    for airframe in all_airframes() {
        let rig = Rig::new(&airframe);
        let quiet = rig.roll_for(None);
        for motor in 1..=rig.partition.rotor_count {
            let region = rig.region_of(motor);
            let mut detector = rig.detector(config());
            let onset = 10;
            let mut events = feed_range(&mut detector, 0..onset, quiet, 0.0);
            let roll = rig.roll_for(Some(region));
            let pitch = rig.pitch_for(motor);
            events.extend(feed_range(&mut detector, onset..40, roll, pitch));
            let confirmed = onset + 4; // fifth consecutive vote
            let decided = confirmed + 2; // third locator vote; it runs on the confirming step
            assert_eq!(
                confirmations(&events),
                vec![(confirmed, region)],
                "{airframe}"
            );
            let decisions = decision_of(&events);
            assert_eq!(decisions.len(), 1, "{airframe} motor {motor}: {events:?}");
            let (k, decision) = &decisions[0];
            assert_eq!(*k, decided);
            assert_eq!(decision.motor, motor, "{airframe}");
            assert_eq!(decision.region, region);
            assert_eq!(
                decision.region_name,
                rig.partition.region_of(motor).unwrap().name
            );
            assert_eq!(decision.basis, DecisionBasis::ConsecutiveVotes);
            assert_eq!(decision.locator_runs, 3);
            assert_eq!(decision.first_evidence_time_s, time_of(onset));
            assert_eq!(decision.region_confirmed_time_s, time_of(confirmed));
            assert_eq!(decision.decision_time_s, time_of(decided));
            assert_eq!(decision.mask.mask_bits(), 1u64 << (motor - 1));
            assert_eq!(decision.mask.len(), rig.partition.rotor_count);
            assert_eq!(detector.flags(), &decision.mask);
            assert_eq!(
                detector.flags().failed_motors().collect::<Vec<_>>(),
                [motor]
            );
            assert_eq!(decision.region_probabilities, rig.region_output(roll));
            assert_eq!(
                decision.locator_probabilities,
                rig.locator_output(motor, pitch)
            );
            assert_eq!(detector.status(), DetectorStatus::Latched);
            assert_eq!(detector.decision(), Some(decision));
            assert_eq!(detector.confirmed_region(), Some(region));
        }
    }
}

#[test]
fn region_confidence_threshold_is_inclusive() {
    let rig = Rig::hexadecarotor();
    let roll = rig.roll_for(Some(2));
    let pitch = rig.pitch_for(rig.partition.regions[1].motors[0]);
    let p = rig.region_output(roll).into_iter().fold(0.0, f32::max);
    assert!(p > 0.9 && p < 1.0, "{p}");

    let at = DetectorConfig {
        region_confidence: p,
        ..config()
    };
    let mut detector = rig.detector(at);
    let events = feed_range(&mut detector, 0..30, roll, pitch);
    assert_eq!(confirmations(&events), vec![(READY_STEP + 4, 2)]);

    let just_above = DetectorConfig {
        region_confidence: p.next_up(),
        ..config()
    };
    let mut detector = rig.detector(just_above);
    let events = feed_range(&mut detector, 0..200, roll, pitch);
    assert_eq!(events.len(), 1, "only Ready: {events:?}");
    assert_eq!(detector.counters().region_votes, 0);
    assert!(!detector.flags().any());
}

#[test]
fn a_low_confidence_top_region_is_not_a_vote() {
    let rig = Rig::hexadecarotor();
    let weak = rig.roll_between(3, 0.4);
    let output = rig.region_output(weak);
    let class_of_3 = rig
        .region
        .meta()
        .class_targets
        .iter()
        .position(|t| *t == Some(3))
        .unwrap();
    assert_eq!(argmax(&output), class_of_3);
    assert!(output[class_of_3] < 0.9 && output[class_of_3] > 0.5);
    let mut detector = rig.detector(config());
    let events = feed_range(&mut detector, 0..100, weak, 0.0);
    assert!(confirmations(&events).is_empty());
    assert_eq!(detector.counters().region_votes, 0);
}

#[test]
fn consecutive_votes_n_minus_one_is_not_enough_and_any_interruption_restarts() {
    let rig = Rig::hexadecarotor();
    let quiet = rig.roll_for(None);
    let fault = rig.roll_for(Some(1));
    let other = rig.roll_for(Some(4));
    let weak = rig.roll_between(1, 0.4);
    let n = 4;
    let mut detector = rig.detector(DetectorConfig {
        region_consecutive: n as u32,
        ..config()
    });
    let mut k = 0;
    let mut events = feed_range(&mut detector, k..READY_STEP + 1, quiet, 0.0);
    k = READY_STEP + 1;
    // n - 1 votes, then each kind of interruption, then n - 1 votes again.
    for interruption in [quiet, other, weak] {
        events.extend(feed_range(&mut detector, k..k + n - 1, fault, 0.0));
        k += n - 1;
        events.extend(feed_range(&mut detector, k..k + 1, interruption, 0.0));
        k += 1;
    }
    events.extend(feed_range(&mut detector, k..k + n - 1, fault, 0.0));
    k += n - 1;
    assert!(confirmations(&events).is_empty(), "{events:?}");
    assert_eq!(detector.confirmed_region(), None);
    // The n-th consecutive vote confirms; first evidence is the first vote after the last
    // interruption.
    let last = feed(&mut detector, k, fault, 0.0);
    assert_eq!(
        last,
        vec![DetectorEvent::RegionConfirmed {
            region: 1,
            first_evidence_time_s: time_of(k - (n - 1)),
            time_s: time_of(k),
        }]
    );
    assert_eq!(detector.confirmed_region(), Some(1));
}

#[test]
fn region_every_counts_consecutive_runs_not_steps() {
    let rig = Rig::hexadecarotor();
    let motor = 6;
    let (roll, pitch) = rig.failure_of(motor);
    let every = 3;
    let mut detector = rig.detector(DetectorConfig {
        region_every: every,
        ..config()
    });
    let events = feed_range(&mut detector, 0..60, roll, pitch);
    // Runs on the ready step and every third step after it; the fifth run confirms.
    let confirmed = READY_STEP + 4 * every as usize;
    assert_eq!(confirmations(&events), vec![(confirmed, 3)]);
    let decisions = decision_of(&events);
    assert_eq!(decisions[0].0, confirmed + 2, "the locator runs every step");
    assert_eq!(decisions[0].1.first_evidence_time_s, time_of(READY_STEP));
    assert_eq!(detector.counters().region_runs, 5);
}

#[test]
fn locator_streak_restarts_when_the_top_motor_changes() {
    let rig = Rig::hexadecarotor();
    let region = &rig.partition.regions[2];
    let (a, b) = (region.motors[0], region.motors[3]);
    let roll = rig.roll_for(Some(region.number));
    let mut detector = rig.detector(config());
    let mut events = feed_range(&mut detector, 0..READY_STEP + 4, roll, rig.pitch_for(a));
    // Confirmation (and the first locator vote, for a) is on READY_STEP + 4.
    let mut k = READY_STEP + 4;
    events.extend(feed_range(&mut detector, k..k + 2, roll, rig.pitch_for(a)));
    k += 2;
    events.extend(feed_range(&mut detector, k..k + 2, roll, rig.pitch_for(b)));
    k += 2;
    assert!(
        decision_of(&events).is_empty(),
        "a, a, b, b decides nothing"
    );
    events.extend(feed_range(&mut detector, k..k + 1, roll, rig.pitch_for(b)));
    let decisions = decision_of(&events);
    assert_eq!(decisions.len(), 1);
    assert_eq!(decisions[0].0, k);
    assert_eq!(decisions[0].1.motor, b);
    assert_eq!(decisions[0].1.locator_runs, 5);
}

#[test]
fn undecided_locator_falls_back_to_the_highest_mean_probability() {
    let rig = Rig::hexadecarotor();
    let region = &rig.partition.regions[3];
    let (a, b) = (region.motors[1], region.motors[2]);
    let (pa, pb) = (rig.pitch_for(a), rig.pitch_for(b));
    let top = rig
        .locator_output(a, pa)
        .into_iter()
        .chain(rig.locator_output(a, pb))
        .fold(0.0, f32::max);
    let wait = 5;
    // Confidence just above anything the locator outputs: no locator vote is ever cast.
    let mut detector = rig.detector(DetectorConfig {
        locator_confidence: top.next_up(),
        locator_max_wait_steps: wait,
        ..config()
    });
    let roll = rig.roll_for(Some(region.number));
    let confirm = READY_STEP + 4;
    let mut events = feed_range(&mut detector, 0..confirm + 1, roll, pa);
    // Runs: a (confirming step), b, a, b, a -> a has the higher mean.
    let pitches = [pb, pa, pb, pa];
    for (i, &pitch) in pitches.iter().enumerate() {
        events.extend(feed_range(
            &mut detector,
            confirm + 1 + i..confirm + 2 + i,
            roll,
            pitch,
        ));
    }
    let decisions = decision_of(&events);
    assert_eq!(decisions.len(), 1, "{events:?}");
    let (k, decision) = &decisions[0];
    assert_eq!(*k, confirm + wait as usize - 1);
    assert_eq!(decision.motor, a);
    assert_eq!(decision.basis, DecisionBasis::MeanProbability);
    assert_eq!(decision.locator_runs, wait);
    let (oa, ob) = (rig.locator_output(a, pa), rig.locator_output(a, pb));
    for (i, &p) in decision.locator_probabilities.iter().enumerate() {
        let expected = (3.0 * oa[i] + 2.0 * ob[i]) / 5.0;
        assert!((p - expected).abs() < 1e-6, "class {i}: {p} vs {expected}");
    }
    assert_eq!(detector.flags().mask_bits(), 1u64 << (a - 1));
}

#[test]
fn latched_until_reset_then_detects_again() {
    let rig = Rig::hexadecarotor();
    let mut detector = rig.detector(config());
    let first = 3;
    let events = feed_range(
        &mut detector,
        0..30,
        rig.roll_for(Some(rig.region_of(first))),
        rig.pitch_for(first),
    );
    assert_eq!(decision_of(&events).len(), 1);
    let runs_at_latch = detector.counters().region_runs + detector.counters().locator_runs;
    // Another fault, a segment reset, more steps: nothing changes while latched.
    let second = 14;
    let (roll, pitch) = rig.failure_of(second);
    let mut later = feed_range(&mut detector, 30..60, roll, pitch);
    later.extend(detector.update(&segment_reset(60)).map(|e| (60, e)));
    later.extend(feed_range(&mut detector, 61..100, roll, pitch));
    assert!(later.is_empty(), "{later:?}");
    assert_eq!(detector.status(), DetectorStatus::Latched);
    assert_eq!(
        detector.flags().failed_motors().collect::<Vec<_>>(),
        [first]
    );
    assert_eq!(
        detector.counters().region_runs + detector.counters().locator_runs,
        runs_at_latch,
        "nothing is classified while latched"
    );

    detector.reset();
    assert_eq!(detector.status(), DetectorStatus::NoData);
    assert!(!detector.flags().any());
    assert_eq!(detector.decision(), None);
    assert_eq!(detector.confirmed_region(), None);
    let events = feed_range(&mut detector, 100..130, roll, pitch);
    let decisions = decision_of(&events);
    assert_eq!(decisions.len(), 1);
    assert_eq!(decisions[0].1.motor, second);
    assert_eq!(decisions[0].0, 100 + READY_STEP + 6);
    assert_eq!(
        detector.flags().failed_motors().collect::<Vec<_>>(),
        [second]
    );
}

#[test]
fn segment_reset_forgets_votes_and_nothing_is_decided_while_refilling() {
    let rig = Rig::hexadecarotor();
    let motor = 11;
    let (roll, pitch) = rig.failure_of(motor);
    let mut detector = rig.detector(config());
    // Four votes (one short of confirming), then the segment ends.
    let events = feed_range(&mut detector, 0..READY_STEP + 4, roll, pitch);
    assert!(confirmations(&events).is_empty());
    assert_eq!(detector.counters().region_votes, 4);
    assert!(detector.update(&segment_reset(20)).is_empty());
    assert_eq!(detector.status(), DetectorStatus::NoData);
    assert!(detector.region_probabilities().is_empty());
    // Refilling: nothing at all until every window is full again.
    let start = 21;
    for k in start..start + READY_STEP {
        assert!(feed(&mut detector, k, roll, pitch).is_empty(), "step {k}");
        assert_eq!(detector.status(), DetectorStatus::NoData);
    }
    let ready = start + READY_STEP;
    assert_eq!(
        feed(&mut detector, ready, roll, pitch),
        vec![DetectorEvent::Ready {
            time_s: time_of(ready)
        }]
    );
    // Votes start again from one: the four before the reset do not count.
    let events = feed_range(&mut detector, ready + 1..ready + 20, roll, pitch);
    assert_eq!(confirmations(&events), vec![(ready + 4, 2)]);
    let decisions = decision_of(&events);
    assert_eq!(decisions[0].1.first_evidence_time_s, time_of(ready));
    assert_eq!(decisions[0].0, ready + 6);
}

#[test]
fn segment_reset_while_locating_abandons_the_region() {
    let rig = Rig::hexadecarotor();
    let motor = 8;
    let (roll, pitch) = rig.failure_of(motor);
    let mut detector = rig.detector(config());
    let events = feed_range(&mut detector, 0..READY_STEP + 6, roll, pitch);
    assert_eq!(confirmations(&events).len(), 1);
    assert!(decision_of(&events).is_empty(), "two locator votes only");
    assert!(detector.update(&segment_reset(20)).is_empty());
    assert_eq!(detector.confirmed_region(), None);
    assert!(detector.locator_probabilities().is_empty());
    let events = feed_range(&mut detector, 21..60, roll, pitch);
    let confirmed = confirmations(&events);
    assert_eq!(confirmed, vec![(21 + READY_STEP + 4, 4)]);
    assert_eq!(decision_of(&events)[0].0, 21 + READY_STEP + 6);
}

#[test]
fn a_non_finite_step_restarts_the_windows() {
    let rig = Rig::hexadecarotor();
    let mut detector = rig.detector(config());
    let roll = rig.roll_for(Some(1));
    feed_range(&mut detector, 0..READY_STEP + 3, roll, 0.0);
    assert_eq!(detector.status(), DetectorStatus::Ready);
    for bad in [f32::NAN, f32::INFINITY] {
        let step = PipelineEvent::Step(ResidualStep {
            time_s: time_of(50),
            features: [
                roll, bad, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            ],
            commands: Default::default(),
        });
        assert!(detector.update(&step).is_empty());
        assert_eq!(detector.status(), DetectorStatus::NoData);
    }
    let bad_time = PipelineEvent::Step(ResidualStep {
        time_s: f64::NAN,
        features: [roll; rotorfdi_residual::FEATURE_COUNT],
        commands: Default::default(),
    });
    assert!(detector.update(&bad_time).is_empty());
    assert_eq!(detector.counters().invalid_steps, 3);
    let events = feed_range(&mut detector, 60..60 + READY_STEP + 1, roll, 0.0);
    assert_eq!(events[0].0, 60 + READY_STEP);
}

#[test]
fn thresholds_of_one_decide_on_the_ready_step() {
    let rig = Rig::hexadecarotor();
    let motor = 16;
    let mut detector = rig.detector(DetectorConfig {
        region_consecutive: 1,
        locator_consecutive: 1,
        ..config()
    });
    let events = feed_range(
        &mut detector,
        0..READY_STEP + 1,
        rig.roll_for(Some(rig.region_of(motor))),
        rig.pitch_for(motor),
    );
    assert_eq!(events.len(), 3, "{events:?}");
    assert!(events.iter().all(|(k, _)| *k == READY_STEP));
    assert!(matches!(events[0].1, DetectorEvent::Ready { .. }));
    assert!(matches!(
        events[1].1,
        DetectorEvent::RegionConfirmed { region: 4, .. }
    ));
    match &events[2].1 {
        DetectorEvent::FaultDetected(d) => {
            assert_eq!(d.motor, motor);
            assert_eq!(d.first_evidence_time_s, d.decision_time_s);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn set_config_validates_and_resets() {
    let rig = Rig::hexadecarotor();
    let mut detector = rig.detector(config());
    feed_range(&mut detector, 0..READY_STEP + 2, rig.roll_for(None), 0.0);
    assert_eq!(detector.status(), DetectorStatus::Ready);
    let bad = DetectorConfig {
        locator_consecutive: 0,
        ..config()
    };
    assert!(detector.set_config(bad).is_err());
    assert_eq!(
        detector.config(),
        &config(),
        "a rejected config changes nothing"
    );
    assert_eq!(detector.status(), DetectorStatus::Ready);
    let new = DetectorConfig {
        region_consecutive: 2,
        ..config()
    };
    detector.set_config(new).unwrap();
    assert_eq!(detector.config(), &new);
    assert_eq!(detector.status(), DetectorStatus::NoData);
}

#[test]
fn accessors_describe_the_vehicle() {
    let rig = Rig::hexadecarotor();
    let detector: Detector = rig.detector(config());
    assert_eq!(detector.airframe(), "hexadecarotor");
    assert_eq!(detector.rate_hz(), RATE_HZ);
    assert_eq!(detector.partition(), &rig.partition);
    assert_eq!(detector.flags().len(), rig.partition.rotor_count);
    assert_eq!(detector.region_model().meta(), rig.region.meta());
    for region in &rig.partition.regions {
        let locator = detector.locator_model(region.number).unwrap();
        assert_eq!(
            locator.meta().role,
            rotorfdi_lstm::ModelRole::Locator {
                region: region.number as u32
            }
        );
    }
    assert!(detector.locator_model(99).is_none());
}
