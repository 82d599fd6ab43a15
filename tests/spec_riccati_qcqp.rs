//! The contraction QCQP (20) in the Riccati backend: the second-order cone on one stage, with
//! Nesterov-Todd scaling, agrees with Clarabel (spec/performance.md, "The QCQP (20)"
//! backend").

use mpcc::config::RunConfig;
use mpcc::controller::{ContractionOutcome, Controller};
use mpcc::model::{Model, Vector};
use mpcc::path::Path;
use mpcc::qp::kkt::kkt_residuals;
use mpcc::qp::{
    BackendKind, ClarabelBackend, MpcProblem, QpBackend, QpSolution, QpStatus, RiccatiBackend, SolverSettings,
};
use mpcc::simulation::{rest_at_start, ClosedLoop, Plant, RunOptions};
use std::sync::{Arc, Mutex};

/// One QCQP of the run: the Riccati solution's solver and status, |u₀ − u₀(Clarabel)|, its KKT
/// residual on the staged QCQP, and (20)'s lhs − rhs.
#[derive(Debug, Clone)]
struct Qcqp {
    solver: &'static str,
    iterations: u32,
    /// The iterations of the same step's QP (14), solved just before.
    qp_iterations: u32,
    status: QpStatus,
    /// Whether the backend started it a second time, from its QP's iterate.
    retried: bool,
    /// Whether the polish solved it, without interior-point iterations.
    polished: bool,
    /// Its polish's rounds that skipped their second solve (a clearly wrong guess far from the
    /// cone).
    skipped: u64,
    du: f64,
    kkt: f64,
    /// (20)'s excess V − bound over [`cone_tolerance`].
    excess: f64,
}

/// The excess of (20) a solution may have: the primal tolerance the backend ends a QCQP on,
/// tol (1 + |θs|) on the cone's row scaled by 1/p (as the bounds' tol on theirs), unscaled.
fn cone_tolerance(p: &MpcProblem, tol: f64) -> f64 {
    let soc = p.contraction.as_ref().expect("a QCQP");
    tol * (1.0 + p.limits.theta_s.abs()) * soc.p
}

/// The Riccati backend, with every QCQP also solved by Clarabel and compared.
struct Twin {
    riccati: RiccatiBackend,
    clarabel: ClarabelBackend,
    seen: Arc<Mutex<Vec<Qcqp>>>,
    last_qp_iterations: u32,
    tol: f64,
}

impl QpBackend for Twin {
    fn name(&self) -> &'static str {
        "twin"
    }
    fn solve(&mut self, p: &MpcProblem) -> QpSolution {
        let retries = self.riccati.qcqp_retries();
        let polished = self.riccati.qcqp_polished();
        let skipped = self.riccati.skipped_solves();
        let a = self.riccati.solve(p);
        if p.contraction.is_none() {
            self.last_qp_iterations = a.iterations;
        }
        if let Some(soc) = &p.contraction {
            let b = self.clarabel.solve(p);
            assert_eq!(b.status, QpStatus::Solved);
            let i = soc.stage - 1;
            self.seen.lock().unwrap().push(Qcqp {
                solver: a.solver,
                iterations: a.iterations,
                qp_iterations: self.last_qp_iterations,
                status: a.status,
                retried: self.riccati.qcqp_retries() > retries,
                polished: self.riccati.qcqp_polished() > polished,
                skipped: self.riccati.skipped_solves() - skipped,
                du: (&a.plan.u[0] - &b.plan.u[0]).norm(),
                kkt: kkt_residuals(&p.to_sparse(), &a.x, &a.z).max(),
                excess: (soc.lhs(&a.xi[i], a.theta[i]) - soc.rhs) / cone_tolerance(p, self.tol),
            });
        }
        a
    }
}

/// The binding reference run's configuration (configs/contraction_binding.toml), its path and
/// controller model, and the state at rest at the path's start.
/// configs/`name`.toml: its configuration, path, controller model and start at rest.
fn setup(name: &str) -> (RunConfig, Box<dyn Path>, Model, Vector, f64) {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("configs/{name}.toml"));
    let cfg = RunConfig::read(&file).unwrap();
    let path = cfg.path.build().unwrap();
    let model = cfg.controller_model().unwrap();
    let (xi0, th0) = rest_at_start(path.as_ref(), &model);
    (cfg, path, model, xi0, th0)
}

/// The binding reference run's closed loop on the backend `make` builds from its solver settings,
/// θ₀ moved by `theta_offset` (mm) from the path's start.
fn binding_run_on(
    make: impl FnOnce(SolverSettings) -> Box<dyn QpBackend>,
    theta_offset: f64,
) -> mpcc::simulation::RunResult {
    let (cfg, path, model, xi0, th0) = setup("contraction_binding");
    let backend = make(cfg.controller.solver);
    let c = Controller::new(path.as_ref(), model.clone(), cfg.controller.clone()).unwrap().with_backend(backend);
    let opts = RunOptions::default();
    ClosedLoop::new(c, Plant::nominal(&model), opts, xi0, th0 + theta_offset).unwrap().run()
}

/// The binding reference run on the Riccati backend, with its QCQPs compared; and the run.
/// `theta_offset` moves θ₀ (mm) from the path's start; `polish` is whether a QCQP tries the
/// polish before the iterations.
fn binding_run_compared(theta_offset: f64, polish: bool) -> (Vec<Qcqp>, mpcc::simulation::RunResult) {
    let seen = Arc::new(Mutex::new(Vec::new()));
    let twin = |s: SolverSettings| -> Box<dyn QpBackend> {
        let riccati = RiccatiBackend::new(s).with_full_duals();
        Box::new(Twin {
            riccati: if polish { riccati } else { riccati.without_qcqp_polish() },
            clarabel: ClarabelBackend::new(s),
            seen: seen.clone(),
            last_qp_iterations: 0,
            tol: s.tol,
        })
    };
    let run = binding_run_on(twin, theta_offset);
    let seen = seen.lock().unwrap().clone();
    (seen, run)
}

