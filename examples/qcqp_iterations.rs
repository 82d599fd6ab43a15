//! spec/performance.md's "Two warm starts" table: the binding reference run
//! (configs/contraction_binding.toml) on the Riccati backend, started at θ₀ and at θ₀ moved by
//! rounding-level offsets, with the iterations of each QCQP (20) and of the QP (14) solved just
//! before it, and the QCQPs handed to Clarabel. The fallback count is chaotic at the cone's
//! rounding floor, so one start cannot compare two builds; this prints twelve.
//! Run: `cargo run --release --example qcqp_iterations` (12 closed loops, ~5 s).
use mpcc::config::RunConfig;
use mpcc::controller::Controller;
use mpcc::qp::{BackendKind, MpcProblem, QpBackend, QpSolution, RiccatiBackend};
use mpcc::simulation::{rest_at_start, ClosedLoop, Plant, RunOptions};
use std::sync::{Arc, Mutex};

/// Per QCQP: the preceding QP's iterations, the QCQP's, whether Clarabel solved it, and whether
/// the backend started it a second time.
type Seen = Arc<Mutex<Vec<(u32, u32, bool, bool)>>>;

struct Recorder {
    riccati: RiccatiBackend,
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
        self.riccati.solve_into(p, out);
        if p.contraction.is_some() {
            let retried = self.riccati.qcqp_retries() > retries;
            self.seen.lock().unwrap().push((
                self.last_qp,
                out.iterations,
                out.solver == BackendKind::Clarabel,
                retried,
            ));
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
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/contraction_binding.toml");
    let cfg = RunConfig::read(&file).map_err(|e| e.to_string())?;
    let path = cfg.path.build().map_err(|e| e.to_string())?;
    let model = cfg.controller_model().map_err(|e| e.to_string())?;
    println!(
        "| θ₀ offset (mm) | QCQPs | QP before: median, mean its | QCQP median its | QP + QCQP median its | \
         started twice | by Clarabel |"
    );
    println!("|---|---|---|---|---|---|---|");
    for offset in [0.0, 1e-12, -1e-12, 2e-12, -2e-12, 3e-12, -3e-12, 5e-12, -5e-12, 1e-11, -1e-11, 2e-11] {
        let (xi0, th0) = rest_at_start(path.as_ref(), &model);
        let seen = Seen::default();
        let recorder = Recorder { riccati: RiccatiBackend::new(cfg.controller.solver), last_qp: 0, seen: seen.clone() };
        let c = Controller::new(path.as_ref(), model.clone(), cfg.controller.clone())
            .map_err(|e| e.to_string())?
            .with_backend(Box::new(recorder));
        let opts = RunOptions { ts: cfg.ts(), ..RunOptions::default() };
        ClosedLoop::new(c, Plant::nominal(&model), opts, xi0, th0 + offset).map_err(|e| e.to_string())?.run();
        let seen = seen.lock().unwrap().clone();
        let qp: Vec<f64> = seen.iter().map(|s| f64::from(s.0)).collect();
        let own: Vec<&(u32, u32, bool, bool)> = seen.iter().filter(|s| !s.2).collect();
        println!(
            "| {offset:e} | {} | {}, {:.1} | {} | {} | {} | {} |",
            seen.len(),
            median(qp.clone()),
            qp.iter().sum::<f64>() / qp.len().max(1) as f64,
            median(own.iter().map(|s| f64::from(s.1)).collect()),
            median(own.iter().map(|s| f64::from(s.0 + s.1)).collect()),
            seen.iter().filter(|s| s.3).count(),
            seen.len() - own.len()
        );
    }
    Ok(())
}
