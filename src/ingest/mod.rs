//! Reading logs into a [`Run`]: CSV (with polars) and MCAP (JSON messages), sniffed by content.

pub mod csv;
pub mod decode;
pub mod json_msg;
pub mod mapping;
pub mod mcap;
pub mod schema;
pub mod timebase;

use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use crate::error::{Error, Result};
use crate::run::{Quantity, Run, Signal, Wheel};

pub use mapping::Mapping;

/// How to read a log.
#[derive(Debug, Clone, Default)]
pub struct IngestOptions {
    pub mapping: Option<Mapping>,
    /// Drop samples whose time does not increase, instead of failing.
    pub repair_time: bool,
}

/// The longest run of blank or NaN samples in a continuous signal that is bridged by linear
/// interpolation (with a note). Longer gaps are an error: a figure computed across them would be
/// made up.
pub const MAX_GAP_S: f64 = 0.2;

/// How much of a file is read to tell its format (and, for CSV, to find the header row).
const SNIFF_BYTES: usize = 64 * 1024;

/// Read one log. The format is told by its content (MCAP magic bytes), not its extension.
pub fn read_run(path: &Path, options: &IngestOptions) -> Result<Run> {
    let label = path.display().to_string();
    let mut file = std::fs::File::open(path).map_err(|e| Error::input(&label, format!("cannot open: {e}")))?;
    let len = file.metadata().map_err(|e| Error::input(&label, format!("cannot stat: {e}")))?.len();
    if len == 0 {
        return Err(Error::input(&label, "the file is empty (0 bytes); expected a CSV or MCAP log"));
    }
    // The first bytes tell the format.
    let mut head = Vec::with_capacity(SNIFF_BYTES);
    std::io::Read::by_ref(&mut file)
        .take(SNIFF_BYTES as u64)
        .read_to_end(&mut head)
        .map_err(|e| Error::input(&label, format!("cannot read: {e}")))?;
    if head.len() < mcap::MAGIC_PREFIX.len() && mcap::MAGIC_PREFIX.starts_with(&head) {
        return Err(Error::input(
            &label,
            format!("truncated at byte offset {}: the file ends inside the MCAP magic bytes", head.len()),
        ));
    }
    let mut run = if head.starts_with(mcap::MAGIC_PREFIX) {
        file.seek(SeekFrom::Start(0)).map_err(|e| Error::input(&label, format!("cannot read: {e}")))?;
        mcap::read(std::io::BufReader::with_capacity(1 << 16, file), len, &label, options)?
    } else {
        let is_mcap_name = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap"));
        if is_mcap_name {
            return Err(Error::input(
                &label,
                "not an MCAP file: it does not begin with the MCAP magic bytes (0x89 'MCAP0'); it may be damaged or another format",
            ));
        }
        if head.iter().take(4096).any(|&b| b == 0) {
            return Err(Error::input(
                &label,
                "not a CSV or MCAP file: binary content (NUL bytes) near the start; brakeval reads CSV text with a header row, or MCAP",
            ));
        }
        drop(file);
        csv::read(&head, path, &label, options)?
    };
    run.label = label;
    if let Some(m) = &options.mapping {
        apply_mapping_meta(&mut run, m);
    }
    finish(&mut run, options)?;
    Ok(run)
}

fn apply_mapping_meta(run: &mut Run, m: &Mapping) {
    if m.source.is_some() {
        run.meta.source = m.source;
    }
    if m.mu.is_some() {
        run.meta.mu = m.mu;
    }
    if m.condition.is_some() {
        run.meta.condition = m.condition.clone();
    }
    run.meta.tags.extend(m.tags.clone());
}

