//! The simulator as a MAVLink vehicle, free of I/O: a [`Simulation`] stepped on request, its
//! published samples streamed as PX4 streams them, and the commands a test or a ground station
//! sends (stream intervals, failure injection) and the daemon's fault mask applied to it.

use mavlink::MessageData;
use mavlink::dialects::common::HEARTBEAT_DATA;
use mavlink::dialects::common::{
    ACTUATOR_OUTPUT_STATUS_DATA, ATTITUDE_DATA, ATTITUDE_TARGET_DATA, AttitudeTargetTypemask,
    COMMAND_LONG_DATA, MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavResult, MavState, MavType,
    SERVO_OUTPUT_RAW_DATA,
};
use rotorfdi_residual::attitude::quaternion_to_euler;
use rotorfdi_sim::flight::{AttitudeSample, MotorSample, SetpointSample};
use rotorfdi_sim::{Fault, Flight, Published, Range, Scenario, SimError, Simulation};
use thiserror::Error;

use super::frame::{FrameEncoder, FrameParser, ParsedFrame};
use super::protocol;
pub use super::vehicle_events::VehicleEvent;

/// Rate at which the simulation publishes internally; MAVLink streams are decimated from it to
/// the requested intervals, as PX4 streams decimate uORB topics.
pub const INTERNAL_PUBLISH_RATE_HZ: f64 = 250.0;
/// PX4's `MAVLINK_MODE_NORMAL` rate of `ATTITUDE`, Hz (`mavlink_main.cpp`).
pub const DEFAULT_ATTITUDE_HZ: f64 = 15.0;
/// PX4's `MAVLINK_MODE_NORMAL` rate of `ATTITUDE_TARGET`, Hz.
pub const DEFAULT_ATTITUDE_TARGET_HZ: f64 = 2.0;
/// Our default rate of `ACTUATOR_OUTPUT_STATUS`, Hz (off in PX4's normal mode; 2 Hz here so
/// a ground station sees the motors without asking).
pub const DEFAULT_ACTUATOR_OUTPUT_HZ: f64 = 2.0;
/// `MAV_CMD_INJECT_FAILURE` param1 for motors (`FAILURE_UNIT_SYSTEM_MOTOR`).
pub const FAILURE_UNIT_SYSTEM_MOTOR: f32 = 101.0;
/// `FAILURE_TYPE_OK`: clear the failure.
pub const FAILURE_TYPE_OK: f32 = 0.0;
/// `FAILURE_TYPE_OFF`: the motor stops.
pub const FAILURE_TYPE_OFF: f32 = 1.0;

/// Makes the scenario publish at [`INTERNAL_PUBLISH_RATE_HZ`] so any requested MAVLink rate
/// up to that can be served.
pub fn publish_at_internal_rate(scenario: &mut Scenario) {
    scenario.randomization.attitude_rate_hz = Range::Fixed(INTERNAL_PUBLISH_RATE_HZ);
    scenario.randomization.setpoint_rate_hz = Range::Fixed(INTERNAL_PUBLISH_RATE_HZ);
}

/// Why the vehicle cannot be built.
#[derive(Debug, Error)]
pub enum VehicleError {
    /// `ACTUATOR_OUTPUT_STATUS` and `FDI_MASK` carry 32 outputs.
    #[error("the airframe has {rotor_count} rotors; MAVLink carries {max} outputs")]
    TooManyRotors {
        /// Rotors of the airframe.
        rotor_count: usize,
        /// Most supported.
        max: usize,
    },
    /// The simulation refused something.
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// One decimated MAVLink stream.
#[derive(Debug, Clone, Copy)]
struct Stream {
    message_id: u32,
    default_interval_us: Option<u64>,
    interval_us: Option<u64>,
    next_due_us: u64,
}

impl Stream {
    fn new(message_id: u32, hz: f64) -> Stream {
        let interval = hz_to_interval_us(hz);
        Stream {
            message_id,
            default_interval_us: interval,
            interval_us: interval,
            next_due_us: 0,
        }
    }

