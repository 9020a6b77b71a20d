//! Scenes beyond the paper's one pulse (issue 18, ../shared/DESIGN.md "More scenes
//! in 1D"): wave shapes and directions run against their exact solutions, and
//! every shortcut against its switched-off path on them. (That the scenes that
//! were there before keep their identity is cspm-study's test: the identity
//! hash is the study's.)

use crate::common::{scene, solve};
use cspm_solver::report::RunReport;
use cspm_solver::scene::{Limits, Scene, ValidScene};
use serde_json::{json, Value};

/// l_error at the last snapshot of a built-in case with fields changed.
fn l_error(name: &str, sets: &[(&str, Value)]) -> f64 {
    solve(&scene(name, sets)).snapshots.last().unwrap().l_error
}

/// Observed order of l_error between dx and dx / 2.
fn order(name: &str, sets: &[(&str, Value)], dx: f64) -> (f64, f64) {
    let with = |dx: f64| {
        let mut s = sets.to_vec();
        s.push(("dx", json!(dx)));
        l_error(name, &s)
    };
    let (coarse, fine) = (with(dx), with(dx / 2.0));
    ((coarse / fine).log2(), fine)
}

#[test]
fn the_packet_converges_at_second_order_and_reports_points_per_wavelength() {
    // 40 and 80 points per wavelength over 3.4 m of travel (at 20 points per
    // wavelength CSPM's phase error is already 3.7 % of the field per millisecond).
    let sets = [("t_end", json!(0.01))];
    let (p, fine) = order("packet", &sets, 0.05);
    assert!((1.8..2.2).contains(&p), "order {p} (l_error {fine})");
    let s = scene("packet", &[("dx", json!(0.1)), ("t_end", json!(0.01))]);
    let r = RunReport::new(&s, &solve(&s), 0.0);
    assert!((r.points_per_wavelength.unwrap() - 20.0).abs() < 1e-9);
    let j = serde_json::to_value(&r).unwrap();
    assert_eq!(j["points_per_wavelength"], json!(20.0));
    let s = scene("pulse", &[("dx", json!(0.5)), ("t_end", json!(0.01))]);
    let j = serde_json::to_value(RunReport::new(&s, &solve(&s), 0.0)).unwrap();
    assert!(j.get("points_per_wavelength").is_none());
}

/// The shapes and directions, short runs onto walls: each converges to its exact
/// solution (images included) at about second order.
#[test]
fn every_shape_converges_to_its_exact_solution() {
    let cases: [(&str, Value); 4] = [
        (
            "rigid",
            json!({"kind": "gaussian", "amplitude": 2.0, "half_width": 1.5, "x0": 145.0, "direction": "standing"}),
        ),
        (
            "soft",
            json!({"kind": "ricker", "amplitude": 1.0, "peak_wavenumber": 1.0, "x0": 145.0}),
        ),
        (
            "soft",
            json!({"kind": "packet", "wavelength": 3.0, "cycles": 2.0, "x0": 140.0, "direction": "standing"}),
        ),
        (
            "rigid",
            json!({"kind": "gaussian-modulated", "omega": 680.0, "x0": 135.0, "direction": "standing"}),
        ),
    ];
    for (name, wave) in cases {
        // Short runs (6.8 m of travel, each onto its wall) at 0.05 and 0.025 m.
        let sets = [
            ("wave", wave.clone()),
            ("t_end", json!(0.02)),
            ("domain.x_min", json!(100.0)),
        ];
        let (p, fine) = order(name, &sets, 0.05);
        assert!(
            (1.8..2.3).contains(&p),
            "{name} {wave}: order {p} (l_error {fine})"
        );
        assert!(fine < 0.02, "{name} {wave}: l_error {fine}");
    }
}

/// `wave.kind = none` is the fluid at rest: nothing moves (eq. 40 is 0 when both
/// fields are).
#[test]
fn no_wave_is_the_fluid_at_rest() {
    let s = scene(
        "pulse",
        &[
            ("wave", json!({"kind": "none"})),
            ("dx", json!(0.5)),
            ("t_end", json!(0.01)),
        ],
    );
    let out = solve(&s);
    let last = out.snapshots.last().unwrap();
    assert_eq!((last.l_error, last.m_error, last.energy), (0.0, 0.0, 0.0));
}

