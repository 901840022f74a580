//! The server's error answer, [`ApiError`]: a status and the one line of `{"error": ...}`, the
//! line the command line would print. Every route and the door ([`crate::guard`]) answer with it.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde_json::json;

/// The message of a job that a newer request from the same page (or a disconnect) cancelled.
pub const SUPERSEDED: &str = "cancelled: a newer request from the same page replaced this one";

/// An error answer: a status and the one-line message of `{"error": ...}`.
#[derive(Debug, Clone, PartialEq)]
pub struct ApiError {
    /// The HTTP status.
    pub status: StatusCode,
    /// The message, one line.
    pub message: String,
}

impl ApiError {
    /// 422: the request was understood and refused (bad model, value out of range, a limit).
    pub fn unprocessable(message: impl Into<String>) -> ApiError {
        ApiError {
            status: StatusCode::UNPROCESSABLE_ENTITY,
            message: one_line(message.into()),
        }
    }

    /// 413: the body is over the limit.
    pub fn too_large(limit: usize) -> ApiError {
        ApiError {
            status: StatusCode::PAYLOAD_TOO_LARGE,
            message: format!(
                "request body: more than the {limit} bytes this server reads (see docs/serve.md)"
            ),
        }
    }

    /// 409: a newer request of the same page (or a disconnect) cancelled this one.
    pub fn cancelled() -> ApiError {
        ApiError {
            status: StatusCode::CONFLICT,
            message: SUPERSEDED.into(),
        }
    }

    /// Whether this is [`ApiError::cancelled`].
    pub fn is_cancelled(&self) -> bool {
        self.status == StatusCode::CONFLICT
    }

    /// 503: too many requests are waiting.
    pub fn busy(queued: usize) -> ApiError {
        ApiError {
            status: StatusCode::SERVICE_UNAVAILABLE,
            message: format!("busy: {queued} requests are already waiting; try again shortly"),
        }
    }

    /// 500: a fault of the server, not of the request.
    pub fn internal(message: &str) -> ApiError {
        ApiError {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            message: one_line(message.to_string()),
        }
    }

    /// 404.
    pub fn not_found(what: &str) -> ApiError {
        ApiError {
            status: StatusCode::NOT_FOUND,
            message: format!("{what}: no such route (see docs/serve.md)"),
        }
    }
}

fn one_line(s: String) -> String {
    if s.contains('\n') {
        s.replace('\n', " ")
    } else {
        s
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut r = (self.status, axum::Json(json!({ "error": self.message }))).into_response();
        r.headers_mut()
            .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
        r
    }
}
