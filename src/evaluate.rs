//! The library's entry point for one log: read it, find its stops and brake events, compute their
//! figures. This is what `brakeval metrics` does for each file, and what `compare` and `check`
//! start from; a program that depends on brakeval calls the same functions.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::ingest::{read_run, IngestOptions, Mapping};
use crate::metrics::Evaluation;
use crate::metrics_config::{DecelSource, MetricsConfig, WheelChoice};
use crate::run::{is_friction_coefficient, Run, MAX_FRICTION};

/// How a log is read and measured: the same settings the command line's reading and measuring
/// options give.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// How the log is read (mapping file, time repair, the decoded-size limit).
    pub ingest: IngestOptions,
    /// How stops are found and measured (thresholds, windows, wheel choice, …).
    pub metrics: MetricsConfig,
}

/// The options of reading and measuring as the command line and the Python package give them,
/// in their units (km/h, bar, MiB) and not yet checked: `--stop-speed 1` is `stop_speed_kmh: 1.0`.
/// [`Flags::options`] checks every value and gives the [`Options`]; an error names the flag.
/// `Default` is the command line's defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct Flags {
    /// `--map`: the mapping file (TOML).
    pub map: Option<PathBuf>,
    /// `--mu`: the peak adhesion coefficient k, overriding the log's metadata.
    pub mu: Option<f64>,
    /// `--wheel`: the wheel of the headline slip figures, or their mean.
    pub wheel: WheelChoice,
    /// `--stop-speed`, km/h.
    pub stop_speed_kmh: f64,
    /// `--release-speed`, km/h.
    pub release_speed_kmh: f64,
    /// `--decel-events`, m/s².
    pub decel_events_mps2: Option<f64>,
    /// `--v-nom`, km/h.
    pub v_nom_kmh: Option<f64>,
    /// `--start-speed`, km/h.
    pub start_speed_kmh: Option<f64>,
    /// `--mfdd-window`: from and to, as fractions of v0.
    pub mfdd_window: (f64, f64),
    /// `--pedal-threshold`, N.
    pub pedal_threshold_n: f64,
    /// `--pressure-threshold`, bar.
    pub pressure_threshold_bar: f64,
    /// `--decel-window`, s.
    pub decel_window_s: Option<f64>,
    /// `--decel-source`.
    pub decel_source: DecelSource,
    /// `--max-gap`, s.
    pub max_gap_s: f64,
    /// `--max-gap-error`, %.
    pub max_gap_error_pct: f64,
    /// `--repair-time`.
    pub repair_time: bool,
    /// `--memory-limit`, MiB.
    pub memory_limit_mib: Option<u64>,
}

impl Default for Flags {
    fn default() -> Self {
        let m = MetricsConfig::default();
        Flags {
            map: None,
            mu: None,
            wheel: m.wheel,
            stop_speed_kmh: m.stop_speed_kmh,
            release_speed_kmh: m.release_speed_kmh,
            decel_events_mps2: None,
            v_nom_kmh: None,
            start_speed_kmh: None,
            mfdd_window: (m.mfdd_from, m.mfdd_to),
            pedal_threshold_n: m.pedal_threshold_n,
            pressure_threshold_bar: m.pressure_threshold_pa / 1e5,
            decel_window_s: None,
            decel_source: m.decel_source,
            max_gap_s: m.max_gap_s,
            max_gap_error_pct: m.max_gap_error_pct,
            repair_time: false,
            memory_limit_mib: None,
        }
    }
}

