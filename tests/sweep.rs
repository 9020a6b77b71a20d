//! End-to-end tests of `cspm sweep run`: the paper's convergence sweep through the
//! real binary and its SQLite queue, resuming, and surviving `kill -9`.

use crate::common;

use std::process::Stdio;
use std::time::{Duration, Instant};

use common::{cspm, db_check, sweep_run_json};
use serde_json::{json, Value};

#[test]
fn paper_convergence_sweep_gives_second_order_rates() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("paper.json");
    let db = dir.path().join("s.db");
    let body = json!({"name": "table1 convergence", "case": "pulse", "scene": {"numerics": {"h_ratio": 1.45}},
        "grid": {"dx": [0.02, 0.04, 0.06, 0.08, 0.1], "cfl": [0.1], "method": ["cspm", "sph"]}, "priority": 0});
    std::fs::write(&file, body.to_string()).unwrap();
    let r = sweep_run_json(&file, &db);
    let results = r["results"].as_array().unwrap();
    assert_eq!(results.len(), 10);
    for row in results {
        assert_eq!(row["status"], "succeeded", "{row}");
        for key in [
            "job_id",
            "params",
            "l_error",
            "m_error",
            "wall_s",
            "steps",
            "particles",
            "attempt",
        ] {
            assert!(!row[key].is_null(), "{key} in {row}");
        }
    }
    // The stored errors are those of `cspm run` for the same point.
    let run = cspm()
        .args(["run", "--case", "pulse", "--dx", "0.04"])
        .output()
        .unwrap();
    let run: Value = serde_json::from_slice(&run.stdout).unwrap();
    let stored = results
        .iter()
        .find(|r| r["params"]["dx"] == 0.04 && r["params"]["method"] == "cspm")
        .unwrap();
    assert_eq!(stored["l_error"], run["l_error"]);
    let groups = r["convergence"].as_array().unwrap();
    assert_eq!(groups.len(), 2);
    let cspm_group = groups
        .iter()
        .find(|g| g["group"]["method"] == "cspm")
        .unwrap();
    assert_eq!(cspm_group["points"].as_array().unwrap().len(), 5);
    for rate in ["rate_l", "rate_m"] {
        for est in ["endpoints", "fit"] {
            let v = cspm_group[rate][est].as_f64().unwrap();
            assert!((1.95..=2.05).contains(&v), "{rate}.{est} = {v}");
        }
    }
    // Running the same file again recomputes nothing: same sweep, same attempts.
    let again = sweep_run_json(&file, &db);
    assert_eq!(again["sweep_id"], r["sweep_id"]);
    assert_eq!(again["results"], r["results"]);
}

/// Issue 19: a 2D sweep (3 dx x 2 methods) through the queue: each method's
/// group reports order 2 against dx (its interval from the service), and the rate
/// against particle count is half of it (particles grow as dx^-2).
#[test]
fn a_2d_sweep_converges_at_second_order_in_dx_and_first_in_particles() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("plane.json");
    let db = dir.path().join("s.db");
    let body = json!({"name": "pulse2d", "case": "pulse2d",
        "scene": {"domain": {"x_min": -8, "x_max": 8, "y_min": -8, "y_max": 8}, "numerics": {"t_end": 0.01}},
        "grid": {"dx": [0.4, 0.2, 0.1], "method": ["cspm", "cspm-full"]}});
    std::fs::write(&file, body.to_string()).unwrap();
    let r = sweep_run_json(&file, &db);
    let results = r["results"].as_array().unwrap();
    assert_eq!(results.len(), 6);
    assert!(results.iter().all(|row| row["status"] == "succeeded"));
    for g in r["convergence"].as_array().unwrap() {
        let order = &g["order_l"];
        let (fit, ci) = (
            order["fit"].as_f64().unwrap(),
            order["ci95"].as_array().unwrap(),
        );
        assert!((fit - 2.0).abs() < 0.1, "{g}");
        assert!(
            ci[0].as_f64().unwrap() < 2.0 && ci[1].as_f64().unwrap() > 2.0,
            "{g}"
        );
        let rate = g["rate_l"]["fit"].as_f64().unwrap();
        assert!(
            (rate - fit / 2.0).abs() < 0.05,
            "rate {rate} against order {fit}"
        );
    }
}

