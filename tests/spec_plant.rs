//! Spec tests for eq. (1), (33) and Table II (spec/s4-simulation.md).

use approx::assert_relative_eq;
use mpcc::model::xy_table::*;
use mpcc::model::Vector;

#[test]
fn table_ii_values() {
    // Table II of the paper, verbatim.
    let p = PlantParams::table_ii();
    assert_eq!(
        [p.j_m, p.j_l, p.b_m, p.b_l, p.k_t, p.k, p.c, p.tau, p.ts],
        [1.9e-5, 1.93e-5, 1.37e-4, 1.44e-5, 0.5105, 2.5450, 0.001, 0.7958, 0.001]
    );
    assert_eq!(PlantParams::default(), p);
}

/// The coupling mode of one axis without friction (spec/s4-simulation.md, "Spectrum"):
/// ω² = k (J_m + J_l)/(J_m J_l), 2ζω = c (J_m + J_l)/(J_m J_l).
fn coupling_mode(p: &PlantParams) -> (f64, f64) {
    let inv = (p.j_m + p.j_l) / (p.j_m * p.j_l);
    let omega = (p.k * inv).sqrt();
    let zeta = p.c * inv / (2.0 * omega);
    (omega, zeta)
}

#[test]
fn coupling_mode_is_lightly_damped_at_515_rad_per_s() {
    let (omega, zeta) = coupling_mode(&PlantParams::table_ii());
    // Closed form above evaluated by hand to 4 digits: ω = 515.6 rad/s, ζ = 0.1013 (half a unit
    // of the 4th digit: 1e-4 and 5e-4 relative).
    assert_relative_eq!(omega, 515.6, max_relative = 1e-4);
    assert_relative_eq!(zeta, 0.1013, max_relative = 5e-4);
}

/// The roots of one axis's characteristic polynomial, from the physics of (33) with friction
/// (spec/s4-simulation.md, "Spectrum"), by an independent route. The load and motor equations give
/// (J_l s² + (c + b_l) s + k)(J_m s² + (c + b_m) s + k) − (c s + k)² = 0, which is s times the cubic
/// J_l J_m s³ + (J_l (c + b_m) + J_m (c + b_l)) s² + (k (J_l + J_m) + (c + b_l)(c + b_m) − c²) s
/// + k (b_l + b_m); its roots by the Durand-Kerner iteration, in complex arithmetic on (re, im).
fn axis_roots(p: &PlantParams) -> [(f64, f64); 3] {
    let lead = p.j_l * p.j_m;
    let c2 = (p.j_l * (p.c + p.b_m) + p.j_m * (p.c + p.b_l)) / lead;
    let c1 = (p.k * (p.j_l + p.j_m) + (p.c + p.b_l) * (p.c + p.b_m) - p.c * p.c) / lead;
    let c0 = p.k * (p.b_l + p.b_m) / lead;
    let mul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    let sub = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0, a.1 - b.1);
    let div = |a: (f64, f64), b: (f64, f64)| {
        let d = b.0 * b.0 + b.1 * b.1;
        ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
    };
    let poly = |z: (f64, f64)| {
        let z2 = mul(z, z);
        let z3 = mul(z2, z);
        (z3.0 + c2 * z2.0 + c1 * z.0 + c0, z3.1 + c2 * z2.1 + c1 * z.1)
    };
    // starting points on a circle of the roots' scale (√c1 ≈ ω), off the real axis
    let r = c1.sqrt();
    let mut z = [(0.4 * r, 0.9 * r), (-0.65 * r, 0.72 * r), (-0.3 * r, -0.8 * r)];
    for _ in 0..200 {
        for i in 0..3 {
            let mut den = (1.0, 0.0);
            for j in (0..3).filter(|j| *j != i) {
                den = mul(den, sub(z[i], z[j]));
            }
            z[i] = sub(z[i], div(poly(z[i]), den));
        }
    }
    z
}

