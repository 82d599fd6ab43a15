//! The figures that README.md and spec/ quote, against a fresh run: every entry of
//! spec/figures.toml is quoted where it says, and those marked `check = "test"` are re-measured
//! here (each command run once). The slow ones and the wall-clock ones are `.ci/figures`'s.

mod common;
use common::temp_dir;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The leading number of a quoted figure as plain text (digit groups, "−" and "+" removed) and
/// its rounding: `Some(d)` decimals, or `None` with `e` notation and its mantissa's decimals.
fn quoted_number(quoted: &str) -> (String, usize, bool) {
    let chars: Vec<char> = quoted.chars().collect();
    let mut text = String::new();
    for (i, &c) in chars.iter().enumerate() {
        match c {
            '−' | '-' if text.is_empty() || text.ends_with('e') => text.push('-'),
            '+' if text.is_empty() => {}
            '0'..='9' | '.' | 'e' => text.push(c),
            ' ' | '\u{202f}' if chars.get(i + 1).is_some_and(|n| n.is_ascii_digit()) && !text.is_empty() => {}
            _ => break,
        }
    }
    let scientific = text.contains('e');
    let mantissa = text.split('e').next().unwrap();
    let decimals = mantissa.split('.').nth(1).map_or(0, str::len);
    (text, decimals, scientific)
}

/// `value` written as the quoted figure is: the same decimals, or the same `e` notation.
fn rounded_as(value: f64, decimals: usize, scientific: bool) -> String {
    if scientific {
        format!("{value:.decimals$e}")
    } else {
        format!("{value:.decimals$}")
    }
}

/// The numbers of `text` in order: runs of digits (with a point, an exponent and a leading
/// minus) that do not follow a letter, digit or underscore.
fn numbers(text: &str) -> Vec<f64> {
    let b: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit() && (i == 0 || !(b[i - 1].is_alphanumeric() || b[i - 1] == '_'));
        if !starts {
            i += 1;
            continue;
        }
        let neg = i > 0 && b[i - 1] == '-';
        let mut j = i;
        while j < b.len()
            && (b[j].is_ascii_digit()
                || b[j] == '.'
                || (b[j] == 'e' && b.get(j + 1).is_some_and(|c| c.is_ascii_digit() || *c == '-'))
                || (b[j] == '-' && j > i && b[j - 1] == 'e'))
        {
            j += 1;
        }
        let s: String = b[i..j].iter().collect();
        if let Ok(v) = s.trim_end_matches('.').parse::<f64>() {
            out.push(if neg { -v } else { v });
        }
        i = j;
    }
    out
}

/// The value at a JSON pointer; an array gives its length.
fn json_value(doc: &serde_json::Value, pointer: &str) -> f64 {
    let v = doc.pointer(pointer).unwrap_or_else(|| panic!("no {pointer} in the output"));
    match v {
        serde_json::Value::Array(a) => a.len() as f64,
        v => v.as_f64().unwrap_or_else(|| panic!("{pointer} = {v} is not a number")),
    }
}

fn run(command: &str, out: &Path) -> String {
    let args: Vec<String> = command.split(' ').map(|a| a.replace("{out}", &out.display().to_string())).collect();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_mpcc")).args(&args).current_dir(root()).output().unwrap();
    assert!(o.status.code() == Some(0) || o.status.code() == Some(1), "mpcc {command}: {o:?}");
    String::from_utf8(o.stdout).unwrap()
}

fn figures() -> Vec<toml::Table> {
    let text = std::fs::read_to_string(root().join("spec/figures.toml")).unwrap();
    let t: toml::Table = toml::from_str(&text).unwrap();
    t["figure"].as_array().unwrap().iter().map(|f| f.as_table().unwrap().clone()).collect()
}

fn field<'a>(f: &'a toml::Table, k: &str) -> &'a str {
    f.get(k).and_then(|v| v.as_str()).unwrap_or_else(|| panic!("{f:?} has no `{k}`"))
}

#[test]
fn the_quoted_figures_are_in_their_documents_and_the_cheap_ones_match_a_fresh_run() {
    // removed when the test ends, a failed assertion's included
    let out = temp_dir("figures");
    let mut outputs: BTreeMap<String, String> = BTreeMap::new();
    let mut checked = 0;
    let mut wrong = Vec::new();
    for f in figures() {
        let doc = field(&f, "document");
        let quoted = field(&f, "quoted");
        let text = std::fs::read_to_string(root().join(doc)).unwrap();
        assert!(text.contains(quoted), "{doc} does not quote `{quoted}` (spec/figures.toml)");
        let (number, decimals, scientific) = quoted_number(quoted);
        assert!(number.parse::<f64>().is_ok(), "`{quoted}` does not start with a number");
        match field(&f, "check") {
            "asserted" => {
                let test = std::fs::read_to_string(root().join(field(&f, "test"))).unwrap();
                assert!(test.contains(&number), "{} does not assert {number}", field(&f, "test"));
            }
            "test" => {
                let command = field(&f, "command");
                let dir = out.join(outputs.len().to_string());
                let stdout = outputs.entry(command.to_string()).or_insert_with(|| run(command, &dir));
                let value = if let Some(p) = f.get("json") {
                    json_value(&serde_json::from_str(stdout).unwrap(), p.as_str().unwrap())
                } else {
                    let marker = field(&f, "line");
                    let line = stdout
                        .lines()
                        .find(|l| l.contains(marker))
                        .unwrap_or_else(|| panic!("no `{marker}` in mpcc {command}"));
                    let after = &line[line.find(marker).unwrap() + marker.len()..];
                    let k = f["number"].as_integer().unwrap() as usize;
                    *numbers(after).get(k).unwrap_or_else(|| panic!("no number {k} after `{marker}`: {line}"))
                };
                let measured = rounded_as(value, decimals, scientific);
                if measured != number {
                    wrong.push(format!("{doc}: quotes {quoted}, mpcc {command} gives {value} ({measured})"));
                }
                checked += 1;
            }
            "script" | "timing" => {
                let command = field(&f, "command");
                assert!(f.contains_key("json") || f.contains_key("line"), "{quoted}: where is it read?");
                assert!(!command.is_empty());
            }
            other => panic!("unknown check `{other}`"),
        }
    }
    assert!(wrong.is_empty(), "stale figures:\n{}", wrong.join("\n"));
    // the registry is what this test checks: it must not shrink unnoticed
    assert!(checked >= 25, "only {checked} figures re-measured");
}

#[test]
fn quoted_figures_and_output_numbers_are_read_as_written() {
    assert_eq!(quoted_number("16 090.7"), ("16090.7".into(), 1, false));
    assert_eq!(quoted_number("−51.2"), ("-51.2".into(), 1, false));
    assert_eq!(quoted_number("3.28e-4"), ("3.28e-4".into(), 2, true));
    assert_eq!(quoted_number("15 block ends"), ("15".into(), 0, false));
    assert_eq!(rounded_as(3.2784e-4, 2, true), "3.28e-4");
    assert_eq!(rounded_as(-51.20008, 1, false), "-51.2");
    assert_eq!(numbers(" = 3.2784e-4, lambda2 = 0.36882"), vec![3.2784e-4, 0.36882]);
    assert_eq!(numbers(" solved 100, failed 0"), vec![100.0, 0.0]);
    assert_eq!(numbers("0.932       0.8080 | x-2"), vec![0.932, 0.808, -2.0]);
}
