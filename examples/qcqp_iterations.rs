//! spec/performance.md's "The QCQP (20)": the binding reference run
//! (configs/contraction_binding.toml) on the Riccati backend, started at θ₀ and at θ₀ moved by
//! rounding-level offsets, with the iterations of each QCQP (20) and of the QP (14) solved just
//! before it, the QCQPs the polish solved, and those handed to Clarabel. The fallback count is chaotic at the cone's
//! rounding floor, so one start cannot compare two builds; this prints twelve.
//! Run: `cargo run --release --example qcqp_iterations` (12 closed loops, ~5 s). With
//! `-- --vs-clarabel` every QCQP is also solved by Clarabel, and two last columns give the largest
//! |u₀ − u₀(Clarabel)| of each start and how many of its QCQPs differ by more than 1e-6 A, with
//! how many of those have a J^a below Clarabel's, on a point as feasible (spec/performance.md,
//! "Steps", "Layout", "The QCQP (20)"; ~20 s).
use mpcc::config::RunConfig;
use mpcc::controller::Controller;
use mpcc::qp::{ClarabelBackend, MpcProblem, QpBackend, QpSolution, RiccatiBackend};
use mpcc::simulation::{rest_at_start, ClosedLoop, Plant, RunOptions};
use std::sync::{Arc, Mutex};

/// One QCQP of a run.
#[derive(Debug, Clone, Copy)]
struct Qcqp {
    /// The iterations of the QP solved just before it, and its own.
    qp_iterations: u32,
    iterations: u32,
    by_clarabel: bool,
    /// Whether the backend started it a second time.
    retried: bool,
    /// Whether the polish solved it (without iterations).
    polished: bool,
    /// |u₀ − u₀(Clarabel)| (A) and J^a − J^a(Clarabel), when Clarabel solves it beside.
    du: f64,
    dj: f64,
}

type Seen = Arc<Mutex<Vec<Qcqp>>>;

struct Recorder {
    riccati: RiccatiBackend,
    clarabel: Option<ClarabelBackend>,
    last_qp: u32,
    seen: Seen,
}

impl QpBackend for Recorder {
    fn name(&self) -> &'static str {
        "recorder"
    }
    fn solve(&mut self, p: &MpcProblem) -> QpSolution {
        let mut out = QpSolution::empty();
        self.solve_into(p, &mut out);
        out
    }
    fn solve_into(&mut self, p: &MpcProblem, out: &mut QpSolution) {
        let retries = self.riccati.qcqp_retries();
        let polished = self.riccati.qcqp_polished();
        self.riccati.solve_into(p, out);
        if p.contraction.is_some() {
            let (du, dj) = self.clarabel.as_mut().map_or((f64::NAN, f64::NAN), |c| {
                let by = c.solve(p);
                ((&by.plan.u[0] - &out.plan.u[0]).norm(), out.objective - by.objective)
            });
            self.seen.lock().unwrap().push(Qcqp {
                qp_iterations: self.last_qp,
                iterations: out.iterations,
                by_clarabel: out.solver == mpcc::ClarabelBackend::NAME,
                retried: self.riccati.qcqp_retries() > retries,
                polished: self.riccati.qcqp_polished() > polished,
                du,
                dj,
            });
        } else {
            self.last_qp = out.iterations;
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn main() -> Result<(), String> {
    let vs_clarabel = std::env::args().any(|a| a == "--vs-clarabel");
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/contraction_binding.toml");
    let cfg = RunConfig::read(&file).map_err(|e| e.to_string())?;
    let path = cfg.path.build().map_err(|e| e.to_string())?;
    let model = cfg.controller_model().map_err(|e| e.to_string())?;
    let (extra, rule) = if vs_clarabel {
        (" worst \\|Δu₀\\| (A) | over 1e-6 A (of them, J^a below Clarabel's) |", "---|---|")
    } else {
        ("", "")
    };
    println!(
        "| θ₀ offset (mm) | QCQPs | QP before: median, mean its | QCQP median, max its | QP + QCQP median, max \
         its | polished | started twice | by Clarabel |{extra}"
    );
    println!("|---|---|---|---|---|---|---|---|{rule}");
    for offset in [0.0, 1e-12, -1e-12, 2e-12, -2e-12, 3e-12, -3e-12, 5e-12, -5e-12, 1e-11, -1e-11, 2e-11] {
        let (xi0, th0) = rest_at_start(path.as_ref(), &model);
        let seen = Seen::default();
        let recorder = Recorder {
            riccati: RiccatiBackend::new(cfg.controller.solver),
            clarabel: vs_clarabel.then(|| ClarabelBackend::new(cfg.controller.solver)),
            last_qp: 0,
            seen: seen.clone(),
        };
        let c = Controller::new(path.as_ref(), model.clone(), cfg.controller.clone())
            .map_err(|e| e.to_string())?
            .with_backend(Box::new(recorder));
        let opts = RunOptions::default();
        ClosedLoop::new(c, Plant::nominal(&model), opts, xi0, th0 + offset).map_err(|e| e.to_string())?.run();
        let seen = seen.lock().unwrap().clone();
        let qp: Vec<f64> = seen.iter().map(|s| f64::from(s.qp_iterations)).collect();
        let own: Vec<&Qcqp> = seen.iter().filter(|s| !s.by_clarabel).collect();
        let worst = seen.iter().map(|s| s.du).fold(0.0, f64::max);
        let over = seen.iter().filter(|s| s.du > 1e-6).count();
        let below = seen.iter().filter(|s| s.du > 1e-6 && s.dj < 0.0).count();
        let both = |s: &&Qcqp| s.qp_iterations + s.iterations;
        println!(
            "| {offset:e} | {} | {}, {:.1} | {}, {} | {}, {} | {} | {} | {} |{}",
            seen.len(),
            median(qp.clone()),
            qp.iter().sum::<f64>() / qp.len().max(1) as f64,
            median(own.iter().map(|s| f64::from(s.iterations)).collect()),
            own.iter().map(|s| s.iterations).max().unwrap_or(0),
            median(own.iter().map(|s| f64::from(both(s))).collect()),
            own.iter().map(both).max().unwrap_or(0),
            seen.iter().filter(|s| s.polished).count(),
            seen.iter().filter(|s| s.retried).count(),
            seen.len() - own.len(),
            if vs_clarabel { format!(" {worst:.3e} | {over} ({below}) |") } else { String::new() }
        );
    }
    Ok(())
}
