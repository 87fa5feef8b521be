//! The per-cycle functions allocate nothing: a counting global allocator wraps the
//! system allocator and counts allocations made on this thread while armed.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use nalgebra::{Matrix4, SMatrix, Vector2};
use stance_control::{OutputPd, RateBound, ResClf2, ess_term};

struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to `System`, only adding a thread-local counter.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if ARMED.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count_allocs(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    f();
    ARMED.with(|a| a.set(false));
    COUNT.with(Cell::get)
}

#[test]
fn per_cycle_calls_do_not_allocate() {
    let q = Matrix4::from_diagonal(&nalgebra::Vector4::new(4.0, 9.0, 1.0, 2.0));
    let clf = ResClf2::new(&q, 0.2, RateBound::default()).unwrap();
    let pd = OutputPd::diagonal(&Vector2::new(100.0, 80.0), &Vector2::new(20.0, 18.0)).unwrap();
    let m = SMatrix::<f64, 2, 5>::from_fn(|i, j| (i + 2 * j) as f64 * 0.1);
    // Sanity: the counter does see allocations.
    assert!(count_allocs(|| drop(std::hint::black_box(vec![1u8; 64]))) > 0);
    let mut acc = 0.0;
    let n = count_allocs(|| {
        for k in 0..1000 {
            let s = k as f64 * 1e-3;
            let (y, yd) = (Vector2::new(s, -s), Vector2::new(0.5 - s, s));
            let e = clf.evaluate(&y, &yd).unwrap();
            let ess = ess_term(&e.lg_v, &m, 0.5).unwrap();
            let mu = e.min_norm_mu(ess).unwrap();
            acc += e.vdot(&mu).unwrap() + e.slack(&mu).unwrap();
            acc += pd.nu(&y, &yd).unwrap().sum();
            acc += clf.evaluate(&Vector2::new(f64::NAN, 0.0), &yd).is_err() as u8 as f64;
        }
    });
    std::hint::black_box(acc);
    assert_eq!(n, 0, "per-cycle RES-CLF / PD calls allocated {n} times");
}
