//! The values that go into and come out of the queue: statuses, what callers submit,
//! what workers claim and report, and the read models the API returns.
//!
//! Every read model derives `Serialize` and `Deserialize`, so the HTTP layer can return
//! it as is and clients can parse it back.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::error::QueueError;

/// Where a job is in its life. Stored as the lowercase name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub enum JobStatus {
    /// Waiting to be claimed (possibly not before a retry backoff ends).
    Queued,
    /// Claimed by a worker that holds its lease.
    Running,
    /// Finished with a result.
    Succeeded,
    /// Finished with a result whose run diverged (no retry: rerunning gives the same).
    Diverged,
    /// Gave up: a non-retryable error, or out of attempts. `last_error` says why.
    Failed,
    /// Cancelled before it finished.
    Cancelled,
}

impl JobStatus {
    /// All statuses, in lifecycle order.
    pub const ALL: [JobStatus; 6] = [
        JobStatus::Queued,
        JobStatus::Running,
        JobStatus::Succeeded,
        JobStatus::Diverged,
        JobStatus::Failed,
        JobStatus::Cancelled,
    ];

    /// The stored (and serialized) name.
    pub fn as_str(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Succeeded => "succeeded",
            JobStatus::Diverged => "diverged",
            JobStatus::Failed => "failed",
            JobStatus::Cancelled => "cancelled",
        }
    }

    /// Whether the job has stopped for good (until a rerun).
    pub fn is_finished(self) -> bool {
        !matches!(self, JobStatus::Queued | JobStatus::Running)
    }
}

impl fmt::Display for JobStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for JobStatus {
    type Err = QueueError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        JobStatus::ALL
            .into_iter()
            .find(|status| status.as_str() == s)
            .ok_or_else(|| QueueError::Corrupt(format!("unknown job status {s:?}")))
    }
}

/// The status of a result: the two ways a solver run can end with a report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ResultStatus {
    /// The run reached `t_end`; errors are set.
    Succeeded,
    /// The run blew up; errors are usually `None`.
    Diverged,
}

impl ResultStatus {
    /// The stored (and serialized) name.
    pub fn as_str(self) -> &'static str {
        match self {
            ResultStatus::Succeeded => "succeeded",
            ResultStatus::Diverged => "diverged",
        }
    }

    /// The job status a job gets when it finishes with this result.
    pub fn job_status(self) -> JobStatus {
        match self {
            ResultStatus::Succeeded => JobStatus::Succeeded,
            ResultStatus::Diverged => JobStatus::Diverged,
        }
    }
}

impl FromStr for ResultStatus {
    type Err = QueueError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "succeeded" => Ok(ResultStatus::Succeeded),
            "diverged" => Ok(ResultStatus::Diverged),
            other => Err(QueueError::Corrupt(format!(
                "unknown result status {other:?}"
            ))),
        }
    }
}

/// How one attempt at a job ended (the `attempts.outcome` column).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub enum AttemptOutcome {
    /// Completed with a succeeded result.
    Succeeded,
    /// Completed with a diverged result.
    Diverged,
    /// Failed and the job gave up (`failed`).
    Failed,
    /// Stopped because the job was cancelled.
    Cancelled,
    /// Failed with an error; the job was queued again for a retry.
    Error,
    /// The worker stopped heartbeating; the lease expired and the job was rescued.
    LeaseExpired,
    /// The worker shut down and handed the job back to the queue.
    Shutdown,
}

impl AttemptOutcome {
    /// The stored (and serialized) name.
    pub fn as_str(self) -> &'static str {
        match self {
            AttemptOutcome::Succeeded => "succeeded",
            AttemptOutcome::Diverged => "diverged",
            AttemptOutcome::Failed => "failed",
            AttemptOutcome::Cancelled => "cancelled",
            AttemptOutcome::Error => "error",
            AttemptOutcome::LeaseExpired => "lease-expired",
            AttemptOutcome::Shutdown => "shutdown",
        }
    }
}

