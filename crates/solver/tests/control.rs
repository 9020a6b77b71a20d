//! The solver's contract with its callers: cancellation, progress, blow-up as a
//! value, and determinism.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use crate::common::scene;
use cspm_solver::run::{run, Control, Status};
use serde_json::json;

#[test]
fn a_raised_cancel_flag_stops_the_run_within_a_few_hundred_steps() {
    let s = scene("pulse", &[]);
    let cancel = AtomicBool::new(false);
    let seen = AtomicU64::new(0);
    let progress = |step: u64, _steps: u64| {
        seen.store(step, Ordering::Relaxed);
        if step >= 1000 {
            cancel.store(true, Ordering::Relaxed);
        }
    };
    let out = run(
        &s,
        &Control {
            cancel: Some(&cancel),
            progress: Some(&progress),
            ..Control::default()
        },
    );
    match out.status {
        Status::Cancelled { step } => {
            assert!((1000..=1000 + 256).contains(&step), "stopped at {step}")
        }
        other => panic!("{other:?}"),
    }
    assert!(seen.load(Ordering::Relaxed) >= 1000);
    assert!(out.snapshots.is_empty());
}

#[test]
fn progress_reaches_the_last_step() {
    let s = scene("pulse", &[("dx", json!(0.2))]);
    let last = AtomicU64::new(0);
    let progress = |step: u64, steps: u64| {
        assert_eq!(steps, s.steps());
        last.store(step, Ordering::Relaxed);
    };
    let out = run(
        &s,
        &Control {
            cancel: None,
            progress: Some(&progress),
            ..Control::default()
        },
    );
    assert_eq!(out.status, Status::Ok);
    assert_eq!(last.load(Ordering::Relaxed), s.steps());
}

#[test]
fn an_unstable_setting_is_caught_soon_after_growth_starts() {
    // Far beyond the staggered scheme's limit (about CFL 2.8): growth by a large
    // factor per step, caught before any value overflows.
    let s = scene("pulse", &[("cfl", json!(4.0))]);
    let out = run(&s, &Control::default());
    match &out.status {
        Status::Diverged {
            step,
            t,
            growth_per_step,
            ..
        } => {
            assert!(*step < 400, "caught at step {step}");
            assert!(*t > 0.0 && growth_per_step.is_finite() && *growth_per_step > 1.0);
        }
        other => panic!("{other:?}"),
    }
    for s in &out.snapshots {
        assert!(s.l_error.is_finite() && s.m_error.is_finite());
    }
}

#[test]
fn runs_are_bit_for_bit_repeatable() {
    for kin in ["fixed", "lagrangian"] {
        let s = scene(
            "soft",
            &[
                ("dx", json!(0.1)),
                ("kinematics", json!(kin)),
                ("fields", json!(true)),
            ],
        );
        let a = run(&s, &Control::default());
        let b = run(&s, &Control::default());
        assert_eq!(a, b, "{kin}");
    }
}

#[test]
fn results_are_identical_for_one_and_two_threads() {
    // Large enough for the step to be split over the pool (200k active rows).
    let s = scene(
        "pulse",
        &[
            ("dx", json!(0.0008)),
            ("t_end", json!(0.0001)),
            ("times", json!([0.0001])),
        ],
    );
    assert!(s.particles() > 200_000);
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| run(&s, &Control::default()))
    };
    let (one, two) = (on(1), on(2));
    assert_eq!(one.status, Status::Ok);
    assert_eq!(one, two);
    // And the serial interleaved path agrees with the two-pass parallel one.
    let no_skip = scene(
        "pulse",
        &[
            ("dx", json!(0.0008)),
            ("t_end", json!(0.0001)),
            ("times", json!([0.0001])),
            ("numerics.skip", json!({"active_region": false})),
        ],
    );
    let serial = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run(&no_skip, &Control::default()));
    let parallel = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| run(&no_skip, &Control::default()));
    assert_eq!(serial.snapshots, parallel.snapshots);
}

/// The 1D step split over the pool from any size (`Control::parallel_from`, as
/// `cspm bench --parallel-from` measures the default) gives the serial step's
/// bits, at every kind of end.
#[test]
fn the_1d_step_split_at_any_size_is_the_serial_step() {
    let pool = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    };
    for name in ["pulse", "soft", "rigid", "absorbing"] {
        let s = scene(
            name,
            &[
                ("dx", json!(0.1)),
                ("t_end", json!(0.05)),
                ("times", json!([0.02, 0.05])),
                ("numerics.skip", json!({"active_region": false})),
                ("output.fields", json!(true)),
            ],
        );
        let serial = pool(1).install(|| run(&s, &Control::default()));
        let split = pool(2).install(|| {
            run(
                &s,
                &Control {
                    parallel_from: Some(0),
                    ..Control::default()
                },
            )
        });
        assert_eq!(serial.status, Status::Ok, "{name}");
        assert_eq!(serial.snapshots, split.snapshots, "{name}");
    }
}

#[test]
fn a_pulse_that_enters_later_is_not_mistaken_for_a_blow_up() {
    // Nothing in the domain at t = 0: the energy bound is on the free pulse's scale.
    let s = scene(
        "pulse",
        &[
            ("wave.x0", json!(-250.0)),
            ("t_end", json!(0.8)),
            ("times", json!([0.8])),
            ("dx", json!(0.1)),
        ],
    );
    let out = run(&s, &Control::default());
    assert_eq!(out.status, Status::Ok);
    assert!(
        out.energy0 < 1e-12 && out.snapshots[0].energy > 1e-4,
        "{} {}",
        out.energy0,
        out.snapshots[0].energy
    );
}

/// The caller's clock only adds `solve_s`: every other field of the output is
/// the run without one, to the bit. With a clock that moves one second a
/// reading, the accounting is exact: after the start it is read twice around a
/// snapshot at t = 0, twice around each later snapshot's whole-step velocity and
/// twice around the snapshot itself, and once at the end; each pair's second is
/// taken out, the rest is the solve time.
#[test]
fn a_clock_adds_the_solve_time_and_changes_nothing_else() {
    for (name, sets) in [
        (
            "pulse",
            vec![("times", json!([0.1, 0.2])), ("dx", json!(0.1))],
        ),
        (
            "pulse2d",
            vec![
                ("dx", json!(0.5)),
                ("t_end", json!(0.01)),
                ("times", json!([0.0, 0.005, 0.01])),
            ],
        ),
    ] {
        let s = scene(name, &sets);
        let plain = run(&s, &Control::default());
        assert_eq!(plain.solve_s, None);
        let readings = std::sync::Mutex::new(0.0f64);
        let clock = || {
            let mut r = readings.lock().unwrap();
            *r += 1.0;
            *r
        };
        let timed = run(
            &s,
            &Control {
                clock: Some(&clock),
                ..Control::default()
            },
        );
        let solve = timed.solve_s.expect("a clock was given");
        let at_zero = timed.snapshots.iter().filter(|s| s.t == 0.0).count() as f64;
        let later = timed.snapshots.len() as f64 - at_zero;
        let (after_start, pairs) = (2.0 * at_zero + 4.0 * later + 1.0, at_zero + 2.0 * later);
        assert!(later >= 2.0, "{name}");
        assert_eq!(solve, after_start - pairs, "{name}");
        let mut without = timed.clone();
        without.solve_s = None;
        assert_eq!(without, plain, "{name}: the clock changed the run");
    }
}
