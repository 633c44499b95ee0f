//! The daemon's state machine, free of I/O: bytes and wall-clock instants in, frames to send
//! and events out.

use mavlink::MavlinkVersion;
use mavlink::dialects::common::{
    ATTITUDE_DATA, ATTITUDE_QUATERNION_DATA, ATTITUDE_TARGET_DATA, AttitudeTargetTypemask,
    COMMAND_ACK_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavMessage, MavResult, MavType,
};
use rotorfdi_residual::attitude::euler_to_quaternion;
use rotorfdi_residual::{Attitude, MeasuredSample, SetpointSample};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::events::{DaemonCounters, DaemonEvent};
use super::frame::{FrameEncoder, FrameParser, ParsedFrame};
use super::health::{Flow, RateMeter, RateState};
use super::protocol;
use crate::detector::{DetectorStatus, Monitor, MonitorEvent};

/// `MAV_COMP_ID_ONBOARD_COMPUTER`: the component id a companion computer uses.
pub const DEFAULT_COMPONENT_ID: u8 = 191;

/// Timing and identity of the daemon. Every time is wall-clock seconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DaemonConfig {
    /// Take the vehicle with this system id (default: the first autopilot heard).
    pub vehicle_system_id: Option<u8>,
    /// Send as this system id (default: the vehicle's, as a component of the vehicle does;
    /// 1 until the vehicle is known).
    pub own_system_id: Option<u8>,
    /// Send as this component id (default 191, `MAV_COMP_ID_ONBOARD_COMPUTER`).
    pub component_id: u8,
    /// A stream that has not arrived for this long is stale (default 0.2 s).
    pub stale_after_s: f64,
    /// Rates below this fraction of the model grid rate are too low (default 0.8: 40 Hz for
    /// 50 Hz models).
    pub min_rate_fraction: f64,
    /// Window over which arrival rates are measured (default 2 s).
    pub rate_window_s: f64,
    /// While rates are low, request the intervals again this often (default 5 s).
    pub rerequest_every_s: f64,
    /// Own heartbeat period (default 1 s).
    pub heartbeat_every_s: f64,
    /// `FDI_MASK` period when unchanged (default 1 s).
    pub mask_every_s: f64,
    /// The vehicle clock going back by more than this is a reboot (default 3 s).
    pub reboot_threshold_s: f64,
}

impl Default for DaemonConfig {
    fn default() -> Self {
        DaemonConfig {
            vehicle_system_id: None,
            own_system_id: None,
            component_id: DEFAULT_COMPONENT_ID,
            stale_after_s: 0.2,
            min_rate_fraction: 0.8,
            rate_window_s: 2.0,
            rerequest_every_s: 5.0,
            heartbeat_every_s: 1.0,
            mask_every_s: 1.0,
            reboot_threshold_s: 3.0,
        }
    }
}

/// A configuration or detector the daemon cannot run with.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DaemonError {
    /// A period, limit or fraction that is not finite and positive.
    #[error("daemon setting {field} must be finite and > 0 (got {value})")]
    InvalidSetting {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// `NAMED_VALUE_INT` carries 32 bits: one per rotor.
    #[error("FDI_MASK has {bits} bits but the airframe has {rotor_count} rotors")]
    TooManyRotors {
        /// Rotors of the airframe.
        rotor_count: usize,
        /// Bits available.
        bits: u32,
    },
}

/// The vehicle the detector listens to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct VehicleId {
    /// System id.
    pub system_id: u8,
    /// Autopilot component id.
    pub component_id: u8,
    /// Framing it speaks (and we answer in).
    pub mavlink_version: u8,
}

/// The attitude message the detector uses: the first one seen, kept, so a vehicle sending
/// both never mixes two estimators' timestamps in one stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum AttitudeSource {
    /// `ATTITUDE` (Euler angles and body rates).
    Euler,
    /// `ATTITUDE_QUATERNION`.
    Quaternion,
}

impl AttitudeSource {
    fn message_id(self) -> u32 {
        match self {
            AttitudeSource::Euler => protocol::ATTITUDE_ID,
            AttitudeSource::Quaternion => protocol::ATTITUDE_QUATERNION_ID,
        }
    }

