//! The queries: sweeps with their counts and progress, result rows, one job in full,
//! and metrics. All run on the read-only pool, never on the writer. The SQL is the
//! subset SQLite and PostgreSQL share (`COALESCE(SUM(..))`, not SQLite's `TOTAL`;
//! integers, not booleans, since the `Any` driver decodes a PostgreSQL boolean as no
//! integer).

use serde_json::Value;

use crate::error::Result;
use crate::lifecycle::{from_json, to_canonical_json};
use crate::queue::{from_row, require, Queue, Record};
use crate::types::{
    AttemptOutcome, AttemptRecord, JobDetail, JobStatus, ResultRow, StatusCounts, StoredResult,
    SweepStatus, SweepSummary,
};

/// Per-sweep aggregate columns, shared by the sweep queries.
const SWEEP_AGGREGATES: &str = "
    COUNT(j.id) AS total,
    COUNT(CASE WHEN j.status = 'queued' THEN 1 END) AS queued,
    COUNT(CASE WHEN j.status = 'running' THEN 1 END) AS running,
    COUNT(CASE WHEN j.status = 'succeeded' THEN 1 END) AS succeeded,
    COUNT(CASE WHEN j.status = 'diverged' THEN 1 END) AS diverged,
    COUNT(CASE WHEN j.status = 'failed' THEN 1 END) AS failed,
    COUNT(CASE WHEN j.status = 'cancelled' THEN 1 END) AS cancelled,
    COALESCE(SUM(CASE WHEN j.status = 'running' THEN j.progress END), 0.0) AS running_progress,
    COUNT(CASE WHEN j.reused_from IS NOT NULL THEN 1 END) AS reused";

struct SweepRow {
    id: i64,
    name: String,
    spec: String,
    priority: i64,
    created_at: i64,
    points: i64,
    max_jobs: i64,
    total: i64,
    queued: i64,
    running: i64,
    succeeded: i64,
    diverged: i64,
    failed: i64,
    cancelled: i64,
    running_progress: f64,
    reused: i64,
}
from_row! {
    SweepRow: id, name, spec, priority, created_at, points, max_jobs, total, queued, running,
    succeeded, diverged, failed, cancelled, running_progress, reused
}

impl SweepRow {
    fn counts(&self) -> StatusCounts {
        StatusCounts {
            queued: self.queued,
            running: self.running,
            succeeded: self.succeeded,
            diverged: self.diverged,
            failed: self.failed,
            cancelled: self.cancelled,
        }
    }

    /// Done jobs (succeeded, diverged, failed) plus the running ones' fractions, over
    /// the jobs the sweep can have: while jobs are queued or running that is
    /// [`Self::max_jobs`] (a search's upper bound: its follow-ups are queued as its
    /// runs finish, and over the jobs so far it read 85 % at 45 % of the run), once
    /// none are, the jobs there are. Cancelled ones are finished but not done:
    /// counting them as done put a cancelled sweep at 100 % beside its `cancelled`
    /// count.
    fn progress(&self) -> f64 {
        let finished = self.counts().is_idle();
        let over = if finished {
            self.total
        } else {
            self.max_jobs()
        };
        if over == 0 {
            return 1.0;
        }
        let done = (self.succeeded + self.diverged + self.failed) as f64 + self.running_progress;
        (done / over as f64).clamp(0.0, 1.0)
    }

    /// `max_jobs` as stored, never below the jobs there are (a sweep stored before
    /// the column has 0 there until backfilled).
    fn max_jobs(&self) -> i64 {
        self.max_jobs.max(self.total)
    }
}

struct ResultRowDb {
    job_id: i64,
    ordinal: i64,
    params: String,
    status: String,
    l_error: Option<f64>,
    m_error: Option<f64>,
    wall_s: Option<f64>,
    steps: Option<i64>,
    particles: Option<i64>,
    dx: Option<f64>,
    cfl: Option<f64>,
    probes: Option<String>,
    shift: Option<f64>,
    samples: Option<String>,
    chain: Option<String>,
    attempt: i64,
    reused_from: Option<i64>,
    last_error: Option<String>,
}
from_row! {
    ResultRowDb: job_id, ordinal, params, status, l_error, m_error, wall_s, steps, particles, dx,
    cfl, probes, shift, samples, chain, attempt, reused_from, last_error
}

struct JobRow {
    id: i64,
    sweep_id: i64,
    ordinal: i64,
    params: String,
    scene: String,
    hash: String,
    chain: Option<String>,
    status: String,
    attempt: i64,
    max_attempts: i64,
    progress: f64,
    last_error: Option<String>,
    reused_from: Option<i64>,
    not_before: i64,
    cancel_requested: i64,
    lease_owner: Option<String>,
    lease_expires_at: Option<i64>,
    created_at: i64,
    updated_at: i64,
}
from_row! {
    JobRow: id, sweep_id, ordinal, params, scene, hash, chain, status, attempt, max_attempts,
    progress, last_error, reused_from, not_before, cancel_requested, lease_owner, lease_expires_at,
    created_at, updated_at
}

