//! Golden-table checks: every figure of a golden metrics table against the same figure computed
//! now, within a tolerance per figure (absolute or relative). What CI pipelines run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::analysis::inputs::is_metrics_table;
use crate::error::{Error, Result};
use crate::evaluate::{evaluate_stops, Options};
use crate::metrics::figure::FIGURES;
use crate::metrics::{condition_of, StopMetrics};
use crate::run::Wheel;
use crate::text::first_repeat;

/// A metrics table keyed by condition: every numeric column of each row.
pub type Table = Vec<(String, BTreeMap<String, Option<f64>>)>;

/// Columns that are text, not figures.
const TEXT_COLUMNS: [&str; 6] = [
    "condition",
    "file",
    "source",
    "onset",
    "slip_wheel",
    "notes",
];

/// Parse a golden metrics table (CSV with a `condition` column, one row per condition) from text.
pub fn parse_table(text: &str, label: &str) -> Result<Table> {
    let rows = parse_rows(text, label)?;
    if let Some((i, name)) = first_repeat(&conditions(&rows)) {
        return Err(Error::input(
            label,
            format!(
                "row {}: condition {name} appears twice; a golden table has one row per condition",
                i + 2
            ),
        ));
    }
    Ok(rows)
}

/// Parse a metrics table's rows, a condition on several rows (repeated stops) allowed.
pub fn parse_rows(text: &str, label: &str) -> Result<Table> {
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header = reader
        .headers()
        .map_err(|e| Error::input(label, format!("cannot read the header: {e}")).caused_by(e))?
        .clone();
    let condition = header
        .iter()
        .position(|h| h.trim() == "condition")
        .ok_or_else(|| Error::input(label, "the table has no condition column"))?;
    let mut rows: Table = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let record = record.map_err(|e| Error::input(label, format!("row {}: {e}", i + 2)))?;
        let mut values = BTreeMap::new();
        for (h, cell) in header.iter().zip(record.iter()) {
            let (h, cell) = (h.trim(), cell.trim());
            if TEXT_COLUMNS.contains(&h) {
                continue;
            }
            let value = if cell.is_empty() {
                None
            } else {
                Some(cell.parse::<f64>().map_err(|_| {
                    Error::input(
                        label,
                        format!("row {}, column {h}: `{cell}` is not a number", i + 2),
                    )
                })?)
            };
            values.insert(h.to_string(), value);
        }
        rows.push((
            record.get(condition).unwrap_or("").trim().to_string(),
            values,
        ));
    }
    if rows.is_empty() {
        return Err(Error::input(label, "the table has no rows"));
    }
    Ok(rows)
}

/// The metrics table of measured stops, as read from the CSV a metrics run writes: every
/// figure, the stop's index and each wheel's slip figures, by column name.
pub fn table_of(stops: &[StopMetrics], label: &str) -> Result<Table> {
    let mut rows: Table = Vec::new();
    for s in stops {
        let name = condition_of(s);
        let mut values: BTreeMap<String, Option<f64>> = FIGURES
            .iter()
            .map(|f| (f.key.to_string(), (f.value)(s)))
            .collect();
        values.insert("stop".into(), Some(s.stop as f64));
        for w in Wheel::ALL {
            let slip = s.wheels.get(&w).copied().flatten();
            values.insert(format!("slip_rms_pct_{w}"), slip.map(|f| f.slip_rms_pct));
            values.insert(
                format!("slip_optimal_pct_{w}"),
                slip.map(|f| f.slip_optimal_pct),
            );
        }
        for f in FIGURES.iter().filter(|f| f.u) {
            values.insert(f.u_column(), f.uncertainty(s));
        }
        for w in Wheel::ALL {
            values.insert(
                format!("u_slip_rms_pct_{w}"),
                s.uncertainty
                    .get(&format!("wheels.{w}.slip_rms_pct"))
                    .copied(),
            );
            values.insert(
                format!("u_slip_optimal_pct_{w}"),
                s.uncertainty
                    .get(&format!("wheels.{w}.slip_optimal_pct"))
                    .copied(),
            );
        }
        // A table holds no NaN or infinity: a cell that is not a number is a null.
        values
            .values_mut()
            .for_each(|v| *v = v.filter(|v| v.is_finite()));
        rows.push((name, values));
    }
    if let Some((i, name)) = first_repeat(&conditions(&rows)) {
        return Err(Error::input(
            label,
            format!(
                "stop {}: condition {name} appears twice; a golden table has one row per condition",
                stops[i].stop
            ),
        ));
    }
    Ok(rows)
}

