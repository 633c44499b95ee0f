//! The daemon core without sockets: frames in, frames and events out, on a fake clock.

use crate::daemon_support as daemon;

use daemon::*;
use mavlink::MavlinkVersion;
use mavlink::dialects::common::{
    COMMAND_ACK_DATA, COMMAND_LONG_DATA, MavAutopilot, MavCmd, MavMessage, MavResult, MavSeverity,
    MavType,
};
use rotorfdi::link::{DaemonConfig, DaemonEvent, VehicleId, protocol};

fn interval_requests(h: &Harness) -> Vec<(u8, u8, f32, f32)> {
    h.sent
        .iter()
        .filter_map(|f| match &f.message {
            MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
                Some((c.target_system, c.target_component, c.param1, c.param2))
            }
            _ => None,
        })
        .collect()
}

fn masks(h: &Harness) -> Vec<(u32, i32)> {
    h.sent
        .iter()
        .filter_map(|f| match &f.message {
            MavMessage::NAMED_VALUE_INT(v) if v.name.to_str() == Ok("FDI_MASK") => {
                Some((v.time_boot_ms, v.value))
            }
            _ => None,
        })
        .collect()
}

/// Steps until a fault is decided (at most `limit`), returning how many it took.
fn steps_to_decision(h: &mut Harness, roll: f32, pitch: f32, limit: usize) -> Option<usize> {
    for k in 1..=limit {
        h.step(roll, pitch);
        if !h.faults().is_empty() {
            return Some(k);
        }
    }
    None
}

#[test]
fn the_first_autopilot_heartbeat_chooses_the_vehicle_and_intervals_are_requested() {
    let mut h = Harness::new(DaemonConfig::default());
    assert!(matches!(
        h.events[0],
        DaemonEvent::Started {
            rotor_count: 16,
            ..
        }
    ));
    // A ground station and another companion computer are not vehicles.
    h.datagram(&frame_from(
        MavlinkVersion::V2,
        255,
        190,
        &heartbeat(MavType::MAV_TYPE_GCS, MavAutopilot::MAV_AUTOPILOT_INVALID),
    ));
    h.datagram(&frame_from(
        MavlinkVersion::V2,
        4,
        191,
        &heartbeat(
            MavType::MAV_TYPE_ONBOARD_CONTROLLER,
            MavAutopilot::MAV_AUTOPILOT_PX4,
        ),
    ));
    h.datagram(&frame_from(
        MavlinkVersion::V2,
        5,
        1,
        &heartbeat(
            MavType::MAV_TYPE_QUADROTOR,
            MavAutopilot::MAV_AUTOPILOT_INVALID,
        ),
    ));
    assert_eq!(h.core.vehicle(), None);
    assert!(interval_requests(&h).is_empty());
    h.datagram(&frame_from(MavlinkVersion::V2, 3, 1, &px4_heartbeat()));
    assert_eq!(
        h.core.vehicle(),
        Some(VehicleId {
            system_id: 3,
            component_id: 1,
            mavlink_version: 2
        })
    );
    assert!(h.events.iter().any(|e| matches!(
        e,
        DaemonEvent::Vehicle { system_id: 3, autopilot, .. } if autopilot == "MAV_AUTOPILOT_PX4"
    )));
    // ATTITUDE and ATTITUDE_TARGET at the models' 50 Hz, addressed to the vehicle.
    assert_eq!(
        interval_requests(&h),
        vec![(3, 1, 30.0, 20_000.0), (3, 1, 83.0, 20_000.0)]
    );
    // Our frames now come from the vehicle's system, as an onboard computer.
    let last = h.sent.last().unwrap();
    assert_eq!(last.header.system_id, 3);
    assert_eq!(last.header.component_id, 191);
    // A second autopilot does not take over.
    h.datagram(&frame_from(MavlinkVersion::V2, 9, 1, &px4_heartbeat()));
    assert_eq!(h.core.vehicle().unwrap().system_id, 3);
}

#[test]
fn a_configured_system_id_waits_for_that_vehicle() {
    let mut h = Harness::new(DaemonConfig {
        vehicle_system_id: Some(7),
        ..DaemonConfig::default()
    });
    h.datagram(&frame_from(MavlinkVersion::V2, 1, 1, &px4_heartbeat()));
    assert_eq!(h.core.vehicle(), None);
    h.datagram(&frame_from(MavlinkVersion::V2, 7, 1, &px4_heartbeat()));
    assert_eq!(h.core.vehicle().unwrap().system_id, 7);
}

