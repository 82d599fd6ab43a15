//! The conformance vectors of spec/conformance.md: golden/vectors/ in sync with the code, the
//! check's verdicts on right and wrong answers, and the vectors' numbers recomputed from the
//! definitions on that page without the library.

mod common;
use common::mpcc;
use mpcc::conformance::{answer_of, check, read, vectors, TestVector};
use serde_json::Value;
use std::path::PathBuf;
use std::sync::OnceLock;

fn fresh() -> &'static Vec<TestVector> {
    static V: OnceLock<Vec<TestVector>> = OnceLock::new();
    V.get_or_init(|| vectors().unwrap())
}

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("golden/vectors")
}

fn committed() -> Vec<TestVector> {
    read(&golden_dir()).unwrap()
}

fn find<'a>(v: &'a [TestVector], name: &str) -> &'a TestVector {
    v.iter().find(|x| x.name == name).unwrap_or_else(|| panic!("no vector {name}"))
}

/// All numbers of a JSON value, flattened.
fn numbers(v: &Value) -> Vec<f64> {
    match v {
        Value::Number(n) => vec![n.as_f64().unwrap()],
        Value::Array(a) => a.iter().flat_map(numbers).collect(),
        _ => vec![],
    }
}

fn mat(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(numbers).collect()
}

/// Numeric equality of two JSON values to `rel` (structure, strings and booleans exact).
fn same(a: &Value, b: &Value, rel: f64) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            (x - y).abs() <= rel * x.abs().max(y.abs()) + 1e-300
        }
        (Value::Array(x), Value::Array(y)) => x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same(p, q, rel)),
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len() && x.iter().all(|(k, p)| y.get(k).is_some_and(|q| same(p, q, rel)))
        }
        _ => a == b,
    }
}

#[test]
fn golden_vectors_are_what_the_code_computes() {
    let (files, code) = (committed(), fresh());
    let names = |v: &[TestVector]| v.iter().map(|x| x.name.clone()).collect::<std::collections::BTreeSet<_>>();
    assert_eq!(names(&files), names(code), "run `cargo run --release -- conformance write`");
    for v in code {
        let f = find(&files, &v.name);
        assert!(same(&f.inputs, &v.inputs, 1e-12), "{}: inputs differ; run `mpcc conformance write`", v.name);
        assert_eq!(f.outputs.keys().collect::<Vec<_>>(), v.outputs.keys().collect::<Vec<_>>(), "{}", v.name);
        // the published tolerances and their reasons are the code's (some are computed from the
        // run, e.g. c's from the rollout's largest |x̂| + |ŷ| + |θ̂|): equal to the rounding of the
        // files' decimal digits
        for (key, e) in &f.outputs {
            let c = &v.outputs[key];
            let equal = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
            assert!(equal(e.abs_tol, c.abs_tol) && equal(e.rel_tol, c.rel_tol) && e.why == c.why, "{}: {key}: the file's tolerance ({}, {}, {:?}) is not the code's ({}, {}, {:?}); run `mpcc conformance write`", v.name, e.abs_tol, e.rel_tol, e.why, c.abs_tol, c.rel_tol, c.why);
        }
        // the code's outputs must match the files at a thousandth of the published tolerances
        let mut tight = f.clone();
        for e in tight.outputs.values_mut() {
            e.abs_tol *= 1e-3;
            e.rel_tol *= 1e-3;
        }
        let r = check(&tight, &answer_of(v), false);
        assert!(r.pass, "{}: {:?}; run `mpcc conformance write`", v.name, r.outputs.iter().find(|o| !o.pass));
        assert_eq!((&f.equation, &f.description), (&v.equation, &v.description), "{}", v.name);
    }
    let csv = std::fs::read_to_string(golden_dir().join("reference_waypoints.csv")).unwrap();
    let w = mpcc::config::read_waypoints(&csv, "reference_waypoints.csv").unwrap();
    let ours = mpcc::reference::reference_waypoints();
    assert_eq!(w.len(), ours.len());
    assert!(w.iter().zip(&ours).all(|(a, b)| (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12));
    // the vector list of spec/conformance.md names every vector
    let spec = std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("spec/conformance.md")).unwrap();
    for v in code {
        assert!(spec.contains(&format!("| `{}` |", v.name)), "spec/conformance.md does not list {}", v.name);
    }
}

