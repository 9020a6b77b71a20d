//! The HTTP bodies: the contract of DESIGN.md ("HTTP API"), each with its OpenAPI
//! schema. Where the wire format is a domain type's serde form (the queue's read
//! models, the study's convergence groups and stability map), the body is that
//! type, its schema derived on it (the `openapi` feature of `cspm-queue`,
//! `cspm-study` and `cspm-solver`); this module holds only the envelopes and what has no domain
//! type: the sweep body's documentation, a job with its history, health, errors.

use cspm_queue::{AttemptRecord, JobDetail, ResultRow, StoredResult, SweepSummary};
use cspm_study::convergence::{ConvergenceGroup, SpaceTimeGroup};
use cspm_study::search::Search;
use cspm_study::stability::{StabilityGroup, StabilityMap};
use cspm_study::target::Target;
use cspm_study::target_map::{TargetGroup, TargetMap};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;

/// A sweep as submitted: a case, scene overrides and a grid whose Cartesian product
/// is the set of points. (Documentation of the body `POST /v1/sweeps` parses with
/// the study's `SweepSpec`; unknown fields are rejected.)
///
/// Limits the schema cannot state, each checked at submission and refused with 422
/// naming the field: the grid's product is at most `limits.max_sweep_points` (2000)
/// points; every grid key is a scene field and every value valid there; every
/// point's scene is within `limits.max_particles` (2,000,000: the domain over dx),
/// `limits.max_steps` (50,000,000: t_end / dt), `limits.max_snapshots` (1000),
/// `limits.max_field_values` (3,000,000) and `limits.max_particle_steps` (2e11);
/// h_ratio within the solver's range; `search.hi` above `search.lo`, at most 40 runs
/// per point (ceil(log2((hi - lo) / tol)) + 1), and `search.key` a scene key that is
/// not in the grid; `target` not with `search` nor with `dx`, `cfl` or `h_ratio`
/// in the grid, its `cfl` lo below hi, at most 8 `h_ratios` and 200 runs per point,
/// and every h/dx valid at the bottom of its CFL range at `coarse_dx`. The server's
/// own values are in its `config/default.toml`.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"name": "table1 convergence", "case": "pulse",
    "scene": {"numerics": {"h_ratio": 1.45}},
    "grid": {"dx": [0.02, 0.04, 0.06, 0.08, 0.1], "cfl": [0.1], "method": ["cspm", "sph"]},
    "priority": 0}))]
pub struct SweepBody {
    /// Free-text name (default empty).
    #[serde(default)]
    pub name: String,
    /// Built-in case to start from. Without it `scene` is the whole scene.
    #[serde(default)]
    #[schema(schema_with = case_schema)]
    pub case: Option<String>,
    /// Scene fields to change (nested objects, as in a scene file).
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub scene: Option<Value>,
    /// Scene keys (short names `dx`, `cfl`, `h_ratio`, `method`, or dotted paths such
    /// as `numerics.kinematics`) to lists of values, each list non-empty. Default:
    /// no grid, one point.
    #[serde(default)]
    #[schema(schema_with = grid_schema)]
    pub grid: Value,
    /// Higher runs first. Default 0.
    #[serde(default)]
    pub priority: i64,
    /// Instead of listing values of `key`, bisect on it for every point of the grid
    /// until the stability limit is bracketed within `tol`: each bisection step is a
    /// job, queued when the one before it finishes. Read the limits at
    /// `GET /v1/sweeps/{id}/stability`.
    #[serde(default)]
    pub search: Option<Search>,
    /// Instead of listing dx, cfl and h_ratio, search them for every point of the
    /// grid: the cheapest configuration whose l_error reaches `target.l_error`
    /// (`cspm bench --target`'s search, one run per job, each queued when the one
    /// before it finishes; at most 200 runs per point). Not with `search`, and
    /// not with `dx`, `cfl` or `h_ratio` in the grid. Read the answer at
    /// `GET /v1/sweeps/{id}/cheapest`.
    #[serde(default)]
    pub target: Option<Target>,
}

/// The built-in case names (the solver's `CASES`), or null.
fn case_schema() -> utoipa::openapi::schema::Object {
    use utoipa::openapi::schema::{ObjectBuilder, SchemaType, Type};
    let mut names: Vec<Option<&str>> = cspm_solver::scene::CASES.iter().map(|c| Some(*c)).collect();
    names.push(None);
    ObjectBuilder::new()
        .schema_type(SchemaType::from_iter([Type::String, Type::Null]))
        .enum_values(Some(names))
        .description(Some(format!(
            "Built-in case to start from: {}. Without it `scene` is the whole scene.",
            cspm_solver::scene::CASES.join(", ")
        )))
        .build()
}

/// What a grid key may be: a short key ([`cspm_solver::scene::SHORT_KEYS`]) or a
/// dotted path that starts at one of the scene's sections (`numerics.kinematics`,
/// `boundary.right.kind`). The server refuses any other with 422 naming it; a path
/// the pattern allows can still name no field of its section (422 too).
pub fn grid_key_pattern() -> String {
    let scene = cspm_solver::scene::Scene::default().to_value();
    let mut sections: Vec<&str> = scene
        .as_object()
        .map(|m| m.keys().map(String::as_str).collect())
        .unwrap_or_default();
    sections.sort_unstable();
    format!(
        "^({})$|^({})(\\.[A-Za-z0-9_]+)*$",
        cspm_solver::scene::SHORT_KEYS.join("|"),
        sections.join("|")
    )
}