    fn name(self) -> &'static str {
        match self {
            AttitudeSource::Euler => "ATTITUDE",
            AttitudeSource::Quaternion => "ATTITUDE_QUATERNION",
        }
    }
}

/// One input sample as it arrived, on the vehicle clock, for recording.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum VehicleInput {
    /// Estimated attitude.
    Attitude {
        /// Vehicle time, ms since boot.
        time_boot_ms: u32,
        /// Attitude quaternion `[w, x, y, z]`.
        q: [f64; 4],
        /// Body rates, rad/s.
        body_rates: [f64; 3],
    },
    /// Attitude setpoint.
    Setpoint {
        /// Vehicle time, ms since boot.
        time_boot_ms: u32,
        /// Setpoint quaternion `[w, x, y, z]`.
        q: [f64; 4],
        /// Body-rate setpoint, rad/s.
        body_rates: [f64; 3],
        /// Normalised thrust, 0..1.
        thrust: f64,
    },
}

/// What the core produced since the caller last emptied it.
#[derive(Debug, Default)]
pub struct Outbox {
    /// Frames to send to the vehicle, in order.
    pub frames: Vec<Vec<u8>>,
    /// Events to report, in order.
    pub events: Vec<DaemonEvent>,
    /// Samples fed to the detector, in order (for `--record`).
    pub inputs: Vec<VehicleInput>,
}

/// A SET_MESSAGE_INTERVAL we are waiting to see acknowledged.
#[derive(Debug, Clone, Copy)]
struct PendingAck {
    command: MavCmd,
    sent_at: f64,
}

/// Rates are judged this often (wall seconds).
const JUDGE_PERIOD_S: f64 = 1.0;

/// How long an unanswered command is remembered.
const ACK_TIMEOUT_S: f64 = 5.0;

/// The daemon: parse, choose the vehicle, feed the monitor, watch the streams, report.
///
/// Drive it with [`DaemonCore::receive_datagram`] / [`DaemonCore::receive_stream`] for
/// incoming bytes and [`DaemonCore::tick`] at least every few tens of milliseconds, with a
/// monotonic wall clock in seconds; after each call send [`Outbox::frames`] and report
/// [`Outbox::events`]. Nothing here reads a clock or touches a socket.
#[derive(Debug)]
pub struct DaemonCore {
    config: DaemonConfig,
    monitor: Monitor,
    parser: FrameParser,
    encoder: FrameEncoder,
    vehicle: Option<VehicleId>,
    attitude_source: Option<AttitudeSource>,
    flow: Flow,
    last_attitude_at: Option<f64>,
    last_setpoint_at: Option<f64>,
    attitude_rate: RateMeter,
    setpoint_rate: RateMeter,
    rate_state: RateState,
    judge_rates_at: f64,
    last_request_at: f64,
    next_heartbeat_at: f64,
    next_mask_at: f64,
    published_mask: Option<u64>,
    latest_vehicle_ms: Option<u32>,
    pending_acks: Vec<PendingAck>,
    counters: DaemonCounters,
    outbox: Outbox,
}

fn positive(field: &'static str, value: f64) -> Result<(), DaemonError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(DaemonError::InvalidSetting { field, value })
    }
}

impl DaemonCore {
    /// A daemon around `monitor` (the detector for the vehicle's airframe).
    pub fn new(monitor: Monitor, config: DaemonConfig) -> Result<DaemonCore, DaemonError> {
        positive("stale_after_s", config.stale_after_s)?;
        positive("min_rate_fraction", config.min_rate_fraction)?;
        positive("rate_window_s", config.rate_window_s)?;
        positive("rerequest_every_s", config.rerequest_every_s)?;
        positive("heartbeat_every_s", config.heartbeat_every_s)?;
        positive("mask_every_s", config.mask_every_s)?;
        positive("reboot_threshold_s", config.reboot_threshold_s)?;
        let rotor_count = monitor.flags().len();
        if rotor_count > u32::BITS as usize {
            return Err(DaemonError::TooManyRotors {
                rotor_count,
                bits: u32::BITS,
            });
        }
        let own_system_id = config
            .own_system_id
            .or(config.vehicle_system_id)
            .unwrap_or(1);
        Ok(DaemonCore {
            encoder: FrameEncoder::new(own_system_id, config.component_id),
            config,
            monitor,
            parser: FrameParser::new(),
            vehicle: None,
            attitude_source: None,
            flow: Flow::Waiting,
            last_attitude_at: None,
            last_setpoint_at: None,
            attitude_rate: RateMeter::new(),
            setpoint_rate: RateMeter::new(),
            rate_state: RateState::Unknown,
            judge_rates_at: f64::INFINITY,
            last_request_at: f64::NEG_INFINITY,
            next_heartbeat_at: f64::NEG_INFINITY,
            next_mask_at: f64::INFINITY,
            published_mask: None,
            latest_vehicle_ms: None,
            pending_acks: Vec::new(),
            counters: DaemonCounters::default(),
            outbox: Outbox::default(),
        })
    }

