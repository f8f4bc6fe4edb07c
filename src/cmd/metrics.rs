//! brakeval metrics LOG... [--map FILE.toml] [--mu K] [--wheel fl|fr|rl|rr|mean]
//!                         [--stop-speed KMH] [--v-nom KMH] [--max-gap S] [--decel-source speed|accel]
//!                         [--format table|json|jsonl|csv|md] [-o FILE] [--events-csv FILE]
//!
//! Reads each log (CSV or MCAP, told apart by content), finds every stop in it and prints the
//! ECE braking figures of each: v0, braking time and distance, corrected distance, MFDD, mean and
//! peak deceleration, coordination time, z_AL, adhesion utilisation, and per-wheel slip RMS and
//! share of time at 10–20 % slip over 40→20 km/h. Applications released before standstill are
//! brake events, listed after the stops with their own figures. Figures that cannot be computed
//! (a gap in a channel they need, among others) are null with a note. A log that cannot be read,
//! or holds neither a stop nor a brake event, is reported on stderr and makes the exit status 2;
//! the other logs are still reported. Several logs are evaluated in parallel, with a progress bar
//! on a terminal; `--format jsonl` streams each log's stops and events as it is done.

use std::path::PathBuf;


use rayon::prelude::*;

use brakeval::output::stdout::print;
use brakeval::error::Result;
use brakeval::export::{exporter, Format};
use brakeval::export::csv::render_events;
use brakeval::metrics::Evaluation;
use brakeval::write::atomic_write_text;

use super::options::{EvalArgs, Settings};
use super::values::FormatArg;

const EXAMPLES: &str = "\
Examples:
  brakeval metrics run.mcap
  brakeval metrics bench_*.csv --format csv -o metrics.csv
  brakeval metrics daq.csv --map daq.toml --mu 0.78 --wheel rl --v-nom 50 --format json

Onset, best source first: trigger times (MCAP /brake message at the edge, brake_trigger_time_s
column), pedal force or brake pressure threshold (interpolated), sampled brake_trigger, and
--start-speed. A stop ends when the reference speed falls below --stop-speed; an application
released before that is a brake event (the CSV table holds stops; --events-csv writes the events).";

#[derive(Debug, clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// Logs to evaluate (CSV or MCAP)
    #[arg(required = true, value_name = "LOG")]
    pub logs: Vec<PathBuf>,
    #[command(flatten)]
    pub eval: EvalArgs,
    #[arg(long, value_enum, default_value = "table")]
    pub format: FormatArg,
    /// Write the output to this file (atomically) instead of stdout
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Also write the brake events (applications released before standstill) as a CSV table to this file (atomically)
    #[arg(long, value_name = "FILE")]
    pub events_csv: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<i32> {
    let settings: Settings = args.eval.settings()?;
    // Logs are read and evaluated in parallel; results keep the order of the command line,
    // except JSON lines, which stream each log's stops and events as soon as it is done.
    let format = Format::from(args.format);
    let streaming = format == Format::Jsonl && args.output.is_none();
    let bar = brakeval::output::progress::bar(args.logs.len(), "logs");
    let results: Vec<Result<Evaluation>> = args
        .logs
        .par_iter()
        .map(|path| {
            // Once the reader of streamed lines has gone, the logs left are not worth reading.
            if streaming && brakeval::output::stdout::is_closed() {
                return Ok(Evaluation::default());
            }
            let mut result = brakeval::evaluate::evaluate(path, &settings).map(|evaluated| evaluated.evaluation);
            if let (true, Ok(evaluation)) = (streaming, &result) {
                if let Err(e) = print(&exporter(Format::Jsonl).render_evaluation(evaluation)) {
                    result = Err(e);
                }
            }
            bar.inc(1);
            result
        })
        .collect();
    bar.finish_and_clear();
    let mut all = Evaluation::default();
    let mut failed = 0;
    for result in results {
        match result {
            Ok(evaluation) => all.extend(evaluation),
            Err(e) => {
                failed += 1;
                note!("brakeval: error: {e}");
            }
        }
    }
    // With nothing to report, an earlier output file is left as it was.
    if !all.is_empty() {
        if !streaming {
            let text = exporter(format).render_evaluation(&all);
            match &args.output {
                Some(path) => atomic_write_text(path, &text)?,
                None => print(&text)?,
            }
        }
        match &args.events_csv {
            Some(path) => atomic_write_text(path, &render_events(&all.events))?,
            None if format == Format::Csv && !all.events.is_empty() => note!(
                "brakeval: note: {} brake event(s) (applications released before standstill) are not rows of the CSV table of stops; write them with --events-csv FILE",
                all.events.len()
            ),
            None => {}
        }
    }
    Ok(if failed > 0 { 2 } else { 0 })
}
