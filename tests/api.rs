//! End-to-end tests of `cspm serve` and the `cspm sweep` client: the real binary on a
//! free port (`--port 0`, the address read from its log) with a fresh database, driven
//! over HTTP. The paper's convergence sweep against `cspm run`, CSV export, a rerun of
//! the diverged subset, cancellation of long jobs, and a restart between submit and
//! results.

use crate::common;

use std::process::Output;
use std::time::{Duration, Instant};

use common::{cspm, get, get_json, post_json, results, submit, wait_finished, wait_for, Server};
use serde_json::{json, Value};

/// `cspm sweep status ID --watch` on a terminal (util-linux `script` gives it a
/// pseudo-terminal): the bar's last state is left as a plain line and the status
/// JSON starts a line of its own (issue 21 item 3: it landed on the bar's line).
/// Skipped, with a notice, where `script` is missing.
fn watch_on_a_terminal_leaves_the_json_on_its_own_line(server: &Server, id: i64) {
    let command = format!(
        "{} sweep status {id} --watch --server {}",
        env!("CARGO_BIN_EXE_cspm"),
        server.url
    );
    let Ok(out) = std::process::Command::new("script")
        .args(["-qec", &command, "/dev/null"])
        .output()
    else {
        eprintln!("no `script` here: the terminal case of --watch is not checked");
        return;
    };
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.split("\r\n").filter(|l| !l.is_empty()).collect();
    let json_line = lines.last().unwrap();
    let status: Value = serde_json::from_str(json_line)
        .unwrap_or_else(|e| panic!("the last line is not the JSON alone ({e}): {text:?}"));
    assert_eq!(status["finished"], true);
    let before = lines[lines.len() - 2];
    assert!(
        before.ends_with(&format!(
            "sweep {id}: 100% 10 of 10 jobs done, 0 running, 0 queued; succeeded 10, diverged 0, failed 0"
        )),
        "{text:?}"
    );
}

fn client(server: &Server, args: &[&str]) -> Output {
    cspm()
        .arg("sweep")
        .args(args)
        .args(["--server", &server.url])
        .output()
        .unwrap()
}

