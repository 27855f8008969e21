//! A campaign's tables (`--table runs.parquet`, `runs.csv`, `--histories histories.parquet`)
//! read back — the Parquet files by the `parquet` crate's reader, the CSV by hand — and every
//! number compared, to the bit, with the JSON answer the same command wrote; the histories'
//! memory held to one row group.

use crate::cli::slosh;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::Field;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A directory of this test's own, emptied first.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("slosh-tables-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The reference pendulum-and-MSD coast cut to 4 s (201 samples), its pendulum's damping
/// drawn across zero so that some runs are invalid and fail; every run's rate and MSD
/// displacement kept both as an envelope on every sample (each run overlaid) and as a history
/// every sample: two paths to the same numbers.
pub(crate) fn campaign() -> Value {
    let (scenario, _) = tests::load_reference("pub-pendulum-over-horizontal-coast");
    let mut scenario: Value = serde_json::from_str(&scenario).unwrap();
    scenario["duration"] = json!(4.0);
    json!({
        "scenario": scenario, "runs": 9, "seed": 29,
        "dispersions": [{"pointer": "/slosh/0/damping", "uniform": {"low": -0.2, "high": 0.6}},
                        {"pointer": "/initial/rates/1", "normal": {"mean": 0.02, "sd": 0.01}}],
        "output": {"envelopes": ["rate", "displacement/1"], "points": 201, "overlay": 9,
                   "histories": {"signals": ["rate", "displacement/1"], "interval": 0.02}}
    })
}

/// Every row of a Parquet file, as its columns by name.
fn parquet_rows(path: &Path) -> Vec<Vec<(String, Field)>> {
    let reader = SerializedFileReader::try_from(path).unwrap();
    reader
        .get_row_iter(None)
        .unwrap()
        .map(|row| {
            let row = row.unwrap();
            (row.get_column_iter())
                .map(|(name, field)| (name.clone(), field.clone()))
                .collect()
        })
        .collect()
}

/// A run's cell, as the answer has it: `Field` of the run's value in that column.
fn expected_cell(run: &Value, column: &str) -> Field {
    let text = |key: &str| {
        run[key]
            .as_str()
            .map_or(Field::Null, |s| Field::Str(s.into()))
    };
    match column {
        "index" => Field::Long(run["index"].as_i64().unwrap()),
        "status" => text("status"),
        "failure" => text("failure"),
        "reason" => text("reason"),
        name => {
            let group = if name.starts_with('/') {
                "inputs"
            } else {
                "metrics"
            };
            run[group][name].as_f64().map_or(Field::Null, Field::Double)
        }
    }
}

/// The columns a table of these runs must have: the four, then every input and metric.
fn expected_columns(runs: &[Value]) -> Vec<String> {
    let mut inputs = std::collections::BTreeSet::new();
    let mut metrics = std::collections::BTreeSet::new();
    for r in runs {
        inputs.extend(r["inputs"].as_object().unwrap().keys().cloned());
        metrics.extend(r["metrics"].as_object().unwrap().keys().cloned());
    }
    ["index", "status", "failure", "reason"]
        .map(String::from)
        .into_iter()
        .chain(inputs)
        .chain(metrics)
        .collect()
}

/// CSV's fields, RFC 4180: quoted fields may hold commas, doubled quotes and line breaks.
fn csv_rows(text: &str) -> Vec<Vec<String>> {
    let (mut rows, mut row, mut field) = (Vec::new(), Vec::new(), String::new());
    let mut chars = text.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            (true, '"') => quoted = false,
            (true, c) => field.push(c),
            (false, '"') => quoted = true,
            (false, ',') => row.push(std::mem::take(&mut field)),
            (false, '\n') => {
                row.push(std::mem::take(&mut field));
                rows.push(std::mem::take(&mut row));
            }
            (false, c) => field.push(c),
        }
    }
    rows
}