/// The conditions of a table, in its order.
pub fn conditions(table: &Table) -> Vec<&str> {
    table
        .iter()
        .map(|(condition, _)| condition.as_str())
        .collect()
}

/// Read a metrics table from a CSV file ([`parse_table`]).
pub fn read_table(path: &Path) -> Result<Table> {
    let label = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::input(&label, format!("cannot read: {e}")).caused_by(e))?;
    parse_table(&text, &label)
}

/// The actual figures of a check, and whether any came from a log (else the options of reading
/// and measuring logs had nothing to act on).
#[derive(Debug, Clone, PartialEq)]
pub struct Actual {
    /// Every file's rows, in the order the files are given.
    pub rows: Table,
    /// Whether a file was a log, measured, rather than a metrics table.
    pub from_logs: bool,
}

/// The actual figures of a check: each file a metrics table, taken as it is, or a log, whose stops
/// (held to standstill) are measured with `options`. The files are read in parallel and taken in
/// the order given; the first that cannot be read, in that order, is the error, as is a
/// condition that a file gives again.
pub fn read_actual(paths: &[PathBuf], options: &Options) -> Result<Actual> {
    let tables = crate::batch::map(paths, &crate::batch::no_progress, |path| {
        if is_metrics_table(path) {
            Ok((read_table(path)?, false))
        } else {
            let stops = evaluate_stops(path, options)?.evaluation.stops;
            Ok((table_of(&stops, &path.display().to_string())?, true))
        }
    });
    let mut actual = Actual {
        rows: Vec::new(),
        from_logs: false,
    };
    for (path, table) in paths.iter().zip(tables) {
        let (rows, from_log) = table?;
        actual.rows.extend(rows);
        actual.from_logs |= from_log;
        if let Some((_, condition)) = first_repeat(&conditions(&actual.rows)) {
            return Err(Error::input(
                path.display().to_string(),
                format!("condition {condition} is given twice among the actual results"),
            ));
        }
    }
    Ok(actual)
}

/// How far a figure may move: it passes when |actual − golden| ≤ max(abs, rel·|golden|).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tolerance {
    /// Absolute tolerance, in the figure's unit.
    pub abs: f64,
    /// Relative tolerance, as a fraction of |golden| (0.01 is 1 %).
    pub rel: f64,
}

impl Tolerance {
    /// Whether `actual` is within this tolerance of `golden` (plus 1e-12 for rounding).
    pub fn allows(&self, golden: f64, actual: f64) -> bool {
        (actual - golden).abs() <= self.abs.max(self.rel * golden.abs()) + 1e-12
    }
}

/// Tolerances: one default and any per figure (`--tol FILE.toml`):
///
/// ```toml
/// default = { rel = 0.01 }
/// [figures]
/// braking_distance_m = { abs = 0.05 }
/// ```
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tolerances {
    /// For a figure not in `figures`; zero (an exact match) when not given.
    pub default: Tolerance,
    /// Per figure key.
    pub figures: BTreeMap<String, Tolerance>,
}

