//! [`ApiError`]: the one error response of the API,
//! `{"error": {"code", "field", "message"}}` with the right status. It tells the
//! client what it did wrong and never leaks internals: a 500 says only
//! "internal error", and the detail goes to the log.

use std::fmt;

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use cspm_queue::QueueError;
use cspm_solver::scene::{ErrorKind, Limit, SceneError};

use crate::model::{ErrorBody, ErrorDetail};

/// An error answered to the client.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ApiError {
    /// The HTTP status (4xx for the client's mistakes, 5xx for ours).
    pub status: StatusCode,
    /// A stable machine-readable name: `invalid`, `malformed_json`,
    /// `unsupported_media_type`, `not_found`, `payload_too_large`, `bad_request`,
    /// `method_not_allowed`, `timeout`, `unauthorized`, `too_many_requests`,
    /// `unavailable`, `internal`.
    pub code: &'static str,
    /// The offending field as a dotted path (`grid.dx[2]`, `scene.numerics.dx`,
    /// `body`, `select`), when there is one.
    pub field: Option<String>,
    /// What is wrong, for a person.
    pub message: String,
    /// The limit or guard that refused the request: the `reason` label of
    /// `cspm_rejected_requests_total`. `None` for other errors.
    pub reason: Option<Reason>,
}

/// What refused a request: a limit or guard of the server, or a scene or sweep
/// limit of the solver. [`Reason::as_str`] is the `reason` label of
/// `cspm_rejected_requests_total`: the config key of the limit
/// (`server.body_limit_bytes`, `server.request_timeout_s`, `server.max_in_flight`,
/// `limits.*`), or `unauthorized` (401) and `unavailable` (503: the database could
/// not take it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Reason {
    /// 413: the body is over `body_limit_bytes`.
    BodyLimitBytes,
    /// 408: the request took longer than `request_timeout_s`.
    RequestTimeoutS,
    /// 429: `max_in_flight` requests were being answered.
    MaxInFlight,
    /// 422: a scene or sweep is over a configured limit.
    Limit(Limit),
    /// 401: a mutating request without the right token.
    Unauthorized,
    /// 503: the database cannot take the request now.
    Unavailable,
}

impl Reason {
    /// Every reason, in the order the metrics list them: the server's limits, the
    /// solver's ([`Limit::ALL`]), then `unauthorized` and `unavailable`.
    pub fn all() -> impl Iterator<Item = Reason> {
        [
            Reason::BodyLimitBytes,
            Reason::RequestTimeoutS,
            Reason::MaxInFlight,
        ]
        .into_iter()
        .chain(Limit::ALL.map(Reason::Limit))
        .chain([Reason::Unauthorized, Reason::Unavailable])
    }

    /// The metrics label.
    pub const fn as_str(self) -> &'static str {
        match self {
            Reason::BodyLimitBytes => "body_limit_bytes",
            Reason::RequestTimeoutS => "request_timeout_s",
            Reason::MaxInFlight => "max_in_flight",
            Reason::Limit(limit) => limit.as_str(),
            Reason::Unauthorized => "unauthorized",
            Reason::Unavailable => "unavailable",
        }
    }
}

/// Put on a response's extensions by [`ApiError`]: what refused the request, for
/// the request metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rejected(pub Reason);

impl ApiError {
    fn new(
        status: StatusCode,
        code: &'static str,
        field: Option<String>,
        message: impl Into<String>,
    ) -> Self {
        let reason = match status {
            StatusCode::UNAUTHORIZED => Some(Reason::Unauthorized),
            StatusCode::PAYLOAD_TOO_LARGE => Some(Reason::BodyLimitBytes),
            StatusCode::TOO_MANY_REQUESTS => Some(Reason::MaxInFlight),
            StatusCode::REQUEST_TIMEOUT => Some(Reason::RequestTimeoutS),
            StatusCode::SERVICE_UNAVAILABLE => Some(Reason::Unavailable),
            _ => None,
        };
        ApiError {
            status,
            code,
            field,
            message: message.into(),
            reason,
        }
    }

