//! The cap on requests in flight: past `max_in_flight` requests being answered at
//! once, a new one is refused at once with 429 and `Retry-After` (load shedding)
//! instead of waiting in a queue that only grows while the server is overloaded.
//!
//! A semaphore with `try_acquire` is the whole mechanism: tower's `ConcurrencyLimit`
//! plus `LoadShed` would do the same through an error type axum needs a
//! `HandleErrorLayer` for.

use std::sync::Arc;

use axum::extract::{Request, State};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use tokio::sync::Semaphore;

use crate::error::ApiError;

/// Middleware: holds one permit of `permits` while the request is handled (until
/// its response head is ready), or answers 429 when none is free.
pub async fn shed_load(
    State(permits): State<Arc<Semaphore>>,
    request: Request,
    next: Next,
) -> Response {
    match permits.try_acquire() {
        Ok(_permit) => next.run(request).await,
        Err(_) => ApiError::too_many_requests().into_response(),
    }
}
