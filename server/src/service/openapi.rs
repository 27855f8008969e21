//! The OpenAPI document the service publishes (`/openapi.json`) and `slosh schema` prints.
//!
//! It is utoipa's, derived from the `eom-core` types and their doc comments, with the
//! constraints added that the parser checks and a schema can state but the derive cannot
//! express: the rows of a matrix or of a table of vectors (`[[f64; 3]; 3]` derives an array of
//! unbounded arrays), unknown fields refused inside the alternatives of a tagged or untagged
//! enum, and the documents whose fields come in alternative sets (a danger-zone document has a
//! scenario, or a vehicle and its modes; a tank document exactly one list of fills), written as
//! `if`/`then`/`else` so that a client generator still sees one object (openapi-python-client
//! gives up on a `oneOf` of untyped branches: `server/tests/server/client.rs` fails on its warnings).
//!
//! The rule for every constraint here: the schema calls valid only what the parser could accept,
//! and calls invalid only what the parser refuses (the schemathesis run in `.ci/run` checks both
//! directions). What only the physics can check — a positive-definite inertia, a unit
//! quaternion, knots in increasing order — stays a 422 naming the field.

use super::formats::{AnswerFormat, OutputFormat};
use super::problem::*;
use super::routes::*;
use super::state::*;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use serde_json::{Value, json};
use utoipa::OpenApi;

/// The OpenAPI document of the service.
#[derive(OpenApi)]
#[openapi(
    info(
        title = "slosh",
        description = "Full nonlinear propellant-slosh dynamics of a lunar lander: simulate, compare, danger zone, tank parameters, Monte Carlo campaigns (as jobs)."
    ),
    paths(
        simulate_handler,
        compare_handler,
        danger_zone_handler,
        tank_handler,
        crate::service::stability::stability_handler,
        crate::service::jobs::start,
        crate::service::jobs::status,
        crate::service::jobs::cancel,
        crate::service::jobs::runs_table,
        crate::service::jobs::figure,
        terms_handler,
        models_handler,
        health_handler,
        crate::service::web::examples_handler,
        crate::service::web::example_handler
    ),
    components(schemas(
        Problem,
        eom_core::FieldError,
        Limits,
        OutputFormat,
        AnswerFormat,
        crate::service::store::JobStatus
    ))
)]
pub struct ApiDoc;

/// `/openapi.json`: the document of this service, its `/v1` operations needing a bearer token
/// when it was started with `--token-file`.
pub(crate) async fn openapi_handler(
    axum::extract::State(state): axum::extract::State<AppState>,
) -> Response {
    let mut doc = document();
    if state.0.tokens.is_some() {
        require_bearer(&mut doc);
    }
    (
        [(header::CONTENT_TYPE, "application/json")],
        doc.to_string(),
    )
        .into_response()
}

/// The published OpenAPI document: every operation, and the bearer scheme a service started
/// with `--token-file` requires ([`require_bearer`]).
pub fn document() -> Value {
    let mut doc = serde_json::to_value(ApiDoc::openapi()).expect("the OpenAPI document");
    tighten(&mut doc["components"]["schemas"]);
    doc["components"]["securitySchemes"] = json!({
        "bearer": {
            "type": "http",
            "scheme": "bearer",
            "description": "One of the tokens of `slosh serve --token-file`: needed on every /v1 route of a service started with it (401 `unauthorized` otherwise). A campaign job is visible only to the token that made it."
        }
    });
    doc
}

/// Marks every `/v1` operation as needing the bearer token.
pub fn require_bearer(doc: &mut Value) {
    let Some(paths) = doc["paths"].as_object_mut() else {
        return;
    };
    for (path, item) in paths {
        if !path.starts_with("/v1/") {
            continue;
        }
        for op in item
            .as_object_mut()
            .into_iter()
            .flat_map(|m| m.values_mut())
        {
            if let Some(op) = op.as_object_mut() {
                op.insert("security".into(), json!([{"bearer": []}]));
            }
        }
    }
}

/// Fixed-length rows: (component, JSON pointer to an array of arrays, the row's length).
const ROWS: &[(&str, &str, usize)] = &[
    ("Vehicle", "/properties/inertia", 3),
    ("VectorTable", "/properties/value", 3),
    ("QuaternionTable", "/properties/value", 4),
    ("Shape", "/oneOf/3/properties/points", 2),
];