    /// Whether a sample at `timestamp_us` goes out (and schedules the next).
    fn due(&mut self, timestamp_us: u64) -> bool {
        let Some(interval) = self.interval_us else {
            return false;
        };
        if timestamp_us < self.next_due_us {
            return false;
        }
        self.next_due_us = self.next_due_us.saturating_add(interval);
        if self.next_due_us <= timestamp_us {
            self.next_due_us = timestamp_us.saturating_add(interval);
        }
        true
    }
}

fn hz_to_interval_us(hz: f64) -> Option<u64> {
    (hz > 0.0).then(|| (1e6 / hz).round() as u64)
}

/// Frames and events produced since the caller last emptied them.
#[derive(Debug, Default)]
pub struct VehicleOutbox {
    /// Frames to send.
    pub frames: Vec<Vec<u8>>,
    /// Events to report.
    pub events: Vec<VehicleEvent>,
}

/// A [`Simulation`] speaking MAVLink like a PX4 vehicle.
#[derive(Debug)]
pub struct SimVehicle {
    sim: Simulation,
    rotor_count: usize,
    parser: FrameParser,
    encoder: FrameEncoder,
    mav_type: MavType,
    /// Answered to `PARAM_REQUEST_READ` (empty unless [`SimVehicle::with_airframe_parameters`]).
    parameters: super::vehicle_params::VehicleParameters,
    streams: [Stream; 4],
    next_heartbeat_s: f64,
    next_status_s: f64,
    max_error_deg: f64,
    last_attitude: Option<[f64; 4]>,
    reallocated: Vec<bool>,
    finished_reported: bool,
    /// Everything published, for the flight log written at the end.
    flight: Flight,
    outbox: VehicleOutbox,
}

/// Angle between two attitudes, degrees.
fn angle_between_deg(a: [f64; 4], b: [f64; 4]) -> f64 {
    let dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
    let norms =
        (a.iter().map(|x| x * x).sum::<f64>() * b.iter().map(|x| x * x).sum::<f64>()).sqrt();
    if norms <= 0.0 {
        return 0.0;
    }
    (2.0 * (dot.abs() / norms).min(1.0).acos()).to_degrees()
}

impl SimVehicle {
    /// Wraps `sim` as MAVLink system `system_id`, component 1 (the autopilot).
    pub fn new(sim: Simulation, system_id: u8) -> Result<SimVehicle, VehicleError> {
        let rotor_count = sim.rotor_speeds().len();
        let max = u32::BITS as usize;
        if rotor_count > max {
            return Err(VehicleError::TooManyRotors { rotor_count, max });
        }
        let mav_type = match rotor_count {
            4 => MavType::MAV_TYPE_QUADROTOR,
            6 => MavType::MAV_TYPE_HEXAROTOR,
            8 => MavType::MAV_TYPE_OCTOROTOR,
            10 => MavType::MAV_TYPE_DECAROTOR,
            12 => MavType::MAV_TYPE_DODECAROTOR,
            _ => MavType::MAV_TYPE_GENERIC_MULTIROTOR,
        };
        Ok(SimVehicle {
            rotor_count,
            parser: FrameParser::new(),
            encoder: FrameEncoder::new(system_id, 1),
            mav_type,
            parameters: Default::default(),
            streams: [
                Stream::new(ATTITUDE_DATA::ID, DEFAULT_ATTITUDE_HZ),
                Stream::new(ATTITUDE_TARGET_DATA::ID, DEFAULT_ATTITUDE_TARGET_HZ),
                Stream::new(ACTUATOR_OUTPUT_STATUS_DATA::ID, DEFAULT_ACTUATOR_OUTPUT_HZ),
                Stream::new(SERVO_OUTPUT_RAW_DATA::ID, DEFAULT_ACTUATOR_OUTPUT_HZ),
            ],
            next_heartbeat_s: 0.0,
            next_status_s: 1.0,
            max_error_deg: 0.0,
            last_attitude: None,
            reallocated: vec![false; rotor_count],
            finished_reported: false,
            flight: Flight {
                truth: sim.truth().clone(),
                attitude: Vec::new(),
                setpoint: Vec::new(),
                motors: Vec::new(),
            },
            sim,
            outbox: VehicleOutbox::default(),
        })
    }

