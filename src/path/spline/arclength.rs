//! Steps 2-3 of ref. \[9\] for [`super::QuinticSpline`]: arc lengths by Gauss–Legendre
//! quadrature, their inversion s(t) = s_j by safeguarded Newton, and the equal arc-length
//! resampling with its speed check.

use super::{Jet, Piece};

/// 10-point Gauss–Legendre nodes and weights on [−1, 1] (Abramowitz & Stegun 25.4.30).
const GL_X: [f64; 5] = [
    0.148_874_338_981_631_2,
    0.433_395_394_129_247_2,
    0.679_409_568_299_024_4,
    0.865_063_366_688_984_5,
    0.973_906_528_517_171_7,
];
const GL_W: [f64; 5] = [
    0.295_524_224_714_752_9,
    0.269_266_719_309_996_4,
    0.219_086_362_515_982,
    0.149_451_349_150_580_6,
    0.066_671_344_308_688_1,
];

/// Arc length of `piece` between t = a and t = b (composite 10-point Gauss–Legendre, 4 panels).
pub(super) fn arc_length(piece: &Piece, a: f64, b: f64) -> f64 {
    const PANELS: usize = 4;
    let w = (b - a) / PANELS as f64;
    let mut total = 0.0;
    for k in 0..PANELS {
        let mid = a + (k as f64 + 0.5) * w;
        let half = 0.5 * w;
        for (x, wt) in GL_X.iter().zip(GL_W.iter()) {
            total += wt * half * (piece.speed(mid + half * x) + piece.speed(mid - half * x));
        }
    }
    total
}

/// The work of the arc-length inversions, summed over a construction.
#[derive(Debug, Default)]
pub(super) struct Work {
    pub(super) inversions: usize,
    pub(super) iterations: usize,
    pub(super) bisections: usize,
    pub(super) max_residual: f64,
}

/// The arc-length knots (s from the piece start, jet in s) of `m` equal steps over `piece`.
pub(super) fn resample(piece: &Piece, len: f64, m: usize, work: &mut Work) -> Vec<(f64, Jet)> {
    (0..=m)
        .map(|j| {
            let target = len * j as f64 / m as f64;
            let tj = if j == 0 {
                piece.t0
            } else if j == m {
                piece.t0 + piece.h
            } else {
                invert_arc_length(piece, target, piece.t0 + piece.h * j as f64 / m as f64, work)
            };
            (target, arc_length_jet(&piece.jet(tj)))
        })
        .collect()
}

/// max | ‖dP/ds‖ − 1 | of the Hermite pieces through `knots`, sampled at 7 interior points each.
pub(super) fn speed_error(knots: &[(f64, Jet)]) -> f64 {
    let mut e: f64 = 0.0;
    for w in knots.windows(2) {
        let p = Piece::from_jets(w[0].0, w[1].0 - w[0].0, &w[0].1, &w[1].1);
        for q in 1..8 {
            let s = p.t0 + p.h * q as f64 / 8.0;
            e = e.max((p.speed(s) - 1.0).abs());
        }
    }
    e
}

/// Converts a jet in any parameter t into the arc-length jet (unit tangent, curvature vector).
fn arc_length_jet(j: &Jet) -> Jet {
    let speed = j.d1.norm();
    let tangent = j.d1 / speed;
    let normal_acc = j.d2 - tangent * j.d2.dot(&tangent);
    Jet { p: j.p, d1: tangent, d2: normal_acc / (speed * speed) }
}

/// Finds t in `piece` with arc length `target` from its start (Newton, bisection safeguard).
fn invert_arc_length(piece: &Piece, target: f64, guess: f64, work: &mut Work) -> f64 {
    let (mut lo, mut hi) = (piece.t0, piece.t0 + piece.h);
    let mut t = guess;
    // |g| at the returned t, once it has been evaluated there
    let mut residual = None;
    for _ in 0..60 {
        let g = arc_length(piece, piece.t0, t) - target;
        work.iterations += 1;
        if g.abs() <= 1e-14 * (1.0 + target) {
            residual = Some(g.abs());
            break;
        }
        if g > 0.0 {
            hi = t;
        } else {
            lo = t;
        }
        let newton = t - g / piece.speed(t);
        t = if newton > lo && newton < hi {
            newton
        } else {
            work.bisections += 1;
            0.5 * (lo + hi)
        };
        if hi - lo <= 1e-15 * piece.h {
            break;
        }
    }
    let residual = residual.unwrap_or_else(|| (arc_length(piece, piece.t0, t) - target).abs());
    work.inversions += 1;
    work.max_residual = work.max_residual.max(residual);
    t
}

#[cfg(test)]
mod tests {
    //! The inversion's safeguards on pieces whose arc length is known in closed form: a straight
    //! piece x(τ) = a τ + b τ⁵, y = 0, τ = (t − t0)/h, a, b > 0, whose arc length from t0 is
    //! x(τ) exactly (its speed is a polynomial of degree 4, which the quadrature integrates
    //! exactly). The evaluation counts are what the spline's own tests cannot see.
    use super::*;

