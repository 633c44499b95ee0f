//! `rotorfdi replay` on ArduPilot DataFlash (`.BIN`) logs, through the built binary.
//!
//! The three shared ArduCopter logs (`../shared/data/real/rrc_fault_tolerant_control`, see its
//! SOURCES.md) either replay, or are refused with exit status 2 and a message naming the
//! reason and the fix; the healthy hover never raises a fault flag. All three log `ATT` at
//! 10 Hz today (fast attitude logging off), so they are refused; a synthetic 100 Hz DataFlash
//! hover checks that the replay path itself works. The shared-file test skips, with a printed
//! reason, when the folder or the shipped weights are absent.

use crate::replay_support::*;

use std::path::Path;
use std::process::{Command, Output};

fn replay(extra: &[&str], file: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rotorfdi"))
        .current_dir(root())
        .arg("replay")
        .args(extra)
        .arg(file)
        .output()
        .unwrap()
}

/// The `{"event":"summary",...}` line of a `--json` replay.
fn json_summary(out: &Output) -> serde_json::Value {
    let stdout = text(&out.stdout);
    stdout
        .lines()
        .filter_map(|line| serde_json::from_str::<serde_json::Value>(line).ok())
        .find(|v| v["event"] == "summary")
        .unwrap_or_else(|| panic!("no summary line in:\n{stdout}"))
}

/// The refusal of a slow log: the measured rate, the bit, and the value to set it to.
fn assert_names_reason_and_fix(message: &str) {
    for part in [
        "ArduPilot DataFlash log has ATT at",
        "too slow for the detector's 50 Hz steps",
        "LOG_BITMASK bit 0 (ATTITUDE_FAST, value 1)",
        "set LOG_BITMASK to",
    ] {
        assert!(message.contains(part), "{part:?} missing from: {message}");
    }
}

#[test]
fn shared_bin_files_replay_or_are_refused_with_the_log_bitmask_fix() {
    let Some(dir) = real_data() else { return };
    if shipped_weights().is_none() {
        return;
    }
    let files = files_with(&dir.join("rrc_fault_tolerant_control"), &["BIN", "bin"]);
    assert_eq!(files.len(), 3, "{files:?}");
    for path in files {
        let name = path.display().to_string();
        let out = replay(&[], &path);
        let stderr = text(&out.stderr);
        match out.status.code() {
            Some(0) => {
                let summary = json_summary(&replay(&["--json"], &path));
                assert_eq!(summary["status"], "replayed", "{name}: {summary}");
                assert_eq!(summary["format"], "ArduPilot DataFlash");
                if name.ends_with("good_prop_hover_1.BIN") {
                    let faults = summary["faults"].as_array().unwrap();
                    assert!(
                        faults.is_empty(),
                        "{name}: healthy hover flagged: {faults:?}"
                    );
                }
            }
            Some(2) => {
                let line = stderr
                    .lines()
                    .find(|l| l.starts_with(&format!("error: {name}: ")))
                    .unwrap_or_else(|| panic!("{name}: no error line in:\n{stderr}"));
                assert_names_reason_and_fix(line);
                // This log's own LOG_BITMASK, 176126, with bit 0 added.
                assert!(
                    line.contains("LOG_BITMASK is 176126, bit 0 clear"),
                    "{line}"
                );
                assert!(line.contains("set LOG_BITMASK to 176127"), "{line}");
                // The JSON summary carries the same reason.
                let summary = json_summary(&replay(&["--json"], &path));
                assert_eq!(summary["status"], "unreadable", "{name}: {summary}");
                assert_names_reason_and_fix(summary["error"].as_str().unwrap());
                assert!(summary["faults"].as_array().unwrap().is_empty());
            }
            other => panic!("{name}: exit {other:?} (a panic?)\n{stderr}"),
        }
    }
}

/// A DataFlash log as ArduCopter 4.1 writes one: `FMT` records, then `ATT` and `RATE` each
/// logging pass (angles in centidegrees, rates in deg/s).
fn dataflash_hover(passes: u64, hz: u64) -> Vec<u8> {
    fn fmt(out: &mut Vec<u8>, type_id: u8, length: u8, name: &str, format: &str, labels: &str) {
        let field = |text: &str, len: usize| {
            let mut bytes = text.as_bytes().to_vec();
            bytes.resize(len, 0);
            bytes
        };
        out.extend([0xA3, 0x95, 0x80, type_id, length]);
        out.extend(field(name, 4));
        out.extend(field(format, 16));
        out.extend(field(labels, 64));
    }
    let mut out = Vec::new();
    fmt(
        &mut out,
        0x80,
        89,
        "FMT",
        "BBnNZ",
        "Type,Length,Name,Format,Columns",
    );
    let (att, rate) = (100, 103);
    let att_labels = "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,AEKF";
    fmt(&mut out, att, 28, "ATT", "QccccCCCCB", att_labels);
    let rate_labels = "TimeUS,RDes,R,ROut,PDes,P,POut,YDes,Y,YOut,ADes,A,AOut";
    fmt(&mut out, rate, 59, "RATE", "Qffffffffffff", rate_labels);
    for i in 0..passes {
        let t = 20_000_000 + i * 1_000_000 / hz;
        // Level, heading 90°, holding what it is asked to.
        out.extend([0xA3, 0x95, att]);
        out.extend(t.to_le_bytes());
        for centidegrees in [0_i16, 0, 0, 0] {
            out.extend(centidegrees.to_le_bytes());
        }
        for centidegrees in [9000_u16, 9000, 0, 0] {
            out.extend(centidegrees.to_le_bytes());
        }
        out.push(3);
        out.extend([0xA3, 0x95, rate]);
        out.extend((t + 13).to_le_bytes());
        for value in [0.0_f32; 12] {
            out.extend(value.to_le_bytes());
        }
    }
    out
}

#[test]
fn a_fast_dataflash_hover_replays_quietly_and_a_slow_one_is_refused() {
    if shipped_weights().is_none() {
        return;
    }
    let dir = temp_dir("replay-dataflash");
    let fast = dir.path().join("hover-100hz.BIN");
    std::fs::write(&fast, dataflash_hover(2000, 100)).unwrap();
    let out = replay(&["--json"], &fast);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let summary = json_summary(&out);
    assert_eq!(summary["status"], "replayed", "{summary}");
    assert_eq!(summary["format"], "ArduPilot DataFlash");
    assert_eq!(
        summary["attitude_source"],
        "ATT (Roll/Pitch/Yaw) + RATE (R/P/Y)"
    );
    assert_eq!(summary["setpoint_source"], "ATT (DesRoll/DesPitch/DesYaw)");
    let input = &summary["input"];
    assert_eq!(input["attitude"]["samples"], 2000);
    assert_eq!(input["with_body_rates"], 2000);
    assert!((input["attitude"]["rate_hz"].as_f64().unwrap() - 100.0).abs() < 1e-6);
    let steps = summary["counters"]["steps"].as_u64().unwrap();
    assert!(steps > 900, "20 s at 50 Hz: {steps} steps");
    let faults = summary["faults"].as_array().unwrap();
    assert!(faults.is_empty(), "a still hover flagged: {faults:?}");

    let slow = dir.path().join("hover-10hz.BIN");
    std::fs::write(&slow, dataflash_hover(200, 10)).unwrap();
    let out = replay(&[], &slow);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stdout));
    let stderr = text(&out.stderr);
    assert_names_reason_and_fix(&stderr);
    // No LOG_BITMASK in this log: the message says so rather than inventing a value.
    assert!(
        stderr.contains("the log has no LOG_BITMASK parameter"),
        "{stderr}"
    );
}
