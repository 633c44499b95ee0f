//! Reader behaviour on files written by other tools: older layouts, namespaced topics,
//! duplicate channels, unknown layouts and corrupt messages.

use crate::common;

use common::*;
use rotorfdi_flightlog::codec;
use rotorfdi_flightlog::{
    SetpointLayout, VEHICLE_ATTITUDE_SCHEMA, VehicleAttitudeSetpointUnversioned,
    VehicleAttitudeSetpointV0, read_mcap,
};

/// The PX4 v1.14 `.msg` text as upstream ships it, tabs and comments included, to exercise
/// the schema parser on real-world text rather than on our stripped constant.
const SETPOINT_V1_14_UPSTREAM: &str = "uint64 timestamp\t\t# time since system start (microseconds)

float32 roll_body\t\t# body angle in NED frame (can be NaN for FW)
float32 pitch_body\t\t# body angle in NED frame (can be NaN for FW)
float32 yaw_body\t\t# body angle in NED frame (can be NaN for FW)

float32 yaw_sp_move_rate\t# rad/s (commanded by user)

# For quaternion-based attitude control
float32[4] q_d\t\t\t# Desired quaternion for quaternion control

# For clarification: For multicopters thrust_body[0] and thrust[1] are usually 0 and thrust[2] is the negative throttle demand.
# For fixed wings thrust_x is the throttle demand and thrust_y, thrust_z will usually be zero.
float32[3] thrust_body\t\t# Normalized thrust command in body NED frame [-1,1]

bool reset_integral\t# Reset roll/pitch/yaw integrals (navigation logic change)

bool fw_control_yaw_wheel\t# control heading with steering wheel (used for auto takeoff on runway)

# TOPICS vehicle_attitude_setpoint mc_virtual_attitude_setpoint fw_virtual_attitude_setpoint
";

fn legacy_setpoint(i: u64) -> VehicleAttitudeSetpointUnversioned {
    let a = i as f32 * 0.1;
    VehicleAttitudeSetpointUnversioned {
        timestamp: 5_000 + i * 1_000,
        roll_body: a,
        pitch_body: -a,
        yaw_body: 2.0 * a,
        yaw_sp_move_rate: 0.01,
        q_d: [1.0, 0.1 * a, 0.2 * a, 0.3 * a],
        thrust_body: [0.0, 0.0, -0.4],
        reset_integral: i == 0,
        fw_control_yaw_wheel: false,
    }
}

fn payloads<T: serde::Serialize>(
    items: impl IntoIterator<Item = T>,
    ts: impl Fn(&T) -> u64,
) -> Vec<(u64, Vec<u8>)> {
    items
        .into_iter()
        .map(|m| (ts(&m) * 1000, codec::encode(&m).unwrap()))
        .collect()
}

#[test]
fn v1_14_setpoint_layout_is_recognised_from_the_schema_text() {
    let messages: Vec<_> = (0..5).map(legacy_setpoint).collect();
    let bytes = raw_mcap(
        &[RawChannel {
            // v1.14 topic name without suffix, schema name without `/msg/`.
            topic: "/fmu/out/vehicle_attitude_setpoint",
            schema_name: "px4_msgs/VehicleAttitudeSetpoint",
            schema_text: SETPOINT_V1_14_UPSTREAM,
            messages: payloads(messages.clone(), |m| m.timestamp),
        }],
        mcap::WriteOptions::new(),
    );
    let log = read_mcap(&bytes).unwrap();
    assert_eq!(log.setpoint_layout, Some(SetpointLayout::Unversioned));
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);
    assert_eq!(log.attitude_setpoint.len(), messages.len());
    for (read, written) in log.attitude_setpoint.iter().zip(&messages) {
        assert_eq!(read.timestamp, written.timestamp);
        assert_eq!(read.q_d, written.q_d);
        assert_eq!(read.thrust_body, written.thrust_body);
        assert_eq!(read.yaw_sp_move_rate, written.yaw_sp_move_rate);
        assert_eq!(read.roll_body, Some(written.roll_body));
        assert_eq!(read.pitch_body, Some(written.pitch_body));
        assert_eq!(read.yaw_body, Some(written.yaw_body));
    }
}

#[test]
fn v1_16_setpoint_layout_and_namespaced_topics_decode() {
    let messages: Vec<_> = (0..3)
        .map(|i| VehicleAttitudeSetpointV0 {
            timestamp: 100 + i,
            yaw_sp_move_rate: 0.5,
            q_d: [0.0, 1.0, 0.0, 0.0],
            thrust_body: [0.0, 0.0, -(i as f32)],
            reset_integral: true,
            fw_control_yaw_wheel: true,
        })
        .collect();
    let bytes = raw_mcap(
        &[RawChannel {
            topic: "/px4_1/fmu/out/vehicle_attitude_setpoint",
            schema_name: "px4_msgs/msg/VehicleAttitudeSetpoint",
            schema_text: SetpointLayout::MessageVersion0.schema_text(),
            messages: payloads(messages.clone(), |m| m.timestamp),
        }],
        mcap::WriteOptions::new().compression(Some(mcap::Compression::Lz4)),
    );
    let log = read_mcap(&bytes).unwrap();
    assert_eq!(log.setpoint_layout, Some(SetpointLayout::MessageVersion0));
    let thrust: Vec<f32> = log
        .attitude_setpoint
        .iter()
        .map(|s| s.thrust_body[2])
        .collect();
    assert_eq!(thrust, [0.0, -1.0, -2.0]);
    assert!(log.attitude_setpoint.iter().all(|s| s.roll_body.is_none()));
}

