//! The `?format=` of the document routes: JSON (the answer), CSV (a simulation's samples) or
//! SVG (the answer drawn, what the CLI's `--plot` draws), and the 400 that names the query.

use crate::service::Problem;
use axum::extract::Query;
use axum::http::StatusCode;
use eom_core::FieldError;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// `?format=` of `/v1/simulate`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, ToSchema, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct FormatQuery {
    /// `json` (default), `csv` or `svg`.
    #[serde(default)]
    pub format: OutputFormat,
}

/// Output formats of `/v1/simulate`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum OutputFormat {
    /// The result document.
    #[default]
    Json,
    /// One row per sample (`text/csv`).
    Csv,
    /// The time histories drawn (`image/svg+xml`): what `slosh simulate --plot` draws.
    Svg,
}

/// `?format=` of `/v1/compare`, `/v1/danger-zone` and `/v1/tank`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, ToSchema, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct AnswerFormatQuery {
    /// `json` (default) or `svg`.
    #[serde(default)]
    pub format: AnswerFormat,
}

/// Output formats of `/v1/compare`, `/v1/danger-zone` and `/v1/tank`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum AnswerFormat {
    /// The answer document.
    #[default]
    Json,
    /// The answer drawn (`image/svg+xml`): what the CLI's `--plot` draws.
    Svg,
}

/// The media type of the SVG answers.
pub(crate) const SVG: &str = "image/svg+xml";

/// The query string, or a 400 naming `?format` and the values it takes.
pub(crate) fn format_query<T>(
    query: Result<Query<T>, axum::extract::rejection::QueryRejection>,
    values: &str,
) -> Result<T, Problem> {
    query.map(|Query(q)| q).map_err(|e| {
        let mut p = Problem::new(
            StatusCode::BAD_REQUEST,
            "bad-query",
            "The query string is not valid",
            e.body_text(),
        );
        p.errors.push(FieldError {
            pointer: "?format".into(),
            message: format!("must be {values}"),
        });
        p
    })
}

/// An answer rendered as JSON, or drawn.
pub(crate) fn rendered<T: Serialize>(
    format: AnswerFormat,
    answer: &T,
    draw: impl FnOnce(&T) -> Result<String, String>,
) -> Result<(Vec<u8>, &'static str), String> {
    Ok(match format {
        AnswerFormat::Json => (
            serde_json::to_vec(answer).unwrap_or_default(),
            "application/json",
        ),
        AnswerFormat::Svg => (draw(answer)?.into_bytes(), SVG),
    })
}
