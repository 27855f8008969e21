//! The handlers of the document routes (`/v1/simulate`, `/v1/compare`, `/v1/danger-zone`,
//! `/v1/tank`), of the catalogues (`/v1/terms`, `/v1/models`), of `/healthz`, and the 404 / 405
//! answers.

use super::admission::*;
use super::formats::{
    AnswerFormat, AnswerFormatQuery, FormatQuery, OutputFormat, SVG, format_query, rendered,
};
use super::problem::*;
use super::state::*;
use axum::Json;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Query, Request, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use eom_core::analysis::compare::{self, CompareAnswer, CompareDocument, CompareError};
use eom_core::analysis::danger::{self, DangerZoneAnswer, DangerZoneDocument, DangerZoneError};
use eom_core::analysis::tank::{TankAnswer, TankError};
use eom_core::document::scenario::Scenario;
use eom_core::document::tank::TankDocument;
use eom_core::eom::slosh;
use eom_core::meta::{TermInfo, VariantInfo};
use eom_core::solve::simulate::{SimulationError, SimulationResult, simulate};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// Simulate a scenario.
#[utoipa::path(
    post, path = "/v1/simulate", tag = "slosh", operation_id = "simulate",
    params(FormatQuery),
    request_body(content = Scenario, content_type = "application/json", description = "A scenario document (docs/model.md)"),
    responses(
        (status = 200, description = "The result document (CSV with `?format=csv`, the time histories drawn with `?format=svg`)",
         content((SimulationResult = "application/json"), (String = "text/csv"), (String = "image/svg+xml"))),
        DocumentProblems,
    )
)]
pub(crate) async fn simulate_handler(
    State(state): State<AppState>,
    format: Result<Query<FormatQuery>, axum::extract::rejection::QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, HandlerError> {
    let format = format_query(format, "json, csv or svg")?;
    let limits = state.0.config.limits;
    let body = json_body(&headers, body)?;
    let seconds = limits.deadline_seconds;
    // Everything the document costs — reading it (on past its errors), the limits, validation
    // (which builds a scenario's tank tables), the run and the rendering — runs in the job:
    // under the same worker, permit and deadline, off the async threads.
    let (body, content_type) = run_job(&state, move |cancel| {
        let scenario: Scenario = parse(&body)?;
        check_scenario_limits(&scenario, &limits, "")?;
        check_budget(&scenario, 1.0, 1.0, &limits, "/output_interval")?;
        let mut system = scenario
            .validate_until("", Some(cancel))
            .map_err(|e| not_built(e, seconds))?;
        cap_steps(&mut system, &limits);
        let mut result = simulate(&system, Some(cancel)).map_err(|e| match e {
            SimulationError::Invalid(e) => Problem::invalid(e),
            SimulationError::Solve(e) => Problem::solve(&e, seconds),
        })?;
        result.name = scenario.name;
        Ok::<_, Problem>(match format.format {
            OutputFormat::Json => (
                serde_json::to_vec(&result).unwrap_or_default(),
                "application/json",
            ),
            OutputFormat::Csv => (result.to_csv().into_bytes(), "text/csv; charset=utf-8"),
            OutputFormat::Svg => {
                let label = result.name.clone().unwrap_or_else(|| "result".into());
                let svg = crate::render::history::history_svg(
                    &[(label.as_str(), &result)],
                    crate::render::history::Style::Magnitudes,
                )
                .map_err(Problem::plot_failed)?;
                (svg.into_bytes(), SVG)
            }
        })
    })
    .await??;
    Ok(([(header::CONTENT_TYPE, content_type)], body).into_response())
}

/// Compare model variants on one scenario.
#[utoipa::path(
    post, path = "/v1/compare", tag = "slosh", operation_id = "compare",
    params(AnswerFormatQuery),
    request_body(content = CompareDocument, content_type = "application/json", description = "A compare document (docs/model.md)"),
    responses(
        (status = 200, description = "Each variant's differences from the baseline, ranked (with `?format=svg`: the variants' time histories overlaid)",
         content((CompareAnswer = "application/json"), (String = "image/svg+xml"))),
        DocumentProblems,
    )
)]
pub(crate) async fn compare_handler(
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
        let mut doc: CompareDocument = parse(&body)?;
        check_compare(&mut doc, format, &limits)?;
        let answer = compare::compare(&doc, Some(cancel)).map_err(|e| match e {
            CompareError::Invalid(e) => Problem::invalid(e),
            CompareError::Cancelled => Problem::deadline(seconds),
            e @ CompareError::NonFinite(_) => Problem::analysis_failed(e),
            CompareError::Simulation { label, error } => match error {
                SimulationError::Invalid(e) => Problem::invalid(e),
                SimulationError::Solve(e) => {
                    let mut p = Problem::solve(&e, seconds);
                    p.detail = format!("variant `{label}`: {}", p.detail);
                    p
                }
            },
        })?;
        rendered(format, &answer, |a| {
            crate::render::history::compare_svg(a, crate::render::history::Style::Magnitudes)
        })
        .map_err(Problem::plot_failed)
    })
    .await??;
    Ok(([(header::CONTENT_TYPE, content_type)], body).into_response())
}

