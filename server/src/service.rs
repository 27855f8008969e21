//! The HTTP service: `POST /v1/simulate`, `/v1/compare`, `/v1/danger-zone`, `/v1/tank`, `GET /v1/terms`,
//! `/v1/models`, `/openapi.json`, `/healthz`, and campaigns as jobs (`POST /v1/monte-carlo`,
//! `GET`/`DELETE /v1/monte-carlo/{id}`: [`crate::jobs`]).
//!
//! Requests and answers are the CLI's documents (docs/model.md), parsed by the same `eom-core`
//! functions. CPU work never runs on the async runtime: each job goes to tokio's blocking pool,
//! at most `workers` at a time, with at most `queue` more waiting for a worker; beyond that the
//! service answers 503 with `Retry-After`. Every job has a deadline (queueing included); when
//! it passes the client gets 504 and the job's cancellation flag is raised, so the integrator
//! stops at its next step instead of running on in the background — the worker stays counted as
//! busy until it has.
//!
//! Errors are RFC 9457 problem documents (`application/problem+json`): `type`, `title`,
//! `status`, `detail`, and `errors`, the field errors as JSON pointers. 400: the body is not
//! JSON; 422: JSON, but not a valid document (or over a work limit, or a run that fails); 413:
//! body over the limit; 415: not `application/json`; 404 / 405; 503: busy; 504: deadline; 500: a
//! panic in a handler (logged, never shown).

use crate::formats::{
    AnswerFormat, AnswerFormatQuery, FormatQuery, OutputFormat, SVG, format_query, rendered,
};
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{DefaultBodyLimit, Query, Request, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use eom_core::compare::{self, CompareAnswer, CompareDocument, CompareError};
use eom_core::danger::{self, DangerZoneAnswer, DangerZoneDocument, DangerZoneError};
use eom_core::eom::slosh;
use eom_core::integrate::SolveError;
use eom_core::meta::{TermInfo, VariantInfo};
use eom_core::scenario::{FieldError, InvalidDocument, Scenario, parse_document};
use eom_core::simulate::{SimulationError, SimulationResult, simulate};
use eom_core::tank::{TankAnswer, TankDocument, TankError};
use serde::{Deserialize, Serialize};
use std::future::Future;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};
use tokio::sync::Semaphore;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::request_id::{
    MakeRequestId, PropagateRequestIdLayer, RequestId, SetRequestIdLayer,
};
use tower_http::trace::TraceLayer;
use utoipa::{OpenApi, ToSchema};

/// Work limits of one request. Every one is configurable (`slosh serve --help`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Limits {
    /// Largest request body (bytes).
    pub body_bytes: usize,
    /// Most samples in one result (`duration / output_interval + 1`).
    pub max_samples: usize,
    /// Longest simulated duration (s).
    pub max_duration: f64,
    /// Step budget of one integration (a document may ask for less, not more).
    pub max_steps: u64,
    /// Most variants in one compare document.
    pub max_variants: usize,
    /// Most sweep points in one danger-zone document.
    pub max_sweep_points: usize,
    /// Deadline of one request, queueing included (s).
    pub deadline_seconds: f64,
    /// Work budget: the bytes of results one request may hold at once, estimated before any
    /// work starts ([`result_bytes`]).
    pub max_result_bytes: u64,
    /// Campaign jobs kept at once (queued, running, finished and not yet expired).
    pub max_jobs: usize,
    /// Most runs in one campaign.
    pub max_campaign_runs: usize,
    /// A running campaign's deadline (s): past it, it is stopped and reported failed.
    pub campaign_deadline_seconds: f64,
    /// A finished job is forgotten this long after it finished (s).
    pub job_ttl_seconds: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            body_bytes: 2 << 20,
            max_samples: 200_000,
            max_duration: 3_600.0,
            max_steps: 2_000_000,
            max_variants: 16,
            max_sweep_points: 2_001,
            deadline_seconds: 30.0,
            max_result_bytes: 256 << 20,
            max_jobs: 8,
            max_campaign_runs: 100_000,
            campaign_deadline_seconds: 3_600.0,
            job_ttl_seconds: 900.0,
        }
    }
}