#[test]
fn paper_sweep_over_http_matches_cspm_run_and_converges_at_second_order() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(&dir.path().join("x.db"), &[]);
    let body = json!({"case": "pulse",
        "grid": {"dx": [0.02, 0.04, 0.06, 0.08, 0.1], "cfl": [0.1], "method": ["cspm", "sph"]}});
    let r = common::post(&server.url("/v1/sweeps"), &body);
    assert_eq!(r.status, 201, "{}", r.text);
    let location = r.header("location").to_string();
    let created = r.json();
    assert_eq!(
        (created["jobs"].as_i64(), created["reused"].as_i64()),
        (Some(10), Some(0))
    );
    assert_eq!(
        (created["points"].as_i64(), created["max_jobs"].as_i64()),
        (Some(10), Some(10))
    );
    let id = created["id"].as_i64().unwrap();
    assert_eq!(location, format!("/v1/sweeps/{id}"));

    // `status --watch` polls (with a progress bar on a terminal) until the end.
    let watch = client(
        &server,
        &["status", &id.to_string(), "--watch", "--interval", "0.1"],
    );
    assert!(
        watch.status.success(),
        "{}",
        String::from_utf8_lossy(&watch.stderr)
    );
    let watched: Value = serde_json::from_slice(&watch.stdout).unwrap();
    assert_eq!(watched["finished"], true, "{watched}");
    // stderr is a pipe here, not a terminal: plain progress lines, the last one the
    // finished state, every number from the same status (issue 21 item 3: it printed
    // nothing until the end).
    let stderr = String::from_utf8_lossy(&watch.stderr);
    let lines: Vec<&str> = stderr.lines().collect();
    let prefix = format!("sweep {id}: ");
    assert!(
        !lines.is_empty() && lines.iter().all(|l| l.starts_with(&prefix)),
        "{stderr}"
    );
    assert_eq!(
        *lines.last().unwrap(),
        format!(
            "sweep {id}: 100% 10 of 10 jobs done, 0 running, 0 queued; succeeded 10, diverged 0, failed 0"
        ),
        "{stderr}"
    );
    assert!(
        !stderr.contains('\r') && !stderr.contains('\u{1b}'),
        "no bar redraws: {stderr:?}"
    );
    watch_on_a_terminal_leaves_the_json_on_its_own_line(&server, id);
    let status = get_json(&server.url(&format!("/v1/sweeps/{id}")));
    assert_eq!(status, watched);
    assert_eq!(status["counts"]["succeeded"], 10, "{status}");
    assert_eq!(status["progress"], 1.0);

    let rows = results(&server, id);
    assert_eq!(rows.len(), 10);
    for row in &rows {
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
    let stored = rows
        .iter()
        .find(|r| r["params"]["dx"] == 0.04 && r["params"]["method"] == "cspm")
        .unwrap();
    assert_eq!(stored["l_error"], run["l_error"]);
    assert_eq!(stored["m_error"], run["m_error"]);
    assert_eq!(stored["particles"], run["particles"]);
    assert_eq!(stored["steps"], run["steps"]);

    // Convergence: CSPM at second order, both estimates of both errors.
    let conv = get_json(&server.url(&format!("/v1/sweeps/{id}/convergence")));
    let groups = conv["convergence"].as_array().unwrap();
    assert_eq!(groups.len(), 2);
    let g = groups
        .iter()
        .find(|g| g["group"]["method"] == "cspm")
        .unwrap();
    assert_eq!(g["points"].as_array().unwrap().len(), 5);
    // Particle counts are integers on the wire (2001, not 2001.0), as the results' are.
    for p in g["points"].as_array().unwrap() {
        assert!(p["particles"].is_u64(), "{p}");
        let row = rows
            .iter()
            .find(|r| r["params"]["method"] == "cspm" && r["dx_run"] == p["dx"])
            .unwrap();
        assert_eq!(p["particles"], row["particles"], "{p}");
    }
    for rate in ["rate_l", "rate_m"] {
        for est in ["endpoints", "fit"] {
            let v = g[rate][est].as_f64().unwrap();
            assert!((1.95..=2.05).contains(&v), "cspm {rate}.{est} = {v}");
        }
    }
    let sph = groups
        .iter()
        .find(|g| g["group"]["method"] == "sph")
        .unwrap();
    assert!(
        sph["rate_l"]["endpoints"].as_f64().unwrap() < 1.9,
        "SPH converges more slowly"
    );
    // The observed order against dx with its 95 % interval: second order, and a
    // narrow interval on the paper's five spacings (issue 17: about 0.004 wide).
    for order in ["order_l", "order_m"] {
        let o = &g[order];
        let fit = o["fit"].as_f64().unwrap();
        let (lo, hi) = (
            o["ci95"][0].as_f64().unwrap(),
            o["ci95"][1].as_f64().unwrap(),
        );
        assert!(
            (1.95..=2.05).contains(&fit) && lo < fit && fit < hi,
            "cspm {order}: {o}"
        );
        assert!(hi - lo < 0.05, "cspm {order}: {o}");
        assert_eq!(o["points"], 5);
    }
    // One CFL: space and time cannot be told apart, so there are no orders.
    assert!(
        conv["orders"].is_null() && conv["orders_by_group"] == json!([]),
        "{conv}"
    );
    // The client prints the same numbers as a table, or the body with --json.
    let table = client(&server, &["convergence", &id.to_string()]);
    assert!(table.status.success());
    let text = String::from_utf8(table.stdout).unwrap();
    let want = format!("  order_l {:.3} [", g["order_l"]["fit"].as_f64().unwrap());
    assert!(text.contains(&want), "{want} in\n{text}");
    assert!(
        text.contains("rate_l") && text.contains("asymptotic"),
        "{text}"
    );
    let raw = client(&server, &["convergence", &id.to_string(), "--json"]);
    let printed: Value = serde_json::from_slice(&raw.stdout).unwrap();
    assert_eq!(printed, conv);
    let csv = client(&server, &["convergence", &id.to_string(), "--csv"]);
    assert_eq!(String::from_utf8(csv.stdout).unwrap().lines().count(), 3);

    // CSV: a header row, then the same numbers as the JSON rows.
    let (code, csv) = get(&server.url(&format!("/v1/sweeps/{id}/results?format=csv")));
    assert_eq!(code, 200);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 11, "{csv}");
    let header: Vec<&str> = lines[0].split(',').collect();
    for col in [
        "job_id",
        "dx",
        "cfl",
        "method",
        "status",
        "l_error",
        "m_error",
        "wall_s",
        "steps",
        "particles",
        "attempt",
    ] {
        assert!(header.contains(&col), "{col} in {}", lines[0]);
    }
    let at = |name: &str| header.iter().position(|c| *c == name).unwrap();
    for (line, row) in lines[1..].iter().zip(&rows) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells[at("job_id")], row["job_id"].to_string());
        assert_eq!(
            cells[at("method")],
            row["params"]["method"].as_str().unwrap()
        );
        // To the bit: serde_json parses floats exactly (`float_roundtrip`).
        let (csv_l, json_l) = (
            cells[at("l_error")].parse::<f64>().unwrap(),
            row["l_error"].as_f64().unwrap(),
        );
        assert_eq!(csv_l.to_bits(), json_l.to_bits(), "{csv_l} vs {json_l}");
        assert_eq!(cells[at("status")], "succeeded");
    }

    // The client: status, results as CSV, resubmitting (everything reused), errors.
    let out = client(&server, &["status", &id.to_string()]);
    assert!(out.status.success());
    // CSPM_URL names the service for a client command without --server.
    let by_env = cspm()
        .args(["sweep", "status", &id.to_string()])
        .env("CSPM_URL", &server.url)
        .env("CSPM_SERVER_PORT", "1")
        .output()
        .unwrap();
    assert!(
        by_env.status.success(),
        "{}",
        String::from_utf8_lossy(&by_env.stderr)
    );
    assert_eq!(by_env.stdout, out.stdout);
    let st: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(st["counts"]["succeeded"], 10);
    let out = client(&server, &["results", &id.to_string(), "--csv"]);
    assert_eq!(String::from_utf8(out.stdout).unwrap(), csv);
    let file = dir.path().join("paper.json");
    std::fs::write(&file, body.to_string()).unwrap();
    let out = client(&server, &["submit", file.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let again: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (again["jobs"].as_i64(), again["reused"].as_i64()),
        (Some(10), Some(10))
    );
    let bad = dir.path().join("bad.json");
    std::fs::write(
        &bad,
        json!({"case": "pulse", "grid": {"dx": [0.04, -0.1]}}).to_string(),
    )
    .unwrap();
    for (args, needle) in [
        (vec!["submit", bad.to_str().unwrap()], "grid.dx[1]"),
        (vec!["status", "999"], "not_found"),
        (
            vec!["rerun", "999", "--select", "failed"],
            "no sweep with id 999",
        ),
    ] {
        let out = client(&server, &args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }

    // Operations.
    assert_eq!(get_json(&server.url("/healthz"))["status"], "ok");
    let (_, metrics) = get(&server.url("/metrics"));
    for line in [
        "cspm_jobs{status=\"succeeded\"} 20",
        "cspm_queue_depth 0",
        "cspm_job_run_seconds_count{outcome=\"succeeded\"} 10",
    ] {
        assert!(
            metrics.lines().any(|l| l == line),
            "missing {line}:\n{metrics}"
        );
    }
    let doc = get_json(&server.url("/openapi.json"));
    assert!(doc["paths"]["/v1/sweeps/{id}/convergence"]["get"].is_object());
    let list = get_json(&server.url("/v1/sweeps?limit=1"));
    assert_eq!(list["sweeps"][0]["id"], again["id"], "newest first");

    assert!(server.stop().success());
}

#[test]
fn diverged_points_are_rerun_as_new_attempts_with_history_kept() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(&dir.path().join("x.db"), &[]);
    let id = submit(
        &server,
        &json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.05}, "output": {"times": [0.05]}},
                "grid": {"cfl": [0.1, 4.0]}}),
    );
    let status = wait_finished(&server, id);
    assert_eq!(
        (
            status["counts"]["succeeded"].as_i64(),
            status["counts"]["diverged"].as_i64()
        ),
        (Some(1), Some(1)),
        "{status}"
    );
    let before = results(&server, id);
    let diverged = before
        .iter()
        .find(|r| r["status"] == "diverged")
        .unwrap()
        .clone();
    assert!(
        diverged["l_error"].is_null() && diverged["m_error"].is_null(),
        "{diverged}"
    );
    assert_eq!(diverged["params"]["cfl"], 4.0);

    // Nothing failed; the client reruns the diverged subset.
    let (_, none) = post_json(
        &server.url(&format!("/v1/sweeps/{id}/rerun")),
        &json!({"select": "failed"}),
    );
    assert_eq!(none["queued"], 0);
    let out = client(&server, &["rerun", &id.to_string(), "--select", "diverged"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rerun: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        rerun,
        json!({"sweep_id": id, "select": "diverged", "queued": 1})
    );
    wait_finished(&server, id);

    let after = results(&server, id);
    let ok_before = before.iter().find(|r| r["status"] == "succeeded").unwrap();
    let ok_after = after
        .iter()
        .find(|r| r["job_id"] == ok_before["job_id"])
        .unwrap();
    assert_eq!(ok_after, ok_before, "the succeeded point was left alone");
    let again = after
        .iter()
        .find(|r| r["job_id"] == diverged["job_id"])
        .unwrap();
    assert_eq!(again["status"], "diverged");
    assert_eq!(again["attempt"], 2);
    let job = get_json(&server.url(&format!("/v1/jobs/{}", diverged["job_id"])));
    let attempts = job["attempts"].as_array().unwrap();
    assert_eq!(attempts.len(), 2, "{job}");
    assert!(attempts.iter().all(|a| a["outcome"] == "diverged"), "{job}");
    let history = job["history"].as_array().unwrap();
    assert_eq!(history.len(), 2, "both results kept: {job}");
    assert_eq!(
        history
            .iter()
            .map(|h| h["attempt"].as_i64().unwrap())
            .collect::<Vec<_>>(),
        [1, 2]
    );
    assert_eq!(history[0]["current"], false);
    assert_eq!(history[1]["current"], true);
    assert_eq!(job["result"]["report"]["status"], "diverged");
    assert!(
        job["result"]["report"]["diverged_at_step"]
            .as_i64()
            .is_some(),
        "{job}"
    );
    assert!(server.stop().success());
}

