//! Markdown tables, for reports and pull requests: the stops, then the brake events
//! (applications released before standstill), then the notes.

use super::{fmt_value, Exporter, EVENT_COLUMNS};
use crate::metrics::figure::summary_figures;
use crate::metrics::{condition_of, event_condition, event_reader_notes, reader_notes_grouped, Evaluation};

/// Markdown tables of the stops and of the brake events, then the notes as a list.
pub struct MarkdownExporter;

impl Exporter for MarkdownExporter {
    fn render_evaluation(&self, evaluation: &Evaluation) -> String {
        let (stops, events) = (&evaluation.stops, &evaluation.events);
        let mut out = String::new();
        if !stops.is_empty() || events.is_empty() {
            out.push_str("| condition | stop | source |");
            for f in summary_figures() {
                out.push_str(&format!(" {} |", f.short));
            }
            out.push_str("\n|---|---:|---|");
            out.push_str(&"---:|".repeat(summary_figures().count()));
            out.push('\n');
            for s in stops {
                out.push_str(&format!("| {} | {} | {} |", condition_of(s), s.stop, s.source));
                for f in summary_figures() {
                    out.push_str(&format!(" {} |", fmt_value((f.value)(s), f.decimals)));
                }
                out.push('\n');
            }
        }
        if !events.is_empty() {
            if !out.is_empty() {
                out.push('\n');
            }
            out.push_str("Brake events (released before standstill):\n\n| condition | event | source |");
            for c in EVENT_COLUMNS {
                out.push_str(&format!(" {} |", c.header));
            }
            out.push_str("\n|---|---:|---|");
            out.push_str(&"---:|".repeat(EVENT_COLUMNS.len()));
            out.push('\n');
            for e in events {
                out.push_str(&format!("| {} | {} | {} |", event_condition(e), e.event, e.source));
                for c in EVENT_COLUMNS {
                    out.push_str(&format!(" {} |", fmt_value((c.value)(e), c.decimals)));
                }
                out.push('\n');
            }
        }
        let notes: Vec<String> = stops
            .iter()
            .flat_map(|s| reader_notes_grouped(s).into_iter().map(move |n| format!("- {} stop {}: {}", s.file, s.stop, n)))
            .chain(events.iter().flat_map(|e| event_reader_notes(e).into_iter().map(move |n| format!("- {} event {}: {}", e.file, e.event, n))))
            .collect();
        if !notes.is_empty() {
            out.push_str("\nNotes:\n\n");
            out.push_str(&notes.join("\n"));
            out.push('\n');
        }
        out
    }
}
