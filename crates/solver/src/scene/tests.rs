use super::*;
use serde_json::{json, Value};

fn check(value: Value) -> Result<ValidScene, SceneError> {
    ValidScene::new(Scene::from_value(value)?, &Limits::default())
}

#[test]
fn table1_defaults() {
    let s = check(case("pulse").unwrap().to_value()).unwrap();
    assert_eq!(s.particles(), 5001);
    assert_eq!(s.steps(), 21250);
    assert!((s.h() - 0.058).abs() < 1e-12);
    assert!((s.dt() - 0.1 * 0.04 / 340.0).abs() < 1e-15);
    assert_eq!(s.snapshot_steps(), &[21250]);
}

#[test]
fn wall_cases_snapshot_where_the_paper_does() {
    let s = check(case("soft").unwrap().to_value()).unwrap();
    assert_eq!(s.particles(), 4001);
    assert_eq!(s.scene().numerics.t_end, 0.8);
    assert_eq!(s.snapshot_steps().len(), 6);
    assert_eq!(s.snapshot_steps()[0], 0);
    assert!(case("nope").is_none());
}

#[test]
fn bad_fields_are_named() {
    let cases = [
        ("numerics.dx", json!({"numerics": {"dx": 0.0}})),
        ("numerics.dx", json!({"numerics": {"dx": -1.0}})),
        ("numerics.cfl", json!({"numerics": {"cfl": 0.0}})),
        ("numerics.h_ratio", json!({"numerics": {"h_ratio": 0.1}})),
        ("numerics.t_end", json!({"numerics": {"t_end": -0.1}})),
        (
            "domain.x_max",
            json!({"domain": {"x_min": 5.0, "x_max": 5.0}}),
        ),
        ("medium.c0", json!({"medium": {"c0": 0.0}})),
        ("numerics.dx", json!({"numerics": {"dx": 1e-6}})),
        (
            "output.fields",
            json!({"numerics": {"dx": 0.0002}, "output": {"fields": true}}),
        ),
        ("numerics.t_end", json!({"numerics": {"t_end": 1e6}})),
        ("output.times[1]", json!({"output": {"times": [0.1, 0.3]}})),
        ("numerics.method", json!({"numerics": {"method": "fem"}})),
        ("numerics.dx", json!({"numerics": {"dx": "small"}})),
        ("numerics.dxx", json!({"numerics": {"dxx": 0.1}})),
        (
            "boundary.right.variant",
            json!({"boundary": {"right": {"kind": "absorbing", "variant": "image"}}}),
        ),
        (
            "boundary.left.kind",
            json!({"boundary": {"left": {"kind": "sticky"}}}),
        ),
        ("wave.kind", json!({"wave": {"kind": "sine"}})),
        ("wave.direction", json!({"wave": {"direction": "up"}})),
        (
            "wave.half_width",
            json!({"wave": {"kind": "packet", "half_width": 1.0}}),
        ),
        (
            "wave.omega",
            json!({"wave": {"kind": "gaussian", "omega": 100.0}}),
        ),
        (
            "wave.scale",
            json!({"wave": {"kind": "ricker", "scale": 2.0}}),
        ),
        (
            "wave.amplitude",
            json!({"wave": {"kind": "gaussian-modulated", "amplitude": 2.0}}),
        ),
        (
            "wave.amplitude",
            json!({"wave": {"kind": "none", "amplitude": 2.0}}),
        ),
        (
            "wave.wavelength",
            json!({"wave": {"kind": "packet", "wavelength": -1.0}}),
        ),
        (
            "wave.cycles",
            json!({"wave": {"kind": "packet", "cycles": 1e12}}),
        ),
        (
            "wave.peak_wavenumber",
            json!({"wave": {"kind": "ricker", "peak_wavenumber": 0.0}}),
        ),
        (
            "wave.half_width",
            json!({"wave": {"kind": "gaussian", "half_width": "wide"}}),
        ),
        (
            "medium.layers[0].x_start",
            json!({"medium": {"layers": [{"x_start": 200.0, "c0": 1.0, "rho0": 1.0}]}}),
        ),
        (
            "medium.layers[1].x_start",
            json!({"medium": {"layers": [{"x_start": 20.0, "c0": 1.0, "rho0": 1.0},
                                             {"x_start": 10.0, "c0": 1.0, "rho0": 1.0}]}}),
        ),
        (
            "medium.layers[0].c0",
            json!({"medium": {"layers": [{"x_start": 20.0, "c0": -1.0, "rho0": 1.0}]}}),
        ),
        // A missing field is named by its table, the message names the field.
        (
            "medium.layers[0]",
            json!({"medium": {"layers": [{"x_start": 20.0, "c0": 1.0}]}}),
        ),
        (
            "medium.layers",
            json!({"medium": {"layers": [{"x_start": 20.0, "c0": 1.0, "rho0": 1.0}]},
                       "numerics": {"method": "sph-printed"}}),
        ),
        // The pulse (eq. 39 at k = 1 reaches 260 m) may not straddle an interface.
        (
            "wave.x0",
            json!({"medium": {"layers": [{"x_start": 20.0, "c0": 1.0, "rho0": 1.0}]}}),
        ),
        (
            "boundary.right.signal",
            json!({"boundary": {"right": {"kind": "rigid", "signal": {"kind": "ricker"}}}}),
        ),
        (
            "boundary.left.signal.delay",
            json!({"boundary": {"left": {"kind": "source",
                    "signal": {"kind": "ricker", "frequency": 100.0, "delay": 0.01}}}}),
        ),
        (
            "boundary.left.signal.ramp",
            json!({"boundary": {"left": {"kind": "source", "signal": {"kind": "gaussian", "ramp": 2.0}}}}),
        ),
        (
            "boundary.left.signal.frequency",
            json!({"boundary": {"left": {"kind": "source", "signal": {"frequency": -3.0}}}}),
        ),
        (
            "boundary.left.signal.kind",
            json!({"boundary": {"left": {"kind": "source", "signal": {"kind": "chirp"}}}}),
        ),
        (
            "boundary.left.variant",
            json!({"boundary": {"left": {"kind": "source", "variant": "literal"}}}),
        ),
        (
            "output.receivers[1].every",
            json!({"output": {"receivers": [{"x": 1.0, "every": 3}, {"x": 2.0, "every": 0}]}}),
        ),
        (
            "output.receivers[0].x",
            json!({"output": {"receivers": [{"x": 1000.0, "every": 3}]}}),
        ),
        (
            "output.receivers[0].every",
            json!({"output": {"receivers": [{"x": 1.0, "every": 1}]},
                       "numerics": {"t_end": 20.0}}),
        ),
        // Between two walls a pulse far wider than the domain needs too many
        // images: refused under the field that sets its width.
        (
            "wave.half_width",
            json!({"wave": {"kind": "gaussian", "half_width": 1e6},
                       "boundary": {"left": {"kind": "rigid"}, "right": {"kind": "soft"}}}),
        ),
    ];
    for (field, value) in cases {
        let err = check(value.clone()).unwrap_err();
        assert_eq!(err.field, field, "{value}: {err}");
        assert!(!err.message.is_empty());
    }
}

