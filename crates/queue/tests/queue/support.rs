//! Helpers: a fresh queue (a SQLite file in a temp dir under `sqlite`, or a fresh
//! PostgreSQL schema under `postgres`), sweeps of fake points, and a fake executor whose results
//! are simple functions of the point's params.

use std::collections::{HashMap, HashSet};
use std::future::Future;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use cspm_queue::{
    Claimed, ExecOutcome, Executor, JobContext, NewJob, NewSweep, Outcome, Queue, QueueOptions,
    ResultStatus, WorkerOptions,
};
use serde_json::{json, Value};
use tempfile::TempDir;
#[cfg(feature = "postgres")]
use tokio::sync::RwLockReadGuard;

/// Options for tests: short backoff so retries happen quickly.
pub fn test_options() -> QueueOptions {
    QueueOptions {
        retry_backoff: Duration::from_millis(20),
        retry_backoff_max: Duration::from_secs(1),
        ..QueueOptions::default()
    }
}

/// What a test's queue lives in; keep it alive as long as the queue.
pub enum TestDb {
    /// A temp dir holding the SQLite file.
    Sqlite(#[allow(dead_code)] TempDir),
    /// A schema of its own in the PostgreSQL database of `CSPM_TEST_POSTGRES_URL`
    /// (left behind: CI's database is thrown away with its cluster), and the test's
    /// share of that database ([`crate::POSTGRES_DATABASE`]).
    #[cfg(feature = "postgres")]
    Postgres(
        #[allow(dead_code)] String,
        #[allow(dead_code)] RwLockReadGuard<'static, ()>,
    ),
}

/// A fresh, empty queue on the backend of this module: a new SQLite file in a temp
/// dir, or a new schema on PostgreSQL. `None` (after a notice on stderr) when the
/// backend is PostgreSQL and `CSPM_TEST_POSTGRES_URL` is unset: the test skips
/// (and fails under CI, `CI` set, which always has the URL).
pub async fn open_queue() -> Option<(TestDb, Queue)> {
    open_queue_with(test_options()).await
}

/// Like [`open_queue`] with explicit options.
pub async fn open_queue_with(options: QueueOptions) -> Option<(TestDb, Queue)> {
    let (db, url) = fresh_database().await?;
    let queue = Queue::open_url(&url, options).await.expect("open queue");
    Some((db, queue))
}

/// A place for a new database on the backend of this module, and the URL that
/// names it for [`Queue::open_url`]: a file path in a new temp dir (SQLite), or a new
/// schema on PostgreSQL. `None` as for [`open_queue`].
pub async fn fresh_database() -> Option<(TestDb, String)> {
    if !super::POSTGRES {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("queue.sqlite");
        let path = path.to_str().expect("a UTF-8 temp dir").to_owned();
        return Some((TestDb::Sqlite(dir), path));
    }
    fresh_postgres_database().await
}

/// [`fresh_database`] on PostgreSQL (the `postgres` module, built with the feature).
#[cfg(not(feature = "postgres"))]
async fn fresh_postgres_database() -> Option<(TestDb, String)> {
    unreachable!("the PostgreSQL tests are built with the `postgres` feature only")
}

/// [`fresh_database`] on PostgreSQL: a new schema of `CSPM_TEST_POSTGRES_URL`'s database.
#[cfg(feature = "postgres")]
async fn fresh_postgres_database() -> Option<(TestDb, String)> {
    let Ok(url) = std::env::var("CSPM_TEST_POSTGRES_URL") else {
        // CI starts a server and sets the URL: there a missing one is a failure, not
        // tests that pass without running.
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must set CSPM_TEST_POSTGRES_URL (.ci/run starts PostgreSQL)"
        );
        // Once per run, and past libtest's capture (which only sees `eprintln!`), so
        // the notice shows in `cargo test`'s output.
        static NOTICE: std::sync::Once = std::sync::Once::new();
        NOTICE.call_once(|| {
            use std::io::Write;
            let _ = writeln!(
                std::io::stderr(),
                "skipped: the PostgreSQL queue tests need CSPM_TEST_POSTGRES_URL (a postgres:// URL)"
            );
        });
        return None;
    };
    Some(fresh_postgres_schema(&url).await)
}

