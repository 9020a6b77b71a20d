//! The writes that move jobs through their life: submit a sweep (reusing earlier results
//! by hash), claim with a lease, heartbeat, complete with a result, fail with retry,
//! cancel, hand back, rerun and rescue expired leases.
//!
//! Every function here is one write transaction (`BEGIN IMMEDIATE` on SQLite's single
//! writer connection; on PostgreSQL, rows the write depends on are locked first).
//! Writes made on behalf of a running attempt are fenced: they apply only while the job
//! is `running` with that attempt number, and otherwise fail with
//! [`QueueError::Stale`] having written nothing.

use std::time::Duration;

use serde_json::Value;
use sqlx::{Any, Transaction};

use crate::error::{QueueError, Result};
use crate::queue::{duration_ms, from_row, now_ms, require, Backend, Queue, Record};
use crate::types::{
    AttemptOutcome, Claimed, Heartbeat, JobStatus, NewJob, NewSweep, Outcome, ResultStatus, Select,
    SweepCreated,
};

pub(crate) fn to_json(value: &Value, column: &'static str) -> Result<String> {
    serde_json::to_string(value).map_err(|source| QueueError::Json { column, source })
}

/// JSON text with object keys sorted at every level, whatever serde_json's map order:
/// equal values always give equal text (used for sweep specs, which are looked up by
/// equality).
pub(crate) fn to_canonical_json(value: &Value, column: &'static str) -> Result<String> {
    struct Sorted<'a>(&'a Value);

    impl serde::Serialize for Sorted<'_> {
        fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
            use serde::ser::{SerializeMap, SerializeSeq};
            match self.0 {
                Value::Object(map) => {
                    let mut entries: Vec<_> = map.iter().collect();
                    entries.sort_by(|a, b| a.0.cmp(b.0));
                    let mut out = serializer.serialize_map(Some(entries.len()))?;
                    for (key, value) in entries {
                        out.serialize_entry(key, &Sorted(value))?;
                    }
                    out.end()
                }
                Value::Array(items) => {
                    let mut out = serializer.serialize_seq(Some(items.len()))?;
                    for item in items {
                        out.serialize_element(&Sorted(item))?;
                    }
                    out.end()
                }
                scalar => serde::Serialize::serialize(scalar, serializer),
            }
        }
    }

    serde_json::to_string(&Sorted(value)).map_err(|source| QueueError::Json { column, source })
}

pub(crate) fn from_json(text: &str, column: &'static str) -> Result<Value> {
    serde_json::from_str(text).map_err(|source| QueueError::Json { column, source })
}

/// A new job's JSON columns as stored: `params`, `scene` and `chain` (if any).
fn job_columns(job: &NewJob) -> Result<(String, String, Option<String>)> {
    let params = to_json(&job.params, "params")?;
    let scene = to_json(&job.scene, "scene")?;
    let chain = job
        .chain
        .as_ref()
        .map(|c| to_json(c, "chain"))
        .transpose()?;
    Ok((params, scene, chain))
}

/// NaN and infinities are stored as NULL (never NaN in the results).
fn finite(x: Option<f64>) -> Option<f64> {
    x.filter(|v| v.is_finite())
}

struct ReuseSource {
    result_id: i64,
    /// The job that computed the result (the source's own source for a copy).
    job_id: i64,
    /// The attempt of `job_id` that computed it.
    origin_attempt: Option<i64>,
    status: String,
}
from_row! {
    ReuseSource: result_id, job_id, origin_attempt, status
}

/// The status a job takes when it is cancelled (queued, or stopped on a cancel
/// request): that of the result it still shows, if a rerun was cancelled, else
/// `cancelled`. So a job's status always matches its current result, and
/// `cancelled` counts only jobs that never got one. `jobs.id` is the row updated.
const CANCELLED_STATUS: &str = "COALESCE((SELECT r.status FROM results r
                                          WHERE r.job_id = jobs.id AND r.current = 1),
                                         'cancelled')";
/// The progress that goes with [`CANCELLED_STATUS`]: 1 for a job that goes back to
/// its result, else what it had.
const CANCELLED_PROGRESS: &str = "CASE WHEN EXISTS (SELECT 1 FROM results r
                                                   WHERE r.job_id = jobs.id AND r.current = 1)
                                      THEN 1 ELSE progress END";

