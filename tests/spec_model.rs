//! Any linear plant (1): a second model that is not (33) runs through the controller, both QP
//! backends, the contraction constraint and the audit (spec/s2-problem.md, (1)).
//!
//! The plant: per axis, position x (mm), velocity ẋ (mm/s) and the motor current i (A) behind a
//! current amplifier of time constant τ_e, with the current command as the input, and a weak
//! cross-coupling of the axes (a gantry's yaw), so that the Riccati backend takes its dense path:
//!
//! ```text
//! ẋ = v,   v̇ = a i − b v + c a i_other,   i̇ = (u − i)/τ_e
//! ```

use mpcc::model::{LinearEquilibrium, LinearModel, Matrix, Model, Vector};
use mpcc::path::{Path, QuinticSpline, SplineOptions};
use mpcc::qp::{kkt::kkt_residuals, ClarabelBackend, MpcProblem, QpBackend, RiccatiBackend};
use mpcc::simulation::{ClosedLoop, Plant, RunOptions, RunStatus};
use mpcc::{BackendKind, ContractionOutcome, ContractionSettings, Controller, ControllerSettings};

/// Acceleration per ampere (mm/s²/A), viscous damping (1/s), amplifier time constant (s),
/// cross-coupling, sample period (s).
const A: f64 = 8000.0;
const B: f64 = 2.0;
const TAU_E: f64 = 4e-3;
const COUPLING: f64 = 0.05;
const TS: f64 = 1e-3;

/// The continuous model with ξ = [x, y, ẋ, ẏ, i_x, i_y], discretised by zero-order hold
/// (`exp([Ac Bc; 0 0] Ts)`).
fn three_state_model() -> LinearModel {
    let mut ac = Matrix::zeros(6, 6);
    let mut bc = Matrix::zeros(6, 2);
    for axis in 0..2 {
        let (p, v, i, other) = (axis, 2 + axis, 4 + axis, 4 + (1 - axis));
        ac[(p, v)] = 1.0;
        ac[(v, v)] = -B;
        ac[(v, i)] = A;
        ac[(v, other)] = COUPLING * A;
        ac[(i, i)] = -1.0 / TAU_E;
        bc[(i, axis)] = 1.0 / TAU_E;
    }
    let mut m = Matrix::zeros(8, 8);
    m.view_mut((0, 0), (6, 6)).copy_from(&(ac * TS));
    m.view_mut((0, 6), (6, 2)).copy_from(&(bc * TS));
    let e = m.exp();
    LinearModel::new(e.view((0, 0), (6, 6)).into_owned(), e.view((0, 6), (6, 2)).into_owned(), [0, 1], 1e-3).unwrap()
}

fn model() -> Model {
    let d = three_state_model();
    // at rest on the path: x_d, y_d and zero speeds and currents, an equilibrium with u = 0
    let eq = LinearEquilibrium::at_rest(&d);
    Model::new(d, eq).unwrap()
}

fn path() -> QuinticSpline {
    QuinticSpline::through(&[[0.0, 0.0], [15.0, 0.0], [25.0, 8.0], [25.0, 20.0]], SplineOptions::default()).unwrap()
}

/// The closed loop of `model` under `s` on `path`, with the nominal plant, from rest at the
/// path's start.
fn from_rest<'a>(path: &'a QuinticSpline, model: &Model, s: &ControllerSettings) -> ClosedLoop<'a> {
    let ctrl = Controller::new(path, model.clone(), s.clone()).unwrap();
    let start = model.at_rest(path, path.theta_start());
    ClosedLoop::new(ctrl, Plant::nominal(model), RunOptions::default(), start, path.theta_start()).unwrap()
}

/// The controller's problem at the closed loop's current state, from its warm start.
fn problem_now(run: &ClosedLoop) -> MpcProblem {
    let ((xi, th), c) = (run.state(), run.controller());
    c.problem(xi, th, c.warm_start()).unwrap()
}

fn settings(backend: BackendKind) -> ControllerSettings {
    let mut s = ControllerSettings::paper(100.0, 1.0, 0.2);
    s.horizon = 40;
    s.backend = backend;
    s
}