impl Tolerances {
    /// Read a tolerance file; an invalid or negative tolerance is an error naming the file.
    pub fn load(path: &Path) -> Result<Tolerances> {
        let label = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            Error::usage(&label, format!("cannot read the tolerance file: {e}")).caused_by(e)
        })?;
        let t: Tolerances = toml::from_str(&text)
            .map_err(|e| Error::usage(&label, format!("not a valid tolerance file: {e}")))?;
        for (name, tol) in std::iter::once(("default", &t.default))
            .chain(t.figures.iter().map(|(k, v)| (k.as_str(), v)))
        {
            if !(tol.abs >= 0.0 && tol.rel >= 0.0) {
                return Err(Error::usage(
                    &label,
                    format!("tolerance {name}: abs and rel must not be negative"),
                ));
            }
        }
        Ok(t)
    }

    /// The figure's own tolerance, or the default.
    pub fn for_figure(&self, figure: &str) -> Tolerance {
        self.figures.get(figure).copied().unwrap_or(self.default)
    }
}

/// One figure checked.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// The condition (row) of the golden table.
    pub condition: String,
    /// The figure (column).
    pub figure: String,
    /// The golden value; `None` for a null.
    pub golden: Option<f64>,
    /// The value computed now; `None` for a null or a missing one.
    pub actual: Option<f64>,
    /// The tolerance applied.
    pub tolerance: Tolerance,
    /// Whether it passed: within the tolerance, or null on both sides.
    pub pass: bool,
    /// Why it failed, or what is worth knowing.
    pub note: Option<String>,
}

/// Check every figure of every condition of the golden table against the actual one. The
/// standard uncertainties (`u_` columns) are not figures and are not held to the golden table.
pub fn check(golden: &Table, actual: &Table, tolerances: &Tolerances) -> Vec<Verdict> {
    let mut out = Vec::new();
    for (condition, figures) in golden {
        let found = actual.iter().find(|(c, _)| c == condition).map(|(_, f)| f);
        for (figure, &g) in figures
            .iter()
            .filter(|(figure, _)| !figure.starts_with("u_"))
        {
            let tolerance = tolerances.for_figure(figure);
            let a = found.and_then(|f| f.get(figure).copied().flatten());
            let (pass, note) = match (found, g, a) {
                (None, _, _) => (
                    false,
                    Some(format!(
                        "condition {condition} is missing from the actual results"
                    )),
                ),
                (Some(f), _, _) if !f.contains_key(figure) => (
                    false,
                    Some(format!("{figure} is missing from the actual results")),
                ),
                (_, None, None) => (true, None),
                (_, Some(_), None) => (false, Some("the figure is null now".to_string())),
                (_, None, Some(_)) => (false, Some("the golden figure is null".to_string())),
                (_, Some(g), Some(a)) => (tolerance.allows(g, a), None),
            };
            out.push(Verdict {
                condition: condition.clone(),
                figure: figure.clone(),
                golden: g,
                actual: a,
                tolerance,
                pass,
                note,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actual_results_in_the_order_given_and_a_condition_once() {
        let dir = tempfile::tempdir().unwrap();
        let table = |name: &str, text: &str| {
            let path = dir.path().join(name);
            std::fs::write(&path, text).unwrap();
            path
        };
        let high = table("high.csv", "condition,mfdd_mps2\nhigh,6.1\n");
        let low = table("low.csv", "condition,mfdd_mps2\nlow,2.4\n");
        let again = table("again.csv", "condition,mfdd_mps2\nhigh,6.2\n");
        let missing = dir.path().join("missing.mcap");
        let options = Options::default();

        let actual = read_actual(&[low.clone(), high.clone()], &options).unwrap();
        assert_eq!(conditions(&actual.rows), ["low", "high"]);
        assert!(!actual.from_logs, "metrics tables only");

        let twice = read_actual(&[high.clone(), low.clone(), again.clone()], &options).unwrap_err();
        assert_eq!(twice.subject, again.display().to_string());
        assert_eq!(
            twice.message,
            "condition high is given twice among the actual results"
        );
        // The first file in the order given that fails is the error, whatever else follows.
        let unreadable = read_actual(&[high, missing.clone(), again], &options).unwrap_err();
        assert_eq!(unreadable.subject, missing.display().to_string());
    }
}
