//! The simulator as a MAVLink vehicle, without sockets: PX4's default stream rates, interval
//! requests, failure injection, and reallocation on the daemon's mask.

use crate::daemon_support::ground_command as command;

use std::path::PathBuf;

use mavlink::dialects::common::{MavCmd, MavMessage, MavResult};
use mavlink::{MavHeader, MavlinkVersion};
use rotorfdi::link::{
    FAILURE_TYPE_OFF, FAILURE_TYPE_OK, FAILURE_UNIT_SYSTEM_MOTOR, FrameParser, ParsedFrame,
    SimVehicle, VehicleEvent, encode_frame, protocol, publish_at_internal_rate,
};
use rotorfdi_sim::{Airframe, Randomization, Scenario, SimOptions, Simulation};

fn vehicle() -> SimVehicle {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let airframe = Airframe::from_file(&root.join("sim/airframes/hexadecarotor.toml")).unwrap();
    let mut scenario = Scenario::from_file(&root.join("sim/scenarios/hover_low.toml")).unwrap();
    scenario.randomization = Randomization::none();
    publish_at_internal_rate(&mut scenario);
    let sim = Simulation::new(&airframe, &scenario, vec![], 7, SimOptions::default()).unwrap();
    SimVehicle::new(sim, 1).unwrap()
}

fn sent(vehicle: &mut SimVehicle) -> Vec<ParsedFrame> {
    let mut parser = FrameParser::new();
    let mut frames = Vec::new();
    for bytes in vehicle.outbox().frames.drain(..) {
        parser.push_datagram(&bytes, |f| frames.push(f));
    }
    assert_eq!(parser.counters().garbage_bytes, 0);
    frames
}

fn events(vehicle: &mut SimVehicle) -> Vec<VehicleEvent> {
    vehicle.outbox().events.drain(..).collect()
}

fn count(frames: &[ParsedFrame], id: u32) -> usize {
    frames
        .iter()
        .filter(|f| mavlink::Message::message_id(&f.message) == id)
        .count()
}

fn acks(frames: &[ParsedFrame]) -> Vec<(MavCmd, MavResult)> {
    frames
        .iter()
        .filter_map(|f| match &f.message {
            MavMessage::COMMAND_ACK(a) => Some((a.command, a.result)),
            _ => None,
        })
        .collect()
}

#[test]
fn streams_start_at_px4_normal_rates_and_follow_interval_requests() {
    let mut v = vehicle();
    v.advance_to(1.0);
    sent(&mut v);
    v.advance_to(3.0);
    let frames = sent(&mut v);
    // Two seconds at PX4's normal-mode defaults.
    let attitude = count(&frames, protocol::ATTITUDE_ID);
    assert!((29..=31).contains(&attitude), "{attitude}");
    assert_eq!(count(&frames, protocol::ATTITUDE_TARGET_ID), 4);
    assert_eq!(count(&frames, 0), 2, "heartbeat at 1 Hz");
    let h = frames
        .iter()
        .find_map(|f| match &f.message {
            MavMessage::HEARTBEAT(h) => Some(h.clone()),
            _ => None,
        })
        .unwrap();
    assert_eq!(
        h.autopilot,
        mavlink::dialects::common::MavAutopilot::MAV_AUTOPILOT_PX4
    );

    v.receive_datagram(&command(
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [30.0, 20_000.0, 0.0],
        1,
    ));
    v.receive_datagram(&command(
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [83.0, 20_000.0, 0.0],
        1,
    ));
    v.receive_datagram(&command(
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [33.0, 20_000.0, 0.0],
        1,
    ));
    // Addressed to another vehicle: not ours to answer.
    v.receive_datagram(&command(
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [30.0, 1_000_000.0, 0.0],
        2,
    ));
    let answers = acks(&sent(&mut v));
    assert_eq!(
        answers,
        vec![
            (
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                MavResult::MAV_RESULT_ACCEPTED
            ),
            (
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                MavResult::MAV_RESULT_ACCEPTED
            ),
            (
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                MavResult::MAV_RESULT_DENIED
            ),
        ]
    );
    assert_eq!(v.interval_us(protocol::ATTITUDE_ID), Some(20_000));
    v.advance_to(5.0);
    let frames = sent(&mut v);
    let times: Vec<u32> = frames
        .iter()
        .filter_map(|f| match &f.message {
            MavMessage::ATTITUDE(a) => Some(a.time_boot_ms),
            _ => None,
        })
        .collect();
    assert!((99..=101).contains(&times.len()), "{}", times.len());
    assert!(
        times.windows(2).all(|w| w[1] - w[0] == 20),
        "50 Hz on the vehicle clock"
    );
    assert!((99..=101).contains(&count(&frames, protocol::ATTITUDE_TARGET_ID)));
    // -1 turns a stream off, 0 restores the default.
    v.receive_datagram(&command(
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [30.0, -1.0, 0.0],
        1,
    ));
    v.advance_to(6.0);
    assert_eq!(count(&sent(&mut v), protocol::ATTITUDE_ID), 0);
    v.receive_datagram(&command(
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [30.0, 0.0, 0.0],
        1,
    ));
    assert_eq!(v.interval_us(protocol::ATTITUDE_ID), Some(66_667));
}

