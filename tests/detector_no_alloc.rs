//! The per-step path never touches the heap: pushing samples, polling events, voting,
//! confirming, locating, segment resets and `reset()` all run on buffers allocated at
//! construction. Only building the one `FaultDecision` allocates.
//!
//! A counting global allocator records allocations made on the test thread while counting is
//! enabled (a `const`-initialised thread-local flag, which itself never allocates), so the test
//! harness's other threads cannot cause false failures.

#[path = "detector_support.rs"]
mod support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use rotorfdi::detector::{Detector, DetectorConfig, Monitor, MonitorEvent, TorqueBalanceConfig};
use rotorfdi_residual::{Attitude, CommandSample, MeasuredSample, PipelineConfig, SetpointSample};
use support::*;

struct CountingAllocator;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    // Per thread, like the flag: the other test in this binary runs on another thread and
    // its allocations must not be counted here (regression: a shared counter made this flaky).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn note_allocation() {
    if COUNTING.with(Cell::get) {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
    }
}

// SAFETY: every method forwards unchanged to `System`, which upholds the `GlobalAlloc`
// contract; the only addition is bumping an atomic counter, which does not allocate.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_allocation();
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    COUNTING.with(|flag| flag.set(true));
    f();
    COUNTING.with(|flag| flag.set(false));
    ALLOCATIONS.with(Cell::get) - before
}

/// `(steps, roll, pitch, gap_before_s)` segments as samples of both streams at 50 Hz.
fn flight(segments: &[(usize, f32, f32, f64)]) -> Vec<(MeasuredSample, SetpointSample)> {
    let mut samples = Vec::new();
    let mut t = 3.0;
    for &(steps, roll, pitch, gap) in segments {
        t += gap;
        for _ in 0..steps {
            t += 1.0 / RATE_HZ;
            samples.push((
                MeasuredSample {
                    time_s: t,
                    attitude: Attitude::Euler {
                        roll: 0.0,
                        pitch: 0.0,
                        yaw: 0.0,
                    },
                    body_rates: Some([0.0; 3]),
                },
                SetpointSample {
                    time_s: t,
                    attitude: Attitude::Euler {
                        roll: f64::from(roll),
                        pitch: f64::from(pitch),
                        yaw: 0.0,
                    },
                    thrust: None,
                },
            ));
        }
    }
    samples
}

#[derive(Default, Debug)]
struct Seen {
    steps: usize,
    resets: usize,
    ready: usize,
    confirmations: usize,
    releases: usize,
    decisions: usize,
    severities: usize,
    input_changes: usize,
}

fn drive(monitor: &mut Monitor, samples: &[(MeasuredSample, SetpointSample)], seen: &mut Seen) {
    for (measured, setpoint) in samples {
        monitor.push_measured(measured);
        monitor.push_setpoint(setpoint);
        while let Some(event) = monitor.poll() {
            match event {
                MonitorEvent::Step(_) => seen.steps += 1,
                MonitorEvent::SegmentReset { .. } => seen.resets += 1,
                MonitorEvent::Ready { .. } => seen.ready += 1,
                MonitorEvent::InputsChanged { .. } => seen.input_changes += 1,
                MonitorEvent::RegionConfirmed { .. } => seen.confirmations += 1,
                MonitorEvent::RegionReleased { .. } => seen.releases += 1,
                MonitorEvent::FaultDetected(_) => seen.decisions += 1,
                MonitorEvent::SeverityEstimated(_) => seen.severities += 1,
            }
        }
    }
}

/// The reference airframe, for the monitor's severity estimate.
fn hexadecarotor() -> rotorfdi_sim::Airframe {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sim/airframes/hexadecarotor.toml");
    rotorfdi_sim::Airframe::from_file(&path).unwrap()
}

