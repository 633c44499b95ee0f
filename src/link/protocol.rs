//! The few MAVLink messages rotorfdi sends, built in one place, and what they mean.

use mavlink::MessageData;
use mavlink::dialects::common::{
    ATTITUDE_DATA, ATTITUDE_QUATERNION_DATA, ATTITUDE_TARGET_DATA, COMMAND_ACK_DATA,
    COMMAND_LONG_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavResult,
    MavSeverity, MavState, MavType, NAMED_VALUE_FLOAT_DATA, NAMED_VALUE_INT_DATA,
    PARAM_REQUEST_READ_DATA, SERVO_OUTPUT_RAW_DATA, STATUSTEXT_DATA,
};

use crate::detector::SeverityEstimate;

/// `ATTITUDE` message id.
pub const ATTITUDE_ID: u32 = ATTITUDE_DATA::ID;
/// `ATTITUDE_QUATERNION` message id.
pub const ATTITUDE_QUATERNION_ID: u32 = ATTITUDE_QUATERNION_DATA::ID;
/// `ATTITUDE_TARGET` message id.
pub const ATTITUDE_TARGET_ID: u32 = ATTITUDE_TARGET_DATA::ID;
/// `ACTUATOR_OUTPUT_STATUS` message id.
pub const ACTUATOR_OUTPUT_STATUS_ID: u32 =
    mavlink::dialects::common::ACTUATOR_OUTPUT_STATUS_DATA::ID;
/// `SERVO_OUTPUT_RAW` message id.
pub const SERVO_OUTPUT_RAW_ID: u32 = SERVO_OUTPUT_RAW_DATA::ID;
/// Name of the `NAMED_VALUE_INT` carrying the fault mask.
pub const FDI_MASK_NAME: &str = "FDI_MASK";
/// `MAVLINK_VERSION` as sent in heartbeats.
const MAVLINK_PROTOCOL_VERSION: u8 = 3;

/// A heartbeat with the given identity.
pub fn heartbeat(mavtype: MavType, autopilot: MavAutopilot, state: MavState) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype,
        autopilot,
        base_mode: MavModeFlag::empty(),
        system_status: state,
        mavlink_version: MAVLINK_PROTOCOL_VERSION,
    })
}

/// The daemon's heartbeat: an onboard controller, not an autopilot.
pub fn heartbeat_onboard() -> MavMessage {
    heartbeat(
        MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        MavAutopilot::MAV_AUTOPILOT_INVALID,
        MavState::MAV_STATE_ACTIVE,
    )
}

/// `MAV_CMD_SET_MESSAGE_INTERVAL` for `message_id` every `interval_us` microseconds.
pub fn set_message_interval(
    target_system: u8,
    target_component: u8,
    message_id: u32,
    interval_us: f32,
) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: message_id as f32,
        param2: interval_us,
        param3: 0.0,
        param4: 0.0,
        param5: 0.0,
        param6: 0.0,
        param7: 0.0,
        command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        target_system,
        target_component,
        confirmation: 0,
    })
}

/// `SERVO_OUTPUT_RAW` of one `port`: up to sixteen PWM values (µs), 9–16 in the MAVLink 2
/// extension; outputs not given are 0 (unused).
pub fn servo_output_raw(time_usec: u32, port: u8, pwm: &[u16]) -> MavMessage {
    let at = |i: usize| pwm.get(i).copied().unwrap_or(0);
    MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
        time_usec,
        port,
        servo1_raw: at(0),
        servo2_raw: at(1),
        servo3_raw: at(2),
        servo4_raw: at(3),
        servo5_raw: at(4),
        servo6_raw: at(5),
        servo7_raw: at(6),
        servo8_raw: at(7),
        servo9_raw: at(8),
        servo10_raw: at(9),
        servo11_raw: at(10),
        servo12_raw: at(11),
        servo13_raw: at(12),
        servo14_raw: at(13),
        servo15_raw: at(14),
        servo16_raw: at(15),
    })
}

/// `COMMAND_ACK` to the system and component that sent the command (the MAVLink 2
/// extension fields; a MAVLink 1 receiver ignores them).
pub fn command_ack(command: MavCmd, result: MavResult, requester: (u8, u8)) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command,
        result,
        target_system: requester.0,
        target_component: requester.1,
        ..COMMAND_ACK_DATA::DEFAULT
    })
}

/// The critical STATUSTEXT a ground station shows (and speaks) on a decision.
pub fn statustext_fault(motor: usize, region: usize) -> MavMessage {
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity: MavSeverity::MAV_SEVERITY_CRITICAL,
        text: fault_text(motor, region).as_str().into(),
        // One message, not a chunk of a longer text.
        ..STATUSTEXT_DATA::DEFAULT
    })
}

/// The STATUSTEXT that qualifies a decision half a second later (sooner on a vehicle that
/// drops the motor): `FDI: motor 5 degraded,
/// 40 % left` (warning) or `FDI: motor 5 stopped, 0 % left` (critical).
pub fn statustext_severity(estimate: &SeverityEstimate) -> MavMessage {
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity: if estimate.is_degraded() {
            MavSeverity::MAV_SEVERITY_WARNING
        } else {
            MavSeverity::MAV_SEVERITY_CRITICAL
        },
        text: format!("FDI: {}", estimate.describe()).as_str().into(),
        ..STATUSTEXT_DATA::DEFAULT
    })
}

