//! `/v1/sweeps...`: submit, list, status, results, convergence, rerun, cancel.
//!
//! A submitted body is validated at the edge into a `NewSweep`
//! ([`plan_sweep`]): parsed as a `SweepSpec`, expanded into validated points under
//! the configured limits and sweep size, each with its identity hash. Nothing
//! invalid reaches the queue. The study glue (planning, convergence, stability)
//! lives in `cspm-study`, which `cspm sweep run` uses too.

use std::collections::HashMap;

use axum::extract::rejection::QueryRejection;
use axum::extract::{Query, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use cspm_queue::{Select, SweepCreated, SweepStatus};
use cspm_study::{cheapest_of, convergence_of, orders_of, plan_sweep, stability_of};
use serde_json::Value;

use crate::error::ApiError;
use crate::extract::{Id, JsonBody};
use crate::model::{
    CancelResponse, CheapestBody, ConvergenceBody, ErrorBody, Format, RerunBody, RerunResponse,
    ResultsBody, StabilityBody, SweepBody, SweepListBody,
};
use crate::AppState;

/// Default page size of `GET /v1/sweeps`.
pub const DEFAULT_PAGE: i64 = 50;
/// Largest page size of `GET /v1/sweeps`.
pub const MAX_PAGE: i64 = 1000;

/// Submit a sweep.
///
/// The body is validated at once: every point of the grid is resolved into a scene
/// and checked against the limits; an error names the field (`grid.dx[2]`). Points
/// already computed (same scene, same solver version) reuse their result.
#[utoipa::path(post, path = "/v1/sweeps", tag = "sweeps",
    request_body(content = SweepBody, content_type = "application/json"),
    responses(
        (status = 201, description = "Created; `Location` names the sweep", body = SweepCreated),
        (status = 400, description = "Not JSON (NaN and Infinity included)", body = ErrorBody),
        (status = 401, description = "A token is configured and the request lacks \
            `Authorization: Bearer TOKEN`", body = ErrorBody),
        (status = 413, description = "Body over the limit", body = ErrorBody),
        (status = 415, description = "Not `application/json`", body = ErrorBody),
        (status = 422, description = "A field is invalid, or a point is over a limit \
            (particles, steps, snapshots, field values, sweep points); `field` names it",
            body = ErrorBody),
        (status = 429, description = "Too many requests in flight", body = ErrorBody),
        (status = 503, description = "The database cannot take writes now (read-only, \
            full, busy)", body = ErrorBody),
    ),
    security((), ("bearer" = [])))]
pub async fn submit_sweep(
    State(state): State<AppState>,
    JsonBody(body): JsonBody,
) -> Result<Response, ApiError> {
    let config = std::sync::Arc::clone(&state.config);
    // Expanding a large grid resolves and hashes every point: off the async threads.
    let sweep = tokio::task::spawn_blocking(move || {
        plan_sweep(body, &config.limits, config.max_sweep_points)
    })
    .await
    .map_err(ApiError::internal)??;
    let created = state.queue.create_sweep(sweep).await?;
    let location = format!("/v1/sweeps/{}", created.id);
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        Json(created),
    )
        .into_response())
}

/// List sweeps, newest first.
#[utoipa::path(get, path = "/v1/sweeps", tag = "sweeps",
    params(
        ("limit" = Option<i64>, Query, minimum = 1, maximum = 1000,
            description = "Page size, 1..1000 (default 50)"),
        ("offset" = Option<i64>, Query, minimum = 0,
            description = "Sweeps to skip (default 0)"),
    ),
    responses(
        (status = 200, body = SweepListBody),
        (status = 400, description = "A parameter is not an integer", body = ErrorBody),
        (status = 422, description = "A parameter is out of range", body = ErrorBody),
    ))]
pub async fn list_sweeps(
    State(state): State<AppState>,
    query: Result<Query<HashMap<String, String>>, QueryRejection>,
) -> Result<Json<SweepListBody>, ApiError> {
    let Query(query) = query.map_err(|e| ApiError::bad_request("query", e.body_text()))?;
    let limit = int_param(&query, "limit", DEFAULT_PAGE, 1, MAX_PAGE)?;
    let offset = int_param(&query, "offset", 0, 0, i64::MAX)?;
    let sweeps = state.queue.list_sweeps(limit, offset).await?;
    Ok(Json(SweepListBody {
        sweeps,
        limit,
        offset,
    }))
}

