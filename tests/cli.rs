//! End-to-end tests of `cspm run`: the real binary, its one JSON object on stdout,
//! and its one-line errors with exit status 2.

use crate::common;

use std::process::Output;

use serde_json::Value;

/// `cspm ARGS`, run to its end.
fn cspm(args: &[&str]) -> Output {
    common::cspm().args(args).output().expect("cspm runs")
}

fn json(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout.clone()).unwrap();
    assert_eq!(
        text.trim().lines().count(),
        1,
        "exactly one JSON line: {text}"
    );
    serde_json::from_str(&text).unwrap()
}

#[test]
fn run_pulse_prints_the_contract_fields() {
    let r = json(&cspm(&["run", "--case", "pulse"]));
    for key in [
        "status",
        "scene",
        "method",
        "dx",
        "h",
        "cfl",
        "dt",
        "steps",
        "particles",
        "wall_s",
        "l_error",
        "m_error",
        "snapshots",
    ] {
        assert!(r.get(key).is_some(), "missing {key}: {r}");
    }
    assert_eq!(r["status"], "ok");
    assert_eq!(r["steps"], 21250);
    assert_eq!(r["particles"], 5001);
    let l = r["l_error"].as_f64().unwrap();
    let m = r["m_error"].as_f64().unwrap();
    assert!(
        (l / 0.0208 - 1.0).abs() < 0.05 && (m / 0.193 - 1.0).abs() < 0.05,
        "{l} {m}"
    );
    assert!(
        r["snapshots"][0].get("x").is_none(),
        "fields only with --fields"
    );
}

#[test]
fn short_flags_sets_and_fields() {
    let r = json(&cspm(&[
        "run",
        "--case",
        "soft",
        "--dx",
        "0.1",
        "--cfl",
        "0.2",
        "--method",
        "sph",
        "--h-ratio",
        "1.3",
        "--set",
        "boundary.right.variant=literal",
        "--t-end",
        "0.3",
        "--times",
        "0.1,0.3",
        "--fields",
    ]));
    assert_eq!(r["method"], "sph");
    assert_eq!(r["dx"], 0.1);
    assert!((r["h"].as_f64().unwrap() - 0.13).abs() < 1e-12);
    let snaps = r["snapshots"].as_array().unwrap();
    assert_eq!(snaps.len(), 2);
    assert_eq!(snaps[1]["x"].as_array().unwrap().len(), 1601);
    assert_eq!(snaps[1]["p"].as_array().unwrap().len(), 1601);
}

#[test]
fn scene_file_in_toml() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.toml");
    std::fs::write(
        &path,
        "name = \"short rigid\"\ncase = \"rigid\"\n[numerics]\ndx = 0.1\nt_end = 0.5\n[output]\ntimes = [0.45]\n",
    )
    .unwrap();
    let r = json(&cspm(&["run", "--scene", path.to_str().unwrap()]));
    assert_eq!(r["scene"], "short rigid");
    assert_eq!(r["snapshots"].as_array().unwrap().len(), 2);
    assert_eq!(r["particles"], 1601);
}

#[test]
fn a_blow_up_is_a_result_not_a_crash() {
    // The staggered scheme is unstable well above CFL 2.8.
    let r = json(&cspm(&[
        "run", "--case", "pulse", "--cfl", "4", "--t-end", "0.25",
    ]));
    assert_eq!(r["status"], "diverged");
    assert!(r["l_error"].is_null() && r["m_error"].is_null());
    assert!(r["diverged_at_step"].as_u64().unwrap() > 0);
    assert!(r["diverged_at_t"].as_f64().unwrap() > 0.0);
}

