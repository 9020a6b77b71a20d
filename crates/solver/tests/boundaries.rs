//! Section 5 of the paper: soft, rigid and absorbing walls against their exact
//! solutions (image sums), for both variants where there are two.

use crate::common::{scene, solve};
use cspm_solver::metrics::convergence_rate;
use serde_json::json;

/// Free propagation at dx 0.04, CFL 0.1 reaches l_error 0.0208 and m_error
/// 0.193 Pa after 0.25 s; the dispersion error grows about linearly with distance.
fn free_line(t: f64) -> (f64, f64) {
    (0.0208 * t / 0.25, 0.193 * t / 0.25)
}

/// Largest |p| over the fluid, Pa.
fn max_abs(p: &[f64]) -> f64 {
    p.iter().fold(0.0f64, |m, p| m.max(p.abs()))
}

#[test]
fn image_walls_stay_on_the_free_propagation_error_line() {
    for name in ["soft", "rigid"] {
        let out = solve(&scene(name, &[]));
        for s in out.snapshots.iter().filter(|s| s.t > 0.0) {
            let (l, m) = free_line(s.t);
            assert!(
                s.l_error < 1.15 * l,
                "{name} t={}: l {} vs line {l}",
                s.t,
                s.l_error
            );
            assert!(
                s.m_error < 1.15 * m,
                "{name} t={}: m {} vs line {m}",
                s.t,
                s.m_error
            );
        }
    }
}

#[test]
fn literal_walls_add_error_at_the_wall() {
    // The measured reason the images are the default (README.md, "Boundaries").
    for name in ["soft", "rigid"] {
        let image = solve(&scene(name, &[]));
        let literal = solve(&scene(
            name,
            &[("boundary.right.variant", json!("literal"))],
        ));
        let (a, b) = (
            image.snapshots.last().unwrap(),
            literal.snapshots.last().unwrap(),
        );
        assert!(
            b.m_error > a.m_error + 0.2,
            "{name}: literal {} vs image {}",
            b.m_error,
            a.m_error
        );
        assert!(
            b.l_error > 1.3 * a.l_error,
            "{name}: literal {} vs image {}",
            b.l_error,
            a.l_error
        );
    }
}

#[test]
fn soft_wall_inverts_and_rigid_wall_keeps_the_sign() {
    for (name, sign) in [("soft", -1.0), ("rigid", 1.0)] {
        let out = solve(&scene(
            name,
            &[("fields", json!(true)), ("times", json!([0.8]))],
        ));
        let s = out.snapshots.last().unwrap();
        let (x, p) = (s.x.as_ref().unwrap(), s.p.as_ref().unwrap());
        // The reflected pulse is centred at 2*150 - 340*0.8 = 28 m.
        let i = x.iter().position(|&x| (x - 28.0).abs() < 1e-9).unwrap();
        assert!((p[i] - sign * 10.0).abs() < 0.7, "{name}: p(28) = {}", p[i]);
    }
}

#[test]
fn absorbing_wall_reflects_less_than_a_thousandth() {
    let out = solve(&scene(
        "absorbing",
        &[
            ("t_end", json!(0.7)),
            ("times", json!([0.4, 0.7])),
            ("fields", json!(true)),
        ],
    ));
    let s = out.snapshots.last().unwrap();
    // After the pulse has left (its tail is below 1e-12 Pa everywhere at 0.7 s),
    // whatever pressure is left is the wall's reflection.
    let residual = max_abs(s.p.as_ref().unwrap());
    assert!(
        residual < 1e-3 * 10.0,
        "reflected {residual} Pa against a 10 Pa pulse"
    );
    assert!(out.snapshots[0].l_error < 1.15 * free_line(0.4).0);
}

#[test]
fn rigid_wall_converges_at_second_order() {
    let pts: Vec<(f64, f64)> = [0.04, 0.06, 0.08]
        .iter()
        .map(|&dx| {
            let out = solve(&scene("rigid", &[("dx", json!(dx))]));
            (out.particles as f64, out.snapshots.last().unwrap().l_error)
        })
        .collect();
    let r = convergence_rate(&pts).unwrap();
    assert!(
        (1.9..=2.1).contains(&r.endpoints) && (1.9..=2.1).contains(&r.fit),
        "{r:?} {pts:?}"
    );
}

#[test]
fn a_wall_on_the_left_works_like_one_on_the_right() {
    // The mirror image of the soft case: a left-going pulse from x0 = 140 onto a
    // soft wall at x = -10, open (incident) at the right.
    let mirrored = scene(
        "pulse",
        &[
            ("domain.x_min", json!(-10.0)),
            ("domain.x_max", json!(150.0)),
            ("wave.direction", json!("left")),
            ("wave.x0", json!(140.0)),
            ("boundary.left.kind", json!("soft")),
            ("t_end", json!(0.8)),
            ("times", json!([0.4, 0.8])),
        ],
    );
    let soft = solve(&scene("soft", &[("times", json!([0.4, 0.8]))]));
    let left = solve(&mirrored);
    for (a, b) in soft.snapshots.iter().zip(&left.snapshots) {
        assert!(
            (a.m_error - b.m_error).abs() < 1e-6 * a.m_error.max(1.0),
            "{} vs {}",
            a.m_error,
            b.m_error
        );
        assert!(
            (a.l_error - b.l_error).abs() < 1e-6,
            "{} vs {}",
            a.l_error,
            b.l_error
        );
    }
}

#[test]
fn incident_mur_end_lets_the_reflection_leave() {
    // The reflection from the rigid wall passes out through the open left end: at
    // 1.1 s it is far beyond -10 m, and what stays is small.
    let out = solve(&scene(
        "rigid",
        &[
            ("t_end", json!(1.1)),
            ("times", json!([1.1])),
            ("fields", json!(true)),
        ],
    ));
    let s = out.snapshots.last().unwrap();
    let residual = max_abs(s.p.as_ref().unwrap());
    assert!(residual < 0.05, "left behind {residual} Pa");
    // With the exact-only variant the same reflection bounces off the open end.
    let exact = solve(&scene(
        "rigid",
        &[
            ("t_end", json!(1.1)),
            ("times", json!([1.1])),
            ("fields", json!(true)),
            ("boundary.left.variant", json!("exact")),
        ],
    ));
    let s2 = exact.snapshots.last().unwrap();
    assert!(
        s2.m_error >= s.m_error,
        "exact-only {} vs mur {}",
        s2.m_error,
        s.m_error
    );
}