struct ClaimRow {
    id: i64,
    sweep_id: i64,
    attempt: i64,
    scene: String,
    params: String,
    chain: Option<String>,
}
from_row! {
    ClaimRow: id, sweep_id, attempt, scene, params, chain
}

struct RunningRow {
    id: i64,
    attempt: i64,
    failures: i64,
    max_attempts: i64,
    cancel_requested: i64,
}
from_row! {
    RunningRow: id, attempt, failures, max_attempts, cancel_requested
}

/// Claim: the next claimable job by priority, then sweep, then position; restricted
/// to sweep `$4` when `in_sweep` (its jobs share the sweep's priority). On PostgreSQL
/// the candidate row is locked with `SKIP LOCKED`, so concurrent claimers each take a
/// different job instead of waiting for one another.
fn claim_sql(backend: Backend, in_sweep: bool) -> String {
    let (sweep, order) = if in_sweep {
        ("AND sweep_id = $4", "ordinal")
    } else {
        ("", "priority DESC, sweep_id, ordinal")
    };
    let lock = backend.for_update_skip_locked();
    format!(
        "UPDATE jobs SET status = 'running', attempt = attempt + 1, lease_owner = $1,
    lease_expires_at = $2 + $3, lease_ms = $3, heartbeat_at = $2, progress = 0, updated_at = $2
WHERE id = (SELECT id FROM jobs
            WHERE status = 'queued' AND not_before <= $2 AND cancel_requested = 0 {sweep}
            ORDER BY {order} LIMIT 1{lock})
RETURNING id, sweep_id, attempt, scene, params, chain"
    )
}

impl Queue {
    /// Enqueues a sweep and its jobs in one transaction.
    ///
    /// A job whose `hash` already has a current `succeeded` or `diverged` result (in any
    /// sweep) is not queued: it is inserted finished, with `reused_from` naming the job
    /// whose result it got and a copy of that result as its own current result.
    pub async fn create_sweep(&self, sweep: NewSweep) -> Result<SweepCreated> {
        let now = now_ms();
        let spec = to_canonical_json(&sweep.spec, "spec")?;
        let plan = sweep
            .plan
            .as_ref()
            .map(|p| to_json(p, "plan"))
            .transpose()?;
        let max_attempts = self.options.max_attempts;
        let mut tx = self.begin_write().await?;

        let points = sweep.jobs.len();
        let max_jobs = sweep.max_jobs.unwrap_or(points).max(points);
        let id: i64 = sqlx::query_scalar(
            "INSERT INTO sweeps (name, spec, priority, created_at, plan, points, max_jobs)
             VALUES ($1, $2, $3, $4, $5, $6, $7) RETURNING id",
        )
        .bind(&sweep.name)
        .bind(&spec)
        .bind(sweep.priority)
        .bind(now)
        .bind(&plan)
        .bind(i64::try_from(points).unwrap_or(i64::MAX))
        .bind(i64::try_from(max_jobs).unwrap_or(i64::MAX))
        .fetch_one(&mut *tx)
        .await?;

        let mut reused = 0;
        for (ordinal, job) in sweep.jobs.iter().enumerate() {
            let ordinal = i64::try_from(ordinal).unwrap_or(i64::MAX);
            let (params, scene, chain) = job_columns(job)?;
            // Prefer a result that was computed over one that was itself copied. A job
            // with a chain is run whatever: its follow-ups come from running it.
            let source: Option<ReuseSource> = if chain.is_some() {
                None
            } else {
                // A copy's origin is its source's: the job and attempt that ran it
                // (a current copy's job still names its source in `reused_from`).
                sqlx::query_as(
                    "SELECT r.id AS result_id,
                        CASE WHEN r.attempt = 0 THEN COALESCE(j.reused_from, j.id)
                             ELSE j.id END AS job_id,
                        COALESCE(r.origin_attempt, CASE WHEN r.attempt > 0 THEN r.attempt END)
                            AS origin_attempt,
                        r.status
                 FROM jobs j JOIN results r ON r.job_id = j.id AND r.current = 1
                 WHERE j.hash = $1
                 ORDER BY r.attempt = 0, r.id DESC LIMIT 1",
                )
                .bind(&job.hash)
                .fetch_optional(&mut *tx)
                .await?
            };

            let (status, reused_from, progress) = match &source {
                Some(src) => (src.status.as_str(), Some(src.job_id), 1.0),
                None => (JobStatus::Queued.as_str(), None, 0.0),
            };
            let job_id: i64 = sqlx::query_scalar(
                "INSERT INTO jobs (sweep_id, ordinal, params, scene, hash, chain, status, priority,
                                   max_attempts, progress, reused_from, created_at, updated_at)
                 VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13) RETURNING id",
            )
            .bind(id)
            .bind(ordinal)
            .bind(&params)
            .bind(&scene)
            .bind(&job.hash)
            .bind(&chain)
            .bind(status)
            .bind(sweep.priority)
            .bind(max_attempts)
            .bind(progress)
            .bind(reused_from)
            .bind(now)
            .bind(now)
            .fetch_one(&mut *tx)
            .await?;