/// An object of non-empty arrays (never null: an absent grid is one point), its keys
/// short keys or dotted scene paths ([`grid_key_pattern`]).
fn grid_schema() -> utoipa::openapi::schema::Object {
    use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, Type};
    ObjectBuilder::new()
        .schema_type(Type::Object)
        .property_names(Some(
            ObjectBuilder::new()
                .schema_type(Type::String)
                .pattern(Some(grid_key_pattern())),
        ))
        .additional_properties(Some(ArrayBuilder::new().min_items(Some(1))))
        .description(Some(
            "Scene keys (short names `dx`, `cfl`, `h_ratio`, `method`, or dotted paths \
             such as `numerics.kinematics`) to lists of values, each list non-empty; the \
             sweep is their Cartesian product, at most `limits.max_sweep_points` points.",
        ))
        .build()
}

/// `?format=` of the routes that serve JSON or CSV.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// JSON (the default).
    Json,
    /// CSV with a header row.
    Csv,
}

/// `?fields=` of `GET /v1/jobs/{id}`: how a report's snapshot fields are sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum FieldsForm {
    /// Every snapshot with its positions (the default).
    Full,
    /// Positions once, in the first snapshot that has them.
    Compact,
}

/// `GET /v1/sweeps/{id}/stability`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StabilityBody {
    /// The sweep.
    pub sweep_id: i64,
    /// The key the limits are of, as a dotted path (`numerics.cfl`).
    pub key: String,
    /// The sweep's search, if it has one.
    pub search: Option<Search>,
    /// One group per combination of the other params, in sweep order.
    pub groups: Vec<StabilityGroup>,
}

impl StabilityBody {
    /// The body for `map` of sweep `sweep_id`.
    pub fn new(sweep_id: i64, map: StabilityMap) -> Self {
        StabilityBody {
            sweep_id,
            key: map.key,
            search: map.search,
            groups: map.groups,
        }
    }
}

/// `GET /v1/sweeps/{id}/cheapest`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct CheapestBody {
    /// The sweep.
    pub sweep_id: i64,
    /// The sweep's target option.
    pub target: Target,
    /// One group per combination of the other params, in sweep order.
    pub groups: Vec<TargetGroup>,
}

impl CheapestBody {
    /// The body for `map` of sweep `sweep_id`.
    pub fn new(sweep_id: i64, map: TargetMap) -> Self {
        CheapestBody {
            sweep_id,
            target: map.target,
            groups: map.groups,
        }
    }
}

/// `GET /v1/sweeps`: a page of sweeps, newest first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepListBody {
    /// The sweeps of this page.
    pub sweeps: Vec<SweepSummary>,
    /// Page size asked for.
    pub limit: i64,
    /// Sweeps skipped.
    pub offset: i64,
}

/// `GET /v1/sweeps/{id}/results`: one row per job, in `ordinal` order (a plain
/// grid has one job per point; a search or target queues follow-ups).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ResultsBody {
    /// The sweep.
    pub sweep_id: i64,
    /// The rows.
    pub results: Vec<ResultRow>,
}

/// `GET /v1/sweeps/{id}/convergence`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ConvergenceBody {
    /// The sweep.
    pub sweep_id: i64,
    /// One group per combination of the non-dx params, in sweep order.
    pub convergence: Vec<ConvergenceGroup>,
    /// Space and time orders apart, when the sweep varies dx and cfl together and
    /// every other key is fixed (one set of points): the fit of the runs' signed
    /// shift as `A dx^p + B (cfl dx)^q`. Null otherwise; see `orders_by_group`.
    pub orders: Option<SpaceTimeGroup>,
    /// The same, one entry per combination of the keys other than dx and cfl
    /// whose points vary both (empty when none does).
    pub orders_by_group: Vec<SpaceTimeGroup>,
}

/// `POST /v1/sweeps/{id}/rerun` body.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RerunBody {
    /// Which finished jobs to queue again.
    #[schema(example = "diverged")]
    pub select: SelectName,
}

/// A rerun's selection: `all` (every finished job), `failed` or `diverged`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum SelectName {
    /// Every finished job (succeeded, diverged, failed, cancelled).
    All,
    /// Jobs that failed.
    Failed,
    /// Jobs that diverged.
    Diverged,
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
    /// Queued jobs cancelled at once (a cancelled rerun goes back to the status of
    /// the result it still shows): none of them will run.
    pub cancelled: usize,
    /// Running jobs asked to stop: each stops at its next heartbeat (then counted
    /// `cancelled`), or finishes with its result if it ends first.
    pub running: usize,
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
    /// Time steps to t_end, as planned (the report's `steps`).
    pub steps: i64,
    /// Time steps taken (the report's `steps_done`): fewer than `steps` when the
    /// run diverged.
    pub steps_done: i64,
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
            // Stored are the steps taken; the plan is the report's.
            steps: r
                .report
                .get("steps")
                .and_then(Value::as_i64)
                .unwrap_or(r.steps),
            steps_done: r.steps,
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
    pub attempts: Vec<AttemptRecord>,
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
            attempts: job.attempts,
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
