//! After construction, pushing samples, polling events and sliding a window
//! must never touch the allocator: the live daemon's latency cannot depend on
//! it. A counting global allocator proves it. This file is the only place in
//! the crate with `unsafe` (the `GlobalAlloc` impl requires it); it holds a
//! single test and counts per thread, so the harness cannot interfere.

use rotorfdi_residual::{
    Attitude, MeasuredSample, PipelineConfig, PipelineEvent, ResidualPipeline, SetpointSample,
    Window, WindowSpec,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    // try_with: the slot may already be gone while a thread shuts down.
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

fn allocations() -> u64 {
    ALLOCATIONS.with(|n| n.get())
}

// SAFETY: every call is forwarded unchanged to the system allocator; the only
// addition is a thread-local counter that itself never allocates.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[derive(Default)]
struct Tally {
    steps: u64,
    resets: u64,
    full_windows: u64,
    checksum: f64,
}

/// Push `count` measured samples (250 Hz, gyro) with a setpoint every fifth,
/// including the link's usual trouble, polling and windowing as the daemon
/// does. Entirely arithmetic: nothing here may allocate either.
fn fly(
    pipeline: &mut ResidualPipeline,
    window: &mut Window,
    first: usize,
    count: usize,
    tally: &mut Tally,
) {
    for i in first..first + count {
        // A 0.3 s dropout every 2000 samples; otherwise 250 Hz.
        let t = i as f64 / 250.0 + (i / 2000) as f64 * 0.3;
        let attitude = Attitude::Euler {
            roll: 0.2 * (t * 1.3).sin(),
            pitch: 0.1 * (t * 0.7).cos(),
            yaw: (0.5 * t) % 6.0 - 3.0,
        };
        let body_rates = if i % 2777 == 0 {
            Some([f64::NAN, 0.0, 0.0]) // a corrupt sample now and then
        } else {
            Some([0.26 * (t * 1.3).cos(), -0.07 * (t * 0.7).sin(), 0.5])
        };
        pipeline.push_measured(&MeasuredSample {
            time_s: t,
            attitude,
            body_rates,
        });
        if i % 333 == 0 {
            // Duplicate, then a late packet.
            pipeline.push_measured(&MeasuredSample {
                time_s: t,
                attitude,
                body_rates,
            });
            pipeline.push_measured(&MeasuredSample {
                time_s: t - 0.01,
                attitude,
                body_rates,
            });
        }
        if i % 5 == 0 {
            let attitude = Attitude::Quaternion([1.0, 0.01 * (t * 1.1).sin(), 0.0, 0.02]);
            pipeline.push_setpoint(&SetpointSample {
                time_s: t + 0.001,
                attitude,
                thrust: None,
            });
        }
        while let Some(event) = pipeline.poll() {
            match event {
                PipelineEvent::Step(step) => {
                    tally.steps += 1;
                    window.push(&step);
                    if let Some(rows) = window.as_contiguous() {
                        tally.full_windows += 1;
                        tally.checksum += rows.iter().map(|&v| f64::from(v)).sum::<f64>();
                    }
                }
                PipelineEvent::SegmentReset { .. } => {
                    tally.resets += 1;
                    window.reset();
                }
            }
        }
    }
}

#[test]
fn push_poll_and_window_never_allocate_after_construction() {
    // The counter does see allocations on this thread.
    let probe = allocations();
    drop(std::hint::black_box(vec![0u8; 64]));
    assert!(allocations() > probe);

    let mut pipeline = ResidualPipeline::new(PipelineConfig::default()).unwrap();
    let names: Vec<String> = [
        "roll",
        "pitch",
        "yaw",
        "roll_rate",
        "pitch_rate",
        "yaw_rate",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let spec = WindowSpec::from_names(130, &names, vec![0.0; 6], vec![0.5; 6]).unwrap();
    let mut window = Window::new(spec).unwrap();
    let mut warm_up = Tally::default();
    fly(&mut pipeline, &mut window, 0, 500, &mut warm_up);

    let mut tally = Tally::default();
    let before = allocations();
    fly(&mut pipeline, &mut window, 500, 8000, &mut tally);
    let during = allocations() - before;

    assert_eq!(during, 0, "{during} allocations on the hot path");
    // The run must have exercised what it claims to.
    assert!(tally.steps > 1200, "{} steps", tally.steps);
    assert!(tally.resets >= 4, "{} resets", tally.resets);
    assert!(
        tally.full_windows > 500 && tally.checksum.is_finite(),
        "{} full windows",
        tally.full_windows
    );
    let counters = pipeline.counters();
    assert!(counters.duplicates > 0 && counters.out_of_order > 0 && counters.invalid > 0);
    assert!(counters.gaps > 0);
}
