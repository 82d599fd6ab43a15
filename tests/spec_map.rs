//! The specification map cannot rot: every numbered item of the paper has an entry in spec/,
//! and every code item and test an entry names exists.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every numbered item of the paper.
fn required() -> Vec<String> {
    let mut v: Vec<String> = (1..=33).map(|i| format!("({i})")).collect();
    v.extend((1..=4).map(|i| format!("Assumption {i}")));
    v.extend((1..=5).map(|i| format!("Remark {i}")));
    v.extend(
        ["Lemma 1", "Theorem 1", "Procedure 1", "Control Algorithm 1", "Table I", "Table II", "Table III"]
            .map(String::from),
    );
    v
}

#[derive(Debug, Default)]
struct Entry {
    file: String,
    code: Vec<String>,
    tests: Vec<String>,
    status: Option<String>,
    statement: bool,
}

fn backticked(line: &str) -> Vec<String> {
    line.split('`').skip(1).step_by(2).map(str::to_string).collect()
}

fn entries() -> BTreeMap<String, Entry> {
    let mut map = BTreeMap::new();
    let mut files: Vec<_> = fs::read_dir(root().join("spec")).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    for f in files.iter().filter(|p| p.extension().is_some_and(|e| e == "md")) {
        let text = fs::read_to_string(f).unwrap();
        let mut current: Option<String> = None;
        let mut fenced = false;
        for line in text.lines() {
            if line.starts_with("```") {
                fenced = !fenced;
                continue;
            }
            if fenced {
                continue;
            }
            if let Some(h) = line.strip_prefix("### ") {
                let id = h.trim().to_string();
                assert!(!map.contains_key(&id), "{id} has two entries");
                map.insert(
                    id.clone(),
                    Entry { file: f.file_name().unwrap().to_string_lossy().into(), ..Entry::default() },
                );
                current = Some(id);
            } else if line.starts_with("## ") || line.starts_with("# ") {
                current = None;
            } else if let Some(id) = &current {
                let e = map.get_mut(id).unwrap();
                if line.starts_with("- code:") {
                    e.code.extend(backticked(line));
                } else if line.starts_with("- tests:") {
                    e.tests.extend(backticked(line));
                } else if let Some(s) = line.strip_prefix("- status:") {
                    e.status = Some(s.trim().to_string());
                } else if line.starts_with("- statement:") {
                    e.statement = true;
                }
            }
        }
    }
    map
}

/// All Rust source under `dir` (recursively), concatenated.
fn sources(path: &Path) -> String {
    if path.is_file() {
        return fs::read_to_string(path).unwrap();
    }
    let mut s = String::new();
    if path.is_dir() {
        for e in fs::read_dir(path).unwrap() {
            s.push_str(&sources(&e.unwrap().path()));
        }
    }
    s
}

fn defines(src: &str, name: &str) -> bool {
    ["fn ", "struct ", "enum ", "trait ", "type ", "const ", "static ", "mod "].iter().any(|kw| {
        src.match_indices(&format!("{kw}{name}")).any(|(i, m)| {
            let next = src[i + m.len()..].chars().next().unwrap_or(' ');
            !(next.is_alphanumeric() || next == '_')
        })
    }) || src.contains(&format!("    {name},")) // enum variants and struct fields
        || src.contains(&format!("pub {name}:"))
}

/// Resolves `mpcc::a::b::Item[::method]` to the module's sources and checks the names exist.
fn code_exists(path: &str) -> Result<(), String> {
    let segs: Vec<&str> = path.split("::").collect();
    if segs.first() != Some(&"mpcc") || segs.len() < 3 {
        return Err(format!("`{path}` is not of the form mpcc::module::item"));
    }
    // the longest prefix of segments that is a module file or directory
    let mut module = root().join("src");
    let mut used = 1;
    for (i, s) in segs.iter().enumerate().skip(1) {
        let dir = module.join(s);
        let file = module.join(format!("{s}.rs"));
        if dir.is_dir() {
            module = dir;
            used = i + 1;
        } else if file.is_file() {
            module = file;
            used = i + 1;
            break;
        } else {
            break;
        }
    }
    if used == 1 {
        return Err(format!("`{path}`: no module `{}`", segs[1]));
    }
    let src = sources(&module);
    for name in &segs[used..] {
        if !defines(&src, name) {
            return Err(format!("`{path}`: `{name}` is not defined in {}", module.display()));
        }
    }
    Ok(())
}

fn test_exists(t: &str) -> Result<(), String> {
    let (file, name) = t.split_once("::").ok_or(format!("`{t}` is not file::function"))?;
    let name = name.rsplit("::").next().unwrap_or(name);
    let src = fs::read_to_string(root().join(file)).map_err(|_| format!("`{t}`: no file {file}"))?;
    let needle = format!("fn {name}(");
    if src.contains(&needle) {
        Ok(())
    } else {
        Err(format!("`{t}`: no `fn {name}` in {file}"))
    }
}

#[test]
fn every_numbered_item_has_an_entry_with_code_and_tests_or_a_reason() {
    let map = entries();
    let mut problems = Vec::new();
    let mut planned = Vec::new();
    for id in required() {
        match map.get(&id) {
            None => problems.push(format!("{id}: no entry in spec/")),
            Some(e) => {
                if !e.statement {
                    problems.push(format!("{id} ({}): no statement", e.file));
                }
                match e.status.as_deref() {
                    Some(s) if s.starts_with("planned: issue") => planned.push(format!("{id}: {s}")),
                    Some(s) if s.starts_with("not applicable:") && s.len() > "not applicable:".len() + 10 => {}
                    Some(s) => problems
                        .push(format!("{id}: status `{s}` must be `planned: issue N` or `not applicable: <reason>`")),
                    None if e.code.is_empty() || e.tests.is_empty() => {
                        problems.push(format!("{id} ({}): needs code and tests, or a status", e.file))
                    }
                    None => {}
                }
            }
        }
    }
    println!("planned items: {}", if planned.is_empty() { "none".to_string() } else { planned.join("; ") });
    assert!(problems.is_empty(), "spec map problems:\n{}", problems.join("\n"));
}

#[test]
fn every_named_code_item_and_test_exists() {
    let mut problems = Vec::new();
    for (id, e) in entries() {
        for c in &e.code {
            if let Err(p) = code_exists(c) {
                problems.push(format!("{id}: {p}"));
            }
        }
        for t in &e.tests {
            if let Err(p) = test_exists(t) {
                problems.push(format!("{id}: {p}"));
            }
        }
    }
    assert!(problems.is_empty(), "spec map problems:\n{}", problems.join("\n"));
}

#[test]
fn the_checker_rejects_what_does_not_exist() {
    assert!(code_exists("mpcc::contour::contour_errors").is_ok());
    assert!(code_exists("mpcc::contour::no_such_function").is_err());
    assert!(code_exists("mpcc::nomodule::x").is_err());
    assert!(code_exists("mpcc::qp::MpcProblem::to_sparse").is_ok());
    assert!(code_exists("mpcc::qp::MpcProblem::to_nothing").is_err());
    assert!(test_exists("tests/spec_map.rs::the_checker_rejects_what_does_not_exist").is_ok());
    assert!(test_exists("tests/spec_map.rs::no_such_test").is_err());
    assert!(test_exists("tests/nofile.rs::x").is_err());
}
