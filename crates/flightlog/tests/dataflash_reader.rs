//! The DataFlash reader on synthetic logs: exact values, the attitude-rate refusal, the SITL
//! motor-loss marker, and damage of every kind (truncation at every offset, garbage, absurd
//! definitions) without a panic.

use crate::synth;

use rotorfdi_flightlog::{
    DataFlashStats, FlightData, LogDetails, LogError, LogFormat, OutputUnit, check_attitude_rate,
    detect_format, read_dataflash, read_flight,
};
use synth::SplitMix;
use synth::dataflash::*;

fn stats(data: &FlightData) -> &DataFlashStats {
    match &data.details {
        LogDetails::DataFlash(stats) => stats,
        other => panic!("not DataFlash details: {other:?}"),
    }
}

/// Centidegrees as the reader gives them: radians, wrapped to [-π, π).
fn rad(centidegrees: i32) -> f32 {
    let r = (f64::from(centidegrees) / 100.0).to_radians() as f32;
    (r + std::f32::consts::PI).rem_euclid(2.0 * std::f32::consts::PI) - std::f32::consts::PI
}

#[test]
fn synthetic_hover_reads_back_exactly() {
    let n = 200;
    let bytes = hover(n, 100, 176_127.0);
    assert_eq!(detect_format(&bytes), Some(LogFormat::DataFlash));
    let data = read_flight(&bytes).unwrap();
    assert_eq!(data.format, LogFormat::DataFlash);
    assert_eq!(data.skipped, 0, "{:?}", data.warnings);
    assert!(data.warnings.is_empty(), "{:?}", data.warnings);
    assert!(data.missing().is_none());
    assert_eq!(
        data.attitude_source.as_deref(),
        Some("ATT (Roll/Pitch/Yaw) + RATE (R/P/Y)")
    );
    assert_eq!(
        data.setpoint_source.as_deref(),
        Some("ATT (DesRoll/DesPitch/DesYaw)")
    );
    assert_eq!(
        data.available,
        [
            "ATT (200)",
            "MSG (1)",
            "PARM (7)",
            "RATE (200)",
            "RCOU (200)"
        ]
    );
    assert_eq!((data.attitude.len(), data.setpoint.len()), (200, 200));
    for (i, (a, s)) in data.attitude.iter().zip(&data.setpoint).enumerate() {
        let t = 50_001_000 + 10_000 * i as u64;
        let (des, measured) = hover_angles(i as u64);
        assert_eq!(a.time_us, t);
        assert_eq!(s.time_us, t);
        assert_eq!(a.q, None);
        assert_eq!(a.euler, Some(measured.map(rad)), "record {i}");
        let rates = [0.5 * i as f32, -1.5, 90.0].map(|d| f64::from(d).to_radians() as f32);
        assert_eq!(a.rates, Some(rates), "record {i}");
        assert_eq!(s.euler, Some(des.map(rad)), "record {i}");
        assert_eq!((s.q, s.thrust), (None, None));
        for angle in a.euler.unwrap().iter().chain(&s.euler.unwrap()) {
            assert!((-std::f32::consts::PI..std::f32::consts::PI).contains(angle));
        }
    }
    // 357.9° is 2.1° west of north, not 6.25 rad.
    let yaw = data.attitude[0].euler.unwrap()[2];
    assert!((yaw - (-2.1_f32).to_radians()).abs() < 1e-6, "{yaw}");

    assert_eq!(data.outputs.len(), 1);
    let rcou = &data.outputs[0];
    assert_eq!(rcou.source, "RCOU (C1..C14)");
    assert_eq!(rcou.unit, OutputUnit::Pwm);
    assert_eq!(rcou.records.len(), 200);
    let last = &rcou.records[199];
    assert_eq!(last.time_us, 50_001_000 + 10_000 * 199 + 40);
    assert_eq!(last.values.len(), 14);
    assert_eq!(&last.values[..4], &[1699.0, 1510.0, 1520.0, 1530.0]);
    assert!(
        last.values[4..].iter().all(|v| v.is_nan()),
        "0 µs is undriven"
    );

    let st = stats(&data);
    assert_eq!(st.parameter("FRAME_CLASS"), Some(1.0));
    assert_eq!(st.parameter("FRAME_TYPE"), Some(1.0));
    assert_eq!(st.parameter("LOG_BITMASK"), Some(176_127.0));
    assert_eq!(st.parameter("SERVO2_FUNCTION"), Some(34.0));
    assert_eq!(
        st.parameter("ATC_RAT_RLL_P"),
        None,
        "only airframe and logging parameters"
    );
    assert!(st.parameter_changes.is_empty());
    assert_eq!(st.firmware.as_deref(), Some("ArduCopter V4.1.3 (2fb939a1)"));
    assert_eq!(st.formats, 6);
    assert_eq!(st.records, 1 + 7 + 3 * 200);
    assert_eq!(st.attitude_rate_hz, Some(100.0));
    assert_eq!(st.first_damage_offset, None);
    assert_eq!(data.log_start_us, Some(50_000_000));
    assert!((data.duration_s - (1000.0 + 1_990_000.0 + 40.0) / 1e6).abs() < 1e-9);
    assert!(data.fault_markers.is_empty());
    // read_flight adds only the rate check (outputs hold NaN, so no whole-struct equality).
    let direct = read_dataflash(&bytes).unwrap();
    assert_eq!(
        (direct.attitude, direct.setpoint),
        (data.attitude, data.setpoint)
    );
}

