//! The daemon under hostile and broken links: garbage, bad checksums, unknown ids, foreign and
//! second vehicles, a reboot, a 10 s outage (UDP and TCP, on the core's injected clock), a
//! 20 000 msg/s flood (real sockets: `daemon_hostile_sockets.rs`; MAVLink 2 signing:
//! `daemon_signing.rs`). Every case must
//! give the right status events, count what it drops, stay bounded and never flag a fault on
//! fault-free input.

use crate::daemon_support as daemon;

use daemon::*;
use mavlink::MavlinkVersion;
use mavlink::dialects::common::{MavCmd, MavMessage, SYSTEM_TIME_DATA};

use rotorfdi::link::{DaemonConfig, DaemonCore, DaemonEvent, protocol};
use rotorfdi::link::{SimVehicle, publish_at_internal_rate};
use rotorfdi_sim::{Airframe, Scenario, SimOptions, Simulation};

/// A well-formed MAVLink 2 frame with a message id no dialect defines.
fn unknown_id_frame() -> Vec<u8> {
    vec![
        0xFD, 4, 0, 0, 0, 1, 1, 0xFF, 0xFF, 0xFF, 1, 2, 3, 4, 0x55, 0xAA,
    ]
}

fn corrupted(mut frame: Vec<u8>) -> Vec<u8> {
    let middle = frame.len() / 2;
    frame[middle] ^= 0x40;
    frame
}

/// Deterministic noise without framing markers (so it is counted as plain garbage).
fn noise(seed: &mut u32, n: usize) -> Vec<u8> {
    (0..n)
        .map(|_| {
            *seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            match (*seed >> 16) as u8 {
                0xFD | 0xFE => 0,
                b => b,
            }
        })
        .collect()
}

fn count(h: &Harness, pred: impl Fn(&DaemonEvent) -> bool) -> usize {
    h.count_events(pred)
}

#[test]
fn garbage_bad_checksums_unknown_ids_and_other_systems_never_reach_the_detector() {
    let mut h = Harness::new(DaemonConfig::default());
    h.choose_vehicle();
    let healthy = h.rig.roll_for(None);
    let motor = 5;
    let (fault_roll, fault_pitch) = (
        h.rig.roll_for(Some(h.rig.region_of(motor))),
        h.rig.pitch_for(motor),
    );
    let mut seed = 7;
    let steps = 300u32;
    // A second vehicle on the same link announces itself first.
    h.datagram(&frame_from(MavlinkVersion::V2, 2, 1, &px4_heartbeat()));
    for _ in 0..steps {
        let t = h.vehicle_ms;
        h.datagram(&noise(&mut seed, 64));
        // The fault signal arrives from everywhere except, intact, from the vehicle.
        h.datagram(&corrupted(frame_from(
            MavlinkVersion::V2,
            1,
            1,
            &target(t, fault_roll, fault_pitch),
        )));
        h.datagram(&unknown_id_frame());
        h.datagram(&frame_from(MavlinkVersion::V2, 2, 1, &attitude(t)));
        h.datagram(&frame_from(
            MavlinkVersion::V2,
            2,
            1,
            &target(t, fault_roll, fault_pitch),
        ));
        h.datagram(&frame_from(MavlinkVersion::V1, 42, 1, &attitude(t)));
        h.datagram(&frame_from(
            MavlinkVersion::V1,
            42,
            1,
            &target(t, fault_roll, fault_pitch),
        ));
        h.datagram(&command_to_daemon(200));
        h.step(healthy, 0.0);
    }
    let c = h.core.counters();
    assert!(h.faults().is_empty(), "{:?}", h.faults());
    assert_eq!(c.attitude_samples, u64::from(steps));
    assert_eq!(c.setpoint_samples, u64::from(steps));
    assert_eq!(c.foreign_frames, 1 + 5 * u64::from(steps));
    assert_eq!(c.ignored_commands, u64::from(steps));
    // Marker bytes inside a corrupted frame may make more candidates; each is counted.
    assert!(c.parse.bad_crc >= u64::from(steps));
    assert!(c.parse.unknown_message_ids >= u64::from(steps));
    assert!(c.parse.garbage_bytes >= 64 * u64::from(steps));
    // Commands from other systems are never answered.
    assert!(
        h.sent_of(|m| matches!(m, MavMessage::COMMAND_ACK(_)))
            .is_empty()
    );
    assert_eq!(count(&h, |e| matches!(e, DaemonEvent::Ready { .. })), 1);
    assert_eq!(count(&h, |e| matches!(e, DaemonEvent::Stale { .. })), 0);
    assert_eq!(count(&h, |e| matches!(e, DaemonEvent::StreamOk { .. })), 1);
    // The same signal from the vehicle is decided: the filters, not the signal, kept it out.
    let decided = (0..60).any(|_| {
        h.step(fault_roll, fault_pitch);
        !h.faults().is_empty()
    });
    assert!(decided);
}

