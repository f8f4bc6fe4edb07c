//! The inputs of the commands that read files, resolved in one place: files, directories of them
//! ([`expand`]), manifests in each of their forms ([`read_manifest`], [`read_side_manifest`]),
//! both together ([`resolve`]); what each file is, told by its first bytes ([`kind_of`]); and the
//! stops a summary takes from each kind ([`observations`]).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::summary::Observation;
use crate::error::{Error, Result};
use crate::evaluate::{evaluate, Options};
use crate::metrics::figure::summary_figures;
use crate::metrics::StopMetrics;
use crate::run::Source;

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
    if crate::stop_tables::is_parquet(head) {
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

/// A file of a comparison: the side it is given as and, when named, the condition it is filed
/// under (instead of its own).
#[derive(Debug, Clone, PartialEq)]
pub struct SideFile {
    /// Bench or road.
    pub side: Source,
    /// The file.
    pub path: PathBuf,
    /// The condition it is compared under; `None`: the log's own (or the table's rows').
    pub condition: Option<String>,
}

/// The files a manifest names: a path per line (blank lines and `#` comments skipped), or a CSV
/// whose header has a `file` column (other columns are ignored); relative paths are taken from
/// the manifest's directory. The manifest of `metrics --manifest`.
pub fn read_manifest(path: &Path) -> Result<Vec<PathBuf>> {
    Ok(manifest_rows(path, false)?
        .into_iter()
        .map(|row| row.path)
        .collect())
}

/// The files of a comparison a manifest names: a CSV with the columns `side` (bench or road),
/// `file` (relative to the manifest) and optionally `condition` (blank: the log's own). The
/// manifest of `compare --manifest`.
pub fn read_side_manifest(path: &Path) -> Result<Vec<SideFile>> {
    Ok(manifest_rows(path, true)?
        .into_iter()
        .map(|row| SideFile {
            side: row
                .side
                .expect("a side on every row of a manifest read for sides"),
            path: row.path,
            condition: row.condition,
        })
        .collect())
}

/// One row of a manifest.
struct Row {
    path: PathBuf,
    side: Option<Source>,
    condition: Option<String>,
}

/// The one reader of manifests, in either form: a CSV when the header has a `file` column,
/// otherwise a path per line. With `sides`, the CSV form with a `side` column is required and
/// each row's side is read (the row's side is checked before its file, as a reader of the row
/// would); without, the other columns are ignored.
fn manifest_rows(path: &Path, sides: bool) -> Result<Vec<Row>> {
    let label = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::usage(&label, format!("cannot read the manifest: {e}")).caused_by(e))?;
    let text = crate::text::without_bom(&text);
    let base = path.parent().unwrap_or(Path::new(""));
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| Error::usage(&label, format!("cannot read the manifest's header: {e}")))?
        .iter()
        .map(|h| h.trim().to_string())
        .collect();
    let column = |name: &str| header.iter().position(|h| h == name);
    let (file_col, side_col, condition_col) = (column("file"), column("side"), column("condition"));
    if sides && (file_col.is_none() || side_col.is_none()) {
        return Err(Error::usage(
            &label,
            "a manifest needs the columns side and file (and may have condition)",
        ));
    }
    let mut rows = Vec::new();
    match file_col {
        None => rows.extend(
            text.lines()
                .map(str::trim)
                .filter(|l| !l.is_empty() && !l.starts_with('#'))
                .map(|l| Row {
                    path: base.join(l),
                    side: None,
                    condition: None,
                }),
        ),
        Some(file_col) => {
            for (i, record) in reader.records().enumerate() {
                let row = i + 2;
                let record = record.map_err(|e| Error::usage(&label, format!("row {row}: {e}")))?;
                let cell = |c: Option<usize>| {
                    c.and_then(|c| record.get(c))
                        .map(str::trim)
                        .filter(|cell| !cell.is_empty())
                };
                let side = if sides {
                    Some(match cell(side_col) {
                        Some("bench") => Source::Bench,
                        Some("road") => Source::Road,
                        other => {
                            return Err(Error::usage(
                                &label,
                                format!(
                                    "row {row}: side `{}` is neither bench nor road",
                                    other.unwrap_or("")
                                ),
                            ))
                        }
                    })
                } else {
                    None
                };
                let Some(file) = cell(Some(file_col)) else {
                    return Err(Error::usage(&label, format!("row {row}: no file")));
                };
                rows.push(Row {
                    path: base.join(file),
                    side,
                    condition: cell(condition_col).map(String::from),
                });
            }
        }
    }
    if rows.is_empty() {
        return Err(Error::usage(&label, "the manifest names no files"));
    }
    Ok(rows)
}

