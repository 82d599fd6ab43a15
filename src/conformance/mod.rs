//! Per-equation conformance vectors (spec/conformance.md): inputs and expected outputs of single
//! equations of the paper — the models of Table II, the path (2), (3), (5)-(6), (11)-(12), the
//! QP (14), Procedure 1, Assumption 4, Lemma 1, Theorem 1 and one binding QCQP (20) — so that
//! two implementations that disagree on a closed loop can find *which* equation they disagree
//! on. [`vectors`] computes them; [`check`] judges another implementation's answers.
//!
//! ```
//! use mpcc::conformance::{check, TestVector};
//! let v: TestVector = serde_json::from_str(r#"{"schema": 1, "name": "sum", "equation": "-",
//!     "description": "1 + 2", "inputs": {"a": 1, "b": 2},
//!     "outputs": {"s": {"value": 3.0, "abs_tol": 1e-12, "rel_tol": 0.0, "why": "exact"}}}"#).unwrap();
//! let ok = check(&v, &serde_json::json!({"outputs": {"s": 3.0}}), false);
//! assert!(ok.pass);
//! let wrong = check(&v, &serde_json::json!({"outputs": {"s": 3.1}}), false);
//! assert!(!wrong.pass && (wrong.outputs[0].worst_miss - 0.1).abs() < 1e-12);
//! // a key the vector does not expect fails it, unless allowed
//! let extra = serde_json::json!({"outputs": {"s": 3.0, "t": 1.0}});
//! assert!(!check(&v, &extra, false).pass && check(&v, &extra, true).pass);
//! ```

mod vectors;

pub use vectors::all as vectors;

use crate::error::FormatError;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;

/// Version of the vector and answer files.
pub const SCHEMA_VERSION: u32 = 1;

/// One conformance vector: a file `golden/vectors/<name>.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestVector {
    /// [`SCHEMA_VERSION`].
    pub schema: u32,
    /// File stem, e.g. `model_zoh`.
    pub name: String,
    /// The paper's item, e.g. `(33), Table II`.
    pub equation: String,
    /// What is computed from what, with the conventions.
    pub description: String,
    /// The inputs (numbers, arrays of numbers, strings, objects of these).
    pub inputs: Value,
    /// The expected outputs by name.
    pub outputs: BTreeMap<String, Expected>,
}

/// An expected output with its tolerance: an answer `a` matches `e` where, element by element,
/// `|a − e| ≤ abs_tol + rel_tol·|e|`; booleans and strings must be equal, arrays of equal length.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expected {
    /// The value: a number, a boolean, or nested arrays of numbers.
    pub value: Value,
    /// Absolute tolerance.
    pub abs_tol: f64,
    /// Relative tolerance.
    pub rel_tol: f64,
    /// Why this tolerance.
    pub why: String,
}

/// The verdict on one output of a vector.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OutputResult {
    /// Output name.
    pub output: String,
    /// Whether every element is within tolerance.
    pub pass: bool,
    /// Largest |a − e| (∞ for a missing output, a wrong shape or a wrong boolean).
    pub worst_miss: f64,
    /// The tolerance at that element, abs_tol + rel_tol·|e|.
    pub allowed: f64,
    /// Where: an index path such as `[3][1]` (empty for a scalar).
    pub at: String,
    /// What went wrong when it is not a number's miss.
    pub note: Option<String>,
}

/// The verdict on one vector.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VectorResult {
    /// Vector name.
    pub name: String,
    /// The paper's item.
    pub equation: String,
    /// True when every output passes and the answer has no key the vector does not expect.
    pub pass: bool,
    /// Per output.
    pub outputs: Vec<OutputResult>,
    /// Keys of the answer that the vector does not expect: outputs it has no such name for
    /// (`outputs.<key>`, e.g. a misspelt output, whose expected name is then missing) and top-level
    /// keys other than `schema`, `name`, `outputs`. They fail the vector (unless allowed).
    pub unexpected: Vec<String>,
}

/// Compares `answer` (`{"outputs": {name: value}}`, a value also accepted as `{"value": …}`)
/// with the expected outputs of `v`; a key it does not expect fails the vector unless
/// `allow_extra`.
pub fn check(v: &TestVector, answer: &Value, allow_extra: bool) -> VectorResult {
    let given = answer.get("outputs");
    let outputs: Vec<OutputResult> = v
        .outputs
        .iter()
        .map(|(name, exp)| {
            let got = given.and_then(|o| o.get(name)).map(|g| g.get("value").unwrap_or(g));
            let mut r = OutputResult {
                output: name.clone(),
                pass: true,
                worst_miss: 0.0,
                allowed: exp.abs_tol,
                at: String::new(),
                note: None,
            };
            match got {
                Some(g) => compare_value(&exp.value, g, exp, "", &mut r),
                None => fail(&mut r, "", "missing in the answer"),
            }
            r
        })
        .collect();
    let mut unexpected: Vec<String> = match answer.as_object() {
        Some(top) => top.keys().filter(|k| !["schema", "name", "outputs"].contains(&k.as_str())).cloned().collect(),
        None => vec!["(the answer is not a JSON object)".to_string()],
    };
    if let Some(o) = given.and_then(Value::as_object) {
        unexpected.extend(o.keys().filter(|k| !v.outputs.contains_key(*k)).map(|k| format!("outputs.{k}")));
    }
    let pass = outputs.iter().all(|o| o.pass) && (allow_extra || unexpected.is_empty());
    VectorResult { name: v.name.clone(), equation: v.equation.clone(), pass, outputs, unexpected }
}