/// Shortcut on against off on a scene, at `tol` relative in both errors.
fn same(name: &str, sets: &[(&str, Value)], off: Value, tol: f64) {
    let mut with_off = sets.to_vec();
    with_off.push(("numerics.skip", off.clone()));
    let a = solve(&scene(name, sets));
    let b = solve(&scene(name, &with_off));
    assert_eq!(a.snapshots.len(), b.snapshots.len());
    for (x, y) in a.snapshots.iter().zip(&b.snapshots) {
        for (u, w) in [(x.l_error, y.l_error), (x.m_error, y.m_error)] {
            assert!(
                (u - w).abs() <= tol * w.abs().max(1e-300),
                "{name} {sets:?} {off}: {u} vs {w}"
            );
        }
    }
}

/// Every shortcut against its switched-off path on the new shapes: the constant
/// stencil, the active region (a long quiet domain ahead of the pulse), the
/// Lagrangian lattice rows and weight reuse (at their stated tolerances).
#[test]
fn shortcuts_hold_on_the_new_shapes() {
    let scenes: [(&str, Vec<(&str, Value)>); 3] = [
        ("packet", vec![("dx", json!(0.1)), ("t_end", json!(0.05))]),
        (
            "rigid",
            vec![
                ("dx", json!(0.1)),
                ("t_end", json!(0.08)),
                ("domain.x_min", json!(0.0)),
                (
                    "wave",
                    json!({"kind": "gaussian", "half_width": 1.5, "x0": 130.0, "direction": "standing"}),
                ),
            ],
        ),
        (
            "soft",
            vec![
                ("dx", json!(0.1)),
                ("t_end", json!(0.08)),
                ("domain.x_min", json!(0.0)),
                (
                    "wave",
                    json!({"kind": "ricker", "peak_wavenumber": 2.0, "x0": 130.0}),
                ),
            ],
        ),
    ];
    for (name, sets) in &scenes {
        same(name, sets, json!({"uniform_stencil": false}), 1e-9);
        same(name, sets, json!({"active_region": false}), 1e-9);
        same(name, sets, json!(false), 1e-9);
        let mut lag = sets.clone();
        lag.push(("kinematics", json!("lagrangian")));
        same(name, &lag, json!({"uniform_stencil": false}), 1e-9);
        same(name, &lag, json!({"active_region": false}), 1e-9);
        same(name, &lag, json!({"weight_reuse": false}), 1e-3);
    }
}

/// Errors of the `interface` case at each snapshot: (t, l_error over the domain,
/// RMS and largest |p - p_exact| within two wavelengths (4 m) of the interface).
fn interface_errors(sets: &[(&str, Value)]) -> Vec<(f64, f64, f64, f64)> {
    let mut sets = sets.to_vec();
    sets.push(("fields", json!(true)));
    let out = solve(&scene("interface", &sets));
    out.snapshots
        .iter()
        .map(|s| {
            let (x, p, e) = (
                s.x.as_ref().unwrap(),
                s.p.as_ref().unwrap(),
                s.p_exact.as_ref().unwrap(),
            );
            let near: Vec<f64> = (0..x.len())
                .filter(|&i| (x[i] - 50.0).abs() <= 4.0)
                .map(|i| p[i] - e[i])
                .collect();
            let rms = (near.iter().map(|d| d * d).sum::<f64>() / near.len() as f64).sqrt();
            let max = near.iter().fold(0.0f64, |m, d| m.max(d.abs()));
            (s.t, s.l_error, rms, max)
        })
        .collect()
}

/// The `interface` case converges through its interface (on a particle: x = 50 m
/// is on the lattice at these spacings). Measured (README.md, "More scenes"):
/// l_error 0.7495 -> 0.2187 -> 0.0561 at dx 0.05, 0.025, 0.0125, and the largest
/// error within two wavelengths of the interface once the packet has passed 0.0223
/// -> 0.00686 -> 0.00172 Pa; here the two coarser, at honest bounds.
#[test]
fn the_interface_case_converges_through_its_interface() {
    let coarse = interface_errors(&[("dx", json!(0.05))]);
    let fine = interface_errors(&[("dx", json!(0.025))]);
    let order = |a: f64, b: f64| (a / b).log2();
    let (l, near) = (order(coarse[1].1, fine[1].1), order(coarse[1].3, fine[1].3));
    assert!(l > 1.6, "l_error order {l}: {coarse:?} {fine:?}");
    assert!(
        near > 1.5,
        "order near the interface {near}: {coarse:?} {fine:?}"
    );
    assert!(fine[1].3 < 0.01, "{fine:?}");
}

