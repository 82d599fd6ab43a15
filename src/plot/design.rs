//! `mpcc design`'s picture.

use super::err;
use crate::error::FormatError;
use plotters::prelude::*;

/// `mpcc design`'s picture: the (α, α̃) plane with Theorem 1's boundary (α̃ = λ2, α = 1 − λ1),
/// Assumption 3's at the start (α̃ at the first block's largest drop; and, for the start inside
/// B_α̃, α̃ = V_0 and α at its least), the window shaded, the configured point and the suggestion
/// marked; with a scale scan, a second panel of window A's α̃ range over P's scale.
pub fn design(file: &std::path::Path, r: &crate::stability::design::DesignReport) -> Result<(), FormatError> {
    crate::io::with_temporary(file, |tmp| design_to(tmp, r))
}

fn design_to(file: &std::path::Path, r: &crate::stability::design::DesignReport) -> Result<(), FormatError> {
    let wide = !r.scale_scan.is_empty();
    let root = SVGBackend::new(file, (if wide { 1400 } else { 800 }, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(err(file))?;
    let (left, right) = if wide { root.split_horizontally(800) } else { (root.clone(), root.clone()) };
    let drop = r.start_drop();
    let mut ys: Vec<f64> = vec![r.lambda2, drop, r.v_start, r.configured.1];
    ys.extend(r.suggestion.iter().map(|s| s.alpha_tilde));
    let positive: Vec<f64> = ys.iter().copied().filter(|v| *v > 0.0 && v.is_finite()).collect();
    let y0 = positive.iter().copied().fold(f64::INFINITY, f64::min) / 4.0;
    let y1 = positive.iter().copied().fold(0.0, f64::max) * 4.0;
    let clamp = |v: f64| v.clamp(y0, y1);
    let mut chart = ChartBuilder::on(&left)
        .caption("stability parameters: Theorem 1 and Assumption 3 at the start", ("sans-serif", 18))
        .margin(16)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, (y0..y1).log_scale())
        .map_err(err(file))?;
    chart.configure_mesh().x_desc("α of (19)").y_desc("α̃ of (19)").draw().map_err(err(file))?;
    let green = RGBColor(0, 150, 60);
    for w in &r.windows {
        let rect = [(w.alpha.0, clamp(w.alpha_tilde.0)), (w.alpha.1, clamp(w.alpha_tilde.1))];
        chart.draw_series(std::iter::once(Rectangle::new(rect, green.mix(0.2).filled()))).map_err(err(file))?;
    }
    let alpha_max = (1.0 - r.lambda1).clamp(0.0, 1.0);
    chart
        .draw_series(LineSeries::new(
            vec![(0.0, clamp(r.lambda2)), (alpha_max, clamp(r.lambda2)), (alpha_max, y1)],
            BLUE.stroke_width(2),
        ))
        .map_err(err(file))?
        .label("Theorem 1: α̃ > λ2, α < 1 − λ1")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    let b_alpha = (1.0 - drop / r.v_start).clamp(0.0, 1.0);
    chart
        .draw_series(LineSeries::new(vec![(0.0, clamp(drop)), (1.0, clamp(drop))], RED.stroke_width(2)))
        .map_err(err(file))?
        .label("Assumption 3 at the start: α̃ ≤ the first block's largest drop")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            vec![(b_alpha, y1), (b_alpha, clamp(r.v_start)), (1.0, clamp(r.v_start))],
            RED.stroke_width(1),
        ))
        .map_err(err(file))?
        .label("… or α̃ ≥ V_0 = p|θs| with α ≥ 1 − drop / V_0")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(1)));
    chart
        .draw_series(std::iter::once(Cross::new((r.configured.0, clamp(r.configured.1)), 7, BLACK.stroke_width(2))))
        .map_err(err(file))?
        .label(format!("configured (α, α̃) = ({}, {})", r.configured.0, crate::error::show(r.configured.1)))
        .legend(|(x, y)| Cross::new((x + 10, y), 6, BLACK.stroke_width(2)));
    if let Some(s) = &r.suggestion {
        chart
            .draw_series(std::iter::once(Circle::new((s.alpha, clamp(s.alpha_tilde)), 7, green.filled())))
            .map_err(err(file))?
            .label(format!("suggested ({:.3}, {:.4})", s.alpha, s.alpha_tilde))
            .legend(move |(x, y)| Circle::new((x + 10, y), 6, green.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err(file))?;
    if wide {
        let s0 = r.scale_scan.first().map_or(1.0, |p| p.scale);
        let s1 = r.scale_scan.last().map_or(10.0, |p| p.scale).max(s0 * 1.0001);
        let lo =
            r.scale_scan.iter().map(|p| p.lambda2).filter(|v| *v > 0.0).fold(f64::INFINITY, f64::min).min(drop) / 4.0;
        let hi = r.scale_scan.iter().map(|p| p.lambda2).fold(drop, f64::max) * 4.0;
        let (lo, hi) = if lo.is_finite() && lo > 0.0 { (lo, hi) } else { (drop / 100.0, drop * 4.0) };
        let mut scan = ChartBuilder::on(&right)
            .caption("window A's α̃ range over P = s·P", ("sans-serif", 18))
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((s0..s1).log_scale(), (lo..hi).log_scale())
            .map_err(err(file))?;
        scan.configure_mesh().x_desc("scale s of P").y_desc("α̃").draw().map_err(err(file))?;
        for p in r.scale_scan.iter().filter_map(|p| p.alpha_tilde.map(|a| (p.scale, a))) {
            let (s, (a0, a1)) = p;
            scan.draw_series(std::iter::once(Rectangle::new(
                [(s / 1.03, a0.clamp(lo, hi)), (s * 1.03, a1.clamp(lo, hi))],
                green.mix(0.3).filled(),
            )))
            .map_err(err(file))?;
        }
        scan.draw_series(LineSeries::new(
            r.scale_scan.iter().map(|p| (p.scale, p.lambda2.clamp(lo, hi))),
            BLUE.stroke_width(2),
        ))
        .map_err(err(file))?
        .label("λ2 (Theorem 1's lower end)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        scan.draw_series(LineSeries::new(
            vec![(s0, drop.clamp(lo, hi)), (s1, drop.clamp(lo, hi))],
            RED.stroke_width(2),
        ))
        .map_err(err(file))?
        .label("the necessary condition's D (the upper end)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        scan.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err(file))?;
    }
    root.present().map_err(err(file))
}
