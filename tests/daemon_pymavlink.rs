//! The daemon binary against an independent MAVLink implementation: pymavlink plays the
//! vehicle (tests/pymavlink_driver.py). Skipped, with the reason printed, where python3 or
//! pymavlink is missing.

use crate::daemon_support as daemon;

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use daemon::models::Rig;
use daemon::*;
use serde_json::Value;

fn pymavlink_available() -> Result<(), String> {
    let output = Command::new("python3")
        .args(["-c", "import pymavlink"])
        .output()
        .map_err(|e| format!("python3 not runnable: {e}"))?;
    if output.status.success() {
        Ok(())
    } else {
        Err(format!(
            "pymavlink not importable: {}",
            String::from_utf8_lossy(&output.stderr).trim()
        ))
    }
}

fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// What one run of the daemon against the pymavlink vehicle left: the driver's account, the
/// daemon's JSON events and its recording's bytes.
struct Run {
    seen: Value,
    events: Vec<Value>,
    record: Vec<u8>,
}

/// Runs `rotorfdi run` on `rig`'s weights for the reference airframe against
/// tests/pymavlink_driver.py with `driver_args` (the residual flags are added here).
fn run_against_pymavlink(rig: &Rig, motor: usize, driver_args: &[&str]) -> Run {
    let region = rig.region_of(motor);
    let dir = temp_dir("pymavlink");
    let dir = dir.path();
    let weights = dir.join("weights");
    write_weights(rig, &weights);
    let record = dir.join("live.mcap");
    let port = free_udp_port();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut daemon = Command::new(env!("CARGO_BIN_EXE_rotorfdi"))
        .args(["run", "--connect", &format!("udpin:127.0.0.1:{port}")])
        .arg("--weights")
        .arg(&weights)
        .arg("--airframe")
        .arg(root.join("sim/airframes/hexadecarotor.toml"))
        .arg("--record")
        .arg(&record)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = daemon.stdout.take().unwrap();
    let (lines_tx, lines) = mpsc::channel::<String>();
    let reader = std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if lines_tx.send(line).is_err() {
                break;
            }
        }
    });
    let started = lines.recv_timeout(Duration::from_secs(20)).unwrap();
    assert!(started.contains("\"event\":\"started\""), "{started}");

    let driver = Command::new("python3")
        .arg(root.join("tests/pymavlink_driver.py"))
        .args(["--connect", &format!("udpout:127.0.0.1:{port}")])
        .args(["--healthy-roll", &rig.roll_for(None).to_string()])
        .args(["--fault-roll", &rig.roll_for(Some(region)).to_string()])
        .args(["--fault-pitch", &rig.pitch_for(motor).to_string()])
        .args(driver_args)
        .output()
        .unwrap();
    Command::new("kill")
        .args(["-TERM", &daemon.id().to_string()])
        .status()
        .unwrap();
    let status = daemon.wait().unwrap();
    reader.join().unwrap();
    let events: Vec<Value> = lines
        .try_iter()
        .map(|l| serde_json::from_str(&l).unwrap())
        .collect();
    assert!(
        driver.status.success(),
        "driver failed: {}",
        String::from_utf8_lossy(&driver.stderr)
    );
    assert!(status.success(), "daemon exit {status:?}");
    Run {
        seen: serde_json::from_slice(&driver.stdout).unwrap(),
        events,
        record: std::fs::read(&record).unwrap(),
    }
}

#[test]
fn pymavlink_vehicle_gets_statustext_and_mask_from_the_daemon() {
    if let Err(reason) = pymavlink_available() {
        println!("skipping: {reason}");
        return;
    }
    let rig = Rig::hexadecarotor();
    let motor = 13;
    let region = rig.region_of(motor);
    let Run {
        seen,
        events,
        record,
    } = run_against_pymavlink(&rig, motor, &[]);

    // The daemon asked pymavlink's "vehicle" for 50 Hz and got its acks.
    let requests = seen["interval_requests"].as_array().unwrap();
    let ids: Vec<f64> = requests
        .iter()
        .map(|r| r["message_id"].as_f64().unwrap())
        .collect();
    assert!(ids.contains(&30.0) && ids.contains(&83.0), "{requests:?}");
    assert!(requests.iter().all(|r| r["interval_us"] == 20000.0));
    let acks = events
        .iter()
        .filter(|e| e["event"] == "command_ack" && e["accepted"] == true)
        .count();
    assert!(acks >= 2, "{events:#?}");
    assert!(seen["heartbeats"].as_u64().unwrap() >= 1);

    // The decision reached pymavlink as a critical STATUSTEXT and in FDI_MASK.
    let texts = seen["statustext"].as_array().unwrap();
    assert_eq!(texts.len(), 1, "{seen}");
    assert_eq!(texts[0]["severity"], 2);
    assert_eq!(
        texts[0]["text"],
        format!("FDI: motor {motor} failed (region {region})")
    );
    let masks: Vec<i64> = seen["fdi_mask"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["value"].as_i64().unwrap())
        .collect();
    assert_eq!(masks.first(), Some(&0), "healthy first: {masks:?}");
    assert_eq!(masks.last(), Some(&(1i64 << (motor - 1))));

    // The daemon's own account: the vehicle, one decision, a clean stop with counters.
    let kinds: Vec<&str> = events.iter().filter_map(|e| e["event"].as_str()).collect();
    assert!(kinds.contains(&"vehicle"), "{kinds:?}");
    let faults: Vec<&Value> = events
        .iter()
        .filter(|e| e["event"] == "fault_detected")
        .collect();
    assert_eq!(faults.len(), 1);
    assert_eq!(faults[0]["motor"], motor);
    assert_eq!(faults[0]["region"], region);
    let stopped = events.last().unwrap();
    assert_eq!(stopped["event"], "stopped");
    assert!(stopped["counters"]["attitude_samples"].as_u64().unwrap() >= 50);

    // The recording replays: the inputs on the vehicle clock and the decision.
    let log = rotorfdi_flightlog::read_mcap(&record).unwrap();
    assert!(log.attitude.len() >= 50);
    assert_eq!(log.attitude.len(), log.angular_velocity.len());
    assert!(log.attitude_setpoint.len() >= 50);
    let decisions: Vec<_> = log
        .json
        .iter()
        .filter(|(topic, _, _)| topic == rotorfdi::link::DECISIONS_TOPIC)
        .collect();
    assert_eq!(decisions.len(), 1);
    assert_eq!(decisions[0].2["motor"], motor);
}