impl FromStr for AttemptOutcome {
    type Err = QueueError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [
            AttemptOutcome::Succeeded,
            AttemptOutcome::Diverged,
            AttemptOutcome::Failed,
            AttemptOutcome::Cancelled,
            AttemptOutcome::Error,
            AttemptOutcome::LeaseExpired,
            AttemptOutcome::Shutdown,
        ]
        .into_iter()
        .find(|outcome| outcome.as_str() == s)
        .ok_or_else(|| QueueError::Corrupt(format!("unknown attempt outcome {s:?}")))
    }
}

/// Which jobs of a sweep [`Queue::rerun`](crate::Queue::rerun) queues again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Select {
    /// Every finished job (succeeded, diverged, failed, cancelled).
    All,
    /// Jobs that `failed`.
    Failed,
    /// Jobs that `diverged`.
    Diverged,
}

/// A sweep to enqueue: its body as submitted, and one job per point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NewSweep {
    /// Display name.
    pub name: String,
    /// The submitted sweep body, stored verbatim.
    pub spec: Value,
    /// Claim priority of every job of the sweep; higher runs first.
    pub priority: i64,
    /// The points, in order (their index is the job's `ordinal`).
    pub jobs: Vec<NewJob>,
    /// What the sweep's reads need, computed at submission (opaque to the queue;
    /// read back with [`Queue::sweep_plan`](crate::Queue::sweep_plan)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan: Option<Value>,
    /// The most jobs the sweep can grow to by follow-ups (a search's chains); `None`:
    /// just its points (`jobs.len()`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_jobs: Option<usize>,
}

/// One point of a [`NewSweep`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NewJob {
    /// The grid values of this point.
    pub params: Value,
    /// The fully resolved scene the executor runs.
    pub scene: Value,
    /// Content hash of the scene and the solver version; jobs with equal hashes share results.
    pub hash: String,
    /// Executor state the job hands to its follow-ups (see
    /// [`Queue::complete_with_follow_ups`](crate::Queue::complete_with_follow_ups)).
    /// A job with a chain is never finished by reuse: only running it decides what
    /// follows it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chain: Option<Value>,
}

/// What [`Queue::create_sweep`](crate::Queue::create_sweep) did.
///
/// A point is one element of the grid's Cartesian product; a job is one solver run
/// the queue holds. A plain grid has one job per point. A search sweep starts with
/// one job per point and queues follow-up jobs (the bisection's next steps) as jobs
/// finish, up to `max_jobs`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SweepCreated {
    /// The new sweep's id.
    pub id: i64,
    /// Grid points of the sweep (one job each at submission).
    #[serde(default)]
    pub points: usize,
    /// Jobs created now, one per point (reused ones included); a search sweep adds
    /// follow-ups later (`total` of `GET /v1/sweeps/{id}`).
    pub jobs: usize,
    /// Jobs that were finished at once by reusing an earlier result with the same hash.
    pub reused: usize,
    /// The most jobs the sweep can grow to: `points` for a plain grid; for a search,
    /// `points` times its most runs per point (ceil(log2((hi - lo) / tol)) + 1).
    #[serde(default)]
    pub max_jobs: usize,
}

/// A job a worker has claimed: the lease is held by `(job_id, attempt)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Claimed {
    /// The job.
    pub job_id: i64,
    /// Its sweep.
    pub sweep_id: i64,
    /// The attempt number: the fencing token every later write of this run must carry.
    pub attempt: i64,
    /// The fully resolved scene to run.
    pub scene: Value,
    /// The grid values of the point.
    pub params: Value,
    /// The executor state the job carries, if it is part of a chain.
    pub chain: Option<Value>,
    /// The worker that holds the lease.
    pub worker: String,
}

/// The answer to a heartbeat.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Heartbeat {
    /// The attempt still holds the lease (and it was extended). When false, the job was
    /// rescued, claimed again or finished: stop and write nothing.
    pub held: bool,
    /// Someone asked to cancel the job: stop and call
    /// [`Queue::mark_cancelled`](crate::Queue::mark_cancelled).
    pub cancel_requested: bool,
}

impl Heartbeat {
    /// Whether the running attempt should stop (lease lost or cancel requested).
    pub fn should_stop(&self) -> bool {
        !self.held || self.cancel_requested
    }
}