/// Fixed-length constant profiles: (component, JSON pointer to the array, its length).
const VECTORS: &[(&str, &str, usize)] = &[
    ("VectorProfile", "/oneOf/0", 3),
    ("QuaternionProfile", "/oneOf/0", 4),
];

/// Components whose object alternatives refuse unknown fields (serde's `deny_unknown_fields` on
/// every variant, which the derive does not carry into `oneOf`).
const CLOSED_ALTERNATIVES: &[&str] = &["Shape", "SloshMode"];

/// Schema-only objects (mirrors of generic types) whose parsers refuse unknown fields.
const CLOSED: &[&str] = &["VectorTable", "QuaternionTable"];

pub(crate) fn tighten(schemas: &mut Value) {
    for &(name, at, n) in ROWS {
        if let Some(items) = schemas[name].pointer_mut(&format!("{at}/items")) {
            fixed_length(items, n);
        }
    }
    for &(name, at, n) in VECTORS {
        if let Some(array) = schemas[name].pointer_mut(at) {
            fixed_length(array, n);
        }
    }
    for &name in CLOSED_ALTERNATIVES {
        if let Some(alternatives) = schemas[name]["oneOf"].as_array_mut() {
            for a in alternatives
                .iter_mut()
                .filter(|a| a.get("properties").is_some())
            {
                a["additionalProperties"] = Value::Bool(false);
            }
        }
    }
    for &name in CLOSED {
        schemas[name]["additionalProperties"] = Value::Bool(false);
    }
    danger_zone(&mut schemas["DangerZoneDocument"]);
    matrices(&mut schemas["StateSpace"]);
    fills(&mut schemas["Fills"]);
    dispersion(&mut schemas["Dispersion"]);
    damping(&mut schemas["Damping"]);
    model(&mut schemas["ModelOptions"]);
    // A profile's `[z, r]` points lie within 0 and the largest size (z from 0, increasing).
    if let Some(coordinate) = schemas["Shape"].pointer_mut("/oneOf/3/properties/points/items/items")
    {
        coordinate["minimum"] = json!(0.0);
        coordinate["maximum"] = json!(eom_core::document::tank::MAX_SIZE);
    }
    // At most one variant says it is the baseline.
    schemas["CompareDocument"]["properties"]["variants"]["contains"] = json!({
        "required": ["baseline"], "properties": {"baseline": {"const": true}}
    });
    schemas["CompareDocument"]["properties"]["variants"]["minContains"] = json!(0);
    schemas["CompareDocument"]["properties"]["variants"]["maxContains"] = json!(1);
}

/// Exactly one of the three distributions (`CampaignDocument::validate`).
pub(crate) fn dispersion(schema: &mut Value) {
    exactly_one(
        schema,
        &["normal", "uniform", "truncated_normal", "rotation"],
    );
}

/// Exactly one of the fields given (present and not `null`), as nested `if`/`then`/`else`:
/// if the first is given the others are absent, else exactly one of the rest.
pub(crate) fn exactly_one(schema: &mut Value, fields: &[&str]) {
    let absent = json!({"type": "null"});
    match fields {
        [] => {}
        [last] => *schema = given(last),
        [first, rest @ ..] => {
            schema["if"] = given(first);
            let others: serde_json::Map<String, Value> = rest
                .iter()
                .map(|f| (f.to_string(), absent.clone()))
                .collect();
            schema["then"] = json!({ "properties": others });
            let mut otherwise = json!({});
            exactly_one(&mut otherwise, rest);
            schema["else"] = otherwise;
        }
    }
}

/// A ratio, or a correlation with its viscosity (`Damping::check`).
pub(crate) fn damping(schema: &mut Value) {
    let absent = json!({"type": "null"});
    schema["if"] = given("ratio");
    schema["then"] = json!({"properties": {"correlation": absent, "viscosity": absent}});
    schema["else"] = json!({
        "required": ["correlation", "viscosity"],
        "properties": {"correlation": {"not": absent}, "viscosity": {"not": absent}}
    });
}

