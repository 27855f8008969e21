//! The page's side of the service in process: `/` and its assets (served by the binary, nothing
//! from elsewhere), the examples it offers (each one runs on its route), and the pictures the
//! routes draw with `?format=svg`. The page in a real browser is `browser.rs`.

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use http_body_util::BodyExt;
use serde_json::Value;
use server::service::{AppState, Config, app};
use tower::ServiceExt;

struct Answer {
    status: StatusCode,
    content_type: String,
    csp: Option<String>,
    body: String,
}

async fn call(method: &str, uri: &str, body: Option<String>) -> Answer {
    call_on(&AppState::new(Config::default()), method, uri, body).await
}

/// [`call`] on a service whose state outlives the request (its jobs).
async fn call_on(state: &AppState, method: &str, uri: &str, body: Option<String>) -> Answer {
    let mut builder = Request::builder().method(method).uri(uri);
    if body.is_some() {
        builder = builder.header(header::CONTENT_TYPE, "application/json");
    }
    let response = app(state.clone())
        .oneshot(builder.body(Body::from(body.unwrap_or_default())).unwrap())
        .await
        .unwrap();
    let header = |name| {
        response
            .headers()
            .get(name)
            .and_then(|v| v.to_str().ok())
            .map(str::to_string)
    };
    let (status, content_type, csp) = (
        response.status(),
        header(header::CONTENT_TYPE).unwrap_or_default(),
        header(header::CONTENT_SECURITY_POLICY),
    );
    let bytes = response.into_body().collect().await.unwrap().to_bytes();
    Answer {
        status,
        content_type,
        csp,
        body: String::from_utf8_lossy(&bytes).into_owned(),
    }
}

fn json(a: &Answer) -> Value {
    serde_json::from_str(&a.body).unwrap_or(Value::Null)
}

/// Every `src=`/`href=` of a page or stylesheet, and every `fetch(` target of the script, is on
/// this origin: no CDN, no absolute URL.
#[tokio::test]
async fn the_page_and_its_assets_come_from_the_binary_and_only_this_origin() {
    let page = call("GET", "/", None).await;
    assert_eq!(page.status, StatusCode::OK);
    assert!(page.content_type.starts_with("text/html"));
    let policy = page.csp.expect("a content-security policy");
    assert!(policy.contains("default-src 'self'"), "{policy}");
    for asset in ["/app.js", "/app.css"] {
        let a = call("GET", asset, None).await;
        assert_eq!(a.status, StatusCode::OK, "{asset}");
        assert!(a.csp.is_some(), "{asset}");
        assert!(
            !a.body.contains("http://") && !a.body.contains("https://"),
            "{asset} names another origin"
        );
        assert!(
            page.body.contains(&format!("\"{asset}\"")),
            "the page loads {asset}"
        );
    }
    for attr in ["src=\"", "href=\""] {
        for (i, _) in page.body.match_indices(attr) {
            let url = &page.body[i + attr.len()..];
            assert!(
                url.starts_with('/') || url.starts_with('#'),
                "the page refers elsewhere: {}",
                &url[..url.find('"').unwrap()]
            );
        }
    }
    assert!(page.body.contains("id=\"plot\""));
}

/// Each example the page offers is a document its route runs (200), and draws (an SVG with
/// lines); the list and the documents are the bundled ones.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_example_runs_on_its_route_and_draws() {
    let list = call("GET", "/v1/examples", None).await;
    assert_eq!(list.status, StatusCode::OK);
    let list = json(&list);
    let names: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    assert_eq!(names[0], "lander", "the bundled lander comes first");
    for e in list.as_array().unwrap() {
        let name = e["name"].as_str().unwrap();
        if e["analysis"] == "monte-carlo" {
            continue; // a job: the_campaign_example_runs_as_a_job_and_is_drawn
        }
        let doc = call("GET", &format!("/v1/examples/{name}"), None).await;
        assert_eq!(doc.status, StatusCode::OK, "{name}");
        let route = format!("/v1/{}", e["analysis"].as_str().unwrap());
        let answer = call("POST", &route, Some(doc.body.clone())).await;
        assert_eq!(answer.status, StatusCode::OK, "{name}: {}", answer.body);
        assert_eq!(answer.content_type, "application/json", "{name}");
        let svg = call("POST", &format!("{route}?format=svg"), Some(doc.body)).await;
        assert_eq!(svg.status, StatusCode::OK, "{name}: {}", svg.body);
        assert_eq!(svg.content_type, "image/svg+xml", "{name}");
        assert!(svg.body.starts_with("<svg"), "{name}");
        assert!(svg.body.matches("<polyline").count() >= 5, "{name}");
    }
    let lander = json(&call("GET", "/v1/examples/lander", None).await);
    let bundled: Value = serde_json::from_str(eom_core::bundled::LANDER_TANKS).unwrap();
    assert_eq!(lander, bundled);
}

