//! The specification map cannot rot: every numbered item of the paper has an entry in spec/,
//! and every code item and test an entry names exists.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};
use syn::__private::ToTokens;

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

/// The library as parsed by syn: each module's items by path (`mpcc::qp::riccati`), and every
/// type's methods from the impl blocks anywhere in the crate (inherent and trait impls).
struct Crate {
    modules: BTreeMap<String, Vec<syn::Item>>,
    methods: BTreeMap<String, BTreeSet<String>>,
}

fn is_cfg_test(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| a.path().is_ident("cfg") && a.meta.to_token_stream().to_string().contains("test"))
}

impl Crate {
    fn load() -> Crate {
        let mut c = Crate { modules: BTreeMap::new(), methods: BTreeMap::new() };
        c.add_file("mpcc", &root().join("src/lib.rs"), &root().join("src"));
        c
    }

    /// Adds the module `name` from `file`; its `mod x;` children are in `dir`.
    fn add_file(&mut self, name: &str, file: &Path, dir: &Path) {
        let text = fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let parsed = syn::parse_file(&text).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        self.add_items(name, parsed.items, dir);
    }

    fn add_items(&mut self, name: &str, items: Vec<syn::Item>, dir: &Path) {
        for item in &items {
            match item {
                syn::Item::Mod(m) if !is_cfg_test(&m.attrs) => {
                    let child = format!("{name}::{}", m.ident);
                    let sub = dir.join(m.ident.to_string());
                    match &m.content {
                        Some((_, inner)) => self.add_items(&child, inner.clone(), &sub),
                        None => {
                            let file = dir.join(format!("{}.rs", m.ident));
                            let file = if file.is_file() { file } else { sub.join("mod.rs") };
                            self.add_file(&child, &file, &sub);
                        }
                    }
                }
                syn::Item::Impl(i) => {
                    if let syn::Type::Path(t) = &*i.self_ty {
                        let ty = t.path.segments.last().unwrap().ident.to_string();
                        let set = self.methods.entry(ty).or_default();
                        for f in &i.items {
                            if let syn::ImplItem::Fn(f) = f {
                                set.insert(f.sig.ident.to_string());
                            }
                        }
                    }
                }
                _ => {}
            }
        }
        self.modules.insert(name.to_string(), items);
    }

    /// Resolves `mpcc::module::Item[::member]`: the modules exist, the item is defined in (or
    /// re-exported by) the last of them, and a member is a method its type owns (an impl of that
    /// type), a field, a variant or a trait's method.
    fn resolve(&self, path: &str) -> Result<(), String> {
        let segs: Vec<&str> = path.split("::").collect();
        if segs.first() != Some(&"mpcc") || segs.len() < 2 {
            return Err(format!("`{path}` is not of the form mpcc::module::item"));
        }
        self.resolve_in("mpcc", &segs[1..], path, 0)
    }

    fn resolve_in(&self, module: &str, segs: &[&str], path: &str, depth: usize) -> Result<(), String> {
        if depth > 8 {
            return Err(format!("`{path}`: re-exports too deep"));
        }
        let Some((name, rest)) = segs.split_first() else { return Ok(()) };
        let child = format!("{module}::{name}");
        if self.modules.contains_key(&child) {
            return self.resolve_in(&child, rest, path, depth);
        }
        let items = &self.modules[module];
        for item in items {
            let kind = match item {
                syn::Item::Struct(s) if s.ident == name => Some(Kind::Struct(s)),
                syn::Item::Enum(e) if e.ident == name => Some(Kind::Enum(e)),
                syn::Item::Trait(t) if t.ident == name => Some(Kind::Trait(t)),
                syn::Item::Fn(f) if f.sig.ident == name => Some(Kind::Leaf),
                syn::Item::Const(c) if c.ident == name => Some(Kind::Leaf),
                syn::Item::Static(c) if c.ident == name => Some(Kind::Leaf),
                syn::Item::Type(t) if t.ident == name => Some(Kind::Alias),
                _ => None,
            };
            if let Some(kind) = kind {
                return self.member(kind, name, rest, path);
            }
        }
        // a re-export: `pub use a::b::Name;`
        for item in items {
            if let syn::Item::Use(u) = item {
                if !matches!(u.vis, syn::Visibility::Public(_)) {
                    continue;
                }
                let mut leaves = Vec::new();
                use_leaves(&u.tree, Vec::new(), &mut leaves);
                for (target, alias) in leaves {
                    if alias == *name || (alias == "*" && !target.is_empty()) {
                        let mut full = absolute(module, &target);
                        if alias == "*" {
                            full.push(name.to_string());
                        }
                        let (m, tail) = (full[0].clone(), full[1..].to_vec());
                        if m != "mpcc" {
                            continue;
                        }
                        let mut segs2: Vec<&str> = tail.iter().map(String::as_str).collect();
                        segs2.extend(rest);
                        if self.resolve_in("mpcc", &segs2, path, depth + 1).is_ok() {
                            return Ok(());
                        }
                    }
                }
            }
        }
        Err(format!("`{path}`: `{name}` is not defined in {module}"))
    }

