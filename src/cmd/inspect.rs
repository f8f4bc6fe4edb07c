//! brakeval inspect LOG [--format table|json] [--emit-map FILE.toml]
//!
//! What a log holds, for a user starting on a new one: a CSV's columns (non-blank cells, each
//! column's own rate, range, unit when the name says it, the canonical signal it already is), or
//! an MCAP's profile, channels (encoding, schema, message count, rate, first and last log time),
//! every numeric field path of each topic with its kind, range and unit when known, and its
//! metadata records; then a mapping file to start from, with each guess explained. `--emit-map`
//! writes that mapping (atomically).

use std::path::PathBuf;

use clap::ValueEnum;

use brakeval::error::Result;
use brakeval::export::inspect as render;
use brakeval::output::stdout::print;
use brakeval::write::atomic_write_text;

const EXAMPLES: &str = "\
Examples:
  brakeval inspect daq.csv
  brakeval inspect bag.mcap --format json
  brakeval inspect daq.csv --emit-map daq.toml && brakeval metrics daq.csv --map daq.toml

Every row and message is counted; MCAP field ranges come from a sample of each topic's messages
(all of the first 1000, then every 2nd, 4th, ... message), so a long log is inspected quickly and
every stretch of it is seen.";

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InspectFormat {
    /// Aligned text, then the suggested mapping
    Table,
    /// One JSON document (stable keys, see docs/input.md)
    Json,
}

#[derive(Debug, clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// The log to inspect (CSV or MCAP)
    #[arg(value_name = "LOG")]
    pub log: PathBuf,
    #[arg(long, value_enum, default_value = "table")]
    pub format: InspectFormat,
    /// Write the suggested mapping file here (atomically)
    #[arg(long, value_name = "FILE.toml")]
    pub emit_map: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<i32> {
    let inspection = brakeval::inspect::inspect(&args.log)?;
    if let Some(path) = &args.emit_map {
        atomic_write_text(path, &inspection.suggestion.toml)?;
    }
    match args.format {
        InspectFormat::Table => print(&render::table(&inspection))?,
        InspectFormat::Json => print(&render::json(&inspection))?,
    }
    if let Some(path) = &args.emit_map {
        note!(
            "brakeval: wrote the suggested mapping to {}",
            path.display()
        );
    }
    Ok(0)
}