/// (33)'s spectrum: per axis, the rigid-body 0 of the load angle and the cubic's three roots.
#[test]
fn euler_and_zoh_spectra_are_those_of_the_two_inertia_physics_of_33() {
    let p = PlantParams::table_ii();
    let roots = axis_roots(&p);
    let pair = roots.iter().copied().find(|z| z.1 > 0.0).unwrap();
    let real = roots.iter().copied().find(|z| z.1.abs() < 1e-9 * pair.1).unwrap();
    // the pair is the lightly damped coupling mode, ≈ −54.2 ± 512.7 j rad/s (−ζω = −52.2 without
    // friction, coupling_mode), the real root the
    // friction decay −(b_l + b_m)/(J_l + J_m) to first order
    assert!((pair.1 - 512.7).abs() < 0.1 && (pair.0 + 54.2).abs() < 0.1, "{pair:?}");
    assert_relative_eq!(real.0, -(p.b_l + p.b_m) / (p.j_l + p.j_m), max_relative = 1e-3);
    let near = |spectrum: &[(f64, f64)], want: (f64, f64)| {
        spectrum.iter().map(|z| ((z.0 - want.0).powi(2) + (z.1 - want.1).powi(2)).sqrt()).fold(f64::INFINITY, f64::min)
    };
    for d in [Discretisation::Euler, Discretisation::Zoh] {
        let spectrum: Vec<(f64, f64)> = p.discrete(d).a().complex_eigenvalues().iter().map(|z| (z.re, z.im)).collect();
        assert_eq!(spectrum.len(), 8);
        // z = 1 + Ts s (Euler) or e^{Ts s} (ZOH), each twice (two identical axes), the conjugate too
        let map = |s: (f64, f64)| match d {
            Discretisation::Euler => (1.0 + p.ts * s.0, p.ts * s.1),
            Discretisation::Zoh => {
                let m = (p.ts * s.0).exp();
                (m * (p.ts * s.1).cos(), m * (p.ts * s.1).sin())
            }
        };
        for s in [(0.0, 0.0), real, pair, (pair.0, -pair.1)] {
            // 5e-13: 8× the largest gap measured (6.4e-14, the coupling pair under Euler), rounding
            // of two eigenvalue computations of |z| ≈ 1
            let gap = near(&spectrum, map(s));
            assert!(gap < 5e-13, "{d:?}: no eigenvalue at {:?} (nearest {gap:e})", map(s));
        }
    }
}

#[test]
fn printed_euler_model_is_unstable_while_zoh_is_stable() {
    // errata E1b: forward Euler maps the coupling mode s to |1 + Ts s| > 1, ZOH to e^{Ts Re s} < 1.
    let p = PlantParams::table_ii();
    let s = axis_roots(&p).into_iter().find(|z| z.1 > 0.0).unwrap();
    let predicted = ((1.0 + p.ts * s.0).powi(2) + (p.ts * s.1).powi(2)).sqrt();
    let rho_euler = p.discrete(Discretisation::Euler).spectral_radius();
    // 5e-13: the gap of the eigenvalue itself (the test above)
    assert!((rho_euler - predicted).abs() < 5e-13, "Euler spectral radius {rho_euler}, physics {predicted}");
    assert!(rho_euler > 1.07, "the printed Euler model must be unstable: {rho_euler}");
    // (without friction, coupling_mode, the closed form would be 1.0777: 1.9e-3 too high)
    // ZOH: the rigid-body integrator stays at 1, the coupling mode at e^{Ts Re s}
    let zoh = p.discrete(Discretisation::Zoh);
    assert!(zoh.spectral_radius() <= 1.0 + 1e-9, "ZOH spectral radius {}", zoh.spectral_radius());
    let flex = zoh.a().complex_eigenvalues().iter().map(|z| z.norm()).filter(|m| *m < 0.99).fold(0.0, f64::max);
    assert!((flex - (p.ts * s.0).exp()).abs() < 5e-13, "ZOH coupling mode modulus {flex}");
}

/// [A B; 0 I] = exp([Ac Bc; 0 0] Ts) by an independent series: A = Σ (Ac Ts)^j / j! and
/// B = Σ Ac^j Bc Ts^{j+1}/(j+1)!, summed for h = Ts / 2^10 (‖Ac Ts‖ ≈ 270) and squared 10 times.
fn zoh_by_series(ac: &StateMatrix, bc: &InputMatrix, ts: f64) -> (StateMatrix, InputMatrix) {
    let h = ts / 1024.0;
    let mut a = StateMatrix::identity();
    let mut b = InputMatrix::zeros();
    let mut term = StateMatrix::identity();
    let mut fact = 1.0;
    for j in 1..=20 {
        fact *= j as f64;
        b += term * bc * (h.powi(j) / fact); // term = Ac^{j−1}
        term *= ac;
        a += term * (h.powi(j) / fact);
    }
    for _ in 0..10 {
        // exp(2X): A₂ = A², B₂ = (A + I) B
        b = (a + StateMatrix::identity()) * b;
        a = a * a;
    }
    (a, b)
}

