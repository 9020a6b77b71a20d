//! Keeps the documentation honest: every path ARCHITECTURE.md names exists, every
//! relative link of README.md, ARCHITECTURE.md, BENCHMARKS.md and docs/ resolves,
//! README's test command is the one CI runs, the docs' examples are what the code
//! serves, the solver's manifest has no async or database dependency, and
//! PostgreSQL is built only when asked for.

use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// The code map's entries are a nested list: "- `crates/solver/` ..." at the left
/// margin names a crate, whose files ("  - `kernel.rs`: ...") are under its `src/`;
/// a one-folder entry inside a crate ("  - `line/`: ...") is a folder of that `src/`,
/// and the files of its own line, of the lines that continue it and of the entries
/// nested under it ("    - `layout.rs`: ...") are in that folder. A path with a
/// slash inside it is from the repository's root.
#[test]
fn architecture_md_names_only_paths_that_exist() {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    let mut checked = 0;
    // (the entry's indent, the folder its bare file names are in)
    let mut folders: Vec<(usize, std::path::PathBuf)> = Vec::new();
    let map = text
        .split("## Code map")
        .nth(1)
        .expect("a code map section");
    let map = map.split("\n## ").next().unwrap();
    for line in map.lines() {
        let indent = line.len() - line.trim_start().len();
        let entry = line.trim_start().starts_with("- ");
        if entry {
            while folders.last().is_some_and(|(at, _)| *at >= indent) {
                folders.pop();
            }
        }
        for (i, part) in line.split('`').enumerate() {
            if i % 2 == 0 || part.contains(' ') || !(part.ends_with('/') || part.ends_with(".rs")) {
                continue;
            }
            let first = i == 1 && entry;
            let path = if let Some(folder) = part.strip_suffix('/') {
                let inside_a_crate = folders.last().filter(|(_, base)| base.ends_with("src"));
                let path = match inside_a_crate {
                    Some((_, base)) if first && !folder.contains('/') => base.join(folder),
                    _ => root().join(part),
                };
                if first {
                    let base = if inside_a_crate.is_some() && !folder.contains('/') {
                        path.clone()
                    } else {
                        path.join("src")
                    };
                    folders.push((indent, base));
                }
                path
            } else if part.contains('/') {
                root().join(part)
            } else {
                let (_, base) = folders
                    .last()
                    .unwrap_or_else(|| panic!("ARCHITECTURE.md names {part} outside any folder"));
                base.join(part)
            };
            assert!(
                path.exists(),
                "ARCHITECTURE.md names {part}, which does not exist at {}",
                path.display()
            );
            checked += 1;
        }
    }
    assert!(
        checked >= 10,
        "only {checked} paths found: has the code map's format changed?"
    );
}

#[test]
fn solver_manifest_has_no_async_or_database() {
    let text = std::fs::read_to_string(root().join("crates/solver/Cargo.toml")).unwrap();
    let deps = text
        .split("[dependencies]")
        .nth(1)
        .unwrap()
        .split("\n[")
        .next()
        .unwrap();
    for banned in ["tokio", "sqlx", "axum", "hyper", "reqwest", "ureq"] {
        assert!(
            !deps.contains(banned),
            "cspm-solver must not depend on {banned}"
        );
    }
}

