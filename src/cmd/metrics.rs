//! brakeval metrics LOG... [--map FILE.toml] [--mu K] [--wheel fl|fr|rl|rr|mean]
//!                         [--stop-speed KMH] [--v-nom KMH] [--format table|json|jsonl|csv|md] [-o FILE]
//!
//! Reads each log (CSV or MCAP, told apart by content), finds every stop in it and prints the
//! ECE braking figures of each: v0, braking time and distance, corrected distance, MFDD, mean and
//! peak deceleration, coordination time, z_AL, adhesion utilisation, and per-wheel slip RMS and
//! share of time at 10–20 % slip over 40→20 km/h. Figures that cannot be computed are null with
//! a note. A log that cannot be read, or holds no stop, is reported on stderr and makes the exit
//! status 2; the other logs are still reported. Several logs are evaluated in parallel, with a
//! progress bar on a terminal; `--format jsonl` streams each log's stops as it is done.

use std::path::PathBuf;

use std::io::Write;

use rayon::prelude::*;

use brakeval::config::MetricsConfig;
use brakeval::error::{Error, Result};
use brakeval::export::{exporter, Format};
use brakeval::ingest::{read_run, IngestOptions};
use brakeval::metrics::{compute, StopMetrics};
use brakeval::write::atomic_write_text;

use super::options::{EvalArgs, Evaluation};

const EXAMPLES: &str = "\
Examples:
  brakeval metrics run.mcap
  brakeval metrics bench_*.csv --format csv -o metrics.csv
  brakeval metrics daq.csv --map daq.toml --mu 0.78 --wheel rl --v-nom 50 --format json

Onset, best source first: trigger times (MCAP /brake message at the edge, brake_trigger_time_s
column), pedal force or brake pressure threshold (interpolated), sampled brake_trigger, and
--start-speed. A stop ends when the reference speed falls below --stop-speed.";

#[derive(Debug, clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// Logs to evaluate (CSV or MCAP)
    #[arg(required = true, value_name = "LOG")]
    pub logs: Vec<PathBuf>,
    #[command(flatten)]
    pub eval: EvalArgs,
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
    /// Write the output to this file (atomically) instead of stdout
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// Figures of one log, or why there are none.
pub fn evaluate(path: &std::path::Path, ingest: &IngestOptions, cfg: &MetricsConfig) -> Result<Vec<StopMetrics>> {
    evaluate_run(path, ingest, cfg).map(|(_, stops)| stops)
}

/// The same, with the run itself (its metadata), for the commands that look at it too.
pub fn evaluate_run(path: &std::path::Path, ingest: &IngestOptions, cfg: &MetricsConfig) -> Result<(brakeval::run::Run, Vec<StopMetrics>)> {
    let run = read_run(path, ingest)?;
    let stops = compute(&run, cfg)?;
    if stops.is_empty() {
        return Err(Error::input(
            &run.label,
            "no stop found: no brake onset while the vehicle was moving; check the trigger, pedal or pressure channel (and --pedal-threshold / --pressure-threshold), or time stops by speed with --start-speed KMH",
        ));
    }
    Ok((run, stops))
}

pub fn run(args: Args) -> Result<i32> {
    let Evaluation { ingest, metrics: cfg } = args.eval.evaluation()?;
    // Logs are read and evaluated in parallel; results keep the order of the command line,
    // except JSON lines, which stream each log's stops as soon as it is done.
    let streaming = args.format == Format::Jsonl && args.output.is_none();
    let bar = brakeval::output::progress::bar(args.logs.len(), "logs");
    let results: Vec<Result<Vec<StopMetrics>>> = args
        .logs
        .par_iter()
        .map(|path| {
            let result = evaluate(path, &ingest, &cfg);
            if let (true, Ok(stops)) = (streaming, &result) {
                let text = exporter(Format::Jsonl).render(stops);
                let mut out = std::io::stdout().lock();
                let _ = out.write_all(text.as_bytes()).and_then(|_| out.flush());
            }
            bar.inc(1);
            result
        })
        .collect();
    bar.finish_and_clear();
    let mut all = Vec::new();
    let mut failed = 0;
    for result in results {
        match result {
            Ok(stops) => all.extend(stops),
            Err(e) => {
                failed += 1;
                eprintln!("brakeval: error: {e}");
            }
        }
    }
    // With nothing to report, an earlier output file is left as it was.
    if !all.is_empty() && !streaming {
        let text = exporter(args.format).render(&all);
        match &args.output {
            Some(path) => atomic_write_text(path, &text)?,
            None => print!("{text}"),
        }
    }
    Ok(if failed > 0 { 2 } else { 0 })
}
