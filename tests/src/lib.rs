//! Shared helpers of the workspace integration tests: the reference data and the error metric of
//! `tests/reference/README.md`.
//!
//! For each signal the largest per-sample error (Euclidean norm of the vector difference; for the
//! attitude, the rotation angle between the two quaternions, sign-blind) is divided by a scale
//! taken from the reference, floored: rates by their peak norm (≥ 0.01 rad/s), attitude by its
//! largest rotation from the initial attitude (≥ 0.1 rad), position and velocity by their largest
//! change from the initial value (≥ 1 m, ≥ 0.1 m/s), slosh displacement and velocity by their
//! peak norm (≥ 1 mm, ≥ 1 mm/s).

use eom_core::solve::simulate::SimulationResult;
use std::path::PathBuf;

/// Where the reference data lives in the repository.
pub fn reference_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("reference")
}

/// The scenario and result JSON texts of one reference.
///
/// `name` may name a folder of the references first (`closed-loop/pub-closed-loop-gimbal`).
pub fn load_reference(name: &str) -> (String, String) {
    let (folder, name) = name.rsplit_once('/').unwrap_or(("", name));
    let dir = reference_dir().join(folder);
    let scenario = std::fs::read_to_string(dir.join("scenarios").join(format!("{name}.json")))
        .expect("reference scenario");
    let result = std::fs::read_to_string(dir.join("results").join(format!("{name}.json")))
        .expect("reference result");
    (scenario, result)
}

/// One signal's ratio of largest error to scale.
#[derive(Clone, Debug)]
pub struct Ratio {
    /// Signal name (`rates`, `slosh[1].displacement`, …).
    pub signal: String,
    /// Largest error divided by the floored scale.
    pub ratio: f64,
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The larger of two errors, NaN if either is: a sample that is not a number is the worst
/// error there is, never a zero one (`f64::max` would drop it).
fn worse(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// Rotation angle between two unit quaternions, sign-blind; NaN if either is not a number.
pub fn angle_between(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let na = norm(a);
    let nb = norm(b);
    let dot = (a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>() / (na * nb)).abs();
    if dot.is_nan() {
        return f64::NAN;
    }
    2.0 * dot.min(1.0).acos()
}

fn vector_signal<const N: usize>(
    name: &str,
    ours: &[[f64; N]],
    reference: &[[f64; N]],
    from_initial: bool,
    floor: f64,
) -> Ratio {
    let base = reference[0];
    let scale = reference
        .iter()
        .map(|r| {
            if from_initial {
                diff(r, &base)
            } else {
                norm(r)
            }
        })
        .fold(0.0, f64::max)
        .max(floor);
    let worst = ours
        .iter()
        .zip(reference)
        .map(|(a, b)| diff(a, b))
        .fold(0.0, worse);
    Ratio {
        signal: name.to_string(),
        ratio: worst / scale,
    }
}

/// Every signal's ratio; panics if the time grids differ (results must not be interpolated).
pub fn compare(ours: &SimulationResult, reference: &SimulationResult) -> Vec<Ratio> {
    assert_eq!(
        ours.t.len(),
        reference.t.len(),
        "sample count differs from the reference"
    );
    for (a, b) in ours.t.iter().zip(&reference.t) {
        assert!(
            (a - b).abs() <= 1e-9,
            "sample time {a} differs from the reference's {b}"
        );
    }
    let mut out = vec![
        vector_signal("rates", &ours.rates, &reference.rates, false, 0.01),
        vector_signal("position", &ours.position, &reference.position, true, 1.0),
        vector_signal("velocity", &ours.velocity, &reference.velocity, true, 0.1),
    ];
    let q0 = reference.attitude[0];
    let att_scale = reference
        .attitude
        .iter()
        .map(|q| angle_between(q, &q0))
        .fold(0.0, f64::max)
        .max(0.1);
    let att_err = ours
        .attitude
        .iter()
        .zip(&reference.attitude)
        .map(|(a, b)| angle_between(a, b))
        .fold(0.0, worse);
    out.push(Ratio {
        signal: "attitude".into(),
        ratio: att_err / att_scale,
    });
    assert_eq!(
        ours.slosh.len(),
        reference.slosh.len(),
        "mode count differs"
    );
    for (j, (a, b)) in ours.slosh.iter().zip(&reference.slosh).enumerate() {
        out.push(vector_signal(
            &format!("slosh[{j}].displacement"),
            &a.displacement,
            &b.displacement,
            false,
            1e-3,
        ));
        out.push(vector_signal(
            &format!("slosh[{j}].velocity"),
            &a.velocity,
            &b.velocity,
            false,
            1e-3,
        ));
    }
    out
}

/// The largest ratio over every signal, with its name; a NaN ratio is the worst (and fails any
/// `ratio <= tolerance`).
pub fn worst(ratios: &[Ratio]) -> (String, f64) {
    ratios
        .iter()
        .map(|r| (r.signal.clone(), r.ratio))
        .fold((String::new(), 0.0), |acc, r| {
            if acc.1.is_nan() || !(r.1.is_nan() || r.1 > acc.1) {
                acc
            } else {
                r
            }
        })
}

/// Random edits of a valid document for property tests: at the place `path` leads to (each
/// index taken modulo the object's or array's size), a number replaced, a sign flipped, or the
/// value retyped (string, null, array, object).
pub fn mutate(doc: &mut serde_json::Value, path: &[usize], action: u8, number: f64) {
    fn walk<'a>(v: &'a mut serde_json::Value, path: &[usize]) -> &'a mut serde_json::Value {
        let Some((&first, rest)) = path.split_first() else {
            return v;
        };
        let len = match &*v {
            serde_json::Value::Object(map) => map.len(),
            serde_json::Value::Array(items) => items.len(),
            _ => 0,
        };
        if len == 0 {
            return v;
        }
        let child = match v {
            serde_json::Value::Object(map) => {
                let key = map.keys().nth(first % len).unwrap().clone();
                map.get_mut(&key).unwrap()
            }
            serde_json::Value::Array(items) => &mut items[first % len],
            _ => unreachable!(),
        };
        walk(child, rest)
    }
    let target = walk(doc, path);
    *target = match action % 6 {
        0 => serde_json::json!(number),
        1 => serde_json::json!(-number.abs()),
        2 => serde_json::json!("text"),
        3 => serde_json::json!(null),
        4 => serde_json::json!([number, number]),
        _ => serde_json::json!({}),
    };
}