/// No query builds SQL from values: every statement in the queue is a string
/// literal with `$N` binds. The only text ever spliced into SQL is a constant column
/// list or expression (`SWEEP_AGGREGATES`, `RESULT_COLUMNS`, `CANCELLED_STATUS`,
/// `CANCELLED_PROGRESS`: `const` string literals), and only
/// with `sqlx::AssertSqlSafe`, which sqlx requires for any non-literal SQL.
#[test]
fn queue_sql_is_never_built_from_values() {
    // `sweep`, `order` and `lock` are the literal fragments `claim_sql` picks by
    // backend and scope (`&'static str`s, never values).
    const SPLICEABLE: [&str; 7] = [
        "SWEEP_AGGREGATES",
        "RESULT_COLUMNS",
        "CANCELLED_STATUS",
        "CANCELLED_PROGRESS",
        "sweep",
        "order",
        "lock",
    ];
    let src = root().join("crates/queue/src");
    let mut sql_formats = 0;
    let mut assert_safe = 0;
    for entry in std::fs::read_dir(&src).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        // queue.rs runs per-connection PRAGMAs built from typed options (numbers,
        // never request values); the audit is of the statements on data.
        if !path.ends_with("queue.rs") {
            assert_safe += text.matches("AssertSqlSafe(").count();
        }
        for name in SPLICEABLE {
            if let Some(at) = text.find(&format!("const {name}: &str = ")) {
                let rest = &text[at..];
                let end = rest.find("\";").expect("a literal");
                assert!(
                    !rest[..end].contains('{'),
                    "{name} in {} is a plain literal",
                    path.display()
                );
            }
        }
        for (at, _) in text.match_indices("format!(") {
            let rest = text[at + "format!(".len()..].trim_start();
            let Some(literal) = rest.strip_prefix('"') else {
                continue;
            };
            let end = literal.find('"').unwrap();
            let (literal, after) = (&literal[..end], literal[end + 1..].trim_start());
            let upper = literal.to_ascii_uppercase();
            if !["SELECT ", "INSERT ", "UPDATE ", "DELETE "]
                .iter()
                .any(|k| upper.contains(k))
            {
                continue;
            }
            sql_formats += 1;
            let unescaped = literal.replace("{{", "").replace("}}", "");
            for name in unescaped
                .split('{')
                .skip(1)
                .map(|p| p.split('}').next().unwrap())
            {
                assert!(
                    SPLICEABLE.contains(&name),
                    "{} splices `{name}` into SQL: {literal}",
                    path.display()
                );
            }
            assert!(
                after.starts_with(')'),
                "{}: SQL format! with arguments: {literal}",
                path.display()
            );
        }
    }
    assert!(sql_formats >= 1, "the check found the SQL it is about");
    assert_eq!(
        assert_safe, sql_formats,
        "every AssertSqlSafe is one of the audited format! statements"
    );
}