/// A compare document within the service's limits, every variant's step budget capped at the
/// service's (validation is [`compare::compare`]'s, under the job's cancellation flag).
fn check_compare(
    doc: &mut CompareDocument,
    format: AnswerFormat,
    limits: &Limits,
) -> Result<(), Problem> {
    if format == AnswerFormat::Svg {
        // The picture is drawn from the variants' results (not returned: only the SVG is).
        doc.output
            .get_or_insert(compare::CompareOutput {
                results: true,
                interval: None,
            })
            .results = true;
    }
    if doc.variants.len() > limits.max_variants {
        return Err(Problem::limit(
            "/variants",
            format!("at most {} variants per request", limits.max_variants),
        ));
    }
    check_scenario_limits(&doc.scenario, limits, "/scenario")?;
    let returned = match format {
        AnswerFormat::Json => doc.results_held() - 2.0,
        AnswerFormat::Svg => 0.0,
    };
    check_budget(
        &doc.scenario,
        doc.results_held(),
        returned,
        limits,
        "/scenario/output_interval",
    )?;
    let integrator = doc.scenario.integrator.get_or_insert_with(Default::default);
    integrator.max_steps = Some(
        integrator
            .max_steps
            .unwrap_or(limits.max_steps)
            .min(limits.max_steps),
    );
    Ok(())
}

/// The slosh danger zone, required damping and the numerical sweep.
#[utoipa::path(
    post, path = "/v1/danger-zone", tag = "slosh", operation_id = "danger_zone",
    params(AnswerFormatQuery),
    request_body(content = DangerZoneDocument, content_type = "application/json", description = "A danger-zone document (docs/model.md)"),
    responses(
        (status = 200, description = "Zones, classification, margins, required damping, sweep (with `?format=svg`: the zones drawn)",
         content((DangerZoneAnswer = "application/json"), (String = "image/svg+xml"))),
        DocumentProblems,
    )
)]
pub(crate) async fn danger_zone_handler(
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
        let doc: DangerZoneDocument = parse(&body)?;
        if let Some(points) = doc.sweep.and_then(|s| s.points)
            && points > limits.max_sweep_points
        {
            return Err(Problem::limit(
                "/sweep/points",
                format!(
                    "at most {} sweep points per request",
                    limits.max_sweep_points
                ),
            ));
        }
        let answer = danger::run(&doc, Some(cancel)).map_err(|e| match e {
            DangerZoneError::Invalid(e) => Problem::invalid(e),
            DangerZoneError::Cancelled => Problem::deadline(seconds),
            other => Problem::analysis_failed(other),
        })?;
        rendered(format, &answer, crate::render::danger::danger_zone_svg)
            .map_err(Problem::plot_failed)
    })
    .await??;
    Ok(([(header::CONTENT_TYPE, content_type)], body).into_response())
}