#[test]
fn a_second_vehicle_never_reaches_the_detector() {
    let mut h = Harness::new(DaemonConfig::default());
    h.choose_vehicle();
    h.datagram(&frame_from(MavlinkVersion::V2, 2, 1, &px4_heartbeat()));
    let (fault_roll, fault_pitch) = (h.rig.roll_for(Some(h.rig.region_of(5))), h.rig.pitch_for(5));
    let healthy = h.rig.roll_for(None);
    for k in 0..150u32 {
        // Vehicle 2 flies a clear fault signal at the same times; vehicle 1 is healthy.
        let t = h.vehicle_ms;
        h.datagram(&frame_from(MavlinkVersion::V2, 2, 1, &attitude(t)));
        h.datagram(&frame_from(
            MavlinkVersion::V2,
            2,
            1,
            &target(t, fault_roll, fault_pitch),
        ));
        // A gimbal on vehicle 1 sending attitude does not count either.
        h.datagram(&frame_from(MavlinkVersion::V2, 1, 154, &attitude(t + k)));
        h.step(healthy, 0.0);
    }
    assert!(h.faults().is_empty());
    let counters = h.core.counters();
    assert_eq!(counters.attitude_samples, 150);
    assert_eq!(counters.setpoint_samples, 150);
    assert_eq!(counters.foreign_frames, 1 + 3 * 150);
    // The same signal from the chosen vehicle is decided: the filter, not the signal, kept it
    // out.
    assert!(steps_to_decision(&mut h, fault_roll, fault_pitch, 50).is_some());
}

#[test]
fn garbage_bad_checksums_and_truncation_are_counted_and_skipped() {
    let mut h = Harness::new(DaemonConfig::default());
    h.choose_vehicle();
    let mut seed = 0x1234_5678u32;
    let mut noise = |n: usize| -> Vec<u8> {
        (0..n)
            .map(|_| {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                // Plenty of framing markers among the noise.
                match seed >> 29 {
                    0 => 0xFD,
                    1 => 0xFE,
                    _ => (seed >> 16) as u8,
                }
            })
            .collect()
    };
    let healthy = h.rig.roll_for(None);
    let mut stream = Vec::new();
    let mut good = 0;
    for k in 0..200u32 {
        let t = 60_000 + 20 * k;
        stream.extend(noise(37));
        stream.extend(frame_from(MavlinkVersion::V2, 1, 1, &attitude(t)));
        let mut corrupt = frame_from(MavlinkVersion::V2, 1, 1, &target(t, 0.5, 0.5));
        let middle = corrupt.len() / 2;
        corrupt[middle] ^= 0x40;
        stream.extend(corrupt);
        stream.extend(frame_from(
            MavlinkVersion::V1,
            1,
            1,
            &target(t, healthy, 0.0),
        ));
        good += 2;
    }
    // A tail of non-marker bytes resolves any false candidate still waiting for its length.
    stream.extend([0u8; 300]);
    // Delivered in odd-sized chunks, as a serial port would.
    let mut now = h.now;
    for chunk in stream.chunks(97) {
        now += 0.001;
        h.core.receive_stream(now, chunk);
    }
    h.collect();
    let parse = h.core.counters().parse;
    // Noise may contain a lucky valid frame only with vanishing probability; everything good
    // got through, every corrupted frame was caught.
    assert_eq!(parse.frames, 1 + good);
    assert!(parse.bad_crc >= 200, "{parse:?}");
    assert!(parse.garbage_bytes >= 200 * 37);
    assert_eq!(h.core.counters().attitude_samples, 200);
    assert_eq!(h.core.counters().setpoint_samples, 200);
    // The healthy signal from mixed MAVLink 1 / 2 frames filled the windows, nothing decided.
    assert!(
        h.events
            .iter()
            .any(|e| matches!(e, DaemonEvent::Ready { .. }))
    );
    assert!(h.faults().is_empty());

    // A datagram cut short and a datagram of pure noise: counted, nothing else.
    let before = h.core.counters().parse;
    let whole = frame_from(MavlinkVersion::V2, 1, 1, &attitude(70_000));
    h.datagram(&whole[..whole.len() - 3]);
    let cut = h.core.counters().parse;
    assert_eq!(cut.truncated, before.truncated + 1);
    assert_eq!(
        cut.garbage_bytes,
        before.garbage_bytes + whole.len() as u64 - 3
    );
    h.datagram(&noise(500));
    h.datagram(&[]);
    let after = h.core.counters().parse;
    assert_eq!(after.frames, before.frames);
    assert_eq!(after.garbage_bytes, cut.garbage_bytes + 500);
    // A marker byte claiming a long frame does not hide the frame after it in a datagram.
    let mut tricky = vec![0xFE, 200, 0, 1, 1, 0];
    tricky.extend(frame_from(MavlinkVersion::V2, 1, 1, &attitude(70_020)));
    h.datagram(&tricky);
    assert_eq!(h.core.counters().parse.frames, after.frames + 1);
}

