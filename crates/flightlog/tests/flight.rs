//! Format detection and the MCAP path of `read_flight`.

use crate::common;
use crate::synth;

use std::io::Cursor;

use common::*;
use rotorfdi_flightlog::{
    FAULT_EVENTS_TOPIC, LogError, LogFormat, LogWriter, WriterOptions, detect_format, read_flight,
};

#[test]
fn magic_bytes_and_tlog_records_are_told_apart() {
    let mcap = LogWriter::new(Cursor::new(Vec::new()), WriterOptions::default())
        .unwrap()
        .finish()
        .unwrap()
        .into_inner();
    assert_eq!(detect_format(&mcap), Some(LogFormat::Mcap));
    assert_eq!(
        detect_format(&synth::ulog::modern_log(3)),
        Some(LogFormat::Ulog)
    );
    let tlog = synth::tlog::ardupilot_flight(3, synth::tlog::Version::V1);
    assert_eq!(detect_format(&tlog), Some(LogFormat::Tlog));
    // One complete record is enough; a record cut inside its first frame is not.
    let one = &tlog[..8 + synth::tlog::frame(
        synth::tlog::Version::V1,
        255,
        190,
        &synth::tlog::gcs_heartbeat(),
    )
    .len()];
    assert_eq!(detect_format(one), Some(LogFormat::Tlog));
    assert_eq!(detect_format(&one[..one.len() - 1]), None);
    // A plausible first record whose length does not lead to a second record start.
    let mut misaligned = tlog.clone();
    misaligned.insert(one.len(), 0);
    assert_eq!(detect_format(&misaligned), None);
    // ArduPilot DataFlash starts with the 0xA3 0x95 head bytes and an 89-byte FMT record; a
    // file cut inside that first record is not recognised.
    let dataflash = [0xA3, 0x95, 0x80, 0x80, 0x59, 0x46, 0x4D, 0x54, 0, 0, 0, 0];
    assert_eq!(detect_format(&dataflash), None);
    assert!(matches!(
        read_flight(&dataflash),
        Err(LogError::UnrecognisedFormat { .. })
    ));
    for bytes in [&b""[..], b"ULog", b"\x89MCA", &[0_u8; 64]] {
        assert_eq!(detect_format(bytes), None, "{bytes:?}");
    }
}

#[test]
fn sim_mcap_becomes_flight_data_with_rates_euler_free_setpoint_and_fault_markers() {
    let mut writer = LogWriter::new(Cursor::new(Vec::new()), WriterOptions::default()).unwrap();
    for i in 0..6 {
        writer.attitude(&attitude(i)).unwrap();
        writer.angular_velocity(&angular_velocity(i)).unwrap();
        writer.attitude_setpoint(&setpoint(i)).unwrap();
    }
    let event = serde_json::json!({"motor": 3, "time_s": 1.5, "timestamp_us": 1_050_000});
    writer
        .json(
            FAULT_EVENTS_TOPIC,
            "rotorfdi.FaultEvent",
            "{}",
            1_050_000,
            &event,
        )
        .unwrap();
    let bytes = writer.finish().unwrap().into_inner();
    let data = read_flight(&bytes).unwrap();
    assert_eq!(data.format, LogFormat::Mcap);
    assert_eq!(data.attitude.len(), 6);
    assert_eq!(data.setpoint.len(), 6);
    assert_eq!(
        data.attitude_source.as_deref(),
        Some("/fmu/out/vehicle_attitude + /fmu/out/vehicle_angular_velocity")
    );
    assert_eq!(
        data.setpoint_source.as_deref(),
        Some("/fmu/out/vehicle_attitude_setpoint_v1 (q_d)")
    );
    for (i, record) in data.attitude.iter().enumerate() {
        let expected = attitude(i as u64);
        assert_eq!(record.time_us, expected.timestamp);
        assert_eq!(record.q, Some(expected.q));
        // Angular velocity is logged every 4 ms from 1.0002 s; attitude every 20 ms from
        // 1.0 s: the latest rate at or before each attitude sample.
        let rate_index = (expected.timestamp.saturating_sub(1_000_200)) / 4_000;
        let rate = if expected.timestamp >= 1_000_200 {
            Some(angular_velocity(rate_index.min(5)).xyz)
        } else {
            None
        };
        assert_eq!(record.rates, rate, "attitude {i}");
    }
    assert_eq!(data.setpoint[2].q, Some(setpoint(2).q_d));
    assert_eq!(data.setpoint[2].euler, None);
    assert_eq!(data.fault_markers.len(), 1);
    assert_eq!(data.fault_markers[0].time_us, 1_050_000);
    assert!(data.fault_markers[0].description.contains("\"motor\":3"));
    assert_eq!(data.log_start_us, Some(1_000_000));
    assert!(data.missing().is_none());
}
