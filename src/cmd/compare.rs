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

use rayon::prelude::*;

use brakeval::analysis::compare::{self, LogInfo, Side};
use brakeval::analysis::inputs::{read_side_manifest, SideFile};
use brakeval::analysis::repeats;
use brakeval::analysis::traces::StopTrace;
use brakeval::error::{Error, Result};
use brakeval::export::differences::{render, repeats_csv, Comparison};
use brakeval::export::Format;
use brakeval::output::stdout::print;
use brakeval::report::compare::{self as compare_report, CompareReport};
use brakeval::report::files::write_report_dir;
use brakeval::run::Source;
use brakeval::write::atomic_write_text;

use super::options::{check_mu, warn_unused, EvalArgs, Settings, HEADING};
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

/// Is `-o` a file for the chosen format rather than a report directory? An existing file (such
/// as /dev/stdout) is; an existing directory is not; otherwise a name with an extension is.
fn is_output_file(path: &std::path::Path) -> bool {
    match std::fs::metadata(path) {
        Ok(m) => !m.is_dir(),
        Err(_) => path.extension().is_some() && !path.as_os_str().to_string_lossy().ends_with('/'),
    }
}

/// One side's figures from one file ([`compare::read_side`]), its warning said on stderr.
fn side(path: &std::path::Path, expected: Source, eval: &Settings, traced: bool) -> Result<Side> {
    let side = compare::read_side(path, expected, eval, traced)?;
    for warning in &side.warnings {
        note!("brakeval: warning: {warning}");
    }
    Ok(side)
}

/// How one side's logs are read and measured: the shared options, with the side's own mapping
/// file and k where given.
fn side_settings(
    eval: &EvalArgs,
    map: Option<&std::path::Path>,
    mu: Option<f64>,
    mu_flag: &str,
) -> Result<Settings> {
    let mut metrics = eval.metrics_config()?;
    if let Some(k) = mu {
        metrics.mu = Some(check_mu(mu_flag, k)?);
    }
    Ok(Settings {
        ingest: eval.ingest(map)?,
        metrics,
    })
}

/// The jobs of `--bench`/`--road` (paired by position when `--conditions` names them) or of a
/// manifest.
fn jobs(args: &Args) -> Result<Vec<SideFile>> {
    if let Some(manifest) = &args.manifest {
        return read_side_manifest(manifest);
    }
    let (bench_files, road_files) = (&args.bench_logs, &args.road_logs);
    if !args.conditions.is_empty() {
        if bench_files.len() != road_files.len() {
            return Err(Error::usage(
                "--bench/--road",
                format!(
                    "{} bench and {} road files: with --conditions they pair up one to one",
                    bench_files.len(),
                    road_files.len()
                ),
            ));
        }
        if args.conditions.len() != bench_files.len() {
            return Err(Error::usage(
                "--conditions",
                format!(
                    "{} names for {} pairs",
                    args.conditions.len(),
                    bench_files.len()
                ),
            ));
        }
    }
    let side = |source: Source, files: &[PathBuf]| -> Vec<SideFile> {
        files
            .iter()
            .enumerate()
            .map(|(i, p)| SideFile {
                side: source,
                path: p.clone(),
                condition: args.conditions.get(i).cloned(),
            })
            .collect()
    };
    Ok(side(Source::Bench, bench_files)
        .into_iter()
        .chain(side(Source::Road, road_files))
        .collect())
}

/// Both sides' figures: one file each, or a campaign of files (several per side, repeats of a
/// condition included), read in parallel. A campaign file that cannot be read is returned as an
/// error beside the others' figures, which are still compared.
fn sides(args: &Args, traced: bool) -> Result<(Side, Side, Vec<Error>)> {
    let bench_settings = side_settings(
        &args.eval,
        args.bench_map.as_deref(),
        args.bench_mu,
        "--bench-mu",
    )?;
    let road_settings = side_settings(
        &args.eval,
        args.road_map.as_deref(),
        args.road_mu,
        "--road-mu",
    )?;
    let settings = |source: Source| {
        if source == Source::Bench {
            &bench_settings
        } else {
            &road_settings
        }
    };
    if let (Some(b), Some(r)) = (&args.bench, &args.road) {
        let (bs, rs) = rayon::join(
            || side(b, Source::Bench, &bench_settings, traced),
            || side(r, Source::Road, &road_settings, traced),
        );
        return Ok((bs?, rs?, Vec::new()));
    }
    let jobs = jobs(args)?;
    // Every file is read and evaluated in parallel; each side keeps the order given.
    let bar = brakeval::output::progress::bar(jobs.len(), "logs");
    let evaluated: Vec<Result<Side>> = jobs
        .par_iter()
        .map(|job| {
            let result = side(&job.path, job.side, settings(job.side), traced);
            bar.inc(1);
            result
        })
        .collect();
    bar.finish_and_clear();
    let (mut bench, mut road, mut errors) = (Side::default(), Side::default(), Vec::new());
    for (job, result) in jobs.iter().zip(evaluated) {
        let mut s = match result {
            Ok(s) => s,
            Err(e) => {
                errors.push(e);
                continue;
            }
        };
        if let Some(name) = &job.condition {
            if s.figures.len() != 1 {
                return Err(Error::usage(
                    "--conditions",
                    "names conditions of logs (one stop each), not of tables",
                ));
            }
            s.figures[0].condition = name.clone();
            s.traces.iter_mut().for_each(|t| t.condition = name.clone());
            s.logs
                .iter_mut()
                .for_each(|l| l.conditions = vec![name.clone()]);
        }
        if job.side == Source::Bench {
            bench.extend(s)
        } else {
            road.extend(s)
        }
    }
    Ok((bench, road, errors))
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
    let (bench_side, road_side, failed) = sides(&args, report_dir.is_some())?;
    for e in &failed {
        note!("brakeval: error: {e}");
    }
    let (bench_logs, road_logs) = (!bench_side.logs.is_empty(), !road_side.logs.is_empty());
    let tables_only = match (bench_logs, road_logs) {
        (false, false) => "both sides are",
        (false, true) => "the bench side is",
        _ => "the road side is",
    };
    warn_unused(&unused_flags(&args, bench_logs, road_logs), tables_only);
    // Repeats of a condition: each side's mean per condition, and Welch's interval of each
    // difference over them.
    let over_repeats = repeats::has_repeats(&bench_side.figures, &road_side.figures)
        .then(|| repeats::differences(&bench_side.figures, &road_side.figures));
    let (bench_means, road_means);
    let (bench, road) = if over_repeats.is_some() {
        (bench_means, road_means) = (
            repeats::means(&bench_side.figures),
            repeats::means(&road_side.figures),
        );
        (&bench_means, &road_means)
    } else {
        (&bench_side.figures, &road_side.figures)
    };
    let differences = compare::differences(bench, road)?;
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
            // Each condition's bench trace beside its road trace.
            let traces: Vec<(StopTrace, StopTrace)> = bench_side
                .traces
                .iter()
                .filter_map(|b| {
                    road_side
                        .traces
                        .iter()
                        .find(|r| r.condition == b.condition)
                        .map(|r| (b.clone(), r.clone()))
                })
                .collect();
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
                bench,
                road,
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