/// `value` with its first number moved by `by` (a boolean flipped).
fn perturb(value: &Value, by: f64) -> (Value, bool) {
    match value {
        Value::Number(n) => (serde_json::json!(n.as_f64().unwrap() + by), true),
        Value::Bool(b) => (Value::Bool(!b), true),
        Value::Array(a) => {
            let mut a = a.clone();
            for x in a.iter_mut() {
                let (y, done) = perturb(x, by);
                if done {
                    *x = y;
                    return (Value::Array(a), true);
                }
            }
            (Value::Array(a), false)
        }
        other => (other.clone(), false),
    }
}

#[test]
fn mpcc_answers_pass_and_any_output_moved_beyond_its_tolerance_fails() {
    for v in fresh() {
        let right = check(v, &answer_of(v), false);
        assert!(right.pass, "{}: {:?}", v.name, right.outputs.iter().find(|o| !o.pass));
        for (name, e) in &v.outputs {
            let first = numbers(&e.value).first().copied().unwrap_or(0.0);
            let allowed = e.abs_tol + e.rel_tol * first.abs();
            let by = (10.0 * allowed).max(1.0e-300).max(if allowed == 0.0 { 1.0 } else { 0.0 });
            let mut answer = answer_of(v);
            let (moved, done) = perturb(&e.value, by);
            assert!(done, "{}.{name} has nothing to perturb", v.name);
            answer["outputs"][name] = moved;
            let r = check(v, &answer, false);
            let o = r.outputs.iter().find(|o| &o.output == name).unwrap();
            assert!(!r.pass && !o.pass, "{}.{name}: a miss of {by:e} passed", v.name);
            // a number's miss is reported at its size (a boolean's as a note)
            if o.note.is_none() {
                assert!((o.worst_miss - by).abs() <= 1e-6 * by + 1e-9 * first.abs(), "{}.{name}: {o:?}", v.name);
            }
        }
        // a missing output and a wrong shape fail with a note
        let mut answer = answer_of(v);
        let (name, _) = v.outputs.iter().next().unwrap();
        answer["outputs"].as_object_mut().unwrap().remove(name);
        let r = check(v, &answer, false);
        assert!(!r.pass && r.outputs.iter().any(|o| o.note.as_deref() == Some("missing in the answer")));
    }
    let v = find(fresh(), "qp14_qc10_qt10_k100");
    let mut answer = answer_of(v);
    answer["outputs"]["u"].as_array_mut().unwrap().pop();
    let r = check(v, &answer, false);
    let u = r.outputs.iter().find(|o| o.output == "u").unwrap();
    assert!(u.note.as_deref().unwrap().contains("expected 50 elements, found 49"), "{u:?}");
}

/// The objective (13) and the constraints (10) of a QP vector, from its inputs and solution,
/// by the definitions of spec/conformance.md.
fn objective_13(v: &TestVector) -> (f64, Vec<Vec<f64>>, Vec<f64>) {
    let i = &v.inputs;
    let (a, b) = (mat(&i["A"]), mat(&i["B"]));
    let (c, jac) = (mat(&i["c"]), i["J"].as_array().unwrap().iter().map(mat).collect::<Vec<_>>());
    let r = mat(&i["R"]);
    let (u, vv) = (mat(&v.outputs["u"].value), numbers(&v.outputs["v"].value));
    let (qc, ql, qt) = (i["q_c"].as_f64().unwrap(), i["q_l"].as_f64().unwrap(), i["q_theta"].as_f64().unwrap());
    let mut xi = numbers(&i["xi0"]);
    let mut theta = i["theta0"].as_f64().unwrap();
    let mut prev = numbers(&i["u_prev"]);
    prev.push(i["v_prev"].as_f64().unwrap());
    let (mut j, mut states, mut thetas) = (0.0, Vec::new(), Vec::new());
    for s in 0..u.len() {
        xi = (0..xi.len())
            .map(|r| (0..xi.len()).map(|c| a[r][c] * xi[c]).sum::<f64>() + b[r][0] * u[s][0] + b[r][1] * u[s][1])
            .collect();
        theta += vv[s];
        let w = [xi[0], xi[1], theta];
        let e: Vec<f64> = (0..2).map(|q| c[s][q] + (0..3).map(|m| jac[s][q][m] * w[m]).sum::<f64>()).collect();
        let w_now = [u[s][0], u[s][1], vv[s]];
        let d: Vec<f64> = (0..3).map(|m| w_now[m] - prev[m]).collect();
        let quad: f64 = (0..3).map(|p| (0..3).map(|q| d[p] * r[p][q] * d[q]).sum::<f64>()).sum();
        j += qc * e[0] * e[0] + ql * e[1] * e[1] - qt * theta + quad;
        prev = w_now.to_vec();
        states.push(xi.clone());
        thetas.push(theta);
    }
    (j, states, thetas)
}

