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
//! # std::fs::remove_dir_all(&dir).unwrap();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::error::FormatError;
use crate::path::Path;
use crate::simulation::StepRecord;
use plotters::prelude::*;

mod design;
pub use design::design;

/// One labelled closed-loop trace.
#[derive(Debug, Clone)]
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

/// Height of the legend row above every chart, px: legends sit outside the plotting area, so
/// that they never cover data.
const LEGEND_HEIGHT: u32 = 26;

/// The legend as one row of (line sample, label) entries in `strip`.
fn legend_row(
    file: &std::path::Path,
    strip: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    entries: &[(String, RGBColor)],
) -> Result<(), FormatError> {
    legend_row_marked(file, strip, &entries.iter().map(|(l, c)| (l.clone(), *c, false)).collect::<Vec<_>>())
}

/// [`legend_row`] with a cross instead of a line sample where the flag is set.
fn legend_row_marked(
    file: &std::path::Path,
    strip: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    entries: &[(String, RGBColor, bool)],
) -> Result<(), FormatError> {
    let font: TextStyle = ("sans-serif", 13).into_font().into();
    let (mut x, y) = (70, (LEGEND_HEIGHT / 2) as i32);
    for (label, c, cross) in entries {
        let (w, _) = strip.estimate_text_size(label, &font).map_err(err(file))?;
        if *cross {
            strip.draw(&Cross::new((x + 12, y), 5, c.stroke_width(1))).map_err(err(file))?;
        } else {
            strip.draw(&PathElement::new([(x, y), (x + 24, y)], c.stroke_width(2))).map_err(err(file))?;
        }
        strip.draw(&Text::new(label.clone(), (x + 30, y - 7), font.clone())).map_err(err(file))?;
        x += 30 + w as i32 + 28;
    }
    Ok(())
}

/// Tick labels for an axis over [lo, hi]: as many decimals as the tick step needs (plotters puts
/// about ten ticks on an axis), and never "-0.0".
fn axis_format(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let step = ((hi - lo).abs() / 10.0).max(1e-300);
    let decimals = (-step.log10().floor()).clamp(0.0, 12.0) as usize;
    move |v: &f64| {
        let s = format!("{v:.decimals$}");
        if s.trim_start_matches('-').bytes().all(|b| b == b'0' || b == b'.') {
            s.trim_start_matches('-').to_string()
        } else {
            s
        }
    }
}

/// Renders [`contour`] into `file`.
fn contour_to(file: &std::path::Path, title: &str, path: &dyn Path, traces: &[Trace]) -> Result<(), FormatError> {
    let root = SVGBackend::new(file, (1200, 580)).into_drawing_area();
    root.fill(&WHITE).map_err(err(file))?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(err(file))?;
    let (strip, body) = root.split_vertically(LEGEND_HEIGHT);
    let mut entries = vec![("desired path".to_string(), BLACK)];
    entries.extend(traces.iter().enumerate().map(|(i, t)| (t.label.clone(), COLOURS[i % COLOURS.len()])));
    legend_row(file, &strip, &entries)?;
    let (left, right) = body.split_horizontally(640);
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
        let (fx, fy) = (axis_format(xc - half, xc + half), axis_format(yc - half, yc + half));
        chart
            .configure_mesh()
            .x_desc("x (mm)")
            .y_desc("y (mm)")
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .draw()
            .map_err(err(file))?;
        chart.draw_series(LineSeries::new(desired.iter().copied(), BLACK.stroke_width(2))).map_err(err(file))?;
        for (i, t) in traces.iter().enumerate() {
            let c = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(t.log.iter().map(|r| (r.position[0], r.position[1])), c.stroke_width(1)))
                .map_err(err(file))?;
        }
    }
    root.present().map_err(err(file))
}

/// One line of a [`Panel`].
struct Series {
    label: String,
    colour: RGBColor,
    points: Vec<(f64, f64)>,
}

/// One chart against time, with its own y-range fitted to its data and its own legend row.
struct Panel {
    caption: String,
    series: Vec<Series>,
}

/// Panels stacked vertically on a common time axis.
fn panels_to(file: &std::path::Path, title: &str, y_desc: &str, panels: &[Panel]) -> Result<(), FormatError> {
    let height = 50 + 320 * panels.len().max(1) as u32;
    let root = SVGBackend::new(file, (900, height)).into_drawing_area();
    root.fill(&WHITE).map_err(err(file))?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(err(file))?;
    let t1 = panels.iter().flat_map(|p| &p.series).flat_map(|s| s.points.last()).map(|p| p.0).fold(1e-3, f64::max);
    let fx = axis_format(0.0, t1);
    for (area, panel) in root.split_evenly((panels.len().max(1), 1)).iter().zip(panels) {
        let (strip, body) = area.split_vertically(LEGEND_HEIGHT);
        let entries: Vec<(String, RGBColor)> = panel.series.iter().map(|s| (s.label.clone(), s.colour)).collect();
        legend_row(file, &strip, &entries)?;
        let (_, (v0, v1)) = bounds(panel.series.iter().flat_map(|s| s.points.iter().copied()));
        let (v0, v1) = if v0.is_finite() && v1.is_finite() {
            let pad = 0.05 * (v1 - v0).max(1e-12 * v1.abs().max(1e-300));
            (v0 - pad, v1 + pad)
        } else {
            (-1.0, 1.0) // nothing finite to draw: an empty chart, not an error
        };
        let mut chart = ChartBuilder::on(&body)
            .caption(&panel.caption, ("sans-serif", 15))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t1, v0..v1)
            .map_err(err(file))?;
        let fy = axis_format(v0, v1);
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(y_desc)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .draw()
            .map_err(err(file))?;
        for s in &panel.series {
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), s.colour.stroke_width(1)))
                .map_err(err(file))?;
        }
    }
    root.present().map_err(err(file))
}

