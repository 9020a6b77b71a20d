//! What a report says is what was run (issue "Every number a report carries is the
//! number of the run it describes"): each test is a regression test for one way a
//! report used to differ from its run, checked against the exact solution.

use crate::common::{scene, solve};
use cspm_solver::report::{RunReport, RunStatus};
use cspm_solver::run::{run, Control, Status};
use cspm_solver::scene::{case, resolve, set_path, Limits, Scene, ValidScene};
use serde_json::{json, Value};

fn report(scene: &ValidScene) -> RunReport {
    RunReport::new(scene, &run(scene, &Control::default()), 0.0)
}

/// The walls are where the scene puts them whether or not dx divides the domain:
/// the boundary particles sit on x_min and x_max, the report gives the spacing run,
/// and errors at spacings that divide (0.04, 0.05, 0.08 into 160 m) and that do not
/// (0.06, 0.07) lie on one dispersion line. With the last particle short of the
/// wall (149.96 m at dx 0.06) the reflection came back early and hid part of the
/// dispersion lag: 0.1152 instead of 0.1485 at dx 0.06.
#[test]
fn walls_sit_on_the_domain_ends_for_every_spacing() {
    for name in ["soft", "rigid", "absorbing"] {
        let mut pts = Vec::new();
        for dx in [0.04, 0.05, 0.06, 0.07, 0.08] {
            let s = scene(
                name,
                &[
                    ("dx", json!(dx)),
                    ("fields", json!(true)),
                    ("times", json!([0.45])),
                ],
            );
            let d = s.scene().domain;
            let intervals = (s.particles() - 1) as f64;
            assert!(
                (s.dx() * intervals - (d.x_max - d.x_min)).abs() < 1e-9,
                "{name} {dx}"
            );
            assert!(s.dx() <= dx && s.dx() > dx * (1.0 - 1.0 / intervals));
            let r = report(&s);
            assert_eq!(r.status, RunStatus::Ok);
            assert_eq!((r.dx, r.dx_requested), (s.dx(), dx));
            assert!((r.h - 1.45 * s.dx()).abs() < 1e-15);
            let x = r.snapshots.last().unwrap().x.as_ref().unwrap();
            assert_eq!(
                (x[0], *x.last().unwrap()),
                (d.x_min, d.x_max),
                "{name} {dx}"
            );
            let snap = if name == "absorbing" {
                &r.snapshots[0]
            } else {
                r.snapshots.last().unwrap()
            };
            pts.push((s.dx(), snap.l_error.unwrap()));
        }
        // Each point within 1 % of the least-squares line through all five.
        let n = pts.len() as f64;
        let (xs, ys): (Vec<f64>, Vec<f64>) = pts.iter().map(|(d, e)| (d.ln(), e.ln())).unzip();
        let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
        let slope = xs
            .iter()
            .zip(&ys)
            .map(|(x, y)| (x - mx) * (y - my))
            .sum::<f64>()
            / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
        for (x, y) in xs.iter().zip(&ys) {
            let off = y - (my + slope * (x - mx));
            assert!(off.abs() < 0.01, "{name}: {pts:?} off the line by {off}");
        }
        assert!((1.9..2.1).contains(&slope), "{name}: order {slope}");
    }
}

/// The same holds at the left end: a left-going pulse onto a left wall, with a
/// spacing that does not divide the domain, sees its wall at x_min.
#[test]
fn a_left_wall_sits_on_x_min_for_every_spacing() {
    let sets = |dx: f64| {
        [
            ("boundary.left.kind", json!("rigid")),
            ("boundary.right.kind", json!("incident")),
            ("wave.direction", json!("left")),
            ("wave.x0", json!(140.0)),
            ("dx", json!(dx)),
        ]
    };
    let e = |dx: f64| {
        solve(&scene("rigid", &sets(dx)))
            .snapshots
            .last()
            .unwrap()
            .l_error
    };
    let right = |dx: f64| solve(&scene("rigid", &[("dx", json!(dx))])).snapshots[1].l_error;
    for dx in [0.06, 0.07] {
        // The mirror image of the rigid case: the same error to rounding.
        let (l, r) = (e(dx), right(dx));
        assert!(((l - r) / r).abs() < 1e-3, "dx {dx}: left {l}, right {r}");
    }
}

/// eq. 38 needs the previous time level; at t = 0 that is the initial field, which
/// an absorbing end's virtual particles already hold. Running eq. 38 first from a
/// zero history left 0.51 Pa in the domain after a pulse that starts on the end.
#[test]
fn mur_history_starts_from_the_initial_field() {
    for integrator in ["leapfrog", "liu-leapfrog"] {
        let s = scene(
            "absorbing",
            &[
                ("wave.x0", json!(150.0)),
                ("t_end", json!(0.2)),
                ("times", json!([0.05, 0.1, 0.2])),
                ("integrator", json!(integrator)),
            ],
        );
        let out = solve(&s);
        let last = out.snapshots.last().unwrap();
        assert!(
            last.m_error < 1e-3,
            "{integrator}: {} Pa left behind",
            last.m_error
        );
    }
}