/// The checks every QCQP of a run passes, with the polish or without it.
fn assert_each_agrees(seen: &[Qcqp]) {
    for (k, q) in seen.iter().enumerate() {
        assert!(q.status.is_usable(), "QCQP {k}: {q:?}");
        // the bound on the first input; measured max 5.8e-7 A with the polish, 7.2e-7 A
        // without (both solutions are optimal to KKT ≤ 1e-10: the first input of (20) is this
        // weakly determined). Over the 12 starts of `examples/qcqp_iterations -- --vs-clarabel`
        // (θ₀ moved by ±1e-12 to 2e-11 mm) at most 7.9e-7 A; with the QP's penalty in the polish
        // one start had a QCQP 1.59e-6 A from Clarabel's, with a J^a 1.3e-6 below Clarabel's on a
        // point as feasible, and without the polish two starts reached 1.05e-6 and 1.13e-6 A (at
        // 0328131; spec/performance.md, "Steps", "The QCQP (20)"): the bound is at the
        // reference's own spread, and this start is the one the issue names.
        assert!(q.du <= 1e-6, "QCQP {k}: {q:?}");
        // the acceptance residual of the Clarabel backend (ACCEPT_KKT), on the staged QCQP
        // rebuilt from the problem's data, with the cone's multipliers
        assert!(q.kkt <= 1e-9, "QCQP {k}: {q:?}");
        // (20) holds to the backend's primal tolerance on it (measured: the polish accepts a
        // cone violated within it, 8.2e-7 on the binding run's first QCQP, 0.34 of it)
        assert!(q.excess <= 1.0, "QCQP {k}: {q:?}");
    }
}

/// The QPs solved just before the QCQPs: their median and mean iterations.
fn qp_before(seen: &[Qcqp]) -> (u32, f64) {
    let mut its: Vec<u32> = seen.iter().map(|q| q.qp_iterations).collect();
    its.sort_unstable();
    (its[its.len() / 2], f64::from(its.iter().sum::<u32>()) / its.len() as f64)
}

#[test]
fn the_riccati_backend_solves_the_qcqp_20_on_every_step_of_the_binding_run() {
    let (seen, run) = binding_run_compared(0.0, true);
    assert_eq!(seen.len(), run.summary.qcqp_solves);
    assert!(seen.len() >= 100, "{} QCQPs", seen.len());
    assert_each_agrees(&seen);
    let own: Vec<&Qcqp> = seen.iter().filter(|q| q.solver == RiccatiBackend::NAME).collect();
    assert_eq!(run.summary.qcqp_by_clarabel, seen.len() - own.len());
    // The polish solves every QCQP: from the previous step's QCQP shifted, or from its QP's
    // solution on the first of the block (1 200 of 1 200 over the 12 starts of
    // `examples/qcqp_iterations`); none needs the iterations, none Clarabel.
    let polished = own.iter().filter(|q| q.polished).count();
    assert_eq!((polished, own.len()), (seen.len(), seen.len()), "polished, by the Riccati backend");
    // Rounds (one factorisation each): median 2 on this start, max 8, the first of the block (3
    // and 9 with chord rounds and the bounds' penalty of the QP's polish; the interior-point
    // iterations alone: median 8, that one 22-26).
    let mut its: Vec<u32> = own.iter().map(|q| q.iterations).collect();
    its.sort_unstable();
    let (median, max) = (its[its.len() / 2], its[its.len() - 1]);
    // The median is asserted as measured (the builds are bit-identical), so that a miscount of the
    // rounds fails too: returning one round fewer on success passed `median <= 3` (cargo-mutants).
    assert!(median == 2 && max <= 10, "median {median}, max {max} rounds");
    // The QP before each QCQP starts from the previous step's QP, not from its QCQP (the cone
    // holds that plan away from the QP's optimum; started from the QCQP it took 19-20 iterations),
    // re-based on the QCQP's applied input (item 26): its inputs, all offset by the difference,
    // started up to 1.04 A outside their bounds (mean 7.4, max 45 without the re-basing, 4.3 with
    // it before the QP's polish of item 29). Measured: median 1, mean 1.29 (median 2, mean 2.1
    // when the QP's polish waited for μ ≤ 1e-3: after a QCQP step the warm start's μ is 2-5e-3,
    // and its iterations took μ up to ~1 before it fell; item 31).
    let (qp_median, qp_mean) = qp_before(&seen);
    assert!(qp_median == 1 && qp_mean <= 1.5, "the QPs before the QCQPs: median {qp_median}, mean {qp_mean:.2}");
    // The rounds whose clearly wrong guess skips its second solve are those far outside the cone
    // (|c| > 1e-3): measured 5 of the 9 rounds of the run's first QCQP (from its QP's solution)
    // and 3 of the first of the second block (the 51st QCQP, step k = 50); none on the others,
    // which start near the cone from the previous QCQP. Skipping there too, 3 of the 12 starts of
    // `examples/qcqp_iterations` put a QCQP over 1e-6 A from Clarabel's (spec/performance.md,
    // "The active-set polish"). Asserted as measured, since the builds are bit-identical: a lower bound let
    // `*skipped += 1` → `-= 1` through, whose u32 wraps in a release build (cargo-mutants).
    let skipped: Vec<(usize, u64)> = own.iter().map(|q| q.skipped).enumerate().filter(|&(_, s)| s > 0).collect();
    assert_eq!(skipped, [(0, 5), (50, 3)], "QCQPs (index, rounds) that skipped a second solve");
    let kkt = own.iter().map(|q| q.kkt).fold(0.0, f64::max);
    eprintln!(
        "{} QCQPs, {polished} polished (rounds median {median}, max {max}), worst |Δu0| {:.2e} A, worst KKT {kkt:.1e}; \
         the QPs before: median {qp_median}, mean {qp_mean:.2}",
        seen.len(),
        seen.iter().map(|q| q.du).fold(0.0, f64::max),
    );
    // measured 8.1e-11, an eighth of the suite's 1e-9 (3.3e-12 when the polish held the bounds
    // with the QP's penalty and the cone to its two-sided gap; it now accepts (20) violated
    // within the primal tolerance, as the bounds)
    assert!(kkt <= 1e-10, "{kkt:e}");
}

