//! Real third-party logs (`../shared/data/real`) through the replay path: every supported file
//! reads and replays with the sources it is known to have, files without flight data say so,
//! RflyMAD's fault markers show in the residual, and (with shipped weights) healthy flights
//! stay quiet.

use crate::replay_support;

use std::path::Path;

use replay_support::*;
use rotorfdi::replay::{FileReplay, FileStatus, ReplayOptions, replay_bytes};
use rotorfdi_flightlog::LogFormat;

fn replay_path(path: &Path, monitor: &rotorfdi::Monitor) -> FileReplay {
    replay_with(path, monitor, ReplayOptions::default())
}

/// The shipped weights are the 16-rotor reference's and these vehicles are quadrotors and a
/// VTOL: replayed anyway, because the tests that use it are about false alarms on real
/// attitude data, which any vehicle's residuals exercise.
const FORCED: ReplayOptions = ReplayOptions {
    force_airframe: true,
};

#[test]
fn every_ulog_and_tlog_replays_with_its_attitude_and_setpoint_sources() {
    let Some(dir) = real_data() else { return };
    let monitor = throwaway_monitor();
    let files = files_with(&dir, &["ulg", "tlog"]);
    assert!(
        files.len() >= 16,
        "expected the shared logs, found {files:?}"
    );
    for path in files {
        let done = replay_path(&path, &monitor);
        let name = path.display();
        let summary = &done.summary;
        assert_eq!(summary.status, FileStatus::Replayed, "{name}: {summary:?}");
        let (attitude, setpoint) = (
            summary.attitude_source.as_deref().unwrap_or(""),
            summary.setpoint_source.as_deref().unwrap_or(""),
        );
        match done.flight.format {
            LogFormat::Ulog => {
                assert!(
                    attitude.starts_with("vehicle_attitude"),
                    "{name}: {attitude}"
                );
                assert!(
                    setpoint.starts_with("vehicle_attitude_setpoint"),
                    "{name}: {setpoint}"
                );
            }
            LogFormat::Tlog => {
                assert!(attitude.starts_with("ATTITUDE"), "{name}: {attitude}");
                assert!(
                    setpoint.contains("NAV_CONTROLLER_OUTPUT")
                        || setpoint.contains("ATTITUDE_TARGET"),
                    "{name}: {setpoint}"
                );
            }
            LogFormat::Mcap => panic!("{name}: not an MCAP file"),
            LogFormat::DataFlash => panic!("{name}: not a DataFlash file"),
        }
        let replay = done.replay.as_ref().unwrap();
        let input = summary.input.unwrap();
        assert!(
            input.attitude.samples > 50 && input.setpoint.samples > 50,
            "{name}: {input:?}"
        );
        assert!(input.attitude.rate_hz.unwrap() > 1.0, "{name}: {input:?}");
        // Every converted sample reached the pipeline.
        assert_eq!(
            replay.counters.samples as usize,
            input.attitude.samples + input.setpoint.samples
        );
        if done.flight.format == LogFormat::Tlog {
            // NAV_CONTROLLER_OUTPUT has no yaw: the measured one stands in.
            if setpoint.contains("NAV_CONTROLLER_OUTPUT") {
                assert_eq!(input.yaw_substituted, input.setpoint.samples, "{name}");
            }
        }
        let steps = replay.counters.steps;
        // The 2.7 Hz ArduCopter log cannot fill a 50 Hz grid without gaps; all others do.
        assert_eq!(steps as usize, replay.trace.steps.len());
        if replay.counters.not_flying > 0 {
            // On the bench or the ground for some of the log (disarmed, thrust setpoint 0):
            // those parts make no steps, and an all-idle log says so in its summary.
            if steps == 0 {
                assert!(
                    summary.markdown_row().contains("not flying"),
                    "{name}: {}",
                    summary.markdown_row()
                );
            }
        } else if input.attitude.rate_hz.unwrap() >= 15.0 {
            assert!(steps > 100, "{name}: only {steps} residual steps");
        } else if steps == 0 {
            // Too slow for the grid: the summary has to say so rather than look healthy.
            assert!(
                summary
                    .warnings
                    .iter()
                    .any(|w| w.starts_with("no residual steps")),
                "{name}: {:?}",
                summary.warnings
            );
            assert!(summary.markdown_row().contains("no residual steps"));
        }
    }
}