#[test]
fn a_mavlink1_vehicle_is_answered_in_mavlink1() {
    let mut h = Harness::new(DaemonConfig::default());
    h.datagram(&frame_from(MavlinkVersion::V1, 1, 1, &px4_heartbeat()));
    assert_eq!(h.core.vehicle().unwrap().mavlink_version, 1);
    let last = h.sent.last().unwrap();
    assert_eq!(last.version, MavlinkVersion::V1);
    assert_eq!(interval_requests(&h).len(), 2);
}

#[test]
fn a_stale_stream_restarts_the_windows_and_no_evidence_crosses_the_gap() {
    let mut h = Harness::new(DaemonConfig::default());
    h.choose_vehicle();
    let healthy = h.rig.roll_for(None);
    let (roll, pitch) = (
        h.rig.roll_for(Some(h.rig.region_of(11))),
        h.rig.pitch_for(11),
    );
    h.steps(30, healthy, 0.0);
    // From a fresh start, the fault signal is decided after this many steps.
    let mut fresh = Harness::new(DaemonConfig::default());
    fresh.choose_vehicle();
    let from_fresh = steps_to_decision(&mut fresh, roll, pitch, 100).unwrap();
    assert!(from_fresh > 3);

    // Three steps of fault signal, then the setpoint stream stops for 300 ms of wall time.
    h.steps(3, roll, pitch);
    for _ in 0..15 {
        h.now += 0.02;
        let t = h.vehicle_ms;
        h.vehicle_sends(&attitude(t));
        h.vehicle_ms += 20;
        h.tick();
    }
    let stale: Vec<_> = h
        .events
        .iter()
        .filter_map(|e| match e {
            DaemonEvent::Stale { streams, age_s, .. } => Some((streams.clone(), *age_s)),
            _ => None,
        })
        .collect();
    assert_eq!(stale.len(), 1);
    assert_eq!(stale[0].0, vec!["setpoint".to_string()]);
    assert!(stale[0].1 > 0.2 && stale[0].1 < 0.25, "{stale:?}");
    assert!(h.core.is_stale());
    assert!(h.events.iter().any(|e| matches!(e, DaemonEvent::Reset { reason, flags_cleared: false, .. } if reason == "stale")));

    // Both streams again: resumed, and the decision needs exactly as many steps as from a
    // fresh start (the three steps before the gap count for nothing).
    let resumed_at = h.events.len();
    let after_gap = steps_to_decision(&mut h, roll, pitch, 100).unwrap();
    assert_eq!(after_gap, from_fresh);
    assert!(!h.core.is_stale());
    assert_eq!(
        h.events[resumed_at..]
            .iter()
            .filter(|e| matches!(e, DaemonEvent::Resumed { .. }))
            .count(),
        1
    );
    let DaemonEvent::FaultDetected { motor, region, .. } = h.faults()[0] else {
        unreachable!()
    };
    assert_eq!((*motor, *region), (11, h.rig.region_of(11)));
}

