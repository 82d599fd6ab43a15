//! SVG pictures of closed-loop runs (like the paper's Fig. 3) and of the weight sweep.
//!
//! ```
//! use mpcc::plot::{run_pictures, Trace};
//! use mpcc::reference::{reference_path, run_row, ReproduceOptions, TABLE_III};
//! let opts = ReproduceOptions { backend: mpcc::BackendKind::Riccati, ..Default::default() };
//! let run = run_row(&TABLE_III[0], &opts)?;
//! let dir = std::env::temp_dir().join(format!("mpcc-plot-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let files = run_pictures(&dir, "Table III, (10, 10)", &reference_path(), &[Trace { label: "(10, 10)".into(), log: &run.log }], 1e-3)?;
//! assert_eq!(files.len(), 4); // contour, contouring error, path speed, currents
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::error::FormatError;
use crate::path::Path;
use crate::simulation::StepRecord;
use plotters::prelude::*;

/// One labelled closed-loop trace.
pub struct Trace<'a> {
    /// Legend label, e.g. `q_c = 10, q_θ = 10`.
    pub label: String,
    /// The step log.
    pub log: &'a [StepRecord],
}

const COLOURS: [RGBColor; 4] =
    [RGBColor(214, 39, 40), RGBColor(31, 119, 180), RGBColor(44, 160, 44), RGBColor(148, 103, 189)];

fn err<E: std::fmt::Display>(file: &std::path::Path) -> impl Fn(E) -> FormatError + '_ {
    move |e| FormatError::new(file.display().to_string(), e.to_string())
}

fn bounds(pts: impl Iterator<Item = (f64, f64)>) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    ((x0, x1), (y0, y1))
}

