//! Real rosbag2 MCAP files (ros2/rosbag2 test resources, see shared/data/real/SOURCES.md).
//! They contain no PX4 topics: they test container handling (zstd chunks, uncompressed,
//! summary-only channels), the topic listing, the schema parser on upstream `ros2msg` text,
//! and the `cdr` crate against bytes produced by a real ROS 2 middleware.

use std::path::PathBuf;

use rotorfdi_flightlog::codec;
use rotorfdi_flightlog::schema::MsgDefinition;
use rotorfdi_flightlog::{Px4Log, read_mcap};
use serde::Deserialize;

fn real_dir() -> Option<PathBuf> {
    let dir =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/real/rosbag2_mcap");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("skipping: real data folder {} is absent", dir.display());
        None
    }
}

fn read_bytes(name: &str) -> Option<Vec<u8>> {
    let path = real_dir()?.join(name);
    Some(std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
}

fn read_real(name: &str) -> Option<Px4Log> {
    let bytes = read_bytes(name)?;
    Some(read_mcap(&bytes).unwrap_or_else(|e| panic!("{name}: {e:?}")))
}

fn assert_no_px4(log: &Px4Log) {
    assert!(log.attitude.is_empty() && log.attitude_setpoint.is_empty());
    assert!(log.angular_velocity.is_empty() && log.rates_setpoint.is_empty());
    assert!(log.actuator_motors.is_empty() && log.actuator_outputs.is_empty());
    assert!(log.json.is_empty());
    assert_eq!(log.setpoint_layout, None);
    assert_eq!(log.skipped, 0);
    assert!(log.topics.iter().all(|t| !t.used));
}

fn topic_summary(log: &Px4Log) -> Vec<(&str, &str, u64)> {
    log.topics
        .iter()
        .map(|t| (t.topic.as_str(), t.schema_name.as_str(), t.message_count))
        .collect()
}

#[test]
fn every_rosbag2_file_reads_with_its_topics_listed() {
    let Some(dir) = real_dir() else { return };
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no .mcap files in {}", dir.display());
    for path in files {
        let bytes = std::fs::read(&path).unwrap();
        let log = read_mcap(&bytes).unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
        assert_no_px4(&log);
        assert!(
            log.warnings.is_empty(),
            "{}: {:?}",
            path.display(),
            log.warnings
        );
        assert!(!log.topics.is_empty(), "{}", path.display());
        assert!(log.topics.iter().map(|t| t.message_count).sum::<u64>() > 0);
    }
}

#[test]
fn talker_lists_its_topics_including_the_one_without_messages() {
    let Some(log) = read_real("talker.mcap") else {
        return;
    };
    assert_no_px4(&log);
    assert_eq!(
        topic_summary(&log),
        [
            ("/parameter_events", "rcl_interfaces/msg/ParameterEvent", 0),
            ("/rosout", "rcl_interfaces/msg/Log", 10),
            ("/topic", "std_msgs/msg/String", 10),
        ]
    );
}

#[test]
fn multiple_files_zstd_chunks_read_completely() {
    let Some(log) = read_real("multiple_files_0.mcap") else {
        return;
    };
    assert_eq!(
        topic_summary(&log),
        [("/chatter", "std_msgs/msg/String", 1324)]
    );
}

#[test]
fn uncompressed_rosbag2_file_reads() {
    let Some(log) = read_real("cdr_test_0.mcap") else {
        return;
    };
    assert_eq!(
        topic_summary(&log),
        [
            ("/array_topic", "test_msgs/msg/Arrays", 4),
            ("/test_topic", "test_msgs/msg/BasicTypes", 3),
        ]
    );
}

#[test]
fn upstream_ros2msg_schemas_parse() {
    for name in [
        "talker.mcap",
        "cdr_test_0.mcap",
        "bag_with_topics_and_service_events.mcap",
    ] {
        let Some(bytes) = read_bytes(name) else {
            return;
        };
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        for schema in summary.schemas.values() {
            assert_eq!(schema.encoding, "ros2msg");
            let text = std::str::from_utf8(&schema.data).unwrap();
            let def = MsgDefinition::parse(text).unwrap_or_else(|e| panic!("{}: {e}", schema.name));
            assert!(!def.fields.is_empty(), "{}", schema.name);
            if schema.name == "test_msgs/msg/BasicTypes" {
                assert_eq!(def.fields.len(), 13);
            }
            if schema.name == "rcl_interfaces/msg/Log" {
                // `byte DEBUG=10`: a constant without spaces around `=`.
                assert_eq!(def.constant("DEBUG"), Some("10"));
                assert!(def.has_field("msg") && !def.has_field("DEBUG"));
            }
        }
    }
}

/// `test_msgs/msg/BasicTypes`, field order as in the file's schema (`byte`/`char` are u8).
#[derive(Debug, Deserialize)]
#[allow(dead_code)]
struct BasicTypes {
    bool_value: bool,
    byte_value: u8,
    char_value: u8,
    float32_value: f32,
    float64_value: f64,
    int8_value: i8,
    uint8_value: u8,
    int16_value: i16,
    uint16_value: u16,
    int32_value: i32,
    uint32_value: u32,
    int64_value: i64,
    uint64_value: u64,
}

#[test]
fn cdr_codec_matches_bytes_from_a_real_ros2_middleware() {
    let Some(bytes) = read_bytes("cdr_test_0.mcap") else {
        return;
    };
    let mut checked = 0;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        if message.channel.topic != "/test_topic" {
            continue;
        }
        // 1+1+1 bytes, pad to 4, f32, f64 at 8, ..., u64 at 40: 48 body bytes. Alignment
        // counted from the buffer start instead would misplace everything from the f64 on.
        assert_eq!(message.data.len(), codec::ENCAPSULATION_HEADER_LEN + 48);
        let decoded: BasicTypes = codec::decode(&message.data).unwrap();
        assert_eq!(decoded.int32_value, 123, "{decoded:?}");
        assert_eq!(decoded.float64_value, 0.0);
        assert_eq!(decoded.uint64_value, 0);
        checked += 1;
    }
    assert_eq!(checked, 3);
}

#[test]
fn cdr_strings_from_the_talker_decode() {
    #[derive(Deserialize)]
    struct StdString {
        data: String,
    }
    let Some(bytes) = read_bytes("talker.mcap") else {
        return;
    };
    let texts: Vec<String> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/topic")
        .map(|m| codec::decode::<StdString>(&m.data).unwrap().data)
        .collect();
    let expected: Vec<String> = (0..10).map(|i| format!("Hello, world! {i}")).collect();
    assert_eq!(texts, expected);
}
