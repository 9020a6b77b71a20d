//! The 2D solver against its exact solutions (the CAA pulse, its images between
//! walls, plane waves), its shortcuts against their switched-off paths, its
//! determinism over thread counts, and its validation. Coarse grids, short runs.

use crate::common::{scene, solve};
use cspm_solver::run::{run, Control, Status};
use cspm_solver::scene::{case, resolve, ErrorKind, Limit, Limits, Scene, ValidScene};
use serde_json::{json, Value};

/// A small pulse2d: [-8, 8]^2 to t = 0.01 s (the front at 3.4 m, nothing reaches
/// the sides), with more overrides.
fn small_pulse(dx: f64, sets: &[(&str, Value)]) -> ValidScene {
    let mut all = vec![
        ("domain.x_min", json!(-8.0)),
        ("domain.x_max", json!(8.0)),
        ("domain.y_min", json!(-8.0)),
        ("domain.y_max", json!(8.0)),
        ("t_end", json!(0.01)),
        ("dx", json!(dx)),
    ];
    all.extend(sets.iter().cloned());
    scene("pulse2d", &all)
}

fn order(coarse: f64, fine: f64) -> f64 {
    (coarse / fine).log2()
}

#[test]
fn the_caa_pulse_converges_at_second_order_with_both_corrected_gradients() {
    for method in ["cspm", "cspm-full"] {
        let m = [("method", json!(method))];
        let (a, b) = (solve(&small_pulse(0.4, &m)), solve(&small_pulse(0.2, &m)));
        let (ea, eb) = (
            a.snapshots.last().unwrap().l_error,
            b.snapshots.last().unwrap().l_error,
        );
        let p = order(ea, eb);
        assert!((p - 2.0).abs() < 0.1, "{method}: {ea} -> {eb}, order {p}");
        // The pulse lags (a numerical phase speed below c0), by less at dx / 2.
        let (sa, sb) = (
            a.snapshots.last().unwrap().shift,
            b.snapshots.last().unwrap().shift,
        );
        assert!(
            sa < 0.0 && sb < 0.0 && sb.abs() < sa.abs() / 3.0,
            "{sa} {sb}"
        );
    }
}

#[test]
fn sph_on_the_lattice_stops_converging() {
    // Its lattice first moment is 1.0131 at h = 1.45 dx: a 1.3 % speed error
    // that no refinement removes.
    let m = [("method", json!("sph"))];
    let (a, b) = (solve(&small_pulse(0.2, &m)), solve(&small_pulse(0.1, &m)));
    let p = order(
        a.snapshots.last().unwrap().l_error,
        b.snapshots.last().unwrap().l_error,
    );
    assert!(p < 1.0, "sph order {p}");
}

#[test]
fn a_duct_and_a_closed_box_converge_to_their_image_sums() {
    // The pulse off-centre reflects off both walls (rigid, then soft) by t_end.
    for (walls, kind) in [("duct", "rigid"), ("duct", "soft"), ("box", "rigid")] {
        let errors: Vec<f64> = [0.4, 0.2]
            .iter()
            .map(|&dx| {
                let side = json!({"kind": kind});
                let mut sets = vec![
                    ("domain.x_min", json!(-12.0)),
                    ("domain.x_max", json!(12.0)),
                    ("domain.y_min", json!(-4.0)),
                    ("domain.y_max", json!(4.0)),
                    ("wave.x0", json!(1.2)),
                    ("wave.y0", json!(1.6)),
                    ("boundary.bottom", side.clone()),
                    ("boundary.top", side.clone()),
                    ("t_end", json!(0.02)),
                    ("dx", json!(dx)),
                ];
                if walls == "box" {
                    sets.push(("boundary.left", side.clone()));
                    sets.push(("boundary.right", side.clone()));
                }
                let out = solve(&scene("duct2d", &sets));
                // Energy: the walls neither add nor take any.
                let last = out.snapshots.last().unwrap();
                assert!(
                    (last.energy / out.energy0 - 1.0).abs() < 2e-3,
                    "{walls} {kind} dx {dx}: energy {} -> {}",
                    out.energy0,
                    last.energy
                );
                last.l_error
            })
            .collect();
        let p = order(errors[0], errors[1]);
        assert!(
            (p - 2.0).abs() < 0.15,
            "{walls} {kind}: {errors:?}, order {p}"
        );
    }
}

