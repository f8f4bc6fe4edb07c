//! The inputs of a campaign command (`summary`): logs, metrics tables, metrics JSON or JSON
//! lines, told apart by their content, and directories of them.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::summary::Observation;
use crate::error::{Error, Result};
use crate::evaluate::{evaluate, Options};
use crate::metrics::figure::summary_figures;
use crate::metrics::StopMetrics;

/// The files named, a directory standing for every file under it (recursively, in name order,
/// hidden ones left out), and an error for each input that is neither a file nor a directory
/// with files in it. The others are kept, so that one bad input does not stop a campaign.
pub fn expand(inputs: &[PathBuf]) -> (Vec<PathBuf>, Vec<Error>) {
    let (mut files, mut errors) = (Vec::new(), Vec::new());
    for input in inputs {
        if input.is_dir() {
            let before = files.len();
            if let Err(e) = walk(input, &mut files) {
                errors.push(
                    Error::input(
                        input.display().to_string(),
                        format!("cannot list the directory: {e}"),
                    )
                    .caused_by(e),
                );
            } else if files.len() == before {
                errors.push(Error::input(
                    input.display().to_string(),
                    "the directory holds no files",
                ));
            }
        } else if input.is_file() {
            files.push(input.clone());
        } else {
            errors.push(Error::input(input.display().to_string(), "cannot open: No such file or directory; check the path (and the manifest or shell glob that named it)"));
        }
    }
    (files, errors)
}

fn walk(dir: &Path, files: &mut Vec<PathBuf>) -> std::io::Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            !p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with('.'))
        })
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            walk(&path, files)?;
        } else if path.is_file() {
            files.push(path);
        }
    }
    Ok(())
}

/// What kind of input a file is, from its first bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// A metrics table: CSV whose header starts with `condition`.
    MetricsTable,
    /// `metrics --format json` or `--format jsonl` output.
    MetricsJson,
    /// A stops table as Parquet (`metrics --format parquet`): a shard of a campaign.
    StopTable,
    /// A log, measured as `metrics` does.
    Log,
}

/// The kind of the file at `path` (a log when it is neither metrics table nor metrics JSON).
pub fn kind_of(path: &Path) -> InputKind {
    let head = read_head(path);
    let head = crate::text::without_bom_bytes(&head);
    if crate::tables::is_parquet(head) {
        InputKind::StopTable
    } else if head.starts_with(b"condition,") {
        InputKind::MetricsTable
    } else if head.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'{') {
        InputKind::MetricsJson
    } else {
        InputKind::Log
    }
}

/// Is the file at `path` a metrics table (a CSV whose header starts with `condition`)?
pub fn is_metrics_table(path: &Path) -> bool {
    kind_of(path) == InputKind::MetricsTable
}

fn read_head(path: &Path) -> Vec<u8> {
    use std::io::Read;
    let mut head = Vec::with_capacity(64);
    if let Ok(file) = std::fs::File::open(path) {
        let _ = file.take(64).read_to_end(&mut head);
    }
    head
}

/// The stops of one input, as a summary takes them.
pub fn observations(path: &Path, options: &Options) -> Result<Vec<Observation>> {
    let label = path.display().to_string();
    match kind_of(path) {
        InputKind::MetricsTable => read_metrics_table(path),
        InputKind::StopTable => read_stop_table(path),
        InputKind::MetricsJson => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| Error::input(&label, format!("cannot read: {e}")).caused_by(e))?;
            Ok(stops_of_json(&text, &label)?
                .iter()
                .map(|s| Observation::of_stop(s, &Default::default()))
                .collect())
        }
        InputKind::Log => {
            let evaluated = evaluate(path, options)?;
            Ok(evaluated
                .evaluation
                .stops
                .iter()
                .map(|s| Observation::of_stop(s, &evaluated.run.meta.tags))
                .collect())
        }
    }
}

#[derive(Deserialize)]
struct Document {
    stops: Vec<StopMetrics>,
}

/// The stops of a metrics JSON document, or of JSON lines (the lines of kind `stop`).
pub fn stops_of_json(text: &str, label: &str) -> Result<Vec<StopMetrics>> {
    if let Ok(doc) = serde_json::from_str::<Document>(text) {
        return Ok(doc.stops);
    }
    let mut stops = Vec::new();
    for (i, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let value: serde_json::Value = serde_json::from_str(line).map_err(|e| {
            Error::input(
                label,
                format!(
                    "line {}: neither a metrics JSON document nor JSON lines of stops: {e}",
                    i + 1
                ),
            )
        })?;
        if value.get("kind").and_then(|k| k.as_str()) != Some("stop") {
            continue; // a brake event, or another kind of line
        }
        let stop: StopMetrics = serde_json::from_value(value).map_err(|e| {
            Error::input(
                label,
                format!(
                    "line {}: not a stop as `metrics --format jsonl` writes it: {e}",
                    i + 1
                ),
            )
        })?;
        stops.push(stop);
    }
    Ok(stops)
}