fn int_param(
    query: &HashMap<String, String>,
    name: &str,
    default: i64,
    min: i64,
    max: i64,
) -> Result<i64, ApiError> {
    let Some(raw) = query.get(name) else {
        return Ok(default);
    };
    let v: i64 = raw
        .parse()
        .map_err(|_| ApiError::bad_request(name, format!("must be an integer, got `{raw}`")))?;
    if v < min || v > max {
        let range = if max == i64::MAX {
            format!("at least {min}")
        } else {
            format!("between {min} and {max}")
        };
        return Err(ApiError::invalid(name, format!("must be {range}, got {v}")));
    }
    Ok(v)
}

/// A sweep's status: counts per job status and progress.
#[utoipa::path(get, path = "/v1/sweeps/{id}", tag = "sweeps",
    params(("id" = i64, Path, description = "Sweep id")),
    responses(
        (status = 200, body = SweepStatus),
        (status = 400, description = "The id is not an integer", body = ErrorBody),
        (status = 404, description = "No such sweep", body = ErrorBody),
    ))]
pub async fn sweep_status(
    State(state): State<AppState>,
    Id(id): Id,
) -> Result<Json<SweepStatus>, ApiError> {
    let status = state
        .queue
        .sweep(id)
        .await?
        .ok_or_else(|| ApiError::not_found("sweep", id))?;
    Ok(Json(status))
}

/// A sweep's results: one row per job (a plain grid: one per point; a search or
/// target adds its follow-up jobs' rows), in `ordinal` order, as JSON or
/// (`?format=csv`) CSV with a header row.
#[utoipa::path(get, path = "/v1/sweeps/{id}/results", tag = "sweeps",
    params(
        ("id" = i64, Path, description = "Sweep id"),
        ("format" = Option<Format>, Query, description = "`json` (default) or `csv`"),
    ),
    responses(
        (status = 200, description = "Rows as JSON, or with `?format=csv` as CSV: \
            `job_id,ordinal,<grid keys>,status,l_error,m_error,wall_s,steps,particles,dx_run,cfl_run,attempt,reused,reused_from,shift,reason,steps_done`",
            content((ResultsBody = "application/json"), (String = "text/csv"))),
        (status = 400, description = "The id is not an integer", body = ErrorBody),
        (status = 404, description = "No such sweep", body = ErrorBody),
        (status = 422, description = "Unknown format", body = ErrorBody),
    ))]
pub async fn sweep_results(
    State(state): State<AppState>,
    Id(id): Id,
    query: Result<Query<HashMap<String, String>>, QueryRejection>,
) -> Result<Response, ApiError> {
    let csv = wants_csv(query)?;
    let rows = state.queue.results(id).await?;
    if csv {
        return Ok((
            [(header::CONTENT_TYPE, "text/csv; charset=utf-8")],
            crate::csv::results_csv(&rows),
        )
            .into_response());
    }
    Ok(Json(ResultsBody {
        sweep_id: id,
        results: rows,
    })
    .into_response())
}

/// The query of a route that takes the parameters `known` only: a 422 naming any
/// other.
fn only_params(
    query: Result<Query<HashMap<String, String>>, QueryRejection>,
    known: &[&str],
) -> Result<HashMap<String, String>, ApiError> {
    let Query(query) = query.map_err(|e| ApiError::bad_request("query", e.body_text()))?;
    match query.keys().find(|k| !known.contains(&k.as_str())) {
        Some(unknown) => Err(ApiError::invalid(
            unknown.clone(),
            "unknown query parameter",
        )),
        None => Ok(query),
    }
}

/// `?format=` of a route that serves JSON or CSV: whether CSV was asked for.
fn wants_csv(
    query: Result<Query<HashMap<String, String>>, QueryRejection>,
) -> Result<bool, ApiError> {
    let Query(query) = query.map_err(|e| ApiError::bad_request("query", e.body_text()))?;
    match query.get("format").map(String::as_str) {
        None | Some("json") => Ok(false),
        Some("csv") => Ok(true),
        Some(other) => Err(ApiError::invalid(
            "format",
            format!("must be `json` or `csv`, got `{other}`"),
        )),
    }
}

/// Convergence per group of points that differ only in dx: the observed orders of
/// l_error and m_error against the spacing run with their 95 % intervals, whether
/// the finest points are in the asymptotic range, and eq. 42's rates against
/// particle count; as JSON or (`?format=csv`) one CSV row per group.
#[utoipa::path(get, path = "/v1/sweeps/{id}/convergence", tag = "sweeps",
    params(
        ("id" = i64, Path, description = "Sweep id"),
        ("format" = Option<Format>, Query, description = "`json` (default) or `csv`"),
    ),
    responses(
        (status = 200, description = "Groups as JSON, or with `?format=csv` as CSV: \
            a header row, then one row per group (its keys, points, excluded, the orders \
            with ci95 ends, the rates, asymptotic and its reason, the excluded points' \
            reasons, self-convergence, the probes' GCI, the space and time orders)",
            content((ConvergenceBody = "application/json"), (String = "text/csv"))),
        (status = 400, description = "The id is not an integer", body = ErrorBody),
        (status = 404, description = "No such sweep", body = ErrorBody),
        (status = 422, description = "Unknown format", body = ErrorBody),
    ))]
