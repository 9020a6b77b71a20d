//! `sph-printed` (eq. 17 sign corrected, eq. 19 as printed) beside our linearised
//! `sph`: its numbers, its linear limit, the amplitude-dependent wave speed that
//! makes it less accurate, and the combinations it refuses.

use crate::common::{near, scene, solve};
use cspm_solver::run::Snapshot;
use cspm_solver::scene::{case, resolve, Limits, Method, Scene};
use serde_json::{json, Value};

/// The pulse case's last snapshot for `method`, with extra overrides.
fn last(method: &str, sets: &[(&str, Value)]) -> Snapshot {
    let mut all = vec![("method", json!(method))];
    all.extend_from_slice(sets);
    let out = solve(&scene("pulse", &all));
    out.snapshots.last().unwrap().clone()
}

#[test]
fn printed_sph_matches_an_independent_implementation_and_is_less_accurate_than_linear_sph() {
    // 0.02771 / 0.2683: an independent numpy implementation of the printed
    // equations (masses from the initial density, rho_i rho_j kept, p_i + p_j),
    // /work/scratch/sph/harness.py, FINDINGS.md of issue 15 item 8. The same
    // harness gives our linear `sph` to every printed digit: 0.02492 / 0.2318.
    let printed = last("sph-printed", &[]);
    near("sph-printed l_error", printed.l_error, 0.02771, 1e-3);
    near("sph-printed m_error", printed.m_error, 0.2683, 1e-3);
    let linear = last("sph", &[]);
    near("sph l_error", linear.l_error, 0.02492, 1e-3);
    assert!(
        printed.l_error > 1.05 * linear.l_error && printed.m_error > 1.05 * linear.m_error,
        "printed {printed:?} against linear {linear:?}"
    );
}

#[test]
fn printed_sph_tends_to_linear_sph_as_the_amplitude_goes_to_zero() {
    // What eq. 19 as printed adds is quadratic in the amplitude, so relative to
    // the field (l_error) it is linear: a hundredth of it at a hundredth of the
    // amplitude, and at a 0.1 Pa pulse the two agree to about 1e-3 (measured:
    // 1.1e-3 at dx 0.04, against 0.11 at the paper's 10 Pa).
    let excess = |scale: f64| {
        let sets = [("wave.scale", json!(scale))];
        let (printed, linear) = (last("sph-printed", &sets), last("sph", &sets));
        (printed.l_error - linear.l_error) / linear.l_error
    };
    let (full, small) = (excess(1.0), excess(0.01));
    assert!(full > 0.05, "at 10 Pa: {full}");
    assert!(small.abs() < 2e-3, "at 0.1 Pa: {small}");
    near(
        "excess at 10 Pa over that at 0.1 Pa",
        full / small,
        100.0,
        0.1,
    );
}

/// Position of the pressure maximum, m: the vertex of the parabola through the
/// largest sample and its neighbours.
fn peak(s: &Snapshot) -> (f64, f64) {
    let (x, p) = (s.x.as_ref().unwrap(), s.p.as_ref().unwrap());
    let i = (1..p.len() - 1)
        .max_by(|&a, &b| p[a].total_cmp(&p[b]))
        .unwrap();
    let (a, b, c) = (p[i - 1], p[i], p[i + 1]);
    let shift = 0.5 * (a - c) / (a - 2.0 * b + c);
    (x[i] + shift * (x[i + 1] - x[i]), b)
}

#[test]
fn printed_sph_carries_the_peak_slower_in_proportion_to_its_pressure() {
    // eq. 19 as printed makes the wave speed c0 (1 - 2 eps), eps = p/(rho0 c0^2):
    // the 10 Pa peak falls behind linear SPH's by 2 eps c0 t (14.7 mm at 0.25 s;
    // measured 13.8 mm here and 13.9 mm at dx 0.02 by the numpy harness).
    let sets = [("fields", json!(true))];
    let (printed, linear) = (last("sph-printed", &sets), last("sph", &sets));
    let ((x_printed, _), (x_linear, p_peak)) = (peak(&printed), peak(&linear));
    let s = Scene::default();
    let (c0, rho0, t) = (s.medium.c0, s.medium.rho0, linear.t);
    let eps = p_peak / (rho0 * c0 * c0);
    let predicted = 2.0 * eps * c0 * t;
    near("peak lag, m", x_linear - x_printed, predicted, 0.3);
}

#[test]
fn printed_sph_gives_the_same_numbers_with_every_shortcut_off() {
    // The constant stencil and the active region against per-row weights over
    // every row: rounding only.
    let sets = [("dx", json!(0.08)), ("t_end", json!(0.1))];
    let fast = last("sph-printed", &sets);
    let mut slow_sets = sets.to_vec();
    slow_sets.push(("numerics.skip", json!(false)));
    let slow = last("sph-printed", &slow_sets);
    near("l_error", slow.l_error, fast.l_error, 1e-9);
    near("m_error", slow.m_error, fast.m_error, 1e-9);
    near("energy", slow.energy, fast.energy, 1e-9);
}

#[test]
fn sph_linear_is_another_name_for_sph() {
    let mut v = case("pulse").unwrap().to_value();
    v["numerics"]["method"] = json!("sph-linear");
    let s = Scene::from_value(v).unwrap();
    assert_eq!(s.numerics.method, Method::Sph);
    // Stored scenes keep saying `sph`.
    assert_eq!(s.to_value()["numerics"]["method"], json!("sph"));
    v = case("pulse").unwrap().to_value();
    v["numerics"]["method"] = json!("sph-printed");
    let s = Scene::from_value(v).unwrap();
    assert_eq!(s.numerics.method, Method::SphPrinted);
    assert_eq!(s.to_value()["numerics"]["method"], json!("sph-printed"));
}

#[test]
fn printed_sph_refuses_moving_particles_and_liu_leapfrog_naming_the_field() {
    for (key, value, field) in [
        ("kinematics", "lagrangian", "numerics.kinematics"),
        ("integrator", "liu-leapfrog", "numerics.integrator"),
    ] {
        let sets = vec![
            ("numerics.method".to_string(), json!("sph-printed")),
            (key.to_string(), json!(value)),
        ];
        let err =
            resolve(case("pulse").unwrap().to_value(), &sets, &Limits::default()).unwrap_err();
        assert_eq!(err.field, field, "{err}");
        assert!(err.message.contains("sph-printed"), "{err}");
    }
}
