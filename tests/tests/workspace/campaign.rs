//! Monte Carlo campaigns (docs/campaigns.md): reproducible to the bit on any number of threads, each
//! run's draws its own, statistics that are the draws' own where the metric is the draw, failed
//! runs counted with their reason, and bad documents refused at the field.

use eom_core::analysis::campaign::{CampaignAnswer, CampaignDocument};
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
    // The failures are grouped by their kind, whatever the drawn number in each message: one
    // group, naming the field, with every failed run's index in order.
    let failed: Vec<usize> = answer
        .runs
        .iter()
        .filter(|r| r.status == "failed")
        .map(|r| r.index)
        .collect();
    assert_eq!(
        answer.failure_reasons.len(),
        1,
        "{:?}",
        answer.failure_reasons
    );
    let (kind, group) = answer.failure_reasons.iter().next().unwrap();
    assert_eq!(kind, "invalid after its draws at /vehicle/mass");
    assert_eq!((group.count, &group.runs), (negative, &failed));
}

/// Run `i`'s draws are pinned: the generator, its seeding, its stream per run and the
/// transforms (uniform from the top 53 bits, Box–Muller's first of a pair) give these numbers
/// and no others. A change to any of them (`set_stream(index + 1)`, another generator) fails
/// here even when every other campaign test, which compares a campaign with itself, passes.
#[test]
fn the_draws_of_a_seed_and_a_run_are_pinned() {
    let doc = spinning(
        3,
        json!([
            {"pointer": "/initial/rates/0", "uniform": {"low": 0.1, "high": 0.2}},
            {"pointer": "/slosh/0/damping", "normal": {"mean": 5.0, "sd": 1.0}},
            {"pointer": "/slosh/0/stiffness", "truncated_normal": {"mean": 900.0, "sd": 50.0, "low": 880.0, "high": 1000.0}}
        ]),
        false,
    );
    let golden: [[f64; 3]; 3] = GOLDEN_DRAWS;
    for (i, want) in golden.iter().enumerate() {
        let values: Vec<f64> = doc
            .draws(i)
            .unwrap()
            .into_iter()
            .map(|d| match d {
                eom_core::analysis::campaign::Draw::Value(v) => v,
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(values, want, "run {i}");
    }
}

/// Recorded from this build: seed 7, runs 0 to 2.
const GOLDEN_DRAWS: [[f64; 3]; 3] = [
    [0.11577960970206194, 4.828149859584334, 940.9043760504555],
    [0.19921087752234984, 4.976073836165569, 957.1992822591001],
    [0.13001283809047115, 5.005237257996183, 883.6661395521235],
];

#[test]
fn bad_campaign_documents_name_the_field() {
    let base = json!({
        "scenario": serde_json::from_str::<Value>(eom_core::bundled::LANDER_PITCHOVER).unwrap(),
        "runs": 10, "seed": 3,
        "dispersions": [{"pointer": "/slosh/0/damping", "normal": {"mean": 10, "sd": 1}}]
    });
    let cases: [(&str, Value, &str); 8] = [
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
        // 10σ out: 7.6e-24 of the mass, which no run could draw (each run failed before).
        (
            "/dispersions/0/truncated_normal",
            json!({"pointer": "/slosh/0/damping", "truncated_normal": {"mean": 1, "sd": 1, "low": 11, "high": 12}}),
            "no run could draw",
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

/// The type-7 percentile `q` (percent) of values, written here again from its definition.
fn type7(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let h = (v.len() - 1) as f64 * q / 100.0;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    v[lo] + (h - lo as f64) * (v[hi] - v[lo])
}

/// Torque-free spin about a principal axis with the tank at rest: the rate is the drawn rate at
/// every instant, so the band of `rate` at each instant is the percentile of the draws, the
/// overlaid runs are the first runs' draws, and the grid is the requested one.
#[test]
fn an_envelope_is_the_band_of_the_runs_at_each_instant() {
    let mut doc = spinning(
        301,
        json!([{"pointer": "/initial/rates/0", "uniform": {"low": 0.1, "high": 0.2}}]),
        false,
    );
    doc.output = serde_json::from_value(json!({
        "runs": true, "envelopes": ["rate", "rates/0", "displacement/0"], "points": 11,
        "percentiles": [1, 50, 99], "overlay": 3
    }))
    .unwrap();
    doc.validate().unwrap();
    let answer = on_threads(&doc, 2);
    let drawn: Vec<f64> = answer
        .runs
        .iter()
        .map(|r| r.inputs["/initial/rates/0"])
        .collect();
    let rate = &answer.envelopes[0];
    assert_eq!(rate.signal, "rate");
    assert_eq!(rate.unit, "rad/s");
    // 21 samples (2 s at 0.1 s) on 11 instants: every other sample.
    assert_eq!(
        rate.t,
        (0..11)
            .map(|g| g as f64 * 0.2)
            .map(|t| (t * 1e12).round() / 1e12)
            .collect::<Vec<_>>()
    );
    assert_eq!(rate.count, 301);
    for q in [1.0, 50.0, 99.0] {
        let expected = type7(&drawn, q);
        for v in &rate.percentiles[&format!("p{q}")] {
            assert!((v - expected).abs() < 1e-12, "p{q}: {v} against {expected}");
        }
    }
    assert_eq!(
        rate.runs.iter().map(|r| r.index).collect::<Vec<_>>(),
        [0, 1, 2]
    );
    for r in &rate.runs {
        assert!(r.values.iter().all(|v| (v - drawn[r.index]).abs() < 1e-12));
    }
    // The tank at rest stays at rest: a band of zeros.
    assert!(
        answer.envelopes[2].percentiles["p99"]
            .iter()
            .all(|v| v.abs() < 1e-12)
    );
    // The series are not in the answer's runs; the same to the bit on one thread.
    assert!(answer.runs.iter().all(|r| r.series.is_empty()));
    assert_eq!(answer, on_threads(&doc, 1));
    // Sharded in three and merged: the same answer, envelopes included.
    let parts: Vec<_> = (0..3).map(|k| doc.shard(k, 3, &|| {})).collect();
    assert!(parts[0].runs.iter().all(|r| r.series.len() == 3));
    assert_eq!(eom_core::analysis::campaign::merge(parts).unwrap(), answer);
    // Every metric has its histogram, over every run.
    let h = &answer.histograms["peak_rate"];
    assert_eq!(h.counts.iter().sum::<usize>(), 301);
    assert_eq!(
        (h.edges[0], *h.edges.last().unwrap()),
        (
            answer.statistics["peak_rate"].min,
            answer.statistics["peak_rate"].max
        )
    );
}

/// With `analogies` every dispersed case runs once per analogy: each arm's metrics are those of
/// the same scenario simulated on its own with `model.analogy` set, to the bit.
#[test]
fn the_same_cases_run_with_two_analogies_side_by_side() {
    let scenario = json!({
        "gravity": [0, 0, -1.625],
        "vehicle": {"mass": 9000, "cg": [0, 0, 0], "inertia": [[12000, 0, 0], [0, 15000, 0], [0, 0, 15000]]},
        "thrust": {"point": [-2, 0, 0], "magnitude": 20000},
        "torque": {"t": [0, 1, 1.2, 3], "value": [[0, 0, 0], [0, 0, 0], [0, 900, 0], [0, 900, 0]]},
        "slosh": [{"type": "mode", "mass": 400, "position": [0.8, 0, 0], "frequency": 2.2, "damping_ratio": 0.01}],
        "initial": {"position": [0, 0, 1500], "velocity": [0, 0, 0], "attitude": [1, 0, 0, 0], "rates": [0, 0, 0]},
        "duration": 3, "output_interval": 0.05
    });
    let doc = json!({
        "scenario": scenario, "runs": 8, "seed": 11,
        "dispersions": [{"pointer": "/slosh/0/frequency", "normal": {"mean": 2.2, "sd": 0.2}}],
        "analogies": ["msd", "pendulum-mass-aligned"],
        "output": {"envelopes": ["displacement/0"], "points": 20}
    });
    let doc = CampaignDocument::from_json(&doc.to_string()).unwrap();
    doc.validate().unwrap();
    let answer = doc.run();
    assert_eq!(answer.failures, 0);
    let keys: Vec<&str> = answer.envelopes.iter().map(|e| e.signal.as_str()).collect();
    assert_eq!(
        keys,
        ["msd/displacement/0", "pendulum-mass-aligned/displacement/0"]
    );
    for run in &answer.runs {
        for analogy in ["msd", "pendulum-mass-aligned"] {
            let mut s = scenario.clone();
            s["slosh"][0]["frequency"] = json!(run.inputs["/slosh/0/frequency"]);
            s["model"] = json!({ "analogy": analogy });
            let system = eom_core::document::scenario::Scenario::from_json(&s.to_string())
                .unwrap()
                .validate()
                .unwrap();
            let alone = eom_core::solve::simulate::simulate(&system, None).unwrap();
            let summary = alone.summary.unwrap();
            assert_eq!(
                run.metrics[&format!("{analogy}/peak_displacement/0")],
                summary.peak_displacement[0]
            );
            assert_eq!(
                run.metrics[&format!("{analogy}/peak_rate")],
                summary.peak_rate
            );
        }
    }
    // The two analogies of one mode are not the same model.
    let (m, p) = (
        answer.statistics["msd/peak_displacement/0"],
        answer.statistics["pendulum-mass-aligned/peak_displacement/0"],
    );
    assert_ne!(m.mean, p.mean);
}

#[test]
fn bad_envelopes_and_analogies_name_the_field() {
    let base = spinning(10, json!([]), false);
    let with = |output: Value, analogies: Value| {
        let mut doc = serde_json::to_value(&base).unwrap();
        doc["output"] = output;
        doc["analogies"] = analogies;
        CampaignDocument::from_json(&doc.to_string())
            .and_then(|d| d.validate())
            .unwrap_err()
    };
    let cases = [
        (
            "/output/envelopes/0",
            json!({"envelopes": ["speed"]}),
            json!([]),
            "not a signal",
        ),
        (
            "/output/envelopes/0",
            json!({"envelopes": ["displacement/1"]}),
            json!([]),
            "needs mode 1",
        ),
        (
            "/output/envelopes/0",
            json!({"envelopes": ["gimbal"]}),
            json!([]),
            "control.gimbal",
        ),
        (
            "/output/envelopes/0",
            json!({"envelopes": ["attitude_error/2"]}),
            json!([]),
            "control",
        ),
        (
            "/output/points",
            json!({"envelopes": ["rate"], "points": 1}),
            json!([]),
            "between 2",
        ),
        (
            "/output/percentiles/1",
            json!({"envelopes": ["rate"], "percentiles": [50, 101]}),
            json!([]),
            "[0, 100]",
        ),
        (
            "/output/overlay",
            json!({"envelopes": ["rate"], "overlay": 50}),
            json!([]),
            "at most the campaign's 10 runs",
        ),
        // A million runs of 2000 points of ten signals: more than the envelopes may keep.
        (
            "/output/envelopes",
            json!({"envelopes": ["rate", "rate", "rate", "rate", "rate", "rate", "rate", "rate", "rate", "rate"], "points": 2000}),
            json!([]),
            "at most",
        ),
        ("/analogies/1", json!(null), json!(["msd", "msd"]), "twice"),
        // Its slosh entries are analogies already: the scenario says so at its field.
        (
            "/scenario/model/analogy",
            json!(null),
            json!(["msd", "pendulum-hinge-aligned"]),
            "analogy",
        ),
    ];
    for (pointer, output, analogies, reason) in cases {
        let mut doc = serde_json::to_value(&base).unwrap();
        if pointer == "/output/envelopes" {
            doc["runs"] = json!(1_000_000);
        }
        doc["output"] = output.clone();
        doc["analogies"] = analogies.clone();
        let err = match CampaignDocument::from_json(&doc.to_string()) {
            Ok(d) => d.validate().unwrap_err(),
            Err(e) => e,
        };
        assert!(
            err.errors
                .iter()
                .any(|e| e.pointer == pointer && e.message.contains(reason)),
            "{pointer}: {err}"
        );
    }
    let _ = with;
}

/// A mode's settled amplitude is its largest lateral displacement over the run's final window
/// (by default the last fifth): here, read back from the runs' own results.
#[test]
fn the_settled_amplitude_is_the_largest_displacement_over_the_final_window() {
    let mut doc = spinning(2, json!([]), true);
    doc.output = serde_json::from_value(json!({"runs": true, "settle_window": 0.5})).unwrap();
    let answer = doc.run();
    let scenario: eom_core::document::scenario::Scenario =
        serde_json::from_value(doc.scenario.clone()).unwrap();
    let result = eom_core::solve::simulate::simulate(&scenario.validate().unwrap(), None).unwrap();
    let tail = |from: f64| {
        result
            .t
            .iter()
            .zip(&result.slosh[0].displacement)
            .filter(|(t, _)| **t >= from - 1e-9)
            .map(|(_, d)| d[0].hypot(d[1]))
            .fold(0.0, f64::max)
    };
    assert_eq!(answer.runs[0].metrics["settled_amplitude/0"], tail(1.5));
    assert!(tail(1.5) < tail(0.0), "the window must matter here");
    assert_eq!(answer.mode_labels, ["slosh 0"]);
    // Without a window: the last fifth of the 2 s run.
    doc.output = None;
    assert_eq!(doc.run().runs[0].metrics["settled_amplitude/0"], tail(1.6));
    // A window longer than the run is refused at its field.
    let mut bad: Value = serde_json::to_value(&doc).unwrap();
    bad["output"] = json!({"settle_window": 3});
    let err = CampaignDocument::from_json(&bad.to_string())
        .and_then(|d| d.validate())
        .unwrap_err()
        .to_string();
    assert!(err.contains("/output/settle_window"), "{err}");
}

/// An attitude is dispersed by a rotation composed on it, never component by component: 100
/// runs of 0.03 rad about each axis all fly (dispersing two quaternion components by 0.03 broke
/// the unit norm in 34 of 100), each run's attitude is `q ⊗ exp(θ/2)` of its recorded draws —
/// rebuilt here and flown alone, it gives the run's metrics — the draws spread as asked, and a
/// commanded profile turns knot by knot.
#[test]
fn an_attitude_is_dispersed_by_a_rotation() {
    use nalgebra::{Quaternion, UnitQuaternion, Vector3};
    let doc = spinning(
        100,
        json!([{"pointer": "/initial/attitude", "rotation": {"sd": [0.03, 0.03, 0.03]}}]),
        true,
    );
    doc.validate().unwrap();
    let answer = doc.run();
    assert_eq!(answer.failures, 0, "{:?}", answer.failure_reasons);
    for axis in ["roll", "pitch", "yaw"] {
        let key = format!("/initial/attitude/{axis}");
        let v: Vec<f64> = answer.runs.iter().map(|r| r.inputs[&key]).collect();
        let sd = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        // 100 draws: the sample sd within ±25 % of 0.03 (about 3.5 standard errors).
        assert!((sd / 0.03 - 1.0).abs() < 0.25, "{axis}: sd {sd}");
    }
    for run in &answer.runs[..3] {
        let theta = Vector3::new(
            run.inputs["/initial/attitude/roll"],
            run.inputs["/initial/attitude/pitch"],
            run.inputs["/initial/attitude/yaw"],
        );
        let q = UnitQuaternion::new_normalize(Quaternion::new(1.0, 0.0, 0.0, 0.0))
            * UnitQuaternion::from_scaled_axis(theta);
        let mut scenario = doc.scenario.clone();
        scenario["initial"]["attitude"] = json!([q.w, q.i, q.j, q.k]);
        let s: eom_core::document::scenario::Scenario = serde_json::from_value(scenario).unwrap();
        let r = eom_core::solve::simulate::simulate(&s.validate().unwrap(), None).unwrap();
        let peak = r.summary.unwrap().peak_rate;
        assert!((run.metrics["peak_rate"] - peak).abs() <= 1e-12 * peak);
    }
    // Not an attitude, a bad spread, a pointer dispersed twice: refused at the field.
    for (dispersions, pointer) in [
        (
            json!([{"pointer": "/vehicle/mass", "rotation": {"sd": [0.1, 0.1, 0.1]}}]),
            "/dispersions/0/pointer",
        ),
        (
            json!([{"pointer": "/initial/attitude", "rotation": {"sd": [0.1, -1, 0.1]}}]),
            "/dispersions/0/rotation/sd/1",
        ),
        (
            json!([{"pointer": "/vehicle/mass", "normal": {"mean": 9000, "sd": 1}},
                   {"pointer": "/vehicle/mass", "normal": {"mean": 9000, "sd": 2}}]),
            "/dispersions/1/pointer",
        ),
    ] {
        let mut bad = serde_json::to_value(&doc).unwrap();
        bad["dispersions"] = dispersions;
        let err = CampaignDocument::from_json(&bad.to_string())
            .and_then(|d| d.validate())
            .unwrap_err();
        assert!(
            err.errors.iter().any(|e| e.pointer == pointer),
            "{pointer}: {err}"
        );
    }
}

/// A run keeps its inputs only when the answer lists the runs: with `output.runs: false` a
/// shard's runs (what a campaign holds until its answer) carry their metrics and no inputs.
#[test]
fn runs_not_listed_keep_no_inputs() {
    let doc = |listed: bool| {
        json!({
            "scenario": serde_json::from_str::<Value>(eom_core::bundled::LANDER_PITCHOVER).unwrap(),
            "runs": 3, "seed": 3,
            "dispersions": [{"pointer": "/slosh/0/damping", "uniform": {"low": 5, "high": 10}}],
            "output": {"runs": listed}
        })
    };
    for listed in [true, false] {
        let campaign = CampaignDocument::from_json(&doc(listed).to_string()).unwrap();
        let part = campaign.shard(0, 1, &|| {});
        for run in &part.runs {
            assert_eq!(
                run.inputs.is_empty(),
                !listed,
                "listed {listed}: {:?}",
                run.inputs
            );
            assert!(!run.metrics.is_empty());
        }
    }
}
