//! The tlog reader on synthetic files: vehicle choice, sources, the boot clock, and damage.

use crate::synth;

use mavlink::Message;
use mavlink::dialects::common::{MavAutopilot, MavMessage, MavType};
use rotorfdi_flightlog::{LogDetails, LogError, LogFormat, TlogStats, read_flight, read_tlog};
use synth::tlog::*;

fn stats(details: &LogDetails) -> &TlogStats {
    match details {
        LogDetails::Tlog(stats) => stats,
        other => panic!("not tlog details: {other:?}"),
    }
}

#[test]
fn ardupilot_flight_reads_attitude_and_nav_setpoint_on_the_boot_clock() {
    for version in [Version::V1, Version::V2] {
        let n = 50;
        let data = read_flight(&ardupilot_flight(n, version)).unwrap();
        assert_eq!(data.format, LogFormat::Tlog);
        assert_eq!(data.system_id, Some(1));
        assert_eq!(data.component_id, Some(1));
        assert_eq!(data.ignored, 1, "the GCS heartbeat");
        assert_eq!(data.attitude_source.as_deref(), Some("ATTITUDE"));
        assert_eq!(
            data.setpoint_source.as_deref(),
            Some("NAV_CONTROLLER_OUTPUT (nav_roll/nav_pitch, yaw from measured)")
        );
        assert_eq!(data.attitude.len(), n as usize);
        assert_eq!(data.setpoint.len(), n as usize);
        for (i, (a, s)) in data.attitude.iter().zip(&data.setpoint).enumerate() {
            let boot_us = (500_000 + 100 * i as u64) * 1000;
            assert_eq!(a.time_us, boot_us);
            assert_eq!(a.euler, Some([0.01 * i as f32, -0.02, 1.0]));
            assert_eq!(a.rates, Some([0.1, -0.1, 0.01]));
            assert_eq!(a.q, None);
            // Sent 0.5 ms after the attitude; the jittery link must not move it by more than
            // the jitter's share of one 100 ms cycle.
            let error = s.time_us as i64 - (boot_us as i64 + 500);
            assert!(error.abs() <= 100, "setpoint {i}: off by {error} µs");
            let euler = s.euler.unwrap();
            assert!((euler[0] - (0.5 * i as f32).to_radians()).abs() < 1e-6);
            assert!((euler[1] - (-1.0_f32).to_radians()).abs() < 1e-6);
            assert!(euler[2].is_nan());
            assert_eq!(s.q, None);
        }
        let st = stats(&data.details);
        let expected_v1 = if version == Version::V1 { 2 * n + 2 } else { 0 };
        assert_eq!(st.mavlink1_frames, u64::from(expected_v1));
        assert_eq!(st.frames, u64::from(2 * n + 2));
        assert_eq!(data.skipped, 0);
        assert!(data.missing().is_none());
    }
}

#[test]
fn attitude_target_and_quaternion_are_preferred_when_present() {
    let mut b = TlogBuilder::default();
    let px4 = heartbeat(MavAutopilot::MAV_AUTOPILOT_PX4, MavType::MAV_TYPE_QUADROTOR);
    b.record(T0_US, Version::V2, 1, 1, &px4);
    let q = [0.5_f32, 0.5, 0.5, 0.5];
    for i in 0..10_u32 {
        let t = T0_US + 1000 * u64::from(i);
        b.record(t, Version::V2, 1, 1, &attitude(10 * i, 0.0, 0.0, 0.0));
        b.record(t, Version::V2, 1, 1, &attitude_quaternion(10 * i, q));
        b.record(
            t,
            Version::V2,
            1,
            1,
            &attitude_target(10 * i + 1, q, i == 3),
        );
        b.record(t, Version::V2, 1, 1, &nav_controller_output(1.0, 1.0));
    }
    let data = read_tlog(&b.bytes).unwrap();
    assert_eq!(data.attitude_source.as_deref(), Some("ATTITUDE_QUATERNION"));
    assert!(
        data.attitude
            .iter()
            .all(|r| r.q == Some(q) && r.euler.is_none())
    );
    assert_eq!(data.setpoint_source.as_deref(), Some("ATTITUDE_TARGET (q)"));
    assert_eq!(
        data.setpoint.len(),
        9,
        "the attitude-ignored target is left out"
    );
    assert!(data.setpoint.iter().all(|r| r.time_us % 10_000 == 1000));
    assert!(data.setpoint.iter().all(|r| r.time_us != 31_000));
}

