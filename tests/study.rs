//! The studies and the bench as a library (src/study.rs, src/bench.rs): the sweep's grid, its
//! shares and its CSV, the Pareto front, the merge of shares, the robustness table's markdown, and
//! the bench's statistics. Every expected value is worked by hand from the definitions in the
//! functions' documentation (nearest rank, non-domination, i mod N), not read back from the code.

use mpcc::bench::{
    configured, configured_on, horizons, measure, median_and_range, percentile, riccati_build, step_times, table_iii,
};
use mpcc::config::RunConfig;
use mpcc::contraction::ContractionSettings;
use mpcc::controller::{ContractionOutcome, ControllerSettings};
use mpcc::model::xy_table::Discretisation;
use mpcc::path::Line;
use mpcc::qp::BackendKind;
use mpcc::reference::{reference_path, settings_for, ReproduceOptions, PAPER_STEP_TIME, REFERENCE_V_MAX, TABLE_III};
use mpcc::simulation::{simulate, RunResult, RunStatus, SimulationSettings};
use mpcc::study::{
    merge_sweep_csv, pareto_front, robustness_markdown, sweep, sweep_csv, trade_offs, RobustnessRow, Shard, SweepGrid,
    SweepPoint, MAX_GRID_POINTS, SWEEP_COLUMNS,
};

/// A real closed loop of ~25 steps: a 5 mm line at Table III's fast weights.
fn short_run() -> RunResult {
    let line = Line::new([0.0, 0.0], [5.0, 0.0]).unwrap();
    simulate(&line, &SimulationSettings::nominal(Discretisation::Zoh), &ControllerSettings::paper(10.0, 10.0, 0.22))
        .unwrap()
}

/// `base` with the given status and the metrics the sweep's CSV and front read.
fn with_metrics(base: &RunResult, time: Option<f64>, error: f64) -> RunResult {
    let mut r = base.clone();
    r.summary.traversal_time = time;
    r.summary.max_contour_error = error;
    r.status = if time.is_some() { RunStatus::Completed } else { RunStatus::MaxSteps };
    r
}

fn point(point: usize, grid_points: usize, result: RunResult) -> SweepPoint {
    SweepPoint { point, grid_points, q_c: 10.0 * (point + 1) as f64, q_theta: 0.5, v_max: 0.2, result }
}

#[test]
fn percentile_is_the_nearest_rank_and_the_median_comes_with_the_range() {
    let v: Vec<f64> = (1..=101).map(f64::from).collect();
    // rank round((len − 1) p): 100 p here
    assert_eq!(percentile(&v, 0.0), 1.0);
    assert_eq!(percentile(&v, 0.5), 51.0);
    assert_eq!(percentile(&v, 0.99), 100.0);
    assert_eq!(percentile(&v, 0.994), 100.0);
    assert_eq!(percentile(&v, 0.995), 101.0, "99.5 rounds away from zero");
    assert_eq!(percentile(&v, 1.0), 101.0);
    assert_eq!(percentile(&v, 1.5), 101.0, "a fraction above 1 is the largest, not out of bounds");
    // four values: the median's rank round(1.5) = 2, the third value
    assert_eq!(percentile(&[1.0, 2.0, 3.0, 4.0], 0.5), 3.0);
    assert_eq!(percentile(&[7.0], 0.99), 7.0);
    assert!(percentile(&[], 0.5).is_nan());

    assert_eq!(median_and_range(&[4.0, -1.0, 3.0, 10.0, 0.5]), (3.0, (-1.0, 10.0)));
    assert_eq!(median_and_range(&[2.0]), (2.0, (2.0, 2.0)));
    let (m, (lo, hi)) = median_and_range(&[]);
    assert!(m.is_nan() && lo.is_nan() && hi.is_nan());
}