#[test]
fn a_start_just_before_the_path_keeps_its_warm_start_when_the_bounds_change() {
    // θ₀ 1e-12 mm before θs keeps θ ≥ θs on every stage until θ passes θs, where the bound is
    // dropped (θ_0 ≥ θs implies it): the slacks are re-laid there, not started cold (item 31)
    let (seen, run) = binding_run_compared(-1e-12, true);
    let first = &seen[0];
    assert!(first.qp_iterations <= 2 && first.polished, "the first step: {first:?}");
    // (the agreement with Clarabel is not asserted here: on these perturbed starts one QCQP in a
    // start may reach 1.59e-6 A with a J^a below Clarabel's, which start moves with any change)
    assert!(run.summary.qcqp_solves >= 100, "{} QCQPs", run.summary.qcqp_solves);
    assert!(seen.iter().all(|q| q.status.is_usable() && q.kkt <= 1e-9), "{seen:?}");
    // every QP before a QCQP, as from θ₀: measured max 3 (14, a cold start, without the relay)
    assert!(seen.iter().all(|q| q.qp_iterations <= 3), "{:?}", seen.iter().map(|q| q.qp_iterations).max());
}

#[test]
fn without_the_polish_the_iterations_solve_the_qcqp_20_and_a_second_start_rescues_some() {
    let (seen, run) = binding_run_compared(0.0, false);
    assert!(seen.len() >= 100, "{} QCQPs", seen.len());
    assert_each_agrees(&seen);
    let own: Vec<&Qcqp> = seen.iter().filter(|q| q.solver == RiccatiBackend::NAME).collect();
    assert!(own.iter().all(|q| !q.polished));
    // The fallback (Clarabel) is the exception: none of 100 here (iteration caps while the cone's
    // gap stalls at 3e-10 to 7e-10, where its NT Hessian reaches 1e17 near the optimum;
    // spec/performance.md, "The QCQP (20)"). The count is chaotic at that floor: starting θ₀ ±1e-12 to
    // 2e-11 mm away gave 0-2 fallbacks over 12 starts, so 3 is the bound, not the count at this
    // one start. With the cone's gap held to 1 × tol it was 0-4 (1 here); without the floor on the
    // cone's centring target 2-12; without the second start from the QP's iterate, 13 here.
    assert!(own.len() * 100 >= 97 * seen.len(), "{} of {} by the Riccati backend", own.len(), seen.len());
    assert_eq!(run.summary.qcqp_by_clarabel, seen.len() - own.len());
    // the second start rescues QCQPs whose first start failed: 2 here, 2 on the starts θ₀ ±
    // 1e-12 mm (which QCQPs need it is as chaotic as the fallbacks, so the three starts are
    // counted together)
    let rescued = own.iter().filter(|q| q.retried).count();
    let rescued_near: usize = [1e-12, -1e-12]
        .iter()
        .map(|&d| {
            let near = binding_run_compared(d, false).0;
            near.iter().filter(|q| q.solver == RiccatiBackend::NAME && q.retried).count()
        })
        .sum();
    eprintln!("rescued by the second start: {rescued} here, {rescued_near} on θ₀ ± 1e-12 mm");
    assert!(rescued + rescued_near >= 1, "no QCQP was solved by its second start on three starts");
    // Each QCQP starts from the previous step's QCQP, shifted: median 8 iterations (23 when it
    // started from its own QP's iterate, which sits on the bounds the cone moves). Over the 12
    // perturbed starts above the median is 7-8; it was 9 on every start with the cone's gap held
    // to 1 × tol (item 20), which this bound rejects.
    let mut its: Vec<u32> = own.iter().map(|q| q.iterations).collect();
    its.sort_unstable();
    assert!(its[its.len() / 2] <= 8, "median {} iterations", its[its.len() / 2]);
    // measured: median 1, mean 1.29, as with the polish
    let (qp_median, qp_mean) = qp_before(&seen);
    assert!(qp_median == 1 && qp_mean <= 1.5, "the QPs before the QCQPs: median {qp_median}, mean {qp_mean:.2}");
    // measured max 3e-12
    assert!(own.iter().all(|q| q.kkt <= 1e-11), "{:?}", own.iter().map(|q| q.kkt).fold(0.0, f64::max));
}

/// The binding run's first step, from rest at the path's start: `f` gets the run's configuration,
/// the controller (Riccati backend) initialised there, its QP (14), the contraction constraint
/// (20) of the step, and the state.
fn at_the_first_binding_step(
    f: impl FnOnce(&RunConfig, &mut Controller, MpcProblem, mpcc::qp::SocConstraint, &Vector, f64),
) {
    at_the_first_step("contraction_binding", f)
}