#[test]
fn ten_hz_attitude_is_refused_naming_the_log_bitmask_bit() {
    let bytes = hover(100, 10, 176_126.0);
    // The reader reads it; read_flight refuses it, with the rate and the fix.
    let data = read_dataflash(&bytes).unwrap();
    assert_eq!(stats(&data).attitude_rate_hz, Some(10.0));
    let error = read_flight(&bytes).unwrap_err();
    assert!(
        matches!(error, LogError::DataFlashAttitudeTooSlow { .. }),
        "{error:?}"
    );
    assert_eq!(
        check_attitude_rate(&data).unwrap_err().to_string(),
        error.to_string()
    );
    let text = error.to_string();
    for part in [
        "ATT at 10.0 Hz",
        "100 records",
        "LOG_BITMASK bit 0 (ATTITUDE_FAST, value 1)",
        "LOG_BITMASK is 176126, bit 0 clear",
        "set LOG_BITMASK to 176127",
        "SCHED_LOOP_RATE, 400 Hz in this log",
    ] {
        assert!(text.contains(part), "{part:?} missing from: {text}");
    }
    // With the bit already set the message says so instead of repeating the same advice.
    let set = read_dataflash(&hover(100, 10, 176_127.0)).unwrap();
    let text = check_attitude_rate(&set).unwrap_err().to_string();
    assert!(
        text.contains("already has bit 0 (ATTITUDE_FAST) set"),
        "{text}"
    );
    // 40 Hz passes; a single ATT record has no rate and is left to `missing`.
    assert!(read_flight(&hover(100, 40, 176_126.0)).is_ok());
    assert!(read_flight(&hover(1, 10, 176_126.0)).is_ok());
}