#[test]
fn cancelling_a_sweep_stops_its_long_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(&dir.path().join("x.db"), &[]);
    // Four points of 40,000 particles and 170,000 steps: many seconds each.
    let id = submit(
        &server,
        &json!({"case": "pulse", "grid": {"dx": [0.005, 0.00501, 0.00502, 0.00503]}}),
    );
    wait_for(&server, id, Duration::from_secs(30), |s| {
        s["counts"]["running"] == 2
    });
    let start = Instant::now();
    let out = client(&server, &["cancel", &id.to_string()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cancel: Value = serde_json::from_slice(&out.stdout).unwrap();
    // Two queued jobs cancelled now, two running ones asked to stop (which may
    // finish first: these are too long to).
    assert_eq!(
        cancel,
        json!({"sweep_id": id, "cancelled": 2, "running": 2})
    );
    let status = wait_for(&server, id, Duration::from_secs(20), |s| {
        s["finished"] == true
    });
    let took = start.elapsed();
    assert_eq!(status["counts"]["cancelled"], 4, "{status}");
    assert!(
        took < Duration::from_secs(5),
        "running jobs took {took:?} to stop"
    );
    let rows = results(&server, id);
    assert!(
        rows.iter()
            .all(|r| r["status"] == "cancelled" && r["l_error"].is_null()),
        "{rows:?}"
    );
    let ran: Vec<Value> = rows
        .iter()
        .filter(|r| r["attempt"] == 1)
        .map(|r| get_json(&server.url(&format!("/v1/jobs/{}", r["job_id"]))))
        .collect();
    assert_eq!(ran.len(), 2, "the two running jobs: {rows:?}");
    for job in &ran {
        assert_eq!(job["attempts"][0]["outcome"], "cancelled", "{job}");
        assert!(job["result"].is_null());
    }
    assert!(server.stop().success());
}

#[test]
fn results_survive_a_restart_between_submit_and_results() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("x.db");
    // No grace: jobs running at SIGTERM are stopped and handed back at once.
    let env = [("CSPM_WORKERS_SHUTDOWN_GRACE_S", "0")];
    let server = Server::start(&db, &env);
    let id = submit(
        &server,
        &json!({"name": "restart", "case": "pulse",
                "scene": {"numerics": {"t_end": 0.1}, "output": {"times": [0.1]}},
                "grid": {"dx": [0.01, 0.012, 0.014, 0.016, 0.018, 0.02]}}),
    );
    wait_for(&server, id, Duration::from_secs(30), |s| {
        s["counts"]["running"].as_i64() >= Some(1)
    });
    let stopped = server.stop();
    assert!(stopped.success(), "{stopped:?}");

    let server = Server::start(&db, &env);
    let status = wait_finished(&server, id);
    assert_eq!(status["counts"]["succeeded"], 6, "{status}");
    assert_eq!(status["name"], "restart");
    let rows = results(&server, id);
    assert!(
        rows.iter()
            .all(|r| r["l_error"].as_f64().is_some_and(|e| e > 0.0)),
        "{rows:?}"
    );
    let handed_back: Vec<Value> = rows
        .iter()
        .map(|r| get_json(&server.url(&format!("/v1/jobs/{}", r["job_id"]))))
        .filter(|job| job["attempts"][0]["outcome"] == "shutdown")
        .collect();
    assert!(
        !handed_back.is_empty(),
        "a job running at SIGTERM was handed back: {rows:?}"
    );
    for job in &handed_back {
        assert_eq!(job["attempt"], 2, "{job}");
        assert_eq!(job["attempts"][1]["outcome"], "succeeded", "{job}");
        assert_eq!(
            job["history"].as_array().unwrap().len(),
            1,
            "one result: {job}"
        );
    }
    assert!(server.stop().success());

    // And once more: the stored results read back unchanged.
    let server = Server::start(&db, &env);
    assert_eq!(results(&server, id), rows);
    let conv = get_json(&server.url(&format!("/v1/sweeps/{id}/convergence")));
    assert_eq!(
        conv["convergence"][0]["points"].as_array().unwrap().len(),
        6
    );
    assert!(server.stop().success());
}

