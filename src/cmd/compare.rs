//! brakeval compare BENCH ROAD [--printed TABLE.csv] [--format table|json|csv|md] [-o FILE]
//! brakeval compare --bench A B C --road X Y Z [--conditions high split low] [...]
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
use brakeval::ingest::IngestOptions;
use brakeval::run::Source;
use brakeval::write::atomic_write_text;

const EXAMPLES: &str = "\
Examples:
  brakeval compare bench.mcap road.mcap
  brakeval compare table2_bench.csv table3_road.csv --printed table4_difference_pct.csv
  brakeval compare bench_metrics.csv road_metrics.csv --format md -o differences.md
  brakeval compare --bench b_high.mcap b_split.mcap b_low.mcap --road r_high.mcap r_split.mcap r_low.mcap \
                   --conditions high split low

A side is a log (CSV or MCAP: its stops through `metrics`, filed under the log's condition) or a
metrics table (a CSV whose header starts with `condition`, such as `brakeval metrics --format csv`
writes). Conditions pair up by name.";

#[derive(Debug, clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// The bench side: a log or a metrics table
    #[arg(required_unless_present = "bench_logs", conflicts_with = "bench_logs")]
    pub bench: Option<PathBuf>,
    /// The road side (the reference): a log or a metrics table
    #[arg(required_unless_present = "road_logs", conflicts_with = "road_logs")]
    pub road: Option<PathBuf>,
    /// Several bench logs or tables, one per condition
    #[arg(long = "bench", value_name = "BENCH", num_args = 1.., requires = "road_logs")]
    pub bench_logs: Vec<PathBuf>,
    /// The road logs or tables, in the same order
    #[arg(long = "road", value_name = "ROAD", num_args = 1.., requires = "bench_logs")]
    pub road_logs: Vec<PathBuf>,
    /// Names of the conditions, in the order of --bench/--road (default: from the logs' metadata)
    #[arg(long, value_name = "NAME", num_args = 1..)]
    pub conditions: Vec<String>,
    /// A printed difference table (Table 4 layout) to audit against the computed one
    #[arg(long, value_name = "TABLE.csv")]
    pub printed: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
    /// Write the output to this file (atomically) instead of stdout
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// One side's figures: a table as it is, or every stop of a log. A log whose metadata says it
/// comes from the other rig is compared all the same, with a warning.
fn side(path: &std::path::Path, expected: Source) -> Result<Vec<ConditionFigures>> {
    if compare::is_table(path) {
        return compare::read_table(path);
    }
    let (run, stops) = super::metrics::evaluate_run(path, &IngestOptions::default(), &MetricsConfig::default())?;
    if run.meta.source.is_some_and(|s| s != expected) {
        eprintln!(
            "brakeval: warning: {}: given as the {} side, but its metadata says it is a {} run",
            path.display(),
            expected.name(),
            run.source().name()
        );
    }
    if stops.len() > 1 {
        return Err(Error::input(
            path.display().to_string(),
            format!("{} stops in one log: compare logs of one stop each, or metrics tables", stops.len()),
        ));
    }
    Ok(stops.iter().map(ConditionFigures::from_stop).collect())
}

/// Several files per side, paired by position; the conditions named by --conditions or by the
/// files themselves.
fn sides(args: &Args) -> Result<(Vec<ConditionFigures>, Vec<ConditionFigures>)> {
    if let (Some(b), Some(r)) = (&args.bench, &args.road) {
        return Ok((side(b, Source::Bench)?, side(r, Source::Road)?));
    }
    let (bench_files, road_files) = (&args.bench_logs, &args.road_logs);
    if bench_files.len() != road_files.len() {
        return Err(Error::usage(
            "--bench/--road",
            format!("{} bench and {} road files: they pair up one to one", bench_files.len(), road_files.len()),
        ));
    }
    if !args.conditions.is_empty() && args.conditions.len() != bench_files.len() {
        return Err(Error::usage("--conditions", format!("{} names for {} pairs", args.conditions.len(), bench_files.len())));
    }
    let mut bench = Vec::new();
    let mut road = Vec::new();
    for (i, (b, r)) in bench_files.iter().zip(road_files).enumerate() {
        let (mut bs, mut rs) = (side(b, Source::Bench)?, side(r, Source::Road)?);
        if let Some(name) = args.conditions.get(i) {
            if bs.len() != 1 || rs.len() != 1 {
                return Err(Error::usage("--conditions", "names conditions of logs (one stop each), not of tables"));
            }
            bs[0].condition = name.clone();
            rs[0].condition = name.clone();
        }
        bench.extend(bs);
        road.extend(rs);
    }
    Ok((bench, road))
}

pub fn run(args: Args) -> Result<i32> {
    let (bench, road) = sides(&args)?;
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
