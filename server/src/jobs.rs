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

use crate::service::{AppState, Failure, Problem};
use axum::Json;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use eom_core::campaign::{CampaignAnswer, CampaignDocument};
use eom_core::scenario::Scenario;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::Semaphore;
use utoipa::ToSchema;

/// Where a job is.
#[derive(Clone, Debug)]
enum Phase {
    Queued,
    Running,
    Done(Arc<CampaignAnswer>),
    Failed(String),
    Cancelled,
}

/// One campaign job.
struct Job {
    id: u64,
    runs: usize,
    completed: AtomicUsize,
    cancel: AtomicBool,
    created: Instant,
    /// The phase, and when it finished (for the expiry).
    phase: Mutex<(Phase, Option<Instant>)>,
}

impl Job {
    fn set(&self, phase: Phase) {
        let finished = !matches!(phase, Phase::Queued | Phase::Running);
        let mut p = self.phase.lock().unwrap_or_else(|e| e.into_inner());
        // A job cancelled or past its deadline stays so when its runs return.
        if matches!(p.0, Phase::Cancelled | Phase::Failed(_)) {
            return;
        }
        *p = (phase, finished.then(Instant::now));
    }

    fn status(&self, ttl: f64) -> JobStatus {
        let (phase, finished) = self.phase.lock().unwrap_or_else(|e| e.into_inner()).clone();
        let (status, answer, error) = match phase {
            Phase::Queued => ("queued", None, None),
            Phase::Running => ("running", None, None),
            Phase::Done(a) => ("done", Some((*a).clone()), None),
            Phase::Failed(e) => ("failed", None, Some(e)),
            Phase::Cancelled => ("cancelled", None, None),
        };
        JobStatus {
            id: self.id.to_string(),
            url: url(self.id),
            status: status.into(),
            runs: self.runs,
            completed: self.completed.load(Ordering::Relaxed),
            elapsed_seconds: self.created.elapsed().as_secs_f64(),
            expires_in_seconds: finished.map(|f| (ttl - f.elapsed().as_secs_f64()).max(0.0)),
            error,
            answer,
        }
    }

    fn expired(&self, ttl: f64) -> bool {
        let p = self.phase.lock().unwrap_or_else(|e| e.into_inner());
        p.1.is_some_and(|f| f.elapsed().as_secs_f64() > ttl)
    }
}

/// The service's campaign jobs.
pub struct Store {
    jobs: Mutex<HashMap<u64, Arc<Job>>>,
    next: AtomicU64,
    /// One campaign computes at a time (it uses every core).
    runner: Arc<Semaphore>,
}

impl Default for Store {
    fn default() -> Self {
        Store {
            jobs: Mutex::new(HashMap::new()),
            next: AtomicU64::new(1),
            runner: Arc::new(Semaphore::new(1)),
        }
    }
}

impl Store {
    /// Jobs kept now (queued, running, finished and not expired).
    pub fn len(&self) -> usize {
        self.jobs.lock().unwrap_or_else(|e| e.into_inner()).len()
    }

    /// Whether no job is kept.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Forgets the finished jobs older than `ttl` seconds.
    fn purge(&self, ttl: f64) {
        self.jobs
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .retain(|_, j| !j.expired(ttl));
    }

    /// The job of an id from a URL, taken out of the store when `remove`; 404 if none.
    fn find(&self, id: &str, remove: bool) -> Result<Arc<Job>, Problem> {
        let mut jobs = self.jobs.lock().unwrap_or_else(|e| e.into_inner());
        let n: Option<u64> = id.parse().ok();
        let job = match n {
            Some(n) if remove => jobs.remove(&n),
            Some(n) => jobs.get(&n).cloned(),
            None => None,
        };
        job.ok_or_else(|| unknown(id))
    }
}

fn url(id: u64) -> String {
    format!("/v1/monte-carlo/{id}")
}

