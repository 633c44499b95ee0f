//! `read_flight` on the real third-party logs in `shared/data/real` (see its SOURCES.md; the
//! files are not in this repository). Expected counts are pyulog 1.3.0 and pymavlink 2.4.50
//! readings of the same files. Every test skips, with a printed reason, when the folder is
//! absent.

use crate::synth;

use std::path::{Path, PathBuf};

use rotorfdi_flightlog::{
    FlightData, LogDetails, LogError, LogFormat, TlogStats, UlogStats, detect_format, read_flight,
};

fn read(relative: &str) -> Option<FlightData> {
    let path = synth::real_data_dir()?.join(relative);
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Some(read_flight(&bytes).unwrap_or_else(|e| panic!("{relative}: {e}")))
}

fn ulog_stats(data: &FlightData) -> &UlogStats {
    match &data.details {
        LogDetails::Ulog(stats) => stats,
        other => panic!("not ULog: {other:?}"),
    }
}

fn tlog_stats(data: &FlightData) -> &TlogStats {
    match &data.details {
        LogDetails::Tlog(stats) => stats,
        other => panic!("not tlog: {other:?}"),
    }
}

fn files_with_extensions(dir: &Path, extensions: &[&str]) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files.extend(files_with_extensions(&path, extensions));
        } else if path
            .extension()
            .is_some_and(|e| extensions.iter().any(|x| e.eq_ignore_ascii_case(x)))
        {
            files.push(path);
        }
    }
    files.sort();
    files
}