fn fail(r: &mut OutputResult, at: &str, note: &str) {
    if r.note.is_none() {
        r.note = Some(note.to_string());
        r.at = at.to_string();
    }
    r.pass = false;
    r.worst_miss = f64::INFINITY;
}

fn compare_value(e: &Value, a: &Value, exp: &Expected, at: &str, r: &mut OutputResult) {
    match (e, a) {
        (Value::Number(en), Value::Number(an)) => {
            let (x, y) = (en.as_f64().unwrap_or(f64::NAN), an.as_f64().unwrap_or(f64::NAN));
            let miss = (x - y).abs();
            let allowed = exp.abs_tol + exp.rel_tol * x.abs();
            let miss = if miss.is_nan() { f64::INFINITY } else { miss };
            if miss > allowed {
                r.pass = false;
            }
            // report the element furthest beyond (or, when all pass, closest to) its tolerance
            if r.note.is_none()
                && (miss / allowed.max(f64::MIN_POSITIVE) > r.worst_miss / r.allowed.max(f64::MIN_POSITIVE))
            {
                r.worst_miss = miss;
                r.allowed = allowed;
                r.at = at.to_string();
            }
        }
        (Value::Bool(x), Value::Bool(y)) if x == y => {}
        (Value::String(x), Value::String(y)) if x == y => {}
        (Value::Array(xs), Value::Array(ys)) if xs.len() == ys.len() => {
            for (i, (x, y)) in xs.iter().zip(ys).enumerate() {
                compare_value(x, y, exp, &format!("{at}[{i}]"), r);
            }
        }
        (Value::Array(xs), Value::Array(ys)) => {
            fail(r, at, &format!("expected {} elements, found {}", xs.len(), ys.len()));
        }
        _ => fail(r, at, &format!("expected {}, found {}", kind(e), kind(a))),
    }
}

fn kind(v: &Value) -> String {
    match v {
        Value::Number(n) => format!("the number {n}"),
        Value::Bool(b) => format!("{b}"),
        Value::String(s) => format!("\"{s}\""),
        Value::Array(a) => format!("an array of {}", a.len()),
        Value::Object(_) => "an object".to_string(),
        Value::Null => "null".to_string(),
    }
}

/// The answer an implementation that agrees exactly would give: `{"name", "outputs"}` with the
/// expected values (the template of an answer file).
pub fn answer_of(v: &TestVector) -> Value {
    let outputs: serde_json::Map<String, Value> = v.outputs.iter().map(|(k, e)| (k.clone(), e.value.clone())).collect();
    serde_json::json!({ "schema": SCHEMA_VERSION, "name": v.name, "outputs": outputs })
}

/// JSON with every array of numbers (or of such arrays, up to a matrix's rows) on one line: the
/// files stay readable and a tenth of `to_string_pretty`'s size.
pub fn to_json(v: &Value) -> String {
    let mut s = String::new();
    pretty(v, 0, &mut s);
    s.push('\n');
    s
}

fn flat(v: &Value) -> bool {
    match v {
        Value::Array(a) => a.iter().all(|x| matches!(x, Value::Number(_) | Value::Bool(_))),
        _ => true,
    }
}

fn pretty(v: &Value, indent: usize, s: &mut String) {
    let pad = |n: usize| "  ".repeat(n);
    match v {
        Value::Array(a) if flat(v) || a.iter().all(flat) && a.len() <= 8 => s.push_str(&v.to_string()),
        Value::Array(a) => {
            s.push_str("[\n");
            for (i, x) in a.iter().enumerate() {
                s.push_str(&pad(indent + 1));
                pretty(x, indent + 1, s);
                s.push_str(if i + 1 < a.len() { ",\n" } else { "\n" });
            }
            s.push_str(&pad(indent));
            s.push(']');
        }
        Value::Object(o) if !o.is_empty() => {
            s.push_str("{\n");
            for (i, (k, x)) in o.iter().enumerate() {
                s.push_str(&format!("{}{}: ", pad(indent + 1), Value::String(k.clone())));
                pretty(x, indent + 1, s);
                s.push_str(if i + 1 < o.len() { ",\n" } else { "\n" });
            }
            s.push_str(&pad(indent));
            s.push('}');
        }
        _ => s.push_str(&v.to_string()),
    }
}

