//! The options of how a log is read and measured, shared by every command that evaluates logs
//! (`metrics`, `compare`, `check`): [`EvalArgs`] is flattened into each command's arguments and
//! turns into the library's [`Flags`], which check themselves into the [`Settings`].
//!
//! To add a flag: a field here and in [`Flags`] (its check and its place in the options there),
//! its name in the Python package's options (python/src/options.rs), and its name in
//! `changed_flags()` when it changes how a log is evaluated.

use std::path::PathBuf;

use clap::ValueEnum;

use brakeval::error::Result;
use brakeval::evaluate::Flags;
use brakeval::metrics_config::{DecelSource, MetricsConfig, WheelChoice};
use brakeval::run::Wheel;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WheelArg {
    Fl,
    Fr,
    Rl,
    Rr,
    Mean,
}

impl WheelArg {
    fn choice(self) -> WheelChoice {
        match self {
            WheelArg::Mean => WheelChoice::Mean,
            WheelArg::Fl => WheelChoice::One(Wheel::Fl),
            WheelArg::Fr => WheelChoice::One(Wheel::Fr),
            WheelArg::Rl => WheelChoice::One(Wheel::Rl),
            WheelArg::Rr => WheelChoice::One(Wheel::Rr),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DecelSourceArg {
    Speed,
    Accel,
}

/// The help heading of these options (and of a command's own that belong with them).
pub const HEADING: &str = "Reading and measuring logs";

/// How logs are read (mapping, time repair) and measured (thresholds, windows, wheel, k).
#[derive(Debug, Clone, clap::Args)]
pub struct EvalArgs {
    /// Mapping file (TOML) for logs that do not use the canonical signal names
    #[arg(long, value_name = "FILE.toml", help_heading = HEADING)]
    pub map: Option<PathBuf>,
    /// Peak adhesion coefficient k of the surface (overrides the log's metadata)
    #[arg(long, value_name = "K", allow_negative_numbers = true, help_heading = HEADING)]
    pub mu: Option<f64>,
    /// Wheel for the headline slip figures, or the mean of the wheels present
    #[arg(long, value_enum, default_value = "mean", help_heading = HEADING)]
    pub wheel: WheelArg,
    /// A stop ends when the reference speed falls below this, km/h
    #[arg(long, value_name = "KMH", default_value_t = MetricsConfig::default().stop_speed_kmh, allow_negative_numbers = true, help_heading = HEADING)]
    pub stop_speed: f64,
    /// An application released below this speed and followed by standstill without
    /// re-acceleration is a stop, timed to standstill, km/h
    #[arg(long, value_name = "KMH", default_value_t = MetricsConfig::default().release_speed_kmh, allow_negative_numbers = true, help_heading = HEADING)]
    pub release_speed: f64,
    /// Also list sustained decelerations of at least A m/s² (held ≥ 1 s) outside every brake
    /// application as events with onset `speed` (ACC, engine braking, a log without a brake signal)
    #[arg(long, value_name = "A", allow_negative_numbers = true, help_heading = HEADING)]
    pub decel_events: Option<f64>,
    /// Nominal test speed for the corrected distance s·(v_nom/v0)², km/h
    #[arg(long, value_name = "KMH", allow_negative_numbers = true, help_heading = HEADING)]
    pub v_nom: Option<f64>,
    /// Time stops by the fall through this speed when the log has no brake signal, km/h
    #[arg(long, value_name = "KMH", allow_negative_numbers = true, help_heading = HEADING)]
    pub start_speed: Option<f64>,
    /// MFDD window as fractions of v0: from,to
    #[arg(long, value_name = "FROM,TO", default_value = "0.8,0.1", value_parser = parse_fractions, help_heading = HEADING)]
    pub mfdd_window: (f64, f64),
    /// Pedal force marking brake onset, N
    #[arg(long, value_name = "N", default_value_t = MetricsConfig::default().pedal_threshold_n, allow_negative_numbers = true, help_heading = HEADING)]
    pub pedal_threshold: f64,
    /// Brake pressure marking brake onset, bar
    #[arg(long, value_name = "BAR", default_value_t = MetricsConfig::default().pressure_threshold_pa / 1e5, allow_negative_numbers = true, help_heading = HEADING)]
    pub pressure_threshold: f64,
    /// Width of the deceleration estimate behind the peak and the coordination time, s
    /// (default: sized stop by stop from the channel's update rate and noise)
    #[arg(long, value_name = "S", allow_negative_numbers = true, help_heading = HEADING)]
    pub decel_window: Option<f64>,
    /// Read peak deceleration and coordination time from the reference speed or from the
    /// accelerometer (accel_x_mps2)
    #[arg(long, value_enum, default_value = "speed", help_heading = HEADING)]
    pub decel_source: DecelSourceArg,
    /// Longest gap in a channel a figure needs that is bridged (with a note); a longer one voids the figures that need it, s
    #[arg(long, value_name = "S", default_value_t = MetricsConfig::default().max_gap_s, allow_negative_numbers = true, help_heading = HEADING)]
    pub max_gap: f64,
    /// A longer gap in the reference speed during a braking is bridged all the same for a figure its worst case moves by at most this share, % (0: never)
    #[arg(long, value_name = "PCT", default_value_t = MetricsConfig::default().max_gap_error_pct, allow_negative_numbers = true, help_heading = HEADING)]
    pub max_gap_error: f64,
    /// Drop samples whose time does not increase instead of failing
    #[arg(long, help_heading = HEADING)]
    pub repair_time: bool,
    /// Most memory the samples of one MCAP log may take, MiB (default: 64 MiB plus 32 bytes per byte of the file, which real logs stay far below and a decompression bomb exceeds)
    #[arg(long, value_name = "MIB", help_heading = HEADING)]
    pub memory_limit: Option<u64>,
}

/// How to read and measure a log: what [`EvalArgs`] turn into, the library's own options.
pub type Settings = brakeval::evaluate::Options;

fn parse_fractions(text: &str) -> std::result::Result<(f64, f64), String> {
    let parts: Vec<&str> = text.split(',').collect();
    let [a, b] = parts.as_slice() else {
        return Err("expected two fractions, e.g. 0.8,0.1".into());
    };
    let (a, b) = (
        a.trim().parse::<f64>().map_err(|e| e.to_string())?,
        b.trim().parse::<f64>().map_err(|e| e.to_string())?,
    );
    brakeval::evaluate::check_mfdd_window(a, b)?;
    Ok((a, b))
}

impl EvalArgs {
    /// The options as the library takes them, unchecked ([`Flags::options`] checks them).
    pub fn flags(&self) -> Flags {
        Flags {
            map: self.map.clone(),
            mu: self.mu,
            wheel: self.wheel.choice(),
            stop_speed_kmh: self.stop_speed,
            release_speed_kmh: self.release_speed,
            decel_events_mps2: self.decel_events,
            v_nom_kmh: self.v_nom,
            start_speed_kmh: self.start_speed,
            mfdd_window: self.mfdd_window,
            pedal_threshold_n: self.pedal_threshold,
            pressure_threshold_bar: self.pressure_threshold,
            decel_window_s: self.decel_window,
            decel_source: match self.decel_source {
                DecelSourceArg::Speed => DecelSource::Speed,
                DecelSourceArg::Accel => DecelSource::Accel,
            },
            max_gap_s: self.max_gap,
            max_gap_error_pct: self.max_gap_error,
            repair_time: self.repair_time,
            memory_limit_mib: self.memory_limit,
        }
    }

    /// Ingest and metrics options together, with `--map`; every flag is checked.
    pub fn settings(&self) -> Result<Settings> {
        self.flags().options()
    }

    /// The flags given that change how a log is evaluated (a value other than the default), for
    /// the warning that metrics tables do not take them.
    pub fn changed_flags(&self) -> Vec<&'static str> {
        let d = EvalArgs::defaults();
        let mut given = Vec::new();
        let mut note = |changed: bool, flag: &'static str| {
            if changed {
                given.push(flag);
            }
        };
        note(self.map.is_some(), "--map");
        note(self.mu.is_some(), "--mu");
        note(self.wheel != d.wheel, "--wheel");
        note(self.stop_speed != d.stop_speed, "--stop-speed");
        note(self.release_speed != d.release_speed, "--release-speed");
        note(self.decel_events.is_some(), "--decel-events");
        note(self.v_nom.is_some(), "--v-nom");
        note(self.start_speed.is_some(), "--start-speed");
        note(self.mfdd_window != d.mfdd_window, "--mfdd-window");
        note(
            self.pedal_threshold != d.pedal_threshold,
            "--pedal-threshold",
        );
        note(
            self.pressure_threshold != d.pressure_threshold,
            "--pressure-threshold",
        );
        note(self.decel_window.is_some(), "--decel-window");
        note(self.decel_source != d.decel_source, "--decel-source");
        note(self.max_gap != d.max_gap, "--max-gap");
        note(self.max_gap_error != d.max_gap_error, "--max-gap-error");
        note(self.repair_time, "--repair-time");
        note(self.memory_limit.is_some(), "--memory-limit");
        given
    }

    /// The options as parsed from an empty command line.
    pub fn defaults() -> EvalArgs {
        #[derive(clap::Parser)]
        struct Only {
            #[command(flatten)]
            args: EvalArgs,
        }
        <Only as clap::Parser>::parse_from(["brakeval"]).args
    }
}

/// Tell the user that flags which change how logs are evaluated have nothing to act on: every
/// input they would apply to is a metrics table, whose figures are taken as they are.
pub fn warn_unused(flags: &[&str], inputs: &str) {
    if !flags.is_empty() {
        note!(
            "brakeval: warning: {} applies to logs only; {inputs} metrics tables, whose figures are used as they are",
            flags.join(", ")
        );
    }
}

/// Is `-o` a file for the chosen format rather than a report directory? An existing file (such
/// as /dev/stdout) is; an existing directory is not; otherwise a name with an extension is.
pub fn is_output_file(path: &std::path::Path) -> bool {
    match std::fs::metadata(path) {
        Ok(m) => !m.is_dir(),
        Err(_) => path.extension().is_some() && !path.as_os_str().to_string_lossy().ends_with('/'),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cmd {
        #[command(flatten)]
        args: EvalArgs,
    }

    fn parse(argv: &[&str]) -> EvalArgs {
        Cmd::try_parse_from(std::iter::once("brakeval").chain(argv.iter().copied()))
            .unwrap()
            .args
    }

    #[test]
    fn defaults_are_the_engines() {
        let args = EvalArgs::defaults();
        assert_eq!(
            args.flags().metrics_config().unwrap(),
            MetricsConfig::default()
        );
        assert_eq!(args.flags(), Flags::default());
        assert!(args.changed_flags().is_empty());
        assert!(args.settings().unwrap().ingest.mapping.is_none());
    }

    #[test]
    fn flags_reach_the_config_and_are_named_when_changed() {
        let args = parse(&[
            "--stop-speed",
            "1",
            "--mu",
            "0.4",
            "--wheel",
            "rl",
            "--pressure-threshold",
            "2",
            "--mfdd-window",
            "0.9,0.2",
            "--repair-time",
        ]);
        let cfg = args.settings().unwrap().metrics;
        assert_eq!(cfg.stop_speed_kmh, 1.0);
        assert_eq!(cfg.mu, Some(0.4));
        assert_eq!(cfg.wheel, WheelChoice::One(Wheel::Rl));
        assert_eq!(cfg.pressure_threshold_pa, 2e5);
        assert_eq!((cfg.mfdd_from, cfg.mfdd_to), (0.9, 0.2));
        assert!(args.settings().unwrap().ingest.repair_time);
        assert_eq!(
            args.changed_flags(),
            [
                "--mu",
                "--wheel",
                "--stop-speed",
                "--mfdd-window",
                "--pressure-threshold",
                "--repair-time"
            ]
        );
        // The default given explicitly changes nothing.
        assert!(parse(&["--stop-speed", "0.5"]).changed_flags().is_empty());
    }

    #[test]
    fn bad_values_name_their_flag() {
        for (argv, flag) in [
            (&["--mu", "3"][..], "--mu"),
            (&["--stop-speed", "-1"], "--stop-speed"),
            (&["--v-nom", "0"], "--v-nom"),
            (&["--decel-window", "nan"], "--decel-window"),
        ] {
            let err = parse(argv).settings().unwrap_err();
            assert_eq!(err.subject, flag, "{argv:?}: {err}");
        }
        assert!(Cmd::try_parse_from(["brakeval", "--mfdd-window", "0.1,0.8"]).is_err());
    }
}
