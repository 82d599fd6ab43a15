//! The Riccati backend against Clarabel on a corpus of paths, weights, v_max, horizons and
//! discretisations, including runs that lose the path (spec/performance.md, "Accuracy"): on
//! every step both solve the same QP (14); every QP that Clarabel solves, the Riccati backend
//! solves too (itself, or by its documented fallback to Clarabel, which its solution records).

use mpcc::controller::{Controller, ControllerSettings};
use mpcc::model::xy_table::Discretisation;
use mpcc::path::{Arc, Line, Path};
use mpcc::qp::{BackendKind, ClarabelBackend, MpcProblem, QpBackend, QpSolution, RiccatiBackend};
use mpcc::simulation::{rest_at_start, SimulationSettings};
use std::sync::{Arc as Shared, Mutex};

/// Per step: (Clarabel usable, Riccati usable, Riccati's solver, |Δu₀| if both usable).
type Seen = Shared<Mutex<Vec<(bool, bool, &'static str, f64)>>>;

struct Twin {
    riccati: RiccatiBackend,
    clarabel: ClarabelBackend,
    seen: Seen,
}

impl QpBackend for Twin {
    fn name(&self) -> &'static str {
        "twin"
    }
    fn solve(&mut self, p: &MpcProblem) -> QpSolution {
        let a = self.riccati.solve(p);
        if p.contraction.is_none() {
            let b = self.clarabel.solve(p);
            let (ua, ub) = (a.status.is_usable(), b.status.is_usable());
            let du = if ua && ub { (&a.plan.u[0] - &b.plan.u[0]).norm() } else { f64::NAN };
            self.seen.lock().unwrap().push((ub, ua, a.solver, du));
        }
        a
    }
}

/// One corpus case: a path, (q_c, q_θ), v_max, N and the discretisation.
struct Case {
    name: String,
    path: Box<dyn Path>,
    weights: (f64, f64),
    v_max: f64,
    horizon: usize,
    discretisation: Discretisation,
}

/// The corpus: a deterministic walk over the grid (SplitMix64, seed 16), and
/// issue 16's half circle (R = 50 mm, v_max = 1, (10, 10), Euler), which loses the path.
fn corpus() -> Vec<Case> {
    let mut cases = vec![Case {
        name: "half circle R 50, v_max 1.0 (issue 16)".into(),
        path: Box::new(Arc::new([0.0, 50.0], 50.0, -std::f64::consts::FRAC_PI_2, std::f64::consts::PI).unwrap()),
        weights: (10.0, 10.0),
        v_max: 1.0,
        horizon: 50,
        discretisation: Discretisation::Euler,
    }];
    let mut state: u64 = 16;
    let mut pick = |n: usize| {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) % n as u64) as usize
    };
    let weights = [(10.0, 10.0), (1000.0, 0.1), (100.0, 1.0)];
    let v_max = [0.05, 0.2, 0.5, 1.0];
    let horizons = [10, 25, 50];
    for i in 0..8 {
        let radius = [5.0, 20.0, 80.0][pick(3)];
        let sweep = [1.0, 2.5, 4.0][pick(3)];
        let path: Box<dyn Path> = if pick(4) == 0 {
            let a = [0.3, 1.2, 2.4][pick(3)];
            Box::new(Line::new([0.0, 0.0], [60.0 * f64::cos(a), 60.0 * f64::sin(a)]).unwrap())
        } else {
            Box::new(Arc::new([0.0, radius], radius, -std::f64::consts::FRAC_PI_2, sweep).unwrap())
        };
        let (w, v, n) = (weights[pick(3)], v_max[pick(4)], horizons[pick(3)]);
        let d = if pick(2) == 0 { Discretisation::Euler } else { Discretisation::Zoh };
        cases.push(Case {
            name: format!("case {i}: {} mm, ({}, {}), v_max {v}, N {n}, {d:?}", path.length().round(), w.0, w.1),
            path,
            weights: w,
            v_max: v,
            horizon: n,
            discretisation: d,
        });
    }
    cases
}

