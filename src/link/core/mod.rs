//! The daemon's state machine, free of I/O: bytes and wall-clock instants in, frames to send
//! and events out. This file is the frame dispatch and the vehicle choice; `samples` feeds the
//! monitor, `streams` keeps the link healthy.

mod config;
mod identity;
mod outputs;
mod samples;
mod streams;

pub use config::{DEFAULT_COMPONENT_ID, DaemonConfig, DaemonError};
pub use samples::{AttitudeSource, VehicleInput};

use mavlink::MavlinkVersion;
use mavlink::dialects::common::{HEARTBEAT_DATA, MavAutopilot, MavMessage, MavResult, MavType};
use serde::{Deserialize, Serialize};

use super::events::{DaemonCounters, DaemonEvent};
use super::frame::{FrameEncoder, FrameParser, ParsedFrame};
use super::health::{Flow, RateMeter, RateState};
use super::protocol;
use super::signing::{SignatureGate, SigningKey, Verdict, signature_timestamp};
use crate::detector::Monitor;
use config::positive;
use streams::{ACK_TIMEOUT_S, PendingAck, next_period};

/// Least wall time between two answers to commands we do not support: a flood of commands
/// must not turn the daemon into an amplifier.
const MIN_ACK_SPACING_S: f64 = 0.1;
/// Link id of the frames we sign (one link per daemon).
pub const SIGNING_LINK_ID: u8 = 0;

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
    /// Motor-command samples pushed (see `outputs.rs`).
    commands_rate: RateMeter,
    output_source: Option<outputs::OutputSource>,
    outputs: outputs::OutputAssembly,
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
    signing: Option<SignatureGate>,
    /// Unix time minus the injected wall clock (signature timestamps).
    unix_offset_s: f64,
    /// The latest injected wall clock.
    clock_s: f64,
    next_ack_at: f64,
    /// What the vehicle said about its airframe, and the verdict.
    identity: identity::Identity,
    /// Vehicle time at which the detector is rearmed after its last decision
    /// ([`DaemonConfig::rearm_after_s`]).
    rearm_at_s: Option<f64>,
    /// Each flagged motor's estimated remaining effectiveness, sent as `FDI_LEFTn` with
    /// every `FDI_MASK`; forgotten when its flag clears.
    remaining: Vec<Option<f32>>,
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
        if let Some(rearm) = config.rearm_after_s {
            positive("rearm_after_s", rearm)?;
        }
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
            commands_rate: RateMeter::new(),
            output_source: None,
            outputs: outputs::OutputAssembly::new(),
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
            signing: None,
            unix_offset_s: 0.0,
            clock_s: f64::NEG_INFINITY,
            next_ack_at: f64::NEG_INFINITY,
            identity: identity::Identity::default(),
            remaining: vec![None; rotor_count],
            rearm_at_s: None,
        })
    }

    /// Requires MAVLink 2 signing with `key`: unsigned frames (MAVLink 1 included), badly
    /// signed and replayed ones are dropped before anything else looks at them, and every frame
    /// we send is signed. Call [`DaemonCore::set_unix_time`] too, or our timestamps start at
    /// the signing epoch and follow the vehicle's.
    pub fn with_signing(mut self, key: SigningKey) -> DaemonCore {
        self.parser = FrameParser::with_key(key.clone());
        self.signing = Some(SignatureGate::new(key, SIGNING_LINK_ID));
        self.encoder.version = MavlinkVersion::V2;
        self
    }

    /// Whether signing is required.
    pub fn is_signing(&self) -> bool {
        self.signing.is_some()
    }

    /// Ties the injected wall clock to Unix time: `now` is `unix_time_s`. Only signature
    /// timestamps use it; the caller reads the system clock once, the core never does.
    pub fn set_unix_time(&mut self, now: f64, unix_time_s: f64) {
        self.unix_offset_s = unix_time_s - now;
    }

    /// What the transport dropped without the core seeing it (full queues, datagrams from
    /// hosts other than a `udpout` destination): reported in `stopped`.
    pub fn note_link_losses(
        &mut self,
        inbound_dropped: u64,
        outbound_dropped: u64,
        foreign_sources: u64,
    ) {
        self.counters.link_inbound_dropped = inbound_dropped;
        self.counters.link_outbound_dropped = outbound_dropped;
        self.counters.link_foreign_sources = foreign_sources;
    }

    fn signature_clock(&self) -> u64 {
        signature_timestamp(self.clock_s + self.unix_offset_s)
    }

    fn advance_clock(&mut self, now: f64) {
        self.clock_s = self.clock_s.max(now);
    }

    /// Announces the daemon (`started` event) and sends the first heartbeat.
    pub fn start(&mut self, now: f64, link: &str) {
        self.advance_clock(now);
        let detector = self.monitor.detector();
        self.outbox.events.push(DaemonEvent::Started {
            wall_time_s: now,
            link: link.to_string(),
            airframe: detector.airframe().to_string(),
            rotor_count: self.monitor.flags().len(),
            rate_hz: detector.rate_hz(),
            own_system_id: self.config.own_system_id.or(self.config.vehicle_system_id),
            own_component_id: self.config.component_id,
            signing: self.signing.is_some(),
        });
        self.tick(now);
    }

    /// A stream transport (re)connected: ask for the streams again.
    pub fn connected(&mut self, now: f64) {
        self.advance_clock(now);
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
        self.advance_clock(now);
        let mut frames = Vec::new();
        self.parser.push_datagram(bytes, |f| frames.push(f));
        for frame in frames {
            self.handle_frame(now, frame);
        }
    }

    /// Handles the next chunk of a byte stream (TCP, serial).
    pub fn receive_stream(&mut self, now: f64, bytes: &[u8]) {
        self.advance_clock(now);
        let mut frames = Vec::new();
        self.parser.push_stream(bytes, |f| frames.push(f));
        for frame in frames {
            self.handle_frame(now, frame);
        }
    }

    /// Timers: heartbeat, mask, staleness, rate checks. Call every few tens of milliseconds.
    pub fn tick(&mut self, now: f64) {
        self.advance_clock(now);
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
        self.reask_unanswered(now);
        self.check_stale(now);
        if now >= self.judge_rates_at {
            self.judge_rates(now);
        }
    }

    /// The `stopped` event with the final counters.
    pub fn stop(&mut self, now: f64) {
        let counters = Box::new(self.counters());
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
        counters.signing = self.signing.as_ref().map(SignatureGate::counters);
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
        let clock = self.signature_clock();
        let bytes = match self.signing.as_mut() {
            Some(gate) => {
                let timestamp = gate.next_timestamp(clock);
                Some(
                    self.encoder
                        .encode_signed(message, gate.key(), gate.link_id(), timestamp),
                )
            }
            None => self.encoder.encode(message),
        };
        if let Some(bytes) = bytes {
            self.counters.frames_sent += 1;
            self.outbox.frames.push(bytes);
        }
    }

    /// With signing required: whether the frame passes the signing rules.
    fn signature_admits(&mut self, now: f64, frame: &ParsedFrame) -> bool {
        let clock = self.signature_clock();
        let Some(gate) = self.signing.as_mut() else {
            return true;
        };
        // Frames with a 32-bit system id are refused by the parser; this is the 8-bit one.
        let system_id = u8::try_from(frame.header.system_id).unwrap_or(u8::MAX);
        let component_id = frame.header.component_id;
        let verdict = gate.admit(system_id, component_id, frame.signature, clock);
        // An operator whose vehicle does not sign should hear it once, not only at the end.
        if gate.first_refusal(verdict) {
            self.outbox.events.push(DaemonEvent::SigningRefused {
                wall_time_s: now,
                reason: verdict.name().to_string(),
                system_id,
                component_id,
            });
        }
        verdict == Verdict::Accept
    }

    fn handle_frame(&mut self, now: f64, frame: ParsedFrame) {
        if !self.signature_admits(now, &frame) {
            return;
        }
        let id = mavlink::Message::message_id(&frame.message);
        *self.counters.frames_by_message_id.entry(id).or_insert(0) += 1;
        let Ok(system_id) = u8::try_from(frame.header.system_id) else {
            self.counters.foreign_frames += 1;
            return;
        };
        let component_id = frame.header.component_id;
        if self.is_operator_reset(&frame.message) {
            self.operator_reset(now, (system_id, component_id));
            return;
        }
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
            // Addressed to us from the vehicle's own system: nothing is commandable yet. The
            // answers are spaced, so a flood of commands cannot make us flood the link.
            self.counters.ignored_commands += 1;
            if now < self.next_ack_at {
                self.counters.unanswered_commands += 1;
                return;
            }
            self.next_ack_at = now + MIN_ACK_SPACING_S;
            if let Some(command) = protocol::command_of(&frame.message) {
                self.send(&protocol::command_ack(
                    command,
                    MavResult::MAV_RESULT_UNSUPPORTED,
                    (system_id, component_id),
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
            MavMessage::ACTUATOR_OUTPUT_STATUS(m) => self.on_actuator_status(now, &m),
            MavMessage::SERVO_OUTPUT_RAW(m) => self.on_servo_output(now, &m),
            MavMessage::COMMAND_ACK(ack) => self.on_ack(now, &ack),
            MavMessage::PARAM_VALUE(p) => self.on_param_value(now, &p),
            _ => {}
        }
    }

    /// Whether `message` is the operator's reset addressed to this daemon (see
    /// [`protocol::is_fdi_reset`]).
    fn is_operator_reset(&self, message: &MavMessage) -> bool {
        protocol::command_target(message)
            == Some((self.encoder.system_id, self.encoder.component_id))
            && protocol::is_fdi_reset(message)
    }

    /// The operator's reset: every flag cleared, the latch released, the windows refilled,
    /// acknowledged to whoever sent it (a ground station is another system than the vehicle;
    /// on a signed link only a signed command gets here). Answers are spaced as every answer.
    fn operator_reset(&mut self, now: f64, requester: (u8, u8)) {
        self.counters.operator_resets += 1;
        self.monitor.reset();
        self.rearm_at_s = None;
        self.outbox.events.push(DaemonEvent::Reset {
            wall_time_s: now,
            reason: "operator".to_string(),
            flags_cleared: true,
        });
        self.publish_mask(now);
        if now >= self.next_ack_at {
            self.next_ack_at = now + MIN_ACK_SPACING_S;
            self.send(&protocol::command_ack(
                protocol::FDI_RESET_COMMAND,
                MavResult::MAV_RESULT_ACCEPTED,
                requester,
            ));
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
        if self.signing.is_none() {
            self.encoder.version = version;
        }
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
        self.ask_airframe(now, heartbeat.mavtype, heartbeat.autopilot);
    }
}
