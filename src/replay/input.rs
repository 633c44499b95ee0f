//! A [`FlightData`] as the monitor's input: measured and setpoint samples on the vehicle clock.

use rotorfdi_flightlog::{
    AttitudeRecord, ControlSetpointRecord, FlightData, OutputStream, OutputUnit, SetpointRecord,
};
use rotorfdi_residual::attitude::{quaternion_to_euler, wrap_angle};
use rotorfdi_residual::{Attitude, CommandSample, MeasuredSample, SetpointSample};
use rotorfdi_sim::{OutputMap, Px4Mix};
use serde::{Deserialize, Serialize};

use crate::feed::{Sample, merge, seconds};

/// What the conversion found in one stream.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StreamStats {
    /// Samples handed to the monitor.
    pub samples: usize,
    /// Records that carried no attitude in any form and were left out.
    pub without_attitude: usize,
    /// Typical rate, Hz: the inverse of the median interval between samples (robust to gaps
    /// and bursts, unlike count over span). `None` with fewer than two samples.
    pub rate_hz: Option<f64>,
}

/// The conversion's bookkeeping for one flight.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct InputStats {
    /// Measured attitude.
    pub attitude: StreamStats,
    /// Attitude setpoint.
    pub setpoint: StreamStats,
    /// Measured samples that came with gyro body rates (the rest fall back to differencing).
    pub with_body_rates: usize,
    /// Euler setpoints whose yaw was missing (NaN) and was replaced by the measured yaw.
    pub yaw_substituted: usize,
    /// Motor commands (samples: those that mapped onto every rotor).
    #[serde(default)]
    pub commands: StreamStats,
}

/// Where the commands came from and how many records mapped.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CommandsUsed {
    /// The output stream used, e.g. `actuator_motors (control)`, or [`ALLOCATED_SETPOINTS`].
    pub source: Option<String>,
    /// Records of that stream that did not map onto every rotor (a channel missing or NaN).
    pub unmapped: usize,
    /// The commands are thrust shares, not a motor output through the vehicle's thrust curve:
    /// the allocated setpoints are.
    #[serde(default)]
    pub thrust_space: bool,
}

/// The source name of commands allocated from PX4's torque and thrust setpoints.
pub const ALLOCATED_SETPOINTS: &str =
    "vehicle_torque_setpoint + vehicle_thrust_setpoint (allocated through the airframe)";

/// An output stream slower than this is passed over for the allocated setpoints when those are
/// faster: the with-commands models read 50 Hz windows, and a command held over five steps (PX4
/// logs `actuator_motors` at 10 Hz by default) is not what they were trained on.
pub const MIN_OUTPUT_RATE_HZ: f64 = 40.0;

/// The merged sample stream of a flight and what the conversion saw.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightSamples {
    /// Measured and setpoint samples merged by time (measured first on ties, as in
    /// [`crate::feed::sim_samples`]).
    pub samples: Vec<Sample>,
    /// Counts and rates.
    pub stats: InputStats,
    /// The output stream the commands came from, when they were asked for.
    pub commands: CommandsUsed,
}