#[test]
fn the_second_model_is_what_it_says() {
    let m = three_state_model();
    assert_eq!((m.nx(), m.nu()), (6, 2));
    // stable (the amplifier pole e^{−Ts/τ_e} and the damping), with integrators for x, y at 1
    let rho = m.spectral_radius();
    assert!((rho - 1.0).abs() < 1e-12, "{rho}");
    // a constant command of 1 A drives ẋ towards a/b (mm/s); one step from rest moves the current
    let x1 = m.step(&Vector::zeros(6), &Vector::from_vec(vec![1.0, 0.0])).unwrap();
    assert!((x1[4] - (1.0 - (-TS / TAU_E).exp())).abs() < 1e-12, "{}", x1[4]);
    // the coupling: an x command accelerates y
    let x2 = m.step(&x1, &Vector::from_vec(vec![1.0, 0.0])).unwrap();
    assert!(x2[3] > 0.0 && x2[3] < x2[2] * 0.1);
    assert!(model().equilibrium_residual(&path()) < 1e-12);
}

#[test]
fn riccati_takes_its_dense_path_and_agrees_with_clarabel_on_every_step() {
    let path = path();
    let model = model();
    let s = settings(BackendKind::Riccati);
    let mut run = from_rest(&path, &model, &s);
    let mut clarabel = ClarabelBackend::new(s.solver);
    let mut riccati = RiccatiBackend::new(s.solver).with_full_duals();
    let (mut worst_du, mut worst_kkt, mut steps) = (0.0f64, 0.0f64, 0);
    while run.has_next_step() {
        let prob = problem_now(&run);
        assert_eq!(RiccatiBackend::structure_for(&prob), "dense");
        let r = riccati.solve(&prob);
        let c = clarabel.solve(&prob);
        assert!(r.status.is_usable() && c.status.is_usable(), "k {}: {} / {}", run.k(), r.status, c.status);
        worst_du = worst_du.max((&r.plan.u[0] - &c.plan.u[0]).norm());
        worst_kkt = worst_kkt.max(kkt_residuals(&prob.to_sparse(), &r.x, &r.z).max());
        run.advance();
        steps += 1;
    }
    let result = run.finish();
    eprintln!("second model: {steps} steps, |u0 riccati − clarabel| ≤ {worst_du:.1e} A, KKT ≤ {worst_kkt:.1e}");
    assert_eq!(result.status, RunStatus::Completed);
    // issue 13's 1e-6 A for the general path; KKT of the staged QP from its data, 1e-9 as for (33)
    assert!(worst_du <= 1e-6, "{worst_du:e}");
    assert!(worst_kkt <= 1e-9, "{worst_kkt:e}");
    assert!(steps > 100);
    // it follows the path: ε^c within a few micrometres at these weights
    assert!(result.summary.max_contour_error < 0.05, "{:?}", result.summary);
}

#[test]
fn the_contraction_constraint_and_the_audit_work_for_the_second_model() {
    let path = path();
    let model = model();
    let mut s = settings(BackendKind::Riccati);
    // P over its six states, large enough on the speeds that (20) binds when accelerating
    let c = ContractionSettings {
        p_diag: Some(vec![1.0, 1.0, 0.05, 0.05, 1.0, 1.0]),
        p_matrix: None,
        p: 10.0,
        alpha: 0.5,
        alpha_tilde: 30.0,
    };
    s.contraction = Some(c.clone());
    let report = mpcc::audit(&model, &path, s.horizon, s.v_max, &c).unwrap();
    assert!(report.assumption1.pass && report.assumption4.pass, "{report:?}");
    // G from the path alone (η_d = 0): ½ max |∇²p|, the spline's bound with M = [I; 0]
    assert!((report.assumption4.g - 0.5 * path.second_derivative_bound(&nalgebra::Matrix2::identity())).abs() < 1e-12);
    let result = from_rest(&path, &model, &s).run();
    let sum = &result.summary;
    eprintln!("second model with (20): {:?}, {}", result.status, sum.qcqp_counts());
    assert_eq!(result.status, RunStatus::Completed);
    assert!(sum.qcqp_solves > 0 && sum.qcqp_failures == 0, "{}", sum.qcqp_counts());
    assert!(result.log.iter().any(|r| r.contraction == ContractionOutcome::QcqpSolved));
    // a P of the XY table's size is refused, naming the field
    let mut wrong = s.clone();
    wrong.contraction = Some(ContractionSettings::paper());
    let e = Controller::new(&path, model.clone(), wrong).err().unwrap().to_string();
    assert!(e.contains("contraction.p_diag") && e.contains("6 entries"), "{e}");
    // and R must be (n_u + 1)²
    let mut wrong = s;
    wrong.weights.r = vec![vec![1.0; 2]; 2];
    let e = Controller::new(&path, model, wrong).err().unwrap().to_string();
    assert!(e.contains("weights.r") && e.contains("3 rows of 3"), "{e}");
}