/// `base` with solve times `scale` × (1..=steps in a fixed shuffle) µs, iterations 1, 2, 3, 1, …,
/// every third controlled step a solved QCQP, and the rows after the controlled steps slow by 1 s
/// (which no statistic may read).
fn timed(base: &RunResult, scale: f64) -> RunResult {
    let mut r = base.clone();
    let n = r.summary.steps;
    for (i, l) in r.log.iter_mut().enumerate() {
        if i < n {
            l.solve_time = scale * ((i * 7) % n + 1) as f64 * 1e-6;
            l.iterations = (i % 3) as u32 + 1;
            l.contraction = if i % 3 == 0 { ContractionOutcome::QcqpSolved } else { ContractionOutcome::SatisfiedByQp };
        } else {
            l.solve_time = 1.0;
            l.iterations = 1000;
            l.contraction = ContractionOutcome::QcqpSolved;
        }
    }
    r
}

#[test]
fn the_bench_statistics_are_those_of_the_controlled_steps_and_the_median_run() {
    let base = short_run();
    let n = base.summary.steps;
    assert!(n >= 20 && n % 7 != 0 && base.log.len() > n, "{n} controlled steps of {} rows", base.log.len());
    let r = timed(&base, 1.0);
    // (7 i mod n) + 1 over i < n is a permutation of 1..=n when 7 and n are coprime
    let expected: Vec<f64> = (1..=n).map(|j| j as f64 * 1e-6).collect();
    assert_eq!(step_times(&r), expected);

    // three runs at 1×, 3× and 2× the times: each statistic is the median over the runs, the 2× run's
    let runs = [timed(&base, 1.0), timed(&base, 3.0), timed(&base, 2.0)];
    let mut calls = 0;
    let row = measure("riccati", "(10, 10)", 3, || {
        calls += 1;
        Ok::<_, ()>(runs[calls - 1].clone())
    })
    .unwrap();
    assert_eq!(calls, 3);
    let nearest = |p: f64| ((n - 1) as f64 * p).round() as usize + 1; // the rank's value in µs
    assert_eq!((row.backend.as_str(), row.setting.as_str(), row.steps), ("riccati", "(10, 10)", n));
    let ms = |us: f64| us * 1e-3;
    assert!((row.median_ms - ms(2.0 * nearest(0.5) as f64)).abs() < 1e-15, "{}", row.median_ms);
    assert!((row.run_medians_ms.0 - ms(nearest(0.5) as f64)).abs() < 1e-15);
    assert!((row.run_medians_ms.1 - ms(3.0 * nearest(0.5) as f64)).abs() < 1e-15);
    assert!((row.p99_ms - ms(2.0 * nearest(0.99) as f64)).abs() < 1e-15);
    assert!((row.max_ms - ms(2.0 * n as f64)).abs() < 1e-15, "the final row's 1 s is not a step");
    // iterations 1, 2, 3 repeating over the n controlled steps
    let its = (0..n).map(|i| (i % 3 + 1) as f64).sum::<f64>() / n as f64;
    assert_eq!(row.mean_iterations, its);
    // the QCQP steps are i = 0, 3, 6, …: their times 2 × (7 i mod n + 1) µs, median by nearest rank
    let mut q: Vec<f64> = (0..n).step_by(3).map(|i| 2.0 * ((i * 7) % n + 1) as f64 * 1e-6).collect();
    q.sort_by(f64::total_cmp);
    assert_eq!(row.qcqp_steps, q.len());
    assert!((row.qcqp_median_ms - q[((q.len() - 1) as f64 * 0.5).round() as usize] * 1e3).abs() < 1e-15);
    assert_eq!(row.qcqp_by_clarabel, base.summary.qcqp_by_clarabel);
    assert!((row.vs_paper - PAPER_STEP_TIME / (row.median_ms * 1e-3)).abs() < 1e-9 * row.vs_paper);
    assert!(row.run_s > 0.0 && row.run_s < 1.0, "the wall time of returning a clone: {}", row.run_s);
    assert!(row.ratio_to_riccati.is_nan(), "set by the callers that measure both backends");
    assert_eq!(row.build, riccati_build());
    assert!(["avx2", "baseline"].contains(&riccati_build()));

    // no repeats is one run; an error of a run is the measurement's
    let mut calls = 0;
    measure("riccati", "x", 0, || {
        calls += 1;
        Ok::<_, ()>(base.clone())
    })
    .unwrap();
    assert_eq!(calls, 1);
    let mut calls = 0;
    let e = measure("riccati", "x", 3, || {
        calls += 1;
        if calls == 2 {
            Err("second run")
        } else {
            Ok(base.clone())
        }
    });
    assert_eq!((e, calls), (Err("second run"), 2));
}

