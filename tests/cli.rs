//! End-to-end tests of the `mpcc` binary: audit, compare, simulate, reproduce, bench and their error paths.

mod common;
use common::{mpcc, temp_dir};

#[test]
fn audit_passes_on_the_table_iii_configs() {
    for cfg in ["configs/table3_qc10_qt10.toml", "configs/table3_qc1000_qt0.1.toml"] {
        let (code, out, err) = mpcc(&["audit", "--config", cfg]);
        assert_eq!(code, 0, "{cfg}: {out}{err}");
        assert!(out.contains("verdict: PASS") && out.contains("alpha + lambda1 < 1"), "{out}");
    }
}

#[test]
fn audit_fails_on_a_violating_config_with_exit_1_and_json() {
    let (code, out, _) = mpcc(&["audit", "--config", "configs/violating.toml"]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("FAIL"));
    let (code, out, _) = mpcc(&["audit", "--config", "configs/violating.toml", "--json"]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["pass"], false);
    assert_eq!(v["theorem1"]["condition2"]["pass"], false);
    assert_eq!(v["theorem1"]["condition1"]["pass"], false);
    assert_eq!(v["theorem1"]["condition1_as_printed"]["pass"], true);
}

#[test]
fn audit_reports_assumption_3_at_the_start_and_with_simulate_along_the_run() {
    // the slot of configs/slot_three_state_axes.toml: Theorem 1 holds, Assumption 3 does not
    let slot = "configs/slot_three_state_axes.toml";
    let (code, out, _) = mpcc(&["audit", "--config", slot]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("Assumption 3, necessary") && out.contains("Assumption 3, start state"), "{out}");
    assert!(out.contains("verdict: FAIL: Theorem 1's conditions hold;"), "{out}");
    assert!(out.contains("not checked (--simulate runs the closed loop)"), "{out}");
    let (code, out, _) = mpcc(&["audit", "--config", slot, "--json", "--simulate"]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let a3 = &v["assumption3"];
    assert_eq!(
        (&a3["necessary"]["pass"], &a3["at_start"]["pass"], &a3["along_run"]["pass"]),
        (&false.into(), &false.into(), &false.into())
    );
    assert_eq!(v["theorem1"]["stable"], true);
    assert!(a3["along_run"]["infeasible_steps"].as_u64().unwrap() > 0, "{a3}");
    // the binding run: all three hold, and the verdict says so
    let (code, out, _) = mpcc(&["--quiet", "audit", "--config", "configs/contraction_binding.toml", "--simulate"]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("PASS") && out.contains("(19) holds at all 15 block ends of the run"), "{out}");
}

#[test]
fn bad_invocations_get_one_line_errors() {
    let dir = temp_dir("cli");
    let unknown = dir.join("unknown.toml");
    std::fs::write(&unknown, "bogus = 1\n").unwrap();
    let (code, _, err) = mpcc(&["audit", "--config", unknown.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("unknown field `bogus`") && err.contains("line 1"), "{err}");
    let bad = dir.join("bad.toml");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/table3_qc10_qt10.toml")).unwrap();
    std::fs::write(&bad, text.replace("q_c = 10.0", "q_c = -1.0")).unwrap();
    let (code, _, err) = mpcc(&["audit", "--config", bad.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("weights.q_c") && err.contains("-1"), "{err}");
    let wrong_type = dir.join("wrong_type.toml");
    std::fs::write(&wrong_type, text.replace("horizon = 50", "horizon = \"fifty\"")).unwrap();
    let (code, _, err) = mpcc(&["simulate", "--config", wrong_type.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("wrong_type.toml") && err.contains("invalid type") && err.contains("line"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    let (code, _, err) = mpcc(&["audit", "--config", "no/such/file.toml"]);
    assert_eq!(code, 2);
    assert!(err.contains("no/such/file.toml"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    let empty = dir.join("empty.csv");
    std::fs::write(&empty, "").unwrap();
    let (code, _, err) = mpcc(&["compare", "golden/table3_qc10_qt10.csv", empty.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("empty or truncated"), "{err}");
}

#[test]
fn compare_matches_a_file_with_itself_and_finds_a_divergence() {
    let g = "golden/table3_qc10_qt10.csv";
    let (code, out, _) = mpcc(&["compare", g, g]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("MATCH"));
    // perturb x in row 100 by 1e-2 mm (10× the tolerance)
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/golden/table3_qc10_qt10.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let first_data = lines.iter().position(|l| l.starts_with("k,")).unwrap() + 1;
    let row = &mut lines[first_data + 100];
    let mut cells: Vec<String> = row.split(',').map(String::from).collect();
    let x: f64 = cells[2].parse().unwrap();
    cells[2] = format!("{:?}", x + 1e-2);
    *row = cells.join(",");
    let cmp_dir = temp_dir("cmp");
    let p = cmp_dir.join("edited.csv");
    std::fs::write(&p, lines.join("\n")).unwrap();
    let (code, out, _) = mpcc(&["compare", g, p.to_str().unwrap()]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("first divergence beyond tolerance at k = 100"), "{out}");
    // rows k = 300..399 removed: a mismatch by both rules, naming the range
    let holed: Vec<&str> = lines
        .iter()
        .enumerate()
        .filter(|(i, _)| !(first_data + 300..first_data + 400).contains(i))
        .map(|(_, l)| l.as_str())
        .collect();
    std::fs::write(&p, holed.join("\n")).unwrap();
    for extra in [&[][..], &["--metrics"][..], &["--row-tol", "1000"][..]] {
        let (code, out, _) = mpcc(&[&["compare", g, p.to_str().unwrap()][..], extra].concat());
        assert_eq!(code, 1, "{extra:?}: {out}");
        assert!(out.contains("MISMATCH: rows missing (b lacks k = 300..399)"), "{extra:?}: {out}");
    }
}

#[test]
fn simulate_export_qp_and_sweep_write_their_files() {
    let dir = temp_dir("cli-run");
    let d = dir.to_str().unwrap();
    let (code, out, err) = mpcc(&["simulate", "--config", "configs/circle.toml", "--out", d]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("Completed") && out.contains("QCQP (20) solved 0, failed 0, infeasible 0"), "{out}");
    let t = mpcc::golden::Trajectory::read(&dir.join("circle.csv")).unwrap();
    assert!(t.rows.len() > 100);
    let (last, steps) = t.contraction.split_last().unwrap();
    assert!(steps.iter().all(|c| c == "off") && last == "none", "{:?}", &t.contraction[t.contraction.len() - 3..]);
    let qp = dir.join("qp.json");
    let (code, out, err) =
        mpcc(&["export-qp", "--config", "configs/line.toml", "--step", "3", "--out", qp.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&qp).unwrap()).unwrap();
    assert_eq!(v["q"].as_array().unwrap().len(), 600);
    assert_eq!(v["solution"]["status"], "solved");
    assert_eq!(v["step"], 3);
    let (code, out, err) = mpcc(&["sweep", "--q-c", "10", "--q-theta", "10", "--v-max", "0.3", "--out", d]);
    assert_eq!(code, 0, "{out}{err}");
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 2);
    assert!(csv.lines().nth(1).unwrap().starts_with("0,1,10.0,10.0,0.3,Completed,"), "{csv}");
    // one completed run is its own front
    assert!(csv.lines().nth(1).unwrap().ends_with(",true"), "{csv}");
    assert!(csv.lines().next().unwrap().ends_with(",qcqp_solved,qcqp_failed,qcqp_infeasible,on_front"), "{csv}");
    assert!(out.contains("QCQP s/f/inf"), "{out}");
    assert!(std::fs::read_to_string(dir.join("pareto.svg")).unwrap().contains("traversal time (s)"));
}

#[test]
fn reproduce_prints_the_side_by_side_table_and_writes_pictures() {
    let dir = temp_dir("cli-repro");
    let (code, out, err) = mpcc(&["reproduce", "--backend", "riccati", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("QCQP (20) solved 0, failed 0, infeasible 0"), "{out}");
    // mpcc's columns of the table are the trajectories it wrote: max |ε^c| over the ec_true column
    // and T = t of the last row, recomputed here from the CSV text (printed with 4 decimals in mm
    // and 3 in s: half a unit of the last printed digit); the paper's columns are Table III's.
    for (q, paper_e, paper_t, file) in
        [("10     10", 0.932, 0.759, "table3_qc10_qt10.csv"), ("1000    0.1", 0.0074, 0.832, "table3_qc1000_qt0.1.csv")]
    {
        let row = out.lines().find(|l| l.trim_start().starts_with(q)).unwrap_or_else(|| panic!("no row {q}: {out}"));
        let cells: Vec<&str> = row.split(['|', ' ']).filter(|c| !c.is_empty()).collect();
        let num = |i: usize| cells[i].parse::<f64>().unwrap_or_else(|_| panic!("cell {i} of {row}"));
        assert_eq!((num(2), num(4), cells[6]), (paper_e, paper_t, "Completed"), "{row}");
        let csv = std::fs::read_to_string(dir.join(file)).unwrap();
        let mut data = csv.lines().filter(|l| !l.starts_with('#'));
        let header: Vec<&str> = data.next().unwrap().split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let (ec, t) = (col("ec_true"), col("t"));
        let rows: Vec<Vec<f64>> =
            data.map(|l| l.split(',').take(t.max(ec) + 1).map(|c| c.parse().unwrap()).collect()).collect();
        let max_ec = rows.iter().fold(0.0f64, |m, r| m.max(r[ec].abs()));
        assert!((num(3) - max_ec).abs() <= 0.5e-4, "{row}: max |ec_true| of {file} is {max_ec}");
        assert!((num(5) - rows.last().unwrap()[t]).abs() <= 0.5e-3, "{row}: last t of {file}");
    }
    for f in [
        "table3_qc10_qt10.csv",
        "table3_qc1000_qt0.1.csv",
        "contour.svg",
        "contour_error.svg",
        "path_speed.svg",
        "currents.svg",
    ] {
        let p = dir.join(f);
        assert!(std::fs::metadata(&p).map(|m| m.len() > 1000).unwrap_or(false), "{} missing", p.display());
    }
    let svg = std::fs::read_to_string(dir.join("contour.svg")).unwrap();
    assert!(svg.contains("x (mm)") && svg.contains("desired path") && svg.contains("q_c = 1000"));
    let (code, _, err) = mpcc(&["reproduce", "--backend", "nope"]);
    assert_eq!(code, 2);
    assert!(err.contains("--backend") && err.contains("riccati"), "{err}");
}

#[test]
fn waypoints_from_a_csv_file_and_their_errors() {
    let dir = temp_dir("cli-csv");
    let d = dir.to_str().unwrap();
    let (code, out, err) = mpcc(&["simulate", "--config", "configs/user_waypoints.toml", "--out", d]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("Completed"));
    std::fs::write(dir.join("bad.csv"), "x,y\n0,0\n1,abc\n").unwrap();
    let cfg = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/user_waypoints.toml")).unwrap();
    std::fs::write(dir.join("bad.toml"), cfg.replace("profile_waypoints.csv", "bad.csv")).unwrap();
    // not `d`: the run would write bad.csv there, over its own waypoints (refused, tests/hostile.rs)
    let out = dir.join("out");
    let d = out.to_str().unwrap();
    let (code, _, err) = mpcc(&["simulate", "--config", dir.join("bad.toml").to_str().unwrap(), "--out", d]);
    assert_eq!(code, 2);
    assert!(err.contains("bad.csv") && err.contains("line 3, column 3") && err.contains("abc"), "{err}");
    std::fs::write(dir.join("bad.csv"), "x,y\n").unwrap();
    let (_, _, err) = mpcc(&["simulate", "--config", dir.join("bad.toml").to_str().unwrap(), "--out", d]);
    assert!(err.contains("empty file"), "{err}");
    std::fs::write(dir.join("bad.csv"), "0,0\n0,0\n").unwrap();
    let (_, _, err) = mpcc(&["simulate", "--config", dir.join("bad.toml").to_str().unwrap(), "--out", d]);
    assert!(err.contains("path.waypoints[1]") && err.contains("repeated"), "{err}");
}

#[test]
fn bench_prints_both_backends_on_every_run_and_their_ratio_as_a_table_and_as_json() {
    // The structure of the report only: timings belong in the benchmark itself, not in a test.
    let (code, out, err) = mpcc(&["bench", "--repeats", "1", "--no-horizons", "--quiet"]);
    assert_eq!(code, 0, "{out}{err}");
    for setting in ["(10, 10)", "(1000, 0.1)", "binding", "slot (20)", "slot", "slot (20) 0.5ms", "(10, 10) 3 its"] {
        let backends: &[&str] =
            if setting.ends_with("ms") || setting.ends_with("its") { &["riccati"] } else { &["clarabel", "riccati"] };
        for backend in backends {
            assert!(
                out.lines().any(|l| l.contains(setting) && l.contains(backend) && l.contains('x')),
                "no {setting} {backend} row in\n{out}"
            );
        }
    }
    assert!(out.contains("ratio: median over the Riccati") && out.contains("Riccati iterations built for"), "{out}");
    assert!(!out.contains("horizon sweep"));
    let (code, out, err) = mpcc(&["bench", "--repeats", "1", "--no-horizons", "--json"]);
    assert_eq!(code, 0, "{out}{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    let rows = doc["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 12);
    let build = doc["build"].as_str().unwrap();
    assert!(["avx2", "baseline"].contains(&build));
    for r in rows {
        for field in ["median_ms", "p99_ms", "max_ms", "mean_iterations", "ratio_to_riccati"] {
            assert!(r[field].as_f64().is_some_and(|v| v > 0.0), "{field} in {r}");
        }
        assert_eq!(r["build"].as_str(), Some(build));
        let (median, p99, max) = (r["median_ms"].as_f64(), r["p99_ms"].as_f64(), r["max_ms"].as_f64());
        assert!(median <= p99 && p99 <= max, "{r}");
        let qcqp = r["qcqp_steps"].as_u64().unwrap();
        // the binding run solves the QCQP (20) on ~100 steps, the slot with (20) on ~900; the
        // Table III runs and the slot without (20) never need it
        let with_qcqp = ["binding", "slot (20)", "slot (20) 0.5ms"].iter().any(|s| r["setting"] == *s);
        assert_eq!(qcqp > 0, with_qcqp, "{r}");
        if r["backend"] == "riccati" {
            assert_eq!(r["ratio_to_riccati"].as_f64(), Some(1.0));
        }
    }
}

#[test]
fn audit_certifies_g_rejects_a_cusp_and_reads_a_full_p() {
    let (code, out, err) = mpcc(&["audit", "--config", "configs/contraction_binding.toml"]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("certified upper bound") && out.contains("verdict: PASS"), "{out}");
    // the reference contour is a spline fitted to arc length: how well, beside the verdict
    assert!(out.contains("path: arc-length spline, ") && out.contains(", within its tolerance"), "{out}");
    let dir = temp_dir("cli-audit");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/table3_qc10_qt10.toml")).unwrap();
    // the configuration with one line replaced, written to `name` in `dir`
    let variant = |name: &str, from: &str, to: &str| {
        let file = dir.join(name);
        std::fs::write(&file, text.replace(from, to)).unwrap();
        file
    };
    // the cusp of issue 11: an error naming the waypoints, never G = 0 and PASS
    let cusp = variant(
        "cusp.toml",
        "kind = \"reference\"",
        "kind = \"spline\"\nwaypoints = [[0.0, 0.0], [10.0, 0.0], [0.0, 0.0]]",
    );
    let (code, out, err) = mpcc(&["audit", "--config", cusp.to_str().unwrap()]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(err.contains("path.waypoints[0..=1]") && err.contains("cusp"), "{err}");
    // P given in full: the same verdict and σmax as the diagonal 1e-5 I
    let rows: Vec<String> = (0..8)
        .map(|i| format!("[{}]", (0..8).map(|j| if i == j { "1e-5" } else { "0.0" }).collect::<Vec<_>>().join(", ")))
        .collect();
    let p_diag = "p_diag = [1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5]";
    let full = variant("full.toml", p_diag, &format!("p_matrix = [{}]", rows.join(", ")));
    let (code, out, err) = mpcc(&["audit", "--config", full.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{out}{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["sigma_max"], 1e-5);
    assert!(v["contraction"]["p_matrix"].is_array() && v["pass"] == true);
    assert!(v["path_fit"]["knots"].as_u64().unwrap() > 100 && v["path_fit"]["within_tolerance"] == true, "{v}");
    // a line is arc length exactly: no fit to report
    let line = variant("line.toml", "kind = \"reference\"", "kind = \"line\"\nstart = [0.0, 0.0]\nend = [50.0, 0.0]");
    let (code, out, err) = mpcc(&["audit", "--config", line.to_str().unwrap()]);
    assert!(code == 0 || code == 1, "{out}{err}");
    assert!(out.contains("path: lines and arcs, exactly arc-length parameterised"), "{out}");
    // an asymmetric P is refused, naming the entry
    let mut bad = rows.clone();
    bad[0] = "[1e-5, 1e-6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]".into();
    let asym = variant("asym.toml", p_diag, &format!("p_matrix = [{}]", bad.join(", ")));
    let (code, _, err) = mpcc(&["audit", "--config", asym.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("contraction.p_matrix[1][0]") && err.contains("symmetric"), "{err}");
}

#[test]
fn a_model_of_ones_own_runs_from_a_configuration() {
    let dir = temp_dir("cli-own");
    let (code, out, err) = mpcc(&["simulate", "--config", "configs/own_model.toml", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("Completed"), "{out}");
    let (code, out, _) = mpcc(&["audit", "--config", "configs/own_model.toml"]);
    assert_eq!(code, 0, "{out}");
    // [model] and [plant] together are refused
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/own_model.toml")).unwrap();
    let both = dir.join("both.toml");
    std::fs::write(&both, format!("[plant]\nk = 2.0\n{text}")).unwrap();
    let (code, _, err) = mpcc(&["simulate", "--config", both.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("plant") && err.contains("[model]"), "{err}");
    // a B with the wrong row count names the matrix
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        text.replace(
            "b = [[0.0, 0.0], [0.0, 0.0], [10.0, 0.0], [0.0, 10.0]]",
            "b = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]]",
        ),
    )
    .unwrap();
    let (code, _, err) = mpcc(&["audit", "--config", bad.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("B is 3×2: must be n = 4 rows"), "{err}");
}

#[test]
fn per_input_bounds_and_the_models_sample_time_run_from_a_configuration() {
    // the own model at 2 ms, with x's acceleration limited to [-0.3, 0.2] and y's to ±1
    let dir = temp_dir("cli-bounds");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/own_model.toml")).unwrap();
    let text = text
        .replace("u_max = 1.0", "u_max = { lower = [-0.3, -1.0], upper = [0.2, 1.0] }")
        .replace("ts = 0.001", "ts = 0.002");
    let cfg = dir.join("bounded.toml");
    std::fs::write(&cfg, &text).unwrap();
    let (code, out, err) = mpcc(&["simulate", "--config", cfg.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    let traj = mpcc::golden::Trajectory::read(&dir.join("bounded.csv")).unwrap();
    assert!(traj.header["controller"].contains(r#""u_max":{"lower":[-0.3,-1.0],"upper":[0.2,1.0]}"#));
    assert_eq!(traj.header["ts"], "0.002");
    let (k, t, ux) = (traj.column("k").unwrap(), traj.column("t").unwrap(), traj.column("u_x").unwrap());
    assert!(k.iter().zip(&t).all(|(k, t)| *t == k * 0.002));
    assert!(ux.iter().all(|u| (-0.3..=0.2).contains(u)), "{:?}", ux.iter().fold(0.0f64, |m, u| m.max(*u)));
    // a table with a third key, or bounds of the wrong count, are named
    for (bounds, want) in [
        ("u_max = { lower = [-0.3, -1.0], upper = [0.2, 1.0], mid = 0.0 }", "u_max must be a number"),
        (
            "u_max = { lower = [-0.3], upper = [0.2] }",
            "`controller.u_max` = 1 lower and 1 upper bounds: must be 2 of each",
        ),
    ] {
        std::fs::write(&cfg, text.replace("u_max = { lower = [-0.3, -1.0], upper = [0.2, 1.0] }", bounds)).unwrap();
        let (code, _, err) = mpcc(&["audit", "--config", cfg.to_str().unwrap()]);
        assert_eq!(code, 2);
        assert!(err.contains(want), "{err}");
    }
}

/// The text elements of an SVG written by plotters: (x, y, font size, anchor, content).
fn svg_texts(svg: &str) -> Vec<(f64, f64, f64, String, String)> {
    let attr = |tag: &str, name: &str| -> Option<String> {
        let i = tag.find(&format!(" {name}=\""))? + name.len() + 3;
        Some(tag[i..].split('"').next()?.to_string())
    };
    svg.split("<text")
        .skip(1)
        .filter_map(|chunk| {
            let (tag, rest) = chunk.split_once('>')?;
            let content = rest.split("</text>").next()?.trim().to_string();
            Some((
                attr(tag, "x")?.parse().ok()?,
                attr(tag, "y")?.parse().ok()?,
                attr(tag, "font-size")?.parse().ok()?,
                attr(tag, "text-anchor").unwrap_or_default(),
                content,
            ))
        })
        .collect()
}

/// The points of every polyline with more than two points (the data; axes and legend samples
/// have two).
fn svg_data_points(svg: &str) -> Vec<(f64, f64)> {
    svg.split("<polyline")
        .skip(1)
        .filter_map(|c| c.split(" points=\"").nth(1)?.split('"').next().map(str::to_string))
        .map(|pts| {
            pts.split_whitespace()
                .filter_map(|p| p.split_once(',').and_then(|(x, y)| Some((x.parse().ok()?, y.parse().ok()?))))
                .collect::<Vec<(f64, f64)>>()
        })
        .filter(|v| v.len() > 2)
        .flatten()
        .collect()
}

/// What issue 15 asked of the figures: no "-0" tick label, and no legend entry over data (a
/// legend label's box, its font size high and 0.7 font sizes per character wide — generous for
/// sans-serif — contains no point of a data line).
fn check_figure(file: &std::path::Path, legend: &[&str]) {
    let svg = std::fs::read_to_string(file).unwrap();
    let texts = svg_texts(&svg);
    for (_, _, _, _, t) in &texts {
        let negative_zero = t.starts_with('-') && t[1..].chars().all(|c| c == '0' || c == '.');
        assert!(!negative_zero, "{}: tick label {t:?}", file.display());
    }
    let data = svg_data_points(&svg);
    assert!(data.len() > 100, "{}: no data lines found", file.display());
    let mut found = 0;
    for (x, y, size, anchor, t) in texts.iter().filter(|t| legend.contains(&t.4.as_str())) {
        assert_eq!(anchor, "start", "{t}");
        let (x1, y1) = (x + 0.7 * size * t.chars().count() as f64, y + size);
        let covered = data.iter().filter(|(px, py)| px >= x && *px <= x1 && py >= y && *py <= y1).count();
        assert_eq!(covered, 0, "{}: legend {t:?} covers {covered} data points", file.display());
        found += 1;
    }
    assert!(found >= legend.len(), "{}: legend entries {legend:?} not all found", file.display());
}

#[test]
fn figures_keep_legends_off_the_data_and_show_each_setting_on_its_own_scale() {
    let dir = temp_dir("cli-figures");
    let (code, out, err) = mpcc(&["reproduce", "--backend", "riccati", "--quiet", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    let settings = ["q_c = 10, q_θ = 10", "q_c = 1000, q_θ = 0.1"];
    check_figure(&dir.join("contour.svg"), &["desired path", settings[0], settings[1]]);
    check_figure(&dir.join("contour_error.svg"), &settings);
    check_figure(&dir.join("path_speed.svg"), &settings);
    check_figure(&dir.join("currents.svg"), &["i_x (motor x)", "i_y (motor y)"]);
    // one panel per setting: each has its own y axis label, so two
    let svg = std::fs::read_to_string(dir.join("contour_error.svg")).unwrap();
    assert_eq!(svg.matches(">\nε^c (mm)\n<").count() + svg.matches(">ε^c (mm)<").count(), 2, "panels");
}

#[test]
fn contours_of_lines_and_arcs_run_and_a_gap_names_the_segment() {
    let dir = temp_dir("cli-segments");
    let d = dir.to_str().unwrap();
    let (code, out, err) = mpcc(&["simulate", "--config", "configs/segments.toml", "--out", d]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("Completed"), "{out}");
    let cfg = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/segments.toml")).unwrap();
    std::fs::write(dir.join("gap.toml"), cfg.replace("start = [22.0, 2.0]", "start = [22.0, 2.5]")).unwrap();
    let (code, _, err) = mpcc(&["simulate", "--config", dir.join("gap.toml").to_str().unwrap(), "--out", d]);
    assert_eq!(code, 2);
    assert!(err.contains("path.segments[2]") && err.contains("the end of segment 1"), "{err}");
}

#[test]
fn compare_reports_metrics_side_by_side_judges_by_them_and_speaks_json() {
    let dir = temp_dir("cli-metrics");
    let g = "golden/table3_qc10_qt10.csv";
    // 0.01 A more current on every step (the final row applies none): the trajectories mismatch,
    // the summary metrics and the physics agree
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/golden/table3_qc10_qt10.csv")).unwrap();
    let mut past_columns = false;
    let drift: Vec<String> = text
        .lines()
        .map(|l| {
            if l.starts_with("k,") {
                past_columns = true;
                return l.to_string();
            }
            if !past_columns || l.starts_with('#') {
                return l.to_string();
            }
            let mut c: Vec<String> = l.split(',').map(String::from).collect();
            if !l.ends_with(",none,none") {
                c[11] = format!("{:?}", c[11].parse::<f64>().unwrap() + 0.01);
            }
            c.join(",")
        })
        .collect();
    let p = dir.join("drift.csv");
    std::fs::write(&p, drift.join("\n")).unwrap();
    let b = p.to_str().unwrap();
    let (code, out, _) = mpcc(&["compare", g, b]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("traversal_time_s") && out.contains("max_contour_error_mm") && out.contains("qcqp_solves"));
    assert!(out.contains("first divergence beyond tolerance at k = 0"), "{out}");
    let (code, out, _) = mpcc(&["compare", g, b, "--metrics"]);
    assert_eq!(code, 0, "{out}");
    assert!(out.trim_end().ends_with("MATCH (summary metrics and physics)"), "{out}");
    // a tighter rule than the data allow fails, naming the metric
    let (code, out, _) = mpcc(&["compare", g, b, "--metrics", "--traversal-samples", "0", "--contour-error-rel", "0"]);
    assert_eq!(code, 0, "identical metrics pass even at zero tolerance: {out}");
    let (code, _, err) = mpcc(&["compare", g, b, "--metrics", "--contour-error-rel=-1"]);
    assert!(code == 2 && err.contains("--contour-error-rel"), "{err}");
    let (code, out, _) = mpcc(&["compare", g, b, "--json"]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!((v["pass"].as_bool(), v["mode"].as_str()), (Some(false), Some("trajectory")));
    assert_eq!(v["comparison"]["first_divergence"], 0);
    assert_eq!(v["metrics"][1]["metric"], "max_contour_error_mm");
    assert_eq!(v["metrics"][1]["pass"], true);
    let u = v["comparison"]["columns"].as_array().unwrap().iter().find(|c| c["column"] == "u_x").unwrap().clone();
    assert!((u["max_abs"].as_f64().unwrap() - 0.01).abs() < 1e-12, "{u}");
    let (code, out, _) = mpcc(&["compare", g, "golden/table3_qc1000_qt0.1.csv", "--metrics", "--json"]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["pass"], false);
    assert!(v["verdict"].as_str().unwrap().contains("max_contour_error_mm"), "{}", v["verdict"]);
    // the accurate run's contouring error is 100× smaller: its scale fails too, by name
    assert!(v["verdict"].as_str().unwrap().contains("scale (ec_true)"), "{}", v["verdict"]);
}

#[test]
fn three_shards_merged_equal_the_whole_sweep() {
    let dir = temp_dir("cli-shards");
    let at = |name: &str| dir.join(name).display().to_string();
    // Table III's two weight pairs and two mixed ones, at the default (calibrated) v_max
    let grid = ["sweep", "--q-c", "10,1000", "--q-theta", "0.1,10"];
    let (code, out, err) = mpcc(&[&grid[..], &["--out", &at("whole")]].concat());
    assert_eq!(code, 0, "{out}{err}");
    for i in 1..=3 {
        let shard = format!("{i}/3");
        let (code, out, err) = mpcc(&[&grid[..], &["--shard", &shard, "--out", &at(&format!("share{i}"))]].concat());
        assert_eq!(code, 0, "{out}{err}");
        assert!(!dir.join(format!("share{i}/pareto.svg")).exists(), "a share draws no front of its own");
    }
    let (code, out, err) =
        mpcc(&["sweep", "merge", &at("share3"), &at("share1"), &at("share2"), "--out", &at("merged")]);
    assert_eq!(code, 0, "{out}{err}");
    for file in ["sweep.csv", "pareto.svg"] {
        let whole = std::fs::read(dir.join("whole").join(file)).unwrap();
        assert!(whole == std::fs::read(dir.join("merged").join(file)).unwrap(), "{file} differs");
    }
    // the default v_max is reproduce's: the Table III rows are (10, 10) and (1000, 0.1) at 0.225
    let csv = std::fs::read_to_string(dir.join("whole/sweep.csv")).unwrap();
    assert!(csv.contains(",1000.0,0.1,0.225,Completed,") && csv.contains(",10.0,10.0,0.225,Completed,"), "{csv}");
    // the front (measured): (10, 0.1) is off it, (1000, 10) being both faster (0.777 s against
    // 0.798 s) and more accurate; the other three are on it
    let on = |q: &str| csv.lines().any(|l| l.contains(q) && l.ends_with(",true"));
    assert!(!on(",10.0,0.1,") && on(",10.0,10.0,") && on(",1000.0,0.1,") && on(",1000.0,10.0,"), "{csv}");
    let svg = std::fs::read_to_string(dir.join("whole/pareto.svg")).unwrap();
    assert!(svg.contains("non-dominated front") && svg.contains("(1000, 0.1, 0.225)"), "front listed beside the plot");
    // a missing share, or one given twice, is refused naming the problem
    let (code, _, err) = mpcc(&["sweep", "merge", &at("share1"), &at("share2"), "--out", &at("bad")]);
    assert_eq!(code, 2);
    assert!(err.contains("of the grid's 4 points are in no file") && err.contains("a share is missing"), "{err}");
    let (code, _, err) = mpcc(&["sweep", "merge", &at("share1"), &at("share1"), "--out", &at("bad")]);
    assert_eq!(code, 2);
    assert!(err.contains("is also in") && err.contains("shares overlap"), "{err}");
    let (code, _, err) = mpcc(&["sweep", "--q-c", "10", "--shard", "4/3", "--out", &at("bad")]);
    assert_eq!(code, 2);
    assert!(err.contains("`--shard` = 4/3: must be I/N with 1 <= I <= N"), "{err}");
}

/// `mpcc design --json` on `config`, the suggestion written into a copy of it (Riccati backend),
/// and `mpcc audit --simulate` on that copy: its verdict line.
fn audit_of_the_suggestion(config: &str, dir: &std::path::Path) -> String {
    let (code, json, err) = mpcc(&["design", "--config", config, "--out", &dir.display().to_string(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let (alpha, alpha_tilde) =
        (v["suggestion"]["alpha"].as_f64().unwrap(), v["suggestion"]["alpha_tilde"].as_f64().unwrap());
    let text = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(config)).unwrap();
    let mut lines: Vec<String> = text
        .lines()
        .filter(|l| !l.starts_with("backend ="))
        .map(|l| {
            if l.starts_with("alpha =") {
                format!("alpha = {alpha:?}")
            } else if l.starts_with("alpha_tilde =") {
                format!("alpha_tilde = {alpha_tilde:?}")
            } else {
                l.to_string()
            }
        })
        .collect();
    let at = lines.iter().position(|l| l == "[controller]").unwrap();
    lines.insert(at + 1, "backend = \"riccati\"".into());
    let suggested = dir.join("suggested.toml");
    std::fs::write(&suggested, lines.join("\n")).unwrap();
    let (code, text, err) = mpcc(&["audit", "--config", suggested.to_str().unwrap(), "--simulate", "--quiet"]);
    assert_eq!(code, 0, "{config}: {text}{err}");
    text
}

#[test]
fn design_finds_the_window_and_a_suggestion_that_audit_and_the_closed_loop_pass() {
    let dir = temp_dir("cli-design");
    let out = dir.display().to_string();
    // the binding run: Lemma 1's λ2 = 349.9 (spec/s3b-stability.md) below, the start's drop from
    // rest (V_0 − V_min = 16 540.66 − 15 438.2) above
    let (code, text, err) = mpcc(&["design", "--config", "configs/contraction_binding.toml", "--out", &out]);
    assert_eq!(code, 0, "{text}{err}");
    assert!(text.contains("window A: α ∈ (0.0000, 0.6890), α̃ ∈ (349.8948, 1102.4463]"), "{text}");
    assert!(text.contains("configured: α = 0.5, α̃ = 450: inside the window"), "{text}");
    let svg = std::fs::read_to_string(dir.join("design.svg")).unwrap();
    assert!(svg.contains("Theorem 1: α̃ &gt; λ2") || svg.contains("Theorem 1: α̃ > λ2"), "the boundary is labelled");
    // the suggestion, written into the configuration, passes audit with the closed loop
    let verdict = audit_of_the_suggestion("configs/contraction_binding.toml", &dir);
    assert!(verdict.contains("verdict: PASS") && verdict.contains("(19) holds at all"), "{verdict}");
    // a plant that is not (33): the 6-state slot, whose configured α̃ = 450 is above the start's
    // 398.8 (its Assumption 3 fails, spec/s3b-stability.md), gets a window and a suggestion too
    let (code, text, err) = mpcc(&["design", "--config", "configs/slot_three_state_axes.toml", "--out", &out]);
    assert_eq!(code, 0, "{text}{err}");
    assert!(
        text.contains("configured: α = 0.5, α̃ = 450: outside the window") && text.contains("audit: PASS"),
        "{text}"
    );
    let verdict = audit_of_the_suggestion("configs/slot_three_state_axes.toml", &dir);
    assert!(verdict.contains("verdict: PASS") && verdict.contains("(19) holds at all 27 block ends"), "{verdict}");
}