struct AttemptRow {
    attempt: i64,
    worker: String,
    started_at: i64,
    finished_at: Option<i64>,
    outcome: Option<String>,
    error: Option<String>,
}
from_row! {
    AttemptRow: attempt, worker, started_at, finished_at, outcome, error
}

struct StoredResultRow {
    id: i64,
    job_id: i64,
    attempt: i64,
    status: String,
    l_error: Option<f64>,
    m_error: Option<f64>,
    wall_s: f64,
    steps: i64,
    particles: i64,
    report: String,
    created_at: i64,
    current: i64,
}
from_row! {
    StoredResultRow: id, job_id, attempt, status, l_error, m_error, wall_s, steps, particles,
    report, created_at, current
}

impl StoredResultRow {
    fn into_result(self) -> Result<StoredResult> {
        Ok(StoredResult {
            id: self.id,
            job_id: self.job_id,
            attempt: self.attempt,
            status: self.status.parse()?,
            l_error: self.l_error,
            m_error: self.m_error,
            wall_s: self.wall_s,
            steps: self.steps,
            particles: self.particles,
            report: from_json(&self.report, "results.report")?,
            created_at: self.created_at,
            current: self.current != 0,
        })
    }
}

const RESULT_COLUMNS: &str = "id, job_id, attempt, status, l_error, m_error, wall_s, steps, \
                              particles, report, created_at, current";

impl Queue {
    /// Sweeps, newest first, `limit` of them after skipping `offset`, with per-status
    /// counts and progress.
    pub async fn list_sweeps(&self, limit: i64, offset: i64) -> Result<Vec<SweepSummary>> {
        let sql = format!(
            "SELECT s.id, s.name, '{{}}' AS spec, s.priority, s.created_at, s.points, s.max_jobs,
                    {SWEEP_AGGREGATES}
             FROM (SELECT id, name, priority, created_at, points, max_jobs FROM sweeps
                   ORDER BY id DESC LIMIT $1 OFFSET $2) s
             LEFT JOIN jobs j ON j.sweep_id = s.id
             GROUP BY s.id, s.name, s.priority, s.created_at, s.points, s.max_jobs
             ORDER BY s.id DESC"
        );
        let rows: Vec<SweepRow> = sqlx::query_as(sqlx::AssertSqlSafe(sql))
            .bind(limit.max(0))
            .bind(offset.max(0))
            .fetch_all(&self.reader)
            .await?;
        Ok(rows
            .into_iter()
            .map(|row| SweepSummary {
                finished: row.counts().is_idle(),
                reused: row.reused,
                counts: row.counts(),
                progress: row.progress(),
                max_jobs: row.max_jobs(),
                id: row.id,
                name: row.name,
                priority: row.priority,
                created_at: row.created_at,
                points: row.points,
                total: row.total,
            })
            .collect())
    }

    /// One sweep with its spec, per-status counts and progress (finished jobs plus the
    /// progress of running ones, over all jobs). `None` for an unknown id.
    pub async fn sweep(&self, sweep_id: i64) -> Result<Option<SweepStatus>> {
        let sql = format!(
            "SELECT s.id, s.name, s.spec, s.priority, s.created_at, s.points, s.max_jobs,
                    {SWEEP_AGGREGATES}
             FROM sweeps s LEFT JOIN jobs j ON j.sweep_id = s.id
             WHERE s.id = $1 GROUP BY s.id"
        );
        let row: Option<SweepRow> = sqlx::query_as(sqlx::AssertSqlSafe(sql))
            .bind(sweep_id)
            .fetch_optional(&self.reader)
            .await?;
        row.map(|row| {
            Ok(SweepStatus {
                finished: row.counts().is_idle(),
                reused: row.reused,
                counts: row.counts(),
                progress: row.progress(),
                max_jobs: row.max_jobs(),
                spec: from_json(&row.spec, "sweeps.spec")?,
                id: row.id,
                name: row.name,
                priority: row.priority,
                created_at: row.created_at,
                points: row.points,
                total: row.total,
            })
        })
        .transpose()
    }

    /// A sweep's stored spec and plan (the plan is `None` for a sweep stored without
    /// one). `None` for an unknown id.
    pub async fn sweep_plan(&self, sweep_id: i64) -> Result<Option<(Value, Option<Value>)>> {
        let row: Option<(String, Option<String>)> =
            sqlx::query_as("SELECT spec, plan FROM sweeps WHERE id = $1")
                .bind(sweep_id)
                .fetch_optional(&self.reader)
                .await?;
        row.map(|(spec, plan)| {
            Ok((
                from_json(&spec, "sweeps.spec")?,
                plan.map(|p| from_json(&p, "sweeps.plan")).transpose()?,
            ))
        })
        .transpose()
    }

