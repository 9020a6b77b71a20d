//! Perfectly matched layers (`boundary.<side>.kind = "pml"`) in the plane:
//! what comes back from them against the same lattice on a larger domain (the
//! wave there has not met a side yet), against Mur's absorbing sides on the
//! same test; what the reports count; stability near the interior's limit; and
//! the validation of their fields. Coarse grids, short runs.

use crate::common::{scene, solve};
use cspm_solver::plane::dispersion::LatticeSymbol;
use cspm_solver::run::{run, Control, RunOutput, Status};
use cspm_solver::scene::{case, resolve, ErrorKind, Limit, Limits, Method};
use serde_json::{json, Value};
use std::collections::HashMap;

const SIDES: [&str; 4] = ["left", "right", "bottom", "top"];

/// The gaussian pulse (b = 1 m, 1 Pa) at the centre of [-half, half]^2 with
/// every side `side`, snapshots at `times` (s), fields on, no exact solution.
fn pulse(half: f64, dx: f64, side: Value, times: &[f64], more: &[(&str, Value)]) -> RunOutput {
    let mut sets: Vec<(String, Value)> = vec![
        ("domain.x_min".into(), json!(-half)),
        ("domain.x_max".into(), json!(half)),
        ("domain.y_min".into(), json!(-half)),
        ("domain.y_max".into(), json!(half)),
        ("wave.half_width".into(), json!(1.0)),
        ("dx".into(), json!(dx)),
        ("cfl".into(), json!(0.3)),
        (
            "t_end".into(),
            json!(times.iter().copied().fold(0.0, f64::max)),
        ),
        ("output.times".into(), json!(times)),
        ("output.fields".into(), json!(true)),
        // Compared with another run, not the exact field (whose quadrature
        // would be most of the time).
        ("output.exact".into(), json!(false)),
    ];
    for s in SIDES {
        sets.push((format!("boundary.{s}"), side.clone()));
    }
    let sets: Vec<(&str, Value)> = sets
        .iter()
        .map(|(k, v)| (k.as_str(), v.clone()))
        .chain(more.iter().cloned())
        .collect();
    solve(&scene("pulse2d", &sets))
}

/// Each snapshot's p by lattice site `(round(x / dx), round(y / dx))`.
fn sites(out: &RunOutput, dx: f64) -> Vec<HashMap<(i64, i64), f64>> {
    out.snapshots
        .iter()
        .map(|s| {
            let (x, y, p) = (
                s.x.as_ref().unwrap(),
                s.y.as_ref().unwrap(),
                s.p.as_ref().unwrap(),
            );
            x.iter()
                .zip(y)
                .zip(p)
                .map(|((x, y), p)| (((x / dx).round() as i64, (y / dx).round() as i64), *p))
                .collect()
        })
        .collect()
}

/// The largest |p_A - p_B| over A's fluid at each snapshot.
fn returned(a: &RunOutput, b: &RunOutput, dx: f64) -> Vec<f64> {
    sites(a, dx)
        .iter()
        .zip(sites(b, dx))
        .map(|(a, b)| a.iter().map(|(k, p)| (p - b[k]).abs()).fold(0.0, f64::max))
        .collect()
}

/// The test at dx 0.2: the pulse at the centre of [-6, 6]^2 with a
/// layer of 16 rows on every side against the same lattice on [-24, 24]^2 at
/// c0 t = 10 and 14 m (the wave has crossed the sides, corners included; in B
/// it is still on its way out). What comes back stays under 2e-3 of the
/// incident peak at the side; Mur's sides send back 0.2 and 0.05 of it.
#[test]
fn a_pulse_leaves_through_layers_on_every_side_corners_included() {
    let dx = 0.2;
    let c0 = 340.0;
    let times = [6.0 / c0, 10.0 / c0, 14.0 / c0];
    let b = pulse(24.0, dx, json!({"kind": "absorbing"}), &times, &[]);
    // The incident peak at the side: the largest |p| on A's sides' lines in B
    // as the front crosses them (c0 t = 6 m).
    let peak = sites(&b, dx)[0]
        .iter()
        .filter(|((i, j), _)| i.abs() == 30 || j.abs() == 30)
        .filter(|((i, j), _)| i.abs() <= 30 && j.abs() <= 30)
        .map(|(_, p)| p.abs())
        .fold(0.0, f64::max);
    assert!(peak > 0.1, "incident peak {peak}");
    let pml = pulse(
        6.0,
        dx,
        json!({"kind": "pml", "thickness": 16}),
        &times,
        &[],
    );
    let mur = pulse(6.0, dx, json!({"kind": "absorbing"}), &times, &[]);
    let (back, mur_back) = (returned(&pml, &b, dx), returned(&mur, &b, dx));
    for (k, (p, m)) in back.iter().zip(&mur_back).enumerate().skip(1) {
        let (p, m) = (p / peak, m / peak);
        assert!(p <= 2e-3, "snapshot {k}: {p:e} of the peak came back");
        assert!(
            m > 10.0 * 2e-3,
            "snapshot {k}: Mur {m:e}, the test would not tell"
        );
    }
}

