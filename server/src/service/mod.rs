//! The HTTP service: `POST /v1/simulate`, `/v1/compare`, `/v1/danger-zone`, `/v1/tank`, `GET /v1/terms`,
//! `/v1/models`, `/openapi.json`, `/healthz`, and campaigns as jobs (`POST /v1/monte-carlo`,
//! `GET`/`DELETE /v1/monte-carlo/{id}`, `GET /v1/monte-carlo/{id}/runs.parquet`: [`jobs`]).
//!
//! Requests and answers are the CLI's documents (docs/model.md), parsed by the same `eom-core`
//! functions. CPU work never runs on the async runtime — reading a document included: each
//! request's work goes to tokio's blocking pool,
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

mod admission;
pub mod connections;
pub mod formats;
pub mod guard;
pub mod jobs;
pub mod openapi;
mod problem;
mod routes;
mod stability;
mod state;
pub mod store;
pub mod tokens;
pub mod unsent;
pub mod web;

pub use openapi::ApiDoc;
pub use problem::{HandlerError, Problem};
pub use state::{AppState, Config, Limits};

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::HeaderValue;
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use std::future::Future;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::request_id::{
    MakeRequestId, PropagateRequestIdLayer, RequestId, SetRequestIdLayer,
};
use tower_http::trace::TraceLayer;

use openapi::openapi_handler;
use routes::*;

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
    let body_timeout = Duration::from_secs_f64(state.0.config.limits.body_timeout_seconds);
    let unsent = state.0.unsent.clone();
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
    let router = Router::new()
        .route("/v1/simulate", post(simulate_handler))
        .route("/v1/compare", post(compare_handler))
        .route("/v1/danger-zone", post(danger_zone_handler))
        .route("/v1/tank", post(tank_handler))
        .route("/v1/stability", post(stability::stability_handler))
        .route("/v1/monte-carlo", post(crate::service::jobs::start))
        .route(
            "/v1/monte-carlo/{id}",
            get(crate::service::jobs::status).delete(crate::service::jobs::cancel),
        )
        .route(
            "/v1/monte-carlo/{id}/runs.parquet",
            get(crate::service::jobs::runs_table),
        )
        .route(
            "/v1/monte-carlo/{id}/figure.svg",
            get(crate::service::jobs::figure),
        )
        .route("/v1/terms", get(terms_handler))
        .route("/v1/models", get(models_handler))
        .route("/openapi.json", get(openapi_handler))
        .route("/healthz", get(health_handler))
        .merge(crate::service::web::routes())
        .merge(extra)
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(axum::middleware::from_fn(move |request, next| {
            unsent::bounded(unsent.clone(), request, next)
        }))
        .layer(DefaultBodyLimit::max(body_limit))
        .layer(axum::middleware::from_fn(move |request, next| {
            guard::body_within(body_timeout, body_limit, request, next)
        }))
        .layer(axum::middleware::from_fn(move |request, next| {
            guard::declared_length(body_limit, request, next)
        }));
    // With tokens, a request without one is refused before its body is read.
    let router = match state.0.tokens.clone() {
        Some(tokens) => router.layer(axum::middleware::from_fn(move |request, next| {
            tokens::required(tokens.clone(), request, next)
        })),
        None => router,
    };
    router
        .layer(CatchPanicLayer::custom(panic_response))
        .layer(axum::middleware::from_fn(guard::headers))
        .layer(trace)
        .layer(PropagateRequestIdLayer::x_request_id())
        .layer(SetRequestIdLayer::x_request_id(Counter::default()))
        .layer(axum::middleware::from_fn(guard::request_id))
        .with_state(state)
}

/// Serves `app` on `listener` until `shutdown` completes, then cancels the campaigns queued or
/// running and finishes the requests in flight (for at most the deadline and
/// [`connections::SHUTDOWN_GRACE`]); every connection under the bounds of [`connections`].
/// On a loopback listener only requests for a loopback `Host` are answered ([`guard`]).
pub async fn serve(
    listener: tokio::net::TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let started = Instant::now();
    // Campaigns are not requests in flight: they stop with the service, whose process would
    // otherwise compute them on after the listener closed.
    let jobs = state.clone();
    let shutdown = async move {
        shutdown.await;
        let cancelled = jobs.jobs().cancel_all();
        tracing::info!(
            cancelled,
            "shutdown: the campaigns queued or running are cancelled"
        );
    };
    let limits = state.config().limits;
    let mut app = app(state);
    if listener.local_addr()?.ip().is_loopback() {
        app = app.layer(axum::middleware::from_fn(guard::loopback_host));
    }
    connections::serve_connections(listener, app, limits, shutdown).await;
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
