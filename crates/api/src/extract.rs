//! Extractors that reject with [`ApiError`]: a JSON body ([`JsonBody`]: 415 without a
//! JSON content type, 413 over the limit, 400 for text that is not JSON) and the
//! numeric id of a path ([`Id`]: 400 when it is not an integer).

use axum::body::Bytes;
use axum::extract::{FromRequest, FromRequestParts, Path, Request};
use axum::http::request::Parts;
use axum::http::{header, StatusCode};
use serde_json::Value;

use crate::error::ApiError;

/// A request body parsed as any JSON value; the handler turns it into a domain type,
/// so a field error names the field.
#[derive(Debug, Clone, PartialEq)]
pub struct JsonBody(pub Value);

impl<S: Send + Sync> FromRequest<S> for JsonBody {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let content_type = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .unwrap_or("")
            .to_string();
        if !is_json(&content_type) {
            return Err(ApiError::unsupported_media_type(
                if content_type.is_empty() {
                    "expected Content-Type: application/json, got none".to_string()
                } else {
                    format!("expected Content-Type: application/json, got {content_type}")
                },
            ));
        }
        let bytes = Bytes::from_request(req, state).await.map_err(|e| {
            if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::payload_too_large("the request body is over the limit")
            } else {
                ApiError::bad_request("body", e.body_text())
            }
        })?;
        parse_json(&bytes).map(JsonBody)
    }
}

/// Parses a body as JSON. NaN and Infinity are not JSON numbers, so they fail here
/// with a syntax error at their position, as does a number too large for an f64.
pub fn parse_json(bytes: &[u8]) -> Result<Value, ApiError> {
    serde_json::from_slice(bytes).map_err(|e| {
        let hint = if bytes
            .windows(3)
            .any(|w| w.eq_ignore_ascii_case(b"nan") || w.eq_ignore_ascii_case(b"inf"))
        {
            " (NaN and Infinity are not JSON numbers)"
        } else {
            ""
        };
        ApiError::malformed_json(format!("not valid JSON: {e}{hint}"))
    })
}

/// `application/json` or any `application/*+json`, with parameters (`; charset=utf-8`).
fn is_json(content_type: &str) -> bool {
    let essence = content_type
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    essence == "application/json"
        || (essence.starts_with("application/") && essence.ends_with("+json"))
}

/// The `{id}` of a path, as an integer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Id(pub i64);

impl<S: Send + Sync> FromRequestParts<S> for Id {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        let Path(raw) = Path::<String>::from_request_parts(parts, state)
            .await
            .map_err(|e| ApiError::bad_request("id", e.body_text()))?;
        raw.parse()
            .map(Id)
            .map_err(|_| ApiError::bad_request("id", format!("must be an integer, got `{raw}`")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_content_types() {
        assert!(is_json("application/json"));
        assert!(is_json("application/json; charset=utf-8"));
        assert!(is_json("Application/JSON"));
        assert!(is_json("application/merge-patch+json"));
        assert!(!is_json("text/plain"));
        assert!(!is_json("application/x-www-form-urlencoded"));
        assert!(!is_json(""));
    }

    #[test]
    fn nan_and_infinity_are_not_json() {
        for text in [
            r#"{"grid": {"dx": [NaN]}}"#,
            r#"{"grid": {"dx": [Infinity]}}"#,
            r#"{"grid": {"dx": [-Infinity]}}"#,
            r#"{"grid": {"dx": [1e999]}}"#,
        ] {
            let e = parse_json(text.as_bytes()).unwrap_err();
            assert_eq!(e.status, StatusCode::BAD_REQUEST, "{text}");
            assert_eq!(e.field.as_deref(), Some("body"));
        }
        let e = parse_json(br#"{"dx": NaN}"#).unwrap_err();
        assert!(e.message.contains("NaN and Infinity"), "{}", e.message);
    }
}
