//! The golden trajectory format as spec/golden-format.md states it: the worked example on that
//! page, rows keyed by k, required and optional columns, the vocabularies, and the comparison of
//! summary metrics.

use mpcc::config::RunConfig;
use mpcc::golden::{compare, compare_metrics, default_tolerance, MetricRules, Trajectory, COLUMNS};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The ```csv blocks of spec/golden-format.md.
fn spec_examples() -> Vec<String> {
    let text = std::fs::read_to_string(root().join("spec/golden-format.md")).unwrap();
    text.split("```csv\n").skip(1).map(|b| b.split("```").next().unwrap().to_string()).collect()
}

fn gold() -> (String, Trajectory) {
    let text = std::fs::read_to_string(root().join("golden/table3_qc10_qt10.csv")).unwrap();
    let t = Trajectory::from_csv(&text, "gold").unwrap();
    (text, t)
}

/// The golden text with `f(column index, cells)` applied to every data row.
fn edit(text: &str, f: impl Fn(&mut Vec<String>)) -> String {
    let mut seen_columns = false;
    text.lines()
        .map(|l| {
            if l.starts_with('#') || !seen_columns {
                seen_columns |= !l.starts_with('#');
                return l.to_string();
            }
            let mut cells: Vec<String> = l.split(',').map(String::from).collect();
            f(&mut cells);
            cells.join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn col(name: &str) -> usize {
    COLUMNS.iter().position(|c| *c == name).unwrap()
}

#[test]
fn the_worked_example_is_what_simulate_writes_and_compares_as_stated() {
    let blocks = spec_examples();
    assert_eq!(blocks.len(), 2, "spec/golden-format.md has two csv examples");
    let full = Trajectory::from_csv(&blocks[0], "spec example 1").unwrap();
    let minimal = Trajectory::from_csv(&blocks[1], "spec example 2").unwrap();
    assert_eq!(full.rows.len(), 5);
    // the first block is what `mpcc simulate --config configs/golden_example.toml` writes today
    let file = root().join("configs/golden_example.toml");
    let cfg = RunConfig::read(&file).unwrap();
    let path = cfg.path.build().unwrap();
    let run = cfg.closed_loop(path.as_ref()).unwrap().run();
    let ours = Trajectory::from_log(&run.log, cfg.golden_header("configs/golden_example.toml"), cfg.state_columns());
    assert!(COLUMNS.iter().all(|c| ours.has(c)), "a trajectory from a log has every column");
    let exact = compare(&full, &ours, |_| 0.0);
    assert!(exact.matches(0), "{exact:?}");
    assert_eq!(ours.to_csv().trim(), blocks[0].trim(), "the spec's example is out of date");
    // the final row: inputs 0, status none
    assert_eq!((full.status[4].as_str(), full.contraction[4].as_str()), ("none", "none"));
    assert_eq!(full.rows[4][col("u_x")], 0.0);
    // the minimal third-party form matches it under the default tolerances, as stated
    let c = compare(&full, &minimal, default_tolerance);
    assert!(c.matches(0), "{c:?}");
    assert_eq!(c.only_in.0.len(), 10, "{:?}", c.only_in);
    let theta = c.columns.iter().find(|d| d.column == "theta").unwrap();
    assert!(theta.max_abs > 1e-8 && theta.max_abs < 1e-7, "stated: 5e-8 mm, {}", theta.max_abs);
    // and --metrics says MISMATCH: the run stops at the step cap
    let m = compare_metrics(&full, &minimal, &MetricRules::default());
    assert_eq!(m[0].pass, Some(false));
}

#[test]
fn rows_are_matched_by_k_and_a_range_difference_is_reported() {
    let (text, g) = gold();
    // a log that starts at k = 1 (the row k = 0 dropped)
    let mut lines: Vec<&str> = text.lines().collect();
    let first = lines.iter().position(|l| l.starts_with("k,")).unwrap() + 1;
    lines.remove(first);
    let late = Trajectory::from_csv(&lines.join("\n"), "late").unwrap();
    let c = compare(&g, &late, default_tolerance);
    assert_eq!(c.first_divergence, None, "aligned by k, the common rows agree");
    assert_eq!(c.common_rows, g.rows.len() - 1);
    assert!(!c.matches(0) && c.matches(1));
    assert!(c.rows_message().contains("b has k = 1..759 (759 rows)"), "{}", c.rows_message());
    // aligning by index instead would have shifted every row by one sample
    let shifted = edit(&text, |cells| {
        let k: i64 = cells[0].parse().unwrap();
        cells[0] = (k + 1).to_string();
    });
    let c = compare(&g, &Trajectory::from_csv(&shifted, "shifted").unwrap(), default_tolerance);
    assert_eq!(c.first_divergence, Some(1), "{:?}", c.first_divergence);
}

#[test]
fn t_is_compared_with_a_tolerance_and_ec_true_with_its_sign() {
    let (text, g) = gold();
    // t accumulated by t += Ts: 1e-16-level differences, within the 1e-9 s tolerance
    let acc = std::cell::Cell::new(0.0f64);
    let accumulated = edit(&text, |cells| {
        cells[1] = format!("{:?}", acc.get());
        acc.set(acc.get() + 0.001);
    });
    let c = compare(&g, &Trajectory::from_csv(&accumulated, "acc").unwrap(), default_tolerance);
    let t = c.columns.iter().find(|d| d.column == "t").unwrap();
    assert!(t.max_abs > 0.0 && c.matches(0), "{t:?}");
    // an unsigned distance in ec_true is a mismatch where the stage is on the left of the path
    let unsigned = edit(&text, |cells| {
        let e: f64 = cells[col("ec_true")].parse().unwrap();
        cells[col("ec_true")] = format!("{:?}", e.abs());
    });
    let c = compare(&g, &Trajectory::from_csv(&unsigned, "abs").unwrap(), default_tolerance);
    let e = c.columns.iter().find(|d| d.column == "ec_true").unwrap();
    let worst_left = g.column("ec_true").unwrap().iter().copied().fold(0.0, f64::min);
    assert!(e.first_divergence.is_some() && (e.max_abs - 2.0 * worst_left.abs()).abs() < 1e-12, "{e:?}");
}

#[test]
fn only_the_required_columns_are_needed_and_bad_files_are_refused_at_the_line() {
    let ok = "# mpcc golden trajectory, format 3\nv,u_y,u_x,theta,y,x,t,k,ec_true,extra\n\
              0.1,0,0.5,-1,0,0,0,0,0,7\n0,0,0,-0.9,0,0.01,0.001,1,0.002,7\n";
    let t = Trajectory::from_csv(ok, "ok").unwrap();
    assert_eq!(t.ignored, vec!["extra".to_string()]);
    assert!(t.has("ec_true") && !t.has("theta_r") && !t.has("status"));
    assert_eq!(t.rows[1][col("x")], 0.01);
    assert!(t.rows[1][col("psi_x")].is_nan());
    let err = |text: &str| Trajectory::from_csv(text, "f.csv").unwrap_err().to_string();
    let head = "# mpcc golden trajectory, format 3\n";
    let e = err(&format!("{head}k,t,x,y,theta,u_x,u_y,v\n0,0,0,0,-1,0,0,0\n"));
    assert!(e.contains("f.csv") && e.contains("line 2") && e.contains("ec_true"), "{e}");
    let e = err(&format!("{head}k,t,x,y,theta,u_x,u_y,v,ec_true,x\n"));
    assert!(e.contains("`x` appears twice"), "{e}");
    let cols = "k,t,x,y,theta,u_x,u_y,v,ec_true,status\n";
    let e = err(&format!("{head}{cols}0,0,0,0,-1,0,0,0,0,OSQP_SOLVED\n"));
    assert!(e.contains("line 3, column") && e.contains("OSQP_SOLVED") && e.contains("almost_solved"), "{e}");
    let e = err(&format!("{head}{cols}1,0,0,0,-1,0,0,0,0,solved\n1,0,0,0,-1,0,0,0,0,solved\n"));
    assert!(e.contains("line 4") && e.contains("strictly increasing"), "{e}");
    let e = err(&format!("{head}{cols}0.5,0,0,0,-1,0,0,0,0,solved\n"));
    assert!(e.contains("not a non-negative integer"), "{e}");
    let e = err(&format!("{head}{cols}0,0,,0,-1,0,0,0,0,solved\n"));
    assert!(e.contains("empty cell in the required column `x`"), "{e}");
    let e = err(&format!("{head}{cols}0,0,0,0,-1,0,0,0,0,none+fallback\n"));
    assert!(e.contains("none+fallback"), "{e}");
    assert!(err("k,t\n").contains("first line"));
    // the column is the 1-based character position of the cell: `OSQP_SOLVED` starts at 20
    let e = err(&format!("{head}{cols}0,0,0,0,-1,0,0,0,0,OSQP_SOLVED\n"));
    assert!(e.contains("line 3, column 20:"), "{e}");
    // the contraction vocabulary is checked too, and an empty optional cell is a missing value
    let with_contraction = "k,t,x,y,theta,u_x,u_y,v,ec_true,theta_r,contraction\n";
    let e = err(&format!("{head}{with_contraction}0,0,0,0,-1,0,0,0,0,-1,binding\n"));
    assert!(
        e.contains("line 3, column 23:") && e.contains("contraction `binding`") && e.contains("qcqp_solved"),
        "{e}"
    );
    let t = Trajectory::from_csv(&format!("{head}{with_contraction}0,0,0,0,-1,0,0,0,0,,qcqp_solved\n"), "f").unwrap();
    assert!(t.rows[0][col("theta_r")].is_nan() && t.contraction == ["qcqp_solved"]);
    // the mpcc-written golden round-trips exactly
    let (_, g) = gold();
    assert_eq!(Trajectory::from_csv(&g.to_csv(), "again").unwrap(), g);
}

#[test]
fn metrics_pass_where_trajectories_drift_and_fail_on_a_wrong_metric() {
    let (text, g) = gold();
    let rules = MetricRules::default();
    let verdict = |t: &str| {
        let b = Trajectory::from_csv(t, "b").unwrap();
        let m = compare_metrics(&g, &b, &rules);
        let failed: Vec<&str> = m.iter().filter(|d| d.pass == Some(false)).map(|d| d.metric).collect();
        (compare(&g, &b, default_tolerance).matches(0), failed)
    };
    // currents 0.01 A off everywhere: the trajectory check fails, the metrics hold
    let drift = edit(&text, |cells| {
        let u: f64 = cells[col("u_x")].parse().unwrap();
        cells[col("u_x")] = format!("{:?}", u + 0.01);
    });
    assert_eq!(verdict(&drift), (false, vec![]));
    // max |ε^c| 5 % high: only that metric fails
    let worse = edit(&text, |cells| {
        let e: f64 = cells[col("ec_true")].parse().unwrap();
        cells[col("ec_true")] = format!("{:?}", 1.05 * e);
    });
    assert_eq!(verdict(&worse).1, vec!["max_contour_error_mm"]);
    // two samples slower (t stretched by 761/759): traversal fails, 1 sample is allowed
    for (scale, fails) in [(761.0 / 759.0, true), (760.0 / 759.0, false)] {
        let slow = edit(&text, |cells| {
            let t: f64 = cells[1].parse().unwrap();
            cells[1] = format!("{:?}", t * scale);
        });
        assert_eq!(verdict(&slow).1.contains(&"traversal_time_s"), fails, "scale {scale}");
    }
    // an incomplete run has no traversal time
    let mut lines: Vec<&str> = text.lines().collect();
    lines.truncate(lines.len() - 3);
    assert!(verdict(&lines.join("\n")).1.contains(&"traversal_time_s"));
    let m = compare_metrics(&g, &g, &rules);
    assert!(m.iter().all(|d| d.pass != Some(false)) && m.len() == 6, "{m:?}");
    assert_eq!(m[0].a, Some(0.759));
}

/// Spec map: golden format: the compare tolerances in code are the ones the spec's column table
/// states, read from spec/golden-format.md.
#[test]
fn default_tolerances_are_the_spec_tables() {
    let text = std::fs::read_to_string(root().join("spec/golden-format.md")).unwrap();
    let table = text.split("## Columns").nth(1).unwrap().split("\n\n").nth(1).unwrap();
    let (mut checked, mut own) = (0, 0);
    for line in table.lines().skip(2) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let (names, tol) = (cells[1], cells[6]);
        let value = match tol.split_whitespace().next().unwrap() {
            "exact" => 0.0,
            v => v.parse::<f64>().unwrap_or_else(|_| panic!("tolerance `{tol}` of {names}")),
        };
        for name in names.split(", ").filter(|n| COLUMNS.contains(n)) {
            assert_eq!(default_tolerance(name), value, "{name}: the spec says {tol}");
            checked += 1;
        }
        // a model of one's own: the columns the row names, and one far past them
        for name in names.split(", ").filter(|n| mpcc::golden::is_own_column(n)) {
            let far = format!("{}17", name.trim_end_matches(|c: char| c.is_ascii_digit()));
            for n in [name, far.as_str()] {
                assert_eq!(default_tolerance(n), value, "{n}: the spec says {tol}");
            }
            own += 1;
        }
    }
    assert_eq!(checked, COLUMNS.len(), "every numeric column has its row in the table");
    assert_eq!(own, 4, "xi_0, xi_1, u_2, u_3");
    // not a column of one's own: a leading zero, u_1 (that is u_y), no index
    for n in ["xi_01", "u_1", "xi_"] {
        assert_eq!(default_tolerance(n), 1e-6, "{n}");
    }
}

/// Spec map: golden format: a difference equal to the tolerance matches, NaN equals NaN only, and
/// a bad tolerance is refused.
#[test]
fn a_difference_at_the_tolerance_matches_and_nan_is_equal_only_to_nan() {
    let (text, a) = gold();
    let tol_x = default_tolerance("x");
    // every x moved by exactly its tolerance (a dyadic 2^-10 mm, exactly representable, so that
    // |a − b| is the tolerance itself on every row): a match; one ulp more: a divergence at k = 0
    let shift = 2f64.powi(-10);
    assert!(shift < tol_x);
    let with = |d: f64| edit(&text, move |c| c[col("x")] = format!("{:?}", c[col("x")].parse::<f64>().unwrap() + d));
    let b = Trajectory::from_csv(&with(shift), "b").unwrap();
    let exact = |_: &str| shift;
    let c = compare(&a, &b, |n| if n == "x" { exact(n) } else { 0.0 });
    let x = c.columns.iter().find(|d| d.column == "x").unwrap();
    assert!(x.max_abs <= shift && x.first_divergence.is_none() && c.matches(0), "{x:?}");
    // the maximum is equal on every row: its k is the first one
    assert_eq!(x.at_k, 0);
    let below = compare(&a, &b, |n| if n == "x" { shift * (1.0 - f64::EPSILON) } else { 0.0 });
    assert!(!below.matches(0) && below.first_divergence == Some(0));
    // NaN against NaN is equal, NaN against a number diverges, +∞ equals +∞
    let nan = |v: &str| edit(&text, move |c| c[col("ec_hat")] = v.to_string());
    let (n1, n2, inf, num) = (nan("NaN"), nan("NaN"), nan("inf"), nan("0.5"));
    let t = |s: &str| Trajectory::from_csv(s, "t").unwrap();
    let zero = |_: &str| 0.0;
    assert!(compare(&t(&n1), &t(&n2), zero).matches(0));
    assert!(compare(&t(&inf), &t(&inf), zero).matches(0));
    let d = compare(&t(&n1), &t(&num), default_tolerance);
    assert!(!d.matches(0) && d.columns.iter().any(|c| c.column == "ec_hat" && c.max_abs == f64::INFINITY));
    assert!(!compare(&t(&inf), &t(&num), default_tolerance).matches(0));
    // files with no k in common never match, whatever the row tolerance
    let later = edit(&text, |c| c[col("k")] = format!("{}", c[col("k")].parse::<i64>().unwrap() + 10_000));
    let disjoint = compare(&a, &t(&later), default_tolerance);
    assert_eq!(disjoint.common_rows, 0);
    assert!(!disjoint.matches(usize::MAX));
    // which columns a file has: the text columns too, and every column of a trajectory built
    // from a step log
    assert!(a.has("status") && a.has("contraction") && a.has("theta_r") && !a.has("nonsense"));
    // a tolerance must be finite and ≥ 0: NaN would make every comparison false, a silent MATCH
    for bad in [f64::NAN, -1e-3, f64::INFINITY] {
        let e = mpcc::golden::check_tolerance("--tol", bad).unwrap_err().to_string();
        assert!(e.contains("--tol"), "{e}");
    }
    assert!(mpcc::golden::check_tolerance("--tol", 0.0).is_ok());
}

/// Spec map: golden format: the summary metrics of a file, recomputed from its rows here.
#[test]
fn summary_metrics_are_computed_from_the_rows_as_stated() {
    let (text, g) = gold();
    // reading the file is parsing its text
    let read = Trajectory::read(&root().join("golden/table3_qc10_qt10.csv")).unwrap();
    assert_eq!((&read.rows, &read.status, &read.header), (&g.rows, &g.status, &g.header));
    assert!(Trajectory::read(&root().join("golden/no_such_file.csv"))
        .unwrap_err()
        .to_string()
        .contains("no_such_file.csv"));
    let m = mpcc::golden::Metrics::of(&g, 1e-3);
    let rows: Vec<Vec<String>> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    let num = |r: &Vec<String>, c: &str| r[col(c)].parse::<f64>().unwrap();
    let last = rows.last().unwrap();
    assert_eq!(m.steps, num(last, "k") as i64);
    assert_eq!(m.final_theta, num(last, "theta"));
    assert!(num(last, "theta") >= -1e-3);
    assert_eq!(m.traversal_time, Some(num(last, "t")));
    assert_eq!(m.max_contour_error, rows.iter().map(|r| num(r, "ec_true").abs()).fold(0.0, f64::max));
    assert_eq!(m.sample_period, (num(last, "t") - num(&rows[0], "t")) / num(last, "k"));
    let status = COLUMNS.len();
    assert_eq!(m.fallbacks, Some(rows.iter().filter(|r| r[status].ends_with("+fallback")).count()));
    assert_eq!(m.qcqp_solves, Some(rows.iter().filter(|r| r[status + 1] == "qcqp_solved").count()));
    // a file that starts later (k = 100): the sample period is over the k it spans
    let lines: Vec<&str> = text.lines().collect();
    let header_end = lines.iter().position(|l| !l.starts_with('#')).unwrap() + 1;
    let late_start = [&lines[..header_end], &lines[header_end + 100..]].concat().join("\n");
    let m100 = mpcc::golden::Metrics::of(&Trajectory::from_csv(&late_start, "late").unwrap(), 1e-3);
    assert_eq!(m100.sample_period, (num(last, "t") - num(&rows[100], "t")) / (num(last, "k") - 100.0));
    assert!((m100.sample_period - 1e-3).abs() < 1e-15);
    // a run that stops short of the end has no traversal time
    let short =
        Trajectory::from_csv(&text.lines().take(text.lines().count() - 100).collect::<Vec<_>>().join("\n"), "s")
            .unwrap();
    assert_eq!(mpcc::golden::Metrics::of(&short, 1e-3).traversal_time, None);
    // the rules: traversal within one sample (+1e-9 s), max |ε^c| within 1 % of a's, θ within δ
    let rules = MetricRules::default();
    let moved = |f: &dyn Fn(&mut Vec<String>)| Trajectory::from_csv(&edit(&text, f), "b").unwrap();
    let row =
        |b: &Trajectory, metric: &str| compare_metrics(&g, b, &rules).into_iter().find(|d| d.metric == metric).unwrap();
    let pass = |b: &Trajectory, metric: &str| row(b, metric).pass.unwrap();
    let ec = m.max_contour_error;
    let scale = |factor: f64| {
        moved(&move |c: &mut Vec<String>| {
            c[col("ec_true")] = format!("{:?}", c[col("ec_true")].parse::<f64>().unwrap() * factor)
        })
    };
    assert!(pass(&scale(1.0 + 0.0099), "max_contour_error_mm"), "0.99 % of {ec}");
    // |a − b| and |a − b|/|a| side by side; equal values, zero included, are 0 apart, not NaN
    let r = row(&scale(1.005), "max_contour_error_mm");
    assert_eq!(r.rel, Some(r.abs.unwrap() / ec));
    assert!((r.rel.unwrap() - 0.005).abs() < 1e-12);
    let same = row(&g, "fallbacks");
    assert_eq!((same.a, same.abs, same.rel), (Some(0.0), Some(0.0), Some(0.0)));
    assert!(!pass(&scale(1.0 + 0.0101), "max_contour_error_mm"), "1.01 % of {ec}");
    let late = |dt: f64| {
        moved(&move |c: &mut Vec<String>| c[col("t")] = format!("{:?}", c[col("t")].parse::<f64>().unwrap() + dt))
    };
    assert!(pass(&late(0.9e-3), "traversal_time_s") && !pass(&late(1.1e-3), "traversal_time_s"));
}

/// The golden text with the data rows whose k satisfies `drop` removed.
fn without_rows(text: &str, drop: impl Fn(i64) -> bool) -> Trajectory {
    let mut seen_columns = false;
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| {
            if l.starts_with('#') || !seen_columns {
                seen_columns |= !l.starts_with('#');
                return true;
            }
            !drop(l.split(',').next().unwrap().parse().unwrap())
        })
        .collect();
    Trajectory::from_csv(&kept.join("\n"), "damaged").unwrap()
}

#[test]
fn rows_missing_inside_the_k_range_are_a_mismatch_that_names_them() {
    let (text, g) = gold();
    let last = g.rows.last().unwrap()[0] as i64;
    // the issue's two damaged copies: k = 300..399 removed, and only the first and last rows kept
    let hole = without_rows(&text, |k| (300..=399).contains(&k));
    let ends = without_rows(&text, |k| k != 0 && k != last);
    for (b, missing) in [(&hole, vec![(300, 399)]), (&ends, vec![(1, last - 1)])] {
        let c = compare(&g, b, default_tolerance);
        assert_eq!(c.first_divergence, None, "the rows both have agree");
        assert_eq!(c.gaps, (vec![], missing.clone()));
        // no row tolerance excuses rows missing from the middle
        assert!(!c.matches(0) && !c.matches(usize::MAX), "{c:?}");
        let (s, e) = missing[0];
        assert!(c.gaps_message().contains(&format!("b lacks k = {s}..{e}")), "{}", c.gaps_message());
        // swapped, the gap is a's
        assert_eq!(compare(b, &g, default_tolerance).gaps, (missing, vec![]));
    }
    // one row gone is a gap of one k
    let one = compare(&g, &without_rows(&text, |k| k == 5), default_tolerance);
    assert_eq!(one.gaps.1, vec![(5, 5)]);
    assert!(one.gaps_message().contains("b lacks k = 5"), "{}", one.gaps_message());
    // five gaps are listed whole, a sixth is counted instead (k = 10, 20, … removed)
    for (gaps, message) in [(5, "b lacks k = 10, 20, 30, 40, 50"), (6, "b lacks k = 10, 20, 30, 40, 50, … (6 ranges)")]
    {
        let c = compare(&g, &without_rows(&text, |k| k % 10 == 0 && (10..=10 * gaps).contains(&k)), default_tolerance);
        assert_eq!(c.gaps_message(), message);
    }
    // the last row gone is a different range, which --row-tol may allow
    let short = compare(&g, &without_rows(&text, |k| k == last), default_tolerance);
    assert!(!short.has_gaps() && !short.matches(0) && short.matches(1));
}

/// Spec map: Table III's format for a model of one's own (spec/golden-format.md, "Columns").
#[test]
fn a_model_of_ones_own_writes_its_positions_as_x_y_and_its_states_by_index() {
    // three states per axis, ξ = [x, ẋ, i_x, y, ẏ, i_y]: the position rows are [0, 3], not [0, 1]
    let file = root().join("configs/slot_three_state_axes.toml");
    let mut cfg = RunConfig::read(&file).unwrap();
    cfg.simulation.max_steps = Some(300);
    let path = cfg.path.build().unwrap();
    let run = cfg.closed_loop(path.as_ref()).unwrap().run();
    let t = Trajectory::from_log(&run.log, cfg.golden_header("slot"), cfg.state_columns());
    let text = t.to_csv();
    let columns = text.lines().find(|l| l.starts_with("k,")).unwrap();
    assert_eq!(
        columns,
        "k,t,x,y,theta,u_x,u_y,v,ec_hat,el_hat,ec_true,theta_r,xi_0,xi_1,xi_2,xi_3,xi_4,xi_5,status,contraction"
    );
    let back = Trajectory::from_csv(&text, "slot").unwrap();
    // read back, it writes the same text (a NaN cell is not equal to itself, so not `back == t`)
    assert!(back.to_csv() == text && back.own.len() == 6);
    let (x, y) = (back.column("x").unwrap(), back.column("y").unwrap());
    assert_eq!((x, y), (back.column("xi_0").unwrap(), back.column("xi_3").unwrap()));
    // the bug: `y` held ξ1, the x velocity (up to 100 mm/s), and the states sat under the XY
    // table's names, padded with NaN
    let speed = back.column("xi_1").unwrap();
    assert!(speed.iter().any(|v| v.abs() > 10.0) && back.column("y").unwrap().iter().all(|v| v.abs() <= 16.0 + 1.0));
    assert!(!back.has("psi_x") && !columns.contains("psi"));
    for r in &run.log {
        assert_eq!(r.position, [r.xi[0], r.xi[3]]);
    }
    // compare reads and judges the states by name: one damaged cell of xi_4 is found
    let damaged = text.replacen(&format!(",{:?},", back.column("xi_4").unwrap()[200]), ",123.0,", 1);
    let c = compare(&back, &Trajectory::from_csv(&damaged, "damaged").unwrap(), default_tolerance);
    let d = c.columns.iter().find(|d| d.column == "xi_4").unwrap();
    assert!(d.first_divergence.is_some() && !c.matches(0), "{d:?}");
    // each state against the same state of the other file: a file matches itself exactly
    let c = compare(&back, &back, |_| 0.0);
    assert!(c.matches(0) && c.columns.iter().filter(|d| d.column.starts_with("xi_")).count() == 6, "{c:?}");
    // a state that only b has is named as b's
    let five = Trajectory::from_csv(&without_column(&text, "xi_5"), "five").unwrap();
    assert_eq!(five.own.len(), 5);
    assert_eq!(compare(&five, &back, default_tolerance).only_in.1, vec!["xi_5".to_string()]);
    // an XY-table file and an own-model file: the states are "only in" one of them
    let (_, xy) = gold();
    let c = compare(&xy, &back, default_tolerance);
    assert!(c.only_in.0.contains(&"psi_x".to_string()) && c.only_in.1.contains(&"xi_5".to_string()), "{:?}", c.only_in);
}

/// `--metrics`'s verdict on `b` against the (10, 10) golden run, on the reference contour.
fn metrics_verdict_of(a: &Trajectory, b: &Trajectory) -> Result<(), Vec<String>> {
    let path = mpcc::reference::reference_path();
    let c = compare(a, b, default_tolerance);
    let m = compare_metrics(a, b, &MetricRules::default());
    mpcc::golden::metrics_verdict(&c, &m, &mpcc::golden::check_physics(a, b, Some(&path)))
}

/// Spec map: golden format, the physics of `compare --metrics`: each break that an author of
/// another implementation makes (issue "Verdicts a user can trust", item 7) fails, naming it.
#[test]
fn metrics_mode_fails_every_kind_of_broken_answer_and_names_it() {
    let (text, g) = gold();
    let scaled = |names: &[&str], f: f64| {
        let js: Vec<usize> = names.iter().map(|n| col(n)).collect();
        edit(&text, move |c| {
            for &j in &js {
                c[j] = format!("{:?}", c[j].parse::<f64>().unwrap() * f);
            }
        })
    };
    let rows_of = |t: &Trajectory| t.rows.len();
    let mut cases: Vec<(&str, String, &str)> = vec![
        ("x, y in metres", scaled(&["x", "y"], 1e-3), "scale (x)"),
        (
            "x in another frame, 5 mm over",
            edit(&text, |c| c[col("x")] = format!("{:?}", c[col("x")].parse::<f64>().unwrap() + 5.0)),
            "on the path (x, y)",
        ),
        ("v in mm/s", scaled(&["v"], 1e3), "scale (v)"),
        ("u in mA", scaled(&["u_x", "u_y"], 1e3), "scale (u_x)"),
        ("ψ in degrees", scaled(&["psi_x", "psi_y"], 180.0 / std::f64::consts::PI), "scale (psi_x)"),
        ("ε^c sign flipped", scaled(&["ec_true"], -1.0), "ε^c of (3) (ec_true)"),
        (
            "ε^c unsigned",
            edit(&text, |c| c[col("ec_true")] = format!("{:?}", c[col("ec_true")].parse::<f64>().unwrap().abs())),
            "ε^c of (3) (ec_true)",
        ),
        ("k counted from 1", edit(&text, |c| c[0] = (c[0].parse::<i64>().unwrap() + 1).to_string()), "start state (k)"),
        (
            "a contraction column without the constraint",
            edit(&text, |c| {
                let n = c.len();
                if c[n - 1] != "none" {
                    c[n - 1] = "off".to_string();
                }
            }),
            "contraction on (contraction)",
        ),
    ];
    // a clock that slips by 1 µs from k = 100 (the tolerance is 1e-9 s per row), and v 1e-5 mm
    // per sample off Δθ on every controlled row (PROGRESS_TOL is 1e-6)
    let slipped = edit(&text, |c| {
        if c[0].parse::<usize>().unwrap() >= 100 {
            c[col("t")] = format!("{:?}", c[col("t")].parse::<f64>().unwrap() + 1e-6);
        }
    });
    cases.push(("a clock that slips", slipped, "t = k T_s (t)"));
    let off = edit(&text, |c| {
        if c[c.len() - 1] != "none" {
            c[col("v")] = format!("{:?}", c[col("v")].parse::<f64>().unwrap() + 1e-5);
        }
    });
    cases.push(("v that is not Δθ", off, "v = Δθ (v)"));
    // the final row with the last step's inputs
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let n = lines.len();
    let prev: Vec<String> = lines[n - 2].split(',').map(String::from).collect();
    let mut last: Vec<String> = lines[n - 1].split(',').map(String::from).collect();
    for name in ["u_x", "u_y", "v"] {
        last[col(name)] = prev[col(name)].clone();
    }
    lines[n - 1] = last.join(",");
    cases.push(("a wrong final row", lines.join("\n"), "final row (u_x, u_y, v, status)"));
    // the log shifted by one row: row k holds the state of k + 1 with u_k (a log that pairs
    // x_{k+1} with u_k, written without the shift the format asks for)
    let first = text.lines().position(|l| l.starts_with("k,")).unwrap() + 1;
    let data: Vec<Vec<String>> = text.lines().skip(first).map(|l| l.split(',').map(String::from).collect()).collect();
    let mut shifted: Vec<String> = text.lines().take(first).map(String::from).collect();
    for i in 0..data.len() - 1 {
        let mut row = data[i + 1].clone();
        for name in ["k", "t", "u_x", "u_y", "v"] {
            row[col(name)] = data[i][col(name)].clone();
        }
        shifted.push(row.join(","));
    }
    cases.push(("the log shifted by one row", shifted.join("\n"), "start state (theta)"));
    for (what, broken, named) in &cases {
        let b = Trajectory::from_csv(broken, what).unwrap();
        assert!(rows_of(&b) >= g.rows.len() - 1, "{what}");
        // the summary metrics alone pass most of these (11 of the issue's 30 copies did)
        let reasons = metrics_verdict_of(&g, &b).expect_err(what).join("; ");
        assert!(reasons.contains(named), "{what}: expected `{named}` in {reasons}");
    }
    // what legitimately differs passes: a copy with 0.01 A more on every step
    let drift = edit(&text, |c| {
        if c[c.len() - 1] != "none" {
            c[col("u_x")] = format!("{:?}", c[col("u_x")].parse::<f64>().unwrap() + 0.01);
        }
    });
    metrics_verdict_of(&g, &Trajectory::from_csv(&drift, "drift").unwrap()).unwrap();
    metrics_verdict_of(&g, &g).unwrap();
    // a segment of the run from k = 5 against itself: time and progress are counted from its own
    // first row, not from k = 0
    let header = text.lines().position(|l| l.starts_with("k,")).unwrap() + 1;
    let segment: Vec<&str> = text.lines().take(header).chain(text.lines().skip(header + 5)).collect();
    let seg = Trajectory::from_csv(&segment.join("\n"), "segment").unwrap();
    assert_eq!(seg.rows[0][0], 5.0);
    let path = mpcc::reference::reference_path();
    let failed: Vec<_> = mpcc::golden::check_physics(&seg, &seg, Some(&path)).into_iter().filter(|p| !p.pass).collect();
    assert!(failed.is_empty(), "{failed:?}");
}

/// The golden text without the column `name` (header and every data row).
fn without_column(text: &str, name: &str) -> String {
    let header = text.lines().find(|l| l.starts_with("k,")).unwrap();
    let at = header.split(',').position(|c| c == name).unwrap();
    text.lines()
        .map(|l| {
            if l.starts_with('#') {
                l.to_string()
            } else {
                l.split(',').enumerate().filter(|(i, _)| *i != at).map(|(_, c)| c).collect::<Vec<_>>().join(",")
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Spec map: golden format, the physics of `compare --metrics` at the edges of its rules: the
/// clock's tolerance of 1e-9 s per row counted with the first, the scale's factor of 2 both ways,
/// the columns a scale is taken of (both files have them, a has them non-zero, not k or t), and
/// the contraction check (both files have the column; on = any step with the constraint).
#[test]
fn the_physics_checks_hold_at_the_edges_of_their_rules() {
    let (text, g) = gold();
    let checks = |a: &Trajectory, b: &Trajectory| mpcc::golden::check_physics(a, b, None);
    let find = |cs: &[mpcc::golden::PhysicsCheck], check: &str, column: &str| {
        cs.iter().find(|c| c.check == check && c.column == column).map(|c| c.pass)
    };
    // the clock: three rows, the tolerance 1e-9 (1 + 3) = 4e-9 s; row 2 late by 3.5e-9 s passes and
    // by 4.5e-9 s does not (t ≈ 0.002 s holds either to 1e-19 s)
    let header = text.lines().position(|l| l.starts_with("k,")).unwrap() + 1;
    for (late, holds) in [(3.5e-9, true), (4.5e-9, false)] {
        let three: Vec<String> = text.lines().take(header + 3).map(String::from).collect();
        let late_text = edit(&three.join("\n"), |c| {
            if c[0] == "2" {
                c[col("t")] = format!("{:?}", c[col("t")].parse::<f64>().unwrap() + late);
            }
        });
        let b = Trajectory::from_csv(&late_text, "late").unwrap();
        assert_eq!(b.rows.len(), 3);
        assert_eq!(find(&checks(&g, &b), "t = k T_s", "t"), Some(holds), "row 2 late by {late:e} s");
    }
    // the scale: u_x peaks at 1 A in the golden run; 0.6 of it is within 2×, 0.4 is not
    for (f, holds) in [(0.6, true), (0.4, false)] {
        let b = edit(&text, |c| c[col("u_x")] = format!("{:?}", c[col("u_x")].parse::<f64>().unwrap() * f));
        let b = Trajectory::from_csv(&b, "scaled").unwrap();
        assert_eq!(find(&checks(&g, &b), "scale", "u_x"), Some(holds), "u_x × {f}");
    }
    // no scale of k or t (a segment of the run has smaller ones), none of a column b lacks, none
    // of a column that is zero throughout a
    let same = checks(&g, &g);
    assert!(same.iter().all(|c| c.pass), "{same:?}");
    assert_eq!(find(&same, "scale", "u_x"), Some(true));
    assert_eq!((find(&same, "scale", "k"), find(&same, "scale", "t")), (None, None));
    let no_psi = Trajectory::from_csv(&without_column(&text, "psi_x"), "no psi_x").unwrap();
    assert!(!no_psi.present[col("psi_x")]);
    assert_eq!(find(&checks(&g, &no_psi), "scale", "psi_x"), None);
    assert_eq!(find(&checks(&no_psi, &g), "scale", "psi_x"), None);
    let zero = Trajectory::from_csv(&edit(&text, |c| c[col("u_y")] = "0.0".into()), "u_y zero").unwrap();
    let zero_checks = checks(&zero, &zero);
    assert_eq!(find(&zero_checks, "scale", "u_y"), None);
    assert!(zero_checks.iter().all(|c| c.pass), "{zero_checks:?}");
    // the contraction: on in the golden run (some step satisfied (20)); a copy whose first 100 steps
    // were run without it is still a run with it, and a file without the column is not compared
    assert_eq!(find(&same, "contraction on", "contraction"), Some(true));
    let partly = edit(&text, |c| {
        if c[0].parse::<usize>().unwrap() < 100 {
            let n = c.len();
            c[n - 1] = "off".into();
        }
    });
    let partly = Trajectory::from_csv(&partly, "partly off").unwrap();
    assert_eq!(partly.contraction.iter().filter(|c| *c == "off").count(), 100);
    assert_eq!(find(&checks(&g, &partly), "contraction on", "contraction"), Some(true));
    let none = Trajectory::from_csv(&without_column(&text, "contraction"), "no contraction").unwrap();
    assert!(none.contraction.is_empty());
    assert_eq!(find(&checks(&g, &none), "contraction on", "contraction"), None);
    assert_eq!(find(&checks(&none, &g), "contraction on", "contraction"), None);
}
