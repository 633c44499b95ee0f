//! Turning flights into the sample stream every front end feeds the [`Monitor`] with.
//!
//! A sim flight (in memory) and a flight log (read from a file) both become one time-ordered
//! sequence of measured and setpoint samples on the vehicle clock; [`drive`] pushes such a
//! sequence through a monitor exactly as the live daemon pushes decoded packets.

use rotorfdi_residual::{Attitude, CommandSample, MeasuredSample, SetpointSample};
use rotorfdi_sim::Flight;
use rotorfdi_sim::flight::{self, Published};

use crate::{Monitor, MonitorEvent};

/// One input sample, either stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sample {
    /// Measured attitude (with gyro rates when the source has them).
    Measured(MeasuredSample),
    /// Attitude setpoint.
    Setpoint(SetpointSample),
    /// Motor commands, rotor 1 first (optional; see [`Monitor::with_commands`]).
    Commands(CommandSample),
}

impl Sample {
    /// The sample's time on the vehicle clock, seconds.
    pub fn time_s(&self) -> f64 {
        match self {
            Sample::Measured(m) => m.time_s,
            Sample::Setpoint(s) => s.time_s,
            Sample::Commands(c) => c.time_s,
        }
    }
}

/// Vehicle-clock seconds of a µs timestamp.
pub fn seconds(timestamp_us: u64) -> f64 {
    timestamp_us as f64 * 1e-6
}

/// The samples a simulated flight published, motor commands included, merged in time order
/// (measured, then setpoint, then commands on ties: the order of one control cycle).
pub fn sim_samples_with_commands(flight: &Flight) -> Vec<Sample> {
    merge(sim_samples(flight), sim_command_samples(flight))
}

/// The motor commands a simulated flight published, as samples in time order.
pub fn sim_command_samples(flight: &Flight) -> Vec<Sample> {
    flight.motors.iter().filter_map(motors_sample).collect()
}

/// The attitude and setpoint samples a simulated flight published, merged in time order
/// (measured first on ties, as an estimator publishes before the controller that consumes it).
pub fn sim_samples(flight: &Flight) -> Vec<Sample> {
    let measured = flight.attitude.iter().map(attitude_sample);
    let setpoint = flight.setpoint.iter().map(setpoint_sample);
    merge(measured.collect(), setpoint.collect())
}

/// One message a running simulation published ([`rotorfdi_sim::Simulation::drain`]) as a
/// sample: a closed loop (the vehicle reacting to the monitor's decisions) feeds these as
/// they come. Motor commands the pipeline cannot take (more rotors than it holds) are none.
pub fn published_sample(published: &Published) -> Option<Sample> {
    match published {
        Published::Attitude(a) => Some(attitude_sample(a)),
        Published::Setpoint(s) => Some(setpoint_sample(s)),
        Published::Motors(m) => motors_sample(m),
    }
}

fn attitude_sample(a: &flight::AttitudeSample) -> Sample {
    Sample::Measured(MeasuredSample {
        time_s: seconds(a.timestamp_us),
        attitude: Attitude::Quaternion(a.q),
        body_rates: Some(a.rates),
    })
}

fn setpoint_sample(s: &flight::SetpointSample) -> Sample {
    Sample::Setpoint(SetpointSample {
        time_s: seconds(s.timestamp_us),
        attitude: Attitude::Quaternion(s.q_d),
        thrust: Some(s.collective_thrust()),
    })
}

fn motors_sample(m: &flight::MotorSample) -> Option<Sample> {
    CommandSample::new(seconds(m.timestamp_us), &m.commands)
        .ok()
        .map(Sample::Commands)
}

/// Merges two time-ordered streams into one, stable (left first on equal times).
pub fn merge(left: Vec<Sample>, right: Vec<Sample>) -> Vec<Sample> {
    let mut out = Vec::with_capacity(left.len() + right.len());
    let (mut l, mut r) = (left.into_iter().peekable(), right.into_iter().peekable());
    loop {
        let take_left = match (l.peek(), r.peek()) {
            (Some(a), Some(b)) => a.time_s() <= b.time_s(),
            (Some(_), None) => true,
            (None, Some(_)) => false,
            (None, None) => break,
        };
        out.extend(if take_left { l.next() } else { r.next() });
    }
    out
}

/// Pushes one sample and hands every event it caused to `on_event`.
pub fn push(monitor: &mut Monitor, sample: &Sample, mut on_event: impl FnMut(MonitorEvent)) {
    match sample {
        Sample::Measured(m) => monitor.push_measured(m),
        Sample::Setpoint(s) => monitor.push_setpoint(s),
        Sample::Commands(c) => monitor.push_commands(c),
    }
    while let Some(event) = monitor.poll() {
        on_event(event);
    }
}

/// Pushes every sample in order and hands every event to `on_event`.
pub fn drive<'a>(
    monitor: &mut Monitor,
    samples: impl IntoIterator<Item = &'a Sample>,
    mut on_event: impl FnMut(MonitorEvent),
) {
    for sample in samples {
        push(monitor, sample, &mut on_event);
    }
}
