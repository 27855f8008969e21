//! Campaigns as jobs (`/v1/monte-carlo`): accepted with 202 and a URL, polled to their answer
//! (the same, to the bit, as the campaign run in process), cancelled so that their runs stop,
//! bounded in number and size, expired, stopped at their deadline.

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use http_body_util::BodyExt;
use serde_json::{Value, json};
use server::service::{AppState, Config, Limits, app};
use std::time::{Duration, Instant};
use tower::ServiceExt;

async fn call(
    state: &AppState,
    method: &str,
    uri: &str,
    body: Option<&Value>,
) -> (StatusCode, axum::http::HeaderMap, Value) {
    let mut builder = Request::builder().method(method).uri(uri);
    if body.is_some() {
        builder = builder.header(header::CONTENT_TYPE, "application/json");
    }
    let body = body.map(|b| b.to_string()).unwrap_or_default();
    let response = app(state.clone())
        .oneshot(builder.body(Body::from(body)).unwrap())
        .await
        .unwrap();
    let (status, headers) = (response.status(), response.headers().clone());
    let bytes = response.into_body().collect().await.unwrap().to_bytes();
    let value = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
    (status, headers, value)
}

fn state(limits: Limits) -> AppState {
    AppState::new(Config {
        workers: 2,
        queue: 8,
        limits,
    })
}

/// A small campaign: a spinning lander with its tank displaced, `runs` runs of `duration` s.
fn campaign(runs: usize, duration: f64) -> Value {
    json!({
        "scenario": {
            "gravity": [0, 0, -1.625],
            "vehicle": {"mass": 9000, "cg": [0, 0, 0], "inertia": [[12000, 0, 0], [0, 15000, 0], [0, 0, 15000]]},
            "slosh": [{"type": "msd", "mass": 300, "position": [1, 0, 0], "stiffness": 900, "damping": 5,
                       "initial": {"displacement": [0.01, 0]}}],
            "initial": {"position": [0, 0, 1500], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0.15, 0, 0]},
            "duration": duration, "output_interval": 0.1
        },
        "runs": runs, "seed": 5,
        "dispersions": [{"pointer": "/initial/rates/0", "uniform": {"low": 0.1, "high": 0.2}}],
        "output": {"envelopes": ["rate"], "points": 10}
    })
}

