//! brakeval summary INPUT... [--by condition[,LABEL...]] [--format table|json|jsonl|csv|md] [-o FILE]
//!                  [--map FILE.toml] [the other options of `metrics`]
//!
//! Summarises repeated stops: groups them by condition (or by any label, `--by`) and gives, for
//! each figure of each group, n, mean, standard deviation, min, max and the 95 % interval of the
//! mean (Student t). An input is a log (measured as `metrics` does, with its options), a metrics
//! table (`metrics --format csv`), a metrics JSON or JSON lines file, or a directory of them. An
//! input that cannot be read is reported on stderr and makes the exit status 2; the others are
//! still summarised.

use std::path::PathBuf;

use brakeval::analysis::inputs;
use brakeval::error::{Error, Result};
use brakeval::export::summary as render;
use brakeval::output::stdout::print;
use brakeval::write::atomic_write_text;

use super::options::{EvalArgs, Settings};
use super::values::FormatArg;

const EXAMPLES: &str = "\
Examples:
  brakeval summary high_1.mcap high_2.mcap high_3.mcap low_1.mcap low_2.mcap low_3.mcap
  brakeval summary campaign/ --by condition,source --format md
  brakeval metrics runs/*.mcap --format csv -o metrics.csv && brakeval summary metrics.csv

Labels to group by: condition, file, source, onset, slip_wheel, and any key of a log's metadata
(MCAP metadata records, CSV `# key: value` lines) or text column of a metrics table. A group of
one stop has no standard deviation and no interval (a note says so).";

#[derive(Debug, clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// Logs, metrics tables (CSV), metrics JSON or JSON lines, or directories of them
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// The labels to group the stops by, comma-separated, in order
    #[arg(
        long,
        value_name = "LABEL,...",
        value_delimiter = ',',
        default_value = "condition"
    )]
    pub by: Vec<String>,
    #[arg(long, value_enum, default_value = "table")]
    pub format: FormatArg,
    /// Write the output to this file (atomically) instead of stdout
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub eval: EvalArgs,
}

pub fn run(args: Args) -> Result<i32> {
    let settings: Settings = args.eval.settings()?;
    let format = args.format.text();
    let parquet = match format {
        None => Some(FormatArg::parquet_file(args.output.as_deref())?),
        Some(_) => None,
    };
    let inputs::Resolved {
        files,
        errors: mut failed,
    } = inputs::resolve(&args.inputs, None)?;
    let bar = brakeval::output::progress::bar(files.len(), "inputs");
    let inputs::Summarised { groups, errors } =
        inputs::summarise(&files, &args.by, &settings, &|| bar.inc(1));
    bar.finish_and_clear();
    failed.extend(errors);
    for e in &failed {
        note!("brakeval: error: {e}");
    }
    let groups = groups?;
    if groups.is_empty() {
        return Err(Error::usage("summary", inputs::NO_STOPS));
    }
    match (format, parquet) {
        (Some(format), _) => {
            let text = render::render(format, &groups);
            match &args.output {
                Some(path) => atomic_write_text(path, &text)?,
                None => print(&text)?,
            }
        }
        (None, Some(path)) => brakeval::export::parquet::write_file(
            brakeval::export::parquet::summary_frame(&groups),
            path,
        )?,
        (None, None) => unreachable!("Parquet has its file"),
    }
    Ok(if failed.is_empty() { 0 } else { 2 })
}
