//! PX4 `px4_msgs` message layouts as serde structs, plus their `ros2msg` schema text.
//!
//! Field order is exactly the order of the `.msg` file: CDR has no field names or tags, so the
//! struct order *is* the wire format. Each schema constant is the upstream `.msg` text with the
//! comments removed and constant lines kept (Foxglove and rosbag2 tooling accept both).
//!
//! Sources (looked up, not guessed):
//! - PX4-Autopilot `msg/versioned/*.msg` on `main` (v1.16+ carry `MESSAGE_VERSION`),
//! - `msg/px4_msgs_old/msg/VehicleAttitudeSetpointV0.msg` and the v1.16 docs for the
//!   `MESSAGE_VERSION = 0` attitude setpoint,
//! - the v1.14 / v1.15 message docs for the unversioned attitude setpoint,
//! - `msg/ActuatorOutputs.msg` (unversioned; `noutputs` is `uint32` in every release up to
//!   v1.16 and `uint8` in a later `main` revision).

use serde::{Deserialize, Serialize};

/// `ActuatorMotors.NUM_CONTROLS`: the length of [`ActuatorMotors::control`].
pub const ACTUATOR_MOTORS_NUM_CONTROLS: usize = 12;
/// `ActuatorOutputs.NUM_ACTUATOR_OUTPUTS`: the length of [`ActuatorOutputs::output`].
pub const ACTUATOR_OUTPUTS_NUM_OUTPUTS: usize = 16;

/// `px4_msgs/msg/VehicleAttitude`: estimated attitude, quaternion (w, x, y, z), FRD body to NED.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VehicleAttitude {
    /// Publication time since system start, µs.
    pub timestamp: u64,
    /// Time of the raw sample the estimate is based on, µs.
    pub timestamp_sample: u64,
    /// Attitude quaternion (w, x, y, z), Hamilton convention.
    pub q: [f32; 4],
    /// Change of `q` at the last estimator reset.
    pub delta_q_reset: [f32; 4],
    /// Incremented on every quaternion reset.
    pub quat_reset_counter: u8,
}

/// `ros2msg` schema text for [`VehicleAttitude`].
pub const VEHICLE_ATTITUDE_SCHEMA: &str = "\
uint32 MESSAGE_VERSION = 0

uint64 timestamp
uint64 timestamp_sample
float32[4] q
float32[4] delta_q_reset
uint8 quat_reset_counter
";

/// `px4_msgs/msg/VehicleAttitudeSetpoint`, newest layout (`MESSAGE_VERSION = 1`, PX4 `main`,
/// published as `/fmu/out/vehicle_attitude_setpoint_v1`). This is the layout our writer emits.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VehicleAttitudeSetpoint {
    /// Publication time since system start, µs.
    pub timestamp: u64,
    /// Yaw rate commanded by the user, rad/s.
    pub yaw_sp_move_rate: f32,
    /// Desired attitude quaternion (w, x, y, z).
    pub q_d: [f32; 4],
    /// Normalised thrust in the body FRD frame, [-1, 1]; multicopters use `thrust_body[2] < 0`.
    pub thrust_body: [f32; 3],
}

/// `ros2msg` schema text for [`VehicleAttitudeSetpoint`] (`MESSAGE_VERSION = 1`).
pub const VEHICLE_ATTITUDE_SETPOINT_SCHEMA: &str = "\
uint32 MESSAGE_VERSION = 1

uint64 timestamp
float32 yaw_sp_move_rate
float32[4] q_d
float32[3] thrust_body
";

/// `px4_msgs/msg/VehicleAttitudeSetpoint` as shipped in PX4 v1.16 (`MESSAGE_VERSION = 0`,
/// topic `/fmu/out/vehicle_attitude_setpoint` without a version suffix).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VehicleAttitudeSetpointV0 {
    /// Publication time since system start, µs.
    pub timestamp: u64,
    /// Yaw rate commanded by the user, rad/s.
    pub yaw_sp_move_rate: f32,
    /// Desired attitude quaternion (w, x, y, z).
    pub q_d: [f32; 4],
    /// Normalised thrust in the body FRD frame, [-1, 1].
    pub thrust_body: [f32; 3],
    /// Reset the roll/pitch/yaw integrators.
    pub reset_integral: bool,
    /// Fixed wing: steer heading with the wheel (runway take-off).
    pub fw_control_yaw_wheel: bool,
}