#[test]
fn qp_vectors_meet_the_stated_objective_and_constraints() {
    for v in fresh().iter().filter(|v| v.name.starts_with("qp14_") || v.name.starts_with("qcqp20_")) {
        let (j, states, thetas) = objective_13(v);
        let reported = v.outputs["objective"].value.as_f64().unwrap();
        // J^a summed independently; its terms reach 1e4-1e5 and cancel partly (1e-10 relative)
        assert!((j - reported).abs() <= 1e-9 * reported.abs().max(1.0), "{}: {j} vs {reported}", v.name);
        let (umax, vmax) = (v.inputs["u_max"].as_f64().unwrap(), v.inputs["v_max"].as_f64().unwrap());
        // feasible for (10) to the solver's 1e-9 tolerance
        assert!(numbers(&v.outputs["u"].value).iter().all(|u| u.abs() <= umax + 1e-8), "{}", v.name);
        assert!(numbers(&v.outputs["v"].value).iter().all(|&x| (-1e-8..=vmax + 1e-8).contains(&x)), "{}", v.name);
        assert!(thetas.iter().all(|&t| t <= 1e-8), "{}", v.name);
        if let Some(c) = v.inputs.get("contraction") {
            let s = c["stage"].as_u64().unwrap() as usize - 1;
            let (l, xd, gd) = (mat(&c["L"]), numbers(&c["xi_d"]), numbers(&c["grad_xi_d"]));
            let dt = thetas[s] - c["theta_hat"].as_f64().unwrap();
            let e: Vec<f64> = (0..xd.len()).map(|m| states[s][m] - xd[m] - gd[m] * dt).collect();
            let le: f64 =
                l.iter().map(|row| row.iter().zip(&e).map(|(a, b)| a * b).sum::<f64>().powi(2)).sum::<f64>().sqrt();
            let lhs = le + c["p"].as_f64().unwrap() * thetas[s].abs();
            let rhs = c["rhs"].as_f64().unwrap();
            assert!((lhs - v.outputs["constraint_lhs"].value.as_f64().unwrap()).abs() <= 1e-9 * rhs, "{lhs}");
            assert!((lhs - rhs).abs() <= 1e-8 * rhs, "binding: {lhs} vs {rhs}");
            assert!(v.outputs["qp14_constraint_lhs"].value.as_f64().unwrap() > rhs * (1.0 + 1e-3));
        }
    }
}