/// A tank's mechanical analog (slosh frequencies, masses, heights, fixed part) at each fill.
#[utoipa::path(
    post, path = "/v1/tank", tag = "slosh", operation_id = "tank",
    params(AnswerFormatQuery),
    request_body(content = TankDocument, content_type = "application/json", description = "A tank document (docs/tanks.md)"),
    responses(
        (status = 200, description = "The analog at every fill, in the document's order (with `?format=svg`: against fill, drawn)",
         content((TankAnswer = "application/json"), (String = "image/svg+xml"))),
        DocumentProblems,
    )
)]
pub(crate) async fn tank_handler(
    State(state): State<AppState>,
    format: Result<Query<AnswerFormatQuery>, axum::extract::rejection::QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, HandlerError> {
    let format = format_query(format, "json or svg")?.format;
    let body = json_body(&headers, body)?;
    let seconds = state.0.config.limits.deadline_seconds;
    let (body, content_type) = run_job(&state, move |cancel| {
        let doc: TankDocument = parse(&body)?;
        let answer = doc.run(Some(cancel)).map_err(|e| match e {
            TankError::Invalid(e) => Problem::invalid(e),
            TankError::Cancelled => Problem::deadline(seconds),
            other => Problem::analysis_failed(other),
        })?;
        rendered(format, &answer, |a| {
            crate::render::tank::tank_svg(a, "slosh parameters against fill")
        })
        .map_err(Problem::plot_failed)
    })
    .await??;
    Ok(([(header::CONTENT_TYPE, content_type)], body).into_response())
}

/// The term catalogue of the generated model.
#[derive(Serialize, ToSchema)]
pub struct TermsAnswer {
    /// The model's name.
    pub model: &'static str,
    /// Every term: name, equation, the equations it enters, description.
    pub terms: Vec<TermInfo>,
}

/// The compile-time variants.
#[derive(Serialize, ToSchema)]
pub struct ModelsAnswer {
    /// Every named variant: name, description, the terms it switches off.
    pub variants: Vec<VariantInfo>,
}

/// The term catalogue, from the macro's metadata.
#[utoipa::path(get, path = "/v1/terms", tag = "slosh", operation_id = "terms",
    responses((status = 200, description = "The term catalogue", body = TermsAnswer)))]
pub(crate) async fn terms_handler() -> Json<TermsAnswer> {
    Json(TermsAnswer {
        model: slosh::MODEL_NAME,
        terms: slosh::TERMS.to_vec(),
    })
}

/// The compile-time model variants.
#[utoipa::path(get, path = "/v1/models", tag = "slosh", operation_id = "models",
    responses((status = 200, description = "The compile-time variants", body = ModelsAnswer)))]
pub(crate) async fn models_handler() -> Json<ModelsAnswer> {
    Json(ModelsAnswer {
        variants: slosh::VARIANTS.to_vec(),
    })
}

/// Liveness and load.
#[derive(Serialize, Deserialize, ToSchema)]
pub struct Health {
    /// Always `ok` when the service answers.
    pub status: String,
    /// Jobs computing now.
    pub busy: usize,
    /// Workers.
    pub workers: usize,
    /// Campaign jobs kept now.
    pub jobs: usize,
    /// The limits in force.
    pub limits: Limits,
}

/// Liveness: answers from the async runtime even when every worker is busy.
#[utoipa::path(get, path = "/healthz", tag = "slosh", operation_id = "health",
    responses((status = 200, description = "The service is up", body = Health)))]
pub(crate) async fn health_handler(State(state): State<AppState>) -> Json<Health> {
    Json(Health {
        status: "ok".into(),
        busy: state.busy(),
        workers: state.0.config.workers,
        jobs: state.jobs().len(),
        limits: state.0.config.limits,
    })
}

pub(crate) async fn not_found(request: Request) -> Problem {
    Problem::new(
        StatusCode::NOT_FOUND,
        "not-found",
        "No such resource",
        format!("{} is not a route of this service", request.uri().path()),
    )
}

pub(crate) async fn method_not_allowed(request: Request) -> Problem {
    Problem::new(
        StatusCode::METHOD_NOT_ALLOWED,
        "method-not-allowed",
        "Method not allowed",
        format!(
            "{} does not accept {}",
            request.uri().path(),
            request.method()
        ),
    )
}