#[tokio::test]
async fn an_unknown_example_is_a_404_naming_the_examples() {
    let a = call("GET", "/v1/examples/nope", None).await;
    assert_eq!(a.status, StatusCode::NOT_FOUND);
    assert_eq!(a.content_type, "application/problem+json");
    let detail = json(&a)["detail"].as_str().unwrap().to_string();
    assert!(
        detail.contains("no example `nope`") && detail.contains("lander, closed-loop"),
        "{detail}"
    );
}

/// A compare drawn carries every variant in its legend though the document asked for no
/// results; an unknown format is a 400 naming `?format`; a refused document is a 422 in either
/// format.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_formats_are_checked_and_a_compare_is_drawn_without_asking_for_results() {
    let doc = call("GET", "/v1/examples/compare", None).await.body;
    let parsed: Value = serde_json::from_str(&doc).unwrap();
    assert_eq!(
        parsed["output"]["results"], false,
        "the example asks for none"
    );
    let svg = call("POST", "/v1/compare?format=svg", Some(doc.clone())).await;
    assert_eq!(svg.status, StatusCode::OK, "{}", svg.body);
    for label in [
        "full",
        "launch-vehicle",
        "no coriolis anywhere",
        "integrated",
    ] {
        assert!(svg.body.contains(label), "the legend lacks {label}");
    }
    for (route, values) in [
        ("/v1/simulate", "json, csv or svg"),
        ("/v1/compare", "json or svg"),
        ("/v1/danger-zone", "json or svg"),
        ("/v1/tank", "json or svg"),
        ("/v1/stability", "json or svg"),
    ] {
        let a = call("POST", &format!("{route}?format=png"), Some("{}".into())).await;
        assert_eq!(a.status, StatusCode::BAD_REQUEST, "{route}");
        let p = json(&a);
        assert_eq!(p["errors"][0]["pointer"], "?format", "{route}");
        assert_eq!(p["errors"][0]["message"], format!("must be {values}"));
        let refused = call("POST", &format!("{route}?format=svg"), Some("{}".into())).await;
        assert_eq!(refused.status, StatusCode::UNPROCESSABLE_ENTITY, "{route}");
        assert_eq!(refused.content_type, "application/problem+json");
    }
}

/// The page's campaign example runs as a job: accepted, followed with `?wait` (one request
/// until it is done), then drawn (`figure.svg`: the bands and histograms the CLI's `--plot`
/// draws of the same answer) and tabled (`runs.parquet`); a `?wait` out of range is a 400
/// naming it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_campaign_example_runs_as_a_job_and_is_drawn() {
    let state = AppState::new(Config::default());
    let doc = call_on(&state, "GET", "/v1/examples/campaign", None).await;
    assert_eq!(doc.status, StatusCode::OK);
    let started = call_on(&state, "POST", "/v1/monte-carlo", Some(doc.body.clone())).await;
    assert_eq!(started.status, StatusCode::ACCEPTED, "{}", started.body);
    let url = json(&started)["url"].as_str().unwrap().to_string();
    let bad = call_on(&state, "GET", &format!("{url}?wait=11"), None).await;
    assert_eq!(bad.status, StatusCode::BAD_REQUEST);
    assert_eq!(json(&bad)["errors"][0]["pointer"], "?wait");
    let early = call_on(&state, "GET", &format!("{url}/figure.svg"), None).await;
    assert!(
        early.status == StatusCode::CONFLICT || early.status == StatusCode::OK,
        "{}",
        early.status
    );
    let done = call_on(&state, "GET", &format!("{url}?wait=10"), None).await;
    let done = json(&done);
    assert_eq!(done["status"], "done", "one request waited for it: {done}");
    assert_eq!(done["completed"], 24);
    let svg = call_on(&state, "GET", &format!("{url}/figure.svg"), None).await;
    assert_eq!(svg.status, StatusCode::OK, "{}", svg.body);
    assert_eq!(svg.content_type, "image/svg+xml");
    let answer: eom_core::analysis::campaign::CampaignAnswer =
        serde_json::from_value(done["answer"].clone()).unwrap();
    let drawn = server::render::campaign::campaign_svg(&answer, "campaign").unwrap();
    assert!(
        svg.body == drawn,
        "the figure is the CLI's of the same answer"
    );
    assert!(svg.body.matches("<polyline").count() >= 8);
    let table = call_on(&state, "GET", &format!("{url}/runs.parquet"), None).await;
    assert_eq!(table.status, StatusCode::OK);
    assert!(table.body.starts_with("PAR1"));
}
