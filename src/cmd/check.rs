//! brakeval check GOLDEN ACTUAL... [--tol FILE.toml] [--abs X] [--rel Y] [--junit FILE.xml]
//!                [--format table|json] [--map FILE.toml] [the other options of `metrics`]
//!
//! Checks a golden metrics table against figures computed now — from logs (through `metrics`,
//! with its options) or from metrics tables — condition by condition and figure by figure, within
//! a tolerance per figure. Prints what moved. Exit status 0 when every figure is inside its tolerance, 1 when one
//! is not, 2 on bad input.

use std::path::PathBuf;

use brakeval::analysis::check::{self, Tolerance, Tolerances};
use brakeval::error::{Error, Result};
use brakeval::export::{verdicts, Format};
use brakeval::output::stdout::print;
use brakeval::write::atomic_write_text;

use super::options::{warn_unused, EvalArgs};
use super::values::FormatArg;

const EXAMPLES: &str = "\
Examples:
  brakeval check golden.csv bench_high.mcap bench_low.mcap
  brakeval check golden.csv actual.csv --rel 0.005 --junit results.xml
  brakeval check golden.csv run.mcap --tol tolerances.toml
  brakeval check golden.csv daq.csv --map daq.toml --stop-speed 1

GOLDEN is a metrics table (a CSV with a condition column, as `brakeval metrics --format csv`
writes). A tolerance file sets a default and per-figure tolerances:
  default = { rel = 0.01 }
  [figures]
  braking_distance_m = { abs = 0.05 }
A figure passes when |actual − golden| <= max(abs, rel·|golden|). Logs are read and measured with
the options of `metrics` (--map, --mu, --stop-speed, ...); metrics tables are taken as they are.";

#[derive(Debug, clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// The golden metrics table
    pub golden: PathBuf,
    /// Logs or metrics tables giving the actual figures
    #[arg(required = true)]
    pub actual: Vec<PathBuf>,
    /// Tolerance file (TOML): a default and per-figure tolerances
    #[arg(long, value_name = "FILE.toml")]
    pub tol: Option<PathBuf>,
    /// Default absolute tolerance (when no --tol file)
    #[arg(
        long,
        value_name = "X",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub abs: f64,
    /// Default relative tolerance (when no --tol file)
    #[arg(
        long,
        value_name = "Y",
        default_value_t = 1e-9,
        allow_negative_numbers = true
    )]
    pub rel: f64,
    /// Also write the verdicts as JUnit XML
    #[arg(long, value_name = "FILE.xml")]
    pub junit: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "table")]
    pub format: FormatArg,
    #[command(flatten)]
    pub eval: EvalArgs,
}

pub fn run(args: Args) -> Result<i32> {
    let format = args.format.text_for("check")?;
    let tolerances = match &args.tol {
        Some(path) => Tolerances::load(path)?,
        None => {
            if !(args.abs >= 0.0 && args.rel >= 0.0) {
                return Err(Error::usage(
                    "--abs/--rel",
                    "tolerances must not be negative",
                ));
            }
            Tolerances {
                default: Tolerance {
                    abs: args.abs,
                    rel: args.rel,
                },
                ..Default::default()
            }
        }
    };
    let eval = args.eval.settings()?;
    let golden = check::read_table(&args.golden)?;
    let actual = check::read_actual(&args.actual, &eval)?;
    if !actual.from_logs {
        warn_unused(&args.eval.changed_flags(), "the actual results are all");
    }
    let verdicts = check::check(&golden, &actual.rows, &tolerances);
    if let Some(path) = &args.junit {
        atomic_write_text(path, &verdicts::junit(&verdicts, "brakeval check"))?;
    }
    match format {
        Format::Json | Format::Jsonl => print(&verdicts::json(&verdicts))?,
        _ => print(&verdicts::text(&verdicts))?,
    }
    Ok(if verdicts.iter().all(|v| v.pass) {
        0
    } else {
        1
    })
}
