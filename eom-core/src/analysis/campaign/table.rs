//! A campaign's runs as a table, one row per run, for the tools analysts load campaigns into
//! (pandas, MATLAB, a spreadsheet): the layout only — its encodings, Apache Parquet and CSV,
//! are the CLI's and the service's.
//!
//! | column | type | value |
//! |---|---|---|
//! | `index` | integer | the run's index (its draws depend on the seed and this alone) |
//! | `status` | text | `ok` or `failed` |
//! | `failure` | text, null when ok | the kind of failure ([`RunFailure::kind`](super::RunFailure::kind)) |
//! | `reason` | text, null when ok | the whole message |
//! | `/pointer` | number | each dispersed input by its JSON pointer (`/slosh/0/damping`, `/initial/attitude/pitch`) |
//! | metric | number, null when not measured | each metric (`peak_rate`, `msd/settled_amplitude/0`) |
//!
//! Inputs sort before metrics (pointers begin with `/`), each group by name; a column is there
//! when any run has it, and a run without it (a failed run's metrics) holds null. The numbers
//! are the answer's, to the bit.

use super::RunAnswer;
use std::collections::BTreeSet;

/// One column's values, a value per run.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// Whole numbers (the run index).
    Index(Vec<u64>),
    /// Text, null where absent.
    Text(Vec<Option<String>>),
    /// Numbers, null where absent.
    Number(Vec<Option<f64>>),
}

/// A named column.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    /// Its name.
    pub name: String,
    /// Its values.
    pub values: Values,
}

/// The per-run table of a campaign's runs (in the order given: index order for an answer's).
pub fn runs_table(runs: &[RunAnswer]) -> Vec<Column> {
    let column = |name: &str, values| Column {
        name: name.into(),
        values,
    };
    let mut table = vec![
        column(
            "index",
            Values::Index(runs.iter().map(|r| r.index as u64).collect()),
        ),
        column(
            "status",
            Values::Text(runs.iter().map(|r| Some(r.status.clone())).collect()),
        ),
        column(
            "failure",
            Values::Text(runs.iter().map(|r| r.failure.clone()).collect()),
        ),
        column(
            "reason",
            Values::Text(runs.iter().map(|r| r.reason.clone()).collect()),
        ),
    ];
    let inputs: BTreeSet<&String> = runs.iter().flat_map(|r| r.inputs.keys()).collect();
    let metrics: BTreeSet<&String> = runs.iter().flat_map(|r| r.metrics.keys()).collect();
    for name in inputs {
        let values = runs.iter().map(|r| r.inputs.get(name).copied()).collect();
        table.push(column(name, Values::Number(values)));
    }
    for name in metrics {
        let values = runs.iter().map(|r| r.metrics.get(name).copied()).collect();
        table.push(column(name, Values::Number(values)));
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn run(index: usize, ok: bool) -> RunAnswer {
        RunAnswer {
            index,
            status: if ok { "ok" } else { "failed" }.into(),
            reason: (!ok).then(|| "simulation failed: step budget".into()),
            failure: (!ok).then(|| "step budget exhausted".into()),
            inputs: BTreeMap::from([("/slosh/0/damping".into(), 0.1 * index as f64)]),
            metrics: if ok {
                BTreeMap::from([
                    ("peak_rate".into(), index as f64),
                    ("msd/peak_rate".into(), -(index as f64)),
                ])
            } else {
                BTreeMap::new()
            },
            series: BTreeMap::new(),
            histories: BTreeMap::new(),
        }
    }

    #[test]
    fn a_row_per_run_inputs_then_metrics_and_null_where_a_run_has_none() {
        let table = runs_table(&[run(3, true), run(4, false), run(5, true)]);
        let names: Vec<&str> = table.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "index",
                "status",
                "failure",
                "reason",
                "/slosh/0/damping",
                "msd/peak_rate",
                "peak_rate"
            ]
        );
        assert_eq!(table[0].values, Values::Index(vec![3, 4, 5]));
        assert_eq!(
            table[2].values,
            Values::Text(vec![None, Some("step budget exhausted".into()), None])
        );
        assert_eq!(
            table[4].values,
            Values::Number(vec![Some(0.1 * 3.0), Some(0.1 * 4.0), Some(0.1 * 5.0)])
        );
        assert_eq!(
            table[6].values,
            Values::Number(vec![Some(3.0), None, Some(5.0)])
        );
    }
}