#[test]
fn a_second_vehicle_does_not_mix_into_the_first() {
    let mut b = TlogBuilder::default();
    b.record(T0_US, Version::V1, 255, 190, &gcs_heartbeat());
    b.record(T0_US + 1, Version::V1, 7, 1, &vehicle_heartbeat());
    b.record(T0_US + 2, Version::V1, 8, 1, &vehicle_heartbeat());
    for i in 0..20_u32 {
        let t = T0_US + 10_000 * u64::from(i + 1);
        b.record(
            t,
            Version::V1,
            7,
            1,
            &attitude(1000 + 10 * i, 0.1, 0.0, 0.0),
        );
        // Vehicle 8 even sends its attitude first and at the same boot times.
        b.record(
            t + 1,
            Version::V1,
            8,
            1,
            &attitude(1000 + 10 * i, -0.7, 0.0, 0.0),
        );
        b.record(t + 2, Version::V1, 8, 1, &nav_controller_output(30.0, 0.0));
        b.record(t + 3, Version::V1, 7, 1, &nav_controller_output(2.0, 0.0));
    }
    let data = read_tlog(&b.bytes).unwrap();
    assert_eq!(data.system_id, Some(7));
    assert_eq!(data.attitude.len(), 20);
    assert!(data.attitude.iter().all(|r| r.euler.unwrap()[0] == 0.1));
    assert_eq!(data.setpoint.len(), 20);
    assert!(
        data.setpoint
            .iter()
            .all(|r| (r.euler.unwrap()[0] - 2.0_f32.to_radians()).abs() < 1e-6)
    );
    assert_eq!(data.ignored, 1 + 1 + 40);
    assert_eq!(stats(&data.details).frames_by_system[&8], 41);
    assert!(
        data.warnings.iter().any(|w| w.contains("8/1: 41")),
        "{:?}",
        data.warnings
    );
}

#[test]
fn without_an_autopilot_heartbeat_the_busiest_attitude_sender_is_the_vehicle() {
    let mut b = TlogBuilder::default();
    b.record(T0_US, Version::V2, 255, 190, &gcs_heartbeat());
    for i in 0..5_u32 {
        let t = T0_US + 1000 * u64::from(i + 1);
        b.record(t, Version::V2, 3, 1, &attitude(i, 0.0, 0.0, 0.0));
        b.record(t, Version::V2, 3, 1, &attitude(i + 100, 0.0, 0.0, 0.0));
        b.record(t, Version::V2, 4, 1, &attitude(i, 0.0, 0.0, 0.0));
    }
    let data = read_tlog(&b.bytes).unwrap();
    assert_eq!(data.system_id, Some(3));
    assert_eq!(data.attitude.len(), 10);
    assert!(
        data.warnings
            .iter()
            .any(|w| w.contains("no HEARTBEAT from an autopilot"))
    );
    assert_eq!(
        data.missing().unwrap(),
        "no attitude setpoint: MAVLink tlog file has ATTITUDE (15), HEARTBEAT (1)"
    );
}

