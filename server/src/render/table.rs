//! A campaign's tables written out ([`eom_core::analysis::campaign::table`]): Apache Parquet,
//! which pandas (`pd.read_parquet`), pyarrow and MATLAB (`parquetread`) load with their column
//! types, and CSV for small campaigns and spreadsheets.
//!
//! Parquet through the `parquet` crate's column writers, without its Arrow layer: every column
//! is a flat INT64, DOUBLE or UTF-8 BYTE_ARRAY, optional where a run may lack it, uncompressed
//! (the numbers are simulation output, which compresses poorly, and a reader needs no codec).
//!
//! The time histories of a campaign's runs are written by [`HistoryWriter`] one row group at a
//! time, as runs finish, so what is held is one group's runs, never the campaign's.

use eom_core::analysis::campaign::table::{Column, Values};
use parquet::basic::{LogicalType, Repetition, Type as Physical};
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::errors::ParquetError;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;
use std::io::Write;
use std::sync::Arc;

/// The Parquet schema of `columns` (named `name`).
fn schema(name: &str, columns: &[Column]) -> Result<Arc<Type>, ParquetError> {
    let fields = columns
        .iter()
        .map(|c| {
            let (physical, logical, repetition) = match &c.values {
                Values::Index(_) => (Physical::INT64, None, Repetition::REQUIRED),
                Values::Text(_) => (
                    Physical::BYTE_ARRAY,
                    Some(LogicalType::String),
                    Repetition::OPTIONAL,
                ),
                Values::Number(_) => (Physical::DOUBLE, None, Repetition::OPTIONAL),
            };
            Type::primitive_type_builder(&c.name, physical)
                .with_repetition(repetition)
                .with_logical_type(logical)
                .build()
                .map(Arc::new)
        })
        .collect::<Result<_, _>>()?;
    Ok(Arc::new(
        Type::group_type_builder(name).with_fields(fields).build()?,
    ))
}

/// The writer's properties: plain and uncompressed, statistics per column chunk.
fn properties() -> Arc<WriterProperties> {
    Arc::new(
        WriterProperties::builder()
            .set_dictionary_enabled(false)
            .build(),
    )
}

/// Writes `columns` as one row group of an open file (each column's values in its own type).
fn write_group<W: Write + Send>(
    file: &mut SerializedFileWriter<W>,
    columns: &[Column],
) -> Result<(), ParquetError> {
    let mut group = file.next_row_group()?;
    for c in columns {
        let mut out = group
            .next_column()?
            .ok_or_else(|| ParquetError::General(format!("no column for {}", c.name)))?;
        // Optional columns: a definition level per row, 1 where a value is, 0 where null.
        let levels = |present: &mut dyn Iterator<Item = bool>| -> Vec<i16> {
            present.map(i16::from).collect()
        };
        match &c.values {
            Values::Index(v) => {
                let v: Vec<i64> = v.iter().map(|&i| i as i64).collect();
                out.typed::<Int64Type>().write_batch(&v, None, None)?;
            }
            Values::Text(v) => {
                let def = levels(&mut v.iter().map(Option::is_some));
                let values: Vec<ByteArray> =
                    v.iter().flatten().map(|s| s.as_str().into()).collect();
                out.typed::<ByteArrayType>()
                    .write_batch(&values, Some(&def), None)?;
            }
            Values::Number(v) => {
                let def = levels(&mut v.iter().map(Option::is_some));
                let values: Vec<f64> = v.iter().flatten().copied().collect();
                out.typed::<DoubleType>()
                    .write_batch(&values, Some(&def), None)?;
            }
        }
        out.close()?;
    }
    group.close()?;
    Ok(())
}

/// `columns` as a Parquet file of one row group.
pub fn write_parquet<W: Write + Send>(out: W, columns: &[Column]) -> Result<(), ParquetError> {
    let mut file = SerializedFileWriter::new(out, schema("campaign_runs", columns)?, properties())?;
    write_group(&mut file, columns)?;
    file.close()?;
    Ok(())
}