/// `ros2msg` schema text for [`VehicleAttitudeSetpointV0`].
pub const VEHICLE_ATTITUDE_SETPOINT_V0_SCHEMA: &str = "\
uint32 MESSAGE_VERSION = 0

uint64 timestamp
float32 yaw_sp_move_rate
float32[4] q_d
float32[3] thrust_body
bool reset_integral
bool fw_control_yaw_wheel
";

/// `px4_msgs/msg/VehicleAttitudeSetpoint` as shipped in PX4 v1.14 and v1.15 (no message
/// versioning yet): it still carries the Euler body angles next to the quaternion.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VehicleAttitudeSetpointUnversioned {
    /// Publication time since system start, µs.
    pub timestamp: u64,
    /// Desired roll in NED, rad (NaN allowed for fixed wing).
    pub roll_body: f32,
    /// Desired pitch in NED, rad (NaN allowed for fixed wing).
    pub pitch_body: f32,
    /// Desired yaw in NED, rad (NaN allowed for fixed wing).
    pub yaw_body: f32,
    /// Yaw rate commanded by the user, rad/s.
    pub yaw_sp_move_rate: f32,
    /// Desired attitude quaternion (w, x, y, z).
    pub q_d: [f32; 4],
    /// Normalised thrust in the body frame, [-1, 1].
    pub thrust_body: [f32; 3],
    /// Reset the roll/pitch/yaw integrators.
    pub reset_integral: bool,
    /// Fixed wing: steer heading with the wheel (runway take-off).
    pub fw_control_yaw_wheel: bool,
}

/// `ros2msg` schema text for [`VehicleAttitudeSetpointUnversioned`] (PX4 v1.14 / v1.15).
pub const VEHICLE_ATTITUDE_SETPOINT_UNVERSIONED_SCHEMA: &str = "\
uint64 timestamp

float32 roll_body
float32 pitch_body
float32 yaw_body

float32 yaw_sp_move_rate

float32[4] q_d

float32[3] thrust_body

bool reset_integral

bool fw_control_yaw_wheel
";

/// `px4_msgs/msg/VehicleAngularVelocity`: bias-corrected body rates.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VehicleAngularVelocity {
    /// Publication time since system start, µs.
    pub timestamp: u64,
    /// Time of the gyro sample this is based on, µs.
    pub timestamp_sample: u64,
    /// Angular velocity about the FRD body axes, rad/s.
    pub xyz: [f32; 3],
    /// Angular acceleration about the FRD body axes, rad/s².
    pub xyz_derivative: [f32; 3],
}

/// `ros2msg` schema text for [`VehicleAngularVelocity`].
pub const VEHICLE_ANGULAR_VELOCITY_SCHEMA: &str = "\
uint32 MESSAGE_VERSION = 0

uint64 timestamp
uint64 timestamp_sample
float32[3] xyz
float32[3] xyz_derivative
";

/// `px4_msgs/msg/VehicleRatesSetpoint`: body-rate setpoint from the attitude controller.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VehicleRatesSetpoint {
    /// Publication time since system start, µs.
    pub timestamp: u64,
    /// Roll rate setpoint, rad/s.
    pub roll: f32,
    /// Pitch rate setpoint, rad/s.
    pub pitch: f32,
    /// Yaw rate setpoint, rad/s.
    pub yaw: f32,
    /// Normalised thrust in the body frame, [-1, 1].
    pub thrust_body: [f32; 3],
    /// Reset the rate-controller integrators.
    pub reset_integral: bool,
}

/// `ros2msg` schema text for [`VehicleRatesSetpoint`].
pub const VEHICLE_RATES_SETPOINT_SCHEMA: &str = "\
uint32 MESSAGE_VERSION = 0

uint64 timestamp
float32 roll
float32 pitch
float32 yaw
float32[3] thrust_body
bool reset_integral
";