/// The documentation's own examples are what the code serves and runs (issue 21 item
/// 2): every route of the OpenAPI document but the dashboard's is a row of the route
/// table in docs/reference.md, and the `limits.json` docs/verification.md prints is
/// the sweep of the stability table in docs/validation/paper.md and of the counts
/// quoted beside it (docs/tables.py runs that very file).
#[test]
fn docs_list_every_route_and_the_limits_example_is_its_table() {
    let read = |page: &str| {
        std::fs::read_to_string(root().join(page)).unwrap_or_else(|e| panic!("{page}: {e}"))
    };
    let reference = read("docs/reference.md");
    let doc = tokio::runtime::Runtime::new()
        .unwrap()
        .block_on(cspm_api::openapi::openapi_json())
        .0;
    let doc = serde_json::to_value(&doc).unwrap();
    let mut checked = 0;
    for (path, ops) in doc["paths"].as_object().unwrap() {
        if path == "/" || path.starts_with("/assets") {
            continue;
        }
        for method in ops.as_object().unwrap().keys() {
            let row = format!("| `{} {path}", method.to_ascii_uppercase());
            assert!(
                reference.contains(&row),
                "docs/reference.md's route table lacks {row}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 11, "{checked} routes");

    let verification = read("docs/verification.md");
    let start = verification
        .find("cat > limits.json <<'JSON'\n")
        .expect("limits.json")
        + 27;
    let end = start + verification[start..].find("\nJSON\n").unwrap();
    let limits: serde_json::Value = serde_json::from_str(&verification[start..end]).unwrap();
    let grid = limits["grid"].as_object().unwrap();
    let points: usize = grid.values().map(|v| v.as_array().unwrap().len()).product();
    let h: Vec<f64> = grid["h_ratio"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let paper = read("docs/validation/paper.md");
    let section = &paper[paper
        .find("## Stability (issue")
        .expect("a Stability section")..];
    assert!(
        section.contains(&format!("{points} points")),
        "the text quotes the example's {points} points"
    );
    let rows: Vec<f64> = section
        .lines()
        .skip_while(|l| !l.starts_with("| h/dx |"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| l.split('|').nth(1).unwrap().trim().parse().unwrap())
        .collect();
    assert_eq!(rows, h, "one table row per h/dx of limits.json");
}

/// The anchors of a markdown file's headings, as GitHub makes them: the heading's
/// text in lower case, every character but letters, digits, spaces, `-` and `_`
/// dropped, spaces as `-`, and `-1`, `-2`, ... after a repeated one. Headings in
/// fenced code are not headings.
fn anchors(text: &str) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    let mut out = Vec::new();
    let mut fence = false;
    for line in text.lines() {
        if line.starts_with("```") {
            fence = !fence;
        }
        let hashes = line.chars().take_while(|&c| c == '#').count();
        if fence || hashes == 0 || hashes > 6 || !line[hashes..].starts_with(' ') {
            continue;
        }
        let slug: String = line[hashes..]
            .trim()
            .to_lowercase()
            .chars()
            .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
            .map(|c| if c == ' ' { '-' } else { c })
            .collect();
        let n = seen.iter().filter(|s| **s == slug).count();
        out.push(if n == 0 {
            slug.clone()
        } else {
            format!("{slug}-{n}")
        });
        seen.push(slug);
    }
    out
}

/// Every relative link of README.md, ARCHITECTURE.md, BENCHMARKS.md and the pages of
/// docs/ names a file that exists, and its `#anchor`, if any, a heading of that file (issue 34 item
/// 4: the manual moved from README into docs/, and its cross-references with it).
#[test]
fn every_relative_link_of_the_docs_resolves() {
    let mut pages: Vec<_> = ["README.md", "ARCHITECTURE.md", "BENCHMARKS.md"]
        .iter()
        .map(|page| root().join(page))
        .collect();
    let mut dirs = vec![root().join("docs")];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "md") {
                pages.push(path);
            }
        }
    }
    assert!(pages.len() >= 9, "{} pages: has docs/ moved?", pages.len());
    let mut checked = 0;
    let mut broken = Vec::new();
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        let mut prose = String::new();
        let mut fence = false;
        for line in text.lines() {
            if line.starts_with("```") {
                fence = !fence;
            } else if !fence {
                prose.push_str(line);
                prose.push('\n');
            }
        }
        for (at, _) in prose.match_indices("](") {
            let rest = &prose[at + 2..];
            let Some(end) = rest.find(')') else { continue };
            let target = &rest[..end];
            if target.contains("://") || target.starts_with("mailto:") || target.contains(' ') {
                continue;
            }
            let (file, anchor) = match target.split_once('#') {
                Some((file, anchor)) => (file, Some(anchor)),
                None => (target, None),
            };
            let resolved = if file.is_empty() {
                page.clone()
            } else {
                page.parent().unwrap().join(file)
            };
            let name = format!(
                "{} -> {target}",
                page.strip_prefix(root()).unwrap_or(page).display()
            );
            checked += 1;
            if !resolved.exists() {
                broken.push(format!("{name}: no such file"));
                continue;
            }
            if let Some(anchor) = anchor {
                let text = std::fs::read_to_string(&resolved).unwrap_or_default();
                if !anchors(&text).iter().any(|a| a == anchor) {
                    broken.push(format!("{name}: no such heading"));
                }
            }
        }
    }
    assert!(
        checked >= 50,
        "only {checked} links found: has the format changed?"
    );
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

/// README is the front door (issue 34 item 4): short, and its test command is the
/// one `.ci/run` runs under "== tests (README.md)", so whoever copies it runs what
/// CI runs.
#[test]
fn readme_is_short_and_its_test_command_is_cis() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let lines = readme.lines().count();
    assert!(
        lines <= 250,
        "README.md has {lines} lines: the manual belongs in docs/"
    );
    let ci = std::fs::read_to_string(root().join(".ci/run")).unwrap();
    let after = ci
        .split("== tests (README.md)")
        .nth(1)
        .expect(".ci/run has a tests step");
    let command = after
        .lines()
        .map(str::trim)
        .find(|line| line.starts_with("cargo test"))
        .expect("the tests step runs cargo test");
    assert!(
        readme.lines().any(|line| line.trim() == command),
        "README.md does not show CI's test command on a line of its own: {command}"
    );
    assert!(
        readme.lines().any(|line| line.trim().ends_with("-- serve")),
        "README.md shows how to start the service"
    );
    // CI builds once: clippy checks the same packages with the same profile and
    // features as the test command (the `postgres` feature on both), so the build
    // scripts' output (libsqlite3-sys's C) and the features' choices are shared.
    let clippy = ci
        .lines()
        .map(str::trim)
        .find(|line| line.starts_with("cargo clippy"))
        .expect(".ci/run runs clippy");
    let clippy_args: Vec<&str> = clippy
        .split(" -- ")
        .next()
        .unwrap()
        .split_whitespace()
        .skip(2)
        .filter(|arg| *arg != "--all-targets")
        .collect();
    let test_args: Vec<&str> = command.split_whitespace().skip(2).collect();
    assert_eq!(
        clippy_args, test_args,
        "clippy ({clippy}) and the tests ({command}) build different things"
    );
    assert!(
        test_args.contains(&"--all-features"),
        "CI's tests build the `postgres` feature, so the PostgreSQL tests run: {command}"
    );
}

