//! CSV logs (one header row, one column per signal) read with polars.
//!
//! Columns are recognised by canonical name with a unit suffix (`vehicle_speed_kmh`,
//! `wheel_speed_fl_rpm`, `brake_pressure_rl_bar`, `accel_x_g`, ...) or through the mapping file.
//! Columns brakeval does not know are skipped (and listed in the notes); a known signal with a
//! suffix it does not understand is an error, since guessing its unit would give wrong figures.

use std::io::{Read, Seek, SeekFrom};
use std::path::Path;
use std::sync::Arc;

use polars::prelude::*;

use super::mapping::{unit_factor, Mapping};
use super::IngestOptions;
use crate::error::{Error, Result};
use crate::run::{Run, Signal};
use crate::units::{time_unit_to_s, Unit};

/// What one CSV column becomes.
#[derive(Debug, Clone, PartialEq)]
enum Target {
    Time,
    /// `brake_trigger_time_s`: each distinct non-blank value is one trigger edge, in seconds.
    TriggerTimes,
    Signal(Signal),
}

#[derive(Debug, Clone)]
struct ColumnPlan {
    column: String,
    target: Target,
    to_si: f64,
}

/// The CSV is parsed in slices of about this many bytes, cut at line ends, so memory holds the
/// columns and one slice rather than the whole file.
const SLICE_BYTES: u64 = 16 << 20;

pub fn read(head: &[u8], path: &Path, label: &str, options: &IngestOptions) -> Result<Run> {
    let header = header_names(head, label)?;
    let plan = plan_columns(&header, options.mapping.as_ref(), label)?;

    let mut schema = Schema::with_capacity(header.len());
    for name in &header {
        let dtype = if plan.iter().any(|p| &p.column == name) { DataType::Float64 } else { DataType::String };
        schema.with_column(name.as_str().into(), dtype);
    }
    let schema = Arc::new(schema);
    let selected: Arc<[PlSmallStr]> = plan.iter().map(|p| PlSmallStr::from(p.column.as_str())).collect();
    let parse_failed = |e: PolarsError| match first_bad_cell(path, &plan) {
        Some(found) => Error::input(label, found),
        None => Error::input(label, format!("cannot parse as CSV: {e}")),
    };
    let io_failed = |e: std::io::Error| Error::input(label, format!("cannot read: {e}"));

    let header_end = head.iter().position(|&b| b == b'\n').map_or(head.len(), |i| i + 1);
    let mut file = std::fs::File::open(path).map_err(io_failed)?;
    let file_len = file.metadata().map_err(io_failed)?.len().saturating_sub(header_end as u64);
    file.seek(SeekFrom::Start(header_end as u64)).map_err(io_failed)?;
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); plan.len()];
    let mut pending: Vec<u8> = Vec::with_capacity(SLICE_BYTES as usize + (1 << 16));
    loop {
        let read = (&mut file).take(SLICE_BYTES).read_to_end(&mut pending).map_err(io_failed)?;
        let at_end = read == 0;
        let cut = if at_end { pending.len() } else { pending.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1) };
        let slice = &pending[..cut];
        if slice.iter().any(|b| !b.is_ascii_whitespace()) {
            let mut frame = CsvReadOptions::default()
                .with_has_header(false)
                .with_schema(Some(schema.clone()))
                .with_columns(Some(selected.clone()))
                .into_reader_with_file_handle(std::io::Cursor::new(slice))
                .finish()
                .map_err(parse_failed)?;
            if columns[0].is_empty() {
                // Size the columns once from the first slice's rows per byte (with a margin):
                // growing them slice by slice would copy them and fragment the heap.
                let estimate = (frame.height() as f64 * file_len as f64 / cut as f64 * 1.05) as usize;
                columns.iter_mut().for_each(|c| c.reserve_exact(estimate));
            }
            for (p, out) in plan.iter().zip(columns.iter_mut()) {
                let column = frame.drop_in_place(&p.column).map_err(|e| Error::input(label, format!("column {}: {e}", p.column)))?;
                append_f64(&column, p.to_si, out, label)?;
            }
        }
        pending.drain(..cut);
        if at_end {
            break;
        }
    }
    if columns[0].is_empty() {
        return Err(Error::input(label, "the CSV has a header but no data rows"));
    }

    let mut run = Run::default();
    let mut skipped: Vec<&str> = header.iter().map(String::as_str).filter(|h| !plan.iter().any(|p| p.column == *h)).collect();
    skipped.sort_unstable();
    if !skipped.is_empty() {
        run.ingest_notes.push(format!("columns not used: {}", skipped.join(", ")));
    }
    for (p, values) in plan.iter().zip(columns) {
        match &p.target {
            Target::Time => run.time_s = values,
            Target::TriggerTimes => run.trigger_events_s = values.into_iter().filter(|t| t.is_finite()).collect(),
            Target::Signal(s) => {
                run.signals.insert(*s, values);
            }
        }
    }
    Ok(run)
}