    fn member(&self, kind: Kind<'_>, ty: &str, rest: &[&str], path: &str) -> Result<(), String> {
        let Some((m, more)) = rest.split_first() else { return Ok(()) };
        if !more.is_empty() {
            return Err(format!("`{path}`: nothing is nested below `{ty}::{m}`"));
        }
        let owned = self.methods.get(ty).is_some_and(|s| s.contains(*m));
        let inner = match kind {
            Kind::Struct(s) => s.fields.iter().any(|f| f.ident.as_ref().is_some_and(|i| i == m)),
            Kind::Enum(e) => e.variants.iter().any(|v| v.ident == m),
            Kind::Trait(t) => t.items.iter().any(|i| matches!(i, syn::TraitItem::Fn(f) if f.sig.ident == m)),
            Kind::Alias | Kind::Leaf => false,
        };
        if matches!(kind, Kind::Leaf) {
            return Err(format!("`{path}`: `{ty}` has no members"));
        }
        if owned || inner {
            Ok(())
        } else {
            Err(format!("`{path}`: `{ty}` has no method, field or variant `{m}`"))
        }
    }
}

enum Kind<'a> {
    Struct(&'a syn::ItemStruct),
    Enum(&'a syn::ItemEnum),
    Trait(&'a syn::ItemTrait),
    /// A type alias: only its impls' methods.
    Alias,
    Leaf,
}

/// The (path, name it is visible as) of every leaf of a use tree.
fn use_leaves(tree: &syn::UseTree, prefix: Vec<String>, out: &mut Vec<(Vec<String>, String)>) {
    match tree {
        syn::UseTree::Path(p) => {
            let mut v = prefix;
            v.push(p.ident.to_string());
            use_leaves(&p.tree, v, out);
        }
        syn::UseTree::Name(n) => {
            let mut v = prefix;
            v.push(n.ident.to_string());
            out.push((v, n.ident.to_string()));
        }
        syn::UseTree::Rename(r) => {
            let mut v = prefix;
            v.push(r.ident.to_string());
            out.push((v, r.rename.to_string()));
        }
        syn::UseTree::Glob(_) => out.push((prefix, "*".to_string())),
        syn::UseTree::Group(g) => g.items.iter().for_each(|t| use_leaves(t, prefix.clone(), out)),
    }
}

/// A use path made absolute (`crate::`, `self::`, `super::`, or relative to `module`).
fn absolute(module: &str, target: &[String]) -> Vec<String> {
    let mut base: Vec<String> = module.split("::").map(String::from).collect();
    let mut t = target;
    if t.first().is_some_and(|f| f == "crate") {
        base = vec!["mpcc".into()];
        t = &t[1..];
    } else if t.first().is_some_and(|f| f == "self") {
        t = &t[1..];
    }
    while t.first().is_some_and(|f| f == "super") {
        base.pop();
        t = &t[1..];
    }
    base.extend(t.iter().cloned());
    base
}

/// A test function as the spec map may name it: a `#[test]` function (or one inside a
/// `proptest!` block), with the identifiers and string literals (doc comments included) it
/// contains.
struct TestFn {
    idents: BTreeSet<String>,
    text: String,
}

fn collect_tokens(ts: proc_macro2::TokenStream, idents: &mut BTreeSet<String>, text: &mut String) {
    for t in ts {
        match t {
            proc_macro2::TokenTree::Ident(i) => {
                idents.insert(i.to_string());
            }
            proc_macro2::TokenTree::Literal(l) => {
                text.push_str(&l.to_string());
                text.push('\n');
            }
            proc_macro2::TokenTree::Group(g) => collect_tokens(g.stream(), idents, text),
            proc_macro2::TokenTree::Punct(_) => {}
        }
    }
}

fn find_test(items: &[syn::Item], name: &str) -> Option<TestFn> {
    for item in items {
        match item {
            syn::Item::Fn(f) if f.sig.ident == name => {
                if !f.attrs.iter().any(|a| a.path().segments.last().is_some_and(|s| s.ident == "test")) {
                    return None;
                }
                let (mut idents, mut text) = (BTreeSet::new(), String::new());
                collect_tokens(f.to_token_stream(), &mut idents, &mut text);
                return Some(TestFn { idents, text });
            }
            syn::Item::Macro(m) if m.mac.path.segments.last().is_some_and(|s| s.ident == "proptest") => {
                // the tokens of the one `fn name(...) {...}` inside, with the attributes before it
                let tokens: Vec<proc_macro2::TokenTree> = m.mac.tokens.clone().into_iter().collect();
                let Some(at) = tokens.windows(2).position(|w| {
                    matches!(&w[0], proc_macro2::TokenTree::Ident(i) if i == "fn")
                        && matches!(&w[1], proc_macro2::TokenTree::Ident(i) if i == name)
                }) else {
                    continue;
                };
                let brace = |t: &proc_macro2::TokenTree| matches!(t, proc_macro2::TokenTree::Group(g) if g.delimiter() == proc_macro2::Delimiter::Brace);
                // from after the previous function's body to the end of this one's
                let start = tokens[..at].iter().rposition(brace).map_or(0, |i| i + 1);
                let end = tokens[at..].iter().position(brace).map_or(tokens.len(), |i| at + i + 1);
                let (mut idents, mut text) = (BTreeSet::new(), String::new());
                collect_tokens(tokens[start..end].iter().cloned().collect(), &mut idents, &mut text);
                if !idents.contains("test") {
                    return None;
                }
                return Some(TestFn { idents, text });
            }
            syn::Item::Mod(m) => {
                if let Some((_, inner)) = &m.content {
                    if let Some(t) = find_test(inner, name) {
                        return Some(t);
                    }
                }
            }
            _ => {}
        }
    }
    None
}

/// `tests/file.rs::function` as a test: the file parses and the function is a test.
fn test_fn(t: &str) -> Result<TestFn, String> {
    let (file, name) = t.split_once("::").ok_or(format!("`{t}` is not file::function"))?;
    let name = name.rsplit("::").next().unwrap_or(name);
    let src = fs::read_to_string(root().join(file)).map_err(|_| format!("`{t}`: no file {file}"))?;
    let parsed = syn::parse_file(&src).map_err(|e| format!("`{t}`: {file} does not parse: {e}"))?;
    let mut test = find_test(&parsed.items, name).ok_or(format!("`{t}`: no #[test] function `{name}` in {file}"))?;
    // what the file's helper functions that the test calls (transitively) name, it names too
    let helpers: BTreeMap<String, &syn::ItemFn> = parsed
        .items
        .iter()
        .filter_map(|i| match i {
            syn::Item::Fn(f) if !f.attrs.iter().any(|a| a.path().is_ident("test")) => {
                Some((f.sig.ident.to_string(), f))
            }
            _ => None,
        })
        .collect();
    let mut done = BTreeSet::new();
    loop {
        let next: Vec<String> =
            test.idents.iter().filter(|i| helpers.contains_key(*i) && !done.contains(*i)).cloned().collect();
        if next.is_empty() {
            break;
        }
        for h in next {
            collect_tokens(helpers[&h].to_token_stream(), &mut test.idents, &mut test.text);
            done.insert(h);
        }
    }
    Ok(test)
}

/// Whether `test` refers to the entry `id` with code items `code`: it names one of the items
/// (the last segment as an identifier: it calls or constructs it), or its doc comment names the
/// entry or the item's full path (the documented way for a test that reaches the item through
/// the closed loop).
fn refers_to(test: &TestFn, id: &str, code: &[String]) -> bool {
    code.iter().any(|c| {
        let last = c.rsplit("::").next().unwrap_or(c);
        test.idents.contains(last) || test.text.contains(c.as_str())
    }) || test.text.contains(id)
}

/// Every problem of one entry: its code items resolve, its tests are tests and refer to it.
fn entry_problems(krate: &Crate, id: &str, e: &Entry) -> Vec<String> {
    let mut problems = Vec::new();
    for c in &e.code {
        if let Err(p) = krate.resolve(c) {
            problems.push(format!("{id}: {p}"));
        }
    }
    for t in &e.tests {
        match test_fn(t) {
            Err(p) => problems.push(format!("{id}: {p}")),
            Ok(f) if !e.code.is_empty() && !refers_to(&f, id, &e.code) => {
                problems.push(format!("{id}: `{t}` names none of {:?} and does not cite {id}", e.code))
            }
            Ok(_) => {}
        }
    }
    problems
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
fn every_named_code_item_and_test_exists_and_the_tests_refer_to_their_items() {
    let krate = Crate::load();
    let problems: Vec<String> = entries().iter().flat_map(|(id, e)| entry_problems(&krate, id, e)).collect();
    assert!(problems.is_empty(), "spec map problems:\n{}", problems.join("\n"));
}

#[test]
fn the_checker_rejects_what_does_not_exist() {
    let krate = Crate::load();
    assert!(krate.resolve("mpcc::contour::contour_errors").is_ok());
    assert!(krate.resolve("mpcc::contour::no_such_function").is_err());
    assert!(krate.resolve("mpcc::nomodule::x").is_err());
    assert!(krate.resolve("mpcc::qp::MpcProblem::to_sparse").is_ok());
    assert!(krate.resolve("mpcc::qp::MpcProblem::to_nothing").is_err());
    assert!(test_fn("tests/spec_map.rs::the_checker_rejects_what_does_not_exist").is_ok());
    assert!(test_fn("tests/spec_map.rs::no_such_test").is_err());
    assert!(test_fn("tests/nofile.rs::x").is_err());
}

/// A helper, not a test: the map must not accept it as one.
#[allow(dead_code)]
fn a_helper_named_like_a_test() {}

// #[test]
// fn a_commented_out_test() {}

#[test]
fn the_checker_rejects_four_forgeries_of_the_map() {
    let krate = Crate::load();
    let map = entries();
    let real = &map["(13)"];
    assert!(entry_problems(&krate, "(13)", real).is_empty());
    let calls = "tests/spec_ltv.rs::kkt_residuals_and_condensed_agreement_on_a_closed_loop_run";
    let forged = |code: &[&str], tests: &[&str]| Entry {
        code: code.iter().map(|s| s.to_string()).collect(),
        tests: tests.iter().map(|s| s.to_string()).collect(),
        ..Entry::default()
    };
    let test = "tests/spec_ltv.rs::cost_13_equals_cost_7_at_the_linearisation_point";
    // 1. a method filed under a type that does not own it
    let e = forged(&["mpcc::qp::Limits::objective_13"], &[test]);
    assert!(
        entry_problems(&krate, "(13)", &e).iter().any(|p| p.contains("Limits")),
        "{:?}",
        entry_problems(&krate, "(13)", &e)
    );
    // 2. a name that only appears as `    theta,` somewhere (a field initialiser, not an item)
    let e = forged(&["mpcc::qp::theta"], &[test]);
    assert!(!entry_problems(&krate, "(13)", &e).is_empty());
    // 3. a helper function, and a commented-out test, named as the test
    for t in ["tests/spec_map.rs::a_helper_named_like_a_test", "tests/spec_map.rs::a_commented_out_test"] {
        let e = forged(&["mpcc::qp::MpcProblem::objective_13"], &[t]);
        assert!(entry_problems(&krate, "(13)", &e).iter().any(|p| p.contains("no #[test]")), "{t}");
    }
    // 4. a real test that never mentions the item (nor the entry)
    let e = forged(
        &["mpcc::qp::MpcProblem::objective_13"],
        &["tests/spec_map.rs::the_checker_rejects_what_does_not_exist"],
    );
    assert!(entry_problems(&krate, "(13)", &e).iter().any(|p| p.contains("names none")));
    // and the same item with a test that names it passes
    let e = forged(&["mpcc::qp::kkt::kkt_residuals"], &[calls]);
    assert!(entry_problems(&krate, "(13)", &e).is_empty(), "{:?}", entry_problems(&krate, "(13)", &e));
}