#[test]
fn a_plane_wave_at_an_angle_converges_through_incident_sides() {
    for angle in [0.0, 30.0, 45.0] {
        let errors: Vec<f64> = [0.4, 0.2]
            .iter()
            .map(|&dx| {
                let s = scene(
                    "plane2d",
                    &[
                        ("wave.direction_deg", json!(angle)),
                        ("t_end", json!(0.02)),
                        ("dx", json!(dx)),
                    ],
                );
                solve(&s).snapshots.last().unwrap().l_error
            })
            .collect();
        let p = order(errors[0], errors[1]);
        assert!((p - 2.0).abs() < 0.15, "{angle} deg: {errors:?}, order {p}");
    }
}

#[test]
fn the_lattice_stencil_is_the_per_row_path() {
    let off = [("numerics.skip", json!({"uniform_stencil": false}))];
    for (name, method) in [("pulse2d", "cspm"), ("pulse2d", "sph"), ("duct2d", "cspm")] {
        let base = [
            ("method", json!(method)),
            ("t_end", json!(0.005)),
            ("dx", json!(0.25)),
        ];
        let mut sets = base.to_vec();
        let fast = solve(&scene(name, &sets));
        sets.extend(off.iter().cloned());
        let plain = solve(&scene(name, &sets));
        for (a, b) in fast.snapshots.iter().zip(&plain.snapshots) {
            assert!(
                (a.l_error - b.l_error).abs() <= 1e-12 * b.l_error,
                "{name} {method}: {} against {}",
                a.l_error,
                b.l_error
            );
        }
    }
}

#[test]
fn results_are_identical_for_one_and_two_threads_in_2d() {
    // 101 x 101 fluid particles, every step split over the pool whatever its
    // size (the default split starts at a measured size, which may move).
    let s = scene(
        "pulse2d",
        &[
            ("domain.x_min", json!(-5.0)),
            ("domain.x_max", json!(5.0)),
            ("domain.y_min", json!(-5.0)),
            ("domain.y_max", json!(5.0)),
            ("dx", json!(0.1)),
            ("t_end", json!(0.0005)),
        ],
    );
    let split = Control {
        parallel_from: Some(0),
        ..Control::default()
    };
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| run(&s, &split))
    };
    let (one, two) = (on(1), on(2));
    assert_eq!(one.status, Status::Ok);
    assert_eq!(one, two);
}

#[test]
fn jittered_particles_keep_cspm_full_consistent() {
    // On disordered particles the full matrix keeps the gradient exact for linear
    // fields, so the error stays near the lattice's; the per-direction form does
    // not.
    let j = |method: &str| {
        let s = small_pulse(
            0.2,
            &[("method", json!(method)), ("numerics.jitter", json!(0.2))],
        );
        let out = run(&s, &Control::default());
        (out.status.clone(), out.snapshots.last().map(|s| s.l_error))
    };
    let lattice = solve(&small_pulse(0.2, &[]))
        .snapshots
        .last()
        .unwrap()
        .l_error;
    let (status, full) = j("cspm-full");
    assert_eq!(status, Status::Ok);
    let full = full.unwrap();
    assert!(full < 3.0 * lattice, "cspm-full {full} against {lattice}");
}

/// The fluid particles' positions of a run's last snapshot (`output.fields`).
fn positions(s: &ValidScene) -> (Vec<f64>, Vec<f64>) {
    let out = solve(s);
    let snap = out.snapshots.last().unwrap();
    let (x, y) = (snap.x.clone().unwrap(), snap.y.clone().unwrap());
    assert_eq!(x.len(), out.particles);
    (x, y)
}