/// The contour: desired path and the traces (left, equal axes), and a zoomed panel around the
/// point of the largest contouring error of the first trace (right); the legend above both.
pub fn contour(file: &std::path::Path, title: &str, path: &dyn Path, traces: &[Trace]) -> Result<(), FormatError> {
    crate::io::with_temporary(file, |tmp| contour_to(tmp, title, path, traces))
}

/// Trace `i`'s `value` against time, in its colour.
fn trace_series(i: usize, t: &Trace, value: impl Fn(&StepRecord) -> f64) -> Series {
    Series {
        label: t.label.clone(),
        colour: COLOURS[i % COLOURS.len()],
        points: t.log.iter().map(|r| (r.t, value(r))).collect(),
    }
}

/// One quantity of the traces against time, all in one chart.
pub fn time_series(
    file: &std::path::Path,
    title: &str,
    y_desc: &str,
    traces: &[Trace],
    value: impl Fn(&StepRecord) -> f64,
) -> Result<(), FormatError> {
    let series = traces.iter().enumerate().map(|(i, t)| trace_series(i, t, &value)).collect();
    let panel = Panel { caption: String::new(), series };
    crate::io::with_temporary(file, |tmp| panels_to(tmp, title, y_desc, &[panel]))
}

/// One quantity of the traces against time, one panel per trace with its own scale (so that a
/// trace a hundred times smaller than another is not a flat line beside it).
pub fn time_series_panels(
    file: &std::path::Path,
    title: &str,
    y_desc: &str,
    traces: &[Trace],
    value: impl Fn(&StepRecord) -> f64,
) -> Result<(), FormatError> {
    let panels: Vec<Panel> = traces
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let series = trace_series(i, t, &value);
            let peak = series.points.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
            let decimals = (2.0 - peak.log10().floor()).clamp(0.0, 15.0) as usize; // three digits
            Panel { caption: format!("{}: largest magnitude {peak:.decimals$}", t.label), series: vec![series] }
        })
        .collect();
    crate::io::with_temporary(file, |tmp| panels_to(tmp, title, y_desc, &panels))
}

/// The files [`run_pictures`] writes into its folder, in the order it returns them.
pub const RUN_PICTURE_FILES: [&str; 4] = ["contour.svg", "contour_error.svg", "path_speed.svg", "currents.svg"];

/// The four pictures of a set of runs: contour, contouring error (a panel per run), path speed,
/// motor currents (a panel per run).
pub fn run_pictures(
    dir: &std::path::Path,
    title: &str,
    path: &dyn Path,
    traces: &[Trace],
    ts: f64,
) -> Result<Vec<std::path::PathBuf>, FormatError> {
    let files: Vec<std::path::PathBuf> = RUN_PICTURE_FILES.iter().map(|f| dir.join(f)).collect();
    contour(&files[0], title, path, traces)?;
    time_series_panels(&files[1], "true contouring error ε^c of (3), signed as in (3)", "ε^c (mm)", traces, |r| {
        r.ec_true
    })?;
    time_series(&files[2], "path speed v/Ts", "speed (mm/s)", traces, |r| r.v / ts)?;
    let currents: Vec<Panel> = traces
        .iter()
        .map(|t| Panel {
            caption: t.label.clone(),
            series: (0..2)
                .map(|axis| Series {
                    label: format!("i_{} (motor {})", ["x", "y"][axis], ["x", "y"][axis]),
                    colour: COLOURS[axis],
                    points: t.log.iter().map(|r| (r.t, r.u[axis])).collect(),
                })
                .collect(),
        })
        .collect();
    crate::io::with_temporary(&files[3], |tmp| panels_to(tmp, "motor currents", "current (A)", &currents))?;
    Ok(files)
}

/// The trade-off: max contouring error (log scale) against traversal time, one point per
/// completed run. The non-dominated front is drawn as a line through its points, which are
/// numbered in order of time and listed beside the plot with their settings (labels on the plot
/// itself would overlap); Table III's settings are ringed. An error names the file if there is no
/// point to draw.
pub fn pareto(file: &std::path::Path, points: &[crate::study::TradeOff]) -> Result<(), FormatError> {
    if points.is_empty() {
        return Err(FormatError::new(file.display().to_string(), "no run completed: nothing to draw"));
    }
    crate::io::with_temporary(file, |tmp| pareto_to(tmp, points))
}

