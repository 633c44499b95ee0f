//! The motor outputs on the live link: `ACTUATOR_OUTPUT_STATUS` (PX4, up to 32) or
//! `SERVO_OUTPUT_RAW` (eight or sixteen per port), mapped through the airframe's `[outputs]` table into
//! per-rotor commands for the monitor's with-commands set and its severity estimate. Only
//! requested, and only read, when the monitor reads commands ([`crate::Monitor::reads_commands`]).
//!
//! `SERVO_OUTPUT_RAW` carries eight outputs per message, or sixteen with its MAVLink 2
//! extension; the stream counts as sixteen wide from the first message that fills the
//! extension ([`rotorfdi_flightlog::ServoPortWidth`]: ArduPilot sends 1–16 on port 0, PX4 MAIN
//! and AUX eight each). A sample is pushed once every rotor's channel of the same instant has
//! arrived (ports of one instant share `time_usec`).
//! Its `time_usec` is 32 bits of µs since boot and wraps every 71 minutes: it is placed at
//! the wrap nearest the vehicle clock the attitude stream keeps. `ACTUATOR_OUTPUT_STATUS`
//! wins once seen (it is complete in one message), as `ATTITUDE_QUATERNION` wins over
//! `ATTITUDE`.

use mavlink::dialects::common::{ACTUATOR_OUTPUT_STATUS_DATA, SERVO_OUTPUT_RAW_DATA};
use rotorfdi_flightlog::ServoPortWidth;
use rotorfdi_residual::{CommandSample, MAX_COMMANDS};

use super::DaemonCore;

/// Which output message feeds the commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum OutputSource {
    /// `ACTUATOR_OUTPUT_STATUS`.
    ActuatorStatus,
    /// `SERVO_OUTPUT_RAW`.
    ServoRaw,
}

impl OutputSource {
    pub(super) fn name(self) -> &'static str {
        match self {
            OutputSource::ActuatorStatus => "ACTUATOR_OUTPUT_STATUS",
            OutputSource::ServoRaw => "SERVO_OUTPUT_RAW",
        }
    }
}

/// The outputs of one instant being assembled, fixed-size (the hot path does not allocate).
#[derive(Debug, Clone)]
pub(super) struct OutputAssembly {
    time_us: Option<u64>,
    values: [f32; MAX_COMMANDS],
    commands: [f64; MAX_COMMANDS],
    servo_width: ServoPortWidth,
}

impl OutputAssembly {
    pub(super) fn new() -> Self {
        Self {
            time_us: None,
            values: [f32::NAN; MAX_COMMANDS],
            commands: [0.0; MAX_COMMANDS],
            servo_width: ServoPortWidth::default(),
        }
    }
}

impl DaemonCore {
    pub(super) fn on_actuator_status(&mut self, now: f64, m: &ACTUATOR_OUTPUT_STATUS_DATA) {
        if !self.monitor.reads_commands() {
            return;
        }
        self.output_source = Some(OutputSource::ActuatorStatus);
        let assembly = &mut self.outputs;
        for (i, (slot, &v)) in assembly.values.iter_mut().zip(&m.actuator).enumerate() {
            *slot = if m.active & (1 << i) != 0 {
                v
            } else {
                f32::NAN
            };
        }
        assembly.time_us = Some(m.time_usec);
        self.push_outputs(now, m.time_usec, None);
    }

    pub(super) fn on_servo_output(&mut self, now: f64, m: &SERVO_OUTPUT_RAW_DATA) {
        if !self.monitor.reads_commands()
            || self.output_source == Some(OutputSource::ActuatorStatus)
        {
            return;
        }
        self.output_source = Some(OutputSource::ServoRaw);
        let estimate_us = self.latest_vehicle_ms.map(|ms| u64::from(ms) * 1000);
        let time_us = rotorfdi_flightlog::unwrap_wrapped_us(m.time_usec, estimate_us);
        let assembly = &mut self.outputs;
        assembly.servo_width.observe(m);
        // A port beyond the buffer is not ours to place.
        if (usize::from(m.port) + 1) * assembly.servo_width.outputs() > MAX_COMMANDS {
            return;
        }
        if assembly.time_us != Some(time_us) {
            assembly.values.fill(f32::NAN);
            assembly.time_us = Some(time_us);
        }
        rotorfdi_flightlog::place_servo_outputs(m, assembly.servo_width, &mut assembly.values);
        self.push_outputs(now, time_us, Some(true));
    }

    /// Maps the assembled outputs onto the rotors and pushes them once every rotor has one.
    fn push_outputs(&mut self, now: f64, time_us: u64, pwm: Option<bool>) {
        let rotors = self.monitor.detector().partition().rotor_count;
        let assembly = &mut self.outputs;
        let out = &mut assembly.commands[..rotors.min(MAX_COMMANDS)];
        if !self
            .monitor
            .output_map()
            .commands(&assembly.values, pwm, out)
        {
            return;
        }
        let Ok(sample) = CommandSample::new(time_us as f64 * 1e-6, out) else {
            return;
        };
        // One instant is pushed once, whatever arrives for it later.
        assembly.time_us = None;
        assembly.values.fill(f32::NAN);
        self.commands_rate.record(now);
        if self.identity.refused() {
            self.counters.withheld_samples += 1;
            return;
        }
        self.counters.command_samples += 1;
        self.monitor.push_commands(&sample);
        self.after_sample(now);
    }
}
