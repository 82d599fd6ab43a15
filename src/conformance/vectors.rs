//! The conformance vectors, computed by the library itself (spec/conformance.md lists each with
//! its conventions). `tests/conformance.rs` keeps `golden/vectors/` equal to them.

use super::{Expected, TestVector, SCHEMA_VERSION};
use crate::controller::{ContractionOutcome, Controller};
use crate::error::SetupError;
use crate::model::xy_table::{Discretisation, PlantParams};
use crate::model::{Matrix, Vector};
use crate::path::Path;
use crate::qp::{ClarabelBackend, MpcProblem, QpBackend};
use crate::reference::{reference_path, settings_for, ReproduceOptions, REFERENCE_V_MAX, TABLE_III};
use serde_json::{json, Value};
use std::collections::BTreeMap;

fn mat(m: &Matrix) -> Value {
    json!((0..m.nrows()).map(|r| (0..m.ncols()).map(|c| m[(r, c)]).collect::<Vec<f64>>()).collect::<Vec<_>>())
}

fn vec_of(v: &Vector) -> Value {
    json!(v.iter().copied().collect::<Vec<f64>>())
}

fn out(value: Value, abs_tol: f64, rel_tol: f64, why: &str) -> Expected {
    Expected { value, abs_tol, rel_tol, why: why.to_string() }
}

fn vector(name: &str, equation: &str, description: &str, inputs: Value, outputs: Vec<(&str, Expected)>) -> TestVector {
    TestVector {
        schema: SCHEMA_VERSION,
        name: name.to_string(),
        equation: equation.to_string(),
        description: description.to_string(),
        inputs,
        outputs: outputs.into_iter().map(|(k, e)| (k.to_string(), e)).collect::<BTreeMap<_, _>>(),
    }
}

const ROUNDING: &str = "products and sums of the inputs: rounding only";
const PATH_TOL: &str = "the spline of ref. [9] built as spec/s2-problem.md states it: arc lengths by quadrature and \
                        Newton's method agree between careful implementations to ~1e-9 mm, a shift along the path \
                        that moves a point by as much";
const FLAT_U: &str =
    "the QP is flat in some input directions: two exact formulations solved to gap 1e-10 differ by up \
                      to 1.6e-3 A in the first input (spec/s3a-ltv.md); the objective is the sharp check";
const OBJECTIVE: &str =
    "solved to a relative KKT residual of 1e-9; mpcc's Clarabel and Riccati backends agree to 1e-10";

/// Every vector, in a fixed order. Runs both Table III settings to k = 400 and the binding run
/// to k = 10 with the Clarabel backend (about 5 s in release).
pub fn all() -> Result<Vec<TestVector>, SetupError> {
    let mut v = vec![model(Discretisation::Euler), model(Discretisation::Zoh), path_points(), errors_5_6(), error_3()];
    v.push(assumption4());
    v.push(theorem1_paper());
    for row in 0..2 {
        v.extend(table3_steps(row)?);
    }
    v.push(qcqp_binding()?);
    Ok(v)
}

fn model(method: Discretisation) -> TestVector {
    let plant = PlantParams::table_ii();
    let m = plant.discrete(method);
    let inputs = json!({
        "plant": plant,
        "discretisation": method.to_string(),
        "state_order": ["x", "y", "psi_x", "dpsi_x", "dphi_x", "psi_y", "dpsi_y", "dphi_y"],
        "input_order": ["i_x", "i_y"],
    });
    match method {
        Discretisation::Euler => vector(
            "model_euler",
            "(33), Table II",
            "A and B of (33): forward Euler at T_s term by term, with errata E1a's reading k(ψ − φ) of the load \
             equation (= I + T_s A_c of the continuous model); state and input orders as given",
            inputs,
            vec![("A", out(mat(m.a()), 1e-14, 1e-12, ROUNDING)), ("B", out(mat(m.b()), 1e-14, 1e-12, ROUNDING))],
        ),
        Discretisation::Zoh => vector(
            "model_zoh",
            "(1) from (33)'s continuous model, Table II",
            "the exact zero-order-hold discretisation [A B; 0 I] = exp([Ac Bc; 0 0] T_s) of the continuous \
             model behind (33) (errata E1b); what mpcc's runs use",
            inputs,
            vec![
                (
                    "A",
                    out(
                        mat(m.a()),
                        1e-12,
                        1e-10,
                        "a matrix exponential: Padé scaling-and-squaring and eigen methods agree to ~1e-13 of ‖A‖",
                    ),
                ),
                ("B", out(mat(m.b()), 1e-12, 1e-10, "as A")),
            ],
        ),
    }
}

