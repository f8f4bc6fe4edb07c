//! Bench against road: the difference table of docs/figures.md ("Difference tables"),
//! difference_pct = |bench − road| / |road| · 100 with the road run as the reference (signed values
//! too), per condition and figure; and the audit of a printed difference table (the paper's
//! Table 4) against the one computed.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use crate::analysis::inputs::is_metrics_table;
use crate::analysis::traces::{self, StopTrace};
use crate::error::{Error, Result};
use crate::evaluate::{evaluate_stops, Evaluated, Options};
use crate::metrics::figure::{paper_figures, PAPER_KEYS};
use crate::metrics::StopMetrics;
use crate::run::Source;
use crate::text::first_repeat;

/// One condition's figures, from a metrics table or from a log's first stop.
#[derive(Debug, Clone, PartialEq)]
pub struct ConditionFigures {
    /// The condition it is filed under: the table's condition column, or the stop's metadata
    /// condition or file stem.
    pub condition: String,
    /// Every figure of [`PAPER_KEYS`] by key, in its unit; `None` where missing.
    pub values: BTreeMap<&'static str, Option<f64>>,
    /// The standard uncertainty of those figures that have one (the stop's, or the table's `u_`
    /// columns), in the figure's unit.
    pub uncertainty: BTreeMap<&'static str, f64>,
}

impl ConditionFigures {
    /// The paper's figures of one measured stop.
    pub fn from_stop(stop: &StopMetrics) -> Self {
        let values = paper_figures()
            .iter()
            .map(|f| (f.key, (f.value)(stop)))
            .collect();
        let uncertainty = paper_figures()
            .iter()
            .filter_map(|f| f.uncertainty(stop).map(|u| (f.key, u)))
            .collect();
        ConditionFigures {
            condition: crate::metrics::condition_of(stop),
            values,
            uncertainty,
        }
    }
}

/// Read a metrics table: a `condition` column and any of [`PAPER_KEYS`]; blank cells are nulls.
pub fn read_table(path: &Path) -> Result<Vec<ConditionFigures>> {
    let label = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::input(&label, format!("cannot read: {e}")).caused_by(e))?;
    let table = crate::analysis::check::parse_rows(&text, &label)?;
    let has_figures = table
        .iter()
        .any(|(_, values)| PAPER_KEYS.iter().any(|f| values.contains_key(*f)));
    if !has_figures {
        return Err(Error::input(
            path.display().to_string(),
            format!(
                "the table has none of the figure columns {}",
                PAPER_KEYS.join(", ")
            ),
        ));
    }
    Ok(table
        .into_iter()
        .map(|(condition, values)| ConditionFigures {
            condition,
            values: PAPER_KEYS
                .iter()
                .map(|&f| (f, values.get(f).copied().flatten()))
                .collect(),
            uncertainty: PAPER_KEYS
                .iter()
                .filter_map(|&f| {
                    values
                        .get(&format!("u_{f}"))
                        .copied()
                        .flatten()
                        .map(|u| (f, u))
                })
                .collect(),
        })
        .collect())
}

/// One cell of a difference table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Difference {
    /// The condition both sides share.
    pub condition: String,
    /// The figure's key.
    pub figure: &'static str,
    /// The bench value, in the figure's unit.
    pub bench: Option<f64>,
    /// The road value (the reference).
    pub road: Option<f64>,
    /// The bench value's standard uncertainty, when it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bench_u: Option<f64>,
    /// The road value's standard uncertainty, when it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub road_u: Option<f64>,
    /// (bench − road) / |road| · 100
    pub signed_pct: Option<f64>,
    /// |bench − road| / |road| · 100
    pub difference_pct: Option<f64>,
    /// Why there is no difference: a value missing, or a road value of 0.
    pub note: Option<String>,
}