#[test]
fn a_relaxed_cloud_is_evenly_spaced_off_the_lattice_and_its_seeds() {
    // [-8, 8]^2 at dx 0.5: 33 x 33 particles, a step.
    let on = |sets: &[(&str, Value)]| {
        let mut all = vec![("t_end", json!(1e-4)), ("output.fields", json!(true))];
        all.extend(sets.iter().cloned());
        positions(&small_pulse(0.5, &all))
    };
    let (n, dx) = (33, 0.5);
    let lattice = on(&[]);
    let relaxed = on(&[("cloud", json!("relaxed")), ("seed", json!(4))]);
    assert_eq!(relaxed.0.len(), n * n, "one particle per lattice site");
    let least_pair = |(x, y): &(Vec<f64>, Vec<f64>)| {
        let mut least = f64::INFINITY;
        for i in 0..x.len() {
            for j in 0..i {
                least = least.min((x[i] - x[j]).hypot(y[i] - y[j]));
            }
        }
        least / dx
    };
    let least = least_pair(&relaxed);
    assert!(least > 0.6, "least pair {least} dx");
    // Off the lattice: every interior particle moved, none by half a dx or more;
    // the wall rows where the lattice has them.
    let (mut moved, mut far) = (0, 0.0f64);
    for iy in 0..n {
        for ix in 0..n {
            let k = iy * n + ix;
            let d = (relaxed.0[k] - lattice.0[k]).hypot(relaxed.1[k] - lattice.1[k]) / dx;
            if ix == 0 || iy == 0 || ix == n - 1 || iy == n - 1 {
                assert_eq!(d, 0.0, "wall particle {ix} {iy} moved");
            } else {
                moved += usize::from(d > 1e-3);
                far = far.max((relaxed.0[k] - lattice.0[k]).abs() / dx);
                far = far.max((relaxed.1[k] - lattice.1[k]).abs() / dx);
            }
        }
    }
    assert_eq!(moved, (n - 2) * (n - 2));
    assert!(far <= 0.5 && far > 0.2, "farthest {far} dx from its site");
    // More even than a jittered lattice as far off its sites.
    let jittered = on(&[("jitter", json!(0.3)), ("seed", json!(4))]);
    assert!(
        least > least_pair(&jittered) + 0.2,
        "{least} against {}",
        least_pair(&jittered)
    );
    // The seed's: the same again, another with another seed, and the jitter moves
    // it further.
    assert_eq!(
        relaxed,
        on(&[("cloud", json!("relaxed")), ("seed", json!(4))])
    );
    assert_ne!(
        relaxed,
        on(&[("cloud", json!("relaxed")), ("seed", json!(5))])
    );
    let shaken = on(&[
        ("cloud", json!("relaxed")),
        ("seed", json!(4)),
        ("jitter", json!(0.1)),
    ]);
    assert_ne!(relaxed, shaken);
    let shift = relaxed
        .0
        .iter()
        .zip(&shaken.0)
        .chain(relaxed.1.iter().zip(&shaken.1))
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs() / dx));
    assert!(
        shift <= 0.1 + 1e-12 && shift > 0.05,
        "jitter moved by {shift} dx"
    );
}

#[test]
fn a_relaxed_cloud_runs_with_every_method() {
    // Every 2D method runs a relaxed cloud to the end at a coarse dx, errors
    // finite and near the jittered lattice's.
    for method in ["cspm", "cspm-full", "sph"] {
        let on = |sets: &[(&str, Value)]| {
            let mut all = vec![
                ("method", json!(method)),
                ("seed", json!(4)),
                ("t_end", json!(0.005)),
            ];
            all.extend(sets.iter().cloned());
            let out = solve(&small_pulse(0.5, &all));
            assert_eq!(out.status, Status::Ok, "{method} {sets:?}");
            out.snapshots.last().unwrap().l_error
        };
        let relaxed = on(&[("cloud", json!("relaxed"))]);
        let jittered = on(&[("jitter", json!(0.3))]);
        let lattice = on(&[]);
        println!("{method}: relaxed {relaxed}, jittered {jittered}, lattice {lattice}");
        assert!(
            relaxed.is_finite() && relaxed < 2.0 * jittered.max(lattice),
            "{method}: relaxed {relaxed} against jittered {jittered}"
        );
        assert_ne!(relaxed, lattice, "{method}");
    }
}