/// ξ_d = M p_d of (15) with η_d linear in the path position: speeds and currents that grow with x_d
/// and y_d (an equilibrium only where they vanish).
fn moving_map() -> Matrix {
    Matrix::from_row_slice(6, 2, &[1.0, 0.0, 0.0, 1.0, 0.3, -0.2, 0.1, 0.5, 2.0, 0.0, 0.0, -1.0])
}

#[test]
fn a_linear_equilibrium_maps_the_path_point_and_its_derivatives_by_m() {
    let d = three_state_model();
    let eq = LinearEquilibrium::new(&d, moving_map()).unwrap();
    assert_eq!(eq.map(), &moving_map());
    let path = path();
    let p = path.point(17.0);
    // order 0, 1, 2: M (x_d, y_d), M ∇(x_d, y_d), M ∇²(x_d, y_d), by nalgebra's product
    for (order, v) in [(0, p.pos), (1, p.d1), (2, p.d2)] {
        let mut out = Vector::zeros(6);
        mpcc::model::Equilibrium::eval(&eq, &p, order, &mut out);
        let want = moving_map() * Vector::from_column_slice(v.as_slice());
        // two products of two terms per row: a few ulps at most
        assert!((&out - &want).norm() <= 1e-15 * want.norm(), "order {order}: {out} vs {want}");
    }
}

/// An equilibrium that states no bound on ∇²ξ_d.
#[derive(Debug)]
struct Unbounded;

impl mpcc::model::Equilibrium for Unbounded {
    fn nx(&self) -> usize {
        6
    }
    fn eval(&self, p: &mpcc::path::PathPoint, _order: usize, out: &mut Vector) {
        out.fill(0.0);
        (out[0], out[1]) = (p.pos.x, p.pos.y);
    }
}

#[test]
fn an_equilibrium_without_a_stated_bound_on_its_second_derivative_has_none() {
    // G of Assumption 4 then cannot be certified: infinite, so Theorem 1 fails rather than passes
    assert_eq!(mpcc::model::Equilibrium::second_derivative_bound(&Unbounded, &path()), f64::INFINITY);
}

#[test]
fn the_equilibrium_residual_is_that_of_assumption_1_at_theta_0() {
    // θ ∈ [θs, 0]: θ = 0 is the path's end, here (25, 8), where ξ_d(0) = M p_d(0) is not zero
    let path = QuinticSpline::through(&[[5.0, 3.0], [15.0, 0.0], [25.0, 8.0]], SplineOptions::default()).unwrap();
    let d = three_state_model();
    let m = Model::new(d.clone(), LinearEquilibrium::new(&d, moving_map()).unwrap()).unwrap();
    let xd = moving_map() * Vector::from_vec(vec![25.0, 8.0]);
    // ‖A ξ_d − ξ_d‖ with u = 0, from the discretised A
    let want = (d.a() * &xd - &xd).norm();
    assert!(want > 1.0, "{want}");
    let got = m.equilibrium_residual(&path);
    // the same sums in another order: rounding of ~1e-15 relative
    assert!((got - want).abs() <= 1e-12 * want, "{got} vs {want}");
    // at rest on the same path: the positions are integrators, so the residual is zero
    assert!(model().equilibrium_residual(&path) <= 1e-12);
}

#[test]
fn a_step_of_1_is_a_gemv_to_the_bit_on_every_state_dimension() {
    // `LinearModel::step_into` has its own loop for 8 states (the XY table's, on every stage of
    // every step's rollout): it must give nalgebra's `gemv` to the bit, as the other sizes do by
    // using it. Entries over twelve orders of magnitude and both signs, so that any change in the
    // order or the rounding of the sums (a fused multiply-add, say) shows.
    let entry = |k: usize| {
        let m = ((k * 7919) % 997) as f64 / 997.0 - 0.5;
        m * 10f64.powi((k % 13) as i32 - 6)
    };
    for (nx, nu) in [(8, 2), (8, 3), (3, 2), (12, 2)] {
        let a = Matrix::from_fn(nx, nx, |r, c| entry(r * nx + c));
        let b = Matrix::from_fn(nx, nu, |r, c| entry(1000 + r * nu + c));
        let model = LinearModel::new(a.clone(), b.clone(), [0, 1], 1e-3).unwrap();
        for t in 0..50 {
            let xi = Vector::from_fn(nx, |r, _| entry(2000 + 31 * t + r));
            let u = Vector::from_fn(nu, |r, _| entry(3000 + 17 * t + r));
            let mut reference = Vector::zeros(nx);
            reference.gemv(1.0, &a, &xi, 0.0);
            reference.gemv(1.0, &b, &u, 1.0);
            let got = model.step(&xi, &u).unwrap();
            for r in 0..nx {
                assert_eq!(got[r].to_bits(), reference[r].to_bits(), "n = {nx}, n_u = {nu}, t = {t}, row {r}");
            }
        }
    }
}

