//! The library's entry point for one log: read it, find its stops and brake events, compute their
//! figures. This is what `brakeval metrics` does for each file, and what `compare` and `check`
//! start from; a program that depends on brakeval calls the same functions.

use std::path::Path;

use crate::error::{Error, Result};
use crate::ingest::{read_run, IngestOptions};
use crate::metrics::Evaluation;
use crate::metrics_config::MetricsConfig;
use crate::run::Run;

/// How a log is read and measured: the same settings the command line's reading and measuring
/// options give.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// How the log is read (mapping file, time repair, the decoded-size limit).
    pub ingest: IngestOptions,
    /// How stops are found and measured (thresholds, windows, wheel choice, …).
    pub metrics: MetricsConfig,
}

/// One log, read and measured.
#[derive(Debug, Clone)]
pub struct Evaluated {
    /// The log as read: its signals, in SI units, and its metadata.
    pub run: Run,
    /// Its stops and brake events, each with its figures and the notes on them.
    pub evaluation: Evaluation,
}

/// Read the log at `path` (CSV, MCAP, VBOX or MDF4, told by its content) and measure it: its
/// stops held to standstill and its brake events released before it. A log with neither is a
/// result, not an error: its evaluation lists it under `without_braking`, saying which channel
/// never fired.
pub fn evaluate(path: &Path, options: &Options) -> Result<Evaluated> {
    let run = read_run(path, &options.ingest)?;
    let evaluation = crate::metrics::evaluate(&run, &options.metrics)?;
    Ok(Evaluated { run, evaluation })
}

/// [`evaluate`] for what needs stops held to standstill (a bench-road comparison, a golden
/// check): a log without braking, or with brake events only, is an error here.
pub fn evaluate_stops(path: &Path, options: &Options) -> Result<Evaluated> {
    let evaluated = evaluate(path, options)?;
    if let Some(quiet) = evaluated.evaluation.without_braking.first() {
        return Err(Error::input(
            &evaluated.run.label,
            format!("no stop found: {}; check the trigger, pedal or pressure channel (and --pedal-threshold / --pressure-threshold), or time stops by speed with --start-speed KMH", quiet.note),
        ));
    }
    if evaluated.evaluation.stops.is_empty() {
        return Err(Error::input(
            &evaluated.run.label,
            format!(
                "no stop found: {} brake application(s) released before standstill (brake events), but bench-road comparison and golden checks need stops held to standstill; `brakeval metrics` lists the events",
                evaluated.evaluation.events.len()
            ),
        ));
    }
    Ok(evaluated)
}