/// Polls a job until it is no longer queued or running (at most 60 s).
async fn wait(state: &AppState, url: &str) -> Value {
    let start = Instant::now();
    loop {
        let (status, _, job) = call(state, "GET", url, None).await;
        assert_eq!(status, StatusCode::OK, "{job}");
        if job["status"] != "queued" && job["status"] != "running" {
            return job;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "still {job}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_campaign_job_is_accepted_polled_to_its_answer_and_deleted() {
    let state = state(Limits::default());
    let doc = campaign(24, 2.0);
    let (status, headers, job) = call(&state, "POST", "/v1/monte-carlo", Some(&doc)).await;
    assert_eq!(status, StatusCode::ACCEPTED, "{job}");
    let url = headers[header::LOCATION].to_str().unwrap().to_string();
    assert_eq!(job["url"], url.as_str());
    assert_eq!(job["runs"], 24);
    let (_, _, health) = call(&state, "GET", "/healthz", None).await;
    assert_eq!(health["jobs"], 1);
    assert_eq!(health["limits"]["max_jobs"], 8);
    let done = wait(&state, &url).await;
    assert_eq!(done["status"], "done", "{done}");
    assert_eq!(done["completed"], 24);
    assert!(done["expires_in_seconds"].as_f64().unwrap() > 0.0);
    // The answer is the campaign's, to the bit.
    let direct = eom_core::analysis::campaign::CampaignDocument::from_json(&doc.to_string())
        .unwrap()
        .run();
    let answer: eom_core::analysis::campaign::CampaignAnswer =
        serde_json::from_value(done["answer"].clone()).unwrap();
    assert_eq!(answer, direct);
    // DELETE forgets it.
    let (status, _, last) = call(&state, "DELETE", &url, None).await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(last["status"], "done");
    let (status, _, problem) = call(&state, "GET", &url, None).await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    assert_eq!(problem["type"], "/problems/no-such-job");
    let (status, _, _) = call(&state, "GET", "/v1/monte-carlo/banana", None).await;
    assert_eq!(status, StatusCode::NOT_FOUND);
}

/// One campaign computes at a time: a cancelled campaign whose runs did not stop would keep the
/// next one queued. Cancel a campaign of hours, then a small one finishes in seconds.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_deleted_campaign_stops_its_runs() {
    let state = state(Limits::default());
    let (status, headers, _) = call(
        &state,
        "POST",
        "/v1/monte-carlo",
        Some(&campaign(100_000, 600.0)),
    )
    .await;
    assert_eq!(status, StatusCode::ACCEPTED);
    let long = headers[header::LOCATION].to_str().unwrap().to_string();
    tokio::time::sleep(Duration::from_millis(200)).await;
    let (status, _, last) = call(&state, "DELETE", &long, None).await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(last["status"], "cancelled", "{last}");
    assert!(last["completed"].as_u64().unwrap() < 100_000);
    let (_, headers, _) = call(&state, "POST", "/v1/monte-carlo", Some(&campaign(8, 2.0))).await;
    let short = headers[header::LOCATION].to_str().unwrap().to_string();
    let done = wait(&state, &short).await;
    assert_eq!(done["status"], "done", "{done}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn campaign_jobs_are_bounded_in_number_size_time_and_age() {
    let limits = Limits {
        max_jobs: 2,
        max_campaign_runs: 1000,
        job_ttl_seconds: 1.0,
        campaign_deadline_seconds: 0.3,
        ..Limits::default()
    };
    let state = state(limits);
    // Past its deadline a campaign is stopped and reported failed.
    let (_, headers, _) = call(
        &state,
        "POST",
        "/v1/monte-carlo",
        Some(&campaign(1000, 600.0)),
    )
    .await;
    let first = headers[header::LOCATION].to_str().unwrap().to_string();
    let (status, _, _) = call(
        &state,
        "POST",
        "/v1/monte-carlo",
        Some(&campaign(1000, 600.0)),
    )
    .await;
    assert_eq!(status, StatusCode::ACCEPTED);
    // Two kept: a third is 503 with Retry-After.
    let (status, headers, problem) =
        call(&state, "POST", "/v1/monte-carlo", Some(&campaign(4, 2.0))).await;
    assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE, "{problem}");
    assert!(headers.contains_key(header::RETRY_AFTER));
    let failed = wait(&state, &first).await;
    assert_eq!(failed["status"], "failed");
    assert!(
        failed["error"]
            .as_str()
            .unwrap()
            .contains("campaign-deadline"),
        "{failed}"
    );
    // A finished job is forgotten after its time to live.
    tokio::time::sleep(Duration::from_millis(1200)).await;
    let (status, _, _) = call(&state, "GET", &first, None).await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    // Too many runs, a scenario over the request limits, a bad document: 422 at the field.
    for (doc, pointer) in [
        (campaign(1001, 2.0), "/runs"),
        (campaign(10, 7200.0), "/scenario/duration"),
        (
            {
                let mut d = campaign(10, 2.0);
                d["dispersions"][0]["pointer"] = json!("/initial/colour");
                d
            },
            "/dispersions/0/pointer",
        ),
        (
            {
                let mut d = campaign(10, 2.0);
                d["output"]["envelopes"] = json!(["gimbal"]);
                d
            },
            "/output/envelopes/0",
        ),
    ] {
        let (status, _, problem) = call(&state, "POST", "/v1/monte-carlo", Some(&doc)).await;
        assert_eq!(
            status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{pointer}: {problem}"
        );
        let pointers: Vec<&str> = problem["errors"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["pointer"].as_str().unwrap())
            .collect();
        assert!(pointers.contains(&pointer), "{pointer}: {problem}");
    }
}

/// Job ids cannot be guessed or respelt: two jobs get unrelated 128-bit ids of this process's
/// instance; `+4`, `04` and an id with one digit changed find nothing (404); the id of another
/// instance of the service — a job accepted before a restart — answers 410 with that reason.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn job_ids_are_unguessable_and_say_when_their_process_is_gone() {
    let state = state(Limits::default());
    let mut ids = Vec::new();
    for _ in 0..2 {
        let (status, _, job) =
            call(&state, "POST", "/v1/monte-carlo", Some(&campaign(2, 0.5))).await;
        assert_eq!(status, StatusCode::ACCEPTED);
        ids.push(job["id"].as_str().unwrap().to_string());
    }
    let (a, b) = (&ids[0], &ids[1]);
    assert_eq!((a.len(), &a[..17]), (49, &b[..17]), "one instance: {a} {b}");
    let differing = a[17..]
        .chars()
        .zip(b[17..].chars())
        .filter(|(x, y)| x != y)
        .count();
    assert!(differing > 16, "{a} and {b} share too much");
    for id in ["1", "+4", "04", &a.to_uppercase(), &format!("{a}0")] {
        let (status, _, _) = call(&state, "GET", &format!("/v1/monte-carlo/{id}"), None).await;
        assert_eq!(status, StatusCode::NOT_FOUND, "{id}");
    }
    let last = if a.ends_with('0') { '1' } else { '0' };
    let neighbour = format!("{}{last}", &a[..48]);
    let (status, _, _) = call(&state, "GET", &format!("/v1/monte-carlo/{neighbour}"), None).await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    let other = if a.starts_with('0') { "1" } else { "0" };
    let earlier = format!("{other}{}", &a[1..]);
    for method in ["GET", "DELETE"] {
        let (status, _, problem) =
            call(&state, method, &format!("/v1/monte-carlo/{earlier}"), None).await;
        assert_eq!(status, StatusCode::GONE, "{method}");
        assert_eq!(problem["type"], "/problems/job-of-another-instance");
    }
    for id in &ids {
        wait(&state, &format!("/v1/monte-carlo/{id}")).await;
    }
}

