//! `rotorfdi run --record` killed outright (SIGKILL: no signal handler, no summary written)
//! must leave a file that replays up to its last second. Two real processes over UDP loopback:
//! the simulator as the vehicle, in real time, and the daemon recording it.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use crate::replay_support::{output_ok, root};

fn free_udp_port() -> u16 {
    let socket = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind a UDP port");
    socket.local_addr().expect("its address").port()
}

/// Kills the process when the test ends, however it ends.
struct Reaped(Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn a_recording_killed_with_sigkill_replays_all_but_its_last_second() {
    let dir = tempfile::tempdir().unwrap();
    let recording = dir.path().join("recording.mcap");
    let port = free_udp_port();
    let binary = env!("CARGO_BIN_EXE_rotorfdi");
    let mut daemon = Reaped(
        Command::new(binary)
            .current_dir(root())
            .args([
                "run",
                "--connect",
                &format!("udpin:127.0.0.1:{port}"),
                "--record",
            ])
            .arg(&recording)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start the daemon"),
    );
    let _vehicle = Reaped(
        Command::new(binary)
            .current_dir(root())
            .args([
                "sim",
                "--scenario",
                "sim/scenarios/hover_low.toml",
                "--seed",
                "3",
            ])
            .args([
                "--mavlink",
                &format!("udpout:127.0.0.1:{port}"),
                "--realtime",
                "--out",
            ])
            .arg(dir.path().join("vehicle.mcap"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start the simulated vehicle"),
    );

    // The daemon's event lines, until the attitude streams are confirmed at rate.
    let (lines_tx, lines) = mpsc::channel();
    let stdout = daemon.0.stdout.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if lines_tx.send(line).is_err() {
                break;
            }
        }
    });
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut seen = Vec::new();
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match lines.recv_timeout(left) {
            Ok(line) if line.contains("\"stream_ok\"") => break,
            Ok(line) => seen.push(line),
            Err(_) => panic!("no stream_ok from the daemon within 30 s; it said: {seen:#?}"),
        }
    }
    let streaming = Instant::now();
    std::thread::sleep(Duration::from_secs(4));
    daemon.0.kill().expect("SIGKILL the daemon");
    let killed = streaming.elapsed().as_secs_f64();
    daemon.0.wait().unwrap();

    let bytes = std::fs::read(&recording).expect("the recording exists");
    let flight = rotorfdi_flightlog::read_flight(&bytes).unwrap_or_else(|e| {
        panic!(
            "the killed recording ({} bytes) does not read: {e}",
            bytes.len()
        )
    });
    let times: Vec<f64> = flight
        .attitude
        .iter()
        .map(|a| a.time_us as f64 * 1e-6)
        .collect();
    let span = times.last().unwrap_or(&0.0) - times.first().unwrap_or(&0.0);
    assert!(
        span >= killed - 1.0,
        "recorded {span:.2} s of attitude, streams were up for {killed:.2} s before the kill"
    );
    assert!(!flight.setpoint.is_empty(), "no setpoints recorded");

    output_ok(
        Command::new(binary)
            .current_dir(root())
            .args(["replay", "--summary"])
            .arg(&recording),
    );
}
