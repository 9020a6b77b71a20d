//! Runs without an exact solution (`output.exact = false`): a closed box runs
//! past the image count its exact solution would need, with null errors, a
//! note saying none was asked, and the energy and the blow-up watch as ever;
//! in every dimension the numbers run are those of the same scene with its
//! exact solution, to the bit.

use cspm_solver::report::{RunReport, RunStatus, NO_EXACT};
use cspm_solver::run::{run, Control, RunOutput};
use cspm_solver::scene::{case, resolve, Limits, SceneError, ValidScene};
use serde_json::{json, Value};

/// `name` with `sets` (and `output.exact` when given), validated.
fn scene(
    name: &str,
    sets: &[(&str, Value)],
    exact: Option<bool>,
) -> Result<ValidScene, SceneError> {
    let mut all: Vec<(String, Value)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    if let Some(e) = exact {
        all.push(("output.exact".into(), json!(e)));
    }
    resolve(case(name).unwrap().to_value(), &all, &Limits::default())
}

fn report(scene: &ValidScene) -> (RunOutput, RunReport) {
    let out = run(scene, &Control::default());
    let r = RunReport::new(scene, &out, 0.0);
    (out, r)
}

/// The pulse (b = 2 m) at (1, 0.5) in the rigid box [-8, 8]^2 at dx 0.4, to
/// `t_end`, with a probe, a receiver and the fields.
fn rigid_box(t_end: f64, extra: &[(&'static str, Value)]) -> Vec<(&'static str, Value)> {
    let rigid = json!({"kind": "rigid"});
    let mut sets = vec![
        ("domain.x_min", json!(-8.0)),
        ("domain.x_max", json!(8.0)),
        ("domain.y_min", json!(-8.0)),
        ("domain.y_max", json!(8.0)),
        ("wave.x0", json!(1.0)),
        ("wave.y0", json!(0.5)),
        ("numerics.dx", json!(0.4)),
        ("numerics.t_end", json!(t_end)),
        ("output.times", json!([0.5 * t_end, t_end])),
        ("output.fields", json!(true)),
        (
            "output.probes",
            json!([{"x": 2.0, "y": -3.0, "t": 0.5 * t_end}]),
        ),
        (
            "output.receivers",
            json!([{"x": -4.0, "y": 4.0, "every": 100}]),
        ),
        ("boundary.left", rigid.clone()),
        ("boundary.right", rigid.clone()),
        ("boundary.bottom", rigid.clone()),
        ("boundary.top", rigid),
    ];
    sets.extend(extra.iter().cloned());
    sets
}

/// Nothing in the report is measured against an exact solution, and it says so.
fn unmeasured(r: &RunReport) {
    assert_eq!((r.l_error, r.m_error, r.shift), (None, None, None));
    assert!(!r.snapshots.is_empty());
    for s in &r.snapshots {
        assert_eq!(
            (s.l_error, s.m_error, s.shift),
            (None, None, None),
            "t {}",
            s.t
        );
        assert_eq!(s.notes["l_error"], NO_EXACT, "t {}", s.t);
        assert_eq!(s.notes["m_error"], NO_EXACT, "t {}", s.t);
        assert!(s.p_exact.is_none(), "t {}", s.t);
    }
    for p in &r.probes {
        assert_eq!(p.p_exact, None);
    }
    for rec in &r.receivers {
        assert_eq!(rec.p_exact.len(), rec.t.len());
        assert!(rec.p_exact.iter().all(Option::is_none));
    }
    if let Some(s) = &r.samples {
        assert!(s.p_exact.iter().flatten().all(Option::is_none));
    }
}

/// The numbers run are the same: every snapshot's p (bit for bit) and energy
/// (a sum over p and v), the probes' and receivers' p, the step count.
fn same_numbers(a: &RunOutput, b: &RunOutput) {
    assert_eq!(a.status, b.status);
    assert_eq!((a.steps_done, a.particles), (b.steps_done, b.particles));
    assert_eq!(a.energy0.to_bits(), b.energy0.to_bits());
    assert_eq!(a.snapshots.len(), b.snapshots.len());
    for (sa, sb) in a.snapshots.iter().zip(&b.snapshots) {
        assert_eq!(
            sa.energy.to_bits(),
            sb.energy.to_bits(),
            "energy at t {}",
            sa.t
        );
        let (pa, pb) = (sa.p.as_ref().unwrap(), sb.p.as_ref().unwrap());
        assert_eq!(pa.len(), pb.len());
        for (i, (x, y)) in pa.iter().zip(pb).enumerate() {
            assert!(x == y, "p[{i}] at t {}: {x:e} vs {y:e}", sa.t);
        }
        assert_eq!(sa.x, sb.x);
    }
    let probes = |o: &RunOutput| o.probes.iter().map(|p| p.p).collect::<Vec<_>>();
    assert_eq!(probes(a), probes(b));
    let samples = |o: &RunOutput| o.samples.iter().map(|p| p.p).collect::<Vec<_>>();
    assert_eq!(samples(a), samples(b));
    let receivers = |o: &RunOutput| o.receivers.iter().map(|r| r.p.clone()).collect::<Vec<_>>();
    assert_eq!(receivers(a), receivers(b));
}

#[test]
fn a_closed_box_runs_long_without_its_exact_solution() {
    // 1 s in a 16 m box (the example): 2,834 steps, the front 340 m out.
    let sets = rigid_box(1.0, &[]);
    // With its exact solution the scene is refused for the image pulses it needs.
    let e = scene("pulse2d", &sets, None).unwrap_err();
    assert_eq!(e.field, "wave.half_width");
    assert!(
        e.message.contains("image pulses by t_end") && e.message.contains("more than the 1000"),
        "{e}"
    );
    let s = scene("pulse2d", &sets, Some(false)).unwrap();
    let (out, r) = report(&s);
    assert_eq!(r.status, RunStatus::Ok, "{:?}", r.reason);
    assert_eq!(r.steps_done, r.steps);
    assert!(r.steps > 2800, "{}", r.steps);
    unmeasured(&r);
    // The field is there, and the probe and the receiver read it.
    let last = r.snapshots.last().unwrap();
    assert_eq!(last.p.as_ref().unwrap().len(), r.particles);
    assert!(r.probes[0].p.is_some_and(f64::is_finite));
    assert!(r.receivers[0].p.iter().all(|p| p.is_some()));
    // cspm on the lattice between rigid walls keeps its energy.
    let drift = r.energy_drift.expect("energy drift reported");
    assert!(drift.abs() < 1e-3, "energy drift {drift}");
    assert!(out.energy0 > 0.0);
    // The JSON says it the same way.
    let v = serde_json::to_value(&r).unwrap();
    assert!(v["l_error"].is_null() && v["m_error"].is_null());
    assert!(v["snapshots"][1]["notes"]["l_error"].is_string());
    assert!(v["snapshots"][1].get("p_exact").is_none());
    assert!(v["receivers"][0]["p_exact"][0].is_null());
}

#[test]
fn in_2d_the_numbers_are_the_same_with_and_without_the_exact_solution() {
    // Short enough for the exact solution (about 480 images), long enough that
    // the initial field without it sums fewer (those 68 m out, exactly zero at
    // t = 0, are left out), the waves crossing the box three times.
    let sets = rigid_box(0.16, &[]);
    let (with, _) = report(&scene("pulse2d", &sets, None).unwrap());
    let (without, r) = report(&scene("pulse2d", &sets, Some(false)).unwrap());
    same_numbers(&with, &without);
    unmeasured(&r);
}

#[test]
fn in_1d_the_numbers_are_the_same_with_and_without_the_exact_solution() {
    // The pulse between rigid walls, 20 crossings: the initial field of the run
    // without an exact solution sums fewer images than the exact solution's.
    let sets = [
        ("numerics.dx", json!(1.0)),
        ("numerics.cfl", json!(0.5)),
        ("output.fields", json!(true)),
        ("output.samples", json!(9)),
        ("output.probes", json!([{"x": 10.0, "t": 3.0}])),
        ("output.receivers", json!([{"x": -50.0, "every": 500}])),
    ];
    let (with, rw) = report(&scene("bounce", &sets, None).unwrap());
    let (without, r) = report(&scene("bounce", &sets, Some(false)).unwrap());
    assert!(rw.l_error.is_some());
    same_numbers(&with, &without);
    unmeasured(&r);
    assert_eq!(
        rw.energy_drift.map(f64::to_bits),
        r.energy_drift.map(f64::to_bits)
    );
}

#[test]
fn in_3d_the_numbers_are_the_same_with_and_without_the_exact_solution() {
    // The pulse3d pulse in the rigid cube [-4, 4]^3 past the walls: the exact
    // solution sums images the initial field does not.
    let mut sets: Vec<(&str, Value)> = vec![
        ("numerics.dx", json!(0.5)),
        ("numerics.t_end", json!(0.02)),
        ("output.times", json!([0.01, 0.02])),
        ("output.fields", json!(true)),
        (
            "output.probes",
            json!([{"x": 1.0, "y": 0.5, "z": -1.0, "t": 0.015}]),
        ),
        (
            "output.receivers",
            json!([{"x": -2.0, "y": 2.0, "z": 0.0, "every": 7}]),
        ),
    ];
    for (lo, hi) in [
        ("domain.x_min", "domain.x_max"),
        ("domain.y_min", "domain.y_max"),
        ("domain.z_min", "domain.z_max"),
    ] {
        sets.push((lo, json!(-4.0)));
        sets.push((hi, json!(4.0)));
    }
    let (with, rw) = report(&scene("pulse3d", &sets, None).unwrap());
    let (without, r) = report(&scene("pulse3d", &sets, Some(false)).unwrap());
    assert!(rw.l_error.is_some());
    same_numbers(&with, &without);
    unmeasured(&r);
}

#[test]
fn the_blow_up_watch_still_reports_without_an_exact_solution() {
    // CFL 3, far past the lattice's limit (about 1.2 for cspm at h/dx 1.45).
    let sets = rigid_box(1.0, &[("numerics.cfl", json!(3.0))]);
    let s = scene("pulse2d", &sets, Some(false)).unwrap();
    let (_, r) = report(&s);
    assert_eq!(r.status, RunStatus::Diverged);
    assert!(r.diverged_at_step.is_some_and(|n| n < r.steps), "{r:?}");
    assert!(r.reason.is_some());
    assert_eq!((r.l_error, r.m_error), (None, None));
    // And in 1D.
    let s = scene(
        "bounce",
        &[("numerics.dx", json!(1.0)), ("numerics.cfl", json!(3.0))],
        Some(false),
    )
    .unwrap();
    let (_, r) = report(&s);
    assert_eq!(r.status, RunStatus::Diverged);
}

#[test]
fn output_exact_is_set_like_any_field_and_left_out_of_the_json_when_true() {
    // `--set output.exact=false` and its short name, as the command line parses them.
    let value = cspm_solver::scene::parse_value("false");
    for key in ["output.exact", "exact"] {
        let s = resolve(
            case("pulse2d").unwrap().to_value(),
            &[(key.to_string(), value.clone())],
            &Limits::default(),
        )
        .unwrap();
        assert!(!s.scene().output.exact, "{key}");
        assert_eq!(s.scene().to_value()["output"]["exact"], json!(false));
    }
    // The default (true) keeps every scene's JSON, and with it its identity.
    let s = case("pulse").unwrap();
    assert!(s.output.exact);
    assert!(s.to_value()["output"].get("exact").is_none());
    let e = resolve(
        case("pulse").unwrap().to_value(),
        &[("output.exact".to_string(), json!("no"))],
        &Limits::default(),
    )
    .unwrap_err();
    assert_eq!(e.field, "output.exact");
}