#[test]
fn garbage_bad_crcs_unknown_ids_and_a_cut_tail_are_counted() {
    let clean = ardupilot_flight(10, Version::V2);
    let clean_data = read_tlog(&clean).unwrap();

    let mut damaged = clean.clone();
    // After the first record (the GCS heartbeat), a correctly framed frame of an id the common
    // dialect lacks (ArduPilot's AHRS2, 178): its CRC cannot be checked, but the next record
    // starts where its length says.
    let first_record = 8 + frame(Version::V2, 255, 190, &gcs_heartbeat()).len();
    let mut record = (T0_US + 5).to_be_bytes().to_vec();
    record.extend_from_slice(&[0xFD, 3, 0, 0, 0, 1, 1, 178, 0, 0, 1, 2, 3, 0xAA, 0xBB]);
    damaged.splice(first_record..first_record, record);
    // Garbage at the front and a cut last record.
    damaged.splice(0..0, [0x13_u8; 21]);
    damaged.truncate(damaged.len() - 5);
    let data = read_tlog(&damaged).unwrap();
    let st = stats(&data.details);
    assert_eq!(st.unknown_message_ids.get(&178), Some(&1));
    assert_eq!(st.garbage_regions, 1);
    assert_eq!(st.garbage_bytes, 21);
    assert!(st.truncated_tail);
    assert_eq!(data.skipped, 3);
    assert_eq!(data.attitude, clean_data.attitude);
    assert_eq!(data.setpoint.len(), clean_data.setpoint.len() - 1);

    // Flip one payload byte of every attitude frame: all fail their CRC, nothing else is lost.
    let mut b = TlogBuilder::default();
    b.record(T0_US, Version::V1, 1, 1, &vehicle_heartbeat());
    for i in 0..5_u32 {
        let mut f = frame(Version::V1, 1, 1, &attitude(i, 0.0, 0.0, 0.0));
        f[8] ^= 0x40;
        b.record_raw(T0_US + u64::from(i) + 1, &f);
        b.record(
            T0_US + u64::from(i) + 1,
            Version::V1,
            1,
            1,
            &nav_controller_output(1.0, 2.0),
        );
    }
    let data = read_tlog(&b.bytes).unwrap();
    assert_eq!(stats(&data.details).bad_crc, 5);
    assert!(data.attitude.is_empty());
    assert_eq!(stats(&data.details).frames, 6);
    assert!(
        data.warnings
            .iter()
            .any(|w| w.contains("could not be placed"))
    );
}

#[test]
fn signed_mavlink2_frames_are_framed_with_their_signature() {
    let mut b = TlogBuilder::default();
    b.record(T0_US, Version::V2, 1, 1, &vehicle_heartbeat());
    let message = attitude(42, 0.3, 0.0, 0.0);
    let mut signed = frame(Version::V2, 1, 1, &message);
    // Set the "signed" incompatibility flag; the CRC covers that byte, so recompute it.
    signed[2] |= 0x01;
    let payload_end = signed.len() - 2;
    let extra = <MavMessage as mavlink::Message>::extra_crc(message.message_id());
    let crc = mavlink::calculate_crc(&signed[1..payload_end], extra);
    signed[payload_end..].copy_from_slice(&crc.to_le_bytes());
    signed.extend_from_slice(&[0x5A; 13]);
    b.record_raw(T0_US + 1, &signed);
    b.record(T0_US + 2, Version::V2, 1, 1, &attitude(43, 0.4, 0.0, 0.0));
    let data = read_tlog(&b.bytes).unwrap();
    let rolls: Vec<f32> = data.attitude.iter().map(|r| r.euler.unwrap()[0]).collect();
    assert_eq!(rolls, [0.3, 0.4]);
    assert_eq!(data.skipped, 0, "{:?}", data.warnings);
}

#[test]
fn no_valid_record_is_an_error() {
    assert!(matches!(read_tlog(&[]), Err(LogError::NotTlog { .. })));
    assert!(matches!(
        read_tlog(&[0xFD; 300]),
        Err(LogError::NotTlog { .. })
    ));
    let mut only_unknown = T0_US.to_be_bytes().to_vec();
    only_unknown.extend_from_slice(&[0xFD, 1, 0, 0, 0, 1, 1, 178, 0, 0, 9, 0, 0]);
    assert!(matches!(
        read_tlog(&only_unknown),
        Err(LogError::NotTlog { .. })
    ));
}