/// Every shortcut against its switched-off path through an interface (and a
/// layered scene with a rigid wall and two interfaces), and the predictor
/// integrator on the same scenes.
#[test]
fn shortcuts_hold_in_layered_media() {
    let two = vec![("dx", json!(0.1))];
    let three = vec![
        ("dx", json!(0.1)),
        ("t_end", json!(0.2)),
        ("boundary.right.kind", json!("rigid")),
        (
            "medium.layers",
            json!([{"x_start": 45.0, "c0": 680.0, "rho0": 2.0}, {"x_start": 70.0, "c0": 200.0, "rho0": 0.5}]),
        ),
    ];
    for sets in [two, three] {
        same("interface", &sets, json!({"uniform_stencil": false}), 1e-9);
        same("interface", &sets, json!({"active_region": false}), 1e-9);
        same("interface", &sets, json!(false), 1e-9);
        let mut lag = sets.clone();
        lag.push(("kinematics", json!("lagrangian")));
        same("interface", &lag, json!({"uniform_stencil": false}), 1e-9);
        same("interface", &lag, json!({"weight_reuse": false}), 1e-3);
        let mut liu = sets.clone();
        liu.push(("integrator", json!("liu-leapfrog")));
        liu.push(("cfl", json!(0.05)));
        same("interface", &liu, json!(false), 1e-9);
    }
}

/// The `source` case: a harmonic source launches its wave into the fluid at rest,
/// converging to it (the exact solution is the launched wave, started smoothly).
#[test]
fn a_source_launches_its_wave() {
    let sets = [("t_end", json!(0.03)), ("times", json!([0.015, 0.03]))];
    let (p, fine) = order("source", &sets, 0.05);
    assert!((1.8..2.3).contains(&p), "order {p} (l_error {fine})");
    let s = scene("source", &[("dx", json!(0.1)), ("t_end", json!(0.01))]);
    let r = RunReport::new(&s, &solve(&s), 0.0);
    assert!((r.points_per_wavelength.unwrap() - 20.0).abs() < 1e-9);
}

/// Each signal, onto each kind of far end (10 m away: reflections come back to the
/// source, which reflects them as a soft wall), in a uniform and a layered medium:
/// about second order against the exact launched wave with its images (rays).
#[test]
fn every_signal_converges_onto_every_far_end() {
    let signals = [
        json!({"kind": "harmonic"}),
        json!({"kind": "ricker", "frequency": 85.0}),
        json!({"kind": "gaussian", "amplitude": 2.0}),
    ];
    let layers = [
        json!([]),
        json!([{"x_start": 4.0, "c0": 680.0, "rho0": 2.0}]),
    ];
    for signal in &signals {
        for right in ["incident", "rigid", "soft"] {
            for layer in &layers {
                let sets = [
                    ("boundary.left.signal", signal.clone()),
                    ("boundary.right.kind", json!(right)),
                    ("domain.x_max", json!(10.0)),
                    ("medium.layers", layer.clone()),
                    ("t_end", json!(0.05)),
                    ("times", json!([0.025, 0.05])),
                ];
                let (p, fine) = order("source", &sets, 0.05);
                assert!(
                    (1.7..2.4).contains(&p),
                    "{signal} {right} {layer}: order {p} (l_error {fine})"
                );
            }
        }
    }
}

/// Every shortcut against its switched-off path on source scenes: the active
/// region above all (the fluid starts at rest, and the source is loud from the
/// first step whatever the threshold says).
#[test]
fn shortcuts_hold_with_a_source() {
    let scenes = [
        vec![("dx", json!(0.1)), ("t_end", json!(0.1))],
        vec![
            ("dx", json!(0.1)),
            ("t_end", json!(0.1)),
            ("domain.x_max", json!(20.0)),
            ("boundary.right.kind", json!("rigid")),
            (
                "boundary.left.signal",
                json!({"kind": "ricker", "frequency": 85.0}),
            ),
            (
                "medium.layers",
                json!([{"x_start": 8.0, "c0": 680.0, "rho0": 2.0}]),
            ),
        ],
    ];
    for sets in scenes {
        same("source", &sets, json!({"active_region": false}), 1e-9);
        same("source", &sets, json!({"uniform_stencil": false}), 1e-9);
        same("source", &sets, json!(false), 1e-9);
        let mut lag = sets.clone();
        lag.push(("kinematics", json!("lagrangian")));
        same("source", &lag, json!({"active_region": false}), 1e-9);
        same("source", &lag, json!({"weight_reuse": false}), 1e-3);
    }
}