#[test]
fn a_motor_output_reassigned_in_flight_is_a_fault_marker() {
    let mut b = DataFlashBuilder::default();
    b.copter_formats();
    b.parm(1_000, "SERVO1_FUNCTION", 33.0)
        .parm(1_000, "SERVO3_FUNCTION", 35.0);
    for i in 0..100 {
        b.att(2_000 + 20_000 * i, [0; 3], [0; 3]);
    }
    // SITL's way of failing motor 1: its output becomes RC passthrough.
    b.parm(1_500_000, "SERVO1_FUNCTION", 1.0)
        .parm(1_500_800, "SERVO1_FUNCTION", 1.0);
    // A motor moved to another motor function is a reconfiguration, not a loss.
    b.parm(1_600_000, "SERVO3_FUNCTION", 36.0);
    b.err(1_700_000, 25, 1)
        .msg(1_700_000, "Potential Thrust Loss (1)");
    let data = read_flight(&b.bytes).unwrap();
    assert_eq!(data.fault_markers.len(), 1, "{:?}", data.fault_markers);
    let marker = &data.fault_markers[0];
    assert_eq!(marker.time_us, 1_500_000);
    assert_eq!(
        marker.description,
        "PARM SERVO1_FUNCTION 33 → 1: output 1 no longer drives ArduPilot motor 1"
    );
    let st = stats(&data);
    assert_eq!(
        st.parameter("SERVO1_FUNCTION"),
        Some(33.0),
        "as first logged"
    );
    let changes: Vec<_> = st
        .parameter_changes
        .iter()
        .map(|c| (c.time_us, c.name.as_str(), c.from, c.to))
        .collect();
    assert_eq!(
        changes,
        [
            (1_500_000, "SERVO1_FUNCTION", 33.0, 1.0),
            (1_600_000, "SERVO3_FUNCTION", 35.0, 36.0)
        ]
    );
    assert_eq!(st.errors.len(), 1);
    assert_eq!((st.errors[0].subsystem, st.errors[0].code), (25, 1));
    assert!(
        data.warnings
            .iter()
            .any(|w| w == "autopilot message at 1.700 s: Potential Thrust Loss (1)"),
        "{:?}",
        data.warnings
    );
    // No RATE: the attitude says so, and the pipeline will difference the angles.
    assert_eq!(
        data.attitude_source.as_deref(),
        Some("ATT (Roll/Pitch/Yaw, no RATE)")
    );
    assert!(data.attitude.iter().all(|r| r.rates.is_none()));
}

#[test]
fn truncation_at_every_offset_never_panics_and_loses_only_the_tail() {
    let bytes = hover(12, 100, 176_127.0);
    let full = read_flight(&bytes).unwrap();
    for cut in 0..bytes.len() {
        let part = &bytes[..cut];
        let flight = read_flight(part);
        let Ok(data) = read_dataflash(part) else {
            assert!(cut < FMT_LEN, "cut {cut}: {:?}", read_dataflash(part));
            assert!(matches!(flight, Err(LogError::UnrecognisedFormat { .. })));
            continue;
        };
        assert_eq!(detect_format(part), Some(LogFormat::DataFlash), "cut {cut}");
        // What is read is what the whole file has, except that the last ATT may have lost the
        // RATE written after it.
        let kept = data.attitude.len();
        assert!(kept <= full.attitude.len());
        if let Some((last, before)) = data.attitude.split_last() {
            assert_eq!(before, &full.attitude[..kept - 1], "cut {cut}");
            assert_eq!(last.euler, full.attitude[kept - 1].euler, "cut {cut}");
        }
        let st = stats(&data);
        assert_eq!(
            st.garbage_regions + st.unknown_type + st.rejected_formats,
            0,
            "cut {cut}"
        );
        if st.truncated_tail {
            assert_eq!(data.skipped, 1, "cut {cut}");
            assert!(st.first_damage_offset.unwrap() < cut as u64);
        }
        // The 12 passes come at 100 Hz; a cut keeping 2 or more ATT still replays.
        if data.attitude.len() >= 2 {
            assert!(flight.is_ok(), "cut {cut}: {flight:?}");
        }
    }
}

#[test]
fn garbage_between_records_costs_only_its_bytes() {
    let clean = hover(30, 100, 176_127.0);
    let full = read_flight(&clean).unwrap();
    // Cut the file in the middle of a record and splice 300 random bytes, with a stray head
    // pair among them, into the gap.
    let cut = clean.len() / 2 + 5;
    let mut rng = SplitMix(7);
    let mut garbage = rng.bytes(300);
    garbage[100..103].copy_from_slice(&[HEAD[0], HEAD[1], ATT]);
    let mut damaged = clean[..cut].to_vec();
    damaged.extend(&garbage);
    damaged.extend(&clean[cut..]);
    let data = read_flight(&damaged).unwrap();
    let st = stats(&data);
    assert_eq!(st.garbage_regions, 1, "{:?}", data.warnings);
    assert!(
        data.warnings[0].starts_with("bytes "),
        "{:?}",
        data.warnings
    );
    assert!(st.first_damage_offset.unwrap() <= cut as u64);
    // At most the record the cut split (and its pass) is lost.
    assert!(
        data.attitude.len() + 1 >= full.attitude.len(),
        "{}",
        data.attitude.len()
    );
    // Nothing is invented (a record may have lost the RATE after it).
    for record in &data.attitude {
        assert!(
            full.attitude
                .iter()
                .any(|r| (r.time_us, r.euler) == (record.time_us, record.euler)),
            "invented record {record:?}"
        );
    }
}

