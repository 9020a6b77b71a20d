//! Bearer-token access control: when the service has a [`Token`], every request that
//! may change something (any method but GET, HEAD and OPTIONS) must carry
//! `Authorization: Bearer TOKEN`, or it is answered 401 before its body is read.
//! Reads stay open.
//!
//! The comparison is constant-time (`subtle`), so the answer's timing does not tell
//! how much of a guess was right. The token is never logged and never put in a
//! response: [`Token`]'s `Debug` prints a placeholder, and a refusal says only what
//! was missing or wrong, not what was sent.

use std::fmt;
use std::sync::Arc;

use axum::extract::{Request, State};
use axum::http::{header, Method};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use subtle::ConstantTimeEq;

use crate::error::ApiError;

/// The shared secret mutating requests must present.
#[derive(Clone, PartialEq, Eq)]
pub struct Token(String);

impl Token {
    /// A token from its text; `None` when it is empty (an empty token would let
    /// anyone in with `Authorization: Bearer `).
    pub fn new(text: impl Into<String>) -> Option<Token> {
        let text = text.into();
        (!text.is_empty()).then_some(Token(text))
    }

    /// The token's text, for a client to send. Never log it.
    pub fn expose(&self) -> &str {
        &self.0
    }

    /// Whether `presented` is this token, in time that depends only on the lengths.
    pub fn matches(&self, presented: &[u8]) -> bool {
        bool::from(self.0.as_bytes().ct_eq(presented))
    }
}

impl fmt::Debug for Token {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Token(<redacted>)")
    }
}

/// Methods that only read, open to anyone.
fn is_read(method: &Method) -> bool {
    matches!(*method, Method::GET | Method::HEAD | Method::OPTIONS)
}

/// Middleware: refuses a mutating request without the right bearer token (401 with
/// `WWW-Authenticate: Bearer`). Without a configured token everything passes.
pub async fn require_token(
    State(token): State<Option<Arc<Token>>>,
    request: Request,
    next: Next,
) -> Response {
    let Some(token) = token else {
        return next.run(request).await;
    };
    if is_read(request.method()) {
        return next.run(request).await;
    }
    match check(&token, request.headers().get(header::AUTHORIZATION)) {
        Ok(()) => next.run(request).await,
        Err(e) => e.into_response(),
    }
}

fn check(token: &Token, value: Option<&header::HeaderValue>) -> Result<(), ApiError> {
    let Some(value) = value else {
        return Err(ApiError::unauthorized(
            "this request changes data: send `Authorization: Bearer <token>`",
        ));
    };
    let bytes = value.as_bytes();
    // The scheme is case-insensitive (RFC 9110, 11.1); one space separates it.
    let presented = match bytes.get(..7) {
        Some(scheme) if scheme.eq_ignore_ascii_case(b"bearer ") => &bytes[7..],
        _ => {
            return Err(ApiError::unauthorized(
                "the Authorization header must use the Bearer scheme",
            ))
        }
    };
    if token.matches(presented) {
        Ok(())
    } else {
        Err(ApiError::unauthorized("the bearer token is not valid"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;

    #[test]
    fn only_the_exact_token_passes() {
        let t = Token::new("s3cret-token").unwrap();
        assert!(t.matches(b"s3cret-token"));
        for wrong in [
            &b""[..],
            b"s3cret-toke",
            b"s3cret-token ",
            b"S3cret-token",
            b"x",
        ] {
            assert!(!t.matches(wrong), "{wrong:?}");
        }
        assert!(Token::new("").is_none());
        let header = |v: &str| HeaderValue::from_str(v).unwrap();
        assert!(check(&t, Some(&header("Bearer s3cret-token"))).is_ok());
        assert!(check(&t, Some(&header("bearer s3cret-token"))).is_ok());
        for bad in [
            "Bearer wrong",
            "Bearer",
            "Basic s3cret-token",
            "s3cret-token",
            "Bearer  s3cret-token",
        ] {
            let e = check(&t, Some(&header(bad))).unwrap_err();
            assert_eq!(e.status, axum::http::StatusCode::UNAUTHORIZED, "{bad}");
            assert!(!e.message.contains("s3cret"), "{bad}: {}", e.message);
        }
        assert!(check(&t, None).is_err());
    }

    #[test]
    fn debug_does_not_show_the_token() {
        let t = Token::new("s3cret-token").unwrap();
        assert!(!format!("{t:?}").contains("s3cret"));
        assert!(!format!("{:?}", Some(Arc::new(t))).contains("s3cret"));
    }
}
