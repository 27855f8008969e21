//! The campaign jobs the service keeps: queued, running, or finished and not yet expired, each
//! with its progress, its cancellation flag and, once done, its answer.
//!
//! **Ids.** A job's id is the service process's instance (64 random bits drawn at start) and
//! the job's own 128 random bits, `{instance:016x}-{secret:032x}`: it cannot be guessed, so a
//! client reads or cancels only the jobs whose ids it was given, and it is parsed strictly (one
//! spelling per job: `+4` and `04` no longer found job 4). An id of another instance — a job
//! accepted by a process that has since stopped — answers 410 with that reason, not a plain 404.

use super::problem::Problem;
use super::tokens::Owner;
use super::unsent::{Chunked, Shared};
use axum::body::Bytes;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use eom_core::analysis::campaign::CampaignAnswer;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tokio::sync::Semaphore;
use utoipa::ToSchema;

/// Where a job is.
#[derive(Clone, Debug)]
pub(crate) enum Phase {
    Queued,
    Running,
    /// The answer, rendered once as JSON, and the per-run table as Parquet: every `GET` shares
    /// these bytes.
    Done {
        answer: Bytes,
        table: Bytes,
    },
    Failed(String),
    Cancelled,
}

/// A job's id: its process's instance and its own random bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct JobId {
    /// The service process that accepted it.
    pub instance: u64,
    /// The job's own 128 random bits.
    pub secret: u128,
}

impl JobId {
    /// A new id of `instance`, from the operating system's random source.
    pub(crate) fn new(instance: u64) -> Result<Self, getrandom::Error> {
        let mut bytes = [0u8; 16];
        getrandom::fill(&mut bytes)?;
        Ok(JobId {
            instance,
            secret: u128::from_le_bytes(bytes),
        })
    }

    /// The id written as `{instance:016x}-{secret:032x}`, and nothing else (lower-case hex of
    /// exactly those lengths).
    pub fn parse(text: &str) -> Option<Self> {
        let (instance, secret) = text.split_once('-')?;
        let hex = |s: &str, n: usize| {
            s.len() == n
                && s.bytes()
                    .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
        };
        if !(hex(instance, 16) && hex(secret, 32)) {
            return None;
        }
        Some(JobId {
            instance: u64::from_str_radix(instance, 16).ok()?,
            secret: u128::from_str_radix(secret, 16).ok()?,
        })
    }
}

impl std::fmt::Display for JobId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:016x}-{:032x}", self.instance, self.secret)
    }
}

/// One campaign job.
pub(crate) struct Job {
    pub(crate) id: JobId,
    /// The token that made it (with `--token-file`): only it sees the job.
    pub(crate) owner: Option<Owner>,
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
            Phase::Done { .. } => ("done", None, None),
            Phase::Failed(e) => ("failed", None, Some(e)),
            Phase::Cancelled => ("cancelled", None, None),
        };
        JobStatus {
            id: self.id.to_string(),
            url: url(&self.id),
            status: status.into(),
            runs: self.runs,
            completed: self.completed.load(Ordering::Relaxed),
            elapsed_seconds: self.created.elapsed().as_secs_f64(),
            expires_in_seconds: finished.map(|f| (ttl - f.elapsed().as_secs_f64()).max(0.0)),
            error,
            answer,
        }
    }

    /// Its status as a JSON answer, with the answer once done: the status's few hundred bytes
    /// rendered now, the answer's shared from when it was rendered (40 `GET`s of a 50 MB answer
    /// rendered it 40 times over, 2.2 GB).
    pub(crate) fn answer(&self, ttl: f64) -> Response {
        let status = self.status(ttl);
        let rendered = match &self.phase.lock().unwrap_or_else(|e| e.into_inner()).0 {
            Phase::Done { answer, .. } => Some(answer.clone()),
            _ => None,
        };
        let mut head = serde_json::to_vec(&status).unwrap_or_default();
        let parts = match rendered {
            Some(answer) if head.last() == Some(&b'}') => {
                head.pop();
                head.extend_from_slice(b",\"answer\":");
                vec![Bytes::from(head), answer, Bytes::from_static(b"}")]
            }
            _ => vec![Bytes::from(head)],
        };
        let mut response = (
            [(header::CONTENT_TYPE, "application/json")],
            Chunked::shared(parts),
        )
            .into_response();
        response.extensions_mut().insert(Shared);
        response
    }

    /// Its answer (JSON) and per-run table (Parquet) once done; otherwise a 409 saying where
    /// it is.
    pub(crate) fn done(&self) -> Result<(Bytes, Bytes), Problem> {
        let phase = self
            .phase
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .0
            .clone();
        let (detail, title) = match phase {
            Phase::Done { answer, table } => return Ok((answer, table)),
            Phase::Queued => (
                "the job is queued: ask again when its status is `done`".to_string(),
                "Not done yet",
            ),
            Phase::Running => (
                format!(
                    "the job is running ({} of {} runs): ask again when its status is `done`",
                    self.completed.load(Ordering::Relaxed),
                    self.runs
                ),
                "Not done yet",
            ),
            Phase::Failed(e) => (
                format!("the job failed, it has no answer: {e}"),
                "No answer",
            ),
            Phase::Cancelled => (
                "the job was cancelled, it has no answer".to_string(),
                "No answer",
            ),
        };
        Err(Problem::new(
            StatusCode::CONFLICT,
            "job-not-done",
            title,
            detail,
        ))
    }

    /// Whether it is queued or running.
    pub(crate) fn unfinished(&self) -> bool {
        let p = self.phase.lock().unwrap_or_else(|e| e.into_inner());
        matches!(p.0, Phase::Queued | Phase::Running)
    }

    /// Raises its cancellation flag (its runs stop at their next step) and, if it had not
    /// finished, marks it cancelled; whether it had not.
    pub(crate) fn cancel_now(&self) -> bool {
        self.cancel.store(true, Ordering::SeqCst);
        let unfinished = self.unfinished();
        if unfinished {
            self.set(Phase::Cancelled);
        }
        unfinished
    }

    pub(crate) fn expired(&self, ttl: f64) -> bool {
        let p = self.phase.lock().unwrap_or_else(|e| e.into_inner());
        p.1.is_some_and(|f| f.elapsed().as_secs_f64() > ttl)
    }
}