#[test]
fn a_configured_bench_measures_each_backend_and_divides_by_the_riccati_median() {
    let cfg = RunConfig::from_toml(
        "[path]\nkind = \"line\"\nstart = [0.0, 0.0]\nend = [4.0, 3.0]\n\n[controller]\nhorizon = 20\nu_max = 1.0\nv_max = 0.22\n\n\
         [controller.weights]\nq_c = 10.0\nq_l = 1000.0\nq_theta = 10.0\nr = [[5.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 0.0, 2000.0]]\n",
        "line5.toml",
    )
    .unwrap();
    let rows = configured(&cfg, "line", 1).unwrap();
    assert_eq!(
        rows.iter().map(|r| (r.backend.as_str(), r.setting.as_str())).collect::<Vec<_>>(),
        [("clarabel", "line"), ("riccati", "line")]
    );
    // the same 5 mm at the same speed under either backend
    assert_eq!(rows[0].steps, rows[1].steps);
    assert!(rows[0].steps > 10, "{}", rows[0].steps);
    assert_eq!(rows[1].ratio_to_riccati, 1.0);
    assert_eq!(rows[0].ratio_to_riccati, rows[0].median_ms / rows[1].median_ms);
    // one backend alone: no Riccati row to divide by
    let alone = configured_on(&cfg, "line", 1, &[BackendKind::Clarabel]).unwrap();
    assert_eq!(alone.len(), 1);
    assert!(alone[0].ratio_to_riccati.is_nan());
}

#[test]
fn the_table_iii_bench_runs_both_backends_on_both_rows() {
    let rows = table_iii(1).unwrap();
    let names: Vec<_> = rows.iter().map(|r| (r.backend.as_str(), r.setting.as_str())).collect();
    assert_eq!(
        names,
        [("clarabel", "(10, 10)"), ("riccati", "(10, 10)"), ("clarabel", "(1000, 0.1)"), ("riccati", "(1000, 0.1)")]
    );
    for pair in rows.chunks(2) {
        let (clarabel, riccati) = (&pair[0], &pair[1]);
        // the same closed loop under either backend (their plans agree within 1e-6 A)
        assert_eq!(clarabel.steps, riccati.steps, "{}", clarabel.setting);
        assert!(clarabel.steps > 700, "{clarabel:?}");
        // each row is its backend's: warm Riccati steps take 1.35-1.51 iterations, Clarabel's cold
        // ones 14-15 (spec/performance.md's bench table)
        assert!(riccati.mean_iterations < 2.0 && clarabel.mean_iterations > 10.0, "{clarabel:?}\n{riccati:?}");
        assert_eq!(riccati.ratio_to_riccati, 1.0);
        assert_eq!(clarabel.ratio_to_riccati, clarabel.median_ms / riccati.median_ms);
    }
}

