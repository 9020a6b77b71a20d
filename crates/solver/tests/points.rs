//! Receivers and probes in 2D and 3D (`output.receivers = [{x, y, every}]`,
//! probes `{x, y, t}`, 3D with z): on a particle the field itself, between
//! particles converging to the exact pressure, on a jittered cloud too; the
//! positions validated by dimension, each refusal naming its field; 1D scenes'
//! JSON without y or z.

use crate::common::{scene, solve};
use cspm_solver::report::RunReport;
use cspm_solver::scene::{case, resolve, Limits};
use serde_json::{json, Value};

/// `duct2d` (the pulse between rigid walls, its exact solution the images) at
/// `dx`, with `sets`.
fn duct(dx: f64, sets: &[(&str, Value)]) -> RunReport {
    let mut all = vec![("dx", json!(dx))];
    all.extend(sets.iter().cloned());
    let s = scene("duct2d", &all);
    let out = solve(&s);
    RunReport::new(&s, &out, 0.0)
}

#[test]
fn a_2d_receiver_on_a_particle_is_the_field_there() {
    let r = duct(
        0.5,
        &[
            ("fields", json!(true)),
            ("receivers", json!([{"x": 1.0, "y": 0.5, "every": 1}])),
        ],
    );
    let rec = &r.receivers[0];
    assert_eq!((rec.x, rec.y, rec.z), (1.0, Some(0.5), None));
    assert_eq!(rec.t.len() as u64, r.steps + 1);
    let snap = r.snapshots.last().unwrap();
    let (x, y) = (snap.x.as_ref().unwrap(), snap.y.as_ref().unwrap());
    let i = (0..x.len())
        .find(|&i| x[i] == 1.0 && y[i] == 0.5)
        .expect("a particle at (1, 0.5)");
    assert_eq!(*rec.t.last().unwrap(), snap.t);
    assert_eq!(rec.p.last().unwrap().unwrap(), snap.p.as_ref().unwrap()[i]);
    // The exact p: the images' quadrature there, the snapshot's tabulated.
    let (e, want) = (
        rec.p_exact.last().unwrap().unwrap(),
        snap.p_exact.as_ref().unwrap()[i],
    );
    assert!((e - want).abs() < 1e-8, "{e} vs {want}");
    // At t = 0 the receiver reads the initial field, the exact one.
    assert!((rec.p[0].unwrap() - rec.p_exact[0].unwrap()).abs() < 1e-15);
}

#[test]
fn a_2d_receiver_between_particles_converges_to_the_exact_pressure_and_a_probe_with_it() {
    let points = [
        ("receivers", json!([{"x": 3.13, "y": 2.71, "every": 4}])),
        ("probes", json!([{"x": 3.13, "y": 2.71, "t": 0.0213}])),
    ];
    let errors = |dx: f64| {
        let r = duct(dx, &points);
        let rec = &r.receivers[0];
        let worst = rec
            .p
            .iter()
            .zip(&rec.p_exact)
            .fold(0.0f64, |m, (p, e)| m.max((p.unwrap() - e.unwrap()).abs()));
        let probe = &r.probes[0];
        assert_eq!((probe.y, probe.z), (Some(2.71), None));
        (worst, (probe.p.unwrap() - probe.p_exact.unwrap()).abs())
    };
    let (coarse, fine) = (errors(0.5), errors(0.25));
    let order = (coarse.0 / fine.0).log2();
    assert!(
        order > 1.7 && fine.0 < 0.02,
        "receiver: {} -> {}: order {order}",
        coarse.0,
        fine.0
    );
    // A single point's error may pass through zero as dx falls, so the probe's
    // is bounded by the field's there over the run (its interpolation in time
    // adds O(dt^4)).
    for (worst, probe) in [coarse, fine] {
        assert!(probe <= 1.05 * worst + 1e-9, "probe {probe} vs {worst}");
    }
}

/// On a jittered cloud the weights are those of its own positions: the
/// receiver at t = 0 (the exact field on the particles) is the exact p to the
/// interpolation's fourth order, far closer than the jitter's dx / 4.
#[test]
fn a_receiver_on_a_jittered_cloud_reads_the_particles_where_they_are() {
    let at_start = |dx: f64| {
        let r = duct(
            dx,
            &[
                ("jitter", json!(0.25)),
                ("t_end", json!(0.002)),
                ("times", json!([])),
                ("receivers", json!([{"x": 1.37, "y": 1.21, "every": 1000}])),
            ],
        );
        let rec = &r.receivers[0];
        (rec.p[0].unwrap() - rec.p_exact[0].unwrap()).abs()
    };
    let (coarse, fine) = (at_start(0.5), at_start(0.25));
    let order = (coarse / fine).log2();
    assert!(
        order > 3.0 && fine < 1e-3,
        "{coarse} -> {fine}: order {order}"
    );
}

