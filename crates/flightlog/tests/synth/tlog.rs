//! A tlog writer for tests: MAVLink frames serialised by the `mavlink` crate, each behind its
//! big-endian UNIX-µs record timestamp.

use mavlink::dialects::common::{
    ATTITUDE_DATA, ATTITUDE_QUATERNION_DATA, ATTITUDE_TARGET_DATA, AttitudeTargetTypemask,
    HEARTBEAT_DATA, MavAutopilot, MavMessage, MavModeFlag, MavState, MavType,
    NAV_CONTROLLER_OUTPUT_DATA,
};
use mavlink::{MAVLinkV1MessageRaw, MAVLinkV2MessageRaw, MavHeader};

/// 2024-01-01 in UNIX µs: a plausible ground-station clock.
pub const T0_US: u64 = 1_704_067_200_000_000;

#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Version {
    V1,
    V2,
}

pub fn frame(version: Version, system: u8, component: u8, message: &MavMessage) -> Vec<u8> {
    let header = MavHeader {
        system_id: u32::from(system),
        component_id: component,
        sequence: 0,
    };
    match version {
        Version::V1 => {
            let mut raw = MAVLinkV1MessageRaw::new();
            raw.serialize_message(header, message);
            raw.raw_bytes().to_vec()
        }
        Version::V2 => {
            let mut raw = MAVLinkV2MessageRaw::new();
            raw.serialize_message(header, message);
            raw.raw_bytes().to_vec()
        }
    }
}

#[derive(Default)]
pub struct TlogBuilder {
    pub bytes: Vec<u8>,
}

impl TlogBuilder {
    pub fn record_raw(&mut self, time_us: u64, frame: &[u8]) -> &mut Self {
        self.bytes.extend_from_slice(&time_us.to_be_bytes());
        self.bytes.extend_from_slice(frame);
        self
    }

    pub fn record(
        &mut self,
        time_us: u64,
        version: Version,
        system: u8,
        component: u8,
        message: &MavMessage,
    ) -> &mut Self {
        let f = frame(version, system, component, message);
        self.record_raw(time_us, &f)
    }
}

pub fn heartbeat(autopilot: MavAutopilot, mavtype: MavType) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype,
        autopilot,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

pub fn gcs_heartbeat() -> MavMessage {
    heartbeat(MavAutopilot::MAV_AUTOPILOT_INVALID, MavType::MAV_TYPE_GCS)
}

pub fn vehicle_heartbeat() -> MavMessage {
    heartbeat(
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        MavType::MAV_TYPE_QUADROTOR,
    )
}

pub fn attitude(time_boot_ms: u32, roll: f32, pitch: f32, yaw: f32) -> MavMessage {
    MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms,
        roll,
        pitch,
        yaw,
        rollspeed: 0.1,
        pitchspeed: -0.1,
        yawspeed: 0.01,
    })
}

pub fn attitude_quaternion(time_boot_ms: u32, q: [f32; 4]) -> MavMessage {
    MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
        time_boot_ms,
        q1: q[0],
        q2: q[1],
        q3: q[2],
        q4: q[3],
        rollspeed: 0.0,
        pitchspeed: 0.0,
        yawspeed: 0.0,
        ..ATTITUDE_QUATERNION_DATA::DEFAULT
    })
}

pub fn attitude_target(time_boot_ms: u32, q: [f32; 4], ignore_attitude: bool) -> MavMessage {
    let type_mask = if ignore_attitude {
        AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
    } else {
        AttitudeTargetTypemask::empty()
    };
    MavMessage::ATTITUDE_TARGET(ATTITUDE_TARGET_DATA {
        time_boot_ms,
        q,
        type_mask,
        ..Default::default()
    })
}

pub fn nav_controller_output(nav_roll_deg: f32, nav_pitch_deg: f32) -> MavMessage {
    MavMessage::NAV_CONTROLLER_OUTPUT(NAV_CONTROLLER_OUTPUT_DATA {
        nav_roll: nav_roll_deg,
        nav_pitch: nav_pitch_deg,
        ..Default::default()
    })
}

/// An ArduPilot-like flight of `n` 10 Hz cycles: GCS heartbeat first (system 255), vehicle
/// heartbeat (system 1), then ATTITUDE and NAV_CONTROLLER_OUTPUT each cycle. The link delay is
/// 30 ms plus 0..7 ms of jitter; the boot clock starts 500 s before the first record.
pub fn ardupilot_flight(n: u32, version: Version) -> Vec<u8> {
    let mut b = TlogBuilder::default();
    b.record(T0_US, version, 255, 190, &gcs_heartbeat());
    b.record(T0_US + 100, version, 1, 1, &vehicle_heartbeat());
    for i in 0..n {
        let boot_ms = 500_000 + 100 * i;
        let record = T0_US + u64::from(100 * i) * 1000 + 30_000 + u64::from(i % 8) * 1000;
        b.record(
            record,
            version,
            1,
            1,
            &attitude(boot_ms, 0.01 * i as f32, -0.02, 1.0),
        );
        b.record(
            record + 500,
            version,
            1,
            1,
            &nav_controller_output(0.5 * i as f32, -1.0),
        );
    }
    b.bytes
}