/// A thin layer's defaults (m 2, R0 5e-4 under 16 rows) grade gently enough
/// for the kernel: 8 rows at them send back less of the pulse than 8 rows at the
/// thick layers' m 3, R0 1e-6, whose damping rises 3.5 c0 / dx over the rows.
#[test]
fn a_thin_layer_at_its_defaults_sends_back_less_than_at_the_thick_ones() {
    let dx = 0.2;
    let c0 = 340.0;
    let times = [10.0 / c0, 14.0 / c0];
    let b = pulse(24.0, dx, json!({"kind": "absorbing"}), &times, &[]);
    let thin = pulse(6.0, dx, json!({"kind": "pml", "thickness": 8}), &times, &[]);
    let steep = pulse(
        6.0,
        dx,
        json!({"kind": "pml", "thickness": 8, "profile_order": 3.0, "reflection": 1e-6}),
        &times,
        &[],
    );
    let (a, c) = (returned(&thin, &b, dx), returned(&steep, &b, dx));
    // Measured: 2.5e-3 and 2.7e-3 Pa against 6.1e-3 and 7.6e-3.
    for (k, (a, c)) in a.iter().zip(&c).enumerate() {
        assert!(a < &(0.7 * c), "snapshot {k}: {a:e} against {c:e}");
    }
}

/// The report counts the fluid: `particles` the domain's lattice, the layers'
/// own count beside it, fields only at the domain's particles, and the energy
/// leaves with the pulse (`energy_drift` near -1 once it has crossed into the
/// layers).
#[test]
fn the_report_counts_the_fluid_and_the_layers_apart() {
    let dx = 0.2;
    let thick = 8;
    let out = pulse(
        6.0,
        dx,
        json!({"kind": "pml", "thickness": thick}),
        &[16.0 / 340.0],
        &[],
    );
    let n = 61;
    assert_eq!(out.particles, n * n);
    assert_eq!(out.layer_particles, (n + 2 * thick).pow(2) - n * n);
    let s = out.snapshots.last().unwrap();
    let (x, y) = (s.x.as_ref().unwrap(), s.y.as_ref().unwrap());
    assert_eq!(x.len(), n * n);
    assert!(x.iter().chain(y).all(|v| v.abs() <= 6.0 + 1e-9));
    let drift = s.energy / out.energy0 - 1.0;
    assert!(drift < -0.99, "energy drift {drift}");
}

/// Stable to 0.98 of the interior's limit at h/dx 1.0 and 1.45 with layers on
/// every side: 20,000 steps, and the energy left in the fluid under 1e-2 of the
/// initial (Mur's sides grow from CFL 1.5 whatever the interior's limit).
#[test]
fn layers_stay_stable_to_the_interiors_limit() {
    let dx = 0.4;
    for h in [1.0, 1.45] {
        let cfl = 0.98 * LatticeSymbol::of(Method::Cspm, h).stability_limit();
        let t_end = 20_000.0 * cfl * dx / 340.0;
        let out = pulse(
            6.0,
            dx,
            json!({"kind": "pml"}),
            &[t_end],
            &[
                ("cfl", json!(cfl)),
                ("h_ratio", json!(h)),
                ("output.fields", json!(false)),
            ],
        );
        assert_eq!(out.steps_done, 20_000, "h/dx {h}");
        let left = out.snapshots.last().unwrap().energy / out.energy0;
        assert!(
            left <= 1e-2,
            "h/dx {h}, CFL {cfl}: {left:e} of the energy left"
        );
    }
}

fn refused(sets: &[(&str, Value)]) -> (String, ErrorKind) {
    let base = case("pulse2d").unwrap().to_value();
    let overrides: Vec<(String, Value)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    let e = resolve(base, &overrides, &Limits::default()).expect_err("refused");
    (e.field, e.kind)
}