impl Flags {
    /// The settings of the metric engine; every value is checked, and an error names its flag.
    pub fn metrics_config(&self) -> Result<MetricsConfig> {
        let (from, to) = self.mfdd_window;
        check_mfdd_window(from, to).map_err(|m| Error::usage("--mfdd-window", m))?;
        Ok(MetricsConfig {
            stop_speed_kmh: positive("--stop-speed", self.stop_speed_kmh)?,
            start_speed_kmh: self
                .start_speed_kmh
                .map(|v| positive("--start-speed", v))
                .transpose()?,
            pedal_threshold_n: positive("--pedal-threshold", self.pedal_threshold_n)?,
            pressure_threshold_pa: positive("--pressure-threshold", self.pressure_threshold_bar)?
                * 1e5,
            mfdd_from: from,
            mfdd_to: to,
            v_nom_kmh: self.v_nom_kmh.map(|v| positive("--v-nom", v)).transpose()?,
            mu: self.mu.map(|k| check_friction("--mu", k)).transpose()?,
            wheel: self.wheel,
            decel_window_s: self
                .decel_window_s
                .map(|w| positive("--decel-window", w))
                .transpose()?,
            decel_source: self.decel_source,
            max_gap_s: positive("--max-gap", self.max_gap_s)?,
            max_gap_error_pct: non_negative("--max-gap-error", self.max_gap_error_pct)?,
            release_speed_kmh: positive("--release-speed", self.release_speed_kmh)?,
            decel_events_mps2: self
                .decel_events_mps2
                .map(|a| positive("--decel-events", a))
                .transpose()?,
            ..MetricsConfig::default()
        })
    }

    /// How logs are read, with the mapping file `map` (a side's own) or else `--map` loaded.
    pub fn ingest(&self, map: Option<&Path>) -> Result<IngestOptions> {
        let mapping = map.or(self.map.as_deref()).map(Mapping::load).transpose()?;
        Ok(IngestOptions {
            mapping,
            repair_time: self.repair_time,
            max_sample_bytes: self.memory_limit_mib.map(|mib| mib.saturating_mul(1 << 20)),
        })
    }

    /// Reading and measuring together, with `--map`.
    pub fn options(&self) -> Result<Options> {
        Ok(Options {
            metrics: self.metrics_config()?,
            ingest: self.ingest(None)?,
        })
    }

    /// One side's options in a bench-road comparison: these, with the side's own mapping file
    /// and k where given (`mu_flag` names the k in an error, `--bench-mu` or `--road-mu`).
    pub fn side(&self, map: Option<&Path>, mu: Option<f64>, mu_flag: &str) -> Result<Options> {
        let mut metrics = self.metrics_config()?;
        if let Some(k) = mu {
            metrics.mu = Some(check_friction(mu_flag, k)?);
        }
        Ok(Options {
            ingest: self.ingest(map)?,
            metrics,
        })
    }
}

/// An MFDD window's fractions of v0, `from` above `to`: `0 < to < from <= 1`.
pub fn check_mfdd_window(from: f64, to: f64) -> std::result::Result<(), String> {
    if 0.0 < to && to < from && from <= 1.0 {
        Ok(())
    } else {
        Err(format!("need 0 < TO < FROM <= 1, got {from},{to}"))
    }
}

/// A friction coefficient k given as `flag` (`--mu`, `--bench-mu`, `--road-mu`).
pub fn check_friction(flag: &str, k: f64) -> Result<f64> {
    friction_bounded(flag, k, || {
        format!("k = {k} is not a friction coefficient in (0, {MAX_FRICTION}]")
    })
}

/// `value` when a friction coefficient can be it (in (0, [`MAX_FRICTION`]], NaN not); else a
/// usage error about `flag` that says `refusal`.
pub fn friction_bounded(flag: &str, value: f64, refusal: impl FnOnce() -> String) -> Result<f64> {
    if is_friction_coefficient(value) {
        Ok(value)
    } else {
        Err(Error::usage(flag, refusal()))
    }
}

fn positive(flag: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Error::usage(
            flag,
            format!("must be a positive number, got {v}"),
        ))
    }
}

fn non_negative(flag: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(Error::usage(
            flag,
            format!("must be a number of at least 0, got {v}"),
        ))
    }
}

/// One log, read and measured.
#[derive(Debug, Clone)]
pub struct Evaluated {
    /// The log as read: its signals, in SI units, and its metadata.
    pub run: Run,
    /// Its stops and brake events, each with its figures and the notes on them.
    pub evaluation: Evaluation,
}