#[test]
fn a_fault_sends_statustext_and_the_mask_goes_out_at_once_and_every_second() {
    let mut h = Harness::new(DaemonConfig::default());
    h.choose_vehicle();
    h.silence(2.05);
    // Healthy mask at 1 Hz from the moment the vehicle is known: t = 0, 1, 2 s.
    assert_eq!(
        masks(&h).iter().map(|m| m.1).collect::<Vec<_>>(),
        vec![0, 0, 0]
    );
    let healthy = h.rig.roll_for(None);
    h.steps(20, healthy, 0.0);
    let before = masks(&h).len();
    let motor = 8;
    let (roll, pitch) = (
        h.rig.roll_for(Some(h.rig.region_of(motor))),
        h.rig.pitch_for(motor),
    );
    steps_to_decision(&mut h, roll, pitch, 100).unwrap();
    let expected_mask = 1i32 << (motor - 1);
    let now_masks = masks(&h);
    assert_eq!(
        now_masks.last().unwrap().1,
        expected_mask,
        "sent on the change"
    );
    assert!(now_masks.len() <= before + 2);
    // Stamped with the vehicle clock of the last sample.
    assert_eq!(now_masks.last().unwrap().0, h.vehicle_ms - 20);
    let texts = h.sent_of(|m| matches!(m, MavMessage::STATUSTEXT(_)));
    assert_eq!(texts.len(), 1);
    let MavMessage::STATUSTEXT(text) = &texts[0].message else {
        unreachable!()
    };
    assert_eq!(text.severity, MavSeverity::MAV_SEVERITY_CRITICAL);
    let region = h.rig.region_of(motor);
    assert_eq!(
        text.text.to_str().unwrap(),
        format!("FDI: motor {motor} failed (region {region})")
    );
    let DaemonEvent::FaultDetected {
        mask,
        first_evidence_time_s,
        decision_time_s,
        ..
    } = h.faults()[0]
    else {
        unreachable!()
    };
    assert_eq!(*mask, 1u64 << (motor - 1));
    assert!(first_evidence_time_s < decision_time_s);
    // Then every second, latched: still the same mask.
    let count = masks(&h).len();
    h.steps(110, roll, pitch);
    let later = masks(&h);
    assert_eq!(later.len(), count + 2);
    assert!(later[count..].iter().all(|m| m.1 == expected_mask));
    assert_eq!(h.faults().len(), 1);
    assert_eq!(
        protocol::fdi_mask_of(&protocol::fdi_mask(0, u64::from(u32::MAX))),
        Some(u32::MAX)
    );
}

#[test]
fn a_reboot_resets_everything_and_requests_the_streams_again() {
    let mut h = Harness::new(DaemonConfig::default());
    h.choose_vehicle();
    let motor = 3;
    let (roll, pitch) = (
        h.rig.roll_for(Some(h.rig.region_of(motor))),
        h.rig.pitch_for(motor),
    );
    steps_to_decision(&mut h, roll, pitch, 100).unwrap();
    assert_eq!(h.core.mask_bits(), 1 << (motor - 1));
    let requests_before = interval_requests(&h).len();
    // Back to 1.5 s after boot.
    h.vehicle_ms = 1_500;
    let healthy = h.rig.roll_for(None);
    h.step(healthy, 0.0);
    assert_eq!(
        h.count_events(
            |e| matches!(e, DaemonEvent::Reboot { previous_vehicle_time_s, vehicle_time_s, .. }
            if *previous_vehicle_time_s > 60.0 && (*vehicle_time_s - 1.5).abs() < 1e-9)
        ),
        1
    );
    assert!(h.events.iter().any(|e| matches!(e, DaemonEvent::Reset { reason, flags_cleared: true, .. } if reason == "reboot")));
    assert_eq!(interval_requests(&h).len(), requests_before + 2);
    assert_eq!(h.core.mask_bits(), 0);
    assert_eq!(masks(&h).last().unwrap().1, 0);
    // A small step back (reordering) is not a reboot.
    h.steps(10, healthy, 0.0);
    h.vehicle_ms -= 200;
    h.steps(3, healthy, 0.0);
    assert_eq!(
        h.count_events(|e| matches!(e, DaemonEvent::Reboot { .. })),
        1
    );
    // The detector works again after the reboot.
    assert!(steps_to_decision(&mut h, roll, pitch, 100).is_some());
}

