//! brakeval metrics LOG... [--map FILE.toml] [--mu K] [--wheel fl|fr|rl|rr|mean]
//!                         [--stop-speed KMH] [--v-nom KMH] [--decel-source speed|accel] [--decel-window S]
//!                         [--format table|json|jsonl|csv|md] [-o FILE]
//!
//! Reads each log (CSV or MCAP, told apart by content), finds every stop in it and prints the
//! ECE braking figures of each: v0, braking time and distance, corrected distance, MFDD, mean and
//! peak deceleration, coordination time, z_AL, adhesion utilisation, and per-wheel slip RMS and
//! share of time at 10–20 % slip over 40→20 km/h. Figures that cannot be computed are null with
//! a note. A log that cannot be read, or holds no stop, is reported on stderr and makes the exit
//! status 2; the other logs are still reported. Several logs are evaluated in parallel, with a
//! progress bar on a terminal; `--format jsonl` streams each log's stops as it is done.

use std::path::PathBuf;

use std::io::Write;

use clap::ValueEnum;
use rayon::prelude::*;

use brakeval::config::{DecelSource, MetricsConfig, WheelChoice};
use brakeval::error::{Error, Result};
use brakeval::export::{exporter, Format};
use brakeval::ingest::{read_run, IngestOptions, Mapping};
use brakeval::metrics::{compute, StopMetrics};
use brakeval::run::Wheel;
use brakeval::write::atomic_write_text;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DecelSourceArg {
    Speed,
    Accel,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WheelArg {
    Fl,
    Fr,
    Rl,
    Rr,
    Mean,
}

const EXAMPLES: &str = "\
Examples:
  brakeval metrics run.mcap
  brakeval metrics bench_*.csv --format csv -o metrics.csv
  brakeval metrics daq.csv --map daq.toml --mu 0.78 --wheel rl --v-nom 50 --format json

Onset, best source first: trigger times (MCAP /brake message at the edge, brake_trigger_time_s
column), pedal force or brake pressure threshold (interpolated), sampled brake_trigger, and
--start-speed. A stop ends when the reference speed falls below --stop-speed.";

#[derive(Debug, clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// Logs to evaluate (CSV or MCAP)
    #[arg(required = true, value_name = "LOG")]
    pub logs: Vec<PathBuf>,
    /// Mapping file (TOML) for logs that do not use the canonical signal names
    #[arg(long, value_name = "FILE.toml")]
    pub map: Option<PathBuf>,
    /// Peak adhesion coefficient k of the surface (overrides the log's metadata)
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    pub mu: Option<f64>,
    /// Wheel for the headline slip figures, or the mean of the wheels present
    #[arg(long, value_enum, default_value = "mean")]
    pub wheel: WheelArg,
    /// A stop ends when the reference speed falls below this, km/h
    #[arg(long, value_name = "KMH", default_value_t = 0.5, allow_negative_numbers = true)]
    pub stop_speed: f64,
    /// Nominal test speed for the corrected distance s·(v_nom/v0)², km/h
    #[arg(long, value_name = "KMH", allow_negative_numbers = true)]
    pub v_nom: Option<f64>,
    /// Time stops by the fall through this speed when the log has no brake signal, km/h
    #[arg(long, value_name = "KMH", allow_negative_numbers = true)]
    pub start_speed: Option<f64>,
    /// MFDD window as fractions of v0: from,to
    #[arg(long, value_name = "FROM,TO", default_value = "0.8,0.1", value_parser = parse_fractions)]
    pub mfdd_window: (f64, f64),
    /// Pedal force marking brake onset, N
    #[arg(long, value_name = "N", default_value_t = 50.0, allow_negative_numbers = true)]
    pub pedal_threshold: f64,
    /// Brake pressure marking brake onset, bar
    #[arg(long, value_name = "BAR", default_value_t = 1.0, allow_negative_numbers = true)]
    pub pressure_threshold: f64,
    /// Width of the deceleration estimate behind the peak and the coordination time, s
    /// (default: sized stop by stop from the channel's update rate and noise)
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub decel_window: Option<f64>,
    /// Read peak deceleration and coordination time from the reference speed or from the
    /// accelerometer (accel_x_mps2)
    #[arg(long, value_enum, default_value = "speed")]
    pub decel_source: DecelSourceArg,
    /// Drop samples whose time does not increase instead of failing
    #[arg(long)]
    pub repair_time: bool,
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
    /// Write the output to this file (atomically) instead of stdout
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

fn parse_fractions(text: &str) -> std::result::Result<(f64, f64), String> {
    let parts: Vec<&str> = text.split(',').collect();
    let [a, b] = parts.as_slice() else { return Err("expected two fractions, e.g. 0.8,0.1".into()) };
    let (a, b) = (a.trim().parse::<f64>().map_err(|e| e.to_string())?, b.trim().parse::<f64>().map_err(|e| e.to_string())?);
    if !(0.0 < b && b < a && a <= 1.0) {
        return Err(format!("need 0 < TO < FROM <= 1, got {a},{b}"));
    }
    Ok((a, b))
}

impl Args {
    pub fn config(&self) -> Result<MetricsConfig> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 { Ok(v) } else { Err(Error::usage(name, format!("must be a positive number, got {v}"))) }
        };
        if let Some(k) = self.mu {
            if !(k > 0.0 && k <= 1.5) {
                return Err(Error::usage("--mu", format!("k = {k} is not a friction coefficient in (0, 1.5]")));
            }
        }
        Ok(MetricsConfig {
            stop_speed_kmh: positive("--stop-speed", self.stop_speed)?,
            start_speed_kmh: self.start_speed.map(|v| positive("--start-speed", v)).transpose()?,
            pedal_threshold_n: positive("--pedal-threshold", self.pedal_threshold)?,
            pressure_threshold_pa: positive("--pressure-threshold", self.pressure_threshold)? * 1e5,
            mfdd_from: self.mfdd_window.0,
            mfdd_to: self.mfdd_window.1,
            v_nom_kmh: self.v_nom.map(|v| positive("--v-nom", v)).transpose()?,
            mu: self.mu,
            wheel: match self.wheel {
                WheelArg::Mean => WheelChoice::Mean,
                WheelArg::Fl => WheelChoice::One(Wheel::Fl),
                WheelArg::Fr => WheelChoice::One(Wheel::Fr),
                WheelArg::Rl => WheelChoice::One(Wheel::Rl),
                WheelArg::Rr => WheelChoice::One(Wheel::Rr),
            },
            decel_window_s: self.decel_window.map(|w| positive("--decel-window", w)).transpose()?,
            decel_source: match self.decel_source {
                DecelSourceArg::Speed => DecelSource::Speed,
                DecelSourceArg::Accel => DecelSource::Accel,
            },
            ..MetricsConfig::default()
        })
    }
}

