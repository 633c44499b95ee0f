//! The detector cascade per 50 Hz residual step, and its parts alone.
//!
//! * `monitor/fault_free` and `monitor/motor8_failure`: the shipped detector (`weights/`, the
//!   reference airframe, built as `rotorfdi` builds it) in its [`Monitor`], fed a whole
//!   simulated orbit flight sample by sample and polled after every push, as every front end
//!   does. In the fault-free flight the region model runs on every step; in the failure flight
//!   (motor 8 stops at 15 s) the locator runs once the region is confirmed, until the decision
//!   latches the detector, after which nothing is classified. Throughput is in residual steps.
//!   The `_window` variants are the same detector with `region_stream_spacing` 0 (the whole
//!   region window re-run on every step) beside the shipped staggered streams. The `_commands`
//!   variants stream the flight's motor commands too: the with-commands set (`weights/commands`)
//!   decides, while the attitude set keeps running beside it as the fallback, so they cost
//!   both sets (their counts are the deciding set's), and the torque balance
//!   (`fault_free_commands_no_balance` leaves it out).
//! * `pipeline/resample`: the residual pipeline alone (resampling to the 50 Hz grid, residuals)
//!   over the fault-free flight.
//! * `window/push_region`, `window/push_locator`: one step into a model-input window.
//!
//! At the end a table gives µs per 50 Hz step and the real-time factor from criterion's
//! measured medians and fastest samples.
//!
//! `cargo bench --bench cascade`; about a minute.

mod support;

use std::time::{Duration, SystemTime};

use criterion::{BatchSize, Criterion, Throughput, criterion_group};
use rotorfdi::Monitor;
use rotorfdi::detector::DetectorConfig;
use rotorfdi::feed::{Sample, drive};
use rotorfdi_residual::{ResidualPipeline, ResidualStep};
use rotorfdi_sim::Fault;
use support::{
    FlightInput, GRID_HZ, Timing, human_ns, measured, orbit_flight, shipped_monitor, window_of,
};

const FAULT_MOTOR: usize = 8;
const FAULT_S: f64 = 15.0;

/// What one drive of a flight through a fresh monitor did.
struct Drive {
    steps: u64,
    region_runs: u64,
    locator_runs: u64,
    lstm_steps: u64,
    decisions: u64,
}

fn drive_once(prototype: &Monitor, samples: &[Sample]) -> Drive {
    let mut monitor = prototype.clone();
    monitor.reset();
    let before = monitor.counters();
    drive(&mut monitor, samples, |_| {});
    let after = monitor.counters();
    Drive {
        steps: after.pipeline.steps - before.pipeline.steps,
        region_runs: after.detector.region_runs - before.detector.region_runs,
        locator_runs: after.detector.locator_runs - before.detector.locator_runs,
        lstm_steps: after.detector.lstm_steps - before.detector.lstm_steps,
        decisions: after.detector.decisions - before.detector.decisions,
    }
}

fn pipeline_steps(prototype: &Monitor, samples: &[Sample]) -> u64 {
    let mut pipeline = ResidualPipeline::new(*prototype.pipeline_config()).expect("pipeline");
    for sample in samples {
        push_sample(&mut pipeline, sample);
        while pipeline.poll().is_some() {}
    }
    pipeline.counters().steps
}

fn push_sample(pipeline: &mut ResidualPipeline, sample: &Sample) {
    match sample {
        Sample::Measured(m) => pipeline.push_measured(m),
        Sample::Setpoint(s) => pipeline.push_setpoint(s),
        Sample::Commands(c) => pipeline.push_commands(c),
    }
}

struct Flights {
    fault_free: FlightInput,
    failure: FlightInput,
    fault_free_commands: FlightInput,
    failure_commands: FlightInput,
}

fn flights() -> Flights {
    let fault_free = orbit_flight(vec![], 11);
    let failure = orbit_flight(vec![Fault::stop(FAULT_MOTOR, FAULT_S)], 12);
    Flights {
        fault_free: FlightInput::of(&fault_free),
        failure: FlightInput::of(&failure),
        fault_free_commands: FlightInput::with_commands(&fault_free),
        failure_commands: FlightInput::with_commands(&failure),
    }
}

/// The shipped monitor with the region model re-running its whole window on every step.
fn window_mode(shipped: &Monitor) -> Monitor {
    let mut detector = shipped.detector().clone();
    let config = DetectorConfig {
        region_stream_spacing: 0,
        ..*detector.config()
    };
    detector.set_config(config).expect("valid config");
    Monitor::new(detector, *shipped.pipeline_config()).expect("monitor")
}

/// The shipped monitor with the with-commands set's torque balance switched off: what the
/// check costs per step is the difference to `fault_free_commands`.
fn without_balance(shipped: &Monitor) -> Monitor {
    let mut monitor = shipped.clone();
    if let Some(commands) = shipped.commands_detector() {
        let config = DetectorConfig {
            torque_balance: None,
            ..*commands.config()
        };
        monitor
            .set_commands_detector_config(config)
            .expect("valid config");
    }
    monitor
}