#[test]
fn the_equation_vectors_follow_from_their_definitions() {
    // (5)-(6) from the jets: φ from d1, φ' = (d1 × d2)/|d1|²
    let v = find(fresh(), "errors_5_6");
    for (n, case) in v.inputs["cases"].as_array().unwrap().iter().enumerate() {
        let g = |k: &str| numbers(&case[k]);
        let (p, d1, d2) = (g("p"), g("d1"), g("d2"));
        let (x, y) = (case["x"].as_f64().unwrap(), case["y"].as_f64().unwrap());
        let phi = d1[1].atan2(d1[0]);
        let dphi = (d1[0] * d2[1] - d1[1] * d2[0]) / (d1[0] * d1[0] + d1[1] * d1[1]);
        let (s, c) = phi.sin_cos();
        let (dx, dy) = (x - p[0], y - p[1]);
        let ec = s * dx - c * dy;
        let el = -c * dx - s * dy;
        // ∂/∂θ: product rule with dφ/dθ = φ' and d(x_d, y_d)/dθ = d1
        let gc = [s, -c, c * dphi * dx + s * dphi * dy - s * d1[0] + c * d1[1]];
        let gl = [-c, -s, s * dphi * dx - c * dphi * dy + c * d1[0] + s * d1[1]];
        let at = |k: &str| numbers(&v.outputs[k].value);
        assert!((at("ec_hat")[n] - ec).abs() < 1e-12 && (at("el_hat")[n] - el).abs() < 1e-12, "case {n}");
        for m in 0..3 {
            assert!((at("grad_ec_hat")[3 * n + m] - gc[m]).abs() < 1e-12, "case {n}");
            assert!((at("grad_el_hat")[3 * n + m] - gl[m]).abs() < 1e-12, "case {n}");
        }
    }
    // Lemma 1 and Theorem 1 by their formulas
    let t = find(fresh(), "theorem1_paper");
    let i = |k: &str| t.inputs[k].as_f64().unwrap();
    let o = |k: &str| t.outputs[k].value.as_f64().unwrap();
    let (g, n, v_max, s, p) = (i("G"), i("N"), i("v_max"), i("sigma_max_P").sqrt(), i("p"));
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-13 * b.abs().max(1e-300);
    assert!(close(o("lambda1"), s * g * n * v_max / p) && close(o("lambda2"), s * g * n * n * v_max * v_max));
    assert!(close(o("condition1_margin"), 1.0 - i("alpha") - o("lambda1")));
    assert!(close(o("condition2_margin"), i("alpha_tilde") - o("lambda2")));
    assert!(close(o("p_min"), s * g * n * v_max / (1.0 - i("alpha"))));
    assert!(close(o("g_vmax2_limit"), i("alpha_tilde") / (s * n * n)));
    // the Euler model is (33) term by term (errata E1a's reading), from the Table II numbers
    let e = find(fresh(), "model_euler");
    let pl = |k: &str| e.inputs["plant"][k].as_f64().unwrap();
    let (ts, jm, jl, bm, bl, kt, k, cc, tau) =
        (pl("ts"), pl("j_m"), pl("j_l"), pl("b_m"), pl("b_l"), pl("k_t"), pl("k"), pl("c"), pl("tau"));
    let a = mat(&e.outputs["A"].value);
    let b = mat(&e.outputs["B"].value);
    // x axis rows: x = τ φ, so x_{k+1} = x + T_s τ φ̇; ψ_{k+1} = ψ + T_s ψ̇;
    // ψ̇' = ψ̇ + T_s/J_m (K_t i + k(φ − ψ) + c(φ̇ − ψ̇) − b_m ψ̇) with φ = x/τ;
    // φ̇' = φ̇ + T_s/J_l (k(ψ − φ) + c(ψ̇ − φ̇) − b_l φ̇)
    let expect = [
        (0, 0, 1.0),
        (0, 4, ts * tau),
        (2, 2, 1.0),
        (2, 3, ts),
        (3, 0, ts * k / (jm * tau)),
        (3, 2, -ts * k / jm),
        (3, 3, 1.0 - ts * (cc + bm) / jm),
        (3, 4, ts * cc / jm),
        (4, 0, -ts * k / (jl * tau)),
        (4, 2, ts * k / jl),
        (4, 3, ts * cc / jl),
        (4, 4, 1.0 - ts * (cc + bl) / jl),
    ];
    for (r, c, x) in expect {
        assert!((a[r][c] - x).abs() <= 1e-12 * x.abs().max(1.0), "A[{r}][{c}] = {} vs {x}", a[r][c]);
    }
    assert!((b[3][0] - ts * kt / jm).abs() < 1e-12 && b[4][0] == 0.0 && b[0][0] == 0.0);
    // the rollout of a linearisation vector is ξ_{k+i} = A ξ_{k+i−1} + B u_{k+i−1}, θ += v
    let l = find(fresh(), "linearise_qc10_qt10_k100");
    let (a, b) = (mat(&l.inputs["A"]), mat(&l.inputs["B"]));
    let (u, vv) = (mat(&l.inputs["u"]), numbers(&l.inputs["v"]));
    let mut xi = numbers(&l.inputs["xi0"]);
    let mut th = l.inputs["theta0"].as_f64().unwrap();
    let (xy, ths) = (mat(&l.outputs["rollout_xy"].value), numbers(&l.outputs["rollout_theta"].value));
    for s in 0..u.len() {
        xi = (0..8)
            .map(|r| (0..8).map(|c| a[r][c] * xi[c]).sum::<f64>() + b[r][0] * u[s][0] + b[r][1] * u[s][1])
            .collect();
        th += vv[s];
        assert!((xy[s][0] - xi[0]).abs() < 1e-10 && (xy[s][1] - xi[1]).abs() < 1e-10 && (ths[s] - th).abs() < 1e-10);
    }
}

