//! One JSON document: `{"brakeval": VERSION, "schema": 1, "stops": [...], "events": [...]}`, one
//! object per stop and one per brake event, and `"without_braking": [{"file", "note"}]` for the
//! logs in which no brake application was found (the key is left out when there are none). Keys are those of [`StopMetrics`] (docs/figures.md,
//! "Figures of a stop") and [`EventMetrics`]; a figure that cannot be computed is `null` and
//! `notes` says why.

use serde::Serialize;

use super::Exporter;
use crate::metrics::{Evaluation, EventMetrics, StopMetrics, WithoutBraking};

/// Bumped only when a key changes meaning or disappears.
pub const SCHEMA_VERSION: u32 = 1;

/// One pretty-printed JSON document of schema [`SCHEMA_VERSION`], as the module doc shows it.
pub struct JsonExporter;

#[derive(Serialize)]
struct Document<'a> {
    brakeval: &'static str,
    schema: u32,
    stops: &'a [StopMetrics],
    events: &'a [EventMetrics],
    /// Logs in which no brake application was found, with why (left out when there are none).
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    without_braking: &'a [WithoutBraking],
}

impl Exporter for JsonExporter {
    fn render_evaluation(&self, evaluation: &Evaluation) -> String {
        let doc = Document {
            brakeval: env!("CARGO_PKG_VERSION"),
            schema: SCHEMA_VERSION,
            stops: &evaluation.stops,
            events: &evaluation.events,
            without_braking: &evaluation.without_braking,
        };
        let mut out = serde_json::to_string_pretty(&doc).expect("metrics serialise");
        out.push('\n');
        out
    }
}

/// One compact JSON object per stop and per brake event per line: the keys of [`StopMetrics`]
/// or [`EventMetrics`] after `"kind": "stop"` or `"kind": "event"`.
pub struct JsonLinesExporter;

#[derive(Serialize)]
struct Line<'a, T> {
    kind: &'static str,
    #[serde(flatten)]
    item: &'a T,
}

impl Exporter for JsonLinesExporter {
    fn render_evaluation(&self, evaluation: &Evaluation) -> String {
        let mut out = String::new();
        for stop in &evaluation.stops {
            out.push_str(
                &serde_json::to_string(&Line {
                    kind: "stop",
                    item: stop,
                })
                .expect("metrics serialise"),
            );
            out.push('\n');
        }
        for event in &evaluation.events {
            out.push_str(
                &serde_json::to_string(&Line {
                    kind: "event",
                    item: event,
                })
                .expect("metrics serialise"),
            );
            out.push('\n');
        }
        for quiet in &evaluation.without_braking {
            out.push_str(
                &serde_json::to_string(&Line {
                    kind: "without_braking",
                    item: quiet,
                })
                .expect("metrics serialise"),
            );
            out.push('\n');
        }
        out
    }
}