/// Receivers: a point's pressure history every few steps with the exact one, as
/// the probes interpolate it; converging as the run does, changing nothing else,
/// and absent from reports of scenes without them.
#[test]
fn receivers_record_the_signal_and_the_exact_one() {
    let record = |dx: f64| {
        let s = scene(
            "source",
            &[
                ("dx", json!(dx)),
                ("t_end", json!(0.03)),
                (
                    "receivers",
                    json!([{"x": 5.013, "every": 7}, {"x": 0.0, "every": 50}]),
                ),
            ],
        );
        let out = solve(&s);
        (RunReport::new(&s, &out, 0.0), out)
    };
    let (coarse, _) = record(0.05);
    let (fine, out) = record(0.025);
    let r = &fine.receivers[0];
    assert_eq!((r.x, r.every), (5.013, 7));
    assert_eq!(r.t.len() as u64, fine.steps / 7 + 1);
    assert_eq!((r.t[0], r.t[1]), (0.0, 7.0 * fine.dt));
    let err = |rep: &RunReport| {
        let r = &rep.receivers[0];
        r.p.iter()
            .zip(&r.p_exact)
            .map(|(p, e)| (p.unwrap() - e.unwrap()).abs())
            .fold(0.0, f64::max)
    };
    let order = (err(&coarse) / err(&fine)).log2();
    assert!(
        order > 1.7,
        "receiver order {order}: {} -> {}",
        err(&coarse),
        err(&fine)
    );
    // At the source the receiver reads the signal itself, whatever the integrator.
    let at_source = &fine.receivers[1];
    for (p, e) in at_source.p.iter().zip(&at_source.p_exact) {
        assert!((p.unwrap() - e.unwrap()).abs() < 1e-12);
    }
    let s = scene(
        "source",
        &[
            ("dx", json!(0.1)),
            ("t_end", json!(0.01)),
            ("integrator", json!("liu-leapfrog")),
            ("receivers", json!([{"x": 0.0, "every": 3}])),
        ],
    );
    let liu = RunReport::new(&s, &solve(&s), 0.0);
    for (p, e) in liu.receivers[0].p.iter().zip(&liu.receivers[0].p_exact) {
        assert!((p.unwrap() - e.unwrap()).abs() < 1e-12);
    }
    // Receivers only read the run.
    let plain = solve(&scene(
        "source",
        &[("dx", json!(0.025)), ("t_end", json!(0.03))],
    ));
    assert_eq!(plain.snapshots, out.snapshots);
    let j = serde_json::to_value(RunReport::new(
        &scene("source", &[("dx", json!(0.025)), ("t_end", json!(0.03))]),
        &plain,
        0.0,
    ))
    .unwrap();
    assert!(j.get("receivers").is_none());
    assert!(serde_json::to_value(&fine).unwrap()["receivers"][0]["p_exact"].is_array());
}

/// Dispersion: a packet run's measured phase speed against the von Neumann
/// prediction of the staggered leap-frog on the lattice, from 5 to 40 points per
/// wavelength (short runs, a third of a wavelength of travel: the phase lag stays
/// under pi, where it can be read unambiguously).
#[test]
fn packet_runs_measure_the_predicted_phase_speed() {
    for method in ["cspm", "sph"] {
        for dx in [0.4, 0.2, 0.1, 0.05] {
            let s = scene(
                "packet",
                &[
                    ("dx", json!(dx)),
                    ("t_end", json!(0.002)),
                    ("method", json!(method)),
                ],
            );
            let r = RunReport::new(&s, &solve(&s), 0.0);
            let d = r.dispersion.unwrap();
            let predicted = d.c_ratio_predicted.unwrap();
            println!("{method} {dx}: {d:?}");
            assert!(
                (d.c_ratio - predicted).abs() <= 0.02 * (1.0 - predicted).abs() + 1e-6,
                "{method} dx {dx}: measured {} predicted {predicted}",
                d.c_ratio
            );
            assert!((d.amplitude - 1.0).abs() < 1e-3, "{method} dx {dx}: {d:?}");
        }
    }
}

/// The built-in packet at 20 points per wavelength travels 85 m: CSPM's 3.4 % lag
/// slips more than half a turn of phase, which the principal value would read as
/// a lead (c 1.005). The branch nearest the prediction reads it right, and says it
/// added a turn.
#[test]
fn a_packet_that_slips_whole_turns_is_measured_on_the_right_branch() {
    let s = scene("packet", &[("dx", json!(0.1))]);
    let r = RunReport::new(&s, &solve(&s), 0.0);
    let d = r.dispersion.unwrap();
    let predicted = d.c_ratio_predicted.unwrap();
    assert_eq!(d.phase_turns, 1, "{d:?}");
    assert!((d.c_ratio - predicted).abs() < 1e-6, "{d:?}");
    assert!(d.c_ratio < 0.97, "a lag, not a lead: {d:?}");
}