/// `px4_msgs/msg/ActuatorMotors`: normalised motor thrust setpoints from control allocation.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ActuatorMotors {
    /// Publication time since system start, µs.
    pub timestamp: u64,
    /// Time of the sample the allocation was based on, µs.
    pub timestamp_sample: u64,
    /// Bit set of motors configured as reversible.
    pub reversible_flags: u16,
    /// Normalised thrust per motor, [-1, 1]; NaN means disarmed.
    pub control: [f32; ACTUATOR_MOTORS_NUM_CONTROLS],
}

/// `ros2msg` schema text for [`ActuatorMotors`].
pub const ACTUATOR_MOTORS_SCHEMA: &str = "\
uint32 MESSAGE_VERSION = 0

uint64 timestamp
uint64 timestamp_sample

uint16 reversible_flags

uint8 ACTUATOR_FUNCTION_MOTOR1 = 101

uint8 NUM_CONTROLS = 12
float32[12] control
";

/// `px4_msgs/msg/ActuatorOutputs`: raw output values; the only PX4 message wide enough for
/// our 16-rotor airframe.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ActuatorOutputs {
    /// Publication time since system start, µs.
    pub timestamp: u64,
    /// Number of valid entries in `output`.
    pub noutputs: u32,
    /// Output values in natural units (our simulator writes normalised thrust).
    pub output: [f32; ACTUATOR_OUTPUTS_NUM_OUTPUTS],
}

/// `ros2msg` schema text for [`ActuatorOutputs`] (PX4 v1.13 – v1.16, `uint32 noutputs`).
pub const ACTUATOR_OUTPUTS_SCHEMA: &str = "\
uint64 timestamp
uint8 NUM_ACTUATOR_OUTPUTS = 16
uint8 NUM_ACTUATOR_OUTPUT_GROUPS = 4
uint32 noutputs
float32[16] output
";

/// `px4_msgs/msg/VehicleTorqueSetpoint`: the rate controller's torque demand, normalised for
/// the control allocator (roll, pitch, yaw about body FRD).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VehicleTorqueSetpoint {
    /// Publication time since system start, µs.
    pub timestamp: u64,
    /// Time of the sample the demand was computed from, µs.
    pub timestamp_sample: u64,
    /// Normalised torque about body x, y, z.
    pub xyz: [f32; 3],
}

/// `ros2msg` schema text for [`VehicleTorqueSetpoint`].
pub const VEHICLE_TORQUE_SETPOINT_SCHEMA: &str = "\
uint64 timestamp
uint64 timestamp_sample

float32[3] xyz
";

/// `px4_msgs/msg/VehicleThrustSetpoint`: the collective thrust demand, normalised (a
/// multicopter's is along −z: `xyz[2]` is −0..−1).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VehicleThrustSetpoint {
    /// Publication time since system start, µs.
    pub timestamp: u64,
    /// Time of the sample the demand was computed from, µs.
    pub timestamp_sample: u64,
    /// Normalised thrust along body x, y, z.
    pub xyz: [f32; 3],
}

/// `ros2msg` schema text for [`VehicleThrustSetpoint`].
pub const VEHICLE_THRUST_SETPOINT_SCHEMA: &str = "\
uint64 timestamp
uint64 timestamp_sample

float32[3] xyz
";

/// The later `ActuatorOutputs` revision with `uint8 noutputs`; read only, never written.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub(crate) struct ActuatorOutputsNarrow {
    pub timestamp: u64,
    pub noutputs: u8,
    pub output: [f32; ACTUATOR_OUTPUTS_NUM_OUTPUTS],
}

impl From<ActuatorOutputsNarrow> for ActuatorOutputs {
    fn from(m: ActuatorOutputsNarrow) -> Self {
        Self {
            timestamp: m.timestamp,
            noutputs: u32::from(m.noutputs),
            output: m.output,
        }
    }
}

/// `ros2msg` schema text for the `uint8 noutputs` revision of `ActuatorOutputs`.
pub(crate) const ACTUATOR_OUTPUTS_NARROW_SCHEMA: &str = "\
uint64 timestamp
uint8 NUM_ACTUATOR_OUTPUTS = 16
uint8 noutputs
float32[16] output
";