/// A campaign's memory is bounded before it is accepted (a 1.9 MB document of 20 000
/// dispersions and 2000 runs was accepted and grew to 3.4 GB): more than 256 dispersions is
/// refused at `/dispersions`; 100 000 runs listing 256 inputs each (about 2.5 GB) at `/runs`,
/// naming the figure; the same runs not listed (`output.runs: false`), which then keep no inputs,
/// fit the budget and are accepted.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_campaign_that_would_exhaust_memory_is_refused_before_it_starts() {
    let state = state(Limits::default());
    let mut doc = campaign(2000, 0.5);
    let knots: Vec<f64> = (0..300).map(f64::from).collect();
    doc["scenario"]["thrust"] = json!({"magnitude": {"t": knots, "value": vec![0.0; 300]}});
    doc["scenario"]["duration"] = json!(0.5);
    let many: Vec<Value> = (0..20_000)
        .map(|i| json!({"pointer": format!("/thrust/magnitude/value/{}", i % 300), "normal": {"mean": 0, "sd": 1}}))
        .collect();
    doc["dispersions"] = json!(many);
    let t0 = Instant::now();
    let (status, _, problem) = call(&state, "POST", "/v1/monte-carlo", Some(&doc)).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(problem["errors"][0]["pointer"], "/dispersions", "{problem}");
    assert!(t0.elapsed() < Duration::from_secs(2), "{:?}", t0.elapsed());
    let listed: Vec<Value> = (0..256)
        .map(|i| json!({"pointer": format!("/thrust/magnitude/value/{i}"), "uniform": {"low": 0, "high": 1}}))
        .collect();
    doc["dispersions"] = json!(listed);
    doc["runs"] = json!(100_000);
    doc["output"] = json!({"runs": true});
    let (status, _, problem) = call(&state, "POST", "/v1/monte-carlo", Some(&doc)).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
    assert_eq!(problem["errors"][0]["pointer"], "/runs");
    let message = problem["errors"][0]["message"].as_str().unwrap();
    assert!(
        message.contains("bytes") && message.contains("--max-result-bytes"),
        "{message}"
    );
    doc["output"] = json!({"runs": false});
    let (status, _, job) = call(&state, "POST", "/v1/monte-carlo", Some(&doc)).await;
    assert_eq!(status, StatusCode::ACCEPTED, "{job}");
    let url = job["url"].as_str().unwrap().to_string();
    let (status, _, _) = call(&state, "DELETE", &url, None).await;
    assert_eq!(status, StatusCode::OK);
}