            if let Some(src) = source {
                sqlx::query(
                    "INSERT INTO results (job_id, attempt, status, l_error, m_error, wall_s,
                                          steps, particles, dx, cfl, probes, shift, samples, report,
                                          created_at, current, origin_attempt)
                     SELECT $1, 0, status, l_error, m_error, wall_s, steps, particles, dx, cfl,
                            probes, shift, samples, report, $2, 1, $4
                     FROM results WHERE id = $3",
                )
                .bind(job_id)
                .bind(now)
                .bind(src.result_id)
                .bind(src.origin_attempt)
                .execute(&mut *tx)
                .await?;
                reused += 1;
            }
        }
        tx.commit().await?;

        let jobs = sweep.jobs.len();
        tracing::info!(sweep_id = id, jobs, reused, max_jobs, "sweep created");
        if reused < jobs {
            self.wake_workers();
        }
        Ok(SweepCreated {
            id,
            points,
            jobs,
            reused,
            max_jobs,
        })
    }

    /// Claims the next claimable job (queued, past its backoff, not cancelled; highest
    /// priority first, then oldest sweep, then position) for `worker`, with a lease of
    /// `lease`. Returns `None` when nothing is claimable.
    pub async fn claim(&self, worker: &str, lease: Duration) -> Result<Option<Claimed>> {
        self.claim_next(worker, lease, None).await
    }

    /// Like [`claim`](Queue::claim), restricted to the jobs of one sweep.
    pub async fn claim_from_sweep(
        &self,
        worker: &str,
        lease: Duration,
        sweep_id: i64,
    ) -> Result<Option<Claimed>> {
        self.claim_next(worker, lease, Some(sweep_id)).await
    }

    pub(crate) async fn claim_next(
        &self,
        worker: &str,
        lease: Duration,
        sweep_id: Option<i64>,
    ) -> Result<Option<Claimed>> {
        let now = now_ms();
        let lease_ms = duration_ms(lease).max(1);
        let mut tx = self.begin_write().await?;
        let sql = claim_sql(self.backend, sweep_id.is_some());
        let mut query = sqlx::query_as::<_, ClaimRow>(sqlx::AssertSqlSafe(sql))
            .bind(worker)
            .bind(now)
            .bind(lease_ms);
        if let Some(sweep_id) = sweep_id {
            query = query.bind(sweep_id);
        }
        let row = query.fetch_optional(&mut *tx).await?;
        let Some(row) = row else {
            // Nothing written; dropping the transaction rolls it back.
            return Ok(None);
        };
        sqlx::query(
            "INSERT INTO attempts (job_id, attempt, worker, started_at) VALUES ($1, $2, $3, $4)",
        )
        .bind(row.id)
        .bind(row.attempt)
        .bind(worker)
        .bind(now)
        .execute(&mut *tx)
        .await?;
        let claimed = Claimed {
            job_id: row.id,
            sweep_id: row.sweep_id,
            attempt: row.attempt,
            scene: from_json(&row.scene, "jobs.scene")?,
            params: from_json(&row.params, "jobs.params")?,
            chain: row
                .chain
                .as_deref()
                .map(|c| from_json(c, "jobs.chain"))
                .transpose()?,
            worker: worker.to_owned(),
        };
        tx.commit().await?;
        tracing::debug!(
            job_id = claimed.job_id,
            attempt = claimed.attempt,
            worker,
            "claimed"
        );
        Ok(Some(claimed))
    }

    /// Renews the lease of a running attempt by the lease length granted at claim, and
    /// records its `progress` (clamped to 0..1).
    ///
    /// Only the attempt holding the lease (job `running` with this attempt number; the
    /// number is unique to one claim, hence to one worker) may heartbeat: for any other
    /// the answer has `held: false` and nothing is written.
    pub async fn heartbeat(&self, job_id: i64, attempt: i64, progress: f64) -> Result<Heartbeat> {
        let now = now_ms();
        let progress = if progress.is_nan() {
            0.0
        } else {
            progress.clamp(0.0, 1.0)
        };
        let mut tx = self.begin_write().await?;
        let cancel: Option<i64> = sqlx::query_scalar(
            "UPDATE jobs SET lease_expires_at = $1 + lease_ms, heartbeat_at = $1,
                             progress = $2, updated_at = $1
             WHERE id = $3 AND attempt = $4 AND status = 'running'
             RETURNING cancel_requested",
        )
        .bind(now)
        .bind(progress)
        .bind(job_id)
        .bind(attempt)
        .fetch_optional(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(match cancel {
            Some(flag) => Heartbeat {
                held: true,
                cancel_requested: flag != 0,
            },
            None => Heartbeat {
                held: false,
                cancel_requested: false,
            },
        })
    }

    /// Finishes a running attempt with its result, in one transaction: the job becomes
    /// `succeeded` or `diverged` (a diverged run is a result, never retried), earlier
    /// results of the job stop being current, the new one is inserted as current, and
    /// the attempt is closed.
    ///
    /// Fenced: if the job is no longer `running` with this attempt, returns
    /// [`QueueError::Stale`] and writes nothing. A job whose lease expired but was not
    /// yet rescued is still held (nobody else can have claimed it). A result that lands
    /// after a cancel request is kept: the work is done.
    pub async fn complete(&self, job_id: i64, attempt: i64, outcome: Outcome) -> Result<()> {
        self.complete_with_follow_ups(job_id, attempt, outcome, Vec::new())
            .await
            .map(|_| ())
    }

    /// [`complete`](Queue::complete), and in the same transaction queues `follow_ups`
    /// in the job's sweep (after its last job, with its priority): the next steps of a
    /// chain, such as a bisection. A follow-up whose hash is already a job of the sweep
    /// is not queued again (a rerun of a chain walks the same steps), and none is
    /// queued when the job's cancel was requested. Returns how many were queued.
    ///
    /// Fenced like `complete`: a stale attempt writes neither its result nor its
    /// follow-ups.
    pub async fn complete_with_follow_ups(
        &self,
        job_id: i64,
        attempt: i64,
        outcome: Outcome,
        follow_ups: Vec<NewJob>,
    ) -> Result<usize> {
        let now = now_ms();
        let report = to_json(&outcome.report, "report")?;
        let probes = outcome
            .probes
            .as_ref()
            .map(|p| to_json(p, "probes"))
            .transpose()?;
        let samples = outcome
            .samples
            .as_ref()
            .map(|s| to_json(s, "samples"))
            .transpose()?;
        let status = outcome.status.job_status();
        let mut tx = self.begin_write().await?;
        let finished: Option<(i64, i64, i64)> = sqlx::query_as(
            "UPDATE jobs SET status = $1, progress = 1, lease_owner = NULL, lease_expires_at = NULL,
                             last_error = NULL, reused_from = NULL, updated_at = $2
             WHERE id = $3 AND attempt = $4 AND status = 'running'
             RETURNING sweep_id, priority, cancel_requested",
        )
        .bind(status.as_str())
        .bind(now)
        .bind(job_id)
        .bind(attempt)
        .fetch_optional(&mut *tx)
        .await?;
        let Some((sweep_id, priority, cancel_requested)) = finished else {
            return Err(stale_or_missing(&mut tx, job_id, attempt).await);
        };
        sqlx::query("UPDATE results SET current = 0 WHERE job_id = $1 AND current = 1")
            .bind(job_id)
            .execute(&mut *tx)
            .await?;
        sqlx::query(
            "INSERT INTO results (job_id, attempt, status, l_error, m_error, wall_s, steps,
                                  particles, dx, cfl, probes, shift, samples, report,
                                  created_at, current, origin_attempt)
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15, 1, $2)",
        )
        .bind(job_id)
        .bind(attempt)
        .bind(outcome.status.as_str())
        .bind(finite(outcome.l_error))
        .bind(finite(outcome.m_error))
        .bind(outcome.wall_s)
        .bind(outcome.steps)
        .bind(outcome.particles)
        .bind(finite(outcome.dx))
        .bind(finite(outcome.cfl))
        .bind(&probes)
        .bind(finite(outcome.shift))
        .bind(&samples)
        .bind(&report)
        .bind(now)
        .execute(&mut *tx)
        .await?;
        let attempt_outcome = match outcome.status {
            ResultStatus::Succeeded => AttemptOutcome::Succeeded,
            ResultStatus::Diverged => AttemptOutcome::Diverged,
        };
        finish_attempt(&mut tx, job_id, attempt, now, attempt_outcome, None).await?;
        let mut queued = 0;
        if cancel_requested == 0 && !follow_ups.is_empty() {
            // Follow-ups take the next ordinals of the sweep and skip hashes it already
            // has: two jobs of one sweep completing at once (PostgreSQL) must not both
            // read the same MAX(ordinal), so the sweep row is locked first.
            let lock = self.backend.for_update();
            let sql = format!("SELECT id FROM sweeps WHERE id = $1{lock}");
            sqlx::query(sqlx::AssertSqlSafe(sql))
                .bind(sweep_id)
                .execute(&mut *tx)
                .await?;
            for job in &follow_ups {
                queued += insert_follow_up(
                    &mut tx,
                    sweep_id,
                    priority,
                    self.options.max_attempts,
                    job,
                    now,
                )
                .await?;
            }
        }
        tx.commit().await?;
        tracing::debug!(job_id, attempt, status = %status, follow_ups = queued, "completed");
        if queued > 0 {
            self.wake_workers();
        }
        Ok(queued)
    }

    /// Records that a running attempt failed with `error`.
    ///
    /// If `retryable` and the job has failed fewer than `max_attempts` times, it goes back
    /// to `queued`, claimable again after an exponential backoff (attempt outcome
    /// `error`); otherwise it becomes `failed` (outcome `failed`). A job whose cancel was
    /// requested becomes `cancelled` instead of being retried. `last_error` keeps the
    /// error either way. Returns the job's new status.
    ///
    /// Fenced like [`complete`](Queue::complete).
    pub async fn fail(
        &self,
        job_id: i64,
        attempt: i64,
        error: &str,
        retryable: bool,
    ) -> Result<JobStatus> {
        let now = now_ms();
        let mut tx = self.begin_write().await?;
        let Some(job) = running_row(&mut tx, self.backend, job_id, attempt).await? else {
            return Err(stale_or_missing(&mut tx, job_id, attempt).await);
        };
        let status = self
            .record_failure(&mut tx, &job, error, retryable, now)
            .await?;
        // A cancelled rerun takes its result's status back, so the outcome follows
        // the cancel request, not the status.
        let outcome = if job.cancel_requested != 0 {
            AttemptOutcome::Cancelled
        } else if status == JobStatus::Queued {
            AttemptOutcome::Error
        } else {
            AttemptOutcome::Failed
        };
        finish_attempt(&mut tx, job_id, attempt, now, outcome, Some(error)).await?;
        tx.commit().await?;
        tracing::debug!(job_id, attempt, status = %status, error, "attempt failed");
        Ok(status)
    }

    /// Finishes a running attempt that stopped because its job was cancelled: the job
    /// becomes `cancelled`, the attempt's outcome `cancelled`. Fenced like
    /// [`complete`](Queue::complete).
    pub async fn mark_cancelled(&self, job_id: i64, attempt: i64) -> Result<()> {
        let now = now_ms();
        let mut tx = self.begin_write().await?;
        let sql = format!(
            "UPDATE jobs SET status = {CANCELLED_STATUS}, progress = {CANCELLED_PROGRESS},
                             lease_owner = NULL,
                             lease_expires_at = NULL, updated_at = $1
             WHERE id = $2 AND attempt = $3 AND status = 'running'"
        );
        let updated = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(now)
            .bind(job_id)
            .bind(attempt)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        if updated == 0 {
            return Err(stale_or_missing(&mut tx, job_id, attempt).await);
        }
        finish_attempt(
            &mut tx,
            job_id,
            attempt,
            now,
            AttemptOutcome::Cancelled,
            None,
        )
        .await?;
        tx.commit().await?;
        Ok(())
    }

    /// Hands a running attempt's job back to the queue without counting a failure
    /// (worker shutdown): the job is `queued` again at once and the attempt's outcome is
    /// `shutdown`; if a cancel was requested meanwhile, it becomes `cancelled` instead.
    /// Returns the job's new status. Fenced like [`complete`](Queue::complete).
    pub async fn release(&self, job_id: i64, attempt: i64) -> Result<JobStatus> {
        let now = now_ms();
        let mut tx = self.begin_write().await?;
        let Some(job) = running_row(&mut tx, self.backend, job_id, attempt).await? else {
            return Err(stale_or_missing(&mut tx, job_id, attempt).await);
        };
        let (status, outcome) = if job.cancel_requested != 0 {
            (JobStatus::Cancelled, AttemptOutcome::Cancelled)
        } else {
            (JobStatus::Queued, AttemptOutcome::Shutdown)
        };
        sqlx::query(
            "UPDATE jobs SET status = $1, lease_owner = NULL, lease_expires_at = NULL,
                             progress = 0, not_before = 0, updated_at = $2
             WHERE id = $3",
        )
        .bind(status.as_str())
        .bind(now)
        .bind(job_id)
        .execute(&mut *tx)
        .await?;
        let status = if status == JobStatus::Cancelled {
            settle_cancelled(&mut tx, job_id).await?
        } else {
            status
        };
        finish_attempt(&mut tx, job_id, attempt, now, outcome, None).await?;
        tx.commit().await?;
        if status == JobStatus::Queued {
            self.wake_workers();
        }
        Ok(status)
    }

    /// Rescues jobs whose lease expired (their worker died or hung): each goes back to
    /// `queued` after the retry backoff, or to `failed` when that was its last allowed
    /// failure, or to `cancelled` if a cancel was requested; its attempt's outcome is
    /// `lease-expired`. Returns the number of jobs rescued. The worker loop calls this
    /// periodically.
    pub async fn rescue_expired(&self) -> Result<usize> {
        let now = now_ms();
        let mut tx = self.begin_write().await?;
        // SKIP LOCKED: a job whose row a worker is writing right now (a late complete
        // or heartbeat) is left for the next round instead of waited for.
        let lock = self.backend.for_update_skip_locked();
        let sql = format!(
            "SELECT id, attempt, failures, max_attempts, cancel_requested FROM jobs
             WHERE status = 'running' AND lease_expires_at < $1{lock}"
        );
        let expired: Vec<RunningRow> = sqlx::query_as(sqlx::AssertSqlSafe(sql))
            .bind(now)
            .fetch_all(&mut *tx)
            .await?;
        let mut requeued = false;
        for job in &expired {
            let error = format!("lease expired (attempt {})", job.attempt);
            let status = self.record_failure(&mut tx, job, &error, true, now).await?;
            requeued |= status == JobStatus::Queued;
            finish_attempt(
                &mut tx,
                job.id,
                job.attempt,
                now,
                AttemptOutcome::LeaseExpired,
                Some(&error),
            )
            .await?;
            tracing::warn!(job_id = job.id, attempt = job.attempt, status = %status, "lease expired");
        }
        tx.commit().await?;
        if requeued {
            self.wake_workers();
        }
        Ok(expired.len())
    }

    /// Cancels what has not finished in a sweep: queued jobs become `cancelled` at once,
    /// running ones get a cancel request their worker sees on its next heartbeat. Returns
    /// how many jobs were cancelled or asked to cancel.
    pub async fn cancel_sweep(&self, sweep_id: i64) -> Result<usize> {
        let c = self.cancel_sweep_counts(sweep_id).await?;
        Ok(c.queued.saturating_add(c.running))
    }

    /// [`Queue::cancel_sweep`], counting apart the queued jobs stopped at once and the
    /// running ones asked to stop (which may still finish first).
    pub async fn cancel_sweep_counts(&self, sweep_id: i64) -> Result<crate::types::Cancelled> {
        let now = now_ms();
        let mut tx = self.begin_write().await?;
        require(&mut *tx, Record::Sweep(sweep_id)).await?;
        let sql = format!(
            "UPDATE jobs SET status = {CANCELLED_STATUS}, progress = {CANCELLED_PROGRESS},
                             updated_at = $1
             WHERE sweep_id = $2 AND status = 'queued'"
        );
        let cancelled = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(now)
            .bind(sweep_id)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        let requested = sqlx::query(
            "UPDATE jobs SET cancel_requested = 1, updated_at = $1
             WHERE sweep_id = $2 AND status = 'running' AND cancel_requested = 0",
        )
        .bind(now)
        .bind(sweep_id)
        .execute(&mut *tx)
        .await?
        .rows_affected();
        tx.commit().await?;
        tracing::info!(sweep_id, cancelled, requested, "sweep cancel");
        Ok(crate::types::Cancelled {
            queued: usize::try_from(cancelled).unwrap_or(usize::MAX),
            running: usize::try_from(requested).unwrap_or(usize::MAX),
        })
    }

    /// Cancels one job: `cancelled` at once if queued, a cancel request if running.
    /// Returns false when the job had already finished.
    pub async fn cancel_job(&self, job_id: i64) -> Result<bool> {
        let now = now_ms();
        let mut tx = self.begin_write().await?;
        let status: Option<String> = sqlx::query_scalar("SELECT status FROM jobs WHERE id = $1")
            .bind(job_id)
            .fetch_optional(&mut *tx)
            .await?;
        let status: JobStatus = match status {
            Some(s) => s.parse()?,
            None => {
                return Err(QueueError::NotFound {
                    kind: "job",
                    id: job_id,
                })
            }
        };
        let sql = match status {
            JobStatus::Queued => format!(
                "UPDATE jobs SET status = {CANCELLED_STATUS}, progress = {CANCELLED_PROGRESS},
                                 updated_at = $1
                 WHERE id = $2 AND status = 'queued'"
            ),
            JobStatus::Running => {
                "UPDATE jobs SET cancel_requested = 1, updated_at = $1 WHERE id = $2 AND status = 'running'"
                    .to_string()
            }
            _ => return Ok(false),
        };
        let changed = sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(now)
            .bind(job_id)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        tx.commit().await?;
        Ok(changed > 0)
    }

    /// Queues the selected finished jobs of a sweep again (running and queued jobs are
    /// left alone), clearing cancel requests, backoff and the failure count. Earlier
    /// attempts and results stay as history; a job's previous result remains current
    /// until the new one lands. Returns the number of jobs queued.
    pub async fn rerun(&self, sweep_id: i64, select: Select) -> Result<usize> {
        let now = now_ms();
        let mut tx = self.begin_write().await?;
        require(&mut *tx, Record::Sweep(sweep_id)).await?;
        // Every finished job, or only those of the one status selected.
        let only = match select {
            Select::All => None,
            Select::Failed => Some(JobStatus::Failed.as_str()),
            Select::Diverged => Some(JobStatus::Diverged.as_str()),
        };
        let queued = sqlx::query(
            "UPDATE jobs SET status = 'queued', cancel_requested = 0, not_before = 0,
                             failures = 0, last_error = NULL, progress = 0, updated_at = $1
             WHERE sweep_id = $2
               AND status IN ('succeeded', 'diverged', 'failed', 'cancelled')
               AND ($3 IS NULL OR status = $3)",
        )
        .bind(now)
        .bind(sweep_id)
        .bind(only)
        .execute(&mut *tx)
        .await?
        .rows_affected();
        tx.commit().await?;
        tracing::info!(sweep_id, ?select, queued, "rerun");
        if queued > 0 {
            self.wake_workers();
        }
        Ok(usize::try_from(queued).unwrap_or(usize::MAX))
    }
}

