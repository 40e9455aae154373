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

/// The layers table of ARCHITECTURE.md: module -> rank.
fn layers_from_architecture() -> BTreeMap<String, u32> {
    let text = std::fs::read_to_string("ARCHITECTURE.md").expect("ARCHITECTURE.md");
    let section = text
        .split("\n## Layers")
        .nth(1)
        .expect("ARCHITECTURE.md has a `## Layers` section");
    let section = section.split("\n## ").next().unwrap_or(section);
    let mut ranks = BTreeMap::new();
    for line in section.lines() {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        // | rank | modules | may import |
        if cells.len() < 4 {
            continue;
        }
        let Ok(rank) = cells[1].parse::<u32>() else {
            continue;
        };
        for m in cells[2].split('`').skip(1).step_by(2) {
            ranks.insert(m.to_string(), rank);
        }
    }
    assert!(
        ranks.len() >= 5,
        "the layers table lists the modules: {ranks:?}"
    );
    ranks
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

/// The top-level module a file of `src/` belongs to (`src/check/items/mod.rs` -> `check`);
/// `None` for the crate roots.
fn module_of(path: &Path) -> Option<String> {
    let rel = path.strip_prefix("src").ok()?;
    let first = rel.components().next()?.as_os_str().to_string_lossy();
    let name = first.trim_end_matches(".rs").to_string();
    (name != "lib" && name != "main").then_some(name)
}

/// Removes `//` comments (doc links are not imports) and the contents of string literals.
fn code_only(line: &str) -> String {
    let mut out = String::new();
    let mut in_str = false;
    let mut prev = ' ';
    let chars: Vec<char> = line.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if in_str {
            if c == '"' && prev != '\\' {
                in_str = false;
            }
        } else if c == '"' {
            in_str = true;
        } else if c == '/' && chars.get(i + 1) == Some(&'/') {
            break;
        } else {
            out.push(c);
        }
        prev = if prev == '\\' && c == '\\' { ' ' } else { c };
        i += 1;
    }
    out
}

/// The top-level modules named after `crate::` in a line of code, including every name of a
/// group `crate::{a, b::c}`.
fn crate_refs(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find("crate::") {
        // `aro_crate::` and the like are not `crate::`.
        let before = rest[..i].chars().last();
        rest = &rest[i + "crate::".len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        if let Some(group) = rest.strip_prefix('{') {
            let mut depth = 1;
            let mut token = String::new();
            let mut at_start = true;
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    ',' if depth == 1 => {
                        if !token.is_empty() {
                            out.push(std::mem::take(&mut token));
                        }
                        at_start = true;
                        continue;
                    }
                    _ => {}
                }
                if depth == 1 && at_start {
                    if c.is_alphanumeric() || c == '_' {
                        token.push(c);
                        continue;
                    } else if !token.is_empty() {
                        out.push(std::mem::take(&mut token));
                        at_start = false;
                    }
                }
            }
            if !token.is_empty() {
                out.push(token);
            }
        } else {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                out.push(name);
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
        let Some(from) = module_of(f) else {
            continue;
        };
        modules.insert(from.clone());
        let text = std::fs::read_to_string(f).expect("readable source");
        for (n, line) in text.lines().enumerate() {
            for to in crate_refs(&code_only(line)) {
                if to != from && to != "self" {
                    edges.push(Edge {
                        from: from.clone(),
                        to,
                        at: format!("{}:{}", f.display(), n + 1),
                    });
                }
            }
        }
    }
    (edges, modules)
}

/// Every broken rule: a module without a layer, an import that is not strictly downward, and
/// any cycle among modules.
fn violations(
    ranks: &BTreeMap<String, u32>,
    modules: &BTreeSet<String>,
    edges: &[Edge],
) -> Vec<String> {
    let mut out = Vec::new();
    for m in modules {
        if !ranks.contains_key(m) {
            out.push(format!("module `{m}` has no layer in ARCHITECTURE.md"));
        }
    }
    for e in edges {
        match (ranks.get(&e.from), ranks.get(&e.to)) {
            (Some(a), Some(b)) if b >= a => out.push(format!(
                "{}: `{}` (layer {a}) imports `{}` (layer {b}); imports must go to a lower layer",
                e.at, e.from, e.to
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
    let ranks = layers_from_architecture();
    let (edges, modules) = edges_of_src();
    assert!(
        edges.len() > 50,
        "the scan finds the crate's imports ({} found)",
        edges.len()
    );
    let v = violations(&ranks, &modules, &edges);
    assert!(v.is_empty(), "layer rules broken:\n{}", v.join("\n"));
    // Every layer of the table exists in src/ (a renamed module must be renamed there too).
    for m in ranks.keys() {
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

#[test]
fn an_upward_import_and_a_cycle_are_caught() {
    let ranks: BTreeMap<String, u32> = [("base", 0), ("ir", 4), ("check", 5), ("robust", 5)]
        .into_iter()
        .map(|(m, r)| (m.to_string(), r))
        .collect();
    let modules: BTreeSet<String> = ranks.keys().cloned().collect();
    let good = [
        edge("check", "ir"),
        edge("ir", "base"),
        edge("robust", "ir"),
    ];
    assert!(violations(&ranks, &modules, &good).is_empty());
    // The IR reaching back into the checker.
    let up = [edge("check", "ir"), edge("ir", "check")];
    let v = violations(&ranks, &modules, &up);
    assert!(
        v.iter()
            .any(|s| s.contains("`ir` (layer 4) imports `check` (layer 5)")),
        "{v:?}"
    );
    assert!(v.iter().any(|s| s.starts_with("import cycle: ")), "{v:?}");
    // Two backends of one layer importing each other.
    let side = [edge("robust", "check")];
    assert_eq!(violations(&ranks, &modules, &side).len(), 1);
    // A new module must be given a layer.
    let mut more = modules.clone();
    more.insert("flowsheet".into());
    let v = violations(&ranks, &more, &good);
    assert_eq!(v, ["module `flowsheet` has no layer in ARCHITECTURE.md"]);
}

#[test]
fn crate_references_are_found_in_every_form() {
    assert_eq!(crate_refs("use crate::ir::{Expr, Model};"), ["ir"]);
    assert_eq!(
        crate_refs("use crate::{check::eval, ir, units::{Dim, Unit}};"),
        ["check", "ir", "units"]
    );
    assert_eq!(crate_refs("let x = crate::conic::solve(&p);"), ["conic"]);
    assert_eq!(
        crate_refs(&code_only("/// see [`crate::driver`]")),
        Vec::<String>::new()
    );
    assert_eq!(
        crate_refs(&code_only("let s = \"crate::x\";")),
        Vec::<String>::new()
    );
    assert_eq!(crate_refs("my_crate::ir"), Vec::<String>::new());
}