/// `columns` as CSV (RFC 4180): a header of the names, a line per row; numbers in their
/// shortest round-trip digits, null as an empty field, text quoted when it holds a comma, a
/// quote or a line break.
pub fn to_csv(columns: &[Column]) -> String {
    let rows = columns.first().map_or(0, |c| match &c.values {
        Values::Index(v) => v.len(),
        Values::Text(v) => v.len(),
        Values::Number(v) => v.len(),
    });
    let mut out = String::new();
    let field = |out: &mut String, text: &str| {
        if text.contains([',', '"', '\n', '\r']) {
            out.push('"');
            out.push_str(&text.replace('"', "\"\""));
            out.push('"');
        } else {
            out.push_str(text);
        }
    };
    for (i, c) in columns.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        field(&mut out, &c.name);
    }
    out.push('\n');
    let mut number = zmij::Buffer::new();
    for row in 0..rows {
        for (i, c) in columns.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            match &c.values {
                Values::Index(v) => out.push_str(&v[row].to_string()),
                Values::Text(v) => field(&mut out, v[row].as_deref().unwrap_or("")),
                Values::Number(v) => {
                    if let Some(x) = v[row] {
                        out.push_str(number.format(x));
                    }
                }
            }
        }
        out.push('\n');
    }
    out
}

/// The time histories of a campaign's runs as a Parquet file in long form — a row per run and
/// instant: `run`, `time` (s), then a column per signal (`rate`, `msd/displacement/0`) — one
/// row group per [`HistoryWriter::write_runs`], so that memory holds one group's runs.
pub struct HistoryWriter<W: Write + Send> {
    file: SerializedFileWriter<W>,
    signals: Vec<String>,
    /// Rows written so far.
    pub rows: usize,
}

impl<W: Write + Send> HistoryWriter<W> {
    /// A file for `signals`, in this order.
    pub fn new(out: W, signals: Vec<String>) -> Result<Self, ParquetError> {
        let file = SerializedFileWriter::new(
            out,
            schema("campaign_histories", &Self::columns(&signals, &[], &[]))?,
            properties(),
        )?;
        Ok(Self {
            file,
            signals,
            rows: 0,
        })
    }

    /// The columns of runs' histories: `(index, its signals by name)` on the instants `t`.
    fn columns(
        signals: &[String],
        t: &[f64],
        runs: &[(usize, &std::collections::BTreeMap<String, Vec<f64>>)],
    ) -> Vec<Column> {
        let run = runs.iter().flat_map(|(i, _)| t.iter().map(|_| *i as u64));
        let time = runs.iter().flat_map(|_| t.iter().map(|&t| Some(t)));
        let mut columns = vec![
            Column {
                name: "run".into(),
                values: Values::Index(run.collect()),
            },
            Column {
                name: "time".into(),
                values: Values::Number(time.collect()),
            },
        ];
        for s in signals {
            let values = runs.iter().flat_map(|(_, h)| {
                let v = h.get(s);
                (0..t.len()).map(move |k| v.map(|v| v[k]))
            });
            columns.push(Column {
                name: s.clone(),
                values: Values::Number(values.collect()),
            });
        }
        columns
    }

    /// One row group: these runs' histories, each on the instants `t` (a run without a signal —
    /// an arm that failed — holds null there).
    pub fn write_runs(
        &mut self,
        t: &[f64],
        runs: &[(usize, &std::collections::BTreeMap<String, Vec<f64>>)],
    ) -> Result<(), ParquetError> {
        if runs.is_empty() {
            return Ok(());
        }
        write_group(&mut self.file, &Self::columns(&self.signals, t, runs))?;
        self.rows += runs.len() * t.len();
        Ok(())
    }

    /// Ends the file (its footer).
    pub fn finish(self) -> Result<(), ParquetError> {
        self.file.close().map(|_| ())
    }
}