/// Differences for every condition both sides have, in the bench side's order. A condition on
/// one side only is an error: the pairing would be a guess.
pub fn differences(
    bench: &[ConditionFigures],
    road: &[ConditionFigures],
) -> Result<Vec<Difference>> {
    for (side, rows) in [("bench", bench), ("road", road)] {
        let conditions: Vec<&str> = rows.iter().map(|r| r.condition.as_str()).collect();
        if let Some((_, twice)) = first_repeat(&conditions) {
            return Err(Error::usage("compare", format!("condition {twice} is on the {side} side twice; give each pair its own name (--conditions)")));
        }
    }
    let unpaired: Vec<&str> = bench
        .iter()
        .map(|b| b.condition.as_str())
        .filter(|c| !road.iter().any(|r| r.condition == *c))
        .chain(
            road.iter()
                .map(|r| r.condition.as_str())
                .filter(|c| !bench.iter().any(|b| b.condition == *c)),
        )
        .collect();
    if !unpaired.is_empty() {
        return Err(Error::usage(
            "compare",
            format!("conditions {} are on one side only; name both sides' conditions alike (metadata condition, or the table's condition column)", unpaired.join(", ")),
        ));
    }
    let mut out = Vec::new();
    for b in bench {
        let r = road
            .iter()
            .find(|r| r.condition == b.condition)
            .expect("paired above");
        for figure in PAPER_KEYS {
            let (bv, rv) = (
                b.values.get(figure).copied().flatten(),
                r.values.get(figure).copied().flatten(),
            );
            let (signed, note) = match (bv, rv) {
                (Some(bv), Some(rv)) if rv != 0.0 => (Some((bv - rv) / rv.abs() * 100.0), None),
                (Some(_), Some(_)) => (
                    None,
                    Some("the road value is 0: no relative difference".to_string()),
                ),
                (None, None) => (None, Some("missing on both sides".to_string())),
                (None, Some(_)) => (None, Some("missing on the bench side".to_string())),
                (Some(_), None) => (None, Some("missing on the road side".to_string())),
            };
            out.push(Difference {
                condition: b.condition.clone(),
                figure,
                bench: bv,
                road: rv,
                bench_u: bv.and(b.uncertainty.get(figure).copied()),
                road_u: rv.and(r.uncertainty.get(figure).copied()),
                signed_pct: signed,
                difference_pct: signed.map(f64::abs),
                note,
            });
        }
    }
    Ok(out)
}

/// A printed difference that does not match the one computed from the same two tables.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AuditCell {
    /// The condition.
    pub condition: String,
    /// The figure's key.
    pub figure: &'static str,
    /// The printed |difference|, %.
    pub printed_pct: f64,
    /// The computed |difference|, with the road as the reference, %.
    pub computed_pct: f64,
    /// The same difference with the bench value as the reference, which some printed cells match.
    pub bench_reference_pct: Option<f64>,
}

/// Compare a printed difference table with the computed one, cell by cell: a cell agrees when it
/// is within `tolerance_pct` (0.01 for a table printed to two decimals, allowing for its
/// rounding). Returns the number of cells compared and those that disagree.
pub fn audit(
    computed: &[Difference],
    printed: &[ConditionFigures],
    tolerance_pct: f64,
) -> (usize, Vec<AuditCell>) {
    let mut compared = 0;
    let mut disagreeing = Vec::new();
    for d in computed {
        let Some(p) = printed
            .iter()
            .find(|p| p.condition == d.condition)
            .and_then(|p| p.values.get(d.figure).copied().flatten())
        else {
            continue;
        };
        let Some(c) = d.difference_pct else { continue };
        compared += 1;
        if (c - p).abs() > tolerance_pct + 1e-9 {
            let bench_reference_pct = d
                .bench
                .zip(d.road)
                .filter(|(b, _)| *b != 0.0)
                .map(|(b, r)| (b - r).abs() / b.abs() * 100.0);
            disagreeing.push(AuditCell {
                condition: d.condition.clone(),
                figure: d.figure,
                printed_pct: p,
                computed_pct: c,
                bench_reference_pct,
            });
        }
    }
    (compared, disagreeing)
}

/// What a compare report says of one input log.
#[derive(Debug, Clone, PartialEq)]
pub struct LogInfo {
    /// The side it was given as.
    pub side: crate::run::Source,
    /// The log's path, as given.
    pub file: String,
    /// The rig its metadata names, or the one its channels suggest.
    pub source: crate::run::Source,
    /// The rig its metadata names, if it names one.
    pub metadata_source: Option<crate::run::Source>,
    /// Each stop's condition, in order.
    pub conditions: Vec<String>,
    /// Sample rate from the median sample period, Hz; NaN when that is 0.
    pub rate_hz: f64,
    /// Time from the first sample to the last, s.
    pub duration_s: f64,
    /// Stops found.
    pub stops: usize,
    /// The log's metadata besides source and condition.
    pub tags: Vec<(String, String)>,
    /// Why a figure is missing, and how the onset is known: per stop.
    pub notes: Vec<String>,
}

