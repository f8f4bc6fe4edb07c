//! The difference table of `compare`, in each output format. The wide layouts (table, Markdown,
//! CSV) are the paper's Table 4: a row per condition, a column per figure, |difference| in %.
//! JSON carries every cell in full: both values, signed and absolute differences, notes.

use serde::Serialize;

use super::Format;
use crate::analysis::compare::{cell, conditions, AuditCell, Difference};
use crate::analysis::repeats::RepeatDifference;
use crate::metrics::figure::PAPER_KEYS;
use crate::number;

/// What `compare` reports.
pub struct Comparison<'a> {
    /// The differences, one per condition and figure, road as reference.
    pub differences: &'a [Difference],
    /// Cells compared with a printed table, and those that disagree.
    pub audit: Option<(usize, &'a [AuditCell])>,
    /// With repeated stops, each difference over them, with its interval (Welch).
    pub repeats: Option<&'a [RepeatDifference]>,
}

/// The differences over repeats as text cells: condition, figure, n and mean of each side,
/// bench − road, its 95 % interval and whether it excludes zero.
pub fn repeat_cells(repeats: &[RepeatDifference]) -> (Vec<String>, Vec<Vec<String>>) {
    let header = [
        "condition",
        "figure",
        "n bench",
        "n road",
        "bench mean",
        "road mean",
        "bench − road",
        "95 % interval",
        "excludes 0",
    ];
    let rows = repeats
        .iter()
        .filter(|d| d.bench.is_some() || d.road.is_some())
        .map(|d| {
            let decimals = crate::metrics::figure::figure(d.figure).map_or(3, |f| f.decimals + 1);
            vec![
                d.condition.clone(),
                d.figure.to_string(),
                d.bench.map_or("0".into(), |s| s.n.to_string()),
                d.road.map_or("0".into(), |s| s.n.to_string()),
                number::fixed(d.bench.map(|s| s.mean), decimals),
                number::fixed(d.road.map(|s| s.mean), decimals),
                number::fixed(d.difference, decimals),
                d.ci95.map_or("—".to_string(), |(lo, hi)| {
                    format!("{lo:.decimals$} … {hi:.decimals$}")
                }),
                match d.excludes_zero {
                    Some(true) => "yes".into(),
                    Some(false) => "no".into(),
                    None => "—".into(),
                },
            ]
        })
        .collect();
    (header.map(String::from).to_vec(), rows)
}

/// What the text layouts say under the table of repeats: why an interval is missing.
/// One line per condition and reason, naming the figures it holds for.
pub fn repeat_notes(repeats: &[RepeatDifference]) -> Vec<String> {
    let mut grouped: Vec<(&str, &str, Vec<&str>)> = Vec::new();
    for d in repeats.iter().filter(|d| d.ci95.is_none()) {
        let Some(note) = d.note.as_deref() else {
            continue;
        };
        match grouped
            .iter_mut()
            .find(|(c, n, _)| *c == d.condition && *n == note)
        {
            Some((_, _, figures)) => figures.push(d.figure),
            None => grouped.push((&d.condition, note, vec![d.figure])),
        }
    }
    grouped
        .into_iter()
        .map(|(condition, note, figures)| format!("{condition} ({}): {note}", figures.join(", ")))
        .collect()
}

const REPEATS_TITLE: &str =
    "Over repeats: each side's mean, and the 95 % interval of bench − road (Welch)";

/// The differences over repeats as CSV: a row per condition and figure, both sides' n, mean and
/// sd, the difference, its standard error, degrees of freedom and interval, and the note.
pub fn repeats_csv(repeats: &[RepeatDifference]) -> String {
    let mut w = ::csv::Writer::from_writer(Vec::new());
    w.write_record([
        "condition",
        "figure",
        "bench_n",
        "bench_mean",
        "bench_sd",
        "road_n",
        "road_mean",
        "road_sd",
        "difference",
        "standard_error",
        "dof",
        "ci95_low",
        "ci95_high",
        "excludes_zero",
        "note",
    ])
    .expect("writing to memory");
    let full = |v: Option<f64>| {
        v.filter(|v| v.is_finite())
            .map(|v| v.to_string())
            .unwrap_or_default()
    };
    for d in repeats {
        w.write_record([
            d.condition.clone(),
            d.figure.to_string(),
            d.bench.map_or("0".into(), |s| s.n.to_string()),
            full(d.bench.map(|s| s.mean)),
            full(d.bench.and_then(|s| s.sd)),
            d.road.map_or("0".into(), |s| s.n.to_string()),
            full(d.road.map(|s| s.mean)),
            full(d.road.and_then(|s| s.sd)),
            full(d.difference),
            full(d.standard_error),
            full(d.dof),
            full(d.ci95.map(|c| c.0)),
            full(d.ci95.map(|c| c.1)),
            d.excludes_zero.map(|e| e.to_string()).unwrap_or_default(),
            d.note.clone().unwrap_or_default(),
        ])
        .expect("writing to memory");
    }
    String::from_utf8(w.into_inner().expect("flushing to memory")).expect("UTF-8")
}

