//! MAVLink 2 signing in the daemon: with `--signing-key`, only correctly signed frames with a
//! fresh timestamp reach the detector, the daemon's own frames verify with an independent
//! implementation (the mavlink crate's), and without a key nothing changes.

use crate::daemon_support as daemon;

use std::time::{Duration, SystemTime, UNIX_EPOCH};

use daemon::*;
use mavlink::dialects::common::MavMessage;
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, SigningConfig, SigningData};
use rotorfdi::link::{
    DaemonConfig, DaemonCore, DaemonEvent, NEW_STREAM_TOLERANCE, SigningKey, encode_signed_frame,
    signature_timestamp,
};

const KEY: [u8; 32] = [0x5A; 32];

fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

/// A harness whose core requires signing, its clock tied to the real Unix time.
fn signed_harness() -> Harness {
    let mut h = Harness::new(DaemonConfig::default());
    let core = DaemonCore::new(monitor(&h.rig), DaemonConfig::default())
        .unwrap()
        .with_signing(SigningKey::from_bytes(KEY));
    h.core = core;
    h.core.set_unix_time(h.now, unix_now());
    h.events.clear();
    h.sent.clear();
    let now = h.now;
    h.core.start(now, "test");
    h.collect();
    h
}

/// Signs like the vehicle would, with its own timestamps.
struct SignedVehicle {
    key: SigningKey,
    timestamp: u64,
}

impl SignedVehicle {
    fn new() -> SignedVehicle {
        SignedVehicle {
            key: SigningKey::from_bytes(KEY),
            timestamp: signature_timestamp(unix_now()),
        }
    }

    fn frame(&mut self, message: &MavMessage) -> Vec<u8> {
        self.timestamp += 1;
        let header = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        };
        encode_signed_frame(header, message, &self.key, 0, self.timestamp)
    }

    fn step(&mut self, h: &mut Harness, roll: f32) {
        h.now += DT;
        let t = h.vehicle_ms;
        let a = self.frame(&attitude(t));
        let b = self.frame(&target(t, roll, 0.0));
        h.datagram(&a);
        h.datagram(&b);
        h.vehicle_ms += 20;
        h.tick();
    }
}

#[test]
fn with_a_key_only_correctly_signed_fresh_frames_reach_the_detector() {
    let mut h = signed_harness();
    assert!(
        h.events
            .iter()
            .any(|e| matches!(e, DaemonEvent::Started { signing: true, .. }))
    );
    let mut vehicle = SignedVehicle::new();
    // Unsigned (MAVLink 2 and 1) and wrongly keyed heartbeats choose nothing.
    h.vehicle_sends(&px4_heartbeat());
    h.datagram(&frame_from(MavlinkVersion::V1, 1, 1, &px4_heartbeat()));
    let mut impostor = SignedVehicle {
        key: SigningKey::from_bytes([0x11; 32]),
        ..SignedVehicle::new()
    };
    h.datagram(&impostor.frame(&px4_heartbeat()));
    // A good frame with one payload bit flipped and its checksum fixed up is a forgery.
    let mut forged = vehicle.frame(&px4_heartbeat());
    forged[10] ^= 0x01;
    let checked_end = 10 + usize::from(forged[1]);
    let crc = mavlink::calculate_crc(
        &forged[1..checked_end],
        <MavMessage as mavlink::Message>::extra_crc(0),
    );
    forged[checked_end..checked_end + 2].copy_from_slice(&crc.to_le_bytes());
    h.datagram(&forged);
    assert_eq!(h.core.counters().parse.bad_crc, 0);
    assert_eq!(h.core.vehicle(), None);
    let heartbeat = vehicle.frame(&px4_heartbeat());
    h.datagram(&heartbeat);
    assert_eq!(h.core.vehicle().map(|v| v.system_id), Some(1));
    let healthy = h.rig.roll_for(None);
    for _ in 0..150 {
        vehicle.step(&mut h, healthy);
    }
    // Replays of a good frame, and a new stream a minute and more behind, are refused.
    h.datagram(&heartbeat);
    let stale_stream = encode_signed_frame(
        MavHeader {
            system_id: 1,
            component_id: 2,
            sequence: 0,
        },
        &attitude(h.vehicle_ms),
        &SigningKey::from_bytes(KEY),
        0,
        vehicle.timestamp - 2 * NEW_STREAM_TOLERANCE,
    );
    h.datagram(&stale_stream);
    // The unsigned fault signal never reaches the detector.
    let motor = 2;
    let (fault_roll, fault_pitch) = (
        h.rig.roll_for(Some(h.rig.region_of(motor))),
        h.rig.pitch_for(motor),
    );
    h.steps(100, fault_roll, fault_pitch);
    assert!(h.faults().is_empty());
    let c = h.core.counters();
    let signing = c.signing.unwrap();
    assert_eq!(signing.unsigned, 2 + 200);
    assert_eq!(signing.bad_signature, 2);
    assert_eq!(signing.replayed, 1);
    assert_eq!(signing.too_old, 1);
    assert_eq!(signing.accepted, 1 + 300);
    // Each cause was reported once, as it first happened.
    let refusals: Vec<&str> = h
        .events
        .iter()
        .filter_map(|e| match e {
            DaemonEvent::SigningRefused { reason, .. } => Some(reason.as_str()),
            _ => None,
        })
        .collect();
    assert_eq!(
        refusals,
        ["unsigned", "bad_signature", "replayed", "too_old"]
    );
    assert_eq!(c.attitude_samples, 150);
    // Refused frames are not counted as received messages.
    let received: u64 = c.frames_by_message_id.values().sum();
    assert_eq!(received, signing.accepted);
    // Everything we sent is signed, and an independent implementation (the mavlink crate's
    // own signing state, on the real clock) accepts it.
    let checker = SigningData::from_config(SigningConfig::new(KEY, 0, false, false));
    let outbox: Vec<Vec<u8>> = {
        let mut core = DaemonCore::new(monitor(&h.rig), DaemonConfig::default())
            .unwrap()
            .with_signing(SigningKey::from_bytes(KEY));
        core.set_unix_time(0.0, unix_now());
        core.start(0.0, "test");
        core.receive_datagram(0.1, &SignedVehicle::new().frame(&px4_heartbeat()));
        core.tick(1.5);
        core.outbox().frames.drain(..).collect()
    };
    assert!(outbox.len() >= 3);
    for frame in &outbox {
        let mut bytes = [0u8; mavlink::consts::MAX_FRAME_SIZE];
        bytes[..frame.len()].copy_from_slice(frame);
        let raw = MAVLinkV2MessageRaw::from_bytes_unparsed(bytes);
        assert!(checker.verify_signature(&raw), "{frame:?}");
    }
    assert!(h.sent.iter().all(|f| f.signature.is_some()));
}