/// Append a parsed column, converted to SI, to `out`; blank cells (nulls) become NaN, for ingest
/// to bridge or reject.
fn append_f64(column: &Column, to_si: f64, out: &mut Vec<f64>, label: &str) -> Result<()> {
    let ca = column.f64().map_err(|e| Error::input(label, format!("column {}: {e}", column.name())))?;
    if ca.null_count() == 0 {
        for chunk in ca.downcast_iter() {
            out.extend(chunk.values().iter().map(|v| v * to_si));
        }
    } else {
        out.extend(ca.iter().map(|v| v.map_or(f64::NAN, |v| v * to_si)));
    }
    Ok(())
}

/// After a parse failure, find the first cell of a used column that is not a number (blank and
/// NaN cells are allowed), to name its row and column; reading again costs nothing on the good path.
fn first_bad_cell(path: &Path, plan: &[ColumnPlan]) -> Option<String> {
    let mut reader = ::csv::ReaderBuilder::new().has_headers(true).flexible(true).from_path(path).ok()?;
    let header = reader.headers().ok()?.clone();
    let used: Vec<(usize, &str)> = header
        .iter()
        .enumerate()
        .filter(|(_, h)| plan.iter().any(|p| p.column == h.trim().trim_matches('"')))
        .collect();
    for (row, record) in reader.records().enumerate() {
        let record = match record {
            Ok(r) => r,
            Err(e) => return Some(format!("row {}: {e}", row + 2)),
        };
        if record.len() != header.len() {
            return Some(format!("row {} has {} cells but the header has {}; fix the row", row + 2, record.len(), header.len()));
        }
        for &(i, name) in &used {
            let cell = record.get(i).unwrap_or("").trim();
            if !cell.is_empty() && cell.parse::<f64>().is_err() {
                return Some(format!(
                    "row {}, column {name}: `{}` is not a number; fix the cell (a blank cell is read as missing)",
                    row + 2,
                    truncate(cell, 40)
                ));
            }
        }
    }
    None
}

/// The names of the header row.
fn header_names(bytes: &[u8], label: &str) -> Result<Vec<String>> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let end = bytes.iter().position(|&b| b == b'\n').unwrap_or(bytes.len());
    let line = std::str::from_utf8(&bytes[..end])
        .map_err(|_| Error::input(label, "the header row is not UTF-8 text; brakeval reads CSV with one header row"))?;
    // Parsed as CSV: a quoted name may hold commas and doubled quotes.
    let mut reader = ::csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(line.trim_end_matches('\r').as_bytes());
    let names: Vec<String> = match reader.records().next() {
        Some(Ok(record)) => record.iter().map(|s| s.trim().to_string()).collect(),
        _ => Vec::new(),
    };
    if names.len() < 2 || names.iter().any(|n| n.is_empty()) {
        return Err(Error::input(
            label,
            format!("the first line `{}` is not a CSV header row: expected comma-separated column names such as time_s,vehicle_speed_kmh", truncate(line, 80)),
        ));
    }
    Ok(names)
}

fn truncate(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        format!("{}…", s.chars().take(n).collect::<String>())
    }
}

/// Decide, column by column, what each becomes: the mapping file first, then canonical names.
fn plan_columns(header: &[String], mapping: Option<&Mapping>, label: &str) -> Result<Vec<ColumnPlan>> {
    let mut plan: Vec<ColumnPlan> = Vec::new();
    let push = |plan: &mut Vec<ColumnPlan>, p: ColumnPlan| -> Result<()> {
        if let Some(other) = plan.iter().find(|q| q.target == p.target) {
            return Err(Error::input(
                label,
                format!("columns {} and {} both give {}; keep one, or map one explicitly with --map", other.column, p.column, target_name(&p.target)),
            ));
        }
        plan.push(p);
        Ok(())
    };

    if let Some(m) = mapping {
        if let Some(col) = &m.time_column {
            require_column(header, col, "time", m, label)?;
            push(&mut plan, ColumnPlan { column: col.clone(), target: Target::Time, to_si: m.time_to_s })?;
        }
        for s in &m.signals {
            if let Some(col) = &s.column {
                require_column(header, col, &s.signal.canonical(), m, label)?;
                push(&mut plan, ColumnPlan { column: col.clone(), target: Target::Signal(s.signal), to_si: s.to_si })?;
            }
        }
    }
    let radius = mapping.and_then(|m| m.dynamic_radius_m);
    for name in header {
        if plan.iter().any(|p| &p.column == name) {
            continue;
        }
        let Some((target, to_si)) = recognise(name, radius, label)? else { continue };
        if plan.iter().any(|p| p.target == target) {
            continue; // the mapping file names another column for it
        }
        push(&mut plan, ColumnPlan { column: name.clone(), target, to_si })?;
    }
    if !plan.iter().any(|p| p.target == Target::Time) {
        return Err(Error::input(
            label,
            format!(
                "no time column: expected time_s (or time_ms, time_us), or name the log's time column in a mapping file ([time] column = \"...\"); columns are: {}",
                header.join(", ")
            ),
        ));
    }
    Ok(plan)
}