/// Issue 17: two probes of the Table 1 pulse through Celik's GCI on the paper's
/// spacings. The extrapolated values are closer to the exact solution than the
/// finest grid's (the exact one is never used by the extrapolation), each GCI
/// bounds the finest grid's actual error, and the observed order of l_error is 2
/// within a narrow interval.
#[test]
fn richardson_extrapolation_of_two_probes_beats_the_finest_grid() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("gci.json");
    let db = dir.path().join("g.db");
    let body = json!({"name": "gci", "case": "pulse",
        "scene": {"numerics": {"h_ratio": 1.45},
                  "output": {"probes": [{"x": 83.0, "t": 0.25}, {"x": 88.5, "t": 0.25}]}},
        "grid": {"dx": [0.02, 0.04, 0.06, 0.08, 0.1], "cfl": [0.1]}});
    std::fs::write(&file, body.to_string()).unwrap();
    let r = sweep_run_json(&file, &db);
    let g = &r["convergence"][0];
    let o = &g["order_l"];
    let (lo, hi) = (
        o["ci95"][0].as_f64().unwrap(),
        o["ci95"][1].as_f64().unwrap(),
    );
    assert!(lo < 2.0 + 1e-3 && hi > 2.0 - 1e-2 && hi - lo < 0.02, "{o}");
    assert_eq!(g["asymptotic"]["in_range"], true, "{g}");
    let gci = g["gci"].as_array().unwrap();
    assert_eq!(gci.len(), 2, "{g}");
    for p in gci {
        let f = |k: &str| p[k].as_f64().unwrap();
        let exact = f("p_exact");
        let (fine_err, ext_err) = (
            (f("finest") - exact).abs(),
            (f("extrapolated") - exact).abs(),
        );
        assert!(ext_err < 0.25 * fine_err, "{p}");
        assert!(
            fine_err / exact.abs() < f("gci_fine"),
            "the GCI bounds the error: {p}"
        );
        assert!((1.8..2.4).contains(&f("p")), "{p}");
        assert!(p["flags"].as_array().unwrap().is_empty(), "{p}");
        assert_eq!(p["least_squares"]["grids"], 5, "{p}");
        assert_eq!(p["grids"], 5);
    }
    // Every row carries its run's probes.
    for row in r["results"].as_array().unwrap() {
        assert_eq!(row["probes"].as_array().unwrap().len(), 2, "{row}");
    }
}

/// Issue 17: self-convergence, the only convergence a scene without an exact
/// solution has: the pulse's field at t_end on 31 common points (probes), each
/// coarser grid against the finest, fitted as C (h^p - h1^p). It must give the
/// order the exact solution shows, about 2.
#[test]
fn self_convergence_of_the_pulse_is_second_order() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("self.json");
    let db = dir.path().join("s.db");
    let probes: Vec<Value> = (0..31)
        .map(|i| json!({"x": 70.0 + i as f64, "t": 0.25}))
        .collect();
    let body = json!({"name": "self", "case": "pulse",
        "scene": {"numerics": {"h_ratio": 1.45}, "output": {"probes": probes}},
        "grid": {"dx": [0.02, 0.04, 0.06, 0.08, 0.1], "cfl": [0.1]}});
    std::fs::write(&file, body.to_string()).unwrap();
    let r = sweep_run_json(&file, &db);
    let g = &r["convergence"][0];
    let s = &g["self"];
    let order = s["order"].as_f64().unwrap();
    assert!((order - 2.0).abs() < 0.1, "{s}");
    assert_eq!(
        (s["points"].clone(), s["probes"].clone()),
        (json!(5), json!(31)),
        "{s}"
    );
    let (lo, hi) = (
        s["ci95"][0].as_f64().unwrap(),
        s["ci95"][1].as_f64().unwrap(),
    );
    assert!(lo < order && order < hi, "{s}");
    // It agrees with the order against the exact solution within the intervals.
    let exact = g["order_l"]["fit"].as_f64().unwrap();
    assert!((order - exact).abs() < 0.1, "self {order}, exact {exact}");
}