/// As [`at_the_first_binding_step`], for configs/`name`.toml.
fn at_the_first_step(
    name: &str,
    f: impl FnOnce(&RunConfig, &mut Controller, MpcProblem, mpcc::qp::SocConstraint, &Vector, f64),
) {
    let (cfg, path, model, xi, th) = setup(name);
    let settings = mpcc::controller::ControllerSettings { backend: BackendKind::Riccati, ..cfg.controller.clone() };
    let mut c = Controller::new(path.as_ref(), model, settings).unwrap();
    c.initialise(&xi, th).unwrap();
    let p = c.problem(&xi, th, c.warm_start()).unwrap();
    let soc = c.contraction_constraint(&xi, th).unwrap();
    f(&cfg, &mut c, p, soc, &xi, th);
}

#[test]
fn a_riccati_qcqp_solve_is_tighter_than_the_qp_and_satisfies_the_cone() {
    // One binding QCQP, from rest at the start of the binding run: the QP violates (20), the
    // QCQP's solution satisfies it, costs more than the QP's (it is the QP with one more
    // constraint) and matches Clarabel's objective.
    at_the_first_binding_step(|cfg, c, mut p, soc, xi, th| {
        let mut riccati = RiccatiBackend::new(cfg.controller.solver);
        let qp = riccati.solve(&p);
        let i = soc.stage - 1;
        assert!(soc.lhs(&qp.xi[i], qp.theta[i]) > soc.rhs * (1.0 + 1e-6), "the QP already satisfies (20)");
        p.contraction = Some(soc.clone());
        let r = riccati.solve(&p);
        let cl = ClarabelBackend::new(cfg.controller.solver).solve(&p);
        assert_eq!((r.status, r.solver), (QpStatus::Solved, RiccatiBackend::NAME));
        assert!(soc.lhs(&r.xi[i], r.theta[i]) <= soc.rhs * (1.0 + 1e-12));
        assert!(r.objective > qp.objective);
        // J^a to 1e-9 relative: both are optimal to KKT ≤ 1e-13 (measured 2e-12)
        assert!((r.objective - cl.objective).abs() <= 1e-9 * cl.objective.abs(), "{} vs {}", r.objective, cl.objective);
        // the step then applies the QCQP's solution
        let out = c.step(xi, th).unwrap();
        assert_eq!((out.contraction, out.qcqp_solver), (ContractionOutcome::QcqpSolved, Some(RiccatiBackend::NAME)));
    });
}

#[test]
fn a_barely_binding_cone_is_held_to_its_tolerance_by_the_polish() {
    // (20) with its rhs moved to just below the QP's lhs: the QCQP's solution is then near the
    // QP's and the cone's multiplier small, so its gap |ν c| says little about c. Against
    // Clarabel on the same problem: the first input here does not depend on the cone (|Δu₀|
    // ~1e-16 A), J^a and (20)'s excess do.
    at_the_first_binding_step(|cfg, _, mut p, mut soc, _, _| {
        let i = soc.stage - 1;
        for shortfall in [1e-3, 1e-6, 1e-9] {
            let mut riccati = RiccatiBackend::new(cfg.controller.solver);
            p.contraction = None;
            let qp = riccati.solve(&p);
            soc.rhs = soc.lhs(&qp.xi[i], qp.theta[i]) * (1.0 - shortfall);
            p.contraction = Some(soc.clone());
            let polished = riccati.qcqp_polished();
            let r = riccati.solve(&p);
            let cl = ClarabelBackend::new(cfg.controller.solver).solve(&p);
            assert_eq!((r.status, r.solver), (QpStatus::Solved, RiccatiBackend::NAME), "shortfall {shortfall:e}");
            assert_eq!(riccati.qcqp_polished(), polished + 1, "shortfall {shortfall:e}: not polished");
            let excess = soc.lhs(&r.xi[i], r.theta[i]) - soc.rhs;
            let du = (&r.plan.u[0] - &cl.plan.u[0]).norm();
            let dj = (r.objective - cl.objective).abs() / cl.objective.abs();
            let excess_cl = soc.lhs(&cl.xi[i], cl.theta[i]) - soc.rhs;
            eprintln!(
            "shortfall {shortfall:e}: excess {excess:.2e} (Clarabel {excess_cl:.2e}, rhs {:.3e}), |du0| {du:.2e} A, \
             dJ {dj:.1e}, {} rounds",
            soc.rhs, r.iterations
        );
            // (20) to the scaled rows' tolerance (rhs ~ 1e4: 1e-8 absolute is ~1e-12 relative), the
            // first input to the bound, J^a to 1e-9 relative (as above)
            assert!(excess <= 1e-6, "shortfall {shortfall:e}: (20) exceeded by {excess:e}");
            assert!(du <= 1e-6 && dj <= 1e-9, "shortfall {shortfall:e}: |du0| {du:e} A, dJ {dj:e}");
        }
    });
}

#[test]
fn a_polish_that_holds_a_slack_cone_releases_it_and_the_iterations_start_where_they_would_have() {
    // (20) with its rhs above the QP's lhs: the cone is slack at the QCQP's optimum (the QP's),
    // so the polish, which holds it active, finds its multiplier ν negative and gives up. Its
    // iterations then start from the QP's iterate, restored, as they do without the polish: the
    // same solution bit for bit, and the polish's one round on top. At twice the lhs the cone is
    // far from active (|c| > FAR_C) and the round skips its second solve; at 1 + 1e-6 times it is
    // near, and ν is read after the second solve. On the XY table (the binding run) and on the
    // general structure (the slot).
    for name in ["contraction_binding", "slot_three_state_axes"] {
        at_the_first_step(name, |cfg, _, mut p, mut soc, _, _| {
            let i = soc.stage - 1;
            let mut with = RiccatiBackend::new(cfg.controller.solver);
            let mut without = RiccatiBackend::new(cfg.controller.solver).without_qcqp_polish();
            let qp = with.solve(&p);
            assert_eq!(without.solve(&p).plan.u, qp.plan.u, "{name}");
            for factor in [2.0, 1.0 + 1e-6] {
                let (mut with, mut without) = (with.clone(), without.clone());
                soc.rhs = factor * soc.lhs(&qp.xi[i], qp.theta[i]);
                p.contraction = Some(soc.clone());
                let (r, plain) = (with.solve(&p), without.solve(&p));
                assert_eq!((r.status, plain.status), (QpStatus::Solved, QpStatus::Solved), "{name} {factor}");
                assert_eq!(with.qcqp_polished(), 0, "{name} {factor}: a slack cone held active was accepted");
                assert_eq!((&r.plan.u, &r.plan.v), (&plain.plan.u, &plain.plan.v), "{name} {factor}");
                assert_eq!(r.iterations, plain.iterations + 1, "{name} {factor}");
            }
        });
    }
}