/// Writes every vector as `dir/<name>.json` (and the reference waypoints as
/// `dir/reference_waypoints.csv`), atomically.
pub fn write(dir: &std::path::Path, vectors: &[TestVector]) -> Result<(), FormatError> {
    std::fs::create_dir_all(dir).map_err(|e| FormatError::new(dir.display().to_string(), e.to_string()))?;
    for v in vectors {
        let value = serde_json::to_value(v).map_err(|e| FormatError::new(&v.name, e.to_string()))?;
        crate::io::write_atomic(&dir.join(format!("{}.json", v.name)), to_json(&value).as_bytes())?;
    }
    let mut csv = String::from("# the reference contour's waypoints (spec/table3.md), mm\nx,y\n");
    for w in crate::reference::reference_waypoints() {
        csv.push_str(&format!("{:?},{:?}\n", w[0], w[1]));
    }
    crate::io::write_atomic(&dir.join("reference_waypoints.csv"), csv.as_bytes())
}

/// Writes [`answer_of`] every vector as `dir/<name>.json`.
///
/// A folder that holds a vector file under an answer's name (`golden/vectors`, say) is refused
/// before anything is written: an answer would replace the vector.
pub fn write_answers(dir: &std::path::Path, vectors: &[TestVector]) -> Result<(), FormatError> {
    for v in vectors {
        let file = dir.join(format!("{}.json", v.name));
        let is_vector = file.is_file() && read_json(&file).ok().is_some_and(|j| j.get("equation").is_some());
        if is_vector {
            return Err(FormatError::new(
                file.display().to_string(),
                "is a conformance vector: answers are written to a folder of their own, not over the vectors",
            ));
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| FormatError::new(dir.display().to_string(), e.to_string()))?;
    for v in vectors {
        crate::io::write_atomic(&dir.join(format!("{}.json", v.name)), to_json(&answer_of(v)).as_bytes())?;
    }
    Ok(())
}

fn read_json(file: &std::path::Path) -> Result<Value, FormatError> {
    let name = file.display().to_string();
    let text = crate::io::read_text(file, crate::io::MAX_DATA_BYTES)?;
    serde_json::from_str(&text)
        .map_err(|e| FormatError::new(name, format!("line {}, column {}: {e}", e.line(), e.column())))
}

/// Reads the vectors `dir/*.json`, sorted by name.
pub fn read(dir: &std::path::Path) -> Result<Vec<TestVector>, FormatError> {
    let mut out = Vec::new();
    let entries = std::fs::read_dir(dir).map_err(|e| FormatError::new(dir.display().to_string(), e.to_string()))?;
    for entry in entries.flatten() {
        let p = entry.path();
        if p.extension().is_some_and(|e| e == "json") {
            let v = read_json(&p)?;
            let vector: TestVector = serde_json::from_value(v)
                .map_err(|e| FormatError::new(p.display().to_string(), format!("not a vector: {e}")))?;
            out.push(vector);
        }
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}

/// What [`check_dir`] found in a folder of answers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DirCheck {
    /// A result per answered vector.
    pub results: Vec<VectorResult>,
    /// The vectors without an answer file.
    pub unanswered: Vec<String>,
    /// Files of the folder that answer no vector (a misspelt name, a stray file), sorted.
    pub unrecognised: Vec<String>,
}

impl DirCheck {
    /// Every answered vector passes, at least one was answered, and (unless `allow_extra`) the
    /// folder holds no file that answers no vector.
    pub fn pass(&self, allow_extra: bool) -> bool {
        !self.results.is_empty() && self.results.iter().all(|r| r.pass) && (allow_extra || self.unrecognised.is_empty())
    }
}

/// Checks the answers in `dir` (`<name>.json` per vector) against `vectors`: a result per
/// answered vector, the vectors without an answer file, and the files that answer none.
pub fn check_dir(vectors: &[TestVector], dir: &std::path::Path, allow_extra: bool) -> Result<DirCheck, FormatError> {
    if !dir.is_dir() {
        return Err(FormatError::new(dir.display().to_string(), "not a directory of answers"));
    }
    let mut results = Vec::new();
    let mut unanswered = Vec::new();
    for v in vectors {
        let file = dir.join(format!("{}.json", v.name));
        if file.exists() {
            results.push(check(v, &read_json(&file)?, allow_extra));
        } else {
            unanswered.push(v.name.clone());
        }
    }
    let expected: std::collections::BTreeSet<String> = vectors.iter().map(|v| format!("{}.json", v.name)).collect();
    let entries = std::fs::read_dir(dir).map_err(|e| FormatError::new(dir.display().to_string(), e.to_string()))?;
    let mut unrecognised: Vec<String> = entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| !expected.contains(name))
        .collect();
    unrecognised.sort();
    Ok(DirCheck { results, unanswered, unrecognised })
}
