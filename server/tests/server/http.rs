//! The HTTP service in process (`tower::ServiceExt::oneshot`): every endpoint, every class of
//! bad input, the limits, the OpenAPI document, and random mutations that must never be a 5xx.

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use http_body_util::BodyExt;
use proptest::prelude::*;
use serde_json::{Value, json};
use server::service::{AppState, Config, Limits, app};
use tests::{compare, load_reference, mutate, worst};
use tower::ServiceExt;

fn config() -> Config {
    Config {
        workers: 2,
        queue: 8,
        limits: Limits::default(),
    }
}

async fn call(
    config: Config,
    method: &str,
    uri: &str,
    content_type: Option<&str>,
    body: &str,
) -> (StatusCode, axum::http::HeaderMap, Vec<u8>) {
    let mut builder = Request::builder().method(method).uri(uri);
    if let Some(ct) = content_type {
        builder = builder.header(header::CONTENT_TYPE, ct);
    }
    let response = app(AppState::new(config))
        .oneshot(builder.body(Body::from(body.to_owned())).unwrap())
        .await
        .unwrap();
    let status = response.status();
    let headers = response.headers().clone();
    let bytes = response
        .into_body()
        .collect()
        .await
        .unwrap()
        .to_bytes()
        .to_vec();
    (status, headers, bytes)
}

async fn post(uri: &str, body: &str) -> (StatusCode, Value) {
    post_with(config(), uri, body).await
}

async fn post_with(config: Config, uri: &str, body: &str) -> (StatusCode, Value) {
    let (status, headers, bytes) = call(config, "POST", uri, Some("application/json"), body).await;
    if !status.is_success() {
        assert_eq!(
            headers[header::CONTENT_TYPE],
            "application/problem+json",
            "{status}"
        );
    }
    (
        status,
        serde_json::from_slice(&bytes).unwrap_or(Value::Null),
    )
}

async fn get(uri: &str) -> (StatusCode, Value) {
    let (status, _, bytes) = call(config(), "GET", uri, None, "").await;
    (status, serde_json::from_slice(&bytes).unwrap())
}

fn reference(name: &str) -> String {
    load_reference(name).0
}

/// The problem's field pointers.
fn pointers(problem: &Value) -> Vec<String> {
    problem["errors"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|e| e["pointer"].as_str().unwrap().to_owned())
                .collect()
        })
        .unwrap_or_default()
}

fn assert_problem(problem: &Value, status: StatusCode) {
    assert_eq!(problem["status"], status.as_u16(), "{problem}");
    for key in ["type", "title", "detail"] {
        assert!(problem[key].is_string(), "problem without {key}: {problem}");
    }
}

#[tokio::test]
async fn simulate_reproduces_a_reference_like_the_cli() {
    let name = "pub-three-tanks-mixed";
    let (status, body) = post("/v1/simulate", &reference(name)).await;
    assert_eq!(status, StatusCode::OK, "{body}");
    let ours = serde_json::from_value(body).unwrap();
    let theirs = serde_json::from_str(&load_reference(name).1).unwrap();
    let (signal, ratio) = worst(&compare(&ours, &theirs));
    assert!(ratio < 1e-6, "{signal}: {ratio:e}");
}

#[tokio::test]
async fn simulate_answers_csv_on_request() {
    let (status, headers, bytes) = call(
        config(),
        "POST",
        "/v1/simulate?format=csv",
        Some("application/json"),
        &reference("pub-roll-yaw-single-msd"),
    )
    .await;
    assert_eq!(status, StatusCode::OK);
    assert!(
        headers[header::CONTENT_TYPE]
            .to_str()
            .unwrap()
            .starts_with("text/csv")
    );
    let text = String::from_utf8(bytes).unwrap();
    assert!(text.starts_with("t_s,"));
    assert_eq!(text.lines().count(), 1 + 2001);
    let (status, problem) = post(
        "/v1/simulate?format=xml",
        &reference("pub-roll-yaw-single-msd"),
    )
    .await;
    assert_eq!(status, StatusCode::BAD_REQUEST);
    assert_eq!(pointers(&problem), ["?format"]);
}

