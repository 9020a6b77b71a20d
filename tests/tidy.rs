//! Keeps the documentation honest: every path ARCHITECTURE.md names exists, and
//! the solver's manifest has no async or database dependency.

use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

#[test]
fn architecture_md_names_only_paths_that_exist() {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    let mut checked = 0;
    let mut dir = String::new();
    let map = text
        .split("## Code map")
        .nth(1)
        .expect("a code map section");
    let map = map.split("\n## ").next().unwrap();
    for line in map.lines() {
        // Code-map entries look like "- `crates/solver/` ..." or "  - `scene.rs`: ...".
        for (i, part) in line.split('`').enumerate() {
            if i % 2 == 0 || part.contains(' ') || !(part.ends_with('/') || part.ends_with(".rs")) {
                continue;
            }
            let path = if part.ends_with('/') {
                dir = part.to_string();
                root().join(part)
            } else if part.contains('/') {
                root().join(part)
            } else {
                root().join(&dir).join("src").join(part)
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
    for banned in ["tokio", "sqlx", "axum", "hyper", "reqwest"] {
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

/// README's own examples are what the code serves and runs (issue 21 item 2): every
/// route of the OpenAPI document but the dashboard's is a row of README's route
/// table, and the `limits.json` README prints is the sweep of the stability table
/// and of the counts quoted beside it (docs/tables.py runs that very file).
#[test]
fn readme_lists_every_route_and_its_limits_example_is_its_table() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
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
            assert!(readme.contains(&row), "README's route table lacks {row}");
            checked += 1;
        }
    }
    assert!(checked >= 11, "{checked} routes");

    let start = readme
        .find("cat > limits.json <<'JSON'\n")
        .expect("limits.json")
        + 27;
    let end = start + readme[start..].find("\nJSON\n").unwrap();
    let limits: serde_json::Value = serde_json::from_str(&readme[start..end]).unwrap();
    let grid = limits["grid"].as_object().unwrap();
    let points: usize = grid.values().map(|v| v.as_array().unwrap().len()).product();
    let h: Vec<f64> = grid["h_ratio"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let section = &readme[readme.find("### Stability (issue").unwrap()..];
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