/// A schema no other test uses on the PostgreSQL database `url` names, held (with a
/// share of [`crate::POSTGRES_DATABASE`], taken first) by the [`TestDb`], and the URL
/// that reaches it: see [`create_schema`].
#[cfg(feature = "postgres")]
pub async fn fresh_postgres_schema(url: &str) -> (TestDb, String) {
    let shared = crate::POSTGRES_DATABASE.read().await;
    let (schema, url) = create_schema(url).await;
    (TestDb::Postgres(schema, shared), url)
}

/// Creates a schema no other test uses and returns its name and `url` with the
/// schema as the connection's search path, so the queue's migrations create its tables
/// there: every test starts from an empty database, and tests run in parallel. The URL
/// ends in its `options` parameter, so more `%20-c%20name%3Dvalue` settings may be
/// appended to it. The caller holds [`crate::POSTGRES_DATABASE`], shared or alone.
#[cfg(feature = "postgres")]
pub async fn create_schema(url: &str) -> (String, String) {
    use sqlx::Connection;
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    let schema = format!(
        "t{}_{}_{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed),
        nanos % 1_000_000_000
    );
    let mut conn = sqlx::PgConnection::connect(url)
        .await
        .expect("connect to CSPM_TEST_POSTGRES_URL");
    sqlx::raw_sql(sqlx::AssertSqlSafe(format!("CREATE SCHEMA {schema}")))
        .execute(&mut conn)
        .await
        .expect("create a test schema");
    conn.close().await.ok();
    let sep = if url.contains('?') { '&' } else { '?' };
    let url = format!("{url}{sep}options=-c%20search_path%3D{schema}");
    (schema, url)
}

/// A point with grid value `dx` and an optional behaviour for the fake executor
/// (`"diverge"`, `"retryable"`, `"fatal"`, `"block"`), hashed by `hash`.
pub fn point(dx: f64, behaviour: Option<&str>, hash: &str) -> NewJob {
    let mut params = json!({ "dx": dx });
    if let Some(b) = behaviour {
        params["behaviour"] = json!(b);
    }
    NewJob {
        scene: json!({ "name": "pulse", "numerics": { "dx": dx }, "behaviour": behaviour }),
        params,
        hash: hash.to_owned(),
        chain: None,
    }
}

/// A sweep of `n` plain points with dx = 0.01 * (i + 1) and hashes `{tag}-{i}`.
pub fn plain_sweep(name: &str, n: usize, tag: &str, priority: i64) -> NewSweep {
    NewSweep {
        plan: None,
        max_jobs: None,
        name: name.to_owned(),
        spec: json!({ "name": name, "tag": tag, "n": n }),
        priority,
        jobs: (0..n)
            .map(|i| point(dx_of(i), None, &format!("{tag}-{i}")))
            .collect(),
    }
}

/// A sweep of these jobs, named "s", with an empty spec and priority 0.
pub fn sweep_of(jobs: Vec<NewJob>) -> NewSweep {
    NewSweep {
        plan: None,
        max_jobs: None,
        name: "s".into(),
        spec: json!({}),
        priority: 0,
        jobs,
    }
}

/// The dx of point `i` in a [`plain_sweep`].
pub fn dx_of(i: usize) -> f64 {
    0.01 * (i as f64 + 1.0)
}

/// The outcome the fake executor reports for a point: errors and sizes derived from dx.
pub fn expected_outcome(params: &Value) -> Outcome {
    let dx = params["dx"].as_f64().expect("dx");
    let particles = (1.0 / dx).round() as i64;
    Outcome {
        status: ResultStatus::Succeeded,
        l_error: Some(dx * dx),
        m_error: Some(2.0 * dx),
        wall_s: 0.001,
        steps: 10 * particles,
        particles,
        dx: Some(dx),
        cfl: None,
        probes: Some(json!([{ "x": dx, "t": 0.1, "p": dx * 3.0 }])),
        shift: Some(-dx * dx),
        samples: Some(json!({"t": [0.1], "x": [0.0, 1.0], "p": [[dx, 2.0 * dx]]})),
        report: json!({ "dx": dx, "echo": params }),
    }
}

