//! A run as CSV with canonical headers (what `metrics` reads without a mapping file).

use std::io::Write;
use std::path::Path;

use super::atomic_write;
use crate::error::Result;
use crate::run::Run;

/// Columns: `time_s`, every signal of the run under its canonical name, the run's extra channels,
/// and — when the run has
/// exact trigger times — `brake_trigger_time_s`, holding each trigger time on the first row at or
/// after it (blank elsewhere).
pub fn write(run: &Run, path: &Path) -> Result<()> {
    atomic_write(path, |w| write_to(run, w))
}

pub fn write_to(run: &Run, w: &mut dyn Write) -> std::io::Result<()> {
    let signals: Vec<(&crate::run::Signal, &Vec<f64>)> = run.signals.iter().collect();
    let mut header = String::from("time_s");
    for (s, _) in &signals {
        header.push(',');
        header.push_str(&s.canonical());
    }
    for name in run.extra.keys() {
        header.push(',');
        header.push_str(name);
    }
    let with_events = !run.trigger_events_s.is_empty();
    if with_events {
        header.push_str(",brake_trigger_time_s");
    }
    writeln!(w, "{header}")?;
    let mut events = run.trigger_events_s.iter().peekable();
    let mut line = String::with_capacity(256);
    for (i, t) in run.time_s.iter().enumerate() {
        line.clear();
        push_number(&mut line, *t);
        for values in signals.iter().map(|(_, v)| *v).chain(run.extra.values()) {
            line.push(',');
            push_number(&mut line, values[i]);
        }
        if with_events {
            line.push(',');
            if let Some(&&e) = events.peek() {
                if e <= *t {
                    push_number(&mut line, e);
                    events.next();
                }
            }
        }
        line.push('\n');
        w.write_all(line.as_bytes())?;
    }
    Ok(())
}

/// Shortest text that reads back to the same f64; NaN as a blank cell.
pub fn push_number(out: &mut String, v: f64) {
    use std::fmt::Write as _;
    if v.is_finite() {
        let _ = write!(out, "{v}");
    }
}
