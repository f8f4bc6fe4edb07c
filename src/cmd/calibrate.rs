//! brakeval calibrate --target ROAD_TABLE.csv|ROAD_LOG... [--fit FIT.toml] -o PARAMS.toml
//!                    [--report FIT_REPORT.md] [--format table|json|md] [--rate HZ] [--max-iterations N]
//!
//! Fits simulator parameters to road figures by nonlinear least squares (Levenberg–Marquardt):
//! the relative residuals (simulated − target)/target of braking time, distance, MFDD, adhesion
//! utilisation and the slip figures, on each condition the target has (high, split, low). The
//! target is a table in the layout of the paper's Table 3, or road logs measured with the
//! project's metrics (several logs of one condition averaged). Writes a complete parameter file
//! that `simulate --params` and `demo --params` read, and a fit report (Markdown).

use std::path::{Path, PathBuf};

use brakeval::analysis::calibrate::{self, targets, FitSpec};
use brakeval::error::{Error, Result};
use brakeval::output::stdout::print;
use brakeval::report::calibration;
use brakeval::write::atomic_write_text;

const EXAMPLES: &str = "\
Examples:
  brakeval calibrate --target src/analysis/paper/table3_road.csv -o truck.toml
  brakeval calibrate --target road_high.mcap road_low.mcap road_low_2.mcap --fit fit.toml -o truck.toml --format md
  brakeval simulate --rig road --params truck.toml -o check.mcap

The fit file (all items optional; without [parameters] the default subset is fitted):

  start = \"truck_v1.toml\"        # parameter file to start from (relative to the fit file)
  max_iterations = 20
  [parameters]                   # dotted paths into the parameter file, with bounds
  \"brake.front_gain_nm_per_pa\" = { min = 1e-4, max = 1e-3 }
  \"surface.high_mu\" = { min = 0.5, max = 1.0 }
  [weights]                      # default 1 for time, distance, MFDD; 0.5 for the rest
  slip_rms_pct = 0

A target table has the columns condition,braking_time_s,braking_distance_m,mfdd_mps2,
adhesion_utilization,slip_rms_pct,slip_optimal_pct (any of the figures; an empty cell is no
target) and rows high, split, low. A log's condition comes from its metadata (MCAP), or from
its file name (road_high.csv). The report goes beside the output as NAME.fit.md unless --report
says where; the chosen --format goes to stdout.";

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FormatArg {
    Table,
    Json,
    Md,
}

#[derive(Debug, clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// A target table (Table 3 layout) or road logs (MCAP, CSV)
    #[arg(long, value_name = "FILE", num_args = 1.., required = true)]
    pub target: Vec<PathBuf>,
    /// The fit file: parameters with bounds, weights, start, max_iterations
    #[arg(long, value_name = "FIT.toml")]
    pub fit: Option<PathBuf>,
    /// The fitted parameter file to write
    #[arg(short, long, value_name = "PARAMS.toml")]
    pub output: PathBuf,
    /// Where the fit report goes (default: beside the output, NAME.fit.md)
    #[arg(long, value_name = "FIT_REPORT.md")]
    pub report: Option<PathBuf>,
    /// The summary on stdout
    #[arg(long, value_enum, default_value = "table")]
    pub format: FormatArg,
    /// Output rate of the simulated runs the figures are measured on, Hz
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 1000.0,
        allow_negative_numbers = true
    )]
    pub rate: f64,
    /// Most iterations (overrides the fit file's max_iterations)
    #[arg(long, value_name = "N")]
    pub max_iterations: Option<usize>,
}

fn report_path(output: &Path) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "params".into());
    output.with_file_name(format!("{stem}.fit.md"))
}

pub fn run(args: Args) -> Result<i32> {
    let out_label = args.output.display().to_string();
    if !args
        .output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"))
    {
        return Err(Error::usage(
            &out_label,
            "the output is a parameter file: its name must end in .toml",
        ));
    }
    if !(args.rate.is_finite() && (10.0..=10_000.0).contains(&args.rate)) {
        return Err(Error::usage(
            "--rate",
            format!("{} Hz: must be in [10, 10000]", args.rate),
        ));
    }
    let mut spec = match &args.fit {
        Some(path) => FitSpec::load(path)?,
        None => FitSpec::defaults(),
    };
    if let Some(n) = args.max_iterations {
        if n == 0 {
            return Err(Error::usage("--max-iterations", "must be at least 1"));
        }
        spec.max_iterations = n;
    }
    let targets = targets::read_targets(&args.target)?;
    let report_file = args
        .report
        .clone()
        .unwrap_or_else(|| report_path(&args.output));
    let search_bar = brakeval::output::progress::bar(
        // Whole rounds: the search rounds its count up to them.
        spec.search
            .map_or(0, |s| s.evaluations.div_ceil(s.batch) * s.batch),
        "search candidates",
    );
    let bar = brakeval::output::progress::bar(spec.max_iterations, "iterations");
    let report = calibrate::calibrate(
        &spec,
        &targets,
        args.rate,
        |evaluated, ssr| {
            search_bar.set_position(evaluated as u64);
            search_bar.set_message(format!("SSR {ssr:.4}"));
        },
        |it| {
            search_bar.finish_and_clear();
            bar.set_position(it.iteration as u64);
            bar.set_message(format!("SSR {:.4}", it.ssr));
        },
    )?;
    search_bar.finish_and_clear();
    bar.finish_and_clear();
    let report_name = report_file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let md = calibration::markdown(&report);
    atomic_write_text(
        &args.output,
        &calibrate::params_file(&report, &report_name)?,
    )?;
    atomic_write_text(&report_file, &md)?;
    let stdout = match args.format {
        FormatArg::Md => md,
        FormatArg::Table => calibration::table(&report),
        FormatArg::Json => {
            let mut value = serde_json::to_value(&report)
                .map_err(|e| Error::output("standard output", e.to_string()))?;
            let missed: Vec<&calibrate::FigureRow> = report.not_reached();
            value["not_reached"] = serde_json::to_value(missed)
                .map_err(|e| Error::output("standard output", e.to_string()))?;
            value["params_file"] = serde_json::Value::String(out_label.clone());
            value["report_file"] = serde_json::Value::String(report_file.display().to_string());
            let mut text = serde_json::to_string_pretty(&value)
                .map_err(|e| Error::output("standard output", e.to_string()))?;
            text.push('\n');
            text
        }
    };
    print(&stdout)?;
    note!(
        "brakeval: wrote {} and {}",
        out_label,
        report_file.display()
    );
    Ok(0)
}