/// A finished solver run, as a worker reports it to
/// [`Queue::complete`](crate::Queue::complete).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Succeeded or diverged.
    pub status: ResultStatus,
    /// eq. 40, relative RMS error at the last snapshot; `None` when diverged. Non-finite
    /// values are stored as `None`.
    pub l_error: Option<f64>,
    /// eq. 41, maximum error at the last snapshot, Pa; `None` when diverged.
    pub m_error: Option<f64>,
    /// Wall-clock time of the run, s.
    pub wall_s: f64,
    /// Time steps taken.
    pub steps: i64,
    /// Number of particles.
    pub particles: i64,
    /// Particle spacing the run used, when the executor has one.
    #[serde(default)]
    pub dx: Option<f64>,
    /// Courant number the run used, when the executor has one.
    #[serde(default)]
    pub cfl: Option<f64>,
    /// The run's probes (opaque JSON; `None` when it had none).
    #[serde(default)]
    pub probes: Option<Value>,
    /// The run's signed shift against the exact field, when it has one.
    #[serde(default)]
    pub shift: Option<f64>,
    /// The run's field samples (opaque JSON; `None` without).
    #[serde(default)]
    pub samples: Option<Value>,
    /// The full solver report.
    pub report: Value,
}

/// Number of jobs in each status.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct StatusCounts {
    /// Jobs `queued`.
    pub queued: i64,
    /// Jobs `running`.
    pub running: i64,
    /// Jobs `succeeded`.
    pub succeeded: i64,
    /// Jobs `diverged`.
    pub diverged: i64,
    /// Jobs `failed`.
    pub failed: i64,
    /// Jobs `cancelled`.
    pub cancelled: i64,
}

impl StatusCounts {
    /// All jobs.
    pub fn total(&self) -> i64 {
        self.queued + self.running + self.finished()
    }

    /// Jobs that are done (succeeded, diverged, failed or cancelled).
    pub fn finished(&self) -> i64 {
        self.succeeded + self.diverged + self.failed + self.cancelled
    }

    /// The count for one status.
    pub fn get(&self, status: JobStatus) -> i64 {
        match status {
            JobStatus::Queued => self.queued,
            JobStatus::Running => self.running,
            JobStatus::Succeeded => self.succeeded,
            JobStatus::Diverged => self.diverged,
            JobStatus::Failed => self.failed,
            JobStatus::Cancelled => self.cancelled,
        }
    }

    /// Whether nothing is left to do (no job queued or running).
    pub fn is_idle(&self) -> bool {
        self.queued == 0 && self.running == 0
    }

    pub(crate) fn add(&mut self, status: JobStatus, n: i64) {
        match status {
            JobStatus::Queued => self.queued += n,
            JobStatus::Running => self.running += n,
            JobStatus::Succeeded => self.succeeded += n,
            JobStatus::Diverged => self.diverged += n,
            JobStatus::Failed => self.failed += n,
            JobStatus::Cancelled => self.cancelled += n,
        }
    }
}

/// A sweep in a listing (no spec).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SweepSummary {
    /// The sweep's id.
    pub id: i64,
    /// Display name.
    pub name: String,
    /// Claim priority of its jobs.
    pub priority: i64,
    /// When it was submitted, unix ms.
    pub created_at: i64,
    /// Grid points (the jobs the submission created).
    #[serde(default)]
    pub points: i64,
    /// Jobs so far: the points' jobs plus a search's follow-ups (at most `max_jobs`).
    pub total: i64,
    /// The most jobs the sweep can grow to (`total` for a plain grid).
    #[serde(default)]
    pub max_jobs: i64,
    /// Jobs per status. A job is counted once, by its status now: a rerun job is
    /// `queued` or `running` until its new attempt ends; a cancelled rerun goes back
    /// to the status of the result it still shows (`succeeded`, `diverged`), so
    /// `cancelled` counts only jobs stopped before they had any result.
    pub counts: StatusCounts,
    /// Jobs whose result was copied from an earlier job with the same scene and
    /// solver version (not run again); a rerun job counts until its new result lands.
    #[serde(default)]
    pub reused: i64,
    /// 0..1: the jobs done, i.e. `succeeded`, `diverged` or `failed`, plus the
    /// fraction run of `running` ones, over `max_jobs` while any job is queued or
    /// running (for a search an upper bound on its jobs, so its progress is a lower
    /// bound that jumps up when the search ends early), over `total` once none is.
    /// `cancelled` jobs count as not done, so a cancelled sweep stays below 1 (and
    /// is `finished`). 1 when the sweep has no jobs.
    pub progress: f64,
    /// No job is queued or running: nothing more will run unless rerun.
    pub finished: bool,
}