/// Service configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    /// Jobs computing at once (default: the core count).
    pub workers: usize,
    /// Jobs waiting for a worker beyond those (default: 4 × workers).
    pub queue: usize,
    /// Per-request limits.
    pub limits: Limits,
}

impl Default for Config {
    fn default() -> Self {
        let workers = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(2);
        Config {
            workers,
            queue: 4 * workers,
            limits: Limits::default(),
        }
    }
}

struct Inner {
    config: Config,
    workers: Arc<Semaphore>,
    admitted: AtomicUsize,
    busy: AtomicUsize,
    jobs: crate::jobs::Store,
}

/// Shared service state: the configuration and the work pool's counters.
#[derive(Clone)]
pub struct AppState(Arc<Inner>);

impl AppState {
    /// A state with this configuration.
    pub fn new(config: Config) -> Self {
        AppState(Arc::new(Inner {
            config,
            workers: Arc::new(Semaphore::new(config.workers.max(1))),
            admitted: AtomicUsize::new(0),
            busy: AtomicUsize::new(0),
            jobs: crate::jobs::Store::default(),
        }))
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.0.config
    }

    /// Jobs computing now.
    pub fn busy(&self) -> usize {
        self.0.busy.load(Ordering::SeqCst)
    }

    /// The campaign jobs.
    pub fn jobs(&self) -> &crate::jobs::Store {
        &self.0.jobs
    }
}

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
    pub errors: Vec<ProblemField>,
}

