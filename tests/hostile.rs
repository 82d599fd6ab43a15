//! Hostile input (issue 14): every reproduction of the report gives a clear error or a correct
//! result, never a panic, a hang or a silently wrong answer (spec/robustness.md).

mod common;
use common::{mpcc, read, temp_dir};

/// A configuration of the Table III kind with one line replaced (`from` must occur).
fn config_with(dir: &std::path::Path, name: &str, from: &str, to: &str) -> String {
    let text = read("configs/table3_qc10_qt10.toml");
    assert!(text.contains(from), "{from}");
    let f = dir.join(name);
    std::fs::write(&f, text.replace(from, to)).unwrap();
    f.display().to_string()
}

/// The error line of a command that must fail with exit code 2.
fn error_of(args: &[&str]) -> String {
    let (code, out, err) = mpcc(args);
    assert_eq!(code, 2, "{args:?}: {out}{err}");
    assert_eq!(err.trim().lines().filter(|l| l.starts_with("error:")).count(), 1, "{err}");
    err
}

#[test]
fn sweep_refuses_grid_values_before_running_and_names_the_option() {
    // 1: v_max = 1e-9 (the path needs 1.6e11 steps) and 1e300 (more than the whole path per step)
    // used to run every job and then never exit; now they are refused at once.
    let d = temp_dir("hostile-sweep");
    let out = d.join("out");
    for v in ["1e-9", "1e300"] {
        let e = error_of(&["sweep", "--q-c", "10", "--q-theta", "10", "--v-max", v, "--out", out.to_str().unwrap()]);
        assert!(e.contains("--v-max") && e.contains(v), "{e}");
    }
    // 9: a bad weight is named by its option, and nothing ran, so no folder was made
    let e = error_of(&["sweep", "--q-c=-1", "--out", out.to_str().unwrap()]);
    assert!(e.contains("`--q-c` = -1"), "{e}");
    assert!(!out.exists());
    // 1: a sweep whose points all fail has no Pareto picture to draw: said, not hung
    let e = mpcc::plot::pareto(&d.join("p.svg"), &[]).unwrap_err().to_string();
    assert!(e.contains("no run completed"), "{e}");
    assert!(!d.join("p.svg").exists());
}

#[test]
fn compare_rejects_bad_tolerances_treats_nan_alike_and_reports_status_changes() {
    let g = "golden/table3_qc10_qt10.csv";
    // 2: --tol NaN reported MATCH for any difference; --tol=-1 was accepted
    for t in ["NaN", "-1", "inf"] {
        let e = error_of(&["compare", g, g, &format!("--tol={t}")]);
        assert!(e.contains("--tol"), "{e}");
    }
    let d = temp_dir("hostile-compare");
    let text = read(g);
    let lines: Vec<&str> = text.lines().collect();
    let first = lines.iter().position(|l| l.starts_with("k,")).unwrap() + 1;
    // a NaN in the same place of both files is the same value
    let mut with_nan: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    let mut cells: Vec<String> = with_nan[first + 10].split(',').map(String::from).collect();
    cells[4] = "NaN".into();
    with_nan[first + 10] = cells.join(",");
    let nan = d.join("nan.csv");
    std::fs::write(&nan, with_nan.join("\n")).unwrap();
    let (code, out, _) = mpcc(&["compare", nan.to_str().unwrap(), nan.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}");
    // and against a number it is a mismatch
    let (code, out, _) = mpcc(&["compare", g, nan.to_str().unwrap()]);
    assert_eq!(code, 1, "{out}");
    // 14: every status changed used to MATCH
    let changed: Vec<String> = lines
        .iter()
        .enumerate()
        .map(|(i, l)| if i >= first { l.replace(",solved,", ",numerical_error+fallback,") } else { l.to_string() })
        .collect();
    let st = d.join("status.csv");
    std::fs::write(&st, changed.join("\n")).unwrap();
    let (code, out, _) = mpcc(&["compare", g, st.to_str().unwrap()]);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("MISMATCH: status differs first at k = 0") && out.contains("numerical_error+fallback"),
        "{out}"
    );
    // 13: --quiet prints the verdict only
    let (code, out, _) = mpcc(&["--quiet", "compare", g, st.to_str().unwrap()]);
    assert_eq!((code, out.lines().count()), (1, 1), "{out}");
}

