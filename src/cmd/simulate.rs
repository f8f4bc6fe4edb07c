//! brakeval simulate --rig road|bench|quarter [--inertia mech|em|coupled] [--surface high|low|split]
//!                   [--v0 KMH] [--seed N] [--rate HZ] [--params FILE.toml] [--set-decel G]
//!                   [--encoding json|cdr|protobuf] -o OUT.mcap|OUT.csv|OUT.mf4
//!
//! Simulates one ABS stop of the paper's light truck on the road or on the double-drum bench and
//! writes it as a log in the formats `metrics` reads (MCAP with JSON, ROS 2 CDR or protobuf
//! messages, CSV, or ASAM MDF 4.10), with the
//! run metadata, the ABS state, the bench's placement angles and flywheel selection. The same
//! seed gives the same bytes.

use std::path::PathBuf;

use brakeval::error::{Error, Result};
use brakeval::ingest::mcap::write::MessageEncoding;
use brakeval::sim;
use brakeval::sim::log::{check_output, LogOptions, Request};

use super::values::{CompressionArg, EncodingArg, InertiaArg, RigArg, SurfaceArg};

const EXAMPLES: &str = "\
Examples:
  brakeval simulate --rig road --surface high -o road_high.mcap
  brakeval simulate --rig bench --inertia em --surface split -o bench_split.mcap
  brakeval simulate --rig road --surface low --encoding cdr -o road_low_ros2.mcap
  brakeval simulate --rig bench --inertia mech --v0 60 --rate 500 -o mech.csv
  brakeval simulate --rig road --surface split -o road_split.mf4
  brakeval simulate --rig road --params truck.toml -o custom.mcap
  brakeval simulate --rig quarter --equivalent-mu 0.6 -o single_wheel.mcap
  brakeval simulate --rig bench --inertia em --cycle ftp75 -o ftp75_em.mcap

The UDDS schedule is published by the US EPA (Dynamometer Drive Schedules, uddscol.txt); brakeval
carries it (public domain) for --cycle ftp75.

Surfaces: high φ = 0.78 (the drum), low φ = 0.27 (PTFE tape), split (left high, right low).
The bench's placement angles are set for the paper's decelerations (0.61 g, 0.24 g, 0.21 g)
unless --set-decel says otherwise; --params FILE.toml overrides any parameter, in sections
[vehicle] [tire] [brake] [abs] [bench] [sensors] [surface] [driver] [cycle_driver]; every value
is checked at load, and one out of its range is an error naming it (exit 2).";

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CycleArg {
    /// FTP-75 (40 CFR 86): the UDDS's 1369 s, then its first 505 s again; 1874 s driven
    Ftp75,
}

#[derive(Debug, clap::Args)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    /// Where the stop is driven
    #[arg(long, value_enum)]
    pub rig: RigArg,
    /// How the bench emulates the vehicle's inertia
    #[arg(long, value_enum, default_value = "em")]
    pub inertia: InertiaArg,
    /// Test surface
    #[arg(long, value_enum, default_value = "high")]
    pub surface: SurfaceArg,
    /// Initial speed, km/h
    #[arg(
        long,
        value_name = "KMH",
        default_value_t = 50.0,
        allow_negative_numbers = true
    )]
    pub v0: f64,
    /// Deceleration the bench's placement angles are set for, g (default: the paper's for the surface)
    #[arg(long, value_name = "G", allow_negative_numbers = true)]
    pub set_decel: Option<f64>,
    /// Equivalent peak adhesion μ' of the single-wheel test (--rig quarter)
    #[arg(
        long,
        value_name = "MU",
        default_value_t = 0.5,
        allow_negative_numbers = true
    )]
    pub equivalent_mu: f64,
    /// Follow a drive cycle instead of one stop: ftp75, built from the UDDS schedule brakeval
    /// carries, or from the one given by --cycle-file
    #[arg(long, value_enum)]
    pub cycle: Option<CycleArg>,
    /// A speed schedule to follow (EPA text format, or CSV/TSV with time_s and speed_kmh|mph|mps);
    /// with --cycle ftp75, the UDDS schedule FTP-75 is built from
    #[arg(long, value_name = "FILE")]
    pub cycle_file: Option<PathBuf>,
    /// Seed of the sensor noise
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output rate of the log, Hz
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 1000.0,
        allow_negative_numbers = true
    )]
    pub rate: f64,
    /// Parameter overrides (TOML)
    #[arg(long, value_name = "FILE.toml")]
    pub params: Option<PathBuf>,
    /// Chunk compression of an MCAP output: zstd (at level −1, `zstd --fast=1`, each 1 MiB chunk
    /// compressed once), lz4 or none
    #[arg(long, value_enum, default_value = "zstd")]
    pub compression: CompressionArg,
    /// Message encoding of an MCAP output: json (Foxglove), cdr (ROS 2, ros2msg schemas) or
    /// protobuf (FileDescriptorSet schemas). Default: json for a stop, cdr for a drive cycle
    /// (a long log: FTP-75 at 1 kHz is 3.8 GB of JSON text to format and compress, 0.4 GB of CDR)
    #[arg(long, value_enum)]
    pub encoding: Option<EncodingArg>,
    /// The log to write: .mcap, .csv or .mf4 (ASAM MDF 4.10)
    #[arg(short, long, value_name = "OUT.mcap|OUT.csv|OUT.mf4")]
    pub output: PathBuf,
}

pub fn run(args: Args) -> Result<i32> {
    let log_options = LogOptions {
        encoding: args.encoding.map(MessageEncoding::from),
        compression: args.compression.into(),
    };
    check_output(&args.output, &log_options)?;
    let (params, scenario) = Request {
        rig: args.rig.into(),
        inertia: args.inertia.into(),
        surface: args.surface.into(),
        v0_kmh: args.v0,
        set_decel_g: args.set_decel,
        equivalent_mu: args.equivalent_mu,
        ftp75: args.cycle.is_some(),
        cycle_file: args.cycle_file.as_deref(),
        seed: args.seed,
        rate_hz: args.rate,
        params: args.params.as_deref(),
    }
    .setup()?;
    // Every error of the scenario is found here, before the output is created.
    let prepared = sim::prepare(&params, &scenario).map_err(|m| Error::usage("simulate", m))?;
    let finished = sim::log::write(
        &args.output,
        prepared,
        scenario.cycle.is_some(),
        &log_options,
    )?;
    for w in finished.warnings {
        note!("brakeval: warning: {w}");
    }
    Ok(0)
}
