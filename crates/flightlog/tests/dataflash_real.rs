//! The DataFlash reader on the three shared ArduPilot logs in `shared/data/real`
//! (rrc_fault_tolerant_control/, see its SOURCES.md): counts, rates and airframe parameters as
//! measured, the 10 Hz refusal, and the SITL motor-loss marker. Every test skips, with a
//! printed reason, when the folder is absent.

use crate::synth;

use rotorfdi_flightlog::{
    DataFlashStats, FlightData, LogDetails, LogError, LogFormat, OutputUnit, detect_format,
    read_dataflash, read_flight,
};
use synth::SplitMix;

fn stats(data: &FlightData) -> &DataFlashStats {
    match &data.details {
        LogDetails::DataFlash(stats) => stats,
        other => panic!("not DataFlash details: {other:?}"),
    }
}

/// What the three shared ArduCopter logs hold, as this reader counts it (the counts agree
/// with `ardupilot-binlog` 0.2 and with SOURCES.md's pymavlink reading: 948 ATT in the
/// healthy hover). Each ends inside a record: the copies stop at a 4 KiB boundary.
struct RealBin {
    file: &'static str,
    attitude: usize,
    rcou: usize,
    parm: u64,
    att_rate_hz: f64,
    duration_s: f64,
    firmware: &'static str,
}

const REAL_BINS: [RealBin; 3] = [
    RealBin {
        file: "good_prop_hover_1.BIN",
        attitude: 948,
        rcou: 948,
        parm: 988,
        att_rate_hz: 9.780,
        duration_s: 96.458,
        firmware: "ArduCopter V4.1.3 (2fb939a1)",
    },
    RealBin {
        file: "25mm_cut_hover_1.BIN",
        attitude: 912,
        rcou: 911,
        parm: 987,
        att_rate_hz: 9.787,
        duration_s: 92.711,
        firmware: "ArduCopter V4.1.3 (2fb939a1)",
    },
    RealBin {
        file: "sim_quad-x_m1.bin",
        attitude: 261,
        rcou: 260,
        parm: 1290,
        att_rate_hz: 10.004,
        duration_s: 26.025,
        firmware: "ArduCopter V4.2.0-dev (308f4e99)",
    },
];