/// What every reader's output must satisfy: time strictly increasing and finite, continuous
/// signals finite (short gaps bridged, with a note), a speed to measure against.
pub fn finish(run: &mut Run, options: &IngestOptions) -> Result<()> {
    let label = run.label.clone();
    if run.time_s.len() < 2 {
        return Err(Error::input(&label, format!("only {} sample(s); a stop needs a log of at least two", run.time_s.len())));
    }
    if let Some(i) = run.time_s.iter().position(|t| !t.is_finite()) {
        return Err(Error::input(&label, format!("time is blank or not a number at sample {} (row {} of a CSV)", i, i + 2)));
    }
    check_time(run, options.repair_time)?;
    // Trigger events are exact times; keep them sorted and distinct.
    run.trigger_events_s.retain(|t| t.is_finite());
    run.trigger_events_s.sort_by(f64::total_cmp);
    run.trigger_events_s.dedup();

    let step = run.sample_period_s();
    let mut empty = Vec::new();
    for (signal, values) in run.signals.iter_mut() {
        let missing = values.iter().filter(|v| !v.is_finite()).count();
        if missing == 0 {
            continue;
        }
        if missing == values.len() {
            empty.push(*signal);
            continue;
        }
        if signal.quantity() == Quantity::Binary {
            hold_gaps(values);
            run.ingest_notes.push(format!("{signal}: {missing} blank or NaN sample(s) held at the previous value"));
            continue;
        }
        let longest = bridge_gaps(&run.time_s, values);
        if longest > MAX_GAP_S.max(1.5 * step) {
            return Err(Error::input(
                &label,
                format!(
                    "{signal}: a gap of {longest:.3} s of blank or NaN samples (longer than {MAX_GAP_S} s); fix the log, or drop the channel from it"
                ),
            ));
        }
        run.ingest_notes.push(format!(
            "{signal}: {missing} blank or NaN sample(s) bridged by linear interpolation (longest gap {longest:.3} s)"
        ));
    }
    for signal in empty {
        run.signals.remove(&signal);
        run.ingest_notes.push(format!("{signal}: every sample is blank or NaN; the channel is ignored"));
    }

    let has_speed = run.has(Signal::VehicleSpeed) || Wheel::ALL.iter().any(|&w| run.has(Signal::DrumSpeed(w)));
    if !has_speed {
        return Err(Error::input(
            &label,
            "no speed channel: a stop needs vehicle_speed_mps (or vehicle_speed_kmh, _mph), or drum_speed_{fl,fr,rl,rr}_mps on a bench; name it in the header, or map the log's own channel with --map FILE.toml",
        ));
    }
    Ok(())
}

fn check_time(run: &mut Run, repair: bool) -> Result<()> {
    let bad = run.time_s.windows(2).position(|w| w[1] <= w[0]);
    let Some(first_bad) = bad else { return Ok(()) };
    if !repair {
        let (a, b) = (run.time_s[first_bad], run.time_s[first_bad + 1]);
        let what = if a == b { "is repeated" } else { "goes backwards" };
        return Err(Error::input(
            &run.label,
            format!(
                "time {what} at sample {} (row {} of a CSV): {b} s after {a} s; time must increase strictly. Fix the log, or pass --repair-time to drop such samples",
                first_bad + 1,
                first_bad + 3
            ),
        ));
    }
    // Keep a sample only when it is later than every sample kept before it.
    let mut keep = Vec::with_capacity(run.time_s.len());
    let mut latest = f64::NEG_INFINITY;
    for &t in &run.time_s {
        keep.push(t > latest);
        latest = latest.max(t);
    }
    let dropped = keep.iter().filter(|k| !**k).count();
    let filter = |v: &Vec<f64>| v.iter().zip(&keep).filter(|(_, k)| **k).map(|(x, _)| *x).collect::<Vec<f64>>();
    run.time_s = filter(&run.time_s);
    for values in run.signals.values_mut() {
        *values = filter(values);
    }
    run.ingest_notes.push(format!("time: {dropped} sample(s) that did not advance in time were dropped (--repair-time)"));
    Ok(())
}

/// Fill non-finite runs by linear interpolation between their finite neighbours (held at the ends);
/// returns the longest gap, s.
fn bridge_gaps(time_s: &[f64], values: &mut [f64]) -> f64 {
    let n = values.len();
    let mut longest: f64 = 0.0;
    let mut i = 0;
    while i < n {
        if values[i].is_finite() {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && !values[i].is_finite() {
            i += 1;
        }
        let before = start.checked_sub(1);
        let after = (i < n).then_some(i);
        let t_lo = before.map_or(time_s[start], |b| time_s[b]);
        let t_hi = after.map_or(time_s[i - 1], |a| time_s[a]);
        longest = longest.max(t_hi - t_lo);
        for j in start..i {
            values[j] = match (before, after) {
                (Some(b), Some(a)) => {
                    let f = (time_s[j] - time_s[b]) / (time_s[a] - time_s[b]);
                    values[b] + f * (values[a] - values[b])
                }
                (Some(b), None) => values[b],
                (None, Some(a)) => values[a],
                (None, None) => unreachable!("an all-missing channel is removed before"),
            };
        }
    }
    longest
}

fn hold_gaps(values: &mut [f64]) {
    let first = values.iter().copied().find(|v| v.is_finite()).unwrap_or(0.0);
    let mut last = first;
    for v in values.iter_mut() {
        if v.is_finite() {
            last = *v;
        } else {
            *v = last;
        }
    }
}