#[test]
fn every_supported_real_file_reads_and_every_dataflash_file_is_refused_for_its_rate() {
    let Some(dir) = synth::real_data_dir() else {
        return;
    };
    let supported = files_with_extensions(&dir, &["ulg", "tlog", "mcap"]);
    assert!(supported.len() >= 20, "{supported:?}");
    for path in &supported {
        let bytes = std::fs::read(path).unwrap();
        let expected = match path.extension().and_then(|e| e.to_str()) {
            Some("ulg") => LogFormat::Ulog,
            Some("tlog") => LogFormat::Tlog,
            _ => LogFormat::Mcap,
        };
        assert_eq!(detect_format(&bytes), Some(expected), "{}", path.display());
        let data = read_flight(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(!data.available.is_empty(), "{}", path.display());
        assert!(data.duration_s > 0.0, "{}", path.display());
        if expected != LogFormat::Mcap {
            assert!(
                data.missing().is_none(),
                "{}: {:?}",
                path.display(),
                data.missing()
            );
            let sorted = |t: &[u64]| t.windows(2).all(|w| w[0] < w[1]);
            let times: Vec<u64> = data.attitude.iter().map(|r| r.time_us).collect();
            assert!(sorted(&times), "{}", path.display());
        }
    }
    // All three log ATT at 10 Hz: read, but refused for replay (tests/dataflash_reader.rs).
    let dataflash = files_with_extensions(&dir, &["bin"]);
    assert_eq!(dataflash.len(), 3, "{dataflash:?}");
    for path in dataflash {
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(
            detect_format(&bytes),
            Some(LogFormat::DataFlash),
            "{}",
            path.display()
        );
        let error = read_flight(&bytes).unwrap_err();
        assert!(
            matches!(error, LogError::DataFlashAttitudeTooSlow { .. }),
            "{}: {error}",
            path.display()
        );
    }
}

#[test]
fn pyulog_sample_has_old_layout_attitude_and_setpoint() {
    let Some(data) = read("pyulog/sample.ulg") else {
        return;
    };
    assert_eq!(data.attitude.len(), 6461);
    assert_eq!(data.setpoint.len(), 3272);
    assert_eq!(
        data.attitude_source.as_deref(),
        Some("vehicle_attitude (q, rollspeed/pitchspeed/yawspeed)")
    );
    assert_eq!(
        data.setpoint_source.as_deref(),
        Some("vehicle_attitude_setpoint (q_d, roll/pitch/yaw_body)")
    );
    assert!(
        data.attitude
            .iter()
            .all(|r| r.rates.is_some() && r.q.is_some())
    );
    assert_eq!(data.log_start_us, Some(112_500_176));
    assert!(
        (data.duration_s - 68.99).abs() < 0.01,
        "{}",
        data.duration_s
    );
    assert_eq!(data.skipped, 0);
}

#[test]
fn pyulog_edge_cases_appended_sparse_tagged() {
    if let Some(data) = read("pyulog/sample_appended_multiple.ulg") {
        assert_eq!((data.attitude.len(), data.setpoint.len()), (306, 306));
        assert_eq!(ulog_stats(&data).appended_sections, 3);
        assert_eq!(data.skipped, 0, "{:?}", data.warnings);
    }
    if let Some(data) = read("pyulog/sample_log_small.ulg") {
        assert_eq!((data.attitude.len(), data.setpoint.len()), (1298, 65));
        // Header span 1174 s, data only about 6.5 s.
        assert!(
            (data.duration_s - 1174.06).abs() < 0.01,
            "{}",
            data.duration_s
        );
        let span = data.attitude.last().unwrap().time_us - data.attitude[0].time_us;
        assert!((6.0e6..7.0e6).contains(&(span as f64)), "{span}");
        assert!(
            data.available
                .iter()
                .any(|a| a.starts_with("actuator_outputs[1] ("))
        );
    }
    if let Some(data) = read("pyulog/sample_logging_tagged_and_default_params.ulg") {
        assert_eq!((data.attitude.len(), data.setpoint.len()), (1730, 196));
        assert_eq!(ulog_stats(&data).tagged_strings, 3);
        assert_eq!(
            data.attitude_source.as_deref(),
            Some("vehicle_attitude + vehicle_angular_velocity")
        );
    }
    if let Some(data) = read("pyulog/sample_px4_events.ulg") {
        assert_eq!((data.attitude.len(), data.setpoint.len()), (622, 624));
    }
    if let Some(data) = read("roboto_px4_actions/test.ulg") {
        assert_eq!((data.attitude.len(), data.setpoint.len()), (113, 107));
    }
}

#[test]
fn rflymad_fault_markers_match_sources_md() {
    // (file, attitude, setpoint, fault time after log start in s, motor-0 efficiency)
    let cases = [
        ("TestCase_1_1000000000.ulg", 643, 632, 33.06, "0"),
        ("TestCase_1_2000000000.ulg", 4950, 2240, 19.14, "0"),
        ("TestCase_4_1000000003.ulg", 626, 616, 34.04, "0.3"),
        ("TestCase_4_2000000003.ulg", 5007, 2235, 19.15, "0.3"),
        ("TestCase_7_1000000006.ulg", 628, 627, 34.18, "0.6"),
        ("TestCase_7_2000000006.ulg", 4959, 2217, 19.16, "0.6"),
    ];
    for (name, attitude, setpoint, fault_s, efficiency) in cases {
        let Some(data) = read(&format!("rflymad_lerlis/{name}")) else {
            return;
        };
        assert_eq!(
            (data.attitude.len(), data.setpoint.len()),
            (attitude, setpoint)
        );
        assert_eq!(
            data.fault_markers.len(),
            1,
            "{name}: {:?}",
            data.fault_markers
        );
        let marker = &data.fault_markers[0];
        let after_start = (marker.time_us - data.log_start_us.unwrap()) as f64 / 1e6;
        assert!(
            (after_start - fault_s).abs() < 0.01,
            "{name}: {after_start}"
        );
        let index = if name.contains("_1000") {
            "index 1"
        } else {
            "index 2"
        };
        assert!(marker.description.contains(index), "{name}: {marker:?}");
        let controls = format!("= [{efficiency}, 1, 1, 1]");
        assert!(marker.description.contains(&controls), "{name}: {marker:?}");
    }
}

#[test]
fn vtol_tlog_reads_attitude_with_nav_controller_setpoint() {
    let Some(data) = read("uavlogviewer/vtol.tlog") else {
        return;
    };
    assert_eq!(data.format, LogFormat::Tlog);
    assert_eq!(data.attitude.len(), 888);
    assert_eq!(data.setpoint.len(), 797);
    assert_eq!(data.attitude_source.as_deref(), Some("ATTITUDE"));
    assert_eq!(
        data.setpoint_source.as_deref(),
        Some("NAV_CONTROLLER_OUTPUT (nav_roll/nav_pitch, yaw from measured)")
    );
    assert_eq!(data.system_id, Some(1));
    assert!(data.setpoint.iter().all(|s| s.euler.unwrap()[2].is_nan()));
    // The mapped setpoints lie within the attitude's boot-clock span (give or take one
    // message interval at the ends, where the nearest attitude's offset is extrapolated).
    let first = data.attitude[0].time_us - 1_000_000;
    let last = data.attitude.last().unwrap().time_us + 1_000_000;
    assert!(
        data.setpoint
            .iter()
            .all(|s| (first..=last).contains(&s.time_us))
    );
    let stats = tlog_stats(&data);
    assert_eq!(stats.frames + stats.skipped(), 23_894);
    assert_eq!(stats.mavlink2_frames, 0);
    assert!((data.duration_s - 207.6).abs() < 0.1);
}

#[test]
fn ahmadkhanfar_tlog_mixes_mavlink_versions_and_counts_unknown_ids() {
    let Some(data) = read("tlog_misc/ahmadkhanfar_TLOG_test.tlog") else {
        return;
    };
    let stats = tlog_stats(&data);
    assert!(
        stats.mavlink1_frames > 0 && stats.mavlink2_frames > 0,
        "{stats:?}"
    );
    assert_eq!(stats.unknown_message_ids.get(&11030), Some(&263));
    assert_eq!((data.attitude.len(), data.setpoint.len()), (534, 268));
    assert_eq!(data.system_id, Some(1));
    assert_eq!(data.ignored, 202, "the GCS heartbeats and requests");
    assert_eq!(stats.garbage_bytes, 0);
    assert_eq!(stats.frames + stats.skipped(), 10_277);
}

#[test]
fn other_tlogs_read_attitude_and_nav_setpoint() {
    for (name, count) in [
        ("tlog_misc/jschall_magfit_scaling_test.tlog", 140),
        ("tlog_misc/GadzAero_ros2_DUAV_mav.tlog", 712),
    ] {
        let Some(data) = read(name) else {
            return;
        };
        assert_eq!(
            (data.attitude.len(), data.setpoint.len()),
            (count, count),
            "{name}"
        );
        assert_eq!(data.system_id, Some(1));
        assert_eq!(tlog_stats(&data).garbage_bytes, 0);
    }
}

#[test]
fn rosbag2_mcap_files_have_no_attitude_and_say_what_they_have() {
    let Some(data) = read("rosbag2_mcap/talker.mcap") else {
        return;
    };
    assert!(data.attitude.is_empty() && data.setpoint.is_empty());
    assert_eq!(
        data.missing().unwrap(),
        "no attitude and no attitude setpoint: MCAP file has /parameter_events (0), \
         /rosout (10), /topic (10)"
    );
    for name in [
        "multiple_files_0.mcap",
        "cdr_test_0.mcap",
        "bag_with_topics_and_service_events.mcap",
    ] {
        let data = read(&format!("rosbag2_mcap/{name}")).unwrap();
        let missing = data.missing().unwrap();
        assert!(missing.starts_with("no attitude and no attitude setpoint: MCAP file has /"));
    }
}

#[test]
fn parameters_and_vehicle_type_match_pyulog_and_pymavlink() {
    // (file, parameters, MAV_TYPE: the ULog parameter or the tlog heartbeat, FRAME_CLASS).
    // Counts: pyulog's `initial_parameters`; pymavlink's first PARAM_VALUE per name from the
    // vehicle's system.
    let cases = [
        (
            "rflymad_lerlis/TestCase_1_2000000000.ulg",
            785,
            Some(2.0),
            None,
            None,
        ),
        ("pyulog/sample.ulg", 493, Some(2.0), None, None),
        ("roboto_px4_actions/test.ulg", 867, Some(2.0), None, None),
        (
            "tlog_misc/ahmadkhanfar_TLOG_test.tlog",
            1390,
            None,
            Some(2),
            Some(1.0),
        ),
        (
            "tlog_misc/GadzAero_ros2_DUAV_mav.tlog",
            1376,
            None,
            Some(2),
            Some(1.0),
        ),
        ("uavlogviewer/vtol.tlog", 1053, None, Some(1), None),
    ];
    for (name, count, mav_type_param, heartbeat_type, frame_class) in cases {
        let Some(data) = read(name) else {
            return;
        };
        assert_eq!(data.parameters.len(), count, "{name}");
        assert_eq!(
            data.parameters.get("MAV_TYPE").copied(),
            mav_type_param,
            "{name}"
        );
        assert_eq!(data.vehicle_type, heartbeat_type, "{name}");
        assert_eq!(
            data.parameters.get("FRAME_CLASS").copied(),
            frame_class,
            "{name}"
        );
    }
    let Some(px4) = read("rflymad_lerlis/TestCase_1_2000000000.ulg") else {
        return;
    };
    assert_eq!(px4.parameters["SYS_AUTOSTART"], 4050.0);
    assert_eq!(px4.parameters["MPC_THR_HOVER"], 0.5);
}
