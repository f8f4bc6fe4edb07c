//! What a calibration is fitted to: per road condition (high, split, low), the figures of the
//! paper's Table 3 — from a metrics table in that layout, or measured on road logs with the
//! project's metrics (several logs of one condition averaged).

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{Error, Result};
use crate::ingest::IngestOptions;
use crate::metrics::figure::PAPER_KEYS;
use crate::metrics_config::MetricsConfig;
use crate::sim::Surface;
use crate::text::first_repeat;

/// The conditions a road target can name, and the simulated surface of each.
pub const CONDITIONS: [(&str, Surface); 3] = [
    ("high", Surface::High),
    ("split", Surface::Split),
    ("low", Surface::Low),
];

/// One condition's target figures (only those given).
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// The road condition: high, split or low.
    pub condition: &'static str,
    /// The simulated surface of that condition.
    pub surface: Surface,
    /// Target value per figure key, in the figure's unit; each finite and non-zero.
    pub figures: BTreeMap<&'static str, f64>,
    /// How many stops were averaged (1 for a table row).
    pub stops: usize,
}

/// The targets and where they came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Targets {
    /// One per condition that has a figure, in the order high, split, low.
    pub targets: Vec<Target>,
    /// The files, as given.
    pub sources: Vec<String>,
}

impl Targets {
    /// The number of target figures over all conditions.
    pub fn count(&self) -> usize {
        self.targets.iter().map(|t| t.figures.len()).sum()
    }
}

fn condition_named(name: &str) -> Option<(&'static str, Surface)> {
    CONDITIONS.iter().copied().find(|(c, _)| *c == name)
}

/// The targets of a fit from `paths`: one target table (a metrics table, told by its content), or
/// road logs only, measured with the default settings. A table and logs, or two tables, are a
/// usage error: they are not combined.
pub fn read_targets(paths: &[std::path::PathBuf]) -> Result<Targets> {
    let tables: Vec<&std::path::PathBuf> = paths
        .iter()
        .filter(|p| crate::analysis::inputs::is_metrics_table(p))
        .collect();
    match (tables.len(), paths.len()) {
        (0, _) => {
            let logs: Vec<&Path> = paths.iter().map(std::path::PathBuf::as_path).collect();
            read_logs(&logs, &IngestOptions::default(), &MetricsConfig::default())
        }
        (1, 1) => read_table(tables[0]),
        _ => Err(Error::usage(
            "--target",
            "give one target table, or road logs only (a table and logs, or two tables, are not combined)",
        )),
    }
}

/// Read a target table in the layout of `src/analysis/paper/table3_road.csv`. An unknown
/// condition or column, a non-number or a target of 0 (no relative residual) is an error naming
/// the file and the item; an empty cell is no target.
pub fn read_table(path: &Path) -> Result<Targets> {
    let label = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| {
        Error::input(&label, format!("cannot read the target table: {e}")).caused_by(e)
    })?;
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header = reader
        .headers()
        .map_err(|e| Error::input(&label, format!("cannot read the header: {e}")).caused_by(e))?
        .clone();
    let columns: Vec<&str> = header.iter().map(str::trim).collect();
    if columns.first() != Some(&"condition") {
        return Err(Error::input(
            &label,
            "a target table's first column must be `condition`",
        ));
    }
    for c in &columns[1..] {
        if !PAPER_KEYS.contains(c) {
            return Err(Error::input(
                &label,
                format!(
                    "unknown column `{c}`: a target table has condition and any of {}",
                    PAPER_KEYS.join(", ")
                ),
            ));
        }
    }
    if let Some((i, c)) = first_repeat(&columns) {
        return Err(Error::input(
            &label,
            format!("column `{c}` appears twice (column {})", i + 1),
        ));
    }
    let mut targets: Vec<Target> = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let row = i + 2;
        let record = record.map_err(|e| Error::input(&label, format!("row {row}: {e}")))?;
        let name = record.get(0).unwrap_or("").trim();
        let (condition, surface) = condition_named(name).ok_or_else(|| {
            Error::input(&label, format!("row {row}: unknown condition `{name}`; a road target is one of high, split, low"))
        })?;
        if targets.iter().any(|t| t.condition == condition) {
            return Err(Error::input(
                &label,
                format!("row {row}: condition {condition} appears twice"),
            ));
        }
        let mut figures = BTreeMap::new();
        for (column, cell) in columns.iter().zip(record.iter()).skip(1) {
            let cell = cell.trim();
            if cell.is_empty() {
                continue;
            }
            let figure = PAPER_KEYS
                .iter()
                .copied()
                .find(|f| f == column)
                .expect("checked above");
            let value: f64 = cell.parse().map_err(|_| {
                Error::input(
                    &label,
                    format!("row {row} ({condition}), column {column}: `{cell}` is not a number"),
                )
            })?;
            if !value.is_finite() || value == 0.0 {
                return Err(Error::input(
                    &label,
                    format!("row {row} ({condition}), column {column}: {cell} cannot be a target (finite and non-zero, for a relative residual)"),
                ));
            }
            figures.insert(figure, value);
        }
        targets.push(Target {
            condition,
            surface,
            figures,
            stops: 1,
        });
    }
    finish(targets, vec![label])
}

