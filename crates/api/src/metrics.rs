//! Prometheus metrics (`GET /metrics`, text format 0.0.4), formatted by hand:
//!
//! - `cspm_jobs{status}` (gauge): jobs in each status, over all sweeps, from the database;
//! - `cspm_queue_depth` (gauge): jobs waiting to run;
//! - `cspm_job_run_seconds{outcome}` (histogram): wall time of the job runs of this
//!   process, recorded by [`MeteredExecutor`] around the solver;
//! - `cspm_http_requests_total{method,route,status}` (counter), recorded by
//!   [`track_requests`] with the route template (`/v1/sweeps/{id}`), not the raw path;
//! - `cspm_rejected_requests_total{reason}` (counter): requests refused by a limit or
//!   guard, one series per [`Reason`] (the config key of the limit, or
//!   `unauthorized`, `unavailable`), all present from the start.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

use crate::error::{Reason, Rejected};
use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;
use cspm_queue::{Claimed, ExecOutcome, Executor, JobContext, JobStatus, StatusCounts};

/// Upper bounds of the job run-time buckets, s.
pub const JOB_SECONDS_BUCKETS: [f64; 12] = [
    0.01, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0, 300.0,
];

#[derive(Debug, Clone, Default, PartialEq)]
struct Histogram {
    /// Count per bucket of [`JOB_SECONDS_BUCKETS`] (not cumulative).
    buckets: [u64; JOB_SECONDS_BUCKETS.len()],
    sum: f64,
    count: u64,
}

impl Histogram {
    fn observe(&mut self, v: f64) {
        if let Some(i) = JOB_SECONDS_BUCKETS.iter().position(|&le| v <= le) {
            self.buckets[i] += 1;
        }
        self.sum += v;
        self.count += 1;
    }
}

/// The process's counters. Shared by the router (requests) and the workers (job
/// run times); the job counts and queue depth are read from the database at scrape
/// time.
#[derive(Debug, Default)]
pub struct Metrics {
    /// Requests by (method, route template, status).
    http: Mutex<BTreeMap<(String, String, u16), u64>>,
    /// Job run times by outcome.
    jobs: Mutex<BTreeMap<&'static str, Histogram>>,
    /// Refused requests by reason.
    rejected: Mutex<BTreeMap<Reason, u64>>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic while holding the lock cannot leave a counter half-written.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Metrics {
    /// Counts one answered request.
    pub fn observe_request(&self, method: &str, route: &str, status: u16) {
        *lock(&self.http)
            .entry((method.to_string(), route.to_string(), status))
            .or_insert(0) += 1;
    }

    /// Counts one request refused for `reason`.
    pub fn observe_rejection(&self, reason: Reason) {
        *lock(&self.rejected).entry(reason).or_insert(0) += 1;
    }

    /// Records one job run of `seconds` that ended with `outcome` (`succeeded`,
    /// `diverged`, `failed`, `cancelled`).
    pub fn observe_job(&self, outcome: &'static str, seconds: f64) {
        lock(&self.jobs)
            .entry(outcome)
            .or_default()
            .observe(seconds);
    }

    /// The Prometheus text: the stored job counts and queue depth given, then this
    /// process's histograms and counters.
    pub fn render(&self, counts: &StatusCounts, queue_depth: i64) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "# HELP cspm_jobs Jobs in each status, over all sweeps."
        );
        let _ = writeln!(out, "# TYPE cspm_jobs gauge");
        for status in JobStatus::ALL {
            let _ = writeln!(
                out,
                "cspm_jobs{{status=\"{}\"}} {}",
                status.as_str(),
                counts.get(status)
            );
        }
        let _ = writeln!(out, "# HELP cspm_queue_depth Jobs waiting to run.");
        let _ = writeln!(out, "# TYPE cspm_queue_depth gauge");
        let _ = writeln!(out, "cspm_queue_depth {queue_depth}");

        let _ = writeln!(
            out,
            "# HELP cspm_job_run_seconds Wall time of the job runs of this process, by outcome."
        );
        let _ = writeln!(out, "# TYPE cspm_job_run_seconds histogram");
        for (outcome, h) in lock(&self.jobs).iter() {
            let mut cumulative = 0;
            for (le, n) in JOB_SECONDS_BUCKETS.iter().zip(h.buckets) {
                cumulative += n;
                let _ = writeln!(
                    out,
                    "cspm_job_run_seconds_bucket{{outcome=\"{outcome}\",le=\"{le}\"}} {cumulative}"
                );
            }
            let _ = writeln!(
                out,
                "cspm_job_run_seconds_bucket{{outcome=\"{outcome}\",le=\"+Inf\"}} {}",
                h.count
            );
            let _ = writeln!(
                out,
                "cspm_job_run_seconds_sum{{outcome=\"{outcome}\"}} {}",
                h.sum
            );
            let _ = writeln!(
                out,
                "cspm_job_run_seconds_count{{outcome=\"{outcome}\"}} {}",
                h.count
            );
        }