#[test]
fn extreme_but_finite_paths_and_sizes_are_refused_naming_the_field() {
    let d = temp_dir("hostile-sizes");
    let spline = |name: &str, waypoints: &str| {
        config_with(&d, name, "kind = \"reference\"", &format!("kind = \"spline\"\nwaypoints = {waypoints}"))
    };
    // 3: these panicked in QuinticSpline::point or aborted allocating 112 GB
    for (name, w) in [
        ("far.toml", "[[0.0, 0.0], [1e300, 0.0]]"),
        ("km.toml", "[[0.0, 0.0], [1e9, 0.0]]"),
        ("mid.toml", "[[0.0, 0.0], [1e155, 0.0]]"),
    ] {
        let f = spline(name, w);
        for args in [vec!["simulate", "--config", &f, "--out", d.to_str().unwrap()], vec!["audit", "--config", &f]] {
            let e = error_of(&args);
            assert!(e.contains("path.waypoints[1]") && e.contains("within ±1e6 mm"), "{args:?}: {e}");
        }
    }
    // 3: a knot spacing of 1e-9 (636 GB), horizons of 1e14 (1.6 PB) and 1e5 (no end)
    let f = spline("dense.toml", "[[0.0, 0.0], [10.0, 0.0]]\n[path.options]\nmax_knot_spacing = 1e-9");
    let e = error_of(&["audit", "--config", &f]);
    assert!(e.contains("path.options.max_knot_spacing") && e.contains("1e-9"), "{e}");
    for h in ["100000000000000", "100000"] {
        let f = config_with(&d, &format!("h{h}.toml"), "horizon = 50", &format!("horizon = {h}"));
        let e = error_of(&["simulate", "--config", &f, "--out", d.to_str().unwrap()]);
        assert!(e.contains("controller.horizon") && e.contains("[1, 1000]"), "{e}");
    }
    // 6: speed_tolerance −1 and NaN were accepted (and made the run 200× slower)
    for t in ["-1.0", "nan"] {
        let f = spline(
            &format!("tol{t}.toml"),
            &format!("[[0.0, 0.0], [10.0, 0.0]]\n[path.options]\nspeed_tolerance = {t}"),
        );
        let e = error_of(&["audit", "--config", &f]);
        assert!(e.contains("path.options.speed_tolerance"), "{e}");
    }
    // 5: ts = 1e300 wrote 3936 nulls into the QP's JSON
    let f = config_with(&d, "ts.toml", "[path]", "[plant]\nts = 1e300\n\n[path]");
    let e = error_of(&["export-qp", "--config", &f, "--step", "1", "--out", d.join("q.json").to_str().unwrap()]);
    assert!(e.contains("plant.ts") && e.contains("1e300"), "{e}");
}

#[test]
fn export_qp_checks_the_step_against_the_closed_loop() {
    let d = temp_dir("hostile-export");
    let q = d.join("qp.json");
    // 5: step 1000 of a run that completes at 243 exited 0
    let e = error_of(&["export-qp", "--config", "configs/line.toml", "--step", "1000", "--out", q.to_str().unwrap()]);
    assert!(e.contains("--step") && e.contains("1000") && e.contains("k = 242"), "{e}");
    assert!(!q.exists());
    // the last step that runs the controller is exported
    let (code, out, err) =
        mpcc(&["export-qp", "--config", "configs/line.toml", "--step", "242", "--out", q.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
}

#[test]
fn a_failed_write_leaves_the_earlier_file_intact() {
    // 7: a full disk left half a CSV, and the earlier good file was lost
    let d = temp_dir("hostile-write");
    let f = d.join("trajectory.csv");
    std::fs::write(&f, "the earlier, good file").unwrap();
    let failing = mpcc::io::with_temporary(&f, |tmp| {
        std::fs::write(tmp, "half a fi").unwrap();
        Err(mpcc::FormatError::new(tmp.display().to_string(), "No space left on device (os error 28)"))
    });
    assert!(failing.is_err());
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "the earlier, good file");
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1, "the temporary file is gone");
    // 12: --out naming an existing file is an error before anything runs
    let e = error_of(&["simulate", "--config", "configs/line.toml", "--out", f.to_str().unwrap()]);
    assert!(e.contains("exists and is not a directory"), "{e}");
}

