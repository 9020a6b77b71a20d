//! The HTTP bodies: the contract of DESIGN.md ("HTTP API"), each with its OpenAPI
//! schema. They are built from the queue's read models and the solver's convergence
//! groups, so the wire format stays fixed when those change.

use cspm_queue::{
    AttemptRecord, JobDetail, ResultRow, StatusCounts, StoredResult, SweepCreated, SweepStatus,
    SweepSummary,
};
use cspm_solver::metrics::Rate;
use cspm_solver::scene::{Integrator, Kinematics, Method};
use cspm_solver::search::{Search, StabilityGroup, StabilityMap};
use cspm_solver::sweep::{ConvergenceGroup, GroupPoint};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use utoipa::ToSchema;

/// A sweep as submitted: a case, scene overrides and a grid whose Cartesian product
/// is the set of points. (Documentation of the body `POST /v1/sweeps` parses with
/// the solver's `SweepSpec`; unknown fields are rejected.)
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({"name": "table1 convergence", "case": "pulse",
    "scene": {"numerics": {"h_ratio": 1.45}},
    "grid": {"dx": [0.02, 0.04, 0.06, 0.08, 0.1], "cfl": [0.1], "method": ["cspm", "sph"]},
    "priority": 0}))]
pub struct SweepBody {
    /// Free-text name.
    #[serde(default)]
    pub name: Option<String>,
    /// Built-in case to start from: `pulse`, `soft`, `rigid`, `absorbing`. Without it
    /// `scene` is the whole scene.
    #[serde(default)]
    pub case: Option<String>,
    /// Scene fields to change (nested objects, as in a scene file).
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub scene: Option<Value>,
    /// Scene keys (short names `dx`, `cfl`, `h_ratio`, `method`, or dotted paths such
    /// as `numerics.kinematics`) to lists of values.
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub grid: Option<Value>,
    /// Higher runs first. Default 0.
    #[serde(default)]
    pub priority: Option<i64>,
    /// Instead of listing values of `key`, bisect on it for every point of the grid
    /// until the stability limit is bracketed within `tol`: each bisection step is a
    /// job, queued when the one before it finishes. Read the limits at
    /// `GET /v1/sweeps/{id}/stability`.
    #[serde(default)]
    pub search: Option<SearchBody>,
}

/// A stability search: bisect on `key` in `[lo, hi]` to within `tol`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({"key": "cfl", "lo": 0.1, "hi": 3.0, "tol": 0.01}))]
pub struct SearchBody {
    /// Scene key searched on (short name or dotted path; not also a grid key).
    /// Default `cfl`.
    #[serde(default)]
    pub key: Option<String>,
    /// Lower end of the range, > 0.
    pub lo: f64,
    /// Upper end of the range, > lo.
    pub hi: f64,
    /// Bracket width at which the search stops, > 0 (at most 40 runs per point).
    pub tol: f64,
}

impl From<Search> for SearchBody {
    fn from(s: Search) -> Self {
        SearchBody {
            key: Some(s.key),
            lo: s.lo,
            hi: s.hi,
            tol: s.tol,
        }
    }
}

/// The stability limit of one group of runs (the runs that differ only in the key).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StabilityGroupBody {
    /// The params the runs share (every grid key but the searched one).
    #[schema(value_type = Object)]
    pub group: Map<String, Value>,
    /// Particle spacing run, m.
    pub dx: f64,
    /// h / dx.
    pub h_ratio: f64,
    /// `cspm`, `sph`, `sph-printed` or `cspm-adjoint`.
    #[schema(value_type = String)]
    pub method: Method,
    /// `leapfrog` or `liu-leapfrog`.
    #[schema(value_type = String)]
    pub integrator: Integrator,
    /// `fixed` or `lagrangian`.
    #[schema(value_type = String)]
    pub kinematics: Kinematics,
    /// Largest value of the key at which a run was stable (null: none was), as
    /// run: for `cfl` the run's `c0 dt / dx`, for `dx` the spacing fitted to the
    /// domain.
    pub largest_stable: Option<f64>,
    /// Smallest value above `largest_stable` at which a run diverged (null: none
    /// did), as run.
    pub smallest_unstable: Option<f64>,
    /// The value asked for (grid or bisection) of the `largest_stable` run.
    pub largest_stable_requested: Option<f64>,
    /// The value asked for of the `smallest_unstable` run.
    pub smallest_unstable_requested: Option<f64>,
    /// l_error of the run at `largest_stable` (a run just below a limit can finish
    /// without blowing up and still be far off).
    pub l_error_at_stable: Option<f64>,
    /// Diverged runs below `largest_stable`: stability is not monotone in the key.
    pub unstable_below: usize,
    /// Finished runs (succeeded or diverged).
    pub runs: usize,
    /// Runs still queued or running.
    pub pending: usize,
    /// Nothing pending and, for a search, the bracket is within `tol` (or an end of
    /// the range was reached).
    pub resolved: bool,
}