        let _ = writeln!(
            out,
            "# HELP cspm_http_requests_total HTTP requests answered, by method, route and status."
        );
        let _ = writeln!(out, "# TYPE cspm_http_requests_total counter");
        for ((method, route, status), n) in lock(&self.http).iter() {
            let _ = writeln!(
                out,
                "cspm_http_requests_total{{method=\"{}\",route=\"{}\",status=\"{status}\"}} {n}",
                label(method),
                label(route)
            );
        }

        let _ = writeln!(
            out,
            "# HELP cspm_rejected_requests_total Requests refused by a limit, the token check \
             or an unavailable database, by reason."
        );
        let _ = writeln!(out, "# TYPE cspm_rejected_requests_total counter");
        let rejected = lock(&self.rejected);
        for reason in Reason::all() {
            let _ = writeln!(
                out,
                "cspm_rejected_requests_total{{reason=\"{}\"}} {}",
                reason.as_str(),
                rejected.get(&reason).copied().unwrap_or(0)
            );
        }
        out
    }
}

/// A label value with `\`, `"` and line breaks escaped.
fn label(v: &str) -> String {
    v.replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

/// Middleware: counts every request by method, route template and status. Paths that
/// match no route count as `unmatched`, so random paths cannot grow the label set.
pub async fn track_requests(
    State(metrics): State<Arc<Metrics>>,
    request: Request,
    next: Next,
) -> Response {
    let method = request.method().as_str().to_string();
    let route = request
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |p| p.as_str().to_string());
    let response = next.run(request).await;
    metrics.observe_request(&method, &route, response.status().as_u16());
    if let Some(Rejected(reason)) = response.extensions().get::<Rejected>() {
        metrics.observe_rejection(*reason);
    }
    response
}

/// An [`Executor`] that records each run's wall time in [`Metrics`] by outcome.
#[derive(Debug)]
pub struct MeteredExecutor<E> {
    inner: E,
    metrics: Arc<Metrics>,
}

impl<E> MeteredExecutor<E> {
    /// Wraps `inner`, recording into `metrics`.
    pub fn new(inner: E, metrics: Arc<Metrics>) -> Self {
        MeteredExecutor { inner, metrics }
    }
}

impl<E: Executor> Executor for MeteredExecutor<E> {
    fn execute(&self, job: &Claimed, ctx: &JobContext) -> ExecOutcome {
        let start = Instant::now();
        let out = self.inner.execute(job, ctx);
        let outcome = match &out {
            ExecOutcome::Done(o) | ExecOutcome::Chained { outcome: o, .. } => o.status.as_str(),
            ExecOutcome::Cancelled => "cancelled",
            ExecOutcome::Failed { .. } => "failed",
        };
        self.metrics
            .observe_job(outcome, start.elapsed().as_secs_f64());
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_buckets_are_cumulative() {
        let m = Metrics::default();
        for s in [0.005, 0.2, 0.2, 7.0, 1000.0] {
            m.observe_job("succeeded", s);
        }
        m.observe_request("GET", "/v1/sweeps/{id}", 200);
        m.observe_request("GET", "/v1/sweeps/{id}", 200);
        let max_particles = Reason::Limit(cspm_solver::scene::Limit::MaxParticles);
        m.observe_rejection(max_particles);
        m.observe_rejection(max_particles);
        let text = m.render(&StatusCounts::default(), 4);
        for line in [
            "cspm_job_run_seconds_bucket{outcome=\"succeeded\",le=\"0.01\"} 1",
            "cspm_job_run_seconds_bucket{outcome=\"succeeded\",le=\"0.25\"} 3",
            "cspm_job_run_seconds_bucket{outcome=\"succeeded\",le=\"10\"} 4",
            "cspm_job_run_seconds_bucket{outcome=\"succeeded\",le=\"300\"} 4",
            "cspm_job_run_seconds_bucket{outcome=\"succeeded\",le=\"+Inf\"} 5",
            "cspm_job_run_seconds_count{outcome=\"succeeded\"} 5",
            "cspm_http_requests_total{method=\"GET\",route=\"/v1/sweeps/{id}\",status=\"200\"} 2",
            "cspm_queue_depth 4",
            "cspm_jobs{status=\"queued\"} 0",
            "cspm_rejected_requests_total{reason=\"max_particles\"} 2",
            "cspm_rejected_requests_total{reason=\"unauthorized\"} 0",
        ] {
            assert!(text.lines().any(|l| l == line), "missing {line} in\n{text}");
        }
    }

    #[test]
    fn label_values_are_escaped() {
        assert_eq!(label("a\"b\\c\nd"), "a\\\"b\\\\c\\nd");
    }
}