#[test]
fn calibrate_checks_its_bracket_first() {
    // 10: --lo=-1 ran 4 s, then blamed `controller.v_max = -0.35`; a reversed bracket was accepted
    let e = error_of(&["calibrate", "--lo=-1"]);
    assert!(e.contains("`--lo` = -1"), "{e}");
    let e = error_of(&["calibrate", "--lo", "0.3", "--hi", "0.2"]);
    assert!(e.contains("`--hi` = 0.2") && e.contains("greater than --lo"), "{e}");
    let e = error_of(&["calibrate", "--iterations", "0"]);
    assert!(e.contains("`--iterations` = 0") && e.contains("1..=60"), "{e}");
    // a bracket above the calibrated 0.225 mm/sample (spec/table3.md): both ends run faster than
    // 0.759 s, which used to be reported as the result with exit 0
    let e = error_of(&["calibrate", "--lo", "0.3", "--hi", "0.4", "--iterations", "2"]);
    assert!(e.contains("`--lo, --hi`") && e.contains("[0.3, 0.4] mm/sample") && e.contains("target 0.759"), "{e}");
    let times: Vec<f64> = e
        .split("take ")
        .nth(1)
        .unwrap()
        .split(" s")
        .filter_map(|w| w.trim_start_matches(" and").trim().parse().ok())
        .collect();
    assert!(times.len() == 2 && times.iter().all(|&t| t < 0.759), "both ends' times named: {e}");
}

#[test]
fn waypoint_csv_errors_point_at_the_file_line_and_column() {
    let d = temp_dir("hostile-csv");
    let cfg = |csv: &str| {
        std::fs::write(d.join("w.csv"), csv).unwrap();
        let f = d.join("c.toml");
        let contraction = "\n[controller.contraction]\np_diag = [1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5]\np = 100.0\nalpha = 0.997\nalpha_tilde = 4.138\n";
        let text = read("configs/user_waypoints.toml").replace("profile_waypoints.csv", "w.csv") + contraction;
        std::fs::write(&f, text).unwrap();
        f.display().to_string()
    };
    // 11: the column was counted on the trimmed line
    let e = error_of(&["audit", "--config", &cfg("x,y\n0,0\n   10,  bad\n")]);
    assert!(e.contains("line 3, column 9: `bad` is not a number"), "{e}");
    // a UTF-8 byte-order mark is skipped, as TOML does
    let (code, out, err) = mpcc(&["audit", "--config", &cfg("\u{feff}x,y\n0,0\n10,0\n20,5\n")]);
    assert_eq!(code, 0, "{out}{err}");
    // an error found after parsing names the CSV's line, not path.waypoints[1]
    let e = error_of(&["audit", "--config", &cfg("x,y\n# start\n0,0\n0,0.0000001\n")]);
    assert!(e.contains("w.csv") && e.contains("line 4 (waypoint 1)"), "{e}");
    // the library's reader: the points as written, past the mark, the header and the comments
    let pts = mpcc::config::read_waypoints("\u{feff}x, y\n# start\n0,0\n\n10.5, -2\n 20 ,5e-1\n", "w.csv").unwrap();
    assert_eq!(pts, vec![[0.0, 0.0], [10.5, -2.0], [20.0, 0.5]]);
    let e = mpcc::config::read_waypoints("x,y\n1,2,3\n", "w.csv").unwrap_err().to_string();
    assert!(e.contains("w.csv") && e.contains("line 2, column 1: expected `x,y`, found 3 fields"), "{e}");
}

#[test]
fn messages_are_compact_and_cut() {
    let d = temp_dir("hostile-messages");
    // 12: −1e300 printed as a 300-digit decimal
    let f = config_with(&d, "big.toml", "q_c = 10.0", "q_c = -1e300");
    let e = error_of(&["audit", "--config", &f]);
    assert!(e.contains("`weights.q_c` = -1e300"), "{e}");
    // 12: a 1 MB string in `kind` made a 3 MB error
    let f = config_with(&d, "kind.toml", "kind = \"reference\"", &format!("kind = \"{}\"", "x".repeat(1 << 20)));
    let e = error_of(&["audit", "--config", &f]);
    assert!(e.len() < 1000, "{} bytes", e.len());
    // 13: --quiet leaves the audit's verdict only: one line, which says what PASS covers
    let (code, out, _) = mpcc(&["--quiet", "audit"]);
    assert_eq!((code, out.trim().lines().count()), (0, 1), "{out}");
    assert!(
        out.starts_with("verdict: PASS: Theorem 1's conditions hold;") && out.contains("not checked along a run"),
        "{out}"
    );
}