/// θ at which the path and the errors are evaluated: 41 evenly spaced, and points on each corner.
fn path_thetas(path: &dyn Path) -> Vec<f64> {
    let ts = path.theta_start();
    let mut t: Vec<f64> = (0..=40).map(|j| ts - ts * j as f64 / 40.0).collect();
    t.extend([-136.0, -135.6, -117.5, -113.9, -103.0, -72.5, -72.0, -47.7]);
    t
}

/// The reference contour as an input: its segments and sample spacing, the spline's options, and
/// where its waypoints are (inline in `path_reference` only).
fn reference_inputs() -> Value {
    json!({
        "contour": crate::reference::REFERENCE_CONTOUR,
        "spacing": crate::reference::REFERENCE_SPACING,
        "waypoints_file": "reference_waypoints.csv",
        "spline_options": crate::path::SplineOptions::default(),
    })
}

fn path_points() -> TestVector {
    let path = reference_path();
    let th = path_thetas(&path);
    let pts: Vec<_> = th.iter().map(|&t| path.point(t)).collect();
    let xy = |f: &dyn Fn(&crate::path::PathPoint) -> [f64; 2]| json!(pts.iter().map(f).collect::<Vec<_>>());
    vector(
        "path_reference",
        "(2), ref. [9]",
        "the reference contour: the spline through `waypoints` (the `contour` sampled every `spacing` mm) with \
         `spline_options`; at each `theta`, the position (x_d, y_d), the first and the second derivative with \
         respect to θ, and θs",
        {
            let mut path_in = reference_inputs();
            if let Some(o) = path_in.as_object_mut() {
                o.insert("waypoints".into(), json!(crate::reference::reference_waypoints()));
            }
            json!({ "path": path_in, "theta": th })
        },
        vec![
            ("theta_start", out(json!(path.theta_start()), 1e-8, 0.0, PATH_TOL)),
            ("position", out(xy(&|p| [p.pos.x, p.pos.y]), 1e-8, 0.0, PATH_TOL)),
            ("d1", out(xy(&|p| [p.d1.x, p.d1.y]), 1e-7, 0.0, "as position, through the curvature (≤ 1.15/mm)")),
            (
                "d2",
                out(
                    xy(&|p| [p.d2.x, p.d2.y]),
                    1e-5,
                    0.0,
                    "as position, through the curvature's rate of change at the joints (≤ 100/mm² over the smoothing)",
                ),
            ),
        ],
    )
}

/// (x, y, θ) cases for (5)-(6), (3) and (11)-(12): path points offset across and along the path.
fn cases(path: &dyn Path) -> Vec<(f64, f64, f64)> {
    path_thetas(path)
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            let p = path.point(t);
            let n = nalgebra::Vector2::new(-p.d1.y, p.d1.x);
            let (across, along) = (0.3 * ((i % 5) as f64 - 2.0), 0.2 * ((i % 3) as f64 - 1.0));
            let q = p.pos + n * across + p.d1 * along;
            (q.x, q.y, t)
        })
        .collect()
}

