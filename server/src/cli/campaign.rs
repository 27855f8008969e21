//! `slosh monte-carlo`: a campaign on every core, one shard of it, or the merge of its parts;
//! with its per-run table (`--table runs.parquet` or `runs.csv`) and its runs' time histories
//! (`--histories histories.parquet`, streamed a row group at a time); and `scripts`, the
//! cluster scripts ([`super::cluster`]).

use super::failure::Failure;
use super::{campaign_name, read_input, write_campaign_plot, write_json};
use anyhow::Context;
use eom_core::analysis::campaign::{CampaignDocument, CampaignPart, RunAnswer, table};
use std::path::{Path, PathBuf};

/// Most numbers one row group of the histories holds (runs × instants × signals; 2²¹ numbers,
/// 16 MiB): what a history table keeps in memory, whatever the campaign's size.
pub const HISTORY_GROUP_VALUES: usize = 1 << 21;

/// What a campaign writes besides its answer.
pub struct Outputs<'a> {
    /// The answer (or the part), stdout without it.
    pub answer: Option<&'a PathBuf>,
    /// The per-run table.
    pub table: Option<&'a Path>,
    /// The runs' time histories.
    pub histories: Option<&'a Path>,
    /// The figure.
    pub plot: Option<&'a Path>,
}

/// The format of a table file, by its extension.
enum TableFormat {
    Parquet,
    Csv,
}

fn table_format(path: &Path, flag: &str) -> Result<TableFormat, Failure> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("parquet") => Ok(TableFormat::Parquet),
        Some("csv") if flag == "--table" => Ok(TableFormat::Csv),
        _ => Err(Failure::invalid(format!(
            "{flag} {}: the file must end in {}",
            path.display(),
            if flag == "--table" {
                ".parquet or .csv"
            } else {
                ".parquet"
            }
        ))),
    }
}

/// Writes the per-run table of `runs` to `path` (Parquet or CSV, by its extension).
pub fn write_table(path: &Path, runs: &[RunAnswer]) -> Result<(), Failure> {
    let format = table_format(path, "--table")?;
    let columns = table::runs_table(runs);
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut out = std::io::BufWriter::new(file);
    match format {
        TableFormat::Parquet => crate::render::table::write_parquet(&mut out, &columns)
            .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))?,
        TableFormat::Csv => {
            std::io::Write::write_all(&mut out, crate::render::table::to_csv(&columns).as_bytes())
                .with_context(|| format!("writing {}", path.display()))?
        }
    }
    std::io::Write::flush(&mut out).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// `output.histories` and `--histories` go together: the histories are in no answer, so
/// asking for them without a file to write them to (or the reverse) is a mistake.
fn check_histories(doc: &CampaignDocument, histories: Option<&Path>) -> Result<(), Failure> {
    let asked = doc.output.as_ref().is_some_and(|o| o.histories.is_some());
    match (asked, histories) {
        (true, None) => Err(Failure::invalid(
            "/output/histories: the histories are written to a file, not the answer: give --histories FILE.parquet".into(),
        )),
        (false, Some(_)) => Err(Failure::invalid(
            "--histories: the campaign has no `output.histories` (its signals and interval)".into(),
        )),
        (_, Some(path)) => table_format(path, "--histories").map(|_| ()),
        (false, None) => Ok(()),
    }
}

