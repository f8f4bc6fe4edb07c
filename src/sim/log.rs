//! A simulated run written as a log while it is simulated: the format chosen by the output's
//! extension (MCAP, CSV or MDF4), row by row into the temporary file that becomes the output, so
//! that memory does not grow with the run. What `brakeval simulate` and the Python package's
//! `simulate` do.

use std::path::Path;

use crate::error::{Error, Result};
use crate::evaluate::friction_bounded;
use crate::ingest::csv::write::CsvSink;
use crate::ingest::mcap::write::{ChunkCompression, McapOptions, McapSink, MessageEncoding};
use crate::ingest::mdf4::write::Mdf4Sink;
use crate::ingest::sink::with_writer_thread;
use crate::run::MAX_FRICTION;
use crate::sim::{Finished, InertiaMode, Prepared, Rig, Scenario, SimParams, Surface};

/// The formats a simulated run is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogFormat {
    /// MCAP, with JSON, ROS 2 CDR or protobuf messages.
    Mcap,
    /// CSV, one row per sample.
    Csv,
    /// ASAM MDF 4.10.
    Mf4,
}

impl LogFormat {
    /// The format an output's extension names (`.mcap`, `.csv`, `.mf4`, in any case).
    pub fn of_path(path: &Path) -> Result<LogFormat> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("mcap") => Ok(LogFormat::Mcap),
            Some("csv") => Ok(LogFormat::Csv),
            Some("mf4") => Ok(LogFormat::Mf4),
            _ => Err(Error::usage(
                path.display().to_string(),
                "the output must end in .mcap, .csv or .mf4",
            )),
        }
    }
}

/// How an MCAP output is written; a CSV or MDF4 output takes neither.
#[derive(Debug, Clone, Copy)]
pub struct LogOptions {
    /// The message encoding; `None`: JSON for a stop, CDR for a drive cycle.
    pub encoding: Option<MessageEncoding>,
    /// The chunk compression.
    pub compression: ChunkCompression,
}

impl Default for LogOptions {
    fn default() -> Self {
        LogOptions {
            encoding: None,
            compression: McapOptions::default().compression,
        }
    }
}

/// Check that `options` suit the output `path` before anything is simulated: its format, and a
/// message encoding only for MCAP (`--encoding` in the error).
pub fn check_output(path: &Path, options: &LogOptions) -> Result<LogFormat> {
    let format = LogFormat::of_path(path)?;
    if format != LogFormat::Mcap && options.encoding.is_some_and(|e| e != MessageEncoding::Json) {
        let name = if format == LogFormat::Csv {
            "a CSV"
        } else {
            "an MDF4 log"
        };
        return Err(Error::usage(
            "--encoding",
            format!("a message encoding is for an MCAP output (.mcap); {name} has none"),
        ));
    }
    Ok(format)
}

/// Which rig a simulation drives, as `--rig` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RigKind {
    /// The road vehicle on the proving ground.
    Road,
    /// The four-wheel double-drum bench, with its inertia emulation.
    Bench,
    /// One wheel on its drum pair, at an equivalent peak adhesion μ'.
    Quarter,
}

/// A simulation as `brakeval simulate` and the Python package's `simulate` ask for it, in their
/// units: what [`Request::setup`] checks and turns into the parameters and the scenario.
#[derive(Debug, Clone)]
pub struct Request<'a> {
    /// `--rig`.
    pub rig: RigKind,
    /// `--inertia` (the bench's).
    pub inertia: InertiaMode,
    /// `--surface`.
    pub surface: Surface,
    /// `--v0`, km/h.
    pub v0_kmh: f64,
    /// `--set-decel`, g.
    pub set_decel_g: Option<f64>,
    /// `--equivalent-mu` (the single-wheel test's).
    pub equivalent_mu: f64,
    /// `--cycle ftp75`: FTP-75, from the UDDS brakeval carries or from `cycle_file`.
    pub ftp75: bool,
    /// `--cycle-file`.
    pub cycle_file: Option<&'a Path>,
    /// `--seed`.
    pub seed: u64,
    /// `--rate`, Hz.
    pub rate_hz: f64,
    /// `--params`: the parameter overrides (TOML).
    pub params: Option<&'a Path>,
}

