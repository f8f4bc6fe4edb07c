//! One JSON document: `{"brakeval": VERSION, "schema": 1, "stops": [ ...one object per stop... ]}`.
//! Keys are those of [`StopMetrics`] (DESIGN §4); a figure that cannot be computed is `null` and
//! `notes` says why.

use serde::Serialize;

use super::Exporter;
use crate::metrics::StopMetrics;

/// Bumped only when a key changes meaning or disappears.
pub const SCHEMA_VERSION: u32 = 1;

pub struct JsonExporter;

#[derive(Serialize)]
struct Document<'a> {
    brakeval: &'static str,
    schema: u32,
    stops: &'a [StopMetrics],
}

impl Exporter for JsonExporter {
    fn render(&self, stops: &[StopMetrics]) -> String {
        let doc = Document { brakeval: env!("CARGO_PKG_VERSION"), schema: SCHEMA_VERSION, stops };
        let mut out = serde_json::to_string_pretty(&doc).expect("metrics serialise");
        out.push('\n');
        out
    }
}

/// One compact JSON object per stop per line (the keys of [`StopMetrics`]).
pub struct JsonLinesExporter;

impl Exporter for JsonLinesExporter {
    fn render(&self, stops: &[StopMetrics]) -> String {
        let mut out = String::new();
        for stop in stops {
            out.push_str(&serde_json::to_string(stop).expect("metrics serialise"));
            out.push('\n');
        }
        out
    }
}
