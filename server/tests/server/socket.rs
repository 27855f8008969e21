//! The service over a real socket on 127.0.0.1:0: concurrent requests, 503 under saturation, a
//! deadline that really stops the integrator, `/healthz` while every worker is busy, graceful
//! shutdown that finishes the request in flight.

use http_body_util::{BodyExt, Full};
use hyper::body::Bytes;
use hyper_util::client::legacy::Client;
use hyper_util::rt::TokioExecutor;
use serde_json::{Value, json};
use server::service::{AppState, Config, Limits, serve};
use std::net::SocketAddr;
use std::time::{Duration, Instant};
use tests::load_reference;

use crate::common;

type HttpClient = Client<hyper_util::client::legacy::connect::HttpConnector, Full<Bytes>>;

fn client() -> HttpClient {
    Client::builder(TokioExecutor::new()).build_http()
}

async fn send(
    client: &HttpClient,
    addr: SocketAddr,
    method: &str,
    path: &str,
    body: Option<String>,
) -> (u16, hyper::HeaderMap, Value) {
    let mut req = hyper::Request::builder()
        .method(method)
        .uri(format!("http://{addr}{path}"));
    if body.is_some() {
        req = req.header("content-type", "application/json");
    }
    let req = req
        .body(Full::new(Bytes::from(body.unwrap_or_default())))
        .unwrap();
    let resp = client.request(req).await.expect("the server answers");
    let status = resp.status().as_u16();
    let headers = resp.headers().clone();
    let bytes = resp.into_body().collect().await.unwrap().to_bytes();
    (
        status,
        headers,
        serde_json::from_slice(&bytes).unwrap_or(Value::Null),
    )
}