    /// Answers `PARAM_REQUEST_READ` with `airframe`'s geometry as PX4's control-allocation
    /// parameters, as a PX4 vehicle would (`rotorfdi sim-mavlink` does this).
    pub fn with_airframe_parameters(mut self, airframe: &rotorfdi_sim::Airframe) -> SimVehicle {
        self.parameters =
            super::vehicle_params::VehicleParameters::of_airframe(airframe, self.mav_type as u8);
        self
    }

    /// The simulation (ground truth, state).
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// Everything the vehicle published so far, with the ground truth (injected faults
    /// included): the flight log of a MAVLink flight.
    pub fn into_flight(self) -> Flight {
        let mut flight = self.flight;
        flight.truth = self.sim.truth().clone();
        flight
    }

    /// Flight time, seconds.
    pub fn flight_time_s(&self) -> f64 {
        self.sim.time_s()
    }

    /// Whether the scenario has been flown to its end.
    pub fn finished(&self) -> bool {
        self.sim.finished()
    }

    /// Frames and events so far; the caller empties it.
    pub fn outbox(&mut self) -> &mut VehicleOutbox {
        &mut self.outbox
    }

    /// The current interval of a stream, µs (`None` = off or not a stream we send).
    pub fn interval_us(&self, message_id: u32) -> Option<u64> {
        self.streams
            .iter()
            .find(|s| s.message_id == message_id)
            .and_then(|s| s.interval_us)
    }

    /// Flies until flight time `target_s` (or the end), streaming what falls due.
    pub fn advance_to(&mut self, target_s: f64) {
        while self.sim.time_s() < target_s && !self.sim.finished() {
            self.sim.step();
            self.publish();
        }
        if self.sim.finished() && !self.finished_reported {
            self.finished_reported = true;
            self.outbox.events.push(VehicleEvent::Finished {
                flight_time_s: self.sim.time_s(),
            });
        }
    }