fn errors_5_6() -> TestVector {
    let path = reference_path();
    let cs = cases(&path);
    let mut inputs = Vec::new();
    let (mut ec, mut el, mut gc, mut gl) = (vec![], vec![], vec![], vec![]);
    for &(x, y, t) in &cs {
        let p = path.point(t);
        inputs.push(json!({"x": x, "y": y, "theta": t, "p": [p.pos.x, p.pos.y], "d1": [p.d1.x, p.d1.y], "d2": [p.d2.x, p.d2.y]}));
        let e = crate::contour::contour_errors(&path, x, y, t);
        ec.push(e.ec);
        el.push(e.el);
        gc.push(e.grad_ec);
        gl.push(e.grad_el);
    }
    vector(
        "errors_5_6",
        "(5), (6) and their gradients",
        "at each case (x, y, θ), with the path's position p, first and second derivatives d1, d2 at θ given \
         (tan φ = d1.y/d1.x, φ' = (d1 × d2)/|d1|²): ε̂c of (5), ε̂l of (6) and their gradients with respect to \
         (x, y, θ)",
        json!({ "cases": inputs }),
        vec![
            ("ec_hat", out(json!(ec), 1e-12, 0.0, ROUNDING)),
            ("el_hat", out(json!(el), 1e-12, 0.0, ROUNDING)),
            ("grad_ec_hat", out(json!(gc), 1e-12, 0.0, ROUNDING)),
            ("grad_el_hat", out(json!(gl), 1e-12, 0.0, ROUNDING)),
        ],
    )
}

fn error_3() -> TestVector {
    let path = reference_path();
    let mut pts: Vec<[f64; 2]> = cases(&path).iter().map(|c| [c.0, c.1]).collect();
    // before the start, beyond the end, inside the hairpin (nearer its left leg), far away
    pts.extend([[-1.0, -0.5], [18.0, 40.5], [31.4, 12.0], [45.0, 31.0]]);
    let pr: Vec<_> = pts.iter().map(|p| crate::contour::project(&path, p[0], p[1])).collect();
    vector(
        "error_true_3",
        "(3)",
        "for each point (x, y) and the reference contour (`path`): θ_r, the global minimiser of the distance to the \
         path over [θs, 0] (ties: the smallest θ), the distance, and ε^c of (3) at θ_r",
        json!({ "path": reference_inputs(), "points": pts }),
        vec![
            ("theta_r", out(json!(pr.iter().map(|p| p.theta_r).collect::<Vec<_>>()), 1e-6, 0.0, "an argmin: the distance is flat in θ at its minimum, so careful implementations agree to ~1e-7 mm in θ_r and far better in the distance")),
            ("distance", out(json!(pr.iter().map(|p| p.distance).collect::<Vec<_>>()), 1e-8, 0.0, PATH_TOL)),
            ("ec_true", out(json!(pr.iter().map(|p| p.ec).collect::<Vec<_>>()), 1e-8, 0.0, PATH_TOL)),
        ],
    )
}

fn assumption4() -> TestVector {
    let plant = PlantParams::table_ii();
    let model = plant.model(Discretisation::Zoh);
    let g = crate::stability::g_assumption4(&model, &reference_path());
    vector(
        "assumption4_g",
        "Assumption 4",
        "G = ½ sup over θ of ‖∇²ξ_d(θ)‖ for ξ_d = M (x_d, y_d) (Assumption 1's equilibrium map M, 8×2) on the \
         reference contour; mpcc's is a certified upper bound (spec/s3b-stability.md)",
        json!({ "path": reference_inputs(), "equilibrium_map": mat(plant.equilibrium_map().map()) }),
        vec![("G", out(json!(g), 0.0, 1e-7, "mpcc's certified bound is within 1e-9 relative of the maximum (tests/spec_stability.rs); a sampled maximum at 10⁶ points is within 1e-8"))],
    )
}

