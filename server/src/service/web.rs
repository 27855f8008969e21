//! The web page at `/`: choose a bundled example or paste a document, run it on the service's
//! own routes (simulate, compare, danger zone, tank), see the answer drawn and download it.
//!
//! Everything the page needs is served by the binary from files compiled into it
//! (`server/web/`): no CDN, no build step, and a content-security policy that allows only this
//! origin. The pictures are the CLI's (`?format=svg` on each route), so the page, `--plot` and
//! the documentation show the same figures; the page adds zoom (wheel), pan (drag) and reset
//! (double-click) by moving the SVG's view box.
//!
//! `/?example=NAME` runs that bundled example on load, so a link can be shared; the examples
//! are listed at `GET /v1/examples` and each document is at `GET /v1/examples/{name}`.

use super::problem::Problem;
use super::state::AppState;
use axum::Json;
use axum::extract::Path;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use serde::Serialize;
use serde_json::Value;
use utoipa::ToSchema;

/// The route an example runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, ToSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Analysis {
    /// `POST /v1/simulate`.
    Simulate,
    /// `POST /v1/compare`.
    Compare,
    /// `POST /v1/danger-zone`.
    DangerZone,
    /// `POST /v1/tank`.
    Tank,
    /// `POST /v1/stability`.
    Stability,
    /// `POST /v1/monte-carlo`: a campaign, run as a job.
    MonteCarlo,
}

/// One bundled example, as `GET /v1/examples` lists it.
#[derive(Clone, Copy, Debug, Serialize, ToSchema)]
pub struct Example {
    /// Its name, in `/?example=NAME` and `/v1/examples/{name}`.
    pub name: &'static str,
    /// The analysis it runs.
    pub analysis: Analysis,
    /// What it is.
    pub description: &'static str,
    /// Its document (not listed: `GET /v1/examples/{name}` gives it).
    #[serde(skip)]
    #[schema(ignore)]
    pub document: Document,
}

/// What gives an example's document.
pub type Document = fn() -> Value;

/// The bundled examples, in the page's order.
pub const EXAMPLES: &[Example] = &[
    Example {
        name: "lander",
        analysis: Analysis::Simulate,
        description: "The bundled lander (what `slosh simulate` runs): braking burn, pitch-over and throttle-down, two spherical fuel tanks and a capsule of oxidiser drained by the engine",
        document: documents::lander,
    },
    Example {
        name: "closed-loop",
        analysis: Analysis::Simulate,
        description: "The same landing flown closed loop: PD attitude control through a limited, lagged gimbal, roll jets, sampled at 50 Hz",
        document: documents::closed_loop,
    },
    Example {
        name: "fixed-modes",
        analysis: Analysis::Simulate,
        description: "The lander with fixed slosh modes (two MSDs and a pendulum): the scenario `slosh compare` and `slosh danger-zone` analyse by default",
        document: documents::fixed_modes,
    },
    Example {
        name: "compare",
        analysis: Analysis::Compare,
        description: "The fixed-mode lander with the full model, the launch-vehicle model, Coriolis off and the integrated formulation, overlaid",
        document: documents::compare,
    },
    Example {
        name: "danger-zone",
        analysis: Analysis::DangerZone,
        description: "The literature's worked danger-zone example: one mode, PD control, with a sweep of the mode's station",
        document: documents::danger_zone,
    },
    Example {
        name: "burn",
        analysis: Analysis::DangerZone,
        description: "The danger zone of the lander with tanks at 31 times over its burn: margins and required damping as the tanks drain and the engine throttles",
        document: documents::burn,
    },
    Example {
        name: "stability",
        analysis: Analysis::Stability,
        description: "The closed-loop lander's pitch loop broken at its gimbal command at t = 12 s: Bode and Nichols with the margins and slosh peaks, and the margins at 16 times through the burn",
        document: documents::stability,
    },
    Example {
        name: "campaign",
        analysis: Analysis::MonteCarlo,
        description: "The bundled closed-loop campaign cut to 24 runs, MSD and hinge-aligned pendulum side by side: run as a job, its bands over time and its metrics' histograms, the JSON answer and the per-run table (Parquet)",
        document: documents::campaign,
    },
    Example {
        name: "tank",
        analysis: Analysis::Tank,
        description: "The bundled sphere (what `slosh tank` runs): frequencies, slosh masses and heights against fill",
        document: documents::tank,
    },
];

