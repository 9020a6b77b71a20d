//! Every shortcut the solver takes changes results by less than its stated
//! tolerance: each is switched off in turn and the two runs compared.

use crate::common::{scene, solve};
use serde_json::{json, Value};

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// Compares a run with the shortcuts in force against one with `off`: l_error to
/// `tol` relative, m_error to `tol_m` relative.
fn compare_lm(name: &str, sets: &[(&str, Value)], off: Value, tol: f64, tol_m: f64) {
    let mut with_off: Vec<(&str, Value)> = sets.to_vec();
    with_off.push(("numerics.skip", off.clone()));
    let a = solve(&scene(name, sets));
    let b = solve(&scene(name, &with_off));
    assert_eq!(a.snapshots.len(), b.snapshots.len());
    for (x, y) in a.snapshots.iter().zip(&b.snapshots) {
        if y.l_error == 0.0 {
            assert_eq!(x.l_error, 0.0);
            continue;
        }
        assert!(
            rel(x.l_error, y.l_error) <= tol,
            "{name} {off}: l_error {} vs {}",
            x.l_error,
            y.l_error
        );
        assert!(
            rel(x.m_error, y.m_error) <= tol_m,
            "{name} {off}: m_error {} vs {}",
            x.m_error,
            y.m_error
        );
    }
}

fn compare(name: &str, sets: &[(&str, Value)], off: Value, tol: f64) {
    compare_lm(name, sets, off, tol, tol);
}

#[test]
fn constant_stencil_matches_per_row_weights() {
    for name in ["pulse", "soft", "rigid", "absorbing"] {
        compare(
            name,
            &[("dx", json!(0.08))],
            json!({"uniform_stencil": false}),
            1e-9,
        );
    }
    compare(
        "pulse",
        &[("dx", json!(0.08)), ("method", json!("sph"))],
        json!({"uniform_stencil": false}),
        1e-9,
    );
    // Where the rows differ by more than 1e-12 from the positions' rounding
    // (h/dx 1.0; a long domain), which the constant stencil now covers too.
    for sets in [
        vec![("dx", json!(0.04)), ("numerics.h_ratio", json!(1.0))],
        vec![("dx", json!(0.08)), ("domain.x_max", json!(600.0))],
    ] {
        compare("pulse", &sets, json!({"uniform_stencil": false}), 1e-9);
    }
}

#[test]
fn lagrangian_lattice_rows_match_per_row_weights() {
    // With moving particles the rows still on the lattice take the constant
    // stencil; the rest keep their own weights. The two differ by rounding only;
    // m_error gets 1e-8 because after the absorbing wall has taken the pulse it is
    // a 6e-3 Pa residual, where rounding (1e-11 Pa measured) weighs more.
    for name in ["pulse", "soft", "rigid", "absorbing"] {
        for method in ["cspm", "sph"] {
            compare_lm(
                name,
                &[
                    ("dx", json!(0.08)),
                    ("kinematics", json!("lagrangian")),
                    ("method", json!(method)),
                ],
                json!({"uniform_stencil": false}),
                1e-9,
                1e-8,
            );
        }
    }
}

#[test]
fn active_region_matches_updating_every_particle() {
    // A long domain: most of it is quiet until the pulse gets there; with fixed
    // particles on the constant stencil, moving ones, and jittered ones (per-row
    // weights).
    let long = [("dx", json!(0.08)), ("domain.x_max", json!(600.0))];
    compare("pulse", &long, json!({"active_region": false}), 1e-9);
    for extra in [("kinematics", json!("lagrangian")), ("jitter", json!(0.1))] {
        let mut sets = long.to_vec();
        sets.push(extra);
        compare("pulse", &sets, json!({"active_region": false}), 1e-9);
    }
    // A wall, an incident end feeding the pulse in, and a left-going pulse.
    compare(
        "soft",
        &[("dx", json!(0.08))],
        json!({"active_region": false}),
        1e-9,
    );
    compare(
        "pulse",
        &[
            ("dx", json!(0.08)),
            ("wave.direction", json!("left")),
            ("wave.x0", json!(300.0)),
            ("domain.x_max", json!(400.0)),
        ],
        json!({"active_region": false}),
        1e-9,
    );
}

#[test]
fn lagrangian_weight_reuse_matches_rebuilding_every_step() {
    // The stated tolerances at the default reuse tolerance (offsets within 1e-5 dx):
    // 1e-3 relative in l_error, 1e-2 in m_error (measured 4e-5 and 6e-3 at dx 0.04).
    for dx in [0.04, 0.08] {
        compare_lm(
            "pulse",
            &[("dx", json!(dx)), ("kinematics", json!("lagrangian"))],
            json!({"weight_reuse": false}),
            1e-3,
            1e-2,
        );
    }
    // Walls (measured at most 9e-6 and 6e-4). Not `absorbing`: once the wall has
    // taken the pulse its l_error is a ratio of residuals; not `bounce`: a minute
    // of rebuilding every row every step (measured there: 7e-5 and 2e-3).
    for name in ["soft", "rigid"] {
        compare_lm(
            name,
            &[("dx", json!(0.08)), ("kinematics", json!("lagrangian"))],
            json!({"weight_reuse": false}),
            1e-3,
            1e-2,
        );
    }
}

#[test]
fn all_shortcuts_off_at_once() {
    compare("pulse", &[], json!(false), 1e-9);
}
