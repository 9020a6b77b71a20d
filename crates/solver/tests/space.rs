//! Three dimensions: `pulse3d` converges at second order, its errors checked
//! against the spherical pulse's closed form computed here, apart from the
//! solver's own exact solution; the 3D scene's fields are refused where they do
//! not belong and validated where they do.

use cspm_solver::report::RunReport;
use cspm_solver::run::{run, Control};
use cspm_solver::scene::{case, resolve, ErrorKind, Limits, ValidScene};
use serde_json::{json, Value};

/// `pulse3d` in the cube [-6, 6]^3 m (rigid walls) to t = 5 ms at spacing `dx`,
/// with its fields.
fn small(dx: f64, extra: &[(&str, Value)]) -> ValidScene {
    let mut sets: Vec<(String, Value)> = vec![
        ("numerics.dx".into(), json!(dx)),
        ("numerics.t_end".into(), json!(0.005)),
        ("output.times".into(), json!([0.005])),
        ("output.fields".into(), json!(true)),
    ];
    for k in ["x", "y", "z"] {
        sets.push((format!("domain.{k}_min"), json!(-6.0)));
        sets.push((format!("domain.{k}_max"), json!(6.0)));
    }
    sets.extend(extra.iter().map(|(k, v)| (k.to_string(), v.clone())));
    resolve(
        case("pulse3d").unwrap().to_value(),
        &sets,
        &Limits::default(),
    )
    .unwrap()
}

