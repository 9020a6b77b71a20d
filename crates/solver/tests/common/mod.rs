//! Helpers shared by the solver's integration tests.
#![allow(dead_code)]

use cspm_solver::run::{run, Control, RunOutput, Status};
use cspm_solver::scene::{case, resolve, Limits, ValidScene};
use serde_json::Value;

/// A built-in case with `--set`-style overrides, validated.
pub fn scene(name: &str, sets: &[(&str, Value)]) -> ValidScene {
    let base = case(name).expect("built-in case").to_value();
    let overrides: Vec<(String, Value)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    resolve(base, &overrides, &Limits::default()).expect("valid scene")
}

/// Runs a scene that must finish.
pub fn solve(scene: &ValidScene) -> RunOutput {
    let out = run(scene, &Control::default());
    assert_eq!(out.status, Status::Ok, "{:?}", out.status);
    out
}

/// Asserts `value` within `rel` relative of `want`.
pub fn near(what: &str, value: f64, want: f64, rel: f64) {
    assert!(
        ((value - want) / want).abs() <= rel,
        "{what}: {value} not within {rel} of {want}"
    );
}
