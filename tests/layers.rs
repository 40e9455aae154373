//! The layer rules of ARCHITECTURE.md, enforced on `src/`: a module may import only modules of
//! a lower layer, so no import goes up a layer, none goes sideways and no cycle can close.
//! The table of layers is read from ARCHITECTURE.md itself, so the document and the code cannot
//! drift apart; every top-level module of `src/` must appear in it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// One `crate::<module>` reference: from module, to module, and where (file:line).
#[derive(Clone, Debug)]
struct Edge {
    from: String,
    to: String,
    at: String,
}

/// One row of the layers table of ARCHITECTURE.md: a module's layer and the modules it may
/// import.
#[derive(Clone, Debug)]
struct Layer {
    rank: u32,
    may_import: BTreeSet<String>,
}

/// The layers table of ARCHITECTURE.md: `| layer | module | may import |`, modules in
/// backticks.
fn layers_from_architecture() -> BTreeMap<String, Layer> {
    let text = std::fs::read_to_string("ARCHITECTURE.md").expect("ARCHITECTURE.md");
    let section = text
        .split("\n## Layers")
        .nth(1)
        .expect("ARCHITECTURE.md has a `## Layers` section");
    let section = section.split("\n## ").next().unwrap_or(section);
    let mut layers = BTreeMap::new();
    for line in section.lines() {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if cells.len() < 4 {
            continue;
        }
        let Ok(rank) = cells[1].parse::<u32>() else {
            continue;
        };
        let ticked = |cell: &str| -> Vec<String> {
            cell.split('`')
                .skip(1)
                .step_by(2)
                .map(str::to_string)
                .collect()
        };
        let may_import: BTreeSet<String> = ticked(cells[3]).into_iter().collect();
        for m in ticked(cells[2]) {
            layers.insert(
                m,
                Layer {
                    rank,
                    may_import: may_import.clone(),
                },
            );
        }
    }
    assert!(
        layers.len() >= 5,
        "the layers table lists the modules: {layers:?}"
    );
    layers
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("readable src")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a file of `src/` (`src/check/items/mod.rs` -> `[check, items]`); empty
/// for the crate roots.
fn module_path(path: &Path) -> Vec<String> {
    let Ok(rel) = path.strip_prefix("src") else {
        return vec![];
    };
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if let Some(last) = parts.pop() {
        let stem = last.trim_end_matches(".rs").to_string();
        if stem != "mod" && !(parts.is_empty() && (stem == "lib" || stem == "main")) {
            parts.push(stem);
        }
    }
    parts
}

/// The source with comments, string literals and character literals blanked out (newlines
/// kept), so that only code is scanned: doc links and messages are not imports.
fn code_only(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let blank = |ch: char| if ch == '\n' { '\n' } else { ' ' };
    while i < c.len() {
        let next = c.get(i + 1).copied();
        if c[i] == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c[i] == '/' && next == Some('*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(c[i]));
                    i += 1;
                }
            }
        } else if c[i] == 'r'
            && (next == Some('"') || next == Some('#'))
            && !c
                .get(i.wrapping_sub(1))
                .is_some_and(|p| p.is_alphanumeric() || *p == '_')
        {
            // A raw string r"..." or r#"..."#.
            let mut j = i + 1;
            let mut hashes = 0;
            while c.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if c.get(j) != Some(&'"') {
                out.push(c[i]);
                i += 1;
                continue;
            }
            j += 1;
            while j < c.len() {
                if c[j] == '"' && (0..hashes).all(|h| c.get(j + 1 + h) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                j += 1;
            }
            for ch in &c[i..j.min(c.len())] {
                out.push(blank(*ch));
            }
            i = j;
        } else if c[i] == '"' {
            out.push(' ');
            i += 1;
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < c.len() {
                    out.push(blank(c[i]));
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if c[i] == '\'' {
            // A character literal ('x', '\n', '\'') or a lifetime ('a): only the former is
            // blanked.
            let end = if next == Some('\\') {
                (i + 2..c.len().min(i + 12)).find(|&j| c[j] == '\'' && j > i + 2)
            } else if c.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match end {
                Some(e) => {
                    for _ in i..=e {
                        out.push(' ');
                    }
                    i = e + 1;
                }
                None => {
                    out.push(c[i]);
                    i += 1;
                }
            }
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// The names that follow a path prefix: `x` for `prefix::x`, and every first name of a group
/// `prefix::{a, b::c, d::{e}}`, across lines.
fn names_after(code: &str, at: usize) -> Vec<String> {
    let rest = &code[at..];
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let Some(group) = rest.strip_prefix('{') else {
        let name = ident(rest);
        return if name.is_empty() { vec![] } else { vec![name] };
    };
    let mut out = Vec::new();
    let mut depth = 1;
    let mut expect_name = true;
    let mut chars = group.char_indices().peekable();
    while let Some((k, ch)) = chars.next() {
        match ch {
            '{' => depth += 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    break;
                }
            }
            ',' if depth == 1 => expect_name = true,
            c if depth == 1 && expect_name && (c.is_alphanumeric() || c == '_') => {
                let name = ident(&group[k..]);
                for _ in 1..name.chars().count() {
                    chars.next();
                }
                out.push(name);
                expect_name = false;
            }
            _ => {}
        }
    }
    out
}

/// The top-level modules a file refers to: `crate::x`, and `super::`... paths that climb to
/// the crate root (`super::x` in `src/a.rs` or `src/a/mod.rs`, `super::super::x` in
/// `src/a/b.rs`), each with its line.
fn crate_refs(code: &str, path: &[String]) -> Vec<(String, usize)> {
    let line_of = |at: usize| code[..at].matches('\n').count() + 1;
    let word_before = |at: usize| {
        code[..at]
            .chars()
            .last()
            .is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':')
    };
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(i) = code[from..].find("crate::") {
        let at = from + i;
        from = at + "crate::".len();
        if word_before(at) {
            continue;
        }
        for n in names_after(code, from) {
            out.push((n, line_of(at)));
        }
    }
    let mut from = 0;
    while let Some(i) = code[from..].find("super::") {
        let at = from + i;
        from = at + "super::".len();
        if word_before(at) {
            continue;
        }
        let mut climbs = 1;
        let mut end = from;
        while code[end..].starts_with("super::") {
            climbs += 1;
            end += "super::".len();
        }
        from = end;
        if climbs >= path.len() {
            for n in names_after(code, end) {
                out.push((n, line_of(at)));
            }
        }
    }
    out
}

fn edges_of_src() -> (Vec<Edge>, BTreeSet<String>) {
    let mut files = Vec::new();
    rust_files(Path::new("src"), &mut files);
    let mut edges = Vec::new();
    let mut modules = BTreeSet::new();
    for f in &files {
        let path = module_path(f);
        let Some(from) = path.first().cloned() else {
            continue;
        };
        modules.insert(from.clone());
        let text = std::fs::read_to_string(f).expect("readable source");
        for (to, line) in crate_refs(&code_only(&text), &path) {
            if to != from && to != "self" && to != "super" && to != "crate" {
                edges.push(Edge {
                    from: from.clone(),
                    to,
                    at: format!("{}:{line}", f.display()),
                });
            }
        }
    }
    (edges, modules)
}

/// Every broken rule: a module without a layer, a table row that lets a module import one of
/// its own layer or above, an import the table does not allow, and any cycle among modules.
fn violations(
    layers: &BTreeMap<String, Layer>,
    modules: &BTreeSet<String>,
    edges: &[Edge],
) -> Vec<String> {
    let mut out = Vec::new();
    for m in modules {
        if !layers.contains_key(m) {
            out.push(format!("module `{m}` has no layer in ARCHITECTURE.md"));
        }
    }
    for (m, l) in layers {
        for to in &l.may_import {
            match layers.get(to) {
                Some(t) if t.rank < l.rank => {}
                Some(t) => out.push(format!(
                    "ARCHITECTURE.md lets `{m}` (layer {}) import `{to}` (layer {})",
                    l.rank, t.rank
                )),
                None => out.push(format!("ARCHITECTURE.md lets `{m}` import unknown `{to}`")),
            }
        }
    }
    for e in edges {
        match (layers.get(&e.from), layers.get(&e.to)) {
            (Some(a), Some(b)) if !a.may_import.contains(&e.to) => out.push(format!(
                "{}: `{}` (layer {}) imports `{}` (layer {}), which ARCHITECTURE.md does not allow",
                e.at, e.from, a.rank, e.to, b.rank
            )),
            (Some(_), None) => out.push(format!(
                "{}: `{}` imports `{}`, which has no layer",
                e.at, e.from, e.to
            )),
            _ => {}
        }
    }
    // Cycles, whatever the ranks say: depth-first search over the module graph.
    let mut graph: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for e in edges {
        graph.entry(&e.from).or_default().insert(&e.to);
    }
    fn dfs<'a>(
        n: &'a str,
        graph: &BTreeMap<&'a str, BTreeSet<&'a str>>,
        stack: &mut Vec<&'a str>,
        done: &mut BTreeSet<&'a str>,
        out: &mut Vec<String>,
    ) {
        if let Some(i) = stack.iter().position(|s| *s == n) {
            let mut cycle: Vec<&str> = stack[i..].to_vec();
            cycle.push(n);
            out.push(format!("import cycle: {}", cycle.join(" -> ")));
            return;
        }
        if !done.insert(n) {
            return;
        }
        stack.push(n);
        for m in graph.get(n).into_iter().flatten() {
            dfs(m, graph, stack, done, out);
        }
        stack.pop();
    }
    let mut done = BTreeSet::new();
    for n in graph.keys() {
        dfs(n, &graph, &mut vec![], &mut done, &mut out);
    }
    out
}

#[test]
fn imports_go_down_the_layers() {
    let layers = layers_from_architecture();
    let (edges, modules) = edges_of_src();
    assert!(
        edges.len() > 50,
        "the scan finds the crate's imports ({} found)",
        edges.len()
    );
    let v = violations(&layers, &modules, &edges);
    assert!(v.is_empty(), "layer rules broken:\n{}", v.join("\n"));
    // Every layer of the table exists in src/ (a renamed module must be renamed there too).
    for m in layers.keys() {
        assert!(
            modules.contains(m),
            "ARCHITECTURE.md lists `{m}`, which src/ lacks"
        );
    }
}

fn edge(from: &str, to: &str) -> Edge {
    Edge {
        from: from.into(),
        to: to.into(),
        at: "fixture".into(),
    }
}

fn fixture_layers() -> BTreeMap<String, Layer> {
    [
        ("base", 0, vec![]),
        ("syntax", 2, vec!["base"]),
        ("ir", 4, vec!["base"]),
        ("check", 5, vec!["base", "syntax", "ir"]),
        ("robust", 5, vec!["base", "ir"]),
    ]
    .into_iter()
    .map(|(m, rank, may)| {
        (
            m.to_string(),
            Layer {
                rank,
                may_import: may.into_iter().map(String::from).collect(),
            },
        )
    })
    .collect()
}

#[test]
fn an_upward_import_a_forbidden_one_and_a_cycle_are_caught() {
    let layers = fixture_layers();
    let modules: BTreeSet<String> = layers.keys().cloned().collect();
    let good = [
        edge("check", "ir"),
        edge("ir", "base"),
        edge("robust", "ir"),
    ];
    assert!(violations(&layers, &modules, &good).is_empty());
    // The IR reaching back into the checker.
    let up = [edge("check", "ir"), edge("ir", "check")];
    let v = violations(&layers, &modules, &up);
    assert!(
        v.iter()
            .any(|s| s.contains("`ir` (layer 4) imports `check` (layer 5)")),
        "{v:?}"
    );
    assert!(v.iter().any(|s| s.starts_with("import cycle: ")), "{v:?}");
    // Two modules of one layer importing each other.
    assert_eq!(
        violations(&layers, &modules, &[edge("robust", "check")]).len(),
        1
    );
    // A backend seeing the syntax tree: downward, but not allowed.
    let v = violations(&layers, &modules, &[edge("robust", "syntax")]);
    assert_eq!(v.len(), 1, "{v:?}");
    // A new module must be given a layer.
    let mut more = modules.clone();
    more.insert("flowsheet".into());
    let v = violations(&layers, &more, &good);
    assert_eq!(v, ["module `flowsheet` has no layer in ARCHITECTURE.md"]);
    // The table itself may not point up.
    let mut bad = layers.clone();
    if let Some(l) = bad.get_mut("ir") {
        l.may_import.insert("check".into());
    }
    let v = violations(&bad, &modules, &good);
    assert!(
        v.iter()
            .any(|s| s.contains("lets `ir` (layer 4) import `check`")),
        "{v:?}"
    );
}

#[test]
fn crate_references_are_found_in_every_form() {
    let names = |code: &str, path: &[&str]| -> Vec<String> {
        let path: Vec<String> = path.iter().map(|s| s.to_string()).collect();
        crate_refs(&code_only(code), &path)
            .into_iter()
            .map(|(n, _)| n)
            .collect()
    };
    assert_eq!(names("use crate::ir::{Expr, Model};", &["check"]), ["ir"]);
    assert_eq!(
        names(
            "use crate::{check::eval, ir, units::{Dim, Unit}};",
            &["robust"]
        ),
        ["check", "ir", "units"]
    );
    assert_eq!(
        names("use crate::{\n    conic,\n    ir::Expr,\n};", &["robust"]),
        ["conic", "ir"]
    );
    assert_eq!(
        names("let x = crate::conic::solve(&p);", &["robust"]),
        ["conic"]
    );
    assert_eq!(
        names("/// see [`crate::driver`]", &["ir"]),
        Vec::<String>::new()
    );
    assert_eq!(
        names("/* crate::driver */ let a = 1;", &["ir"]),
        Vec::<String>::new()
    );
    assert_eq!(
        names(
            "let s = \"crate::x\"; let q = '\"'; crate::ir::f();",
            &["check"]
        ),
        ["ir"]
    );
    assert_eq!(
        names("let s = \"a\nb crate::x\";", &["check"]),
        Vec::<String>::new()
    );
    assert_eq!(
        names("fn f<'a>(x: &'a str) { crate::ir::g() }", &["check"]),
        ["ir"]
    );
    assert_eq!(names("my_crate::ir", &["check"]), Vec::<String>::new());
    // `super::` climbs to the crate root from a top-level module's file...
    assert_eq!(names("use super::ir::Expr;", &["check"]), ["ir"]);
    // ...and twice from a submodule; once from a submodule stays inside.
    assert_eq!(
        names("use super::super::syntax::ast;", &["check", "items"]),
        ["syntax"]
    );
    assert_eq!(
        names("use super::eval::Scope;", &["check", "items"]),
        Vec::<String>::new()
    );
}
