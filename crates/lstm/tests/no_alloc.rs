//! Proves the hot path never touches the heap: a counting global allocator records every
//! allocation made on the test thread while counting is enabled.
//!
//! Counting is per thread (a `const`-initialised thread-local flag, which itself never
//! allocates), so allocations by the test harness on other threads cannot cause false failures.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use rotorfdi_lstm::{Model, ModelWeights, StaggeredStreams};

mod common;

struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn note_allocation() {
    if COUNTING.with(Cell::get) {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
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

/// Runs `f` with counting enabled and returns how many allocations it made.
fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTING.with(|flag| flag.set(true));
    f();
    COUNTING.with(|flag| flag.set(false));
    ALLOCATIONS.load(Ordering::SeqCst) - before
}

#[test]
fn inference_never_allocates_after_load() {
    // Sanity check that the allocator really counts, so a zero below means something.
    let counted = allocations_during(|| {
        let v: Vec<f32> = std::hint::black_box(vec![1.0; 32]);
        drop(v);
    });
    assert_eq!(
        counted, 1,
        "the counting allocator must see a Vec allocation"
    );

    let input = 6;
    let classes = 5;
    let weights = ModelWeights::random(input, &[24, 16, 8], classes, 7);
    let bytes = rotorfdi_lstm::to_bytes(&common::region_meta(input, classes), &weights).unwrap();
    let mut model = Model::from_bytes(&bytes).unwrap();
    let window = common::rows(130, input, 3);
    let bad_window = &window[..window.len() - 1];
    let mut checksum = 0.0f32;
    // Built outside the counted region: construction is where staggered streams allocate.
    let mut streams = StaggeredStreams::new(&model, 130, 10);

    let counted = allocations_during(|| {
        for round in 0..40 {
            // The very first call after load is included: buffers are sized at load.
            checksum += model.classify_window(&window).unwrap()[0];
            checksum += model.classify_raw_window(&window).unwrap()[1];
            model.reset();
            for row in window.chunks_exact(input) {
                checksum += model.step(row).unwrap()[round % classes];
                checksum += model.step_raw(row).unwrap()[0];
            }
            checksum += model.logits()[0];
            streams.reset();
            for row in window.chunks_exact(input) {
                if let Some(probs) = streams.push(&model, row).unwrap() {
                    checksum += probs[0];
                }
            }
            assert!(streams.push(&model, &window[..input - 1]).is_err());
            // Rejected inputs must not allocate either (the error is plain data).
            assert!(model.classify_window(bad_window).is_err());
            assert!(model.classify_window(&[]).is_err());
            assert!(model.step(&window[..input - 1]).is_err());
        }
    });
    assert!(checksum.is_finite());
    assert_eq!(
        counted, 0,
        "classify_window / step / reset / staggered push allocated {counted} times"
    );
}
