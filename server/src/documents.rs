//! The documents, discoverable from the tool: the kinds of document and a complete example of
//! each (`slosh example KIND`), the one the tools run with no file. The example is a document that
//! the same parser accepts and the tools run; its schema is [`crate::schema`].

use clap::ValueEnum;
use serde_json::{Value, json};

/// The kinds of document.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Kind {
    /// A scenario (`slosh simulate`, `POST /v1/simulate`).
    Scenario,
    /// A compare document (`slosh compare`, `POST /v1/compare`).
    Compare,
    /// A danger-zone document (`slosh danger-zone`, `POST /v1/danger-zone`).
    DangerZone,
    /// A tank document (`slosh tank`, `POST /v1/tank`).
    Tank,
    /// A Monte Carlo campaign (`slosh monte-carlo`, `POST /v1/monte-carlo`).
    Campaign,
    /// A stability document (`slosh stability`, `POST /v1/stability`).
    Stability,
}

impl Kind {
    /// The OpenAPI component of the document.
    pub(crate) fn component(self) -> &'static str {
        match self {
            Kind::Scenario => "Scenario",
            Kind::Compare => "CompareDocument",
            Kind::DangerZone => "DangerZoneDocument",
            Kind::Tank => "TankDocument",
            Kind::Campaign => "CampaignDocument",
            Kind::Stability => "StabilityDocument",
        }
    }

    /// A complete example of the document (what the tools run with no file).
    pub fn example(self) -> Value {
        let scenario: Value =
            serde_json::from_str(eom_core::bundled::LANDER_PITCHOVER).expect("bundled scenario");
        match self {
            Kind::Scenario => scenario,
            Kind::Compare => json!({
                "scenario": scenario,
                "variants": [
                    {"label": "full", "baseline": true},
                    {"label": "launch-vehicle", "model": {"variant": "launch-vehicle"}},
                    {"label": "no coriolis anywhere", "model": {"terms": {"coriolis": false, "coriolis_reaction": false}}},
                    {"label": "integrated", "formulation": "integrated"}
                ],
                "output": {"results": false}
            }),
            Kind::DangerZone => json!({
                "vehicle": {"mass": 15000, "inertia": 40000, "gimbal_distance": 2.0, "axial_acceleration": 1.625},
                "modes": [{"mass": 1503, "frequency": 1.722827, "station": 0.5, "damping_ratio": 0.0003, "damping_slope": 0.1}],
                "control": {"bandwidth": 1.0, "damping": 0.7},
                "sweep": {"points": 101}
            }),
            Kind::Tank => {
                serde_json::from_str(eom_core::bundled::TANK_SPHERE).expect("bundled tank")
            }
            Kind::Campaign => serde_json::from_str(eom_core::bundled::CAMPAIGN_CLOSED_LOOP)
                .expect("bundled campaign"),
            Kind::Stability => json!({
                "scenario": serde_json::from_str::<Value>(eom_core::bundled::LANDER_CLOSED_LOOP)
                    .expect("bundled scenario"),
                "time": 12.0,
                "loop": "pitch",
                "frequencies": {"from": 0.01, "to": 100.0, "points": 600}
            }),
        }
    }
}
