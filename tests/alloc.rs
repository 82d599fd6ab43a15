//! A controller step with the Riccati backend allocates nothing once warm (issue 5's
//! "allocation-free per step after setup"). A counting global allocator counts the allocations
//! of the test's own thread: the harness's main thread may allocate meanwhile (one full-suite
//! run on a loaded machine saw 4 allocations that a process-wide count included).

use mpcc::model::xy_table::Discretisation;
use mpcc::qp::BackendKind;
use mpcc::reference::*;
use mpcc::simulation::{closed_loop, rest_at_start, SimulationSettings};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    /// This thread's allocations (const-initialised: reading it allocates nothing).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    ALLOCATIONS.with(|c| c.set(c.get() + 1));
}

/// The allocations of the calling thread so far.
fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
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
    let before = allocations();
    assert!(before > 100, "the counter sees the setup's allocations: {before}");
    let mut qcqp = 0;
    for _ in 0..300 {
        let step = run.advance().unwrap();
        qcqp += usize::from(step.output.unwrap().contraction == mpcc::ContractionOutcome::QcqpSolved);
    }
    let after = allocations();
    assert_eq!(qcqp, 0, "the QCQP (Clarabel) ran, which allocates");
    assert_eq!(after - before, 0, "{} allocations in 300 steps", after - before);
}

#[cfg(feature = "cli")] // the binding run is a configuration file
#[test]
fn riccati_qcqp_steps_do_not_allocate_unless_they_fall_back_to_clarabel() {
    // The binding reference run: the QCQP (20) on ~100 steps, solved by the Riccati backend's
    // cone in place, or handed to Clarabel (which allocates)
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/contraction_binding.toml");
    let mut cfg = mpcc::config::RunConfig::read(&file).unwrap();
    cfg.controller.backend = BackendKind::Riccati;
    let path = cfg.path.build().unwrap();
    let mut run = cfg.closed_loop(path.as_ref()).unwrap().without_log();
    for _ in 0..2 {
        run.advance();
    }
    // the first QCQP sizes the cone's buffers
    let (mut own, mut fallback) = (0, 0);
    while run.has_next_step() {
        let before = allocations();
        let Some(step) = run.advance() else { break };
        let after = allocations();
        let Some(out) = step.output else { continue };
        match out.qcqp_solver {
            Some(mpcc::ClarabelBackend::NAME) => fallback += 1,
            solver => {
                if own > 0 || solver.is_none() {
                    assert_eq!(after - before, 0, "{} allocations ({solver:?})", after - before);
                }
                own += usize::from(solver.is_some());
            }
        }
    }
    // a fallback to Clarabel is exempt (none at this start since the cone's gap tolerance of
    // spec/performance.md, "The QCQP (20)"; 0-2 of 100 from starts moved by 1e-12 mm)
    assert!(own >= 80, "{own} QCQPs in place, {fallback} by Clarabel");
}