/// One row group of a history file, decoded: its columns as [`HistoryWriter`] wrote them.
fn read_group(
    group: &dyn parquet::file::reader::RowGroupReader,
    names: &[String],
) -> Result<Vec<Column>, ParquetError> {
    use parquet::column::reader::ColumnReader;
    let rows = group.metadata().num_rows() as usize;
    let mut columns = Vec::with_capacity(names.len());
    for (i, name) in names.iter().enumerate() {
        let values = match group.get_column_reader(i)? {
            ColumnReader::Int64ColumnReader(mut r) => {
                let mut v = Vec::with_capacity(rows);
                while r.read_records(rows, None, None, &mut v)?.0 > 0 {}
                Values::Index(v.into_iter().map(|x| x as u64).collect())
            }
            ColumnReader::DoubleColumnReader(mut r) => {
                let (mut def, mut v) = (Vec::with_capacity(rows), Vec::with_capacity(rows));
                while r.read_records(rows, Some(&mut def), None, &mut v)?.0 > 0 {}
                let mut present = v.into_iter();
                Values::Number(
                    def.iter()
                        .map(|&d| if d == 1 { present.next() } else { None })
                        .collect(),
                )
            }
            _ => {
                return Err(ParquetError::General(format!(
                    "{name}: not a history column"
                )));
            }
        };
        columns.push(Column {
            name: name.clone(),
            values,
        });
    }
    Ok(columns)
}

/// A history file opened for [`concat_histories`]: its column names and its runs' span.
pub struct HistoryFile {
    reader: parquet::file::serialized_reader::SerializedFileReader<std::fs::File>,
    /// Its columns: `run`, `time`, the signals.
    pub names: Vec<String>,
    /// Its first and last run (none for a file without rows).
    pub runs: Option<(usize, usize)>,
}

impl HistoryFile {
    /// Opens a history file and reads its runs' span (its first and last row groups' `run`).
    pub fn open(path: &std::path::Path) -> Result<HistoryFile, ParquetError> {
        use parquet::file::reader::FileReader;
        let file = std::fs::File::open(path)
            .map_err(|e| ParquetError::General(format!("{}: {e}", path.display())))?;
        let reader = parquet::file::serialized_reader::SerializedFileReader::new(file)?;
        let names: Vec<String> = (reader.metadata().file_metadata().schema_descr().columns())
            .iter()
            .map(|c| c.name().to_string())
            .collect();
        if names.len() < 3 || names[0] != "run" || names[1] != "time" {
            return Err(ParquetError::General(format!(
                "{}: not a campaign's histories (its columns are {names:?})",
                path.display()
            )));
        }
        let run_at = |g: usize, last: bool| -> Result<Option<usize>, ParquetError> {
            let group = reader.get_row_group(g)?;
            let runs = read_group(group.as_ref(), &names[..1])?;
            Ok(match &runs[0].values {
                Values::Index(v) => if last { v.last() } else { v.first() }.map(|&r| r as usize),
                _ => None,
            })
        };
        let groups = reader.num_row_groups();
        let runs = if groups == 0 {
            None
        } else {
            run_at(0, false)?.zip(run_at(groups - 1, true)?)
        };
        Ok(HistoryFile {
            reader,
            names,
            runs,
        })
    }
}

/// The history files, in the order given (each shard's, in run order), as one: every row group
/// copied in turn, one held at a time. All must have the same columns; the runs must rise
/// from group to group. The rows written.
pub fn concat_histories<W: Write + Send>(
    out: W,
    files: &[HistoryFile],
) -> Result<usize, ParquetError> {
    use parquet::file::reader::FileReader;
    let Some(first) = files.first() else {
        return Err(ParquetError::General("no history files".into()));
    };
    let signals = first.names[2..].to_vec();
    let mut writer = HistoryWriter::new(out, signals)?;
    let mut last: Option<u64> = None;
    for f in files {
        if f.names != first.names {
            return Err(ParquetError::General(format!(
                "the history files have different columns: {:?} and {:?}",
                first.names, f.names
            )));
        }
        for g in 0..f.reader.num_row_groups() {
            let columns = read_group(f.reader.get_row_group(g)?.as_ref(), &f.names)?;
            if let Values::Index(runs) = &columns[0].values {
                if runs.first().is_some_and(|&r| last.is_some_and(|l| r <= l)) {
                    return Err(ParquetError::General(format!(
                        "the history files' runs are out of order at run {}",
                        runs[0]
                    )));
                }
                last = runs.last().copied().or(last);
                writer.rows += runs.len();
            }
            write_group(&mut writer.file, &columns)?;
        }
    }
    let rows = writer.rows;
    writer.finish()?;
    Ok(rows)
}