impl Request<'_> {
    /// The parameters and the scenario, every value checked (an error names its flag); the
    /// scenario's own checks are [`crate::sim::prepare`]'s.
    pub fn setup(&self) -> Result<(SimParams, Scenario)> {
        let params = match self.params {
            Some(path) => SimParams::load(path)?,
            None => SimParams::default(),
        };
        if let Some(g) = self.set_decel_g {
            // A deceleration in g is bounded by the friction that can give it.
            friction_bounded("--set-decel", g, || {
                format!("{g} g must be in (0, {MAX_FRICTION}]")
            })?;
        }
        let rig = match self.rig {
            RigKind::Road => Rig::Road,
            RigKind::Bench => Rig::Bench(self.inertia),
            RigKind::Quarter => Rig::Quarter {
                equivalent_mu: friction_bounded("--equivalent-mu", self.equivalent_mu, || {
                    format!(
                        "{} is not a friction coefficient in (0, {MAX_FRICTION}]",
                        self.equivalent_mu
                    )
                })?,
            },
        };
        let scenario = Scenario {
            rig,
            surface: self.surface,
            v0_kmh: self.v0_kmh,
            set_decel_g: self.set_decel_g,
            rate_hz: self.rate_hz,
            seed: self.seed,
            cycle: crate::sim::cycle::schedule(self.ftp75, self.cycle_file)?,
            ..Scenario::default()
        };
        Ok((params, scenario))
    }
}

/// Simulate `prepared` into the log `path`, written atomically (removed on an error); the
/// writing (encoding, compression) runs on a thread of its own beside the simulation.
/// `is_cycle` says whether it follows a drive cycle (for the default encoding).
pub fn write(
    path: &Path,
    prepared: Prepared<'_>,
    is_cycle: bool,
    options: &LogOptions,
) -> Result<Finished> {
    let format = check_output(path, options)?;
    let mut finished = None;
    match format {
        LogFormat::Mcap => {
            // A drive cycle's log is long: written as JSON it costs several times the simulation
            // (formatting and compressing the text), as CDR less than the simulation itself.
            let default_encoding = if is_cycle {
                MessageEncoding::Cdr
            } else {
                MessageEncoding::Json
            };
            let mcap = McapOptions {
                compression: options.compression,
                encoding: options.encoding.unwrap_or(default_encoding),
                ..Default::default()
            };
            crate::write::atomic_write_streamed(path, |w| {
                let mut sink = McapSink::new(w, mcap);
                finished = Some(with_writer_thread(&mut sink, |rows| prepared.run(rows))?);
                Ok(())
            })?
        }
        LogFormat::Mf4 => {
            // The groups' records wait in temporary files beside the output until the end, when
            // the data blocks' lengths are known (crate::ingest::mdf4::write).
            let scratch = crate::ingest::mdf4::write::scratch_dir_of(path);
            crate::write::atomic_write_streamed(path, |w| {
                let mut sink = Mdf4Sink::new(w, &scratch);
                finished = Some(with_writer_thread(&mut sink, |rows| prepared.run(rows))?);
                Ok(())
            })?
        }
        LogFormat::Csv => crate::write::atomic_write_streamed(path, |w| {
            let mut sink = CsvSink::new(w);
            finished = Some(with_writer_thread(&mut sink, |rows| prepared.run(rows))?);
            Ok(())
        })?,
    }
    finished
        .ok_or_else(|| Error::output(path.display().to_string(), "the simulation wrote nothing"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_extension_names_the_format_in_any_case() {
        assert_eq!(
            LogFormat::of_path(Path::new("a.MCAP")).unwrap(),
            LogFormat::Mcap
        );
        assert_eq!(
            LogFormat::of_path(Path::new("dir/a.csv")).unwrap(),
            LogFormat::Csv
        );
        assert_eq!(
            LogFormat::of_path(Path::new("a.Mf4")).unwrap(),
            LogFormat::Mf4
        );
        let err = LogFormat::of_path(Path::new("a.parquet")).unwrap_err();
        assert_eq!(err.subject, "a.parquet");
        assert!(err.message.contains(".mcap, .csv or .mf4"), "{err}");
        assert!(LogFormat::of_path(Path::new("mcap")).is_err());
    }

    #[test]
    fn a_message_encoding_is_for_mcap_only() {
        let cdr = LogOptions {
            encoding: Some(MessageEncoding::Cdr),
            ..LogOptions::default()
        };
        assert_eq!(
            check_output(Path::new("a.mcap"), &cdr).unwrap(),
            LogFormat::Mcap
        );
        for (path, name) in [("a.csv", "a CSV"), ("a.mf4", "an MDF4 log")] {
            let err = check_output(Path::new(path), &cdr).unwrap_err();
            assert_eq!(err.subject, "--encoding");
            assert!(err.message.ends_with(&format!("{name} has none")), "{err}");
        }
        // JSON, the default, is no choice to refuse.
        let json = LogOptions {
            encoding: Some(MessageEncoding::Json),
            ..LogOptions::default()
        };
        assert_eq!(
            check_output(Path::new("a.csv"), &json).unwrap(),
            LogFormat::Csv
        );
    }
}
