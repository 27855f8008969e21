//! Campaigns as jobs: `POST /v1/monte-carlo` answers 202 with the job's URL, `GET` on it gives
//! the status and progress and then the answer, `DELETE` cancels it (its runs stop) and forgets
//! it.
//!
//! Bounded: at most `max_jobs` jobs are kept (queued, running, or finished and not yet
//! expired; beyond, 503 with `Retry-After`), each of at most `max_campaign_runs` runs whose
//! scenario passes the per-request limits; one campaign computes at a time, on every core
//! (rayon), the others wait their turn in order. A running campaign past
//! `campaign_deadline_seconds` is cancelled and reported failed; a finished job is forgotten
//! `job_ttl_seconds` after it finished. Every limit is in `/healthz`.

use super::admission::{check_budget, check_scenario_limits, json_body, not_built, parse, run_job};
use super::problem::{HandlerError, Problem};
use super::state::AppState;
use super::store::*;
use super::tokens::Owner;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::{Extension, Json};
use eom_core::analysis::campaign::CampaignDocument;
use eom_core::document::scenario::Scenario;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The per-run limits a campaign's scenario must meet, and the campaign's own.
fn check_campaign(doc: &CampaignDocument, state: &AppState) -> Result<(), Problem> {
    let limits = state.config().limits;
    if doc.runs > limits.max_campaign_runs {
        return Err(Problem::limit(
            "/runs",
            format!(
                "at most {} runs per campaign (--max-campaign-runs)",
                limits.max_campaign_runs
            ),
        ));
    }
    let scenario: Scenario = serde_json::from_value(doc.scenario.clone())
        .map_err(|e| Problem::limit("/scenario", format!("not a scenario: {e}")))?;
    check_scenario_limits(&scenario, &limits, "/scenario")?;
    // Each thread of the pool holds one run's result at a time.
    let threads = rayon::current_num_threads() as f64;
    check_budget(
        &scenario,
        threads,
        0.0,
        &limits,
        "/scenario/output_interval",
    )?;
    // A run's stability metrics cost one slice: its grid under the route's own bound.
    let stability = doc.output.as_ref().and_then(|o| o.stability);
    if let Some(points) = stability.and_then(|s| s.frequencies).map(|g| g.points)
        && points > limits.max_stability_points
    {
        return Err(Problem::limit(
            "/output/stability/frequencies/points",
            format!(
                "at most {} frequencies a run (--max-stability-points)",
                limits.max_stability_points
            ),
        ));
    }
    let envelope_bytes = doc.envelope_values().saturating_mul(8);
    if envelope_bytes > u128::from(limits.max_result_bytes) {
        return Err(Problem::limit(
            "/output/envelopes",
            format!(
                "the envelopes would keep {envelope_bytes} bytes, over the work budget of {} (--max-result-bytes)",
                limits.max_result_bytes
            ),
        ));
    }
    let held = doc.memory_estimate();
    if held > u128::from(limits.max_result_bytes) {
        return Err(Problem::limit(
            "/runs",
            format!(
                "the campaign would hold about {held} bytes until its answer (runs × (metrics + inputs listed) + envelopes), over the work budget of {} (--max-result-bytes): fewer runs, \"output\": {{\"runs\": false}}, or shards",
                limits.max_result_bytes
            ),
        ));
    }
    Ok(())
}