    /// The newest sweep whose stored spec equals `spec` (as JSON), if any. Lets a caller
    /// that submits the same sweep file again continue the earlier sweep.
    pub async fn find_sweep_by_spec(&self, spec: &Value) -> Result<Option<i64>> {
        let spec = to_canonical_json(spec, "spec")?;
        Ok(
            sqlx::query_scalar("SELECT id FROM sweeps WHERE spec = $1 ORDER BY id DESC LIMIT 1")
                .bind(spec)
                .fetch_optional(&self.reader)
                .await?,
        )
    }

    /// One row per job of the sweep, in ordinal order, with the job's current result
    /// (result fields are `None` for jobs without one).
    /// [`QueueError::NotFound`](crate::QueueError::NotFound) for an unknown sweep.
    pub async fn results(&self, sweep_id: i64) -> Result<Vec<ResultRow>> {
        self.require_sweep(sweep_id).await?;
        let rows: Vec<ResultRowDb> = sqlx::query_as(
            "SELECT j.id AS job_id, j.ordinal, j.params, j.status, r.l_error, r.m_error,
                    r.wall_s, r.steps, r.particles, r.dx, r.cfl, r.probes, r.shift,
                    r.samples, j.chain,
                    CASE WHEN r.id IS NULL THEN j.attempt
                         ELSE COALESCE(r.origin_attempt, r.attempt) END AS attempt,
                    CASE WHEN r.id IS NOT NULL THEN j.reused_from END AS reused_from,
                    CASE WHEN j.status = 'failed' THEN j.last_error END AS last_error
             FROM jobs j LEFT JOIN results r ON r.job_id = j.id AND r.current = 1
             WHERE j.sweep_id = $1 ORDER BY j.ordinal",
        )
        .bind(sweep_id)
        .fetch_all(&self.reader)
        .await?;
        // A diverged result's reason is in its report: read only those reports.
        let diverged: Vec<(i64, String)> = sqlx::query_as(
            "SELECT r.job_id, r.report FROM results r JOIN jobs j ON j.id = r.job_id
             WHERE j.sweep_id = $1 AND r.current = 1 AND r.status = 'diverged'",
        )
        .bind(sweep_id)
        .fetch_all(&self.reader)
        .await?;
        // Their planned steps too: the stored `steps` are those taken.
        let mut reasons = std::collections::HashMap::new();
        let mut planned = std::collections::HashMap::new();
        for (job_id, report) in diverged {
            let Ok(report) = serde_json::from_str::<Value>(&report) else {
                continue;
            };
            if let Some(reason) = report.get("reason").and_then(Value::as_str) {
                reasons.insert(job_id, reason.to_string());
            }
            if let Some(steps) = report.get("steps").and_then(Value::as_i64) {
                planned.insert(job_id, steps);
            }
        }
        rows.into_iter()
            .map(|row| {
                Ok(ResultRow {
                    job_id: row.job_id,
                    ordinal: row.ordinal,
                    params: from_json(&row.params, "jobs.params")?,
                    status: row.status.parse()?,
                    l_error: row.l_error,
                    m_error: row.m_error,
                    wall_s: row.wall_s,
                    steps: planned.remove(&row.job_id).or(row.steps),
                    steps_done: row.steps,
                    particles: row.particles,
                    dx_run: row.dx,
                    cfl_run: row.cfl,
                    probes: row
                        .probes
                        .map(|p| from_json(&p, "results.probes"))
                        .transpose()?,
                    shift: row.shift,
                    samples: row
                        .samples
                        .map(|s| from_json(&s, "results.samples"))
                        .transpose()?,
                    chain: row.chain.map(|c| from_json(&c, "jobs.chain")).transpose()?,
                    attempt: row.attempt,
                    reused: row.reused_from.is_some(),
                    reused_from: row.reused_from,
                    reason: reasons.remove(&row.job_id).or(row.last_error),
                })
            })
            .collect()
    }