/// The condition of a road log: its metadata's, or for a log without metadata (CSV) the one its
/// file name names as a word (`road_high.csv`).
fn condition_of_log(path: &Path, run: &crate::run::Run) -> Result<(&'static str, Surface)> {
    let label = path.display().to_string();
    if let Some(c) = &run.meta.condition {
        return condition_named(c).ok_or_else(|| {
            Error::input(
                &label,
                format!("the log's condition is `{c}`; a road target is one of high, split, low"),
            )
        });
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let named: Vec<(&'static str, Surface)> = CONDITIONS
        .iter()
        .copied()
        .filter(|(c, _)| {
            stem.split(|ch: char| !ch.is_ascii_alphanumeric())
                .any(|w| w == *c)
        })
        .collect();
    match named.as_slice() {
        [one] => Ok(*one),
        _ => Err(Error::input(
            &label,
            "the log names no condition in its metadata, and its file name names not exactly one of high, split, low (e.g. road_high.csv)",
        )),
    }
}

/// Measure road logs with the project's metrics and average each condition's stops.
pub fn read_logs(paths: &[&Path], ingest: &IngestOptions, cfg: &MetricsConfig) -> Result<Targets> {
    // Per condition: its surface, the logs read, and per figure the sum and count of its values.
    type FigureSums = BTreeMap<&'static str, (f64, usize)>;
    let mut sums: BTreeMap<&'static str, (Surface, usize, FigureSums)> = BTreeMap::new();
    for path in paths {
        let label = path.display().to_string();
        let run = crate::ingest::read_run(path, ingest)?;
        if run
            .meta
            .source
            .is_some_and(|s| s != crate::run::Source::Road)
        {
            return Err(Error::input(
                &label,
                format!(
                    "the log is a {} run; calibration targets are road runs",
                    run.source().name()
                ),
            ));
        }
        let (condition, surface) = condition_of_log(path, &run)?;
        let stops = crate::metrics::compute(&run, cfg)?;
        if stops.is_empty() {
            return Err(Error::input(
                &label,
                "no stop held to standstill in the log: nothing to take as a target",
            ));
        }
        let entry = sums
            .entry(condition)
            .or_insert_with(|| (surface, 0, BTreeMap::new()));
        for stop in &stops {
            entry.1 += 1;
            let figures = crate::analysis::compare::ConditionFigures::from_stop(stop);
            for (figure, value) in figures.values {
                if let Some(v) = value.filter(|v| v.is_finite()) {
                    let s = entry.2.entry(figure).or_insert((0.0, 0));
                    s.0 += v;
                    s.1 += 1;
                }
            }
        }
    }
    let targets = CONDITIONS
        .iter()
        .filter_map(|(c, _)| sums.remove(c).map(|s| (*c, s)))
        .map(|(condition, (surface, stops, figures))| Target {
            condition,
            surface,
            figures: figures
                .into_iter()
                .filter(|(_, (sum, _))| *sum != 0.0)
                .map(|(f, (sum, count))| (f, sum / count as f64))
                .collect(),
            stops,
        })
        .collect();
    finish(
        targets,
        paths.iter().map(|p| p.display().to_string()).collect(),
    )
}

fn finish(mut targets: Vec<Target>, sources: Vec<String>) -> Result<Targets> {
    targets.retain(|t| !t.figures.is_empty());
    targets.sort_by_key(|t| CONDITIONS.iter().position(|(c, _)| *c == t.condition));
    if targets.is_empty() {
        return Err(Error::input(
            sources.join(", "),
            "no usable target: no condition has a figure to fit to",
        ));
    }
    Ok(Targets { targets, sources })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A table saved with a byte-order mark (a spreadsheet's "CSV UTF-8") reads as one without:
    /// the csv reader skips the mark, so the first column is `condition`.
    #[test]
    fn a_byte_order_mark_is_no_part_of_the_first_column() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("targets.csv");
        std::fs::write(&path, "\u{feff}condition,braking_time_s\nhigh,2.5\n").unwrap();
        let targets = read_table(&path).unwrap();
        assert_eq!(targets.targets.len(), 1);
        assert_eq!(targets.targets[0].figures["braking_time_s"], 2.5);
    }
}