fn ok(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The per-run table in Parquet and CSV holds, for every run in index order, its status,
/// failure and reason, every input and every metric, each number the answer's to the bit and
/// null where a failed run has none; the histories hold every sample of every run that ran,
/// equal to the same run's overlaid envelope; and a campaign sharded in three and merged
/// writes the same table, byte for byte.
#[test]
fn tables_hold_every_number_of_the_answer_to_the_bit() {
    let dir = scratch("bits");
    let doc = dir.join("campaign.json");
    std::fs::write(&doc, campaign().to_string()).unwrap();
    let at = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let run = |extra: &[&str]| {
        let mut args = vec!["monte-carlo", doc.to_str().unwrap()];
        args.extend(extra);
        let out = slosh(&args, None);
        ok(&out);
        out
    };
    let out = run(&[
        "--table",
        &at("runs.parquet"),
        "--histories",
        &at("h.parquet"),
    ]);
    let whole = out.stdout;
    let answer: Value = serde_json::from_slice(&whole).unwrap();
    let runs = answer["runs"].as_array().unwrap();
    let failed = runs.iter().filter(|r| r["status"] == "failed").count();
    assert!(
        (1..runs.len()).contains(&failed),
        "some runs fail, some do not: {failed} of {}",
        runs.len()
    );

    // Parquet: every cell.
    let rows = parquet_rows(&dir.join("runs.parquet"));
    let columns = expected_columns(runs);
    assert_eq!(rows.len(), runs.len());
    for (row, run) in rows.iter().zip(runs) {
        let names: Vec<&String> = row.iter().map(|(n, _)| n).collect();
        assert_eq!(names, columns.iter().collect::<Vec<_>>());
        for (name, field) in row {
            let expected = expected_cell(run, name);
            match (field, &expected) {
                (Field::Double(a), Field::Double(b)) => {
                    assert_eq!(a.to_bits(), b.to_bits(), "run {} {name}", run["index"])
                }
                _ => assert_eq!(field, &expected, "run {} {name}", run["index"]),
            }
        }
    }

    // CSV: the same cells as text, numbers reading back to the same bits.
    run(&["--table", &at("runs.csv"), "--histories", &at("h2.parquet")]);
    let csv = csv_rows(&std::fs::read_to_string(dir.join("runs.csv")).unwrap());
    assert_eq!(csv[0], columns);
    assert_eq!(csv.len(), runs.len() + 1);
    for (row, run) in csv[1..].iter().zip(runs) {
        for (name, cell) in columns.iter().zip(row) {
            match expected_cell(run, name) {
                Field::Null => assert_eq!(cell, "", "run {} {name}", run["index"]),
                Field::Str(s) => assert_eq!(cell, &s),
                Field::Long(i) => assert_eq!(cell, &i.to_string()),
                Field::Double(x) => {
                    assert_eq!(
                        cell.parse::<f64>().unwrap().to_bits(),
                        x.to_bits(),
                        "{name}"
                    )
                }
                other => panic!("{other:?}"),
            }
        }
    }

    // The histories: a row per sample of every run that ran, in run order, equal to the
    // envelope's overlay of that run.
    let history = parquet_rows(&dir.join("h.parquet"));
    let envelope = |signal: &str| {
        let e = (answer["envelopes"].as_array().unwrap().iter())
            .find(|e| e["signal"] == signal)
            .unwrap();
        let by_run: BTreeMap<i64, Vec<f64>> = (e["runs"].as_array().unwrap().iter())
            .map(|r| {
                let v = r["values"].as_array().unwrap().iter();
                (
                    r["index"].as_i64().unwrap(),
                    v.map(|x| x.as_f64().unwrap()).collect(),
                )
            })
            .collect();
        let t: Vec<f64> = e["t"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        (t, by_run)
    };
    let (t, rate) = envelope("rate");
    let (_, displacement) = envelope("displacement/1");
    assert_eq!(t.len(), 201);
    assert_eq!(history.len(), (runs.len() - failed) * t.len());
    let ran: Vec<i64> = rate.keys().copied().collect();
    for (k, row) in history.iter().enumerate() {
        let (run, sample) = (ran[k / t.len()], k % t.len());
        let cell = |i: usize| match &row[i].1 {
            Field::Double(x) => x.to_bits(),
            other => panic!("{other:?}"),
        };
        let names: Vec<&str> = row.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["run", "time", "rate", "displacement/1"]);
        assert_eq!(row[0].1, Field::Long(run));
        assert_eq!(cell(1), t[sample].to_bits());
        assert_eq!(
            cell(2),
            rate[&run][sample].to_bits(),
            "run {run} rate at {sample}"
        );
        assert_eq!(cell(3), displacement[&run][sample].to_bits());
    }

    // Sharded in three, each writing its table, and merged: the whole campaign's table.
    let mut parts = Vec::new();
    for k in 0..3 {
        let (part, shard) = (at(&format!("part-{k}.json")), format!("{k}/3"));
        let table = at(&format!("runs-{k}.parquet"));
        let history = at(&format!("h-{k}.parquet"));
        run(&[
            "--shard",
            &shard,
            "-o",
            &part,
            "--table",
            &table,
            "--histories",
            &history,
        ]);
        assert_eq!(
            parquet_rows(Path::new(&table)).len(),
            (k * 9 / 3..(k + 1) * 9 / 3).len()
        );
        parts.push(part);
    }
    let mut args = vec!["monte-carlo", "merge"];
    args.extend(parts.iter().map(String::as_str));
    let merged = at("merged.parquet");
    args.extend(["--table", &merged]);
    let out = slosh(&args, None);
    ok(&out);
    assert!(
        out.stdout == whole,
        "the merged answer is the whole campaign's"
    );
    assert!(
        std::fs::read(&merged).unwrap() == std::fs::read(dir.join("runs.parquet")).unwrap(),
        "the merged table is the whole campaign's, byte for byte"
    );
    // The shards' histories, given in any order, joined: the whole campaign's rows (in three
    // row groups, one a shard, where the whole campaign wrote one).
    let merge_histories = |files: &[usize]| {
        let mut args = vec!["monte-carlo".to_string(), "merge".into()];
        args.extend(parts.iter().cloned());
        args.extend([
            "--histories".into(),
            at("merged-h.parquet"),
            "--part-histories".into(),
        ]);
        args.extend(files.iter().map(|k| at(&format!("h-{k}.parquet"))));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        slosh(&args, None)
    };
    ok(&merge_histories(&[2, 0, 1]));
    assert!(
        parquet_rows(&dir.join("merged-h.parquet")) == history,
        "the joined histories are the whole campaign's, row for row"
    );
    for (files, says) in [
        (
            &[0, 2][..],
            "the histories of shard 1/3 (runs 3-5) are not given",
        ),
        (&[0, 1, 1, 2][..], "are both the histories of shard 1/3"),
    ] {
        let out = merge_histories(files);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(says), "{files:?}: {stderr}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `output.histories` without `--histories`, the reverse, and a table of an unknown kind are
/// refused in one line naming what is wrong, before any run.
#[test]
fn histories_and_tables_are_asked_for_consistently() {
    let dir = scratch("asked");
    let doc = dir.join("campaign.json");
    std::fs::write(&doc, campaign().to_string()).unwrap();
    let mut without = campaign();
    without["output"]
        .as_object_mut()
        .unwrap()
        .remove("histories");
    let plain = dir.join("plain.json");
    std::fs::write(&plain, without.to_string()).unwrap();
    let (doc, plain) = (doc.to_str().unwrap(), plain.to_str().unwrap());
    for (args, says) in [
        (vec![doc], "/output/histories"),
        (vec![plain, "--histories", "h.parquet"], "--histories"),
        (vec![doc, "--histories", "h.csv"], ".parquet"),
        (vec![plain, "--table", "runs.xlsx"], "--table runs.xlsx"),
    ] {
        let mut full = vec!["monte-carlo"];
        full.extend(args);
        let out = slosh(&full, None);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{full:?}: {stderr}");
        assert!(
            stderr.contains(says) && stderr.lines().count() == 1,
            "{full:?}: {stderr}"
        );
    }
    let mut bad = campaign();
    bad["output"]["histories"] = json!({"signals": ["rate", "speed", "rate"], "interval": 0.001});
    let out = slosh(
        &["monte-carlo", "-", "--histories", "h.parquet"],
        Some(&bad.to_string()),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    for field in [
        "/output/histories/signals/1",
        "/output/histories/signals/2",
        "/output/histories/interval",
    ] {
        assert!(stderr.contains(field), "{field}: {stderr}");
    }
    std::fs::remove_dir_all(dir).ok();
}

/// A campaign whose histories (2400 runs × 14 001 samples × 10 signals: 3.4 × 10⁸ numbers,
/// 3.2 GB of Parquet) are more than 10 times the 300 MiB this test allows the process, and 160
/// times a row group's 16 MiB, completes with its peak RSS under 300 MiB: the histories are
/// written a row group at a time and dropped, never held. The file's rows are all there.
#[test]
fn histories_larger_than_memory_are_streamed_in_bounded_memory() {
    let dir = scratch("rss");
    let (scenario, _) = tests::load_reference("pub-pendulum-over-horizontal-coast");
    let mut scenario: Value = serde_json::from_str(&scenario).unwrap();
    scenario["output_interval"] = json!(0.001);
    let signals = [
        "rate",
        "rates/0",
        "rates/1",
        "rates/2",
        "displacement/0",
        "displacement/0/y",
        "displacement/0/z",
        "displacement/1",
        "displacement/1/y",
        "displacement/1/z",
    ];
    let doc = json!({
        "scenario": scenario, "runs": 2400, "seed": 3,
        "dispersions": [{"pointer": "/initial/rates/1", "normal": {"mean": 0.02, "sd": 0.01}}],
        "output": {"runs": false, "histories": {"signals": signals, "interval": 0.001}}
    });
    std::fs::write(dir.join("campaign.json"), doc.to_string()).unwrap();
    let histories = dir.join("histories.parquet");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_slosh"))
        .arg("monte-carlo")
        .arg(dir.join("campaign.json"))
        .arg("-o")
        .arg(dir.join("answer.json"))
        .arg("--histories")
        .arg(&histories)
        .spawn()
        .unwrap();
    // The child's peak RSS (the kernel's high-water mark), read every 20 ms until it ends:
    // the last reading misses at most the last 20 ms, and memory that grew with the histories
    // would have passed the bound long before.
    let status_file = format!("/proc/{}/status", child.id());
    let mut peak_kib = 0u64;
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        let hwm = std::fs::read_to_string(&status_file).ok().and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("VmHWM:"))?.to_string();
            line.split_whitespace().nth(1)?.parse::<u64>().ok()
        });
        peak_kib = peak_kib.max(hwm.unwrap_or(0));
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    assert!(status.success());
    let peak_mib = peak_kib as f64 / 1024.0;
    let size = std::fs::metadata(&histories).unwrap().len();
    let rows = SerializedFileReader::try_from(histories.as_path())
        .unwrap()
        .metadata()
        .file_metadata()
        .num_rows();
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(rows, 2400 * 14_001);
    assert!(size > 10 * 300 * (1 << 20), "{size} bytes of histories");
    assert!(peak_mib < 300.0, "peak RSS {peak_mib:.0} MiB");
}