/// Converts a flight log's records into monitor samples.
///
/// Measured attitude uses the quaternion when the record has one, else its Euler angles; gyro
/// rates ride along when present. Setpoints likewise prefer the quaternion; an Euler setpoint
/// without yaw (MAVLink `NAV_CONTROLLER_OUTPUT` has none) gets the measured yaw interpolated at
/// its time, so the yaw residual of such logs is zero rather than meaningless. Values are passed
/// on unchecked otherwise: deciding what is invalid is the residual pipeline's job, and it counts
/// what it rejects.
pub fn flight_samples(flight: &FlightData) -> FlightSamples {
    let mut stats = InputStats::default();
    let mut measured = Vec::with_capacity(flight.attitude.len());
    for record in &flight.attitude {
        match measured_attitude(record) {
            Some(attitude) => {
                let body_rates = record.rates.map(|r| r.map(f64::from));
                stats.with_body_rates += usize::from(body_rates.is_some());
                measured.push(Sample::Measured(MeasuredSample {
                    time_s: seconds(record.time_us),
                    attitude,
                    body_rates,
                }));
            }
            None => stats.attitude.without_attitude += 1,
        }
    }
    let mut yaw = MeasuredYaw::new(&flight.attitude);
    let mut setpoint = Vec::with_capacity(flight.setpoint.len());
    for record in &flight.setpoint {
        match setpoint_attitude(record, &mut yaw) {
            Some((attitude, substituted)) => {
                stats.yaw_substituted += usize::from(substituted);
                setpoint.push(Sample::Setpoint(SetpointSample {
                    time_s: seconds(record.time_us),
                    attitude,
                    thrust: record.thrust.map(f64::from),
                }));
            }
            None => stats.setpoint.without_attitude += 1,
        }
    }
    stats.attitude.samples = measured.len();
    stats.setpoint.samples = setpoint.len();
    stats.attitude.rate_hz = median_rate_hz(flight.attitude.iter().map(|r| r.time_us));
    stats.setpoint.rate_hz = median_rate_hz(flight.setpoint.iter().map(|r| r.time_us));
    FlightSamples {
        samples: merge(measured, setpoint),
        stats,
        commands: CommandsUsed::default(),
    }
}

/// [`flight_samples`] plus the motor commands of `rotors` rotors, mapped through the airframe's
/// `map` from the first of the log's output streams that covers every rotor on most of its
/// records (normalised motor commands before raw outputs, as the readers order them). With the
/// airframe's PX4 `mix`, a log's torque and thrust setpoints are allocated into commands and
/// used instead when that stream is slower than [`MIN_OUTPUT_RATE_HZ`] (or missing) and they
/// come faster.
pub fn flight_samples_with_commands(
    flight: &FlightData,
    map: &OutputMap,
    mix: Option<&Px4Mix>,
    rotors: usize,
) -> FlightSamples {
    let mut converted = flight_samples(flight);
    let mut buffer = vec![0.0; rotors];
    let output = flight.outputs.iter().find_map(|stream| {
        let (commands, unmapped) = stream_commands(stream, map, &mut buffer);
        (commands.len() > unmapped).then(|| {
            let rate = median_rate_hz(stream.records.iter().map(|r| r.time_us));
            let used = CommandsUsed {
                source: Some(stream.source.clone()),
                unmapped,
                thrust_space: false,
            };
            (commands, used, rate)
        })
    });
    let output_rate = output
        .as_ref()
        .and_then(|(_, _, rate)| *rate)
        .unwrap_or(0.0);
    let allocated = mix
        .filter(|mix| mix.rotor_count() == rotors && output_rate < MIN_OUTPUT_RATE_HZ)
        .and_then(|mix| {
            let (commands, unmapped) =
                allocated_commands(&flight.control_setpoints, mix, &mut buffer);
            let rate = median_rate_hz(flight.control_setpoints.iter().map(|r| r.time_us));
            let used = CommandsUsed {
                source: Some(ALLOCATED_SETPOINTS.to_string()),
                unmapped,
                thrust_space: true,
            };
            (commands.len() > unmapped && rate.unwrap_or(0.0) > output_rate)
                .then_some((commands, used, rate))
        });
    if let Some((commands, used, rate)) = allocated.or(output) {
        converted.stats.commands = StreamStats {
            samples: commands.len(),
            without_attitude: 0,
            rate_hz: rate,
        };
        converted.commands = used;
        let samples = std::mem::take(&mut converted.samples);
        converted.samples = merge(samples, commands);
    }
    converted
}

/// The setpoints allocated into command samples (those that allocate), and how many did not.
fn allocated_commands(
    records: &[ControlSetpointRecord],
    mix: &Px4Mix,
    out: &mut [f64],
) -> (Vec<Sample>, usize) {
    command_samples(records, out, |record, out| {
        let torque = record.torque.map(f64::from);
        let filled = mix.commands(torque, record.thrust.map(f64::from), out);
        filled.then_some(record.time_us)
    })
}

/// The stream's records as command samples (those that map), and how many did not.
fn stream_commands(
    stream: &OutputStream,
    map: &OutputMap,
    out: &mut [f64],
) -> (Vec<Sample>, usize) {
    let pwm = match stream.unit {
        OutputUnit::Normalized => Some(false),
        OutputUnit::Pwm => Some(true),
        OutputUnit::Detect => None,
    };
    command_samples(&stream.records, out, |record, out| {
        map.commands(&record.values, pwm, out)
            .then_some(record.time_us)
    })
}