#[test]
fn acks_of_our_requests_are_reported_and_commands_from_others_ignored() {
    let mut h = Harness::new(DaemonConfig::default());
    h.choose_vehicle();
    let ack = |result| {
        MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            result,
            ..COMMAND_ACK_DATA::DEFAULT
        })
    };
    h.vehicle_sends(&ack(MavResult::MAV_RESULT_ACCEPTED));
    h.vehicle_sends(&ack(MavResult::MAV_RESULT_DENIED));
    // Only two were asked for.
    h.vehicle_sends(&ack(MavResult::MAV_RESULT_ACCEPTED));
    let acks: Vec<_> = h
        .events
        .iter()
        .filter_map(|e| match e {
            DaemonEvent::CommandAck {
                command, accepted, ..
            } => Some((command.clone(), *accepted)),
            _ => None,
        })
        .collect();
    assert_eq!(
        acks,
        vec![
            ("MAV_CMD_SET_MESSAGE_INTERVAL".to_string(), true),
            ("MAV_CMD_SET_MESSAGE_INTERVAL".to_string(), false)
        ]
    );
    let sent_before = h.sent.len();
    h.datagram(&command_to_daemon(200));
    assert_eq!(
        h.sent.len(),
        sent_before,
        "a foreign command gets no answer"
    );
    assert_eq!(h.core.counters().ignored_commands, 1);
    h.datagram(&command_to_daemon(1));
    assert_eq!(h.core.counters().ignored_commands, 2);
    let answers = h.sent_of(|m| matches!(m, MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_UNSUPPORTED));
    assert_eq!(answers.len(), 1);
}

#[test]
fn low_rates_are_reported_and_requested_again_until_they_are_ok() {
    let mut h = Harness::new(DaemonConfig::default());
    h.choose_vehicle();
    let healthy = h.rig.roll_for(None);
    // 20 Hz: every step of 50 ms.
    for _ in 0..260 {
        h.now += 0.05;
        let t = h.vehicle_ms;
        h.vehicle_sends(&attitude(t));
        h.vehicle_sends(&target(t, healthy, 0.0));
        h.vehicle_ms += 50;
        h.tick();
    }
    let lows: Vec<(f64, f64)> = h
        .events
        .iter()
        .filter_map(|e| match e {
            DaemonEvent::RateLow {
                wall_time_s,
                attitude_hz,
                ..
            } => Some((*wall_time_s, *attitude_hz)),
            _ => None,
        })
        .collect();
    // 13 s at 20 Hz: first judged after the 2 s window, then again every 5 s.
    assert_eq!(lows.len(), 3, "{lows:?}");
    assert!(lows.iter().all(|(_, hz)| (*hz - 20.0).abs() < 1.0));
    assert!((lows[1].0 - lows[0].0 - 5.0).abs() < 0.1);
    assert_eq!(interval_requests(&h).len(), 2 * (1 + lows.len()));
    assert_eq!(
        h.count_events(|e| matches!(e, DaemonEvent::StreamOk { .. })),
        0
    );
    h.steps(150, healthy, 0.0);
    let ok: Vec<_> = h
        .events
        .iter()
        .filter_map(|e| match e {
            DaemonEvent::StreamOk {
                attitude_hz,
                attitude_message,
                ..
            } => Some((*attitude_hz, attitude_message.clone())),
            _ => None,
        })
        .collect();
    assert_eq!(ok.len(), 1);
    assert!((ok[0].0 - 50.0).abs() < 1.0);
    assert_eq!(ok[0].1, "ATTITUDE");
}

#[test]
fn the_first_attitude_message_kind_is_kept() {
    use mavlink::dialects::common::ATTITUDE_QUATERNION_DATA;
    let mut h = Harness::new(DaemonConfig::default());
    h.choose_vehicle();
    h.vehicle_sends(&MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
        time_boot_ms: h.vehicle_ms,
        q1: 1.0,
        q2: 0.0,
        q3: 0.0,
        q4: 0.0,
        rollspeed: 0.0,
        pitchspeed: 0.0,
        yawspeed: 0.0,
        ..ATTITUDE_QUATERNION_DATA::DEFAULT
    }));
    h.steps(5, 0.0, 0.0);
    let counters = h.core.counters();
    assert_eq!(counters.attitude_samples, 1);
    assert_eq!(counters.unused_attitude_messages, 5);
    assert_eq!(
        h.core.attitude_source(),
        Some(rotorfdi::link::AttitudeSource::Quaternion)
    );
    // Requests from now on ask for the message in use.
    h.silence(2.1);
    let requests = interval_requests(&h);
    assert_eq!(requests.last().unwrap().2, 83.0);
    assert_eq!(requests[requests.len() - 2].2, 31.0);
}

