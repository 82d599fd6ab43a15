//! The QP's own checks against hand-computed values (spec/s3a-ltv.md, "KKT scaling"): the four
//! KKT residuals of `mpcc::qp::kkt` on each kind of cone, the Farkas certificate of
//! infeasibility, and the reference backend's acceptance of Clarabel's points by those residuals.
//! Every expected number of the first three is worked out in the comments from the data; their
//! tolerances are the rounding of those few operations (a few ulps). The backend's tests state
//! their measured figures and compare each reported point with an independent recomputation.

use approx::assert_relative_eq;
use mpcc::qp::clarabel_backend::{solve_accepted, solve_conic, ClarabelBackend, ACCEPT_ALMOST_KKT, ACCEPT_KKT};
use mpcc::qp::kkt::{farkas_certificate, kkt_residuals, KktResiduals};
use mpcc::qp::{Cone, QpBackend, QpStatus, SolverSettings, SparseQp, Triplets};

/// min ½xᵀPx + qᵀx with P = [[2, 1], [1, 3]] (upper triangle stored), q = (1, −1), and the rows
/// `rows` of A, b under `cones`. At x = (1, 2): Px = (4, 7), ½xᵀPx + qᵀx = 9 − 1 = 8.
fn qp(rows: &[([f64; 2], f64)], cones: Vec<Cone>) -> SparseQp {
    let mut p = Triplets::new(2, 2);
    p.push(0, 0, 2.0);
    p.push(0, 1, 1.0);
    p.push(1, 1, 3.0);
    let mut a = Triplets::new(rows.len(), 2);
    for (r, (row, _)) in rows.iter().enumerate() {
        a.push(r, 0, row[0]);
        a.push(r, 1, row[1]);
    }
    SparseQp { p, q: vec![1.0, -1.0], constant: 0.0, a, b: rows.iter().map(|r| r.1).collect(), cones }
}

/// A one-variable problem, min ½x² s.t. s = b − a x ∈ `cones` (one row per entry of `a`).
fn one_variable(a: &[f64], b: &[f64], cones: Vec<Cone>) -> SparseQp {
    let mut p = Triplets::new(1, 1);
    p.push(0, 0, 1.0);
    let mut at = Triplets::new(a.len(), 1);
    for (r, v) in a.iter().enumerate() {
        at.push(r, 0, *v);
    }
    SparseQp { p, q: vec![0.0], constant: 0.0, a: at, b: b.to_vec(), cones }
}

const X: [f64; 2] = [1.0, 2.0];
// one equality row: s = 2.5 − 3 = −0.5
const ZERO: [([f64; 2], f64); 1] = [([1.0, 1.0], 2.5)];
// two inequality rows: s = (0 − 1, 5 − 2) = (−1, 3)
const NONNEG: [([f64; 2], f64); 2] = [([1.0, 0.0], 0.0), ([0.0, 1.0], 5.0)];
// a 3-row cone: s = (2.5 − 1, 2 − 2, 0 − 3) = (1.5, 0, −3), ‖s₁‖ = 3
const SOC: [([f64; 2], f64); 3] = [([1.0, 0.0], 2.5), ([0.0, 1.0], 2.0), ([1.0, 1.0], 0.0)];

fn check(r: KktResiduals, expected: [f64; 4]) {
    let got = [r.primal, r.stationarity, r.dual, r.complementarity];
    for (name, (g, e)) in ["primal", "stationarity", "dual", "complementarity"].iter().zip(got.iter().zip(expected)) {
        assert_relative_eq!(*g, e, max_relative = 1e-15, epsilon = 1e-300);
        assert!(g.is_finite(), "{name}");
    }
}