/// Start a Monte Carlo campaign.
#[utoipa::path(
    post, path = "/v1/monte-carlo", tag = "slosh", operation_id = "start_campaign",
    request_body(content = CampaignDocument, content_type = "application/json", description = "A campaign document (docs/campaigns.md)"),
    responses(
        (status = 202, description = "Accepted: the job's status, its URL in `Location`", body = JobStatus),
        super::problem::DocumentProblems,
    )
)]
pub async fn start(
    State(state): State<AppState>,
    owner: Option<Extension<Owner>>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, HandlerError> {
    let body = json_body(&headers, body)?;
    let limits = state.config().limits;
    // Reading the document and validating it (which builds a scenario's tank tables) are a
    // request's work like any other: in a worker, under the deadline.
    let checked = state.clone();
    let doc = run_job(&state, move |cancel| {
        let doc: CampaignDocument = parse(&body)?;
        doc.validate_until(Some(cancel))
            .map_err(|e| not_built(e, limits.deadline_seconds))?;
        doc.refuse_histories(
            "the service keeps no per-run time histories: run the campaign with `slosh monte-carlo FILE --histories FILE.parquet`, or ask for envelopes (output.envelopes)",
        )
        .map_err(Problem::invalid)?;
        check_campaign(&doc, &checked)?;
        Ok::<_, Problem>(doc)
    })
    .await??;
    let store = state.jobs();
    store.purge(limits.job_ttl_seconds);
    let job = {
        let mut jobs = store.jobs.lock().unwrap_or_else(|e| e.into_inner());
        if jobs.len() >= limits.max_jobs {
            return Err(HandlerError::Response(Problem::busy_jobs(limits.max_jobs)));
        }
        let owner = owner.map(|Extension(o)| o);
        if owner.is_some()
            && jobs.values().filter(|j| j.owner == owner).count() >= limits.max_jobs_per_token
        {
            let mut busy = Problem::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "busy",
                "This token keeps as many campaign jobs as it may",
                format!(
                    "this token has {} campaign jobs kept, its most (--max-jobs-per-token): wait for one to finish and expire, or DELETE one",
                    limits.max_jobs_per_token
                ),
            )
            .into_response();
            busy.headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from(30u64));
            return Err(HandlerError::Response(busy));
        }
        let id = JobId::new(store.instance).map_err(|e| {
            tracing::error!(error = %e, "no random source for a job id");
            Problem::internal()
        })?;
        let job = Arc::new(Job {
            id,
            owner,
            runs: doc.runs,
            completed: AtomicUsize::new(0),
            cancel: AtomicBool::new(false),
            created: Instant::now(),
            phase: Mutex::new((Phase::Queued, None)),
        });
        jobs.insert(id, job.clone());
        job
    };
    let runner = store.runner.clone();
    let running = job.clone();
    tokio::spawn(async move {
        let Ok(permit) = runner.acquire_owned().await else {
            return;
        };
        if running.cancel.load(Ordering::SeqCst) {
            return;
        }
        running.set(Phase::Running);
        let worker = running.clone();
        let handle = tokio::task::spawn_blocking(move || {
            // The permit goes with the work: the next campaign starts when these runs stop.
            let _permit = permit;
            let job = &worker;
            let runs = doc.run_range_until(
                0..doc.runs,
                &|| {
                    job.completed.fetch_add(1, Ordering::Relaxed);
                },
                Some(&job.cancel),
            );
            if job.cancel.load(Ordering::SeqCst) {
                job.set(Phase::Cancelled);
            } else {
                let mut table = Vec::new();
                let columns = eom_core::analysis::campaign::table::runs_table(&runs);
                if let Err(e) = crate::render::table::write_parquet(&mut table, &columns) {
                    tracing::error!(error = %e, "a campaign's table could not be written");
                    table.clear();
                }
                let answer = serde_json::to_vec(&doc.answer(runs)).unwrap_or_default();
                job.set(Phase::Done {
                    answer: Bytes::from(answer),
                    table: Bytes::from(table),
                });
            }
        });
        let deadline = Duration::from_secs_f64(limits.campaign_deadline_seconds);
        match tokio::time::timeout(deadline, handle).await {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                tracing::error!(error = %e, "a campaign panicked");
                running.set(Phase::Failed(
                    "the campaign failed inside the service; it has been logged".into(),
                ));
            }
            Err(_) => {
                running.set(Phase::Failed(format!(
                    "the campaign did not finish within {} s (--campaign-deadline) and was stopped",
                    limits.campaign_deadline_seconds
                )));
                running.cancel.store(true, Ordering::SeqCst);
            }
        }
    });
    let status = job.status(limits.job_ttl_seconds);
    let mut response = (StatusCode::ACCEPTED, Json(&status)).into_response();
    if let Ok(v) = HeaderValue::from_str(&status.url) {
        response.headers_mut().insert(header::LOCATION, v);
    }
    Ok(response)
}

/// How long a status request may wait for its job to finish (`?wait=S`).
#[derive(Clone, Copy, Debug, Default, serde::Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct StatusQuery {
    /// Seconds to wait for a queued or running job to finish before answering its status (0 to
    /// 10; default 0): one request instead of polling.
    #[serde(default)]
    #[param(minimum = 0.0, maximum = 10.0)]
    pub wait: Option<f64>,
}

/// Most seconds a status request waits (`?wait`).
pub const MAX_STATUS_WAIT: f64 = 10.0;

