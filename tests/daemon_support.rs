//! Shared by the `daemon_*` tests (as `daemon`) and the replay tests that fly the simulated
//! vehicle: MAVLink frames, a sans-I/O harness, and the detector tests' hand-made models.
#![allow(dead_code)]

pub(crate) use crate::detector_support as models;

use std::path::Path;

use mavlink::dialects::common::{
    ATTITUDE_DATA, ATTITUDE_TARGET_DATA, AttitudeTargetTypemask, COMMAND_LONG_DATA, HEARTBEAT_DATA,
    MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavState, MavType,
};
use mavlink::{MavHeader, MavlinkVersion};
use models::Rig;
use rotorfdi::detector::{DetectorConfig, Monitor};
use rotorfdi::link::{
    DaemonConfig, DaemonCore, DaemonEvent, FrameParser, ParsedFrame, encode_frame,
};
use rotorfdi_residual::PipelineConfig;
use rotorfdi_residual::attitude::euler_to_quaternion;

/// Grid period of the test models, seconds.
pub const DT: f64 = 1.0 / models::RATE_HZ;

/// A PX4 autopilot heartbeat.
pub fn px4_heartbeat() -> MavMessage {
    heartbeat(MavType::MAV_TYPE_OCTOROTOR, MavAutopilot::MAV_AUTOPILOT_PX4)
}

pub fn heartbeat(mavtype: MavType, autopilot: MavAutopilot) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype,
        autopilot,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// Level measured attitude at `time_ms`.
pub fn attitude(time_ms: u32) -> MavMessage {
    MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms: time_ms,
        roll: 0.0,
        pitch: 0.0,
        yaw: 0.3,
        rollspeed: 0.0,
        pitchspeed: 0.0,
        yawspeed: 0.0,
    })
}

/// A setpoint tilted by `roll`, `pitch` from the level measured attitude, so those are the
/// roll and pitch residuals.
pub fn target(time_ms: u32, roll: f32, pitch: f32) -> MavMessage {
    let q = euler_to_quaternion(f64::from(roll), f64::from(pitch), 0.3);
    MavMessage::ATTITUDE_TARGET(ATTITUDE_TARGET_DATA {
        time_boot_ms: time_ms,
        q: q.map(|x| x as f32),
        body_roll_rate: 0.0,
        body_pitch_rate: 0.0,
        body_yaw_rate: 0.0,
        thrust: 0.5,
        type_mask: AttitudeTargetTypemask::empty(),
    })
}

/// One frame from `system_id`/`component_id`.
pub fn frame_from(
    version: MavlinkVersion,
    system_id: u8,
    component_id: u8,
    message: &MavMessage,
) -> Vec<u8> {
    encode_frame(
        version,
        MavHeader {
            system_id: u32::from(system_id),
            component_id,
            sequence: 0,
        },
        message,
    )
    .unwrap()
}

/// A monitor on the hand-made models (see `detector_support.rs`).
pub fn monitor(rig: &Rig) -> Monitor {
    Monitor::new(
        rig.detector(DetectorConfig::default()),
        PipelineConfig::default(),
    )
    .unwrap()
}

/// A daemon core driven by a fake clock, collecting what it sends and reports.
pub struct Harness {
    pub core: DaemonCore,
    pub rig: Rig,
    pub now: f64,
    pub sent: Vec<ParsedFrame>,
    pub events: Vec<DaemonEvent>,
    /// Vehicle time of the next grid step, ms.
    pub vehicle_ms: u32,
}

impl Harness {
    pub fn new(config: DaemonConfig) -> Harness {
        let rig = Rig::hexadecarotor();
        let monitor = monitor(&rig);
        Harness::with_monitor(config, rig, monitor)
    }

    /// A harness around `monitor` (e.g. one with a with-commands set); `rig` is its attitude set.
    pub fn with_monitor(config: DaemonConfig, rig: Rig, monitor: Monitor) -> Harness {
        let core = DaemonCore::new(monitor, config).unwrap();
        let mut harness = Harness {
            core,
            rig,
            now: 100.0,
            sent: Vec::new(),
            events: Vec::new(),
            vehicle_ms: 60_000,
        };
        let now = harness.now;
        harness.core.start(now, "test");
        harness.collect();
        harness
    }

