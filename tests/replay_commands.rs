//! Motor commands through a log: a simulated flight's MCAP carries its outputs, replay maps them
//! through the airframe onto every rotor, and the commands that reach the monitor are the ones
//! the flight published.

use crate::replay_support;

use std::io::Cursor;

use replay_support::*;
use rotorfdi::feed::{Sample, seconds, sim_samples_with_commands};
use rotorfdi::replay::flight_samples_with_commands;
use rotorfdi_flightlog::read_flight;
use rotorfdi_sim::OutputMap;

#[test]
fn a_sim_log_replays_the_commands_the_flight_published() {
    let flight = orbit_with_stop(5, 12.0, 3);
    let bytes = rotorfdi_sim::log::write_mcap(&flight, Cursor::new(Vec::new()))
        .unwrap()
        .into_inner();
    let data = read_flight(&bytes).unwrap();
    // actuator_motors has 12 slots, so for 16 rotors the 16-wide actuator_outputs is used.
    assert_eq!(data.outputs.len(), 2);
    let converted = flight_samples_with_commands(&data, &OutputMap::default(), None, 16);
    assert_eq!(
        converted.commands.source.as_deref(),
        Some("/fmu/out/actuator_outputs (output)")
    );
    let from_log: Vec<(f64, Vec<f32>)> = converted
        .samples
        .iter()
        .filter_map(|s| match s {
            Sample::Commands(c) => Some((c.time_s, c.commands().to_vec())),
            _ => None,
        })
        .collect();
    let in_memory: Vec<(f64, Vec<f32>)> = sim_samples_with_commands(&flight)
        .iter()
        .filter_map(|s| match s {
            Sample::Commands(c) => Some((c.time_s, c.commands().to_vec())),
            _ => None,
        })
        .collect();
    assert_eq!(from_log.len(), flight.motors.len());
    assert_eq!(from_log, in_memory, "bit for bit through the log");
    assert_eq!(converted.stats.commands.samples, flight.motors.len());
    assert_eq!(from_log[0].0, seconds(flight.motors[0].timestamp_us));
}

#[test]
fn a_rewired_airframe_reads_each_rotor_from_its_own_channel() {
    let flight = orbit_with_stop(5, 12.0, 4);
    let bytes = rotorfdi_sim::log::write_mcap(&flight, Cursor::new(Vec::new()))
        .unwrap()
        .into_inner();
    let data = read_flight(&bytes).unwrap();
    // Motor 1 on output 16, motor 16 on output 1, the rest straight.
    let mut channels: Vec<usize> = (1..=16).collect();
    channels.swap(0, 15);
    let map = OutputMap {
        channels,
        ..OutputMap::default()
    };
    let converted = flight_samples_with_commands(&data, &map, None, 16);
    let first = converted
        .samples
        .iter()
        .find_map(|s| match s {
            Sample::Commands(c) => Some(c.commands().to_vec()),
            _ => None,
        })
        .unwrap();
    let published = &flight.motors[0].commands;
    assert_eq!(first[0], published[15] as f32);
    assert_eq!(first[15], published[0] as f32);
    assert_eq!(first[3], published[3] as f32);
}