#[test]
fn a_stability_search_runs_as_chained_jobs_and_its_map_is_served() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(&dir.path().join("s.db"), &[]);
    let (lo, hi, tol) = (1.0, 3.5, 0.05);
    let body = json!({"name": "limit", "case": "pulse",
        "scene": {"numerics": {"dx": 0.1, "t_end": 0.1}, "output": {"times": [0.1]}},
        "grid": {"method": ["cspm", "sph"]},
        "search": {"lo": lo, "hi": hi, "tol": tol}});
    let id = submit(&server, &body);
    let status = wait_finished(&server, id);
    let jobs = status["total"].as_i64().unwrap();
    // Two chains of ceil(log2((hi - lo) / tol)) bisection steps each (no end needs
    // confirming: the staggered limit, 2.8, is inside the range).
    assert_eq!(jobs, 2 * 6, "{status}");

    let map = get_json(&server.url(&format!("/v1/sweeps/{id}/stability")));
    assert_eq!(map["key"], "numerics.cfl");
    assert_eq!(map["search"]["tol"], tol);
    let groups = map["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 2, "{map}");
    for g in groups {
        let (a, b) = (
            g["largest_stable"].as_f64().unwrap(),
            g["smallest_unstable"].as_f64().unwrap(),
        );
        assert!(b - a <= tol && (2.7..2.9).contains(&a), "{g}");
        assert_eq!(
            (g["resolved"].as_bool(), g["runs"].as_i64()),
            (Some(true), Some(6)),
            "{g}"
        );
        assert_eq!(
            (g["dx"].as_f64(), g["integrator"].as_str()),
            (Some(0.1), Some("leapfrog"))
        );
        assert!(g["l_error_at_stable"].as_f64().unwrap() > 0.0, "{g}");
    }
    // Each job shows the bracket it ran in.
    let rows = results(&server, id);
    let last = get_json(&server.url(&format!("/v1/jobs/{}", rows.last().unwrap()["job_id"])));
    assert!(
        last["chain"]["hi"].as_f64().unwrap() - last["chain"]["lo"].as_f64().unwrap() <= 2.0 * tol,
        "{last}"
    );

    // A rerun walks the same steps: same jobs, same map, nothing queued twice.
    let (code, rerun) = post_json(
        &server.url(&format!("/v1/sweeps/{id}/rerun")),
        &json!({"select": "all"}),
    );
    assert_eq!(
        (code, rerun["queued"].as_i64()),
        (200, Some(jobs)),
        "{rerun}"
    );
    let again = wait_finished(&server, id);
    assert_eq!(again["total"].as_i64(), Some(jobs), "{again}");
    let out = client(&server, &["stability", &id.to_string()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let map_again: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(map_again["groups"], map["groups"]);

    // Bad searches are refused naming the field; unknown sweeps are 404.
    let mut bad = body.clone();
    bad["search"]["hi"] = json!(0.5);
    let (code, err) = post_json(&server.url("/v1/sweeps"), &bad);
    assert_eq!(
        (code, err["error"]["field"].as_str()),
        (422, Some("search.hi")),
        "{err}"
    );
    let (code, text) = get(&server.url("/v1/sweeps/999/stability"));
    assert_eq!(code, 404, "{text}");
    assert!(server.stop().success());
}

#[test]
fn a_target_search_runs_as_chained_jobs_and_its_cheapest_is_served() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(&dir.path().join("s.db"), &[]);
    let body = json!({"name": "cheapest", "case": "pulse",
        "scene": {"numerics": {"t_end": 0.05}},
        "target": {"l_error": 1e-2, "h_ratios": [1.0]}});
    let id = submit(&server, &body);
    let status = wait_finished(&server, id);
    let jobs = status["total"].as_i64().unwrap();
    assert!(
        jobs > 4 && jobs <= status["max_jobs"].as_i64().unwrap(),
        "{status}"
    );
    let served = get_json(&server.url(&format!("/v1/sweeps/{id}/cheapest")));
    let g = &served["groups"][0];
    assert_eq!(
        (&g["resolved"], &g["runs"]),
        (&json!(true), &json!(jobs)),
        "{g}"
    );
    assert!(g["pick"]["l_error"].as_f64().unwrap() <= 1e-2, "{g}");
    // Each job carries the runs before it: the last one all but its own.
    let rows = results(&server, id);
    let last = get_json(&server.url(&format!("/v1/jobs/{}", rows.last().unwrap()["job_id"])));
    assert_eq!(
        last["chain"]["trials"].as_array().unwrap().len() as i64,
        jobs - 1,
        "{last}"
    );
    // The client reads the same answer.
    let out = client(&server, &["cheapest", &id.to_string()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let read: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(read, served);
    // A rerun walks the same steps: same jobs, same pick, nothing queued twice.
    let (code, rerun) = post_json(
        &server.url(&format!("/v1/sweeps/{id}/rerun")),
        &json!({"select": "all"}),
    );
    assert_eq!(
        (code, rerun["queued"].as_i64()),
        (200, Some(jobs)),
        "{rerun}"
    );
    let again = wait_finished(&server, id);
    assert_eq!(again["total"].as_i64(), Some(jobs), "{again}");
    let after = get_json(&server.url(&format!("/v1/sweeps/{id}/cheapest")));
    for key in [
        "h_ratio",
        "cfl_requested",
        "dx_requested",
        "l_error",
        "work",
        "job_id",
    ] {
        assert_eq!(after["groups"][0]["pick"][key], g["pick"][key], "{key}");
    }
    // Without the option: 409 naming it; unknown sweeps are 404.
    let plain = submit(
        &server,
        &json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.01}}}),
    );
    let (code, text) = get(&server.url(&format!("/v1/sweeps/{plain}/cheapest")));
    assert_eq!(code, 409, "{text}");
    assert!(text.contains("\"field\":\"target\""), "{text}");
    let (code, text) = get(&server.url("/v1/sweeps/999/cheapest"));
    assert_eq!(code, 404, "{text}");
    assert!(server.stop().success());
}