/// Wall seconds of silence, then healthy steps until the streams are judged again.
fn outage(h: &mut Harness, seconds: f64) {
    let healthy = h.rig.roll_for(None);
    h.silence(seconds);
    h.steps(200, healthy, 0.0);
}

#[test]
fn a_10_s_udp_outage_and_a_reboot_give_status_events_and_no_flag() {
    let mut h = Harness::new(DaemonConfig::default());
    h.choose_vehicle();
    let healthy = h.rig.roll_for(None);
    h.steps(200, healthy, 0.0);
    let masks_before = h.sent_of(|m| protocol::fdi_mask_of(m).is_some()).len();
    let heartbeats_before = h.sent_of(|m| matches!(m, MavMessage::HEARTBEAT(_))).len();
    outage(&mut h, 10.0);
    assert_eq!(count(&h, |e| matches!(e, DaemonEvent::Stale { .. })), 1);
    assert_eq!(
        count(
            &h,
            |e| matches!(e, DaemonEvent::Resumed { outage_s, .. } if *outage_s > 9.9 && *outage_s < 10.5)
        ),
        1
    );
    // The daemon kept saying "healthy" and kept asking for the streams while they were gone.
    let masks = h.sent_of(|m| protocol::fdi_mask_of(m).is_some()).len() - masks_before;
    let heartbeats = h.sent_of(|m| matches!(m, MavMessage::HEARTBEAT(_))).len() - heartbeats_before;
    assert!(
        masks >= 10 && heartbeats >= 10,
        "{masks} masks, {heartbeats} heartbeats"
    );
    assert!(count(&h, |e| matches!(e, DaemonEvent::RateLow { .. })) >= 2);
    assert_eq!(count(&h, |e| matches!(e, DaemonEvent::StreamOk { .. })), 2);
    assert_eq!(count(&h, |e| matches!(e, DaemonEvent::Ready { .. })), 2);

    // The autopilot reboots: its clock restarts near zero.
    h.vehicle_ms = 800;
    h.steps(200, healthy, 0.0);
    assert_eq!(count(&h, |e| matches!(e, DaemonEvent::Reboot { .. })), 1);
    assert_eq!(
        count(
            &h,
            |e| matches!(e, DaemonEvent::Reset { reason, flags_cleared: true, .. } if reason == "reboot")
        ),
        1
    );
    assert_eq!(count(&h, |e| matches!(e, DaemonEvent::Ready { .. })), 3);
    assert!(h.faults().is_empty());
    assert_eq!(h.core.mask_bits(), 0);
}