impl From<StabilityGroup> for StabilityGroupBody {
    fn from(g: StabilityGroup) -> Self {
        StabilityGroupBody {
            group: g.group,
            dx: g.dx,
            h_ratio: g.h_ratio,
            method: g.method,
            integrator: g.integrator,
            kinematics: g.kinematics,
            largest_stable: g.largest_stable,
            smallest_unstable: g.smallest_unstable,
            largest_stable_requested: g.largest_stable_requested,
            smallest_unstable_requested: g.smallest_unstable_requested,
            l_error_at_stable: g.l_error_at_stable,
            unstable_below: g.unstable_below,
            runs: g.runs,
            pending: g.pending,
            resolved: g.resolved,
        }
    }
}

/// `GET /v1/sweeps/{id}/stability`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StabilityBody {
    /// The sweep.
    pub sweep_id: i64,
    /// The key the limits are of, as a dotted path (`numerics.cfl`).
    pub key: String,
    /// The sweep's search, if it has one.
    pub search: Option<SearchBody>,
    /// One group per combination of the other params, in sweep order.
    pub groups: Vec<StabilityGroupBody>,
}

impl StabilityBody {
    /// The body for `map` of sweep `sweep_id`.
    pub fn new(sweep_id: i64, map: StabilityMap) -> Self {
        StabilityBody {
            sweep_id,
            key: map.key,
            search: map.search.map(Into::into),
            groups: map.groups.into_iter().map(Into::into).collect(),
        }
    }
}

/// What `POST /v1/sweeps` created.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct SweepCreatedBody {
    /// The new sweep's id.
    pub id: i64,
    /// Number of jobs (points) in the sweep.
    pub jobs: usize,
    /// Jobs finished at once by reusing an earlier result of the same scene and
    /// solver version.
    pub reused: usize,
}

impl From<SweepCreated> for SweepCreatedBody {
    fn from(c: SweepCreated) -> Self {
        SweepCreatedBody {
            id: c.id,
            jobs: c.jobs,
            reused: c.reused,
        }
    }
}

/// Number of jobs in each status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct CountsBody {
    /// Waiting to run.
    pub queued: i64,
    /// Running now.
    pub running: i64,
    /// Finished with a result.
    pub succeeded: i64,
    /// Finished with a result whose run blew up.
    pub diverged: i64,
    /// Gave up with an error.
    pub failed: i64,
    /// Cancelled before finishing.
    pub cancelled: i64,
}

impl From<StatusCounts> for CountsBody {
    fn from(c: StatusCounts) -> Self {
        CountsBody {
            queued: c.queued,
            running: c.running,
            succeeded: c.succeeded,
            diverged: c.diverged,
            failed: c.failed,
            cancelled: c.cancelled,
        }
    }
}

/// One sweep of a listing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepSummaryBody {
    /// The sweep's id.
    pub id: i64,
    /// Display name.
    pub name: String,
    /// Claim priority of its jobs.
    pub priority: i64,
    /// Submitted at, unix ms.
    pub created_at: i64,
    /// Number of jobs.
    pub total: i64,
    /// Jobs per status.
    pub counts: CountsBody,
    /// 0..1: finished jobs plus the progress of running ones, over all jobs.
    pub progress: f64,
    /// No job is queued or running.
    pub finished: bool,
}

impl From<SweepSummary> for SweepSummaryBody {
    fn from(s: SweepSummary) -> Self {
        SweepSummaryBody {
            finished: s.counts.is_idle(),
            id: s.id,
            name: s.name,
            priority: s.priority,
            created_at: s.created_at,
            total: s.total,
            counts: s.counts.into(),
            progress: s.progress,
        }
    }
}

/// `GET /v1/sweeps`: a page of sweeps, newest first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepListBody {
    /// The sweeps of this page.
    pub sweeps: Vec<SweepSummaryBody>,
    /// Page size asked for.
    pub limit: i64,
    /// Sweeps skipped.
    pub offset: i64,
}