#[test]
fn bad_layers_name_their_field() {
    use ErrorKind::Invalid;
    let pml = |more: Value| {
        let mut b = json!({"kind": "pml"});
        b.as_object_mut()
            .unwrap()
            .extend(more.as_object().unwrap().clone());
        b
    };
    for (side, field) in [
        (pml(json!({"thickness": 0})), "boundary.left.thickness"),
        (pml(json!({"thickness": 100000})), "boundary.left.thickness"),
        (pml(json!({"reflection": 0.0})), "boundary.left.reflection"),
        (pml(json!({"reflection": 1.0})), "boundary.left.reflection"),
        (pml(json!({"reflection": -0.5})), "boundary.left.reflection"),
        (
            pml(json!({"profile_order": -1.0})),
            "boundary.left.profile_order",
        ),
        (
            pml(json!({"profile_order": 40.0})),
            "boundary.left.profile_order",
        ),
        (pml(json!({"variant": "mur"})), "boundary.left.variant"),
        (
            json!({"kind": "absorbing", "thickness": 8}),
            "boundary.left.thickness",
        ),
        (
            json!({"kind": "rigid", "reflection": 1e-3}),
            "boundary.left.reflection",
        ),
    ] {
        assert_eq!(
            refused(&[("boundary.left", side.clone())]),
            (field.to_string(), Invalid),
            "{side}"
        );
    }
    // Off the lattice, and without its constant stencil.
    assert_eq!(
        refused(&[
            ("boundary.left", json!({"kind": "pml"})),
            ("jitter", json!(0.1)),
        ])
        .0,
        "boundary.left.kind"
    );
    assert_eq!(
        refused(&[
            ("boundary.left", json!({"kind": "pml"})),
            ("numerics.skip", json!({"uniform_stencil": false})),
        ])
        .0,
        "numerics.skip.uniform_stencil"
    );
    // The layers' particles count against the particle limit.
    let limits = Limits {
        max_particles: 300_000,
        ..Limits::default()
    };
    let base = case("pulse2d").unwrap().to_value();
    let thick = json!({"kind": "pml", "thickness": 256});
    let e = resolve(base, &[("boundary.top".into(), thick)], &limits).expect_err("refused");
    assert_eq!(
        (e.field.as_str(), e.kind),
        (
            "boundary.top.thickness",
            ErrorKind::OverLimit(Limit::MaxParticles)
        )
    );
    // In 1D: on the lattice of fixed particles only.
    let base = case("absorbing").unwrap().to_value();
    for (key, value) in [
        ("numerics.jitter", json!(0.1)),
        ("numerics.kinematics", json!("lagrangian")),
        ("numerics.integrator", json!("liu-leapfrog")),
        ("numerics.method", json!("sph-printed")),
    ] {
        let e = resolve(
            base.clone(),
            &[
                ("boundary.right".into(), json!({"kind": "pml"})),
                (key.into(), value),
            ],
            &Limits::default(),
        )
        .expect_err("refused");
        assert_eq!(e.field, "boundary.right.kind", "{key}");
    }
}