fn theorem1_paper() -> TestVector {
    let c = crate::contraction::ContractionSettings::paper();
    let g = crate::stability::g_assumption4(&PlantParams::table_ii().model(Discretisation::Zoh), &reference_path());
    let t = crate::stability::theorem1(g, 50, REFERENCE_V_MAX, &c);
    let (gv, gv2) = crate::stability::implied_path_limits(50, &c);
    let f = |v: f64| out(json!(v), 1e-15, 1e-13, ROUNDING);
    let b = |v: bool| out(json!(v), 0.0, 0.0, "a verdict");
    vector(
        "theorem1_paper",
        "Lemma 1 (22), (25); Theorem 1; Remark 3; (32)",
        "for the given G, N, v_max, σmax(P), p, α, α̃ (§IV's, on the reference contour): λ1, λ2 of Lemma 1, the \
         margins of Theorem 1's conditions (1 − α − λ1 and α̃ − λ2, errata E4) and their verdicts, Remark 3's \
         1 − λ1, the largest α and smallest α̃ admitted, the smallest p for this α from (32), and the bounds on \
         G v_max and G v_max² that α, α̃ imply",
        json!({ "G": g, "N": 50, "v_max": REFERENCE_V_MAX, "sigma_max_P": c.sigma_max(), "p": c.p, "alpha": c.alpha, "alpha_tilde": c.alpha_tilde }),
        vec![
            ("lambda1", f(t.lemma1.lambda1)),
            ("lambda2", f(t.lemma1.lambda2)),
            ("condition1_margin", f(t.condition1.margin)),
            ("condition2_margin", f(t.condition2.margin)),
            ("remark3_margin", f(t.remark3.margin)),
            ("alpha_max", f(t.alpha_max)),
            ("alpha_tilde_min", f(t.alpha_tilde_min)),
            ("p_min", f(t.p_min_for_alpha)),
            ("g_vmax_limit", f(gv)),
            ("g_vmax2_limit", f(gv2)),
            ("condition1", b(t.condition1.pass)),
            ("condition2", b(t.condition2.pass)),
            ("stable", b(t.stable)),
        ],
    )
}

fn setting_name(row: usize) -> &'static str {
    ["qc10_qt10", "qc1000_qt0.1"][row]
}

/// The data of (14) in the schema of spec/conformance.md.
fn problem_inputs(p: &MpcProblem) -> Value {
    let mut v = json!({
        "A": mat(p.model.a()),
        "B": mat(p.model.b()),
        "position_rows": p.model.position(),
        "xi0": vec_of(&p.xi0),
        "theta0": p.theta0,
        "u_prev": vec_of(&p.u_prev),
        "v_prev": p.v_prev,
        "c": p.stages.iter().map(|s| [s.c[0], s.c[1]]).collect::<Vec<_>>(),
        "J": p.stages.iter().map(|s| [[s.j[(0, 0)], s.j[(0, 1)], s.j[(0, 2)]], [s.j[(1, 0)], s.j[(1, 1)], s.j[(1, 2)]]]).collect::<Vec<_>>(),
        "q_c": p.weights.q_c,
        "q_l": p.weights.q_l,
        "q_theta": p.weights.q_theta,
        "R": p.weights.r,
        "v_max": p.limits.v_max,
        "theta_s": p.limits.theta_s,
    });
    // §IV's symmetric 𝒰 as the one number the schema names; bounds per input otherwise
    let (lo, hi) = (&p.limits.u_lower, &p.limits.u_upper);
    let symmetric = hi.iter().zip(lo.iter()).all(|(h, l)| *h == hi[0] && *l == -hi[0]);
    if let Some(obj) = v.as_object_mut() {
        if symmetric && !hi.is_empty() {
            obj.insert("u_max".into(), json!(hi[0]));
        } else {
            obj.insert("u_lower".into(), json!(vec_of(lo)));
            obj.insert("u_upper".into(), json!(vec_of(hi)));
        }
    }
    if let (Some(soc), Some(obj)) = (&p.contraction, v.as_object_mut()) {
        obj.insert(
            "contraction".into(),
            json!({ "stage": soc.stage, "L": mat(&soc.chol_upper), "xi_d": vec_of(&soc.xi_d), "grad_xi_d": vec_of(&soc.grad_xi_d), "theta_hat": soc.theta_hat, "p": soc.p, "rhs": soc.rhs }),
        );
    }
    v
}