/// One field error of a problem.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ProblemField {
    /// JSON pointer of the field (`""`: the whole document).
    pub pointer: String,
    /// What is wrong with it.
    pub message: String,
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
        p.errors = e.errors.into_iter().map(field).collect();
        p
    }

    pub(crate) fn limit(pointer: &str, message: String) -> Self {
        let mut p = Problem::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "over-limit",
            "The request asks for more work than this service allows",
            format!("{pointer}: {message}"),
        );
        p.errors.push(ProblemField {
            pointer: pointer.into(),
            message,
        });
        p
    }

    fn busy(retry_after: u64) -> Response {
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

    fn deadline(seconds: f64) -> Self {
        Problem::new(
            StatusCode::GATEWAY_TIMEOUT,
            "deadline",
            "The request's deadline passed",
            format!("the work did not finish within {seconds} s and was stopped"),
        )
    }

    /// A valid document whose analysis failed (a singular model, a solver that did not converge).
    fn analysis_failed(detail: impl std::fmt::Display) -> Self {
        Problem::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "analysis-failed",
            "The analysis of a valid document failed",
            detail.to_string(),
        )
    }

    /// A valid answer that could not be drawn (`?format=svg`).
    fn plot_failed(detail: impl std::fmt::Display) -> Self {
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

    fn solve(e: &SolveError, seconds: f64) -> Self {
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

fn field(e: FieldError) -> ProblemField {
    ProblemField {
        pointer: e.pointer,
        message: e.message,
    }
}

impl IntoResponse for Problem {
    fn into_response(self) -> Response {
        let status = StatusCode::from_u16(self.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
        let body = serde_json::to_vec(&self).unwrap_or_default();
        (
            status,
            [(header::CONTENT_TYPE, "application/problem+json")],
            body,
        )
            .into_response()
    }
}

/// A handler's failure: a problem, or a ready response (503 with its header).
pub enum Failure {
    /// A problem document.
    Problem(Problem),
    /// A complete response.
    Response(Response),
}

impl From<Problem> for Failure {
    fn from(p: Problem) -> Self {
        Failure::Problem(p)
    }
}

impl IntoResponse for Failure {
    fn into_response(self) -> Response {
        match self {
            Failure::Problem(p) => p.into_response(),
            Failure::Response(r) => r,
        }
    }
}

/// Reads a JSON document body: 415 unless `application/json`, 413 over the limit, 400 unless
/// UTF-8 JSON, 422 unless a valid `T` (every field error named).
pub(crate) fn document<T: serde::de::DeserializeOwned + eom_core::parse::Checked>(
    headers: &HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<T, Problem> {
    let json = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.split(';').next())
        .map(|v| v.trim().eq_ignore_ascii_case("application/json"))
        .unwrap_or(false);
    if !json {
        return Err(Problem::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported-media-type",
            "The body must be JSON",
            "send the document with content-type: application/json",
        ));
    }
    let body = body.map_err(|rejection| {
        let status = rejection.status();
        if status == StatusCode::PAYLOAD_TOO_LARGE {
            Problem::new(
                status,
                "too-large",
                "The body is over the size limit",
                rejection.body_text(),
            )
        } else {
            Problem::new(
                status,
                "bad-body",
                "The body could not be read",
                rejection.body_text(),
            )
        }
    })?;
    let text = std::str::from_utf8(&body).map_err(|e| {
        Problem::new(
            StatusCode::BAD_REQUEST,
            "malformed-json",
            "The body is not JSON",
            format!("not UTF-8: {e}"),
        )
    })?;
    if let Err(e) = serde_json::from_str::<serde::de::IgnoredAny>(text) {
        return Err(Problem::new(
            StatusCode::BAD_REQUEST,
            "malformed-json",
            "The body is not JSON",
            e.to_string(),
        ));
    }
    parse_document(text).map_err(Problem::invalid)
}

/// Decrements the admission count when a job is done (or abandoned before it started, or its
/// worker unwound from a panic).
struct Admission(AppState);

impl Drop for Admission {
    fn drop(&mut self) {
        self.0.0.admitted.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Counts a worker busy while it lives: released when the job returns and when it panics.
struct Busy(AppState);

impl Busy {
    fn start(state: AppState) -> Self {
        state.0.busy.fetch_add(1, Ordering::SeqCst);
        Busy(state)
    }
}

impl Drop for Busy {
    fn drop(&mut self) {
        self.0.0.busy.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Runs a CPU job on the blocking pool under the admission bound and the deadline.
async fn run_job<T, F>(state: &AppState, job: F) -> Result<T, Failure>
where
    T: Send + 'static,
    F: FnOnce(&AtomicBool) -> T + Send + 'static,
{
    let config = state.0.config;
    let seconds = config.limits.deadline_seconds;
    let deadline = tokio::time::Instant::now() + Duration::from_secs_f64(seconds);
    let capacity = config.workers.max(1) + config.queue;
    if state.0.admitted.fetch_add(1, Ordering::SeqCst) >= capacity {
        state.0.admitted.fetch_sub(1, Ordering::SeqCst);
        return Err(Failure::Response(Problem::busy(1)));
    }
    let admission = Admission(state.clone());
    let permit =
        match tokio::time::timeout_at(deadline, state.0.workers.clone().acquire_owned()).await {
            Ok(Ok(permit)) => permit,
            Ok(Err(_)) => return Err(Problem::internal().into()),
            Err(_) => return Err(Problem::deadline(seconds).into()),
        };
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = cancel.clone();
    let busy = state.clone();
    let handle = tokio::task::spawn_blocking(move || {
        // Guards, so that a panicking job still gives back its worker, its permit and its
        // place in the queue (they drop as the worker unwinds).
        let _busy = Busy::start(busy);
        let _permit = permit;
        let _admission = admission;
        job(&flag)
    });
    match tokio::time::timeout_at(deadline, handle).await {
        Ok(Ok(out)) => Ok(out),
        Ok(Err(e)) => {
            tracing::error!(error = %e, "a job panicked");
            Err(Problem::internal().into())
        }
        Err(_) => {
            cancel.store(true, Ordering::SeqCst);
            tracing::warn!(seconds, "deadline passed: job cancelled");
            Err(Problem::deadline(seconds).into())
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

pub(crate) fn check_scenario_limits(
    scenario: &Scenario,
    limits: &Limits,
    prefix: &str,
) -> Result<(), Problem> {
    if scenario.duration.is_finite() && scenario.duration > limits.max_duration {
        return Err(Problem::limit(
            &format!("{prefix}/duration"),
            format!(
                "at most {} s of simulated time per request",
                limits.max_duration
            ),
        ));
    }
    if scenario.duration.is_finite()
        && scenario.output_interval.is_finite()
        && scenario.output_interval > 0.0
        && eom_core::scenario::sample_count(scenario.duration, scenario.output_interval)
            > limits.max_samples
    {
        return Err(Problem::limit(
            &format!("{prefix}/output_interval"),
            format!("at most {} samples per result", limits.max_samples),
        ));
    }
    if let Some(steps) = scenario.integrator.as_ref().and_then(|i| i.max_steps)
        && steps > limits.max_steps
    {
        return Err(Problem::limit(
            &format!("{prefix}/integrator/max_steps"),
            format!("at most {} steps per integration", limits.max_steps),
        ));
    }
    Ok(())
}

/// Refuses a request whose results would not fit the work budget, from the document alone:
/// `held` whole results held at once while it runs, `returned` rendered into the answer.
pub(crate) fn check_budget(
    scenario: &Scenario,
    held: f64,
    returned: f64,
    limits: &Limits,
    pointer: &str,
) -> Result<(), Problem> {
    let (d, dt) = (scenario.duration, scenario.output_interval);
    if !(d.is_finite() && dt.is_finite() && d > 0.0 && dt > 0.0) {
        return Ok(()); // validation names these fields
    }
    let samples = eom_core::scenario::sample_count(d, dt);
    // A tank's modes are modes too, and each tank adds its track: liquid, depth, and per mode
    // its mass and frequency (2 + 2m numbers a sample).
    let tank_modes: usize = scenario.tanks.iter().map(|t| t.modes.min(64)).sum();
    let modes = scenario.slosh.len() + tank_modes;
    let tank_numbers = (2 * scenario.tanks.len() + 2 * tank_modes) as f64;
    // Rendered: ~24 bytes a number in JSON, 22 + 10N numbers a sample (and the tanks').
    let rendered = returned * samples as f64 * ((22 + 10 * modes) as f64 + tank_numbers) * 24.0;
    let bytes = (eom_core::simulate::result_bytes(modes, samples) as f64
        + tank_numbers * samples as f64 * 8.0)
        * held
        + rendered;
    if bytes > limits.max_result_bytes as f64 {
        let mib = |b: f64| b / (1u64 << 20) as f64;
        return Err(Problem::limit(
            pointer,
            format!(
                "the request would hold about {:.0} MiB of results ({samples} samples × {modes} modes, {held} results at once, {returned} returned), over the work budget of {:.0} MiB (--max-result-bytes)",
                mib(bytes),
                mib(limits.max_result_bytes as f64)
            ),
        ));
    }
    Ok(())
}

/// Caps a validated system's step budget at the service's.
fn cap_steps(system: &mut eom_core::scenario::System, limits: &Limits) {
    system.settings.max_steps = system.settings.max_steps.min(limits.max_steps);
}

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
async fn simulate_handler(
    State(state): State<AppState>,
    format: Result<Query<FormatQuery>, axum::extract::rejection::QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, Failure> {
    let format = format_query(format, "json, csv or svg")?;
    let limits = state.0.config.limits;
    let scenario: Scenario = document(&headers, body)?;
    check_scenario_limits(&scenario, &limits, "")?;
    check_budget(&scenario, 1.0, 1.0, &limits, "/output_interval")?;
    let name = scenario.name.clone();
    let seconds = limits.deadline_seconds;
    // Validation (which builds a scenario's tank tables) and rendering run inside the job:
    // under the same worker, permit and deadline, off the async threads.
    let rendered = run_job(&state, move |cancel| {
        let mut system = scenario.validate()?;
        cap_steps(&mut system, &limits);
        let mut result = simulate(&system, Some(cancel))?;
        result.name = name;
        Ok::<_, SimulationError>(match format.format {
            OutputFormat::Json => Ok((
                serde_json::to_vec(&result).unwrap_or_default(),
                "application/json",
            )),
            OutputFormat::Csv => Ok((result.to_csv().into_bytes(), "text/csv; charset=utf-8")),
            OutputFormat::Svg => {
                let label = result.name.clone().unwrap_or_else(|| "result".into());
                crate::history::history_svg(
                    &[(label.as_str(), &result)],
                    crate::history::Style::Magnitudes,
                )
                .map(|s| (s.into_bytes(), SVG))
            }
        })
    })
    .await?;
    let (body, content_type) = rendered
        .map_err(|e| match e {
            SimulationError::Invalid(e) => Problem::invalid(e),
            SimulationError::Solve(e) => Problem::solve(&e, seconds),
        })?
        .map_err(Problem::plot_failed)?;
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
async fn compare_handler(
    State(state): State<AppState>,
    format: Result<Query<AnswerFormatQuery>, axum::extract::rejection::QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, Failure> {
    let format = format_query(format, "json or svg")?.format;
    let limits = state.0.config.limits;
    let mut doc: CompareDocument = document(&headers, body)?;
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
        )
        .into());
    }
    check_scenario_limits(&doc.scenario, &limits, "/scenario")?;
    let returned = match format {
        AnswerFormat::Json => doc.results_held() - 2.0,
        AnswerFormat::Svg => 0.0,
    };
    check_budget(
        &doc.scenario,
        doc.results_held(),
        returned,
        &limits,
        "/scenario/output_interval",
    )?;
    doc.validate().map_err(Problem::invalid)?;
    // Cap every variant's step budget: the service's limit applies to each run.
    let integrator = doc.scenario.integrator.get_or_insert_with(Default::default);
    integrator.max_steps = Some(
        integrator
            .max_steps
            .unwrap_or(limits.max_steps)
            .min(limits.max_steps),
    );
    let seconds = limits.deadline_seconds;
    let answer = run_job(&state, move |cancel| {
        compare::compare(&doc, Some(cancel)).map(|a| {
            rendered(format, &a, |a| {
                crate::history::compare_svg(a, crate::history::Style::Magnitudes)
            })
        })
    })
    .await?;
    let (body, content_type) = answer
        .map_err(|e| match e {
            CompareError::Invalid(e) => Problem::invalid(e),
            CompareError::Simulation { label, error } => match error {
                SimulationError::Invalid(e) => Problem::invalid(e),
                SimulationError::Solve(e) => {
                    let mut p = Problem::solve(&e, seconds);
                    p.detail = format!("variant `{label}`: {}", p.detail);
                    p
                }
            },
        })?
        .map_err(Problem::plot_failed)?;
    Ok(([(header::CONTENT_TYPE, content_type)], body).into_response())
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
async fn danger_zone_handler(
    State(state): State<AppState>,
    format: Result<Query<AnswerFormatQuery>, axum::extract::rejection::QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, Failure> {
    let format = format_query(format, "json or svg")?.format;
    let limits = state.0.config.limits;
    let doc: DangerZoneDocument = document(&headers, body)?;
    if let Some(points) = doc.sweep.and_then(|s| s.points)
        && points > limits.max_sweep_points
    {
        return Err(Problem::limit(
            "/sweep/points",
            format!(
                "at most {} sweep points per request",
                limits.max_sweep_points
            ),
        )
        .into());
    }
    let seconds = limits.deadline_seconds;
    // Validation (a scenario's tank tables) runs inside the job, off the async threads.
    let answer = run_job(&state, move |cancel| {
        let a = danger::run(&doc, Some(cancel))?;
        Ok(rendered(format, &a, crate::plot::danger_zone_svg))
    })
    .await?;
    let (body, content_type) = answer
        .map_err(|e| match e {
            DangerZoneError::Invalid(e) => Problem::invalid(e),
            DangerZoneError::Cancelled => Problem::deadline(seconds),
            other => Problem::analysis_failed(other),
        })?
        .map_err(Problem::plot_failed)?;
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
async fn tank_handler(
    State(state): State<AppState>,
    format: Result<Query<AnswerFormatQuery>, axum::extract::rejection::QueryRejection>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, Failure> {
    let format = format_query(format, "json or svg")?.format;
    let doc: TankDocument = document(&headers, body)?;
    let seconds = state.0.config.limits.deadline_seconds;
    let answer = run_job(&state, move |cancel| {
        doc.run(Some(cancel)).map(|a| {
            rendered(format, &a, |a| {
                crate::tank_plot::tank_svg(a, "slosh parameters against fill")
            })
        })
    })
    .await?;
    let (body, content_type) = answer
        .map_err(|e| match e {
            TankError::Invalid(e) => Problem::invalid(e),
            TankError::Cancelled => Problem::deadline(seconds),
            other => Problem::analysis_failed(other),
        })?
        .map_err(Problem::plot_failed)?;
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
async fn terms_handler() -> Json<TermsAnswer> {
    Json(TermsAnswer {
        model: slosh::MODEL_NAME,
        terms: slosh::TERMS.to_vec(),
    })
}

/// The compile-time model variants.
#[utoipa::path(get, path = "/v1/models", tag = "slosh", operation_id = "models",
    responses((status = 200, description = "The compile-time variants", body = ModelsAnswer)))]
async fn models_handler() -> Json<ModelsAnswer> {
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
async fn health_handler(State(state): State<AppState>) -> Json<Health> {
    Json(Health {
        status: "ok".into(),
        busy: state.busy(),
        workers: state.0.config.workers,
        jobs: state.jobs().len(),
        limits: state.0.config.limits,
    })
}

/// The OpenAPI document of the service.
#[derive(OpenApi)]
#[openapi(
    info(
        title = "slosh",
        description = "Full nonlinear propellant-slosh dynamics of a lunar lander: simulate, compare, danger zone, tank parameters, Monte Carlo campaigns (as jobs)."
    ),
    paths(
        simulate_handler,
        compare_handler,
        danger_zone_handler,
        tank_handler,
        crate::jobs::start,
        crate::jobs::status,
        crate::jobs::cancel,
        terms_handler,
        models_handler,
        health_handler,
        crate::web::examples_handler,
        crate::web::example_handler
    ),
    components(schemas(
        Problem,
        ProblemField,
        Limits,
        OutputFormat,
        AnswerFormat,
        crate::jobs::JobStatus
    ))
)]
pub struct ApiDoc;

async fn openapi_handler() -> Response {
    (
        [(header::CONTENT_TYPE, "application/json")],
        crate::openapi::document().to_string(),
    )
        .into_response()
}

async fn not_found(request: Request) -> Problem {
    Problem::new(
        StatusCode::NOT_FOUND,
        "not-found",
        "No such resource",
        format!("{} is not a route of this service", request.uri().path()),
    )
}

async fn method_not_allowed(request: Request) -> Problem {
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

fn panic_response(_: Box<dyn std::any::Any + Send + 'static>) -> Response {
    tracing::error!("a handler panicked");
    Problem::internal().into_response()
}

/// Request ids `1`, `2`, … per process (returned as `x-request-id`; a client's own is kept).
#[derive(Clone, Default)]
struct Counter(Arc<AtomicU64>);

impl MakeRequestId for Counter {
    fn make_request_id<B>(&mut self, _: &axum::http::Request<B>) -> Option<RequestId> {
        let n = self.0.fetch_add(1, Ordering::Relaxed) + 1;
        HeaderValue::from_str(&n.to_string())
            .ok()
            .map(RequestId::new)
    }
}

/// The service's router.
pub fn app(state: AppState) -> Router {
    app_with(state, Router::new())
}

/// The service's router with extra routes under the same layers (limits, panic catching,
/// request ids, tracing) — for tests that need a route the service does not have.
#[doc(hidden)]
pub fn app_with(state: AppState, extra: Router<AppState>) -> Router {
    let body_limit = state.0.config.limits.body_bytes;
    let trace = TraceLayer::new_for_http()
        .make_span_with(|request: &axum::http::Request<_>| {
            let id = request
                .headers()
                .get("x-request-id")
                .and_then(|v| v.to_str().ok())
                .unwrap_or("-");
            tracing::info_span!("request", id = %id, method = %request.method(), path = %request.uri().path())
        })
        .on_request(())
        .on_response(|response: &Response, latency: Duration, _span: &tracing::Span| {
            tracing::info!(status = response.status().as_u16(), latency_ms = latency.as_secs_f64() * 1e3, "answered");
        });
    Router::new()
        .route("/v1/simulate", post(simulate_handler))
        .route("/v1/compare", post(compare_handler))
        .route("/v1/danger-zone", post(danger_zone_handler))
        .route("/v1/tank", post(tank_handler))
        .route("/v1/monte-carlo", post(crate::jobs::start))
        .route(
            "/v1/monte-carlo/{id}",
            get(crate::jobs::status).delete(crate::jobs::cancel),
        )
        .route("/v1/terms", get(terms_handler))
        .route("/v1/models", get(models_handler))
        .route("/openapi.json", get(openapi_handler))
        .route("/healthz", get(health_handler))
        .merge(crate::web::routes())
        .merge(extra)
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(DefaultBodyLimit::max(body_limit))
        .layer(CatchPanicLayer::custom(panic_response))
        .layer(trace)
        .layer(PropagateRequestIdLayer::x_request_id())
        .layer(SetRequestIdLayer::x_request_id(Counter::default()))
        .with_state(state)
}

/// Serves `app` on `listener` until `shutdown` completes, then finishes the requests in flight.
pub async fn serve(
    listener: tokio::net::TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let started = Instant::now();
    axum::serve(listener, app(state))
        .with_graceful_shutdown(shutdown)
        .await?;
    tracing::info!(uptime_s = started.elapsed().as_secs_f64(), "stopped");
    Ok(())
}

/// Completes on SIGINT or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = terminate => {},
    }
    tracing::info!("shutdown signal: finishing requests in flight");
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A job that panics inside its worker gives back everything it held: the busy count, its
    /// worker permit and its admission, so the service does not lose capacity to panics.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_job_that_panics_in_its_worker_releases_its_worker_and_its_place() {
        let state = AppState::new(Config {
            workers: 1,
            queue: 0,
            limits: Limits::default(),
        });
        for _ in 0..3 {
            let out = run_job(&state, |_| -> u32 {
                panic!("a job that fails inside the worker")
            })
            .await;
            assert!(matches!(out, Err(Failure::Problem(p)) if p.status == 500));
            assert_eq!(state.busy(), 0, "busy count leaked");
            assert_eq!(
                state.0.admitted.load(Ordering::SeqCst),
                0,
                "admission leaked"
            );
            assert_eq!(
                state.0.workers.available_permits(),
                1,
                "worker permit leaked"
            );
        }
        // With one worker and no queue, a leak would make this a 503.
        let out = run_job(&state, |_| 7u32).await;
        assert!(matches!(out, Ok(7)));
    }
}
