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

use crate::common;

use std::collections::HashMap;
use std::time::{Duration, Instant};

use common::{get_json, post_json, results, sweep_run_json, wait_for, Process, Server};
use serde_json::{json, Value};
use sqlx::{Connection, PgConnection, Row};

/// Fast heartbeats (the default of [`common::spawn`]) and a short lease, for the API
/// and the workers.
const ENV: [(&str, &str); 1] = [("CSPM_WORKERS_LEASE_S", "1.5")];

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

    let api = Server::start_with(
        [
            "serve",
            "--no-workers",
            "--port",
            "0",
            "--database",
            url.as_str(),
        ],
        &ENV,
    );
    let mut workers: Vec<(Process, String)> = (0..3)
        .map(|_| {
            let (proc, line) = Process::start(
                ["worker", "--workers", "1", "--database", url.as_str()],
                &ENV,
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
        api.listening.contains("workers=0"),
        "the API runs no workers: {}",
        api.listening
    );

    let (status, created) = post_json(&api.url("/v1/sweeps"), &sweep_body());
    assert_eq!(status, 201);
    let (sweep_id, total) = (
        created["id"].as_i64().unwrap(),
        created["jobs"].as_i64().unwrap(),
    );
    assert!(total >= 100, "{created}");

    // Once some jobs are done, freeze the first worker (SIGSTOP) until it is caught
    // holding a job, then SIGKILL it: what it held stays `running` under its name.
    let (victim, victim_id) = workers.remove(0);
    let deadline = Instant::now() + Duration::from_secs(60);
    while get_json(&api.url(&format!("/v1/sweeps/{sweep_id}")))["counts"]["succeeded"]
        .as_i64()
        .unwrap()
        < 10
    {
        assert!(Instant::now() < deadline, "no progress");
        std::thread::sleep(Duration::from_millis(10));
    }
    let orphaned = loop {
        assert!(Instant::now() < deadline, "the worker never held a job");
        victim.signal("-STOP");
        // A COMMIT the worker sent just before it stopped still lands on the
        // server: let it, so that a job read as held is not finished after all.
        std::thread::sleep(Duration::from_millis(100));
        let held = rt.block_on(running_jobs_of(&mut db, &victim_id));
        if !held.is_empty() {
            victim.signal("-KILL");
            break held;
        }
        victim.signal("-CONT");
        std::thread::sleep(Duration::from_millis(3));
    };
    drop(victim);

    let status = wait_for(&api, sweep_id, Duration::from_secs(120), |s| {
        s["finished"] == json!(true)
    });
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
    let reference = sweep_run_json(&file, &dir.path().join("reference.db"));
    let key = |row: &Value| row["params"].to_string();
    let expected: HashMap<String, &Value> = reference["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|row| (key(row), row))
        .collect();
    let rows = results(&api, sweep_id);
    assert_eq!(rows.len() as i64, total);
    assert_eq!(expected.len(), rows.len());
    for row in &rows {
        let want = expected[&key(row)];
        for field in ["status", "l_error", "m_error", "steps", "particles"] {
            assert_eq!(row[field], want[field], "{field} of {}", row["params"]);
        }
    }

    for (worker, _) in workers {
        assert!(worker.stop().success(), "a worker stops cleanly on SIGTERM");
    }
}