#[tokio::test]
async fn compare_and_danger_zone_answer_their_documents() {
    let doc = json!({
        "scenario": serde_json::from_str::<Value>(&reference("pub-pitch-slew-two-tanks")).unwrap(),
        "variants": [{"label": "full"}, {"label": "no-coriolis", "model": {"terms": {"coriolis": false}}}],
        "output": {"results": false}
    });
    let (status, answer) = post("/v1/compare", &doc.to_string()).await;
    assert_eq!(status, StatusCode::OK, "{answer}");
    assert_eq!(answer["baseline"], "full");
    assert!(
        answer["variants"][1]["differences"]["slosh"][0]["displacement"]["max_relative"]
            .as_f64()
            .unwrap()
            > 1e-6
    );

    let zone = json!({
        "vehicle": {"mass": 15000, "inertia": 40000, "gimbal_distance": 2.0, "axial_acceleration": 1.625},
        "modes": [{"mass": 1503, "frequency": 1.722827, "station": 0.5}],
        "control": {"kp": 0.8205, "kd": 1.1487}
    });
    let (status, answer) = post("/v1/danger-zone", &zone.to_string()).await;
    assert_eq!(status, StatusCode::OK, "{answer}");
    let interval = &answer["sweep"]["unstable_interval"];
    assert!(
        (interval[0].as_f64().unwrap() + 0.4926245).abs() < 1e-6,
        "{interval}"
    );
    assert!(
        (answer["modes"][0]["required_damping_ratio"]
            .as_f64()
            .unwrap()
            - 0.01157)
            .abs()
            < 1e-5
    );
}