/// Issue 17: space and time orders apart, from a dx x CFL sweep. The leap-frog's
/// time error and CSPM's space error have opposite signs, so they are fitted on
/// the runs' signed shift against the exact pulse, not on a norm; and the field
/// samples give self-convergence without probes, with the samples' own error
/// against the exact field falling at second order too.
#[test]
fn space_and_time_orders_of_the_leapfrog_come_apart() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("st.json");
    let db = dir.path().join("s.db");
    let body = json!({"name": "space and time", "case": "pulse",
        "scene": {"numerics": {"h_ratio": 1.45}, "output": {"samples": 41}},
        "grid": {"dx": [0.04, 0.06, 0.08, 0.1], "cfl": [0.1, 0.5, 0.9]}});
    std::fs::write(&file, body.to_string()).unwrap();
    let r = sweep_run_json(&file, &db);
    let o = &r["orders"];
    assert_eq!(r["orders_by_group"].as_array().unwrap().len(), 1, "{r}");
    assert_eq!(
        (o["functional"].clone(), o["space"]["points"].clone()),
        (json!("shift"), json!(12))
    );
    for (part, tol) in [("space", 0.05), ("time", 0.2)] {
        let fit = o[part]["fit"].as_f64().unwrap();
        assert!((fit - 2.0).abs() < tol, "{part}: {o}");
        let ci = o[part]["ci95"].as_array().unwrap();
        assert!(
            ci[0].as_f64().unwrap() < fit && fit < ci[1].as_f64().unwrap(),
            "{o}"
        );
    }
    // The table a person reads says the same (the sweep is resumed: nothing reruns).
    let text = cspm()
        .args(["sweep", "run", file.to_str().unwrap(), "--database"])
        .arg(&db)
        .output()
        .unwrap();
    let text = String::from_utf8(text.stdout).unwrap();
    let want = format!(
        "orders {{}} (shift = A dx^p + B (cfl dx)^q over 12 points): space {:.3} [",
        o["space"]["fit"].as_f64().unwrap()
    );
    assert!(text.contains(&want), "{want} in\n{text}");
    assert_eq!(o["asymptotic"]["in_range"], json!(true), "{o}");
    // CSPM's pulse lags; the leap-frog's time error pushes it ahead.
    assert!(o["space_coefficient"].as_f64().unwrap() < 0.0, "{o}");
    assert!(o["time_coefficient"].as_f64().unwrap() > 0.0, "{o}");
    // Every row's shift is its report's.
    for row in r["results"].as_array().unwrap() {
        assert!(row["shift"].as_f64().unwrap() < 0.0, "{row}");
    }
    // Self-convergence on the samples, per CFL.
    for g in r["convergence"].as_array().unwrap() {
        let s = &g["self"];
        assert_eq!(
            (s["over"].clone(), s["probes"].clone()),
            (json!("samples"), json!(41)),
            "{s}"
        );
        assert!((s["order"].as_f64().unwrap() - 2.0).abs() < 0.1, "{s}");
    }
    // The samples themselves converge to the exact field: RMS error at CFL 0.1.
    let job = |dx: f64| {
        let row = r["results"]
            .as_array()
            .unwrap()
            .iter()
            .find(|row| row["params"] == json!({"dx": dx, "cfl": 0.1}))
            .unwrap()
            .clone();
        let out = cspm()
            .args([
                "run",
                "--case",
                "pulse",
                "--set",
                "numerics.h_ratio=1.45",
                "--set",
                "output.samples=41",
                "--dx",
            ])
            .arg(dx.to_string())
            .output()
            .unwrap();
        let report: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(
            report["shift"], row["shift"],
            "the stored shift is the run's"
        );
        let s = &report["samples"];
        let (p, e) = (
            s["p"][0].as_array().unwrap(),
            s["p_exact"][0].as_array().unwrap(),
        );
        let ss: f64 = p
            .iter()
            .zip(e)
            .map(|(p, e)| (p.as_f64().unwrap() - e.as_f64().unwrap()).powi(2))
            .sum();
        (ss / p.len() as f64).sqrt()
    };
    let order = (job(0.08) / job(0.04)).log2();
    assert!((order - 2.0).abs() < 0.1, "samples' own order {order}");
    // Coarse grids: the two terms trade places, and the verdict says so.
    let coarse = dir.path().join("coarse.json");
    std::fs::write(
        &coarse,
        json!({"name": "coarse", "case": "pulse",
            "grid": {"dx": [0.08, 0.1, 0.12, 0.16], "cfl": [0.3, 0.6, 0.9]}})
        .to_string(),
    )
    .unwrap();
    let r = sweep_run_json(&coarse, &dir.path().join("c.db"));
    assert_eq!(
        r["orders"]["asymptotic"]["in_range"],
        json!(false),
        "{}",
        r["orders"]
    );
}