/// Which `VehicleAttitudeSetpoint` layout a log carried, recognised from its schema text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SetpointLayout {
    /// PX4 v1.14 / v1.15: Euler body angles, quaternion, thrust, two flags; no version constant.
    Unversioned,
    /// PX4 v1.16, `MESSAGE_VERSION = 0`: the Euler angles are gone, the flags remain.
    MessageVersion0,
    /// PX4 `main`, `MESSAGE_VERSION = 1`: timestamp, yaw rate, quaternion, thrust only.
    MessageVersion1,
}

impl SetpointLayout {
    /// The `ros2msg` schema text of this layout.
    pub fn schema_text(self) -> &'static str {
        match self {
            Self::Unversioned => VEHICLE_ATTITUDE_SETPOINT_UNVERSIONED_SCHEMA,
            Self::MessageVersion0 => VEHICLE_ATTITUDE_SETPOINT_V0_SCHEMA,
            Self::MessageVersion1 => VEHICLE_ATTITUDE_SETPOINT_SCHEMA,
        }
    }

    /// Every known layout, oldest first.
    pub const ALL: [SetpointLayout; 3] = [
        Self::Unversioned,
        Self::MessageVersion0,
        Self::MessageVersion1,
    ];
}

/// An attitude setpoint normalised over all [`SetpointLayout`]s: what the detector needs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AttitudeSetpoint {
    /// Publication time since system start, µs.
    pub timestamp: u64,
    /// Desired attitude quaternion (w, x, y, z).
    pub q_d: [f32; 4],
    /// Normalised body thrust, [-1, 1].
    pub thrust_body: [f32; 3],
    /// Yaw rate commanded by the user, rad/s.
    pub yaw_sp_move_rate: f32,
    /// Desired roll, rad; only the unversioned (v1.14 / v1.15) layout carries it.
    pub roll_body: Option<f32>,
    /// Desired pitch, rad; only the unversioned layout carries it.
    pub pitch_body: Option<f32>,
    /// Desired yaw, rad; only the unversioned layout carries it.
    pub yaw_body: Option<f32>,
}

impl From<VehicleAttitudeSetpoint> for AttitudeSetpoint {
    fn from(m: VehicleAttitudeSetpoint) -> Self {
        Self {
            timestamp: m.timestamp,
            q_d: m.q_d,
            thrust_body: m.thrust_body,
            yaw_sp_move_rate: m.yaw_sp_move_rate,
            roll_body: None,
            pitch_body: None,
            yaw_body: None,
        }
    }
}

impl From<VehicleAttitudeSetpointV0> for AttitudeSetpoint {
    fn from(m: VehicleAttitudeSetpointV0) -> Self {
        Self {
            timestamp: m.timestamp,
            q_d: m.q_d,
            thrust_body: m.thrust_body,
            yaw_sp_move_rate: m.yaw_sp_move_rate,
            roll_body: None,
            pitch_body: None,
            yaw_body: None,
        }
    }
}

impl From<VehicleAttitudeSetpointUnversioned> for AttitudeSetpoint {
    fn from(m: VehicleAttitudeSetpointUnversioned) -> Self {
        Self {
            timestamp: m.timestamp,
            q_d: m.q_d,
            thrust_body: m.thrust_body,
            yaw_sp_move_rate: m.yaw_sp_move_rate,
            roll_body: Some(m.roll_body),
            pitch_body: Some(m.pitch_body),
            yaw_body: Some(m.yaw_body),
        }
    }
}

/// The PX4 message types this crate writes and reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Px4Message {
    /// [`VehicleAttitude`].
    Attitude,
    /// [`VehicleAttitudeSetpoint`] and its older layouts.
    AttitudeSetpoint,
    /// [`VehicleAngularVelocity`].
    AngularVelocity,
    /// [`VehicleRatesSetpoint`].
    RatesSetpoint,
    /// [`ActuatorMotors`].
    ActuatorMotors,
    /// [`ActuatorOutputs`].
    ActuatorOutputs,
    /// [`VehicleTorqueSetpoint`].
    TorqueSetpoint,
    /// [`VehicleThrustSetpoint`].
    ThrustSetpoint,
}

