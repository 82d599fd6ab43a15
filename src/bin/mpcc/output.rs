//! Errors, files and progress of the command line.

use mpcc::error::{ConfigError, FormatError, OutOfRange, SetupError};
use mpcc::simulation::Step;
use std::path::Path;

/// Everything that ends a command with exit code 2.
#[derive(Debug, thiserror::Error)]
pub(crate) enum CliError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Setup(#[from] SetupError),
    #[error(transparent)]
    Format(#[from] FormatError),
    #[error(transparent)]
    Input(#[from] OutOfRange),
    #[error(transparent)]
    Step(#[from] mpcc::export::StepBeyondRun),
    #[error("{0}")]
    Run(String),
    /// Writing the command's output failed (a full device, a closed descriptor); a closed pipe
    /// is told apart by [`CliError::is_broken_pipe`].
    #[error("cannot write the output: {0}")]
    Output(#[source] std::io::Error),
}

impl CliError {
    /// Whether stdout's reader went away (`mpcc … | head`): the command ends quietly.
    pub(crate) fn is_broken_pipe(&self) -> bool {
        matches!(self, CliError::Output(e) if e.kind() == std::io::ErrorKind::BrokenPipe)
    }
}

/// Writes to stdout; an error is the command's.
pub(crate) fn out(args: std::fmt::Arguments<'_>) -> Result<(), CliError> {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    o.write_fmt(args).and_then(|()| o.flush()).map_err(CliError::Output)
}

/// Writes to stderr, ignoring a failure (stderr is where failures would be told).
pub(crate) fn err(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let _ = std::io::stderr().lock().write_fmt(args);
}

/// Writes `text` to `file` atomically (a failure leaves any earlier file as it was).
pub(crate) fn write(file: &Path, text: &str) -> Result<(), CliError> {
    Ok(mpcc::io::write_atomic(file, text.as_bytes())?)
}

/// Makes the output folder `dir`, or says why it cannot be one.
pub(crate) fn output_dir(dir: &Path) -> Result<(), CliError> {
    Ok(mpcc::io::output_dir(dir)?)
}

/// Progress on stderr: a bar when stderr is a terminal, otherwise a plain line at each quarter.
pub(crate) struct Progress {
    bar: Option<indicatif::ProgressBar>,
    label: String,
    quarter: usize,
    quiet: bool,
    /// When the last plain line was printed (None before the first).
    last: Option<std::time::Instant>,
}

/// The longest a plain progress report stays silent, s: a run of many steps says where it is
/// between its quarters.
const PROGRESS_EVERY: f64 = 5.0;

impl Progress {
    pub(crate) fn new(multi: Option<&indicatif::MultiProgress>, label: &str, quiet: bool) -> Self {
        use std::io::IsTerminal;
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(1000);
            let style = indicatif::ProgressStyle::with_template("{prefix:>18} [{bar:40}] {percent:>3}% {msg}")
                .map(|s| s.progress_chars("=> "))
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
            b.set_style(style);
            b.set_prefix(label.to_string());
            match multi {
                Some(m) => m.add(b),
                None => b,
            }
        });
        Progress { bar, label: label.to_string(), quarter: 0, quiet, last: None }
    }

    pub(crate) fn update(&mut self, step: &Step<'_, '_>) {
        let (k, fraction) = (step.k, step.progress);
        if let Some(b) = &self.bar {
            b.set_position((fraction * 1000.0) as u64);
            b.set_message(format!("k = {k}"));
        } else if !self.quiet {
            // a first line at once, then each quarter, and at least every PROGRESS_EVERY seconds
            if self.last.is_none() {
                errln!("{}: started (k = {k})", self.label);
                self.last = Some(std::time::Instant::now());
            }
            while fraction * 4.0 >= (self.quarter + 1) as f64 && self.quarter < 4 {
                self.quarter += 1;
                errln!("{}: {}% of the path at k = {k}", self.label, self.quarter * 25);
                self.last = Some(std::time::Instant::now());
            }
            if self.last.is_some_and(|t| t.elapsed().as_secs_f64() >= PROGRESS_EVERY) {
                errln!("{}: {:.1}% of the path at k = {k}", self.label, fraction * 100.0);
                self.last = Some(std::time::Instant::now());
            }
        }
    }

    pub(crate) fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }
}