impl Queue {
    /// Counts one more failure of `job`'s running attempt, in `tx`, and decides what
    /// becomes of the job: `cancelled` if a cancel was requested; else `queued` again
    /// after the retry backoff if `retryable` and it has failed fewer than its
    /// `max_attempts` times; else `failed`. The lease is dropped and `last_error` keeps
    /// `error`. Returns the new status; the caller closes the attempt.
    async fn record_failure(
        &self,
        tx: &mut Transaction<'static, Any>,
        job: &RunningRow,
        error: &str,
        retryable: bool,
        now: i64,
    ) -> Result<JobStatus> {
        let failures = job.failures + 1;
        let status = if job.cancel_requested != 0 {
            JobStatus::Cancelled
        } else if retryable && failures < job.max_attempts {
            JobStatus::Queued
        } else {
            JobStatus::Failed
        };
        let not_before = if status == JobStatus::Queued {
            now.saturating_add(duration_ms(self.backoff(failures)))
        } else {
            0
        };
        sqlx::query(
            "UPDATE jobs SET status = $1, failures = $2, last_error = $3, not_before = $4,
                             lease_owner = NULL, lease_expires_at = NULL, progress = 0,
                             updated_at = $5
             WHERE id = $6",
        )
        .bind(status.as_str())
        .bind(failures)
        .bind(error)
        .bind(not_before)
        .bind(now)
        .bind(job.id)
        .execute(&mut **tx)
        .await?;
        if status == JobStatus::Cancelled {
            return settle_cancelled(tx, job.id).await;
        }
        Ok(status)
    }
}