/// A campaign job's status and progress, then its answer.
#[utoipa::path(
    get, path = "/v1/monte-carlo/{id}", tag = "slosh", operation_id = "campaign_status",
    params(("id" = String, Path, description = "The job's id"), StatusQuery),
    responses(
        (status = 200, description = "The job's status (with the answer once done)", body = JobStatus),
        (status = 400, description = "`?wait` is not a number of seconds from 0 to 10", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such job (never, deleted or expired), or not a job id", body = Problem, content_type = "application/problem+json"),
        (status = 410, description = "The job of a service process that has stopped", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn status(
    State(state): State<AppState>,
    owner: Option<Extension<Owner>>,
    Path(id): Path<String>,
    query: Result<axum::extract::Query<StatusQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Response, Problem> {
    let bad = |detail: String| {
        let mut p = Problem::new(
            StatusCode::BAD_REQUEST,
            "bad-query",
            "The query string is not valid",
            detail,
        );
        p.errors.push(eom_core::document::problems::FieldError {
            pointer: "?wait".into(),
            message: format!("must be a number of seconds from 0 to {MAX_STATUS_WAIT}"),
        });
        p
    };
    let wait = match query {
        Ok(axum::extract::Query(q)) => q.wait.unwrap_or(0.0),
        Err(e) => return Err(bad(e.body_text())),
    };
    if !(0.0..=MAX_STATUS_WAIT).contains(&wait) {
        return Err(bad(format!("?wait={wait} is out of range")));
    }
    let ttl = state.config().limits.job_ttl_seconds;
    state.jobs().purge(ttl);
    let job = state.jobs().find(&id, owner.map(|Extension(o)| o), false)?;
    let until = Instant::now() + Duration::from_secs_f64(wait);
    while job.unfinished() && Instant::now() < until {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    Ok(job.answer(ttl))
}

/// `owner`'s finished job `id`: its answer (JSON) and per-run table (Parquet), or the 404,
/// 409 or 410 saying why not.
fn finished(
    state: &AppState,
    owner: Option<Extension<Owner>>,
    id: &str,
) -> Result<(Bytes, Bytes), Problem> {
    state.jobs().purge(state.config().limits.job_ttl_seconds);
    let job = state.jobs().find(id, owner.map(|Extension(o)| o), false)?;
    job.done()
}

/// A finished campaign job's answer drawn: each envelope's band over time and each metric's
/// histogram, what `slosh monte-carlo --plot` draws.
#[utoipa::path(
    get, path = "/v1/monte-carlo/{id}/figure.svg", tag = "slosh", operation_id = "campaign_figure",
    params(("id" = String, Path, description = "The job's id")),
    responses(
        (status = 200, description = "The campaign drawn", body = String, content_type = "image/svg+xml"),
        (status = 404, description = "No such job (never, deleted or expired), or not a job id", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The job is not done (queued, running, failed or cancelled)", body = Problem, content_type = "application/problem+json"),
        (status = 410, description = "The job of a service process that has stopped", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "The campaign has nothing to draw (no envelopes, no metric)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn figure(
    State(state): State<AppState>,
    owner: Option<Extension<Owner>>,
    Path(id): Path<String>,
) -> Result<Response, HandlerError> {
    let (answer, _) = finished(&state, owner, &id)?;
    // Drawing is a request's work like any other: in a worker, under the deadline.
    let svg = run_job(&state, move |_| {
        let answer: eom_core::analysis::campaign::CampaignAnswer =
            serde_json::from_slice(&answer).map_err(|_| Problem::internal())?;
        crate::render::campaign::campaign_svg(&answer, "campaign").map_err(|e| {
            Problem::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "nothing-to-draw",
                "The campaign has nothing to draw",
                e,
            )
        })
    })
    .await??;
    Ok(([(header::CONTENT_TYPE, "image/svg+xml")], svg).into_response())
}

/// A Parquet file, as the OpenAPI document names its bytes (a binary string).
#[derive(utoipa::ToSchema)]
#[schema(value_type = String, format = Binary)]
#[allow(dead_code)] // only its schema is used
pub struct ParquetFile(Vec<u8>);

/// A finished campaign job's per-run table as Apache Parquet: a row per run (index, status,
/// failure, reason, every input the runs keep — all of them when the answer lists the runs —
/// and every metric), the numbers the answer's to the bit (docs/campaigns.md#tables).
#[utoipa::path(
    get, path = "/v1/monte-carlo/{id}/runs.parquet", tag = "slosh", operation_id = "campaign_runs_table",
    params(("id" = String, Path, description = "The job's id")),
    responses(
        (status = 200, description = "The per-run table", body = ParquetFile, content_type = "application/vnd.apache.parquet"),
        (status = 404, description = "No such job (never, deleted or expired), or not a job id", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The job is not done (queued, running, failed or cancelled)", body = Problem, content_type = "application/problem+json"),
        (status = 410, description = "The job of a service process that has stopped", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn runs_table(
    State(state): State<AppState>,
    owner: Option<Extension<Owner>>,
    Path(id): Path<String>,
) -> Result<Response, Problem> {
    let (_, table) = finished(&state, owner, &id)?;
    Ok((
        [
            (header::CONTENT_TYPE, "application/vnd.apache.parquet"),
            (
                header::CONTENT_DISPOSITION,
                "attachment; filename=\"runs.parquet\"",
            ),
        ],
        table,
    )
        .into_response())
}

/// Cancel a campaign job (its runs stop) and forget it.
#[utoipa::path(
    delete, path = "/v1/monte-carlo/{id}", tag = "slosh", operation_id = "cancel_campaign",
    params(("id" = String, Path, description = "The job's id")),
    responses(
        (status = 200, description = "Cancelled (or, if it had finished, forgotten): its last status", body = JobStatus),
        (status = 404, description = "No such job", body = Problem, content_type = "application/problem+json"),
        (status = 410, description = "The job of a service process that has stopped", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn cancel(
    State(state): State<AppState>,
    owner: Option<Extension<Owner>>,
    Path(id): Path<String>,
) -> Result<Response, Problem> {
    let ttl = state.config().limits.job_ttl_seconds;
    let job = state.jobs().find(&id, owner.map(|Extension(o)| o), true)?;
    job.cancel_now();
    Ok(job.answer(ttl))
}
