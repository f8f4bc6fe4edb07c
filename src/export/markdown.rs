//! Markdown tables, for reports and pull requests: the stops (each figure with ± its standard
//! uncertainty where it has one), then the brake events (applications released before
//! standstill), then the notes.

use super::{Exporter, EVENT_COLUMNS};
use crate::metrics::figure::summary_figures;
use crate::metrics::{
    condition_of, event_condition, event_reader_notes, reader_notes_grouped, Evaluation,
};
use crate::number;

/// Text as Markdown shows it literally: no line breaks, and no `<` that could open raw HTML
/// (one before a letter, `/`, `!` or `?`; "< 2 %" stays as it is).
pub fn text(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\r' | '\n' => out.push(' '),
            '<' if chars
                .peek()
                .is_some_and(|n| n.is_ascii_alphabetic() || matches!(n, '/' | '!' | '?')) =>
            {
                out.push_str("&lt;")
            }
            c => out.push(c),
        }
    }
    out
}

/// A table cell: [`text`], with `|` escaped so that it cannot end the cell.
fn cell(text: &str) -> String {
    self::text(text).replace('|', "\\|")
}

/// A Markdown table: the header, a column right-aligned where `numeric` says so, the rows. The
/// one table writer of every Markdown brakeval writes (metrics, differences, reports, fit reports).
pub fn table<S: AsRef<str>>(header: &[S], numeric: &[bool], rows: &[Vec<String>]) -> String {
    let line = |cells: &mut dyn Iterator<Item = &str>| {
        format!("| {} |\n", cells.map(cell).collect::<Vec<_>>().join(" | "))
    };
    let mut out = line(&mut header.iter().map(|h| h.as_ref()));
    out.push('|');
    for i in 0..header.len() {
        out.push_str(if numeric.get(i).copied().unwrap_or(false) {
            "---:|"
        } else {
            "---|"
        });
    }
    out.push('\n');
    for row in rows {
        out.push_str(&line(&mut row.iter().map(String::as_str)));
    }
    out
}

/// Markdown tables of the stops and of the brake events, then the notes as a list.
pub struct MarkdownExporter;

impl Exporter for MarkdownExporter {
    fn render_evaluation(&self, evaluation: &Evaluation) -> String {
        let (stops, events) = (&evaluation.stops, &evaluation.events);
        let mut out = String::new();
        if !stops.is_empty() || events.is_empty() {
            let header: Vec<&str> = ["condition", "stop", "source"]
                .into_iter()
                .chain(summary_figures().map(|f| f.short))
                .collect();
            let rows: Vec<Vec<String>> = stops
                .iter()
                .map(|s| {
                    let mut row = vec![condition_of(s), s.stop.to_string(), s.source.to_string()];
                    row.extend(summary_figures().map(|f| {
                        number::with_uncertainty((f.value)(s), f.uncertainty(s), f.decimals)
                    }));
                    row
                })
                .collect();
            out.push_str(&table(&header, &numeric_but(&header, [0, 2]), &rows));
        }
        if !events.is_empty() {
            if !out.is_empty() {
                out.push('\n');
            }
            out.push_str("Brake events (released before standstill):\n\n");
            let header: Vec<&str> = ["condition", "event", "source"]
                .into_iter()
                .chain(EVENT_COLUMNS.iter().map(|c| c.header))
                .collect();
            let rows: Vec<Vec<String>> = events
                .iter()
                .map(|e| {
                    let mut row = vec![
                        event_condition(e),
                        e.event.to_string(),
                        e.source.to_string(),
                    ];
                    row.extend(
                        EVENT_COLUMNS
                            .iter()
                            .map(|c| number::fixed((c.value)(e), c.decimals)),
                    );
                    row
                })
                .collect();
            out.push_str(&table(&header, &numeric_but(&header, [0, 2]), &rows));
        }
        let notes: Vec<String> = stops
            .iter()
            .flat_map(|s| {
                reader_notes_grouped(s)
                    .into_iter()
                    .map(move |n| format!("- {} stop {}: {}", s.file, s.stop, n))
            })
            .chain(events.iter().flat_map(|e| {
                event_reader_notes(e)
                    .into_iter()
                    .map(move |n| format!("- {} event {}: {}", e.file, e.event, n))
            }))
            .chain(
                evaluation
                    .without_braking
                    .iter()
                    .map(|q| format!("- {}: {}", q.file, q.note)),
            )
            .collect();
        if !notes.is_empty() {
            out.push_str("\nNotes:\n\n");
            out.push_str(&notes.join("\n"));
            out.push('\n');
        }
        out
    }
}

/// Every column numeric but those at `text`.
fn numeric_but<const N: usize>(header: &[&str], text: [usize; N]) -> Vec<bool> {
    (0..header.len()).map(|i| !text.contains(&i)).collect()
}