#[test]
fn the_step_limit_is_a_setting_derived_from_the_path_by_default() {
    // 4: the 5000-step cap could not be set, so a path longer than ~5000 v_max always failed
    let d = temp_dir("hostile-steps");
    let f = config_with(&d, "cap.toml", "[path]", "[simulation]\nmax_steps = 100\n\n[path]");
    let (code, out, _) = mpcc(&["simulate", "--config", &f, "--out", d.to_str().unwrap()]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("MaxSteps") && out.contains("100 steps"), "{out}");
    let f = config_with(&d, "zero.toml", "[path]", "[simulation]\nmax_steps = 0\n\n[path]");
    let e = error_of(&["simulate", "--config", &f, "--out", d.to_str().unwrap()]);
    assert!(e.contains("simulation.max_steps"), "{e}");
    // the default: ten times the fewest steps plus 1000
    assert_eq!(mpcc::limits::default_max_steps(1000.0, 0.2), 51_000);
}

#[test]
fn table_ii_values_that_would_make_the_matrix_exponential_run_for_ever_are_refused() {
    // found by tests/extreme.rs: J_m = 1e-300 gives ‖A_c T_s‖ ≈ 1e300, and nalgebra's scaling and
    // squaring of it never returned
    let p = mpcc::PlantParams { j_m: 1e-300, ..mpcc::PlantParams::table_ii() };
    let e = p.validate().unwrap_err().to_string();
    assert!(e.contains("plant") && e.contains("discretisation"), "{e}");
    let (a, _) = p.zoh();
    assert!(a.iter().all(|v| v.is_nan()));
}

#[test]
fn each_table_ii_parameter_that_must_be_positive_refuses_zero_naming_it() {
    // 0 is the boundary of "finite and > 0": a zero inertia, torque constant, stiffness or time
    // constant makes (33) singular or its inputs inert
    let base = mpcc::PlantParams::table_ii();
    type Set = fn(&mut mpcc::PlantParams, f64);
    let fields: [(&str, Set); 5] = [
        ("plant.j_m", |p, v| p.j_m = v),
        ("plant.j_l", |p, v| p.j_l = v),
        ("plant.k_t", |p, v| p.k_t = v),
        ("plant.k", |p, v| p.k = v),
        ("plant.tau", |p, v| p.tau = v),
    ];
    for (name, set) in fields {
        let mut p = base;
        set(&mut p, 0.0);
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains(&format!("`{name}` = 0")) && e.contains("finite and > 0"), "{name}: {e}");
    }
    base.validate().unwrap();
}

#[test]
fn a_completed_run_reports_all_of_its_progress() {
    // 13: progress for (1000, 0.1) stopped at 75 %: θ stops δ short of 0 at the end
    let path = mpcc::Line::new([0.0, 0.0], [5.0, 0.0]).unwrap();
    let model = mpcc::PlantParams::table_ii().model(mpcc::Discretisation::Zoh);
    let c = mpcc::Controller::new(&path, model.clone(), mpcc::ControllerSettings::paper(1000.0, 0.1, 0.22)).unwrap();
    let start = model.at_rest(&path, mpcc::path::Path::theta_start(&path));
    let run = mpcc::ClosedLoop::new(c, mpcc::Plant::nominal(&model), Default::default(), start, -5.0).unwrap();
    let mut last = 0.0;
    let r = run.run_observed(&mut |s| last = s.progress);
    assert_eq!(r.status, mpcc::RunStatus::Completed);
    assert_eq!(last, 1.0);
}

/// One run of the binary with stdout and stderr as given; (exit code, stderr if captured).
fn run_with(args: &[&str], stdout: std::process::Stdio, stderr: std::process::Stdio) -> (i32, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mpcc"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(stdout)
        .stderr(stderr)
        .output()
        .unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into())
}

/// stdout's reader gone before the command writes: the pipe's read end dropped as soon as the
/// child runs. On a loaded machine the child may write first, into the pipe's buffer, and succeed
/// (exit 0): then it is tried again, up to 20 times; any other code is returned at once.
fn closed_pipe(args: &[&str]) -> i32 {
    let mut code = -1;
    for _ in 0..20 {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_mpcc"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        code = child.wait().unwrap().code().unwrap_or(-1);
        if code != 0 {
            break;
        }
    }
    code
}

fn full() -> std::process::Stdio {
    std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap().into()
}

