//! The ULog reader on synthetic files: topics, instances, old layouts, appended sections,
//! tagged strings, RflyMAD markers and recovery from damage.

use crate::synth;

use rotorfdi_flightlog::{LogDetails, LogError, LogFormat, UlogStats, read_flight, read_ulog};
use synth::ulog::*;

fn stats(details: &LogDetails) -> &UlogStats {
    match details {
        LogDetails::Ulog(stats) => stats,
        other => panic!("not ULog details: {other:?}"),
    }
}

#[test]
fn modern_log_gives_instance_zero_attitude_with_rates_and_setpoint() {
    let n = 40;
    let data = read_flight(&modern_log(n)).unwrap();
    assert_eq!(data.format, LogFormat::Ulog);
    assert_eq!(data.attitude.len(), n as usize);
    assert_eq!(data.setpoint.len(), n.div_ceil(2) as usize);
    assert_eq!(
        data.attitude_source.as_deref(),
        Some("vehicle_attitude + vehicle_angular_velocity")
    );
    assert_eq!(
        data.setpoint_source.as_deref(),
        Some("vehicle_attitude_setpoint (q_d)")
    );
    for (i, record) in data.attitude.iter().enumerate() {
        assert_eq!(record.time_us, 2_000_000 + i as u64 * 20_000);
        // Instance 1 has yaw -1 rad; instance 0 must be the one read.
        assert_eq!(record.q, Some(yaw_q(0.01 * i as f32)));
        assert_eq!(record.euler, None);
        // The rate sample at the same instant, not the one 10 ms later.
        assert_eq!(record.rates, Some([0.1, 0.2, i as f32]));
    }
    assert_eq!(data.setpoint[3].q, Some(yaw_q(0.12)));
    assert_eq!(data.setpoint[3].euler, None);
    assert_eq!(data.log_start_us, Some(1_000_000));
    let last_us = 2_000_000 + (n - 1) * 20_000 + 10_000;
    assert!((data.duration_s - (last_us - 1_000_000) as f64 / 1e6).abs() < 1e-9);
    assert_eq!(data.skipped, 0, "{:?}", data.warnings);
    assert!(data.missing().is_none());
    assert_eq!(stats(&data.details).tagged_strings, 1);
    assert_eq!(
        data.available,
        [
            format!("vehicle_angular_velocity ({})", 2 * n),
            format!("vehicle_attitude ({n})"),
            format!("vehicle_attitude[1] ({n})"),
            format!("vehicle_attitude_setpoint ({})", n.div_ceil(2)),
        ]
    );
}

#[test]
fn old_layout_takes_rates_from_attitude_and_euler_when_q_d_is_invalid() {
    let mut b = UlogBuilder::without_flag_bits(0);
    b.format(OLD_ATTITUDE_FORMAT)
        .format(OLD_SETPOINT_FORMAT)
        .subscribe(0, 0, "vehicle_attitude")
        .subscribe(0, 1, "vehicle_attitude_setpoint");
    for i in 0..4_u64 {
        let t = 100_000 * (i + 1);
        b.data(
            0,
            Payload::default()
                .u64(t)
                .f32s(&[0.5, -0.5, 0.25])
                .f32s(&yaw_q(0.3)),
        );
        let valid = u8::from(i % 2 == 0);
        let q_d = if valid == 1 { yaw_q(0.4) } else { [0.0; 4] };
        b.data(
            1,
            Payload::default()
                .u64(t + 1)
                .f32s(&[0.1, 0.2, 0.4, 0.0])
                .f32s(&q_d)
                .f32s(&[0.6])
                .u8(valid),
        );
    }
    let data = read_ulog(&b.bytes).unwrap();
    assert_eq!(data.attitude.len(), 4);
    assert!(
        data.attitude
            .iter()
            .all(|r| r.rates == Some([0.5, -0.5, 0.25]))
    );
    assert_eq!(
        data.attitude_source.as_deref(),
        Some("vehicle_attitude (q, rollspeed/pitchspeed/yawspeed)")
    );
    assert_eq!(data.setpoint.len(), 4);
    for (i, record) in data.setpoint.iter().enumerate() {
        assert_eq!(record.euler, Some([0.1, 0.2, 0.4]));
        assert_eq!(
            record.q.is_some(),
            i % 2 == 0,
            "q_d_valid decides: {record:?}"
        );
    }
    let source = data.setpoint_source.unwrap();
    assert!(
        source.contains("q_d") && source.contains("for 2 samples"),
        "{source}"
    );
}