/// A campaign asking for per-run time histories is refused at `/output/histories`, saying
/// where they are written instead: the service keeps no histories (they would grow with runs
/// × samples, past any budget), and running it without them would answer what was not asked.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_campaign_asking_for_histories_is_sent_to_the_cli() {
    let state = state(Limits::default());
    let mut doc = campaign(4, 0.5);
    doc["output"] = json!({"histories": {"signals": ["rate"], "interval": 0.1}});
    let (status, _, problem) = call(&state, "POST", "/v1/monte-carlo", Some(&doc)).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{problem}");
    assert_eq!(problem["errors"][0]["pointer"], "/output/histories");
    let message = problem["errors"][0]["message"].as_str().unwrap();
    assert!(message.contains("--histories"), "{message}");
    assert_eq!(state.jobs().len(), 0);
}

/// A finished job's per-run table (`GET …/runs.parquet`) is, byte for byte, the table
/// `slosh monte-carlo --table runs.parquet` writes for the same campaign; before the job is
/// done the table is a 409 saying where the job is, and an unknown job's a 404.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_finished_jobs_table_is_the_clis_table() {
    let state = state(Limits::default());
    let long = campaign(5000, 30.0);
    let (status, _, job) = call(&state, "POST", "/v1/monte-carlo", Some(&long)).await;
    assert_eq!(status, StatusCode::ACCEPTED, "{job}");
    let long_url = job["url"].as_str().unwrap().to_string();
    let (status, _, problem) = call(&state, "GET", &format!("{long_url}/runs.parquet"), None).await;
    assert_eq!(status, StatusCode::CONFLICT, "{problem}");
    assert_eq!(problem["type"], "/problems/job-not-done");
    assert!(
        problem["detail"].as_str().unwrap().contains("`done`"),
        "{problem}"
    );
    call(&state, "DELETE", &long_url, None).await;

    let doc = campaign(24, 2.0);
    let (_, _, job) = call(&state, "POST", "/v1/monte-carlo", Some(&doc)).await;
    let url = job["url"].as_str().unwrap().to_string();
    assert_eq!(wait(&state, &url).await["status"], "done");
    let response = app(state.clone())
        .oneshot(
            Request::get(format!("{url}/runs.parquet"))
                .body(Body::empty())
                .unwrap(),
        )
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    assert_eq!(
        response.headers()[header::CONTENT_TYPE],
        "application/vnd.apache.parquet"
    );
    let served = response.into_body().collect().await.unwrap().to_bytes();
    let path = std::env::temp_dir().join(format!("slosh-job-table-{}.parquet", std::process::id()));
    let out = crate::cli::slosh(
        &["monte-carlo", "-", "--table", path.to_str().unwrap()],
        Some(&doc.to_string()),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let written = std::fs::read(&path).unwrap();
    std::fs::remove_file(&path).ok();
    assert!(
        served[..] == written[..],
        "the service's table is the CLI's"
    );
    assert!(written.len() > 1000 && written.starts_with(b"PAR1"));
    let (status, _, _) = call(
        &state,
        "GET",
        "/v1/monte-carlo/0000000000000000-00000000000000000000000000000000/runs.parquet",
        None,
    )
    .await;
    assert!(
        matches!(status, StatusCode::NOT_FOUND | StatusCode::GONE),
        "{status}"
    );
}
