//! What a user trips over (issue 39): errors that say what to do, `--set` values in
//! TOML, `bench`'s flags as its help writes them, a closed pipe that ends a command
//! quietly, and the counts a sweep's client commands print.

use crate::common;

use std::io::Read;
use std::process::{Output, Stdio};

use serde_json::{json, Value};

/// `cspm ARGS`, run to its end, with `env`.
fn cspm(args: &[&str], env: &[(&str, &str)]) -> Output {
    common::cspm()
        .args(args)
        .envs(env.iter().copied())
        .output()
        .expect("cspm runs")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn stdout_json(out: &Output) -> Value {
    assert!(out.status.success(), "stderr: {}", stderr(out));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn serve_on_a_taken_port_names_the_flag_and_the_variable() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port().to_string();
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("taken.db");
    let out = cspm(
        &["serve", "--port", &port, "--database", db.to_str().unwrap()],
        &[],
    );
    assert!(!out.status.success());
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let text = stderr(&out);
    for word in [&port[..], "already in use", "--port", "CSPM_SERVER_PORT"] {
        assert!(text.contains(word), "{word}: {text}");
    }
    assert!(!text.contains("panicked"), "{text}");
    drop(taken);
}

#[test]
fn a_client_without_a_server_says_how_to_start_or_name_one() {
    // A port nothing listens on: bound, then freed.
    let port = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap().port()
    };
    let url = format!("http://127.0.0.1:{port}");
    let out = cspm(&["sweep", "list"], &[("CSPM_URL", &url)]);
    assert!(!out.status.success());
    let text = stderr(&out);
    for word in [&url[..], "cspm serve", "--server", "CSPM_URL"] {
        assert!(text.contains(word), "{word}: {text}");
    }
}