#[test]
fn every_subcommand_survives_a_full_or_closed_stdout_and_stderr() {
    use std::process::Stdio;
    let d = temp_dir("hostile-output");
    let dir = |name: &str| d.join(name).display().to_string();
    let (sim, export, answers) = (dir("sim"), dir("qp.json"), dir("answers"));
    let g = "golden/table3_qc10_qt10.csv";
    let commands: Vec<Vec<&str>> = vec![
        vec!["--help"],
        vec!["audit"],
        vec!["audit", "--json"],
        vec!["compare", g, g],
        vec!["compare", g, g, "--json"],
        vec!["compare", g, g, "--metrics"],
        vec!["conformance", "check", &answers, "--vectors", "golden/vectors"],
        vec!["simulate", "--config", "configs/golden_example.toml", "--out", &sim],
        vec!["export-qp", "--config", "configs/golden_example.toml", "--step", "1", "--out", &export],
    ];
    // the answers once (they take 13 s to compute), for `check` to read
    assert_eq!(mpcc(&["conformance", "answers", &answers]).0, 0);
    for args in &commands {
        let (normal, _) = run_with(args, Stdio::null(), Stdio::null());
        // the reproduction: a panic (exit 101), or exit 0 with nothing printed
        let (code, err) = run_with(args, full(), Stdio::piped());
        assert_eq!(code, 2, "{args:?} with stdout full: {err}");
        let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
        assert!(errors.len() == 1 && errors[0].contains("cannot write the output"), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(closed_pipe(args), 141, "{args:?} with stdout's reader gone");
        // stderr full or closed: what the command says on stderr is lost, its exit code is not
        let (code, _) = run_with(args, Stdio::null(), full());
        assert_eq!(code, normal, "{args:?} with stderr full");
        assert!(normal == 0 || normal == 1, "{args:?}: {normal}");
    }
    // an error with stderr full is still exit 2, not a panic's 101
    let (code, _) = run_with(&["calibrate", "--iterations", "0"], Stdio::null(), full());
    assert_eq!(code, 2);
    let (code, _) = run_with(&["audit", "--config", "no/such.toml"], full(), full());
    assert_eq!(code, 2);
    // the files the commands wrote are whole: the answers pass, the export is JSON
    let (code, out, _) = mpcc(&["conformance", "check", &answers, "--vectors", "golden/vectors"]);
    assert_eq!(code, 0, "{out}");
    let text = std::fs::read_to_string(&export).unwrap();
    assert!(serde_json::from_str::<serde_json::Value>(&text).is_ok());
}

#[test]
fn what_serde_would_drop_from_a_configuration_is_refused_naming_it() {
    use mpcc::config::RunConfig;
    let own = read("configs/own_model.toml");
    let table = read("configs/table3_qc10_qt10.toml");
    let err = |text: String| RunConfig::from_toml(&text, "c.toml").unwrap_err().to_string();
    // each used to be accepted, the extra part silently dropped
    let e = err(own.replace("position = [0, 1]", "position = [0, 1, 99]"));
    assert!(e.contains("`model.position` = 3 entries, of which 2 are read"), "{e}");
    let boxed = table.replace("v_max = 0.225", "v_max = 0.225\nstate_box = [[-1e3, -1e3, -1e6, -1e6, -1e6, -1e6, -1e6, -1e6], [1e3, 1e3, 1e6, 1e6, 1e6, 1e6, 1e6, 1e6], [\"junk\"]]");
    let e = err(boxed);
    assert!(e.contains("`controller.state_box` = 3 entries, of which 2 are read"), "{e}");
    let e = err(table.replace("kind = \"reference\"", "kind = \"reference\"\nstart = [0.0, 0.0]"));
    assert!(e.contains("`path.start` = a key that nothing reads"), "{e}");
    let e = err(format!("discretisation = \"euler\"\n{own}"));
    assert!(e.contains("`discretisation` = given with [model]"), "{e}");
    // and every shipped configuration still reads
    for f in std::fs::read_dir(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs")).unwrap() {
        let p = f.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            RunConfig::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        }
    }
}