    /// One job with its scene, attempts (oldest first) and current result with report.
    /// `None` for an unknown id.
    pub async fn job(&self, job_id: i64) -> Result<Option<JobDetail>> {
        let row: Option<JobRow> = sqlx::query_as(
            "SELECT id, sweep_id, ordinal, params, scene, hash, chain, status, attempt, max_attempts,
                    progress, last_error, reused_from, not_before, cancel_requested, lease_owner,
                    lease_expires_at, created_at, updated_at
             FROM jobs WHERE id = $1",
        )
        .bind(job_id)
        .fetch_optional(&self.reader)
        .await?;
        let Some(row) = row else {
            return Ok(None);
        };
        let attempts: Vec<AttemptRow> = sqlx::query_as(
            "SELECT attempt, worker, started_at, finished_at, outcome, error
             FROM attempts WHERE job_id = $1 ORDER BY attempt",
        )
        .bind(job_id)
        .fetch_all(&self.reader)
        .await?;
        let result: Option<StoredResultRow> = sqlx::query_as(sqlx::AssertSqlSafe(format!(
            "SELECT {RESULT_COLUMNS} FROM results WHERE job_id = $1 AND current = 1"
        )))
        .bind(job_id)
        .fetch_optional(&self.reader)
        .await?;

        let attempts = attempts
            .into_iter()
            .map(|a| {
                let outcome: Option<AttemptOutcome> =
                    a.outcome.as_deref().map(str::parse).transpose()?;
                Ok(AttemptRecord {
                    attempt: a.attempt,
                    worker: a.worker,
                    started_at: a.started_at,
                    finished_at: a.finished_at,
                    outcome,
                    status: outcome,
                    error: a.error,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Some(JobDetail {
            id: row.id,
            sweep_id: row.sweep_id,
            ordinal: row.ordinal,
            params: from_json(&row.params, "jobs.params")?,
            scene: from_json(&row.scene, "jobs.scene")?,
            hash: row.hash,
            chain: row
                .chain
                .as_deref()
                .map(|c| from_json(c, "jobs.chain"))
                .transpose()?,
            status: row.status.parse()?,
            attempt: row.attempt,
            max_attempts: row.max_attempts,
            progress: row.progress,
            last_error: row.last_error,
            reused_from: row.reused_from,
            not_before: row.not_before,
            cancel_requested: row.cancel_requested != 0,
            lease_owner: row.lease_owner,
            lease_expires_at: row.lease_expires_at,
            created_at: row.created_at,
            updated_at: row.updated_at,
            attempts,
            result: result.map(StoredResultRow::into_result).transpose()?,
        }))
    }

    /// Every result a job ever had, oldest first (the current one has `current: true`).
    /// [`QueueError::NotFound`](crate::QueueError::NotFound) for an unknown job.
    pub async fn result_history(&self, job_id: i64) -> Result<Vec<StoredResult>> {
        require(&self.reader, Record::Job(job_id)).await?;
        let rows: Vec<StoredResultRow> = sqlx::query_as(sqlx::AssertSqlSafe(format!(
            "SELECT {RESULT_COLUMNS} FROM results WHERE job_id = $1 ORDER BY id"
        )))
        .bind(job_id)
        .fetch_all(&self.reader)
        .await?;
        rows.into_iter().map(StoredResultRow::into_result).collect()
    }

    /// Number of jobs waiting to run (`queued`, including those in retry backoff).
    pub async fn queue_depth(&self) -> Result<i64> {
        Ok(
            sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE status = 'queued'")
                .fetch_one(&self.reader)
                .await?,
        )
    }

    /// Number of jobs in each status, over all sweeps.
    pub async fn counts_by_status(&self) -> Result<StatusCounts> {
        let rows: Vec<(String, i64)> =
            sqlx::query_as("SELECT status, COUNT(*) FROM jobs GROUP BY status")
                .fetch_all(&self.reader)
                .await?;
        let mut counts = StatusCounts::default();
        for (status, n) in rows {
            counts.add(status.parse::<JobStatus>()?, n);
        }
        Ok(counts)
    }

    async fn require_sweep(&self, sweep_id: i64) -> Result<()> {
        require(&self.reader, Record::Sweep(sweep_id)).await
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(total: i64, max_jobs: i64, queued: i64, running: i64, succeeded: i64) -> SweepRow {
        SweepRow {
            id: 1,
            name: String::new(),
            spec: "{}".into(),
            priority: 0,
            created_at: 0,
            points: 4,
            max_jobs,
            total,
            queued,
            running,
            succeeded,
            diverged: 0,
            failed: 0,
            cancelled: 0,
            // Two runs half way.
            running_progress: 1.0,
            reused: 0,
        }
    }

    #[test]
    fn a_search_progresses_over_its_upper_bound_until_it_ends() {
        // 6 done and two runs half way, of at most 48 jobs: not 7 of the 10 so far.
        let searching = row(10, 48, 2, 2, 6);
        assert_eq!(searching.progress(), 7.0 / 48.0);
        // Ended early (22 of at most 48 jobs): all done.
        let mut ended = row(22, 48, 0, 0, 22);
        ended.running_progress = 0.0;
        assert_eq!(ended.progress(), 1.0);
        // A plain grid: max_jobs is total.
        assert_eq!(row(10, 10, 2, 2, 6).progress(), 7.0 / 10.0);
        // A sweep stored before max_jobs (0 there): over the jobs there are.
        assert_eq!(row(10, 0, 2, 2, 6).progress(), 7.0 / 10.0);
    }
}
