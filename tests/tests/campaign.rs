//! Monte Carlo campaigns (CAMPAIGNS.md): reproducible to the bit on any number of threads, each
//! run's draws its own, statistics that are the draws' own where the metric is the draw, failed
//! runs counted with their reason, and bad documents refused at the field.

use eom_core::campaign::{CampaignAnswer, CampaignDocument};
use serde_json::{Value, json};

/// A lander spinning about its principal x axis, no torque, no thrust, its MSD on that axis:
/// at rest (`displaced` false) the tank stays centred and the rate stays what it started at, so
/// the metric `peak_rate` is the drawn initial rate; displaced, the slosh makes it move.
fn spinning(runs: usize, dispersions: Value, displaced: bool) -> CampaignDocument {
    let y0 = if displaced { 0.01 } else { 0.0 };
    let doc = json!({
        "scenario": {
            "gravity": [0, 0, -1.625],
            "vehicle": {"mass": 9000, "cg": [0, 0, 0], "inertia": [[12000, 0, 0], [0, 15000, 0], [0, 0, 15000]]},
            "slosh": [{"type": "msd", "mass": 300, "position": [1, 0, 0], "stiffness": 900, "damping": 5,
                       "initial": {"displacement": [y0, 0]}}],
            "initial": {"position": [0, 0, 1500], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0.15, 0, 0]},
            "duration": 2, "output_interval": 0.1
        },
        "runs": runs, "seed": 7, "dispersions": dispersions
    });
    CampaignDocument::from_json(&doc.to_string()).unwrap()
}

fn on_threads(doc: &CampaignDocument, threads: usize) -> CampaignAnswer {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| doc.run())
}

#[test]
fn a_campaign_is_the_same_to_the_bit_on_one_or_two_threads_and_each_run_is_its_own() {
    let doc = spinning(
        40,
        json!([
            {"pointer": "/initial/rates/0", "uniform": {"low": 0.1, "high": 0.2}},
            {"pointer": "/slosh/0/damping", "normal": {"mean": 5.0, "sd": 1.0}},
            {"pointer": "/slosh/0/stiffness", "truncated_normal": {"mean": 900, "sd": 100, "low": 850, "high": 950}}
        ]),
        true,
    );
    doc.validate().unwrap();
    let long = on_threads(&doc, 1);
    assert_eq!(long, on_threads(&doc, 2));
    assert!(long.runs.windows(2).all(|w| w[0].metrics != w[1].metrics));
    // Run i's draws depend on (seed, i) only: the first 10 runs of a longer campaign are the
    // runs of a 10-run one.
    let short = spinning(10, serde_json::to_value(&doc.dispersions).unwrap(), true).run();
    assert_eq!(short.runs[..], long.runs[..10]);
    // The truncated normal stays in its interval.
    assert!(
        long.runs
            .iter()
            .all(|r| (850.0..=950.0).contains(&r.inputs["/slosh/0/stiffness"]))
    );
}

#[test]
fn statistics_are_those_of_the_metric_over_the_runs() {
    let doc = spinning(
        400,
        json!([{"pointer": "/initial/rates/0", "uniform": {"low": 0.1, "high": 0.2}}]),
        false,
    );
    let answer = doc.run();
    assert_eq!(answer.failures, 0);
    let drawn: Vec<f64> = answer
        .runs
        .iter()
        .map(|r| r.inputs["/initial/rates/0"])
        .collect();
    // The spin is torque-free about a principal axis: peak rate = the drawn rate.
    for r in &answer.runs {
        assert!((r.metrics["peak_rate"] - r.inputs["/initial/rates/0"]).abs() < 1e-12);
    }
    let s = answer.statistics["peak_rate"];
    let n = drawn.len() as f64;
    let mean = drawn.iter().sum::<f64>() / n;
    assert!((s.mean - mean).abs() < 1e-12);
    let max = drawn.iter().copied().fold(f64::MIN, f64::max);
    assert!((s.max - max).abs() < 1e-12);
    // A uniform(0.1, 0.2): mean 0.15 within 4 standard errors, sd 0.1/√12 within 10 %.
    let sd_exact = 0.1 / 12f64.sqrt();
    assert!((s.mean - 0.15).abs() < 4.0 * sd_exact / n.sqrt(), "{s:?}");
    assert!((s.sd / sd_exact - 1.0).abs() < 0.1, "{s:?}");
    assert!(s.p50 < s.p99 && s.p99 <= s.p99_865 && s.p99_865 <= s.max);
    assert!(answer.statistics.contains_key("peak_displacement/0"));
}

