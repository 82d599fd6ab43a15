//! `mpcc conformance`: the per-equation vectors of spec/conformance.md.

use crate::args::ConformanceAction;
use crate::output::CliError;
use mpcc::conformance::{check_dir, read, vectors, write, write_answers, TestVector};

fn the_vectors(from: Option<&std::path::PathBuf>) -> Result<Vec<TestVector>, CliError> {
    Ok(match from {
        Some(dir) => read(dir)?,
        None => vectors()?,
    })
}

pub(crate) fn run(action: ConformanceAction, quiet: bool) -> Result<bool, CliError> {
    match action {
        ConformanceAction::Write { dir } => {
            let v = vectors()?;
            write(&dir, &v)?;
            outln!("{} vectors written to {}", v.len(), dir.display());
            Ok(true)
        }
        ConformanceAction::Answers { dir } => {
            let v = vectors()?;
            write_answers(&dir, &v)?;
            outln!("mpcc's answers to {} vectors written to {}", v.len(), dir.display());
            Ok(true)
        }
        ConformanceAction::Check { dir, vectors: from, allow_extra, json } => {
            let v = the_vectors(from.as_ref())?;
            let found = check_dir(&v, &dir, allow_extra)?;
            let (results, unanswered) = (&found.results, &found.unanswered);
            let failed = results.iter().filter(|r| !r.pass).count();
            let ok = found.pass(allow_extra);
            if json {
                let report = serde_json::json!({
                    "pass": ok, "answered": results.len(), "failed": failed,
                    "unanswered": unanswered, "unrecognised": found.unrecognised,
                    "allow_extra": allow_extra, "vectors": results,
                });
                outln!("{}", serde_json::to_string_pretty(&report).unwrap_or_default());
                return Ok(ok);
            }
            for r in results {
                if quiet && r.pass {
                    continue;
                }
                outln!("{} {} ({})", if r.pass { "pass" } else { "FAIL" }, r.name, r.equation);
                if !r.unexpected.is_empty() {
                    outln!("    keys no output of this vector has: {}", r.unexpected.join(", "));
                }
                for o in r.outputs.iter().filter(|o| !quiet || !o.pass) {
                    let verdict = if o.pass { "ok  " } else { "MISS" };
                    let what = match &o.note {
                        Some(n) => format!("{}{}: {n}", o.output, o.at),
                        None => format!(
                            "{}{}: |answer - expected| = {:.3e}, allowed {:.3e}",
                            o.output, o.at, o.worst_miss, o.allowed
                        ),
                    };
                    outln!("    {verdict} {what}");
                }
            }
            if !unanswered.is_empty() && !quiet {
                outln!("not answered ({}): {}", unanswered.len(), unanswered.join(", "));
            }
            if !found.unrecognised.is_empty() {
                outln!(
                    "files that answer no vector ({}{}): {}",
                    found.unrecognised.len(),
                    if allow_extra { ", allowed" } else { "" },
                    found.unrecognised.join(", ")
                );
            }
            outln!(
                "{}: {} answered, {} passed, {} failed, {} not answered, {} unrecognised files",
                if ok { "PASS" } else { "FAIL" },
                results.len(),
                results.len() - failed,
                failed,
                unanswered.len(),
                found.unrecognised.len()
            );
            Ok(ok)
        }
    }
}
