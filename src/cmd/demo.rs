//! brakeval demo [-o DIR] [--udds FILE]
//!
//! The paper's conditions, simulated, measured and compared, with no input files: the three
//! surfaces on the road and on the bench (em), their figures (the analogues of Tables 3 and 2),
//! the difference table (Table 4), the bench's inertia modes against the road, and — given the
//! UDDS schedule — the FTP-75 wheel-torque comparison. Writes CSV tables and report.md into DIR.

use std::path::PathBuf;

use brakeval::error::{Error, Result};
use brakeval::export::differences::{render, Comparison};
use brakeval::export::{demo as out, Format};
use brakeval::sim::{cycle, SimParams};
use brakeval::write::atomic_write_text;

const EXAMPLES: &str = "\
Examples:
  brakeval demo
  brakeval demo -o /tmp/demo --udds uddscol.txt

The UDDS schedule (the US EPA's uddscol.txt) is taken from --udds, else from the BRAKEVAL_UDDS
environment variable; without it the FTP-75 comparison is left out and the report says how to
add it.";

const UDDS_HINT: &str = "Not run: give the UDDS schedule, which the US EPA publishes as a Dynamometer Drive Schedule (uddscol.txt), with `brakeval demo --udds uddscol.txt` or the BRAKEVAL_UDDS environment variable.\n";

#[derive(Debug, clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// Directory for the tables and the report
    #[arg(short, long, value_name = "DIR", default_value = "reports/paper-demo")]
    pub output: PathBuf,
    /// The UDDS schedule, for the FTP-75 comparison
    #[arg(long, value_name = "FILE")]
    pub udds: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<i32> {
    let udds_path = args.udds.clone().or_else(|| std::env::var_os("BRAKEVAL_UDDS").map(PathBuf::from));
    let udds = match &udds_path {
        Some(path) => {
            let label = path.display().to_string();
            let text = std::fs::read_to_string(path).map_err(|e| Error::input(&label, format!("cannot read the UDDS schedule: {e}")))?;
            Some(cycle::parse(&text, &label).map_err(|m| Error::input(&label, m))?)
        }
        None => None,
    };
    let dir = &args.output;
    std::fs::create_dir_all(dir).map_err(|e| Error::output(dir.display().to_string(), format!("cannot create the directory: {e}")))?;
    let demo = brakeval::demo::run(&SimParams::default(), udds.as_ref())?;
    let write = |name: &str, text: &str| atomic_write_text(&dir.join(name), text);
    write("table3_road.csv", &out::figures_csv(&demo.road))?;
    write("table2_bench.csv", &out::figures_csv(&demo.bench))?;
    write("table4_difference_pct.csv", &render(Format::Csv, &Comparison { differences: &demo.differences, audit: None }))?;
    write("inertia_modes.csv", &out::modes_csv(&demo))?;
    if let Some(text) = out::cycle_csv(&demo) {
        write("ftp75_torque.csv", &text)?;
    } else {
        eprintln!("brakeval: note: no UDDS schedule: the FTP-75 comparison is left out (give --udds FILE)");
    }
    write("report.md", &out::report_md(&demo, UDDS_HINT))?;
    eprintln!("brakeval: wrote the demo report to {}", dir.join("report.md").display());
    Ok(0)
}