/// `three_state_model` without its coupling and without axis y's amplifier: ξ = [x, y, ẋ, ẏ, i_x],
/// u_y a current straight into ẏ. Its axes split into blocks of unequal sizes (x, ẋ, i_x, u_x and
/// y, ẏ, u_y), for which no fixed-size kernel is built.
fn unequal_axes_model() -> LinearModel {
    let mut m = Matrix::zeros(7, 7);
    let (x, y, dx, dy, ix, ux, uy) = (0, 1, 2, 3, 4, 5, 6);
    m[(x, dx)] = 1.0;
    m[(y, dy)] = 1.0;
    m[(dx, dx)] = -B;
    m[(dx, ix)] = A;
    m[(ix, ix)] = -1.0 / TAU_E;
    m[(ix, ux)] = 1.0 / TAU_E;
    m[(dy, dy)] = -B;
    m[(dy, uy)] = A;
    // exp of a block-diagonal matrix is block diagonal with exact zeros: the split is found
    let e = (m * TS).exp();
    LinearModel::new(e.view((0, 0), (5, 5)).into_owned(), e.view((0, 5), (5, 2)).into_owned(), [0, 1], TS).unwrap()
}

#[test]
fn a_plant_whose_axes_split_into_unequal_blocks_is_solved_in_the_block_order_as_over_the_whole_stage() {
    // The block order's factorisation and solve at run-time sizes (blocks of 4 and 3), on every
    // step of a closed loop: against the whole stage's recursion and against Clarabel.
    let path = path();
    let d = unequal_axes_model();
    let model = Model::new(d.clone(), LinearEquilibrium::at_rest(&d)).unwrap();
    let s = settings(BackendKind::Riccati);
    let mut run = from_rest(&path, &model, &s);
    let mut clarabel = ClarabelBackend::new(s.solver);
    let mut split = RiccatiBackend::new(s.solver);
    let mut whole = RiccatiBackend::new(s.solver).without_axis_split();
    let (mut worst_whole, mut worst_clarabel, mut rounded_otherwise, mut steps) = (0.0f64, 0.0f64, 0, 0);
    while run.has_next_step() {
        let prob = problem_now(&run);
        assert_eq!(RiccatiBackend::structure_for(&prob), "dense");
        let (a, b, c) = (split.solve(&prob), whole.solve(&prob), clarabel.solve(&prob));
        assert!(a.status.is_usable() && b.status.is_usable() && c.status.is_usable(), "k {}", run.k());
        // solved by the backend itself, not by its fallback to Clarabel
        assert_eq!((a.solver, b.solver), (RiccatiBackend::NAME, RiccatiBackend::NAME), "k {}", run.k());
        worst_whole = worst_whole.max((&a.plan.u[0] - &b.plan.u[0]).norm());
        worst_clarabel = worst_clarabel.max((&a.plan.u[0] - &c.plan.u[0]).norm());
        rounded_otherwise += usize::from(a.x.iter().zip(&b.x).any(|(p, q)| p.to_bits() != q.to_bits()));
        run.advance();
        steps += 1;
    }
    eprintln!(
        "unequal axes: {steps} steps, split vs whole ≤ {worst_whole:.1e} A, vs Clarabel ≤ {worst_clarabel:.1e} A, \
         rounded otherwise on {rounded_otherwise}"
    );
    assert_eq!(run.finish().status, RunStatus::Completed);
    assert!(steps > 100);
    // measured 5.0e-12 and 4.3e-9 A; 1e-6 A, the bound both structures keep against Clarabel (above)
    assert!(worst_whole <= 1e-6, "{worst_whole:e}");
    assert!(worst_clarabel <= 1e-6, "{worst_clarabel:e}");
    // the split ran: its fused sums round otherwise than the whole stage's unfused ones (measured:
    // on every step)
    assert!(rounded_otherwise > 0);
}