    /// Announces the daemon (`started` event) and sends the first heartbeat.
    pub fn start(&mut self, now: f64, link: &str) {
        let detector = self.monitor.detector();
        self.outbox.events.push(DaemonEvent::Started {
            wall_time_s: now,
            link: link.to_string(),
            airframe: detector.airframe().to_string(),
            rotor_count: self.monitor.flags().len(),
            rate_hz: detector.rate_hz(),
            own_system_id: self.config.own_system_id.or(self.config.vehicle_system_id),
            own_component_id: self.config.component_id,
        });
        self.tick(now);
    }

    /// A stream transport (re)connected: ask for the streams again.
    pub fn connected(&mut self, now: f64) {
        self.outbox
            .events
            .push(DaemonEvent::Connected { wall_time_s: now });
        self.next_heartbeat_at = now;
        if self.vehicle.is_some() {
            self.request_intervals(now);
        }
        self.tick(now);
    }

    /// A stream transport dropped: a partial frame is lost.
    pub fn disconnected(&mut self, now: f64, reason: &str) {
        self.parser.end_stream();
        self.outbox.events.push(DaemonEvent::Disconnected {
            wall_time_s: now,
            reason: reason.to_string(),
        });
    }

    /// Handles one UDP datagram.
    pub fn receive_datagram(&mut self, now: f64, bytes: &[u8]) {
        let mut frames = Vec::new();
        self.parser.push_datagram(bytes, |f| frames.push(f));
        for frame in frames {
            self.handle_frame(now, frame);
        }
    }

    /// Handles the next chunk of a byte stream (TCP, serial).
    pub fn receive_stream(&mut self, now: f64, bytes: &[u8]) {
        let mut frames = Vec::new();
        self.parser.push_stream(bytes, |f| frames.push(f));
        for frame in frames {
            self.handle_frame(now, frame);
        }
    }

    /// Timers: heartbeat, mask, staleness, rate checks. Call every few tens of milliseconds.
    pub fn tick(&mut self, now: f64) {
        if now >= self.next_heartbeat_at {
            self.send(&protocol::heartbeat_onboard());
            self.next_heartbeat_at =
                next_period(self.next_heartbeat_at, now, self.config.heartbeat_every_s);
        }
        if self.vehicle.is_none() {
            return;
        }
        if now >= self.next_mask_at {
            self.publish_mask(now);
        }
        self.pending_acks
            .retain(|p| now - p.sent_at < ACK_TIMEOUT_S);
        self.check_stale(now);
        if now >= self.judge_rates_at {
            self.judge_rates(now);
        }
    }

    /// The `stopped` event with the final counters.
    pub fn stop(&mut self, now: f64) {
        let counters = self.counters();
        self.outbox.events.push(DaemonEvent::Stopped {
            wall_time_s: now,
            counters,
        });
    }

    /// Frames, events and inputs produced so far; the caller empties it.
    pub fn outbox(&mut self) -> &mut Outbox {
        &mut self.outbox
    }

    /// Running totals.
    pub fn counters(&self) -> DaemonCounters {
        let mut counters = self.counters.clone();
        counters.parse = *self.parser.counters();
        counters.monitor = self.monitor.counters();
        counters
    }

    /// The chosen vehicle, once a heartbeat chose it.
    pub fn vehicle(&self) -> Option<VehicleId> {
        self.vehicle
    }