#[test]
fn kkt_residuals_are_the_four_conditions_on_each_kind_of_cone() {
    // Equality row, z = 0.25: primal |s| = 0.5 over 1 + max(‖Ax‖ = 3, ‖b‖ = 2.5) = 4;
    // Px + q + Aᵀz = (5.25, 6.25) over 1 + max(7, 1, 0.25) = 8; no dual or complementarity terms.
    let z = [0.25];
    check(kkt_residuals(&qp(&ZERO, vec![Cone::Zero(1)]), &X, &z), [0.125, 6.25 / 8.0, 0.0, 0.0]);
    // Inequality rows, z = (−0.5, 2): primal max(1, 0) = 1 over 1 + max(2, 5) = 6; Px + q + Aᵀz =
    // (4.5, 8) over 1 + max(7, 1, 2) = 8; dual max(0.5, 0) over 1 + 2; complementarity over the
    // parts in the cone, 0·0 + 3·2 = 6, over 1 + |8| = 9.
    let z = [-0.5, 2.0];
    let r = kkt_residuals(&qp(&NONNEG, vec![Cone::Nonneg(2)]), &X, &z);
    check(r, [1.0 / 6.0, 1.0, 0.5 / 3.0, 6.0 / 9.0]);
    assert_eq!(r.max(), r.stationarity);
    // The cone, z = (1, 1.2, 1.6) (‖z₁‖ = 2): primal ‖s₁‖ − s₀ = 1.5 over 1 + max(3, 2.5) = 4;
    // Aᵀz = (2.6, 2.8), Px + q + Aᵀz = (7.6, 8.8) over 1 + max(7, 1, 2.8) = 8; dual 2 − 1 over
    // 1 + 1.6; complementarity |sᵀz| = |1.5 − 4.8| = 3.3 over 9.
    let z = [1.0, 1.2, 1.6];
    let r = kkt_residuals(&qp(&SOC, vec![Cone::Soc(3)]), &X, &z);
    check(r, [0.375, 8.8 / 8.0, 1.0 / 2.6, 3.3 / 9.0]);
    assert_eq!(r.max(), r.stationarity);
    // All three, in that order (each cone reads its own rows): primal max(0.5, 1, 1.5) over
    // 1 + max(3, 5); Aᵀz = (0.25 − 0.5 + 2.6, 0.25 + 2 + 2.8) = (2.35, 5.05), so Px + q + Aᵀz =
    // (7.35, 11.05) over 1 + max(7, 1, 5.05); dual max(0.5, 1) over 1 + 2; complementarity
    // 6 + 3.3 over 9.
    let rows: Vec<_> = ZERO.iter().chain(&NONNEG).chain(&SOC).copied().collect();
    let z = [0.25, -0.5, 2.0, 1.0, 1.2, 1.6];
    let r = kkt_residuals(&qp(&rows, vec![Cone::Zero(1), Cone::Nonneg(2), Cone::Soc(3)]), &X, &z);
    check(r, [1.5 / 6.0, 11.05 / 8.0, 1.0 / 3.0, 9.3 / 9.0]);
    // at a KKT point every residual vanishes: min ½x² − x s.t. x ≤ 0.5 has x* = 0.5, z* = 0.5
    let tiny = SparseQp { q: vec![-1.0], ..one_variable(&[1.0], &[0.5], vec![Cone::Nonneg(1)]) };
    assert_eq!(kkt_residuals(&tiny, &[0.5], &[0.5]).max(), 0.0);
}

