//! brakeval metrics LOG|DIR... [--manifest FILE] [--map FILE.toml] [--mu K] [--wheel fl|fr|rl|rr|mean]
//!                         [--stop-speed KMH] [--v-nom KMH] [--max-gap S] [--decel-source speed|accel]
//!                         [--format table|json|jsonl|csv|md|parquet] [-o FILE]
//!                         [--events-csv FILE] [--events-parquet FILE]
//!
//! Reads each log (CSV or MCAP, told apart by content), finds every stop in it and prints the
//! ECE braking figures of each: v0, braking time and distance, corrected distance, MFDD, mean and
//! peak deceleration, coordination time, z_AL, adhesion utilisation, and per-wheel slip RMS and
//! share of time at 10–20 % slip over 40→20 km/h. Applications released before standstill are
//! brake events, listed after the stops with their own figures. Figures that cannot be computed
//! (a gap in a channel they need, among others) are null with a note. A log that cannot be read,
//! or holds neither a stop nor a brake event, is reported on stderr and makes the exit status 2;
//! the other logs are still reported. Several logs are evaluated in parallel, with a progress bar
//! on a terminal; `--format jsonl` streams each log's stops and events as it is done, and
//! `--format parquet` (to `-o FILE`) and `jsonl -o FILE` stream a chunk of logs at a time, so that
//! a campaign of any size runs in the memory of the logs in flight.

use std::collections::BTreeMap;
use std::path::PathBuf;

use brakeval::analysis::inputs::{resolve, Resolved};
use brakeval::batch;
use brakeval::error::{Error, Result};
use brakeval::export::csv::render_events;
use brakeval::export::{exporter, Format};
use brakeval::metrics::Evaluation;
use brakeval::output::stdout::print;
use brakeval::stop_tables::StopWriter;
use brakeval::write::{atomic_write, atomic_write_text};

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
    /// Logs to evaluate (CSV or MCAP), or directories of them
    #[arg(required_unless_present = "manifest", value_name = "LOG")]
    pub logs: Vec<PathBuf>,
    /// A file naming the logs: a path per line, or a CSV with a `file` column (relative to it)
    #[arg(long, value_name = "FILE")]
    pub manifest: Option<PathBuf>,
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
    /// Also write the brake events as a Parquet table to this file (atomically)
    #[arg(long, value_name = "FILE")]
    pub events_parquet: Option<PathBuf>,
}

/// What one log gave: its figures, and its run's metadata (for the Parquet table's `metadata`).
#[derive(Default)]
struct Measured {
    evaluation: Evaluation,
    label: String,
    tags: BTreeMap<String, String>,
}

