//! What the daemon reports: one serde enum, printed as JSON lines by the CLI.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::frame::ParseCounters;
use super::signing::SigningCounters;
use crate::detector::{DecisionBasis, MonitorCounters};

/// One thing the daemon did or noticed. Serialized with an `"event"` tag, e.g.
/// `{"event":"stale","streams":["setpoint"],"age_s":0.21,...}`. Wall times are seconds on the
/// daemon's injected clock; vehicle times are the autopilot's `time_boot_ms` in seconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum DaemonEvent {
    /// The daemon is up.
    Started {
        /// Wall clock.
        wall_time_s: f64,
        /// The link, as configured (and, for `udpin:...:0`, the port actually bound).
        link: String,
        /// Airframe the detector was built for.
        airframe: String,
        /// Rotors (bits of the mask).
        rotor_count: usize,
        /// Grid rate of the models, Hz.
        rate_hz: f64,
        /// The system id we send as (`None` until the vehicle is chosen, if it follows it).
        own_system_id: Option<u8>,
        /// The component id we send as.
        own_component_id: u8,
        /// Whether MAVLink 2 signing is required (`--signing-key`).
        #[serde(default)]
        signing: bool,
    },
    /// The vehicle whose telemetry feeds the detector was chosen.
    Vehicle {
        /// Wall clock.
        wall_time_s: f64,
        /// Its system id.
        system_id: u8,
        /// Its autopilot's component id.
        component_id: u8,
        /// `MAV_AUTOPILOT_*` from its heartbeat.
        autopilot: String,
        /// `MAV_TYPE_*` from its heartbeat.
        mav_type: String,
        /// MAVLink version of its frames (1 or 2); we answer in the same.
        mavlink_version: u8,
    },
    /// The link (re)connected (stream transports) and intervals were requested again.
    Connected {
        /// Wall clock.
        wall_time_s: f64,
    },
    /// The link dropped (stream transports); reconnecting.
    Disconnected {
        /// Wall clock.
        wall_time_s: f64,
        /// Why.
        reason: String,
    },
    /// Both streams arrive at least at the rate the models need.
    StreamOk {
        /// Wall clock.
        wall_time_s: f64,
        /// Measured attitude rate over the window, Hz.
        attitude_hz: f64,
        /// Measured setpoint rate over the window, Hz.
        setpoint_hz: f64,
        /// Which attitude message is used (`ATTITUDE` or `ATTITUDE_QUATERNION`).
        attitude_message: String,
        /// Motor-command rate over the window, Hz, when the detector reads commands.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        commands_hz: Option<f64>,
        /// Which output message feeds them (`ACTUATOR_OUTPUT_STATUS`, `SERVO_OUTPUT_RAW`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        commands_message: Option<String>,
    },
    /// A stream arrives slower than the models need; intervals are requested again.
    RateLow {
        /// Wall clock.
        wall_time_s: f64,
        /// Measured attitude rate, Hz.
        attitude_hz: f64,
        /// Measured setpoint rate, Hz.
        setpoint_hz: f64,
        /// The least rate accepted, Hz.
        required_hz: f64,
    },
    /// A stream stopped for longer than the stale limit; nothing is decided until it refills.
    Stale {
        /// Wall clock.
        wall_time_s: f64,
        /// `attitude` and/or `setpoint`.
        streams: Vec<String>,
        /// Wall time since the oldest of them last arrived.
        age_s: f64,
    },
    /// The detector watches again for a second failure (`--rearm-after`), its flags kept.
    Rearmed {
        /// Wall clock.
        wall_time_s: f64,
        /// Vehicle time of the sample it rearmed on.
        vehicle_time_s: f64,
        /// The flags it keeps (bit i-1 = motor i).
        mask: u64,
    },
    /// Both streams flow again after a stale period.
    Resumed {
        /// Wall clock.
        wall_time_s: f64,
        /// How long the outage lasted (wall).
        outage_s: f64,
    },
    /// The autopilot's clock went back by seconds: it rebooted.
    Reboot {
        /// Wall clock.
        wall_time_s: f64,
        /// Latest vehicle time before, seconds.
        previous_vehicle_time_s: f64,
        /// Vehicle time now, seconds.
        vehicle_time_s: f64,
    },
    /// The vehicle was judged against the weights' airframe (its heartbeat type, then its
    /// frame parameters as they arrive); reported whenever the verdict changes.
    Airframe {
        /// Wall clock.
        wall_time_s: f64,
        /// `match`, `mismatch` or `unknown`.
        verdict: String,
        /// The evidence, or what differs, in words.
        detail: String,
        /// Whether the detector may flag: false on a mismatch (it is then fed nothing).
        flagging: bool,
    },
    /// With signing required: the first frame refused for this reason (later ones are only
    /// counted, in `stopped`).
    SigningRefused {
        /// Wall clock.
        wall_time_s: f64,
        /// `unsigned`, `bad_signature`, `replayed`, `too_old` or `too_many_streams`.
        reason: String,
        /// Its sender's system id.
        system_id: u8,
        /// Its sender's component id.
        component_id: u8,
    },
    /// The vehicle answered one of our commands.
    CommandAck {
        /// Wall clock.
        wall_time_s: f64,
        /// `MAV_CMD_*`.
        command: String,
        /// `MAV_RESULT_*`.
        result: String,
        /// Whether the result is `MAV_RESULT_ACCEPTED`.
        accepted: bool,
    },
    /// Residual windows are full: the detector is watching.
    Ready {
        /// Wall clock.
        wall_time_s: f64,
        /// Vehicle time of the step that filled them.
        vehicle_time_s: f64,
    },
    /// The model set that decides changed (the motor commands started or stopped arriving).
    InputsChanged {
        /// Wall clock.
        wall_time_s: f64,
        /// Vehicle time of the first step the set decides.
        vehicle_time_s: f64,
        /// `attitude` or `commands`.
        inputs: crate::InputSet,
    },
    /// A region was confirmed; its locator runs.
    RegionConfirmed {
        /// Wall clock.
        wall_time_s: f64,
        /// Region number.
        region: usize,
        /// Vehicle time of the first vote.
        first_evidence_time_s: f64,
        /// Vehicle time of the confirming vote.
        vehicle_time_s: f64,
    },
    /// A confirmed region was let go without a flag: its locator named no motor in time.
    RegionReleased {
        /// Wall clock.
        wall_time_s: f64,
        /// Region number.
        region: usize,
        /// Vehicle time of the locator run that gave up.
        vehicle_time_s: f64,
    },
    /// A motor was decided failed (once; the detector then latches).
    FaultDetected {
        /// Wall clock.
        wall_time_s: f64,
        /// Region number.
        region: usize,
        /// Region name.
        region_name: String,
        /// Failed motor, 1-based.
        motor: usize,
        /// Mask bits (bit i-1 = motor i), as sent in `FDI_MASK`.
        mask: u64,
        /// Which rule decided.
        basis: DecisionBasis,
        /// Region probabilities of the confirming run, in the model's class order.
        region_probabilities: Vec<f32>,
        /// Locator probabilities the decision rests on.
        locator_probabilities: Vec<f32>,
        /// Vehicle time of the first evidence.
        first_evidence_time_s: f64,
        /// Vehicle time of the region confirmation.
        region_confirmed_time_s: f64,
        /// Vehicle time of the decision.
        decision_time_s: f64,
    },
    /// How much thrust the flagged motor has left, half a second after the decision or once
    /// the vehicle stops commanding the motor (only when the vehicle streams its motor
    /// outputs). Also sent as a `STATUSTEXT` and, with
    /// every `FDI_MASK`, as `NAMED_VALUE_FLOAT "FDI_LEFTn"` (see docs/daemon.md).
    SeverityEstimated {
        /// Wall clock.
        wall_time_s: f64,
        /// The flagged motor, 1-based.
        motor: usize,
        /// Estimated remaining effectiveness, 0 (stopped) to 1 (healthy).
        remaining: f32,
        /// Whether it still makes a useful share of its thrust (≥ 15 %).
        degraded: bool,
        /// `motor 5 degraded, 40 % left`.
        text: String,
        /// Vehicle time of the decision.
        decision_time_s: f64,
        /// Vehicle time of the estimate.
        vehicle_time_s: f64,
    },
    /// The residual windows were restarted.
    Reset {
        /// Wall clock.
        wall_time_s: f64,
        /// `stale`, `reboot`, `operator` (the reset command) or the pipeline's reason for
        /// ending a segment.
        reason: String,
        /// Whether the fault flags were cleared too (a reboot and the operator's reset).
        flags_cleared: bool,
    },
    /// The daemon stopped.
    Stopped {
        /// Wall clock.
        wall_time_s: f64,
        /// Final totals (boxed: the event enum stays small for the frequent events).
        counters: Box<DaemonCounters>,
    },
}