fn real_bin(file: &str) -> Option<Vec<u8>> {
    let path = synth::real_data_dir()?
        .join("rrc_fault_tolerant_control")
        .join(file);
    Some(std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
}

#[test]
fn shared_bin_files_read_with_their_counts_rates_and_airframe() {
    for expected in &REAL_BINS {
        let Some(bytes) = real_bin(expected.file) else {
            return;
        };
        let name = expected.file;
        assert_eq!(detect_format(&bytes), Some(LogFormat::DataFlash), "{name}");
        let data = read_dataflash(&bytes).unwrap();
        assert_eq!(data.attitude.len(), expected.attitude, "{name}");
        assert_eq!(data.setpoint.len(), expected.attitude, "{name}");
        assert!(
            data.attitude.iter().all(|r| r.rates.is_some()),
            "{name}: RATE pairs"
        );
        assert_eq!(
            data.attitude_source.as_deref(),
            Some("ATT (Roll/Pitch/Yaw) + RATE (R/P/Y)")
        );
        assert!(
            data.available
                .contains(&format!("PARM ({})", expected.parm))
        );
        assert!(
            data.available
                .contains(&format!("RATE ({})", expected.attitude))
        );
        assert!(
            (data.duration_s - expected.duration_s).abs() < 1e-3,
            "{name}"
        );
        let rcou = &data.outputs[0];
        assert_eq!(
            (rcou.unit, rcou.records.len()),
            (OutputUnit::Pwm, expected.rcou)
        );
        // A quad on outputs 1-4; the other ten are not driven.
        for record in &rcou.records {
            assert!(
                record.values[..4]
                    .iter()
                    .all(|v| (900.0..2100.0).contains(v))
            );
            assert!(record.values[4..].iter().all(|v| v.is_nan()));
        }
        let st = stats(&data);
        let rate = st.attitude_rate_hz.unwrap();
        assert!((rate - expected.att_rate_hz).abs() < 5e-3, "{name}: {rate}");
        assert_eq!(st.firmware.as_deref(), Some(expected.firmware));
        // QUAD (1) / X (1), fast attitude logging off, 400 Hz loop, motors 1-4 on outputs 1-4.
        for (param, value) in [
            ("FRAME_CLASS", 1.0),
            ("FRAME_TYPE", 1.0),
            ("LOG_BITMASK", 176_126.0),
            ("SCHED_LOOP_RATE", 400.0),
            ("SERVO1_FUNCTION", 33.0),
            ("SERVO4_FUNCTION", 36.0),
            ("SERVO5_FUNCTION", 0.0),
        ] {
            assert_eq!(st.parameter(param), Some(value), "{name}: {param}");
            assert_eq!(
                data.parameters.get(param).copied(),
                Some(f64::from(value)),
                "{name}: {param} among the flight's parameters"
            );
        }
        // Every PARM name, not only the kept ones, for the airframe import.
        assert!(
            data.parameters.len() > 500,
            "{name}: {}",
            data.parameters.len()
        );
        assert!(st.truncated_tail, "{name}");
        assert_eq!(data.skipped, 1, "{name}: only the cut-off last record");
        assert_eq!(
            st.garbage_regions + st.unknown_type + st.rejected_formats,
            0
        );
        assert_eq!(st.undecodable, 0, "{name}: every FMT decodes");
    }
}

#[test]
fn shared_bin_files_are_refused_for_their_10_hz_attitude() {
    for expected in &REAL_BINS {
        let Some(bytes) = real_bin(expected.file) else {
            return;
        };
        let error = read_flight(&bytes).unwrap_err();
        assert!(
            matches!(
                error,
                LogError::DataFlashAttitudeTooSlow {
                    log_bitmask: Some(176_126),
                    ..
                }
            ),
            "{}: {error:?}",
            expected.file
        );
        let text = error.to_string();
        assert!(text.contains("set LOG_BITMASK to 176127"), "{text}");
        assert!(
            text.contains(&format!("{} records", expected.attitude)),
            "{text}"
        );
    }
}

#[test]
fn the_sitl_motor_loss_is_marked_where_servo1_stops_driving_motor_1() {
    let Some(bytes) = real_bin("sim_quad-x_m1.bin") else {
        return;
    };
    let data = read_dataflash(&bytes).unwrap();
    assert_eq!(data.fault_markers.len(), 1, "{:?}", data.fault_markers);
    let marker = &data.fault_markers[0];
    assert_eq!(marker.time_us, 70_768_348);
    assert!(marker.description.contains("SERVO1_FUNCTION 33 → 1"));
    // The autopilot's own thrust-loss check fires 2.8 s later; it is not the ground truth.
    let st = stats(&data);
    assert_eq!(st.errors[0].time_us, 73_533_908);
    assert_eq!((st.errors[0].subsystem, st.errors[0].code), (25, 1));
    assert!(
        data.warnings
            .iter()
            .any(|w| w.contains("Potential Thrust Loss (1)"))
    );
    // Output 1 then carries RC passthrough (1500 µs, then 1000 µs), not a motor command.
    let after: Vec<f32> = data.outputs[0]
        .records
        .iter()
        .filter(|r| r.time_us > 71_000_000)
        .map(|r| r.values[0])
        .collect();
    assert!(!after.is_empty(), "no RCOU after the change");
    assert!(
        after.iter().all(|&pwm| pwm == 1000.0 || pwm == 1500.0),
        "{after:?}"
    );
    for healthy in ["good_prop_hover_1.BIN", "25mm_cut_hover_1.BIN"] {
        let data = read_dataflash(&real_bin(healthy).unwrap()).unwrap();
        assert!(
            data.fault_markers.is_empty(),
            "{healthy}: {:?}",
            data.fault_markers
        );
        assert!(stats(&data).parameter_changes.is_empty(), "{healthy}");
    }
}

#[test]
fn real_bin_cut_or_corrupted_anywhere_never_panics() {
    let Some(bytes) = real_bin("sim_quad-x_m1.bin") else {
        return;
    };
    let mut rng = SplitMix(11);
    for _ in 0..40 {
        let cut = rng.below(bytes.len());
        if let Ok(data) = read_dataflash(&bytes[..cut]) {
            assert!(data.attitude.len() <= 261);
        }
        let mut damaged = bytes.clone();
        for _ in 0..20 {
            let at = rng.below(damaged.len());
            damaged[at] = rng.next_u64() as u8;
        }
        let _ = read_flight(&damaged);
    }
}
