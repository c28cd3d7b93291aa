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
    /// `Retry-After`, seconds (429; at most 60).
    pub retry_after: Option<u32>,
    /// Whether the answer carries `WWW-Authenticate: Bearer` (401).
    pub challenge: bool,
}

impl ApiError {
    fn new(status: StatusCode, code: &str, field: Option<String>, message: String) -> Self {
        Self {
            status,
            info: ErrorInfo {
                code: code.to_owned(),
                field,
                message,
                ends: None,
            },
            retry_after: None,
            challenge: false,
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

    /// 401, with `WWW-Authenticate: Bearer`.
    pub fn unauthorized() -> Self {
        let mut e = Self::new(
            StatusCode::UNAUTHORIZED,
            "unauthorized",
            None,
            "this server needs `Authorization: Bearer TOKEN` (spots-cli serve --token)".to_owned(),
        );
        e.challenge = true;
        e
    }

    /// 403: a request from another site's page.
    pub fn forbidden(message: impl Into<String>) -> Self {
        Self::new(StatusCode::FORBIDDEN, "forbidden", None, message.into())
    }

    /// 405.
    pub fn method_not_allowed(message: impl Into<String>) -> Self {
        Self::new(
            StatusCode::METHOD_NOT_ALLOWED,
            "method_not_allowed",
            None,
            message.into(),
        )
    }

    /// 415: a body that is not `application/json`.
    pub fn unsupported_media(got: Option<&str>) -> Self {
        Self::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
            None,
            format!(
                "request bodies must be `Content-Type: application/json` (got {})",
                got.map_or_else(|| "none".to_owned(), |g| format!("{g:?}"))
            ),
        )
    }

    /// 421: a `Host` that does not name this server.
    pub fn misdirected(message: impl Into<String>) -> Self {
        Self::new(
            StatusCode::MISDIRECTED_REQUEST,
            "wrong_host",
            None,
            message.into(),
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

    /// 410: the proposal is done and no candidate was stable; `ends` counts the tested
    /// candidates by end reason.
    pub fn no_pose(
        message: impl Into<String>,
        ends: std::collections::BTreeMap<String, usize>,
    ) -> Self {
        let mut e = Self::new(StatusCode::GONE, "no_stable_pose", None, message.into());
        e.info.ends = Some(ends);
        e
    }

    /// 408: the body did not arrive in time.
    pub fn body_timeout(limit: std::time::Duration) -> Self {
        Self::new(
            StatusCode::REQUEST_TIMEOUT,
            "timeout",
            None,
            format!("the request body did not arrive within {limit:?}"),
        )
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
    pub fn busy(message: impl Into<String>, retry_after: u32) -> Self {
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
        if self.challenge {
            r.headers_mut().insert(
                header::WWW_AUTHENTICATE,
                HeaderValue::from_static("Bearer realm=\"spots\""),
            );
        }
        r
    }
}