#[test]
fn rosbag2_files_are_read_but_lack_attitude() {
    let Some(dir) = real_data() else { return };
    let monitor = throwaway_monitor();
    let files = files_with(&dir.join("rosbag2_mcap"), &["mcap"]);
    assert_eq!(files.len(), 4, "{files:?}");
    for path in files {
        let done = replay_path(&path, &monitor);
        match &done.summary.status {
            FileStatus::Unusable { reason } => {
                assert!(
                    reason.starts_with("no attitude"),
                    "{}: {reason}",
                    path.display()
                );
                // The message names what the file has instead.
                assert!(reason.contains("MCAP file has"), "{reason}");
            }
            other => panic!("{}: {other:?}", path.display()),
        }
        assert!(done.replay.is_none());
        assert!(
            done.summary
                .markdown_row()
                .contains("unusable: no attitude")
        );
    }
}

#[test]
fn dataflash_bin_files_are_refused_with_a_reason() {
    let Some(dir) = real_data() else { return };
    let monitor = throwaway_monitor();
    for path in files_with(&dir, &["BIN", "bin"]) {
        let bytes = std::fs::read(&path).unwrap();
        let error = replay_bytes("x", &bytes, &monitor, ReplayOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("LOG_BITMASK bit 0 (ATTITUDE_FAST"),
            "{error}"
        );
    }
}

#[test]
fn rflymad_fault_markers_show_a_residual_jump() {
    let Some(dir) = real_data() else { return };
    let monitor = throwaway_monitor();
    let files = files_with(&dir.join("rflymad_lerlis"), &["ulg"]);
    assert_eq!(files.len(), 6, "{files:?}");
    for path in files {
        let done = replay_path(&path, &monitor);
        let name = path.display();
        let markers = &done.summary.markers;
        assert!(!markers.is_empty(), "{name}: no fault marker");
        for marker in markers {
            assert!(marker.description.contains("rfly_ctrl_lxl"), "{marker:?}");
            let (before, after) = marker
                .jump_deg()
                .unwrap_or_else(|| panic!("{name}: no residual around {marker:?}"));
            assert!(after > before, "{name}: {before:.3}° → {after:.3}°");
        }
        // The summary row shows the jump.
        let row = done.summary.markdown_row();
        assert!(row.contains('→'), "{row}");
    }
}

/// The vehicles in these logs are real PX4 and ArduPilot multirotors; some sit disarmed on
/// the bench while someone handles them (pyulog sample.ulg, sample_appended_multiple.ulg), which
/// the first weights flagged: the pipeline now ends the segment while the collective thrust
/// setpoint says the vehicle is not flying (see the next test).
#[test]
fn fault_free_multirotor_flights_raise_no_flag_with_the_shipped_weights() {
    let Some(dir) = real_data() else { return };
    let Some(weights) = shipped_weights() else {
        return;
    };
    let monitor = shipped_monitor(&weights);
    let mut files: Vec<_> = files_with(&dir.join("pyulog"), &["ulg"])
        .into_iter()
        // The VTOL log is not a multirotor flight.
        .filter(|p| !p.ends_with("sample_log_small.ulg"))
        .collect();
    files.push(dir.join("roboto_px4_actions/test.ulg"));
    files.extend(files_with(&dir.join("tlog_misc"), &["tlog"]));
    assert_eq!(files.len(), 8, "{files:?}");
    let mut false_alarms = Vec::new();
    for path in files {
        let done = replay_with(&path, &monitor, FORCED);
        assert_eq!(done.summary.status, FileStatus::Replayed);
        let origin = done.summary.log_start_s.unwrap_or(0.0);
        for fault in &done.summary.faults {
            false_alarms.push(format!(
                "{}: motor {} at {:.2} s after the log start",
                path.display(),
                fault.motor,
                fault.decision_time_s - origin
            ));
        }
    }
    assert!(
        false_alarms.is_empty(),
        "false alarms:\n{}",
        false_alarms.join("\n")
    );
}