#[test]
fn the_hot_path_never_allocates() {
    let counted = allocations_during(|| drop(std::hint::black_box(vec![1u8; 16])));
    assert_eq!(
        counted, 1,
        "the counting allocator must see a Vec allocation"
    );

    let rig = Rig::hexadecarotor();
    let motor = 9;
    let (roll, pitch) = rig.failure_of(motor);
    let quiet = rig.roll_for(None);
    // The locator never gets confident and never gives up: the detector confirms regions and
    // locates, but never decides. Both region modes (window re-runs and staggered streams),
    // with and without locator runs ahead of the confirmation.
    for (region_stream_spacing, locator_lead_votes) in [(0, 0), (3, 0), (3, 4)] {
        let config = DetectorConfig {
            locator_confidence: 1.0,
            locator_max_wait_steps: u32::MAX,
            region_stream_spacing,
            locator_lead_votes,
            ..DetectorConfig::default()
        };
        hot_path_never_allocates_with(rig.detector(config), quiet, (roll, pitch));
    }
    // Ensembles (the region model and every locator twice, each second member normalising its
    // own way) average into buffers sized at construction, in both region modes.
    for region_stream_spacing in [0, 3] {
        let twice = |model: &rotorfdi_lstm::Model| {
            let mut meta = model.meta().clone();
            meta.mean[0] += 0.01;
            vec![model.clone(), locator_model_with(meta)]
        };
        let config = DetectorConfig {
            locator_confidence: 1.0,
            locator_max_wait_steps: u32::MAX,
            region_stream_spacing,
            ..DetectorConfig::default()
        };
        let ensemble = Detector::with_ensembles(
            twice(&rig.region),
            rig.locators.iter().map(twice).collect(),
            &rig.partition,
            &rig.airframe,
            config,
        )
        .unwrap();
        hot_path_never_allocates_with(ensemble, quiet, (roll, pitch));
    }
}

fn hot_path_never_allocates_with(detector: Detector, quiet: f32, (roll, pitch): (f32, f32)) {
    let config = *detector.config();
    let mut monitor = Monitor::new(detector, PipelineConfig::default()).unwrap();
    monitor.set_step_events(true);
    let samples = flight(&[
        (60, quiet, 0.0, 0.0),
        (40, roll, pitch, 0.0),
        (30, roll, pitch, 0.5), // a gap: segment reset while locating
        (30, quiet, 0.0, 0.0),
    ]);
    let mut seen = Seen::default();
    let allocations = allocations_during(|| {
        drive(&mut monitor, &samples, &mut seen);
        monitor.reset();
        drive(&mut monitor, &samples[..80], &mut seen);
    });
    assert_eq!(allocations, 0, "{config:?}: {seen:?}");
    assert!(seen.steps > 200 && seen.resets == 1, "{seen:?}");
    assert_eq!((seen.ready, seen.confirmations, seen.decisions), (3, 3, 0));
    assert!(monitor.counters().detector.locator_runs > 20);
}

#[test]
fn the_severity_estimate_after_a_decision_allocates_nothing() {
    let rig = Rig::hexadecarotor();
    let motor = 4;
    let (roll, pitch) = rig.failure_of(motor);
    let mut monitor = Monitor::new(
        rig.detector(DetectorConfig::default()),
        PipelineConfig::default(),
    )
    .unwrap()
    .with_airframe(hexadecarotor());
    // Commands on every step: the estimator fills its history (five quiet seconds give the
    // healthy baseline, 4 to 2.5 s before the evidence) and, half a second after the
    // decision, estimates.
    let commands = commands_with_spreads(16, 0.1, -0.1);
    let quiet = rig.roll_for(None);
    let samples = flight(&[
        (250, quiet, 0.0, 0.0),
        (80, roll, pitch, 0.0),
        (60, roll, pitch, 0.0),
    ]);
    let mut seen = Seen::default();
    let mut run = |range: std::ops::Range<usize>, seen: &mut Seen| {
        for (measured, setpoint) in &samples[range] {
            monitor.push_measured(measured);
            monitor.push_setpoint(setpoint);
            monitor.push_commands(&CommandSample::new(measured.time_s, &commands).unwrap());
            while let Some(event) = monitor.poll() {
                match event {
                    MonitorEvent::FaultDetected(_) => seen.decisions += 1,
                    MonitorEvent::SeverityEstimated(_) => seen.severities += 1,
                    _ => seen.steps += 1,
                }
            }
        }
    };
    let decided_at = (0..samples.len())
        .find(|&i| {
            run(i..i + 1, &mut seen);
            seen.decisions == 1
        })
        .expect("the failure is decided");
    assert_eq!(seen.severities, 0, "{seen:?}");
    let latched = allocations_during(|| run(decided_at + 1..samples.len(), &mut seen));
    assert_eq!(latched, 0);
    assert_eq!(seen.severities, 1, "{seen:?}");
}