#[test]
fn bad_sweep_file_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.json");
    std::fs::write(
        &file,
        json!({"case": "pulse", "grid": {"dx": [0.04, -0.1]}}).to_string(),
    )
    .unwrap();
    let out = cspm()
        .args(["sweep", "run", file.to_str().unwrap(), "--database"])
        .arg(dir.path().join("d.db"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("grid.dx[1]"));
}

#[test]
fn killed_twice_mid_sweep_every_point_ends_with_exactly_one_result() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("crash.json");
    let db = dir.path().join("crash.db");
    // 36 short jobs of ~0.05-0.2 s each.
    let body = json!({"name": "crash", "case": "pulse",
        "grid": {"dx": [0.05, 0.08, 0.1], "cfl": [0.1, 0.15, 0.2, 0.25, 0.3, 0.35], "method": ["cspm", "sph"]}});
    std::fs::write(&file, body.to_string()).unwrap();
    for kill_after in [Duration::from_millis(900), Duration::from_millis(1400)] {
        let mut child = cspm()
            .args([
                "sweep",
                "run",
                file.to_str().unwrap(),
                "--database",
                db.to_str().unwrap(),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let start = Instant::now();
        while start.elapsed() < kill_after {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = child.kill(); // SIGKILL on Unix
        child.wait().unwrap();
    }
    let check = db_check(&db);
    assert_eq!(check.jobs, 36);
    assert_eq!(check.with_several_current, 0);
    assert_eq!(check.integrity, "ok");
    // Resume: the interrupted jobs' leases are rescued and everything finishes.
    let r = sweep_run_json(&file, &db);
    let results = r["results"].as_array().unwrap();
    assert_eq!(results.len(), 36);
    assert!(
        results
            .iter()
            .all(|row| row["status"] == "succeeded" || row["status"] == "diverged"),
        "{results:?}"
    );
    let check = db_check(&db);
    assert_eq!(
        (
            check.jobs,
            check.with_one_current,
            check.with_several_current
        ),
        (36, 36, 0)
    );
    assert_eq!(check.integrity, "ok");
    // Results equal those of an uninterrupted run of the same points.
    let fresh_db = dir.path().join("fresh.db");
    let fresh = sweep_run_json(&file, &fresh_db);
    for (a, b) in results.iter().zip(fresh["results"].as_array().unwrap()) {
        assert_eq!(a["params"], b["params"]);
        assert_eq!(a["l_error"], b["l_error"]);
        assert_eq!(a["m_error"], b["m_error"]);
    }
}

/// The stability limit a brute-force scan of `cfl` values shows for the rows of one
/// group: (largest stable value below the first unstable one, first unstable one).
fn scan_limit(rows: &[&Value]) -> (f64, f64) {
    let mut runs: Vec<(f64, bool)> = rows
        .iter()
        .map(|r| {
            let cfl = r["params"]["cfl"].as_f64().unwrap();
            let status = r["status"].as_str().unwrap();
            assert!(matches!(status, "succeeded" | "diverged"), "{r}");
            (cfl, status == "succeeded")
        })
        .collect();
    runs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let first_unstable = runs
        .iter()
        .position(|r| !r.1)
        .expect("the scan reaches a limit");
    assert!(first_unstable > 0, "the scan starts unstable: {runs:?}");
    // Stability is monotone in cfl here: nothing above the limit is stable again.
    assert!(runs[first_unstable..].iter().all(|r| !r.1), "{runs:?}");
    (runs[first_unstable - 1].0, runs[first_unstable].0)
}

#[test]
fn critical_cfl_search_agrees_with_a_brute_force_scan() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.db");
    let (lo, hi, tol): (f64, f64, f64) = (0.3, 3.2, 0.02);
    let base = json!({"numerics": {"dx": 0.1}});
    let grid = json!({"integrator": ["leapfrog", "liu-leapfrog"], "method": ["cspm", "sph"]});

    let scan_values: Vec<f64> = (0..=((hi - lo) / tol).round() as usize)
        .map(|i| ((lo + i as f64 * tol) * 1e9).round() / 1e9)
        .collect();
    let mut scan_grid = grid.clone();
    scan_grid["cfl"] = json!(scan_values);
    let scan_file = dir.path().join("scan.json");
    std::fs::write(
        &scan_file,
        json!({"name": "scan", "case": "pulse", "scene": base, "grid": scan_grid}).to_string(),
    )
    .unwrap();
    let scan = sweep_run_json(&scan_file, &db);

    let search_file = dir.path().join("search.json");
    std::fs::write(
        &search_file,
        json!({"name": "search", "case": "pulse", "scene": base, "grid": grid,
               "search": {"key": "cfl", "lo": lo, "hi": hi, "tol": tol}})
        .to_string(),
    )
    .unwrap();
    let search = sweep_run_json(&search_file, &db);
    let groups = search["stability"]["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 4);
    let max_runs = ((hi - lo) / tol).log2().ceil() as usize + 1;
    assert!(
        search["results"].as_array().unwrap().len() <= 4 * max_runs,
        "{search}"
    );

    for g in groups {
        let rows: Vec<&Value> = scan["results"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| {
                r["params"]["integrator"] == g["group"]["integrator"]
                    && r["params"]["method"] == g["group"]["method"]
            })
            .collect();
        assert_eq!(rows.len(), scan_values.len());
        let (scan_stable, scan_unstable) = scan_limit(&rows);
        let stable = g["largest_stable"].as_f64().unwrap();
        let unstable = g["smallest_unstable"].as_f64().unwrap();
        assert_eq!(g["resolved"], true, "{g}");
        assert_eq!(g["unstable_below"], 0, "{g}");
        assert!(unstable - stable <= tol * (1.0 + 1e-9), "{g}");
        // Both bracket the same limit, so their stable ends are within tol.
        assert!(
            (stable - scan_stable).abs() <= tol && stable < scan_unstable && scan_stable < unstable,
            "search [{stable}, {unstable}] against scan [{scan_stable}, {scan_unstable}] for {g}"
        );
        eprintln!(
            "{}: search [{stable}, {unstable}], scan [{scan_stable}, {scan_unstable}]",
            g["group"]
        );
    }
}

/// `cspm sweep run` without --json: quiet stderr (no log line per job, one progress
/// line per tenth of the way off a terminal), a headline that counts points and jobs
/// apart (a search's follow-ups are jobs, not points), and the table's columns
/// aligned whatever the length of the params (issue 21 items 1 and 4).
#[test]
fn sweep_run_counts_points_and_jobs_apart_and_aligns_its_table() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("limits.json");
    let db = dir.path().join("s.db");
    let body = json!({"name": "short limits", "case": "pulse",
        "scene": {"numerics": {"t_end": 0.01}},
        "grid": {"h_ratio": [1.0, 2.0], "numerics.kinematics": ["fixed"]},
        "search": {"key": "cfl", "lo": 0.1, "hi": 4.5, "tol": 0.2}});
    std::fs::write(&file, body.to_string()).unwrap();
    let out = cspm()
        .args(["sweep", "run", file.to_str().unwrap(), "--database"])
        .arg(&db)
        .env_remove("RUST_LOG")
        .output()
        .unwrap();
    let stdout = String::from_utf8(out.stdout).unwrap();
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("INFO"), "quiet by default: {stderr}");
    assert!(
        stderr.lines().count() <= 12,
        "a line per tenth at most: {stderr}"
    );
    assert!(
        stderr.lines().last().unwrap().starts_with("sweep 1: 100% "),
        "{stderr}"
    );
    let json_run = sweep_run_json(&file, &db);
    let jobs = json_run["results"].as_array().unwrap().len();
    assert_eq!(json_run["points"], 2);
    assert_eq!(json_run["jobs"], jobs);
    assert!(jobs > 2, "the search queued follow-ups");
    let mut lines = stdout.lines();
    assert_eq!(
        lines.next().unwrap(),
        format!(
            "sweep 1 (short limits): 2 points, {jobs} jobs ({} follow-ups of the search)",
            jobs - 2
        )
    );
    let header = lines.next().unwrap();
    let status_at = header.find("    status").unwrap() + "    status".len();
    let table: Vec<&str> = lines.take(jobs).collect();
    assert_eq!(table.len(), jobs);
    for row in &table {
        // Right-aligned status: each row's status ends where the header's does.
        let end = ["succeeded", "diverged"]
            .iter()
            .find_map(|s| row.find(s).map(|at| at + s.len()))
            .unwrap_or_else(|| panic!("no status in {row}"));
        assert_eq!(end, status_at, "misaligned:\n{header}\n{row}");
    }

    // With RUST_LOG the logs are back.
    let verbose = cspm()
        .args(["sweep", "run", file.to_str().unwrap(), "--database"])
        .arg(&db)
        .env("RUST_LOG", "info")
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&verbose.stderr).contains("INFO"));
}

