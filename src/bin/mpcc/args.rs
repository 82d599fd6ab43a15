//! The command line's arguments (clap).

use clap::{Parser, Subcommand, ValueEnum};
use mpcc::{BackendKind, Discretisation};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "mpcc",
    version,
    about = "Model Predictive Contouring Control (Lam, Manzie, Good, CDC 2010)",
    after_help = "Exit codes: 0 success; 1 a negative verdict (audit FAIL, compare MISMATCH, a run that does not complete); 2 an error (bad input, unreadable or unwritable files)."
)]
pub(crate) struct Cli {
    /// Print only the essential result lines.
    #[arg(long, global = true)]
    pub(crate) quiet: bool,
    #[command(subcommand)]
    pub(crate) command: Command,
}

/// `--backend`.
#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Backend {
    /// Clarabel on the sparse staged QP (the reference).
    Clarabel,
    /// The Riccati interior-point method (real time).
    Riccati,
}

impl From<Backend> for BackendKind {
    fn from(b: Backend) -> Self {
        match b {
            Backend::Clarabel => BackendKind::Clarabel,
            Backend::Riccati => BackendKind::Riccati,
        }
    }
}

/// `--discretisation`.
#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Disc {
    /// Exact zero-order hold.
    Zoh,
    /// Forward Euler, (33) as printed (unstable, errata E1b).
    Euler,
}

