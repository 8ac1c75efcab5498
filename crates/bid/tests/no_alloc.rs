//! Contract: once the buffers have grown, a decision allocates nothing (every selector, N = 20 + 20,
//! PH = 5), so selectors can sit in tight evaluation loops. Checked with a counting allocator that
//! only counts allocations made on the test's own thread.
#![allow(unsafe_code)] // a GlobalAlloc implementation is unsafe by definition

use bid::{Input, Knn, Losses, Params, SelectorKind};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};
use tvd::Chunks;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

// SAFETY: forwards to the system allocator; only adds a counter.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn set(seed: u32, n: usize) -> Vec<[f32; 2]> {
    // A deterministic spread of points (no RNG needed).
    (0..n * 5)
        .map(|k| {
            let v = (k as u32)
                .wrapping_mul(2654435761)
                .wrapping_add(seed.wrapping_mul(40503));
            [(v % 512) as f32, ((v >> 9) % 512) as f32]
        })
        .collect()
}

#[test]
fn decisions_do_not_allocate_after_warm_up() {
    let sets = [set(1, 20), set(2, 20), set(3, 20)];
    let weak = set(9, 20);
    let w = Chunks::new(&weak, 20, 5).unwrap();
    for knn in [Knn::All, Knn::Half] {
        let params = Params {
            knn,
            ..Params::default()
        }
        .check()
        .unwrap();
        for kind in SelectorKind::ALL {
            let mut sel = kind.build(&params, 1).unwrap();
            let mut losses = Losses::new();
            let mut run = |i: usize, sel: &mut Box<dyn bid::Selector>| {
                let c = Chunks::new(&sets[i % 3], 20, 5).unwrap();
                let prior = &sets[(i + 1) % 3][1..5];
                let prior = (!i.is_multiple_of(7)).then_some(prior);
                sel.decide(&Input::new(c, w, prior), &mut losses).unwrap();
            };
            // Warm-up: buffers and the history ring grow to size.
            for i in 0..8 {
                run(i, &mut sel);
            }
            ALLOCATIONS.store(0, Ordering::Relaxed);
            COUNTING.with(|c| c.set(true));
            for i in 0..100 {
                run(i, &mut sel);
            }
            COUNTING.with(|c| c.set(false));
            assert_eq!(
                ALLOCATIONS.load(Ordering::Relaxed),
                0,
                "{kind} with {knn:?}"
            );
        }
    }
}