#[test]
fn random_damage_never_panics() {
    let clean = hover(20, 100, 176_127.0);
    let mut rng = SplitMix(2024);
    for round in 0..400 {
        let mut bytes = clean.clone();
        for _ in 0..1 + rng.below(8) {
            let at = rng.below(bytes.len());
            match rng.below(3) {
                0 => bytes[at] = rng.next_u64() as u8,
                1 => {
                    bytes.insert(at, HEAD[round % 2]);
                }
                _ => {
                    bytes.remove(at);
                }
            }
        }
        if let Ok(data) = read_dataflash(&bytes) {
            assert!(data.attitude.len() <= 20 + 2, "round {round}");
        }
        let _ = read_flight(&bytes);
    }
}

#[test]
fn absurd_definitions_are_rejected_or_undecodable_without_a_panic() {
    let mut b = DataFlashBuilder::default();
    b.copter_formats();
    // Lengths under the header (ardupilot-binlog 0.2 panics on these), a huge length, an
    // unknown format character, labels that do not match, sizes that do not add up, an
    // unprintable name, and a conflicting redefinition of ATT.
    for (type_id, length, name, format, labels) in [
        (10, 0, "ZERO", "B", "A"),
        (11, 2, "TWO", "B", "A"),
        (12, 255, "HUGE", "Q", "TimeUS"),
        (13, 12, "ODD", "Qx", "TimeUS,X"),
        (14, 12, "LBL", "QB", "TimeUS"),
        (15, 40, "SIZE", "QB", "TimeUS,B"),
        (16, 12, "\u{1}\u{2}", "QB", "TimeUS,B"),
        (ATT, 12, "ATT", "QB", "TimeUS,B"),
    ] {
        b.bytes
            .extend(fmt_record(type_id, length, name, format, labels));
    }
    b.record(13, &Payload::default().u64(5).u8(1));
    b.record(12, &Payload(vec![0; 252]));
    b.record(15, &Payload(vec![0; 37]));
    b.att(1_000, [0; 3], [100, 0, 0])
        .att(21_000, [0; 3], [200, 0, 0]);
    // A record of an undefined type makes the walker resynchronise at the next head.
    b.record(99, &Payload(vec![1, 2, 3]));
    b.att(41_000, [0; 3], [300, 0, 0]);
    let data = read_dataflash(&b.bytes).unwrap();
    let st = stats(&data);
    assert_eq!(st.rejected_formats, 4, "{:?}", data.warnings);
    assert_eq!(st.undecodable, 3, "ODD, HUGE and SIZE records");
    assert_eq!(st.unknown_type, 1);
    assert_eq!(data.attitude.len(), 3, "ATT keeps its first definition");
    assert!(
        data.available.contains(&"HUGE (1)".to_owned()),
        "{:?}",
        data.available
    );
    assert!(
        data.warnings
            .iter()
            .any(|w| w.contains("unknown format character 'x'")),
        "{:?}",
        data.warnings
    );
    assert!(data.warnings.iter().any(|w| w.contains("at offset")));
    assert_eq!(data.skipped, st.skipped());
}

#[test]
fn files_that_are_not_dataflash_say_so() {
    assert!(matches!(
        read_dataflash(b"ULog\x01\x12\x35"),
        Err(LogError::NotDataFlash { .. })
    ));
    let text = read_dataflash(&[]).unwrap_err().to_string();
    assert!(text.contains("the file is empty"), "{text}");
    // A head with an FMT whose length is under the header frames nothing.
    let bad = fmt_record(FMT, 1, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
    assert_eq!(detect_format(&bad), None);
    // ...but a valid first FMT and nothing else is an empty log.
    let empty = read_flight(&DataFlashBuilder::default().bytes).unwrap();
    assert!(empty.available.is_empty());
    assert_eq!(
        empty.missing().as_deref(),
        Some("no attitude and no attitude setpoint: ArduPilot DataFlash file has no messages")
    );
}
