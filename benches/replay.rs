//! Replay speed: flight-log bytes in, `rotorfdi replay`'s whole pipeline
//! ([`replay_bytes`]: read the log, convert to samples, run the shipped detector's monitor
//! over every sample, build the summary), in samples per second and × real time.
//!
//! The logs are written in the setup from simulated orbit flights of the reference airframe,
//! one fault-free and one with motor 8 stopping at 15 s, each in two formats:
//!
//! * MCAP, by the simulator's own log writer ([`rotorfdi_sim::log::write_mcap`]), the PX4 ROS 2
//!   layouts at the flight's randomized publication rates;
//! * a MAVLink tlog, from the simulator speaking MAVLink ([`SimVehicle`], frames encoded by the
//!   daemon's [`FrameEncoder`](rotorfdi::link::FrameEncoder)) with `ATTITUDE` and
//!   `ATTITUDE_TARGET` requested at 50 Hz; each frame is stored behind the tlog record's
//!   big-endian UNIX-µs timestamp.
//!
//! The `split` group times the stages of the fault-free MCAP replay one by one (reading,
//! conversion, the monitor loop, and the region model alone on the same residuals, computed the
//! way the shipped detector computes it), so the
//! table printed at the end says where the time goes. Stages are compared by their fastest
//! samples; a negative remainder (noise) shows as 0.
//!
//! `cargo bench --bench replay`; about two minutes.

mod support;

use std::io::Cursor;
use std::time::{Duration, SystemTime};

use criterion::{Criterion, Throughput, criterion_group};
use mavlink::{MavHeader, MavlinkVersion};
use rotorfdi::Monitor;
use rotorfdi::feed::Sample;
use rotorfdi::link::{SimVehicle, encode_frame, protocol, publish_at_internal_rate};
use rotorfdi::replay::{ReplayOptions, flight_samples, replay, replay_bytes};
use rotorfdi_flightlog::read_flight;
use rotorfdi_lstm::{Model, StaggeredStreams};
use rotorfdi_residual::{PipelineEvent, ResidualPipeline, Window};
use rotorfdi_sim::{Fault, Flight, Scenario, SimOptions, Simulation};
use support::{GRID_HZ, human_ns, measured, orbit_flight, reference_airframe, root};

const FAULT_MOTOR: usize = 8;
const FAULT_S: f64 = 15.0;
/// Stream rate requested from the MAVLink vehicle for the tlog, Hz.
const TLOG_STREAM_HZ: f64 = 50.0;
/// 2026-01-01 in UNIX µs: the ground station's clock in the tlog records.
const TLOG_T0_US: u64 = 1_767_225_600_000_000;
/// How far the vehicle flies between collecting its frames, s (the record-time resolution).
const TLOG_TICK_S: f64 = 0.005;

/// One log to replay, with what it holds.
struct Log {
    name: &'static str,
    bytes: Vec<u8>,
    samples: usize,
    span_s: f64,
}

impl Log {
    fn new(name: &'static str, bytes: Vec<u8>) -> Log {
        let flight = read_flight(&bytes).expect("the log reads back");
        let samples = flight_samples(&flight).samples;
        let span_s = match (samples.first(), samples.last()) {
            (Some(a), Some(b)) => b.time_s() - a.time_s(),
            _ => 0.0,
        };
        Log {
            name,
            bytes,
            samples: samples.len(),
            span_s,
        }
    }
}

fn mcap_of(flight: &Flight) -> Vec<u8> {
    rotorfdi_sim::log::write_mcap(flight, Cursor::new(Vec::new()))
        .expect("write mcap")
        .into_inner()
}

/// A tlog of the orbit flown by the simulator as a MAVLink vehicle.
fn tlog_of(faults: Vec<Fault>, seed: u64) -> Vec<u8> {
    let mut scenario =
        Scenario::from_file(&root().join("sim/scenarios/orbit.toml")).expect("scenario");
    publish_at_internal_rate(&mut scenario);
    let sim = Simulation::new(
        &reference_airframe(),
        &scenario,
        faults,
        seed,
        SimOptions::default(),
    )
    .expect("simulation");
    let mut vehicle = SimVehicle::new(sim, 1).expect("vehicle");
    let ground_station = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    for message_id in [protocol::ATTITUDE_ID, protocol::ATTITUDE_TARGET_ID] {
        let request =
            protocol::set_message_interval(1, 1, message_id, (1e6 / TLOG_STREAM_HZ) as f32);
        let frame = encode_frame(MavlinkVersion::V2, ground_station, &request).expect("frame");
        vehicle.receive_datagram(&frame);
    }
    let mut bytes = Vec::new();
    while !vehicle.finished() {
        vehicle.advance_to(vehicle.flight_time_s() + TLOG_TICK_S);
        let record_us = TLOG_T0_US + (vehicle.flight_time_s() * 1e6).round() as u64;
        let outbox = vehicle.outbox();
        for frame in outbox.frames.drain(..) {
            bytes.extend_from_slice(&record_us.to_be_bytes());
            bytes.extend_from_slice(&frame);
        }
        outbox.events.clear();
    }
    bytes
}

