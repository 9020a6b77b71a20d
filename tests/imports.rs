//! The house's structure, checked: no import circle among the files of a crate, and
//! every crate's manifest names only the crates of the layers below it
//! (ARCHITECTURE.md, "Layers").
//!
//! Circles are read from the source, as `farm-studio look` reads them: every `.rs`
//! under `crates/*/src` is a module of its crate (its place from the `mod`
//! declarations, from `lib.rs` or `main.rs` down), and a file's arrows are the names it
//! takes from the other files of its crate: `use crate::...`, `super::...`,
//! `self::...` and paths through a child module or a module imported by name, in `use`
//! items and in code (attributes included, so `#[openapi(paths(crate::ops::healthz))]`
//! is an arrow to `ops.rs`). Comments, strings and `#[cfg(test)]` items are left out: a
//! test module is no room. A name taken from an ancestor module (a child's `super::X`,
//! anything's `crate::X` from `lib.rs`) is no arrow: the parent declares the child and
//! hands its names on, the child works under it. Names are not followed through
//! re-exports: `crate::X` is from `lib.rs` even where `lib.rs` has `pub use a::X`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// What the parser needs of Rust's tokens: comments, strings, chars and lifetimes are
/// dropped; `::` is one token.
#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    Colons,
    Punct(char),
}