/// The variant and the switched terms are names the model has (the generated catalogue).
pub(crate) fn model(schema: &mut Value) {
    use eom_core::eom::slosh::{TERMS, VARIANTS};
    let mut variants: Vec<Value> = VARIANTS.iter().map(|v| json!(v.name)).collect();
    variants.push(Value::Null);
    schema["properties"]["variant"]["enum"] = Value::Array(variants);
    schema["properties"]["terms"]["propertyNames"] =
        json!({"enum": TERMS.iter().map(|t| t.name).collect::<Vec<_>>()});
}

/// A state-space model's `A`, `B`, `C`, `D` as the object's other properties rather than named
/// ones: openapi-python-client names a property `D` `d`, the name its `from_dict` gives the
/// dictionary it reads, and the generated client then fails on every answer with a model. The
/// JSON is the same; a generated client reads them as `additional_properties["A"]`.
pub(crate) fn matrices(schema: &mut Value) {
    let Some(properties) = schema["properties"].as_object_mut() else {
        return;
    };
    let mut matrix = Value::Null;
    for name in ["A", "B", "C", "D"] {
        if let Some(m) = properties.remove(name) {
            matrix = m;
        }
    }
    if let Some(required) = schema["required"].as_array_mut() {
        required.retain(|r| !["A", "B", "C", "D"].contains(&r.as_str().unwrap_or("")));
    }
    schema["additionalProperties"] = matrix;
    schema["description"] = json!(
        "A state-space model with the names of its states, inputs and outputs, and its matrices `A`, `B`, `C`, `D` by rows (properties of their own, each an array of rows)"
    );
}

pub(crate) fn fixed_length(array: &mut Value, n: usize) {
    array["minItems"] = json!(n);
    array["maxItems"] = json!(n);
}

/// Present and not `null` (the parser reads a `null` field as an absent one).
pub(crate) fn given(field: &str) -> Value {
    json!({"required": [field], "properties": {field: {"not": {"type": "null"}}}})
}

/// A scenario (and then optionally `time` and `burn`), or a vehicle with 1 to
/// [`eom_core::analysis::danger::MAX_MODES`] modes — never both (`DangerZoneDocument::validate`). Written
/// as `if`/`then`/`else` rather than `oneOf`: a client generator then still sees one object.
pub(crate) fn danger_zone(schema: &mut Value) {
    let absent = json!({"type": "null"});
    schema["if"] = given("scenario");
    schema["then"] = json!({"properties": {"vehicle": absent, "modes": absent}});
    schema["else"] = json!({
        "required": ["vehicle", "modes"],
        "properties": {
            "vehicle": {"not": absent},
            "modes": {"type": "array", "minItems": 1, "maxItems": eom_core::analysis::danger::MAX_MODES},
            "time": absent,
            "burn": absent
        }
    });
}

/// Exactly one of the three lists, of 1 to [`eom_core::document::tank::MAX_FILLS`] fills
/// (`TankDocument::validate`).
pub(crate) fn fills(schema: &mut Value) {
    let lists = ["height", "volume_fraction", "liquid_mass"];
    for list in lists {
        let p = &mut schema["properties"][list];
        p["minItems"] = json!(1);
        p["maxItems"] = json!(eom_core::document::tank::MAX_FILLS);
    }
    exactly_one(schema, &lists);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every constraint above lands where it is meant to (a renamed component or field would
    /// leave the pointer dangling and the constraint silently unstated).
    #[test]
    fn every_added_constraint_finds_its_schema() {
        let raw = serde_json::to_value(ApiDoc::openapi()).unwrap();
        let schemas = &raw["components"]["schemas"];
        for &(name, at, _) in ROWS {
            assert!(
                schemas[name]
                    .pointer(&format!("{at}/items/type"))
                    .is_some_and(|t| t == "array"),
                "{name}{at}"
            );
        }
        for &(name, at, _) in VECTORS {
            assert_eq!(
                schemas[name].pointer(&format!("{at}/type")).unwrap(),
                "array"
            );
        }
        for name in CLOSED_ALTERNATIVES.iter().chain(CLOSED) {
            assert!(schemas[name].is_object(), "{name}");
        }
        for (name, fields) in [
            (
                "DangerZoneDocument",
                &["scenario", "vehicle", "modes", "time", "burn"][..],
            ),
            ("Fills", &["height", "volume_fraction", "liquid_mass"][..]),
            ("StateSpace", &["A", "B", "C", "D"][..]),
        ] {
            for f in fields {
                assert!(schemas[name]["properties"][f].is_object(), "{name}.{f}");
            }
        }
    }
}