/// dt shrinks so that t_end is a whole number of steps; the report gives the
/// Courant number of that dt and the one asked for beside it.
#[test]
fn the_cfl_reported_is_the_cfl_run() {
    let s = scene("pulse", &[("cfl", json!(2.8)), ("t_end", json!(0.001))]);
    let r = report(&s);
    assert_eq!(r.steps, 4);
    assert_eq!(r.cfl_requested, 2.8);
    let c0 = s.scene().medium.c0;
    assert!((r.cfl - c0 * r.dt / r.dx).abs() < 1e-12);
    assert!((r.cfl - 2.125).abs() < 1e-12, "{}", r.cfl);
    // Where dt divides t_end the two agree.
    let r = report(&scene("pulse", &[]));
    assert!((r.cfl - 0.1).abs() < 1e-12 && r.cfl_requested == 0.1);
}

/// The limit a report states is where runs of that scene start to blow up: just
/// under it the pulse stays bounded to t_end, just over it the run diverges (1D:
/// 1 % either side of the limit, over some 400 steps; the 2D
/// analysis has its own run test in tests/plane.rs). Jittered particles have
/// no lattice limit to state.
#[test]
fn the_cfl_limit_reported_is_where_runs_diverge() {
    for h in [1.0, 1.3, 1.45] {
        let at = |cfl: f64| {
            let s = scene(
                "pulse",
                &[
                    ("cfl", json!(cfl)),
                    ("h_ratio", json!(h)),
                    ("dx", json!(0.1)),
                ],
            );
            report(&s)
        };
        let limit = at(0.1).cfl_limit.expect("a lattice run states its limit");
        let (below, above) = (at(0.99 * limit), at(1.01 * limit));
        assert!(
            below.cfl < limit && above.cfl > limit,
            "{} {}",
            below.cfl,
            above.cfl
        );
        assert_eq!(
            below.status,
            RunStatus::Ok,
            "h/dx {h}: {} under {limit}",
            below.cfl
        );
        assert_eq!(
            above.status,
            RunStatus::Diverged,
            "h/dx {h}: {} over {limit}",
            above.cfl
        );
    }
    let jittered = scene(
        "pulse2d",
        &[
            ("jitter", json!(0.1)),
            ("dx", json!(0.4)),
            ("t_end", json!(0.001)),
        ],
    );
    assert_eq!(report(&jittered).cfl_limit, None);
    // A relaxed cloud is off the lattice at jitter 0 too.
    let relaxed = scene(
        "pulse2d",
        &[
            ("cloud", json!("relaxed")),
            ("dx", json!(0.4)),
            ("t_end", json!(0.001)),
        ],
    );
    assert_eq!(report(&relaxed).cfl_limit, None);
    let lattice = scene(
        "pulse2d",
        &[
            ("dx", json!(0.4)),
            ("t_end", json!(0.001)),
            ("h_ratio", json!(1.0)),
        ],
    );
    let l = report(&lattice).cfl_limit.unwrap();
    assert!(l > 1.9 && l < 1.93, "{l}");
}

/// A snapshot whose exact field is zero (the pulse has left through the absorbing
/// end) is still reported: its l_error is null and its notes say why; the
/// absolute error stays.
#[test]
fn every_requested_snapshot_is_reported() {
    let s = scene(
        "absorbing",
        &[("t_end", json!(2.0)), ("times", json!([0.6, 2.0]))],
    );
    let r = report(&s);
    assert_eq!(r.status, RunStatus::Ok);
    assert_eq!(r.snapshots.len(), 2);
    let last = &r.snapshots[1];
    assert_eq!(last.l_error, None);
    assert!(
        last.notes["l_error"].contains("exact field is zero"),
        "{:?}",
        last.notes
    );
    assert!(last.m_error.unwrap() < 1e-3);
    assert_eq!(r.l_error, None);
    assert_eq!(r.m_error, last.m_error);
    assert!(r.snapshots[0].l_error.is_some() && r.snapshots[0].notes.is_empty());
    // Serialised, the null and its reason are both there.
    let v = serde_json::to_value(&r).unwrap();
    assert!(v["snapshots"][1]["l_error"].is_null());
    assert!(v["snapshots"][1]["notes"]["l_error"].is_string());
}

/// A mode growing from round-off on disordered particles at h/dx 2 used to end
/// `ok` with 1.37 Pa of noise where the exact field is below 1e-3 Pa: now it is a
/// divergence, with its growth and reason, before t_end.
#[test]
fn a_steadily_growing_mode_is_a_divergence() {
    let s = scene(
        "pulse",
        &[
            ("dx", json!(0.08)),
            ("h_ratio", json!(2.0)),
            ("jitter", json!(0.05)),
        ],
    );
    let r = report(&s);
    assert_eq!(r.status, RunStatus::Diverged, "{r:?}");
    let step = r.diverged_at_step.unwrap();
    assert!(step < r.steps, "caught at {step} of {}", r.steps);
    assert!(r.growth_per_step.unwrap() > 1.0);
    assert!(
        r.reason.as_ref().unwrap().contains("grid-scale"),
        "{:?}",
        r.reason
    );
    assert_eq!(r.l_error, None);
}