#[test]
fn a_line_or_arc_path_is_a_segment_and_its_errors_name_the_field() {
    use mpcc::config::{PathConfig, RunConfig};
    use mpcc::path::Segment;
    let line = read("configs/line.toml");
    let cfg = RunConfig::from_toml(&line, "line.toml").unwrap();
    assert!(matches!(cfg.path, PathConfig::Segment(Segment::Line { .. })), "{:?}", cfg.path);
    // written back and read again: the same segment (the `unread` check depends on it)
    let again: PathConfig = toml::from_str(&toml::to_string(&cfg.path).unwrap()).unwrap();
    assert_eq!(again, cfg.path);
    let err = |text: String| RunConfig::from_toml(&text, "c.toml").unwrap_err().to_string();
    let e = err(line.replace("kind = \"line\"", "kind = \"lime\""));
    assert!(e.contains("unknown variant `lime`, expected one of `reference`, `line`, `arc`, `spline`"), "{e}");
    let e = err(line.replace("kind = \"line\"", "kind = \"line\"\nradius = 3.0"));
    assert!(e.contains("unknown field `radius`, expected `start` or `end`"), "{e}");
    // a line's fields under another kind are named against that kind's fields
    let e = err(line.replace("kind = \"line\"", "kind = \"arc\""));
    assert!(e.contains("expected one of `centre`, `radius`, `start_angle`, `sweep`"), "{e}");
    let e = err(line.replace("kind = \"line\"", "kind = \"spline\""));
    assert!(e.contains("expected `waypoints` or `options`"), "{e}");
}

#[test]
fn no_command_overwrites_a_file_it_was_not_asked_to_or_runs_unbounded() {
    // export-qp --out naming its own configuration replaced the TOML with JSON
    let d = temp_dir("hostile-overwrite");
    let cfg = d.join("line.toml");
    std::fs::write(&cfg, read("configs/line.toml")).unwrap();
    let c = cfg.display().to_string();
    let dotted = d.join(".").join("line.toml").display().to_string();
    for out in [&c, &dotted] {
        let e = error_of(&["export-qp", "--config", &c, "--step", "1", "--out", out]);
        assert!(e.contains("`--out`") && e.contains("no output replaces an input"), "{e}");
    }
    assert_eq!(std::fs::read_to_string(&cfg).unwrap(), read("configs/line.toml"));
    // --bless outside a checkout: refused, nothing written (it wrote into the build tree)
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mpcc"))
        .args(["reproduce", "--bless"])
        .current_dir(&d)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("`--bless`") && err.contains("inside an mpcc checkout"), "{err}");
    // a sweep's grid has a range too: 200 × 200 points would run for half a day
    let list = (1..=200).map(|i| i.to_string()).collect::<Vec<_>>().join(",");
    let e = error_of(&["sweep", "--q-c", &list, "--q-theta", &list, "--out", &d.join("sweep").display().to_string()]);
    assert!(e.contains("= 200 × 200 × 1 = 40000 points") && e.contains("1 to 10000"), "{e}");
    // bench's count has a range: 0 and 10⁹ ran silently
    for (r, shown) in [("0", "0"), ("1000000000", "1e9")] {
        let e = error_of(&["bench", "--repeats", r]);
        assert!(e.contains(&format!("`--repeats` = {shown}")) && e.contains("1..=100"), "{e}");
    }
}

#[test]
fn messages_keep_their_reason_show_invisible_characters_and_reads_are_bounded() {
    let d = temp_dir("hostile-messages-3");
    // a 2 000-character line: the echo is cut, the reason stays
    let long = format!("q_c = [{}]", vec!["1.0"; 400].join(", "));
    let e = error_of(&["audit", "--config", &config_with(&d, "long.toml", "q_c = 10.0", &long)]);
    assert!(e.contains("expected f64") && e.contains("(2011 characters)") && e.len() < 1200, "{e}");
    // a byte-order mark inside a key, and a NUL: shown escaped, not as a name that looks right
    let e = error_of(&["audit", "--config", &config_with(&d, "bom.toml", "q_c = 10.0", "q\u{feff}_c = 10.0")]);
    assert!(e.contains("q\\u{feff}_c"), "{e}");
    let e = error_of(&["audit", "--config", &config_with(&d, "nul.toml", "q_c = 10.0", "\"q\0_c\" = 10.0")]);
    assert!(e.contains("q\\u{0}_c") && !e.contains('\0'), "{e}");
    // an endless file is read to a bound, not to the end of memory (4.2 GB before)
    let e = error_of(&["audit", "--config", "/dev/zero"]);
    assert!(e.contains("/dev/zero: larger than 67108864 bytes"), "{e}");
    // a negative tolerance is a range error, not clap's tip to write `-- -1`
    let g = "golden/table3_qc10_qt10.csv";
    let e = error_of(&["compare", g, g, "--tol", "-1"]);
    assert!(e.contains("`--tol` = -1: must be finite and >= 0"), "{e}");
    // [plant] ts = 0.01 names T_s and the largest these parameters allow
    let e = error_of(&[
        "audit",
        "--config",
        &config_with(&d, "ts.toml", "[controller]\n", "[plant]\nts = 0.01\n\n[controller]\n"),
    ]);
    assert!(e.contains("`plant.ts` = 0.01: must be at most 2.0957e-3 s"), "{e}");
}