/// The newcomer's build leaves PostgreSQL out (issue 34: README's `cargo run
/// --profile quick -- serve` from a cold clone within 150 s on two cores,
/// BENCHMARKS.md "Cold build"): sqlx's `postgres` driver is turned on by the
/// crates' `postgres` features only, none of which is a default or asked for by
/// another crate's dependency on it; README's command asks for no feature.
#[test]
fn postgres_is_built_only_when_asked_for() {
    let workspace: toml::Table = std::fs::read_to_string(root().join("Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let sqlx = &workspace["workspace"]["dependencies"]["sqlx"];
    assert!(
        !sqlx["features"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f.as_str() == Some("postgres")),
        "the workspace's sqlx turns PostgreSQL on for every build: {sqlx:?}"
    );
    let mut with_the_feature = Vec::new();
    for entry in std::fs::read_dir(root().join("crates")).unwrap() {
        let path = entry.unwrap().path().join("Cargo.toml");
        let manifest: toml::Table = std::fs::read_to_string(&path).unwrap().parse().unwrap();
        let name = manifest["package"]["name"].as_str().unwrap().to_owned();
        let features = manifest.get("features").and_then(|f| f.as_table());
        if let Some(default) = features.and_then(|f| f.get("default")) {
            assert!(
                !format!("{default:?}").contains("postgres"),
                "{name}: PostgreSQL is in its default features: {default:?}"
            );
        }
        if features.is_some_and(|f| f.contains_key("postgres")) {
            with_the_feature.push(name.clone());
        }
        for key in ["dependencies", "build-dependencies"] {
            let Some(deps) = manifest.get(key).and_then(|d| d.as_table()) else {
                continue;
            };
            for (dep, spec) in deps {
                let asked = spec
                    .get("features")
                    .map(|f| format!("{f:?}"))
                    .unwrap_or_default();
                assert!(
                    !asked.contains("postgres"),
                    "{name}: its {key} on {dep} turn PostgreSQL on for every build: {asked}"
                );
            }
        }
    }
    with_the_feature.sort();
    assert_eq!(with_the_feature, ["cspm", "cspm-api", "cspm-queue"]);
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert!(
        readme
            .lines()
            .any(|line| line.trim() == "cargo run --profile quick -- serve"),
        "README.md's service command is the default build's"
    );
}

/// Two more cuts of the cold build (BENCHMARKS.md, "Cold build"): `cspm` compiles
/// no HTTP client crate (`cspm sweep` speaks HTTP on std's sockets,
/// crates/cli/src/http.rs; the tests' ureq is a dev-dependency), and `Cargo.lock`
/// keeps `idna_adapter` at 1.0, the `idna` crate's documented switch to no
/// Unicode back end (no ICU4X: some 20 crates). The URLs parsed here are
/// `postgres://` and `sqlite://` ones, not special schemes in the URL standard, so
/// their hosts never go through IDNA (`cargo update` moves it to 1.2 again: then
/// `cargo update -p idna_adapter --precise 1.0.0`).
#[test]
fn the_binary_builds_no_http_client_and_no_unicode_tables() {
    let manifest: toml::Table = std::fs::read_to_string(root().join("crates/cli/Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let deps = manifest["dependencies"].as_table().unwrap();
    for client in [
        "reqwest",
        "ureq",
        "hyper-util",
        "isahc",
        "attohttpc",
        "minreq",
    ] {
        assert!(
            !deps.contains_key(client),
            "cspm depends on {client}: the client is src/http.rs"
        );
    }
    let lock = std::fs::read_to_string(root().join("Cargo.lock")).unwrap();
    let adapter = lock
        .split("[[package]]")
        .find(|p| p.contains("name = \"idna_adapter\""))
        .expect("idna_adapter in Cargo.lock");
    assert!(
        adapter.contains("version = \"1.0."),
        "idna_adapter left 1.0 (cargo update -p idna_adapter --precise 1.0.0): {adapter}"
    );
    assert!(
        !lock.contains("name = \"icu_"),
        "Cargo.lock has ICU4X crates again"
    );
}