/// Figures of one log, or why there are none.
pub fn evaluate(path: &std::path::Path, ingest: &IngestOptions, cfg: &MetricsConfig) -> Result<Vec<StopMetrics>> {
    evaluate_run(path, ingest, cfg).map(|(_, stops)| stops)
}

/// The same, with the run itself (its metadata), for the commands that look at it too.
pub fn evaluate_run(path: &std::path::Path, ingest: &IngestOptions, cfg: &MetricsConfig) -> Result<(brakeval::run::Run, Vec<StopMetrics>)> {
    let run = read_run(path, ingest)?;
    let stops = compute(&run, cfg)?;
    if stops.is_empty() {
        return Err(Error::input(
            &run.label,
            "no stop found: no brake onset while the vehicle was moving; check the trigger, pedal or pressure channel (and --pedal-threshold / --pressure-threshold), or time stops by speed with --start-speed KMH",
        ));
    }
    Ok((run, stops))
}

pub fn run(args: Args) -> Result<i32> {
    let cfg = args.config()?;
    let mapping = args.map.as_deref().map(Mapping::load).transpose()?;
    let ingest = IngestOptions { mapping, repair_time: args.repair_time };
    // Logs are read and evaluated in parallel; results keep the order of the command line,
    // except JSON lines, which stream each log's stops as soon as it is done.
    let streaming = args.format == Format::Jsonl && args.output.is_none();
    let bar = brakeval::output::progress::bar(args.logs.len(), "logs");
    let results: Vec<Result<Vec<StopMetrics>>> = args
        .logs
        .par_iter()
        .map(|path| {
            let result = evaluate(path, &ingest, &cfg);
            if let (true, Ok(stops)) = (streaming, &result) {
                let text = exporter(Format::Jsonl).render(stops);
                let mut out = std::io::stdout().lock();
                let _ = out.write_all(text.as_bytes()).and_then(|_| out.flush());
            }
            bar.inc(1);
            result
        })
        .collect();
    bar.finish_and_clear();
    let mut all = Vec::new();
    let mut failed = 0;
    for result in results {
        match result {
            Ok(stops) => all.extend(stops),
            Err(e) => {
                failed += 1;
                eprintln!("brakeval: error: {e}");
            }
        }
    }
    // With nothing to report, an earlier output file is left as it was.
    if !all.is_empty() && !streaming {
        let text = exporter(args.format).render(&all);
        match &args.output {
            Some(path) => atomic_write_text(path, &text)?,
            None => print!("{text}"),
        }
    }
    Ok(if failed > 0 { 2 } else { 0 })
}
