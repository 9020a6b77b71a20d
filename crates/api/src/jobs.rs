//! `GET /v1/jobs/{id}`: one job with its params, status, attempts, progress, current
//! result (with the solver's report) and result history.

use std::collections::HashMap;

use axum::extract::rejection::QueryRejection;
use axum::extract::{Query, State};
use axum::Json;
use serde_json::Value;

use crate::error::ApiError;
use crate::extract::Id;
use crate::model::{ErrorBody, FieldsForm, JobBody};
use crate::AppState;

/// One job: params, scene, status, attempts, progress, result and history. With
/// `?fields=compact` a report's snapshot fields name their particles' positions
/// once: a snapshot whose `x` (`y`, `z`) are the first snapshot's leaves them out
/// (and the report says `"fields_form": "compact"`); `p` and `p_exact` stay.
#[utoipa::path(get, path = "/v1/jobs/{id}", tag = "jobs",
    params(
        ("id" = i64, Path, description = "Job id"),
        ("fields" = Option<FieldsForm>, Query, description = "`full` (default: every \
            snapshot with its positions, as `cspm run --fields` prints them) or `compact` \
            (positions once, in the first snapshot that has them)"),
    ),
    responses(
        (status = 200, body = JobBody),
        (status = 400, description = "The id is not an integer", body = ErrorBody),
        (status = 404, description = "No such job", body = ErrorBody),
        (status = 422, description = "Unknown fields form", body = ErrorBody),
    ))]
pub async fn job_detail(
    State(state): State<AppState>,
    Id(id): Id,
    query: Result<Query<HashMap<String, String>>, QueryRejection>,
) -> Result<Json<JobBody>, ApiError> {
    let Query(query) = query.map_err(|e| ApiError::bad_request("query", e.body_text()))?;
    let compact = match query.get("fields").map(String::as_str) {
        None | Some("full") => false,
        Some("compact") => true,
        Some(other) => {
            return Err(ApiError::invalid(
                "fields",
                format!("must be `full` or `compact`, got `{other}`"),
            ))
        }
    };
    let job = state
        .queue
        .job(id)
        .await?
        .ok_or_else(|| ApiError::not_found("job", id))?;
    let history = state.queue.result_history(id).await?;
    let mut body = JobBody::new(job, history);
    if compact {
        if let Some(report) = body.result.as_mut().and_then(|r| r.report.as_mut()) {
            compact_fields(report);
        }
    }
    Ok(Json(body))
}

/// Leaves out of each snapshot the positions (`x`, `y`, `z`) that are the first
/// positioned snapshot's, marking the report `"fields_form": "compact"` when it did.
pub fn compact_fields(report: &mut Value) {
    let Some(snapshots) = report.get_mut("snapshots").and_then(Value::as_array_mut) else {
        return;
    };
    let Some(first) = snapshots.iter().position(|s| s.get("x").is_some()) else {
        return;
    };
    let axes = ["x", "y", "z"];
    let reference: Vec<Option<Value>> = axes
        .iter()
        .map(|a| snapshots[first].get(*a).cloned())
        .collect();
    let mut dropped = false;
    for snapshot in snapshots.iter_mut().skip(first + 1) {
        let same = axes
            .iter()
            .zip(&reference)
            .all(|(a, r)| snapshot.get(*a) == r.as_ref());
        if same && snapshot.get("x").is_some() {
            if let Some(map) = snapshot.as_object_mut() {
                for a in axes {
                    map.remove(a);
                }
                dropped = true;
            }
        }
    }
    if dropped {
        report["fields_form"] = Value::from("compact");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn compact_fields_name_fixed_positions_once() {
        let mut report = json!({"snapshots": [
            {"t": 0.0, "l_error": 0.1},
            {"t": 0.1, "x": [0.0, 1.0], "y": [2.0, 2.0], "p": [1.0, 2.0]},
            {"t": 0.2, "x": [0.0, 1.0], "y": [2.0, 2.0], "p": [3.0, 4.0], "p_exact": [3.0, 4.5]},
            {"t": 0.3, "x": [0.5, 1.0], "y": [2.0, 2.0], "p": [5.0, 6.0]},
        ]});
        compact_fields(&mut report);
        let s = &report["snapshots"];
        assert_eq!(report["fields_form"], "compact");
        assert_eq!(s[1]["x"], json!([0.0, 1.0]));
        assert!(s[2].get("x").is_none() && s[2].get("y").is_none());
        assert_eq!(s[2]["p_exact"], json!([3.0, 4.5]));
        // Particles that moved keep their own positions.
        assert_eq!(s[3]["x"], json!([0.5, 1.0]));
        // Nothing to leave out: the report is as it was.
        let mut one = json!({"snapshots": [{"t": 0.1, "x": [0.0], "p": [1.0]}]});
        let before = one.clone();
        compact_fields(&mut one);
        assert_eq!(one, before);
    }
}
