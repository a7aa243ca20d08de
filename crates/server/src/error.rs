//! The one place where errors become HTTP responses: `{ "error": code, "message", "path" }`.

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use floodsph_scenario::{ErrorKind, ScenarioError};
use floodsph_store::StoreError;

#[derive(Debug, Clone, PartialEq)]
pub struct ApiError {
    pub status: StatusCode,
    /// Machine-readable code.
    pub code: &'static str,
    pub message: String,
    /// JSON path of the offending field, for scenario errors.
    pub path: Option<String>,
}

impl ApiError {
    pub fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        ApiError {
            status,
            code,
            message: message.into(),
            path: None,
        }
    }
    pub fn job_not_found(id: &str) -> Self {
        ApiError::new(StatusCode::NOT_FOUND, "not_found", format!("no job {id}"))
    }
    pub fn bad_request(message: impl Into<String>) -> Self {
        ApiError::new(StatusCode::BAD_REQUEST, "bad_request", message)
    }
}

impl From<ScenarioError> for ApiError {
    fn from(e: ScenarioError) -> Self {
        let (status, code) = match e.kind {
            ErrorKind::Syntax => (StatusCode::BAD_REQUEST, "malformed_json"),
            ErrorKind::Invalid => (StatusCode::UNPROCESSABLE_ENTITY, "invalid_scenario"),
        };
        ApiError {
            status,
            code,
            message: e.message,
            path: Some(e.path),
        }
    }
}

/// A valid scenario the solver cannot run yet is refused like an invalid one, with its path.
impl From<floodsph_sph::SolverError> for ApiError {
    fn from(e: floodsph_sph::SolverError) -> Self {
        match e {
            floodsph_sph::SolverError::Unsupported { path, what } => ApiError {
                status: StatusCode::UNPROCESSABLE_ENTITY,
                code: "unsupported_scenario",
                message: format!("not supported yet: {what}"),
                path: Some(path),
            },
            other => ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid_scenario",
                other.to_string(),
            ),
        }
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        // Details go to the log, not to the client.
        tracing::error!(error = %e, "store error");
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            "internal error (see the server log)",
        )
    }
}

impl From<axum::extract::rejection::BytesRejection> for ApiError {
    fn from(r: axum::extract::rejection::BytesRejection) -> Self {
        let status = r.status();
        let code = if status == StatusCode::PAYLOAD_TOO_LARGE {
            "body_too_large"
        } else {
            "bad_request"
        };
        ApiError::new(status, code, r.body_text())
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::json!({
            "error": self.code,
            "message": self.message,
            "path": self.path,
        });
        (self.status, axum::Json(body)).into_response()
    }
}