/// Most front points listed beside [`pareto`]'s plot; the rest are numbered on it only.
const FRONT_LISTED: usize = 30;

/// Renders [`pareto`] into `file`.
fn pareto_to(file: &std::path::Path, points: &[crate::study::TradeOff]) -> Result<(), FormatError> {
    let root = SVGBackend::new(file, (1200, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err(file))?;
    let (plot, list) = root.split_horizontally(880);
    let ((t0, t1), (e0, e1)) = bounds(points.iter().map(|p| (p.time, p.error.max(1e-6))));
    let mut chart = ChartBuilder::on(&plot)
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
    let at = |p: &crate::study::TradeOff| (p.time, p.error.max(1e-6));
    let mut front: Vec<&crate::study::TradeOff> = points.iter().filter(|p| p.on_front).collect();
    front.sort_by(|a, b| a.time.total_cmp(&b.time));
    chart
        .draw_series(LineSeries::new(front.iter().map(|p| at(p)), RED.stroke_width(2)))
        .map_err(err(file))?
        .label("non-dominated front")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    chart
        .draw_series(points.iter().filter(|p| !p.on_front).map(|p| Circle::new(at(p), 4, BLUE.stroke_width(1))))
        .map_err(err(file))?
        .label("dominated run")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, BLUE.stroke_width(1)));
    chart
        .draw_series(front.iter().map(|p| Circle::new(at(p), 5, RED.filled())))
        .map_err(err(file))?
        .label("run on the front (numbered, listed on the right)")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, RED.filled()));
    chart
        .draw_series(points.iter().filter(|p| p.table3).map(|p| Circle::new(at(p), 9, BLACK.stroke_width(2))))
        .map_err(err(file))?
        .label("Table III setting")
        .legend(|(x, y)| Circle::new((x + 10, y), 7, BLACK.stroke_width(2)));
    chart
        // beside the marker, not on it
        .draw_series(
            front
                .iter()
                .enumerate()
                .map(|(i, p)| EmptyElement::at(at(p)) + Text::new(format!("{}", i + 1), (7, -15), ("sans-serif", 12))),
        )
        .map_err(err(file))?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err(file))?;
    let line = |i: usize| 40 + 17 * i as i32;
    list.draw(&Text::new("front: (q_c, q_θ, v_max): T (s), max ε^c (mm)", (0, line(0)), ("sans-serif", 13)))
        .map_err(err(file))?;
    for (i, p) in front.iter().take(FRONT_LISTED).enumerate() {
        let (c, t, v) = p.setting;
        let text = format!("{}: ({c}, {t}, {v}): {:.3}, {:.4}", i + 1, p.time, p.error);
        list.draw(&Text::new(text, (0, line(i + 1)), ("sans-serif", 12))).map_err(err(file))?;
    }
    if front.len() > FRONT_LISTED {
        let more = format!("… and {} more (sweep.csv, on_front)", front.len() - FRONT_LISTED);
        list.draw(&Text::new(more, (0, line(FRONT_LISTED + 1)), ("sans-serif", 12))).map_err(err(file))?;
    }
    root.present().map_err(err(file))
}

/// One series of [`block_norms`]: label, points (t, value), and whether it is a bound (drawn as
/// crosses) or a measured value (a line with dots).
#[derive(Debug, Clone)]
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
    let root = SVGBackend::new(file, (900, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(err(file))?;
    let ((t0, t1), (v0, v1)) = bounds(series.iter().flat_map(|s| s.points.iter().copied()));
    if !(t0.is_finite() && t1.is_finite() && v0.is_finite() && v1.is_finite()) {
        return Err(FormatError::new(file.display().to_string(), "no blocks to draw"));
    }
    let root = root.titled(title, ("sans-serif", 18)).map_err(err(file))?;
    let (strip, body) = root.split_vertically(LEGEND_HEIGHT);
    let entries: Vec<(String, RGBColor, bool)> =
        series.iter().enumerate().map(|(i, s)| (s.label.clone(), COLOURS[i % COLOURS.len()], s.bound)).collect();
    legend_row_marked(file, &strip, &entries)?;
    let pad = 0.05 * (v1 - v0).max(1e-9);
    let (x0, x1, y0, y1) = (t0 - 0.02, t1 + 0.02, v0 - pad, v1 + pad);
    let mut chart = ChartBuilder::on(&body)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err(file))?;
    let (fx, fy) = (axis_format(x0, x1), axis_format(y0, y1));
    chart
        .configure_mesh()
        .x_desc("time of the block start lN (s)")
        .y_desc("‖ξ̃, θ‖_V")
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .draw()
        .map_err(err(file))?;
    for (i, s) in series.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        if s.bound {
            chart
                .draw_series(s.points.iter().map(|&(t, v)| Cross::new((t, v), 5, c.stroke_width(1))))
                .map_err(err(file))?;
        } else {
            chart.draw_series(LineSeries::new(s.points.iter().copied(), c.stroke_width(2))).map_err(err(file))?;
            chart.draw_series(s.points.iter().map(|&(t, v)| Circle::new((t, v), 3, c.filled()))).map_err(err(file))?;
        }
    }
    root.present().map_err(err(file))
}