pub async fn sweep_convergence(
    State(state): State<AppState>,
    Id(id): Id,
    query: Result<Query<HashMap<String, String>>, QueryRejection>,
) -> Result<Response, ApiError> {
    let csv = wants_csv(query)?;
    let rows = state.queue.results(id).await?;
    let convergence = convergence_of(&rows);
    let orders_by_group = orders_of(&rows);
    if csv {
        return Ok((
            [(header::CONTENT_TYPE, "text/csv; charset=utf-8")],
            crate::csv::convergence_csv(&convergence, &orders_by_group),
        )
            .into_response());
    }
    Ok(Json(ConvergenceBody {
        sweep_id: id,
        convergence,
        orders: only(&orders_by_group),
        orders_by_group,
    })
    .into_response())
}

/// Stability limits per group of runs that differ only in the searched key (the
/// sweep's `search.key`, else `?key=`, default `cfl`): the largest value at which a
/// run was stable and the smallest above it at which one diverged. For a search
/// sweep these bracket the limit to within `search.tol` once `resolved`; for a plain
/// grid they are what the listed values show.
#[utoipa::path(get, path = "/v1/sweeps/{id}/stability", tag = "sweeps",
    params(
        ("id" = i64, Path, description = "Sweep id"),
        ("key" = Option<String>, Query, description = "Key of a plain grid to read limits of (default `cfl`; a search sweep uses its own)"),
    ),
    responses(
        (status = 200, body = StabilityBody),
        (status = 400, description = "The id is not an integer", body = ErrorBody),
        (status = 404, description = "No such sweep", body = ErrorBody),
        (status = 422, description = "An unknown query parameter", body = ErrorBody),
    ))]
pub async fn sweep_stability(
    State(state): State<AppState>,
    Id(id): Id,
    query: Result<Query<HashMap<String, String>>, QueryRejection>,
) -> Result<Json<StabilityBody>, ApiError> {
    let query = only_params(query, &["key"])?;
    let Some((spec, plan)) = state.queue.sweep_plan(id).await? else {
        return Err(ApiError::not_found("sweep", id));
    };
    let rows = state.queue.results(id).await?;
    let key = query.get("key").cloned();
    let map = tokio::task::spawn_blocking(move || stability_of(spec, plan, key.as_deref(), &rows))
        .await
        .map_err(ApiError::internal)??;
    Ok(Json(StabilityBody::new(id, map)))
}

/// The cheapest configuration per group of a sweep with `target`: the pick (the
/// run of least work whose l_error reached the target, with its wall time), its
/// stability margin, the limits per h/dx and every run of the search with the
/// Pareto front of work against l_error marked. The answer is the search replayed
/// over the runs each chain stored; while a chain runs its group is not
/// `resolved` and has no pick.
#[utoipa::path(get, path = "/v1/sweeps/{id}/cheapest", tag = "sweeps",
    params(("id" = i64, Path, description = "Sweep id")),
    responses(
        (status = 200, body = CheapestBody),
        (status = 400, description = "The id is not an integer", body = ErrorBody),
        (status = 404, description = "No such sweep", body = ErrorBody),
        (status = 409, description = "The sweep has no `target` option", body = ErrorBody),
        (status = 422, description = "A query parameter (this route takes none)", body = ErrorBody),
    ))]
pub async fn sweep_cheapest(
    State(state): State<AppState>,
    Id(id): Id,
    query: Result<Query<HashMap<String, String>>, QueryRejection>,
) -> Result<Json<CheapestBody>, ApiError> {
    only_params(query, &[])?;
    let Some((spec, plan)) = state.queue.sweep_plan(id).await? else {
        return Err(ApiError::not_found("sweep", id));
    };
    let rows = state.queue.results(id).await?;
    let map = tokio::task::spawn_blocking(move || cheapest_of(spec, plan, &rows))
        .await
        .map_err(ApiError::internal)??;
    match map {
        Some(map) => Ok(Json(CheapestBody::new(id, map))),
        None => Err(ApiError::conflict(
            "target",
            format!(
                "sweep {id} has no `target` option: submit one with \
                 \"target\": {{\"l_error\": ...}} to search the cheapest configuration"
            ),
        )),
    }
}