/// The runs of `range` on `pool`, `tick` as each finishes. With `histories`, in groups of
/// at most [`HISTORY_GROUP_VALUES`] numbers, each group's histories written as one row group
/// and dropped before the next group runs.
pub fn run_runs(
    doc: &CampaignDocument,
    range: std::ops::Range<usize>,
    pool: &rayon::ThreadPool,
    tick: &(dyn Fn() + Sync),
    histories: Option<&Path>,
) -> Result<Vec<RunAnswer>, Failure> {
    let Some(path) = histories else {
        return Ok(pool.install(|| doc.run_range(range, tick)));
    };
    let (times, signals) = (doc.history_times(), doc.history_signals());
    let per_run = (times.len() * signals.len()).max(1);
    // At least one run a thread in a group, so that the pool is kept busy.
    let group = (HISTORY_GROUP_VALUES / per_run).max(pool.current_num_threads());
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let failed = |e: parquet::errors::ParquetError| {
        Failure::from(anyhow::anyhow!("writing {}: {e}", path.display()))
    };
    let mut writer =
        crate::render::table::HistoryWriter::new(std::io::BufWriter::new(file), signals)
            .map_err(failed)?;
    let mut runs = Vec::with_capacity(range.len());
    let mut start = range.start;
    while start < range.end {
        let end = (start + group).min(range.end);
        let mut done = pool.install(|| doc.run_range_with_histories(start..end, tick));
        let held: Vec<_> = (done.iter())
            .filter(|r| !r.histories.is_empty())
            .map(|r| (r.index, &r.histories))
            .collect();
        writer.write_runs(&times, &held).map_err(failed)?;
        for r in &mut done {
            r.histories = Default::default();
        }
        runs.extend(done);
        start = end;
    }
    writer.finish().map_err(failed)?;
    Ok(runs)
}

/// `slosh monte-carlo FILE`: the whole campaign, or shard `K/N` of it as a part.
pub fn run(
    file: &str,
    threads: Option<usize>,
    shard: Option<&str>,
    out: Outputs<'_>,
) -> Result<(), Failure> {
    let doc = CampaignDocument::from_json(&read_input(file)?)?;
    doc.validate()?;
    check_histories(&doc, out.histories)?;
    if let Some(path) = out.table {
        table_format(path, "--table")?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Failure::invalid(format!("--threads: {e}")))?;
    // A progress bar on stderr when it is a terminal, nothing otherwise.
    let progress = |runs: usize| {
        use std::io::IsTerminal;
        if std::io::stderr().is_terminal() {
            indicatif::ProgressBar::new(runs as u64)
        } else {
            indicatif::ProgressBar::hidden()
        }
    };
    let range = match shard {
        Some(_) if out.plot.is_some() => {
            return Err(Failure::invalid(
                "--plot draws a whole campaign: plot the merged answer (`slosh monte-carlo merge … --plot`)".into(),
            ));
        }
        Some(spec) => {
            let (k, n) = parse_shard(spec)?;
            doc.shard_range(k, n)
        }
        None => 0..doc.runs,
    };
    let bar = progress(range.len());
    // The table's rows want each run's draws, which a campaign without a run list drops.
    let runner = match out.table {
        Some(_) => doc.with_inputs_kept(),
        None => doc.clone(),
    };
    let runs = run_runs(&runner, range, &pool, &|| bar.inc(1), out.histories)?;
    bar.finish_and_clear();
    if let Some(path) = out.table {
        write_table(path, &runs)?;
    }
    match shard {
        Some(spec) => {
            let (k, n) = parse_shard(spec)?;
            let part = CampaignPart {
                campaign: doc,
                shard: [k, n],
                runs,
            };
            write_json(out.answer, &part)?;
        }
        None => {
            let answer = doc.answer(runs);
            write_json(out.answer, &answer)?;
            if let Some(path) = out.plot {
                write_campaign_plot(path, &answer, &campaign_name(&doc))?;
            }
        }
    }
    Ok(())
}

/// `K/N` with `K < N`.
fn parse_shard(spec: &str) -> Result<(usize, usize), Failure> {
    let bad = || {
        Failure::invalid(format!(
            "--shard must be K/N with 0 ≤ K < N, found `{spec}`"
        ))
    };
    let (k, n) = spec.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (k.parse().map_err(|_| bad())?, n.parse().map_err(|_| bad())?);
    if k >= n {
        return Err(bad());
    }
    Ok((k, n))
}