#[test]
fn a_farkas_certificate_proves_infeasibility_from_the_data_alone() {
    // x ≥ 1 and x ≤ 0 (rows −x + s = −1, x + s = 0, s ≥ 0): z = (1, 1) has Aᵀz = 0 and bᵀz = −1,
    // so (Aᵀz)ᵀx − bᵀz = 1 > 0 for every x: infeasible, by a margin of 1.
    let boxed = one_variable(&[-1.0, 1.0], &[-1.0, 0.0], vec![Cone::Nonneg(2)]);
    let c = farkas_certificate(&boxed, &[2.0, 2.0], &[(-10.0, 10.0)]).expect("a certificate");
    // z is normalised to bᵀz = −1 first: (2, 2) → (1, 1), margin 1, nothing projected
    assert_eq!((c.margin, c.dual_projection), (1.0, 0.0));
    // z = (2, −1) is projected onto z ≥ 0: (2, 0) → (1, 0) after normalising; Aᵀz = −1, and the
    // box's x = 10 gives −10 + 1 < 0: no certificate (x = 1 is feasible for that row alone)
    assert!(farkas_certificate(&boxed, &[2.0, -1.0], &[(-10.0, 10.0)]).is_none());
    // bᵀz ≥ 0 certifies nothing
    assert!(farkas_certificate(&boxed, &[0.0, 1.0], &[(-10.0, 10.0)]).is_none());

    // A cone: s = (−1, x) ∈ {s₀ ≥ |s₁|} is empty. z = (0.5, 1) lies outside the cone and is
    // projected to ((0.5 + 1)/2, 1 · 0.75) = (0.75, 0.75); bᵀz = −0.75, so z → (1, 1) and
    // Aᵀz = (0, −1)·(1, 1) = −1. Over x ∈ [−0.5, 0.5]: min −x = −0.5, margin −0.5 + 1 = 0.5.
    // The projection moved z/0.75 = (2/3, 4/3) by 1/3.
    let cone = one_variable(&[0.0, -1.0], &[-1.0, 0.0], vec![Cone::Soc(2)]);
    let c = farkas_certificate(&cone, &[0.5, 1.0], &[(-0.5, 0.5)]).expect("a certificate");
    assert_relative_eq!(c.margin, 0.5, max_relative = 1e-15);
    assert_relative_eq!(c.dual_projection, 1.0 / 3.0, max_relative = 1e-15);
    // the same with ‖z₁‖ = 2: (1, 2) → (1.5, 2 · 1.5/2) = (1.5, 1.5), normalised (1, 1) again
    let c = farkas_certificate(&cone, &[1.0, 2.0], &[(-0.5, 0.5)]).expect("a certificate");
    assert_relative_eq!(c.margin, 0.5, max_relative = 1e-15);
    assert_relative_eq!(c.dual_projection, 1.0 / 3.0, max_relative = 1e-15);
    // a wider box holds x with −x below −1: margin < 0
    assert!(farkas_certificate(&cone, &[0.5, 1.0], &[(-2.0, 2.0)]).is_none());
    // z inside the cone is kept: (1, 0) has Aᵀz = 0, margin 1 on any box
    assert_eq!(farkas_certificate(&cone, &[1.0, 0.0], &[(-1e3, 1e3)]).map(|c| c.margin), Some(1.0));
    // z in the polar cone (|z₁| ≤ −z₀) projects to 0, where bᵀz = 0 certifies nothing
    assert!(farkas_certificate(&cone, &[-2.0, 1.0], &[(-0.5, 0.5)]).is_none());
    // A margin must exceed the rounding of its sums, 1e-9 (1 + Σ|terms|): here the one term is
    // −hi, so the margin is 1 − hi against 1e-9 (1 + hi) ≈ 2e-9.
    assert!(farkas_certificate(&cone, &[0.5, 1.0], &[(-0.5, 1.0 - 1.5e-9)]).is_none());
    let c = farkas_certificate(&cone, &[0.5, 1.0], &[(-0.5, 1.0 - 3e-9)]).expect("a margin of 3e-9");
    // 1 − (1 − 3e-9) loses 7 digits
    assert_relative_eq!(c.margin, 3e-9, max_relative = 1e-6);
    // The mirror image, s = (−1, −x): Aᵀz = +1, so the box's lower end is the worst x
    let mirror = one_variable(&[0.0, 1.0], &[-1.0, 0.0], vec![Cone::Soc(2)]);
    let c = farkas_certificate(&mirror, &[0.5, 1.0], &[(-0.5, 2.0)]).expect("a certificate");
    assert_relative_eq!(c.margin, 0.5, max_relative = 1e-15);
}