/// Read the log at `path` (CSV, MCAP, VBOX or MDF4, told by its content) and measure it: its
/// stops held to standstill and its brake events released before it. A log with neither is a
/// result, not an error: its evaluation lists it under `without_braking`, saying which channel
/// never fired.
pub fn evaluate(path: &Path, options: &Options) -> Result<Evaluated> {
    let run = read_run(path, &options.ingest)?;
    let evaluation = crate::metrics::evaluate(&run, &options.metrics)?;
    Ok(Evaluated { run, evaluation })
}

/// [`evaluate`] for what needs stops held to standstill (a bench-road comparison, a golden
/// check): a log without braking, or with brake events only, is an error here.
pub fn evaluate_stops(path: &Path, options: &Options) -> Result<Evaluated> {
    let evaluated = evaluate(path, options)?;
    if let Some(quiet) = evaluated.evaluation.without_braking.first() {
        return Err(Error::input(
            &evaluated.run.label,
            format!("no stop found: {}; check the trigger, pedal or pressure channel (and --pedal-threshold / --pressure-threshold), or time stops by speed with --start-speed KMH", quiet.note),
        ));
    }
    if evaluated.evaluation.stops.is_empty() {
        return Err(Error::input(
            &evaluated.run.label,
            format!(
                "no stop found: {} brake application(s) released before standstill (brake events), but bench-road comparison and golden checks need stops held to standstill; `brakeval metrics` lists the events",
                evaluated.evaluation.events.len()
            ),
        ));
    }
    Ok(evaluated)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_flags_are_the_engines_defaults() {
        let options = Flags::default().options().unwrap();
        assert_eq!(options.metrics, MetricsConfig::default());
        assert!(options.ingest.mapping.is_none() && !options.ingest.repair_time);
        assert_eq!(options.ingest.max_sample_bytes, None);
    }

    #[test]
    fn flags_reach_the_options_in_the_engines_units() {
        let flags = Flags {
            pressure_threshold_bar: 2.0,
            memory_limit_mib: Some(3),
            mu: Some(0.4),
            mfdd_window: (0.9, 0.2),
            ..Flags::default()
        };
        let options = flags.options().unwrap();
        assert_eq!(options.metrics.pressure_threshold_pa, 2e5);
        assert_eq!(options.ingest.max_sample_bytes, Some(3 << 20));
        assert_eq!(options.metrics.mu, Some(0.4));
        assert_eq!(
            (options.metrics.mfdd_from, options.metrics.mfdd_to),
            (0.9, 0.2)
        );
        // A side's own k stands in for --mu, and is checked under its own flag.
        assert_eq!(
            flags.side(None, Some(0.3), "--road-mu").unwrap().metrics.mu,
            Some(0.3)
        );
        let err = flags.side(None, Some(2.0), "--road-mu").unwrap_err();
        assert_eq!(err.subject, "--road-mu");
    }

    #[test]
    fn a_bad_value_names_its_flag() {
        for (flags, flag) in [
            (
                Flags {
                    stop_speed_kmh: -1.0,
                    ..Flags::default()
                },
                "--stop-speed",
            ),
            (
                Flags {
                    mu: Some(3.0),
                    ..Flags::default()
                },
                "--mu",
            ),
            (
                Flags {
                    mfdd_window: (0.1, 0.8),
                    ..Flags::default()
                },
                "--mfdd-window",
            ),
            (
                Flags {
                    max_gap_error_pct: f64::NAN,
                    ..Flags::default()
                },
                "--max-gap-error",
            ),
            (
                Flags {
                    decel_events_mps2: Some(0.0),
                    ..Flags::default()
                },
                "--decel-events",
            ),
        ] {
            let err = flags.options().unwrap_err();
            assert_eq!(err.subject, flag, "{err}");
        }
        assert!(check_mfdd_window(1.0, 0.5).is_ok());
        assert!(check_mfdd_window(1.1, 0.5).is_err());
        assert!(check_mfdd_window(0.5, 0.5).is_err());
    }
}