/// The files of a batch, and why each input that gave none gave none.
#[derive(Debug, Default)]
pub struct Resolved {
    /// The files, in the order named.
    pub files: Vec<PathBuf>,
    /// An error for each input that is neither a file nor a directory with files in it.
    pub errors: Vec<Error>,
}

/// The files that `inputs` and the manifest, if any, name: the command line's first, then the
/// manifest's, each in order, a directory standing for the files under it ([`expand`]). An input
/// that names no file is an error in [`Resolved::errors`], beside the others' files; a manifest
/// that cannot be read is the error returned.
pub fn resolve(inputs: &[PathBuf], manifest: Option<&Path>) -> Result<Resolved> {
    let (mut files, mut errors) = expand(inputs);
    if let Some(manifest) = manifest {
        let (named, missing) = expand(&read_manifest(manifest)?);
        files.extend(named);
        errors.extend(missing);
    }
    Ok(Resolved { files, errors })
}

/// A stops table written as Parquet (`metrics --format parquet`) as observations: its text
/// columns and the keys of its `metadata` are labels, its figure columns values. A shard whose
/// schema is not brakeval's stops table is an error naming the column.
pub fn read_stop_table(path: &Path) -> Result<Vec<Observation>> {
    let label = path.display().to_string();
    let df = crate::stop_tables::read_stops(path)?;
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

/// A summary of inputs: the groups, and every input that could not be read (the others are
/// summarised all the same).
#[derive(Debug, Clone)]
pub struct Summarised {
    /// The stops grouped by the labels asked for, each figure summarised (none when no input
    /// had a stop, [`NO_STOPS`]); an error when a label is one no stop carries.
    pub groups: Result<Vec<crate::analysis::summary::Group>>,
    /// The inputs that could not be read, in input order.
    pub errors: Vec<Error>,
}

/// Summarise the stops of `files` (logs, measured with `options`; metrics tables; JSON;
/// Parquet shards: what [`resolve`] found) grouped by `by`, as `brakeval summary` does; the files
/// are read in parallel, `progress` called as each is done.
pub fn summarise(
    files: &[PathBuf],
    by: &[String],
    options: &Options,
    progress: &(dyn Fn() + Sync),
) -> Summarised {
    let (observations, failed) = crate::batch::split(crate::batch::map(files, progress, |path| {
        observations(path, options)
    }));
    let observations: Vec<Observation> = observations.into_iter().flatten().collect();
    let groups = if observations.is_empty() {
        Ok(Vec::new())
    } else {
        crate::analysis::summary::summarise(&observations, by)
    };
    Summarised {
        groups,
        errors: failed,
    }
}

/// What a summary of inputs without a stop says.
pub const NO_STOPS: &str = "no stops to summarise in the inputs given";

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest(text: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("campaign.csv");
        std::fs::write(&path, text).unwrap();
        (dir, path)
    }

    fn message(e: Error) -> String {
        e.message
    }

    #[test]
    fn a_path_per_line_or_a_file_column_relative_to_the_manifest() {
        let (dir, path) = manifest("\u{feff}# the campaign\na.mcap\n\n  sub/b.csv  \n");
        assert_eq!(
            read_manifest(&path).unwrap(),
            [dir.path().join("a.mcap"), dir.path().join("sub/b.csv")],
            "the byte-order mark is not part of the first line, nor is the comment a file"
        );
        let (dir, path) = manifest("\u{feff}file,side,note\na.mcap,rig,x\n\"b,c.mcap\",,\n");
        assert_eq!(
            read_manifest(&path).unwrap(),
            [dir.path().join("a.mcap"), dir.path().join("b,c.mcap")],
            "a manifest of files ignores the side column"
        );
        let (_dir, path) = manifest("file\na.mcap\n\n");
        assert_eq!(
            read_manifest(&path).unwrap().len(),
            1,
            "a blank line is no row"
        );
        let (_dir, path) = manifest("file,condition\na.mcap,high\n,low\n");
        assert_eq!(message(read_manifest(&path).unwrap_err()), "row 3: no file");
        let (_dir, path) = manifest("# nothing yet\n\n");
        assert_eq!(
            message(read_manifest(&path).unwrap_err()),
            "the manifest names no files"
        );
    }

    #[test]
    fn a_manifest_of_sides_names_each_files_side() {
        let (dir, path) = manifest("side, condition ,file\nbench,,b.mcap\nroad, high ,r.mcap\n");
        assert_eq!(
            read_side_manifest(&path).unwrap(),
            [
                SideFile {
                    side: Source::Bench,
                    path: dir.path().join("b.mcap"),
                    condition: None,
                },
                SideFile {
                    side: Source::Road,
                    path: dir.path().join("r.mcap"),
                    condition: Some("high".into()),
                },
            ]
        );
        for text in ["b.mcap\nr.mcap\n", "file,condition\nb.mcap,high\n"] {
            let (_dir, path) = manifest(text);
            assert_eq!(
                message(read_side_manifest(&path).unwrap_err()),
                "a manifest needs the columns side and file (and may have condition)",
                "{text:?}"
            );
        }
        // A row's side is read before its file.
        let (_dir, path) = manifest("side,file\nbench,b.mcap\nrig,\n");
        assert_eq!(
            message(read_side_manifest(&path).unwrap_err()),
            "row 3: side `rig` is neither bench nor road"
        );
        let (_dir, path) = manifest("side,file\nroad,\n");
        assert_eq!(
            message(read_side_manifest(&path).unwrap_err()),
            "row 2: no file"
        );
        let (_dir, path) = manifest("side,file\n");
        assert_eq!(
            message(read_side_manifest(&path).unwrap_err()),
            "the manifest names no files"
        );
    }

    #[test]
    fn the_command_lines_files_come_before_the_manifests() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["a.csv", "logs/b.csv", "logs/c.csv"] {
            let path = dir.path().join(name);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(path, "x").unwrap();
        }
        let manifest = dir.path().join("logs.txt");
        std::fs::write(&manifest, "logs\nmissing.csv\n").unwrap();
        let resolved = resolve(
            &[dir.path().join("a.csv"), dir.path().join("nowhere")],
            Some(&manifest),
        )
        .unwrap();
        assert_eq!(
            resolved.files,
            [
                dir.path().join("a.csv"),
                dir.path().join("logs/b.csv"),
                dir.path().join("logs/c.csv")
            ]
        );
        let subjects: Vec<String> = resolved.errors.into_iter().map(|e| e.subject).collect();
        assert_eq!(
            subjects,
            [
                dir.path().join("nowhere").display().to_string(),
                dir.path().join("missing.csv").display().to_string()
            ]
        );
        assert!(resolve(&[], Some(&dir.path().join("none.txt"))).is_err());
    }

    #[test]
    fn kinds_are_told_by_the_first_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let file = |name: &str, bytes: &[u8]| {
            let path = dir.path().join(name);
            std::fs::write(&path, bytes).unwrap();
            path
        };
        assert_eq!(
            kind_of(&file("t.csv", b"\xEF\xBB\xBFcondition,mfdd_mps2\n")),
            InputKind::MetricsTable
        );
        assert!(is_metrics_table(&file("u.csv", b"condition,x\n")));
        assert!(!is_metrics_table(&file("log.csv", b"time_s,condition\n")));
        assert_eq!(
            kind_of(&file("m.json", b"\n  {\"stops\": []}")),
            InputKind::MetricsJson
        );
        assert_eq!(
            kind_of(&file("log.csv", b"time_s,speed_kmh\n")),
            InputKind::Log
        );
        assert_eq!(kind_of(&dir.path().join("missing")), InputKind::Log);
    }
}