fn logs() -> Vec<Log> {
    let fault_free = orbit_flight(vec![], 11);
    let failure = orbit_flight(vec![Fault::stop(FAULT_MOTOR, FAULT_S)], 12);
    vec![
        Log::new("mcap_fault_free", mcap_of(&fault_free)),
        Log::new("mcap_motor8_failure", mcap_of(&failure)),
        Log::new("tlog_fault_free", tlog_of(vec![], 11)),
        Log::new(
            "tlog_motor8_failure",
            tlog_of(vec![Fault::stop(FAULT_MOTOR, FAULT_S)], 12),
        ),
    ]
}

fn replay_speed(c: &mut Criterion) {
    let monitor = support::shipped_monitor();
    let logs = logs();
    let mut group = c.benchmark_group("replay");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for log in &logs {
        group.throughput(Throughput::Elements(log.samples as u64));
        group.bench_function(log.name, |b| {
            b.iter(|| {
                replay_bytes(log.name, &log.bytes, &monitor, ReplayOptions::default())
                    .expect("replay")
            })
        });
    }
    group.finish();

    let log = &logs[0];
    let mut group = c.benchmark_group("split");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    group.bench_function("read", |b| {
        b.iter(|| read_flight(&log.bytes).expect("read"))
    });
    let flight = read_flight(&log.bytes).expect("read");
    group.bench_function("convert", |b| b.iter(|| flight_samples(&flight)));
    let samples = flight_samples(&flight).samples;
    group.bench_function("monitor_loop", |b| b.iter(|| replay(&monitor, &samples)));
    let events = pipeline_events(&monitor, &samples);
    let mut region = RegionRuns::of(&monitor);
    group.bench_function("region_lstm", |b| b.iter(|| region.run(&events)));
    group.finish();
}

/// The residual pipeline's output for `samples`, collected once.
fn pipeline_events(monitor: &Monitor, samples: &[Sample]) -> Vec<PipelineEvent> {
    let mut pipeline = ResidualPipeline::new(*monitor.pipeline_config()).expect("pipeline");
    let mut events = Vec::new();
    for sample in samples {
        match sample {
            Sample::Measured(m) => pipeline.push_measured(m),
            Sample::Setpoint(s) => pipeline.push_setpoint(s),
            Sample::Commands(c) => pipeline.push_commands(c),
        }
        events.extend(std::iter::from_fn(|| pipeline.poll()));
    }
    events
}

/// The region model's share of the detector's work alone, done the way the shipped detector
/// does it on the same residuals: with staggered streams (`region_stream_spacing` > 0) every
/// step advances the streams; with the window mode every step once ready (every model's window
/// full) re-runs the whole window (`region_every` = 1 in the shipped thresholds).
struct RegionRuns {
    model: Model,
    window: Window,
    streams: Option<StaggeredStreams>,
    steps_to_ready: usize,
}

impl RegionRuns {
    fn of(monitor: &Monitor) -> RegionRuns {
        let detector = monitor.detector();
        let model = detector.region_model().clone();
        let spacing = detector.config().region_stream_spacing as usize;
        RegionRuns {
            window: support::window_of(&model),
            streams: (spacing > 0)
                .then(|| StaggeredStreams::new(&model, model.meta().window, spacing)),
            model,
            steps_to_ready: detector.steps_to_ready(),
        }
    }

    /// What the region model computes: "staggered streams, k = ..." or "window re-runs".
    fn mode(&self) -> String {
        match &self.streams {
            Some(s) => format!(
                "staggered streams (k = {}, {} LSTM steps per residual step)",
                s.spacing(),
                s.steps_per_row()
            ),
            None => format!("a {}-step window re-run per step", self.model.meta().window),
        }
    }