/// The Riccati backend on every problem's model with its axes coupled by 1e-300 (below every
/// entry's rounding, so the same dynamics), which sends it to the dense structure; it records the
/// iterations of each QP solved just before a QCQP.
struct Coupled {
    riccati: RiccatiBackend,
    last_qp: u32,
    qp_before_qcqp: Arc<Mutex<Vec<u32>>>,
}

impl QpBackend for Coupled {
    fn name(&self) -> &'static str {
        "coupled"
    }
    fn solve(&mut self, p: &MpcProblem) -> QpSolution {
        let mut a = p.model.a().clone();
        a[(0, 1)] += 1e-300;
        let mut q = p.clone();
        q.model = mpcc::model::LinearModel::new(a, p.model.b().clone(), p.model.position(), p.model.ts()).unwrap();
        assert_eq!(RiccatiBackend::structure_for(&q), "dense");
        let s = self.riccati.solve(&q);
        if q.contraction.is_some() {
            self.qp_before_qcqp.lock().unwrap().push(self.last_qp);
        } else {
            self.last_qp = s.iterations;
        }
        s
    }
}

#[test]
fn the_dense_structure_re_bases_the_shifted_plan_as_the_xy_structure_does() {
    // The binding run on the dense structure: after a QCQP step the next QP starts from the
    // previous QP's iterate, whose plan must be re-based on the QCQP's applied input (item 26).
    // Measured: the QPs before the QCQPs take 1.29 iterations on average, as on the XY structure
    // (4.3 before item 31); 7.4 without the re-basing, before item 29.
    let seen = Arc::new(Mutex::new(Vec::new()));
    let coupled = |s: SolverSettings| -> Box<dyn QpBackend> {
        Box::new(Coupled { riccati: RiccatiBackend::new(s), last_qp: 0, qp_before_qcqp: seen.clone() })
    };
    let run = binding_run_on(coupled, 0.0);
    let its = seen.lock().unwrap().clone();
    assert!(its.len() >= 100, "{} QCQPs", its.len());
    assert_eq!(run.summary.qcqp_solves, its.len());
    let mean = f64::from(its.iter().sum::<u32>()) / its.len() as f64;
    eprintln!(
        "dense structure, the QPs before the QCQPs: mean {mean:.2}, max {} iterations",
        its.iter().max().unwrap()
    );
    assert!(mean <= 2.0, "the QPs before the QCQPs: mean {mean:.2} iterations");
}

/// What [`Prover`] keeps: every QCQP (20) proved infeasible from its data, and every one ended
/// almost solved or solved by the polish near the end of its iterations, with its solution.
#[derive(Default)]
struct Kept {
    proven: Vec<MpcProblem>,
    almost: Vec<(MpcProblem, QpSolution)>,
    late: Vec<(MpcProblem, QpSolution)>,
}

type Seen = Arc<Mutex<Kept>>;

/// The Riccati backend, keeping what [`Kept`] lists.
struct Prover {
    riccati: RiccatiBackend,
    seen: Seen,
}

impl QpBackend for Prover {
    fn name(&self) -> &'static str {
        "prover"
    }
    fn solve(&mut self, p: &MpcProblem) -> QpSolution {
        let (unreachable, late) = (self.riccati.qcqp_unreachable(), self.riccati.qcqp_polished_late());
        let a = self.riccati.solve(p);
        let mut seen = self.seen.lock().unwrap();
        if self.riccati.qcqp_unreachable() > unreachable {
            assert_eq!((a.status, a.iterations, a.solver), (QpStatus::Infeasible, 0, RiccatiBackend::NAME));
            seen.proven.push(p.clone());
        }
        if self.riccati.qcqp_polished_late() > late {
            assert_eq!((a.status, a.solver), (QpStatus::Solved, RiccatiBackend::NAME));
            seen.late.push((p.clone(), a.clone()));
        }
        if a.status == QpStatus::AlmostSolved {
            seen.almost.push((p.clone(), a.clone()));
        }
        a
    }
}

/// The closed loop of configs/slot_three_state_axes.toml (a 6-state plant that is not (33), on a
/// closed slot, where Assumption 3 fails on some blocks) from rest, on the backend `backend`
/// makes for its configuration.
fn slot_run(backend: impl FnOnce(&RunConfig) -> Box<dyn QpBackend>) -> (RunConfig, mpcc::simulation::RunResult) {
    let (cfg, path, model, xi0, theta0) = setup("slot_three_state_axes");
    let options = RunOptions { max_steps: cfg.simulation.max_steps, ..RunOptions::default() };
    let c = Controller::new(path.as_ref(), model.clone(), cfg.controller.clone()).unwrap().with_backend(backend(&cfg));
    let run = ClosedLoop::new(c, Plant::nominal(&model), options, xi0, theta0).unwrap().run();
    (cfg, run)
}

