//! brakeval judge PROCEDURE LOG... [--test NAME] [--manifest FILE.csv] [--vmax KMH]
//!                [--vehicle-width M --vehicle-length M]
//!                [--format table|json|csv|md|parquet] [-o FILE|DIR] [--junit FILE.xml] [the options of `metrics`]
//! brakeval judge --list
//!
//! Holds a series of runs to a test procedure: a shipped one (fmvss135, r13h, r13) or a TOML
//! file (docs/judge.md). Each stop is assigned to a test (by --test, a manifest, or the log's
//! `test` tag), checked for validity, and each requirement judged on the stops that count.
//! Exit status 0 when every requirement judged passes, 1 when one fails or a test has too few
//! valid stops to decide (`incomplete`), 2 on bad input.

use std::path::PathBuf;

use brakeval::analysis::judge::procedure::Procedure;
use brakeval::analysis::judge::{self, JudgeOptions};
use brakeval::error::Result;
use brakeval::export::{judgement, Format};
use brakeval::output::stdout::print;
use brakeval::report::files::write_report_dir;
use brakeval::write::atomic_write_text;

use super::options::{is_output_file, EvalArgs};
use super::values::FormatArg;

const EXAMPLES: &str = "\
Examples:
  brakeval judge --list
  brakeval judge fmvss135 cold_*.mcap --test cold-effectiveness
  brakeval judge fmvss135 --manifest series.csv --junit verdicts.xml
  brakeval judge r13h type0.mf4 --test type0-engine-disconnected --format md -o verdict.md
  brakeval judge fmvss135 --manifest series.csv -o reports/fmvss135/   # a report directory
  brakeval judge inhouse.toml run.vbo --test panic-stop --map vbox.toml

A manifest assigns the runs of a whole sequence, one log per line, paths relative to it:
  file,test,load,order
  cold_1.mcap,cold-effectiveness,GVWR,1
  hot_1.mcap,hot-performance,GVWR,20
Without --test or a manifest, each log's own `test` (and `load`) metadata tag assigns it.";

#[derive(Debug, clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// A shipped procedure (fmvss135, r13h, r13) or a procedure file (TOML)
    #[arg(required_unless_present = "list")]
    pub procedure: Option<String>,
    /// The logs of the series
    pub logs: Vec<PathBuf>,
    /// Put every log given into this test
    #[arg(long, value_name = "NAME", conflicts_with = "manifest")]
    pub test: Option<String>,
    /// The load of every log given (with --test)
    #[arg(long, value_name = "LOAD", requires = "test")]
    pub load: Option<String>,
    /// A CSV manifest file,test[,load][,order] assigning the logs of a sequence
    #[arg(long, value_name = "FILE.csv")]
    pub manifest: Option<PathBuf>,
    /// The vehicle's maximum speed, km/h (for tests whose speed follows from it)
    #[arg(long, value_name = "KMH")]
    pub vmax: Option<f64>,
    /// The vehicle's width, m, for a lane rule (FMVSS 135's 3.5 m lane)
    #[arg(long, value_name = "M", requires = "vehicle_length")]
    pub vehicle_width: Option<f64>,
    /// The vehicle's length, m, for a lane rule
    #[arg(long, value_name = "M", requires = "vehicle_width")]
    pub vehicle_length: Option<f64>,
    /// The shipped procedures and their tests
    #[arg(long)]
    pub list: bool,
    #[arg(long, value_enum, default_value = "table")]
    pub format: FormatArg,
    /// A report directory (report.md, index.html, plots/, verdict.json, verdict.csv); or a file
    /// (a name with an extension) for the output, atomically
    #[arg(short = 'o', long = "output", value_name = "FILE|DIR")]
    pub output: Option<PathBuf>,
    /// Also write the verdicts as JUnit XML: one test case per requirement
    #[arg(long, value_name = "FILE.xml")]
    pub junit: Option<PathBuf>,
    #[command(flatten)]
    pub eval: EvalArgs,
}

pub fn run(args: Args) -> Result<i32> {
    if args.list {
        return list();
    }
    let parquet = args.format.text().is_none();
    if parquet {
        FormatArg::parquet_file(args.output.as_deref())?;
    }
    let format = args.format.text().unwrap_or(Format::Table);
    let procedure = Procedure::load(args.procedure.as_deref().expect("clap requires it"))?;
    let judge_options = JudgeOptions::checked(args.vmax, args.vehicle_width, args.vehicle_length)?;
    let assignments = judge::series(
        &procedure,
        &args.logs,
        args.test.as_deref(),
        args.load.as_deref(),
        args.manifest.as_deref(),
    )?;
    let settings = args.eval.settings()?;
    let bar = brakeval::output::progress::bar(assignments.len(), "logs");
    let judged = judge::judge_files(&procedure, &assignments, &settings, &judge_options, &|| {
        bar.inc(1)
    });
    bar.finish_and_clear();
    let judgement = match judged {
        Ok(j) => j,
        Err(errors) => {
            if errors.len() > 1 {
                for e in &errors {
                    note!("brakeval: error: {e}");
                }
            }
            return Err(judge::one_error(&errors));
        }
    };
    if let Some(path) = &args.junit {
        atomic_write_text(path, &judgement::junit(&judgement))?;
    }
    let text = match format {
        Format::Json | Format::Jsonl => judgement::json(&judgement),
        Format::Csv => judgement::csv(&judgement),
        Format::Md => judgement::markdown(&judgement),
        _ => judgement::text(&judgement),
    };
    match &args.output {
        Some(path) if parquet => brakeval::export::parquet::write_file(
            brakeval::export::parquet::requirements_frame(&judgement),
            path,
        )?,
        Some(dir) if !is_output_file(dir) => {
            let logs: Vec<String> = assignments
                .iter()
                .map(|a| a.path.display().to_string())
                .collect();
            write_report_dir(
                dir,
                &brakeval::report::judge::report(&judgement, &logs),
                &[
                    ("verdict.json".into(), judgement::json(&judgement)),
                    ("verdict.csv".into(), judgement::csv(&judgement)),
                ],
            )?;
            print(&text)?;
            note!(
                "brakeval: wrote the report to {} (report.md, index.html, plots/)",
                dir.display()
            );
        }
        Some(path) => atomic_write_text(path, &text)?,
        None => print(&text)?,
    }
    Ok(judgement.exit_code())
}

fn list() -> Result<i32> {
    let mut out = String::new();
    for p in Procedure::shipped() {
        out.push_str(&format!("{} — {} ({})\n", p.id, p.title, p.source));
        for t in &p.tests {
            let speed = match (t.speed_kmh, &t.speed_from_vmax) {
                (Some(v), _) => format!("{v} km/h"),
                (None, Some(f)) => format!("{:.0} % of vmax", f.fraction * 100.0),
                (None, None) => String::new(),
            };
            out.push_str(&format!(
                "  {:<28} {:<16} {}, {} stop(s), {}\n",
                t.id,
                t.clause,
                speed,
                t.stops,
                t.counts.name()
            ));
        }
    }
    print(&out)?;
    Ok(0)
}
