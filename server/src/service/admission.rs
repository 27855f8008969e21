//! What a request must pass before its work starts: a JSON body of the right type and size, a
//! document within the per-request limits and the work budget, a place among the workers or in
//! the queue, and a deadline.

use super::problem::*;
use super::state::*;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::http::{HeaderMap, StatusCode, header};
use eom_core::document::parse::parse_document;
use eom_core::document::scenario::Scenario;
use eom_core::model::validate::NotBuilt;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// A JSON request body: 415 unless `application/json`, 413 over the limit. Cheap: what the async
/// handler checks before the body's document is read in a worker ([`parse`]).
pub(crate) fn json_body(
    headers: &HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Bytes, Problem> {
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
    body.map_err(|rejection| {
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
    })
}

/// The document of a JSON body: 400 unless UTF-8 JSON, 422 unless a valid `T` (every field
/// error named). Costly for a document with errors (reading on past each one checks the rest,
/// which may build tank tables): it runs in a worker, under the deadline ([`run_job`]).
pub(crate) fn parse<T: serde::de::DeserializeOwned + eom_core::document::parse::Checked>(
    body: &[u8],
) -> Result<T, Problem> {
    let text = std::str::from_utf8(body).map_err(|e| {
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

/// A validation that did not give its model: invalid (422), or stopped because the request's
/// deadline passed (504).
pub(crate) fn not_built(e: NotBuilt, seconds: f64) -> Problem {
    match e {
        NotBuilt::Invalid(e) => Problem::invalid(e),
        NotBuilt::Cancelled => Problem::deadline(seconds),
    }
}

/// Decrements the admission count when a job is done (or abandoned before it started, or its
/// worker unwound from a panic).
pub(crate) struct Admission(AppState);

impl Drop for Admission {
    fn drop(&mut self) {
        self.0.0.admitted.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Counts a worker busy while it lives: released when the job returns and when it panics.
pub(crate) struct Busy(AppState);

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
pub(crate) async fn run_job<T, F>(state: &AppState, job: F) -> Result<T, HandlerError>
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
        return Err(HandlerError::Response(Problem::busy(1)));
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
        && eom_core::model::system::sample_count(scenario.duration, scenario.output_interval)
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
    let samples = eom_core::model::system::sample_count(d, dt);
    // A tank's modes are modes too, and each tank adds its track: liquid, depth, and per mode
    // its mass and frequency (2 + 2m numbers a sample).
    let tank_modes: usize = scenario.tanks.iter().map(|t| t.modes.min(64)).sum();
    let modes = scenario.slosh.len() + tank_modes;
    let tank_numbers = (2 * scenario.tanks.len() + 2 * tank_modes) as f64;
    // Rendered: ~24 bytes a number in JSON, 22 + 10N numbers a sample (and the tanks').
    let rendered = returned * samples as f64 * ((22 + 10 * modes) as f64 + tank_numbers) * 24.0;
    let bytes = (eom_core::solve::simulate::result_bytes(modes, samples) as f64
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
pub(crate) fn cap_steps(system: &mut eom_core::model::system::System, limits: &Limits) {
    system.settings.max_steps = system.settings.max_steps.min(limits.max_steps);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::{Config, Limits};
    use std::sync::atomic::Ordering;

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
            assert!(matches!(out, Err(HandlerError::Problem(p)) if p.status == 500));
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