#[test]
fn a_courant_number_past_the_limit_is_a_divergence_with_its_step() {
    let s = small_pulse(0.4, &[("cfl", json!(3.0)), ("t_end", json!(0.5))]);
    let out = run(&s, &Control::default());
    match out.status {
        Status::Diverged { step, .. } => assert!(step > 0 && step <= s.steps()),
        other => panic!("{other:?}"),
    }
}

#[test]
fn fields_come_row_by_row_with_their_exact_values() {
    let s = small_pulse(0.4, &[("output.fields", json!(true))]);
    let out = solve(&s);
    let grid = s.plane().unwrap();
    let snap = out.snapshots.last().unwrap();
    let (x, y, p) = (
        snap.x.as_ref().unwrap(),
        snap.y.as_ref().unwrap(),
        snap.p_exact.as_ref().unwrap(),
    );
    assert_eq!(x.len(), grid.nx * grid.ny);
    assert!((x[1] - x[0] - 0.4).abs() < 1e-12 && (y[grid.nx] - y[0] - 0.4).abs() < 1e-12);
    assert!(y[1] == y[0] && x[grid.nx] == x[0], "row by row");
    // The exact field at t = 0.01 s is the CAA pulse: radial, so the row and the
    // column through the centre agree.
    let c = grid.ny / 2 * grid.nx + grid.nx / 2;
    assert!((p[c + 3] - p[c + 3 * grid.nx]).abs() < 1e-12);
    // Behind the front the 2D pulse leaves a negative wake at the centre.
    assert!(p[c] < 0.0 && snap.p.as_ref().unwrap()[c] < 0.0);
}

fn refused(scene: Value) -> (String, ErrorKind) {
    let base = case("pulse").unwrap().to_value();
    let mut v = base;
    cspm_solver::scene::merge(&mut v, &scene);
    let s = match Scene::from_value(v) {
        Ok(s) => s,
        Err(e) => return (e.field, e.kind),
    };
    let e = ValidScene::new(s, &Limits::default()).expect_err("refused");
    (e.field, e.kind)
}

fn refused_2d(sets: &[(&str, Value)]) -> (String, ErrorKind) {
    let base = case("pulse2d").unwrap().to_value();
    let overrides: Vec<(String, Value)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    let e = resolve(base, &overrides, &Limits::default()).expect_err("refused");
    (e.field, e.kind)
}

