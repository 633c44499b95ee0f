//! Writer → reader round trips, determinism, and the MCAP framing Foxglove relies on.

use crate::common;

use std::io::Cursor;

use common::*;
use rotorfdi_flightlog::{
    AttitudeSetpoint, Compression, LIBRARY, LogError, LogWriter, Px4Log, Px4Message,
    SetpointLayout, WriterOptions, read_mcap,
};
use serde_json::json;

const GROUND_TRUTH_TOPIC: &str = "/rotorfdi/ground_truth";
const GROUND_TRUTH_SCHEMA_NAME: &str = "rotorfdi.GroundTruth";
const GROUND_TRUTH_SCHEMA: &str =
    r#"{"type":"object","properties":{"failed_rotor":{"type":["integer","null"]}}}"#;
const SAMPLES: u64 = 40;

fn options(compression: Compression, chunk_size: Option<u64>) -> WriterOptions {
    WriterOptions {
        compression,
        chunk_size,
        ..WriterOptions::default()
    }
}

/// Writes `SAMPLES` of every message type, interleaved as a simulator would, plus ground truth.
fn write_flight(options: WriterOptions) -> Vec<u8> {
    let mut writer = LogWriter::new(Cursor::new(Vec::new()), options).unwrap();
    for i in 0..SAMPLES {
        writer.angular_velocity(&angular_velocity(i)).unwrap();
        writer.rates_setpoint(&rates_setpoint(i)).unwrap();
        writer.actuator_motors(&actuator_motors(i)).unwrap();
        writer.actuator_outputs(&actuator_outputs(i)).unwrap();
        writer.attitude(&attitude(i)).unwrap();
        writer.attitude_setpoint(&setpoint(i)).unwrap();
        let failed = if i >= SAMPLES / 2 {
            json!(3)
        } else {
            json!(null)
        };
        writer
            .json(
                GROUND_TRUTH_TOPIC,
                GROUND_TRUTH_SCHEMA_NAME,
                GROUND_TRUTH_SCHEMA,
                attitude(i).timestamp,
                &json!({ "failed_rotor": failed, "index": i }),
            )
            .unwrap();
    }
    writer.finish().unwrap().into_inner()
}

fn assert_flight_read_back(log: &Px4Log) {
    let n = SAMPLES;
    assert_eq!(log.attitude, (0..n).map(attitude).collect::<Vec<_>>());
    assert_eq!(
        log.attitude_setpoint,
        (0..n)
            .map(|i| AttitudeSetpoint::from(setpoint(i)))
            .collect::<Vec<_>>()
    );
    assert_eq!(
        log.angular_velocity,
        (0..n).map(angular_velocity).collect::<Vec<_>>()
    );
    assert_eq!(
        log.rates_setpoint,
        (0..n).map(rates_setpoint).collect::<Vec<_>>()
    );
    assert_eq!(
        log.actuator_motors,
        (0..n).map(actuator_motors).collect::<Vec<_>>()
    );
    assert_eq!(
        log.actuator_outputs,
        (0..n).map(actuator_outputs).collect::<Vec<_>>()
    );
    assert_eq!(log.setpoint_layout, Some(SetpointLayout::MessageVersion1));
    assert!(log.attitude_setpoint.iter().all(|s| s.roll_body.is_none()));
    assert_eq!(log.skipped, 0);
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);

    assert_eq!(log.json.len(), n as usize);
    for (i, (topic, time_us, value)) in log.json.iter().enumerate() {
        assert_eq!(topic, GROUND_TRUTH_TOPIC);
        assert_eq!(*time_us, attitude(i as u64).timestamp);
        assert_eq!(value["index"], json!(i));
    }

    let topics: Vec<(&str, &str, u64, bool)> = log
        .topics
        .iter()
        .map(|t| {
            (
                t.topic.as_str(),
                t.schema_name.as_str(),
                t.message_count,
                t.used,
            )
        })
        .collect();
    assert_eq!(
        topics,
        [
            (
                "/fmu/out/actuator_motors",
                "px4_msgs/msg/ActuatorMotors",
                n,
                true
            ),
            (
                "/fmu/out/actuator_outputs",
                "px4_msgs/msg/ActuatorOutputs",
                n,
                true
            ),
            (
                "/fmu/out/vehicle_angular_velocity",
                "px4_msgs/msg/VehicleAngularVelocity",
                n,
                true
            ),
            (
                "/fmu/out/vehicle_attitude",
                "px4_msgs/msg/VehicleAttitude",
                n,
                true
            ),
            (
                "/fmu/out/vehicle_attitude_setpoint_v1",
                "px4_msgs/msg/VehicleAttitudeSetpoint",
                n,
                true
            ),
            (
                "/fmu/out/vehicle_rates_setpoint",
                "px4_msgs/msg/VehicleRatesSetpoint",
                n,
                true
            ),
            (GROUND_TRUTH_TOPIC, GROUND_TRUTH_SCHEMA_NAME, n, true),
        ]
    );
}