    const T0: f64 = 3.0;
    const H: f64 = 2.0;

    fn piece(a: f64, b: f64) -> Piece {
        Piece { t0: T0, h: H, cx: [0.0, a, 0.0, 0.0, 0.0, b], cy: [0.0; 6] }
    }

    /// τ with a τ + b τ⁵ = target, by bisection on the polynomial itself (no quadrature).
    fn root(a: f64, b: f64, target: f64) -> f64 {
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if a * mid + b * mid.powi(5) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    #[test]
    fn newton_from_the_root_or_near_it_takes_one_or_few_evaluations() {
        let (a, b) = (0.01, 0.99);
        let p = piece(a, b);
        let tau = root(a, b, 0.5);
        let mut w = Work::default();
        let t = invert_arc_length(&p, 0.5, T0 + H * tau, &mut w);
        // the guess is the root: one evaluation of s(t), accepted at once
        assert_eq!((w.inversions, w.iterations, w.bisections), (1, 1, 0));
        assert!((t - (T0 + H * tau)).abs() <= 1e-15 * H);
        // 1e-3 of h away, Newton converges quadratically: 1e-3 -> ~1e-6 -> ~1e-12 -> rounding
        let mut w = Work::default();
        let t = invert_arc_length(&p, 0.5, T0 + H * (tau + 1e-3), &mut w);
        assert_eq!(w.bisections, 0);
        assert!(w.iterations <= 4, "{} evaluations", w.iterations);
        // the stop is |s(t) − target| ≤ 1e-14 (1 + target), and ds/dt ≥ a / h: t within 1.5e-12 h
        assert!((t - (T0 + H * tau)).abs() <= 1e-14 * 1.5 * H / a, "{t}");
        assert!(w.max_residual <= 1.5e-14);
    }

    #[test]
    fn a_newton_step_out_of_the_bracket_is_replaced_by_bisection() {
        // a guess left of the root where the speed is 100x smaller: the Newton step lands
        // beyond t0 + h, and the bisection brings it back
        let (a, b) = (0.01, 0.99);
        let p = piece(a, b);
        let tau = root(a, b, 0.5);
        let mut w = Work::default();
        let t = invert_arc_length(&p, 0.5, T0 + H * 0.01, &mut w);
        assert!(w.bisections >= 1);
        assert!((t - (T0 + H * tau)).abs() <= 1e-14 * 1.5 * H / a, "{t} vs {}", T0 + H * tau);
        // each bisection halves the bracket and Newton then converges: far fewer than the cap
        assert!(w.iterations <= 12, "{} evaluations", w.iterations);
    }

    #[test]
    fn a_target_beyond_the_piece_stops_at_its_end_when_the_bracket_closes() {
        // s(t0 + h) = a + b = 1 < 1.5: every Newton step leaves the bracket, every step bisects
        // [t, t0 + h], and the loop stops once hi − lo ≤ 1e-15 h. From τ = 1/2 that is when
        // (1/2) h / 2^(k−1) ≤ 1e-15 h, at k = 1 + ⌈log2(5e14)⌉ = 50 evaluations.
        let p = piece(0.5, 0.5);
        let mut w = Work::default();
        let t = invert_arc_length(&p, 1.5, T0 + 0.5 * H, &mut w);
        let expected = 1 + (5e14f64).log2().ceil() as usize;
        assert_eq!(expected, 50);
        assert_eq!(w.iterations, expected);
        assert_eq!(w.bisections, expected);
        assert!(T0 + H - t <= 1e-15 * H, "{t}");
        // the residual is measured at the returned t: 1.5 − 1
        assert!((w.max_residual - 0.5).abs() <= 1e-14, "{}", w.max_residual);
    }

    #[test]
    fn resampling_a_uniform_piece_guesses_each_root_exactly() {
        // x = 6 τ: the speed is constant, so the proportional guess t0 + h j/m is each root
        let p = piece(6.0, 0.0);
        let mut w = Work::default();
        let knots = resample(&p, 6.0, 5, &mut w);
        assert_eq!((w.inversions, w.iterations, w.bisections), (4, 4, 0));
        for (j, (s, jet)) in knots.iter().enumerate() {
            let exact = 6.0 * j as f64 / 5.0;
            assert!((s - exact).abs() <= 1e-15 * 6.0 && (jet.p.x - exact).abs() <= 1e-14, "{j}: {s} {}", jet.p.x);
            // the arc-length jet: unit tangent along x, no curvature
            assert!((jet.d1.x - 1.0).abs() <= 1e-15 && jet.d1.y == 0.0 && jet.d2.norm() <= 1e-14, "{j}");
        }
        // and the re-fit of a uniform piece has no speed error to sample
        assert!(speed_error(&knots) <= 1e-14);
    }
}
