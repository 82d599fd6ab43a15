//! A controller step with the Riccati backend allocates nothing once warm (issue 5's
//! "allocation-free per step after setup"). A counting global allocator sees every allocation
//! of this test binary; the test is the only one here, so no other thread allocates meanwhile.

use mpcc::closed_loop::{rest_at_start, Controller, SimulationSettings};
use mpcc::plant::Discretisation;
use mpcc::qp::BackendKind;
use mpcc::reference::*;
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
    // the full Control Algorithm 1, contraction constraint included (it never binds here)
    let s =
        settings_for(&TABLE_III[0], &ReproduceOptions { backend: BackendKind::Riccati, ..ReproduceOptions::default() });
    let mut ctrl = Controller::new(&path, sim.model, Discretisation::Zoh, s).unwrap();
    let plant = sim.plant.discrete(Discretisation::Zoh);
    let (mut xi, mut th) = rest_at_start(&path, &sim.plant);
    ctrl.initialise(&xi, th);
    // two warm-up steps size every buffer
    for _ in 0..2 {
        let o = ctrl.step(&xi, th);
        xi = plant.step(&xi, &o.u);
        th += o.v;
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    assert!(before > 100, "the counter sees the setup's allocations: {before}");
    let mut qcqp = 0;
    for _ in 0..300 {
        let o = ctrl.step(&xi, th);
        qcqp += usize::from(o.contraction == mpcc::closed_loop::ContractionOutcome::QcqpSolved);
        xi = plant.step(&xi, &o.u);
        th += o.v;
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert_eq!(qcqp, 0, "the QCQP (Clarabel) ran, which allocates");
    assert_eq!(after - before, 0, "{} allocations in 300 steps", after - before);
}