#[test]
fn a_10_s_tcp_outage_through_the_core_requests_the_streams_again_on_reconnect() {
    let mut h = Harness::new(DaemonConfig::default());
    h.core.connected(h.now);
    let healthy = h.rig.roll_for(None);
    let stream_steps = |h: &mut Harness, n: usize| {
        for _ in 0..n {
            h.now += DT;
            let t = h.vehicle_ms;
            let mut bytes = frame_from(MavlinkVersion::V2, 1, 1, &attitude(t));
            bytes.extend(frame_from(
                MavlinkVersion::V2,
                1,
                1,
                &target(t, healthy, 0.0),
            ));
            // TCP chunks do not respect frame boundaries.
            let (a, b) = bytes.split_at(bytes.len() / 3);
            h.core.receive_stream(h.now, a);
            h.core.receive_stream(h.now, b);
            h.vehicle_ms += 20;
            h.tick();
        }
    };
    h.core.receive_stream(
        h.now,
        &frame_from(MavlinkVersion::V2, 1, 1, &px4_heartbeat()),
    );
    h.collect();
    stream_steps(&mut h, 200);
    let requests = |h: &Harness| {
        h.sent_of(|m| matches!(m, MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL))
            .len()
    };
    let before = requests(&h);
    // The connection drops with half a frame in flight.
    let half = frame_from(MavlinkVersion::V2, 1, 1, &attitude(h.vehicle_ms));
    h.core.receive_stream(h.now, &half[..half.len() / 2]);
    h.core.disconnected(h.now, "reset by peer");
    h.silence(10.0);
    let while_down = requests(&h);
    assert!(
        while_down >= before + 2,
        "asked again while the rate was low"
    );
    h.core.connected(h.now);
    h.collect();
    assert_eq!(
        requests(&h),
        while_down + 2,
        "asked again at once on reconnect"
    );
    stream_steps(&mut h, 200);
    let c = h.core.counters();
    assert_eq!(c.parse.truncated, 1);
    assert_eq!(
        count(&h, |e| matches!(e, DaemonEvent::Disconnected { .. })),
        1
    );
    assert_eq!(count(&h, |e| matches!(e, DaemonEvent::Connected { .. })), 2);
    assert_eq!(count(&h, |e| matches!(e, DaemonEvent::Resumed { .. })), 1);
    assert_eq!(c.attitude_samples, 400);
    assert!(h.faults().is_empty());
}

#[test]
fn a_20k_msg_per_s_flood_for_2_s_is_counted_not_stored_and_never_amplified() {
    let mut h = Harness::new(DaemonConfig::default());
    h.choose_vehicle();
    let healthy = h.rig.roll_for(None);
    let motor = 11;
    let (fault_roll, fault_pitch) = (
        h.rig.roll_for(Some(h.rig.region_of(motor))),
        h.rig.pitch_for(motor),
    );
    h.steps(150, healthy, 0.0);
    let sent_before = h.core.counters().frames_sent;
    let mut seed = 99;
    let flood_per_step: u64 = 400; // 20 000 msg/s at the 50 Hz grid
    let steps = 100; // 2 s
    for _ in 0..steps {
        let t = h.vehicle_ms;
        for k in 0..flood_per_step {
            let frame = match k % 5 {
                0 => frame_from(
                    MavlinkVersion::V2,
                    2,
                    1,
                    &target(t, fault_roll, fault_pitch),
                ),
                1 => command_to_daemon(1),
                2 => frame_from(
                    MavlinkVersion::V2,
                    1,
                    1,
                    &MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
                        time_unix_usec: 0,
                        time_boot_ms: t,
                    }),
                ),
                3 => unknown_id_frame(),
                _ => noise(&mut seed, 40),
            };
            h.core.receive_datagram(h.now, &frame);
        }
        h.collect();
        h.step(healthy, 0.0);
    }
    let c = h.core.counters();
    assert!(h.faults().is_empty());
    assert_eq!(count(&h, |e| matches!(e, DaemonEvent::Stale { .. })), 0);
    let flood = flood_per_step * steps / 5;
    assert_eq!(c.foreign_frames, flood);
    assert_eq!(c.ignored_commands, flood);
    // 2 s of 10 answers a second at most: the rest are counted, not answered.
    let answered = h.sent_of(|m| matches!(m, MavMessage::COMMAND_ACK(_))).len() as u64;
    assert!(answered <= 21, "{answered}");
    assert_eq!(c.unanswered_commands, flood - answered);
    // Heartbeats, masks and acks: a few dozen frames, whatever arrived.
    assert!(
        c.frames_sent - sent_before < 40,
        "{}",
        c.frames_sent - sent_before
    );
    assert_eq!(c.parse.unknown_message_ids, flood);
    // The flood left the daemon working: the vehicle's own fault signal is still decided.
    let decided = (0..60).any(|_| {
        h.step(fault_roll, fault_pitch);
        !h.faults().is_empty()
    });
    assert!(decided);
}