#[test]
fn round_trip_zstd_chunks() {
    let bytes = write_flight(options(Compression::Zstd, Some(4096)));
    assert_flight_read_back(&read_mcap(&bytes).unwrap());
}

#[test]
fn round_trip_lz4_chunks() {
    let bytes = write_flight(options(Compression::Lz4, Some(4096)));
    assert_flight_read_back(&read_mcap(&bytes).unwrap());
}

#[test]
fn round_trip_uncompressed_chunks_and_unchunked() {
    let chunked = write_flight(options(Compression::None, Some(4096)));
    assert_flight_read_back(&read_mcap(&chunked).unwrap());
    let unchunked = write_flight(options(Compression::Zstd, None));
    assert_flight_read_back(&read_mcap(&unchunked).unwrap());
    let chunk_count = |bytes: &[u8]| {
        mcap::Summary::read(bytes)
            .unwrap()
            .unwrap()
            .chunk_indexes
            .len()
    };
    assert!(chunk_count(&chunked) > 1);
    assert_eq!(chunk_count(&unchunked), 0);
    assert_ne!(chunked, unchunked);
}

#[test]
fn compression_changes_the_bytes_but_not_the_content() {
    let zstd = write_flight(options(Compression::Zstd, Some(4096)));
    let lz4 = write_flight(options(Compression::Lz4, Some(4096)));
    let none = write_flight(options(Compression::None, Some(4096)));
    assert_ne!(zstd, lz4);
    assert!(zstd.len() < none.len() && lz4.len() < none.len());
    assert_eq!(read_mcap(&zstd).unwrap(), read_mcap(&lz4).unwrap());
}

#[test]
fn identical_calls_give_identical_bytes() {
    for compression in [Compression::Zstd, Compression::Lz4, Compression::None] {
        let first = write_flight(options(compression, Some(4096)));
        let second = write_flight(options(compression, Some(4096)));
        assert_eq!(first, second, "{compression:?}");
    }
    // And the check is not vacuous: a single changed value changes the file.
    let mut writer = LogWriter::new(Cursor::new(Vec::new()), WriterOptions::default()).unwrap();
    let mut m = attitude(0);
    writer.attitude(&m).unwrap();
    let a = writer.finish().unwrap().into_inner();
    let mut writer = LogWriter::new(Cursor::new(Vec::new()), WriterOptions::default()).unwrap();
    m.q[3] += 1e-6;
    writer.attitude(&m).unwrap();
    let b = writer.finish().unwrap().into_inner();
    assert_ne!(a, b);
}