#[test]
fn a_feasible_problem_never_gets_a_farkas_certificate_and_each_cone_reads_its_own_rows() {
    // x ≤ 1 (x + s = 1): feasible. z = 1 has bᵀz = 1 > 0, which certifies nothing; normalised
    // anyway it would claim a margin of 1 − 1/2 over x ∈ [−5, 0.5].
    let feasible = one_variable(&[1.0], &[1.0], vec![Cone::Nonneg(1)]);
    assert!(farkas_certificate(&feasible, &[1.0], &[(-5.0, 0.5)]).is_none());
    // An equality row first, then x ≥ 1 and x ≤ 0: z = (0.3, 1, 1) with the equality's
    // multiplier free. Its row 0 is x = 7 (b = 7), so bᵀz = 2.1 − 1 = 1.1 > 0: no certificate.
    // z = (0, 1, −1) is projected to (0, 1, 0) on the inequality rows alone (the third), so
    // bᵀz = −1 and Aᵀz = −1; over x ∈ [−10, 0.5] the margin is 1 − 0.5 = 0.5. Projecting the
    // first two rows instead (as if the cones started at row 0) would keep −1 and certify
    // nothing (bᵀz = −1, Aᵀz = −2, margin 1 − 1 = 0).
    let rows = one_variable(&[1.0, -1.0, 1.0], &[7.0, -1.0, 0.0], vec![Cone::Zero(1), Cone::Nonneg(2)]);
    assert!(farkas_certificate(&rows, &[0.3, 1.0, 1.0], &[(-10.0, 0.5)]).is_none());
    let c = farkas_certificate(&rows, &[0.0, 1.0, -1.0], &[(-10.0, 0.5)]).expect("a certificate");
    assert_eq!((c.margin, c.dual_projection), (0.5, 1.0));
    // x ≥ 1 and x ≤ 0, then a cone (5 − x, 0) ∈ 𝒦. z = (1, 1, −2, 1): its cone part lies in the
    // polar cone (1 ≤ 2) and is projected to 0, so bᵀz = −1, Aᵀz = 0 and the margin is 1; the
    // projection moved z by 2.
    let mixed = one_variable(&[-1.0, 1.0, 1.0, 0.0], &[-1.0, 0.0, 5.0, 0.0], vec![Cone::Nonneg(2), Cone::Soc(2)]);
    let c = farkas_certificate(&mixed, &[1.0, 1.0, -2.0, 1.0], &[(-10.0, 10.0)]).expect("a certificate");
    assert_eq!((c.margin, c.dual_projection), (1.0, 2.0));
}

// ---- Clarabel, the reference backend: acceptance by the KKT residuals, not by its status ----

/// `qp` with x ≤ 0 and y ≤ 5: both inactive at the unconstrained optimum, P x = −q, x* = (−0.8,
/// 0.6) (det P = 5: x* = (−3 − 1, 2 + 1)/5).
fn inactive() -> SparseQp {
    qp(&NONNEG, vec![Cone::Nonneg(2)])
}

fn tolerances(tol: f64, max_iter: u32) -> SolverSettings {
    SolverSettings { max_iter, tol, tol_gap_abs: tol, tol_gap_rel: tol }
}

const BOX: [(f64, f64); 2] = [(-10.0, 10.0), (-10.0, 10.0)];

/// The largest KKT residual of Clarabel's solution of `q` shifted about `centre`, in the shifted
/// variables (as `solve_accepted` judges each of its solves), and that solution's x.
fn solve_about(q: &SparseQp, centre: &[f64], settings: &SolverSettings) -> (f64, Vec<f64>) {
    let shifted = q.shifted(centre);
    let r = solve_conic(&shifted, settings);
    let x = r.x.iter().zip(centre).map(|(d, c)| d + c).collect();
    (kkt_residuals(&shifted, &r.x, &r.z).max(), x)
}

#[test]
fn clarabel_reports_its_own_status_and_solve_accepted_judges_the_point_by_its_residuals() {
    let q = inactive();
    // At the default tolerances Clarabel solves it: its status, the closed-form optimum (to its
    // tolerance, 1e-10, with room for the conditioning of P, cond 2.6), accepted at the first solve,
    // with Clarabel's own iterations, and the residual reported is the point's, from the data.
    let settings = SolverSettings::default();
    let c = solve_conic(&q, &settings);
    assert_eq!(c.status, QpStatus::Solved);
    assert!((c.x[0] + 0.8).abs() < 1e-8 && (c.x[1] - 0.6).abs() < 1e-8, "{:?}", c.x);
    let (r, a) = solve_accepted(&q, &[0.0, 0.0], &BOX, &settings);
    assert_eq!((r.status, a.clarabel, a.solves, r.iterations), (QpStatus::Solved, QpStatus::Solved, 1, c.iterations));
    assert_eq!(a.kkt, kkt_residuals(&q, &r.x, &r.z).max());
    assert!(a.kkt <= ACCEPT_KKT);
    // One iteration is Clarabel's iteration limit, and no solve is accepted: three solves, whose
    // iterations add up (one each).
    let (r, a) = solve_accepted(&q, &[0.0, 0.0], &BOX, &tolerances(1e-10, 1));
    assert_eq!(solve_conic(&q, &tolerances(1e-10, 1)).status, QpStatus::MaxIterations);
    assert_eq!(
        (r.status, a.clarabel, a.solves, r.iterations),
        (QpStatus::MaxIterations, QpStatus::MaxIterations, 3, 3)
    );
    // Stopped after 5 iterations at 1e-5, Clarabel calls its point almost solved (reduced
    // accuracy; measured)
    assert_eq!(solve_conic(&q, &tolerances(1e-5, 5)).status, QpStatus::AlmostSolved);
}

