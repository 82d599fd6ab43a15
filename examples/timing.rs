//! Median per-step time of the Riccati backend along both Table III runs, and its IPM
//! iteration counts (`cargo run --release --example timing`); for profiling under `perf` or
//! callgrind. `timing 1 steps` prints one line per step instead, `k iterations`, in the order of
//! the steps (spec/performance.md, "The tail in instructions").
use mpcc::qp::BackendKind;
use mpcc::reference::*;

fn main() {
    let passes: usize = std::env::args().nth(1).map_or(3, |v| v.parse().unwrap_or(3));
    let per_step = std::env::args().nth(2).as_deref() == Some("steps");
    for pass in 0..passes {
        if !per_step {
            println!("pass {pass}");
        }
        for row in &TABLE_III {
            let opts =
                ReproduceOptions { contraction: false, backend: BackendKind::Riccati, ..ReproduceOptions::default() };
            let run = run_row(row, &opts).expect("valid settings");
            let n = run.summary.steps;
            if per_step {
                run.log[..n].iter().for_each(|r| println!("{} {}", r.k, r.iterations));
                continue;
            }
            let mut t: Vec<f64> = run.log[..n].iter().map(|r| r.solve_time).collect();
            let mut it: Vec<u32> = run.log[..n].iter().map(|r| r.iterations).collect();
            t.sort_by(f64::total_cmp);
            it.sort();
            println!(
                "({}, {}): median {:.3} ms, p99 {:.3} ms, max {:.3} ms; iterations median {} max {}",
                row.q_c,
                row.q_theta,
                t[n / 2] * 1e3,
                t[n * 99 / 100] * 1e3,
                t[n - 1] * 1e3,
                it[n / 2],
                it[n - 1]
            );
        }
    }
}