#[test]
fn failures_are_injected_like_px4_sitl_and_the_mask_reallocates() {
    let mut v = vehicle();
    v.advance_to(2.0);
    sent(&mut v);
    events(&mut v);
    let inject = |motor: f32, kind: f32| {
        command(
            MavCmd::MAV_CMD_INJECT_FAILURE,
            [FAILURE_UNIT_SYSTEM_MOTOR, kind, motor],
            1,
        )
    };
    v.receive_datagram(&inject(17.0, FAILURE_TYPE_OFF));
    v.receive_datagram(&inject(5.0, 7.0));
    v.receive_datagram(&command(
        MavCmd::MAV_CMD_INJECT_FAILURE,
        [100.0, FAILURE_TYPE_OFF, 5.0],
        1,
    ));
    v.receive_datagram(&inject(5.0, FAILURE_TYPE_OFF));
    let answers = acks(&sent(&mut v));
    let results: Vec<MavResult> = answers.iter().map(|a| a.1).collect();
    assert_eq!(
        results,
        vec![
            MavResult::MAV_RESULT_DENIED,
            MavResult::MAV_RESULT_UNSUPPORTED,
            MavResult::MAV_RESULT_UNSUPPORTED,
            MavResult::MAV_RESULT_ACCEPTED
        ]
    );
    let faults = &v.simulation().truth().faults;
    assert_eq!(faults.len(), 1);
    assert_eq!(faults[0].motor, 5);
    assert!((faults[0].time_s - 2.0).abs() < 0.01);
    let injected: Vec<_> = events(&mut v)
        .into_iter()
        .filter(|e| matches!(e, VehicleEvent::Injected { .. }))
        .collect();
    assert!(matches!(&injected[..], [VehicleEvent::Injected { motors, .. }] if motors == &vec![5]));

    // The daemon's mask (from any sender) reallocates once per change.
    let mask_frame = |mask: u64| {
        encode_frame(
            MavlinkVersion::V2,
            MavHeader {
                system_id: 1,
                component_id: 191,
                sequence: 0,
            },
            &protocol::fdi_mask(2_000, mask),
        )
        .unwrap()
    };
    v.advance_to(2.5);
    v.receive_datagram(&mask_frame(1 << 4));
    v.receive_datagram(&mask_frame(1 << 4));
    assert!(v.simulation().failed_mask()[4]);
    assert_eq!(
        v.simulation().failed_mask().iter().filter(|f| **f).count(),
        1
    );
    let reallocated: Vec<_> = events(&mut v)
        .into_iter()
        .filter_map(|e| match e {
            VehicleEvent::Reallocated { motors, mask, .. } => Some((motors, mask)),
            _ => None,
        })
        .collect();
    assert_eq!(reallocated, vec![(vec![5], 16)]);
    // Flying on, the status reports the failed and the avoided motor.
    v.advance_to(6.0);
    let status = events(&mut v)
        .into_iter()
        .filter_map(|e| match e {
            VehicleEvent::Status {
                failed_motors,
                reallocated_motors,
                max_attitude_error_deg,
                ..
            } => Some((failed_motors, reallocated_motors, max_attitude_error_deg)),
            _ => None,
        })
        .next_back()
        .unwrap();
    assert_eq!(status.0, vec![5]);
    assert_eq!(status.1, vec![5]);
    assert!(status.2.is_finite());
    // FAILURE_TYPE_OK repairs it.
    v.receive_datagram(&inject(5.0, FAILURE_TYPE_OK));
    assert!(v.simulation().truth().faults.is_empty());
    let flight = v.into_flight();
    assert!(
        flight.attitude.len() > 1000,
        "recorded at the internal rate"
    );
}