/// A target sweep runs `cspm bench --target`'s search as chains of jobs: each
/// group's chain runs to its end, the pick is the least-work stored run that met
/// the target, and it is the configuration `cspm bench --target` picks on the
/// same scene.
#[test]
fn a_target_sweep_finds_the_cheapest_configuration_through_the_queue() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.db");
    let file = dir.path().join("target.json");
    let target = 1e-2;
    std::fs::write(
        &file,
        json!({"name": "cheapest", "case": "pulse", "scene": {"numerics": {"t_end": 0.05}},
               "grid": {"method": ["cspm", "sph"]},
               "target": {"l_error": target, "h_ratios": [1.0, 1.45]}})
        .to_string(),
    )
    .unwrap();
    let out = sweep_run_json(&file, &db);
    let rows = out["results"].as_array().unwrap();
    let groups = out["cheapest"]["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 2, "{}", out["cheapest"]);
    let work = |r: &Value| r["particles"].as_f64().unwrap() * r["steps_done"].as_f64().unwrap();
    for g in groups {
        let method = &g["group"]["method"];
        assert_eq!(g["resolved"], true, "{g}");
        assert_eq!(g["pending"], 0, "{g}");
        let mine: Vec<&Value> = rows
            .iter()
            .filter(|r| &r["params"]["method"] == method)
            .collect();
        // One job per run of the search, each finished, within the chain's bound.
        assert_eq!(mine.len(), g["runs"].as_u64().unwrap() as usize, "{g}");
        assert!(
            mine.len() > 4 && mine.len() <= 2 * 35,
            "{} runs",
            mine.len()
        );
        for r in &mine {
            assert!(
                matches!(r["status"].as_str(), Some("succeeded" | "diverged")),
                "{r}"
            );
        }
        let front = g["front"].as_array().unwrap();
        assert_eq!(
            front.len(),
            mine.len() + g["refused"].as_u64().unwrap() as usize
        );
        assert!(front.iter().any(|t| t["pareto"] == true), "{g}");
        let Some(pick) = g["pick"].as_object() else {
            assert_ne!(method, "cspm", "CSPM reaches {target}: {g}");
            assert!(
                mine.iter()
                    .all(|r| r["l_error"].as_f64().is_none_or(|l| l > target)),
                "no pick, yet a run met the target: {g}"
            );
            continue;
        };
        // The pick is a stored job, and its own stored result meets the target.
        let job = rows
            .iter()
            .find(|r| r["job_id"] == pick["job_id"])
            .unwrap_or_else(|| panic!("the pick's job {} is a row", pick["job_id"]));
        assert_eq!(&job["params"]["method"], method);
        assert_eq!(job["params"]["h_ratio"], pick["h_ratio"]);
        assert_eq!(job["params"]["cfl"], pick["cfl_requested"]);
        assert_eq!(job["params"]["dx"], pick["dx_requested"]);
        assert_eq!(job["status"], "succeeded");
        let l = job["l_error"].as_f64().unwrap();
        assert!(l <= target, "{l} over {target}");
        assert_eq!(job["l_error"], pick["l_error"]);
        assert_eq!(job["wall_s"], pick["wall_s"]);
        assert_eq!(work(job), pick["work"].as_f64().unwrap());
        // Least work among the stored runs of the group that met the target.
        let least = mine
            .iter()
            .filter(|r| r["status"] == "succeeded" && r["l_error"].as_f64().unwrap() <= target)
            .map(|r| work(r))
            .fold(f64::INFINITY, f64::min);
        assert_eq!(work(job), least, "{g}");
        let margin = g["margin"].as_f64().unwrap();
        assert!((0.0..1.0).contains(&margin), "margin {margin}");
        let limit = g["limits"]
            .as_array()
            .unwrap()
            .iter()
            .find(|l| l["h_ratio"] == pick["h_ratio"])
            .unwrap();
        let stable = limit["largest_stable"].as_f64().unwrap();
        assert!((margin - (1.0 - pick["cfl_requested"].as_f64().unwrap() / stable)).abs() < 1e-12);
        if method == "cspm" {
            // `cspm bench --target` on the same scene picks the same configuration.
            let bench = cspm()
                .args([
                    "bench",
                    "--case",
                    "pulse",
                    "--t-end",
                    "0.05",
                    "--target",
                    "1e-2",
                    "--h-ratios",
                    "1.0,1.45",
                    "--repeat",
                    "1",
                ])
                .output()
                .unwrap();
            assert!(bench.status.success());
            let bench: Value = serde_json::from_slice(&bench.stdout).unwrap();
            for key in [
                "h_ratio",
                "cfl_requested",
                "dx_requested",
                "l_error",
                "work",
            ] {
                assert_eq!(bench["pick"][key], pick[key], "{key}");
            }
            assert_eq!(bench["runs"].as_u64().unwrap() as usize, front.len());
        }
    }
    // The same file again resumes the finished sweep: nothing is run twice.
    let again = sweep_run_json(&file, &db);
    assert_eq!(again["results"].as_array().unwrap().len(), rows.len());
    assert_eq!(again["cheapest"], out["cheapest"]);
}