/// 1D: the `absorbing` case (the pulse through an open end at 150 m, measured
/// at 0.6 s, after it has left) with a pml end at its default 64 rows leaves
/// less than Mur's end (6.9e-4 Pa against the exact free field, most of it the
/// lattice's dispersion, the same in both), and against the same lattice on
/// [-10, 400] m what comes back is a tenth of Mur's.
#[test]
fn a_pml_end_in_1d_leaves_less_than_murs() {
    let fields = ("output.fields", json!(true));
    let run_end = |right: Value, x_max: f64| {
        solve(&scene(
            "absorbing",
            &[
                ("boundary.right", right),
                ("domain.x_max", json!(x_max)),
                ("output.times", json!([0.6])),
                fields.clone(),
            ],
        ))
    };
    let mur = run_end(json!({"kind": "absorbing"}), 150.0);
    let pml = run_end(json!({"kind": "pml"}), 150.0);
    let far = run_end(json!({"kind": "absorbing"}), 400.0);
    let (em, ep) = (
        mur.snapshots.last().unwrap().m_error,
        pml.snapshots.last().unwrap().m_error,
    );
    assert!(ep < em && ep < 6.9e-4, "pml {ep:e} Pa, Mur {em:e}");
    assert_eq!((pml.particles, pml.layer_particles), (mur.particles, 64));
    let back = |a: &RunOutput| {
        let (a, b) = (a.snapshots.last().unwrap(), far.snapshots.last().unwrap());
        let (xa, pa) = (a.x.as_ref().unwrap(), a.p.as_ref().unwrap());
        let pb = b.p.as_ref().unwrap();
        // The same lattice from x_min: particle i is particle i of B.
        assert_eq!(xa[0], b.x.as_ref().unwrap()[0]);
        pa.iter()
            .zip(pb)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let (bm, bp) = (back(&mur), back(&pml));
    assert!(bp < 0.2 * bm, "pml sent back {bp:e} Pa, Mur {bm:e}");
}

/// The run is the same whatever the thread count, layers included.
#[test]
fn layers_give_the_same_bits_on_one_and_two_threads() {
    let one = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let s = scene(
            "pulse2d",
            &[
                ("domain.x_min", json!(-6.0)),
                ("domain.x_max", json!(6.0)),
                ("domain.y_min", json!(-6.0)),
                ("domain.y_max", json!(6.0)),
                ("wave.half_width", json!(1.0)),
                ("dx", json!(0.2)),
                ("t_end", json!(0.02)),
                ("output.fields", json!(true)),
                ("boundary.left", json!({"kind": "pml"})),
                ("boundary.bottom", json!({"kind": "pml", "thickness": 8})),
            ],
        );
        let control = Control {
            parallel_from: Some(0),
            ..Control::default()
        };
        pool.install(|| run(&s, &control))
    };
    let (a, b) = (one(1), one(2));
    assert_eq!(a.status, Status::Ok);
    let (pa, pb) = (
        a.snapshots.last().unwrap().p.clone().unwrap(),
        b.snapshots.last().unwrap().p.clone().unwrap(),
    );
    assert!(pa.iter().zip(&pb).all(|(x, y)| x.to_bits() == y.to_bits()));
}

/// A Ricker plane wave (1 Pa, peak wavenumber 2 rad/m) at 30 degrees through
/// the right side of [-16, 0] x [-32, 32] (left, bottom and top incident),
/// against the same lattice on [-16, 12] x [-32, 32], when its centre is 6 m
/// past the side at y = 0: over 0 <= y <= 10 m (which the corners' waves have
/// not reached) 16 layers send back under 1e-3 of it at dx 0.2 (3.0e-4
/// measured, docs/validation/pml.md), Mur's side 2.3e-2.
#[test]
fn a_plane_wave_leaves_through_a_layer_at_an_angle() {
    let (dx, theta) = (0.2, 30f64.to_radians());
    let s0 = -32.0 * theta.sin() - 5.0;
    let t = (6.0 - s0) / 340.0;
    let wave = |x_max: f64, right: Value| {
        solve(&scene(
            "plane2d",
            &[
                ("dx", json!(dx)),
                ("t_end", json!(t)),
                ("output.times", json!([t])),
                ("output.fields", json!(true)),
                ("output.exact", json!(false)),
                ("wave.kind", json!("ricker")),
                ("wave.peak_wavenumber", json!(2.0)),
                ("wave.direction_deg", json!(30.0)),
                ("wave.x0", json!(s0 * theta.cos())),
                ("wave.y0", json!(s0 * theta.sin())),
                ("domain.x_min", json!(-16.0)),
                ("domain.x_max", json!(x_max)),
                ("domain.y_min", json!(-32.0)),
                ("domain.y_max", json!(32.0)),
                ("boundary.right", right),
            ],
        ))
    };
    let b = wave(12.0, json!({"kind": "absorbing"}));
    let side = |a: &RunOutput| {
        let (sa, sb) = (sites(a, dx), sites(&b, dx));
        let (a, b) = (sa.last().unwrap(), sb.last().unwrap());
        a.iter()
            .filter(|((_, j), _)| (0..=50).contains(j))
            .map(|(k, p)| (p - b[k]).abs())
            .fold(0.0, f64::max)
    };
    let pml = side(&wave(0.0, json!({"kind": "pml"})));
    let mur = side(&wave(0.0, json!({"kind": "absorbing"})));
    assert!(pml <= 1e-3, "pml sent back {pml:e} Pa");
    assert!(mur > 1e-2, "Mur {mur:e}: the test would not tell");
}
