//! `mpcc sweep`: a grid or one share of it, and `mpcc sweep merge` of the shares.

use crate::output::{output_dir, write, CliError};
use mpcc::study::{Shard, SweepGrid};
use std::path::PathBuf;

pub(crate) fn sweep(grid: SweepGrid, shard: Shard, out: PathBuf, quiet: bool) -> Result<bool, CliError> {
    let total = grid.settings()?.len();
    output_dir(&out)?;
    let share = (0..total).filter(|&i| shard.holds(i)).count();
    let bar = {
        use std::io::IsTerminal;
        (!quiet && std::io::stderr().is_terminal()).then(|| indicatif::ProgressBar::new(share as u64))
    };
    let points = mpcc::study::sweep(&grid, shard, &|done, total| {
        if let Some(b) = &bar {
            b.set_position(done as u64);
        } else if !quiet {
            errln!("sweep: run {done}/{total} done");
        }
    })?;
    if let Some(b) = &bar {
        b.finish();
    }
    outln!(
        "{:>6} {:>8} {:>8} {:>6} {:>10} {:>12} {:>10} {:>16} {:>6}",
        "point",
        "q_c",
        "q_θ",
        "v_max",
        "T (s)",
        "max ε^c mm",
        "lost at",
        "QCQP s/f/inf",
        "front"
    );
    let csv = mpcc::study::sweep_csv(&points);
    let front: Vec<bool> = csv.lines().skip(1).map(|l| l.ends_with(",true")).collect();
    for (p, on) in points.iter().zip(front) {
        let s = &p.result.summary;
        let tshow = s.traversal_time.map_or("—".to_string(), |x| format!("{x:.3}"));
        let lost = s.path_lost_at.map_or(String::new(), |k| k.to_string());
        let qcqp = format!("{}/{}/{}", s.qcqp_solves, s.qcqp_failures, s.qcqp_infeasible);
        let show = mpcc::error::show;
        outln!(
            "{:>6} {:>8} {:>8} {:>6} {tshow:>10} {:>12.4} {lost:>10} {qcqp:>16} {:>6}",
            p.point,
            show(p.q_c),
            show(p.q_theta),
            show(p.v_max),
            s.max_contour_error,
            if on { "yes" } else { "" }
        );
    }
    let file = out.join("sweep.csv");
    write(&file, &csv)?;
    if shard != Shard::WHOLE {
        // a share's front is its own: the picture waits for `mpcc sweep merge`
        outln!("share {}/{} of {total} points written to {}", shard.index, shard.count, file.display());
        return Ok(points.iter().any(|p| p.result.summary.traversal_time.is_some()));
    }
    picture(&csv, &out, &file)
}

/// `mpcc sweep merge DIR…`: the shares' sweep.csv joined into OUT/sweep.csv and OUT/pareto.svg.
pub(crate) fn merge(dirs: Vec<PathBuf>, out: PathBuf) -> Result<bool, CliError> {
    let mut shares = Vec::with_capacity(dirs.len());
    for d in &dirs {
        let f = d.join("sweep.csv");
        let text = mpcc::io::read_text(&f, mpcc::io::MAX_DATA_BYTES)?;
        shares.push((f.display().to_string(), text));
    }
    let csv = mpcc::study::merge_sweep_csv(&shares)?;
    output_dir(&out)?;
    let file = out.join("sweep.csv");
    crate::commands::refuse_overwriting_inputs(
        std::slice::from_ref(&file),
        &dirs.iter().map(|d| d.join("sweep.csv")).collect::<Vec<_>>(),
    )?;
    write(&file, &csv)?;
    outln!("{} shares, {} points", dirs.len(), csv.lines().count() - 1);
    picture(&csv, &out, &file)
}

/// The Pareto picture of a whole grid's sweep.csv.
fn picture(csv: &str, out: &std::path::Path, file: &std::path::Path) -> Result<bool, CliError> {
    let points = mpcc::study::trade_offs(csv);
    if points.is_empty() {
        outln!("no run completed: {} written, no Pareto picture", file.display());
        return Ok(false);
    }
    let svg = out.join("pareto.svg");
    mpcc::plot::pareto(&svg, &points)?;
    outln!("written to {} and {}", file.display(), svg.display());
    Ok(true)
}