fn audit_lines(c: &Comparison) -> Vec<String> {
    let Some((compared, cells)) = c.audit else {
        return Vec::new();
    };
    let mut lines = vec![format!(
        "printed table: {} of {compared} cells agree with the computed differences within 0.01",
        compared - cells.len()
    )];
    for a in cells {
        let bench_ref = a
            .bench_reference_pct
            .map(|b| format!(", {b:.2} with the bench value as reference"))
            .unwrap_or_default();
        lines.push(format!(
            "  {} {}: printed {:.2}, computed {:.2} (road as reference){bench_ref}",
            a.condition, a.figure, a.printed_pct, a.computed_pct
        ));
    }
    lines
}

/// The comparison in `format`: table, Markdown and CSV in the wide layout of Table 4, JSON with every
/// cell in full, JSON lines one [`Difference`] per line. The audit of a printed table follows in
/// table, Markdown and JSON; CSV and JSON lines leave it out.
pub fn render(format: Format, c: &Comparison) -> String {
    match format {
        Format::Json => json(c),
        Format::Jsonl => c
            .differences
            .iter()
            .map(|d| serde_json::to_string(d).expect("serialise") + "\n")
            .collect(),
        Format::Csv => csv(c),
        Format::Md => markdown(c),
        Format::Table => table(c),
    }
}

/// The paper's Table 4 layout as text cells: a row per condition, |difference| in % to two
/// decimals per figure.
fn wide(c: &Comparison) -> (Vec<String>, Vec<Vec<String>>) {
    let header: Vec<String> = std::iter::once("condition".to_string())
        .chain(PAPER_KEYS.iter().map(|f| format!("{f} %")))
        .collect();
    let rows: Vec<Vec<String>> = conditions(c.differences)
        .into_iter()
        .map(|cond| {
            let values = PAPER_KEYS.iter().map(|f| {
                number::fixed(
                    cell(c.differences, cond, f).and_then(|d| d.difference_pct),
                    2,
                )
            });
            std::iter::once(cond.to_string()).chain(values).collect()
        })
        .collect();
    (header, rows)
}

fn table(c: &Comparison) -> String {
    let (header, rows) = wide(c);
    let mut out =
        String::from("difference_pct = |bench − road| / |road| · 100 (road as reference)\n");
    out.push_str(&super::table::aligned(&header, &rows));
    for line in audit_lines(c) {
        out.push_str(&line);
        out.push('\n');
    }
    if let Some(repeats) = c.repeats {
        let (header, rows) = repeat_cells(repeats);
        out.push_str(&format!("\n{REPEATS_TITLE}\n"));
        out.push_str(&super::table::aligned(&header, &rows));
        for note in repeat_notes(repeats) {
            out.push_str(&format!("  {note}\n"));
        }
    }
    out
}

fn markdown(c: &Comparison) -> String {
    let (header, rows) = wide(c);
    let numeric: Vec<bool> = (0..header.len()).map(|i| i > 0).collect();
    let mut out = super::markdown::table(&header, &numeric, &rows);
    let audit = audit_lines(c);
    if !audit.is_empty() {
        out.push('\n');
        for line in audit {
            out.push_str(&format!("{}\n", line.trim_start().replace("  ", "")));
        }
    }
    if let Some(repeats) = c.repeats {
        let (header, rows) = repeat_cells(repeats);
        let numeric: Vec<bool> = (0..header.len()).map(|i| (2..8).contains(&i)).collect();
        out.push_str(&format!("\n{REPEATS_TITLE}:\n\n"));
        out.push_str(&super::markdown::table(&header, &numeric, &rows));
        let notes = repeat_notes(repeats);
        if !notes.is_empty() {
            out.push('\n');
            for note in notes {
                out.push_str(&format!("- {}\n", super::markdown::text(&note)));
            }
        }
    }
    out
}

fn csv(c: &Comparison) -> String {
    let mut w = ::csv::Writer::from_writer(Vec::new());
    let header: Vec<&str> = std::iter::once("condition").chain(PAPER_KEYS).collect();
    w.write_record(&header).expect("writing to memory");
    for cond in conditions(c.differences) {
        let mut row = vec![cond.to_string()];
        row.extend(PAPER_KEYS.iter().map(|f| {
            cell(c.differences, cond, f)
                .and_then(|d| d.difference_pct)
                .map(|v| v.to_string())
                .unwrap_or_default()
        }));
        w.write_record(&row).expect("writing to memory");
    }
    String::from_utf8(w.into_inner().expect("flushing to memory")).expect("UTF-8")
}

#[derive(Serialize)]
struct Document<'a> {
    brakeval: &'static str,
    schema: u32,
    reference: &'static str,
    differences: &'a [Difference],
    #[serde(skip_serializing_if = "Option::is_none")]
    audit: Option<AuditDocument<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    repeats: Option<&'a [RepeatDifference]>,
}

#[derive(Serialize)]
struct AuditDocument<'a> {
    compared: usize,
    disagreeing: &'a [AuditCell],
}

fn json(c: &Comparison) -> String {
    let doc = Document {
        brakeval: env!("CARGO_PKG_VERSION"),
        schema: super::json::SCHEMA_VERSION,
        reference: "road",
        differences: c.differences,
        audit: c.audit.map(|(compared, disagreeing)| AuditDocument {
            compared,
            disagreeing,
        }),
        repeats: c.repeats,
    };
    let mut out = serde_json::to_string_pretty(&doc).expect("differences serialise");
    out.push('\n');
    out
}