#[test]
fn a_point_clarabel_calls_solved_but_that_is_not_accepted_is_almost_solved_only_within_1e_6() {
    // At tolerance 1e-5 Clarabel calls its point solved with residuals 7.2e-8 (measured): above
    // ACCEPT_KKT, so it is solved twice more, and then almost solved (usable). At 1e-3 the
    // residuals are 7.2e-6, above ACCEPT_ALMOST_KKT: a numerical error, though Clarabel says solved.
    let q = inactive();
    for (tol, status) in [(1e-5, QpStatus::AlmostSolved), (1e-3, QpStatus::NumericalError)] {
        let (r, a) = solve_accepted(&q, &[0.0, 0.0], &BOX, &tolerances(tol, 100));
        assert_eq!((a.clarabel, a.solves), (QpStatus::Solved, 3), "tol {tol}");
        assert!(a.kkt > ACCEPT_KKT, "tol {tol}: {}", a.kkt);
        assert_eq!(a.kkt <= ACCEPT_ALMOST_KKT, status == QpStatus::AlmostSolved, "tol {tol}: {}", a.kkt);
        assert_eq!(r.status, status, "tol {tol}: {}", a.kkt);
    }
}

#[test]
fn solve_accepted_reports_the_best_of_its_three_solves() {
    // No solve accepted (tolerance 1e-3): the first two solves are about x̂ (scaled and unscaled,
    // the same problem without a cone), the third about the first one's point. About x̂ = 0 the
    // first is the better (measured 7.2e-6 against 1.2e-5); about x̂ = (50, 30), far from x*, the
    // third (8.1e-6 against 9.3e-4). The one reported is the better, with its own point.
    let q = inactive();
    let settings = tolerances(1e-3, 100);
    for x_hat in [[0.0, 0.0], [50.0, 30.0]] {
        let (first, x1) = solve_about(&q, &x_hat, &settings);
        let (third, x3) = solve_about(&q, &x1, &settings);
        assert_ne!(first, third);
        let (best, x) = if first < third { (first, x1) } else { (third, x3) };
        let (r, a) = solve_accepted(&q, &x_hat, &BOX, &settings);
        assert_eq!((a.kkt, &r.x), (best, &x), "x̂ = {x_hat:?}: first {first:e}, third {third:e}");
    }
}

#[test]
fn a_scaled_cones_slacks_and_multipliers_come_back_in_the_original_rows() {
    // The cone s = (0.5 + 4x, −x, −y), ‖(s₁, s₂)‖ ≤ s₀: solve_accepted divides its rows by 4 (the
    // largest coefficient of its first row). The slacks it returns are those of the original
    // rows, s = b − A x, to Clarabel's tolerance (1e-10, times the size of the data, 4), and the
    // point is a KKT point of the original problem.
    let q = qp(&[([-4.0, 0.0], 0.5), ([1.0, 0.0], 0.0), ([0.0, 1.0], 0.0)], vec![Cone::Soc(3)]);
    let (r, a) = solve_accepted(&q, &[0.0, 0.0], &BOX, &SolverSettings::default());
    assert_eq!(r.status, QpStatus::Solved, "{a:?}");
    let ax = q.a.mul(&r.x);
    for (i, s) in r.s.iter().enumerate() {
        assert!((s - (q.b[i] - ax[i])).abs() <= 1e-9, "row {i}: s {s} against b − Ax {}", q.b[i] - ax[i]);
    }
    // the cone is active: s₀ = ‖(s₁, s₂)‖ > 0, so a wrong scale of s would show
    assert!(r.s[0] > 0.2, "{:?}", r.s);
    assert!(kkt_residuals(&q, &r.x, &r.z).max() <= ACCEPT_KKT);
}