    /// The attitude message in use, once one arrived.
    pub fn attitude_source(&self) -> Option<AttitudeSource> {
        self.attitude_source
    }

    /// The monitor (detector state, flags).
    pub fn monitor(&self) -> &Monitor {
        &self.monitor
    }

    /// The current fault mask (bit i-1 = motor i).
    pub fn mask_bits(&self) -> u64 {
        self.monitor.flags().mask_bits()
    }

    /// Whether a stream is currently stale.
    pub fn is_stale(&self) -> bool {
        matches!(self.flow, Flow::Stale { .. })
    }

    fn send(&mut self, message: &MavMessage) {
        if let Some(bytes) = self.encoder.encode(message) {
            self.counters.frames_sent += 1;
            self.outbox.frames.push(bytes);
        }
    }

    fn handle_frame(&mut self, now: f64, frame: ParsedFrame) {
        let id = mavlink::Message::message_id(&frame.message);
        *self.counters.frames_by_message_id.entry(id).or_insert(0) += 1;
        let Ok(system_id) = u8::try_from(frame.header.system_id) else {
            self.counters.foreign_frames += 1;
            return;
        };
        let component_id = frame.header.component_id;
        if self.vehicle.is_none()
            && let MavMessage::HEARTBEAT(heartbeat) = &frame.message
            && self.eligible(system_id, heartbeat)
        {
            self.choose_vehicle(now, system_id, component_id, frame.version, heartbeat);
        }
        let Some(vehicle) = self.vehicle else {
            self.counters.foreign_frames += 1;
            self.count_command_to_us(&frame.message);
            return;
        };
        if system_id != vehicle.system_id {
            self.counters.foreign_frames += 1;
            self.count_command_to_us(&frame.message);
            return;
        }
        if protocol::command_target(&frame.message)
            == Some((self.encoder.system_id, self.encoder.component_id))
        {
            // Addressed to us from the vehicle's own system: nothing is commandable yet.
            self.counters.ignored_commands += 1;
            if let Some(command) = protocol::command_of(&frame.message) {
                self.send(&protocol::command_ack(
                    command,
                    MavResult::MAV_RESULT_UNSUPPORTED,
                ));
            }
            return;
        }
        if component_id != vehicle.component_id {
            self.counters.foreign_frames += 1;
            return;
        }
        match frame.message {
            MavMessage::ATTITUDE(a) => self.on_attitude_euler(now, &a),
            MavMessage::ATTITUDE_QUATERNION(a) => self.on_attitude_quaternion(now, &a),
            MavMessage::ATTITUDE_TARGET(t) => self.on_target(now, &t),
            MavMessage::COMMAND_ACK(ack) => self.on_ack(now, &ack),
            _ => {}
        }
    }

    fn count_command_to_us(&mut self, message: &MavMessage) {
        if let Some((system, component)) = protocol::command_target(message)
            && system == self.encoder.system_id
            && (component == self.encoder.component_id || component == 0)
        {
            self.counters.ignored_commands += 1;
        }
    }

    fn eligible(&self, system_id: u8, heartbeat: &HEARTBEAT_DATA) -> bool {
        self.config
            .vehicle_system_id
            .is_none_or(|wanted| wanted == system_id)
            && heartbeat.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID
            && !matches!(
                heartbeat.mavtype,
                MavType::MAV_TYPE_GCS | MavType::MAV_TYPE_ONBOARD_CONTROLLER
            )
    }

    fn choose_vehicle(
        &mut self,
        now: f64,
        system_id: u8,
        component_id: u8,
        version: MavlinkVersion,
        heartbeat: &HEARTBEAT_DATA,
    ) {
        let mavlink_version = match version {
            MavlinkVersion::V1 => 1,
            MavlinkVersion::V2 => 2,
        };
        self.vehicle = Some(VehicleId {
            system_id,
            component_id,
            mavlink_version,
        });
        self.encoder.version = version;
        self.encoder.system_id = self.config.own_system_id.unwrap_or(system_id);
        self.outbox.events.push(DaemonEvent::Vehicle {
            wall_time_s: now,
            system_id,
            component_id,
            autopilot: format!("{:?}", heartbeat.autopilot),
            mav_type: format!("{:?}", heartbeat.mavtype),
            mavlink_version,
        });
        self.next_heartbeat_at = now;
        self.next_mask_at = now;
        self.request_intervals(now);
    }