#[test]
fn frames_signed_by_the_mavlink_crate_are_accepted_and_without_a_key_nothing_is_checked() {
    let data = SigningData::from_config(SigningConfig::new(KEY, 3, true, false));
    let header = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    };
    let mut frame = Vec::new();
    mavlink::write_v2_msg_signed(&mut frame, header, &px4_heartbeat(), Some(&data)).unwrap();
    let mut h = signed_harness();
    h.datagram(&frame);
    assert_eq!(h.core.vehicle().map(|v| v.system_id), Some(1));

    // No key: signed frames, even with a garbage signature, are taken as they come.
    let mut open = Harness::new(DaemonConfig::default());
    let last = frame.len() - 1;
    frame[last] ^= 0xFF;
    open.datagram(&frame);
    assert_eq!(open.core.vehicle().map(|v| v.system_id), Some(1));
    assert_eq!(open.core.counters().signing, None);
    assert!(open.sent.iter().all(|f| f.signature.is_none()));
}

#[test]
fn the_binary_with_a_signing_key_file_refuses_unsigned_frames_and_says_so() {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};

    let rig = models::Rig::hexadecarotor();
    let dir = temp_dir("hostile-signing");
    let dir = dir.path();
    write_weights(&rig, dir);
    let key_file = dir.join("signing.key");
    std::fs::write(&key_file, KEY.map(|b| format!("{b:02x}")).concat()).unwrap();
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_rotorfdi"))
        .args(["run", "--connect", "udpin:127.0.0.1:0", "--weights"])
        .arg(dir)
        .arg("--airframe")
        .arg(root.join("sim/airframes/hexadecarotor.toml"))
        .arg("--signing-key")
        .arg(format!("@{}", key_file.display()))
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let started: serde_json::Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
    assert_eq!(started["event"], "started");
    assert_eq!(started["signing"], true);
    let port: u16 = started["link"]
        .as_str()
        .unwrap()
        .rsplit(':')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let socket = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    socket.connect(("127.0.0.1", port)).unwrap();
    for _ in 0..5 {
        socket
            .send(&frame_from(MavlinkVersion::V2, 1, 1, &px4_heartbeat()))
            .unwrap();
    }
    // A signed heartbeat (the binary's clock is the real one) chooses the vehicle.
    socket
        .send(&SignedVehicle::new().frame(&px4_heartbeat()))
        .unwrap();
    let mut events = Vec::new();
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    while std::time::Instant::now() < deadline {
        let line = lines.next().unwrap().unwrap();
        let event: serde_json::Value = serde_json::from_str(&line).unwrap();
        let chosen = event["event"] == "vehicle";
        events.push(event);
        if chosen {
            break;
        }
    }
    assert!(
        events.iter().any(|e| e["event"] == "vehicle"),
        "{events:#?}"
    );
    Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(child.wait().unwrap().success());
    let stopped: serde_json::Value = lines
        .map_while(Result::ok)
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(&l).ok())
        .find(|e| e["event"] == "stopped")
        .expect("a stopped event");
    // The unsigned heartbeats arrived before the signed one, on one socket, in order.
    assert_eq!(stopped["counters"]["signing"]["unsigned"], 5);
    assert_eq!(stopped["counters"]["signing"]["accepted"], 1);
}
