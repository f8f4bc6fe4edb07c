//! brakeval compare BENCH ROAD [--printed TABLE.csv] [--format table|json|jsonl|csv|md|parquet] [-o DIR|FILE]
//! brakeval compare --bench A B C --road X Y Z [--conditions high split low] [...]
//! brakeval compare --manifest CAMPAIGN.csv [...]
//!                  [--map FILE.toml | --bench-map FILE.toml --road-map FILE.toml]
//!                  [--mu K | --bench-mu K --road-mu K] [the other options of `metrics`]
//!
//! Bench against road: both sides' figures (from logs, through `metrics`, or from metrics tables
//! in the layout of the paper's Tables 2 and 3) and their difference table,
//! |bench − road| / |road| · 100 with the road as the reference, per condition — the paper's
//! Table 4. With --printed, a printed difference table is audited against the computed one and
//! the cells that disagree are named, with both values. With -o DIR, a report directory:
//! report.md, a self-contained index.html, the plots and the difference table as CSV.
//! A condition measured more than once on a side is compared over its repeats: each side's mean,
//! and the 95 % interval of bench − road by Welch's t, with a strip plot of the spread.

use std::path::PathBuf;

use brakeval::analysis::compare::{self, LogInfo};
use brakeval::analysis::comparison::{self, Compared, Files, SideOptions};
use brakeval::error::{Error, Result};
use brakeval::export::differences::{render, repeats_csv, Comparison};
use brakeval::export::Format;
use brakeval::output::stdout::print;
use brakeval::report::compare::{self as compare_report, CompareReport};
use brakeval::report::files::write_report_dir;
use brakeval::write::atomic_write_text;

use super::options::{is_output_file, warn_unused, EvalArgs, HEADING};
use super::values::FormatArg;

const EXAMPLES: &str = "\
Examples:
  brakeval compare bench.mcap road.mcap
  brakeval compare bench.mcap road.mcap -o reports/run-42/
  brakeval compare table2_bench.csv table3_road.csv --printed table4_difference_pct.csv
  brakeval compare bench_metrics.csv road_metrics.csv --format md -o differences.md
  brakeval compare --bench b_high.mcap b_split.mcap b_low.mcap --road r_high.mcap r_split.mcap r_low.mcap \
                   --conditions high split low
  brakeval compare rig.csv track.mcap --bench-map rig.toml --road-map track.toml --stop-speed 1
  brakeval compare --bench b_high_1.mcap b_high_2.mcap b_high_3.mcap --road r_high_1.mcap r_high_2.mcap -o reports/high/
  brakeval compare --manifest campaign.csv      # CSV: side,condition,file (relative to it)