#[test]
fn rfly_fault_marker_at_the_mode_change() {
    let mut b = UlogBuilder::new(1_000);
    b.format(RFLY_FORMAT).subscribe(0, 0, "rfly_ctrl_lxl");
    for (i, mode) in [0, 0, 0, 1, 1, 0].into_iter().enumerate() {
        let t = 5_000_000 + i as u64 * 100_000;
        b.data(
            0,
            rfly_payload(t, mode, 1_000_000_003, [0.3, 1.0, 1.0, 1.0]),
        );
    }
    let data = read_ulog(&b.bytes).unwrap();
    assert_eq!(data.fault_markers.len(), 1, "{:?}", data.fault_markers);
    let marker = &data.fault_markers[0];
    assert_eq!(marker.time_us, 5_300_000);
    assert!(
        marker.description.contains("index 1000000003"),
        "{marker:?}"
    );
    assert!(marker.description.contains("[0.3, 1, 1, 1]"), "{marker:?}");
    // No attitude in this file: the missing() sentence names what it has.
    assert_eq!(
        data.missing().unwrap(),
        "no attitude and no attitude setpoint: ULog file has rfly_ctrl_lxl (6)"
    );
}

#[test]
fn appended_sections_are_read_and_a_cut_message_before_one_is_dropped() {
    let mut b = UlogBuilder::new(0);
    b.format(ATTITUDE_FORMAT)
        .subscribe(0, 0, "vehicle_attitude");
    b.data(0, attitude_payload(1_000, yaw_q(0.1)));
    // The logger stopped inside this message: only its first 10 bytes made it to the file.
    let mut cut = UlogBuilder::new(0);
    cut.bytes.clear();
    cut.data(0, attitude_payload(2_000, yaw_q(0.2)));
    b.bytes.extend_from_slice(&cut.bytes[..10]);
    let first_section = b.len() as u64;
    b.data(0, attitude_payload(3_000, yaw_q(0.3)));
    let second_section = b.len() as u64;
    b.data(0, attitude_payload(4_000, yaw_q(0.4)));
    b.set_appended_offsets(&[first_section, second_section]);
    let data = read_ulog(&b.bytes).unwrap();
    let times: Vec<u64> = data.attitude.iter().map(|r| r.time_us).collect();
    assert_eq!(times, [1_000, 3_000, 4_000]);
    assert_eq!(stats(&data.details).appended_sections, 2);
    assert_eq!(data.skipped, 1);
    assert!(
        data.warnings
            .iter()
            .any(|w| w.contains("appended data section"))
    );
}

#[test]
fn remove_and_resubscribe_keeps_both_and_unknown_ids_are_counted() {
    let mut b = UlogBuilder::new(0);
    b.format(ATTITUDE_FORMAT)
        .subscribe(0, 4, "vehicle_attitude");
    b.data(4, attitude_payload(10, yaw_q(0.0)));
    b.message(b'R', &4_u16.to_le_bytes());
    b.data(4, attitude_payload(20, yaw_q(0.0))); // no subscription any more
    b.subscribe(0, 9, "vehicle_attitude");
    b.data(9, attitude_payload(30, yaw_q(0.0)));
    b.data(77, attitude_payload(40, yaw_q(0.0))); // never subscribed
    let data = read_ulog(&b.bytes).unwrap();
    let times: Vec<u64> = data.attitude.iter().map(|r| r.time_us).collect();
    assert_eq!(times, [10, 30]);
    assert_eq!(data.skipped, 2);
    assert!(
        data.warnings
            .iter()
            .any(|w| w.contains("without a subscription"))
    );
}

#[test]
fn corruption_resyncs_at_the_next_sync_marker() {
    let mut b = UlogBuilder::new(0);
    b.format(ATTITUDE_FORMAT)
        .subscribe(0, 0, "vehicle_attitude");
    b.data(0, attitude_payload(10, yaw_q(0.0)));
    b.bytes.extend_from_slice(&[0xEE; 37]);
    b.sync();
    b.data(0, attitude_payload(20, yaw_q(0.0)));
    let data = read_ulog(&b.bytes).unwrap();
    assert_eq!(data.attitude.len(), 2);
    assert_eq!(data.skipped, 1);
    assert!(
        data.warnings.iter().any(|w| w.contains("resynced")),
        "{:?}",
        data.warnings
    );

    // Without a sync marker the rest of the file is lost, but what came before is kept.
    let mut b = UlogBuilder::new(0);
    b.format(ATTITUDE_FORMAT)
        .subscribe(0, 0, "vehicle_attitude");
    b.data(0, attitude_payload(10, yaw_q(0.0)));
    b.bytes.extend_from_slice(&[0xEE; 37]);
    b.data(0, attitude_payload(20, yaw_q(0.0)));
    let data = read_ulog(&b.bytes).unwrap();
    assert_eq!(data.attitude.len(), 1);
    assert!(
        data.warnings.iter().any(|w| w.contains("no sync")),
        "{:?}",
        data.warnings
    );
}