impl From<Disc> for Discretisation {
    fn from(d: Disc) -> Self {
        match d {
            Disc::Zoh => Discretisation::Zoh,
            Disc::Euler => Discretisation::Euler,
        }
    }
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// Reproduce Table III: both weight settings on the reference contour, side by side with the paper.
    ///
    /// Example: mpcc reproduce --out out
    Reproduce {
        /// Directory for the trajectories (golden CSV format).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Run the plain LTV QP (14) without the contraction constraint (20).
        #[arg(long)]
        no_contraction: bool,
        /// Discretisation of model and plant.
        #[arg(long, value_enum, default_value = "zoh")]
        discretisation: Disc,
        /// QP backend.
        #[arg(long, value_enum, default_value = "clarabel")]
        backend: Backend,
        /// Write the trajectories into golden/ as the new baselines.
        #[arg(long)]
        bless: bool,
    },
    /// Find the v_max at which the (10, 10) run takes the paper's 0.759 s.
    ///
    /// Example: mpcc calibrate --lo 0.15 --hi 0.3
    Calibrate {
        /// Lower end of the bracket, mm per sample.
        #[arg(long, default_value_t = 0.15, allow_negative_numbers = true)]
        lo: f64,
        /// Upper end of the bracket, mm per sample.
        #[arg(long, default_value_t = 0.30, allow_negative_numbers = true)]
        hi: f64,
        /// Bisection steps.
        #[arg(long, default_value_t = 8, allow_negative_numbers = true, value_parser = whole_number)]
        iterations: usize,
    },
    /// Audit Theorem 1's conditions for a configuration (default: Table III's first row); exits 1 on FAIL.
    ///
    /// Example: mpcc audit --config configs/violating.toml --json
    Audit {
        /// TOML configuration (configs/*.toml); the reference (10, 10) setup if omitted.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
        /// Also run the closed loop and certify (19) at every block end (Assumption 3 along the run).
        #[arg(long)]
        simulate: bool,
    },
    /// Design the stability parameters: the (α, α̃) window in which Theorem 1 applies and (20) can
    /// be met at the start, a suggested setting with margins that `audit` passes, and the picture
    /// design.svg; exits 1 if the window is empty or the suggestion fails.
    ///
    /// Example: mpcc design --config configs/contraction_binding.toml --simulate
    Design {
        /// TOML configuration with a [controller.contraction] section (its P and p are kept, α
        /// and α̃ designed).
        #[arg(long)]
        config: PathBuf,
        /// Also run closed loops: the suggestion's, and a bisection for the largest α̃ whose run
        /// keeps every QCQP (20) feasible and (19) at every block end.
        #[arg(long)]
        simulate: bool,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
        /// Directory for design.svg.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Scan P = s·P over s from LO to HI (log-spaced) for the picture's second panel.
        #[arg(long, value_delimiter = ',', num_args = 1, allow_negative_numbers = true)]
        p_scale: Option<Vec<f64>>,
    },
    /// Time both backends on both Table III runs in this process, one core, and the Riccati
    /// backend over horizons N ∈ {10, 25, 50, 100, 200}.
    ///
    /// Example: mpcc bench
    Bench {
        /// Skip the horizon sweep.
        #[arg(long)]
        no_horizons: bool,
        /// Runs per measurement; each figure is the median over the runs, and the spread of
        /// the per-run medians is printed (the machine's speed drifts between runs).
        #[arg(long, default_value_t = 3, allow_negative_numbers = true, value_parser = whole_number)]
        repeats: usize,
        /// Print the figures as JSON (objects with backend, setting, median_ms, p99_ms, max_ms,
        /// mean_iterations, qcqp_steps, qcqp_median_ms, ratio_to_riccati, build) instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Run one closed loop from a TOML configuration and write its trajectory (golden format);
    /// exits 1 if the run does not complete.
    ///
    /// Example: mpcc simulate --config configs/circle.toml --out out
    Simulate {
        /// TOML configuration (spec/config.md).
        #[arg(long)]
        config: PathBuf,
        /// Directory for the trajectory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Write the QP (14) of step K of a configuration's closed loop as JSON (spec/config.md).
    ///
    /// Example: mpcc export-qp --config configs/table3_qc10_qt10.toml --step 100 --out qp.json
    ExportQp {
        /// TOML configuration.
        #[arg(long)]
        config: PathBuf,
        /// Time step k whose QP is written.
        #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = whole_number)]
        step: usize,
        /// Output file.
        #[arg(long, default_value = "qp.json")]
        out: PathBuf,
    },
    /// The accuracy/productivity trade-off: a grid over (q_c, q_θ) on the reference contour with
    /// §IV's contraction constraint, run on all cores; writes CSV (max contouring error vs
    /// traversal time, QCQP counts).
    ///
    /// Example: mpcc sweep --q-c 1,10,100,1000 --q-theta 0.1,1,10 --out out
    ///
    /// On a batch scheduler, one share per job (`--shard $SLURM_ARRAY_TASK_ID/8 --out share-$SLURM_ARRAY_TASK_ID`),
    /// then `mpcc sweep merge share-* --out out`.
    #[command(args_conflicts_with_subcommands = true)]
    Sweep {
        #[command(subcommand)]
        action: Option<SweepAction>,
        /// Contouring weights.
        #[arg(long, value_delimiter = ',', default_value = "1,10,100,1000", allow_negative_numbers = true)]
        q_c: Vec<f64>,
        /// Progress weights.
        #[arg(long, value_delimiter = ',', default_value = "0.1,1,10", allow_negative_numbers = true)]
        q_theta: Vec<f64>,
        /// v_max values, mm per sample (default: the v_max calibrated to Table III's traversal time, as `reproduce`).
        #[arg(long, value_delimiter = ',', default_values_t = [mpcc::reference::REFERENCE_V_MAX], allow_negative_numbers = true)]
        v_max: Vec<f64>,
        /// Run share I of N of the grid (1 <= I <= N; points i with i mod N = I - 1), for a batch
        /// scheduler's job array; `mpcc sweep merge` joins the shares.
        #[arg(long, default_value = "1/1")]
        shard: String,
        /// Directory for sweep.csv.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Run the plain LTV QP (14) without §IV's contraction constraint (20).
        #[arg(long)]
        no_contraction: bool,
    },
    /// Model mismatch and disturbances: both Table III settings under each case of
    /// spec/robustness.md (Riccati backend), as a markdown table; exits 1 if any run does not
    /// complete (the disturbance-torque case stalls short of the end by design, spec/robustness.md).
    ///
    /// Example: mpcc robustness
    Robustness,
    /// Per-equation conformance vectors (spec/conformance.md): write them, write mpcc's own
    /// answers as a template, or check another implementation's answers.
    ///
    /// Example: mpcc conformance check my_answers/
    Conformance {
        #[command(subcommand)]
        action: ConformanceAction,
    },
    /// Compare two trajectories in the golden format on the rows of equal k, and their summary
    /// metrics side by side; exits 1 on mismatch.
    ///
    /// Example: mpcc compare golden/table3_qc10_qt10.csv out/table3_qc10_qt10.csv --metrics
    Compare {
        /// Reference trajectory.
        a: PathBuf,
        /// Trajectory to check.
        b: PathBuf,
        /// One absolute tolerance for every column (default: per-column, spec/golden-format.md).
        #[arg(long, allow_negative_numbers = true)]
        tol: Option<f64>,
        /// Allowed difference in the first and in the last k.
        #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = whole_number)]
        row_tol: usize,
        /// Judge by the summary metrics instead of the trajectories (for implementations whose
        /// trajectories legitimately drift apart): traversal time within --traversal-samples
        /// samples, max |ε^c| within --contour-error-rel, final θ within δ, steps within 1.
        #[arg(long)]
        metrics: bool,
        /// Metric rule: largest traversal-time difference, in samples.
        #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
        traversal_samples: f64,
        /// Metric rule: largest relative difference of max |ε^c|.
        #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
        contour_error_rel: f64,
        /// With --metrics: the configuration whose path both runs follow, for the checks on the
        /// path (ε^c recomputed from x, y); default: the reference contour when a's header names it.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Print the whole report as JSON.
        #[arg(long)]
        json: bool,
    },
}

/// `mpcc sweep merge`.
#[derive(Subcommand)]
pub(crate) enum SweepAction {
    /// Join the sweep.csv of every share (`mpcc sweep --shard I/N`) into the file and the Pareto
    /// picture of the whole grid, as one run writes them; refuses shares that overlap, miss
    /// points or come from different grids.
    Merge {
        /// The shares' output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Directory for the merged sweep.csv and pareto.svg.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
}

/// `mpcc conformance`.
#[derive(Subcommand)]
pub(crate) enum ConformanceAction {
    /// Compute the vectors and write them as DIR/<name>.json (golden/vectors is this for the
    /// current code), with DIR/reference_waypoints.csv.
    Write {
        /// Output folder.
        #[arg(default_value = "golden/vectors")]
        dir: PathBuf,
    },
    /// Write mpcc's own answers as DIR/<name>.json: the template of an answer file.
    Answers {
        /// Output folder.
        dir: PathBuf,
    },
    /// Check the answers DIR/<name>.json of another implementation: pass or fail per vector with
    /// the size of the miss; exits 1 if any answered vector fails or none is answered.
    Check {
        /// Folder of answer files.
        dir: PathBuf,
        /// Read the vectors from this folder (default: compute them, as golden/vectors holds;
        /// about 13 s, so `--vectors golden/vectors` is the fast path).
        #[arg(long)]
        vectors: Option<PathBuf>,
        /// Pass files that answer no vector and keys that no vector expects (still reported).
        #[arg(long)]
        allow_extra: bool,
        /// Print the verdicts as JSON.
        #[arg(long)]
        json: bool,
    },
}

/// A count option: a whole number, with a message that says so for `-1` or `2.5` (clap's own
/// says "invalid digit found in string").
fn whole_number(text: &str) -> Result<usize, String> {
    text.trim().parse::<usize>().map_err(|_| format!("must be a whole number >= 0, not `{text}`"))
}