/// The ROS 2 package all PX4 message types live in.
pub const PX4_PACKAGE: &str = "px4_msgs";

impl Px4Message {
    /// Every message type, in the order the reader reports them.
    pub const ALL: [Px4Message; 8] = [
        Self::Attitude,
        Self::AttitudeSetpoint,
        Self::AngularVelocity,
        Self::RatesSetpoint,
        Self::ActuatorMotors,
        Self::ActuatorOutputs,
        Self::TorqueSetpoint,
        Self::ThrustSetpoint,
    ];

    /// The bare type name, e.g. `VehicleAttitude`.
    pub fn type_name(self) -> &'static str {
        match self {
            Self::Attitude => "VehicleAttitude",
            Self::AttitudeSetpoint => "VehicleAttitudeSetpoint",
            Self::AngularVelocity => "VehicleAngularVelocity",
            Self::RatesSetpoint => "VehicleRatesSetpoint",
            Self::ActuatorMotors => "ActuatorMotors",
            Self::ActuatorOutputs => "ActuatorOutputs",
            Self::TorqueSetpoint => "VehicleTorqueSetpoint",
            Self::ThrustSetpoint => "VehicleThrustSetpoint",
        }
    }

    /// The full ROS 2 schema name we write, e.g. `px4_msgs/msg/VehicleAttitude`.
    pub fn schema_name(self) -> String {
        format!("{PX4_PACKAGE}/msg/{}", self.type_name())
    }

    /// The topic name after the prefix, as PX4's uXRCE-DDS bridge names it for the layout we
    /// write (messages with `MESSAGE_VERSION > 0` get a `_v<N>` suffix).
    pub fn topic_suffix(self) -> &'static str {
        match self {
            Self::Attitude => "vehicle_attitude",
            Self::AttitudeSetpoint => "vehicle_attitude_setpoint_v1",
            Self::AngularVelocity => "vehicle_angular_velocity",
            Self::RatesSetpoint => "vehicle_rates_setpoint",
            Self::ActuatorMotors => "actuator_motors",
            Self::ActuatorOutputs => "actuator_outputs",
            Self::TorqueSetpoint => "vehicle_torque_setpoint",
            Self::ThrustSetpoint => "vehicle_thrust_setpoint",
        }
    }

    /// The `ros2msg` schema text of the layout we write.
    pub fn schema_text(self) -> &'static str {
        match self {
            Self::Attitude => VEHICLE_ATTITUDE_SCHEMA,
            Self::AttitudeSetpoint => VEHICLE_ATTITUDE_SETPOINT_SCHEMA,
            Self::AngularVelocity => VEHICLE_ANGULAR_VELOCITY_SCHEMA,
            Self::RatesSetpoint => VEHICLE_RATES_SETPOINT_SCHEMA,
            Self::ActuatorMotors => ACTUATOR_MOTORS_SCHEMA,
            Self::ActuatorOutputs => ACTUATOR_OUTPUTS_SCHEMA,
            Self::TorqueSetpoint => VEHICLE_TORQUE_SETPOINT_SCHEMA,
            Self::ThrustSetpoint => VEHICLE_THRUST_SETPOINT_SCHEMA,
        }
    }

    /// Recognises `px4_msgs/msg/VehicleAttitude` and `px4_msgs/VehicleAttitude` (rosbag2 has
    /// written both spellings); anything else, including other packages, is `None`.
    pub fn from_schema_name(name: &str) -> Option<Self> {
        let mut parts = name.trim().split('/');
        let package = parts.next()?;
        let second = parts.next()?;
        let type_name = match parts.next() {
            Some(third) if second == "msg" => third,
            Some(_) => return None,
            None => second,
        };
        if package != PX4_PACKAGE || parts.next().is_some() {
            return None;
        }
        Self::ALL.into_iter().find(|m| m.type_name() == type_name)
    }
}

#[cfg(test)]
mod tests;
