//! End-to-end on PostgreSQL: one `cspm serve --no-workers` API process and three
//! `cspm worker` processes, all on one database over TCP on 127.0.0.1, run a sweep of
//! 100 short jobs while one worker is SIGKILLed holding a job. Its job is rescued when
//! its lease expires and run again elsewhere; at the end every job has exactly one
//! current result, and the results equal those of an uninterrupted run of the same
//! sweep on SQLite (`cspm sweep run`).
//!
//! Needs `CSPM_TEST_POSTGRES_URL` (a `postgres://` URL on 127.0.0.1; `.ci/run` starts a
//! server and sets it); without it the test prints a notice and passes without running,
//! except under CI (`CI` set), where it fails.

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use sqlx::{Connection, PgConnection, Row};

fn cspm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cspm"))
}

/// A child process, killed when dropped (a failing test leaves none behind).
struct Proc(Child);

impl Drop for Proc {
    fn drop(&mut self) {
        if self.0.try_wait().ok().flatten().is_none() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

/// Spawns `cspm ARGS` with fast heartbeats and a short lease, returning the process
/// and the first stderr line containing `needle`.
fn spawn_waiting_for(args: &[&str], needle: &'static str) -> (Proc, String) {
    let mut child = cspm()
        .args(args)
        .env("RUST_LOG", "info")
        .env("CSPM_WORKERS_LEASE_S", "1.5")
        .env("CSPM_WORKERS_HEARTBEAT_S", "0.2")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cspm starts");
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if line.contains(needle) {
                let _ = tx.send(line.clone());
            }
        }
    });
    let line = rx
        .recv_timeout(Duration::from_secs(30))
        .unwrap_or_else(|_| panic!("cspm {args:?}: no `{needle}` line"));
    (Proc(child), line)
}

fn signal(proc: &Proc, sig: &str) {
    let pid = proc.0.id().to_string();
    assert!(Command::new("kill")
        .args([sig, &pid])
        .status()
        .unwrap()
        .success());
}

/// A schema of its own on the test server, and a URL whose connections use it.
async fn fresh_schema(url: &str) -> String {
    let schema = format!("e2e_{}", std::process::id());
    let mut conn = PgConnection::connect(url).await.unwrap();
    sqlx::raw_sql(sqlx::AssertSqlSafe(format!(
        "DROP SCHEMA IF EXISTS {schema} CASCADE; CREATE SCHEMA {schema}"
    )))
    .execute(&mut conn)
    .await
    .unwrap();
    let sep = if url.contains('?') { '&' } else { '?' };
    format!("{url}{sep}options=-c%20search_path%3D{schema}")
}

fn http() -> reqwest::blocking::Client {
    reqwest::blocking::Client::builder()
        .no_proxy()
        .timeout(Duration::from_secs(30))
        .build()
        .unwrap()
}

fn get_json(url: &str) -> Value {
    let r = http().get(url).send().unwrap();
    assert_eq!(r.status().as_u16(), 200, "GET {url}");
    serde_json::from_str(&r.text().unwrap()).unwrap()
}

/// 25 CFL numbers x 2 methods x 2 smoothing lengths = 100 points of the pulse at dx
/// 0.1: a few to a few tens of milliseconds each, some of them diverging.
fn sweep_body() -> Value {
    let cfl: Vec<f64> = (0..25).map(|i| 0.05 + 0.02 * f64::from(i)).collect();
    json!({
        "name": "distributed e2e", "case": "pulse",
        "scene": {"numerics": {"dx": 0.1}},
        "grid": {"cfl": cfl, "method": ["cspm", "sph"], "h_ratio": [1.3, 1.45]}
    })
}

/// The jobs whose worker-id prefix is `owner` and that are running right now.
async fn running_jobs_of(conn: &mut PgConnection, owner: &str) -> Vec<i64> {
    sqlx::query_scalar("SELECT id FROM jobs WHERE status = 'running' AND lease_owner LIKE $1")
        .bind(format!("{owner}-%"))
        .fetch_all(conn)
        .await
        .unwrap()
}