/// Prefix of the `NAMED_VALUE_FLOAT` that carries a flagged motor's remaining effectiveness:
/// `FDI_LEFT5` = 0.4 says motor 5 makes 40 % of its thrust (10 characters for motor 16).
pub const FDI_LEFT_PREFIX: &str = "FDI_LEFT";

/// `NAMED_VALUE_FLOAT "FDI_LEFTn"`: the estimated remaining effectiveness of flagged motor n
/// (0 stopped, 1 healthy), sent with every `FDI_MASK` once estimated.
pub fn fdi_left(time_boot_ms: u32, motor: usize, remaining: f32) -> MavMessage {
    MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
        time_boot_ms,
        value: remaining,
        name: format!("{FDI_LEFT_PREFIX}{motor}").as_str().into(),
    })
}

/// `(motor, remaining)` of an `FDI_LEFTn` message, if `message` is one.
pub fn fdi_left_of(message: &MavMessage) -> Option<(usize, f32)> {
    match message {
        MavMessage::NAMED_VALUE_FLOAT(value) => {
            let name = value.name.to_str().ok()?;
            let motor = name.strip_prefix(FDI_LEFT_PREFIX)?.parse().ok()?;
            Some((motor, value.value))
        }
        _ => None,
    }
}

/// The operator's reset of the detector: `COMMAND_LONG` (or `COMMAND_INT`) `MAV_CMD_USER_1`
/// (31010) with `param1 = 1`, addressed to the daemon's system and component. It clears every
/// flag and releases the latch (a repaired or re-seated rotor, or a false flag the operator
/// has ruled out); answered `MAV_RESULT_ACCEPTED`.
pub const FDI_RESET_COMMAND: MavCmd = MavCmd::MAV_CMD_USER_1;

/// Whether `message` is the operator's reset ([`FDI_RESET_COMMAND`] with `param1 = 1`).
pub fn is_fdi_reset(message: &MavMessage) -> bool {
    match message {
        MavMessage::COMMAND_LONG(c) => c.command == FDI_RESET_COMMAND && c.param1 == 1.0,
        MavMessage::COMMAND_INT(c) => c.command == FDI_RESET_COMMAND && c.param1 == 1.0,
        _ => false,
    }
}

/// `PARAM_REQUEST_READ` of `name` (by name: index −1).
pub fn param_request_read(target: (u8, u8), name: &str) -> MavMessage {
    MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: target.0,
        target_component: target.1,
        param_id: name.into(),
    })
}

/// The one `STATUSTEXT` (warning) saying the detector is off because the vehicle is not the
/// weights' airframe: `FDI off: vehicle is not hexadecarotor`, cut to the field's 50 bytes.
pub fn statustext_airframe_mismatch(airframe: &str) -> MavMessage {
    let mut text = format!("FDI off: vehicle is not {airframe}");
    let mut end = text.len().min(STATUSTEXT_LEN);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    text.truncate(end);
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity: MavSeverity::MAV_SEVERITY_WARNING,
        text: text.as_str().into(),
        ..STATUSTEXT_DATA::DEFAULT
    })
}

/// Bytes in a `STATUSTEXT` text field.
const STATUSTEXT_LEN: usize = 50;

/// `FDI: motor 8 failed (region 4)`.
pub fn fault_text(motor: usize, region: usize) -> String {
    format!("FDI: motor {motor} failed (region {region})")
}

/// `NAMED_VALUE_INT "FDI_MASK"`: bit i-1 set for every failed motor i. The 32 bits of the
/// field are the mask's low 32 bits, reinterpreted as `i32` (motor 32 is the sign bit).
pub fn fdi_mask(time_boot_ms: u32, mask: u64) -> MavMessage {
    // Airframes with more rotors than bits are refused when the daemon is built, so the
    // truncation below never loses a flag.
    let bits = (mask & u64::from(u32::MAX)) as u32;
    MavMessage::NAMED_VALUE_INT(NAMED_VALUE_INT_DATA {
        time_boot_ms,
        value: i32::from_ne_bytes(bits.to_ne_bytes()),
        name: FDI_MASK_NAME.into(),
    })
}

/// The mask in an `FDI_MASK` message, if `message` is one.
pub fn fdi_mask_of(message: &MavMessage) -> Option<u32> {
    match message {
        MavMessage::NAMED_VALUE_INT(value) if value.name.to_str().ok() == Some(FDI_MASK_NAME) => {
            Some(u32::from_ne_bytes(value.value.to_ne_bytes()))
        }
        _ => None,
    }
}

/// `(target_system, target_component)` of a command message.
pub fn command_target(message: &MavMessage) -> Option<(u8, u8)> {
    match message {
        MavMessage::COMMAND_LONG(c) => Some((c.target_system, c.target_component)),
        MavMessage::COMMAND_INT(c) => Some((c.target_system, c.target_component)),
        _ => None,
    }
}

/// The command of a command message.
pub fn command_of(message: &MavMessage) -> Option<MavCmd> {
    match message {
        MavMessage::COMMAND_LONG(c) => Some(c.command),
        MavMessage::COMMAND_INT(c) => Some(c.command),
        _ => None,
    }
}