/// A sweep of a closed box without its exact solution (`output.exact = false`,
/// issue 35 item 5): refused for its image count with it, run without it; the rows'
/// errors are null, each job's report says none was asked, and the convergence
/// route fits no order from the nulls (each point excluded with its reason) but
/// gives the probe's GCI and the self-convergence; the client prints it.
#[test]
fn a_closed_box_sweeps_without_its_exact_solution() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(&dir.path().join("s.db"), &[]);
    let rigid = json!({"kind": "rigid"});
    let scene = |exact: bool| {
        json!({"domain": {"x_min": -8.0, "x_max": 8.0, "y_min": -8.0, "y_max": 8.0},
               "wave": {"x0": 1.0, "y0": 0.5},
               "boundary": {"left": rigid, "right": rigid, "bottom": rigid, "top": rigid},
               "numerics": {"t_end": 1.0},
               "output": {"exact": exact, "probes": [{"x": 2.0, "y": -3.0, "t": 0.5}]}})
    };
    let body = |exact: bool| json!({"case": "pulse2d", "scene": scene(exact), "grid": {"dx": [1.0, 0.5, 0.25]}});
    let (code, err) = post_json(&server.url("/v1/sweeps"), &body(true));
    assert_eq!(code, 422, "{err}");
    assert_eq!(err["error"]["field"], "scene.wave.half_width", "{err}");
    assert!(
        err["error"]["message"]
            .as_str()
            .unwrap()
            .contains("output.exact = false"),
        "{err}"
    );
    let id = submit(&server, &body(false));
    let status = wait_finished(&server, id);
    assert_eq!(status["counts"]["succeeded"], 3, "{status}");
    let rows = results(&server, id);
    for row in &rows {
        assert!(
            row["l_error"].is_null() && row["m_error"].is_null(),
            "{row}"
        );
        assert!(row["probes"][0]["p"].is_f64(), "{row}");
        assert!(row["probes"][0]["p_exact"].is_null(), "{row}");
    }
    let job = get_json(&server.url(&format!("/v1/jobs/{}", rows[0]["job_id"])));
    let report = &job["result"]["report"];
    assert!(report["energy_drift"].is_f64(), "{report}");
    let last = report["snapshots"].as_array().unwrap().last().unwrap();
    assert!(
        last["notes"]["l_error"]
            .as_str()
            .is_some_and(|n| n.contains("output.exact = false")),
        "{last}"
    );
    let conv = get_json(&server.url(&format!("/v1/sweeps/{id}/convergence")));
    let g = &conv["convergence"][0];
    assert_eq!(g["points"], json!([]), "{g}");
    assert!(g["rate_l"].is_null() && g["order_l"].is_null(), "{g}");
    let excluded = g["excluded"].as_array().unwrap();
    assert_eq!(excluded.len(), 3, "{g}");
    assert!(
        excluded
            .iter()
            .all(|e| e["reason"].as_str().unwrap().starts_with("l_error is null")),
        "{g}"
    );
    assert_eq!(g["gci"].as_array().unwrap().len(), 1, "{g}");
    assert!(g["gci"][0]["p_exact"].is_null(), "{g}");
    assert!(g["self"]["order"].is_f64(), "{g}");
    let table = client(&server, &["convergence", &id.to_string()]);
    assert!(
        table.status.success(),
        "{}",
        String::from_utf8_lossy(&table.stderr)
    );
    assert!(server.stop().success());
}
