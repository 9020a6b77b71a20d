//! Section 4 of the paper against the exact solution: Table 1, the convergence
//! study, both methods, both kinematics, both integrators.

use crate::common::{near, scene, solve};
use cspm_solver::metrics::convergence_rate;
use serde_json::json;

#[test]
fn table1_pulse_matches_the_paper() {
    let out = solve(&scene("pulse", &[]));
    assert_eq!(out.particles, 5001);
    assert_eq!(out.steps, 21250);
    let last = out.snapshots.last().unwrap();
    assert!((last.t - 0.25).abs() < 1e-12);
    near("l_error", last.l_error, 0.0208, 0.05);
    near("m_error", last.m_error, 0.193, 0.05);
}

/// The paper's Figure 4 study: dx 0.02..0.10 at h/dx = 1.45, CFL 0.1.
fn convergence(method: &str) -> Vec<(f64, f64, f64)> {
    [0.02, 0.04, 0.06, 0.08, 0.10]
        .iter()
        .map(|&dx| {
            let out = solve(&scene(
                "pulse",
                &[("dx", json!(dx)), ("method", json!(method))],
            ));
            let s = out.snapshots.last().unwrap();
            (out.particles as f64, s.l_error, s.m_error)
        })
        .collect()
}

#[test]
fn cspm_converges_at_second_order() {
    let pts = convergence("cspm");
    let l: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1)).collect();
    let m: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.2)).collect();
    for (what, rate) in [
        ("l", convergence_rate(&l).unwrap()),
        ("m", convergence_rate(&m).unwrap()),
    ] {
        for r in [rate.endpoints, rate.fit] {
            assert!((1.95..=2.05).contains(&r), "{what}: rate {r}");
        }
    }
    // The paper's M_error end points; its L_error of 1.5e-3 at dx = 0.02 contradicts
    // its own rate and 0.126 at dx = 0.10 (README.md): we get about 5.2e-3.
    near("m_error dx=0.02", pts[0].2, 0.047, 0.05);
    near("m_error dx=0.10", pts[4].2, 1.17, 0.05);
    near("l_error dx=0.02", pts[0].1, 5.2e-3, 0.05);
    near("l_error dx=0.10", pts[4].1, 0.126, 0.05);
}

#[test]
fn sph_runs_and_is_less_accurate_than_cspm_at_fine_spacing() {
    let pts = convergence("sph");
    let cspm = solve(&scene("pulse", &[("dx", json!(0.02))]));
    // SPH at fixed h/dx keeps a zeroth-order error in its derivative (the lattice
    // sum of x grad W is 1 only to ~1e-4 at h/dx = 1.45), so it stops converging.
    assert!(pts[0].1 > 1.5 * cspm.snapshots[0].l_error, "{pts:?}");
    for p in &pts {
        assert!(p.1.is_finite() && p.1 < 0.2, "{pts:?}");
    }
}

#[test]
fn lagrangian_kinematics_drift_is_a_small_model_error() {
    let out = solve(&scene("pulse", &[("kinematics", json!("lagrangian"))]));
    let s = out.snapshots.last().unwrap();
    // An independent check: 0.0193 / 0.176 Pa. The positive mean pressure moves the
    // particles ~1.5 mm, measured against the linear exact solution.
    near("l_error", s.l_error, 0.0193, 0.03);
    near("m_error", s.m_error, 0.176, 0.03);
    assert!(out.rows_rebuilt > 0);
}

#[test]
fn liu_leapfrog_matches_at_small_cfl() {
    let out = solve(&scene("pulse", &[("integrator", json!("liu-leapfrog"))]));
    near("l_error", out.snapshots[0].l_error, 0.0208, 0.05);
}

#[test]
fn incident_left_end_reproduces_free_propagation() {
    // Shorter domain: the part of the pulse left of -10 m enters through the left
    // end; the errors at the end match those of the long domain.
    let short = solve(&scene("pulse", &[("domain.x_min", json!(-10.0))]));
    let long = solve(&scene("pulse", &[]));
    near(
        "m_error",
        short.snapshots[0].m_error,
        long.snapshots[0].m_error,
        1e-3,
    );
    near(
        "l_error",
        short.snapshots[0].l_error,
        long.snapshots[0].l_error,
        0.02,
    );
}

#[test]
fn snapshots_come_at_the_requested_times() {
    let out = solve(&scene(
        "pulse",
        &[("t_end", json!(0.05)), ("times", json!([0.0, 0.01, 0.03]))],
    ));
    let ts: Vec<f64> = out.snapshots.iter().map(|s| s.t).collect();
    assert_eq!(ts.len(), 4);
    for (t, want) in ts.iter().zip([0.0, 0.01, 0.03, 0.05]) {
        assert!((t - want).abs() < 1e-12, "{ts:?}");
    }
    assert_eq!(out.snapshots[0].l_error, 0.0);
}