/// Running totals of the daemon.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DaemonCounters {
    /// Accepted frames from any system, by message id.
    pub frames_by_message_id: BTreeMap<u32, u64>,
    /// Frames from systems (or components) other than the chosen vehicle, and every frame
    /// received before a vehicle was chosen.
    pub foreign_frames: u64,
    /// Commands addressed to us that we ignored (from other systems, or unsupported).
    pub ignored_commands: u64,
    /// Of those from the vehicle, the ones not answered because an answer had just gone out.
    #[serde(default)]
    pub unanswered_commands: u64,
    /// Operator resets obeyed ([`super::protocol::FDI_RESET_COMMAND`]).
    #[serde(default)]
    pub operator_resets: u64,
    /// Attitude samples from the vehicle (fed to the detector unless withheld, see
    /// `withheld_samples`).
    pub attitude_samples: u64,
    /// Setpoint samples from the vehicle (likewise).
    pub setpoint_samples: u64,
    /// Motor-command samples pushed (mapped onto every rotor), when the detector reads them.
    #[serde(default)]
    pub command_samples: u64,
    /// Attitude messages of the other kind (ATTITUDE vs ATTITUDE_QUATERNION), not used.
    pub unused_attitude_messages: u64,
    /// Frames we sent.
    pub frames_sent: u64,
    /// `PARAM_REQUEST_READ`s sent to learn the vehicle's airframe.
    #[serde(default)]
    pub parameter_requests: u64,
    /// Attitude and setpoint samples withheld from the detector because the vehicle is not
    /// the weights' airframe.
    #[serde(default)]
    pub withheld_samples: u64,
    /// Framing losses.
    pub parse: ParseCounters,
    /// Frames refused by the signing rules (`None`: no key, signed frames taken unverified).
    /// Refused frames are counted here only, not in `frames_by_message_id`.
    #[serde(default)]
    pub signing: Option<SigningCounters>,
    /// Received datagrams the transport dropped because the daemon had fallen behind.
    #[serde(default)]
    pub link_inbound_dropped: u64,
    /// Frames to send the transport dropped because the link could not keep up.
    #[serde(default)]
    pub link_outbound_dropped: u64,
    /// `udpout`: datagrams from hosts other than the destination, dropped unread.
    #[serde(default)]
    pub link_foreign_sources: u64,
    /// The residual pipeline's and the detector's totals.
    pub monitor: MonitorCounters,
}