#[test]
fn the_channel_with_most_messages_wins_and_the_choice_is_recorded() {
    let few = payloads((0..2).map(attitude), |m| m.timestamp);
    let many = payloads((10..15).map(attitude), |m| m.timestamp);
    let bytes = raw_mcap(
        &[
            RawChannel {
                topic: "/fmu/out/vehicle_attitude",
                schema_name: "px4_msgs/msg/VehicleAttitude",
                schema_text: VEHICLE_ATTITUDE_SCHEMA,
                messages: few,
            },
            RawChannel {
                topic: "/px4_1/fmu/out/vehicle_attitude_v1",
                schema_name: "px4_msgs/msg/VehicleAttitude",
                schema_text: VEHICLE_ATTITUDE_SCHEMA,
                messages: many,
            },
        ],
        mcap::WriteOptions::new(),
    );
    let log = read_mcap(&bytes).unwrap();
    assert_eq!(log.attitude, (10..15).map(attitude).collect::<Vec<_>>());
    let used: Vec<(&str, u64, bool)> = log
        .topics
        .iter()
        .map(|t| (t.topic.as_str(), t.message_count, t.used))
        .collect();
    assert_eq!(
        used,
        [
            ("/fmu/out/vehicle_attitude", 2, false),
            ("/px4_1/fmu/out/vehicle_attitude_v1", 5, true)
        ]
    );
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("2 channels carry VehicleAttitude"))
    );
}

#[test]
fn unknown_layouts_are_listed_and_left_alone() {
    // Same name, one field inserted: decoding it as VehicleAttitude would be silently wrong.
    let schema = "uint64 timestamp\nuint64 timestamp_sample\nuint8 instance\nfloat32[4] q\n\
                  float32[4] delta_q_reset\nuint8 quat_reset_counter\n";
    let bytes = raw_mcap(
        &[RawChannel {
            topic: "/fmu/out/vehicle_attitude",
            schema_name: "px4_msgs/msg/VehicleAttitude",
            schema_text: schema,
            messages: payloads((0..3).map(attitude), |m| m.timestamp),
        }],
        mcap::WriteOptions::new(),
    );
    let log = read_mcap(&bytes).unwrap();
    assert!(log.attitude.is_empty());
    assert_eq!(log.topics.len(), 1);
    assert!(!log.topics[0].used);
    assert_eq!(log.topics[0].message_count, 3);
    assert!(
        log.warnings[0].contains("layout not recognised"),
        "{:?}",
        log.warnings
    );
    assert!(log.warnings[0].contains("uint8 instance"));
}

#[test]
fn undecodable_messages_are_counted_and_skipped() {
    let mut messages = payloads((0..4).map(attitude), |m| m.timestamp);
    messages[1].1.truncate(10); // too short for the layout
    messages[2].1[1] = 0x07; // XCDR2 encapsulation
    let bytes = raw_mcap(
        &[RawChannel {
            topic: "/fmu/out/vehicle_attitude",
            schema_name: "px4_msgs/msg/VehicleAttitude",
            schema_text: VEHICLE_ATTITUDE_SCHEMA,
            messages,
        }],
        mcap::WriteOptions::new(),
    );
    let log = read_mcap(&bytes).unwrap();
    assert_eq!(log.attitude, [attitude(0), attitude(3)]);
    assert_eq!(log.skipped, 2);
    assert_eq!(log.topics[0].skipped, 2);
    assert_eq!(
        log.warnings.len(),
        1,
        "only the first failure per topic is described"
    );
    assert!(log.warnings[0].contains("message #1"), "{:?}", log.warnings);
}

#[test]
fn out_of_order_messages_are_sorted_by_timestamp() {
    let order = [3_u64, 0, 2, 1];
    let bytes = raw_mcap(
        &[RawChannel {
            topic: "/fmu/out/vehicle_attitude",
            schema_name: "px4_msgs/msg/VehicleAttitude",
            schema_text: VEHICLE_ATTITUDE_SCHEMA,
            messages: payloads(order.map(attitude), |m| m.timestamp),
        }],
        mcap::WriteOptions::new(),
    );
    let log = read_mcap(&bytes).unwrap();
    assert_eq!(log.attitude, (0..4).map(attitude).collect::<Vec<_>>());
}

#[test]
fn channels_without_messages_are_listed_from_the_summary() {
    let bytes = raw_mcap(
        &[RawChannel {
            topic: "/fmu/out/vehicle_attitude",
            schema_name: "px4_msgs/msg/VehicleAttitude",
            schema_text: VEHICLE_ATTITUDE_SCHEMA,
            messages: Vec::new(),
        }],
        mcap::WriteOptions::new(),
    );
    let log = read_mcap(&bytes).unwrap();
    assert_eq!(log.topics.len(), 1);
    assert_eq!(log.topics[0].message_count, 0);
    assert!(log.attitude.is_empty());
}