/// One command sample per record that `fill` turns into every rotor's command (it writes them
/// into `out` and returns the record's time), and how many it could not.
fn command_samples<R>(
    records: &[R],
    out: &mut [f64],
    mut fill: impl FnMut(&R, &mut [f64]) -> Option<u64>,
) -> (Vec<Sample>, usize) {
    let mut unmapped = 0;
    let mut samples = Vec::with_capacity(records.len());
    for record in records {
        let sample =
            fill(record, out).and_then(|time_us| CommandSample::new(seconds(time_us), out).ok());
        match sample {
            Some(c) => samples.push(Sample::Commands(c)),
            None => unmapped += 1,
        }
    }
    (samples, unmapped)
}

fn quaternion(q: [f32; 4]) -> Attitude {
    Attitude::Quaternion(q.map(f64::from))
}

fn measured_attitude(record: &AttitudeRecord) -> Option<Attitude> {
    match (record.q, record.euler) {
        (Some(q), _) => Some(quaternion(q)),
        (None, Some([roll, pitch, yaw])) => Some(Attitude::Euler {
            roll: f64::from(roll),
            pitch: f64::from(pitch),
            yaw: f64::from(yaw),
        }),
        (None, None) => None,
    }
}

/// The setpoint's attitude and whether its yaw was substituted.
fn setpoint_attitude(record: &SetpointRecord, yaw: &mut MeasuredYaw) -> Option<(Attitude, bool)> {
    match (record.q, record.euler) {
        (Some(q), _) => Some((quaternion(q), false)),
        (None, Some([roll, pitch, yaw_sp])) => {
            let (yaw_sp, substituted) = if yaw_sp.is_nan() {
                // No measured attitude at all leaves the NaN in place: the pipeline rejects it.
                (yaw.at(record.time_us).unwrap_or(f64::NAN), true)
            } else {
                (f64::from(yaw_sp), false)
            };
            Some((
                Attitude::Euler {
                    roll: f64::from(roll),
                    pitch: f64::from(pitch),
                    yaw: yaw_sp,
                },
                substituted,
            ))
        }
        (None, None) => None,
    }
}

/// Measured yaw interpolated at increasing query times (one forward pass over the records).
struct MeasuredYaw<'a> {
    records: &'a [AttitudeRecord],
    /// Index of the first record after the previous query time.
    next: usize,
}

impl<'a> MeasuredYaw<'a> {
    fn new(records: &'a [AttitudeRecord]) -> Self {
        MeasuredYaw { records, next: 0 }
    }

    fn yaw_of(record: &AttitudeRecord) -> Option<f64> {
        match (record.q, record.euler) {
            (_, Some(euler)) if euler[2].is_finite() => Some(f64::from(euler[2])),
            (Some(q), _) => {
                let yaw = quaternion_to_euler(q.map(f64::from))[2];
                yaw.is_finite().then_some(yaw)
            }
            _ => None,
        }
    }

    /// Yaw at `time_us`: linear between the bracketing records (along the shorter way round),
    /// the nearest record's outside them. Queries must not go back in time for the cursor to
    /// stay linear; an earlier query is still answered correctly, only slower.
    fn at(&mut self, time_us: u64) -> Option<f64> {
        if self
            .next
            .checked_sub(1)
            .and_then(|i| self.records.get(i))
            .is_some_and(|r| r.time_us > time_us)
        {
            self.next = 0;
        }
        while self
            .records
            .get(self.next)
            .is_some_and(|r| r.time_us <= time_us)
        {
            self.next += 1;
        }
        let before = self.next.checked_sub(1).and_then(|i| self.records.get(i));
        let after = self.records.get(self.next);
        match (before, after) {
            (Some(a), Some(b)) => {
                let (ya, yb) = (Self::yaw_of(a)?, Self::yaw_of(b)?);
                let span = (b.time_us - a.time_us) as f64;
                let fraction = (time_us - a.time_us) as f64 / span;
                Some(wrap_angle(ya + fraction * wrap_angle(yb - ya)))
            }
            (Some(only), None) | (None, Some(only)) => Self::yaw_of(only),
            (None, None) => None,
        }
    }
}