/// The terms the catalogue requires, by name.
pub const CATALOGUE: [&str; 10] = [
    "euler",
    "centrifugal",
    "coriolis",
    "relative",
    "gyroscopic",
    "offset_moment",
    "displaced_arm",
    "slosh_reaction",
    "spring",
    "damping",
];

/// The growth rate (1/s) of an oscillation's envelope: the least-squares slope of `ln|z|` at
/// its local peaks after time `after` (the other roots' transients gone), and how many peaks.
pub fn envelope_growth(t: &[f64], z: &[f64], after: f64) -> (f64, usize) {
    let peaks: Vec<(f64, f64)> = (1..z.len() - 1)
        .filter(|&k| t[k] > after && z[k].abs() > z[k - 1].abs() && z[k].abs() >= z[k + 1].abs())
        .map(|k| (t[k], z[k].abs().ln()))
        .collect();
    let n = peaks.len() as f64;
    let (mt, my) = (
        peaks.iter().map(|p| p.0).sum::<f64>() / n,
        peaks.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let slope = peaks.iter().map(|p| (p.0 - mt) * (p.1 - my)).sum::<f64>()
        / peaks.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
    (slope, peaks.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One NaN sample anywhere makes the signal's ratio NaN and the worst ratio that signal's:
    /// the reference test's `ratio <= 1e-6` then fails, where folding with `f64::max` scored it
    /// zero.
    #[test]
    fn a_nan_sample_is_the_worst_error() {
        let (_, text) = load_reference("pub-pitch-slew-two-tanks");
        let reference: SimulationResult = serde_json::from_str(&text).unwrap();
        let mut ours = reference.clone();
        assert_eq!(worst(&compare(&ours, &reference)).1, 0.0);
        ours.rates[7][1] = f64::NAN;
        let (signal, ratio) = worst(&compare(&ours, &reference));
        assert!(ratio.is_nan() && signal == "rates", "{signal}: {ratio}");
        let mut ours = reference.clone();
        ours.attitude[3][0] = f64::NAN;
        let (signal, ratio) = worst(&compare(&ours, &reference));
        assert!(ratio.is_nan() && signal == "attitude", "{signal}: {ratio}");
        assert!(angle_between(&[f64::NAN, 0.0, 0.0, 0.0], &[1.0, 0.0, 0.0, 0.0]).is_nan());
        let mut ours = reference.clone();
        ours.slosh[1].velocity[2][0] = f64::NAN;
        // The reference tests' check, `ratio <= 1e-6`, fails on it.
        let ratio = worst(&compare(&ours, &reference)).1;
        assert!(ratio.partial_cmp(&1e-6) != Some(std::cmp::Ordering::Less));
    }
}