/// A job just set `cancelled` takes the status of the result it still shows, if
/// any ([`CANCELLED_STATUS`]). Returns its status.
async fn settle_cancelled(tx: &mut Transaction<'static, Any>, job_id: i64) -> Result<JobStatus> {
    let sql = format!(
        "UPDATE jobs SET status = {CANCELLED_STATUS}, progress = {CANCELLED_PROGRESS}
         WHERE id = $1 RETURNING status"
    );
    let status: String = sqlx::query_scalar(sqlx::AssertSqlSafe(sql))
        .bind(job_id)
        .fetch_one(&mut **tx)
        .await?;
    status.parse()
}

async fn running_row(
    tx: &mut Transaction<'static, Any>,
    backend: Backend,
    job_id: i64,
    attempt: i64,
) -> Result<Option<RunningRow>> {
    // Locked on PostgreSQL: the caller's update depends on this row staying `running`
    // with this attempt until it commits (a concurrent rescue must wait, then see it).
    let lock = backend.for_update();
    let sql = format!(
        "SELECT id, attempt, failures, max_attempts, cancel_requested FROM jobs
         WHERE id = $1 AND attempt = $2 AND status = 'running'{lock}"
    );
    Ok(sqlx::query_as(sqlx::AssertSqlSafe(sql))
        .bind(job_id)
        .bind(attempt)
        .fetch_optional(&mut **tx)
        .await?)
}