/// A target chain killed mid-search resumes from the runs its jobs stored and
/// picks what an uninterrupted run picks.
#[test]
fn a_target_chain_killed_mid_search_resumes_to_the_same_pick() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("target.json");
    let db = dir.path().join("killed.db");
    std::fs::write(
        &file,
        json!({"name": "cheapest", "case": "pulse",
               "target": {"l_error": 1e-2, "h_ratios": [1.0, 1.45]}})
        .to_string(),
    )
    .unwrap();
    // A short lease, so that the job the kill interrupts is rescued at once.
    let fast = [
        ("CSPM_WORKERS_LEASE_S", "1"),
        ("CSPM_WORKERS_HEARTBEAT_S", "0.2"),
    ];
    let mut child = cspm()
        .args(["sweep", "run", file.to_str().unwrap(), "--database"])
        .arg(&db)
        .envs(fast)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    // Kill once the chain has grown to a few jobs (one job per run).
    loop {
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before the kill"
        );
        if db.exists() && jobs_so_far(&db).is_some_and(|n| n >= 6) {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the chain did not grow"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = child.kill(); // SIGKILL on Unix
    child.wait().unwrap();
    let at_kill = db_check(&db).jobs;
    let out = cspm()
        .args([
            "sweep",
            "run",
            file.to_str().unwrap(),
            "--json",
            "--database",
        ])
        .arg(&db)
        .envs(fast)
        .stderr(Stdio::null())
        .output()
        .unwrap();
    assert!(out.status.success());
    let resumed: Value = serde_json::from_slice(&out.stdout).unwrap();
    let fresh = sweep_run_json(&file, &dir.path().join("fresh.db"));
    let (a, b) = (
        &resumed["cheapest"]["groups"][0],
        &fresh["cheapest"]["groups"][0],
    );
    assert_eq!(a["resolved"], true, "{a}");
    let jobs = resumed["results"].as_array().unwrap().len();
    assert!(at_kill < jobs as i64, "killed at {at_kill} of {jobs} jobs");
    assert_eq!(jobs, fresh["results"].as_array().unwrap().len());
    for key in [
        "h_ratio",
        "cfl_requested",
        "dx_requested",
        "l_error",
        "work",
        "job_id",
    ] {
        assert_eq!(a["pick"][key], b["pick"][key], "{key}");
    }
    assert_eq!((&a["limits"], &a["margin"]), (&b["limits"], &b["margin"]));
}

/// Jobs in `db` now, or `None` while it cannot say (not created, not migrated).
fn jobs_so_far(db: &std::path::Path) -> Option<i64> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        use sqlx::Row;
        let url = format!("sqlite://{}?mode=ro", db.display());
        let pool = sqlx::SqlitePool::connect(&url).await.ok()?;
        let n = sqlx::query("SELECT COUNT(*) FROM jobs")
            .fetch_one(&pool)
            .await
            .ok()?
            .get(0);
        pool.close().await;
        Some(n)
    })
}