#[test]
fn the_horizon_rows_are_the_five_horizons_divided_by_n_50_within_a_repeat() {
    let rows = horizons(1).unwrap();
    assert_eq!(rows.iter().map(|r| r.horizon).collect::<Vec<_>>(), [10, 25, 50, 100, 200]);
    assert_eq!(rows[2].ratio_to_50, 1.0);
    for r in &rows {
        assert!(r.median_ms > 0.0 && r.median_ms <= r.max_ms, "N = {}: {r:?}", r.horizon);
        // one repeat: its median is the range's both ends
        assert_eq!(r.run_medians_ms, (r.median_ms, r.median_ms));
        // the ratio is of the times in s, the medians are in ms: 1e-14 covers the two roundings of × 1e3
        assert!((r.ratio_to_50 - r.median_ms / rows[2].median_ms).abs() < 1e-14 * r.ratio_to_50, "{r:?}");
        assert!(r.iterations.0 >= 1.0 && r.iterations.0 <= r.iterations.1, "N = {}: {:?}", r.horizon, r.iterations);
    }
    // each row is the run at its own horizon, without (20), on the Riccati backend: the iterations
    // of a separate run at N = 10 and at N = 50 (which differ), counted here from its step log
    let path = reference_path();
    let sim = SimulationSettings::nominal(Discretisation::Zoh);
    let opts = ReproduceOptions { contraction: false, backend: BackendKind::Riccati, ..ReproduceOptions::default() };
    let iterations_at = |horizon: usize| {
        let s = ControllerSettings { horizon, ..settings_for(&TABLE_III[0], &opts) };
        let r = simulate(&path, &sim, &s).unwrap();
        let its: Vec<f64> = r.log[..r.summary.steps].iter().map(|l| f64::from(l.iterations)).collect();
        (its.iter().sum::<f64>() / its.len() as f64, its.iter().copied().fold(0.0, f64::max))
    };
    let (at_10, at_50) = (iterations_at(10), iterations_at(50));
    assert_ne!(at_10, at_50);
    assert_eq!((rows[0].iterations, rows[2].iterations), (at_10, at_50));
}

#[test]
fn a_sweep_grid_is_every_setting_in_the_order_v_max_q_c_q_theta_and_refuses_by_option() {
    let grid =
        SweepGrid { q_c: vec![10.0, 1000.0], q_theta: vec![0.1, 10.0, 5.0], v_max: vec![0.2, 0.3], contraction: false };
    let all = grid.settings().unwrap();
    assert_eq!(all.len(), 12);
    for (iv, &v) in grid.v_max.iter().enumerate() {
        for (ic, &c) in grid.q_c.iter().enumerate() {
            for (it, &t) in grid.q_theta.iter().enumerate() {
                let (c2, t2, v2, s) = &all[iv * 6 + ic * 3 + it];
                assert_eq!((*c2, *t2, *v2), (c, t, v));
                let mut expected = ControllerSettings::paper(c, t, v);
                expected.backend = BackendKind::Riccati;
                assert_eq!(s, &expected);
            }
        }
    }
    let with = SweepGrid { contraction: true, ..grid.clone() }.settings().unwrap();
    assert!(with.iter().all(|(.., s)| s.contraction == Some(ContractionSettings::paper())));

    // the grid's size: 1 to MAX_GRID_POINTS, both ends included
    let sized = |a: usize, b: usize| SweepGrid {
        q_c: vec![10.0; a],
        q_theta: vec![10.0; b],
        v_max: vec![0.2],
        contraction: false,
    };
    assert_eq!(sized(1, 1).settings().unwrap().len(), 1);
    assert_eq!(sized(100, 100).settings().unwrap().len(), MAX_GRID_POINTS);
    for (a, b, value) in [(0, 1, "0 × 1 × 1 = 0 points"), (101, 100, "101 × 100 × 1 = 10100 points")] {
        let e = sized(a, b).settings().unwrap_err();
        assert_eq!((e.field.as_str(), e.value.as_str()), ("--q-c × --q-theta × --v-max", value));
    }
    // a bad value is named by its command-line option
    for (q_c, q_theta, v_max, option) in
        [(-1.0, 10.0, 0.2, "--q-c"), (10.0, 0.0, 0.2, "--q-theta"), (10.0, 10.0, 1e9, "--v-max")]
    {
        let g = SweepGrid { q_c: vec![10.0, q_c], q_theta: vec![q_theta], v_max: vec![v_max], contraction: false };
        assert_eq!(g.settings().unwrap_err().field, option);
    }
}