/// Evaluate `files` a chunk at a time ([`batch::for_each_chunk`]: bounded memory), handing each
/// chunk's results to `each` in the command line's order; `done` is called as each log finishes
/// (for streaming).
fn evaluate_in_chunks(
    files: &[PathBuf],
    settings: &Settings,
    done: &(dyn Fn(&Measured) -> Result<()> + Sync),
    each: &mut dyn FnMut(Vec<Result<Measured>>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let bar = brakeval::output::progress::bar(files.len(), "logs");
    let measure = |path: &PathBuf| -> Result<Measured> {
        // Once the reader of streamed lines has gone, the logs left are not worth reading.
        if brakeval::output::stdout::is_closed() {
            return Ok(Measured::default());
        }
        let evaluated = brakeval::evaluate::evaluate(path, settings)?;
        let measured = Measured {
            label: evaluated.run.label,
            tags: evaluated.run.meta.tags,
            evaluation: evaluated.evaluation,
        };
        done(&measured)?;
        Ok(measured)
    };
    batch::for_each_chunk(files, batch::chunk_len(), &|| bar.inc(1), measure, each)?;
    bar.finish_and_clear();
    Ok(())
}

/// What the logs gave so far.
#[derive(Default)]
struct Tally {
    stops: usize,
    /// The brake events, when an events table is asked for.
    events: Vec<brakeval::metrics::EventMetrics>,
    keep_events: bool,
    /// Every log's figures, for the outputs that are one document.
    kept: Evaluation,
    /// The logs in which no brake application was found, with why.
    without_braking: Vec<brakeval::metrics::WithoutBraking>,
    errors: Vec<Error>,
}

impl Tally {
    /// Count one chunk's results, hand each log's to `out`, and keep what is asked for.
    fn add(
        &mut self,
        results: Vec<Result<Measured>>,
        keep_stops: bool,
        out: &mut dyn FnMut(&Measured) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        for result in results {
            match result {
                Ok(measured) => {
                    self.stops += measured.evaluation.stops.len();
                    self.without_braking
                        .extend(measured.evaluation.without_braking.iter().cloned());
                    out(&measured)?;
                    if self.keep_events {
                        self.events
                            .extend(measured.evaluation.events.iter().cloned());
                    }
                    if keep_stops {
                        self.kept.extend(measured.evaluation);
                    } else {
                        self.kept.events.extend(measured.evaluation.events);
                    }
                }
                Err(e) => self.errors.push(e),
            }
        }
        Ok(())
    }
}

pub fn run(args: Args) -> Result<i32> {
    let settings: Settings = args.eval.settings()?;
    let Resolved {
        files,
        errors: mut failed,
    } = resolve(&args.logs, args.manifest.as_deref())?;
    let mut tally = Tally {
        keep_events: args.events_csv.is_some() || args.events_parquet.is_some(),
        ..Tally::default()
    };
    let no_stream = |_: &Measured| Ok(());
    let written = match (args.format.text(), &args.output) {
        // Parquet: a row group per chunk of logs, written as it is made.
        (None, output) => {
            let path = FormatArg::parquet_file(output.as_deref())?;
            atomic_write(path, |w| {
                let mut writer = StopWriter::new(w)?;
                let (mut pending, mut tags) = (Vec::new(), BTreeMap::new());
                evaluate_in_chunks(&files, &settings, &no_stream, &mut |results| {
                    tally.add(results, false, &mut |m| {
                        pending.extend(m.evaluation.stops.iter().cloned());
                        tags.insert(m.label.clone(), m.tags.clone());
                        Ok(())
                    })?;
                    // A row group per ROW_GROUP_STOPS stops: large enough that a group's own
                    // cost (its metadata, kept to the footer) stays small beside its rows.
                    if pending.len() >= ROW_GROUP_STOPS {
                        writer.write(&pending, &tags)?;
                        pending.clear();
                        tags.clear();
                    }
                    Ok(())
                })?;
                writer.write(&pending, &tags)?;
                // A table of no stops is written when the logs had no braking: that is their result.
                let quiet = !tally.without_braking.is_empty();
                if writer.finish()? == 0 && !quiet {
                    Err(std::io::Error::other(NOTHING))
                } else {
                    Ok(())
                }
            })
        }
        // JSON lines to a file: each chunk's lines as they come.
        (Some(Format::Jsonl), Some(path)) => atomic_write(path, |w| {
            evaluate_in_chunks(&files, &settings, &no_stream, &mut |results| {
                tally.add(results, false, &mut |m| {
                    w.write_all(
                        exporter(Format::Jsonl)
                            .render_evaluation(&m.evaluation)
                            .as_bytes(),
                    )
                })
            })?;
            if tally.stops == 0 && tally.kept.events.is_empty() && tally.without_braking.is_empty()
            {
                Err(std::io::Error::other(NOTHING))
            } else {
                Ok(())
            }
        }),
        // JSON lines to stdout: each log's as soon as it is done.
        (Some(Format::Jsonl), None) => {
            let print_log =
                |m: &Measured| print(&exporter(Format::Jsonl).render_evaluation(&m.evaluation));
            evaluate_in_chunks(&files, &settings, &print_log, &mut |results| {
                tally.add(results, false, &mut |_| Ok(()))
            })
            .map_err(|e| Error::output("stdout", e.to_string()))
        }
        // One document: every log's figures, in the command line's order.
        (Some(format), output) => {
            evaluate_in_chunks(&files, &settings, &no_stream, &mut |results| {
                tally.add(results, true, &mut |_| Ok(()))
            })
            .map_err(|e| Error::output("stdout", e.to_string()))?;
            if tally.kept.is_empty() {
                Ok(()) // with nothing to report, an earlier output file is left as it was
            } else {
                let text = exporter(format).render_evaluation(&tally.kept);
                match output {
                    Some(path) => atomic_write_text(path, &text),
                    None => print(&text),
                }
            }
        }
    };
    match written {
        // Nothing to write: the output was not made, and an earlier file is left as it was.
        Err(e) if e.to_string().contains(NOTHING) => {}
        other => other?,
    }
    failed.extend(std::mem::take(&mut tally.errors));
    for e in &failed {
        note!("brakeval: error: {e}");
    }
    // Said per file on every format, so that a batch shows which logs had no braking.
    for quiet in &tally.without_braking {
        note!("brakeval: note: {}: {}", quiet.file, quiet.note);
    }
    if tally.stops > 0 || !tally.kept.events.is_empty() {
        if let Some(path) = &args.events_csv {
            atomic_write_text(path, &render_events(&tally.events))?;
        }
        if let Some(path) = &args.events_parquet {
            brakeval::stop_tables::write_file(
                brakeval::stop_tables::events_frame(&tally.events),
                path,
            )?;
        }
        let left_out = tally.kept.events.len();
        if args.format == FormatArg::Csv && !tally.keep_events && left_out > 0 {
            note!(
                "brakeval: note: {left_out} brake event(s) (applications released before standstill) are not rows of the CSV table of stops; write them with --events-csv FILE"
            );
        }
    }
    Ok(if failed.is_empty() { 0 } else { 2 })
}

/// Stops per row group of a Parquet table.
const ROW_GROUP_STOPS: usize = 4096;

/// The message of the error that aborts an output with nothing in it (the earlier file is kept).
const NOTHING: &str = "no stop or brake event to write";