#[test]
fn zoh_matches_an_independent_taylor_series_of_the_matrix_exponential() {
    let p = PlantParams::table_ii();
    let (ac, bc) = p.continuous();
    let (a, b) = zoh_by_series(&ac, &bc, p.ts);
    let (az, bz) = p.zoh();
    // 1e-9 relative: 10 squarings amplify rounding by ~2^10 · 1e-16 · ‖A‖.
    assert_relative_eq!(az, a, max_relative = 1e-9, epsilon = 1e-9);
    assert_relative_eq!(bz, b, max_relative = 1e-9, epsilon = 1e-12);
}

#[test]
fn the_disturbance_input_is_a_load_torque_discretised_like_the_plant() {
    // a torque on each load enters φ̈ as 1/J_l (33): continuous input e_φ̇/J_l per axis
    let p = PlantParams::table_ii();
    let (ac, _) = p.continuous();
    let mut bc = InputMatrix::zeros();
    bc[(AXIS_X[2], 0)] = 1.0 / p.j_l;
    bc[(AXIS_Y[2], 1)] = 1.0 / p.j_l;
    let (_, b) = zoh_by_series(&ac, &bc, p.ts);
    let zoh = p.disturbance_input(Discretisation::Zoh);
    let euler = p.disturbance_input(Discretisation::Euler);
    assert_eq!((zoh.shape(), euler.shape()), ((8, 2), (8, 2)));
    for r in 0..8 {
        for c in 0..2 {
            // the series' accuracy, as above
            assert_relative_eq!(zoh[(r, c)], b[(r, c)], max_relative = 1e-9, epsilon = 1e-12);
            // Euler: Ts times the continuous input, exactly
            assert_eq!(euler[(r, c)], bc[(r, c)] * p.ts, "({r}, {c})");
        }
    }
}

#[test]
fn rigid_body_acceleration_is_10_6_m_per_s2_per_amp() {
    let p = PlantParams::table_ii();
    // K_t τ / (J_m + J_l) = 0.5105 · 0.7958 / 3.83e-5 mm/s² (hand computation: 10 607).
    assert_relative_eq!(p.rigid_acceleration_per_amp(), 10_607.0, max_relative = 1e-3);
    // Simulated (ZOH; the printed Euler model's unstable coupling mode, E1b, grows by 1.0758^100
    // ≈ 1500 over this horizon and swamps the rigid motion): 1 A on both axes from rest for
    // 100 ms; x ≈ ½ a t² within friction losses.
    for method in [Discretisation::Zoh] {
        let m = p.discrete(method);
        let mut xi = Vector::zeros(8);
        let u = Vector::from_vec(vec![1.0, 1.0]);
        for _ in 0..100 {
            xi = m.step(&xi, &u).unwrap();
        }
        let t = 0.1;
        let a_eff = 2.0 * xi[IX] / (t * t);
        // friction (b_m + b_l)/(J_m + J_l) ≈ 3.95 1/s slows the average by ≈ 3.95·t/3 ≈ 13 %,
        // and the coupling oscillation adds a few per cent: accept 80 %-100 % of the rigid value.
        let ratio = a_eff / p.rigid_acceleration_per_amp();
        assert!(ratio > 0.8 && ratio < 1.0, "{method}: ratio {ratio}");
        assert_relative_eq!(xi[IX], xi[IY], max_relative = 1e-12);
    }
}

