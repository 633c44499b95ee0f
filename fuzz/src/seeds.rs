//! The generated part of the committed corpus: small files written by our own code, so each
//! format's features are covered even where no real file may be committed.
//!
//! `cargo run -p rotorfdi-fuzz -- --write-seeds` rewrites them; the output is deterministic
//! (fixed seeds, no clocks), so regenerating changes nothing unless a writer changed.

use std::io::Cursor;

use mavlink::dialects::common::{
    ATTITUDE_DATA, ATTITUDE_QUATERNION_DATA, ATTITUDE_TARGET_DATA, AttitudeTargetTypemask,
    HEARTBEAT_DATA, MavAutopilot, MavMessage, MavModeFlag, MavState, MavType,
    NAV_CONTROLLER_OUTPUT_DATA,
};
use mavlink::{MAVLinkV1MessageRaw, MAVLinkV2MessageRaw, MavHeader};
use rotorfdi_flightlog::{
    ActuatorMotors, ActuatorOutputs, Compression, LogWriter, Px4Message, VehicleAngularVelocity,
    VehicleAttitude, VehicleAttitudeSetpoint, VehicleAttitudeSetpointUnversioned,
    VehicleAttitudeSetpointV0, VehicleRatesSetpoint, WriterOptions, codec,
};
use rotorfdi_lstm::{FORMAT_VERSION, ModelMeta, ModelRole, ModelWeights};
use rotorfdi_sim::{Airframe, Fault, Range, Scenario, SimOptions, Simulation};

use crate::corpus::Seed;
use crate::targets::Target;

/// Why a seed could not be generated.
#[derive(Debug, thiserror::Error)]
#[error("generating seed {name}: {reason}")]
pub struct SeedError {
    /// The seed file name.
    pub name: String,
    /// What failed.
    pub reason: String,
}

fn failed(name: &str) -> impl Fn(&dyn std::fmt::Display) -> SeedError + '_ {
    move |e| SeedError {
        name: name.into(),
        reason: e.to_string(),
    }
}

/// The generated seeds of `target`.
pub fn generated(target: Target) -> Result<Vec<Seed>, SeedError> {
    match target {
        Target::Tlog => Ok(tlog_seeds()),
        Target::Mcap => mcap_seeds(),
        Target::Px4Msgs => px4_msgs_seeds(),
        Target::Ulog => Ok(ulog_seeds()),
        Target::Weights => weights_seeds(),
        Target::Airframe => toml_files("sim/airframes"),
        Target::Scenario => toml_files("sim/scenarios"),
    }
}

fn repo_root() -> std::path::PathBuf {
    crate::corpus::crate_dir().join("..")
}

fn toml_files(folder: &str) -> Result<Vec<Seed>, SeedError> {
    let dir = repo_root().join(folder);
    crate::corpus::load_dir(&dir).map_err(|e| failed(folder)(&e))
}

// ---- MCAP --------------------------------------------------------------------------------

/// A 2 s simulated hover with motor 3 stopping at 1 s, written by the simulator (zstd), and
/// hand-written logs in the other layouts: uncompressed chunks, lz4, no chunks at all.
fn mcap_seeds() -> Result<Vec<Seed>, SeedError> {
    let name = "sim-hover-2s.mcap";
    let read =
        |path: &str| std::fs::read_to_string(repo_root().join(path)).map_err(|e| failed(name)(&e));
    let airframe =
        Airframe::from_toml(&read("sim/airframes/quadx.toml")?).map_err(|e| failed(name)(&e))?;
    let mut scenario = Scenario::from_toml(&read("sim/scenarios/hover_low.toml")?)
        .map_err(|e| failed(name)(&e))?;
    scenario.duration_s = Range::Fixed(2.0);
    let flight = Simulation::new(
        &airframe,
        &scenario,
        vec![Fault::stop(3, 1.0)],
        7,
        SimOptions::default(),
    )
    .map_err(|e| failed(name)(&e))?
    .run();
    let sim = rotorfdi_sim::log::write_mcap(&flight, Cursor::new(Vec::new()))
        .map_err(|e| failed(name)(&e))?
        .into_inner();
    let mut seeds = vec![(name.to_string(), sim)];
    for (file, compression, chunk_size) in [
        (
            "small-uncompressed-chunks.mcap",
            Compression::None,
            Some(256),
        ),
        ("small-lz4.mcap", Compression::Lz4, Some(512)),
        ("small-unchunked.mcap", Compression::None, None),
    ] {
        let options = WriterOptions {
            compression,
            chunk_size,
            ..WriterOptions::default()
        };
        seeds.push((
            file.to_string(),
            small_mcap(options).map_err(|e| failed(file)(&e))?,
        ));
    }
    Ok(seeds)
}

