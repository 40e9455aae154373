//! Loading a model and everything it `use`s: path resolution relative to the importing file and
//! to the standard library, cycle detection, and parsing. File access goes through
//! [`FileSystem`] so that the library itself does no IO.

use crate::error::{codes, Error};
use crate::syntax::ast::{ItemKind, Module, Span, UseTarget};
use crate::syntax::parse;
use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};

/// Read access to model files.
pub trait FileSystem {
    fn read(&self, path: &Path) -> Option<String>;
}

pub use crate::base::{SourceFile, SourceMap};

/// Everything `load` found: the sources, the parsed modules in dependency order (every module
/// after the modules it uses), and errors.
pub struct Loaded {
    pub sources: SourceMap,
    pub modules: Vec<Module>,
    pub errors: Vec<Error>,
}

/// Removes `.` and resolves `..` without touching the file system.
pub fn normalize(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if !out.pop() {
                    out.push("..");
                }
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}

struct Loader<'a> {
    fs: &'a dyn FileSystem,
    stdlib: PathBuf,
    by_path: HashMap<PathBuf, usize>,
    sources: SourceMap,
    parsed: Vec<Option<Module>>,
    stack: Vec<usize>,
    order: Vec<usize>,
    errors: Vec<Error>,
}

/// Loads `roots` (already read by the caller, as `(path, text)`) and their imports.
pub fn load(roots: &[(PathBuf, String)], stdlib: &Path, fs: &dyn FileSystem) -> Loaded {
    let mut l = Loader {
        fs,
        stdlib: normalize(stdlib),
        by_path: HashMap::new(),
        sources: SourceMap::default(),
        parsed: vec![],
        stack: vec![],
        order: vec![],
        errors: vec![],
    };
    for (path, text) in roots {
        let p = normalize(path);
        if !l.by_path.contains_key(&p) {
            l.visit(p, text.clone());
        }
    }
    let mut modules = Vec::new();
    for id in l.order {
        if let Some(m) = l.parsed[id].take() {
            modules.push(m);
        }
    }
    Loaded {
        sources: l.sources,
        modules,
        errors: l.errors,
    }
}

impl Loader<'_> {
    fn visit(&mut self, path: PathBuf, text: String) -> usize {
        // Editors may save UTF-8 with a byte-order mark; it is not part of the model (and the
        // stored text is what spans point into).
        let text = match text.strip_prefix('\u{feff}') {
            Some(rest) => rest.to_string(),
            None => text,
        };
        let id = self.sources.files.len();
        self.by_path.insert(path.clone(), id);
        self.sources.files.push(SourceFile {
            name: path.display().to_string(),
            text,
        });
        self.parsed.push(None);
        let module = match parse(id, &self.sources.files[id].text) {
            Ok(m) => m,
            Err(e) => {
                self.errors.push(e.to_error());
                self.order.push(id);
                return id;
            }
        };
        self.stack.push(id);
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        for item in &module.items {
            let ItemKind::Use { target, span } = &item.kind else {
                continue;
            };
            let candidates = self.candidates(target, &dir);
            self.import(&candidates, *span, target);
        }
        self.stack.pop();
        self.parsed[id] = Some(module);
        self.order.push(id);
        id
    }

    fn candidates(&self, target: &UseTarget, dir: &Path) -> Vec<PathBuf> {
        match target {
            UseTarget::Path(p) => vec![normalize(&dir.join(p))],
            UseTarget::Module(parts) => {
                let names: Vec<&str> = parts.iter().map(|p| p.name.as_str()).collect();
                if names.first() == Some(&"stdlib") && names.len() > 1 {
                    let rel: PathBuf = names[1..].iter().collect();
                    vec![normalize(&self.stdlib.join(rel).with_extension("aro"))]
                } else {
                    let rel: PathBuf = names.iter().collect();
                    let rel = rel.with_extension("aro");
                    vec![
                        normalize(&dir.join(&rel)),
                        normalize(&self.stdlib.join(&rel)),
                    ]
                }
            }
        }
    }

    fn import(&mut self, candidates: &[PathBuf], span: Span, target: &UseTarget) {
        for c in candidates {
            if let Some(&id) = self.by_path.get(c) {
                if let Some(pos) = self.stack.iter().position(|s| *s == id) {
                    let mut chain: Vec<String> = self.stack[pos..]
                        .iter()
                        .map(|s| self.sources.files[*s].name.clone())
                        .collect();
                    chain.push(self.sources.files[id].name.clone());
                    self.errors.push(
                        Error::new(codes::IMPORT_CYCLE, "import cycle", span)
                            .label(format!("`{}` is already being loaded", self.sources.files[id].name))
                            .note(format!("the cycle is {}", chain.join(" -> ")))
                            .help("move what both files need into a third file that each of them uses"),
                    );
                }
                return;
            }
            if let Some(text) = self.fs.read(c) {
                self.visit(c.clone(), text);
                return;
            }
        }
        let shown = match target {
            UseTarget::Path(p) => format!("\"{p}\""),
            UseTarget::Module(parts) => parts
                .iter()
                .map(|p| p.name.as_str())
                .collect::<Vec<_>>()
                .join("::"),
        };
        let looked: Vec<String> = candidates.iter().map(|c| c.display().to_string()).collect();
        self.errors.push(
            Error::new(
                codes::IMPORT_NOT_FOUND,
                format!("cannot find module {shown}"),
                span,
            )
            .label("no such file")
            .note(format!("looked for {}", looked.join(" and "))),
        );
    }
}