    /// The same error, counted under the limit `reason` in the metrics.
    pub fn with_reason(mut self, reason: Reason) -> Self {
        self.reason = Some(reason);
        self
    }

    /// 401: a mutating request without the right bearer token. The message says
    /// what was wrong, never what was sent.
    pub fn unauthorized(message: impl Into<String>) -> Self {
        Self::new(
            StatusCode::UNAUTHORIZED,
            "unauthorized",
            Some("authorization".into()),
            message,
        )
    }

    /// 429: too many requests are being answered at once.
    pub fn too_many_requests() -> Self {
        Self::new(
            StatusCode::TOO_MANY_REQUESTS,
            "too_many_requests",
            None,
            "too many requests in flight; try again shortly",
        )
    }

    /// 422: the request is well-formed but `field` has an unacceptable value.
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid",
            Some(field.into()),
            message,
        )
    }

    /// 409: the request does not fit the resource as it is (a read a sweep
    /// without the option it needs cannot answer).
    pub fn conflict(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::new(
            StatusCode::CONFLICT,
            "conflict",
            Some(field.into()),
            message,
        )
    }

    /// 400: the body is not JSON (NaN and Infinity included: JSON has no such numbers).
    pub fn malformed_json(message: impl Into<String>) -> Self {
        Self::new(
            StatusCode::BAD_REQUEST,
            "malformed_json",
            Some("body".into()),
            message,
        )
    }

    /// 400: a path or query parameter cannot be parsed.
    pub fn bad_request(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::new(
            StatusCode::BAD_REQUEST,
            "bad_request",
            Some(field.into()),
            message,
        )
    }

    /// 415: the body is not declared as JSON.
    pub fn unsupported_media_type(message: impl Into<String>) -> Self {
        Self::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
            Some("content-type".into()),
            message,
        )
    }

    /// 413: the body is over the limit.
    pub fn payload_too_large(message: impl Into<String>) -> Self {
        Self::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "payload_too_large",
            Some("body".into()),
            message,
        )
    }

    /// 404: no `kind` (sweep, job) has this id.
    pub fn not_found(kind: &str, id: i64) -> Self {
        Self::new(
            StatusCode::NOT_FOUND,
            "not_found",
            Some("id".into()),
            format!("no {kind} with id {id}"),
        )
    }

    /// 503: the service cannot answer now (the database does not answer, is
    /// read-only, full or locked). The detail is logged, not sent; trying again
    /// later may work (`Retry-After`).
    pub fn unavailable(detail: impl fmt::Display) -> Self {
        tracing::error!(error = %detail, "service unavailable");
        Self::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "unavailable",
            None,
            "the database cannot take this request now (it may be read-only, full or busy); \
             try again later",
        )
    }

    /// 500: something went wrong on our side. The detail is logged, not sent.
    pub fn internal(detail: impl fmt::Display) -> Self {
        tracing::error!(error = %detail, "internal error");
        Self::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            None,
            "internal error",
        )
    }

    /// The response body.
    pub fn body(&self) -> ErrorBody {
        ErrorBody {
            error: ErrorDetail {
                code: self.code.to_string(),
                field: self.field.clone(),
                message: self.message.clone(),
            },
        }
    }
}

impl fmt::Display for ApiError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.field {
            Some(field) => write!(f, "{} {field}: {}", self.status, self.message),
            None => write!(f, "{} {}", self.status, self.message),
        }
    }
}

impl std::error::Error for ApiError {}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut response = (self.status, Json(self.body())).into_response();
        let headers = response.headers_mut();
        match self.status {
            StatusCode::UNAUTHORIZED => {
                headers.insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
            }
            StatusCode::TOO_MANY_REQUESTS => {
                headers.insert(header::RETRY_AFTER, HeaderValue::from_static("1"));
            }
            StatusCode::SERVICE_UNAVAILABLE => {
                headers.insert(header::RETRY_AFTER, HeaderValue::from_static("5"));
            }
            _ => {}
        }
        if let Some(reason) = self.reason {
            response.extensions_mut().insert(Rejected(reason));
        }
        response
    }
}