/// Regression: pyulog's sample.ulg is a disarmed vehicle (thrust setpoint 0 throughout) being
/// handled on the bench, ±20° of residual for 3 s; the first weights flagged motor 12 in it.
#[test]
fn regression_disarmed_bench_log_never_reaches_the_detector() {
    let Some(dir) = real_data() else { return };
    let Some(weights) = shipped_weights() else {
        return;
    };
    let monitor = shipped_monitor(&weights);
    let done = replay_with(&dir.join("pyulog/sample.ulg"), &monitor, FORCED);
    assert_eq!(done.summary.status, FileStatus::Replayed);
    let counters = done.summary.counters.expect("replayed files have counters");
    assert!(
        counters.not_flying > 3000,
        "{} idle setpoints",
        counters.not_flying
    );
    assert_eq!(counters.steps, 0, "no residual step while not flying");
    assert!(done.summary.faults.is_empty(), "{:?}", done.summary.faults);
}

/// Regression (issue 24): the RflyMAD quadrotor's motor-stop log, replayed with the 16-rotor
/// weights, answered "FAULT: motor 2 (region 1 front-right)" without a word of warning. Its
/// parameters say MAV_TYPE 2 (quadrotor): refused, with the reason; forced, it replays and the
/// summary says the flags are another vehicle's motor numbers.
#[test]
fn regression_rflymad_quad_log_is_refused_not_answered_with_a_16_rotor_motor() {
    let Some(dir) = real_data() else { return };
    let Some(weights) = shipped_weights() else {
        return;
    };
    let monitor = shipped_monitor(&weights);
    let path = dir.join("rflymad_lerlis/TestCase_1_2000000000.ulg");
    let refused = replay_path(&path, &monitor);
    let FileStatus::Refused { reason } = &refused.summary.status else {
        panic!("not refused: {:?}", refused.summary.status);
    };
    assert!(
        reason.contains("4 rotors")
            && reason.contains("MAV_TYPE = 2")
            && reason.contains("hexadecarotor (16 rotors)"),
        "{reason}"
    );
    assert!(refused.replay.is_none() && refused.summary.faults.is_empty());
    assert!(refused.summary.markdown_row().contains("refused: "));

    let forced = replay_with(&path, &monitor, FORCED);
    assert_eq!(forced.summary.status, FileStatus::Replayed);
    assert!(
        forced
            .summary
            .warnings
            .iter()
            .any(|w| w.contains("--force-airframe")),
        "{:?}",
        forced.summary.warnings
    );
    assert!(
        forced
            .summary
            .airframe_check
            .as_deref()
            .unwrap()
            .starts_with("mismatch: ")
    );
}

/// Every real log names its vehicle, and none of them is the 16-rotor reference: with the
/// shipped weights each is refused or unusable, and no flag comes out of any of them.
#[test]
fn no_real_log_of_another_vehicle_gets_a_flag_from_the_shipped_weights() {
    let Some(dir) = real_data() else { return };
    let Some(weights) = shipped_weights() else {
        return;
    };
    let monitor = shipped_monitor(&weights);
    for path in files_with(&dir, &["ulg", "tlog"]) {
        let done = replay_path(&path, &monitor);
        let name = path.display();
        assert!(
            matches!(
                done.summary.status,
                FileStatus::Refused { .. } | FileStatus::Unusable { .. }
            ),
            "{name}: {:?} ({:?})",
            done.summary.status,
            done.summary.airframe_check
        );
        assert!(done.summary.faults.is_empty(), "{name}");
    }
}