/// The selection of a rerun body.
fn parse_select(body: &Value) -> Result<(Select, String), ApiError> {
    let Some(object) = body.as_object() else {
        return Err(ApiError::invalid(
            "body",
            "must be an object like {\"select\": \"failed\"}",
        ));
    };
    if let Some(unknown) = object.keys().find(|k| *k != "select") {
        return Err(ApiError::invalid(unknown.clone(), "unknown field"));
    }
    let one_of = "must be one of `all`, `failed`, `diverged`";
    let name = match object.get("select") {
        None => return Err(ApiError::invalid("select", format!("missing: {one_of}"))),
        Some(Value::String(s)) => s.clone(),
        Some(other) => {
            return Err(ApiError::invalid(
                "select",
                format!("{one_of}, got {other}"),
            ))
        }
    };
    let select = match name.as_str() {
        "all" => Select::All,
        "failed" => Select::Failed,
        "diverged" => Select::Diverged,
        _ => {
            return Err(ApiError::invalid(
                "select",
                format!("{one_of}, got `{name}`"),
            ))
        }
    };
    Ok((select, name))
}

/// Queue the selected finished jobs again: each gets a new attempt, and earlier
/// attempts and results stay as history.
#[utoipa::path(post, path = "/v1/sweeps/{id}/rerun", tag = "sweeps",
    params(("id" = i64, Path, description = "Sweep id")),
    request_body(content = RerunBody, content_type = "application/json"),
    responses(
        (status = 200, body = RerunResponse),
        (status = 400, description = "The id is not an integer, or the body is not JSON",
            body = ErrorBody),
        (status = 401, description = "Missing or wrong bearer token", body = ErrorBody),
        (status = 404, description = "No such sweep", body = ErrorBody),
        (status = 413, description = "Body over the limit", body = ErrorBody),
        (status = 415, description = "Not `application/json`", body = ErrorBody),
        (status = 422, description = "Bad `select`", body = ErrorBody),
        (status = 503, description = "The database cannot take writes now", body = ErrorBody),
    ),
    security((), ("bearer" = [])))]
pub async fn rerun_sweep(
    State(state): State<AppState>,
    Id(id): Id,
    JsonBody(body): JsonBody,
) -> Result<Json<RerunResponse>, ApiError> {
    let (select, name) = parse_select(&body)?;
    let queued = state.queue.rerun(id, select).await?;
    Ok(Json(RerunResponse {
        sweep_id: id,
        select: name,
        queued,
    }))
}

/// Cancel what has not finished: queued jobs at once, running ones at their next
/// heartbeat (the solver stops within 256 steps of seeing it). A job that still
/// shows a result (a rerun not yet finished) goes back to that result's status;
/// the others become `cancelled`, which `progress` counts as not done.
#[utoipa::path(post, path = "/v1/sweeps/{id}/cancel", tag = "sweeps",
    params(("id" = i64, Path, description = "Sweep id")),
    responses(
        (status = 200, body = CancelResponse),
        (status = 400, description = "The id is not an integer", body = ErrorBody),
        (status = 401, description = "Missing or wrong bearer token", body = ErrorBody),
        (status = 404, description = "No such sweep", body = ErrorBody),
        (status = 503, description = "The database cannot take writes now", body = ErrorBody),
    ),
    security((), ("bearer" = [])))]
pub async fn cancel_sweep(
    State(state): State<AppState>,
    Id(id): Id,
) -> Result<Json<CancelResponse>, ApiError> {
    let c = state.queue.cancel_sweep_counts(id).await?;
    Ok(Json(CancelResponse {
        sweep_id: id,
        cancelled: c.queued,
        running: c.running,
    }))
}

/// The one entry of a list that has exactly one (the sweep-wide `orders`).
fn only<T: Clone>(items: &[T]) -> Option<T> {
    match items {
        [one] => Some(one.clone()),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn select_names_its_field() {
        assert_eq!(
            parse_select(&json!({"select": "diverged"})).unwrap().0,
            Select::Diverged
        );
        for (body, field) in [
            (json!({"select": "some"}), "select"),
            (json!({"select": 1}), "select"),
            (json!({}), "select"),
            (json!({"select": "all", "also": 1}), "also"),
            (json!(["all"]), "body"),
        ] {
            let e = parse_select(&body).unwrap_err();
            assert_eq!(e.status, StatusCode::UNPROCESSABLE_ENTITY);
            assert_eq!(e.field.as_deref(), Some(field), "{body}");
        }
    }
}