#[test]
fn the_slots_qcqps_stay_in_the_backend_and_clarabel_agrees_with_each_proof_and_each_late_polish() {
    // configs/slot_three_state_axes.toml: Assumption 3 fails on some blocks, where (20) demands a
    // drop of V that θ's advance cannot give (spec/s3b-stability.md). Clarabel proved 240 of its
    // QCQPs infeasible with checked Farkas certificates; the backend proves them from the data
    // ([`mpcc::qp::SocConstraint::unreachable_margin`]) without an iteration. The QCQPs whose
    // iterations reach μ ≤ 1e-5 with the cone active try the polish there once: near the slot's
    // end (k = 1040-1070) that ends the iterations that stalled at the cone's rounding floor.
    let seen = Seen::default();
    let (cfg, run) = slot_run(|cfg| {
        let riccati = RiccatiBackend::new(cfg.controller.solver).with_full_duals();
        Box::new(Prover { riccati, seen: seen.clone() })
    });
    let log = &run.log[..run.summary.steps];
    let infeasible = log.iter().filter(|r| r.contraction == ContractionOutcome::Infeasible).count();
    let seen = seen.lock().unwrap();
    // the run of spec/s3b-stability.md's table: 240 steps infeasible, every one proven here, and
    // its 915 feasible QCQPs solved here too, none almost solved
    assert_eq!((infeasible, seen.proven.len()), (240, 240));
    let by_riccati = |r: &&mpcc::simulation::StepRecord| r.qcqp_solver == Some(RiccatiBackend::NAME);
    assert!(log.iter().filter(|r| r.contraction == ContractionOutcome::Infeasible).all(|r| by_riccati(&r)));
    assert_eq!(run.summary.qcqp_by_clarabel, 0);
    assert!(seen.almost.is_empty(), "{} almost solved", seen.almost.len());
    assert!(log.iter().all(|r| r.status == QpStatus::Solved));
    // 32 of the 32 tries solve (measured; the builds are bit-identical, so the count is exact)
    assert_eq!(seen.late.len(), 32);
    // every step within 40 iterations, QP and QCQP together (measured 24, the first QCQP of the
    // block at k = 1040; the stalls the polish ends took 73-102 without it)
    let longest = log.iter().map(|r| r.iterations).max().unwrap();
    assert!(longest <= 40, "{longest} iterations");
    // the run's factorisations, its QPs' and QCQPs' with each polish round, as reported
    // (measured, the builds being bit-identical; 5195 with the QP's penalty on the polish's held
    // bounds and cone, chord rounds and a two-sided cone gap, 5615 also without the polish near
    // the iterations' end)
    let total: u32 = log.iter().map(|r| r.iterations).sum();
    assert_eq!(total, 4227);
    // Each polished QCQP checked from the data alone (qp::kkt's relative residuals, the 1e-9 of
    // every solved QP of the suite; (20) to the backend's primal tolerance, [`cone_tolerance`])
    // and against Clarabel's full-tolerance solution of the same QCQP: the first input within the
    // 1e-6 A of every solved QCQP (`assert_each_agrees`), or, where (20)'s weakly determined first
    // input lies beyond it (measured: none of the 32; 1 of 36, 1.59e-6 A, with the QP's penalty
    // in the polish: the spread `assert_each_agrees` records over Clarabel's own perturbed
    // starts), J^a no more than 1e-12 relative above Clarabel's on a point as feasible.
    let mut clarabel = ClarabelBackend::new(cfg.controller.solver);
    let mut beyond = 0;
    for (p, a) in &seen.late {
        let r = kkt_residuals(&p.to_sparse(), &a.x, &a.z);
        assert!(r.max() <= 1e-9, "{r:?}");
        let soc = p.contraction.as_ref().unwrap();
        let excess = soc.lhs(&a.xi[soc.stage - 1], a.theta[soc.stage - 1]) - soc.rhs;
        let allowed = cone_tolerance(p, cfg.controller.solver.tol);
        assert!(excess <= allowed, "(20) exceeded by {excess:e}, allowed {allowed:e}");
        let full = clarabel.solve(p);
        assert_eq!(full.status, QpStatus::Solved);
        let du = (&a.plan.u[0] - &full.plan.u[0]).amax();
        let dj = (a.objective - full.objective) / full.objective.abs();
        assert!(du <= 1e-6 || dj <= 1e-12, "|Δu₀| = {du:e} A with J^a {dj:e} relative above Clarabel's");
        beyond += usize::from(du > 1e-6);
    }
    assert!(beyond <= 1, "{beyond} late polishes beyond 1e-6 A of Clarabel");
    // each proof is Clarabel's verdict too (its Infeasible is a checked Farkas certificate); one
    // in eight, to keep the test short (Clarabel takes ~10 ms a QCQP here)
    for p in seen.proven.iter().step_by(8) {
        let margin = p.contraction.as_ref().unwrap().unreachable_margin(p.theta0, p.limits.v_max).unwrap();
        assert_eq!(clarabel.solve(p).status, QpStatus::Infeasible, "proven by {margin:.3e}, but Clarabel disagrees");
    }
}

/// The Riccati backend, solving every QCQP (20) a second time beside, on a copy of itself without
/// the polish near the iterations' end; it records, per QCQP, whether that polish solved it,
/// whether the two solutions are the same bit for bit, and both iteration counts.
struct LateTwin {
    riccati: RiccatiBackend,
    seen: Arc<Mutex<Vec<Twins>>>,
}

/// Per QCQP: solved by the late polish, the same solution bit for bit, iterations with and without.
type Twins = (bool, bool, u32, u32);