#[test]
fn only_the_decision_allocates_and_latched_steps_do_not() {
    let rig = Rig::hexadecarotor();
    let motor = 4;
    let (roll, pitch) = rig.failure_of(motor);
    let mut monitor = Monitor::new(
        rig.detector(DetectorConfig::default()),
        PipelineConfig::default(),
    )
    .unwrap();
    let samples = flight(&[(60, roll, pitch, 0.0), (60, roll, pitch, 0.0)]);
    let mut seen = Seen::default();
    let deciding = allocations_during(|| drive(&mut monitor, &samples[..60], &mut seen));
    assert_eq!(seen.decisions, 1);
    assert!(deciding > 0, "the decision's vectors are allocated");
    let latched = allocations_during(|| drive(&mut monitor, &samples[60..], &mut seen));
    assert_eq!(latched, 0);
    assert!(monitor.flags().is_failed(motor));
}

#[test]
fn the_with_commands_path_never_allocates_either() {
    let attitude = Rig::hexadecarotor();
    let commands = Rig::reading("hexadecarotor", "command_1", "command_2");
    // Staggered streams as shipped, so the attitude set's catch-up over its windows when the
    // commands stop (the stand-by's one burst) is inside the count too.
    let never_decide = DetectorConfig {
        locator_confidence: 1.0,
        locator_max_wait_steps: u32::MAX,
        region_stream_spacing: 3,
        ..DetectorConfig::default()
    };
    let mut monitor = Monitor::new(attitude.detector(never_decide), PipelineConfig::default())
        .unwrap()
        .with_commands(commands.detector(DetectorConfig {
            // The torque-balance check too, armed soon enough to weigh suspects here.
            torque_balance: Some(TorqueBalanceConfig {
                warm_up_s: 0.5,
                ..TorqueBalanceConfig::default()
            }),
            ..never_decide
        }))
        .unwrap()
        .with_airframe(hexadecarotor());
    monitor.set_step_events(true);
    let motor = 9;
    // Rotor 1's spread votes for motor 9's region, rotor 2's for motor 9 itself.
    let (s1, s2) = (
        commands.roll_for(Some(commands.region_of(motor))),
        commands.pitch_for(motor),
    );
    let failed = commands_with_spreads(16, s1, s2);
    let quiet = attitude.roll_for(None);
    let samples = flight(&[(60, quiet, 0.0, 0.0), (60, quiet, 0.0, 0.0)]);
    let commands: Vec<Option<CommandSample>> = samples
        .iter()
        .enumerate()
        // Commands for the first 80 steps, then none: the inputs switch both ways.
        .map(|(i, (m, _))| (i < 80).then(|| CommandSample::new(m.time_s, &failed).unwrap()))
        .collect();
    let mut seen = Seen::default();
    let allocations = allocations_during(|| {
        for ((measured, setpoint), commands) in samples.iter().zip(&commands) {
            monitor.push_measured(measured);
            monitor.push_setpoint(setpoint);
            if let Some(c) = commands {
                monitor.push_commands(c);
            }
            while let Some(event) = monitor.poll() {
                match event {
                    MonitorEvent::InputsChanged { .. } => seen.input_changes += 1,
                    MonitorEvent::RegionConfirmed { .. } => seen.confirmations += 1,
                    MonitorEvent::FaultDetected(_) => seen.decisions += 1,
                    _ => seen.steps += 1,
                }
            }
        }
    });
    assert_eq!(allocations, 0, "{seen:?}");
    assert_eq!((seen.input_changes, seen.decisions), (2, 0), "{seen:?}");
    assert!(
        seen.confirmations >= 1,
        "the commands set located: {seen:?}"
    );
}