#[test]
fn shards_are_i_mod_n_disjoint_and_whole() {
    assert_eq!(Shard::parse("3/8").unwrap(), Shard { index: 3, count: 8 });
    assert_eq!(Shard::parse(" 2 / 5 ").unwrap(), Shard { index: 2, count: 5 });
    assert_eq!(Shard::parse("10000/10000").unwrap(), Shard { index: MAX_GRID_POINTS, count: MAX_GRID_POINTS });
    assert_eq!(Shard::parse("1/1").unwrap(), Shard::WHOLE);
    for bad in ["0/3", "4/3", "3", "a/3", "3/b", "1/10001", "-1/3", "", "1/0"] {
        let e = Shard::parse(bad).unwrap_err();
        assert_eq!((e.field.as_str(), e.value.as_str()), ("--shard", bad));
        assert!(e.allowed.contains("1 <= I <= N <= 10000"), "{}", e.allowed);
    }
    let shares: Vec<Shard> = (1..=3).map(|index| Shard { index, count: 3 }).collect();
    for i in 0..30 {
        let holding: Vec<usize> = shares.iter().filter(|s| s.holds(i)).map(|s| s.index).collect();
        assert_eq!(holding, [i % 3 + 1], "point {i}");
    }
    assert!((0..30).all(|i| Shard::WHOLE.holds(i)));
}

#[test]
fn a_sweep_runs_its_share_of_the_grid_as_simulate_runs_each_point() {
    let grid =
        SweepGrid { q_c: vec![10.0, 1000.0], q_theta: vec![10.0], v_max: vec![REFERENCE_V_MAX], contraction: false };
    let progress = std::sync::Mutex::new(Vec::new());
    let points =
        sweep(&grid, Shard { index: 2, count: 2 }, &|done, total| progress.lock().unwrap().push((done, total)))
            .unwrap();
    assert_eq!(progress.into_inner().unwrap(), [(1, 1)]);
    assert_eq!(points.len(), 1);
    let p = &points[0];
    assert_eq!((p.point, p.grid_points, p.q_c, p.q_theta, p.v_max), (1, 2, 1000.0, 10.0, REFERENCE_V_MAX));
    // the point is the closed loop of its settings on the reference contour, state for state
    let settings = &grid.settings().unwrap()[1].3;
    let direct = simulate(&reference_path(), &SimulationSettings::nominal(Discretisation::Zoh), settings).unwrap();
    assert_eq!(p.result.status, RunStatus::Completed);
    assert_eq!(p.result.log.len(), direct.log.len());
    assert!(p.result.log.iter().zip(&direct.log).all(|(a, b)| a.xi == b.xi && a.theta == b.theta && a.u == b.u));

    // a share with no points runs nothing; a refused grid runs nothing
    let called = std::sync::atomic::AtomicBool::new(false);
    let one = SweepGrid { q_c: vec![10.0], ..grid.clone() };
    let flag = |_: usize, _: usize| called.store(true, std::sync::atomic::Ordering::Relaxed);
    assert!(sweep(&one, Shard { index: 3, count: 3 }, &flag).unwrap().is_empty());
    let bad = SweepGrid { q_c: vec![-10.0], ..grid };
    assert!(sweep(&bad, Shard::WHOLE, &flag).unwrap_err().to_string().contains("--q-c"));
    assert!(!called.load(std::sync::atomic::Ordering::Relaxed));
}

#[test]
fn the_front_holds_the_completed_points_no_other_beats_in_both() {
    // (time, error): (2, 3) and its twin tie; (3, 4) is beaten by (2, 3); (1, 6) by (1, 5) at equal time;
    // (4, 3) by (2, 3) at equal error; an incomplete run is never on it
    let pts = [
        Some((1.0, 5.0)),
        Some((2.0, 3.0)),
        Some((2.0, 3.0)),
        Some((3.0, 4.0)),
        None,
        Some((1.0, 6.0)),
        Some((4.0, 3.0)),
    ];
    assert_eq!(pareto_front(&pts), [true, true, true, false, false, false, false]);
    assert_eq!(pareto_front(&[None, Some((9.0, 9.0))]), [false, true], "a None beats nothing");
    assert!(pareto_front(&[]).is_empty());
}