#[test]
fn the_riccati_backend_solves_every_qp_that_clarabel_solves_on_the_corpus() {
    let (mut steps, mut own, mut fallback, mut riccati_only, mut worst) = (0, 0, 0, 0, 0.0f64);
    for case in corpus() {
        let sim = SimulationSettings { max_steps: Some(250), ..SimulationSettings::nominal(case.discretisation) };
        let mut s = ControllerSettings::paper(case.weights.0, case.weights.1, case.v_max);
        s.horizon = case.horizon;
        s.backend = BackendKind::Riccati;
        let model = sim.controller_model();
        let seen: Seen = Shared::new(Mutex::new(Vec::new()));
        let twin = Twin {
            riccati: RiccatiBackend::new(s.solver),
            clarabel: ClarabelBackend::new(s.solver),
            seen: seen.clone(),
        };
        let c = Controller::new(case.path.as_ref(), model.clone(), s).unwrap().with_backend(Box::new(twin));
        let (xi, th) = rest_at_start(case.path.as_ref(), &model);
        let run = mpcc::simulation::ClosedLoop::new(c, sim.plant_model(), sim.options(), xi, th).unwrap().run();
        let seen = seen.lock().unwrap();
        for (k, &(clarabel, riccati, solver, du)) in seen.iter().enumerate() {
            assert!(
                riccati || !clarabel,
                "{}: solve {k}: Clarabel solved a QP that the Riccati backend did not",
                case.name
            );
            if riccati && !clarabel {
                riccati_only += 1;
            }
            if riccati && clarabel {
                match solver {
                    RiccatiBackend::NAME => own += 1,
                    ClarabelBackend::NAME => fallback += 1,
                    other => panic!("{}: solve {k}: unknown solver {other}", case.name),
                }
                // 1e-5 A: the bound of tests/spec_riccati.rs (measured ≤ 6.5e-7 A on Table III)
                // unless the path is lost, where the QPs' first inputs are ill-determined
                if run.summary.path_lost_at.is_none() {
                    assert!(du <= 1e-5, "{}: solve {k}: |Δu0| = {du:e} A", case.name);
                }
                worst = worst.max(du);
            }
        }
        steps += seen.len();
        let handed: Vec<usize> =
            run.log.iter().filter(|r| r.qp_solver == Some(ClarabelBackend::NAME)).map(|r| r.k).collect();
        eprintln!(
            "{}: {} solves, {:?}, path lost at {:?}, QP fallbacks {} at k = {handed:?}",
            case.name,
            seen.len(),
            run.status,
            run.summary.path_lost_at,
            run.summary.qp_by_clarabel
        );
        if case.name.contains("issue 16") {
            // The steps issue 16 names, where the iterations lost their grip (a numerical error,
            // then Clarabel): since the active-set polish (spec/performance.md, "The active-set polish") the
            // backend solves them itself, and this corpus has no fallback left.
            for k in [132, 135, 165, 167] {
                let row = run.log.iter().find(|r| r.k == k).expect("the half circle runs past k = 167");
                assert_eq!(row.qp_solver, Some(RiccatiBackend::NAME), "half circle, k = {k}: {row:?}");
                assert!(row.status.is_usable(), "half circle, k = {k}: {row:?}");
            }
            // After the path is lost, numerical errors remain, and the documented fallback takes
            // them (Clarabel fails on them too): measured 23 QPs, none before k = 181.
            let lost = run.summary.path_lost_at.expect("the half circle loses the path");
            assert!(run.summary.qp_by_clarabel > 0);
            assert!(run.log.iter().all(|r| r.qp_solver != Some(ClarabelBackend::NAME) || r.k > lost));
        }
    }
    eprintln!("{steps} QPs: {own} by the Riccati backend, {fallback} by its fallback, {riccati_only} only it solved; worst |Δu0| {worst:e} A");
    assert!(own >= 50 * fallback, "{own} own, {fallback} fallbacks");
}