#[test]
fn the_operators_reset_command_clears_the_flags_and_the_detector_decides_again() {
    let mut h = Harness::new(DaemonConfig::default());
    h.choose_vehicle();
    h.steps(20, h.rig.roll_for(None), 0.0);
    let motor = 8;
    let (roll, pitch) = (
        h.rig.roll_for(Some(h.rig.region_of(motor))),
        h.rig.pitch_for(motor),
    );
    steps_to_decision(&mut h, roll, pitch, 100).unwrap();
    assert_eq!(h.core.mask_bits(), 1 << (motor - 1));
    // A ground station (system 255) sends MAV_CMD_USER_1 with param1 = 1 to the daemon.
    let reset = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: 1.0,
        command: MavCmd::MAV_CMD_USER_1,
        target_system: 1,
        target_component: 191,
        ..COMMAND_LONG_DATA::DEFAULT
    });
    h.datagram(&frame_from(MavlinkVersion::V2, 255, 190, &reset));
    assert_eq!(h.core.mask_bits(), 0, "flags cleared");
    assert_eq!(
        masks(&h).last().unwrap().1,
        0,
        "the cleared mask goes out at once"
    );
    let acks = h.sent_of(|m| {
        matches!(m, MavMessage::COMMAND_ACK(a)
            if a.command == MavCmd::MAV_CMD_USER_1 && a.result == MavResult::MAV_RESULT_ACCEPTED
                && a.target_system == 255)
    });
    assert_eq!(acks.len(), 1);
    assert_eq!(h.core.counters().operator_resets, 1);
    assert_eq!(
        h.count_events(|e| matches!(e, DaemonEvent::Reset { reason, flags_cleared: true, .. } if reason == "operator")),
        1
    );
    // Any other parameter, or another command, resets nothing.
    let not_reset = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: 0.0,
        ..match reset {
            MavMessage::COMMAND_LONG(c) => c,
            _ => unreachable!(),
        }
    });
    h.datagram(&frame_from(MavlinkVersion::V2, 255, 190, &not_reset));
    assert_eq!(h.core.counters().operator_resets, 1);
    // Watching again: the same failure is decided afresh.
    for _ in 0..300 {
        h.step(roll, pitch);
        if h.faults().len() == 2 {
            break;
        }
    }
    assert_eq!(h.faults().len(), 2);
    assert_eq!(h.core.mask_bits(), 1 << (motor - 1));
}

#[test]
fn with_rearm_after_the_daemon_flags_a_second_failure_beside_the_first() {
    let config = DaemonConfig {
        rearm_after_s: Some(1.0),
        ..DaemonConfig::default()
    };
    let mut h = Harness::new(config);
    h.choose_vehicle();
    let healthy = h.rig.roll_for(None);
    h.steps(20, healthy, 0.0);
    let failure = |h: &Harness, motor: usize| {
        (
            h.rig.roll_for(Some(h.rig.region_of(motor))),
            h.rig.pitch_for(motor),
        )
    };
    let (first, second) = (8, 3);
    let (roll, pitch) = failure(&h, first);
    steps_to_decision(&mut h, roll, pitch, 100).unwrap();
    // The reallocated vehicle flies level again; a second later the detector is rearmed.
    h.steps(60, healthy, 0.0);
    assert_eq!(
        h.count_events(
            |e| matches!(e, DaemonEvent::Rearmed { mask, .. } if *mask == 1 << (first - 1))
        ),
        1
    );
    let (roll, pitch) = failure(&h, second);
    for _ in 0..300 {
        h.step(roll, pitch);
        if h.faults().len() == 2 {
            break;
        }
    }
    assert_eq!(h.faults().len(), 2);
    assert_eq!(h.core.mask_bits(), (1 << (first - 1)) | (1 << (second - 1)));
    assert_eq!(
        masks(&h).last().unwrap().1,
        (1 << (first - 1)) | (1 << (second - 1))
    );
    // Without the setting the detector stays latched on the first (the default).
    let mut latched = Harness::new(DaemonConfig::default());
    latched.choose_vehicle();
    latched.steps(20, healthy, 0.0);
    let (roll, pitch) = failure(&latched, first);
    steps_to_decision(&mut latched, roll, pitch, 100).unwrap();
    latched.steps(60, healthy, 0.0);
    let (roll, pitch) = failure(&latched, second);
    latched.steps(300, roll, pitch);
    assert_eq!(latched.faults().len(), 1);
    assert_eq!(latched.core.mask_bits(), 1 << (first - 1));
}
