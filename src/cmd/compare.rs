//! brakeval compare BENCH ROAD [--printed TABLE.csv] [--format table|json|csv|md] [-o FILE]
//!
//! Bench against road: both sides' figures (from logs, through `metrics`, or from metrics tables
//! in the layout of the paper's Tables 2 and 3) and their difference table,
//! |bench − road| / |road| · 100 with the road as the reference, per condition — the paper's
//! Table 4. With --printed, a printed difference table is audited against the computed one and
//! the cells that disagree are named, with both values.

use std::path::PathBuf;

use brakeval::compare::{self, ConditionFigures};
use brakeval::config::MetricsConfig;
use brakeval::error::{Error, Result};
use brakeval::export::differences::{render, Comparison};
use brakeval::export::Format;
use brakeval::ingest::{read_run, IngestOptions};
use brakeval::write::atomic_write_text;

const EXAMPLES: &str = "\
Examples:
  brakeval compare bench.mcap road.mcap
  brakeval compare table2_bench.csv table3_road.csv --printed table4_difference_pct.csv
  brakeval compare bench_metrics.csv road_metrics.csv --format md -o differences.md

A side is a log (CSV or MCAP: its stops through `metrics`, filed under the log's condition) or a
metrics table (a CSV whose header starts with `condition`, such as `brakeval metrics --format csv`
writes). Conditions pair up by name.";

#[derive(Debug, clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// The bench side: a log or a metrics table
    pub bench: PathBuf,
    /// The road side (the reference): a log or a metrics table
    pub road: PathBuf,
    /// A printed difference table (Table 4 layout) to audit against the computed one
    #[arg(long, value_name = "TABLE.csv")]
    pub printed: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
    /// Write the output to this file (atomically) instead of stdout
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// One side's figures: a table as it is, or every stop of a log.
fn side(path: &std::path::Path) -> Result<Vec<ConditionFigures>> {
    if compare::is_table(path) {
        return compare::read_table(path);
    }
    let run = read_run(path, &IngestOptions::default())?;
    let stops = brakeval::metrics::compute(&run, &MetricsConfig::default())?;
    if stops.is_empty() {
        return Err(Error::input(path.display().to_string(), "no stop found in the log"));
    }
    if stops.len() > 1 {
        return Err(Error::input(
            path.display().to_string(),
            format!("{} stops in one log: compare logs of one stop each, or metrics tables", stops.len()),
        ));
    }
    Ok(stops.iter().map(ConditionFigures::from_stop).collect())
}

pub fn run(args: Args) -> Result<i32> {
    let (bench, road) = (side(&args.bench)?, side(&args.road)?);
    let differences = compare::differences(&bench, &road)?;
    let printed = args.printed.as_deref().map(compare::read_table).transpose()?;
    let audit = printed.as_ref().map(|p| compare::audit(&differences, p, 0.01));
    let comparison = Comparison { differences: &differences, audit: audit.as_ref().map(|(n, cells)| (*n, cells.as_slice())) };
    let text = render(args.format, &comparison);
    match &args.output {
        Some(path) => atomic_write_text(path, &text)?,
        None => print!("{text}"),
    }
    Ok(0)
}