/// One sweep with its spec, counts and progress.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SweepStatus {
    /// The sweep's id.
    pub id: i64,
    /// Display name.
    pub name: String,
    /// The submitted sweep body.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub spec: Value,
    /// Claim priority of its jobs.
    pub priority: i64,
    /// When it was submitted, unix ms.
    pub created_at: i64,
    /// Grid points (the jobs the submission created).
    #[serde(default)]
    pub points: i64,
    /// Jobs so far: the points' jobs plus a search's follow-ups (at most `max_jobs`).
    pub total: i64,
    /// The most jobs the sweep can grow to (`total` for a plain grid).
    #[serde(default)]
    pub max_jobs: i64,
    /// Jobs per status. A job is counted once, by its status now: a rerun job is
    /// `queued` or `running` until its new attempt ends; a cancelled rerun goes back
    /// to the status of the result it still shows (`succeeded`, `diverged`), so
    /// `cancelled` counts only jobs stopped before they had any result.
    pub counts: StatusCounts,
    /// Jobs whose result was copied from an earlier job with the same scene and
    /// solver version (not run again); a rerun job counts until its new result lands.
    #[serde(default)]
    pub reused: i64,
    /// 0..1: the jobs done, i.e. `succeeded`, `diverged` or `failed`, plus the
    /// fraction run of `running` ones, over `max_jobs` while any job is queued or
    /// running (for a search an upper bound on its jobs, so its progress is a lower
    /// bound that jumps up when the search ends early), over `total` once none is.
    /// `cancelled` jobs count as not done, so a cancelled sweep stays below 1 (and
    /// is `finished`). 1 when the sweep has no jobs.
    pub progress: f64,
    /// No job is queued or running: nothing more will run unless rerun.
    pub finished: bool,
}

/// One point of a sweep with its current result (result fields are `None` while it has none).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ResultRow {
    /// The job.
    pub job_id: i64,
    /// Position of the point in its sweep.
    pub ordinal: i64,
    /// The grid values.
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub params: Value,
    /// The job's status (a rerun job is `queued` or `running` while its previous
    /// result is still shown).
    pub status: JobStatus,
    /// eq. 40, relative RMS error.
    pub l_error: Option<f64>,
    /// eq. 41, maximum error, Pa.
    pub m_error: Option<f64>,
    /// Wall-clock time of the run, s.
    pub wall_s: Option<f64>,
    /// Time steps to t_end, as planned (the report's `steps`; one meaning of the
    /// name everywhere).
    pub steps: Option<i64>,
    /// Time steps taken (the report's `steps_done`): fewer than `steps` when the
    /// run diverged.
    #[serde(default)]
    pub steps_done: Option<i64>,
    /// Number of particles.
    pub particles: Option<i64>,
    /// Particle spacing the run used (`None` without a result, or for a result
    /// stored before the column existed).
    pub dx_run: Option<f64>,
    /// Courant number the run used.
    pub cfl_run: Option<f64>,
    /// The run's probes, as the executor stored them (`None` without).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Vec<Object>>))]
    pub probes: Option<Value>,
    /// The run's signed shift against the exact field at t_end, m (`None`
    /// without a result or an exact solution).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shift: Option<f64>,
    /// The run's field samples, as the executor stored them: read for
    /// self-convergence, never listed (they are in the job's report).
    #[serde(skip)]
    pub samples: Option<Value>,
    /// The chain state the job carries (a search's), as stored: read for the
    /// target answer, never listed (it is in the job's detail).
    #[serde(skip)]
    pub chain: Option<Value>,
    /// The attempt that computed the row's result, counted in the job that ran it:
    /// this job, or for a reused result the job `reused_from` (so a reused result
    /// says `attempt: 1` of the job it came from). Without a result, the job's
    /// attempts so far (0: not yet claimed). 0 only for results reused before
    /// migration 0006 recorded where they came from.
    pub attempt: i64,
    /// The current result was copied from another job with the same hash.
    pub reused: bool,
    /// The job that computed the reused result (null unless `reused`).
    #[serde(default)]
    pub reused_from: Option<i64>,
    /// Why the row has no errors: a diverged result's `reason` (its report's, e.g.
    /// "the pressure grew ..."), a failed job's last error; left out otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// One attempt at a job.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct AttemptRecord {
    /// Attempt number.
    pub attempt: i64,
    /// The worker that claimed it.
    pub worker: String,
    /// Claimed at, unix ms.
    pub started_at: i64,
    /// Ended at, unix ms (`None` while running).
    pub finished_at: Option<i64>,
    /// How it ended (`None` while running).
    pub outcome: Option<AttemptOutcome>,
    /// `outcome` under the name a job, a result and a row give how they ended
    /// (`outcome` stays, for the readers that know it).
    #[serde(default)]
    pub status: Option<AttemptOutcome>,
    /// The error, for failed and expired attempts.
    pub error: Option<String>,
}