#[test]
fn set_path_expands_short_names_and_rejects_bad_paths() {
    let mut v = case("pulse").unwrap().to_value();
    set_path(&mut v, "dx", json!(0.05)).unwrap();
    set_path(&mut v, "boundary.right.kind", json!("soft")).unwrap();
    let s = Scene::from_value(v.clone()).unwrap();
    assert_eq!(s.numerics.dx, 0.05);
    assert_eq!(s.boundary.right.kind, BoundaryKind::Soft);
    assert!(set_path(&mut v, "numerics.dx.inner", json!(1)).is_err());
    assert!(set_path(&mut v, "numerics..dx", json!(1)).is_err());
}

#[test]
fn merge_overrides_nested_fields_only() {
    let mut base = case("soft").unwrap().to_value();
    merge(&mut base, &json!({"numerics": {"h_ratio": 1.3}}));
    let s = Scene::from_value(base).unwrap();
    assert_eq!(s.numerics.h_ratio, 1.3);
    assert_eq!(s.numerics.dx, 0.04);
    assert_eq!(s.boundary.right.kind, BoundaryKind::Soft);
}

#[test]
fn scene_round_trips_through_json() {
    for name in CASES {
        let s = case(name).unwrap();
        assert_eq!(Scene::from_value(s.to_value()).unwrap(), s);
    }
}