/// `GET /v1/sweeps/{id}`: one sweep with its spec, counts and progress.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepStatusBody {
    /// The sweep's id.
    pub id: i64,
    /// Display name.
    pub name: String,
    /// The sweep body as submitted.
    #[schema(value_type = Object)]
    pub spec: Value,
    /// Claim priority of its jobs.
    pub priority: i64,
    /// Submitted at, unix ms.
    pub created_at: i64,
    /// Number of jobs.
    pub total: i64,
    /// Jobs per status.
    pub counts: CountsBody,
    /// 0..1: finished jobs plus the progress of running ones, over all jobs.
    pub progress: f64,
    /// No job is queued or running.
    pub finished: bool,
}

impl From<SweepStatus> for SweepStatusBody {
    fn from(s: SweepStatus) -> Self {
        SweepStatusBody {
            finished: s.counts.is_idle(),
            id: s.id,
            name: s.name,
            spec: s.spec,
            priority: s.priority,
            created_at: s.created_at,
            total: s.total,
            counts: s.counts.into(),
            progress: s.progress,
        }
    }
}

/// One point of a sweep with its current result (result fields are null while it
/// has none).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ResultRowBody {
    /// The job.
    pub job_id: i64,
    /// Position of the point in its sweep.
    pub ordinal: i64,
    /// The grid values of the point.
    #[schema(value_type = Object)]
    pub params: Value,
    /// `queued`, `running`, `succeeded`, `diverged`, `failed` or `cancelled` (a rerun
    /// job is `queued` while its previous result is still shown).
    pub status: String,
    /// eq. 40 (relative RMS error) at the last snapshot; null when diverged.
    pub l_error: Option<f64>,
    /// eq. 41 (maximum error) at the last snapshot, Pa; null when diverged.
    pub m_error: Option<f64>,
    /// Wall time of the run, s.
    pub wall_s: Option<f64>,
    /// Time steps taken.
    pub steps: Option<i64>,
    /// Fluid particles.
    pub particles: Option<i64>,
    /// Particle spacing the run used, m: the grid's `dx` fitted to a whole number
    /// of intervals of the domain (equal to it when it divides the domain).
    pub dx_run: Option<f64>,
    /// Courant number the run used, `c0 dt / dx` (dt shrinks to end on t_end).
    pub cfl_run: Option<f64>,
    /// The job's current (or last) attempt number; 0 when never run (reused).
    pub attempt: i64,
    /// The result was copied from an earlier job with the same scene.
    pub reused: bool,
}

impl From<ResultRow> for ResultRowBody {
    fn from(r: ResultRow) -> Self {
        ResultRowBody {
            job_id: r.job_id,
            ordinal: r.ordinal,
            params: r.params,
            status: r.status.as_str().to_string(),
            l_error: r.l_error,
            m_error: r.m_error,
            wall_s: r.wall_s,
            steps: r.steps,
            particles: r.particles,
            dx_run: r.dx_run,
            cfl_run: r.cfl_run,
            attempt: r.attempt,
            reused: r.reused,
        }
    }
}

/// `GET /v1/sweeps/{id}/results`: one row per point, in sweep order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ResultsBody {
    /// The sweep.
    pub sweep_id: i64,
    /// The rows.
    pub results: Vec<ResultRowBody>,
}

/// A convergence rate estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RateBody {
    /// eq. 42 between the coarsest and the finest point.
    pub endpoints: f64,
    /// Least-squares slope of ln(error) against ln(particles) over all points, negated.
    pub fit: f64,
}

impl From<Rate> for RateBody {
    fn from(r: Rate) -> Self {
        RateBody {
            endpoints: r.endpoints,
            fit: r.fit,
        }
    }
}

/// One point of a convergence group.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct GroupPointBody {
    /// Particle spacing run, m (the grid's dx fitted to the domain).
    pub dx: f64,
    /// Fluid particles.
    pub particles: f64,
    /// eq. 40.
    pub l_error: f64,
    /// eq. 41, Pa.
    pub m_error: f64,
}

impl From<GroupPoint> for GroupPointBody {
    fn from(p: GroupPoint) -> Self {
        GroupPointBody {
            dx: p.dx,
            particles: p.particles,
            l_error: p.l_error,
            m_error: p.m_error,
        }
    }
}