#[test]
fn conformance_check_reports_per_vector_and_fails_on_a_perturbed_answer() {
    let dir = common::temp_dir("conformance-answers");
    let d = dir.to_str().unwrap();
    let (code, out, err) = mpcc(&["conformance", "answers", d]);
    assert_eq!(code, 0, "{out}{err}");
    let (code, out, _) = mpcc(&["conformance", "check", d, "--vectors", "golden/vectors"]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("PASS: 22 answered, 22 passed, 0 failed, 0 not answered"), "{out}");
    // the objective of one QP 1e-5 relative too high: that vector fails, with the miss
    let file = dir.join("qp14_qc1000_qt0.1_k400.json");
    let mut answer: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let j = answer["outputs"]["objective"].as_f64().unwrap();
    answer["outputs"]["objective"] = serde_json::json!(j * (1.0 + 1e-5));
    std::fs::write(&file, answer.to_string()).unwrap();
    std::fs::remove_file(dir.join("model_zoh.json")).unwrap();
    let (code, out, _) = mpcc(&["conformance", "check", d, "--vectors", "golden/vectors"]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("FAIL qp14_qc1000_qt0.1_k400 ((13)-(14))"), "{out}");
    assert!(out.contains("MISS objective: |answer - expected| = "), "{out}");
    assert!(out.contains("not answered (1): model_zoh"), "{out}");
    assert!(out.contains("FAIL: 21 answered, 20 passed, 1 failed, 1 not answered"), "{out}");
    let (code, out, _) = mpcc(&["conformance", "check", d, "--vectors", "golden/vectors", "--json"]);
    assert_eq!(code, 1);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!((v["failed"].as_u64(), v["answered"].as_u64()), (Some(1), Some(21)));
    let bad = v["vectors"].as_array().unwrap().iter().find(|r| r["pass"] == false).unwrap();
    let miss = bad["outputs"].as_array().unwrap().iter().find(|o| o["output"] == "objective").unwrap();
    assert!((miss["worst_miss"].as_f64().unwrap() - j.abs() * 1e-5).abs() < 1e-6 * j.abs() * 1e-5 + 1e-9, "{miss}");
    // an empty folder answers nothing: a failure, not a pass
    let empty = common::temp_dir("conformance-empty");
    let (code, out, _) = mpcc(&["conformance", "check", empty.to_str().unwrap(), "--vectors", "golden/vectors"]);
    assert_eq!(code, 1, "{out}");
    let (code, _, err) = mpcc(&["conformance", "check", "no/such/dir"]);
    assert!(code == 2 && err.contains("no/such/dir"), "{err}");
}