fn tokens(src: &str) -> Vec<Tok> {
    let c: Vec<char> = src.chars().collect();
    let at = |i: usize| c.get(i).copied().unwrap_or('\0');
    let is_ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let mut out = Vec::new();
    let mut i = 0;
    // Past a string's closing quote, from just after its opening one.
    let skip_string = |mut i: usize| {
        while i < c.len() && c[i] != '"' {
            i += if c[i] == '\\' { 2 } else { 1 };
        }
        i + 1
    };
    while i < c.len() {
        let ch = c[i];
        if ch.is_whitespace() {
            i += 1;
        } else if ch == '/' && at(i + 1) == '/' {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && at(i + 1) == '*' {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && at(i + 1) == '*' {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && at(i + 1) == '/' {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if ch == '"' {
            i = skip_string(i + 1);
        } else if ch == '\'' {
            if at(i + 1) == '\\' {
                i += 2;
                while i < c.len() && c[i] != '\'' {
                    i += 1;
                }
                i += 1;
            } else if at(i + 2) == '\'' {
                i += 3;
            } else {
                // A lifetime or a label.
                i += 1;
                while i < c.len() && is_ident(c[i]) {
                    i += 1;
                }
            }
        } else if is_ident(ch) {
            let start = i;
            while i < c.len() && is_ident(c[i]) {
                i += 1;
            }
            let word: String = c[start..i].iter().collect();
            let hashes = (i..).take_while(|&j| at(j) == '#').count();
            if matches!(word.as_str(), "r" | "br" | "cr") && at(i + hashes) == '"' {
                // A raw string: to the quote followed by as many hashes.
                i += hashes + 1;
                while i < c.len() && !(c[i] == '"' && (1..=hashes).all(|k| at(i + k) == '#')) {
                    i += 1;
                }
                i += hashes + 1;
            } else if matches!(word.as_str(), "b" | "c") && at(i) == '"' {
                i = skip_string(i + 1);
            } else if word == "b" && at(i) == '\'' {
                i += if at(i + 1) == '\\' { 1 } else { 0 };
                i += 3;
            } else {
                out.push(Tok::Ident(word));
            }
        } else if ch == ':' && at(i + 1) == ':' {
            out.push(Tok::Colons);
            i += 2;
        } else {
            out.push(Tok::Punct(ch));
            i += 1;
        }
    }
    out
}

/// A path a file names, in the module it names it from (the file's module, or an
/// inline module inside it: `scope`).
#[derive(Debug)]
struct Named {
    scope: Vec<String>,
    path: Vec<String>,
    /// From a `use` item (its leaf may be `*` or `self`), not a path in code.
    used: bool,
    /// The name a `use` item binds (`as` or its leaf).
    alias: Option<String>,
}

/// One file as the parser reads it.
#[derive(Debug, Default)]
struct Parsed {
    /// `mod name;` declarations (scope, name), but those under `#[cfg(test)]`...
    children: Vec<(Vec<String>, String)>,
    /// ...which are here: test modules in files of their own, no rooms.
    tests: Vec<(Vec<String>, String)>,
    /// Inline `mod name { ... }` modules, as scopes.
    inline: Vec<Vec<String>>,
    named: Vec<Named>,
}

fn ident(t: Option<&Tok>) -> Option<&str> {
    match t {
        Some(Tok::Ident(s)) => Some(s),
        _ => None,
    }
}

/// The index past the bracketed group that opens at `i` (`(`, `[` or `{`).
fn past_group(toks: &[Tok], mut i: usize) -> usize {
    let mut depth = 0usize;
    while i < toks.len() {
        match toks[i] {
            Tok::Punct('(' | '[' | '{') => depth += 1,
            Tok::Punct(')' | ']' | '}') => {
                depth -= 1;
                if depth == 0 {
                    return i + 1;
                }
            }
            _ => {}
        }
        i += 1;
    }
    i
}

/// The index past the item that starts at `i`: its `;` or its body's `}`.
fn past_item(toks: &[Tok], mut i: usize) -> usize {
    while i < toks.len() {
        match toks[i] {
            Tok::Punct(';') => return i + 1,
            Tok::Punct('{') => return past_group(toks, i),
            Tok::Punct('(' | '[') => i = past_group(toks, i),
            _ => i += 1,
        }
    }
    i
}

/// A `use` tree from `i` (past `use`) to its `;`: each leaf path with the name it binds.
fn use_tree(
    toks: &[Tok],
    mut i: usize,
    prefix: &[String],
    out: &mut Vec<(Vec<String>, String)>,
) -> usize {
    let mut path = prefix.to_vec();
    loop {
        match toks.get(i) {
            Some(Tok::Colons) => i += 1,
            Some(Tok::Ident(s)) if s == "as" => {
                let alias = ident(toks.get(i + 1)).unwrap_or("_").to_owned();
                out.push((std::mem::take(&mut path), alias));
                i += 2;
            }
            Some(Tok::Ident(s)) => {
                path.push(s.clone());
                i += 1;
            }
            Some(Tok::Punct('*')) => {
                path.push("*".into());
                i += 1;
            }
            Some(Tok::Punct('{')) => {
                i += 1;
                while !matches!(toks.get(i), Some(Tok::Punct('}')) | None) {
                    i = use_tree(toks, i, &path, out);
                    if matches!(toks.get(i), Some(Tok::Punct(','))) {
                        i += 1;
                    }
                }
                path.clear();
                i += 1;
            }
            _ => {
                // `,` `}` or `;`: the end of this branch.
                if let Some(leaf) = path.last() {
                    let name = if leaf == "self" && path.len() > 1 {
                        path[path.len() - 2].clone()
                    } else {
                        leaf.clone()
                    };
                    out.push((path, name));
                }
                return i;
            }
        }
    }
}

fn parse(src: &str) -> Parsed {
    let toks = tokens(src);
    let mut parsed = Parsed::default();
    // Inline modules open: (name, the brace depth inside them).
    let mut open: Vec<(String, usize)> = Vec::new();
    let mut depth = 0;
    let mut i = 0;
    let scope = |open: &[(String, usize)]| open.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    while i < toks.len() {
        let next = |k: usize| toks.get(i + k);
        match &toks[i] {
            Tok::Punct('#') if matches!(next(1), Some(Tok::Punct('['))) => {
                let end = past_group(&toks, i + 1);
                let cfg_test = toks[i + 2..end - 1]
                    == [
                        Tok::Ident("cfg".into()),
                        Tok::Punct('('),
                        Tok::Ident("test".into()),
                        Tok::Punct(')'),
                    ];
                if !cfg_test {
                    // An attribute's paths are the file's too: step inside.
                    i += 2;
                    continue;
                }
                // Past the other attributes to the test item, and past it.
                let mut j = end;
                while matches!(toks.get(j), Some(Tok::Punct('#'))) {
                    j = past_group(&toks, j + 1);
                }
                if let (Some("mod"), Some(name), Some(Tok::Punct(';'))) =
                    (ident(toks.get(j)), ident(toks.get(j + 1)), toks.get(j + 2))
                {
                    parsed.tests.push((scope(&open), name.to_owned()));
                }
                i = past_item(&toks, j);
            }
            Tok::Punct('{') => {
                depth += 1;
                i += 1;
            }
            Tok::Punct('}') => {
                depth -= 1;
                while open.last().is_some_and(|(_, d)| *d > depth) {
                    open.pop();
                }
                i += 1;
            }
            Tok::Ident(kw) if kw == "mod" => {
                let name = ident(next(1)).expect("a module's name").to_owned();
                match next(2) {
                    Some(Tok::Punct(';')) => parsed.children.push((scope(&open), name)),
                    Some(Tok::Punct('{')) => {
                        open.push((name, depth + 1));
                        parsed.inline.push(scope(&open));
                    }
                    t => panic!("mod {name} followed by {t:?}"),
                }
                i += 2;
            }
            Tok::Ident(kw) if kw == "use" && !matches!(next(1), Some(Tok::Punct('<'))) => {
                let mut leaves = Vec::new();
                i = use_tree(&toks, i + 1, &[], &mut leaves);
                for (path, alias) in leaves {
                    parsed.named.push(Named {
                        scope: scope(&open),
                        path,
                        used: true,
                        alias: Some(alias),
                    });
                }
            }
            Tok::Ident(head)
                if matches!(next(1), Some(Tok::Colons))
                    && !matches!(
                        i.checked_sub(1).map(|p| &toks[p]),
                        Some(Tok::Colons | Tok::Punct('$'))
                    ) =>
            {
                let mut path = vec![head.clone()];
                let mut j = i + 1;
                while let (Some(Tok::Colons), Some(seg)) = (toks.get(j), ident(toks.get(j + 1))) {
                    path.push(seg.to_owned());
                    j += 2;
                }
                parsed.named.push(Named {
                    scope: scope(&open),
                    path,
                    used: false,
                    alias: None,
                });
                i = j;
            }
            _ => i += 1,
        }
    }
    parsed
}

/// One file of a crate: where it is, its module path from the crate root, what it says.
struct File {
    path: PathBuf,
    module: Vec<String>,
    parsed: Parsed,
}

/// An arrow between two files of a crate, with the names that carry it.
type Arrows = BTreeMap<(usize, usize), BTreeSet<String>>;

/// The file of module `name`, declared in `scope` (inline modules) of the file `path`.
fn child_file(path: &Path, scope: &[String], name: &str) -> PathBuf {
    let mod_rs = matches!(
        path.file_name().and_then(|n| n.to_str()),
        Some("lib.rs" | "main.rs" | "mod.rs")
    );
    let dir = if mod_rs {
        path.parent().unwrap().to_owned()
    } else {
        path.with_extension("")
    };
    let dir = scope.iter().fold(dir, |d, s| d.join(s));
    let flat = dir.join(format!("{name}.rs"));
    if flat.exists() {
        flat
    } else {
        dir.join(name).join("mod.rs")
    }
}

/// Every file of the crate rooted at `root_file` (`src/lib.rs` or `src/main.rs`), and
/// the arrows between them.
fn crate_graph(root_file: &Path) -> (Vec<File>, Arrows) {
    let read = |path: &Path| {
        let text =
            std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        parse(&text)
    };
    let mut files = vec![File {
        path: root_file.to_owned(),
        module: Vec::new(),
        parsed: read(root_file),
    }];
    // Module path -> the file that holds it (a file module, or an inline one).
    let mut holder: BTreeMap<Vec<String>, usize> = BTreeMap::from([(Vec::new(), 0)]);
    let mut next = 0;
    while next < files.len() {
        let (path, module) = (files[next].path.clone(), files[next].module.clone());
        for scope in &files[next].parsed.inline {
            holder.insert([module.clone(), scope.clone()].concat(), next);
        }
        let children = files[next].parsed.children.clone();
        for (scope, name) in children {
            let file = child_file(&path, &scope, &name);
            let module = [module.clone(), scope, vec![name]].concat();
            holder.insert(module.clone(), files.len());
            files.push(File {
                parsed: read(&file),
                path: file,
                module,
            });
        }
        next += 1;
    }

    let mut arrows = Arrows::new();
    for (from, file) in files.iter().enumerate() {
        // The modules this file imported by name, per scope: `use crate::engine;`.
        let mut aliases: BTreeMap<(Vec<String>, String), Vec<String>> = BTreeMap::new();
        let absolute = |named: &Named, aliases: &BTreeMap<(Vec<String>, String), Vec<String>>| {
            let here = [file.module.clone(), named.scope.clone()].concat();
            let (head, rest) = named.path.split_first()?;
            let base = match head.as_str() {
                "crate" => Vec::new(),
                "self" => here.clone(),
                "super" => {
                    let ups = named.path.iter().take_while(|s| *s == "super").count();
                    let base = here[..here.len().checked_sub(ups)?].to_vec();
                    return Some([base, named.path[ups..].to_vec()].concat());
                }
                _ => {
                    let child = [here.clone(), vec![head.clone()]].concat();
                    if holder.contains_key(&child) {
                        return Some([child, rest.to_vec()].concat());
                    }
                    let module = aliases.get(&(named.scope.clone(), head.clone()))?;
                    return Some([module.clone(), rest.to_vec()].concat());
                }
            };
            Some([base, rest.to_vec()].concat())
        };
        for named in file.parsed.named.iter().filter(|n| n.used) {
            let path = named.path.clone();
            let Some(mut target) = absolute(named, &aliases) else {
                continue;
            };
            if target.last().is_some_and(|s| s == "self") {
                target.pop();
            }
            if holder.contains_key(&target) && path.last().is_some_and(|s| s != "*") {
                let alias = named.alias.clone().unwrap();
                aliases.insert((named.scope.clone(), alias), target);
            }
        }
        for named in &file.parsed.named {
            let Some(target) = absolute(named, &aliases) else {
                continue;
            };
            // The longest prefix that is a module: the file the name is from.
            let Some(len) = (0..=target.len())
                .rev()
                .find(|&n| holder.contains_key(&target[..n]))
            else {
                continue;
            };
            let to = holder[&target[..len]];
            let name = match target.get(len) {
                Some(name) => name.clone(),
                // A module imported by name is an arrow where its names are used.
                None if named.used && named.path.last().is_some_and(|s| s != "*") => continue,
                None => "*".to_owned(),
            };
            let ancestor = files[from].module.starts_with(&files[to].module);
            if to != from && !ancestor {
                arrows.entry((from, to)).or_default().insert(name);
            }
        }
    }
    (files, arrows)
}

/// The strongly connected parts of more than one file (Tarjan's algorithm): the circles.
fn circles(n: usize, arrows: &Arrows) -> Vec<Vec<usize>> {
    struct Walk<'a> {
        arrows: &'a Arrows,
        index: Vec<Option<usize>>,
        low: Vec<usize>,
        on_stack: Vec<bool>,
        stack: Vec<usize>,
        next: usize,
        found: Vec<Vec<usize>>,
    }
    impl Walk<'_> {
        fn visit(&mut self, v: usize) {
            self.index[v] = Some(self.next);
            self.low[v] = self.next;
            self.next += 1;
            self.stack.push(v);
            self.on_stack[v] = true;
            let outs: Vec<usize> = self
                .arrows
                .keys()
                .filter(|(a, _)| *a == v)
                .map(|(_, b)| *b)
                .collect();
            for w in outs {
                match self.index[w] {
                    None => {
                        self.visit(w);
                        self.low[v] = self.low[v].min(self.low[w]);
                    }
                    Some(iw) if self.on_stack[w] => self.low[v] = self.low[v].min(iw),
                    Some(_) => {}
                }
            }
            if Some(self.low[v]) == self.index[v] {
                let mut part = Vec::new();
                loop {
                    let w = self.stack.pop().unwrap();
                    self.on_stack[w] = false;
                    part.push(w);
                    if w == v {
                        break;
                    }
                }
                if part.len() > 1 {
                    part.sort();
                    self.found.push(part);
                }
            }
        }
    }
    let mut walk = Walk {
        arrows,
        index: vec![None; n],
        low: vec![0; n],
        on_stack: vec![false; n],
        stack: Vec::new(),
        next: 0,
        found: Vec::new(),
    };
    for v in 0..n {
        if walk.index[v].is_none() {
            walk.visit(v);
        }
    }
    walk.found.sort();
    walk.found
}

fn crates() -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(root().join("crates"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("Cargo.toml").exists())
        .collect();
    dirs.sort();
    dirs
}

fn rust_files(dir: &Path, out: &mut BTreeSet<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.insert(path);
        }
    }
}

