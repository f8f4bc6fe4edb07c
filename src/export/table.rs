//! Aligned text for a terminal.

use super::{condition_of, fmt_value, reader_notes, Exporter, SUMMARY_COLUMNS};
use crate::metrics::StopMetrics;

pub struct TableExporter;

impl Exporter for TableExporter {
    fn render(&self, stops: &[StopMetrics]) -> String {
        let mut header: Vec<String> = vec!["file".into(), "condition".into(), "stop".into(), "source".into()];
        header.extend(SUMMARY_COLUMNS.iter().map(|c| c.header.to_string()));
        let rows: Vec<Vec<String>> = stops
            .iter()
            .map(|s| {
                let mut row = vec![s.file.clone(), condition_of(s), s.stop.to_string(), s.source.to_string()];
                row.extend(SUMMARY_COLUMNS.iter().map(|c| fmt_value((c.value)(s), c.decimals)));
                row
            })
            .collect();
        let widths: Vec<usize> = (0..header.len())
            .map(|i| rows.iter().map(|r| r[i].chars().count()).chain([header[i].chars().count()]).max().unwrap_or(0))
            .collect();
        let line = |cells: &[String]| {
            cells
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    let pad = widths[i] - c.chars().count();
                    if i == 0 { format!("{c}{}", " ".repeat(pad)) } else { format!("{}{c}", " ".repeat(pad)) }
                })
                .collect::<Vec<_>>()
                .join("  ")
                .trim_end()
                .to_string()
        };
        let mut out = String::new();
        out.push_str(&line(&header));
        out.push('\n');
        for row in &rows {
            out.push_str(&line(row));
            out.push('\n');
        }
        let mut notes = String::new();
        for s in stops {
            for n in reader_notes(s) {
                notes.push_str(&format!("  {} stop {}: {n}\n", s.file, s.stop));
            }
        }
        if !notes.is_empty() {
            out.push_str("notes:\n");
            out.push_str(&notes);
        }
        out
    }
}
