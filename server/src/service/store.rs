//! The campaign jobs the service keeps: queued, running, or finished and not yet expired, each
//! with its progress, its cancellation flag and, once done, its answer.

use super::problem::Problem;
use axum::http::StatusCode;
use eom_core::analysis::campaign::CampaignAnswer;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tokio::sync::Semaphore;
use utoipa::ToSchema;

/// Where a job is.
#[derive(Clone, Debug)]
pub(crate) enum Phase {
    Queued,
    Running,
    Done(Arc<CampaignAnswer>),
    Failed(String),
    Cancelled,
}

/// One campaign job.
pub(crate) struct Job {
    pub(crate) id: u64,
    pub(crate) runs: usize,
    pub(crate) completed: AtomicUsize,
    pub(crate) cancel: AtomicBool,
    pub(crate) created: Instant,
    /// The phase, and when it finished (for the expiry).
    pub(crate) phase: Mutex<(Phase, Option<Instant>)>,
}

impl Job {
    pub(crate) fn set(&self, phase: Phase) {
        let finished = !matches!(phase, Phase::Queued | Phase::Running);
        let mut p = self.phase.lock().unwrap_or_else(|e| e.into_inner());
        // A job cancelled or past its deadline stays so when its runs return.
        if matches!(p.0, Phase::Cancelled | Phase::Failed(_)) {
            return;
        }
        *p = (phase, finished.then(Instant::now));
    }

    pub(crate) fn status(&self, ttl: f64) -> JobStatus {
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

    pub(crate) fn expired(&self, ttl: f64) -> bool {
        let p = self.phase.lock().unwrap_or_else(|e| e.into_inner());
        p.1.is_some_and(|f| f.elapsed().as_secs_f64() > ttl)
    }
}

/// The service's campaign jobs.
pub struct Store {
    pub(crate) jobs: Mutex<HashMap<u64, Arc<Job>>>,
    pub(crate) next: AtomicU64,
    /// One campaign computes at a time (it uses every core).
    pub(crate) runner: Arc<Semaphore>,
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
    pub(crate) fn purge(&self, ttl: f64) {
        self.jobs
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .retain(|_, j| !j.expired(ttl));
    }

    /// The job of an id from a URL, taken out of the store when `remove`; 404 if none.
    pub(crate) fn find(&self, id: &str, remove: bool) -> Result<Arc<Job>, Problem> {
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

pub(crate) fn url(id: u64) -> String {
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

pub(crate) fn unknown(id: &str) -> Problem {
    Problem::new(
        StatusCode::NOT_FOUND,
        "no-such-job",
        "No such job",
        format!("there is no job {id}: it never existed, was deleted, or expired"),
    )
}