/// The Gaussian `f(s) = A exp(-ln2 s^2 / b^2)` at rest spreads as
/// `p(r, t) = [(r - c t) f(|r - c t|) + (r + c t) f(r + c t)] / (2 r)`; rigid
/// walls of the cube [-L, L]^3 add its images at `4 k L + c` and `4 k L + 2 L -
/// c` along each axis, all of the same sign.
fn exact(x: [f64; 3], t: f64, l: f64) -> f64 {
    let (a, b, c) = (1.0f64, 2.0f64, 340.0f64);
    let f = |s: f64| a * (-(2.0f64.ln()) * s * s / (b * b)).exp();
    let radial = |r: f64| {
        let ct = c * t;
        if r < 1e-9 {
            // The limit at the centre: f(ct) + ct f'(ct).
            f(ct) * (1.0 - 2.0 * 2.0f64.ln() * ct * ct / (b * b))
        } else {
            ((r - ct) * f((r - ct).abs()) + (r + ct) * f(r + ct)) / (2.0 * r)
        }
    };
    let images: Vec<f64> = (-2..=2)
        .flat_map(|k| [4.0 * k as f64 * l, 4.0 * k as f64 * l + 2.0 * l])
        .collect();
    let mut p = 0.0;
    for &ix in &images {
        for &iy in &images {
            for &iz in &images {
                let d = [x[0] - ix, x[1] - iy, x[2] - iz];
                p += radial((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
            }
        }
    }
    p
}

/// eq. 40 recomputed from a report's fields against [`exact`].
fn l_error_from_fields(r: &RunReport) -> f64 {
    let s = r.snapshots.last().unwrap();
    let (x, y, z, p) = (
        s.x.as_ref().unwrap(),
        s.y.as_ref().unwrap(),
        s.z.as_ref().unwrap(),
        s.p.as_ref().unwrap(),
    );
    assert_eq!(x.len(), r.particles);
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..p.len() {
        let e = exact([x[i], y[i], z[i]], s.t, 6.0);
        num += (p[i] - e) * (p[i] - e);
        den += e * e;
    }
    (num / den).sqrt()
}

fn report(scene: &ValidScene, control: &Control) -> RunReport {
    RunReport::new(scene, &run(scene, control), 0.0)
}

#[test]
fn pulse3d_converges_at_second_order_against_the_closed_form() {
    let mut points = Vec::new();
    for dx in [0.5, 0.4, 0.3] {
        let r = report(&small(dx, &[]), &Control::default());
        assert_eq!(r.status, cspm_solver::report::RunStatus::Ok);
        let ours = l_error_from_fields(&r);
        let reported = r.l_error.unwrap();
        assert!(
            (ours - reported).abs() < 1e-6 * reported,
            "dx {dx}: fields give {ours}, the report {reported}"
        );
        // The grid is the box: (12 / dx + 1)^3 fluid particles, walls included.
        let n = (12.0 / dx).round() as usize + 1;
        assert_eq!(r.particles, n * n * n);
        let g = r.grid.unwrap();
        assert_eq!((g.nx, g.ny, g.nz, g.z_min), (n, n, Some(n), Some(-6.0)));
        points.push((dx, ours));
    }
    // Least-squares slope of ln E against ln dx.
    let m = points.len() as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (dx, e)| (a + dx.ln(), b + e.ln()));
    let (mx, my) = (sx / m, sy / m);
    let (num, den) = points.iter().fold((0.0, 0.0), |(n, d), (dx, e)| {
        (
            n + (dx.ln() - mx) * (e.ln() - my),
            d + (dx.ln() - mx).powi(2),
        )
    });
    let order = num / den;
    assert!(order >= 1.9, "order {order} from {points:?}");
    // And the error is small where it should be: 5 % at 6.7 spacings a half width.
    assert!(points[2].1 < 0.06, "{points:?}");
}

#[test]
fn results_are_identical_for_one_and_two_threads_in_3d() {
    let scene = small(0.5, &[("numerics.method", json!("cspm-full"))]);
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    let serial = Control {
        parallel_from: Some(usize::MAX),
        ..Control::default()
    };
    let split = Control {
        parallel_from: Some(0),
        ..Control::default()
    };
    let a = pool(1).install(|| run(&scene, &serial));
    let b = pool(2).install(|| run(&scene, &split));
    assert_eq!(a, b);
    // cspm-full on the lattice is cspm to rounding.
    let c = run(&small(0.5, &[]), &serial);
    let (la, lc) = (
        a.snapshots.last().unwrap().l_error,
        c.snapshots.last().unwrap().l_error,
    );
    assert!((la - lc).abs() < 1e-9 * lc, "{la} vs {lc}");
}

#[test]
fn a_closed_rigid_box_keeps_its_energy_and_a_soft_one_its_walls_at_zero() {
    // Long enough for the pulse to reach the walls and come back.
    let r = report(
        &small(
            0.5,
            &[
                ("numerics.t_end", json!(0.02)),
                ("output.times", json!([0.02])),
            ],
        ),
        &Control::default(),
    );
    let drift = r.energy_drift.unwrap();
    assert!(drift.abs() < 5e-3, "energy drift {drift}");
    assert!(
        r.cfl_limit.unwrap() > 2.0 && r.cfl_limit.unwrap() < 2.8,
        "{:?}",
        r.cfl_limit
    );
    // Soft walls: p on them stays zero (odd images), and the errors are against
    // the images of opposite sign.
    let soft = json!({"kind": "soft"});
    let sides: Vec<(&str, Value)> = ["left", "right", "bottom", "top", "back", "front"]
        .into_iter()
        .map(|s| match s {
            "left" => ("boundary.left", soft.clone()),
            "right" => ("boundary.right", soft.clone()),
            "bottom" => ("boundary.bottom", soft.clone()),
            "top" => ("boundary.top", soft.clone()),
            "back" => ("boundary.back", soft.clone()),
            _ => ("boundary.front", soft.clone()),
        })
        .collect();
    let mut sets = sides.clone();
    sets.push(("numerics.t_end", json!(0.02)));
    sets.push(("output.times", json!([0.02])));
    let r = report(&small(0.4, &sets), &Control::default());
    let s = r.snapshots.last().unwrap();
    let (x, p) = (s.x.as_ref().unwrap(), s.p.as_ref().unwrap());
    let wall = x
        .iter()
        .zip(p)
        .filter(|(x, _)| (x.abs() - 6.0).abs() < 1e-9)
        .fold(0.0f64, |m, (_, p)| m.max(p.abs()));
    let peak = p.iter().fold(0.0f64, |m, p| m.max(p.abs()));
    assert!(wall < 1e-12 * peak.max(1.0), "p on a soft wall {wall}");
    // The reflected wave is inverted: the solver's images are of opposite sign,
    // and the error stays that of the free pulse's order of magnitude.
    assert!(r.l_error.unwrap() < 0.2, "{:?}", r.l_error);
}

fn refused(sets: &[(&str, Value)], base: &str) -> (String, ErrorKind) {
    let sets: Vec<(String, Value)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    let e = resolve(case(base).unwrap().to_value(), &sets, &Limits::default()).unwrap_err();
    (e.field, e.kind)
}

#[test]
fn the_third_dimension_is_refused_where_it_does_not_belong() {
    use ErrorKind::Invalid;
    for (field, value) in [
        ("domain.z_min", json!(-1.0)),
        ("boundary.back", json!({"kind": "rigid"})),
        ("wave.z0", json!(0.5)),
    ] {
        assert_eq!(
            refused(&[(field, value.clone())], "pulse"),
            (field.to_string(), Invalid)
        );
        assert_eq!(
            refused(&[(field, value)], "pulse2d"),
            (field.to_string(), Invalid)
        );
    }
    assert_eq!(
        refused(&[("domain.dims", json!(4))], "pulse"),
        ("domain.dims".to_string(), Invalid)
    );
    // What the 3D run does not take, by field.
    for (field, value, named) in [
        (
            "boundary.front",
            json!({"kind": "absorbing"}),
            "boundary.front.kind",
        ),
        (
            "boundary.left",
            json!({"kind": "incident"}),
            "boundary.left.kind",
        ),
        ("numerics.jitter", json!(0.1), "numerics.jitter"),
        ("numerics.cloud", json!("relaxed"), "numerics.cloud"),
        ("numerics.method", json!("sph-printed"), "numerics.method"),
        (
            "numerics.integrator",
            json!("liu-leapfrog"),
            "numerics.integrator",
        ),
        ("wave.kind", json!("packet"), "wave.kind"),
        (
            "output.probes",
            json!([{"x": 1.0, "t": 0.001}]),
            "output.probes[0].y",
        ),
        (
            "output.receivers",
            json!([{"x": 1.0, "y": 0.0, "every": 2}]),
            "output.receivers[0].z",
        ),
        ("numerics.dx", json!(0.7), "numerics.dx"),
        ("domain.z_max", json!(-20.0), "domain.z_max"),
    ] {
        assert_eq!(
            refused(&[(field, value)], "pulse3d"),
            (named.to_string(), Invalid),
            "{field}"
        );
    }
    // Over the particle limit, named as such; a larger limit lets it run.
    let (field, kind) = refused(&[("numerics.dx", json!(0.1))], "pulse3d");
    assert_eq!(field, "numerics.dx");
    assert_eq!(
        kind,
        ErrorKind::OverLimit(cspm_solver::scene::Limit::MaxParticles)
    );
    let big = Limits {
        max_particles: 30_000_000,
        ..Limits::default()
    };
    let s = resolve(
        case("pulse3d").unwrap().to_value(),
        &[("numerics.dx".into(), json!(0.1))],
        &big,
    )
    .unwrap();
    assert_eq!(s.particles(), 301 * 301 * 301);
    // Fields over the stored-values limit are refused naming output.fields.
    let (field, _) = refused(&[("output.fields", json!(true))], "pulse3d");
    assert_eq!(field, "output.fields");
}

#[test]
fn the_default_case_is_quiet_at_its_walls() {
    // Nothing reaches the sides by t_end: the exact field there is below 1e-10
    // of the amplitude, computed by the formula above over the free field.
    let s = case("pulse3d").unwrap();
    let t = s.numerics.t_end;
    for x in [[15.0, 0.0, 0.0], [15.0, 15.0, 15.0], [0.0, -15.0, 3.0]] {
        let free = exact(x, t, 1e6);
        assert!(free.abs() < 1e-10, "{x:?}: {free}");
    }
}

/// A receiver and a probe off the lattice (and the probe between steps) in the
/// cube: their p against the closed form computed here, the receiver's
/// converging as the run does; the solver's own exact p beside them is the
/// closed form's.
#[test]
fn a_3d_receiver_and_probe_follow_the_closed_form() {
    let at = [1.3, -0.7, 2.1];
    let points = [
        (
            "output.receivers",
            json!([{"x": at[0], "y": at[1], "z": at[2], "every": 2}]),
        ),
        (
            "output.probes",
            json!([{"x": at[0], "y": at[1], "z": at[2], "t": 0.00437}]),
        ),
    ];
    let errors = |dx: f64| {
        let s = small(dx, &points);
        let out = run(&s, &Control::default());
        let r = RunReport::new(&s, &out, 0.0);
        let rec = &r.receivers[0];
        assert_eq!((rec.x, rec.y, rec.z), (at[0], Some(at[1]), Some(at[2])));
        assert_eq!(rec.t.len() as u64, r.steps / 2 + 1);
        let mut worst: f64 = 0.0;
        for ((&t, p), e) in rec.t.iter().zip(&rec.p).zip(&rec.p_exact) {
            let want = exact(at, t, 6.0);
            assert!((e.unwrap() - want).abs() < 1e-9, "t {t}: {e:?} vs {want}");
            worst = worst.max((p.unwrap() - want).abs());
        }
        let probe = &r.probes[0];
        assert_eq!(probe.z, Some(at[2]));
        let want = exact(at, probe.t, 6.0);
        assert!((probe.p_exact.unwrap() - want).abs() < 1e-9);
        (worst, (probe.p.unwrap() - want).abs())
    };
    let (coarse, fine) = (errors(0.5), errors(0.25));
    let order = (coarse.0 / fine.0).log2();
    assert!(
        order > 1.7 && fine.0 < 0.05,
        "receiver: {} -> {}: order {order}",
        coarse.0,
        fine.0
    );
    // The probe's error, a single point's, is bounded by the field's there.
    for (worst, probe) in [coarse, fine] {
        assert!(probe <= 1.05 * worst + 1e-9, "probe {probe} vs {worst}");
    }
}