#[test]
fn no_file_imports_from_a_file_that_imports_back_from_it() {
    let base = root().canonicalize().unwrap();
    let shown = |p: &Path| {
        let p = p.canonicalize().unwrap();
        p.strip_prefix(&base).unwrap_or(&p).display().to_string()
    };
    let mut report = String::new();
    let mut read = 0;
    for dir in crates() {
        let mut unread = BTreeSet::new();
        rust_files(&dir.join("src"), &mut unread);
        for root_file in ["src/lib.rs", "src/main.rs"].map(|f| dir.join(f)) {
            if !root_file.exists() {
                continue;
            }
            let (files, arrows) = crate_graph(&root_file);
            for file in &files {
                unread.remove(&file.path);
                for (scope, name) in &file.parsed.tests {
                    unread.remove(&child_file(&file.path, scope, name));
                }
            }
            read += files.len();
            for part in circles(files.len(), &arrows) {
                let names: Vec<String> = part.iter().map(|&f| shown(&files[f].path)).collect();
                report += &format!("circle of {}: {}\n", part.len(), names.join(", "));
                for ((a, b), taken) in &arrows {
                    if part.contains(a) && part.contains(b) {
                        let taken: Vec<&str> = taken.iter().map(String::as_str).collect();
                        report += &format!(
                            "  {} -> {}: {}\n",
                            shown(&files[*a].path),
                            shown(&files[*b].path),
                            taken.join(", ")
                        );
                    }
                }
            }
        }
        let unread: Vec<String> = unread.iter().map(|p| shown(p)).collect();
        assert!(
            unread.is_empty(),
            "neither a module of its crate nor a test module: {unread:?}"
        );
    }
    assert!(
        read >= 40,
        "only {read} files read: has the layout changed?"
    );
    assert!(report.is_empty(), "import circles:\n{report}");
}