#[tokio::test]
async fn tank_answers_its_document_and_names_bad_fields() {
    let doc = json!({
        "shape": {"kind": "cylinder", "radius": 1.0, "height": 3.0},
        "density": 1000.0, "acceleration": 1.625, "modes": 2,
        "fills": {"height": [0.5, 1.5]}
    });
    let (status, answer) = post("/v1/tank", &doc.to_string()).await;
    assert_eq!(status, StatusCode::OK, "{answer}");
    // docs/literature.md §1.2: R = 1, h = 1.5, a = 1.625.
    let mode = &answer["fills"][1]["modes"][0];
    assert!(
        (mode["frequency"].as_f64().unwrap() - 1.722_827).abs() < 2e-6,
        "{mode}"
    );
    assert_eq!(answer["fills"][0]["modes"].as_array().unwrap().len(), 2);
    let bad = json!({
        "shape": {"kind": "sphere", "radius": 1.0},
        "density": 1000.0, "acceleration": 1.625,
        "fills": {"volume_fraction": [0.5, 1.5]},
        "damping": {"ratio": 2.0}
    });
    let (status, p) = post("/v1/tank", &bad.to_string()).await;
    assert_problem(&p, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(pointers(&p), ["/damping/ratio", "/fills/volume_fraction/1"]);
}

/// `POST /v1/stability` answers what the analysis gives in process (the bundled example's
/// margins and eigenvalues, to the bit), names a bad field, and refuses a grid over the work
/// budget before it starts.
#[tokio::test]
async fn stability_answers_its_document_and_bounds_its_work() {
    let doc = server::documents::Kind::Stability.example();
    let (status, answer) = post("/v1/stability", &doc.to_string()).await;
    assert_eq!(status, StatusCode::OK, "{answer}");
    let in_process = eom_core::analysis::stability::stability_json(&doc.to_string(), None).unwrap();
    assert_eq!(answer, serde_json::to_value(&in_process).unwrap());
    assert!(!answer["eigenvalues"].as_array().unwrap().is_empty());
    let mut bad = doc.clone();
    bad["frequencies"]["to"] = json!(0.001);
    let (status, p) = post("/v1/stability", &bad.to_string()).await;
    assert_problem(&p, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(pointers(&p), ["/frequencies/to"]);
    let mut big = doc.clone();
    big["frequencies"]["points"] = json!(20_000);
    big["times"] = json!({"points": 100});
    let (status, p) = post("/v1/stability", &big.to_string()).await;
    assert!(status.is_client_error(), "{status}: {p}");
    assert_eq!(pointers(&p), ["/times/points"], "{p}");
}

#[tokio::test]
async fn catalogue_models_and_health() {
    let (status, terms) = get("/v1/terms").await;
    assert_eq!(status, StatusCode::OK);
    let names: Vec<&str> = terms["terms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["name"].as_str().unwrap())
        .collect();
    for t in tests::CATALOGUE {
        assert!(names.contains(&t), "{t} missing");
    }
    assert!(
        terms["terms"][0]["equation"]
            .as_str()
            .unwrap()
            .contains('×')
    );
    let (status, models) = get("/v1/models").await;
    assert_eq!(status, StatusCode::OK);
    let variants: Vec<&str> = models["variants"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        variants,
        ["full", "launch-vehicle", "one-way", "neutral-arms"]
    );
    let (status, health) = get("/healthz").await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(health["status"], "ok");
    assert_eq!(health["workers"], 2);
}

#[tokio::test]
async fn openapi_lists_every_route_with_its_schemas() {
    let (status, doc) = get("/openapi.json").await;
    assert_eq!(status, StatusCode::OK);
    assert!(doc["openapi"].as_str().unwrap().starts_with("3."));
    let paths = doc["paths"].as_object().unwrap();
    // Campaigns are jobs: 202 on POST, the status on GET and DELETE.
    let start = &paths["/v1/monte-carlo"]["post"];
    assert!(start["responses"]["202"]["content"]["application/json"].is_object());
    assert!(start["responses"]["422"].is_object());
    for method in ["get", "delete"] {
        let op = &paths["/v1/monte-carlo/{id}"][method];
        assert!(op["responses"]["200"]["content"].is_object(), "{method}");
        assert!(op["responses"]["404"].is_object(), "{method}");
    }
    for (path, method) in [
        ("/v1/simulate", "post"),
        ("/v1/compare", "post"),
        ("/v1/danger-zone", "post"),
        ("/v1/tank", "post"),
        ("/v1/terms", "get"),
        ("/v1/models", "get"),
        ("/healthz", "get"),
    ] {
        let op = &paths[path][method];
        assert!(op.is_object(), "{method} {path} missing");
        assert!(
            op["responses"]["200"]["content"].is_object(),
            "{path}: no 200 schema"
        );
        if method == "post" {
            assert!(
                op["requestBody"]["content"]["application/json"]["schema"].is_object(),
                "{path}: no request schema"
            );
            assert!(
                op["responses"]["422"]["content"]["application/problem+json"].is_object(),
                "{path}: no problem schema"
            );
        }
    }
    let schemas = doc["components"]["schemas"].as_object().unwrap();
    for s in [
        "Scenario",
        "SimulationResult",
        "CompareDocument",
        "CompareAnswer",
        "DangerZoneDocument",
        "DangerZoneAnswer",
        "CampaignDocument",
        "CampaignAnswer",
        "JobStatus",
        "Problem",
        "SloshMode",
        "Profile_f64",
        "VectorProfile",
    ] {
        assert!(
            schemas.contains_key(s) || schemas.keys().any(|k| k.starts_with(s)),
            "schema {s} missing: {:?}",
            schemas.keys().collect::<Vec<_>>()
        );
    }
    // Every $ref resolves.
    let text = doc.to_string();
    for r in text.split("\"$ref\":\"#/components/schemas/").skip(1) {
        let name = &r[..r.find('"').unwrap()];
        assert!(schemas.contains_key(name), "dangling $ref {name}");
    }
}

#[tokio::test]
async fn every_class_of_bad_input_gets_its_status_and_a_problem() {
    let good = reference("pub-roll-yaw-single-msd");
    // 400: not JSON.
    let (status, p) = post("/v1/simulate", "{\"gravity\": [0, 0").await;
    assert_eq!(status, StatusCode::BAD_REQUEST);
    assert_problem(&p, status);
    // 422: JSON, not a scenario — the field named.
    let mut bad: Value = serde_json::from_str(&good).unwrap();
    bad["slosh"][0]["stiffness"] = json!(-1.0);
    let bad = bad.to_string();
    let (status, p) = post("/v1/simulate", &bad).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_problem(&p, status);
    assert_eq!(pointers(&p), ["/slosh/0/stiffness"]);
    // 415: wrong content type.
    let (status, _, bytes) =
        call(config(), "POST", "/v1/simulate", Some("text/plain"), &good).await;
    assert_eq!(status, StatusCode::UNSUPPORTED_MEDIA_TYPE);
    assert_problem(&serde_json::from_slice(&bytes).unwrap(), status);
    let (status, _, _) = call(config(), "POST", "/v1/simulate", None, &good).await;
    assert_eq!(status, StatusCode::UNSUPPORTED_MEDIA_TYPE);
    // 413: over the body limit.
    let small = Config {
        limits: Limits {
            body_bytes: 1000,
            ..Limits::default()
        },
        ..config()
    };
    let (status, p) = post_with(small, "/v1/simulate", &good).await;
    assert_eq!(status, StatusCode::PAYLOAD_TOO_LARGE);
    assert_problem(&p, status);
    // 404, 405.
    let (status, _, bytes) = call(config(), "GET", "/v2/simulate", None, "").await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    assert_problem(&serde_json::from_slice(&bytes).unwrap(), status);
    let (status, headers, bytes) = call(config(), "GET", "/v1/simulate", None, "").await;
    assert_eq!(status, StatusCode::METHOD_NOT_ALLOWED);
    assert_eq!(headers[header::ALLOW], "POST");
    assert_problem(&serde_json::from_slice(&bytes).unwrap(), status);
    // A run of a valid document that fails (the step budget): 422, not 500.
    let mut doc: Value = serde_json::from_str(&good).unwrap();
    doc["integrator"] = json!({"max_steps": 10});
    let (status, p) = post("/v1/simulate", &doc.to_string()).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(p["detail"].as_str().unwrap().contains("step budget"), "{p}");
    // Bad compare and danger-zone documents name their fields.
    let (status, p) = post("/v1/compare", &json!({"scenario": serde_json::from_str::<Value>(&good).unwrap(), "variants": [{"label": "a", "model": {"variant": "rocket"}}]}).to_string()).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(pointers(&p), ["/variants/0/model/variant"]);
    let (status, p) = post("/v1/danger-zone", r#"{"vehicle": {"mass": 15000, "inertia": -1, "gimbal_distance": 0, "axial_acceleration": 1.6}, "modes": [{"mass": 10, "frequency": 0, "station": 0}]}"#).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    let ptrs = pointers(&p);
    for expected in [
        "/vehicle/inertia",
        "/vehicle/gimbal_distance",
        "/modes/0/frequency",
    ] {
        assert!(
            ptrs.iter().any(|x| x == expected),
            "{expected} not in {ptrs:?}"
        );
    }
}

#[tokio::test]
async fn work_limits_are_enforced_with_the_field_named() {
    let limits = Limits {
        max_samples: 1000,
        max_duration: 25.0,
        max_steps: 1000,
        max_variants: 2,
        max_sweep_points: 50,
        ..Limits::default()
    };
    let cfg = Config { limits, ..config() };
    let good: Value = serde_json::from_str(&reference("pub-roll-yaw-single-msd")).unwrap(); // 20 s at 0.01 s
    let (status, p) = post_with(cfg, "/v1/simulate", &good.to_string()).await;
    assert_eq!(
        (status, pointers(&p)),
        (
            StatusCode::UNPROCESSABLE_ENTITY,
            vec!["/output_interval".to_string()]
        )
    );
    let mut long = good.clone();
    long["duration"] = json!(100.0);
    long["output_interval"] = json!(1.0);
    let (status, p) = post_with(cfg, "/v1/simulate", &long.to_string()).await;
    assert_eq!(
        (status, pointers(&p)),
        (
            StatusCode::UNPROCESSABLE_ENTITY,
            vec!["/duration".to_string()]
        )
    );
    let mut steps = good.clone();
    steps["output_interval"] = json!(0.1);
    steps["integrator"] = json!({"max_steps": 5000});
    let (status, p) = post_with(cfg, "/v1/simulate", &steps.to_string()).await;
    assert_eq!(
        (status, pointers(&p)),
        (
            StatusCode::UNPROCESSABLE_ENTITY,
            vec!["/integrator/max_steps".to_string()]
        )
    );
    // Without a budget of its own, a document gets the service's: RK4 at 1 ms for 20 s is over.
    let mut rk4 = good.clone();
    rk4["output_interval"] = json!(0.1);
    rk4["integrator"] = json!({"method": "rk4"});
    let (status, p) = post_with(cfg, "/v1/simulate", &rk4.to_string()).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(
        p["detail"]
            .as_str()
            .unwrap()
            .contains("step budget of 1000"),
        "{p}"
    );
    let mut short = good.clone();
    short["output_interval"] = json!(0.1);
    let variants = json!([{"label": "a"}, {"label": "b"}, {"label": "c"}]);
    let (status, p) = post_with(
        cfg,
        "/v1/compare",
        &json!({"scenario": short, "variants": variants}).to_string(),
    )
    .await;
    assert_eq!(
        (status, pointers(&p)),
        (
            StatusCode::UNPROCESSABLE_ENTITY,
            vec!["/variants".to_string()]
        )
    );
    let zone = json!({
        "vehicle": {"mass": 15000, "inertia": 40000, "gimbal_distance": 2.0, "axial_acceleration": 1.625},
        "modes": [{"mass": 1503, "frequency": 1.722827, "station": 0.5}],
        "sweep": {"points": 51}
    });
    let (status, p) = post_with(cfg, "/v1/danger-zone", &zone.to_string()).await;
    assert_eq!(
        (status, pointers(&p)),
        (
            StatusCode::UNPROCESSABLE_ENTITY,
            vec!["/sweep/points".to_string()]
        )
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn random_mutations_never_yield_a_5xx(path in proptest::collection::vec(0usize..8, 0..5), action in 0u8..6, number in prop_oneof![Just(0.0), Just(1e9), -10.0..10.0f64], which in 0usize..3) {
        let (uri, mut doc) = match which {
            0 => ("/v1/simulate", serde_json::from_str::<Value>(&reference("pub-roll-yaw-single-msd")).unwrap()),
            1 => ("/v1/compare", json!({"scenario": serde_json::from_str::<Value>(&reference("pub-roll-yaw-single-msd")).unwrap(), "variants": [{"label": "full"}, {"label": "lv", "model": {"variant": "launch-vehicle"}}], "output": {"results": false}})),
            _ => ("/v1/danger-zone", json!({"vehicle": {"mass": 15000, "inertia": 40000, "gimbal_distance": 2.0, "axial_acceleration": 1.625}, "modes": [{"mass": 1503, "frequency": 1.722827, "station": 0.5}], "sweep": {"points": 41}})),
        };
        mutate(&mut doc, &path, action, number);
        let limits = Limits { max_steps: 200_000, deadline_seconds: 20.0, ..Limits::default() };
        let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
        let (status, body) = runtime.block_on(post_with(Config { limits, ..config() }, uri, &doc.to_string()));
        prop_assert!(!status.is_server_error(), "{status} for {doc}: {body}");
        if status.is_success() {
            prop_assert!(!body.to_string().contains("null") || uri != "/v1/simulate", "a null (NaN?) in {body}");
        }
    }
}

#[tokio::test]
async fn a_panicking_handler_is_a_500_problem_that_leaks_nothing() {
    async fn boom() -> &'static str {
        panic!("secret internal detail at /home/build/src/lib.rs:42");
    }
    let extra = axum::Router::new().route("/v1/boom", axum::routing::get(boom));
    let response = server::service::app_with(AppState::new(config()), extra)
        .oneshot(
            Request::builder()
                .uri("/v1/boom")
                .body(Body::empty())
                .unwrap(),
        )
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::INTERNAL_SERVER_ERROR);
    assert_eq!(
        response.headers()[header::CONTENT_TYPE],
        "application/problem+json"
    );
    assert!(response.headers().contains_key("x-request-id"));
    let bytes = response.into_body().collect().await.unwrap().to_bytes();
    let text = String::from_utf8(bytes.to_vec()).unwrap();
    let problem: Value = serde_json::from_str(&text).unwrap();
    assert_problem(&problem, StatusCode::INTERNAL_SERVER_ERROR);
    assert!(
        !text.contains("secret") && !text.contains("/home"),
        "{text}"
    );
}
