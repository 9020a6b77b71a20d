//! Helpers the end-to-end tests share: the real `cspm serve` on a free port
//! ([`Server`], the address read from its `listening on` log line) and any other `cspm`
//! process ([`Process`]), HTTP calls, a seeded random generator, and a look into the
//! SQLite file ([`db_check`]).
//!
//! Each test module uses some of them only.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde_json::Value;

/// The binary under test.
pub fn cspm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cspm"))
}

/// What a process wrote to stderr, line by line.
pub type Log = Arc<Mutex<Vec<String>>>;

/// Spawns `cspm ARGS` with `RUST_LOG=info` and fast heartbeats, plus the given
/// `CSPM_...` settings (which may override those), and collects its stderr. Returns the
/// child, its log and a channel that receives every line containing `ready`.
pub fn spawn(
    args: impl IntoIterator<Item = impl AsRef<OsStr>>,
    env: &[(&str, &str)],
    ready: &'static str,
) -> (Child, Log, mpsc::Receiver<String>) {
    let mut child = cspm()
        .args(args)
        .env("RUST_LOG", "info")
        .env("CSPM_WORKERS_HEARTBEAT_S", "0.2")
        .envs(env.iter().copied())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cspm starts");
    let stderr = child.stderr.take().unwrap();
    let log = Arc::new(Mutex::new(Vec::new()));
    let (tx, rx) = mpsc::channel();
    let lines = Arc::clone(&log);
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if line.contains(ready) {
                let _ = tx.send(line.clone());
            }
            lines.lock().unwrap().push(line);
        }
    });
    (child, log, rx)
}

/// Spawns `cspm serve --port 0 --workers 2` on `db` (see [`spawn`]); the channel
/// receives its `listening on` line.
pub fn spawn_serve(db: &Path, env: &[(&str, &str)]) -> (Child, Log, mpsc::Receiver<String>) {
    spawn(serve_args(db), env, LISTENING)
}

/// `serve --port 0 --workers 2 --database DB`.
fn serve_args(db: &Path) -> Vec<&OsStr> {
    let mut args = ["serve", "--port", "0", "--workers", "2", "--database"]
        .map(OsStr::new)
        .to_vec();
    args.push(db.as_os_str());
    args
}

/// The log line of `cspm serve` that names its address.
const LISTENING: &str = "listening on http://";

/// A running `cspm` process, killed when dropped (a failing test leaves none behind).
pub struct Process {
    child: Child,
    log: Log,
}

impl Process {
    /// Starts `cspm ARGS` (see [`spawn`]) and waits (at most 30 s) for a stderr line
    /// containing `ready`, which it returns.
    pub fn start(
        args: impl IntoIterator<Item = impl AsRef<OsStr>>,
        env: &[(&str, &str)],
        ready: &'static str,
    ) -> (Process, String) {
        let (child, log, rx) = spawn(args, env, ready);
        let process = Process { child, log };
        match rx.recv_timeout(Duration::from_secs(30)) {
            Ok(line) => (process, line),
            Err(_) => {
                let log = Arc::clone(&process.log);
                process.kill();
                // Give the reader thread a moment to collect the last lines.
                std::thread::sleep(Duration::from_millis(100));
                panic!("no `{ready}` line: {:?}", log.lock().unwrap());
            }
        }
    }

    /// Sends `sig` (`-STOP`, `-CONT`, `-TERM`, `-KILL`, ...) with `kill`.
    pub fn signal(&self, sig: &str) {
        let pid = self.child.id().to_string();
        assert!(Command::new("kill")
            .args([sig, &pid])
            .status()
            .unwrap()
            .success());
    }