#[test]
fn an_infeasible_qp_is_infeasible_at_the_first_solve_by_a_checked_certificate() {
    // x ≥ 1 and x ≤ 0: Clarabel's certificate passes farkas_certificate at once; no KKT residual
    let q = qp(&[([-1.0, 0.0], -1.0), ([1.0, 0.0], 0.0)], vec![Cone::Nonneg(2)]);
    let (r, a) = solve_accepted(&q, &[0.0, 0.0], &BOX, &SolverSettings::default());
    assert_eq!((r.status, a.clarabel, a.solves), (QpStatus::Infeasible, QpStatus::Infeasible, 1));
    assert_eq!(a.kkt, f64::INFINITY);
}

#[test]
fn data_that_is_not_finite_anywhere_is_invalid_data_before_clarabel_sees_it() {
    for (what, bad) in [("P", 0), ("A", 1), ("q", 2), ("b", 3)] {
        let mut q = inactive();
        match bad {
            0 => q.p.entries[1].2 = f64::NAN,
            1 => q.a.entries[0].2 = f64::INFINITY,
            2 => q.q[1] = f64::NAN,
            _ => q.b[0] = f64::NEG_INFINITY,
        }
        let r = solve_conic(&q, &SolverSettings::default());
        assert_eq!((r.status, r.iterations), (QpStatus::InvalidData, 0), "{what}");
    }
}

#[test]
fn the_clarabel_backend_names_itself_as_the_step_log_does_and_offers_itself_for_downcasting() {
    // "clarabel": the `solver` column's value for its steps (spec/golden-format.md)
    let mut b = ClarabelBackend::new(SolverSettings::default());
    assert_eq!(b.name(), "clarabel");
    assert!(b.as_any().and_then(|a| a.downcast_ref::<ClarabelBackend>()).is_some());
    assert!(b.as_any_mut().and_then(|a| a.downcast_mut::<ClarabelBackend>()).is_some());
}

/// A conic problem whose parts disagree in shape is refused as InvalidData before Clarabel sees
/// it: A's row count against b's length and the cones' rows, P against n, an entry outside its
/// matrix. The well-shaped problem (min x s.t. x ≥ 1) solves to x = 1.
#[test]
fn a_conic_problem_of_mismatched_shapes_is_invalid_data() {
    let well = || {
        let mut a = Triplets::new(1, 1);
        a.push(0, 0, -1.0);
        SparseQp { p: Triplets::new(1, 1), q: vec![1.0], constant: 0.0, a, b: vec![-1.0], cones: vec![Cone::Nonneg(1)] }
    };
    let settings = SolverSettings::default();
    let sol = solve_conic(&well(), &settings);
    assert_eq!(sol.status, QpStatus::Solved);
    assert!((sol.x[0] - 1.0).abs() < 1e-8, "{:?}", sol.x);
    type Edit = fn(&mut SparseQp);
    let broken: [(&str, Edit); 6] = [
        ("A has 2 rows, b 1", |qp| qp.a.rows = 2),
        ("A has 2 columns, q 1", |qp| qp.a.cols = 2),
        ("P is 2 × 1", |qp| qp.p.rows = 2),
        ("the cones have 2 rows", |qp| qp.cones = vec![Cone::Nonneg(2)]),
        ("an entry of A in row 1", |qp| qp.a.push(1, 0, 1.0)),
        ("an entry of P in column 1", |qp| qp.p.push(0, 1, 1.0)),
    ];
    for (what, edit) in broken {
        let mut qp = well();
        edit(&mut qp);
        assert_eq!(solve_conic(&qp, &settings).status, QpStatus::InvalidData, "{what}");
    }
}

#[test]
fn a_solve_budget_after_some_iterations_keeps_the_rest_and_its_deadline() {
    let deadline = Some(std::time::Instant::now() + std::time::Duration::from_secs(3600));
    let b = mpcc::qp::SolveBudget { iterations: 5, deadline };
    assert_eq!(b.after(3), mpcc::qp::SolveBudget { iterations: 2, deadline });
    // more than is left: nothing left, not a wrapped count
    assert_eq!(b.after(7).iterations, 0);
    assert!(b.after(5).spent() && !b.after(4).spent());
}
