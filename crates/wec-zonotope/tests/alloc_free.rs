//! The real-time calls allocate nothing after construction: a counting global allocator wraps
//! the system one, and the hot calls run in a loop after a warm-up with zero allocations.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use wec_zonotope::{DirectWec, TensionDistributor, WecSolver, WrenchZonotope};

struct Counting;

thread_local! {
    // Per-thread count, so other test threads (and the harness) cannot disturb the measurement.
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn count() -> usize {
    ALLOCS.with(Cell::get)
}

fn bump() {
    // try_with: the slot may be gone during thread teardown
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards every call unchanged to the system allocator, which upholds the
// GlobalAlloc contract; the counter is a const-initialised thread-local Cell with no effect on the allocation.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: same layout as received, forwarded to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: ptr was allocated by System with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        // SAFETY: forwarded unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn hot_path_does_not_allocate() {
    let mut r = common::rng(5);
    for (n, m) in [(2, 4), (3, 4), (3, 3), (6, 8), (6, 12), (4, 9)] {
        let cases: Vec<common::Case> = (0..20).map(|k| common::case(&mut r, n, m, k)).collect();
        let mut z = WrenchZonotope::new(n, m).unwrap();
        let mut dist = TensionDistributor::new(n, m).unwrap();
        let mut direct = DirectWec::new(n, m).unwrap();
        let (mut da, mut db) = (vec![0.0; m], vec![0.0; m]);
        let (mut fa, mut fb) = (vec![0.0; m], vec![0.0; m]);
        let (mut a, mut b, mut t) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        let zero = vec![0.0; n];
        let mut mask = vec![true; n];
        mask[n - 1] = false;
        let mut run = |c: &common::Case| {
            z.compute(c.s.as_view(), &c.lo, &c.hi, Some(&c.w_ext))
                .unwrap();
            let _ = z.wec(&c.d).unwrap();
            let _ = z.capacity_margin(None).unwrap();
            let _ = z
                .wec_fused(
                    c.s.as_view(),
                    &c.lo,
                    &c.hi,
                    Some(&c.w_ext),
                    &c.d,
                    &mut fa,
                    &mut fb,
                )
                .unwrap();
            z.compute(c.s.as_view(), &c.lo, &c.hi, Some(&c.w_ext))
                .unwrap();
            let _ = z.wec_with_tensions(&c.d, &mut a, &mut b).unwrap();
            let _ = z.capacity_margin(None).unwrap();
            let _ = z.capacity_margin_subspace(Some(&zero), &mask).unwrap();
            let _ = z.contains(None).unwrap();
            let _ = direct
                .solve_wec(
                    c.s.as_view(),
                    &c.lo,
                    &c.hi,
                    Some(&c.w_ext),
                    &c.d,
                    &mut da,
                    &mut db,
                )
                .unwrap();
            let _ = dist
                .distribute(c.s.as_view(), &c.lo, &c.hi, &zero, Some(&c.w_ext), &mut t)
                .unwrap();
        };
        for c in &cases {
            run(c);
        }
        let before = count();
        for _ in 0..5 {
            for c in &cases {
                run(c);
            }
        }
        let after = count();
        assert_eq!(
            after - before,
            0,
            "allocations on the hot path for n={n}, m={m}"
        );
    }
}

#[test]
fn counter_detects_allocations() {
    let before = count();
    let v: Vec<u64> = std::hint::black_box(vec![1, 2, 3]);
    assert!(count() > before);
    drop(v);
}