/// A stored result row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredResult {
    /// Result id.
    pub id: i64,
    /// The job it belongs to.
    pub job_id: i64,
    /// The attempt that produced it (0: copied from another job).
    pub attempt: i64,
    /// Succeeded or diverged.
    pub status: ResultStatus,
    /// eq. 40, relative RMS error.
    pub l_error: Option<f64>,
    /// eq. 41, maximum error, Pa.
    pub m_error: Option<f64>,
    /// Wall-clock time of the run, s.
    pub wall_s: f64,
    /// Time steps taken.
    pub steps: i64,
    /// Number of particles.
    pub particles: i64,
    /// The full solver report.
    pub report: Value,
    /// Written at, unix ms.
    pub created_at: i64,
    /// Whether this is the job's current result (older ones are history).
    pub current: bool,
}

/// One job with its attempts and current result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobDetail {
    /// The job's id.
    pub id: i64,
    /// Its sweep.
    pub sweep_id: i64,
    /// Position in the sweep.
    pub ordinal: i64,
    /// The grid values.
    pub params: Value,
    /// The fully resolved scene.
    pub scene: Value,
    /// Content hash (scene + solver version).
    pub hash: String,
    /// The executor state it carries in a chain of jobs (e.g. a search's bracket).
    pub chain: Option<Value>,
    /// Current status.
    pub status: JobStatus,
    /// Current (or last) attempt number.
    pub attempt: i64,
    /// Failed attempts allowed before the job fails.
    pub max_attempts: i64,
    /// Progress of the running attempt, 0..1 (1 once finished with a result).
    pub progress: f64,
    /// The last error, for failed or retrying jobs.
    pub last_error: Option<String>,
    /// The job whose result was copied as the current result, if any.
    pub reused_from: Option<i64>,
    /// Not claimable before this time, unix ms (retry backoff; 0 when none).
    pub not_before: i64,
    /// A cancel was requested while it ran.
    pub cancel_requested: bool,
    /// Worker holding the lease, while running.
    pub lease_owner: Option<String>,
    /// When the lease expires, unix ms, while running.
    pub lease_expires_at: Option<i64>,
    /// Created at, unix ms.
    pub created_at: i64,
    /// Last changed at, unix ms.
    pub updated_at: i64,
    /// Every attempt, oldest first.
    pub attempts: Vec<AttemptRecord>,
    /// The current result, with its report.
    pub result: Option<StoredResult>,
}

/// What a sweep's cancel did ([`crate::Queue::cancel_sweep_counts`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Cancelled {
    /// Queued jobs stopped at once (each `cancelled`, or a rerun job back at the
    /// status of the result it still shows).
    pub queued: usize,
    /// Running jobs asked to stop: each stops at its next heartbeat, or finishes
    /// with its result if it ends first.
    pub running: usize,
}