    /// SET_MESSAGE_INTERVAL for the attitude message in use (ATTITUDE until one is seen) and
    /// ATTITUDE_TARGET, at the model grid rate.
    fn request_intervals(&mut self, now: f64) {
        let Some(vehicle) = self.vehicle else {
            return;
        };
        let interval_us = (1e6 / self.monitor.detector().rate_hz()).round() as f32;
        let attitude = self
            .attitude_source
            .unwrap_or(AttitudeSource::Euler)
            .message_id();
        for message_id in [attitude, protocol::ATTITUDE_TARGET_ID] {
            self.send(&protocol::set_message_interval(
                vehicle.system_id,
                vehicle.component_id,
                message_id,
                interval_us,
            ));
            self.pending_acks.push(PendingAck {
                command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                sent_at: now,
            });
        }
        self.last_request_at = now;
        // Give the vehicle a full window at the new rate before judging it.
        self.judge_rates_at = now + self.config.rate_window_s;
    }

    fn on_ack(&mut self, now: f64, ack: &COMMAND_ACK_DATA) {
        let Some(index) = self
            .pending_acks
            .iter()
            .position(|p| p.command == ack.command)
        else {
            return;
        };
        self.pending_acks.remove(index);
        self.outbox.events.push(DaemonEvent::CommandAck {
            wall_time_s: now,
            command: format!("{:?}", ack.command),
            result: format!("{:?}", ack.result),
            accepted: ack.result == MavResult::MAV_RESULT_ACCEPTED,
        });
    }

    /// Whether the attitude message `source` is the one in use (locking it if none is yet).
    fn use_attitude_source(&mut self, source: AttitudeSource) -> bool {
        match self.attitude_source {
            None => {
                self.attitude_source = Some(source);
                true
            }
            Some(current) if current == source => true,
            Some(_) => {
                self.counters.unused_attitude_messages += 1;
                false
            }
        }
    }

    fn on_attitude_euler(&mut self, now: f64, a: &ATTITUDE_DATA) {
        if !self.use_attitude_source(AttitudeSource::Euler) {
            return;
        }
        let (roll, pitch, yaw) = (f64::from(a.roll), f64::from(a.pitch), f64::from(a.yaw));
        let body_rates = [a.rollspeed, a.pitchspeed, a.yawspeed].map(f64::from);
        self.on_measured(
            now,
            a.time_boot_ms,
            Attitude::Euler { roll, pitch, yaw },
            euler_to_quaternion(roll, pitch, yaw),
            body_rates,
        );
    }

    fn on_attitude_quaternion(&mut self, now: f64, a: &ATTITUDE_QUATERNION_DATA) {
        if !self.use_attitude_source(AttitudeSource::Quaternion) {
            return;
        }
        let q = [a.q1, a.q2, a.q3, a.q4].map(f64::from);
        let body_rates = [a.rollspeed, a.pitchspeed, a.yawspeed].map(f64::from);
        self.on_measured(now, a.time_boot_ms, Attitude::Quaternion(q), q, body_rates);
    }

    fn on_measured(
        &mut self,
        now: f64,
        time_boot_ms: u32,
        attitude: Attitude,
        q: [f64; 4],
        body_rates: [f64; 3],
    ) {
        self.vehicle_clock(now, time_boot_ms);
        self.counters.attitude_samples += 1;
        self.last_attitude_at = Some(now);
        self.attitude_rate.record(now);
        self.outbox.inputs.push(VehicleInput::Attitude {
            time_boot_ms,
            q,
            body_rates,
        });
        self.monitor.push_measured(&MeasuredSample {
            time_s: f64::from(time_boot_ms) / 1000.0,
            attitude,
            body_rates: Some(body_rates),
        });
        self.after_sample(now);
    }

