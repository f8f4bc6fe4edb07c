//! The difference table of `compare`, in each output format. The wide layouts (table, Markdown,
//! CSV) are the paper's Table 4: a row per condition, a column per figure, |difference| in %.
//! JSON carries every cell in full: both values, signed and absolute differences, notes.

use serde::Serialize;

use super::{fmt_value, Format};
use crate::analysis::compare::{cell, conditions, AuditCell, Difference, FIGURES};

/// What `compare` reports.
pub struct Comparison<'a> {
    /// The differences, one per condition and figure, road as reference.
    pub differences: &'a [Difference],
    /// Cells compared with a printed table, and those that disagree.
    pub audit: Option<(usize, &'a [AuditCell])>,
}

fn audit_lines(c: &Comparison) -> Vec<String> {
    let Some((compared, cells)) = c.audit else { return Vec::new() };
    let mut lines = vec![format!(
        "printed table: {} of {compared} cells agree with the computed differences within 0.01",
        compared - cells.len()
    )];
    for a in cells {
        let bench_ref = a.bench_reference_pct.map(|b| format!(", {b:.2} with the bench value as reference")).unwrap_or_default();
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
        Format::Jsonl => c.differences.iter().map(|d| serde_json::to_string(d).expect("serialise") + "\n").collect(),
        Format::Csv => csv(c),
        Format::Md => markdown(c),
        Format::Table => table(c),
    }
}

/// The paper's Table 4 layout as text cells: a row per condition, |difference| in % to two
/// decimals per figure.
fn wide(c: &Comparison) -> (Vec<String>, Vec<Vec<String>>) {
    let header: Vec<String> = std::iter::once("condition".to_string()).chain(FIGURES.iter().map(|f| format!("{f} %"))).collect();
    let rows: Vec<Vec<String>> = conditions(c.differences)
        .into_iter()
        .map(|cond| {
            let values = FIGURES.iter().map(|f| fmt_value(cell(c.differences, cond, f).and_then(|d| d.difference_pct), 2));
            std::iter::once(cond.to_string()).chain(values).collect()
        })
        .collect();
    (header, rows)
}

fn table(c: &Comparison) -> String {
    let (header, rows) = wide(c);
    let mut out = String::from("difference_pct = |bench − road| / |road| · 100 (road as reference)\n");
    out.push_str(&super::table::aligned(&header, &rows));
    for line in audit_lines(c) {
        out.push_str(&line);
        out.push('\n');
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
    out
}

fn csv(c: &Comparison) -> String {
    let mut w = ::csv::Writer::from_writer(Vec::new());
    let header: Vec<&str> = std::iter::once("condition").chain(FIGURES).collect();
    w.write_record(&header).expect("writing to memory");
    for cond in conditions(c.differences) {
        let mut row = vec![cond.to_string()];
        row.extend(FIGURES.iter().map(|f| cell(c.differences, cond, f).and_then(|d| d.difference_pct).map(|v| v.to_string()).unwrap_or_default()));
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
        audit: c.audit.map(|(compared, disagreeing)| AuditDocument { compared, disagreeing }),
    };
    let mut out = serde_json::to_string_pretty(&doc).expect("differences serialise");
    out.push('\n');
    out
}
