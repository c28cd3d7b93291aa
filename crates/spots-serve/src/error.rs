//! Errors: a bad configuration ([`ConfigError`], before the server starts) and an error
//! answer ([`ApiError`], JSON `{"error": {"code", "field", "message"}}`).

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use spots_client::{ErrorBody, ErrorInfo};

/// A configuration the server cannot start with, naming the flag.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{flag}: {message}")]
pub struct ConfigError {
    /// The flag (`--addr`, `--max-body`, ...).
    pub flag: String,
    /// What is wrong.
    pub message: String,
}

/// An error answer (docs/serve.md, "Errors").
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ApiError {
    /// The HTTP status.
    pub status: StatusCode,
    /// The body's `code`, `field` and `message`.
    pub info: ErrorInfo,
    /// `Retry-After`, seconds (429).
    pub retry_after: Option<u64>,
}

impl ApiError {
    fn new(status: StatusCode, code: &str, field: Option<String>, message: String) -> Self {
        Self {
            status,
            info: ErrorInfo {
                code: code.to_owned(),
                field,
                message,
            },
            retry_after: None,
        }
    }

    /// 400: a bad field of the request (`field` is its JSON path).
    pub fn bad_input(field: impl Into<String>, message: impl Into<String>) -> Self {
        let field = field.into();
        let message = format!("{field}: {}", message.into());
        Self::new(StatusCode::BAD_REQUEST, "bad_input", Some(field), message)
    }

    /// 400 for a scene error: its field under `scene.`.
    pub fn scene(e: &spots_core::SceneError) -> Self {
        let field = if e.field.starts_with('(') {
            "scene".to_owned()
        } else {
            format!("scene.{}", e.field)
        };
        // A position would point into the server's re-serialised copy of the scene, not
        // into what the client sent: the field names the place.
        let message = match e.message.rfind(" at line ") {
            Some(k) if e.message[k..].contains(" column ") => &e.message[..k],
            _ => &e.message,
        };
        Self::bad_input(field, message)
    }

    /// 401.
    pub fn unauthorized() -> Self {
        Self::new(
            StatusCode::UNAUTHORIZED,
            "unauthorized",
            None,
            "this server needs `Authorization: Bearer TOKEN` (spots-cli serve --token)".to_owned(),
        )
    }

    /// 404 for proposal `id`.
    pub fn not_found(what: impl Into<String>) -> Self {
        Self::new(StatusCode::NOT_FOUND, "not_found", None, what.into())
    }

    /// 409.
    pub fn conflict(message: impl Into<String>) -> Self {
        Self::new(StatusCode::CONFLICT, "conflict", None, message.into())
    }

    /// 410: the proposal ended without what was waited for.
    pub fn gone(message: impl Into<String>) -> Self {
        Self::new(StatusCode::GONE, "gone", None, message.into())
    }

    /// 413.
    pub fn too_large(limit: usize) -> Self {
        Self::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "too_large",
            None,
            format!(
                "the request body is over the limit of {limit} bytes (spots-cli serve --max-body)"
            ),
        )
    }

    /// 422: a nudged pose that failed verification.
    pub fn rejected(message: impl Into<String>) -> Self {
        Self::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "rejected",
            Some("pose".to_owned()),
            message.into(),
        )
    }

    /// 429 with `Retry-After`.
    pub fn busy(message: impl Into<String>, retry_after: u64) -> Self {
        let mut e = Self::new(StatusCode::TOO_MANY_REQUESTS, "busy", None, message.into());
        e.retry_after = Some(retry_after);
        e
    }

    /// 500.
    pub fn runtime(message: impl Into<String>) -> Self {
        Self::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "runtime",
            None,
            message.into(),
        )
    }

    /// A pipeline error as an answer: bad input 400, the rest 500.
    pub fn of(e: &spots_core::SpotsError) -> Self {
        match e {
            spots_core::SpotsError::Scene(s) => Self::scene(s),
            spots_core::SpotsError::Cancelled => Self::gone("cancelled"),
            other => Self::runtime(other.to_string()),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = axum::Json(ErrorBody { error: self.info });
        let mut r = (self.status, body).into_response();
        if let Some(s) = self.retry_after
            && let Ok(v) = HeaderValue::from_str(&s.to_string())
        {
            r.headers_mut().insert(header::RETRY_AFTER, v);
        }
        r
    }
}