#[test]
fn short_and_undecodable_messages_are_skipped_not_fatal() {
    let mut b = UlogBuilder::new(0);
    b.format(ATTITUDE_FORMAT);
    b.message(b'A', &[0]); // too short for multi_id + msg_id
    b.message(b'F', b"no colon here");
    b.message(b'F', b"loop:loop x;");
    b.subscribe(0, 1, "loop");
    b.subscribe(0, 0, "vehicle_attitude");
    b.data(0, attitude_payload(10, yaw_q(0.0)));
    b.data(0, Payload::default().u64(20)); // payload ends before q
    b.message(b'D', &[0]); // no msg id
    let data = read_ulog(&b.bytes).unwrap();
    assert_eq!(data.attitude.len(), 1);
    assert!(data.skipped >= 3, "{data:?}");
    assert!(
        data.warnings
            .iter()
            .any(|w| w.contains("`loop` cannot be decoded"))
    );
}

#[test]
fn header_problems_are_errors() {
    assert!(matches!(read_ulog(b"ULo"), Err(LogError::NotUlog { .. })));
    assert!(matches!(
        read_ulog(b"ULog\x01\x12\x35\x01\x00"),
        Err(LogError::UlogHeader { .. })
    ));
    let mut b = UlogBuilder::new(0);
    b.bytes[16 + 3 + 8 + 1] = 0x80; // an incompatible flag nobody defined
    assert!(matches!(
        read_ulog(&b.bytes),
        Err(LogError::UlogHeader { .. })
    ));
    // A header and nothing else is a valid, empty log.
    let data = read_ulog(&UlogBuilder::new(5).bytes).unwrap();
    assert!(data.available.is_empty() && data.attitude.is_empty());
    assert_eq!(
        data.missing().unwrap(),
        "no attitude and no attitude setpoint: ULog file has no messages"
    );
}

#[test]
fn motor_outputs_come_as_logged_actuator_motors_first() {
    let mut b = UlogBuilder::new(1_000_000);
    b.format(ATTITUDE_FORMAT)
        .format(SETPOINT_FORMAT)
        .format("actuator_motors:uint64_t timestamp;uint64_t timestamp_sample;uint16_t reversible_flags;float[12] control;uint8_t[2] _padding0;")
        .format("actuator_outputs:uint64_t timestamp;uint32_t noutputs;float[16] output;uint8_t[4] _padding0;")
        .subscribe(0, 1, "vehicle_attitude")
        .subscribe(0, 2, "vehicle_attitude_setpoint")
        .subscribe(0, 3, "actuator_motors")
        .subscribe(0, 4, "actuator_outputs");
    for i in 0..10u64 {
        let t = 2_000_000 + i * 20_000;
        b.data(1, attitude_payload(t, yaw_q(0.0)));
        b.data(2, setpoint_payload(t, yaw_q(0.0)));
        let mut control = [f32::NAN; 12];
        control[..8].fill(0.5 + 0.01 * i as f32);
        let mut motors = Payload::default().u64(t).u64(t).0;
        motors.extend_from_slice(&0u16.to_le_bytes());
        b.data(3, Payload(motors).f32s(&control).u8(0).u8(0));
        let pwm: Vec<f32> = (0..16).map(|c| 1100.0 + c as f32).collect();
        b.data(4, Payload::default().u64(t).u32(8).f32s(&pwm).u32(0));
    }
    let data = read_flight(&b.bytes).unwrap();
    assert_eq!(data.outputs.len(), 2, "{:?}", data.warnings);
    let motors = &data.outputs[0];
    assert_eq!(motors.source, "actuator_motors (control)");
    assert_eq!(motors.unit, rotorfdi_flightlog::OutputUnit::Normalized);
    assert_eq!(motors.records.len(), 10);
    assert_eq!(motors.records[3].values.len(), 12);
    assert_eq!(motors.records[3].values[7], 0.53);
    assert!(
        motors.records[3].values[8].is_nan(),
        "disarmed motors stay NaN"
    );
    let outputs = &data.outputs[1];
    assert_eq!(outputs.source, "actuator_outputs (output)");
    assert_eq!(outputs.records[0].values[7], 1107.0);
    assert!(
        outputs.records[0].values[8].is_nan(),
        "beyond noutputs is no value"
    );
}