#[test]
fn conformance_check_reports_and_fails_on_files_and_keys_it_does_not_expect() {
    let dir = common::temp_dir("conformance-extra");
    let d = dir.to_str().unwrap();
    let (code, out, err) = mpcc(&["conformance", "answers", d]);
    assert_eq!(code, 0, "{out}{err}");
    // answers written over the vectors would replace them: refused, nothing written
    let vectors = common::temp_dir("conformance-vectors-copy");
    std::fs::copy(golden_dir().join("model_zoh.json"), vectors.join("model_zoh.json")).unwrap();
    let before = std::fs::read_to_string(vectors.join("model_zoh.json")).unwrap();
    let e = mpcc::conformance::write_answers(&vectors, &committed()).unwrap_err().to_string();
    assert!(e.contains("model_zoh.json") && e.contains("is a conformance vector"), "{e}");
    assert_eq!(std::fs::read_to_string(vectors.join("model_zoh.json")).unwrap(), before);
    assert_eq!(std::fs::read_dir(&vectors).unwrap().count(), 1, "nothing else written");
    // answers written again over answers are not refused: only a vector file is protected
    mpcc::conformance::write_answers(&dir, &committed()).unwrap();
    let check =
        |extra: &[&str]| mpcc(&[&["conformance", "check", d, "--vectors", "golden/vectors"][..], extra].concat());
    // a misspelt answer file beside the good ones: before, it was never mentioned and all passed
    std::fs::copy(dir.join("model_zoh.json"), dir.join("model_zho.json")).unwrap();
    let (code, out, _) = check(&[]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("files that answer no vector (1): model_zho.json"), "{out}");
    assert!(out.contains("FAIL: 22 answered, 22 passed, 0 failed, 0 not answered, 1 unrecognised files"), "{out}");
    let (code, out, _) = check(&["--json"]);
    assert_eq!(code, 1);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["unrecognised"], serde_json::json!(["model_zho.json"]));
    let (code, out, _) = check(&["--allow-extra"]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("files that answer no vector (1, allowed)"), "{out}");
    std::fs::remove_file(dir.join("model_zho.json")).unwrap();
    // an extra key, and a misnamed one: both named, the vector fails
    let file = dir.join("model_zoh.json");
    let original = std::fs::read_to_string(&file).unwrap();
    let mut answer: Value = serde_json::from_str(&original).unwrap();
    let outputs = answer["outputs"].as_object_mut().unwrap();
    let (name, value) = outputs.iter().next().map(|(k, v)| (k.clone(), v.clone())).unwrap();
    outputs.insert("comment".to_string(), serde_json::json!(1.0));
    std::fs::write(&file, answer.to_string()).unwrap();
    let (code, out, _) = check(&[]);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("FAIL model_zoh") && out.contains("keys no output of this vector has: outputs.comment"),
        "{out}"
    );
    assert_eq!(check(&["--allow-extra"]).0, 0);
    let outputs = answer["outputs"].as_object_mut().unwrap();
    outputs.remove("comment");
    outputs.remove(&name);
    outputs.insert(format!("{name}_"), value);
    std::fs::write(&file, answer.to_string()).unwrap();
    let (code, out, _) = check(&["--allow-extra"]);
    assert_eq!(code, 1, "a misnamed key still leaves its output missing: {out}");
    assert!(out.contains(&format!("outputs.{name}_")) && out.contains("missing in the answer"), "{out}");
}

#[test]
fn a_string_output_passes_only_when_equal() {
    // no vector of golden/vectors/ has a string output; the format allows one (spec/conformance.md:
    // "booleans and strings must be equal"), e.g. a solver status
    let mut v = find(fresh(), "model_zoh").clone();
    let expected = mpcc::conformance::Expected {
        value: serde_json::json!("solved"),
        abs_tol: 0.0,
        rel_tol: 0.0,
        why: "a status is equal or wrong".into(),
    };
    v.outputs.insert("status".into(), expected);
    let mut answer = answer_of(&v);
    answer["outputs"]["status"] = serde_json::json!("solved");
    let r = check(&v, &answer, false);
    assert!(r.pass, "{r:?}");
    answer["outputs"]["status"] = serde_json::json!("infeasible");
    let r = check(&v, &answer, false);
    let o = r.outputs.iter().find(|o| o.output == "status").unwrap();
    assert!(!r.pass && !o.pass, "{o:?}");
    assert_eq!(o.note.as_deref(), Some("expected \"solved\", found \"infeasible\""));
    assert!(r.outputs.iter().filter(|o| o.output != "status").all(|o| o.pass));
}

#[test]
fn an_answer_moved_within_its_tolerance_passes() {
    // abs_tol + rel_tol·|e| is the whole allowance: each output's first number moved by 0.4 of
    // it still passes (outputs whose allowance is within 1e3 ulps of the number are skipped: the
    // move would be rounding)
    let mut moved_any = 0;
    for v in fresh() {
        for (name, e) in &v.outputs {
            let Some(first) = numbers(&e.value).first().copied() else { continue };
            let allowed = e.abs_tol + e.rel_tol * first.abs();
            if allowed <= 1e3 * f64::EPSILON * first.abs().max(f64::MIN_POSITIVE) {
                continue;
            }
            let mut answer = answer_of(v);
            let (moved, done) = perturb(&e.value, 0.4 * allowed);
            assert!(done);
            answer["outputs"][name] = moved;
            let r = check(v, &answer, false);
            assert!(r.pass, "{}.{name} moved by 0.4 × {allowed:e}: {:?}", v.name, r.outputs);
            moved_any += 1;
        }
    }
    assert!(moved_any >= 20, "{moved_any} outputs moved");
}