/// By kind: an invalid value is a 422 naming the field; one over a limit is the
/// same 422, counted under that limit; stored state that does not decode is ours,
/// a 500.
impl From<SceneError> for ApiError {
    fn from(e: SceneError) -> Self {
        match e.kind {
            ErrorKind::Invalid => ApiError::invalid(e.field, e.message),
            ErrorKind::OverLimit(limit) => {
                ApiError::invalid(e.field, e.message).with_reason(Reason::Limit(limit))
            }
            ErrorKind::CorruptState => ApiError::internal(e),
        }
    }
}

impl From<QueueError> for ApiError {
    fn from(e: QueueError) -> Self {
        match e {
            QueueError::NotFound { kind, id } => ApiError::not_found(kind, id),
            other if other.is_unavailable() => ApiError::unavailable(other),
            other => ApiError::internal(other),
        }
    }
}

/// The fallback for paths no route matches.
pub async fn unknown_route() -> ApiError {
    ApiError::new(StatusCode::NOT_FOUND, "not_found", None, "no such route")
}

/// Gives the error responses that layers and axum produce on their own (405, 408
/// from the timeout, 413 from the body limit, ...) the API's JSON error body;
/// responses that already carry JSON pass unchanged.
pub async fn json_error_bodies(response: Response) -> Response {
    let status = response.status();
    let is_json = response
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("application/json"));
    if !(status.is_client_error() || status.is_server_error()) || is_json {
        return response;
    }
    let (code, field, message) = match status {
        StatusCode::METHOD_NOT_ALLOWED => ("method_not_allowed", None, "method not allowed"),
        StatusCode::REQUEST_TIMEOUT => ("timeout", None, "the request took too long"),
        StatusCode::PAYLOAD_TOO_LARGE => (
            "payload_too_large",
            Some("body".to_string()),
            "the request body is over the limit",
        ),
        StatusCode::UNSUPPORTED_MEDIA_TYPE => (
            "unsupported_media_type",
            Some("content-type".to_string()),
            "unsupported content type",
        ),
        StatusCode::NOT_FOUND => ("not_found", None, "not found"),
        StatusCode::TOO_MANY_REQUESTS => (
            "too_many_requests",
            None,
            "too many requests in flight; try again shortly",
        ),
        StatusCode::SERVICE_UNAVAILABLE => ("unavailable", None, "service unavailable"),
        s if s.is_server_error() => ("internal", None, "internal error"),
        _ => ("bad_request", None, "bad request"),
    };
    let allow = response.headers().get(header::ALLOW).cloned();
    let mut out = ApiError::new(status, code, field, message).into_response();
    if let Some(allow) = allow {
        out.headers_mut().insert(header::ALLOW, allow);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_are_the_config_keys_each_once() {
        let names: Vec<&str> = Reason::all().map(Reason::as_str).collect();
        assert_eq!(
            names,
            [
                "body_limit_bytes",
                "request_timeout_s",
                "max_in_flight",
                "max_sweep_points",
                "max_particles",
                "max_steps",
                "max_snapshots",
                "max_field_values",
                "max_particle_steps",
                "unauthorized",
                "unavailable",
            ]
        );
    }

    #[test]
    fn scene_errors_map_by_kind() {
        let e = ApiError::from(SceneError::new("numerics.dx", "must be positive"));
        assert_eq!(
            (e.status, e.reason),
            (StatusCode::UNPROCESSABLE_ENTITY, None)
        );
        let e = ApiError::from(SceneError::over_limit(
            Limit::MaxSteps,
            "numerics.t_end",
            "needs 9 steps, over the limit of 8",
        ));
        assert_eq!(e.status, StatusCode::UNPROCESSABLE_ENTITY);
        assert_eq!(e.reason, Some(Reason::Limit(Limit::MaxSteps)));
        assert_eq!(e.field.as_deref(), Some("numerics.t_end"));
        let e = ApiError::from(SceneError::corrupt("chain", "missing field `key`"));
        assert_eq!(e.status, StatusCode::INTERNAL_SERVER_ERROR);
        assert_eq!(e.message, "internal error");
    }
}
