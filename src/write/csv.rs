//! A run as CSV with canonical headers (what `metrics` reads without a mapping file).

use std::io::Write;
use std::path::Path;

use super::atomic_write;
use crate::error::Result;
use crate::run::Run;
use crate::write::sink::{RowSink, RunHeader};

/// Columns: `time_s`, every signal of the run under its canonical name, the run's extra channels,
/// and — when the run has
/// exact trigger times — `brake_trigger_time_s`, holding each trigger time on the first row at or
/// after it (blank elsewhere).
pub fn write(run: &Run, path: &Path) -> Result<()> {
    atomic_write(path, |w| write_to(run, w))
}

pub fn write_to(run: &Run, w: &mut dyn Write) -> std::io::Result<()> {
    super::sink::replay(run, &mut CsvSink::new(w))
}

/// CSV written row by row, each line as its row comes (one line's text kept, reused); the same
/// rows give the same bytes as a whole [`Run`] through [`write_to`].
pub struct CsvSink<W: Write> {
    w: W,
    line: String,
    events: Vec<f64>,
    next_event: usize,
}

impl<W: Write> CsvSink<W> {
    pub fn new(w: W) -> Self {
        CsvSink { w, line: String::with_capacity(256), events: Vec::new(), next_event: 0 }
    }
}

impl<W: Write> RowSink for CsvSink<W> {
    fn begin(&mut self, header: &RunHeader) -> std::io::Result<()> {
        let mut text = String::from("time_s");
        for s in &header.columns.signals {
            text.push(',');
            text.push_str(&s.canonical());
        }
        for name in &header.columns.extra {
            text.push(',');
            text.push_str(name);
        }
        if !header.trigger_events_s.is_empty() {
            text.push_str(",brake_trigger_time_s");
        }
        writeln!(self.w, "{text}")?;
        self.events = header.trigger_events_s.clone();
        self.next_event = 0;
        Ok(())
    }

    fn row(&mut self, t: f64, values: &[f64]) -> std::io::Result<()> {
        let line = &mut self.line;
        line.clear();
        push_number(line, t);
        for &v in values {
            line.push(',');
            push_number(line, v);
        }
        if !self.events.is_empty() {
            line.push(',');
            if let Some(&e) = self.events.get(self.next_event) {
                if e <= t {
                    push_number(line, e);
                    self.next_event += 1;
                }
            }
        }
        line.push('\n');
        self.w.write_all(line.as_bytes())
    }

    fn finish(&mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

/// Shortest text that reads back to the same f64; NaN as a blank cell.
pub fn push_number(out: &mut String, v: f64) {
    use std::fmt::Write as _;
    if v.is_finite() {
        let _ = write!(out, "{v}");
    }
}