#[test]
fn a_failed_output_reports_the_element_furthest_beyond_its_tolerance() {
    // an output [1, 2, 3, 64] with rel_tol 1/8 (allowances 0.125, 0.25, 0.375, 8, all exact in
    // binary, as are the misses below): the report is the element of the largest miss/allowance,
    // not of the largest miss (nor of the largest miss × allowance), and the first of a tie
    let mut v = find(fresh(), "model_zoh").clone();
    let expected = mpcc::conformance::Expected {
        value: serde_json::json!([1.0, 2.0, 3.0, 64.0]),
        abs_tol: 0.0,
        rel_tol: 0.125,
        why: "exact binary fractions".into(),
    };
    v.outputs.insert("four".into(), expected);
    let report = |given: [f64; 4]| {
        let mut answer = answer_of(&v);
        answer["outputs"]["four"] = serde_json::json!(given);
        let r = check(&v, &answer, false);
        let o = r.outputs.iter().find(|o| o.output == "four").unwrap().clone();
        (o.pass, o.at, o.worst_miss, o.allowed)
    };
    // [1] 3× its allowance, [3] 2× its (a larger miss)
    assert_eq!(report([1.0, 2.75, 3.0, 80.0]), (false, "[1]".to_string(), 0.75, 0.25));
    // a tie at 2×: the first
    assert_eq!(report([1.0, 2.5, 3.0, 80.0]), (false, "[1]".to_string(), 0.5, 0.25));
    // all within: the element closest to its allowance, passing
    assert_eq!(report([1.0, 2.125, 3.0, 64.0]), (true, "[1]".to_string(), 0.125, 0.25));
}

#[test]
fn vector_files_are_laid_out_with_each_array_of_numbers_on_one_line() {
    // the layout of spec/conformance.md's files: an array of numbers (or booleans) on one line,
    // an array of up to 8 such arrays (a small matrix) on one line, longer ones a row a line
    let nine: Vec<Vec<f64>> = (0..9).map(|i| vec![f64::from(i)]).collect();
    // (and an array holding such a long one, whose rows go one level deeper)
    let v = serde_json::json!({
        "a": [1.5, 2, true], "m": [[1, 2], [3, 4]], "long": nine, "cube": [nine], "s": "x", "e": {}, "names": ["i_x", "i_y"]
    });
    let rows =
        |pad: &str| -> String { (0..9).map(|i| format!("{pad}[{i}.0]{}\n", if i < 8 { "," } else { "" })).collect() };
    let (long, cube) = (rows("    "), rows("      "));
    let want = format!(
        "{{\n  \"a\": [1.5,2,true],\n  \"cube\": [\n    [\n{cube}    ]\n  ],\n  \"e\": {{}},\n  \"long\": [\n{long}  ],\n  \"m\": [[1,2],[3,4]],\n  \"names\": [\"i_x\",\"i_y\"],\n  \"s\": \"x\"\n}}\n"
    );
    assert_eq!(mpcc::conformance::to_json(&v), want);
    // the committed files are in that layout: each is what to_json writes of its own contents
    for entry in std::fs::read_dir(golden_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("json") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let value: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(mpcc::conformance::to_json(&value), text, "{}", path.display());
    }
}

#[test]
fn vectors_written_to_a_folder_read_back_as_they_were() {
    let dir = common::temp_dir("conformance-write");
    mpcc::conformance::write(&dir, fresh()).unwrap();
    let back = read(&dir).unwrap();
    assert_eq!(back.len(), fresh().len());
    for v in fresh() {
        // bit for bit: to_json writes each number in its shortest round-trip form
        assert_eq!(find(&back, &v.name), v, "{}", v.name);
    }
    let csv = std::fs::read_to_string(dir.join("reference_waypoints.csv")).unwrap();
    let w = mpcc::config::read_waypoints(&csv, "reference_waypoints.csv").unwrap();
    assert_eq!(w, mpcc::reference::reference_waypoints());
}