fn solution_outputs(sol: &crate::qp::QpSolution) -> Vec<(&'static str, Expected)> {
    vec![
        ("u", out(json!(sol.plan.u.iter().map(|u| [u[0], u[1]]).collect::<Vec<_>>()), 5e-3, 0.0, FLAT_U)),
        ("v", out(json!(sol.plan.v), 1e-5, 0.0, "as u, in mm per sample (the golden tolerance of v)")),
        ("objective", out(json!(sol.objective), 1e-9, 1e-7, OBJECTIVE)),
    ]
}

/// Procedure 1 at k = 0, and the linearisation (11)-(12) and the QP (14) at k = 0, 100, 400.
fn table3_steps(row: usize) -> Result<Vec<TestVector>, SetupError> {
    let opts = ReproduceOptions::default();
    let settings = settings_for(&TABLE_III[row], &opts);
    let path = reference_path();
    let sim = crate::simulation::SimulationSettings::nominal(Discretisation::Zoh);
    let (xi0, theta0) = crate::simulation::rest_at_start(&path, &sim.controller_model());
    let mut cl = crate::simulation::closed_loop(&path, &sim, &settings, xi0.clone(), theta0)?;
    let name = setting_name(row);
    let it = &cl.procedure1().iterations;
    let plan = cl.controller().warm_start().clone();
    let procedure = vector(
        &format!("procedure1_{name}"),
        "Procedure 1",
        "Procedure 1 from the zero plan at (xi0, theta0) with the controller `settings` (weights, N, limits, \
         eps_u, eps_v) on the reference contour and `model_zoh`: per iteration j the step ‖u*ʲ − û*ʲ‖, \
         ‖v*ʲ − v̂*ʲ‖ (Euclidean over the horizon), J^a of (13) and J of (7) at the solution; the count; the \
         final plan",
        {
            let m = sim.controller_model();
            json!({
                "A": mat(m.dynamics().a()), "B": mat(m.dynamics().b()), "position_rows": m.dynamics().position(),
                "xi0": vec_of(&xi0), "theta0": theta0, "u_prev": [0.0, 0.0], "v_prev": 0.0, "settings": settings,
                "path": "the reference contour of path_reference",
            })
        },
        vec![
            ("iterations", out(json!(it.len()), 0.0, 0.0, "a count")),
            ("du", out(json!(it.iter().map(|i| i.du).collect::<Vec<_>>()), 5e-3, 0.0, FLAT_U)),
            ("dv", out(json!(it.iter().map(|i| i.dv).collect::<Vec<_>>()), 1e-5, 0.0, "as du")),
            ("cost_ltv", out(json!(it.iter().map(|i| i.cost_ltv).collect::<Vec<_>>()), 1e-9, 1e-7, OBJECTIVE)),
            ("cost_true", out(json!(it.iter().map(|i| i.cost_true).collect::<Vec<_>>()), 1e-9, 1e-7, OBJECTIVE)),
            ("u", out(json!(plan.u.iter().map(|u| [u[0], u[1]]).collect::<Vec<_>>()), 5e-3, 0.0, FLAT_U)),
            ("v", out(json!(plan.v), 1e-5, 0.0, "as u")),
        ],
    );
    let mut out_vectors = vec![procedure];
    let mut clarabel = ClarabelBackend::new(settings.solver);
    for k in [0usize, 100, 400] {
        while cl.k() < k {
            cl.advance();
        }
        let (xi, theta) = {
            let (x, t) = cl.state();
            (x.clone(), t)
        };
        let c = cl.controller();
        let plan = c.warm_start().clone();
        let problem = c.problem(&xi, theta, &plan)?;
        let (xs, ts) = crate::ltv::rollout(&problem.model, &xi, theta, &plan);
        let [ix, iy] = problem.model.position();
        // c's tolerance follows from J's: |δc| = |δJ ŵ| ≤ 1e-7 ‖ŵ‖₁ at the stage's ŵ = (x̂, ŷ, θ̂)
        let w_max = xs.iter().zip(&ts).map(|(x, t)| x[ix].abs() + x[iy].abs() + t.abs()).fold(0.0, f64::max);
        let c_tol = 1e-7 * w_max + 1e-8;
        out_vectors.push(vector(
            &format!("linearise_{name}_k{k}"),
            "(11)-(12) about the rollout (§III-A-1)",
            "at step k of the Table III run: the rollout ξ̂*, θ̂* of the warm-start plan (u, v) from (xi0, theta0) \
             through `model_zoh` and (4), and the linearised errors (11)-(12) at each stage i = 1..N as \
             [ε̂ᵃᶜ, ε̂ᵃˡ] = c_i + J_i (x_i, y_i, θ_i) about (x̂_i, ŷ_i, θ̂_i) (errata E2), on the reference contour",
            json!({
                "A": mat(problem.model.a()), "B": mat(problem.model.b()), "position_rows": problem.model.position(),
                "xi0": vec_of(&xi), "theta0": theta, "u": plan.u.iter().map(|u| [u[0], u[1]]).collect::<Vec<_>>(), "v": plan.v,
                "path": "the reference contour of path_reference",
            }),
            vec![
                ("rollout_xy", out(json!(xs.iter().map(|x| [x[ix], x[iy]]).collect::<Vec<_>>()), 1e-10, 1e-12, ROUNDING)),
                ("rollout_theta", out(json!(ts), 1e-10, 0.0, ROUNDING)),
                ("c", out(json!(problem.stages.iter().map(|s| [s.c[0], s.c[1]]).collect::<Vec<_>>()), c_tol, 0.0, "c = ε̂(ŵ) − J ŵ: J within its 1e-7 moves c by up to 1e-7 ‖ŵ‖₁, the largest |x̂| + |ŷ| + |θ̂| over the stages, plus 1e-8 mm for ε̂ itself")),
                ("J", out(json!(problem.stages.iter().map(|s| [[s.j[(0, 0)], s.j[(0, 1)], s.j[(0, 2)]], [s.j[(1, 0)], s.j[(1, 1)], s.j[(1, 2)]]]).collect::<Vec<_>>()), 1e-7, 0.0, "as the path's d1")),
            ],
        ));
        let sol = clarabel.solve(&problem);
        out_vectors.push(vector(
            &format!("qp14_{name}_k{k}"),
            "(13)-(14)",
            "the QP (14) at step k of the Table III run, with the stage data (11)-(12) given: minimise J^a of (13) \
             over u_{k..k+N−1}, v_{k..k+N−1} subject to (10); u is N×2, v N; the objective is J^a at the optimum \
             with its constants (spec/conformance.md)",
            problem_inputs(&problem),
            solution_outputs(&sol),
        ));
    }
    Ok(out_vectors)
}

