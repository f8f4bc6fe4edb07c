//! How a stop or a brake event is filed, and which of its notes a reader of a table should see.

use std::collections::BTreeMap;

use super::{EventMetrics, StopMetrics};

/// The condition a stop is filed under: the log's own, else the file's stem.
pub fn condition_of(stop: &StopMetrics) -> String {
    condition_or_stem(&stop.condition, &stop.file)
}

/// The condition a brake event is filed under, as for stops.
pub fn event_condition(event: &EventMetrics) -> String {
    condition_or_stem(&event.condition, &event.file)
}

fn condition_or_stem(condition: &Option<String>, file: &str) -> String {
    condition.clone().unwrap_or_else(|| {
        std::path::Path::new(file)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| file.to_string())
    })
}

/// Say each reason once: a note that stands under two or more of the null figures `null` (the log
/// ends inside the stop; a channel the log lacks) moves to `voided`, reason → figures, beside the
/// reasons the gaps put there. Notes of one figure, and notes on figures that have a value, stay.
pub fn say_once(
    notes: &mut BTreeMap<String, String>,
    voided: &mut BTreeMap<String, Vec<String>>,
    null: &[String],
) {
    let mut by_text: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for key in null {
        if let Some(text) = notes.get(key) {
            by_text.entry(text.clone()).or_default().push(key.clone());
        }
    }
    for (text, keys) in by_text {
        if keys.len() < 2 && !voided.contains_key(&text) {
            continue;
        }
        let figures = voided.entry(text).or_default();
        for key in keys {
            notes.remove(&key);
            if !figures.contains(&key) {
                figures.push(key);
            }
        }
    }
}

/// The voided reasons as "figure, figure: reason" lines, for tables and cells.
pub fn voided_lines(voided: &BTreeMap<String, Vec<String>>) -> Vec<String> {
    voided
        .iter()
        .map(|(reason, figures)| format!("{}: {reason}", figures.join(", ")))
        .collect()
}

/// What a reader of a table should know of a brake event: why figures are missing, gaps.
pub fn event_reader_notes(event: &EventMetrics) -> Vec<String> {
    let mut lines = voided_lines(&event.voided);
    lines.extend(grouped(
        event
            .notes
            .iter()
            .filter(|(k, _)| !matches!(k.as_str(), "reference" | "release")),
    ));
    lines
}

/// A stop's [`reader_notes`], the figures that share a note on one line: a gap that voids every
/// figure of a stop is said once, not sixteen times.
pub fn reader_notes_grouped(stop: &StopMetrics) -> Vec<String> {
    let mut lines = voided_lines(&stop.voided);
    lines.extend(grouped(reader_note_pairs(stop)));
    lines
}

/// "key: text" lines, one per distinct text, its keys in their first order.
fn grouped<'a>(pairs: impl Iterator<Item = (&'a String, &'a String)>) -> Vec<String> {
    let mut lines: Vec<(Vec<&str>, &str)> = Vec::new();
    for (key, text) in pairs {
        match lines.iter_mut().find(|(_, t)| *t == text.as_str()) {
            Some((keys, _)) => keys.push(key),
            None => lines.push((vec![key.as_str()], text.as_str())),
        }
    }
    lines
        .into_iter()
        .map(|(keys, text)| format!("{}: {text}", keys.join(", ")))
        .collect()
}

/// Notes worth showing a reader next to a table: why figures are missing, how the onset is known.
/// (Informational notes — the reference speed, the filter — stay in JSON and CSV.)
pub fn reader_notes(stop: &StopMetrics) -> Vec<String> {
    let mut lines = voided_lines(&stop.voided);
    lines.extend(reader_note_pairs(stop).map(|(k, v)| format!("{k}: {v}")));
    lines
}

fn reader_note_pairs(stop: &StopMetrics) -> impl Iterator<Item = (&String, &String)> {
    stop.notes
        .iter()
        .filter(|(k, _)| !matches!(k.as_str(), "reference" | "peak_decel_mps2"))
        .filter(|(k, _)| {
            !(k.as_str() == "corrected_distance_m" && stop.corrected_distance_m.is_none())
        })
}