/// The watch must not call a large but bounded error a divergence: the literal
/// wall readings make grid-scale content 20,000-fold as the pulse arrives, and
/// disordered particles at h/dx 1.45 excite grid modes that level off.
#[test]
fn bounded_grid_scale_content_is_not_a_divergence() {
    for (name, sets) in [
        ("soft", vec![("boundary.right.variant", json!("literal"))]),
        ("rigid", vec![("boundary.right.variant", json!("literal"))]),
        ("pulse", vec![("jitter", json!(0.1))]),
        (
            "pulse",
            vec![("jitter", json!(0.05)), ("h_ratio", json!(1.7))],
        ),
    ] {
        let out = run(&scene(name, &sets), &Control::default());
        assert_eq!(out.status, Status::Ok, "{name} {sets:?}");
    }
}

/// A tiny `wave.omega` makes the pulse far wider than the domain; between two walls
/// its exact solution needs a number of images that grows as 1/k (2.9 s at
/// omega 0.34 for a 1 ms run, hours at 0.0034): refused, naming the field. The
/// work of any scene is bounded by the particle-step limit.
#[test]
fn the_work_of_any_valid_scene_is_bounded() {
    let base = case("bounce").unwrap().to_value();
    for omega in [0.34, 0.0034, 1e-300] {
        let e = resolve(
            base.clone(),
            &[
                ("wave.omega".into(), json!(omega)),
                ("numerics.t_end".into(), json!(0.001)),
            ],
            &Limits::default(),
        )
        .unwrap_err();
        assert_eq!(e.field, "wave.omega", "{omega}: {e}");
    }
    // A wide pulse the image sum can take still runs.
    let s = scene(
        "bounce",
        &[("wave.omega", json!(34.0)), ("t_end", json!(0.001))],
    );
    assert_eq!(run(&s, &Control::default()).status, Status::Ok);
    let limits = Limits {
        max_particle_steps: 1_000_000,
        ..Limits::default()
    };
    let e = resolve(case("pulse").unwrap().to_value(), &[], &limits).unwrap_err();
    assert_eq!(e.field, "numerics.t_end");
    assert!(e.message.contains("particle-steps"), "{e}");
}

/// Every leaf of every built-in case can be set by its dotted path (what `--set`
/// and sweep grids do), tables inside tables included: `numerics.skip` was a
/// boolean in the scene value, so `numerics.skip.weight_reuse=false` failed.
#[test]
fn set_reaches_inside_every_table() {
    fn leaves(v: &Value, path: String, out: &mut Vec<(String, Value)>) {
        match v {
            Value::Object(m) => {
                for (k, v) in m {
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    leaves(v, p, out);
                }
            }
            other => out.push((path, other.clone())),
        }
    }
    for name in cspm_solver::scene::CASES {
        let base = case(name).unwrap().to_value();
        let mut all = Vec::new();
        leaves(&base, String::new(), &mut all);
        assert!(all.iter().any(|(p, _)| p == "numerics.skip.weight_reuse"));
        for (path, value) in all {
            let mut v = base.clone();
            set_path(&mut v, &path, value).unwrap();
            assert_eq!(Scene::from_value(v).unwrap(), case(name).unwrap(), "{path}");
        }
    }
    let s = scene("pulse", &[("numerics.skip.weight_reuse", json!(false))]);
    let skips = s.scene().numerics.skip.resolve();
    assert!(!skips.weight_reuse && skips.uniform_stencil && skips.active_region);
    // A base that spells the shortcuts as one boolean takes a path into them too.
    let mut base = case("pulse").unwrap().to_value();
    base["numerics"]["skip"] = json!(false);
    let s = resolve(
        base,
        &[("numerics.skip.active_region".into(), json!(true))],
        &Limits::default(),
    )
    .unwrap();
    let skips = s.scene().numerics.skip.resolve();
    assert!(skips.active_region && !skips.uniform_stencil && !skips.weight_reuse);
}

/// A built-in case's snapshot times follow t_end however t_end is set (a `--set`,
/// as `--t-end` always did; a sweep's scene and grid are cspm-study's
/// `sweeps` test); times the user gives are kept, and one after t_end is an
/// error naming it.
#[test]
fn case_snapshots_follow_t_end_unless_times_are_given() {
    let s = scene("pulse", &[("numerics.t_end", json!(0.1))]);
    assert_eq!(s.snapshot_steps(), &[s.steps()]);
    let s = scene("soft", &[("t_end", json!(0.45))]);
    assert_eq!(s.scene().output.times, vec![0.0, 0.2, 0.4]);
    let e = resolve(
        case("pulse").unwrap().to_value(),
        &[
            ("t_end".into(), json!(0.1)),
            ("times".into(), json!([0.05, 0.2])),
        ],
        &Limits::default(),
    )
    .unwrap_err();
    assert_eq!(e.field, "output.times[1]");
}