impl QpBackend for LateTwin {
    fn name(&self) -> &'static str {
        "late twin"
    }
    fn solve(&mut self, p: &MpcProblem) -> QpSolution {
        if p.contraction.is_none() {
            return self.riccati.solve(p);
        }
        let other = self.riccati.clone().without_late_qcqp_polish().solve(p);
        let late = self.riccati.qcqp_polished_late();
        let a = self.riccati.solve(p);
        let bits = |s: &QpSolution| s.plan.u.iter().flatten().chain(&s.plan.v).map(|v| v.to_bits()).collect::<Vec<_>>();
        let record =
            (self.riccati.qcqp_polished_late() > late, bits(&a) == bits(&other), a.iterations, other.iterations);
        self.seen.lock().unwrap().push(record);
        a
    }
}

#[test]
fn a_late_polish_that_fails_leaves_the_qcqps_iterations_as_they_were() {
    // Every QCQP of the slot's run solved with and without the polish near the iterations' end,
    // from the same backend state: where the polish did not solve, the solution is the same bit
    // for bit (the try put the point back), and the iterations are the same or more by the
    // rounds of a try that failed.
    let seen = Arc::new(Mutex::new(Vec::new()));
    let (_, run) =
        slot_run(|cfg| Box::new(LateTwin { riccati: RiccatiBackend::new(cfg.controller.solver), seen: seen.clone() }));
    assert_eq!(run.summary.qcqp_by_clarabel, 0);
    let seen = seen.lock().unwrap();
    let mut failed = 0;
    for &(late, same, with, without) in seen.iter().filter(|q| !q.0) {
        assert!(same && with >= without, "{:?}", (late, same, with, without));
        // a failed try costs at most its 5 rounds
        assert!(with <= without + 5, "{with} against {without}");
        failed += usize::from(with > without);
    }
    let polished = seen.iter().filter(|q| q.0).count();
    // measured (the builds are bit-identical): 32 solved by the late polish, no try failed
    assert_eq!((polished, failed), (32, 0));
}

#[test]
fn without_the_polish_the_slots_stalling_qcqps_end_almost_solved_on_the_best_point_passed() {
    // The iterations alone: QCQPs near the slot's end stall near their optimum with the dual
    // residual above tol. Each ends almost solved, on the best point its starts passed, instead
    // of going to Clarabel.
    let seen = Seen::default();
    let (cfg, run) = slot_run(|cfg| {
        let riccati = RiccatiBackend::new(cfg.controller.solver).with_full_duals().without_qcqp_polish();
        Box::new(Prover { riccati, seen: seen.clone() })
    });
    let log = &run.log[..run.summary.steps];
    let seen = seen.lock().unwrap();
    let steps: Vec<usize> = log.iter().filter(|r| r.status == QpStatus::AlmostSolved).map(|r| r.k).collect();
    assert_eq!(seen.almost.len(), steps.len());
    // measured (the builds are bit-identical); a QCQP failing both starts would go to Clarabel:
    // none does (k = 357 did while the first QCQP of a block started from the last block's QCQP),
    // nor with the polish (above)
    assert_eq!(&steps[..], &[1041, 1043, 1046, 1048, 1050, 1055, 1057, 1058][..]);
    let to_clarabel: Vec<usize> =
        log.iter().filter(|r| r.qcqp_solver.is_some_and(|s| s != RiccatiBackend::NAME)).map(|r| r.k).collect();
    assert_eq!((&to_clarabel[..], run.summary.qcqp_by_clarabel), (&[][..], 0));
    // Checked from the data alone (qp::kkt's relative residuals): within 1e-9, the bound every
    // solved QP of the suite meets; the first input within 1e-6 A of Clarabel's full-tolerance
    // solution of the same QCQP, the bound of every solved QCQP's (`assert_each_agrees`: (20)'s
    // first input is weakly determined).
    for (k, (p, a)) in steps.iter().zip(seen.almost.iter()) {
        let r = kkt_residuals(&p.to_sparse(), &a.x, &a.z);
        assert!(r.max() <= 1e-9, "k = {k}: {r:?}");
        let full = ClarabelBackend::new(cfg.controller.solver).solve(p);
        assert_eq!(full.status, QpStatus::Solved, "k = {k}");
        let du = (&a.plan.u[0] - &full.plan.u[0]).amax();
        eprintln!("k = {k}: KKT {:.1e}, |Δu₀| = {du:.1e} A", r.max());
        assert!(du <= 1e-6, "k = {k}: |Δu₀| = {du:e} A");
    }
}

#[test]
fn the_general_structures_fixed_size_kernels_give_the_run_time_sized_ones_results_bit_for_bit() {
    // the slot's 6-state plant: n_s = 10, n_w = 3, one of the sizes built with constants; the whole
    // closed loop, QPs and QCQPs, against the kernels that take the sizes at run time
    let (_, fixed) = slot_run(|cfg| Box::new(RiccatiBackend::new(cfg.controller.solver)));
    let (_, dynamic) = slot_run(|cfg| Box::new(RiccatiBackend::new(cfg.controller.solver).with_run_time_sizes()));
    assert_eq!(fixed.log.len(), dynamic.log.len());
    for (a, b) in fixed.log.iter().zip(&dynamic.log) {
        let bits = |r: &mpcc::simulation::StepRecord| r.u.iter().chain(&r.xi).map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            (bits(a), a.v.to_bits(), a.iterations, a.status),
            (bits(b), b.v.to_bits(), b.iterations, b.status),
            "k {}",
            a.k
        );
    }
}