impl LogInfo {
    /// Describe `run`, given as `side`, with its measured `stops`.
    pub fn of(side: crate::run::Source, run: &crate::run::Run, stops: &[StopMetrics]) -> Self {
        let period = run.sample_period_s();
        LogInfo {
            side,
            file: run.label.clone(),
            source: run.source(),
            metadata_source: run.meta.source,
            conditions: stops.iter().map(crate::metrics::condition_of).collect(),
            rate_hz: if period > 0.0 { 1.0 / period } else { f64::NAN },
            duration_s: run
                .time_s
                .last()
                .zip(run.time_s.first())
                .map(|(b, a)| b - a)
                .unwrap_or(0.0),
            stops: stops.len(),
            tags: run
                .meta
                .tags
                .iter()
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect(),
            notes: stops
                .iter()
                .flat_map(crate::metrics::reader_notes)
                .collect(),
        }
    }
}
/// The conditions of a difference table, in the order they first appear.
pub fn conditions(d: &[Difference]) -> Vec<&str> {
    let mut out: Vec<&str> = Vec::new();
    for x in d {
        if !out.contains(&x.condition.as_str()) {
            out.push(&x.condition);
        }
    }
    out
}

/// The cell of a difference table for one condition and figure.
pub fn cell<'a>(d: &'a [Difference], condition: &str, figure: &str) -> Option<&'a Difference> {
    d.iter()
        .find(|x| x.condition == condition && x.figure == figure)
}

/// One side of a comparison as read: its figures and, for logs, what a report shows of them.
#[derive(Debug, Clone, Default)]
pub struct Side {
    /// Each condition's figures, in the order read.
    pub figures: Vec<ConditionFigures>,
    /// The logs read, as a report describes them.
    pub logs: Vec<LogInfo>,
    /// The metrics tables read, by path.
    pub tables: Vec<String>,
    /// Each stop's time series, when asked for (a report plots them).
    pub traces: Vec<StopTrace>,
    /// What a reader should be warned of: a log given as the other rig's.
    pub warnings: Vec<String>,
}

impl Side {
    /// Append another file's side after this one's.
    pub fn extend(&mut self, other: Side) {
        self.figures.extend(other.figures);
        self.logs.extend(other.logs);
        self.tables.extend(other.tables);
        self.traces.extend(other.traces);
        self.warnings.extend(other.warnings);
    }
}

/// One side's figures from one file: a metrics table as it is, or the stop of a log (one stop
/// per log; more is an error, since the pairing would be a guess). A log whose metadata says it
/// comes from the other rig is compared all the same, with a warning. `traced`: keep the time
/// series a report plots.
pub fn read_side(path: &Path, expected: Source, options: &Options, traced: bool) -> Result<Side> {
    if is_metrics_table(path) {
        return Ok(Side {
            figures: read_table(path)?,
            tables: vec![path.display().to_string()],
            ..Side::default()
        });
    }
    let Evaluated { run, evaluation } = evaluate_stops(path, options)?;
    let stops = evaluation.stops;
    let mut warnings = Vec::new();
    if run.meta.source.is_some_and(|s| s != expected) {
        warnings.push(format!(
            "{}: given as the {expected} side, but its metadata says it is a {} run",
            path.display(),
            run.source()
        ));
    }
    if stops.len() > 1 {
        return Err(Error::input(
            path.display().to_string(),
            format!(
                "{} stops in one log: compare logs of one stop each, or metrics tables",
                stops.len()
            ),
        ));
    }
    let traces = if traced {
        stops
            .iter()
            .map(|s| traces::of_stop(&run, s, &options.metrics))
            .collect::<Result<_>>()?
    } else {
        Vec::new()
    };
    Ok(Side {
        figures: stops.iter().map(ConditionFigures::from_stop).collect(),
        logs: vec![LogInfo::of(expected, &run, &stops)],
        tables: Vec::new(),
        traces,
        warnings,
    })
}