/// A pulse running into a source end while it sends: the source reflects the pulse
/// as a soft wall (its pressure is prescribed) and the exact solution is the sum
/// of the two, each with its own images.
#[test]
fn a_pulse_meets_a_source() {
    let sets = [
        (
            "wave",
            json!({"kind": "gaussian", "half_width": 0.5, "x0": 5.0, "direction": "left"}),
        ),
        ("domain.x_max", json!(10.0)),
        ("boundary.right.kind", json!("rigid")),
        (
            "boundary.left.signal",
            json!({"kind": "gaussian", "amplitude": 2.0}),
        ),
        ("t_end", json!(0.04)),
        ("times", json!([0.02, 0.04])),
    ];
    let (p, fine) = order("source", &sets, 0.05);
    assert!((1.7..2.4).contains(&p), "order {p} (l_error {fine})");
    assert!(fine < 0.05, "l_error {fine}");
}

/// Random scenes over the new fields (shapes, directions, layers, sources,
/// receivers), within and beyond their valid ranges: validation answers with a
/// named field or a scene that runs to `ok` (finite errors) or `diverged`, never
/// a panic.
mod random {
    use super::*;
    use cspm_solver::run::{run, Control, Status};
    use proptest::prelude::*;

    fn arb_scene() -> impl Strategy<Value = Value> {
        let kind = prop_oneof![
            Just("gaussian-modulated"),
            Just("gaussian"),
            Just("packet"),
            Just("ricker"),
            Just("none")
        ];
        let direction = prop_oneof![Just("right"), Just("left"), Just("standing")];
        let end = prop_oneof![
            Just("incident"),
            Just("soft"),
            Just("rigid"),
            Just("absorbing"),
            Just("source")
        ];
        let signal = prop_oneof![Just("harmonic"), Just("ricker"), Just("gaussian")];
        (
            (kind, direction, -5.0f64..25.0, -1.0f64..8.0),
            (end.clone(), end, signal, 10.0f64..400.0),
            (0u8..3, 0.5f64..19.5, 50.0f64..2000.0, 0.1f64..5.0),
            (0.1f64..0.5, 0.05f64..1.5, 0u64..40),
        )
            .prop_map(
                |((kind, dir, x0, width), (left, right, sig, freq), (nl, xs, c, rho), (dx, cfl, every))| {
                    let mut wave = json!({"kind": kind, "direction": dir, "x0": x0});
                    match kind {
                        "gaussian" => wave["half_width"] = json!(width),
                        "packet" => wave["wavelength"] = json!(width),
                        "ricker" => wave["peak_wavenumber"] = json!(width),
                        "gaussian-modulated" => wave["omega"] = json!(340.0 * width.abs().max(0.5)),
                        _ => {}
                    }
                    let layers: Vec<Value> = (0..nl)
                        .map(|i| json!({"x_start": xs + i as f64 * 0.3, "c0": c / (i as f64 + 1.0), "rho0": rho}))
                        .collect();
                    let mut boundary = json!({"left": {"kind": left}, "right": {"kind": right}});
                    if left == "source" {
                        boundary["left"]["signal"] = json!({"kind": sig});
                        if sig != "gaussian" {
                            boundary["left"]["signal"]["frequency"] = json!(freq);
                        }
                    }
                    json!({
                        "domain": {"x_min": 0.0, "x_max": 20.0},
                        "medium": {"layers": layers},
                        "wave": wave,
                        "boundary": boundary,
                        "numerics": {"dx": dx, "cfl": cfl, "t_end": 0.02},
                        "output": {"times": [0.01], "receivers": [{"x": 3.3, "every": every}]},
                    })
                },
            )
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

        #[test]
        fn new_fields_validate_or_run_without_panic(v in arb_scene()) {
            match ValidScene::new(Scene::from_value(v).unwrap(), &Limits::default()) {
                Err(e) => prop_assert!(!e.field.is_empty() && !e.message.is_empty()),
                Ok(scene) => {
                    let out = run(&scene, &Control::default());
                    match out.status {
                        Status::Ok => {
                            for s in &out.snapshots {
                                prop_assert!(s.m_error.is_finite() && s.energy.is_finite());
                            }
                            let r = RunReport::new(&scene, &out, 0.0);
                            prop_assert!(serde_json::to_string(&r).is_ok());
                        }
                        Status::Diverged { step, .. } => prop_assert!(step >= 1),
                        Status::Cancelled { .. } => prop_assert!(false, "nothing cancelled it"),
                    }
                }
            }
        }
    }
}