/// ARCHITECTURE.md's layers: each crate and the crates of this workspace it may
/// depend on. The solver and the queue are the ground floor, side by side and
/// unaware of each other; the study joins them; the API serves the study; the binary
/// wires them all.
const LAYERS: [(&str, &[&str]); 5] = [
    ("cspm-solver", &[]),
    ("cspm-queue", &[]),
    ("cspm-study", &["cspm-solver", "cspm-queue"]),
    ("cspm-api", &["cspm-study", "cspm-queue", "cspm-solver"]),
    (
        "cspm",
        &["cspm-api", "cspm-study", "cspm-queue", "cspm-solver"],
    ),
];

/// What the solver must build without: it does no I/O and knows nothing of async.
const NOT_IN_THE_SOLVER: [&str; 6] = ["tokio", "sqlx", "axum", "hyper", "reqwest", "ureq"];

/// The packages a manifest depends on to build (normal and build dependencies, for
/// every target; not dev-dependencies).
fn build_dependencies(manifest: &toml::Table) -> BTreeSet<String> {
    let targets = manifest
        .get("target")
        .and_then(|t| t.as_table())
        .into_iter()
        .flat_map(|t| t.values())
        .filter_map(|t| t.as_table());
    let mut names = BTreeSet::new();
    for section in std::iter::once(manifest).chain(targets) {
        for key in ["dependencies", "build-dependencies"] {
            let Some(deps) = section.get(key).and_then(|d| d.as_table()) else {
                continue;
            };
            for (key, spec) in deps {
                let package = spec.get("package").and_then(|p| p.as_str());
                names.insert(package.unwrap_or(key).to_owned());
            }
        }
    }
    names
}