/// The examples' documents: what `slosh example` and the tools' bundled defaults run.
mod documents {
    use crate::documents::Kind;
    use serde_json::{Value, json};

    fn bundled(text: &str) -> Value {
        serde_json::from_str(text).expect("a bundled document is JSON")
    }
    pub fn lander() -> Value {
        bundled(eom_core::bundled::LANDER_TANKS)
    }
    pub fn closed_loop() -> Value {
        bundled(eom_core::bundled::LANDER_CLOSED_LOOP)
    }
    pub fn campaign() -> Value {
        let mut doc = bundled(eom_core::bundled::CAMPAIGN_CLOSED_LOOP);
        doc["runs"] = json!(24);
        doc["output"]["overlay"] = json!(5);
        doc
    }
    pub fn fixed_modes() -> Value {
        Kind::Scenario.example()
    }
    pub fn compare() -> Value {
        Kind::Compare.example()
    }
    pub fn danger_zone() -> Value {
        Kind::DangerZone.example()
    }
    pub fn burn() -> Value {
        json!({"scenario": lander(), "burn": {"points": 31}})
    }
    pub fn stability() -> Value {
        let mut doc = Kind::Stability.example();
        doc["times"] = json!({"points": 16});
        doc
    }
    pub fn tank() -> Value {
        Kind::Tank.example()
    }
}

/// The example called `name`.
pub fn example(name: &str) -> Option<&'static Example> {
    EXAMPLES.iter().find(|e| e.name == name)
}

/// The page's routes: `/`, its two assets, and the examples.
pub fn routes() -> axum::Router<AppState> {
    axum::Router::new()
        .route("/", get(page))
        .route("/app.js", get(script))
        .route("/app.css", get(style))
        .route("/v1/examples", get(examples_handler))
        .route("/v1/examples/{name}", get(example_handler))
}

/// Only this origin: the page loads nothing from elsewhere, and nothing runs inline.
const POLICY: &str = "default-src 'self'; img-src 'self' blob: data:; object-src 'none'; base-uri 'none'; frame-ancestors 'none'";

fn asset(body: &'static str, content_type: &'static str) -> Response {
    let mut r = ([(header::CONTENT_TYPE, content_type)], body).into_response();
    r.headers_mut().insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(POLICY),
    );
    r.headers_mut().insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    r
}

async fn page() -> Response {
    asset(
        include_str!("../../web/index.html"),
        "text/html; charset=utf-8",
    )
}

async fn script() -> Response {
    asset(
        include_str!("../../web/app.js"),
        "text/javascript; charset=utf-8",
    )
}

async fn style() -> Response {
    asset(include_str!("../../web/app.css"), "text/css; charset=utf-8")
}

/// The bundled examples the page offers.
#[utoipa::path(get, path = "/v1/examples", tag = "slosh", operation_id = "examples",
    responses((status = 200, description = "Every bundled example: name, analysis, description", body = [Example])))]
pub(crate) async fn examples_handler() -> Json<&'static [Example]> {
    Json(EXAMPLES)
}

/// One bundled example's document, ready to POST to its analysis' route.
#[utoipa::path(get, path = "/v1/examples/{name}", tag = "slosh", operation_id = "example",
    params(("name" = String, Path, description = "The example's name (`GET /v1/examples`)")),
    responses(
        (status = 200, description = "The document", body = Object),
        (status = 404, description = "No such example", body = Problem, content_type = "application/problem+json"),
    ))]
pub(crate) async fn example_handler(Path(name): Path<String>) -> Result<Json<Value>, Problem> {
    example(&name).map(|e| Json((e.document)())).ok_or_else(|| {
        let names: Vec<&str> = EXAMPLES.iter().map(|e| e.name).collect();
        Problem::new(
            StatusCode::NOT_FOUND,
            "not-found",
            "No such example",
            format!("no example `{name}`: the examples are {}", names.join(", ")),
        )
    })
}