#[test]
fn outputs_never_replace_a_configuration_or_its_waypoints() {
    // simulate writes <stem>.csv into --out: a configuration named x.csv, run with --out at its own
    // folder, was replaced by the trajectory; so was a spline_file's waypoint CSV
    let d = temp_dir("hostile-inputs");
    let waypoints = "0,0\n5,0\n10,2\n";
    std::fs::write(d.join("own.csv"), waypoints).unwrap();
    let spline = read("configs/line.toml")
        .replace("kind = \"line\"", "kind = \"spline_file\"\nfile = \"own.csv\"")
        .replace("start = [0.0, 0.0]\n", "")
        .replace("end = [43.301, 25.0]\n", "");
    std::fs::write(d.join("own.toml"), &spline).unwrap();
    std::fs::write(d.join("x.csv"), read("configs/line.toml")).unwrap();
    let dir = d.display().to_string();
    for (config, replaced) in [("x.csv", "x.csv"), ("own.toml", "own.csv")] {
        let c = d.join(config).display().to_string();
        let e = error_of(&["simulate", "--config", &c, "--out", &dir]);
        assert!(e.contains("no output replaces an input") && e.contains(replaced), "{e}");
    }
    let out = d.join("own.csv").display().to_string();
    let e = error_of(&["export-qp", "--config", &d.join("own.toml").display().to_string(), "--out", &out]);
    assert!(e.contains("no output replaces an input"), "{e}");
    assert_eq!(std::fs::read_to_string(d.join("own.csv")).unwrap(), waypoints);
    assert_eq!(std::fs::read_to_string(d.join("x.csv")).unwrap(), read("configs/line.toml"));
}

#[test]
fn counts_points_matrices_and_the_state_box_are_named_with_their_rule() {
    let d = temp_dir("hostile-messages-4");
    // a negative count was clap's "unexpected argument '-1'"; a fraction "invalid digit"
    let g = "golden/table3_qc10_qt10.csv";
    for args in [
        vec!["compare", g, g, "--row-tol", "-1"],
        vec!["bench", "--repeats", "2.5"],
        vec!["calibrate", "--iterations", "-3"],
        vec!["export-qp", "--config", "configs/line.toml", "--step", "-1"],
    ] {
        let e = error_of(&args);
        assert!(e.contains(&format!("'{}' for '{}", args[args.len() - 1], args[args.len() - 2])), "{e}");
        assert!(e.contains("must be a whole number >= 0"), "{e}");
    }
    // a point of three numbers inside [path] was reported at the table's header, unnamed
    let line = read("configs/line.toml");
    let c = d.join("point.toml");
    std::fs::write(&c, line.replace("start = [0.0, 0.0]", "start = [0.0, 0.0, 1.0]")).unwrap();
    let e = error_of(&["audit", "--config", &c.display().to_string()]);
    assert!(e.contains("`path.start` = 3 entries: must be a point [x, y]"), "{e}");
    // a huge coordinate was printed as 301 digits
    std::fs::write(&c, line.replace("end = [43.301, 25.0]", "end = [1e300, 0.0]")).unwrap();
    let e = error_of(&["simulate", "--config", &c.display().to_string(), "--out", &d.join("o").display().to_string()]);
    assert!(e.contains("`path.end` = [1e300, 0]"), "{e}");
    // a ragged A was "A is 4×4: must be rows of equal length"
    let own = read("configs/own_model.toml");
    std::fs::write(&c, own.replace("[0.0, 0.0, 0.0, 1.0]]", "[0.0, 0.0, 1.0]]")).unwrap();
    let e = error_of(&["audit", "--config", &c.display().to_string()]);
    assert!(e.contains("A[3] has 3 entries and A[0] has 4"), "{e}");
    // a start outside the state box read as ten QP failures
    let boxed = line.replace(
        "[controller]\n",
        "[controller]\nstate_box = [[5, -1, -1, -1, -1, -1, -1, -1], [6, 1, 1, 1, 1, 1, 1, 1]]\n",
    );
    std::fs::write(&c, boxed).unwrap();
    let e = error_of(&["simulate", "--config", &c.display().to_string(), "--out", &d.join("o").display().to_string()]);
    assert!(e.contains("`controller.state_box[0]` = [5, 6]") && e.contains("ξ_0[0] = 0 lies outside"), "{e}");
}