#[test]
fn three_workers_on_postgres_one_killed_every_job_has_one_result() {
    let Ok(base_url) = std::env::var("CSPM_TEST_POSTGRES_URL") else {
        // CI starts a server and sets the URL: there a missing one is a failure,
        // not a test that passes without running.
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must set CSPM_TEST_POSTGRES_URL (.ci/run starts PostgreSQL)"
        );
        // Past libtest's capture (which only sees `eprintln!`), so it shows.
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "skipped: tests/distributed.rs needs CSPM_TEST_POSTGRES_URL (a postgres:// URL)"
        );
        return;
    };
    let rt = tokio::runtime::Runtime::new().unwrap();
    let url = rt.block_on(fresh_schema(&base_url));
    let mut db = rt.block_on(PgConnection::connect(&url)).unwrap();

    let (_api, line) = spawn_waiting_for(
        &["serve", "--no-workers", "--port", "0", "--database", &url],
        "listening on http://",
    );
    let api = line[line.find("http://").unwrap()..]
        .split_whitespace()
        .next()
        .unwrap()
        .to_string();
    let mut workers: Vec<(Proc, String)> = (0..3)
        .map(|_| {
            let (proc, line) = spawn_waiting_for(
                &["worker", "--workers", "1", "--database", &url],
                "workers started",
            );
            // The log names the worker-id prefix: `id=HOST-PID`.
            let id = line[line.find(" id=").unwrap() + 4..]
                .split_whitespace()
                .next()
                .unwrap()
                .to_string();
            (proc, id)
        })
        .collect();
    assert!(
        line.contains("workers=0"),
        "the API runs no workers: {line}"
    );

    let r = http()
        .post(format!("{api}/v1/sweeps"))
        .header("content-type", "application/json")
        .body(sweep_body().to_string())
        .send()
        .unwrap();
    assert_eq!(r.status().as_u16(), 201);
    let created: Value = serde_json::from_str(&r.text().unwrap()).unwrap();
    let (sweep_id, total) = (
        created["id"].as_i64().unwrap(),
        created["jobs"].as_i64().unwrap(),
    );
    assert!(total >= 100, "{created}");

    // Once some jobs are done, freeze the first worker (SIGSTOP) until it is caught
    // holding a job, then SIGKILL it: what it held stays `running` under its name.
    let (victim, victim_id) = workers.remove(0);
    let deadline = Instant::now() + Duration::from_secs(60);
    while get_json(&format!("{api}/v1/sweeps/{sweep_id}"))["counts"]["succeeded"]
        .as_i64()
        .unwrap()
        < 10
    {
        assert!(Instant::now() < deadline, "no progress");
        std::thread::sleep(Duration::from_millis(10));
    }
    let orphaned = loop {
        assert!(Instant::now() < deadline, "the worker never held a job");
        signal(&victim, "-STOP");
        let held = rt.block_on(running_jobs_of(&mut db, &victim_id));
        if !held.is_empty() {
            signal(&victim, "-KILL");
            break held;
        }
        signal(&victim, "-CONT");
        std::thread::sleep(Duration::from_millis(3));
    };
    drop(victim);

    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        let status = get_json(&format!("{api}/v1/sweeps/{sweep_id}"));
        if status["finished"] == json!(true) {
            break status;
        }
        assert!(Instant::now() < deadline, "not finished: {status}");
        std::thread::sleep(Duration::from_millis(50));
    };
    let counts = &status["counts"];
    let done = counts["succeeded"].as_i64().unwrap() + counts["diverged"].as_i64().unwrap();
    assert_eq!(done, total, "every job succeeded or diverged: {status}");

    // Exactly one current result per job, checked in the database itself.
    let per_job: Vec<(i64, i64)> = rt
        .block_on(
            sqlx::query_as(
                "SELECT job_id, COUNT(*) FROM results WHERE current = 1 GROUP BY job_id",
            )
            .fetch_all(&mut db),
        )
        .unwrap();
    assert_eq!(
        per_job.len() as i64,
        total,
        "a current result for every job"
    );
    assert!(per_job.iter().all(|(_, n)| *n == 1), "{per_job:?}");

    // The killed worker's job was rescued (its attempt expired) and finished by another.
    for job in &orphaned {
        let rows = rt
            .block_on(
                sqlx::query(
                    "SELECT worker, outcome FROM attempts WHERE job_id = $1 ORDER BY attempt",
                )
                .bind(job)
                .fetch_all(&mut db),
            )
            .unwrap();
        let attempts: Vec<(String, Option<String>)> =
            rows.iter().map(|r| (r.get(0), r.get(1))).collect();
        assert!(attempts.len() >= 2, "job {job}: {attempts:?}");
        assert!(attempts[0].0.starts_with(&victim_id), "{attempts:?}");
        assert_eq!(
            attempts[0].1.as_deref(),
            Some("lease-expired"),
            "{attempts:?}"
        );
        let last = attempts.last().unwrap();
        assert!(!last.0.starts_with(&victim_id), "{attempts:?}");
        assert!(
            matches!(last.1.as_deref(), Some("succeeded" | "diverged")),
            "{attempts:?}"
        );
    }

    // The same sweep, uninterrupted, in-process on SQLite: the same results.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sweep.json");
    std::fs::write(&file, sweep_body().to_string()).unwrap();
    let out = cspm()
        .args([
            "sweep",
            "run",
            file.to_str().unwrap(),
            "--json",
            "--database",
        ])
        .arg(dir.path().join("reference.db"))
        .stderr(Stdio::null())
        .output()
        .unwrap();
    assert!(out.status.success());
    let reference: Value = serde_json::from_slice(&out.stdout).unwrap();
    let key = |row: &Value| row["params"].to_string();
    let expected: HashMap<String, &Value> = reference["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|row| (key(row), row))
        .collect();
    let results = get_json(&format!("{api}/v1/sweeps/{sweep_id}/results"));
    let rows = results["results"].as_array().unwrap();
    assert_eq!(rows.len() as i64, total);
    assert_eq!(expected.len(), rows.len());
    for row in rows {
        let want = expected[&key(row)];
        for field in ["status", "l_error", "m_error", "steps", "particles"] {
            assert_eq!(row[field], want[field], "{field} of {}", row["params"]);
        }
    }

    for (worker, _) in &workers {
        signal(worker, "-TERM");
    }
    for (mut worker, _) in workers {
        assert!(
            worker.0.wait().unwrap().success(),
            "a worker stops cleanly on SIGTERM"
        );
    }
}
