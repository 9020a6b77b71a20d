//! Probes (`output.probes`): p at points in space and time, against the exact
//! solution, converging as the run does; at a particle and a step the probe is
//! the field value itself.

use crate::common::{scene, solve};
use cspm_solver::report::RunReport;
use cspm_solver::scene::{case, resolve, Limits};
use serde_json::json;

/// Probes on the pulse at t = 0.25 s (the crest at x0 + c0 t = 85 m), off the
/// lattice and between steps.
fn probes() -> serde_json::Value {
    json!([{"x": 85.013, "t": 0.24987}, {"x": 84.2071, "t": 0.2463}])
}

#[test]
fn probes_converge_to_the_exact_pressure_at_least_at_the_schemes_order() {
    for integrator in ["leapfrog", "liu-leapfrog"] {
        let err = |dx: f64| -> Vec<f64> {
            let s = scene(
                "pulse",
                &[
                    ("dx", json!(dx)),
                    ("cfl", json!(0.2)),
                    ("integrator", json!(integrator)),
                    ("probes", probes()),
                ],
            );
            let out = solve(&s);
            let report = RunReport::new(&s, &out, 0.0);
            assert_eq!(report.probes.len(), 2);
            report
                .probes
                .iter()
                .map(|p| (p.p.unwrap() - p.p_exact.unwrap()).abs())
                .collect()
        };
        let (coarse, fine) = (err(0.1), err(0.05));
        for (c, f) in coarse.iter().zip(&fine) {
            let order = (c / f).log2();
            // The scheme is second order (higher pointwise near the crest, where
            // the phase lag costs little); the probe's interpolation is fourth, so
            // it never limits the order.
            assert!(order > 1.7, "{integrator}: {c} -> {f}: order {order}");
        }
    }
}

#[test]
fn a_probe_on_a_particle_at_a_step_is_the_field_there() {
    let dx = 0.1;
    let s = scene(
        "pulse",
        &[
            ("dx", json!(dx)),
            ("fields", json!(true)),
            ("times", json!([0.25])),
            ("probes", json!([{"x": 80.0, "t": 0.25}])),
        ],
    );
    let out = solve(&s);
    let snap = out.snapshots.last().unwrap();
    let x = snap.x.as_ref().unwrap();
    let i = x.iter().position(|&x| (x - 80.0).abs() < 1e-9).unwrap();
    let probe = &out.probes[0];
    let p = probe.p.unwrap();
    assert!(
        (p - snap.p.as_ref().unwrap()[i]).abs() < 1e-12 * p.abs().max(1.0),
        "{p}"
    );
    assert!((probe.p_exact - snap.p_exact.as_ref().unwrap()[i]).abs() < 1e-12);
}

#[test]
fn bad_probes_name_their_field() {
    let base = case("pulse").unwrap().to_value();
    for (probes, field) in [
        (json!([{"x": 200.0, "t": 0.1}]), "output.probes[0].x"),
        (
            json!([{"x": 0.0, "t": 0.1}, {"x": 0.0, "t": 9.0}]),
            "output.probes[1].t",
        ),
        (json!([{"x": 0.0, "t": -1.0}]), "output.probes[0].t"),
        (json!([{"x": 0.0}]), "output.probes[0]"),
    ] {
        let e = resolve(
            base.clone(),
            &[("probes".to_string(), probes.clone())],
            &Limits::default(),
        )
        .unwrap_err();
        assert!(
            e.field.starts_with(field),
            "{probes}: {} ({})",
            e.field,
            e.message
        );
    }
    let many: Vec<_> = (0..3).map(|_| json!({"x": 0.0, "t": 0.1})).collect();
    let limits = Limits {
        max_snapshots: 2,
        ..Limits::default()
    };
    let e = resolve(base, &[("probes".to_string(), json!(many))], &limits).unwrap_err();
    assert_eq!(e.field, "output.probes");
}

#[test]
fn a_scene_without_probes_keeps_its_identity() {
    // The field is left out of the scene's JSON when empty: identity hashes of
    // scenes stored before probes existed stay the same.
    let v = case("pulse").unwrap().to_value();
    assert!(v["output"].get("probes").is_none(), "{v}");
}