/// A job's status, and its answer once done.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct JobStatus {
    /// The job's id.
    pub id: String,
    /// Its URL (`GET` it, `DELETE` it).
    pub url: String,
    /// `queued`, `running`, `done`, `failed` or `cancelled`.
    pub status: String,
    /// Runs of the campaign.
    pub runs: usize,
    /// Runs finished so far.
    pub completed: usize,
    /// Seconds since it was accepted.
    pub elapsed_seconds: f64,
    /// Once finished: seconds until it is forgotten.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expires_in_seconds: Option<f64>,
    /// Why it failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The campaign's answer, once done.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub answer: Option<CampaignAnswer>,
}

fn unknown(id: &str) -> Problem {
    Problem::new(
        StatusCode::NOT_FOUND,
        "no-such-job",
        "No such job",
        format!("there is no job {id}: it never existed, was deleted, or expired"),
    )
}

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
    crate::service::check_scenario_limits(&scenario, &limits, "/scenario")?;
    // Each thread of the pool holds one run's result at a time.
    let threads = rayon::current_num_threads() as f64;
    crate::service::check_budget(
        &scenario,
        threads,
        0.0,
        &limits,
        "/scenario/output_interval",
    )?;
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
    Ok(())
}

/// Start a Monte Carlo campaign.
#[utoipa::path(
    post, path = "/v1/monte-carlo", tag = "slosh", operation_id = "start_campaign",
    request_body(content = CampaignDocument, content_type = "application/json", description = "A campaign document (docs/campaigns.md)"),
    responses(
        (status = 202, description = "Accepted: the job's status, its URL in `Location`", body = JobStatus),
        crate::service::DocumentProblems,
    )
)]
pub async fn start(
    State(state): State<AppState>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, Failure> {
    // Validation builds a scenario's tank tables: off the async threads.
    let doc = tokio::task::spawn_blocking(move || {
        let doc = crate::service::document::<CampaignDocument>(&headers, body)?;
        doc.validate().map_err(Problem::invalid)?;
        Ok::<_, Problem>(doc)
    })
    .await
    .map_err(|_| Problem::internal())??;
    check_campaign(&doc, &state)?;
    let limits = state.config().limits;
    let store = state.jobs();
    store.purge(limits.job_ttl_seconds);
    let job = {
        let mut jobs = store.jobs.lock().unwrap_or_else(|e| e.into_inner());
        if jobs.len() >= limits.max_jobs {
            return Err(Failure::Response(Problem::busy_jobs(limits.max_jobs)));
        }
        let id = store.next.fetch_add(1, Ordering::Relaxed);
        let job = Arc::new(Job {
            id,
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
                job.set(Phase::Done(Arc::new(doc.answer(runs))));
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

/// A campaign job's status and progress, then its answer.
#[utoipa::path(
    get, path = "/v1/monte-carlo/{id}", tag = "slosh", operation_id = "campaign_status",
    params(("id" = String, Path, description = "The job's id")),
    responses(
        (status = 200, description = "The job's status (with the answer once done)", body = JobStatus),
        (status = 404, description = "No such job (never, deleted or expired)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn status(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<JobStatus>, Problem> {
    let ttl = state.config().limits.job_ttl_seconds;
    state.jobs().purge(ttl);
    let job = state.jobs().find(&id, false)?;
    Ok(Json(job.status(ttl)))
}

/// Cancel a campaign job (its runs stop) and forget it.
#[utoipa::path(
    delete, path = "/v1/monte-carlo/{id}", tag = "slosh", operation_id = "cancel_campaign",
    params(("id" = String, Path, description = "The job's id")),
    responses(
        (status = 200, description = "Cancelled (or, if it had finished, forgotten): its last status", body = JobStatus),
        (status = 404, description = "No such job", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn cancel(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<JobStatus>, Problem> {
    let ttl = state.config().limits.job_ttl_seconds;
    let job = state.jobs().find(&id, true)?;
    job.cancel.store(true, Ordering::SeqCst);
    let unfinished = {
        let p = job.phase.lock().unwrap_or_else(|e| e.into_inner());
        matches!(p.0, Phase::Queued | Phase::Running)
    };
    if unfinished {
        job.set(Phase::Cancelled);
    }
    Ok(Json(job.status(ttl)))
}