#[test]
fn the_sweep_csv_has_one_row_per_point_and_the_front_over_the_completed_ones() {
    let base = short_run();
    let points = [
        point(0, 3, with_metrics(&base, Some(0.8), 0.01)),
        point(1, 3, with_metrics(&base, None, 0.001)),
        point(2, 3, with_metrics(&base, Some(0.9), 0.02)),
    ];
    let csv = sweep_csv(&points);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], SWEEP_COLUMNS);
    assert_eq!(lines.len(), 4);
    let s = &base.summary;
    assert_eq!(s.path_lost_at, None);
    let tail = format!(
        "{:?},{},{},{},{},{}",
        s.max_theta_mismatch, "", s.solver_failures, s.qcqp_solves, s.qcqp_failures, s.qcqp_infeasible
    );
    assert_eq!(lines[1], format!("0,3,10.0,0.5,0.2,Completed,0.8,0.01,{tail},true"));
    // the incomplete run has no time, and its smaller error beats no one: it is not on the front
    assert_eq!(lines[2], format!("1,3,20.0,0.5,0.2,MaxSteps,,0.001,{tail},false"));
    assert_eq!(lines[3], format!("2,3,30.0,0.5,0.2,Completed,0.9,0.02,{tail},false"));

    let offs = trade_offs(&csv);
    assert_eq!(
        offs.iter().map(|t| (t.point, t.time, t.error, t.on_front)).collect::<Vec<_>>(),
        [(0, 0.8, 0.01, true), (2, 0.9, 0.02, false)]
    );
    assert_eq!(offs[1].setting, (30.0, 0.5, 0.2));
    assert!(offs.iter().all(|t| !t.table3));
}

#[test]
fn a_trade_off_is_table_iii_only_at_its_weights_and_its_v_max() {
    let header = format!("{SWEEP_COLUMNS}\n");
    let row = |p: usize, c: f64, t: f64, v: f64, time: &str, front: &str| {
        format!("{p},9,{c:?},{t:?},{v:?},Completed,{time},0.01,0.0,,0,0,0,0,{front}\n")
    };
    let csv = header
        + &row(0, 10.0, 10.0, REFERENCE_V_MAX, "0.75", "true")
        + &row(1, 1000.0, 0.1, REFERENCE_V_MAX, "0.8", "false")
        + &row(2, 10.0, 10.0, 0.3, "0.7", "true")
        + &row(3, 1000.0, 10.0, REFERENCE_V_MAX, "0.9", "false")
        + &row(4, 10.0, 0.1, REFERENCE_V_MAX, "0.9", "false")
        + &row(5, 10.0, 10.0, REFERENCE_V_MAX, "", "false")
        + "not,a,row\n";
    let offs = trade_offs(&csv);
    assert_eq!(
        offs.iter().map(|t| (t.point, t.table3, t.on_front)).collect::<Vec<_>>(),
        [(0, true, true), (1, true, false), (2, false, true), (3, false, false), (4, false, false)]
    );
    assert_eq!(offs[0].time, 0.75);
}