fn small_mcap(options: WriterOptions) -> Result<Vec<u8>, rotorfdi_flightlog::LogError> {
    let mut writer = LogWriter::new(Cursor::new(Vec::new()), options)?;
    for i in 0..4_u64 {
        let timestamp = 1_000_000 + i * 20_000;
        let yaw = 0.01 * i as f32;
        writer.attitude(&VehicleAttitude {
            timestamp,
            timestamp_sample: timestamp,
            q: [(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()],
            ..VehicleAttitude::default()
        })?;
        writer.attitude_setpoint(&VehicleAttitudeSetpoint {
            timestamp: timestamp + 5,
            q_d: [1.0, 0.0, 0.0, 0.0],
            thrust_body: [0.0, 0.0, -0.5],
            ..VehicleAttitudeSetpoint::default()
        })?;
        writer.angular_velocity(&VehicleAngularVelocity {
            timestamp,
            ..VehicleAngularVelocity::default()
        })?;
        writer.rates_setpoint(&VehicleRatesSetpoint {
            timestamp,
            ..VehicleRatesSetpoint::default()
        })?;
        writer.actuator_motors(&ActuatorMotors {
            timestamp,
            ..ActuatorMotors::default()
        })?;
        writer.actuator_outputs(&ActuatorOutputs {
            timestamp,
            noutputs: 4,
            ..ActuatorOutputs::default()
        })?;
    }
    writer.json(
        "/rotorfdi/fault_events",
        "rotorfdi/FaultEvent",
        r#"{"type":"object"}"#,
        1_040_000,
        &serde_json::json!({"motor": 3, "time_s": 1.04, "kind": "stop"}),
    )?;
    Ok(writer.finish()?.into_inner())
}

// ---- px4_msgs CDR and ros2msg schemas ----------------------------------------------------

/// Selector byte (see `Target::Px4Msgs`) followed by a valid CDR payload or schema text.
fn px4_msgs_seeds() -> Result<Vec<Seed>, SeedError> {
    fn encoded<T: serde::Serialize>(
        selector: u8,
        name: &str,
        value: &T,
    ) -> Result<Seed, SeedError> {
        let mut bytes = vec![selector];
        bytes.extend(codec::encode(value).map_err(|e| failed(name)(&e))?);
        Ok((name.to_string(), bytes))
    }
    let q = [0.5_f32, 0.5, 0.5, 0.5];
    let mut seeds = vec![
        encoded(
            0,
            "attitude.cdr",
            &VehicleAttitude {
                timestamp: 7,
                q,
                ..VehicleAttitude::default()
            },
        )?,
        encoded(
            1,
            "setpoint-v1.cdr",
            &VehicleAttitudeSetpoint {
                q_d: q,
                ..VehicleAttitudeSetpoint::default()
            },
        )?,
        encoded(2, "setpoint-v0.cdr", &VehicleAttitudeSetpointV0::default())?,
        encoded(
            3,
            "setpoint-unversioned.cdr",
            &VehicleAttitudeSetpointUnversioned::default(),
        )?,
        encoded(
            4,
            "angular-velocity.cdr",
            &VehicleAngularVelocity::default(),
        )?,
        encoded(5, "rates-setpoint.cdr", &VehicleRatesSetpoint::default())?,
        encoded(6, "actuator-motors.cdr", &ActuatorMotors::default())?,
        encoded(
            7,
            "actuator-outputs.cdr",
            &ActuatorOutputs {
                noutputs: 16,
                ..ActuatorOutputs::default()
            },
        )?,
    ];
    for message in Px4Message::ALL {
        let mut bytes = vec![8];
        bytes.extend_from_slice(message.schema_text().as_bytes());
        seeds.push((format!("schema-{}.msg", message.type_name()), bytes));
    }
    Ok(seeds)
}

// ---- tlog ---------------------------------------------------------------------------------

/// 2024-01-01 in UNIX µs: a plausible ground-station clock.
const T0_US: u64 = 1_704_067_200_000_000;

fn frame(v2: bool, system: u8, component: u8, message: &MavMessage) -> Vec<u8> {
    let header = MavHeader {
        system_id: system.into(),
        component_id: component,
        sequence: 0,
    };
    if v2 {
        let mut raw = MAVLinkV2MessageRaw::new();
        raw.serialize_message(header, message);
        raw.raw_bytes().to_vec()
    } else {
        let mut raw = MAVLinkV1MessageRaw::new();
        raw.serialize_message(header, message);
        raw.raw_bytes().to_vec()
    }
}

fn heartbeat(autopilot: MavAutopilot, mavtype: MavType) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype,
        autopilot,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// A PX4-like flight (MAVLink 2: ATTITUDE_QUATERNION + ATTITUDE_TARGET) and an ArduPilot-like
/// one (MAVLink 1: ATTITUDE + NAV_CONTROLLER_OUTPUT), both with a ground station's heartbeat.
fn tlog_seeds() -> Vec<Seed> {
    let mut px4 = Vec::new();
    let mut ardupilot = Vec::new();
    let record = |out: &mut Vec<u8>, time_us: u64, v2: bool, system: u8, m: &MavMessage| {
        out.extend_from_slice(&time_us.to_be_bytes());
        out.extend(frame(v2, system, 1, m));
    };
    let gcs = heartbeat(MavAutopilot::MAV_AUTOPILOT_INVALID, MavType::MAV_TYPE_GCS);
    record(&mut px4, T0_US, true, 255, &gcs);
    record(&mut ardupilot, T0_US, false, 255, &gcs);
    record(
        &mut px4,
        T0_US + 100,
        true,
        1,
        &heartbeat(MavAutopilot::MAV_AUTOPILOT_PX4, MavType::MAV_TYPE_QUADROTOR),
    );
    record(
        &mut ardupilot,
        T0_US + 100,
        false,
        1,
        &heartbeat(
            MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            MavType::MAV_TYPE_QUADROTOR,
        ),
    );
    for i in 0..6_u32 {
        let boot_ms = 500_000 + 20 * i;
        let t = T0_US + u64::from(i) * 20_000 + 30_000;
        let yaw = 0.01 * i as f32;
        let q = [(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()];
        record(
            &mut px4,
            t,
            true,
            1,
            &MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
                time_boot_ms: boot_ms,
                q1: q[0],
                q2: q[1],
                q3: q[2],
                q4: q[3],
                ..Default::default()
            }),
        );
        record(
            &mut px4,
            t + 300,
            true,
            1,
            &MavMessage::ATTITUDE_TARGET(ATTITUDE_TARGET_DATA {
                time_boot_ms: boot_ms + 1,
                q,
                thrust: 0.5,
                type_mask: AttitudeTargetTypemask::empty(),
                ..Default::default()
            }),
        );
        record(
            &mut ardupilot,
            t,
            false,
            1,
            &MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: boot_ms,
                roll: 0.01 * i as f32,
                pitch: -0.02,
                yaw,
                ..Default::default()
            }),
        );
        record(
            &mut ardupilot,
            t + 500,
            false,
            1,
            &MavMessage::NAV_CONTROLLER_OUTPUT(NAV_CONTROLLER_OUTPUT_DATA {
                nav_roll: 0.5 * i as f32,
                nav_pitch: -1.0,
                ..Default::default()
            }),
        );
    }
    vec![
        ("px4-mavlink2.tlog".to_string(), px4),
        ("ardupilot-mavlink1.tlog".to_string(), ardupilot),
    ]
}

