//! Formats of the metric results, one [`Exporter`] per format. The metric engine computes; these
//! only format.

pub mod compare_report;
pub mod csv;
pub mod demo;
pub mod differences;
pub mod html;
pub mod inspect;
pub mod json;
pub mod markdown;
pub mod report;
pub mod table;
pub mod verdicts;

use crate::metrics::StopMetrics;

/// `--format`
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Aligned text for a terminal
    Table,
    /// One JSON document (stable keys, see README)
    Json,
    /// One JSON object per stop per line, streamed as each log is done
    Jsonl,
    /// One row per stop; the paper's table columns first
    Csv,
    /// A Markdown table
    Md,
}

/// Turns stop figures into one output document.
pub trait Exporter {
    fn render(&self, stops: &[StopMetrics]) -> String;
}

pub fn exporter(format: Format) -> Box<dyn Exporter> {
    match format {
        Format::Table => Box::new(table::TableExporter),
        Format::Json => Box::new(json::JsonExporter),
        Format::Jsonl => Box::new(json::JsonLinesExporter),
        Format::Csv => Box::new(csv::CsvExporter),
        Format::Md => Box::new(markdown::MarkdownExporter),
    }
}

/// The condition a stop is filed under: the log's own, else the file's stem.
pub fn condition_of(stop: &StopMetrics) -> String {
    stop.condition.clone().unwrap_or_else(|| {
        std::path::Path::new(&stop.file)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| stop.file.clone())
    })
}

/// A column of the human-readable tables: header, decimals, value.
pub struct Column {
    pub header: &'static str,
    pub decimals: usize,
    pub value: fn(&StopMetrics) -> Option<f64>,
}

/// The figures shown in the table and Markdown formats (the CSV and JSON carry everything).
pub const SUMMARY_COLUMNS: &[Column] = &[
    Column { header: "v0 km/h", decimals: 2, value: |s| Some(s.v0_kmh) },
    Column { header: "time s", decimals: 3, value: |s| s.braking_time_s },
    Column { header: "dist m", decimals: 3, value: |s| s.braking_distance_m },
    Column { header: "corr m", decimals: 3, value: |s| s.corrected_distance_m },
    Column { header: "MFDD m/s²", decimals: 3, value: |s| s.mfdd_mps2 },
    Column { header: "mean m/s²", decimals: 3, value: |s| s.mean_decel_mps2 },
    Column { header: "peak m/s²", decimals: 3, value: |s| s.peak_decel_mps2 },
    Column { header: "coord s", decimals: 3, value: |s| s.coordination_time_s },
    Column { header: "z_AL", decimals: 3, value: |s| s.z_al },
    Column { header: "ε", decimals: 3, value: |s| s.adhesion_utilization },
    Column { header: "slip RMS %", decimals: 2, value: |s| s.slip_rms_pct },
    Column { header: "slip 10–20 %", decimals: 2, value: |s| s.slip_optimal_pct },
];

/// Notes worth showing a reader next to a table: why figures are missing, how the onset is known.
/// (Informational notes — the reference speed, the filter — stay in JSON and CSV.)
pub fn reader_notes(stop: &StopMetrics) -> Vec<String> {
    stop.notes
        .iter()
        .filter(|(k, _)| !matches!(k.as_str(), "reference" | "peak_decel_mps2"))
        .filter(|(k, _)| !(k.as_str() == "corrected_distance_m" && stop.corrected_distance_m.is_none()))
        .map(|(k, v)| format!("{k}: {v}"))
        .collect()
}

/// Text as XML and HTML show it literally (JUnit files, the HTML report).
pub fn escape_markup(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;").replace('\'', "&apos;")
}

pub fn fmt_value(value: Option<f64>, decimals: usize) -> String {
    match value {
        Some(v) if v.is_finite() => format!("{v:.decimals$}"),
        _ => "—".to_string(),
    }
}