#[test]
fn the_slots_axes_split_into_f_s_blocks_gives_the_whole_stage_recursion_s_closed_loop() {
    // the slot's axes are decoupled, so its stages are factored in F's block order (dense/axes/):
    // the same closed loop, QPs and QCQPs (the cone's block permuted with the stage), as the
    // recursion over the whole stage
    let (_, split) = slot_run(|cfg| Box::new(RiccatiBackend::new(cfg.controller.solver)));
    let (_, whole) = slot_run(|cfg| Box::new(RiccatiBackend::new(cfg.controller.solver).without_axis_split()));
    assert_eq!(split.summary.steps, whole.summary.steps);
    let (mut worst, mut same_iterations) = (0.0f64, 0);
    for (a, b) in split.log[..split.summary.steps].iter().zip(&whole.log) {
        assert_eq!((a.contraction, a.status), (b.contraction, b.status), "k {}", a.k);
        worst = a.u.iter().zip(&b.u).fold(worst, |m, (p, q)| m.max((p - q).abs()));
        same_iterations += usize::from(a.iterations == b.iterations);
    }
    let steps = split.summary.steps;
    eprintln!("split vs whole stages: max |Δu| {worst:.2e} A, equal iterations on {same_iterations} of {steps} steps");
    // every QP and QCQP is solved to the IPM's tolerance from other roundings, and the closed loop
    // carries the differences on: 2.5e-7 A measured (near the slot's end, where the QCQPs end at the
    // cone's rounding floor); 1e-6 A is the bound the structures keep against Clarabel
    assert!(worst <= 1e-6, "{worst:.2e} A");
    assert!(same_iterations * 10 >= steps * 9, "{same_iterations} of {steps}");
}

#[test]
fn the_reach_bound_proves_infeasibility_exactly_when_theta_cannot_advance_far_enough() {
    // p = 100, stage j = 40, v_max = 0.1 mm: from θ_k = −100 mm, V_j ≥ p(100 − 4) = 9600
    let soc = |rhs: f64| mpcc::qp::SocConstraint {
        stage: 40,
        chol_upper: mpcc::model::Matrix::identity(2, 2),
        xi_d: Vector::zeros(2),
        grad_xi_d: Vector::zeros(2),
        theta_hat: -96.0,
        p: 100.0,
        rhs,
    };
    let margin = soc(9500.0).unreachable_margin(-100.0, 0.1).unwrap();
    // 9600 − 9500, up to the rounding of 100 · 96 (exact) and 0.1 · 40 (4.000000000000001)
    assert!((margin - 100.0).abs() < 1e-9, "{margin}");
    assert_eq!(soc(9600.0).unreachable_margin(-100.0, 0.1), None, "on the bound: reachable (θ_j = −96)");
    assert_eq!(soc(9700.0).unreachable_margin(-100.0, 0.1), None);
    // the bound is met: ξ on ξ_d and θ_j = θ_k + j v_max gives V = 9600 exactly
    let at = soc(9600.0);
    assert!((at.lhs(&Vector::zeros(2), -96.0) - 9600.0).abs() < 1e-9);
}

#[test]
fn an_infeasibility_the_reach_bound_does_not_show_is_certified_by_the_backends_own_multipliers() {
    // The first QCQP of the binding run (the XY table) and of the slot (a 6-state plant that is
    // not (33), on the general structure) with (20)'s bound just above what θ's advance alone can
    // give (the reach bound's p(−θ_k − j v_max), so `unreachable_margin` proves nothing): reaching
    // it would also need ξ on the path at full speed, which the bounded inputs cannot give, and
    // Clarabel proves it infeasible (a checked Farkas certificate). The iterations' multipliers
    // grow along a Farkas direction; completed on the dynamics rows, they pass
    // `farkas_certificate` from the data (margins within 1e-9 of 1, measured), so the backend
    // reports it infeasible itself, and nothing goes to Clarabel.
    // Certified at iterations 41-43 on the binding run, 33-35 on the slot (measured; 64-100 when
    // the failed run's end was tested): 45 with room for rounding. On the slot (20)'s bound 2 above
    // the reach bound is feasible (Clarabel solves it): solved there too, not certified.
    let cases =
        [("contraction_binding", [1e-3, 0.1, 10.0], None), ("slot_three_state_axes", [1e-3, 0.1, 1.0], Some(2.0))];
    for (name, infeasible, feasible) in cases {
        at_the_first_step(name, |cfg, _, mut p, soc, _, _| {
            let least = soc.p * (-p.theta0 - soc.stage as f64 * p.limits.v_max);
            let mut riccati = RiccatiBackend::new(cfg.controller.solver);
            let mut clarabel = ClarabelBackend::new(cfg.controller.solver);
            let with_rhs = |rhs| mpcc::qp::SocConstraint { rhs, ..soc.clone() };
            for (case, above) in infeasible.into_iter().enumerate() {
                assert_eq!(with_rhs(least + above).unreachable_margin(p.theta0, p.limits.v_max), None);
                p.contraction = Some(with_rhs(least + above));
                assert_eq!(clarabel.solve(&p).status, QpStatus::Infeasible, "{name}: {above} above the reach bound");
                let r = riccati.solve(&p);
                assert_eq!((r.status, r.solver), (QpStatus::Infeasible, RiccatiBackend::NAME), "{name}: {above}");
                assert!(r.iterations <= 45, "{name}: {above}: {} iterations", r.iterations);
                assert_eq!((riccati.qcqp_certified(), riccati.qcqp_fallbacks()), (case as u64 + 1, 0), "{name}");
            }
            // feasible bounds: (20)'s own (on the binding run), or one further above: solved
            let rhs = feasible.map_or(soc.rhs, |above| least + above);
            p.contraction = Some(with_rhs(rhs));
            assert_eq!(clarabel.solve(&p).status, QpStatus::Solved, "{name}: {rhs}");
            let r = riccati.solve(&p);
            let counts = (riccati.qcqp_certified(), riccati.qcqp_fallbacks());
            assert_eq!((r.status, r.solver, counts), (QpStatus::Solved, RiccatiBackend::NAME, (3, 0)), "{name}");
        });
    }
}