#[test]
fn equilibria_are_fixed_points_with_zero_input() {
    let p = PlantParams::table_ii();
    for method in [Discretisation::Euler, Discretisation::Zoh] {
        let m = p.discrete(method);
        let eq = p.equilibrium(12.5, -3.0);
        let next = m.step(&eq, &Vector::zeros(2)).unwrap();
        // 1e-10 mm: ZOH entries come from a matrix exponential accurate to ~1e-13 relative.
        assert!((&next - &eq).norm() < 1e-10, "{method}: {}", (&next - &eq).norm());
        assert_relative_eq!(eq[AXIS_X[0]], 12.5 / p.tau, max_relative = 1e-15);
        // a state off the manifold (motor ahead of load) is not a fixed point
        let mut off = eq.clone();
        off[AXIS_X[0]] += 0.01;
        assert!((m.step(&off, &Vector::zeros(2)).unwrap() - &off).norm() > 1e-6);
        // ξ_d = M (x_d, y_d) of the controller's model is the same equilibrium, on both axes
        let map = p.equilibrium_map();
        let xd = map.map() * Vector::from_vec(vec![12.5, -3.0]);
        assert!((&xd - &eq).norm() <= 1e-15 * eq.norm(), "{xd} vs {eq}");
        assert!((m.step(&xd, &Vector::zeros(2)).unwrap() - &xd).norm() < 1e-10);
        assert_relative_eq!(xd[AXIS_Y[0]], -3.0 / p.tau, max_relative = 1e-15);
    }
}

#[test]
fn state_order_follows_33() {
    // x responds to φ̇x only, ψx to ψ̇x only, and current ix drives ψ̇x only.
    let p = PlantParams::table_ii();
    let (a, b) = p.euler_as_printed();
    assert_relative_eq!(a[(IX, 4)], p.ts * p.tau);
    assert_relative_eq!(a[(2, 3)], p.ts);
    assert_relative_eq!(b[(3, 0)], p.ts * p.k_t / p.j_m);
    assert_eq!(b[(6, 1)], b[(3, 0)]);
    assert_eq!(b.iter().filter(|v| **v != 0.0).count(), 2);
}

#[test]
fn invalid_parameters_are_rejected_with_field_names() {
    let mut p = PlantParams::table_ii();
    p.j_m = 0.0;
    let e = p.validate().unwrap_err().to_string();
    assert!(e.contains("plant.j_m") && e.contains("> 0"), "{e}");
    let mut p = PlantParams::table_ii();
    p.ts = f64::NAN;
    assert!(p.validate().unwrap_err().to_string().contains("plant.ts"));
    let mut p = PlantParams::table_ii();
    p.b_m = -1.0;
    assert!(p.validate().unwrap_err().to_string().contains("plant.b_m"));
}

#[test]
fn table_ii_validates_and_an_overflowing_discretisation_is_rejected() {
    assert_eq!(PlantParams::table_ii().validate(), Ok(()));
    // every parameter in range, but k / J_m · T_s² overflows: (1) has no finite discretisation
    let p = PlantParams { k: 1e300, j_m: 1e-300, ..PlantParams::table_ii() };
    let e = p.validate().unwrap_err();
    assert_eq!(e.field, "plant");
    assert!(e.allowed.contains("discretisation (1) is finite"), "{e}");
    // a finite but large ‖[Ac Bc] T_s‖∞ (b_m/J_m · T_s ≈ 5 300 > 700) is refused too, as the
    // matrix exponential's guard documents, even where exp would be finite (a damped mode)
    let p = PlantParams { b_m: 100.0, ..PlantParams::table_ii() };
    assert!(p.zoh().0.iter().all(|v| v.is_nan()));
    let e = p.validate().unwrap_err();
    // the message names T_s with the largest these parameters allow: 700 / ‖[A_c B_c]‖₁
    assert_eq!(e.field, "plant.ts");
    let (ac, _) = p.continuous();
    let col_max = (0..8).map(|j| (0..8).map(|i| ac[(i, j)].abs()).sum::<f64>()).fold(0.0, f64::max);
    assert!(e.allowed.contains(&format!("at most {:.4e} s", 700.0 / col_max)), "{e}");
    // and at that T_s it is accepted
    let ok = PlantParams { ts: 0.999 * 700.0 / col_max, ..p };
    assert_eq!(ok.validate(), Ok(()));
}

#[test]
fn discretisations_display_as_the_configuration_spells_them() {
    // the names of `discretisation = "…"` in configs/*.toml (spec/config.md)
    assert_eq!(Discretisation::Euler.to_string(), "euler");
    assert_eq!(Discretisation::Zoh.to_string(), "zoh");
}