// ---- ULog ---------------------------------------------------------------------------------

const ATTITUDE_FORMAT: &str = "vehicle_attitude:uint64_t timestamp;uint64_t timestamp_sample;\
float[4] q;float[4] delta_q_reset;uint8_t quat_reset_counter;uint8_t[7] _padding0;";
const ANGULAR_VELOCITY_FORMAT: &str = "vehicle_angular_velocity:uint64_t timestamp;\
uint64_t timestamp_sample;float[3] xyz;float[3] xyz_derivative;";
const SETPOINT_FORMAT: &str = "vehicle_attitude_setpoint:uint64_t timestamp;\
float yaw_sp_move_rate;float[4] q_d;float[3] thrust_body;bool reset_integral;\
bool fw_control_yaw_wheel;uint8_t[2] _padding0;";
const OLD_ATTITUDE_FORMAT: &str = "vehicle_attitude:uint64_t timestamp;float rollspeed;\
float pitchspeed;float yawspeed;float[4] q;uint8_t[4] _padding0;";
const OLD_SETPOINT_FORMAT: &str = "vehicle_attitude_setpoint:uint64_t timestamp;\
float roll_body;float pitch_body;float yaw_body;float yaw_sp_move_rate;float[4] q_d;\
float thrust;bool q_d_valid;uint8_t[3] _padding0;";
const RFLY_FORMAT: &str = "rfly_ctrl_lxl:uint64_t timestamp;uint32_t index;uint32_t id;\
uint32_t mode;float[16] controls;uint8_t[4] _padding0;";
/// A nested format, to reach the flattening of sub-structures.
const NESTED_FORMAT: &str = "wrapper:uint64_t timestamp;vehicle_attitude[2] inner;";
/// Offset of the incompat flag byte and of the first appended offset in a flag-bits message.
const INCOMPAT_AT: usize = 16 + 3 + 8;
const APPENDED_OFFSETS_AT: usize = 16 + 3 + 16;
const FLAG_BITS_LEN: usize = 40;

