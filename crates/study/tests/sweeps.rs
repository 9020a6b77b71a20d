//! What a sweep's points are: the scenes a sweep body expands into.

use cspm_solver::scene::Limits;
use cspm_study::sweep::SweepSpec;
use serde_json::json;

/// A built-in case's snapshot times follow each point's t_end however the sweep
/// sets it (its scene, a grid over t_end, by short name or dotted path), as
/// `--t-end` does for one run; times the sweep gives are kept, and one after
/// t_end is an error naming it under `scene`.
#[test]
fn a_cases_snapshots_follow_each_points_t_end_unless_the_sweep_gives_times() {
    for body in [
        json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.1}}}),
        json!({"case": "soft", "grid": {"t_end": [0.3, 0.5]}}),
        json!({"case": "pulse", "grid": {"numerics.t_end": [0.1]}}),
    ] {
        let spec = SweepSpec::from_value(body.clone()).unwrap();
        let points = spec.expand(&Limits::default(), 10).unwrap();
        for p in points {
            let t_end = p.scene.scene().numerics.t_end;
            assert!(
                p.scene.scene().output.times.iter().all(|&t| t <= t_end),
                "{body}"
            );
        }
    }
    let spec = SweepSpec::from_value(json!({"case": "pulse",
        "scene": {"numerics": {"t_end": 0.1}, "output": {"times": [0.2]}}}))
    .unwrap();
    let e = spec.expand(&Limits::default(), 10).unwrap_err();
    assert_eq!(e.field, "scene.output.times[0]");
}
