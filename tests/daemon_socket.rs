//! The daemon binary on a real UDP socket fed by hand-made frames: garbage, MAVLink 1,
//! foreign systems, a stale stream and a reboot give the right status events, no flag and no
//! panic; bad configuration exits non-zero with a message.

use crate::daemon_support as daemon;

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use daemon::models::Rig;
use daemon::*;
use mavlink::MavlinkVersion;
use serde_json::Value;

struct Daemon {
    child: Child,
    lines: mpsc::Receiver<String>,
    events: Vec<Value>,
}

impl Daemon {
    fn spawn(args: &[String]) -> Daemon {
        let mut child = Command::new(env!("CARGO_BIN_EXE_rotorfdi"))
            .arg("run")
            .args(args)
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Daemon {
            child,
            lines,
            events: Vec::new(),
        }
    }

    fn drain(&mut self) {
        while let Ok(line) = self.lines.try_recv() {
            self.events.push(serde_json::from_str(&line).unwrap());
        }
    }

    /// Waits (bounded) for an event of `kind`.
    fn wait_for(&mut self, kind: &str) -> Value {
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            if let Some(e) = self.events.iter().find(|e| e["event"] == kind) {
                return e.clone();
            }
            let left = deadline.saturating_duration_since(Instant::now());
            assert!(!left.is_zero(), "no {kind} event in {:#?}", self.events);
            if let Ok(line) = self.lines.recv_timeout(left) {
                self.events.push(serde_json::from_str(&line).unwrap());
            }
        }
    }

    fn count(&self, kind: &str) -> usize {
        self.events.iter().filter(|e| e["event"] == kind).count()
    }

    fn terminate(mut self) -> (std::process::ExitStatus, Vec<Value>) {
        Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .unwrap();
        let status = self.child.wait().unwrap();
        // The reader thread ends with the pipe.
        while let Ok(line) = self.lines.recv_timeout(Duration::from_secs(5)) {
            self.events.push(serde_json::from_str(&line).unwrap());
        }
        (status, self.events)
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn hostile_traffic_gives_status_events_but_never_a_flag() {
    let rig = Rig::hexadecarotor();
    let dir = temp_dir("socket");
    let dir = dir.path();
    write_weights(&rig, dir);
    let mut daemon = Daemon::spawn(&[
        "--connect".into(),
        "udpin:127.0.0.1:0".into(),
        "--weights".into(),
        dir.display().to_string(),
        "--airframe".into(),
        root()
            .join("sim/airframes/hexadecarotor.toml")
            .display()
            .to_string(),
    ]);
    let started = daemon.wait_for("started");
    let link = started["link"].as_str().unwrap();
    let port: u16 = link.rsplit(':').next().unwrap().parse().unwrap();
    assert_ne!(port, 0, "the bound port is reported");
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket.connect(("127.0.0.1", port)).unwrap();
    let send = |bytes: &[u8]| {
        socket.send(bytes).unwrap();
    };

    // A MAVLink 1 vehicle with garbage around its frames.
    send(&frame_from(MavlinkVersion::V1, 1, 1, &px4_heartbeat()));
    let healthy = rig.roll_for(None);
    let (fault_roll, fault_pitch) = rig.failure_of(2);
    let mut time_ms = 50_000u32;
    let flight = |steps: usize, time_ms: &mut u32, wall_step: Duration| {
        for k in 0..steps {
            let mut datagram = vec![0xFD, 0x09, 0x00, 0x13, 0xFE, 0x42];
            datagram.extend(frame_from(MavlinkVersion::V1, 1, 1, &attitude(*time_ms)));
            datagram.extend([0x55; 7]);
            datagram.extend(frame_from(
                MavlinkVersion::V1,
                1,
                1,
                &target(*time_ms, healthy, 0.0),
            ));
            send(&datagram);
            // A foreign vehicle with a clear fault, and a corrupted copy of it.
            let mut foreign = frame_from(
                MavlinkVersion::V2,
                42,
                1,
                &target(*time_ms, fault_roll, fault_pitch),
            );
            send(&foreign);
            foreign[12] ^= 0xFF;
            send(&foreign);
            send(&frame_from(MavlinkVersion::V2, 42, 1, &attitude(*time_ms)));
            if k % 50 == 0 {
                send(&frame_from(MavlinkVersion::V1, 1, 1, &px4_heartbeat()));
            }
            *time_ms += 20;
            std::thread::sleep(wall_step);
        }
    };
    // Faster than real time on the wall clock: the vehicle clock is what the detector sees.
    flight(100, &mut time_ms, Duration::from_millis(4));
    daemon.wait_for("vehicle");
    daemon.wait_for("ready");
    // The link goes quiet for half a second: stale, then resumed.
    std::thread::sleep(Duration::from_millis(500));
    flight(30, &mut time_ms, Duration::from_millis(4));
    daemon.wait_for("stale");
    daemon.wait_for("resumed");
    // The autopilot reboots: its clock starts again near zero.
    time_ms = 2_000;
    flight(30, &mut time_ms, Duration::from_millis(4));
    daemon.wait_for("reboot");
    daemon.drain();
    let vehicle = daemon
        .events
        .iter()
        .find(|e| e["event"] == "vehicle")
        .unwrap();
    assert_eq!(vehicle["system_id"], 1);
    assert_eq!(vehicle["mavlink_version"], 1);
    assert_eq!(daemon.count("fault_detected"), 0);

    let (status, events) = daemon.terminate();
    assert!(status.success(), "{status:?}");
    let stopped = events.last().unwrap();
    assert_eq!(stopped["event"], "stopped", "{events:#?}");
    let counters = &stopped["counters"];
    assert_eq!(counters["attitude_samples"], 160);
    assert_eq!(counters["setpoint_samples"], 160);
    assert!(counters["foreign_frames"].as_u64().unwrap() >= 320);
    assert!(counters["parse"]["bad_crc"].as_u64().unwrap() >= 160);
    assert!(counters["parse"]["garbage_bytes"].as_u64().unwrap() >= 160 * 13);
    assert_eq!(
        events
            .iter()
            .filter(|e| e["event"] == "fault_detected")
            .count(),
        0
    );
}

#[test]
fn unusable_configuration_exits_non_zero_with_a_message() {
    let bin = env!("CARGO_BIN_EXE_rotorfdi");
    let bad_address = Command::new(bin)
        .args(["run", "--connect", "udp:127.0.0.1:14550"])
        .output()
        .unwrap();
    assert!(!bad_address.status.success());
    assert!(
        String::from_utf8_lossy(&bad_address.stderr).contains("udpin:HOST:PORT"),
        "{}",
        String::from_utf8_lossy(&bad_address.stderr)
    );
    let dir = temp_dir("no-weights");
    let dir = dir.path();
    let no_weights = Command::new(bin)
        .args(["run", "--connect", "udpin:127.0.0.1:0", "--weights"])
        .arg(dir)
        .arg("--airframe")
        .arg(root().join("sim/airframes/hexadecarotor.toml"))
        .output()
        .unwrap();
    assert!(!no_weights.status.success());
    let stderr = String::from_utf8_lossy(&no_weights.stderr);
    assert!(stderr.contains("loading the detector"), "{stderr}");
    assert!(no_weights.stdout.is_empty(), "nothing started");
}