#[test]
fn bad_2d_input_names_its_field() {
    use ErrorKind::Invalid;
    // The plane's fields on a 1D scene.
    assert_eq!(
        refused(json!({"domain": {"y_min": -1.0}})).0,
        "domain.y_min"
    );
    assert_eq!(
        refused(json!({"boundary": {"top": {"kind": "rigid"}}})).0,
        "boundary.top"
    );
    assert_eq!(
        refused(json!({"wave": {"direction_deg": 30.0}})).0,
        "wave.direction_deg"
    );
    assert_eq!(
        refused(json!({"numerics": {"method": "cspm-full"}})).0,
        "numerics.method"
    );
    assert_eq!(refused(json!({"domain": {"dims": 4}})).0, "domain.dims");
    // A relaxed cloud is a 2D cloud (an evenly spaced line is the lattice).
    assert_eq!(
        refused(json!({"numerics": {"cloud": "relaxed", "jitter": 0.1}})).0,
        "numerics.cloud"
    );
    // An empty rectangle, a spacing that does not divide it, too many particles.
    assert_eq!(
        refused_2d(&[("domain.y_max", json!(-25.0))]),
        ("domain.y_max".into(), Invalid)
    );
    assert_eq!(
        refused_2d(&[("dx", json!(0.3))]),
        ("numerics.dx".into(), Invalid)
    );
    assert_eq!(
        refused_2d(&[("dx", json!(0.01))]),
        (
            "numerics.dx".into(),
            ErrorKind::OverLimit(Limit::MaxParticles)
        )
    );
    // Too few rows for the support to mirror: h/dx 4 reaches eight rows, and 7
    // particles across cannot give them.
    assert_eq!(
        refused_2d(&[
            ("domain.y_min", json!(-0.3)),
            ("domain.y_max", json!(0.3)),
            ("dx", json!(0.1)),
            ("h_ratio", json!(4.0)),
        ])
        .0,
        "numerics.dx"
    );
    // What 2D does not take.
    for (key, value, field) in [
        (
            "boundary.left",
            json!({"kind": "source"}),
            "boundary.left.kind",
        ),
        (
            "boundary.left",
            json!({"kind": "incident"}),
            "boundary.left.kind",
        ),
        ("integrator", json!("liu-leapfrog"), "numerics.integrator"),
        ("kinematics", json!("lagrangian"), "numerics.kinematics"),
        ("method", json!("sph-printed"), "numerics.method"),
        (
            "output.probes",
            json!([{"x": 0.0, "t": 0.01}]),
            "output.probes[0].y",
        ),
        ("wave.direction_deg", json!(10.0), "wave.direction_deg"),
        ("cloud", json!("hexagonal"), "numerics.cloud"),
        ("numerics.cloud", json!(2), "numerics.cloud"),
        ("jitter", json!(0.5), "numerics.jitter"),
        ("jitter", json!(-0.1), "numerics.jitter"),
        (
            "medium.layers",
            json!([{"x_start": 1.0, "c0": 680.0, "rho0": 2.0}]),
            "medium.layers",
        ),
    ] {
        assert_eq!(refused_2d(&[(key, value)]).0, field, "{key}");
    }
    // Walls take the pulse; a plane wave's sides are incident or absorbing.
    let base = case("plane2d").unwrap().to_value();
    let e = resolve(
        base,
        &[("boundary.top".into(), json!({"kind": "rigid"}))],
        &Limits::default(),
    )
    .expect_err("refused");
    assert_eq!(e.field, "boundary.top.kind");
}

#[test]
fn open_sides_stay_stable_over_long_runs_and_let_the_waves_out() {
    // Absorbing sides: the pulse leaves, and nothing grows back in 2 s (some 2,000
    // steps at CFL 0.3; Mur on the tangential velocity grew a corner mode by 1 s).
    // At 1.8 that is 944 steps: a slower mode from the sides grows past CFL 1.5
    // over 3000 (README "The stability limit in 2D").
    for cfl in [0.3, 1.0, 1.8] {
        let s = small_pulse(0.4, &[("cfl", json!(cfl)), ("t_end", json!(2.0))]);
        let out = solve(&s);
        let last = out.snapshots.last().unwrap();
        assert!(
            last.energy < 1e-3 * out.energy0,
            "cfl {cfl}: energy {} of {}",
            last.energy,
            out.energy0
        );
    }
    // Incident sides (Mur on the scattered field): the plane wave crosses and
    // leaves, at 30 degrees, with a few per cent of its peak left behind at this
    // coarse spacing, and stays quiet after (to 1 s).
    let s = scene(
        "plane2d",
        &[
            ("dx", json!(0.4)),
            ("cfl", json!(1.0)),
            ("t_end", json!(1.0)),
            ("output.times", json!([0.0, 0.25])),
            ("output.fields", json!(true)),
        ],
    );
    let out = solve(&s);
    let peak = |sn: &cspm_solver::run::Snapshot| {
        sn.p.as_ref()
            .unwrap()
            .iter()
            .fold(0.0f64, |m, p| m.max(p.abs()))
    };
    let initial = peak(&out.snapshots[0]);
    assert!(peak(&out.snapshots[1]) < 0.05 * initial);
    assert!(peak(&out.snapshots[2]) < 0.05 * initial);
}