    /// Returns the number of classifications.
    fn run(&mut self, events: &[PipelineEvent]) -> usize {
        self.window.reset();
        if let Some(streams) = &mut self.streams {
            streams.reset();
        }
        let (mut runs, mut since_reset) = (0, 0);
        for event in events {
            match event {
                PipelineEvent::Step(step) => {
                    self.window.push(step);
                    since_reset += 1;
                    if let (Some(streams), Some(row)) =
                        (&mut self.streams, self.window.latest_row())
                    {
                        let output = streams.push(&self.model, row);
                        runs += usize::from(matches!(output, Ok(Some(_))));
                        continue;
                    }
                    if since_reset < self.steps_to_ready {
                        continue;
                    }
                    if let Some(window) = self.window.as_contiguous() {
                        runs += usize::from(self.model.classify_window(window).is_ok());
                    }
                }
                PipelineEvent::SegmentReset { .. } => {
                    self.window.reset();
                    if let Some(streams) = &mut self.streams {
                        streams.reset();
                    }
                    since_reset = 0;
                }
            }
        }
        runs
    }
}

fn print_table(since: SystemTime) {
    let monitor = support::shipped_monitor();
    let logs = logs();
    println!();
    println!(
        "## Replay, shipped weights, one core (criterion: median, fastest sample in brackets)"
    );
    println!();
    println!(
        "| log | flight s | samples | steps | region runs | locator runs | time | samples/s | x real time |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for log in &logs {
        let done =
            replay_bytes(log.name, &log.bytes, &monitor, ReplayOptions::default()).expect("replay");
        let counters = done.replay.as_ref().map(|r| r.counters).unwrap_or_default();
        let timing = measured("replay", log.name, "", since);
        let both = |format: &dyn Fn(f64) -> String| {
            timing.map_or("not measured".to_string(), |t| {
                format!("{} ({})", format(t.median_ns), format(t.fastest_ns))
            })
        };
        println!(
            "| {} | {:.1} | {} | {} | {} | {} | {} | {} | {} |",
            log.name,
            log.span_s,
            log.samples,
            counters.steps,
            counters.region_runs,
            counters.locator_runs,
            both(&human_ns),
            both(&|ns| format!("{:.0}", log.samples as f64 / (ns * 1e-9))),
            both(&|ns| format!("{:.0}", log.span_s / (ns * 1e-9))),
        );
    }

    // Stages compared by their fastest samples: each was timed at a different moment of a
    // shared machine's load, and the fastest sample is the one least inflated by it.
    let log = &logs[0];
    let done =
        replay_bytes(log.name, &log.bytes, &monitor, ReplayOptions::default()).expect("replay");
    let counters = done.replay.as_ref().map(|r| r.counters).unwrap_or_default();
    let fastest = |group: &str, name: &str| measured(group, name, "", since).map(|t| t.fastest_ns);
    let total = fastest("replay", log.name);
    let (read, convert, monitor_loop, region_lstm) = (
        fastest("split", "read"),
        fastest("split", "convert"),
        fastest("split", "monitor_loop"),
        fastest("split", "region_lstm"),
    );
    let mut region = RegionRuns::of(&monitor);
    let runs = region.run(&pipeline_events(
        &monitor,
        &flight_samples(&done.flight).samples,
    ));
    println!();
    println!(
        "### Where the time goes: {} ({:.1} s, {} steps at {GRID_HZ} Hz), fastest samples",
        log.name, log.span_s, counters.steps
    );
    println!();
    println!("| stage | time | share of the whole replay |");
    println!("|---|---|---|");
    let share = |part: Option<f64>| match (part, total) {
        (Some(p), Some(t)) => format!("{:.1} %", 100.0 * p / t),
        _ => "-".into(),
    };
    let row = |name: &str, value: Option<f64>| {
        println!(
            "| {name} | {} | {} |",
            value.map_or("not measured".into(), human_ns),
            share(value)
        );
    };
    row("whole replay_bytes", total);
    row("read the log (read_flight)", read);
    row("convert to samples (flight_samples)", convert);
    row("monitor loop (replay)", monitor_loop);
    row(
        &format!(
            "- of which the region LSTM alone, {} over the same residuals: {runs} \
             outputs ({} each)",
            region.mode(),
            region_lstm.map_or("?".into(), |t| human_ns(t / runs.max(1) as f64))
        ),
        region_lstm,
    );
    row(
        "- of which everything else (pipeline, windows, voting, trace)",
        monitor_loop.zip(region_lstm).map(|(m, r)| (m - r).max(0.0)),
    );
    let rest = match (total, read, convert, monitor_loop) {
        (Some(t), Some(r), Some(c), Some(m)) => Some(t - r - c - m),
        _ => None,
    };
    row("summary (the difference)", rest);
    println!();
    println!("x real time = flight seconds / replay wall time; the goal is >= 2000x.");
}

criterion_group!(benches, replay_speed);

fn main() {
    let since = SystemTime::now();
    benches();
    Criterion::default().configure_from_args().final_summary();
    print_table(since);
}