/// Points that differ only in dx, with their rates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ConvergenceGroupBody {
    /// The params the points share (every grid key but dx).
    #[schema(value_type = Object)]
    pub group: Map<String, Value>,
    /// The points with a result, coarsest first.
    pub points: Vec<GroupPointBody>,
    /// Rate of l_error; null with fewer than two spacings.
    pub rate_l: Option<RateBody>,
    /// Rate of m_error; null with fewer than two spacings.
    pub rate_m: Option<RateBody>,
    /// The group's points left out of the fits (not finished, diverged, an error
    /// with no finite positive value), each with its reason.
    pub excluded: Vec<ExcludedPointBody>,
}

/// A point of a convergence group left out of its fits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ExcludedPointBody {
    /// The point's grid values.
    #[schema(value_type = Object)]
    pub params: Map<String, Value>,
    /// Particle spacing run, m.
    pub dx: f64,
    /// Why it is left out.
    pub reason: String,
}

impl From<ConvergenceGroup> for ConvergenceGroupBody {
    fn from(g: ConvergenceGroup) -> Self {
        ConvergenceGroupBody {
            group: g.group,
            points: g.points.into_iter().map(Into::into).collect(),
            rate_l: g.rate_l.map(Into::into),
            rate_m: g.rate_m.map(Into::into),
            excluded: g
                .excluded
                .into_iter()
                .map(|e| ExcludedPointBody {
                    params: e.params,
                    dx: e.dx,
                    reason: e.reason,
                })
                .collect(),
        }
    }
}

/// `GET /v1/sweeps/{id}/convergence`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ConvergenceBody {
    /// The sweep.
    pub sweep_id: i64,
    /// One group per combination of the non-dx params, in sweep order.
    pub convergence: Vec<ConvergenceGroupBody>,
}

/// `POST /v1/sweeps/{id}/rerun` body.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct RerunBody {
    /// Which finished jobs to queue again: `all`, `failed` or `diverged`.
    #[schema(example = "diverged")]
    pub select: String,
}

/// What a rerun queued.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct RerunResponse {
    /// The sweep.
    pub sweep_id: i64,
    /// The selection.
    pub select: String,
    /// Jobs queued again (each gets a new attempt; earlier attempts and results stay
    /// as history).
    pub queued: usize,
}

/// What a cancel did.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct CancelResponse {
    /// The sweep.
    pub sweep_id: i64,
    /// Jobs cancelled (queued ones at once, running ones at their next heartbeat).
    pub cancelled: usize,
}

/// One attempt at a job.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct AttemptBody {
    /// Attempt number.
    pub attempt: i64,
    /// The worker that ran it.
    pub worker: String,
    /// Claimed at, unix ms.
    pub started_at: i64,
    /// Ended at, unix ms; null while running.
    pub finished_at: Option<i64>,
    /// How it ended: `succeeded`, `diverged`, `failed`, `cancelled`, `error` (retried),
    /// `lease-expired`, `shutdown` (handed back); null while running.
    pub outcome: Option<String>,
    /// The error, for failed and expired attempts.
    pub error: Option<String>,
}

impl From<AttemptRecord> for AttemptBody {
    fn from(a: AttemptRecord) -> Self {
        AttemptBody {
            attempt: a.attempt,
            worker: a.worker,
            started_at: a.started_at,
            finished_at: a.finished_at,
            outcome: a.outcome.map(|o| o.as_str().to_string()),
            error: a.error,
        }
    }
}

/// A stored result of a job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StoredResultBody {
    /// Result id.
    pub id: i64,
    /// The attempt that produced it (0: copied from another job).
    pub attempt: i64,
    /// `succeeded` or `diverged`.
    pub status: String,
    /// eq. 40.
    pub l_error: Option<f64>,
    /// eq. 41, Pa.
    pub m_error: Option<f64>,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// Time steps taken.
    pub steps: i64,
    /// Fluid particles.
    pub particles: i64,
    /// Written at, unix ms.
    pub created_at: i64,
    /// Whether this is the job's current result.
    pub current: bool,
    /// The solver's full report (`cspm run`'s JSON); only on the current result.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    #[schema(value_type = Option<Object>)]
    pub report: Option<Value>,
}