/// `slosh monte-carlo merge PARTS…`: the answer of the whole campaign, its per-run table in
/// run order, and its shards' histories joined.
pub fn merge(
    parts: &[String],
    part_histories: &[PathBuf],
    out: Outputs<'_>,
) -> Result<(), Failure> {
    if let Some(path) = out.table {
        table_format(path, "--table")?;
    }
    if let Some(path) = out.histories {
        table_format(path, "--histories")?;
    }
    let mut read = Vec::new();
    for part in parts {
        let p: CampaignPart = serde_json::from_str(&read_input(part)?)
            .map_err(|e| Failure::invalid(format!("{part}: not a campaign part: {e}")))?;
        read.push((part.clone(), p));
    }
    let shards = read.first().map_or(1, |(_, p)| p.shard[1]);
    let (campaign, runs) =
        eom_core::analysis::campaign::join(read).map_err(|e| Failure::invalid(e.to_string()))?;
    if let Some(path) = out.table {
        write_table(path, &runs)?;
    }
    if let Some(path) = out.histories {
        join_histories(&campaign, shards, &runs, part_histories, path)?;
    }
    let answer = campaign.answer(runs);
    write_json(out.answer, &answer)?;
    match out.plot {
        Some(path) => write_campaign_plot(path, &answer, "campaign"),
        None => Ok(()),
    }
}

/// The shards' history files joined into `path` in run order, each file given to the shard
/// its runs belong to (of `n`): a file holding runs of two shards, two files of one shard, or
/// no file for a shard with a run that succeeded are refused, naming them.
fn join_histories(
    campaign: &CampaignDocument,
    n: usize,
    runs: &[RunAnswer],
    files: &[PathBuf],
    path: &Path,
) -> Result<(), Failure> {
    use crate::render::table::{HistoryFile, concat_histories};
    if campaign
        .output
        .as_ref()
        .is_none_or(|o| o.histories.is_none())
    {
        return Err(Failure::invalid(
            "--histories: the campaign has no `output.histories` (its signals and interval)".into(),
        ));
    }
    let shard_of = |run: usize| (0..n).find(|&k| campaign.shard_range(k, n).contains(&run));
    let mut by_shard: Vec<Option<(String, HistoryFile)>> = (0..n).map(|_| None).collect();
    for file in files {
        let name = file.display().to_string();
        let opened =
            HistoryFile::open(file).map_err(|e| Failure::invalid(format!("{name}: {e}")))?;
        let Some((first, last)) = opened.runs else {
            continue; // no run of its shard succeeded
        };
        let Some(k) = shard_of(first).filter(|&k| shard_of(last) == Some(k)) else {
            return Err(Failure::invalid(format!(
                "{name} holds runs {first} to {last}, not those of one shard of {n}"
            )));
        };
        if let Some((other, _)) = &by_shard[k] {
            return Err(Failure::invalid(format!(
                "{other} and {name} are both the histories of shard {k}/{n}: give each shard's once"
            )));
        }
        by_shard[k] = Some((name, opened));
    }
    for (k, given) in by_shard.iter().enumerate() {
        let range = campaign.shard_range(k, n);
        if given.is_none() && runs[range.clone()].iter().any(|r| r.status == "ok") {
            return Err(Failure::invalid(format!(
                "the histories of shard {k}/{n} (runs {}-{}) are not given: add its --histories file to --part-histories",
                range.start,
                range.end - 1
            )));
        }
    }
    let ordered: Vec<HistoryFile> = by_shard.into_iter().flatten().map(|(_, f)| f).collect();
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    concat_histories(std::io::BufWriter::new(file), &ordered)
        .map_err(|e| Failure::invalid(format!("--part-histories: {e}")))?;
    Ok(())
}

/// `slosh monte-carlo scripts DIR`: the Slurm and Kubernetes scripts of docs/cluster.
pub fn scripts(dir: &Path) -> Result<(), Failure> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for (name, text) in super::cluster::files() {
        let path = dir.join(name);
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        if name.ends_with(".sh") {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755))
                .with_context(|| format!("writing {}", path.display()))?;
        }
    }
    Ok(())
}