/// Every monitor bench: name, flight, monitor.
fn monitor_cases<'a>(
    shipped: &'a Monitor,
    window: &'a Monitor,
    unbalanced: &'a Monitor,
    flights: &'a Flights,
) -> Vec<(&'static str, &'a FlightInput, &'a Monitor)> {
    let mut cases = vec![
        ("fault_free", &flights.fault_free, shipped),
        ("fault_free_window", &flights.fault_free, window),
        ("motor8_failure", &flights.failure, shipped),
        ("motor8_failure_window", &flights.failure, window),
    ];
    if shipped.commands_detector().is_some() {
        cases.push(("fault_free_commands", &flights.fault_free_commands, shipped));
        cases.push((
            "motor8_failure_commands",
            &flights.failure_commands,
            shipped,
        ));
        cases.push((
            "fault_free_commands_no_balance",
            &flights.fault_free_commands,
            unbalanced,
        ));
    }
    cases
}

fn cascade(c: &mut Criterion) {
    let shipped = shipped_monitor();
    let window = window_mode(&shipped);
    let unbalanced = without_balance(&shipped);
    let prototype = &shipped;
    let flights = flights();
    let mut group = c.benchmark_group("monitor");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (name, flight, prototype) in monitor_cases(&shipped, &window, &unbalanced, &flights) {
        let steps = drive_once(prototype, &flight.samples).steps;
        group.throughput(Throughput::Elements(steps));
        group.bench_function(name, |b| {
            b.iter_batched(
                || {
                    let mut monitor = prototype.clone();
                    monitor.reset();
                    monitor
                },
                |mut monitor| {
                    drive(&mut monitor, &flight.samples, |_| {});
                    monitor
                },
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();

    let mut group = c.benchmark_group("pipeline");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    let samples = &flights.fault_free.samples;
    group.throughput(Throughput::Elements(pipeline_steps(prototype, samples)));
    let config = *prototype.pipeline_config();
    group.bench_function("resample", |b| {
        b.iter_batched(
            || ResidualPipeline::new(config).expect("pipeline"),
            |mut pipeline| {
                for sample in samples {
                    push_sample(&mut pipeline, sample);
                    while pipeline.poll().is_some() {}
                }
                pipeline
            },
            BatchSize::LargeInput,
        )
    });
    group.finish();

    let mut group = c.benchmark_group("window");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(200))
        .measurement_time(Duration::from_millis(500));
    let detector = prototype.detector();
    let step = ResidualStep {
        time_s: 0.0,
        features: [
            0.01, -0.02, 0.003, 0.1, -0.2, 0.03, 0.05, -0.1, 0.02, 0.01, -0.02, 0.003, 0.0, 0.0,
        ],
        commands: Default::default(),
    };
    let mut region = window_of(detector.region_model());
    group.bench_function("push_region", |b| {
        b.iter(|| region.push(std::hint::black_box(&step)))
    });
    let first_region = detector.partition().regions[0].number;
    let mut locator = window_of(detector.locator_model(first_region).expect("locator"));
    group.bench_function("push_locator", |b| {
        b.iter(|| locator.push(std::hint::black_box(&step)))
    });
    group.finish();
}

fn print_table(since: SystemTime) {
    let shipped = shipped_monitor();
    let window = window_mode(&shipped);
    let unbalanced = without_balance(&shipped);
    let prototype = &shipped;
    let flights = flights();
    let grid_step_ns = 1e9 / GRID_HZ;
    let both = |timing: Option<Timing>, per: f64, format: &dyn Fn(f64) -> String| {
        timing.map_or("not measured".to_string(), |t| {
            format!(
                "{} ({})",
                format(t.median_ns / per),
                format(t.fastest_ns / per)
            )
        })
    };
    let realtime = |t: f64| format!("{:.0}", grid_step_ns / t);
    println!();
    println!(
        "## Cascade per 50 Hz step, shipped weights (criterion: median, fastest sample in brackets)"
    );
    println!();
    println!(
        "| what | flight s | steps | region runs | locator runs | LSTM steps | decided | time per iteration | per 50 Hz step | x real time |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (name, flight, prototype) in monitor_cases(&shipped, &window, &unbalanced, &flights) {
        let drive = drive_once(prototype, &flight.samples);
        let timing = measured("monitor", name, "", since);
        let steps = drive.steps as f64;
        println!(
            "| monitor/{name} | {:.1} | {} | {} | {} | {} | {} | {} | {} | {} |",
            flight.span_s,
            drive.steps,
            drive.region_runs,
            drive.locator_runs,
            drive.lstm_steps,
            if drive.decisions > 0 { "yes" } else { "no" },
            both(timing, 1.0, &human_ns),
            both(timing, steps, &human_ns),
            both(timing, steps, &realtime),
        );
    }
    let samples = &flights.fault_free.samples;
    let steps = pipeline_steps(prototype, samples);
    let timing = measured("pipeline", "resample", "", since);
    println!(
        "| pipeline/resample (fault-free flight) | {:.1} | {steps} | - | - | - | - | {} | {} | {} |",
        flights.fault_free.span_s,
        both(timing, 1.0, &human_ns),
        both(timing, steps as f64, &human_ns),
        both(timing, steps as f64, &realtime),
    );
    for name in ["push_region", "push_locator"] {
        let timing = measured("window", name, "", since);
        println!(
            "| window/{name} | - | 1 | - | - | - | - | {} | {} | - |",
            both(timing, 1.0, &human_ns),
            both(timing, 1.0, &human_ns),
        );
    }
    println!();
    println!(
        "per 50 Hz step = whole-flight time / residual steps (samples arrive at the flight's \
         randomized publication rates); x real time = 20 ms / per-step time."
    );
}

criterion_group!(benches, cascade);

fn main() {
    let since = SystemTime::now();
    benches();
    Criterion::default().configure_from_args().final_summary();
    print_table(since);
}