#[test]
fn mcap_framing_matches_ros2_conventions() {
    let bytes = write_flight(options(Compression::Zstd, Some(4096)));

    let header = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .find_map(|record| match record.unwrap() {
            mcap::records::Record::Header(h) => Some(h),
            _ => None,
        })
        .unwrap();
    assert_eq!(header.profile, "ros2");
    assert_eq!(header.library, LIBRARY);

    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(!summary.chunk_indexes.is_empty());
    for channel in summary.channels.values() {
        let schema = channel.schema.as_ref().unwrap();
        if channel.topic == GROUND_TRUTH_TOPIC {
            assert_eq!(channel.message_encoding, "json");
            assert_eq!(schema.encoding, "jsonschema");
            assert_eq!(&schema.data[..], GROUND_TRUTH_SCHEMA.as_bytes());
        } else {
            assert_eq!(channel.message_encoding, "cdr");
            assert_eq!(schema.encoding, "ros2msg");
            let message = Px4Message::from_schema_name(&schema.name).unwrap();
            assert_eq!(&schema.data[..], message.schema_text().as_bytes());
        }
    }

    // log_time = publish_time = the message's own timestamp (µs) in ns; sequence counts per channel.
    let mut attitude_seen = 0;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        assert_eq!(message.log_time, message.publish_time);
        if message.channel.topic == "/fmu/out/vehicle_attitude" {
            let i = u64::from(message.sequence);
            assert_eq!(i, attitude_seen);
            assert_eq!(message.log_time, attitude(i).timestamp * 1000);
            attitude_seen += 1;
        }
    }
    assert_eq!(attitude_seen, SAMPLES);
}

#[test]
fn topic_prefix_is_configurable() {
    let mut writer = LogWriter::new(
        Cursor::new(Vec::new()),
        WriterOptions {
            topic_prefix: "/px4_1/fmu/out/".to_owned(),
            ..WriterOptions::default()
        },
    )
    .unwrap();
    assert_eq!(
        writer.topic_for(Px4Message::AttitudeSetpoint),
        "/px4_1/fmu/out/vehicle_attitude_setpoint_v1"
    );
    writer.attitude(&attitude(1)).unwrap();
    let log = read_mcap(&writer.finish().unwrap().into_inner()).unwrap();
    assert_eq!(log.topics[0].topic, "/px4_1/fmu/out/vehicle_attitude");
    assert_eq!(log.attitude, [attitude(1)]);
}

#[test]
fn nan_values_survive_bit_exactly() {
    let mut m = actuator_motors(0);
    m.control[11] = f32::NAN;
    let mut writer = LogWriter::new(Cursor::new(Vec::new()), WriterOptions::default()).unwrap();
    writer.actuator_motors(&m).unwrap();
    let log = read_mcap(&writer.finish().unwrap().into_inner()).unwrap();
    let read = log.actuator_motors[0];
    assert_eq!(read.control.map(f32::to_bits), m.control.map(f32::to_bits));
}

#[test]
fn writer_errors_name_the_topic() {
    let mut writer = LogWriter::new(Cursor::new(Vec::new()), WriterOptions::default()).unwrap();
    let mut m = attitude(0);
    m.timestamp = u64::MAX / 10;
    match writer.attitude(&m) {
        Err(LogError::TimestampOverflow { topic, .. }) => {
            assert_eq!(topic, "/fmu/out/vehicle_attitude")
        }
        other => panic!("expected overflow, got {other:?}"),
    }
    writer
        .json("/truth", "A", "{}", 1, &json!({"a": 1}))
        .unwrap();
    match writer.json("/truth", "B", "{}", 2, &json!({"a": 2})) {
        Err(LogError::JsonSchemaConflict {
            topic,
            registered,
            requested,
        }) => {
            assert_eq!(
                (topic.as_str(), registered.as_str(), requested.as_str()),
                ("/truth", "A", "B")
            )
        }
        other => panic!("expected schema conflict, got {other:?}"),
    }
    // The writer stays usable after a rejected call.
    writer
        .json("/truth", "A", "{}", 3, &json!({"a": 3}))
        .unwrap();
    let log = read_mcap(&writer.finish().unwrap().into_inner()).unwrap();
    assert_eq!(log.json.iter().map(|j| j.1).collect::<Vec<_>>(), [1, 3]);
}
