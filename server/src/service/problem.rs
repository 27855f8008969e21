//! Errors as RFC 9457 problem documents (`application/problem+json`): `type`, `title`, `status`,
//! `detail`, and `errors`, the field errors as JSON pointers.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use eom_core::document::problems::{FieldError, InvalidDocument};
use eom_core::solve::integrate::SolveError;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// An RFC 9457 problem document.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Problem {
    /// A URI naming the kind of problem (relative: `/problems/<kind>`).
    #[serde(rename = "type")]
    pub kind: String,
    /// Short summary of the kind.
    pub title: String,
    /// The HTTP status.
    pub status: u16,
    /// What happened in this request.
    pub detail: String,
    /// Field errors, each naming its field as a JSON pointer.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<FieldError>,
}

impl Problem {
    /// A problem of a kind, with its status and detail.
    pub fn new(status: StatusCode, kind: &str, title: &str, detail: impl Into<String>) -> Self {
        Problem {
            kind: format!("/problems/{kind}"),
            title: title.into(),
            status: status.as_u16(),
            detail: detail.into(),
            errors: Vec::new(),
        }
    }

    pub(crate) fn invalid(e: InvalidDocument) -> Self {
        let mut p = Problem::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid-document",
            "The document is not valid",
            e.to_string(),
        );
        p.errors = e.errors;
        p
    }

    pub(crate) fn limit(pointer: &str, message: String) -> Self {
        let mut p = Problem::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "over-limit",
            "The request asks for more work than this service allows",
            format!("{pointer}: {message}"),
        );
        p.errors.push(FieldError {
            pointer: pointer.into(),
            message,
        });
        p
    }

    pub(crate) fn busy(retry_after: u64) -> Response {
        let mut r = Problem::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "busy",
            "Every worker is busy and the queue is full",
            "retry later",
        )
        .into_response();
        r.headers_mut()
            .insert(header::RETRY_AFTER, HeaderValue::from(retry_after));
        r
    }

    /// 503 when the job store is full.
    pub(crate) fn busy_jobs(max: usize) -> Response {
        let mut r = Problem::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "busy",
            "The service keeps as many campaign jobs as it may",
            format!(
                "{max} jobs are kept (--max-jobs): wait for one to finish and expire, or DELETE one"
            ),
        )
        .into_response();
        r.headers_mut()
            .insert(header::RETRY_AFTER, HeaderValue::from(30u64));
        r
    }

    pub(crate) fn deadline(seconds: f64) -> Self {
        Problem::new(
            StatusCode::GATEWAY_TIMEOUT,
            "deadline",
            "The request's deadline passed",
            format!("the work did not finish within {seconds} s and was stopped"),
        )
    }

    /// A valid document whose analysis failed (a singular model, a solver that did not converge).
    pub(crate) fn analysis_failed(detail: impl std::fmt::Display) -> Self {
        Problem::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "analysis-failed",
            "The analysis of a valid document failed",
            detail.to_string(),
        )
    }

    /// A valid answer that could not be drawn (`?format=svg`).
    pub(crate) fn plot_failed(detail: impl std::fmt::Display) -> Self {
        Problem::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "plot-failed",
            "The answer could not be drawn",
            detail.to_string(),
        )
    }

    pub(crate) fn internal() -> Self {
        Problem::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            "Internal error",
            "the request failed inside the service; it has been logged",
        )
    }

    pub(crate) fn solve(e: &SolveError, seconds: f64) -> Self {
        match e {
            SolveError::Cancelled(_) => Problem::deadline(seconds),
            other => Problem::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "simulation-failed",
                "The simulation of a valid document failed",
                other.to_string(),
            ),
        }
    }
}

/// Longest pointer or message of a problem's field error echoed (bytes): a client's 1 MB
/// unknown key is named by its first kilobyte.
pub const MAX_ECHO: usize = 1024;

/// Longest `detail` (bytes).
pub const MAX_DETAIL: usize = 4096;

/// Most field errors in one problem; the rest are counted in a last one.
pub const MAX_ERRORS: usize = 100;

/// `text` cut to at most `max` bytes at a character boundary, marked `…` when cut.
fn bounded(text: &mut String, max: usize) {
    if text.len() > max {
        let mut end = max;
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        text.truncate(end);
        text.push('…');
    }
}

impl Problem {
    /// The problem as sent: what it echoes of the request bounded ([`MAX_ECHO`],
    /// [`MAX_DETAIL`], [`MAX_ERRORS`]), so an answer is never much larger than its kind.
    fn bounded(mut self) -> Self {
        bounded(&mut self.detail, MAX_DETAIL);
        if self.errors.len() > MAX_ERRORS {
            let more = self.errors.len() - MAX_ERRORS + 1;
            self.errors.truncate(MAX_ERRORS - 1);
            self.errors.push(FieldError {
                pointer: String::new(),
                message: format!("and {more} more problems"),
            });
        }
        for e in &mut self.errors {
            bounded(&mut e.pointer, MAX_ECHO);
            bounded(&mut e.message, MAX_ECHO);
        }
        self
    }
}

impl IntoResponse for Problem {
    fn into_response(self) -> Response {
        let this = self.bounded();
        let status = StatusCode::from_u16(this.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
        let body = serde_json::to_vec(&this).unwrap_or_default();
        (
            status,
            [(header::CONTENT_TYPE, "application/problem+json")],
            body,
        )
            .into_response()
    }
}

/// A handler's failure: a problem, or a ready response (503 with its header).
pub enum HandlerError {
    /// A problem document.
    Problem(Problem),
    /// A complete response.
    Response(Response),
}

impl From<Problem> for HandlerError {
    fn from(p: Problem) -> Self {
        HandlerError::Problem(p)
    }
}

impl IntoResponse for HandlerError {
    fn into_response(self) -> Response {
        match self {
            HandlerError::Problem(p) => p.into_response(),
            HandlerError::Response(r) => r,
        }
    }
}

/// The problems every document endpoint can answer (the OpenAPI side of [`Problem`]).
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)] // a documentation type: never built, only described
pub(crate) enum DocumentProblems {
    /// The body is not JSON (or the query string is not valid).
    #[response(status = 400, content_type = "application/problem+json")]
    Malformed(Problem),
    /// The body is over the size limit.
    #[response(status = 413, content_type = "application/problem+json")]
    TooLarge(Problem),
    /// The body is not `application/json`.
    #[response(status = 415, content_type = "application/problem+json")]
    MediaType(Problem),
    /// JSON, but not a valid document (every field named), over a work limit, or a failing run.
    #[response(status = 422, content_type = "application/problem+json")]
    Invalid(Problem),
    /// Every worker busy and the queue full: retry after `Retry-After` seconds.
    #[response(status = 503, content_type = "application/problem+json")]
    Busy(Problem),
    /// The request's deadline passed; its work was stopped.
    #[response(status = 504, content_type = "application/problem+json")]
    Deadline(Problem),
}