/// The shipped detector, if this checkout has weights.
fn shipped_monitor() -> Option<rotorfdi::detector::Monitor> {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let weights = root.join("weights/hexadecarotor");
    if !weights.join(rotorfdi::detector::REGION_FILE).is_file() {
        return None;
    }
    let airframe = Airframe::from_file(&root.join("sim/airframes/hexadecarotor.toml")).unwrap();
    Some(rotorfdi::detector::load_monitor(&weights, &airframe).unwrap())
}

/// The simulator as a PX4 vehicle (system 1), fault-free, hovering.
fn sim_vehicle(seed: u64) -> SimVehicle {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let airframe = Airframe::from_file(&root.join("sim/airframes/hexadecarotor.toml")).unwrap();
    let mut scenario = Scenario::from_file(&root.join("sim/scenarios/hover_low.toml")).unwrap();
    publish_at_internal_rate(&mut scenario);
    let sim = Simulation::new(&airframe, &scenario, vec![], seed, SimOptions::default()).unwrap();
    SimVehicle::new(sim, 1).unwrap()
}

#[test]
fn the_sim_vehicle_amid_hostile_traffic_and_a_reboot_is_never_flagged_by_the_shipped_weights() {
    let Some(monitor) = shipped_monitor() else {
        println!("skipping: no shipped weights");
        return;
    };
    let mut core = DaemonCore::new(monitor, DaemonConfig::default()).unwrap();
    let mut events = Vec::new();
    let mut seed = 3;
    core.start(0.0, "test");
    let mut wall = 0.0;
    // Two flights: the second is the autopilot after a reboot. Simulated autopilots boot
    // 10-60 s before they fly, so take a second flight whose clock starts well before the
    // first one's end.
    let first = sim_vehicle(21);
    let first_end_us = first.simulation().truth().boot_offset_us + 12_000_000;
    let second = (22..)
        .map(sim_vehicle)
        .find(|v| v.simulation().truth().boot_offset_us + 6_000_000 < first_end_us)
        .unwrap();
    for (mut vehicle, seconds) in [(first, 12.0), (second, 10.0)] {
        let start = wall;
        while vehicle.flight_time_s() < seconds {
            wall += DT;
            vehicle.advance_to(wall - start);
            for frame in vehicle.outbox().frames.drain(..) {
                core.receive_datagram(wall, &frame);
                // Every vehicle frame comes with a corrupted copy, garbage and an impostor.
                core.receive_datagram(wall, &corrupted(frame.clone()));
                core.receive_datagram(wall, &noise(&mut seed, 30));
                let mut impostor = frame;
                if impostor.len() > 6 {
                    impostor[5] = 77; // another system id: its checksum no longer matches
                }
                core.receive_datagram(wall, &impostor);
            }
            vehicle.outbox().events.clear();
            core.tick(wall);
            let outbox = core.outbox();
            for frame in outbox.frames.drain(..) {
                vehicle.receive_datagram(&frame);
            }
            events.append(&mut outbox.events);
            outbox.inputs.clear();
        }
    }
    let count = |pred: &dyn Fn(&DaemonEvent) -> bool| events.iter().filter(|e| pred(e)).count();
    let faults: Vec<_> = events
        .iter()
        .filter(|e| matches!(e, DaemonEvent::FaultDetected { .. }))
        .collect();
    assert!(
        faults.is_empty(),
        "false flag on a fault-free flight: {faults:#?}"
    );
    assert_eq!(count(&|e| matches!(e, DaemonEvent::Reboot { .. })), 1);
    assert!(count(&|e| matches!(e, DaemonEvent::Ready { .. })) >= 2);
    assert!(count(&|e| matches!(e, DaemonEvent::StreamOk { .. })) >= 1);
    let c = core.counters();
    assert!(c.parse.bad_crc > 1000, "{c:?}");
    assert_eq!(core.mask_bits(), 0);
}