#[test]
fn a_2d_case_runs_and_reports_its_lattice() {
    let r = json(&cspm(&[
        "run",
        "--case",
        "duct2d",
        "--dx",
        "0.5",
        "--t-end",
        "0.01",
        "--set",
        "output.fields=true",
    ]));
    assert_eq!(r["status"], "ok");
    let (nx, ny) = (
        r["grid"]["nx"].as_u64().unwrap(),
        r["grid"]["ny"].as_u64().unwrap(),
    );
    assert_eq!((nx, ny), (101, 21));
    assert_eq!(r["particles"], nx * ny);
    let snap = r["snapshots"].as_array().unwrap().last().unwrap().clone();
    for field in ["x", "y", "p", "p_exact"] {
        assert_eq!(
            snap[field].as_array().unwrap().len() as u64,
            nx * ny,
            "{field}"
        );
    }
    // The reported error is the one the printed fields give (eq. 40).
    let (p, e) = (
        snap["p"].as_array().unwrap(),
        snap["p_exact"].as_array().unwrap(),
    );
    let (mut num, mut den) = (0.0, 0.0);
    for (p, e) in p.iter().zip(e) {
        let (p, e) = (p.as_f64().unwrap(), e.as_f64().unwrap());
        num += (p - e) * (p - e);
        den += e * e;
    }
    let l = (num / den).sqrt();
    let reported = snap["l_error"].as_f64().unwrap();
    assert!(
        (l - reported).abs() <= 1e-12 * reported,
        "{l} against {reported}"
    );
}

/// Receivers in 2D (`{x, y, every}`): each printed with its position, times,
/// p and exact p, a sample every `every` steps from t = 0.
#[test]
fn a_2d_receiver_prints_its_signal_beside_the_exact_one() {
    let r = json(&cspm(&[
        "run",
        "--case",
        "duct2d",
        "--dx",
        "0.5",
        "--t-end",
        "0.01",
        "--set",
        r#"output.receivers=[{"x":1.0,"y":0.5,"every":5}]"#,
    ]));
    assert_eq!(r["status"], "ok");
    let recs = r["receivers"].as_array().unwrap();
    assert_eq!(recs.len(), 1);
    let rec = &recs[0];
    assert_eq!(rec["x"], 1.0);
    assert_eq!(rec["y"], 0.5);
    assert_eq!(rec["every"], 5);
    assert!(rec.get("z").is_none(), "{rec}");
    let steps = r["steps"].as_u64().unwrap();
    let dt = r["dt"].as_f64().unwrap();
    let t = rec["t"].as_array().unwrap();
    assert_eq!(t.len() as u64, steps / 5 + 1);
    for (k, t) in t.iter().enumerate() {
        let want = (5 * k) as f64 * dt;
        assert!((t.as_f64().unwrap() - want).abs() <= 1e-15, "{t} vs {want}");
    }
    let (p, e) = (
        rec["p"].as_array().unwrap(),
        rec["p_exact"].as_array().unwrap(),
    );
    assert_eq!((p.len(), e.len()), (t.len(), t.len()));
    for (p, e) in p.iter().zip(e) {
        let (p, e) = (p.as_f64().unwrap(), e.as_f64().unwrap());
        assert!((p - e).abs() < 0.05, "{p} vs {e}");
    }
}

#[test]
fn a_3d_case_runs_with_its_fields_under_the_configured_limits() {
    let r = json(&cspm(&[
        "run", "--case", "pulse3d", "--dx", "1.5", "--t-end", "0.004", "--fields",
    ]));
    assert_eq!(r["status"], "ok");
    let g = &r["grid"];
    assert_eq!((g["nx"].as_u64(), g["nz"].as_u64()), (Some(21), Some(21)));
    assert_eq!(g["z_min"].as_f64(), Some(-15.0));
    assert_eq!(r["particles"], 21 * 21 * 21);
    assert!(r["cfl_limit"].as_f64().unwrap() > 2.0);
    let snap = r["snapshots"].as_array().unwrap().last().unwrap().clone();
    let col = |k: &str| -> Vec<f64> {
        snap[k]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    let (x, y, z, p, e) = (col("x"), col("y"), col("z"), col("p"), col("p_exact"));
    assert!([&x, &y, &z, &p].iter().all(|c| c.len() == 9261));
    // x fastest, then y, then z.
    assert_eq!((x[1] - x[0], y[21] - y[0], z[441] - z[0]), (1.5, 1.5, 1.5));
    let (mut num, mut den) = (0.0, 0.0);
    for (p, e) in p.iter().zip(&e) {
        num += (p - e) * (p - e);
        den += e * e;
    }
    let reported = snap["l_error"].as_f64().unwrap();
    assert!(((num / den).sqrt() - reported).abs() <= 1e-9 * reported);
    // The limits are the settings': a variable lowers them, and the refusal
    // names the field.
    let out = common::cspm()
        .args(["run", "--case", "pulse3d", "--dx", "1.5"])
        .env("CSPM_LIMITS_MAX_PARTICLES", "1000")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("numerics.dx") && err.contains("over the limit of 1000"),
        "{err}"
    );
}