/// Issue 24's real-data check: with the quad-X weights (`weights/quadx/`, trained on our
/// simulator's physics family only), every RflyMAD motor-fault log (PX4 SIL and HIL, motor
/// index 0 degraded to 0, 0.3 or 0.6 efficiency) is flagged as motor 1 after its fault marker
/// and nothing before. The logs name their vehicle (MAV_TYPE 2): no force needed.
#[test]
fn rflymad_motor_faults_are_flagged_as_motor_1_by_the_quad_weights_after_the_marker_only() {
    let Some(dir) = real_data() else { return };
    let Some(monitor) = shipped_monitor_of("quadx") else {
        return;
    };
    let files = files_with(&dir.join("rflymad_lerlis"), &["ulg"]);
    assert_eq!(files.len(), 6, "{files:?}");
    for path in files {
        let done = replay_path(&path, &monitor);
        let name = path.display();
        let summary = &done.summary;
        assert_eq!(summary.status, FileStatus::Replayed, "{name}");
        assert!(
            summary
                .airframe_check
                .as_deref()
                .unwrap()
                .starts_with("match: MAV_TYPE = 2"),
            "{name}: {:?}",
            summary.airframe_check
        );
        let marker = summary.markers.first().expect("a fault marker").time_s;
        let decided: Vec<(usize, f64)> = summary
            .faults
            .iter()
            .map(|f| (f.motor, f.decision_time_s - marker))
            .collect();
        println!("{name}: decided {decided:?} (s after the marker)");
        assert_eq!(decided.len(), 1, "{name}: {decided:?}");
        let (motor, after) = decided[0];
        assert_eq!(motor, 1, "{name}");
        assert!(
            after > 0.0 && after < 0.5,
            "{name}: {after} s after the marker"
        );
    }
}

/// The quad-X weights on the fault-free real quadrotor logs: no flag (the PLUS-frame ArduPilot
/// tlogs and the VTOLs are refused; the others replay, most of them on the ground).
#[test]
fn the_quad_weights_raise_no_flag_on_the_fault_free_real_quad_logs() {
    let Some(dir) = real_data() else { return };
    let Some(monitor) = shipped_monitor_of("quadx") else {
        return;
    };
    let mut files = files_with(&dir.join("pyulog"), &["ulg"]);
    files.push(dir.join("roboto_px4_actions/test.ulg"));
    files.extend(files_with(&dir.join("tlog_misc"), &["tlog"]));
    files.extend(files_with(&dir.join("uavlogviewer"), &["tlog"]));
    let mut replayed = 0;
    for path in files {
        let done = replay_path(&path, &monitor);
        assert!(
            done.summary.faults.is_empty(),
            "{}: {:?}",
            path.display(),
            done.summary.faults
        );
        replayed += usize::from(done.summary.status == FileStatus::Replayed);
    }
    assert!(replayed >= 6, "{replayed} replayed");
}

/// Issue 25's real-data check of the severity estimate: the RflyMAD logs carry PX4's
/// `actuator_outputs` and `THR_MDL_FAC`, so each decision is followed by how much thrust
/// motor 1 has left. The stops (efficiency 0) must read as stopped (≤ 15 % left); the 0.3 and
/// 0.6 cases are printed (this quad loses control within a second of them, and an estimate
/// from a saturated controller's commands reads low: see docs/partial-failures.md).
#[test]
fn rflymad_stops_are_estimated_stopped_from_the_logged_outputs() {
    let Some(dir) = real_data() else { return };
    let Some(monitor) = shipped_monitor_of("quadx") else {
        return;
    };
    let files = files_with(&dir.join("rflymad_lerlis"), &["ulg"]);
    for path in files {
        let done = replay_path(&path, &monitor);
        let name = path.display();
        let fault = done.summary.faults.first().expect("flagged");
        let left = fault
            .remaining_estimate
            .expect("the outputs give a severity estimate");
        println!(
            "{name}: motor {} estimated {:.0} % left",
            fault.motor,
            100.0 * left
        );
        let stop = ["TestCase_1_"]
            .iter()
            .any(|p| path.file_name().unwrap().to_string_lossy().starts_with(p));
        if stop {
            assert!(left <= 0.15, "{name}: a stop estimated at {left}");
        }
    }
}
