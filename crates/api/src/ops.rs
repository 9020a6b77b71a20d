//! Operations: `/healthz` (the database answers) and `/metrics` (Prometheus text).
//! `/openapi.json`, under the same `ops` tag, is served by `openapi.rs`, beside
//! the document it serves.

use axum::extract::State;
use axum::http::header;
use axum::response::IntoResponse;
use axum::Json;

use crate::error::ApiError;
use crate::model::{ErrorBody, HealthBody};
use crate::AppState;

/// Health: `ok` when the database answers a query.
#[utoipa::path(get, path = "/healthz", tag = "ops",
    responses(
        (status = 200, body = HealthBody),
        (status = 503, description = "The database does not answer", body = ErrorBody),
    ))]
pub async fn healthz(State(state): State<AppState>) -> Result<Json<HealthBody>, ApiError> {
    let queue_depth = state
        .queue
        .queue_depth()
        .await
        .map_err(ApiError::unavailable)?;
    Ok(Json(HealthBody {
        status: "ok".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        solver_version: cspm_solver::SOLVER_VERSION.into(),
        queue_depth,
    }))
}

/// Prometheus metrics: jobs by status, queue depth, job run time, HTTP requests.
#[utoipa::path(get, path = "/metrics", tag = "ops",
    responses((status = 200, description = "Prometheus text format 0.0.4", body = String,
        content_type = "text/plain")))]
pub async fn metrics(State(state): State<AppState>) -> Result<impl IntoResponse, ApiError> {
    let counts = state.queue.counts_by_status().await?;
    let depth = state.queue.queue_depth().await?;
    Ok((
        [(
            header::CONTENT_TYPE,
            "text/plain; version=0.0.4; charset=utf-8",
        )],
        state.metrics.render(&counts, depth),
    ))
}
