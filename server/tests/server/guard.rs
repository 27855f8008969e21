//! What every answer carries and every request passes (`server::service::guard`): the security
//! headers on JSON, problems, SVG and CSV alike; what a problem echoes of a hostile request,
//! bounded; a client's request id kept only when sane; on loopback, a `Host` of this machine.

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use http_body_util::BodyExt;
use server::service::{AppState, Config, app};
use tests::load_reference;
use tower::ServiceExt;

async fn call(request: Request<Body>) -> (StatusCode, axum::http::HeaderMap, Vec<u8>) {
    let response = app(AppState::new(Config::default()))
        .oneshot(request)
        .await
        .unwrap();
    let (status, headers) = (response.status(), response.headers().clone());
    let body = response.into_body().collect().await.unwrap().to_bytes();
    (status, headers, body.to_vec())
}

fn post(uri: &str, body: String) -> Request<Body> {
    Request::post(uri)
        .header(header::CONTENT_TYPE, "application/json")
        .body(Body::from(body))
        .unwrap()
}

fn get(uri: &str) -> Request<Body> {
    Request::get(uri).body(Body::empty()).unwrap()
}

/// `nosniff` and a policy that runs and loads nothing on every kind of answer — JSON, a
/// problem, a 404, SVG and CSV — and the page keeps its own.
#[tokio::test]
async fn every_answer_carries_the_security_headers() {
    let scenario = load_reference("pub-three-tanks-mixed").0;
    let answers = [
        ("json", get("/healthz")),
        ("problem", post("/v1/simulate", "{}".into())),
        ("not found", get("/nowhere")),
        ("svg", post("/v1/simulate?format=svg", scenario.clone())),
        ("csv", post("/v1/simulate?format=csv", scenario)),
    ];
    for (kind, request) in answers {
        let (status, headers, _) = call(request).await;
        assert_eq!(
            headers[header::X_CONTENT_TYPE_OPTIONS],
            "nosniff",
            "{kind} ({status})"
        );
        assert_eq!(
            headers[header::CONTENT_SECURITY_POLICY],
            "default-src 'none'; frame-ancestors 'none'",
            "{kind} ({status})"
        );
    }
    let (_, headers, _) = call(get("/")).await;
    let policy = headers[header::CONTENT_SECURITY_POLICY].to_str().unwrap();
    assert!(policy.starts_with("default-src 'self'"), "{policy}");
}

/// An unknown 1 MB key is named by its first kilobyte, not echoed whole (a 4 MB problem
/// before); the problem says it was cut.
#[tokio::test]
async fn a_problem_echoes_a_bounded_part_of_the_request() {
    let key = "k".repeat(1 << 20);
    let mut doc: serde_json::Value =
        serde_json::from_str(&load_reference("pub-three-tanks-mixed").0).unwrap();
    doc["vehicle"][&key] = serde_json::json!(1);
    let (status, _, body) = call(post("/v1/simulate", doc.to_string())).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(body.len() < 16 << 10, "{} bytes", body.len());
    let problem: serde_json::Value = serde_json::from_slice(&body).unwrap();
    let pointer = problem["errors"][0]["pointer"].as_str().unwrap();
    assert!(
        pointer.starts_with("/vehicle/kkkk") && pointer.ends_with('…'),
        "{pointer:.40}"
    );
}

/// A client's short request id is echoed; a 60 KB one, or one with control characters, is
/// replaced by the service's own.
#[tokio::test]
async fn a_clients_request_id_is_kept_only_when_sane() {
    let with_id = |id: &str| {
        Request::get("/healthz")
            .header("x-request-id", id)
            .body(Body::empty())
            .unwrap()
    };
    let (_, headers, _) = call(with_id("run-42/a")).await;
    assert_eq!(headers["x-request-id"], "run-42/a");
    for id in ["x".repeat(60_000), "a\tb".to_string()] {
        let (_, headers, _) = call(with_id(&id)).await;
        let echoed = headers["x-request-id"].to_str().unwrap();
        assert!(echoed != id && echoed.len() <= 20, "{echoed:.40}");
    }
}

/// Sends one raw HTTP/1.1 request with `host` to `addr`; the status code.
async fn status_for_host(addr: std::net::SocketAddr, host: &str) -> u16 {
    use std::io::{Read, Write};
    let request = format!("GET /healthz HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n");
    tokio::task::spawn_blocking(move || {
        let mut socket = std::net::TcpStream::connect(addr).unwrap();
        socket.write_all(request.as_bytes()).unwrap();
        let mut answer = String::new();
        socket.read_to_string(&mut answer).unwrap();
        answer[9..12].parse().unwrap()
    })
    .await
    .unwrap()
}

/// On loopback, a request for another host (DNS rebinding: a page of `evil.example` whose name
/// resolves to 127.0.0.1) is refused with 403; `localhost` and loopback addresses are served.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn on_loopback_only_a_loopback_host_is_served() {
    let addr = crate::common::serve_on_loopback().await;
    let port = addr.port();
    assert_eq!(status_for_host(addr, "evil.example").await, 403);
    assert_eq!(
        status_for_host(addr, &format!("evil.example:{port}")).await,
        403
    );
    for host in [
        format!("localhost:{port}"),
        format!("127.0.0.1:{port}"),
        "localhost".into(),
    ] {
        assert_eq!(status_for_host(addr, &host).await, 200, "{host}");
    }
}

/// A request that declares a body over the limit is refused with 413 at once, its body never
/// awaited (`Content-Length: 99999999999` and nothing sent held the connection before).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_declared_length_over_the_limit_is_refused_before_the_body() {
    use std::io::{Read, Write};
    let addr = crate::common::serve_on_loopback().await;
    let answer = tokio::task::spawn_blocking(move || {
        let mut socket = std::net::TcpStream::connect(addr).unwrap();
        socket
            .set_read_timeout(Some(std::time::Duration::from_secs(2)))
            .unwrap();
        let head = "POST /v1/simulate HTTP/1.1\r\nHost: localhost\r\ncontent-type: application/json\r\nContent-Length: 99999999999\r\n\r\n";
        socket.write_all(head.as_bytes()).unwrap();
        let mut buf = [0u8; 4096];
        let n = socket.read(&mut buf).expect("an answer within 2 s, no body sent");
        String::from_utf8_lossy(&buf[..n]).to_string()
    })
    .await
    .unwrap();
    assert!(answer.starts_with("HTTP/1.1 413"), "{answer}");
    assert!(answer.contains("99999999999"), "{answer}");
}