    fn on_target(&mut self, now: f64, t: &ATTITUDE_TARGET_DATA) {
        if t.type_mask
            .contains(AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE)
        {
            return;
        }
        self.vehicle_clock(now, t.time_boot_ms);
        let q = t.q.map(f64::from);
        self.counters.setpoint_samples += 1;
        self.last_setpoint_at = Some(now);
        self.setpoint_rate.record(now);
        self.outbox.inputs.push(VehicleInput::Setpoint {
            time_boot_ms: t.time_boot_ms,
            q,
            body_rates: [t.body_roll_rate, t.body_pitch_rate, t.body_yaw_rate].map(f64::from),
            thrust: f64::from(t.thrust),
        });
        self.monitor.push_setpoint(&SetpointSample {
            time_s: f64::from(t.time_boot_ms) / 1000.0,
            attitude: Attitude::Quaternion(q),
        });
        self.after_sample(now);
    }

    /// Tracks the vehicle clock; a jump back by seconds is a reboot.
    fn vehicle_clock(&mut self, now: f64, time_boot_ms: u32) {
        let threshold_ms = self.config.reboot_threshold_s * 1000.0;
        match self.latest_vehicle_ms {
            Some(latest) if f64::from(time_boot_ms) + threshold_ms < f64::from(latest) => {
                self.outbox.events.push(DaemonEvent::Reboot {
                    wall_time_s: now,
                    previous_vehicle_time_s: f64::from(latest) / 1000.0,
                    vehicle_time_s: f64::from(time_boot_ms) / 1000.0,
                });
                // A rebooted autopilot has forgotten its reallocation and starts a new flight:
                // start over completely, flags included.
                self.monitor.reset();
                self.outbox.events.push(DaemonEvent::Reset {
                    wall_time_s: now,
                    reason: "reboot".to_string(),
                    flags_cleared: true,
                });
                self.flow = Flow::Waiting;
                self.last_attitude_at = None;
                self.last_setpoint_at = None;
                self.attitude_rate.clear();
                self.setpoint_rate.clear();
                self.rate_state = RateState::Unknown;
                self.latest_vehicle_ms = Some(time_boot_ms);
                self.request_intervals(now);
                self.publish_mask_if_changed(now);
            }
            Some(latest) => self.latest_vehicle_ms = Some(latest.max(time_boot_ms)),
            None => self.latest_vehicle_ms = Some(time_boot_ms),
        }
    }

    /// Flow bookkeeping and the monitor's events after one pushed sample.
    fn after_sample(&mut self, now: f64) {
        let both_fresh =
            self.fresh(self.last_attitude_at, now) && self.fresh(self.last_setpoint_at, now);
        match self.flow {
            Flow::Waiting if both_fresh => self.flow = Flow::Flowing,
            Flow::Stale { since } if both_fresh => {
                self.flow = Flow::Flowing;
                self.outbox.events.push(DaemonEvent::Resumed {
                    wall_time_s: now,
                    outage_s: now - since,
                });
            }
            _ => {}
        }
        while let Some(event) = self.monitor.poll() {
            self.on_monitor_event(now, event);
        }
        self.publish_mask_if_changed(now);
    }

    fn fresh(&self, last: Option<f64>, now: f64) -> bool {
        last.is_some_and(|t| now - t <= self.config.stale_after_s)
    }

    fn on_monitor_event(&mut self, now: f64, event: MonitorEvent) {
        let wall_time_s = now;
        let event = match event {
            MonitorEvent::SegmentReset { reason, .. } => DaemonEvent::Reset {
                wall_time_s,
                reason: format!("{reason:?}"),
                flags_cleared: false,
            },
            MonitorEvent::Step(_) => return,
            MonitorEvent::Ready { time_s } => DaemonEvent::Ready {
                wall_time_s,
                vehicle_time_s: time_s,
            },
            MonitorEvent::RegionConfirmed {
                region,
                first_evidence_time_s,
                time_s,
            } => DaemonEvent::RegionConfirmed {
                wall_time_s,
                region,
                first_evidence_time_s,
                vehicle_time_s: time_s,
            },
            MonitorEvent::FaultDetected(decision) => {
                self.send(&protocol::statustext_fault(decision.motor, decision.region));
                DaemonEvent::FaultDetected {
                    wall_time_s,
                    region: decision.region,
                    region_name: decision.region_name,
                    motor: decision.motor,
                    mask: decision.mask.mask_bits(),
                    basis: decision.basis,
                    region_probabilities: decision.region_probabilities,
                    locator_probabilities: decision.locator_probabilities,
                    first_evidence_time_s: decision.first_evidence_time_s,
                    region_confirmed_time_s: decision.region_confirmed_time_s,
                    decision_time_s: decision.decision_time_s,
                }
            }
        };
        self.outbox.events.push(event);
    }

