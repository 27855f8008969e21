//! The service's shared state: its configuration and work limits, the admission counters, and
//! the campaign jobs' store.

use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use tokio::sync::Semaphore;
use utoipa::ToSchema;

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
    /// Most loop evaluations in one stability document: its frequencies times its times (the
    /// document's own and each slice).
    pub max_stability_points: usize,
    /// Deadline of one request, queueing included (s).
    pub deadline_seconds: f64,
    /// Work budget: the bytes of results one request may hold at once, estimated before any
    /// work starts ([`eom_core::solve::simulate::result_bytes`]).
    pub max_result_bytes: u64,
    /// Campaign jobs kept at once (queued, running, finished and not yet expired).
    pub max_jobs: usize,
    /// Most runs in one campaign.
    pub max_campaign_runs: usize,
    /// A running campaign's deadline (s): past it, it is stopped and reported failed.
    pub campaign_deadline_seconds: f64,
    /// A finished job is forgotten this long after it finished (s).
    pub job_ttl_seconds: f64,
    /// Connections open at once; one more is answered 503 and closed
    /// ([`super::connections`]).
    pub max_connections: usize,
    /// A request's head must arrive within this of the connection's opening or of the end of
    /// the previous answer (s): silent sockets, slow heads and idle keep-alives close then.
    pub header_timeout_seconds: f64,
    /// A request's body must arrive within this of its head (s): 408 otherwise.
    pub body_timeout_seconds: f64,
    /// An answer's bytes not taken by the client for this long end its connection (s).
    pub send_timeout_seconds: f64,
    /// The answers rendered and not yet taken by their clients, all together (bytes): one
    /// more is answered 503 ([`super::unsent`]).
    pub max_unsent_bytes: u64,
    /// Campaign jobs kept at once for one bearer token (with `--token-file`).
    pub max_jobs_per_token: usize,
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
            max_stability_points: 120_600,
            deadline_seconds: 30.0,
            max_result_bytes: 256 << 20,
            max_jobs: 8,
            max_campaign_runs: 100_000,
            campaign_deadline_seconds: 3_600.0,
            job_ttl_seconds: 900.0,
            max_connections: 1024,
            header_timeout_seconds: 10.0,
            body_timeout_seconds: 20.0,
            send_timeout_seconds: 30.0,
            max_unsent_bytes: 512 << 20,
            max_jobs_per_token: 4,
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

pub(crate) struct Inner {
    pub(crate) config: Config,
    pub(crate) workers: Arc<Semaphore>,
    pub(crate) admitted: AtomicUsize,
    pub(crate) busy: AtomicUsize,
    pub(crate) jobs: super::store::Store,
    pub(crate) unsent: Arc<super::unsent::Unsent>,
    /// With `--token-file`: the tokens every `/v1` route needs ([`super::tokens`]).
    pub(crate) tokens: Option<Arc<super::tokens::Tokens>>,
}

/// Shared service state: the configuration and the work pool's counters.
#[derive(Clone)]
pub struct AppState(pub(crate) Arc<Inner>);

impl AppState {
    /// A state with this configuration.
    pub fn new(config: Config) -> Self {
        Self::build(config, None)
    }

    /// A state with this configuration whose `/v1` routes need one of `tokens`.
    pub fn with_tokens(config: Config, tokens: super::tokens::Tokens) -> Self {
        Self::build(config, Some(Arc::new(tokens)))
    }

    fn build(config: Config, tokens: Option<Arc<super::tokens::Tokens>>) -> Self {
        AppState(Arc::new(Inner {
            config,
            workers: Arc::new(Semaphore::new(config.workers.max(1))),
            admitted: AtomicUsize::new(0),
            busy: AtomicUsize::new(0),
            jobs: super::store::Store::default(),
            unsent: super::unsent::Unsent::new(config.limits.max_unsent_bytes),
            tokens,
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

    /// The bytes of the answers rendered and not yet sent.
    pub fn unsent_bytes(&self) -> u64 {
        self.0.unsent.held()
    }

    /// The campaign jobs.
    pub fn jobs(&self) -> &super::store::Store {
        &self.0.jobs
    }
}