/// Motor 13 of the 16-rotor left with 60 % of its thrust, on a vehicle streaming its outputs:
/// all sixteen at 1500 us; from the fault on the controller asks motor 13 for 0.5 / 0.6 of that
/// (its torque balance says 60 % of its thrust is left). Five healthy seconds give the estimate
/// its baseline from before the fault. The run and its STATUSTEXTs; `None` without pymavlink.
fn weak_motor_13(extra_args: &[&str]) -> Option<(Run, Vec<String>)> {
    if let Err(reason) = pymavlink_available() {
        println!("skipping: {reason}");
        return None;
    }
    let args = [
        "--outputs",
        "16",
        "--fault-motor",
        "13",
        "--fault-command",
        "0.8333",
        "--healthy-s",
        "5",
        "--fault-s",
        "4",
        "--statustexts",
        "2",
    ];
    let run = run_against_pymavlink(&Rig::hexadecarotor(), 13, &[&args[..], extra_args].concat());
    let texts = run.seen["statustext"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|t| t["text"].as_str().map(str::to_owned))
        .collect();
    Some((run, texts))
}

/// The run's `severity_estimated` events.
fn severity_events(events: &[Value]) -> Vec<&Value> {
    events
        .iter()
        .filter(|e| e["event"] == "severity_estimated")
        .collect()
}

#[test]
fn a_vehicle_streaming_its_outputs_hears_how_much_thrust_the_flagged_motor_has_left() {
    let Some((Run { seen, events, .. }, texts)) = weak_motor_13(&[]) else {
        return;
    };
    assert_eq!(texts.len(), 2, "{seen} {events:?}");
    assert!(texts[0].starts_with("FDI: motor 13 failed"), "{texts:?}");
    assert_eq!(texts[1], "FDI: motor 13 degraded, 60 % left");
    assert_eq!(seen["statustext"][1]["severity"], 4, "a warning");
    let left = seen["fdi_left"].as_array().unwrap();
    assert!(!left.is_empty(), "no FDI_LEFT13: {seen}");
    assert!(left.iter().all(|l| l["name"] == "FDI_LEFT13"), "{left:?}");
    let value = left[0]["value"].as_f64().unwrap();
    assert!((value - 0.6).abs() < 0.01, "FDI_LEFT13 = {value}");
    let estimated = severity_events(&events);
    assert_eq!(estimated.len(), 1, "{events:#?}");
    assert_eq!(estimated[0]["motor"], 13);
    assert_eq!(estimated[0]["degraded"], true);
}

/// Regression: a vehicle whose fault manager drops the flagged motor on `FDI_MASK` at once never
/// heard how much thrust it had left (the estimate waited half a second, by when the motor was
/// commanded zero). The estimate now comes from the steps before the drop, as soon as it shows.
#[test]
fn a_vehicle_that_drops_the_flagged_motor_on_fdi_mask_still_hears_its_severity() {
    let Some((Run { seen, events, .. }, texts)) = weak_motor_13(&["--drop-on-mask"]) else {
        return;
    };
    assert!(
        !seen["dropped_step"].is_null(),
        "the mask never flagged 13: {seen}"
    );
    assert_eq!(texts.len(), 2, "{seen} {events:?}");
    assert!(texts[1].starts_with("FDI: motor 13 degraded"), "{texts:?}");
    let estimated = severity_events(&events);
    assert_eq!(estimated.len(), 1, "{events:#?}");
    // 60 % left; the steps before the drop reach back past this step fault's onset (it is
    // decided within a few tenths of a second), and those read as healthy.
    let remaining = estimated[0]["remaining"].as_f64().unwrap();
    assert!((remaining - 0.6).abs() <= 0.1, "{remaining} left");
    let after = estimated[0]["vehicle_time_s"].as_f64().unwrap()
        - estimated[0]["decision_time_s"].as_f64().unwrap();
    assert!(
        after < rotorfdi::detector::SEVERITY_SETTLE_S,
        "estimated {after:.3} s after the decision, not when the motor was dropped"
    );
}