/// A metrics table's rows as observations: its text columns are labels, its figure columns
/// values (blank for null).
pub fn read_metrics_table(path: &Path) -> Result<Vec<Observation>> {
    let label = path.display().to_string();
    let mut reader = csv::Reader::from_path(path)
        .map_err(|e| Error::input(&label, format!("cannot read: {e}")))?;
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| Error::input(&label, format!("cannot read the header: {e}")))?
        .iter()
        .map(|h| h.trim().to_string())
        .collect();
    let figures: Vec<(usize, &'static str)> = summary_figures()
        .filter_map(|f| header.iter().position(|h| h == f.key).map(|i| (i, f.key)))
        .collect();
    if figures.is_empty() {
        return Err(Error::input(&label, "the table has none of the figure columns; is it a metrics table (`metrics --format csv`)?"));
    }
    let text_columns: Vec<usize> = (0..header.len())
        .filter(|&i| is_label_column(&header[i]))
        .collect();
    let mut out = Vec::new();
    for (row, record) in reader.records().enumerate() {
        let record = record.map_err(|e| Error::input(&label, format!("row {}: {e}", row + 2)))?;
        let mut o = Observation::default();
        for &i in &text_columns {
            if let Some(cell) = record.get(i).map(str::trim).filter(|c| !c.is_empty()) {
                o.labels.insert(header[i].clone(), cell.to_string());
            }
        }
        for &(i, key) in &figures {
            let cell = record.get(i).unwrap_or("").trim();
            let value = if cell.is_empty() {
                None
            } else {
                Some(cell.parse::<f64>().map_err(|_| {
                    Error::input(
                        &label,
                        format!("row {}, column {key}: `{cell}` is not a number", row + 2),
                    )
                })?)
            };
            o.values.insert(key, value.filter(|v| v.is_finite()));
        }
        out.push(o);
    }
    Ok(out)
}

/// Whether a metrics-table column is a label (text) rather than a figure, an uncertainty, a
/// wheel's slip or the notes.
fn is_label_column(name: &str) -> bool {
    let numeric = crate::metrics::figure::figure(name).is_some()
        || name.starts_with("u_")
        || name.starts_with("slip_rms_pct_")
        || name.starts_with("slip_optimal_pct_")
        || name == "stop"
        || name == "notes";
    !numeric
}

/// The files a manifest names: a path per line (blank lines and `#` comments skipped), or a CSV
/// whose header has a `file` column; relative paths are taken from the manifest's directory.
pub fn read_manifest(path: &Path) -> Result<Vec<PathBuf>> {
    let label = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::usage(&label, format!("cannot read the manifest: {e}")).caused_by(e))?;
    let base = path.parent().unwrap_or(Path::new(""));
    let first = text.lines().next().unwrap_or("");
    let files: Vec<PathBuf> = if first.split(',').any(|h| h.trim() == "file") {
        let mut reader = csv::Reader::from_reader(text.as_bytes());
        let column = reader
            .headers()
            .map_err(|e| Error::usage(&label, format!("cannot read the header: {e}")))?
            .iter()
            .position(|h| h.trim() == "file")
            .expect("seen above");
        let mut files = Vec::new();
        for (i, record) in reader.records().enumerate() {
            let record = record.map_err(|e| Error::usage(&label, format!("row {}: {e}", i + 2)))?;
            match record.get(column).map(str::trim).filter(|f| !f.is_empty()) {
                Some(file) => files.push(base.join(file)),
                None => return Err(Error::usage(&label, format!("row {}: no file", i + 2))),
            }
        }
        files
    } else {
        text.lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .map(|l| base.join(l))
            .collect()
    };
    if files.is_empty() {
        return Err(Error::usage(&label, "the manifest names no files"));
    }
    Ok(files)
}

/// A stops table written as Parquet (`metrics --format parquet`) as observations: its text
/// columns and the keys of its `metadata` are labels, its figure columns values. A shard whose
/// schema is not brakeval's stops table is an error naming the column.
pub fn read_stop_table(path: &Path) -> Result<Vec<Observation>> {
    let label = path.display().to_string();
    let df = crate::tables::read_stops(path)?;
    let bad = |e: polars::prelude::PolarsError| {
        Error::input(&label, format!("cannot read the table: {e}"))
    };
    let texts: Vec<(&str, &polars::prelude::StringChunked)> =
        ["file", "source", "condition", "onset", "slip_wheel"]
            .iter()
            .map(|&name| Ok((name, df.column(name).map_err(bad)?.str().map_err(bad)?)))
            .collect::<Result<_>>()?;
    let metadata = df.column("metadata").map_err(bad)?.str().map_err(bad)?;
    let figures: Vec<(&'static str, &polars::prelude::Float64Chunked)> = summary_figures()
        .map(|f| Ok((f.key, df.column(f.key).map_err(bad)?.f64().map_err(bad)?)))
        .collect::<Result<_>>()?;
    let mut out = Vec::with_capacity(df.height());
    for row in 0..df.height() {
        let mut o = Observation::default();
        if let Some(json) = metadata.get(row) {
            let tags: std::collections::BTreeMap<String, String> = serde_json::from_str(json)
                .map_err(|e| {
                    Error::input(
                        &label,
                        format!(
                            "row {}: metadata is not a JSON object of text: {e}",
                            row + 1
                        ),
                    )
                })?;
            o.labels.extend(tags);
        }
        for (name, column) in &texts {
            if let Some(value) = column.get(row) {
                o.labels.insert(name.to_string(), value.to_string());
            }
        }
        for (key, column) in &figures {
            o.values
                .insert(key, column.get(row).filter(|v| v.is_finite()));
        }
        out.push(o);
    }
    Ok(out)
}