#[test]
fn actuator_status_then_servo_outputs_merged_over_ports() {
    use mavlink::dialects::common::{ACTUATOR_OUTPUT_STATUS_DATA, SERVO_OUTPUT_RAW_DATA};
    let mut b = TlogBuilder::default();
    let px4 = heartbeat(MavAutopilot::MAV_AUTOPILOT_PX4, MavType::MAV_TYPE_QUADROTOR);
    b.record(T0_US, Version::V2, 1, 1, &px4);
    for i in 0..10_u32 {
        let t = T0_US + 20_000 * u64::from(i);
        b.record(t, Version::V2, 1, 1, &attitude(20 * i, 0.0, 0.0, 0.0));
        let mut actuator = [0.0f32; 32];
        actuator[..16].fill(1500.0);
        let status = MavMessage::ACTUATOR_OUTPUT_STATUS(ACTUATOR_OUTPUT_STATUS_DATA {
            time_usec: 20_000 * u64::from(i),
            active: 0xffff,
            actuator,
        });
        b.record(t, Version::V2, 1, 1, &status);
        for port in 0..2u8 {
            let pwm = 1100 + 100 * u16::from(port);
            let servo = MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
                time_usec: 20_000 * i,
                port,
                servo1_raw: pwm,
                servo2_raw: pwm,
                servo3_raw: pwm,
                servo4_raw: pwm,
                servo5_raw: pwm,
                servo6_raw: pwm,
                servo7_raw: pwm,
                servo8_raw: 0,
                // PX4's MAIN and AUX: eight per port, the extension empty.
                ..SERVO_OUTPUT_RAW_DATA::DEFAULT
            });
            b.record(t, Version::V2, 1, 1, &servo);
        }
    }
    let data = read_tlog(&b.bytes).unwrap();
    assert_eq!(data.outputs.len(), 2, "{:?}", data.warnings);
    let status = &data.outputs[0];
    assert_eq!(status.source, "ACTUATOR_OUTPUT_STATUS (actuator)");
    assert_eq!(status.records.len(), 10);
    assert_eq!(status.records[0].values[15], 1500.0);
    assert!(status.records[0].values[16].is_nan(), "inactive");
    let servo = &data.outputs[1];
    assert_eq!(servo.unit, rotorfdi_flightlog::OutputUnit::Pwm);
    assert_eq!(
        servo.records.len(),
        10,
        "both ports of one instant in one record"
    );
    let values = &servo.records[4].values;
    assert_eq!((values[0], values[8]), (1100.0, 1200.0));
    assert!(values[7].is_nan() && values[15].is_nan(), "0 is unused");
    assert_eq!(servo.records[4].time_us, 80_000);
}

/// Regression: outputs 9–16 in `SERVO_OUTPUT_RAW`'s MAVLink 2 extension were dropped, so a
/// 16-rotor ArduPilot's tlog never had a complete set of motor commands.
#[test]
fn servo_outputs_nine_to_sixteen_come_from_the_extension_and_port_one_is_seventeen_on() {
    use mavlink::dialects::common::SERVO_OUTPUT_RAW_DATA;
    let mut b = TlogBuilder::default();
    let ardupilot = heartbeat(
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        MavType::MAV_TYPE_DODECAROTOR,
    );
    b.record(T0_US, Version::V2, 1, 1, &ardupilot);
    for i in 0..10_u32 {
        let t = T0_US + 20_000 * u64::from(i);
        b.record(t, Version::V2, 1, 1, &attitude(20 * i, 0.0, 0.0, 0.0));
        // Port 0 carries outputs 1–16 (1001, 1002, …); port 1 carries 17 and 18 only, its
        // extension empty as ArduPilot leaves it when nothing is on 25–32.
        let port0 = MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
            time_usec: 20_000 * i,
            port: 0,
            servo1_raw: 1001,
            servo2_raw: 1002,
            servo3_raw: 1003,
            servo4_raw: 1004,
            servo5_raw: 1005,
            servo6_raw: 1006,
            servo7_raw: 1007,
            servo8_raw: 1008,
            servo9_raw: 1009,
            servo10_raw: 1010,
            servo11_raw: 1011,
            servo12_raw: 1012,
            servo13_raw: 1013,
            servo14_raw: 1014,
            servo15_raw: 1015,
            servo16_raw: 1016,
        });
        let port1 = MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
            time_usec: 20_000 * i,
            port: 1,
            servo1_raw: 1017,
            servo2_raw: 1018,
            ..SERVO_OUTPUT_RAW_DATA::DEFAULT
        });
        b.record(t, Version::V2, 1, 1, &port1);
        b.record(t, Version::V2, 1, 1, &port0);
    }
    let data = read_tlog(&b.bytes).unwrap();
    assert_eq!(data.outputs.len(), 1, "{:?}", data.warnings);
    let servo = &data.outputs[0];
    assert_eq!(servo.records.len(), 10);
    for record in &servo.records {
        let values = &record.values;
        // Port 1 arrives first in every instant, and still lands on 17 and 18, not 9 and 10.
        let expected: Vec<f32> = (1001..=1018).map(|pwm| pwm as f32).collect();
        assert_eq!(&values[..18], &expected[..], "{values:?}");
        assert!(values[18..].iter().all(|v| v.is_nan()), "{values:?}");
    }
}