struct Ulog(Vec<u8>);

impl Ulog {
    fn new(flag_bits: bool) -> Self {
        let mut bytes = b"ULog\x01\x12\x35\x01".to_vec();
        bytes.extend_from_slice(&1_000_000_u64.to_le_bytes());
        let mut log = Self(bytes);
        if flag_bits {
            log.message(b'B', &[0; FLAG_BITS_LEN]);
        }
        log
    }

    fn message(&mut self, kind: u8, body: &[u8]) -> &mut Self {
        let len = u16::try_from(body.len()).unwrap_or(u16::MAX);
        self.0.extend_from_slice(&len.to_le_bytes());
        self.0.push(kind);
        self.0.extend_from_slice(&body[..usize::from(len)]);
        self
    }

    fn format(&mut self, text: &str) -> &mut Self {
        self.message(b'F', text.as_bytes())
    }

    fn subscribe(&mut self, multi_id: u8, msg_id: u16, name: &str) -> &mut Self {
        let mut body = vec![multi_id];
        body.extend_from_slice(&msg_id.to_le_bytes());
        body.extend_from_slice(name.as_bytes());
        self.message(b'A', &body)
    }

    fn data(&mut self, msg_id: u16, fields: &[&[u8]]) -> &mut Self {
        let mut body = msg_id.to_le_bytes().to_vec();
        for field in fields {
            body.extend_from_slice(field);
        }
        self.message(b'D', &body)
    }

    /// An `I` (info) or `P` (parameter) message: key length, `type name`, value.
    fn key_value(&mut self, kind: u8, key: &str, value: &[u8]) -> &mut Self {
        let mut body = vec![u8::try_from(key.len()).unwrap_or(u8::MAX)];
        body.extend_from_slice(key.as_bytes());
        body.extend_from_slice(value);
        self.message(kind, &body)
    }
}

