//! The summary of repeated stops (`brakeval summary`), in each output format. Table, Markdown
//! and CSV have a row per group and figure: the grouping labels, the figure, n, mean, standard
//! deviation, min, max and the 95 % interval of the mean. JSON is one document with a group per
//! object; JSON lines a group per line.

use serde::Serialize;

use super::Format;
use crate::analysis::summary::{Group, Stats};
use crate::number;

/// The summary in `format`.
pub fn render(format: Format, groups: &[Group]) -> String {
    match format {
        Format::Json => {
            let doc = Document {
                brakeval: env!("CARGO_PKG_VERSION"),
                schema: super::json::SCHEMA_VERSION,
                groups: groups.iter().map(json_group).collect(),
            };
            serde_json::to_string_pretty(&doc).expect("a summary serialises") + "\n"
        }
        Format::Jsonl => groups
            .iter()
            .map(|g| serde_json::to_string(&json_group(g)).expect("a summary serialises") + "\n")
            .collect(),
        Format::Csv => csv(groups),
        Format::Md => {
            let (header, rows) = cells(groups);
            let numeric: Vec<bool> = header
                .iter()
                .map(|h| NUMERIC.contains(&h.as_str()))
                .collect();
            let mut out = super::markdown::table(&header, &numeric, &rows);
            push_notes(&mut out, groups, "- ");
            out
        }
        Format::Table => {
            let (header, rows) = cells(groups);
            let mut out = super::table::aligned(&header, &rows);
            push_notes(&mut out, groups, "  ");
            out
        }
    }
}

/// The columns of the text layouts that hold numbers.
const NUMERIC: [&str; 7] = ["stops", "n", "mean", "sd", "min", "max", "95 % interval"];

/// The text layouts: a row per group and figure that some stop of the group has.
fn cells(groups: &[Group]) -> (Vec<String>, Vec<Vec<String>>) {
    let mut header: Vec<String> = groups
        .first()
        .map(|g| g.key.iter().map(|(label, _)| label.clone()).collect())
        .unwrap_or_default();
    header.extend(
        [
            "stops",
            "figure",
            "n",
            "mean",
            "sd",
            "min",
            "max",
            "95 % interval",
        ]
        .map(String::from),
    );
    let mut rows = Vec::new();
    for g in groups {
        for (figure, stats) in &g.figures {
            let Some(s) = stats else { continue };
            let d = figure.decimals + 1;
            let mut row: Vec<String> = g.key.iter().map(|(_, value)| value.clone()).collect();
            row.extend([
                g.stops.to_string(),
                figure.label(),
                s.n.to_string(),
                number::fixed(Some(s.mean), d),
                number::fixed(s.sd, d),
                number::fixed(Some(s.min), d),
                number::fixed(Some(s.max), d),
                s.ci95
                    .map_or("—".to_string(), |(lo, hi)| format!("{lo:.d$} … {hi:.d$}")),
            ]);
            rows.push(row);
        }
    }
    (header, rows)
}

fn push_notes(out: &mut String, groups: &[Group], bullet: &str) {
    let notes: Vec<String> = groups
        .iter()
        .flat_map(|g| {
            let name = g
                .key
                .iter()
                .map(|(_, v)| v.as_str())
                .collect::<Vec<_>>()
                .join(" / ");
            g.notes.iter().map(move |n| format!("{name}: {n}"))
        })
        .collect();
    if !notes.is_empty() {
        out.push_str("\nNotes:\n");
        for n in notes {
            out.push_str(&format!("{bullet}{}\n", super::markdown::text(&n)));
        }
    }
}

/// Long CSV: the labels, `stops`, `figure` (the key), n, mean, sd, min, max, ci95_low,
/// ci95_high, notes; blank cells are nulls, numbers in full precision.
fn csv(groups: &[Group]) -> String {
    let mut writer = ::csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = groups
        .first()
        .map(|g| g.key.iter().map(|(label, _)| label.clone()).collect())
        .unwrap_or_default();
    header.extend(
        [
            "stops",
            "figure",
            "n",
            "mean",
            "sd",
            "min",
            "max",
            "ci95_low",
            "ci95_high",
            "notes",
        ]
        .map(String::from),
    );
    writer.write_record(&header).expect("writing to memory");
    let full = |v: Option<f64>| {
        v.filter(|v| v.is_finite())
            .map(|v| v.to_string())
            .unwrap_or_default()
    };
    for g in groups {
        let notes = g.notes.join(" | ");
        for (figure, stats) in &g.figures {
            let mut row: Vec<String> = g.key.iter().map(|(_, value)| value.clone()).collect();
            row.push(g.stops.to_string());
            row.push(figure.key.to_string());
            match stats {
                Some(s) => row.extend([
                    s.n.to_string(),
                    full(Some(s.mean)),
                    full(s.sd),
                    full(Some(s.min)),
                    full(Some(s.max)),
                    full(s.ci95.map(|c| c.0)),
                    full(s.ci95.map(|c| c.1)),
                ]),
                None => row.extend([
                    "0".to_string(),
                    String::new(),
                    String::new(),
                    String::new(),
                    String::new(),
                    String::new(),
                    String::new(),
                ]),
            }
            row.push(notes.clone());
            writer.write_record(&row).expect("writing to memory");
        }
    }
    String::from_utf8(writer.into_inner().expect("flushing to memory"))
        .expect("CSV of UTF-8 fields")
}

#[derive(Serialize)]
struct Document {
    brakeval: &'static str,
    schema: u32,
    groups: Vec<JsonGroup>,
}

#[derive(Serialize)]
struct JsonGroup {
    /// The grouping labels and their values.
    key: serde_json::Map<String, serde_json::Value>,
    stops: usize,
    /// Each figure's statistics, `null` when no stop of the group has it.
    figures: serde_json::Map<String, serde_json::Value>,
    notes: Vec<String>,
}

fn json_group(g: &Group) -> JsonGroup {
    let key = g
        .key
        .iter()
        .map(|(label, value)| (label.clone(), serde_json::Value::String(value.clone())))
        .collect();
    let figures = g
        .figures
        .iter()
        .map(|(f, s)| {
            (
                f.key.to_string(),
                s.as_ref().map_or(serde_json::Value::Null, |s: &Stats| {
                    serde_json::to_value(s).expect("stats serialise")
                }),
            )
        })
        .collect();
    JsonGroup {
        key,
        stops: g.stops,
        figures,
        notes: g.notes.clone(),
    }
}