#[test]
fn the_stability_limit_is_the_lattice_von_neumann_one() {
    use cspm_solver::plane::dispersion::LatticeSymbol;
    use cspm_solver::scene::Method;
    // The plane wave with every side carrying the exact wave (variant `exact`):
    // given values keep the interior stencil's limit, and the exact solution is
    // cheap at any time (the pulse's image sums in a closed box take seconds per
    // snapshot this far out). The wave leaves by 0.1 s; 300 steps are enough for
    // a mode 2 % past the limit (growing by 1.15 a step or more) to blow up from
    // round-off. Mur's absorbing sides have a lower limit of their own (README
    // "The stability limit in 2D": a mode grows over 3000 steps from CFL 1.5).
    for (method, m, h) in [
        ("cspm", Method::Cspm, 1.0),
        ("cspm", Method::Cspm, 1.45),
        ("sph", Method::Sph, 1.2),
    ] {
        let limit = LatticeSymbol::of(m, h).stability_limit();
        let exact = json!({"kind": "incident", "variant": "exact"});
        let at = |cfl: f64| {
            let s = scene(
                "plane2d",
                &[
                    ("method", json!(method)),
                    ("h_ratio", json!(h)),
                    ("dx", json!(0.4)),
                    ("cfl", json!(cfl)),
                    ("t_end", json!(300.0 * cfl * 0.4 / 340.0)),
                    ("output.times", json!([0.0])),
                    ("boundary.left", exact.clone()),
                    ("boundary.right", exact.clone()),
                    ("boundary.bottom", exact.clone()),
                    ("boundary.top", exact.clone()),
                ],
            );
            (s.cfl(), run(&s, &Control::default()))
        };
        let (below, out) = at(0.98 * limit);
        assert_eq!(
            out.status,
            Status::Ok,
            "{method} h/dx {h}: CFL {below} (limit {limit})"
        );
        let last = out.snapshots.last().unwrap();
        assert!(
            last.energy < out.energy0,
            "{method} h/dx {h}: CFL {below}: energy {} of {}",
            last.energy,
            out.energy0
        );
        let (above, out) = at(1.02 * limit);
        assert!(
            matches!(out.status, Status::Diverged { .. }),
            "{method} h/dx {h}: CFL {above} (limit {limit}): {:?}",
            out.status
        );
    }
}

/// A closed rigid box, [-6, 6]^2, on particles jittered by `jitter` dx.
fn jittered_box(method: &str, jitter: f64, sets: &[(&str, Value)]) -> ValidScene {
    let rigid = json!({"kind": "rigid"});
    let mut all = vec![
        ("domain.x_min", json!(-6.0)),
        ("domain.x_max", json!(6.0)),
        ("domain.y_min", json!(-6.0)),
        ("domain.y_max", json!(6.0)),
        ("wave.x0", json!(0.6)),
        ("wave.y0", json!(-0.4)),
        ("boundary.left", rigid.clone()),
        ("boundary.right", rigid.clone()),
        ("boundary.bottom", rigid.clone()),
        ("boundary.top", rigid),
        ("dx", json!(0.4)),
        ("method", json!(method)),
        ("numerics.jitter", json!(jitter)),
    ];
    all.extend(sets.iter().cloned());
    scene("duct2d", &all)
}