#[test]
fn shares_merge_into_the_whole_grid_s_file_and_bad_shares_are_named() {
    let base = short_run();
    // point 2 is on its own share's front, but point 1 in the other share beats it
    let all = [
        point(0, 4, with_metrics(&base, Some(0.8), 0.05)),
        point(1, 4, with_metrics(&base, Some(0.7), 0.01)),
        point(2, 4, with_metrics(&base, Some(0.75), 0.02)),
        point(3, 4, with_metrics(&base, None, 0.0)),
    ];
    let a = sweep_csv(&[all[0].clone(), all[2].clone()]);
    let b = sweep_csv(&[all[1].clone(), all[3].clone()]);
    assert!(a.lines().nth(2).unwrap().ends_with(",true"), "{a}");
    let whole = sweep_csv(&all);
    let merged = merge_sweep_csv(&[("b.csv".into(), b.clone()), ("a.csv".into(), a.clone())]).unwrap();
    assert_eq!(merged, whole);
    assert!(merged.lines().nth(3).unwrap().ends_with(",false"), "{merged}");

    let err = |shares: &[(&str, &str)]| {
        let owned: Vec<(String, String)> = shares.iter().map(|(n, t)| (n.to_string(), t.to_string())).collect();
        merge_sweep_csv(&owned).unwrap_err().to_string()
    };
    assert_eq!(
        err(&[("a.csv", &a), ("h.csv", "point,x\n")]),
        format!("h.csv: line 1: not the header of a sweep.csv (`{SWEEP_COLUMNS}`)")
    );
    let short = format!("{SWEEP_COLUMNS}\n{}\n1,4,x\n", a.lines().nth(1).unwrap());
    assert_eq!(err(&[("s.csv", &short)]), "s.csv: line 3: not a row of the header's columns");
    let beyond = a.replacen("\n0,4,", "\n4,4,", 1);
    assert_eq!(
        err(&[("p.csv", &beyond)]),
        "p.csv: line 2: `point` and `grid_points` must be whole numbers, point < grid_points"
    );
    let other = b.replace("\n1,4,", "\n1,5,").replace("\n3,4,", "\n3,5,");
    assert_eq!(
        err(&[("a.csv", &a), ("o.csv", &other)]),
        "o.csv: line 2: a grid of 5 points, but a.csv holds a grid of 4: shares of different sweeps"
    );
    assert_eq!(err(&[("a.csv", &a), ("a2.csv", &a)]), "a2.csv: line 2: point 0 is also in a.csv: shares overlap");
    assert_eq!(
        err(&[("a.csv", &a)]),
        "a.csv: 2 of the grid's 4 points are in no file (points 1, 3): a share is missing"
    );
    let wide: Vec<SweepPoint> = (0..3).map(|p| point(p, 20, base.clone())).collect();
    assert_eq!(
        err(&[("w.csv", &sweep_csv(&wide)), ("v.csv", &format!("{SWEEP_COLUMNS}\n"))]),
        "w.csv, v.csv: 17 of the grid's 20 points are in no file (points 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, …): a share is missing"
    );
    let eleven: Vec<SweepPoint> = (0..9).map(|p| point(p, 19, base.clone())).collect();
    assert!(err(&[("e.csv", &sweep_csv(&eleven))])
        .ends_with("(points 9, 10, 11, 12, 13, 14, 15, 16, 17, 18): a share is missing"));
    assert_eq!(err(&[("e.csv", &format!("{SWEEP_COLUMNS}\n"))]), "e.csv: no rows to merge");
    assert_eq!(merge_sweep_csv(&[]).unwrap_err().to_string(), ": no rows to merge");
}

#[test]
fn the_robustness_table_prints_four_decimals_a_dash_for_no_traversal_and_where_theta_stalled() {
    let base = short_run();
    let mut stalled = with_metrics(&base, None, 0.11114);
    stalled.log.last_mut().unwrap().theta = -0.0254;
    let rows = [
        RobustnessRow { case: "nominal".into(), runs: vec![with_metrics(&base, Some(0.7594), 0.80804), stalled] },
        RobustnessRow { case: "one run".into(), runs: vec![with_metrics(&base, Some(1.0), 1.0)] },
    ];
    assert_eq!(
        robustness_markdown(&rows),
        "| case | (10, 10) max ε^c (mm) | (10, 10) T (s) | (1000, 0.1) max ε^c (mm) | (1000, 0.1) T (s) | status |\n\
         |---|---|---|---|---|---|\n\
         | nominal | 0.8080 | 0.759 | 0.1111 | — | Completed, MaxSteps (θ stalled at -0.025 mm) |\n\
         | one run | 1.0000 | 1.000 | Completed |\n"
    );
    let mut empty = with_metrics(&base, None, 0.0);
    empty.log.clear();
    let nan = robustness_markdown(&[RobustnessRow { case: "c".into(), runs: vec![empty] }]);
    assert!(nan.ends_with("| c | 0.0000 | — | MaxSteps (θ stalled at NaN mm) |\n"), "{nan}");
}