#[test]
fn an_unknown_key_lists_the_short_keys_and_dotted_paths() {
    let out = cspm(&["run", "--case", "pulse", "--set", "h/dx=1.45"], &[]);
    assert_eq!(out.status.code(), Some(2));
    let text = stderr(&out);
    for word in [
        "h/dx",
        "dx, h_ratio, cfl, method",
        "dotted path",
        "numerics.",
    ] {
        assert!(text.contains(word), "{word}: {text}");
    }

    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("grid.json");
    std::fs::write(
        &file,
        json!({"case": "pulse", "grid": {"h/dx": [1.45]}}).to_string(),
    )
    .unwrap();
    let db = dir.path().join("grid.db");
    let out = cspm(
        &[
            "sweep",
            "run",
            file.to_str().unwrap(),
            "--database",
            db.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(out.status.code(), Some(2));
    let text = stderr(&out);
    for word in ["grid.h/dx[0]", "short key", "h_ratio", "dotted path"] {
        assert!(text.contains(word), "{word}: {text}");
    }
}

#[test]
fn set_reads_toml_arrays_and_inline_tables() {
    let out = cspm(
        &[
            "run",
            "--case",
            "pulse",
            "--dx",
            "0.1",
            "--t-end",
            "0.01",
            "--set",
            "output.receivers=[{x=10.0,every=50}]",
        ],
        &[],
    );
    let r = stdout_json(&out);
    let receivers = r["receivers"].as_array().expect("receivers");
    assert_eq!(receivers.len(), 1, "{r}");
    assert_eq!(receivers[0]["x"], 10.0);
    assert_eq!(receivers[0]["every"], 50);
    assert!(!receivers[0]["p"].as_array().unwrap().is_empty());

    // A TOML table for a boundary, and JSON still reads as JSON.
    let out = cspm(
        &[
            "run",
            "--case",
            "soft",
            "--dx",
            "0.1",
            "--t-end",
            "0.01",
            "--set",
            "boundary.right={kind = 'rigid'}",
            "--set",
            "output.times=[0.005]",
        ],
        &[],
    );
    let r = stdout_json(&out);
    assert_eq!(r["snapshots"].as_array().unwrap().len(), 2, "{r}");
}

#[test]
fn an_interface_far_out_in_the_pulses_tail_is_not_a_cut() {
    // Eq. 39's pulse at x0 = 0 is 8.8e-16 of its peak at 100 m: below the 1e-12
    // an interface may cut, so the layered scene runs.
    let out = cspm(
        &[
            "run",
            "--case",
            "pulse",
            "--dx",
            "0.1",
            "--t-end",
            "0.01",
            "--set",
            "medium.layers=[{x_start=100.0,c0=680.0,rho0=2.0}]",
        ],
        &[],
    );
    assert_eq!(stdout_json(&out)["status"], "ok");
    // At 60 m the tail is 3.9e-6 of the peak: a cut, and the message says the rule.
    let out = cspm(
        &[
            "run",
            "--case",
            "pulse",
            "--dx",
            "0.1",
            "--t-end",
            "0.01",
            "--set",
            "medium.layers=[{x_start=60.0,c0=680.0,rho0=2.0}]",
        ],
        &[],
    );
    assert_eq!(out.status.code(), Some(2));
    let text = stderr(&out);
    assert!(text.contains("wave.x0"), "{text}");
    assert!(text.contains("1e-12 of its peak"), "{text}");
}

#[test]
fn bench_reads_the_cfl_range_as_its_help_writes_it() {
    let help = cspm(&["bench", "--help"], &[]);
    let help = String::from_utf8(help.stdout).unwrap();
    assert!(help.contains("[default: 1.0,1.2,1.45]"), "{help}");
    assert!(help.contains("`lo,hi` or `lo hi`"), "{help}");
    assert!(!help.contains("1 1.2 1.45"), "{help}");
    for range in [&["3.0,0.5"][..], &["3.0", "0.5"][..]] {
        // Read as two numbers either way, then refused as out of order: both
        // spellings reach the check after the parsing.
        let mut args = vec![
            "bench",
            "--case",
            "pulse",
            "--target",
            "0.01",
            "--cfl-range",
        ];
        args.extend(range);
        args.extend(["--warm-up", "0"]);
        let out = cspm(&args, &[]);
        assert_eq!(out.status.code(), Some(2), "{range:?}: {}", stderr(&out));
        assert!(
            stderr(&out).contains("--cfl-range: lo 3 must be below hi 0.5"),
            "{range:?}: {}",
            stderr(&out)
        );
    }
    let out = cspm(
        &[
            "bench",
            "--case",
            "pulse",
            "--target",
            "0.01",
            "--cfl-range",
            "0.5",
            "--warm-up",
            "0",
        ],
        &[],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("expected two numbers"),
        "{}",
        stderr(&out)
    );
}

/// Runs `cspm ARGS` with its stdout closed before it writes: it must end without a
/// panic, and with status 0.
fn closed_pipe(args: &[&str], env: &[(&str, &str)]) {
    let mut child = common::cspm()
        .args(args)
        .envs(env.iter().copied())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let status = child.wait().unwrap();
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert!(status.success(), "{args:?}: {status} {err}");
}

#[test]
fn a_closed_pipe_ends_a_command_quietly() {
    closed_pipe(&["run", "--case", "pulse", "--dx", "0.1", "--fields"], &[]);
    let dir = tempfile::tempdir().unwrap();
    let server = common::Server::start(&dir.path().join("pipe.db"), &[]);
    let id = common::submit(
        &server,
        &json!({"case": "pulse", "grid": {"dx": [0.1], "t_end": [0.01]}}),
    );
    common::wait_finished(&server, id);
    let env = [("CSPM_URL", server.url.as_str())];
    let id = id.to_string();
    for args in [
        &["sweep", "results", &id][..],
        &["sweep", "list"][..],
        &["sweep", "convergence", &id][..],
        &["sweep", "status", &id][..],
    ] {
        closed_pipe(args, &env);
    }
}

#[test]
fn sweep_run_says_what_it_reused() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("reuse.db");
    let run = |name: &str, json: bool| {
        let file = dir.path().join(format!("{name}.json"));
        let body =
            json!({"name": name, "case": "pulse", "grid": {"dx": [0.1, 0.2], "t_end": [0.01]}});
        std::fs::write(&file, body.to_string()).unwrap();
        let mut args = vec![
            "sweep",
            "run",
            file.to_str().unwrap(),
            "--database",
            db.to_str().unwrap(),
        ];
        if json {
            args.push("--json");
        }
        let out = cspm(&args, &[]);
        assert!(out.status.success(), "{}", stderr(&out));
        (
            String::from_utf8(out.stdout).unwrap(),
            String::from_utf8(out.stderr).unwrap(),
        )
    };
    let (first, _) = run("first", false);
    assert!(
        first.lines().next().unwrap().ends_with("2 points, 2 jobs"),
        "{first}"
    );
    let (again, progress) = run("again", false);
    let mut lines = again.lines();
    let head = lines.next().unwrap();
    assert!(head.contains("2 points, 2 jobs, 2 reused"), "{again}");
    assert!(lines.next().unwrap().ends_with("reused"), "{again}");
    for row in lines.take(2) {
        assert!(row.contains("from job "), "{again}");
    }
    assert!(progress.contains("reused 2"), "{progress}");
    let (json_out, _) = run("again", true);
    let v: Value = serde_json::from_str(&json_out).unwrap();
    assert_eq!(v["reused"], 2, "{v}");
}

#[test]
fn an_exact_field_that_has_left_the_domain_measures_no_relative_error() {
    // The absorbing case at 0.8 s: the pulse left through the absorbing end by
    // 0.45 s; what is left of the exact field is its tail, 1e-23 Pa.
    let r = stdout_json(&cspm(
        &[
            "run",
            "--case",
            "absorbing",
            "--dx",
            "0.1",
            "--t-end",
            "0.8",
        ],
        &[],
    ));
    assert_eq!(r["status"], "ok", "{r}");
    assert!(r["l_error"].is_null(), "{}", r["l_error"]);
    assert!(r.get("shift").is_none_or(Value::is_null), "{r}");
    assert!(r["m_error"].as_f64().unwrap() < 0.1, "{r}");
    let last = r["snapshots"].as_array().unwrap().last().unwrap().clone();
    let note = last["notes"]["l_error"].as_str().expect("a note");
    assert!(note.contains("1e-8 of its initial peak"), "{note}");
    assert!(last["notes"]["shift"].is_string(), "{last}");
    // At 0.3 s the pulse is still there: measured as ever.
    let r = stdout_json(&cspm(
        &[
            "run",
            "--case",
            "absorbing",
            "--dx",
            "0.1",
            "--t-end",
            "0.3",
        ],
        &[],
    ));
    assert!(r["l_error"].as_f64().unwrap() > 0.0, "{r}");
    assert!(r["shift"].is_number(), "{r}");
}

#[test]
fn the_courant_number_run_reads_without_float_noise() {
    // dt shrinks so that t_end is a whole number of steps: c0 dt / dx was
    // 0.09999999999999999 here.
    let r = stdout_json(&cspm(
        &["run", "--case", "pulse", "--dx", "0.1", "--t-end", "0.01"],
        &[],
    ));
    assert_eq!(r["cfl"], 0.1, "{}", r["cfl"]);
    assert_eq!(r["cfl_requested"], 0.1);
}

#[test]
fn client_commands_print_tables_with_table_and_json_otherwise() {
    let dir = tempfile::tempdir().unwrap();
    let server = common::Server::start(&dir.path().join("tables.db"), &[]);
    let id = common::submit(
        &server,
        &json!({"name": "tables", "case": "pulse", "grid": {"dx": [0.1, 0.2], "t_end": [0.01]}}),
    );
    common::wait_finished(&server, id);
    let env = [("CSPM_URL", server.url.as_str())];
    let id = id.to_string();
    let text = |args: &[&str]| {
        let out = cspm(args, &env);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
        String::from_utf8(out.stdout).unwrap()
    };
    let table = text(&["sweep", "results", &id, "--table"]);
    let mut lines = table.lines();
    let header = lines.next().unwrap();
    for column in ["job", "params", "status", "l_error", "wall_s", "reused"] {
        assert!(header.contains(column), "{header}");
    }
    assert_eq!(
        lines.filter(|l| l.contains("succeeded")).count(),
        2,
        "{table}"
    );
    let list = text(&["sweep", "list", "--table"]);
    assert!(list.lines().next().unwrap().contains("progress"), "{list}");
    assert!(
        list.contains("tables") && list.contains("finished"),
        "{list}"
    );
    let stability = text(&["sweep", "stability", &id, "--table"]);
    assert!(stability.starts_with("key numerics.cfl"), "{stability}");
    // Commands that answer one object: `field value` lines, nested values
    // that would not fit summarised.
    let status = text(&["sweep", "status", &id, "--table"]);
    assert!(serde_json::from_str::<Value>(&status).is_err(), "{status}");
    assert!(
        status
            .lines()
            .any(|l| l.starts_with("id ") && l.trim_end().ends_with(&id)),
        "{status}"
    );
    let job = text(&["sweep", "job", "1", "--table"]);
    assert!(job.lines().any(|l| l.starts_with("status ")), "{job}");
    assert!(job.contains("--json prints the whole answer"), "{job}");
    // Piped without --table: the JSON, as scripts read it; --json says so outright.
    for args in [
        &["sweep", "results", &id][..],
        &["sweep", "list", "--json"][..],
        &["sweep", "status", &id][..],
        &["sweep", "job", "1", "--json"][..],
    ] {
        let body: Value = serde_json::from_str(&text(args)).unwrap();
        assert!(body.is_object(), "{args:?}");
    }
}