    /// SIGTERM, then waits (at most 30 s) for a graceful exit.
    pub fn stop(mut self) -> ExitStatus {
        self.signal("-TERM");
        let start = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status;
            }
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "cspm did not stop within 30 s of SIGTERM"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Whether the process is still running.
    pub fn is_running(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    /// SIGKILL: no chance to clean up.
    pub fn kill(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Everything the process wrote to stderr so far.
    pub fn log_text(&self) -> String {
        self.log.lock().unwrap().join("\n")
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// A running `cspm serve`.
pub struct Server {
    process: Process,
    /// Base URL, `http://127.0.0.1:PORT`.
    pub url: String,
    /// Its `listening on` log line (which also names the backend and the workers).
    pub listening: String,
}

impl Server {
    /// Starts `cspm serve --port 0 --workers 2` on `db` (see [`spawn`]) and waits for
    /// its `listening on` line.
    pub fn start(db: &Path, env: &[(&str, &str)]) -> Server {
        Server::start_with(serve_args(db), env)
    }

    /// Starts `cspm ARGS`, a `serve` command line of the caller's, and waits for its
    /// `listening on` line.
    pub fn start_with(
        args: impl IntoIterator<Item = impl AsRef<OsStr>>,
        env: &[(&str, &str)],
    ) -> Server {
        let (process, listening) = Process::start(args, env, LISTENING);
        let url = listening[listening.find(LISTENING).unwrap() + "listening on ".len()..]
            .split_whitespace()
            .next()
            .unwrap()
            .to_string();
        Server {
            process,
            url,
            listening,
        }
    }

    /// `path` under the server's base URL.
    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.url)
    }

    /// SIGTERM, then waits (at most 30 s) for a graceful exit.
    pub fn stop(self) -> ExitStatus {
        self.process.stop()
    }

    /// Whether the process is still running.
    pub fn is_running(&mut self) -> bool {
        self.process.is_running()
    }

    /// SIGKILL: no chance to clean up.
    pub fn kill(self) {
        self.process.kill()
    }

    /// Everything the server wrote to stderr so far.
    pub fn log_text(&self) -> String {
        self.process.log_text()
    }
}

/// A blocking client that talks to the server directly (no proxy from the
/// environment), and takes a 4xx or 5xx as an answer, not an error.
pub fn http() -> ureq::Agent {
    http_with_timeout(Duration::from_secs(30))
}

/// [`http`] with another timeout for the whole of each request.
pub fn http_with_timeout(timeout: Duration) -> ureq::Agent {
    ureq::Agent::config_builder()
        .proxy(None)
        .timeout_global(Some(timeout))
        .http_status_as_error(false)
        .build()
        .new_agent()
}

/// An answer: its status, headers and body.
pub struct Reply {
    pub status: u16,
    pub headers: ureq::http::HeaderMap,
    pub text: String,
}

impl Reply {
    /// The body as JSON.
    pub fn json(&self) -> Value {
        serde_json::from_str(&self.text)
            .unwrap_or_else(|e| panic!("not JSON ({e}), status {}: {}", self.status, self.text))
    }

    /// A header's value, "" without it.
    pub fn header(&self, name: &str) -> &str {
        self.headers
            .get(name)
            .map(|v| v.to_str().unwrap())
            .unwrap_or_default()
    }
}

/// The answer to a request sent with [`http`]'s agent (`.call()` or `.send(body)`),
/// body read whole, or the transport error.
pub fn try_reply(
    response: Result<ureq::http::Response<ureq::Body>, ureq::Error>,
) -> Result<Reply, ureq::Error> {
    let mut response = response?;
    let text = response
        .body_mut()
        .with_config()
        .limit(u64::MAX)
        .read_to_string()?;
    Ok(Reply {
        status: response.status().as_u16(),
        headers: response.headers().clone(),
        text,
    })
}

/// [`try_reply`], which must reach the server.
pub fn reply(response: Result<ureq::http::Response<ureq::Body>, ureq::Error>) -> Reply {
    try_reply(response).unwrap()
}

/// POST a JSON body (with [`http`]'s agent): the answer.
pub fn post(url: &str, body: &Value) -> Reply {
    reply(
        http()
            .post(url)
            .header("content-type", "application/json")
            .send(body.to_string()),
    )
}

/// GET: status and body text.
pub fn get(url: &str) -> (u16, String) {
    let r = reply(http().get(url).call());
    (r.status, r.text)
}

/// GET, expecting 200 and JSON.
pub fn get_json(url: &str) -> Value {
    let (status, text) = get(url);
    assert_eq!(status, 200, "GET {url}: {text}");
    serde_json::from_str(&text).unwrap()
}

/// POST a JSON body: status and the JSON answer.
pub fn post_json(url: &str, body: &Value) -> (u16, Value) {
    let r = post(url, body);
    (r.status, r.json())
}

/// Submits `body`, expecting 201; returns the sweep id.
pub fn submit(server: &Server, body: &Value) -> i64 {
    let (status, created) = post_json(&server.url("/v1/sweeps"), body);
    assert_eq!(status, 201, "{created}");
    created["id"].as_i64().unwrap()
}

/// Polls the sweep until `done(status)` holds; returns that status.
pub fn wait_for(
    server: &Server,
    id: i64,
    within: Duration,
    done: impl Fn(&Value) -> bool,
) -> Value {
    let start = Instant::now();
    loop {
        let status = get_json(&server.url(&format!("/v1/sweeps/{id}")));
        if done(&status) {
            return status;
        }
        assert!(
            start.elapsed() < within,
            "sweep {id} not there after {within:?}: {status}\n{}",
            server.log_text()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Polls until the sweep has nothing queued or running (at most 180 s).
pub fn wait_finished(server: &Server, id: i64) -> Value {
    wait_for(server, id, Duration::from_secs(180), |s| {
        s["finished"] == true
    })
}

/// The sweep's result rows.
pub fn results(server: &Server, id: i64) -> Vec<Value> {
    get_json(&server.url(&format!("/v1/sweeps/{id}/results")))["results"]
        .as_array()
        .unwrap()
        .clone()
}

/// `cspm sweep run FILE --database DB --json`: the sweep run in-process to the end.
pub fn sweep_run_json(file: &Path, db: &Path) -> Value {
    let out = cspm()
        .args([
            "sweep",
            "run",
            file.to_str().unwrap(),
            "--database",
            db.to_str().unwrap(),
            "--json",
        ])
        .stderr(Stdio::null())
        .output()
        .unwrap();
    assert!(out.status.success());
    serde_json::from_slice(&out.stdout).unwrap()
}

/// What the database file holds, read with sqlx behind the queue's back.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DbCheck {
    /// Rows of `jobs`.
    pub jobs: i64,
    /// Jobs with exactly one current result.
    pub with_one_current: i64,
    /// Jobs with more than one current result (must be 0).
    pub with_several_current: i64,
    /// `PRAGMA integrity_check` (`ok`).
    pub integrity: String,
}

/// Counts jobs and current results in `db` and runs `PRAGMA integrity_check`.
pub fn db_check(db: &Path) -> DbCheck {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        use sqlx::Row;
        let url = format!("sqlite://{}", db.display());
        let pool = sqlx::SqlitePool::connect(&url).await.unwrap();
        let count = |sql: &'static str| {
            let pool = pool.clone();
            async move {
                let n: i64 = sqlx::query(sql).fetch_one(&pool).await.unwrap().get(0);
                n
            }
        };
        let jobs = count("SELECT COUNT(*) FROM jobs").await;
        let with_one_current = count(
            "SELECT COUNT(*) FROM (SELECT job_id FROM results WHERE current = 1 \
             GROUP BY job_id HAVING COUNT(*) = 1)",
        )
        .await;
        let with_several_current = count(
            "SELECT COUNT(*) FROM (SELECT job_id FROM results WHERE current = 1 \
             GROUP BY job_id HAVING COUNT(*) > 1)",
        )
        .await;
        let integrity: String = sqlx::query("PRAGMA integrity_check")
            .fetch_one(&pool)
            .await
            .unwrap()
            .get(0);
        pool.close().await;
        DbCheck {
            jobs,
            with_one_current,
            with_several_current,
            integrity,
        }
    })
}

/// Job counts per sweep id, from the database.
pub fn jobs_per_sweep(db: &Path) -> std::collections::BTreeMap<i64, i64> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        use sqlx::Row;
        let url = format!("sqlite://{}", db.display());
        let pool = sqlx::SqlitePool::connect(&url).await.unwrap();
        let rows = sqlx::query("SELECT sweep_id, COUNT(*) FROM jobs GROUP BY sweep_id")
            .fetch_all(&pool)
            .await
            .unwrap();
        pool.close().await;
        rows.iter().map(|r| (r.get(0), r.get(1))).collect()
    })
}

/// SplitMix64: a small seeded generator, so a failing random schedule can be
/// replayed from its seed.
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn range_f64(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}
