//! Stress scenes: long runs between rigid walls (energy), disordered particles,
//! amplitudes over ten decades, and random valid scenes (never a panic or NaN).

use crate::common::{scene, solve};
use cspm_solver::run::{run, Control, Status};
use cspm_solver::scene::{Limits, Scene, ValidScene};
use proptest::prelude::*;
use serde_json::json;

#[test]
fn energy_between_rigid_walls_drifts_less_than_1e_3_over_20_crossings() {
    // Coarse and at a large CFL to keep the test short; the staggered scheme is
    // symplectic, so the energy oscillates (O(dt^2)) but does not drift.
    let out = solve(&scene("bounce", &[("dx", json!(0.1)), ("cfl", json!(0.5))]));
    assert_eq!(out.snapshots.len(), 4);
    let e1 = out.snapshots[0].energy;
    for s in &out.snapshots {
        assert!(
            (s.energy / out.energy0 - 1.0).abs() < 1e-3,
            "t={}: {} vs {}",
            s.t,
            s.energy,
            out.energy0
        );
        assert!(
            (s.energy / e1 - 1.0).abs() < 1e-4,
            "t={}: drift from the first snapshot",
            s.t
        );
    }
}

#[test]
fn jitter_is_seeded_and_cspm_survives_moderate_disorder() {
    let a = solve(&scene(
        "pulse",
        &[
            ("dx", json!(0.08)),
            ("jitter", json!(0.1)),
            ("seed", json!(7)),
        ],
    ));
    let b = solve(&scene(
        "pulse",
        &[
            ("dx", json!(0.08)),
            ("jitter", json!(0.1)),
            ("seed", json!(7)),
        ],
    ));
    let c = solve(&scene(
        "pulse",
        &[
            ("dx", json!(0.08)),
            ("jitter", json!(0.1)),
            ("seed", json!(8)),
        ],
    ));
    assert_eq!(a.snapshots, b.snapshots);
    assert_ne!(a.snapshots[0].l_error, c.snapshots[0].l_error);
    let regular = solve(&scene("pulse", &[("dx", json!(0.08))]));
    assert!(a.snapshots[0].l_error < 1.1 * regular.snapshots[0].l_error);
}

#[test]
fn strong_disorder_grows_and_is_reported_not_crashed() {
    let s = scene("pulse", &[("jitter", json!(0.4))]);
    let out = run(&s, &Control::default());
    match out.status {
        Status::Diverged {
            growth_per_step, ..
        } => assert!(growth_per_step > 1.0),
        other => panic!("{other:?}"),
    }
}

#[test]
fn fixed_particles_are_linear_in_amplitude() {
    // 10 Pa times 1e-7 .. 1e3: relative errors identical to rounding.
    let base = solve(&scene("pulse", &[("dx", json!(0.1))]));
    for scale in [1e-7, 1e-3, 1e3] {
        let out = solve(&scene(
            "pulse",
            &[("dx", json!(0.1)), ("scale", json!(scale))],
        ));
        let (a, b) = (&out.snapshots[0], &base.snapshots[0]);
        assert!((a.l_error / b.l_error - 1.0).abs() < 1e-9, "scale {scale}");
        assert!(
            (a.m_error / (scale * b.m_error) - 1.0).abs() < 1e-9,
            "scale {scale}"
        );
    }
}

fn arb_scene() -> impl Strategy<Value = serde_json::Value> {
    let kind = prop_oneof![
        Just("incident"),
        Just("soft"),
        Just("rigid"),
        Just("absorbing")
    ];
    (
        (0.05f64..0.5, 0.01f64..4.0, 0.6f64..3.0, 1e-3f64..0.02),
        (prop_oneof![Just("cspm"), Just("sph")], prop_oneof![Just("leapfrog"), Just("liu-leapfrog")], prop_oneof![Just("fixed"), Just("lagrangian")]),
        (kind.clone(), kind, 0.0f64..0.35, 1e-6f64..1e3),
    )
        .prop_map(|((dx, cfl, h, t_end), (method, integ, kin), (left, right, jitter, scale))| {
            json!({"domain": {"x_min": -10.0, "x_max": 10.0},
                   "numerics": {"dx": dx, "cfl": cfl, "h_ratio": h, "t_end": t_end, "method": method,
                                "integrator": integ, "kinematics": kin, "jitter": jitter},
                   "wave": {"scale": scale},
                   "boundary": {"left": {"kind": left}, "right": {"kind": right}},
                   "output": {"times": [t_end / 2.0]}})
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn any_valid_scene_finishes_or_diverges_without_nan(v in arb_scene()) {
        let scene = ValidScene::new(Scene::from_value(v).unwrap(), &Limits::default()).unwrap();
        let out = run(&scene, &Control::default());
        match out.status {
            Status::Ok => {
                prop_assert_eq!(out.snapshots.len(), scene.snapshot_steps().len());
                for s in &out.snapshots {
                    prop_assert!(s.l_error.is_finite() && s.m_error.is_finite() && s.energy.is_finite());
                }
            }
            Status::Diverged { step, .. } => prop_assert!(step >= 1 && step <= out.steps),
            Status::Cancelled { .. } => prop_assert!(false, "nothing cancelled it"),
        }
    }

    #[test]
    fn arbitrary_json_never_panics_validation(dx in proptest::num::f64::ANY, cfl in proptest::num::f64::ANY, t in proptest::num::f64::ANY, h in -10.0f64..10.0) {
        let v = json!({"numerics": {"dx": dx, "cfl": cfl, "t_end": t, "h_ratio": h}});
        if let Ok(s) = Scene::from_value(v) {
            if let Ok(valid) = ValidScene::new(s, &Limits::default()) {
                let n = valid.scene().numerics;
                prop_assert!(n.dx > 0.0 && n.cfl > 0.0 && n.t_end > 0.0 && n.h_ratio > 0.0);
                prop_assert!(valid.particles() <= Limits::default().max_particles);
            }
        }
    }
}

#[test]
fn adjoint_pairing_equals_cspm_on_a_lattice() {
    let a = solve(&scene("soft", &[("dx", json!(0.1))]));
    let b = solve(&scene(
        "soft",
        &[("dx", json!(0.1)), ("method", json!("cspm-adjoint"))],
    ));
    for (x, y) in a.snapshots.iter().zip(&b.snapshots) {
        assert!(
            (x.m_error - y.m_error).abs() <= 1e-9 * x.m_error.max(1e-3),
            "{} vs {}",
            x.m_error,
            y.m_error
        );
    }
}