/// Inverse of the median positive interval between consecutive timestamps.
pub fn median_rate_hz(times_us: impl Iterator<Item = u64>) -> Option<f64> {
    let mut previous: Option<u64> = None;
    let mut intervals: Vec<u64> = Vec::new();
    for t in times_us {
        if let Some(p) = previous
            && t > p
        {
            intervals.push(t - p);
        }
        previous = Some(t);
    }
    if intervals.is_empty() {
        return None;
    }
    let middle = intervals.len() / 2;
    let (_, median, _) = intervals.select_nth_unstable(middle);
    Some(1e6 / *median as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rotorfdi_flightlog::LogFormat;

    fn attitude(time_us: u64, yaw: f32) -> AttitudeRecord {
        AttitudeRecord {
            time_us,
            q: None,
            euler: Some([0.0, 0.0, yaw]),
            rates: None,
        }
    }

    fn flight(attitude: Vec<AttitudeRecord>, setpoint: Vec<SetpointRecord>) -> FlightData {
        FlightData {
            attitude,
            setpoint,
            ..FlightData::new(LogFormat::Tlog)
        }
    }

    #[test]
    fn nan_yaw_is_the_measured_yaw_interpolated_the_short_way_round() {
        let data = flight(
            vec![attitude(1_000_000, 3.0), attitude(1_100_000, -3.0)],
            vec![SetpointRecord {
                time_us: 1_050_000,
                q: None,
                euler: Some([0.1, -0.2, f32::NAN]),
                thrust: None,
            }],
        );
        let converted = flight_samples(&data);
        assert_eq!(converted.stats.yaw_substituted, 1);
        let Some(Sample::Setpoint(sp)) = converted
            .samples
            .iter()
            .find(|s| matches!(s, Sample::Setpoint(_)))
        else {
            panic!("no setpoint sample")
        };
        let Attitude::Euler { roll, pitch, yaw } = sp.attitude else {
            panic!("expected Euler")
        };
        assert!((roll - 0.1).abs() < 1e-6 && (pitch + 0.2).abs() < 1e-6);
        // Halfway from 3.0 to -3.0 across ±π is ±π, not 0.
        assert!((yaw.abs() - std::f64::consts::PI).abs() < 1e-5, "{yaw}");
    }

    #[test]
    fn quaternion_wins_over_euler_and_records_without_attitude_are_counted() {
        let q = [0.9, 0.1, 0.0, 0.0];
        let data = flight(
            vec![
                AttitudeRecord {
                    time_us: 10,
                    q: Some(q),
                    euler: Some([1.0, 1.0, 1.0]),
                    rates: Some([0.1, 0.2, 0.3]),
                },
                AttitudeRecord {
                    time_us: 20,
                    q: None,
                    euler: None,
                    rates: None,
                },
            ],
            vec![SetpointRecord {
                time_us: 10,
                q: Some(q),
                euler: None,
                thrust: None,
            }],
        );
        let converted = flight_samples(&data);
        assert_eq!(converted.stats.attitude.samples, 1);
        assert_eq!(converted.stats.attitude.without_attitude, 1);
        assert_eq!(converted.stats.with_body_rates, 1);
        assert_eq!(converted.stats.yaw_substituted, 0);
        // Measured first on equal times.
        assert!(matches!(converted.samples[0], Sample::Measured(m)
            if m.attitude == Attitude::Quaternion(q.map(f64::from))
            && m.body_rates == Some([0.1f32, 0.2, 0.3].map(f64::from))));
        assert!(matches!(converted.samples[1], Sample::Setpoint(_)));
    }

    #[test]
    fn median_rate_ignores_a_gap_and_repeated_times() {
        let times = [0, 20_000, 40_000, 40_000, 60_000, 2_000_000, 2_020_000];
        let rate = median_rate_hz(times.into_iter()).unwrap();
        assert!((rate - 50.0).abs() < 1e-9, "{rate}");
        assert_eq!(median_rate_hz([5].into_iter()), None);
    }
}
