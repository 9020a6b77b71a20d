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