/// Renders [`contour`] into `file`.
fn contour_to(file: &std::path::Path, title: &str, path: &dyn Path, traces: &[Trace]) -> Result<(), FormatError> {
    let root = SVGBackend::new(file, (1200, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(err(file))?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(err(file))?;
    let (left, right) = root.split_horizontally(640);
    let n = 4000;
    let desired: Vec<(f64, f64)> = (0..=n)
        .map(|i| {
            let p = path.point(path.theta_start() * (1.0 - i as f64 / n as f64)).pos;
            (p.x, p.y)
        })
        .collect();
    let ((x0, x1), (y0, y1)) = bounds(desired.iter().copied());
    let span = (x1 - x0).max(y1 - y0) * 1.08;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    // zoom window: around the worst error of the first trace
    let worst = traces.first().and_then(|t| t.log.iter().max_by(|a, b| a.ec_true.abs().total_cmp(&b.ec_true.abs())));
    let (zx, zy, zr) =
        worst.map_or((cx, cy, span / 10.0), |r| (r.position[0], r.position[1], (4.0 * r.ec_true.abs()).max(0.5)));
    for (area, (xc, yc, half), caption) in [
        (&left, (cx, cy, 0.5 * span), "contour (mm)".to_string()),
        (
            &right,
            (zx, zy, zr),
            format!("zoom at the largest error of {}", traces.first().map_or("", |t| t.label.as_str())),
        ),
    ] {
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d((xc - half)..(xc + half), (yc - half)..(yc + half))
            .map_err(err(file))?;
        chart.configure_mesh().x_desc("x (mm)").y_desc("y (mm)").draw().map_err(err(file))?;
        chart
            .draw_series(LineSeries::new(desired.iter().copied(), BLACK.stroke_width(2)))
            .map_err(err(file))?
            .label("desired path")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        for (i, t) in traces.iter().enumerate() {
            let c = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(t.log.iter().map(|r| (r.position[0], r.position[1])), c.stroke_width(1)))
                .map_err(err(file))?
                .label(t.label.clone())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(err(file))?;
    }
    root.present().map_err(err(file))
}

/// Renders [`time_series`] into `file`.
fn time_series_to(
    file: &std::path::Path,
    title: &str,
    y_desc: &str,
    traces: &[Trace],
    value: impl Fn(&StepRecord) -> f64,
) -> Result<(), FormatError> {
    let root = SVGBackend::new(file, (900, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(err(file))?;
    let t1 = traces.iter().filter_map(|t| t.log.last()).map(|r| r.t).fold(0.0, f64::max);
    let ((_, _), (v0, v1)) = bounds(traces.iter().flat_map(|t| t.log.iter().map(|r| (r.t, value(r)))));
    let pad = 0.05 * (v1 - v0).max(1e-9);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t1.max(1e-3), (v0 - pad)..(v1 + pad))
        .map_err(err(file))?;
    chart.configure_mesh().x_desc("time (s)").y_desc(y_desc).draw().map_err(err(file))?;
    for (i, t) in traces.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(t.log.iter().map(|r| (r.t, value(r))), c.stroke_width(1)))
            .map_err(err(file))?
            .label(t.label.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).draw().map_err(err(file))?;
    root.present().map_err(err(file))
}

/// The contour: desired path and the traces (left, equal axes), and a zoomed panel around the
/// point of the largest contouring error of the first trace (right).
pub fn contour(file: &std::path::Path, title: &str, path: &dyn Path, traces: &[Trace]) -> Result<(), FormatError> {
    crate::io::with_temporary(file, |tmp| contour_to(tmp, title, path, traces))
}

/// One quantity of the traces against time.
pub fn time_series(
    file: &std::path::Path,
    title: &str,
    y_desc: &str,
    traces: &[Trace],
    value: impl Fn(&StepRecord) -> f64,
) -> Result<(), FormatError> {
    crate::io::with_temporary(file, |tmp| time_series_to(tmp, title, y_desc, traces, value))
}

/// The four pictures of a set of runs: contour, contouring error, path speed, motor currents.
pub fn run_pictures(
    dir: &std::path::Path,
    title: &str,
    path: &dyn Path,
    traces: &[Trace],
    ts: f64,
) -> Result<Vec<std::path::PathBuf>, FormatError> {
    let files: Vec<std::path::PathBuf> =
        ["contour.svg", "contour_error.svg", "path_speed.svg", "currents.svg"].iter().map(|f| dir.join(f)).collect();
    contour(&files[0], title, path, traces)?;
    time_series(&files[1], "true contouring error ε^c of (3)", "ε^c (mm)", traces, |r| r.ec_true)?;
    time_series(&files[2], "path speed v/Ts", "speed (mm/s)", traces, |r| r.v / ts)?;
    let both: Vec<Trace> = traces
        .iter()
        .flat_map(|t| {
            [
                Trace { label: format!("{}: i_x", t.label), log: t.log },
                Trace { label: format!("{}: i_y", t.label), log: t.log },
            ]
        })
        .collect();
    // i_x for even entries, i_y for odd
    crate::io::with_temporary(&files[3], |cur| currents_to(cur, traces, &both))?;
    Ok(files)
}

fn currents_to(cur: &std::path::Path, traces: &[Trace], both: &[Trace]) -> Result<(), FormatError> {
    let cur = cur.to_path_buf();
    let root = SVGBackend::new(&cur, (900, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(err(&cur))?;
    let t1 = traces.iter().filter_map(|t| t.log.last()).map(|r| r.t).fold(0.0, f64::max);
    let mut chart = ChartBuilder::on(&root)
        .caption("motor currents", ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t1.max(1e-3), -1.1..1.1)
        .map_err(err(&cur))?;
    chart.configure_mesh().x_desc("time (s)").y_desc("current (A)").draw().map_err(err(&cur))?;
    for (i, t) in both.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        let axis = i % 2;
        chart
            .draw_series(LineSeries::new(t.log.iter().map(move |r| (r.t, r.u[axis])), c.stroke_width(1)))
            .map_err(err(&cur))?
            .label(t.label.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).draw().map_err(err(&cur))?;
    root.present().map_err(err(&cur))
}

/// The trade-off: max contouring error (log scale) against traversal time, one point per run,
/// the Table III settings marked; an error naming the file if there is no point to draw.
pub fn pareto(file: &std::path::Path, points: &[(f64, f64, String, bool)]) -> Result<(), FormatError> {
    if points.is_empty() {
        return Err(FormatError::new(file.display().to_string(), "no run completed: nothing to draw"));
    }
    crate::io::with_temporary(file, |tmp| pareto_to(tmp, points))
}

/// Renders [`pareto`] into `file`.
fn pareto_to(file: &std::path::Path, points: &[(f64, f64, String, bool)]) -> Result<(), FormatError> {
    let root = SVGBackend::new(file, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(err(file))?;
    let ((t0, t1), (e0, e1)) = bounds(points.iter().map(|p| (p.0, p.1)));
    let mut chart = ChartBuilder::on(&root)
        .caption("accuracy vs productivity: max contouring error against traversal time", ("sans-serif", 18))
        .margin(16)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d((t0 * 0.95)..(t1 * 1.05), ((e0 * 0.7)..(e1 * 1.4)).log_scale())
        .map_err(err(file))?;
    chart
        .configure_mesh()
        .x_desc("traversal time (s)")
        .y_desc("max contouring error (mm)")
        .draw()
        .map_err(err(file))?;
    chart
        .draw_series(
            points.iter().map(|p| {
                Circle::new((p.0, p.1), if p.3 { 7 } else { 4 }, if p.3 { RED.filled() } else { BLUE.filled() })
            }),
        )
        .map_err(err(file))?;
    chart
        .draw_series(points.iter().map(|p| Text::new(p.2.clone(), (p.0, p.1), ("sans-serif", 12))))
        .map_err(err(file))?;
    root.present().map_err(err(file))
}

/// One series of [`block_norms`]: label, points (t, value), and whether it is a bound (drawn as
/// crosses) or a measured value (a line with dots).
pub struct BlockSeries {
    /// Legend label.
    pub label: String,
    /// (t_{lN}, value) points.
    pub points: Vec<(f64, f64)>,
    /// A bound of (19) rather than a measured ‖ξ̃_{lN}, θ_{lN}‖_V.
    pub bound: bool,
}

/// The series of one run's blocks: V at each block start, and the bound of (19) that block l set
/// for (l+1)N, placed at (l+1)N.
pub fn block_series(label: &str, blocks: &[crate::simulation::BlockRecord], ts: f64, n: usize) -> [BlockSeries; 2] {
    let t = |k: usize| k as f64 * ts;
    [
        BlockSeries {
            label: format!("{label}: ‖ξ̃_lN, θ_lN‖_V"),
            points: blocks.iter().map(|b| (t(b.k), b.v_norm)).collect(),
            bound: false,
        },
        BlockSeries {
            label: format!("{label}: bound of (19) from the block before"),
            points: blocks.iter().map(|b| (t(b.k + n), b.bound)).collect(),
            bound: true,
        },
    ]
}
/// ‖ξ̃_{lN}, θ_{lN}‖_V at each block start against the bound of (19) carried over from the block
/// before (the contraction constraint at work).
pub fn block_norms(file: &std::path::Path, title: &str, series: &[BlockSeries]) -> Result<(), FormatError> {
    crate::io::with_temporary(file, |tmp| block_norms_to(tmp, title, series))
}

fn block_norms_to(file: &std::path::Path, title: &str, series: &[BlockSeries]) -> Result<(), FormatError> {
    let root = SVGBackend::new(file, (900, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(err(file))?;
    let ((t0, t1), (v0, v1)) = bounds(series.iter().flat_map(|s| s.points.iter().copied()));
    if !(t0.is_finite() && t1.is_finite() && v0.is_finite() && v1.is_finite()) {
        return Err(FormatError::new(file.display().to_string(), "no blocks to draw"));
    }
    let pad = 0.05 * (v1 - v0).max(1e-9);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d((t0 - 0.02)..(t1 + 0.02), (v0 - pad)..(v1 + pad))
        .map_err(err(file))?;
    chart.configure_mesh().x_desc("time of the block start lN (s)").y_desc("‖ξ̃, θ‖_V").draw().map_err(err(file))?;
    for (i, s) in series.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        if s.bound {
            chart
                .draw_series(s.points.iter().map(|&(t, v)| Cross::new((t, v), 5, c.stroke_width(1))))
                .map_err(err(file))?
                .label(s.label.clone())
                .legend(move |(x, y)| Cross::new((x + 10, y), 5, c.stroke_width(1)));
        } else {
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), c.stroke_width(2)))
                .map_err(err(file))?
                .label(s.label.clone())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
            chart.draw_series(s.points.iter().map(|&(t, v)| Circle::new((t, v), 3, c.filled()))).map_err(err(file))?;
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err(file))?;
    root.present().map_err(err(file))
}