/// Polls `/healthz` until `busy` workers are computing; fails after `within`.
async fn wait_for_busy(c: &HttpClient, addr: SocketAddr, busy: u64, within: Duration) {
    let t0 = Instant::now();
    loop {
        let (_, _, h) = send(c, addr, "GET", "/healthz", None).await;
        if h["busy"] == busy {
            return;
        }
        assert!(
            t0.elapsed() < within,
            "busy never became {busy} within {within:?}: {h}"
        );
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
}

use common::start;

/// A scenario that takes seconds: RK4 at 0.1 ms over `duration` s, sampled every second.
fn slow(duration: f64) -> String {
    let mut doc: Value = serde_json::from_str(&load_reference("pub-three-tanks-mixed").0).unwrap();
    doc["duration"] = json!(duration);
    doc["output_interval"] = json!(1.0);
    doc["integrator"] = json!({"method": "rk4", "step": 1e-4, "max_steps": 1_000_000_000u64});
    doc.to_string()
}

fn limits() -> Limits {
    Limits {
        max_steps: 1_000_000_000,
        deadline_seconds: 60.0,
        ..Limits::default()
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_requests_are_all_answered() {
    let (addr, stop, handle) = start(Config {
        workers: 2,
        queue: 16,
        limits: limits(),
    })
    .await;
    let c = client();
    let body = load_reference("pub-roll-yaw-single-msd").0;
    let tasks: Vec<_> = (0..8)
        .map(|_| {
            let (c, body) = (c.clone(), body.clone());
            tokio::spawn(async move { send(&c, addr, "POST", "/v1/simulate", Some(body)).await })
        })
        .collect();
    let mut ids = std::collections::BTreeSet::new();
    for t in tasks {
        let (status, headers, result) = t.await.unwrap();
        assert_eq!(status, 200, "{result}");
        assert_eq!(result["t"].as_array().unwrap().len(), 2001);
        ids.insert(headers["x-request-id"].to_str().unwrap().to_owned());
    }
    assert_eq!(ids.len(), 8, "every request has its own id");
    stop.send(()).unwrap();
    handle.await.unwrap().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn saturation_gives_503_and_health_stays_responsive() {
    let (addr, stop, handle) = start(Config {
        workers: 1,
        queue: 0,
        limits: Limits {
            deadline_seconds: 2.0,
            ..limits()
        },
    })
    .await;
    let c = client();
    let long = {
        let c = c.clone();
        tokio::spawn(async move { send(&c, addr, "POST", "/v1/simulate", Some(slow(600.0))).await })
    };
    // Wait until the worker is busy.
    wait_for_busy(&c, addr, 1, Duration::from_secs(5)).await;
    // Every worker busy and no queue: the next job is refused at once, with Retry-After.
    let (status, headers, problem) = send(
        &c,
        addr,
        "POST",
        "/v1/simulate",
        Some(load_reference("pub-roll-yaw-single-msd").0),
    )
    .await;
    assert_eq!(status, 503, "{problem}");
    assert_eq!(headers["retry-after"], "1");
    assert_eq!(problem["status"], 503);
    // The async runtime is not blocked: /healthz answers within milliseconds.
    for _ in 0..5 {
        let t = Instant::now();
        let (status, _, h) = send(&c, addr, "GET", "/healthz", None).await;
        assert_eq!((status, h["busy"].as_u64()), (200, Some(1)));
        assert!(
            t.elapsed() < Duration::from_millis(100),
            "healthz took {:?}",
            t.elapsed()
        );
    }
    // The long job hits its 2 s deadline: 504, and the integrator stops (the worker frees up
    // promptly instead of computing on for minutes).
    let (status, _, problem) = long.await.unwrap();
    assert_eq!(status, 504, "{problem}");
    wait_for_busy(&c, addr, 0, Duration::from_millis(500)).await;
    // And the freed worker serves the next request.
    let (status, _, _) = send(
        &c,
        addr,
        "POST",
        "/v1/simulate",
        Some(load_reference("pub-roll-yaw-single-msd").0),
    )
    .await;
    assert_eq!(status, 200);
    stop.send(()).unwrap();
    handle.await.unwrap().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn graceful_shutdown_finishes_the_request_in_flight() {
    let (addr, stop, handle) = start(Config {
        workers: 1,
        queue: 4,
        limits: limits(),
    })
    .await;
    let c = client();
    // A job of some hundreds of milliseconds.
    let job = {
        let c = c.clone();
        tokio::spawn(async move { send(&c, addr, "POST", "/v1/simulate", Some(slow(8.0))).await })
    };
    wait_for_busy(&c, addr, 1, Duration::from_secs(5)).await;
    stop.send(()).unwrap();
    let (status, _, result) = job.await.unwrap();
    assert_eq!(status, 200, "the request in flight completes: {result}");
    assert_eq!(result["t"].as_array().unwrap().len(), 9);
    tokio::time::timeout(Duration::from_secs(5), handle)
        .await
        .expect("the server stops")
        .unwrap()
        .unwrap();
    // After shutdown nothing listens.
    assert!(tokio::net::TcpStream::connect(addr).await.is_err());
}

/// On shutdown the campaigns stop with the service: a campaign of hours running when the
/// signal comes is cancelled (its runs stop at their next step), and the server returns within
/// seconds (a 100 000-run campaign computed on for 17 minutes after the listener closed).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_cancels_the_campaigns_running() {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let state = AppState::new(Config {
        workers: 1,
        queue: 4,
        limits: limits(),
    });
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let handle = tokio::spawn(serve(listener, state.clone(), async move {
        let _ = stopped.await;
    }));
    let scenario: Value = serde_json::from_str(&slow(4.0)).unwrap();
    let campaign = json!({
        "scenario": scenario, "runs": 100_000, "seed": 1, "output": {"runs": false},
        "dispersions": [{"pointer": "/initial/rates/0", "uniform": {"low": 0.0, "high": 0.01}}]
    });
    let c = client();
    let (status, _, job) = send(
        &c,
        addr,
        "POST",
        "/v1/monte-carlo",
        Some(campaign.to_string()),
    )
    .await;
    assert_eq!(status, 202, "{job}");
    let url = job["url"].as_str().unwrap().to_string();
    let t0 = Instant::now();
    loop {
        let (_, _, now) = send(&c, addr, "GET", &url, None).await;
        if now["status"] == "running" {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(10), "{now}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert_eq!(state.jobs().unfinished(), 1);
    stop.send(()).unwrap();
    tokio::time::timeout(Duration::from_secs(5), handle)
        .await
        .expect("the server stops")
        .unwrap()
        .unwrap();
    assert_eq!(state.jobs().unfinished(), 0);
    // The runs in flight stopped: the one campaign runner is free again within a second.
    let t0 = Instant::now();
    while state.jobs().runner_busy() {
        assert!(
            t0.elapsed() < Duration::from_secs(2),
            "the campaign's runs go on"
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

/// A scenario whose validation takes about a second: 16 tanks of 200-point profiles, drained
/// from nearly full to dry (each tank's table is a few hundred fills solved).
fn heavy_tanks() -> Value {
    let mut doc: Value = serde_json::from_str(
        &std::fs::read_to_string(common::root().join("eom-core/scenarios/lander-tanks.json"))
            .unwrap(),
    )
    .unwrap();
    let points: Vec<[f64; 2]> = (0..200)
        .map(|i| {
            let z = 2.0 * i as f64 / 199.0;
            let r = 0.5 + 0.2 * (7.0 * z).sin() + 0.05 * (37.0 * z).sin();
            [z, if i == 0 { 0.0 } else { r }]
        })
        .collect();
    let tank = json!({
        "shape": {"kind": "profile", "points": points}, "position": [0.0, 0.0, 0.0],
        "density": 1000.0, "liquid_mass": 1500.0, "outflow": 1.0 / 16.0, "modes": 4
    });
    doc["tanks"] = json!(vec![tank; 16]);
    doc["thrust"]["isp"] = json!(50.0);
    doc["duration"] = json!(120.0);
    doc["output_interval"] = json!(1.0);
    doc
}

/// A request whose validation outlasts its deadline gets its 504 and frees its worker within a
/// second: the tank tables stop at the next tank (they ran on for seconds after the 504).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_validation_past_its_deadline_frees_its_worker() {
    let (addr, stop, handle) = start(Config {
        workers: 1,
        queue: 4,
        limits: Limits {
            deadline_seconds: 0.5,
            ..limits()
        },
    })
    .await;
    let c = client();
    // The scenario and four variants validated, then each again to run: about six seconds.
    let variants: Vec<Value> = ["full", "coriolis", "euler", "centrifugal"]
        .iter()
        .map(|term| match *term {
            "full" => json!({"label": "full"}),
            off => json!({"label": format!("no {off}"), "model": {"terms": {off: false}}}),
        })
        .collect();
    let compare = json!({"scenario": heavy_tanks(), "variants": variants});
    let (status, _, problem) =
        send(&c, addr, "POST", "/v1/compare", Some(compare.to_string())).await;
    let answered = Instant::now();
    assert_eq!(status, 504, "{problem}");
    wait_for_busy(&c, addr, 0, Duration::from_secs(1)).await;
    eprintln!("busy 0 {:?} after the 504", answered.elapsed());
    stop.send(()).unwrap();
    handle.await.unwrap().unwrap();
}

/// Reading and validating documents runs in the workers, not on the async threads: while two
/// costly documents with a type error are read (each checked on past its error, which builds
/// the tanks' tables), `/healthz` answers within 100 ms (it stalled for 40 s).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn costly_documents_are_read_in_the_workers() {
    let (addr, stop, handle) = start(Config {
        workers: 2,
        queue: 4,
        limits: limits(),
    })
    .await;
    let c = client();
    let mut bad = heavy_tanks();
    bad["gravity"] = json!("down");
    let posts: Vec<_> = (0..2)
        .map(|_| {
            let (c, body) = (c.clone(), bad.to_string());
            tokio::spawn(async move { send(&c, addr, "POST", "/v1/simulate", Some(body)).await })
        })
        .collect();
    wait_for_busy(&c, addr, 2, Duration::from_secs(5)).await;
    let mut slowest = Duration::ZERO;
    while posts.iter().any(|p| !p.is_finished()) {
        let t = Instant::now();
        let (status, _, _) = send(&c, addr, "GET", "/healthz", None).await;
        assert_eq!(status, 200);
        slowest = slowest.max(t.elapsed());
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert!(
        slowest < Duration::from_millis(100),
        "healthz took {slowest:?}"
    );
    for p in posts {
        let (status, _, problem) = p.await.unwrap();
        assert_eq!(status, 422, "{problem}");
        assert_eq!(problem["errors"][0]["pointer"], "/gravity", "{problem}");
    }
    stop.send(()).unwrap();
    handle.await.unwrap().unwrap();
}

/// A cancelled campaign whose runs build costly tank tables stops within a second of its
/// DELETE: each run's validation stops at its next tank (a DELETE left 16 s of work).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_deleted_campaign_stops_within_a_second() {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let state = AppState::new(Config {
        workers: 1,
        queue: 4,
        limits: limits(),
    });
    let handle = tokio::spawn(serve(listener, state.clone(), std::future::pending()));
    let campaign = json!({
        "scenario": heavy_tanks(), "runs": 64, "seed": 1, "output": {"runs": false},
        "dispersions": [{"pointer": "/initial/rates/0", "uniform": {"low": 0.0, "high": 0.01}}]
    });
    let c = client();
    let (status, _, job) = send(
        &c,
        addr,
        "POST",
        "/v1/monte-carlo",
        Some(campaign.to_string()),
    )
    .await;
    assert_eq!(status, 202, "{job}");
    let url = job["url"].as_str().unwrap().to_string();
    while !state.jobs().runner_busy() {
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    // Into the runs' validation.
    tokio::time::sleep(Duration::from_millis(300)).await;
    let (status, _, last) = send(&c, addr, "DELETE", &url, None).await;
    let deleted = Instant::now();
    assert_eq!(
        (status, last["status"].as_str()),
        (200, Some("cancelled")),
        "{last}"
    );
    while state.jobs().runner_busy() {
        assert!(
            deleted.elapsed() < Duration::from_secs(1),
            "the campaign's runs go on after its DELETE"
        );
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    eprintln!("runner free {:?} after the DELETE", deleted.elapsed());
    handle.abort();
}