fn target_name(t: &Target) -> String {
    match t {
        Target::Time => "time".into(),
        Target::TriggerTimes => "brake_trigger_time_s".into(),
        Target::Signal(s) => s.canonical(),
    }
}

fn require_column(header: &[String], col: &str, what: &str, m: &Mapping, label: &str) -> Result<()> {
    if header.iter().any(|h| h == col) {
        return Ok(());
    }
    Err(Error::input(
        label,
        format!(
            "the mapping file {} names column \"{col}\" for {what}, but the CSV has no such column; its columns are: {}",
            m.path,
            header.join(", ")
        ),
    ))
}

/// A canonical column name with a unit suffix, or `None` for a column brakeval does not know.
fn recognise(name: &str, radius_m: Option<f64>, label: &str) -> Result<Option<(Target, f64)>> {
    let lower = name.to_ascii_lowercase();
    if lower == "brake_trigger_time_s" {
        return Ok(Some((Target::TriggerTimes, 1.0)));
    }
    if let Some(unit) = lower.strip_prefix("time_") {
        return Ok(time_unit_to_s(unit).map(|f| (Target::Time, f)));
    }
    if lower == "time" {
        return Ok(Some((Target::Time, 1.0)));
    }
    if lower == "brake_trigger" {
        return Ok(Some((Target::Signal(Signal::BrakeTrigger), 1.0)));
    }
    // The longest canonical base that prefixes the name, then its unit suffix.
    let Some(signal) = Signal::all()
        .into_iter()
        .filter(|s| lower.starts_with(&format!("{}_", s.base())))
        .max_by_key(|s| s.base().len())
    else {
        return Ok(None);
    };
    let suffix = &lower[signal.base().len() + 1..];
    let unit = Unit::parse(suffix).ok_or_else(|| {
        Error::input(
            label,
            format!(
                "column {name}: unit suffix _{suffix} is not understood for {}; use one of {} (e.g. {}_{}), or give its unit in a mapping file",
                signal.base(),
                Unit::spellings_for(signal.quantity()).iter().filter(|s| !s.contains('/')).map(|s| format!("_{s}")).collect::<Vec<_>>().join(", "),
                signal.base(),
                signal.quantity().si_suffix(),
            ),
        )
    })?;
    let factor = unit_factor(signal, unit, radius_m).map_err(|m| Error::input(label, format!("column {name}: {m}")))?;
    Ok(Some((Target::Signal(signal), factor)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recognises_suffixes() {
        let (t, f) = recognise("vehicle_speed_kmh", None, "x").unwrap().unwrap();
        assert_eq!(t, Target::Signal(Signal::VehicleSpeed));
        assert!((f - 1.0 / 3.6).abs() < 1e-15);
        let (t, f) = recognise("brake_pressure_rl_bar", None, "x").unwrap().unwrap();
        assert_eq!(t, Target::Signal(Signal::BrakePressure(crate::run::Wheel::Rl)));
        assert_eq!(f, 1e5);
        assert_eq!(recognise("time_ms", None, "x").unwrap().unwrap(), (Target::Time, 1e-3));
        assert!(recognise("gps_latitude", None, "x").unwrap().is_none());
        let err = recognise("vehicle_speed_furlong", None, "x").unwrap_err();
        assert!(err.message.contains("_furlong"), "{}", err.message);
        let err = recognise("wheel_speed_fl_rpm", None, "x").unwrap_err();
        assert!(err.message.contains("dynamic tyre radius"), "{}", err.message);
        let (_, f) = recognise("wheel_speed_fl_rpm", Some(0.37), "x").unwrap().unwrap();
        assert!((f - 0.37 * std::f64::consts::PI / 30.0).abs() < 1e-15);
    }
}