/// The service's campaign jobs.
pub struct Store {
    pub(crate) jobs: Mutex<HashMap<JobId, Arc<Job>>>,
    /// This process's instance: the first half of every id it gives.
    pub(crate) instance: u64,
    /// One campaign computes at a time (it uses every core).
    pub(crate) runner: Arc<Semaphore>,
}

impl Default for Store {
    fn default() -> Self {
        Store {
            jobs: Mutex::new(HashMap::new()),
            // Without the random source (never seen), the clock's nanoseconds and the process
            // id still tell instances apart.
            instance: getrandom::u64().unwrap_or_else(|_| {
                let now = std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_nanos() as u64);
                now ^ (u64::from(std::process::id()) << 32)
            }),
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

    /// Whether a campaign's runs are computing now (the one runner's permit is taken).
    pub fn runner_busy(&self) -> bool {
        self.runner.available_permits() == 0
    }

    /// Jobs queued or running now.
    pub fn unfinished(&self) -> usize {
        let jobs = self.jobs.lock().unwrap_or_else(|e| e.into_inner());
        jobs.values().filter(|j| j.unfinished()).count()
    }

    /// Cancels every job queued or running (the service is stopping: its runs stop at their
    /// next step, the queued never start); how many there were.
    pub(crate) fn cancel_all(&self) -> usize {
        let jobs = self.jobs.lock().unwrap_or_else(|e| e.into_inner());
        jobs.values().filter(|j| j.cancel_now()).count()
    }

    /// Forgets the finished jobs older than `ttl` seconds.
    pub(crate) fn purge(&self, ttl: f64) {
        self.jobs
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .retain(|_, j| !j.expired(ttl));
    }

    /// `owner`'s job of an id from a URL, taken out of the store when `remove`: 404 if the id
    /// is not one or names no job kept for `owner` (another token's job is not said to exist),
    /// 410 if another instance of the service gave it.
    pub(crate) fn find(
        &self,
        id: &str,
        owner: Option<Owner>,
        remove: bool,
    ) -> Result<Arc<Job>, Problem> {
        let Some(key) = JobId::parse(id) else {
            return Err(Problem::new(
                StatusCode::NOT_FOUND,
                "no-such-job",
                "No such job",
                format!("`{id}` is not a job id (16 hex digits, a dash and 32 more)"),
            ));
        };
        if key.instance != self.instance {
            return Err(Problem::new(
                StatusCode::GONE,
                "job-of-another-instance",
                "The job belonged to a service process that has stopped",
                format!(
                    "job {id} was accepted by instance {:016x} of the service; this is {:016x}, started since: the job's work is lost, submit the campaign again",
                    key.instance, self.instance
                ),
            ));
        }
        let mut jobs = self.jobs.lock().unwrap_or_else(|e| e.into_inner());
        if jobs.get(&key).is_none_or(|j| j.owner != owner) {
            return Err(unknown(id));
        }
        let job = if remove {
            jobs.remove(&key)
        } else {
            jobs.get(&key).cloned()
        };
        job.ok_or_else(|| unknown(id))
    }
}

pub(crate) fn url(id: &JobId) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// An id reads back as itself and in no other spelling.
    #[test]
    fn a_job_id_has_one_spelling() {
        let id = JobId::new(0x0123_4567_89ab_cdef).unwrap();
        let text = id.to_string();
        assert_eq!(text.len(), 49);
        assert_eq!(JobId::parse(&text), Some(id));
        for bad in [
            text.to_uppercase(),
            format!("+{text}"),
            format!("0{text}"),
            text.replace('-', ""),
            text[..48].to_string(),
            "4".to_string(),
            "04".to_string(),
            "+4".to_string(),
        ] {
            assert_eq!(JobId::parse(&bad), None, "{bad}");
        }
        // 128 random bits: two ids of one instance differ.
        assert_ne!(JobId::new(1).unwrap().secret, JobId::new(1).unwrap().secret);
    }
}
