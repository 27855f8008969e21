//! `POST /v1/stability`: the frequency-domain stability of a scenario's attitude loop
//! (`eom_core::analysis::stability`), its work bounded before it starts by the frequencies
//! times the times it asks for.

use super::admission::*;
use super::formats::*;
use super::problem::*;
use super::state::*;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Query, State};
use axum::http::{HeaderMap, header};
use axum::response::{IntoResponse, Response};
use eom_core::analysis::stability::{self, StabilityAnswer, StabilityDocument, StabilityError};

/// Margins, slosh peaks, closed-loop eigenvalues and the linear model of the slosh-coupled
/// attitude loop.
#[utoipa::path(
    post, path = "/v1/stability", tag = "slosh", operation_id = "stability",
    params(AnswerFormatQuery),
    request_body(content = StabilityDocument, content_type = "application/json", description = "A stability document (docs/stability.md)"),
    responses(
        (status = 200, description = "The loop's response and margins, each slosh mode's peak, the closed loop's eigenvalues, the linear model (with `?format=svg`: Bode and Nichols with the margins marked, and the margins against burn time)",
         content((StabilityAnswer = "application/json"), (String = "image/svg+xml"))),
        DocumentProblems,
    )
)]
pub(crate) async fn stability_handler(
    State(state): State<AppState>,
    format: Result<Query<AnswerFormatQuery>, axum::extract::rejection::QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, HandlerError> {
    let format = format_query(format, "json or svg")?.format;
    let limits = state.0.config.limits;
    let body = json_body(&headers, body)?;
    let seconds = limits.deadline_seconds;
    let (body, content_type) = run_job(&state, move |cancel| {
        let doc: StabilityDocument = parse(&body)?;
        let points = doc.frequencies.unwrap_or_default().points;
        let times = 1 + doc.times.map_or(0, |t| t.points);
        if points.saturating_mul(times) > limits.max_stability_points {
            let at = if doc.times.is_some() {
                "/times/points"
            } else {
                "/frequencies/points"
            };
            return Err(Problem::limit(
                at,
                format!(
                    "{points} frequencies at {times} times is {} loop evaluations; at most {} per request",
                    points.saturating_mul(times),
                    limits.max_stability_points
                ),
            ));
        }
        let answer = stability::run(&doc, Some(cancel)).map_err(|e| match e {
            StabilityError::Invalid(e) => Problem::invalid(e),
            StabilityError::Cancelled => Problem::deadline(seconds),
            other => Problem::analysis_failed(other),
        })?;
        rendered(format, &answer, crate::render::stability::stability_svg)
            .map_err(Problem::plot_failed)
    })
    .await??;
    Ok(([(header::CONTENT_TYPE, content_type)], body).into_response())
}