#[test]
fn bad_input_names_the_field_and_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let bad_toml = dir.path().join("bad.toml");
    std::fs::write(&bad_toml, "[numerics\ndx = 1").unwrap();
    let typo = dir.path().join("typo.toml");
    std::fs::write(&typo, "[numerics]\nd_x = 0.1\n").unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["run", "--case", "pulse", "--dx", "0"], "numerics.dx"),
        (
            vec!["run", "--case", "pulse", "--set", "output.samples=1"],
            "output.samples",
        ),
        (
            vec!["run", "--case", "pulse", "--set", "output.samples=5000"],
            "output.samples",
        ),
        (
            vec!["run", "--case", "pulse", "--set", "output.samples=-3"],
            "output.samples",
        ),
        (
            vec!["run", "--case", "pulse", "--dx", "-0.1"],
            "numerics.dx",
        ),
        (
            vec!["run", "--case", "pulse", "--cfl", "NaN"],
            "numerics.cfl",
        ),
        (
            vec!["run", "--case", "pulse", "--dx", "1e-7"],
            "numerics.dx",
        ),
        (
            vec!["run", "--case", "pulse", "--set", "numerics.h_ratio=abc"],
            "numerics.h_ratio",
        ),
        (
            vec![
                "run",
                "--case",
                "pulse",
                "--set",
                "boundary.right.kind=sticky",
            ],
            "boundary.right.kind",
        ),
        (
            vec!["run", "--case", "pulse", "--times", "0.5"],
            "output.times[0]",
        ),
        (vec!["run", "--case", "bogus"], "--case"),
        (
            vec!["run", "--scene", bad_toml.to_str().unwrap()],
            "--scene",
        ),
        (
            vec!["run", "--scene", typo.to_str().unwrap()],
            "numerics.d_x",
        ),
        (vec!["run", "--scene", "/nonexistent/scene.toml"], "--scene"),
        (vec!["run"], "--case"),
        // The plane's fields on a 1D scene, and bad 2D scenes (issue 19).
        (
            vec!["run", "--case", "pulse", "--set", "domain.y_max=3"],
            "domain.y_max",
        ),
        (
            vec!["run", "--case", "pulse", "--set", "boundary.top.kind=rigid"],
            "boundary.top",
        ),
        (
            vec!["run", "--case", "pulse2d", "--set", "domain.y_max=-30"],
            "domain.y_max",
        ),
        (
            vec!["run", "--case", "pulse2d", "--dx", "0.3"],
            "numerics.dx",
        ),
        (
            vec!["run", "--case", "pulse2d", "--dx", "0.002"],
            "numerics.dx",
        ),
        // `output.exact` is a boolean; a target search needs the exact solution.
        (
            vec!["run", "--case", "pulse", "--set", "output.exact=yes"],
            "output.exact",
        ),
        (
            vec![
                "bench",
                "--case",
                "pulse",
                "--target",
                "0.01",
                "--set",
                "output.exact=false",
            ],
            "--target",
        ),
        // Particle clouds: an unknown one, a jitter out of range, a relaxed cloud
        // where there is none (1D, 3D).
        (
            vec![
                "run",
                "--case",
                "pulse2d",
                "--set",
                "numerics.cloud=voronoi",
            ],
            "numerics.cloud",
        ),
        (
            vec![
                "run",
                "--case",
                "pulse2d",
                "--set",
                "numerics.cloud=relaxed",
                "--set",
                "numerics.jitter=0.5",
            ],
            "numerics.jitter",
        ),
        (
            vec!["run", "--case", "pulse", "--set", "numerics.cloud=relaxed"],
            "numerics.cloud",
        ),
        (
            vec![
                "run",
                "--case",
                "pulse3d",
                "--set",
                "numerics.cloud=relaxed",
            ],
            "numerics.cloud",
        ),
    ];
    for (args, field) in cases {
        let out = cspm(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: one line: {err}");
        assert!(err.contains(field), "{args:?}: {err} should name {field}");
        assert!(out.stdout.is_empty(), "{args:?}: nothing on stdout");
    }
}