    /// Moves what the core produced into `sent` (decoded) and `events`.
    pub fn collect(&mut self) {
        let outbox = self.core.outbox();
        let mut parser = FrameParser::new();
        for frame in outbox.frames.drain(..) {
            parser.push_datagram(&frame, |f| self.sent.push(f));
        }
        assert_eq!(
            parser.counters().garbage_bytes,
            0,
            "the core sent a bad frame"
        );
        self.events.append(&mut outbox.events);
        outbox.inputs.clear();
    }

    pub fn datagram(&mut self, bytes: &[u8]) {
        self.core.receive_datagram(self.now, bytes);
        self.collect();
    }

    pub fn vehicle_sends(&mut self, message: &MavMessage) {
        self.datagram(&frame_from(MavlinkVersion::V2, 1, 1, message));
    }

    pub fn tick(&mut self) {
        self.core.tick(self.now);
        self.collect();
    }

    /// A PX4 vehicle (system 1, component 1) announces itself.
    pub fn choose_vehicle(&mut self) {
        self.vehicle_sends(&px4_heartbeat());
        assert!(self.core.vehicle().is_some());
    }

    /// One 50 Hz step of both streams with these residuals from system 1, then a tick.
    pub fn step(&mut self, roll: f32, pitch: f32) {
        self.now += DT;
        let t = self.vehicle_ms;
        self.vehicle_sends(&attitude(t));
        self.vehicle_sends(&target(t, roll, pitch));
        self.vehicle_ms += (DT * 1000.0).round() as u32;
        self.tick();
    }

    pub fn steps(&mut self, count: usize, roll: f32, pitch: f32) {
        for _ in 0..count {
            self.step(roll, pitch);
        }
    }

    /// Wall time passes with no telemetry (ticking every 20 ms).
    pub fn silence(&mut self, seconds: f64) {
        let end = self.now + seconds;
        while self.now < end {
            self.now += 0.02;
            self.tick();
        }
    }

    pub fn faults(&self) -> Vec<&DaemonEvent> {
        self.events
            .iter()
            .filter(|e| matches!(e, DaemonEvent::FaultDetected { .. }))
            .collect()
    }

    pub fn count_events(&self, pred: impl Fn(&DaemonEvent) -> bool) -> usize {
        self.events.iter().filter(|e| pred(e)).count()
    }

    pub fn sent_of(&self, pred: impl Fn(&MavMessage) -> bool) -> Vec<&ParsedFrame> {
        self.sent.iter().filter(|f| pred(&f.message)).collect()
    }
}

/// Writes the hand-made models of `rig` as a weights folder, for the daemon binary.
pub fn write_weights(rig: &Rig, dir: &Path) {
    models::save_rig(rig, dir);
}

// Not every test file that includes this module uses it.
#[allow(unused_imports)]
pub use models::temp_dir;

/// A ground station's `COMMAND_LONG` (system 255, component 190) to `target_system`'s
/// autopilot (component 1), with the first three parameters.
pub fn ground_command(command: MavCmd, params: [f32; 3], target_system: u8) -> Vec<u8> {
    let message = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: params[0],
        param2: params[1],
        param3: params[2],
        param4: 0.0,
        param5: 0.0,
        param6: 0.0,
        param7: 0.0,
        command,
        target_system,
        target_component: 1,
        confirmation: 0,
    });
    frame_from(MavlinkVersion::V2, 255, 190, &message)
}

/// A command to the daemon (system 1, component 191) from `system_id`.
pub fn command_to_daemon(system_id: u8) -> Vec<u8> {
    let command = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: 0.0,
        param2: 0.0,
        param3: 0.0,
        param4: 0.0,
        param5: 0.0,
        param6: 0.0,
        param7: 0.0,
        command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
        target_system: 1,
        target_component: 191,
        confirmation: 0,
    });
    frame_from(MavlinkVersion::V2, system_id, 1, &command)
}