/// A fake solver. Results are [`expected_outcome`] of the params; `behaviour` in the
/// params makes it diverge, fail, or block until its cancel flag is raised.
#[derive(Default)]
pub struct FakeExecutor {
    /// Every execution: (job id, attempt).
    pub runs: Mutex<Vec<(i64, i64)>>,
    /// Jobs being executed right now.
    running: Mutex<HashSet<i64>>,
    /// Set when the same job was executed twice at once.
    pub overlap: Mutex<bool>,
    /// Jobs whose run saw the cancel flag.
    pub saw_cancel: Mutex<HashSet<i64>>,
    /// Sleep per run, to let runs overlap.
    pub work: Duration,
}

impl FakeExecutor {
    /// A fake that takes `work` per run.
    pub fn with_work(work: Duration) -> Arc<FakeExecutor> {
        Arc::new(FakeExecutor {
            work,
            ..FakeExecutor::default()
        })
    }

    /// How many times each job was executed.
    pub fn runs_per_job(&self) -> HashMap<i64, usize> {
        let mut counts = HashMap::new();
        for (job, _) in self.runs.lock().unwrap().iter() {
            *counts.entry(*job).or_insert(0) += 1;
        }
        counts
    }
}

impl Executor for FakeExecutor {
    fn execute(&self, job: &Claimed, ctx: &JobContext) -> ExecOutcome {
        if !self.running.lock().unwrap().insert(job.job_id) {
            *self.overlap.lock().unwrap() = true;
        }
        self.runs.lock().unwrap().push((job.job_id, job.attempt));
        let outcome = self.run(job, ctx);
        self.running.lock().unwrap().remove(&job.job_id);
        outcome
    }
}

impl FakeExecutor {
    fn run(&self, job: &Claimed, ctx: &JobContext) -> ExecOutcome {
        ctx.set_progress(1, 2);
        std::thread::sleep(self.work);
        match job.params["behaviour"].as_str() {
            Some("diverge") => ExecOutcome::Done(Outcome {
                status: ResultStatus::Diverged,
                l_error: None,
                m_error: None,
                report: json!({ "status": "diverged", "diverged_at_step": 7 }),
                ..expected_outcome(&job.params)
            }),
            Some("retryable") => ExecOutcome::Failed {
                error: format!("transient failure on attempt {}", job.attempt),
                retryable: true,
            },
            Some("fatal") => ExecOutcome::Failed {
                error: "bad scene".into(),
                retryable: false,
            },
            Some("block") => {
                while !ctx.cancel_flag().load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(2));
                }
                self.saw_cancel.lock().unwrap().insert(job.job_id);
                ExecOutcome::Cancelled
            }
            _ => ExecOutcome::Done(expected_outcome(&job.params)),
        }
    }
}

/// Worker options with short intervals for tests.
pub fn fast_workers(workers: usize) -> WorkerOptions {
    WorkerOptions {
        workers,
        lease: Duration::from_secs(5),
        heartbeat: Duration::from_millis(20),
        poll: Duration::from_millis(10),
        worker_id_prefix: "test".into(),
        shutdown_grace: Duration::from_millis(50),
        rescue_every: Duration::from_millis(20),
        only_sweep: None,
    }
}

/// Polls `check` every 5 ms until it returns true, panicking after 10 s.
pub async fn wait_until<F, Fut>(what: &str, mut check: F)
where
    F: FnMut() -> Fut,
    Fut: Future<Output = bool>,
{
    let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
    while !check().await {
        assert!(
            tokio::time::Instant::now() < deadline,
            "timed out waiting until {what}"
        );
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

/// Claims a job for `worker`, polling until one is claimable (e.g. after a backoff);
/// panics after 10 s.
pub async fn claim_eventually(queue: &Queue, worker: &str) -> Claimed {
    let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(c) = queue.claim(worker, Duration::from_secs(30)).await.unwrap() {
            return c;
        }
        assert!(
            tokio::time::Instant::now() < deadline,
            "timed out waiting for a claimable job"
        );
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}