#[test]
fn cspm_stable_keeps_the_energy_of_a_jittered_closed_box_where_cspm_full_gains_it() {
    // A skew operator cannot create energy, whatever the cloud: what the
    // leap-frog's energy (p and v half a step apart) does is a bounded
    // oscillation of O(CFL^2), the lattice's own (measured: the same to 1e-5
    // at CFL 0.3 and 5e-4 at 1.9).
    // Without the exact solution (its image count would refuse so long a
    // run): 2,000 steps.
    let times = ("output.times", json!([0.1, 0.3, 0.5, 0.7]));
    let no_exact = ("output.exact", json!(false));
    let long = [
        ("cfl", json!(0.3)),
        ("t_end", json!(0.7)),
        times.clone(),
        no_exact.clone(),
    ];
    let out = solve(&jittered_box("cspm-stable", 0.3, &long));
    assert!(out.steps >= 1980, "{} steps", out.steps);
    for snap in &out.snapshots {
        let drift = snap.energy / out.energy0 - 1.0;
        assert!(drift.abs() < 2e-3, "t {}: drift {drift}", snap.t);
    }
    // cspm-full on the same cloud is consistent but not skew: its energy grows.
    let full = run(&jittered_box("cspm-full", 0.3, &long), &Control::default());
    let grown = match full.status {
        Status::Ok => full.snapshots.last().unwrap().energy / full.energy0 - 1.0,
        _ => f64::INFINITY,
    };
    assert!(grown > 0.05, "cspm-full energy drift {grown}");
    // At 0.9 of the limit measured on this cloud: stable, and no energy gained.
    let limit = out.cfl_limit.expect("a measured limit");
    assert!(limit > 0.5 && limit < 2.8, "limit {limit}");
    let near_limit = [
        ("cfl", json!(0.9 * limit)),
        ("t_end", json!(0.7)),
        times,
        no_exact,
    ];
    let fast = solve(&jittered_box("cspm-stable", 0.3, &near_limit));
    for snap in &fast.snapshots {
        let drift = snap.energy / fast.energy0 - 1.0;
        assert!(drift < 1e-3 && drift > -0.05, "t {}: drift {drift}", snap.t);
    }
}

#[test]
fn above_its_cloud_limit_cspm_stable_runs_flagged_and_diverges() {
    let probe = solve(&jittered_box(
        "cspm-stable",
        0.3,
        &[("t_end", json!(0.001))],
    ));
    let limit = probe.cfl_limit.unwrap();
    let s = jittered_box(
        "cspm-stable",
        0.3,
        &[("cfl", json!(1.1 * limit)), ("t_end", json!(0.15))],
    );
    let out = run(&s, &Control::default());
    assert!(
        matches!(out.status, Status::Diverged { .. }),
        "{:?}",
        out.status
    );
    let report = cspm_solver::report::RunReport::new(&s, &out, 0.0);
    assert!(report
        .cfl_warning
        .unwrap()
        .contains("above this cloud's limit"));
}

#[test]
fn cspm_stable_on_jittered_particles_converges_near_the_lattice() {
    let err = |dx: f64, method: &str, jitter: f64| {
        let s = small_pulse(
            dx,
            &[
                ("method", json!(method)),
                ("numerics.jitter", json!(jitter)),
            ],
        );
        solve(&s).snapshots.last().unwrap().l_error
    };
    let (lattice, coarse, fine) = (
        err(0.2, "cspm-full", 0.0),
        err(0.4, "cspm-stable", 0.2),
        err(0.2, "cspm-stable", 0.2),
    );
    let p = order(coarse, fine);
    // Exact for linear fields, its truncation on a disordered cloud still
    // has an O(jitter dx) part: measured 1.72 here with the lattice's volumes,
    // and 1.86 with the Voronoi cells and the quadratic start.
    assert!(p > 1.8, "order {p}: {coarse} -> {fine}");
    // Measured 0.99 times the lattice's (1.3 with the lattice's volumes).
    assert!(
        fine < 1.1 * lattice,
        "{fine} against the lattice's {lattice}"
    );
    // On the lattice it is cspm-full, to the bit.
    assert_eq!(err(0.4, "cspm-stable", 0.0), err(0.4, "cspm-full", 0.0));
}

#[test]
fn a_method_that_grows_on_a_disordered_cloud_is_flagged_in_its_report() {
    let report = |method: &str, jitter: f64| {
        let s = small_pulse(
            0.4,
            &[
                ("method", json!(method)),
                ("numerics.jitter", json!(jitter)),
            ],
        );
        let out = run(&s, &Control::default());
        cspm_solver::report::RunReport::new(&s, &out, 0.0).cfl_warning
    };
    let w = report("cspm-full", 0.2).expect("a warning");
    assert!(w.starts_with("cspm-full is not energy-stable"), "{w}");
    assert_eq!(report("cspm-full", 0.0), None);
    assert_eq!(report("cspm-stable", 0.2), None);
}
