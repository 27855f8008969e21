//! Bearer tokens (`slosh serve --token-file`, `server::service::tokens`): every `/v1` route
//! needs a token of the file (401 otherwise, before the body is read), `/healthz` stays open, a
//! job is visible only to the token that made it (another token's GET or DELETE is a 404, as for
//! no job), and each token keeps at most `--max-jobs-per-token` jobs.

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use http_body_util::BodyExt;
use serde_json::{Value, json};
use server::service::tokens::Tokens;
use server::service::{AppState, Config, Limits, app};
use tower::ServiceExt;

const ALICE: &str = "alice-0123456789abcdef";
const BOB: &str = "bob-0123456789abcdefgh";

async fn call(
    router: &axum::Router,
    request: Request<Body>,
) -> (StatusCode, axum::http::HeaderMap, Value) {
    let response = router.clone().oneshot(request).await.unwrap();
    let (status, headers) = (response.status(), response.headers().clone());
    let body = response.into_body().collect().await.unwrap().to_bytes();
    (
        status,
        headers,
        serde_json::from_slice(&body).unwrap_or(Value::Null),
    )
}

fn request(method: &str, uri: &str, token: Option<&str>, body: Option<&Value>) -> Request<Body> {
    let mut r = Request::builder().method(method).uri(uri);
    if let Some(t) = token {
        r = r.header(header::AUTHORIZATION, format!("Bearer {t}"));
    }
    match body {
        Some(b) => r
            .header(header::CONTENT_TYPE, "application/json")
            .body(Body::from(b.to_string()))
            .unwrap(),
        None => r.body(Body::empty()).unwrap(),
    }
}

/// A campaign of two short runs.
fn campaign() -> Value {
    json!({
        "scenario": {
            "gravity": [0, 0, -1.625],
            "vehicle": {"mass": 9000, "cg": [0, 0, 0], "inertia": [[12000, 0, 0], [0, 15000, 0], [0, 0, 15000]]},
            "slosh": [{"type": "msd", "mass": 300, "position": [1, 0, 0], "stiffness": 900, "damping": 5}],
            "initial": {"position": [0, 0, 1500], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0.15, 0, 0]},
            "duration": 0.5, "output_interval": 0.1
        },
        "runs": 2, "seed": 5,
        "dispersions": [{"pointer": "/initial/rates/0", "uniform": {"low": 0.1, "high": 0.2}}]
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_tokens_every_v1_route_needs_one_and_jobs_are_their_tokens() {
    let tokens = Tokens::parse(&format!("# two analysts\n{ALICE}\n{BOB}\n")).unwrap();
    let config = Config {
        limits: Limits {
            max_jobs_per_token: 1,
            ..Limits::default()
        },
        ..Config::default()
    };
    let router = app(AppState::with_tokens(config, tokens));
    let scenario: Value =
        serde_json::from_str(&tests::load_reference("pub-roll-yaw-single-msd").0).unwrap();
    // No token, a wrong one: 401 with the challenge; the right one: the answer.
    for token in [None, Some("mallory-0123456789abcd")] {
        let (status, headers, problem) = call(
            &router,
            request("POST", "/v1/simulate", token, Some(&scenario)),
        )
        .await;
        assert_eq!(status, StatusCode::UNAUTHORIZED, "{problem}");
        assert_eq!(headers[header::WWW_AUTHENTICATE], "Bearer");
        assert_eq!(problem["type"], "/problems/unauthorized");
    }
    let (status, _, _) = call(
        &router,
        request("POST", "/v1/simulate", Some(ALICE), Some(&scenario)),
    )
    .await;
    assert_eq!(status, StatusCode::OK);
    let (status, _, _) = call(&router, request("GET", "/v1/terms", None, None)).await;
    assert_eq!(status, StatusCode::UNAUTHORIZED, "every /v1 route");
    let (status, _, _) = call(&router, request("GET", "/healthz", None, None)).await;
    assert_eq!(status, StatusCode::OK, "health stays open");

    // Alice's job is hers: Bob neither sees nor cancels it.
    let (status, _, job) = call(
        &router,
        request("POST", "/v1/monte-carlo", Some(ALICE), Some(&campaign())),
    )
    .await;
    assert_eq!(status, StatusCode::ACCEPTED, "{job}");
    let url = job["url"].as_str().unwrap().to_string();
    let (status, _, _) = call(&router, request("GET", &url, Some(BOB), None)).await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    let (status, _, _) = call(&router, request("DELETE", &url, Some(BOB), None)).await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    let (status, _, mine) = call(&router, request("GET", &url, Some(ALICE), None)).await;
    assert_eq!(status, StatusCode::OK, "{mine}");
    assert_eq!(mine["id"], job["id"]);
    // One job a token: Alice's second waits; Bob still has his.
    let (status, headers, problem) = call(
        &router,
        request("POST", "/v1/monte-carlo", Some(ALICE), Some(&campaign())),
    )
    .await;
    assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE, "{problem}");
    assert!(headers.contains_key(header::RETRY_AFTER));
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains("--max-jobs-per-token")
    );
    let (status, _, _) = call(
        &router,
        request("POST", "/v1/monte-carlo", Some(BOB), Some(&campaign())),
    )
    .await;
    assert_eq!(status, StatusCode::ACCEPTED);
    // Deleted by its owner, the job is gone for her too.
    let (status, _, _) = call(&router, request("DELETE", &url, Some(ALICE), None)).await;
    assert_eq!(status, StatusCode::OK);
    let (status, _, _) = call(&router, request("GET", &url, Some(ALICE), None)).await;
    assert_eq!(status, StatusCode::NOT_FOUND);
}

/// A token file with a short token is refused at start, naming the flag and the line.
#[test]
fn a_bad_token_file_is_refused_at_start() {
    let dir = std::env::temp_dir().join(format!("sloshgen-tokens-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("tokens");
    std::fs::write(&file, "# ops\nshort\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_slosh"))
        .args(["serve", "--addr", "127.0.0.1:0", "--token-file"])
        .arg(&file)
        .output()
        .unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(out.status.code(), Some(2));
    let message = String::from_utf8_lossy(&out.stderr);
    assert!(
        message.contains("--token-file") && message.contains("line 2"),
        "{message}"
    );
}

/// The OpenAPI document says what the service needs: with tokens, every `/v1` operation
/// requires the bearer scheme, and nothing else does (`/healthz`, the document itself, the
/// page); without, no operation requires anything. The scheme is declared either way.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_openapi_document_declares_the_bearer_scheme_the_service_needs() {
    let tokens = Tokens::parse(&format!("{ALICE}\n")).unwrap();
    let with = app(AppState::with_tokens(Config::default(), tokens));
    let without = app(AppState::new(Config::default()));
    for (router, needed) in [(with, true), (without, false)] {
        let (status, _, doc) = call(&router, request("GET", "/openapi.json", None, None)).await;
        assert_eq!(status, StatusCode::OK);
        assert_eq!(
            doc["components"]["securitySchemes"]["bearer"]["scheme"],
            "bearer"
        );
        let mut v1 = 0;
        for (path, item) in doc["paths"].as_object().unwrap() {
            for (method, op) in item.as_object().unwrap() {
                let security = op.get("security");
                if needed && path.starts_with("/v1/") {
                    v1 += 1;
                    assert_eq!(security, Some(&json!([{"bearer": []}])), "{method} {path}");
                } else {
                    assert_eq!(security, None, "{method} {path} needs nothing");
                }
            }
        }
        assert!(!needed || v1 >= 9, "{v1} /v1 operations");
    }
}