/// One step of `configs/contraction_binding.toml` where the QP (14) violates (20) and the QCQP binds.
fn qcqp_binding() -> Result<TestVector, SetupError> {
    let mut settings = settings_for(&TABLE_III[0], &ReproduceOptions::default());
    let p_diag = vec![9.0; 8];
    settings.contraction = Some(crate::contraction::ContractionSettings {
        p_diag: Some(p_diag),
        p_matrix: None,
        p: 100.0,
        alpha: 0.5,
        alpha_tilde: 450.0,
    });
    let path = reference_path();
    let sim = crate::simulation::SimulationSettings::nominal(Discretisation::Zoh);
    let (xi0, theta0) = crate::simulation::rest_at_start(&path, &sim.controller_model());
    let mut cl = crate::simulation::closed_loop(&path, &sim, &settings, xi0, theta0)?;
    let k = 10;
    while cl.k() < k {
        cl.advance();
    }
    let (xi, theta) = {
        let (x, t) = cl.state();
        (x.clone(), t)
    };
    let c: &Controller = cl.controller();
    let mut problem = c.problem(&xi, theta, &c.warm_start().clone())?;
    let Some(soc) = c.contraction_constraint(&xi, theta) else {
        unreachable!("the settings above configure the contraction constraint")
    };
    let mut clarabel = ClarabelBackend::new(settings.solver);
    let qp = clarabel.solve(&problem);
    let qp_lhs = soc.lhs(&qp.xi[soc.stage - 1], qp.theta[soc.stage - 1]);
    problem.contraction = Some(soc.clone());
    let sol = clarabel.solve(&problem);
    let lhs = soc.lhs(&sol.xi[soc.stage - 1], sol.theta[soc.stage - 1]);
    let step = cl.advance().and_then(|s| s.output.map(|o| o.contraction));
    debug_assert_eq!(step, Some(ContractionOutcome::QcqpSolved));
    let mut outputs = solution_outputs(&sol);
    outputs.push((
        "constraint_lhs",
        out(
            json!(lhs),
            0.0,
            1e-8,
            "active at the optimum: the left-hand side equals rhs to the solver's 1e-9 relative accuracy",
        ),
    ));
    outputs.push((
        "qp14_constraint_lhs",
        out(json!(qp_lhs), 0.0, 1e-6, "the QP (14) without (20) violates it: its left-hand side exceeds rhs"),
    ));
    Ok(vector(
        &format!("qcqp20_binding_k{k}"),
        "(20)-(21)",
        "step k = 10 of configs/contraction_binding.toml (Table III's first row with P = 9 I, p = 100, α = 0.5, \
         α̃ = 450): the QP (14) with the linearised contraction constraint (20)-(21) at stage `contraction.stage`: \
         ‖L (ξ − ξ_d − ∇ξ_d (θ − θ̂))‖ + p |θ| ≤ rhs with P = LᵀL. Outputs: the QCQP's solution, the constraint's \
         left-hand side there (= rhs: it binds) and at the solution of (14) alone (> rhs)",
        problem_inputs(&problem),
        outputs,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn input_bounds_are_one_u_max_only_when_each_input_is_within_the_same_plus_minus_u() {
        let settings = settings_for(&TABLE_III[0], &ReproduceOptions::default());
        let (path, sim) = (reference_path(), crate::simulation::SimulationSettings::nominal(Discretisation::Zoh));
        let (xi0, theta0) = crate::simulation::rest_at_start(&path, &sim.controller_model());
        let cl = crate::simulation::closed_loop(&path, &sim, &settings, xi0.clone(), theta0).unwrap();
        let mut p = cl.controller().problem(&xi0, theta0, &cl.controller().warm_start().clone()).unwrap();
        let bounds = |p: &MpcProblem| {
            let v = problem_inputs(p);
            ["u_max", "u_lower", "u_upper"].map(|k| v.get(k).cloned())
        };
        // §IV's |u| ≤ 1 A on both axes: the one number of the schema
        assert_eq!(bounds(&p), [Some(json!(1.0)), None, None]);
        // y's lower bound at −0.5 A (x's pair and y's upper still ±1): a bound per input
        p.limits.u_lower[1] = -0.5;
        assert_eq!(bounds(&p), [None, Some(json!([-1.0, -0.5])), Some(json!([1.0, 1.0]))]);
        // symmetric on each axis, but ±0.5 A on y
        p.limits.u_upper[1] = 0.5;
        assert_eq!(bounds(&p), [None, Some(json!([-1.0, -0.5])), Some(json!([1.0, 0.5]))]);
    }
}
