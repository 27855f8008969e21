//! The work budget: a request is refused from its document alone, before any work starts, when
//! the results it would hold do not fit `--max-result-bytes`. Its own test binary, so that the
//! process's resident memory is this test's alone.

use axum::body::Body;
use axum::http::{Request, StatusCode};
use http_body_util::BodyExt;
use serde_json::{Value, json};
use server::service::{AppState, Config, Limits, app as router};
use std::time::{Duration, Instant};
use tower::ServiceExt;

/// Resident memory of this process (kB), from `/proc/self/status`.
fn resident_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap()
}

/// A compare document of about 10 KB that asks for 64 modes × 200 000 samples × 16 variants:
/// about 30 GB of results if it were run.
fn huge_compare() -> String {
    let modes: Vec<Value> = (0..64)
        .map(|i| {
            json!({"type": "msd", "mass": 10 + i, "position": [1.0, 0.01 * i as f64, 0.0],
                   "stiffness": 400, "damping": 1})
        })
        .collect();
    let variants: Vec<Value> = (0..16)
        .map(|i| json!({"label": format!("v{i}"), "model": {"terms": {"damping": i % 2 == 0}}}))
        .collect();
    json!({
        "scenario": {
            "gravity": [0, 0, -1.625],
            "vehicle": {"mass": 9000, "cg": [0, 0, 0], "inertia": [[12000, 0, 0], [0, 15000, 0], [0, 0, 15000]]},
            "thrust": {"magnitude": 20000},
            "slosh": modes,
            "initial": {"position": [0, 0, 1500], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]},
            "duration": 1999.99, "output_interval": 0.01
        },
        "variants": variants
    })
    .to_string()
}

async fn post(app: &axum::Router, uri: &str, body: String) -> (StatusCode, Value) {
    let response = app
        .clone()
        .oneshot(
            Request::post(uri)
                .header("content-type", "application/json")
                .body(Body::from(body))
                .unwrap(),
        )
        .await
        .unwrap();
    let status = response.status();
    let bytes = response.into_body().collect().await.unwrap().to_bytes();
    (
        status,
        serde_json::from_slice(&bytes).unwrap_or(Value::Null),
    )
}

#[tokio::test]
async fn a_request_over_the_work_budget_is_refused_before_any_work() {
    let app = router(AppState::new(Config::default()));
    let body = huge_compare();
    assert!(body.len() < 12_000, "{} bytes", body.len());
    let mut slowest = Duration::ZERO;
    for _ in 0..50 {
        let t0 = Instant::now();
        let (status, problem) = post(&app, "/v1/compare", body.clone()).await;
        slowest = slowest.max(t0.elapsed());
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
        assert_eq!(problem["type"], "/problems/over-limit");
        assert_eq!(problem["errors"][0]["pointer"], "/scenario/output_interval");
        let message = problem["errors"][0]["message"].as_str().unwrap();
        assert!(
            message.contains("MiB of results") && message.contains("--max-result-bytes"),
            "{message}"
        );
    }
    assert!(
        slowest < Duration::from_millis(100),
        "a refusal took {slowest:?}"
    );
    let rss = resident_kib();
    assert!(rss < 100 * 1024, "resident memory {rss} kB");
}

/// The estimate counts what the request really holds: a compare that returns no results holds
/// two at a time (the baseline and the one being compared), one that returns them all, all.
#[tokio::test]
async fn a_compare_that_returns_no_results_holds_only_two() {
    let limits = Limits {
        max_result_bytes: 4 << 20,
        ..Limits::default()
    };
    let app = router(AppState::new(Config {
        limits,
        ..Config::default()
    }));
    // One MSD, 8001 samples: 8001 × (13 + 8 + 22 + 10) × 8 B = 3.4 MB a result.
    let doc = |results: bool, variants: usize| {
        json!({
            "scenario": {
                "gravity": [0, 0, -1.625],
                "vehicle": {"mass": 9000, "cg": [0, 0, 0], "inertia": [[12000, 0, 0], [0, 15000, 0], [0, 0, 15000]]},
                "thrust": {"magnitude": 15000},
                "slosh": [{"type": "msd", "mass": 300, "position": [1, 0, 0], "stiffness": 900, "damping": 2,
                           "initial": {"displacement": [0.01, 0]}}],
                "initial": {"position": [0, 0, 1500], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]},
                "duration": 8, "output_interval": 0.001
            },
            "variants": (0..variants).map(|i| json!({"label": format!("v{i}")})).collect::<Vec<_>>(),
            "output": {"results": results}
        })
        .to_string()
    };
    // Budget 4 MiB: even one result (3.4 MB) and its rendering do not fit…
    let (status, _) = post(&app, "/v1/compare", doc(true, 1)).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    // …and two held at once do not either, whether or not they are returned.
    let (status, problem) = post(&app, "/v1/compare", doc(false, 3)).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
    // At 8 MiB two held fit, so any number of variants that return nothing runs, while
    // returning their results is refused.
    let app = router(AppState::new(Config {
        limits: Limits {
            max_result_bytes: 8 << 20,
            ..Limits::default()
        },
        ..Config::default()
    }));
    let (status, problem) = post(&app, "/v1/compare", doc(false, 6)).await;
    assert_eq!(status, StatusCode::OK, "{problem}");
    assert!(problem["variants"][5]["result"].is_null());
    let (status, _) = post(&app, "/v1/compare", doc(true, 6)).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
}

/// A tank's modes count in the budget like slosh entries, and its track on top: a scenario with
/// only tanks is not budgeted as if it had no modes.
#[tokio::test]
async fn a_tanks_modes_count_in_the_budget() {
    // 2001 samples. Counted as if it had no modes (as slosh entries only): 0.56 MB held and
    // 1.1 MB rendered, which would fit 3 MiB. With one tank mode: 2.6 MB, which fits; with six
    // (and the tank's track): 7 MB, which does not.
    let app = router(AppState::new(Config {
        limits: Limits {
            max_result_bytes: 3 << 20,
            ..Limits::default()
        },
        ..Config::default()
    }));
    let doc = json!({
        "gravity": [0, 0, -1.625],
        "vehicle": {"mass": 9000, "cg": [0, 0, 0], "inertia": [[12000, 0, 0], [0, 15000, 0], [0, 0, 15000]]},
        "thrust": {"magnitude": 15000},
        "tanks": [{"shape": {"kind": "sphere", "radius": 0.8}, "position": [0.5, 0, 0], "density": 1000, "liquid_mass": 1000, "modes": 6}],
        "initial": {"position": [0, 0, 1500], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]},
        "duration": 20, "output_interval": 0.01
    });
    let (status, problem) = post(&app, "/v1/simulate", doc.to_string()).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
    assert_eq!(problem["type"], "/problems/over-limit");
    // With one mode it fits and runs.
    let mut small = doc.clone();
    small["tanks"][0]["modes"] = json!(1);
    let (status, problem) = post(&app, "/v1/simulate", small.to_string()).await;
    assert_eq!(status, StatusCode::OK, "{problem}");
}
