//! A controller step with the Riccati backend allocates nothing once warm (issue 5's
//! "allocation-free per step after setup"). A counting global allocator sees every allocation
//! of this test binary; the test is the only one here, so no other thread allocates meanwhile.

use mpcc::model::xy_table::Discretisation;
use mpcc::qp::BackendKind;
use mpcc::reference::*;
use mpcc::simulation::{closed_loop, rest_at_start, SimulationSettings};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn riccati_steps_do_not_allocate_once_warm() {
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    // the full Control Algorithm 1, contraction constraint included (it never binds here), in the
    // closed-loop driver with its step log off
    let s =
        settings_for(&TABLE_III[0], &ReproduceOptions { backend: BackendKind::Riccati, ..ReproduceOptions::default() });
    let (xi, th) = rest_at_start(&path, &sim.controller_model());
    let mut run = closed_loop(&path, &sim, &s, xi, th).unwrap().without_log();
    // two warm-up steps size every buffer
    for _ in 0..2 {
        run.advance();
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    assert!(before > 100, "the counter sees the setup's allocations: {before}");
    let mut qcqp = 0;
    for _ in 0..300 {
        let step = run.advance().unwrap();
        qcqp += usize::from(step.output.unwrap().contraction == mpcc::ContractionOutcome::QcqpSolved);
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert_eq!(qcqp, 0, "the QCQP (Clarabel) ran, which allocates");
    assert_eq!(after - before, 0, "{} allocations in 300 steps", after - before);
}