/// What validation says, by field.
fn refused(base: &str, sets: &[(&str, Value)]) -> String {
    let sets: Vec<(String, Value)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    resolve(case(base).unwrap().to_value(), &sets, &Limits::default())
        .expect_err("refused")
        .field
}

#[test]
fn positions_are_validated_by_dimension_naming_the_field() {
    let receivers = |r: Value| ("output.receivers", r);
    let probes = |p: Value| ("output.probes", json!([p]));
    for (base, set, field) in [
        // 1D: a point is its x.
        (
            "pulse",
            receivers(json!([{"x": 80.0, "every": 2}, {"x": 80.0, "y": 0.0, "every": 2}])),
            "output.receivers[1].y",
        ),
        (
            "pulse",
            probes(json!({"x": 80.0, "z": 0.0, "t": 0.1})),
            "output.probes[0].z",
        ),
        // 2D: y required and inside, no z; x, t and every as in 1D.
        (
            "duct2d",
            receivers(json!([{"x": 1.0, "y": 0.5, "every": 2}, {"x": 1.0, "every": 2}])),
            "output.receivers[1].y",
        ),
        (
            "duct2d",
            receivers(json!([{"x": 1.0, "y": 5.5, "every": 2}])),
            "output.receivers[0].y",
        ),
        (
            "duct2d",
            receivers(json!([{"x": 1.0, "y": 0.5, "z": 0.0, "every": 2}])),
            "output.receivers[0].z",
        ),
        (
            "duct2d",
            receivers(json!([{"x": 1.0, "y": 0.5, "every": 0}])),
            "output.receivers[0].every",
        ),
        (
            "duct2d",
            probes(json!({"x": 30.0, "y": 0.0, "t": 0.01})),
            "output.probes[0].x",
        ),
        (
            "duct2d",
            probes(json!({"x": 0.0, "y": 0.0, "z": 1.0, "t": 0.01})),
            "output.probes[0].z",
        ),
        (
            "duct2d",
            probes(json!({"x": 0.0, "y": 0.0, "t": 1.0})),
            "output.probes[0].t",
        ),
        // 3D: y and z required, inside.
        (
            "pulse3d",
            probes(json!({"x": 0.0, "y": 0.0, "t": 0.001})),
            "output.probes[0].z",
        ),
        (
            "pulse3d",
            probes(json!({"x": 0.0, "y": 0.0, "z": 1e3, "t": 0.001})),
            "output.probes[0].z",
        ),
        (
            "pulse3d",
            receivers(json!([{"x": 1.0, "z": 0.5, "every": 1}])),
            "output.receivers[0].y",
        ),
    ] {
        assert_eq!(
            refused(base, std::slice::from_ref(&set)),
            field,
            "{base} {set:?}"
        );
    }
}

#[test]
fn a_1d_scenes_points_keep_their_json_and_reports_carry_y_only_where_given() {
    let s = scene(
        "pulse",
        &[
            ("dx", json!(0.5)),
            ("receivers", json!([{"x": 80.0, "every": 50}])),
            ("probes", json!([{"x": 80.0, "t": 0.1}])),
        ],
    );
    let v = serde_json::to_value(s.scene()).unwrap();
    assert_eq!(v["output"]["receivers"], json!([{"x": 80.0, "every": 50}]));
    assert_eq!(v["output"]["probes"], json!([{"x": 80.0, "t": 0.1}]));
    let r = serde_json::to_value(RunReport::new(&s, &solve(&s), 0.0)).unwrap();
    for key in ["y", "z"] {
        assert!(r["receivers"][0].get(key).is_none(), "{key}");
        assert!(r["probes"][0].get(key).is_none(), "{key}");
    }
    let r = serde_json::to_value(duct(
        0.5,
        &[("receivers", json!([{"x": 1.0, "y": 0.5, "every": 5}]))],
    ))
    .unwrap();
    let rec = &r["receivers"][0];
    assert_eq!(
        (&rec["x"], &rec["y"], &rec["every"]),
        (&json!(1.0), &json!(0.5), &json!(5))
    );
    assert!(rec.get("z").is_none());
    for key in ["t", "p", "p_exact"] {
        assert!(rec[key].as_array().is_some_and(|a| !a.is_empty()), "{key}");
    }
}
