//! A Markdown table, for reports and pull requests.

use super::{condition_of, fmt_value, reader_notes, Exporter, SUMMARY_COLUMNS};
use crate::metrics::StopMetrics;

pub struct MarkdownExporter;

impl Exporter for MarkdownExporter {
    fn render(&self, stops: &[StopMetrics]) -> String {
        let mut out = String::from("| condition | stop | source |");
        for c in SUMMARY_COLUMNS {
            out.push_str(&format!(" {} |", c.header));
        }
        out.push_str("\n|---|---:|---|");
        out.push_str(&"---:|".repeat(SUMMARY_COLUMNS.len()));
        out.push('\n');
        for s in stops {
            out.push_str(&format!("| {} | {} | {} |", condition_of(s), s.stop, s.source));
            for c in SUMMARY_COLUMNS {
                out.push_str(&format!(" {} |", fmt_value((c.value)(s), c.decimals)));
            }
            out.push('\n');
        }
        let notes: Vec<String> = stops
            .iter()
            .flat_map(|s| reader_notes(s).into_iter().map(move |n| format!("- {} stop {}: {}", s.file, s.stop, n)))
            .collect();
        if !notes.is_empty() {
            out.push_str("\nNotes:\n\n");
            out.push_str(&notes.join("\n"));
            out.push('\n');
        }
        out
    }
}
