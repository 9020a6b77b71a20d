//! Load test of `cspm serve` on 127.0.0.1: 50 concurrent clients for 30 s, each
//! submitting small sweeps (two cheap `pulse` points) and polling their status and
//! the sweep list, while two workers run the jobs. Asserts zero 5xx, zero transport
//! errors, zero "database is locked", and no lost submission: every 201 has its jobs,
//! right after the answer (over the API) and at the end (in the database file).
//! Prints requests per second and p50/p99 latency per kind (BENCHMARKS.md lists the
//! figures; `cargo test --release -p cspm --test cspm load:: -- --nocapture` shows them).
//!
//! `CSPM_LOAD_SECONDS` shortens the run for local iteration; CI uses the 30 s.

use crate::common;

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::{db_check, jobs_per_sweep, Server};
use serde_json::{json, Value};

const CLIENTS: usize = 50;

/// What one request did.
struct Sample {
    kind: &'static str,
    status: u16,
    latency: Duration,
}

/// Per client: samples, the submissions answered 201 (sweep id, jobs), and what went
/// wrong.
#[derive(Default)]
struct ClientLog {
    samples: Vec<Sample>,
    created: Vec<(i64, i64)>,
    problems: Vec<String>,
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    if sorted.is_empty() {
        return Duration::ZERO;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

fn client_loop(base: String, stop_at: Instant, counter: Arc<AtomicU64>) -> ClientLog {
    let http = common::http_with_timeout(Duration::from_secs(60));
    let mut log = ClientLog::default();
    // `request` sends when called: its latency is the call's and the body's reading.
    let send = |log: &mut ClientLog,
                kind: &'static str,
                request: &dyn Fn() -> Result<ureq::http::Response<ureq::Body>, ureq::Error>|
     -> Option<(u16, String)> {
        let start = Instant::now();
        match common::try_reply(request()).map(|r| (r.status, r.text)) {
            Ok((status, text)) => {
                log.samples.push(Sample {
                    kind,
                    status,
                    latency: start.elapsed(),
                });
                if text.contains("database is locked") {
                    log.problems
                        .push(format!("{kind}: database is locked: {text}"));
                }
                Some((status, text))
            }
            Err(e) => {
                log.problems.push(format!("{kind}: transport error: {e}"));
                None
            }
        }
    };
    while Instant::now() < stop_at {
        // A t_end of its own per submission, so every job is new work rather than a
        // reused result.
        let k = counter.fetch_add(1, Ordering::Relaxed);
        let t_end = 0.002 + 1e-9 * k as f64;
        let body = json!({"name": format!("load {k}"), "case": "pulse",
            "scene": {"numerics": {"t_end": t_end}, "output": {"times": [t_end]}},
            "grid": {"dx": [0.1], "cfl": [0.1, 0.2]}});
        let Some((status, text)) = send(&mut log, "submit", &|| {
            http.post(format!("{base}/v1/sweeps"))
                .header("content-type", "application/json")
                .send(body.to_string())
        }) else {
            continue;
        };
        if status != 201 {
            log.problems.push(format!("submit: {status} {text}"));
            continue;
        }
        let created: Value = serde_json::from_str(&text).unwrap();
        let (id, jobs) = (
            created["id"].as_i64().unwrap(),
            created["jobs"].as_i64().unwrap(),
        );
        log.created.push((id, jobs));
        if let Some((status, text)) = send(&mut log, "status", &|| {
            http.get(format!("{base}/v1/sweeps/{id}")).call()
        }) {
            let total = serde_json::from_str::<Value>(&text)
                .ok()
                .and_then(|v| v["total"].as_i64());
            if status != 200 || total != Some(jobs) {
                log.problems.push(format!(
                    "status of sweep {id} right after its 201 ({jobs} jobs): {status} {text}"
                ));
            }
        }
        if let Some((status, text)) = send(&mut log, "list", &|| {
            http.get(format!("{base}/v1/sweeps?limit=20")).call()
        }) {
            if status != 200 {
                log.problems.push(format!("list: {status} {text}"));
            }
        }
    }
    log
}

#[test]
fn fifty_clients_for_thirty_seconds_get_no_5xx_and_lose_no_submission() {
    let seconds: f64 = std::env::var("CSPM_LOAD_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(30.0);
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("load.db");
    // warn: errors (a locked database among them) still reach the log, the
    // per-request info lines do not weigh on the measurement.
    let server = Server::start(&db, &[("RUST_LOG", "warn,cspm=info")]);
    assert!(
        server.url.starts_with("http://127.0.0.1:"),
        "{}",
        server.url
    );

    let counter = Arc::new(AtomicU64::new(0));
    let start = Instant::now();
    let stop_at = start + Duration::from_secs_f64(seconds);
    let clients: Vec<_> = (0..CLIENTS)
        .map(|_| {
            let (base, counter) = (server.url.clone(), Arc::clone(&counter));
            std::thread::spawn(move || client_loop(base, stop_at, counter))
        })
        .collect();
    let logs: Vec<ClientLog> = clients.into_iter().map(|c| c.join().unwrap()).collect();
    let elapsed = start.elapsed().as_secs_f64();

    let samples: Vec<&Sample> = logs.iter().flat_map(|l| &l.samples).collect();
    let created: Vec<(i64, i64)> = logs.iter().flat_map(|l| l.created.clone()).collect();
    let problems: Vec<&String> = logs.iter().flat_map(|l| &l.problems).collect();
    let server_errors = samples.iter().filter(|s| s.status >= 500).count();

    let mut report = format!(
        "load: {CLIENTS} clients, {elapsed:.1} s, {} requests ({:.0} req/s), {} sweeps \
         created with {} jobs, {server_errors} 5xx, {} problems\n",
        samples.len(),
        samples.len() as f64 / elapsed,
        created.len(),
        created.iter().map(|c| c.1).sum::<i64>(),
        problems.len()
    );
    for kind in ["submit", "status", "list", "all"] {
        let mut latencies: Vec<Duration> = samples
            .iter()
            .filter(|s| kind == "all" || s.kind == kind)
            .map(|s| s.latency)
            .collect();
        latencies.sort();
        report += &format!(
            "  {kind:>6}: {:>6} requests, p50 {:>7.2} ms, p99 {:>7.2} ms, max {:>7.2} ms\n",
            latencies.len(),
            percentile(&latencies, 50.0).as_secs_f64() * 1e3,
            percentile(&latencies, 99.0).as_secs_f64() * 1e3,
            latencies.last().copied().unwrap_or_default().as_secs_f64() * 1e3,
        );
    }
    eprintln!("{report}");

    assert!(
        problems.is_empty(),
        "{} problems, first ones: {:#?}",
        problems.len(),
        &problems[..problems.len().min(10)]
    );
    assert_eq!(server_errors, 0);
    assert!(
        samples.iter().all(|s| s.status == 200 || s.status == 201),
        "every answer 200 or 201"
    );
    assert!(!created.is_empty());

    // Nothing lost: the database holds exactly the sweeps that were answered 201,
    // each with its jobs.
    let done = db_check(&db).with_one_current;
    eprintln!(
        "load: the two workers finished {done} of the {} jobs during the run",
        created.iter().map(|c| c.1).sum::<i64>()
    );
    let stored = jobs_per_sweep(&db);
    let expected: std::collections::BTreeMap<i64, i64> = created.iter().copied().collect();
    assert_eq!(expected.len(), created.len(), "sweep ids are unique");
    assert_eq!(stored, expected);

    let log = server.log_text();
    assert!(!log.contains("database is locked"), "{log}");
    assert!(server.stop().success());
}