A side is a log (CSV or MCAP: its stops through `metrics`, filed under the log's condition) or a
metrics table (a CSV whose header starts with `condition`, such as `brakeval metrics --format csv`
writes). Conditions pair up by name. The files of several pairs are evaluated in parallel.

Logs are read and measured with the options of `metrics` (--map, --mu, --stop-speed, ...), the
same on both sides; --bench-map/--road-map and --bench-mu/--road-mu set one side's own instead of
--map and --mu. Metrics tables are taken as they are.

-o DIR writes a report directory: report.md, index.html (self-contained: inline SVG plots, no
network), plots/*.svg and plots/*.png, and differences.csv; the chosen --format still goes to
stdout. -o with a file name (one with an extension, such as differences.md, or an existing file)
writes that one output instead.";

#[derive(Debug, clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// The bench side: a log or a metrics table
    #[arg(required_unless_present_any = ["bench_logs", "manifest"], conflicts_with = "bench_logs")]
    pub bench: Option<PathBuf>,
    /// The road side (the reference): a log or a metrics table
    #[arg(required_unless_present_any = ["road_logs", "manifest"], conflicts_with = "road_logs")]
    pub road: Option<PathBuf>,
    /// Several bench logs or tables: one per condition, or repeats of conditions
    #[arg(long = "bench", value_name = "BENCH", num_args = 1.., requires = "road_logs")]
    pub bench_logs: Vec<PathBuf>,
    /// The road logs or tables (paired with --bench by position when --conditions names them)
    #[arg(long = "road", value_name = "ROAD", num_args = 1.., requires = "bench_logs")]
    pub road_logs: Vec<PathBuf>,
    /// Names of the conditions, in the order of --bench/--road (default: from the logs' metadata)
    #[arg(long, value_name = "NAME", num_args = 1..)]
    pub conditions: Vec<String>,
    /// A manifest (CSV: side,condition,file) naming the files of both sides, instead of --bench/--road
    #[arg(long, value_name = "FILE.csv", conflicts_with_all = ["bench", "road", "bench_logs", "road_logs"])]
    pub manifest: Option<PathBuf>,
    /// A printed difference table (Table 4 layout) to audit against the computed one
    #[arg(long, value_name = "TABLE.csv")]
    pub printed: Option<PathBuf>,
    #[command(flatten)]
    pub eval: EvalArgs,
    /// Mapping file for the bench logs, instead of --map
    #[arg(long, value_name = "FILE.toml", help_heading = HEADING)]
    pub bench_map: Option<PathBuf>,
    /// Mapping file for the road logs, instead of --map
    #[arg(long, value_name = "FILE.toml", help_heading = HEADING)]
    pub road_map: Option<PathBuf>,
    /// k of the bench runs' surface, instead of --mu
    #[arg(long, value_name = "K", allow_negative_numbers = true, help_heading = HEADING)]
    pub bench_mu: Option<f64>,
    /// k of the road runs' surface, instead of --mu
    #[arg(long, value_name = "K", allow_negative_numbers = true, help_heading = HEADING)]
    pub road_mu: Option<f64>,
    #[arg(long, value_enum, default_value = "table")]
    pub format: FormatArg,
    /// A report directory; or a file (a name with an extension) for the output, atomically
    #[arg(short, long, value_name = "DIR|FILE")]
    pub output: Option<PathBuf>,
}

/// The files of the command line: a pair, the lists of --bench and --road, or a manifest.
fn files(args: &Args) -> Result<Files> {
    match (&args.bench, &args.road, &args.manifest) {
        (Some(bench), Some(road), _) => Ok(Files::Pair {
            bench: bench.clone(),
            road: road.clone(),
        }),
        (_, _, Some(manifest)) => Files::manifest(manifest),
        _ => Files::lists(&args.bench_logs, &args.road_logs, &args.conditions),
    }
}

/// The flags given that no log takes, when a side (or both) is metrics tables only.
fn unused_flags(args: &Args, bench_has_logs: bool, road_has_logs: bool) -> Vec<&'static str> {
    let mut unused = Vec::new();
    if !bench_has_logs && !road_has_logs {
        unused = args.eval.changed_flags();
    }
    for (has_logs, flag, given) in [
        (bench_has_logs, "--bench-map", args.bench_map.is_some()),
        (bench_has_logs, "--bench-mu", args.bench_mu.is_some()),
        (road_has_logs, "--road-map", args.road_map.is_some()),
        (road_has_logs, "--road-mu", args.road_mu.is_some()),
    ] {
        if given && !has_logs {
            unused.push(flag);
        }
    }
    unused
}

pub fn run(args: Args) -> Result<i32> {
    let report_dir = args.output.as_deref().filter(|p| !is_output_file(p));
    if args.format == FormatArg::Parquet && (args.output.is_none() || report_dir.is_some()) {
        return Err(Error::usage(
            "--format parquet",
            "the difference table as Parquet is written to a file: give -o FILE.parquet",
        ));
    }
    let flags = args.eval.flags();
    let options = SideOptions {
        bench: flags.side(args.bench_map.as_deref(), args.bench_mu, "--bench-mu")?,
        road: flags.side(args.road_map.as_deref(), args.road_mu, "--road-mu")?,
        traces: report_dir.is_some(),
    };
    let files = files(&args)?;
    // A bar for a campaign; a pair is two files read side by side.
    let bar = brakeval::output::progress::bar(
        match &files {
            Files::Pair { .. } => 0,
            Files::Campaign(list) => list.len(),
        },
        "logs",
    );
    let sides = comparison::read_sides(&files, &options, &|| bar.inc(1));
    bar.finish_and_clear();
    for warning in &sides.warnings {
        note!("brakeval: warning: {warning}");
    }
    sides.ready()?;
    let failed = &sides.errors;
    for e in failed {
        note!("brakeval: error: {e}");
    }
    let (bench_side, road_side) = (&sides.bench, &sides.road);
    let (bench_logs, road_logs) = (!bench_side.logs.is_empty(), !road_side.logs.is_empty());
    let tables_only = match (bench_logs, road_logs) {
        (false, false) => "both sides are",
        (false, true) => "the bench side is",
        _ => "the road side is",
    };
    warn_unused(&unused_flags(&args, bench_logs, road_logs), tables_only);
    let Compared {
        bench,
        road,
        differences,
        repeats: over_repeats,
    } = sides.compare()?;
    let printed = args
        .printed
        .as_deref()
        .map(compare::read_table)
        .transpose()?;
    let audit = printed
        .as_ref()
        .map(|p| compare::audit(&differences, p, 0.01));
    let comparison = Comparison {
        differences: &differences,
        audit: audit.as_ref().map(|(n, cells)| (*n, cells.as_slice())),
        repeats: over_repeats.as_deref(),
    };
    let text = match args.format.text() {
        Some(format) => render(format, &comparison),
        None => String::new(),
    };
    match (report_dir, &args.output) {
        (Some(dir), _) => {
            let traces = sides.paired_traces();
            let logs: Vec<LogInfo> = bench_side
                .logs
                .iter()
                .chain(&road_side.logs)
                .cloned()
                .collect();
            let tables: Vec<String> = bench_side
                .tables
                .iter()
                .chain(&road_side.tables)
                .cloned()
                .collect();
            let warnings: Vec<String> = bench_side
                .warnings
                .iter()
                .chain(&road_side.warnings)
                .cloned()
                .collect();
            let content = CompareReport {
                bench: &bench,
                road: &road,
                differences: &differences,
                audit: comparison.audit,
                logs: &logs,
                tables: &tables,
                traces: &traces,
                warnings: &warnings,
                repeats: over_repeats.as_deref().map(|r| {
                    (
                        r,
                        bench_side.figures.as_slice(),
                        road_side.figures.as_slice(),
                    )
                }),
            };
            let mut csv = vec![(
                "differences.csv".to_string(),
                render(Format::Csv, &comparison),
            )];
            if let Some(r) = &over_repeats {
                csv.push(("repeats.csv".to_string(), repeats_csv(r)));
            }
            write_report_dir(dir, &compare_report::report(&content), &csv)?;
            print(&text)?;
            note!(
                "brakeval: wrote the report to {} (report.md, index.html, plots/)",
                dir.display()
            );
        }
        (None, Some(path)) if args.format == FormatArg::Parquet => {
            brakeval::export::parquet::write_file(
                brakeval::export::parquet::differences_frame(&differences),
                path,
            )?
        }
        (None, Some(path)) => atomic_write_text(path, &text)?,
        (None, None) => print(&text)?,
    }
    Ok(if failed.is_empty() { 0 } else { 2 })
}
