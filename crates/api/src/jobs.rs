//! `GET /v1/jobs/{id}`: one job with its params, status, attempts, progress, current
//! result (with the solver's report) and result history.

use axum::extract::State;
use axum::Json;

use crate::error::ApiError;
use crate::extract::Id;
use crate::model::{ErrorBody, JobBody};
use crate::AppState;

/// One job: params, scene, status, attempts, progress, result and history.
#[utoipa::path(get, path = "/v1/jobs/{id}", tag = "jobs",
    params(("id" = i64, Path, description = "Job id")),
    responses(
        (status = 200, body = JobBody),
        (status = 400, description = "The id is not an integer", body = ErrorBody),
        (status = 404, description = "No such job", body = ErrorBody),
    ))]
pub async fn job_detail(
    State(state): State<AppState>,
    Id(id): Id,
) -> Result<Json<JobBody>, ApiError> {
    let job = state
        .queue
        .job(id)
        .await?
        .ok_or_else(|| ApiError::not_found("job", id))?;
    let history = state.queue.result_history(id).await?;
    Ok(Json(JobBody::new(job, history)))
}