#[test]
fn a_run_made_invalid_by_its_draw_is_a_counted_failure() {
    // A vehicle mass dispersed far enough to go negative in some runs.
    let doc = spinning(
        60,
        json!([{"pointer": "/vehicle/mass", "normal": {"mean": 9000, "sd": 9000}}]),
        true,
    );
    let answer = doc.run();
    let negative = answer
        .runs
        .iter()
        .filter(|r| r.inputs["/vehicle/mass"] <= 0.0)
        .count();
    assert!(negative > 0, "no negative draw in 60");
    assert_eq!(answer.failures, negative);
    assert!(
        answer
            .runs
            .iter()
            .filter(|r| r.status == "failed")
            .all(|r| r.reason.as_deref().unwrap().contains("/vehicle/mass"))
    );
    assert_eq!(answer.statistics["peak_rate"].count, 60 - negative);
}

#[test]
fn bad_campaign_documents_name_the_field() {
    let base = json!({
        "scenario": serde_json::from_str::<Value>(eom_core::bundled::LANDER_PITCHOVER).unwrap(),
        "runs": 10, "seed": 3,
        "dispersions": [{"pointer": "/slosh/0/damping", "normal": {"mean": 10, "sd": 1}}]
    });
    let cases: [(&str, Value, &str); 7] = [
        (
            "/dispersions/0/pointer",
            json!({"pointer": "/slosh/0/colour", "normal": {"mean": 1, "sd": 1}}),
            "names no number",
        ),
        (
            "/dispersions/0/pointer",
            json!({"pointer": "/name", "normal": {"mean": 1, "sd": 1}}),
            "names no number",
        ),
        (
            "/dispersions/0/normal/sd",
            json!({"pointer": "/slosh/0/damping", "normal": {"mean": 1, "sd": -1}}),
            "≥ 0",
        ),
        (
            "/dispersions/0/uniform/high",
            json!({"pointer": "/slosh/0/damping", "uniform": {"low": 5, "high": 2}}),
            "above",
        ),
        (
            "/dispersions/0",
            json!({"pointer": "/slosh/0/damping"}),
            "exactly one",
        ),
        (
            "/dispersions/0",
            json!({"pointer": "/slosh/0/damping", "normal": {"mean": 1, "sd": 1}, "uniform": {"low": 0, "high": 1}}),
            "exactly one",
        ),
        (
            "/dispersions/0/truncated_normal/high",
            json!({"pointer": "/slosh/0/damping", "truncated_normal": {"mean": 1, "sd": 1, "low": 3, "high": 3}}),
            "above",
        ),
    ];
    for (pointer, dispersion, reason) in cases {
        let mut doc = base.clone();
        doc["dispersions"] = json!([dispersion]);
        let err = CampaignDocument::from_json(&doc.to_string())
            .unwrap()
            .validate()
            .unwrap_err();
        assert!(
            err.errors
                .iter()
                .any(|e| e.pointer == pointer && e.message.contains(reason)),
            "{pointer}: {err}"
        );
    }
    let mut doc = base.clone();
    doc["runs"] = json!(0);
    let err = CampaignDocument::from_json(&doc.to_string())
        .unwrap()
        .validate()
        .unwrap_err();
    assert_eq!(err.errors[0].pointer, "/runs");
    let mut doc = base;
    doc["seed"] = json!(1.5);
    let err = CampaignDocument::from_json(&doc.to_string()).unwrap_err();
    assert_eq!(err.errors[0].pointer, "/seed", "{err}");
}