#[test]
fn a_misshapen_point_the_path_description_and_the_step_cap_are_exact() {
    use mpcc::config::RunConfig;
    let own = read("configs/own_model.toml");
    let err = |text: String| RunConfig::from_toml(&text, "c.toml").unwrap_err().to_string();
    // the first point that is not two numbers, by its index and its entries
    let e = err(own.replace("[20.0, 0.0]", "[20.0]"));
    assert!(e.contains("`path.waypoints[1]` = 1 entry"), "{e}");
    let e = err(own.replace("[30.0, 10.0]", "[30.0, 10.0, 1.0]"));
    assert!(e.contains("`path.waypoints[2]` = 3 entries"), "{e}");
    // the trajectory header's description of each kind of path
    let describe = |f: &str| RunConfig::from_toml(&read(f), f).unwrap().path.describe();
    assert_eq!(describe("configs/line.toml"), "line [0.0, 0.0] to [43.301, 25.0]");
    assert_eq!(describe("configs/own_model.toml"), "spline through 4 waypoints");
    assert_eq!(describe("configs/slot_three_state_axes.toml"), "spline through 4 segments sampled every 0.25 mm");
    // the step cap: 1 to MAX_STEPS
    let capped = |n: usize| RunConfig::from_toml(&format!("{own}\n[simulation]\nmax_steps = {n}\n"), "c.toml");
    assert!(capped(1).is_ok() && capped(mpcc::limits::MAX_STEPS).is_ok());
    for n in [0, mpcc::limits::MAX_STEPS + 1] {
        let e = capped(n).unwrap_err().to_string();
        assert!(e.contains(&format!("`simulation.max_steps` = {n}")), "{e}");
    }
}

#[test]
fn the_configured_plant_and_step_cap_reach_the_closed_loop() {
    use mpcc::config::RunConfig;
    // a [plant] of one's own (Table II with a heavier load) is both the controller's model and the simulated plant
    let table = read("configs/line.toml")
        + "\n[plant]\nj_m = 1.9e-5\nj_l = 3e-5\nb_m = 1.37e-4\nb_l = 1.44e-5\nk_t = 0.5105\nk = 2.545\nc = 0.001\ntau = 0.7958\nts = 0.001\n";
    let cfg = RunConfig::from_toml(&table, "c.toml").unwrap();
    let sim = cfg.simulation().unwrap();
    assert_eq!((sim.model, sim.plant), (cfg.table(), cfg.table()));
    assert_ne!(cfg.table(), mpcc::PlantParams::default(), "the test needs a plant other than Table II");
    assert_eq!(cfg.ts(), 0.001);
    let slot =
        RunConfig::from_toml(&read("configs/slot_three_state_axes.toml").replace("ts = 0.001", "ts = 0.002"), "c.toml");
    assert_eq!(slot.unwrap().ts(), 0.002, "a [model]'s own period");
    // a [model] of one's own: the step cap is the run's
    let own = read("configs/own_model.toml") + "\n[simulation]\nmax_steps = 5\n";
    let cfg = RunConfig::from_toml(&own, "c.toml").unwrap();
    let path = cfg.path.build().unwrap();
    assert_eq!(cfg.closed_loop(path.as_ref()).unwrap().max_steps(), 5);
}

#[test]
fn a_file_is_read_up_to_its_limit_and_refused_one_byte_past_it() {
    let d = temp_dir("read-limit");
    let f = d.join("ten.txt");
    std::fs::write(&f, "0123456789").unwrap();
    assert_eq!(mpcc::io::read_text(&f, 10).unwrap(), "0123456789");
    let e = mpcc::io::read_text(&f, 9).unwrap_err().to_string();
    assert!(e.contains("ten.txt") && e.contains("larger than 9 bytes"), "{e}");
    std::fs::write(&f, [0xff, 0xfe]).unwrap();
    assert!(mpcc::io::read_text(&f, 10).unwrap_err().to_string().contains("not UTF-8 text"));
}