fn f32s(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// A modern log (with info, parameter, tagged string, dropout, sync and a nested format), an
/// old-layout log with an RflyMAD fault marker and appended data, and a header-only log.
fn ulog_seeds() -> Vec<Seed> {
    let mut modern = Ulog::new(true);
    modern
        .key_value(b'I', "char[5] sys_name", b"PX4\0\0")
        .key_value(b'P', "int32_t SYS_AUTOSTART", &4001_i32.to_le_bytes())
        .format(ATTITUDE_FORMAT)
        .format(ANGULAR_VELOCITY_FORMAT)
        .format(SETPOINT_FORMAT)
        .format(NESTED_FORMAT)
        .subscribe(0, 0, "vehicle_attitude")
        .subscribe(1, 1, "vehicle_attitude")
        .subscribe(0, 2, "vehicle_angular_velocity")
        .subscribe(0, 3, "vehicle_attitude_setpoint")
        .subscribe(0, 4, "wrapper");
    for i in 0..5_u64 {
        let t = 2_000_000 + i * 20_000;
        let ts = t.to_le_bytes();
        let q = f32s(&[1.0, 0.0, 0.0, 0.01 * i as f32]);
        modern
            .data(0, &[&ts, &ts, &q, &f32s(&[0.0; 4]), &[0]])
            .data(1, &[&ts, &ts, &q, &f32s(&[0.0; 4]), &[0]])
            .data(2, &[&ts, &ts, &f32s(&[0.1, 0.2, 0.3]), &f32s(&[0.0; 3])])
            .data(
                3,
                &[&ts, &f32s(&[0.0]), &q, &f32s(&[0.0, 0.0, -0.5]), &[0, 0]],
            );
    }
    let mut tagged = vec![b'6'];
    tagged.extend_from_slice(&1_u16.to_le_bytes());
    tagged.extend_from_slice(&2_000_000_u64.to_le_bytes());
    tagged.extend_from_slice(b"halfway");
    modern.message(b'C', &tagged);
    let mut dropout = Vec::new();
    dropout.extend_from_slice(&120_u16.to_le_bytes());
    modern
        .message(b'O', &dropout)
        .message(b'S', &[0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12]);

    let mut old = Ulog::new(true);
    old.format(OLD_ATTITUDE_FORMAT)
        .format(OLD_SETPOINT_FORMAT)
        .format(RFLY_FORMAT)
        .subscribe(0, 0, "vehicle_attitude")
        .subscribe(0, 1, "vehicle_attitude_setpoint")
        .subscribe(0, 2, "rfly_ctrl_lxl");
    for i in 0..4_u64 {
        let ts = (2_000_000 + i * 50_000).to_le_bytes();
        old.data(0, &[&ts, &f32s(&[0.1, 0.2, 0.3, 1.0, 0.0, 0.0, 0.0])])
            .data(
                1,
                &[
                    &ts,
                    &f32s(&[0.0, 0.0, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0, 0.5]),
                    &[1],
                ],
            );
        let mode = u32::from(i >= 2).to_le_bytes();
        let mut controls = [1.0_f32; 16];
        controls[0] = 0.3;
        old.data(
            2,
            &[
                &ts,
                &1_000_000_000_u32.to_le_bytes(),
                &0_u32.to_le_bytes(),
                &mode,
                &f32s(&controls),
            ],
        );
    }
    // Everything after this point is an appended section (as after a crash dump).
    let appended_at = old.0.len() as u64;
    old.0[INCOMPAT_AT] = 1;
    old.0[APPENDED_OFFSETS_AT..APPENDED_OFFSETS_AT + 8].copy_from_slice(&appended_at.to_le_bytes());
    let ts = 2_300_000_u64.to_le_bytes();
    old.data(0, &[&ts, &f32s(&[0.1, 0.2, 0.3, 1.0, 0.0, 0.0, 0.0])]);
    let mut string = vec![b'6'];
    string.extend_from_slice(&ts);
    string.extend_from_slice(b"appended");
    old.message(b'L', &string);

    vec![
        ("modern.ulg".to_string(), modern.0),
        ("old-appended-rfly.ulg".to_string(), old.0),
        ("header-only.ulg".to_string(), Ulog::new(false).0),
    ]
}

// ---- weights ------------------------------------------------------------------------------

/// The shipped region model, and a tiny two-layer locator.
fn weights_seeds() -> Result<Vec<Seed>, SeedError> {
    let mut seeds = Vec::new();
    let shipped = repo_root().join("weights/hexadecarotor/region.safetensors");
    if let Ok(bytes) = std::fs::read(&shipped) {
        seeds.push(("shipped-region.safetensors".to_string(), bytes));
    }
    let name = "tiny-locator.safetensors";
    let features: Vec<String> = ["roll", "pitch"].map(String::from).into();
    let meta = ModelMeta {
        format_version: FORMAT_VERSION,
        role: ModelRole::Locator { region: 1 },
        airframe: "quadx".into(),
        rotor_count: 4,
        mean: vec![0.0; features.len()],
        std: vec![1.0; features.len()],
        features,
        window: 5,
        rate_hz: 50.0,
        labels: vec!["motor 1".into(), "motor 2".into()],
        class_targets: vec![Some(1), Some(2)],
        provenance: serde_json::Value::Null,
    };
    let weights = ModelWeights::random(2, &[3, 2], 2, 11);
    let bytes = rotorfdi_lstm::to_bytes(&meta, &weights).map_err(|e| failed(name)(&e))?;
    seeds.push((name.to_string(), bytes));
    Ok(seeds)
}