#[test]
fn each_crate_depends_only_on_the_layers_below_it() {
    let workspace: BTreeSet<&str> = LAYERS.iter().map(|(name, _)| *name).collect();
    let mut seen = BTreeSet::new();
    for dir in crates() {
        let path = dir.join("Cargo.toml");
        let manifest: toml::Table = std::fs::read_to_string(&path).unwrap().parse().unwrap();
        let name = manifest["package"]["name"].as_str().unwrap().to_owned();
        let Some((_, below)) = LAYERS.iter().find(|(n, _)| *n == name) else {
            panic!(
                "{name} ({}) has no layer in LAYERS and ARCHITECTURE.md",
                path.display()
            );
        };
        let deps = build_dependencies(&manifest);
        for dep in deps.iter().filter(|d| workspace.contains(d.as_str())) {
            assert!(
                below.contains(&dep.as_str()),
                "{name} depends on {dep}, which is not below it (ARCHITECTURE.md, \"Layers\")"
            );
        }
        if name == "cspm-solver" {
            for banned in NOT_IN_THE_SOLVER {
                assert!(!deps.contains(banned), "cspm-solver depends on {banned}");
            }
        }
        seen.insert(name);
    }
    assert_eq!(seen.len(), LAYERS.len(), "every layer is a crate: {seen:?}");
}
