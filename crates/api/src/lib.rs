//! cspm-api: the HTTP API of cspm-sweep, an axum [`Router`] over the job queue.
//!
//! [`app`] builds the whole service (routes, request tracing, body limit, timeout,
//! metrics, JSON errors) from an [`AppState`], so tests call it without a socket and
//! `cspm serve` puts it on a listener. Handlers convert a request into domain types
//! (a sweep body into validated, expanded points), call one queue function and map
//! its error into an [`ApiError`].
//!
//! Modules:
//! - [`sweeps`] — `/v1/sweeps...`: submit (validation at the edge), list, status,
//!   results (JSON and CSV), convergence, rerun, cancel.
//! - [`jobs`] — `/v1/jobs/{id}`.
//! - [`ops`] — `/healthz`, `/metrics`.
//! - [`model`] — the HTTP bodies (the contract of DESIGN.md), with OpenAPI schemas.
//! - [`extract`] — the JSON body and id extractors, which reject with [`ApiError`].
//! - [`error`] — [`ApiError`], the one error response.
//! - [`auth`] — the bearer token mutating requests must carry when one is set.
//! - [`inflight`] — the cap on requests in flight (429 past it).
//! - [`metrics`] — Prometheus counters, the job run-time histogram and
//!   [`MeteredExecutor`].
//! - [`csv`] — results as CSV.
//! - [`dashboard`] — `/` and `/assets/...`: the convergence dashboard, embedded.
//! - [`openapi`] — the OpenAPI document generated from the handlers, and
//!   `/openapi.json`, which serves it.

pub mod auth;
pub mod csv;
pub mod dashboard;
pub mod error;
pub mod extract;
pub mod inflight;
pub mod jobs;
pub mod metrics;
pub mod model;
pub mod openapi;
pub mod ops;
pub mod sweeps;

use std::sync::Arc;
use std::time::Duration;

use axum::extract::DefaultBodyLimit;
use axum::http::StatusCode;
use axum::routing::{get, post};
use axum::Router;
use cspm_queue::Queue;
use cspm_solver::scene::Limits;
use tokio::sync::Semaphore;
use tower_http::limit::RequestBodyLimitLayer;
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::{DefaultMakeSpan, DefaultOnResponse, TraceLayer};
use tracing::Level;

pub use auth::Token;
pub use error::ApiError;
pub use metrics::{MeteredExecutor, Metrics};

/// What the API enforces on requests.
#[derive(Debug, Clone, PartialEq)]
pub struct ApiConfig {
    /// Bounds every scene of a submitted sweep is validated against (particles,
    /// steps, snapshots). Default: [`Limits::default`].
    pub limits: Limits,
    /// Most points (jobs) one sweep may expand into, so one request cannot flood the
    /// queue. Default 2000.
    pub max_sweep_points: usize,
    /// Largest request body, bytes; larger ones get 413. Default 1 MiB.
    pub body_limit: usize,
    /// Longest a request may take before it is answered with 408. Default 30 s.
    pub request_timeout: Duration,
    /// Most requests answered at once; one more is refused with 429. Default 512.
    pub max_in_flight: usize,
    /// When set, every mutating request (any method but GET, HEAD, OPTIONS) must
    /// carry `Authorization: Bearer TOKEN` (401 otherwise). Default `None`: open.
    pub token: Option<Token>,
}

impl Default for ApiConfig {
    fn default() -> Self {
        ApiConfig {
            limits: Limits::default(),
            max_sweep_points: 2000,
            body_limit: 1 << 20,
            request_timeout: Duration::from_secs(30),
            max_in_flight: 512,
            token: None,
        }
    }
}

/// What every handler shares: the queue, the request limits and the metrics.
/// Cheap to clone.
#[derive(Debug, Clone)]
pub struct AppState {
    /// The job queue the API reads and writes.
    pub queue: Queue,
    /// Request limits.
    pub config: Arc<ApiConfig>,
    /// Counters served at `/metrics`; share them with the workers through
    /// [`MeteredExecutor`] to record job run times.
    pub metrics: Arc<Metrics>,
}

impl AppState {
    /// State over `queue` with fresh metrics.
    pub fn new(queue: Queue, config: ApiConfig) -> Self {
        AppState {
            queue,
            config: Arc::new(config),
            metrics: Arc::new(Metrics::default()),
        }
    }
}

/// The whole HTTP service: every route of DESIGN.md plus request tracing, the token
/// check, the in-flight cap, the body limit, the timeout, request metrics, and JSON
/// error bodies for whatever a layer rejects (413, 408, 405, 429, unknown routes).
pub fn app(state: AppState) -> Router {
    Router::new()
        .route(
            "/v1/sweeps",
            post(sweeps::submit_sweep).get(sweeps::list_sweeps),
        )
        .route("/v1/sweeps/{id}", get(sweeps::sweep_status))
        .route("/v1/sweeps/{id}/results", get(sweeps::sweep_results))
        .route(
            "/v1/sweeps/{id}/convergence",
            get(sweeps::sweep_convergence),
        )
        .route("/v1/sweeps/{id}/stability", get(sweeps::sweep_stability))
        .route("/v1/sweeps/{id}/cheapest", get(sweeps::sweep_cheapest))
        .route("/v1/sweeps/{id}/rerun", post(sweeps::rerun_sweep))
        .route("/v1/sweeps/{id}/cancel", post(sweeps::cancel_sweep))
        .route("/v1/jobs/{id}", get(jobs::job_detail))
        .route("/healthz", get(ops::healthz))
        .route("/metrics", get(ops::metrics))
        .route("/openapi.json", get(openapi::openapi_json))
        .merge(dashboard::routes())
        .fallback(error::unknown_route)
        // Each `layer` wraps the ones before it (the last is outermost) and turns its
        // response back into an axum response, so the layers compose whatever body
        // types they use.
        //
        // tower-http enforces the body limit (Content-Length up front, streamed bodies
        // as they arrive); axum's own default limit is lifted so there is only one.
        .layer(DefaultBodyLimit::disable())
        .layer(RequestBodyLimitLayer::new(state.config.body_limit))
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            state.config.request_timeout,
        ))
        // Both refuse before the body is read. The in-flight cap is outside the
        // token check: every request counts, a refused one for as long as its
        // refusal takes.
        .layer(axum::middleware::from_fn_with_state(
            state.config.token.clone().map(Arc::new),
            auth::require_token,
        ))
        .layer(axum::middleware::from_fn_with_state(
            Arc::new(Semaphore::new(state.config.max_in_flight)),
            inflight::shed_load,
        ))
        .layer(axum::middleware::map_response(error::json_error_bodies))
        .layer(axum::middleware::from_fn_with_state(
            Arc::clone(&state.metrics),
            metrics::track_requests,
        ))
        .layer(
            TraceLayer::new_for_http()
                .make_span_with(DefaultMakeSpan::new().level(Level::INFO))
                .on_response(DefaultOnResponse::new().level(Level::INFO)),
        )
        .with_state(state)
}