/// Queues one follow-up job at the end of its sweep, unless the sweep already has a
/// job with its hash. Returns 1 if queued, else 0.
async fn insert_follow_up(
    tx: &mut Transaction<'static, Any>,
    sweep_id: i64,
    priority: i64,
    max_attempts: i64,
    job: &NewJob,
    now: i64,
) -> Result<usize> {
    let (params, scene, chain) = job_columns(job)?;
    let inserted = sqlx::query(
        "INSERT INTO jobs (sweep_id, ordinal, params, scene, hash, chain, status, priority,
                           max_attempts, created_at, updated_at)
         SELECT $1, next, $2, $3, $4, $5, 'queued', $6, $7, $8, $8
         FROM (SELECT COALESCE(MAX(ordinal), -1) + 1 AS next FROM jobs WHERE sweep_id = $1) AS n
         WHERE NOT EXISTS (SELECT 1 FROM jobs WHERE sweep_id = $1 AND hash = $4)",
    )
    .bind(sweep_id)
    .bind(&params)
    .bind(&scene)
    .bind(&job.hash)
    .bind(&chain)
    .bind(priority)
    .bind(max_attempts)
    .bind(now)
    .execute(&mut **tx)
    .await?
    .rows_affected();
    Ok(inserted as usize)
}

/// The error for a fenced write that matched nothing: `NotFound` for an unknown job,
/// otherwise `Stale`.
async fn stale_or_missing(
    tx: &mut Transaction<'static, Any>,
    job_id: i64,
    attempt: i64,
) -> QueueError {
    match require(&mut **tx, Record::Job(job_id)).await {
        Ok(()) => QueueError::Stale { job_id, attempt },
        Err(e) => e,
    }
}

async fn finish_attempt(
    tx: &mut Transaction<'static, Any>,
    job_id: i64,
    attempt: i64,
    now: i64,
    outcome: AttemptOutcome,
    error: Option<&str>,
) -> Result<()> {
    sqlx::query(
        "UPDATE attempts SET finished_at = $1, outcome = $2, error = $3
         WHERE job_id = $4 AND attempt = $5 AND finished_at IS NULL",
    )
    .bind(now)
    .bind(outcome.as_str())
    .bind(error)
    .bind(job_id)
    .bind(attempt)
    .execute(&mut **tx)
    .await?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn canonical_json_sorts_keys_at_every_level() {
        let a = json!({ "b": [{ "y": 1, "x": 2 }], "a": { "d": null, "c": "s" } });
        assert_eq!(
            to_canonical_json(&a, "spec").unwrap(),
            r#"{"a":{"c":"s","d":null},"b":[{"x":2,"y":1}]}"#
        );
    }

    #[test]
    fn non_finite_errors_are_stored_as_null() {
        assert_eq!(finite(Some(f64::NAN)), None);
        assert_eq!(finite(Some(f64::INFINITY)), None);
        assert_eq!(finite(Some(0.5)), Some(0.5));
    }
}