    /// Streams what the last physics step published, and the 1 Hz heartbeat and status.
    fn publish(&mut self) {
        let published: Vec<Published> = self.sim.drain().collect();
        for p in published {
            match p {
                Published::Attitude(a) => {
                    self.on_attitude(&a);
                    self.flight.attitude.push(a);
                }
                Published::Setpoint(s) => {
                    self.on_setpoint(&s);
                    self.flight.setpoint.push(s);
                }
                Published::Motors(m) => {
                    self.on_motors(&m);
                    self.flight.motors.push(m);
                }
            }
        }
        let now = self.sim.time_s();
        if now >= self.next_heartbeat_s {
            self.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: self.mav_type,
                autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
                base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
                    | MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                system_status: MavState::MAV_STATE_ACTIVE,
                mavlink_version: 3,
            }));
            self.next_heartbeat_s = now + 1.0;
        }
        if now >= self.next_status_s {
            self.report_status(now);
            self.next_status_s = now + 1.0;
        }
    }

    /// Handles one datagram from the link.
    pub fn receive_datagram(&mut self, bytes: &[u8]) {
        let mut frames = Vec::new();
        self.parser.push_datagram(bytes, |f| frames.push(f));
        for frame in frames {
            self.handle_frame(frame);
        }
    }

    /// Handles the next chunk of a byte stream.
    pub fn receive_stream(&mut self, bytes: &[u8]) {
        let mut frames = Vec::new();
        self.parser.push_stream(bytes, |f| frames.push(f));
        for frame in frames {
            self.handle_frame(frame);
        }
    }

    fn send(&mut self, message: &MavMessage) {
        if let Some(bytes) = self.encoder.encode(message) {
            self.outbox.frames.push(bytes);
        }
    }

    fn stream_due(&mut self, message_id: u32, timestamp_us: u64) -> bool {
        self.streams
            .iter_mut()
            .find(|s| s.message_id == message_id)
            .is_some_and(|s| s.due(timestamp_us))
    }

    fn on_attitude(&mut self, a: &AttitudeSample) {
        self.last_attitude = Some(a.q);
        if !self.stream_due(ATTITUDE_DATA::ID, a.timestamp_us) {
            return;
        }
        let [roll, pitch, yaw] = quaternion_to_euler(a.q);
        self.send(&MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: boot_ms(a.timestamp_us),
            roll: roll as f32,
            pitch: pitch as f32,
            yaw: yaw as f32,
            rollspeed: a.rates[0] as f32,
            pitchspeed: a.rates[1] as f32,
            yawspeed: a.rates[2] as f32,
        }));
    }

    fn on_setpoint(&mut self, s: &SetpointSample) {
        if let Some(q) = self.last_attitude {
            self.max_error_deg = self.max_error_deg.max(angle_between_deg(q, s.q_d));
        }
        if !self.stream_due(ATTITUDE_TARGET_DATA::ID, s.timestamp_us) {
            return;
        }
        self.send(&MavMessage::ATTITUDE_TARGET(ATTITUDE_TARGET_DATA {
            time_boot_ms: boot_ms(s.timestamp_us),
            q: s.q_d.map(|x| x as f32),
            body_roll_rate: s.rates[0] as f32,
            body_pitch_rate: s.rates[1] as f32,
            body_yaw_rate: s.rates[2] as f32,
            thrust: (-s.thrust_body[2]) as f32,
            type_mask: AttitudeTargetTypemask::empty(),
        }));
    }

    fn on_motors(&mut self, m: &MotorSample) {
        if self.stream_due(SERVO_OUTPUT_RAW_DATA::ID, m.timestamp_us) {
            // PWM 1000–2000 µs, sixteen outputs per message (the MAVLink 2 extension carries
            // 9–16) and a second `port` for 17–32, as ArduPilot sends them.
            let pwm: Vec<u16> = m
                .commands
                .iter()
                .map(|c| (1000.0 + 1000.0 * c.clamp(0.0, 1.0)).round() as u16)
                .collect();
            for (port, chunk) in pwm.chunks(16).enumerate() {
                // 32 bits of µs since boot, wrapping as the message's does.
                let time_usec = m.timestamp_us as u32;
                self.send(&protocol::servo_output_raw(time_usec, port as u8, chunk));
            }
        }
        if !self.stream_due(ACTUATOR_OUTPUT_STATUS_DATA::ID, m.timestamp_us) {
            return;
        }
        let mut actuator = [0.0f32; 32];
        for (slot, command) in actuator.iter_mut().zip(&m.commands) {
            *slot = *command as f32;
        }
        let active =
            (0..m.commands.len().min(actuator.len())).fold(0u32, |bits, i| bits | (1 << i));
        self.send(&MavMessage::ACTUATOR_OUTPUT_STATUS(
            ACTUATOR_OUTPUT_STATUS_DATA {
                time_usec: m.timestamp_us,
                active,
                actuator,
            },
        ));
    }

    fn report_status(&mut self, now: f64) {
        let failed_motors = (1..=self.rotor_count)
            .filter(|m| {
                self.sim
                    .truth()
                    .faults
                    .iter()
                    .any(|f| f.motor == *m && f.time_s <= now)
            })
            .collect();
        let reallocated_motors = motors_of(self.sim.failed_mask());
        self.outbox.events.push(VehicleEvent::Status {
            flight_time_s: now,
            max_attitude_error_deg: self.max_error_deg,
            failed_motors,
            reallocated_motors,
        });
        self.max_error_deg = 0.0;
    }

    fn vehicle_time_s(&self) -> f64 {
        self.sim.truth().timestamp_us(self.sim.time_s()) as f64 * 1e-6
    }

    fn handle_frame(&mut self, frame: ParsedFrame) {
        if let Some(mask) = protocol::fdi_mask_of(&frame.message) {
            self.apply_mask(mask);
            return;
        }
        if let MavMessage::PARAM_REQUEST_READ(request) = &frame.message {
            if request.target_system == self.encoder.system_id
                && let Some(answer) = self.parameters.answer(request)
            {
                self.send(&answer);
            }
            return;
        }
        let MavMessage::COMMAND_LONG(command) = &frame.message else {
            return;
        };
        let for_us = (command.target_system == self.encoder.system_id
            || command.target_system == 0)
            && (command.target_component == self.encoder.component_id
                || command.target_component == 0);
        if !for_us {
            return;
        }
        let result = match command.command {
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => self.set_interval(command),
            MavCmd::MAV_CMD_INJECT_FAILURE => self.inject(command),
            _ => MavResult::MAV_RESULT_UNSUPPORTED,
        };
        if result != MavResult::MAV_RESULT_ACCEPTED {
            self.outbox.events.push(VehicleEvent::Refused {
                flight_time_s: self.sim.time_s(),
                command: format!("{:?}", command.command),
                result: format!("{result:?}"),
            });
        }
        self.send(&protocol::command_ack(
            command.command,
            result,
            (
                u8::try_from(frame.header.system_id).unwrap_or(0),
                frame.header.component_id,
            ),
        ));
    }

    fn set_interval(&mut self, command: &COMMAND_LONG_DATA) -> MavResult {
        let id = command.param1;
        let Some(stream) = self
            .streams
            .iter_mut()
            .find(|s| id.fract() == 0.0 && id >= 0.0 && s.message_id as f32 == id)
        else {
            return MavResult::MAV_RESULT_DENIED;
        };
        let interval = command.param2;
        stream.interval_us = if interval < -0.5 {
            None
        } else if interval.abs() < 0.5 {
            stream.default_interval_us
        } else if interval.is_finite() {
            Some(interval.round() as u64)
        } else {
            return MavResult::MAV_RESULT_DENIED;
        };
        let (message_id, interval_us) = (stream.message_id, stream.interval_us);
        self.outbox.events.push(VehicleEvent::IntervalSet {
            flight_time_s: self.sim.time_s(),
            message_id,
            interval_us,
        });
        MavResult::MAV_RESULT_ACCEPTED
    }

    fn inject(&mut self, command: &COMMAND_LONG_DATA) -> MavResult {
        if command.param1 != FAILURE_UNIT_SYSTEM_MOTOR {
            return MavResult::MAV_RESULT_UNSUPPORTED;
        }
        let instance = command.param3;
        let motors: Vec<usize> = if instance == 0.0 {
            (1..=self.rotor_count).collect()
        } else if instance.fract() == 0.0 && instance >= 1.0 && instance <= self.rotor_count as f32
        {
            vec![instance as usize]
        } else {
            return MavResult::MAV_RESULT_DENIED;
        };
        let now = self.sim.time_s();
        if command.param2 == FAILURE_TYPE_OFF {
            for &motor in &motors {
                if self.sim.inject_fault(Fault::stop(motor, now)).is_err() {
                    return MavResult::MAV_RESULT_DENIED;
                }
            }
            self.outbox.events.push(VehicleEvent::Injected {
                flight_time_s: now,
                vehicle_time_s: self.vehicle_time_s(),
                motors,
            });
            MavResult::MAV_RESULT_ACCEPTED
        } else if command.param2 == FAILURE_TYPE_OK {
            for &motor in &motors {
                self.sim.clear_faults(motor);
            }
            self.outbox.events.push(VehicleEvent::Cleared {
                flight_time_s: now,
                motors,
            });
            MavResult::MAV_RESULT_ACCEPTED
        } else {
            MavResult::MAV_RESULT_UNSUPPORTED
        }
    }

    fn apply_mask(&mut self, mask: u32) {
        let failed: Vec<bool> = (0..self.rotor_count)
            .map(|i| mask & (1 << i) != 0)
            .collect();
        if failed == self.reallocated {
            return;
        }
        self.sim.set_failed_mask(&failed);
        self.reallocated = failed;
        self.outbox.events.push(VehicleEvent::Reallocated {
            flight_time_s: self.sim.time_s(),
            vehicle_time_s: self.vehicle_time_s(),
            mask,
            motors: motors_of(&self.reallocated),
        });
    }
}

fn motors_of(failed: &[bool]) -> Vec<usize> {
    failed
        .iter()
        .enumerate()
        .filter(|(_, f)| **f)
        .map(|(i, _)| i + 1)
        .collect()
}

/// `time_boot_ms` of a µs timestamp (wraps after 49 days, as the field does).
fn boot_ms(timestamp_us: u64) -> u32 {
    (timestamp_us / 1000) as u32
}