    fn publish_mask_if_changed(&mut self, now: f64) {
        if self.vehicle.is_some() && self.published_mask != Some(self.mask_bits()) {
            self.publish_mask(now);
        }
    }

    fn publish_mask(&mut self, now: f64) {
        let mask = self.mask_bits();
        let time_boot_ms = self.latest_vehicle_ms.unwrap_or(0);
        self.send(&protocol::fdi_mask(time_boot_ms, mask));
        self.published_mask = Some(mask);
        // A change goes out at once and restarts the period; otherwise keep the 1 Hz phase.
        self.next_mask_at = if now < self.next_mask_at {
            now + self.config.mask_every_s
        } else {
            next_period(self.next_mask_at, now, self.config.mask_every_s)
        };
    }

    fn check_stale(&mut self, now: f64) {
        if self.flow != Flow::Flowing {
            return;
        }
        let mut streams = Vec::new();
        let mut oldest = now;
        for (name, last) in [
            ("attitude", self.last_attitude_at),
            ("setpoint", self.last_setpoint_at),
        ] {
            if !self.fresh(last, now) {
                streams.push(name.to_string());
                oldest = oldest.min(last.unwrap_or(now));
            }
        }
        if streams.is_empty() {
            return;
        }
        self.flow = Flow::Stale { since: oldest };
        self.outbox.events.push(DaemonEvent::Stale {
            wall_time_s: now,
            streams,
            age_s: now - oldest,
        });
        // Start the windows afresh, so nothing is decided on a window spanning the outage.
        // A latched detector keeps its flags (a telemetry gap does not repair a motor); its
        // windows restart anyway on the pipeline's own gap detection when data returns.
        if self.monitor.status() != DetectorStatus::Latched {
            self.monitor.reset();
            self.outbox.events.push(DaemonEvent::Reset {
                wall_time_s: now,
                reason: "stale".to_string(),
                flags_cleared: false,
            });
        }
    }

    fn judge_rates(&mut self, now: f64) {
        let window = self.config.rate_window_s;
        let attitude_hz = self.attitude_rate.rate_hz(now, window);
        let setpoint_hz = self.setpoint_rate.rate_hz(now, window);
        let required_hz = self.config.min_rate_fraction * self.monitor.detector().rate_hz();
        // Judged again every second, or a full window after a new request.
        self.judge_rates_at = next_period(self.judge_rates_at, now, JUDGE_PERIOD_S);
        if attitude_hz >= required_hz && setpoint_hz >= required_hz {
            if self.rate_state != RateState::Ok {
                self.rate_state = RateState::Ok;
                self.outbox.events.push(DaemonEvent::StreamOk {
                    wall_time_s: now,
                    attitude_hz,
                    setpoint_hz,
                    attitude_message: self
                        .attitude_source
                        .unwrap_or(AttitudeSource::Euler)
                        .name()
                        .to_string(),
                });
            }
            return;
        }
        // Judgements come once a second on the ticks, so "5 s after" is met to within half
        // a judgement period rather than missed by a rounding error and delayed a second.
        let due =
            now - self.last_request_at >= self.config.rerequest_every_s - 0.5 * JUDGE_PERIOD_S;
        if self.rate_state != RateState::Low || due {
            self.rate_state = RateState::Low;
            self.outbox.events.push(DaemonEvent::RateLow {
                wall_time_s: now,
                attitude_hz,
                setpoint_hz,
                required_hz,
            });
            self.request_intervals(now);
        }
    }
}

/// The next deadline of a periodic timer: one period after the last, or after now if the
/// timer fell more than a period behind (a stalled caller must not cause a burst).
fn next_period(last: f64, now: f64, period: f64) -> f64 {
    let next = last + period;
    if next <= now { now + period } else { next }
}