impl StoredResultBody {
    fn new(r: StoredResult, with_report: bool) -> Self {
        StoredResultBody {
            id: r.id,
            attempt: r.attempt,
            status: r.status.as_str().to_string(),
            l_error: r.l_error,
            m_error: r.m_error,
            wall_s: r.wall_s,
            steps: r.steps,
            particles: r.particles,
            created_at: r.created_at,
            current: r.current,
            report: with_report.then_some(r.report),
        }
    }
}

/// `GET /v1/jobs/{id}`: one job with its attempts, progress and result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobBody {
    /// The job's id.
    pub id: i64,
    /// Its sweep.
    pub sweep_id: i64,
    /// Position in the sweep.
    pub ordinal: i64,
    /// The grid values.
    #[schema(value_type = Object)]
    pub params: Value,
    /// The fully resolved scene the solver runs.
    #[schema(value_type = Object)]
    pub scene: Value,
    /// Identity for reuse: hash of the scene and the solver version.
    pub hash: String,
    /// In a search sweep, the bracket this job was run in: `{key, lo, hi, tol,
    /// lo_stable, hi_unstable}`; null otherwise.
    #[schema(value_type = Option<Object>)]
    pub chain: Option<Value>,
    /// Current status.
    pub status: String,
    /// Current (or last) attempt number.
    pub attempt: i64,
    /// Failed attempts allowed before the job fails.
    pub max_attempts: i64,
    /// Progress of the running attempt, 0..1 (1 once finished with a result).
    pub progress: f64,
    /// The last error, for failed or retrying jobs.
    pub last_error: Option<String>,
    /// The job whose result was copied, if reused.
    pub reused_from: Option<i64>,
    /// A cancel was requested while it ran.
    pub cancel_requested: bool,
    /// The worker holding the lease, while running.
    pub lease_owner: Option<String>,
    /// When the lease expires, unix ms, while running.
    pub lease_expires_at: Option<i64>,
    /// Created at, unix ms.
    pub created_at: i64,
    /// Last changed at, unix ms.
    pub updated_at: i64,
    /// Every attempt, oldest first.
    pub attempts: Vec<AttemptBody>,
    /// The current result, with the solver's report.
    pub result: Option<StoredResultBody>,
    /// Every result the job ever had, oldest first, without reports.
    pub history: Vec<StoredResultBody>,
}

impl JobBody {
    /// The body of `job`, with `history` as its result history.
    pub fn new(job: JobDetail, history: Vec<StoredResult>) -> Self {
        JobBody {
            id: job.id,
            sweep_id: job.sweep_id,
            ordinal: job.ordinal,
            params: job.params,
            scene: job.scene,
            hash: job.hash,
            chain: job.chain,
            status: job.status.as_str().to_string(),
            attempt: job.attempt,
            max_attempts: job.max_attempts,
            progress: job.progress,
            last_error: job.last_error,
            reused_from: job.reused_from,
            cancel_requested: job.cancel_requested,
            lease_owner: job.lease_owner,
            lease_expires_at: job.lease_expires_at,
            created_at: job.created_at,
            updated_at: job.updated_at,
            attempts: job.attempts.into_iter().map(Into::into).collect(),
            result: job.result.map(|r| StoredResultBody::new(r, true)),
            history: history
                .into_iter()
                .map(|r| StoredResultBody::new(r, false))
                .collect(),
        }
    }
}

/// `GET /healthz`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct HealthBody {
    /// `ok` when the database answers.
    pub status: String,
    /// Version of this service.
    pub version: String,
    /// Solver version (part of every job's identity hash).
    pub solver_version: String,
    /// Jobs waiting to run.
    pub queue_depth: i64,
}

/// The error body: `{"error": {"code", "field", "message"}}`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({"error": {"code": "invalid", "field": "grid.dx[2]",
    "message": "must be positive, got -0.1"}}))]
pub struct ErrorBody {
    /// What went wrong.
    pub error: ErrorDetail,
}

/// The content of an [`ErrorBody`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct ErrorDetail {
    /// Machine-readable kind: `invalid` (422), `malformed_json` (400), `bad_request`
    /// (400), `unsupported_media_type` (415), `not_found` (404), `payload_too_large`
    /// (413), `method_not_allowed` (405), `timeout` (408), `unauthorized` (401),
    /// `too_many_requests` (429), `unavailable` (503), `internal` (500).
    pub code: String,
    /// The offending field as a dotted path (`grid.dx[2]`, `scene.numerics.dx`,
    /// `case`, `body`, `select`, `id`), or null.
    pub field: Option<String>,
    /// What is wrong, for a person.
    pub message: String,
}