/// Regression (issue "Every number a report carries..."): `--set` reaches a key
/// inside `numerics.skip`, and `--set numerics.t_end` moves a case's snapshots as
/// `--t-end` does; the report's dx and cfl are the run's, beside the asked-for ones.
#[test]
fn set_reaches_nested_tables_and_t_end_moves_case_snapshots() {
    let r = json(&cspm(&[
        "run",
        "--case",
        "pulse",
        "--dx",
        "0.5",
        "--set",
        "numerics.skip.weight_reuse=false",
        "--set",
        "numerics.t_end=0.1",
    ]));
    assert_eq!(r["status"], "ok");
    let snaps = r["snapshots"].as_array().unwrap();
    assert_eq!(snaps.len(), 1);
    assert!((snaps[0]["t"].as_f64().unwrap() - 0.1).abs() < 1e-12);
    let r = json(&cspm(&[
        "run", "--case", "rigid", "--dx", "0.3", "--t-end", "0.01",
    ]));
    // 160 m / 0.3 is not whole: 534 intervals of 160/534 m.
    assert_eq!(r["dx_requested"], 0.3);
    assert!(
        (r["dx"].as_f64().unwrap() - 160.0 / 534.0).abs() < 1e-12,
        "{r}"
    );
    assert_eq!(r["particles"], 535);
    assert_eq!(r["cfl_requested"], 0.1);
    let (c, dt, dx) = (
        r["cfl"].as_f64().unwrap(),
        r["dt"].as_f64().unwrap(),
        r["dx"].as_f64().unwrap(),
    );
    assert!((c - 340.0 * dt / dx).abs() < 1e-12, "{r}");
    // An explicit time after t_end is still an error naming it.
    let out = cspm(&[
        "run",
        "--case",
        "pulse",
        "--set",
        "numerics.t_end=0.1",
        "--times",
        "0.2",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("output.times[0]"));
}

/// Snapshot times are the times the steps reached, rounded to what dt resolves,
/// beside the time asked for (issue 21 item 7: `0.6000000000000001`).
#[test]
fn snapshot_times_read_as_asked_and_say_what_was_asked() {
    let r = json(&cspm(&["run", "--case", "soft", "--dx", "0.1"]));
    let times: Vec<(f64, f64)> = r["snapshots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| (s["t"].as_f64().unwrap(), s["t_requested"].as_f64().unwrap()))
        .collect();
    assert_eq!(
        times,
        [
            (0.0, 0.0),
            (0.2, 0.2),
            (0.4, 0.4),
            (0.5, 0.5),
            (0.6, 0.6),
            (0.8, 0.8)
        ]
    );
    // A time between steps: t is the step's time (dt 1e-4 here), t_requested the ask.
    let r = json(&cspm(&[
        "run",
        "--case",
        "pulse",
        "--dx",
        "0.1",
        "--t-end",
        "0.01",
        "--times",
        "0.00123456",
    ]));
    let dt = r["dt"].as_f64().unwrap();
    let first = &r["snapshots"][0];
    assert_eq!(first["t_requested"], 0.00123456);
    let t = first["t"].as_f64().unwrap();
    let step = (0.00123456 / dt).round();
    assert!(
        (t - step * dt).abs() <= dt / 20.0,
        "the step's time: {t}, dt {dt}"
    );
    assert!((t - 0.00123456).abs() <= dt / 2.0 + dt / 20.0, "{t} {dt}");
    assert_eq!(r["snapshots"][1]["t"], 0.01);
}

/// Issue 20: `cspm bench --target` finds a configuration that reaches the target
/// by itself, and what it says of it is what `cspm run` of that configuration
/// gives.
#[test]
fn bench_finds_the_cheapest_configuration_for_a_target() {
    let out = cspm(&[
        "bench", "--case", "pulse", "--target", "1e-2", "--repeat", "1",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = json(&out);
    let trials = r["trials"].as_array().unwrap();
    assert_eq!(r["runs"].as_u64().unwrap() as usize, trials.len());
    let pick = &r["pick"];
    let l = pick["l_error"].as_f64().unwrap();
    assert!(l <= 1e-2, "{pick}");
    let margin = r["margin"].as_f64().unwrap();
    assert!((0.0..0.5).contains(&margin), "{margin}");
    // Every h/dx has its limit bracketed, and the pick sits below its own.
    for lim in r["limits"].as_array().unwrap() {
        assert!(
            lim["largest_stable"].as_f64().unwrap() < lim["smallest_unstable"].as_f64().unwrap(),
            "{lim}"
        );
    }
    // No trial that reached the target did it with less work.
    let work = pick["work"].as_f64().unwrap();
    for t in trials {
        if t["l_error"].as_f64().is_some_and(|e| e <= 1e-2) {
            assert!(
                t["work"].as_f64().unwrap() >= work,
                "{t} is cheaper than {pick}"
            );
        }
    }
    let run = cspm(&[
        "run",
        "--case",
        "pulse",
        "--set",
        &format!("numerics.h_ratio={}", pick["h_ratio"]),
        "--cfl",
        &pick["cfl_requested"].to_string(),
        "--dx",
        &pick["dx_requested"].to_string(),
    ]);
    let run = json(&run);
    assert_eq!(run["l_error"], pick["l_error"]);
    assert_eq!(run["cfl"], pick["cfl"]);
    // Bad input: a message naming the flag, status 2.
    for (args, flag) in [
        (vec!["--target", "-1"], "--target"),
        (
            vec!["--target", "1e-3", "--cfl-range", "2,1"],
            "--cfl-range",
        ),
        (vec!["--warm-up", "-1"], "--warm-up"),
        (vec!["--warm-up", "NaN"], "--warm-up"),
        (vec!["--warm-up", "soon"], "--warm-up"),
    ] {
        let out = cspm(&[&["bench", "--case", "pulse"][..], &args[..]].concat());
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(flag),
            "{args:?}"
        );
    }
}

/// Built without the `postgres` feature (README's `cargo run --profile quick --
/// serve`), every command that opens a database refuses a PostgreSQL URL at once,
/// exit status 2, naming the feature and hiding the password. `.ci/run` builds with
/// the feature (`--all-features`), where `distributed.rs` runs on PostgreSQL instead.
#[cfg(not(feature = "postgres"))]
#[test]
fn postgres_url_needs_the_postgres_feature() {
    let url = "postgres://cspm:s3cret@127.0.0.1:1/cspm";
    for args in [
        vec!["serve", "--database", url],
        vec!["worker", "--database", url],
    ] {
        let out = cspm(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("built without PostgreSQL")
                && stderr.contains("--features postgres")
                && !stderr.contains("s3cret"),
            "{args:?}: {stderr}"
        );
    }
}
