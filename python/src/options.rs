//! The keyword options of the Python functions, by the command line's names (`stop_speed` for
//! `--stop-speed`), turned into the library's [`Flags`], which check themselves as they do for
//! the command line.

use std::path::PathBuf;

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use brakeval::evaluate::Flags;
use brakeval::metrics_config::{DecelSource, WheelChoice};

/// The options of reading and measuring logs, as Python names them, with the value each takes.
pub const EVAL_OPTIONS: [(&str, &str); 17] = [
    ("map", "a mapping file (TOML) path"),
    ("mu", "a number"),
    ("wheel", "'mean', 'fl', 'fr', 'rl' or 'rr'"),
    ("stop_speed", "a number, km/h"),
    ("release_speed", "a number, km/h"),
    ("decel_events", "a number, m/s²"),
    ("v_nom", "a number, km/h"),
    ("start_speed", "a number, km/h"),
    ("mfdd_window", "a pair of fractions (from, to)"),
    ("pedal_threshold", "a number, N"),
    ("pressure_threshold", "a number, bar"),
    ("decel_window", "a number, s"),
    ("decel_source", "'speed' or 'accel'"),
    ("max_gap", "a number, s"),
    ("max_gap_error", "a number, %"),
    ("repair_time", "True or False"),
    ("memory_limit", "a whole number, MiB"),
];

fn wrong_type(key: &str) -> PyErr {
    let what = EVAL_OPTIONS
        .iter()
        .find(|(k, _)| *k == key)
        .map_or("", |(_, what)| *what);
    PyTypeError::new_err(format!("{key}: expected {what}"))
}

/// The options in `options` (the keyword arguments; `None` values are left at their default),
/// over the command line's defaults. An unknown name is a `TypeError` naming the ones there are.
pub fn flags(options: Option<&Bound<'_, PyDict>>) -> PyResult<Flags> {
    let mut flags = Flags::default();
    let Some(options) = options else {
        return Ok(flags);
    };
    for (key, value) in options.iter() {
        let key: String = key.extract()?;
        if value.is_none() && EVAL_OPTIONS.iter().any(|(k, _)| *k == key) {
            continue;
        }
        let number = || value.extract::<f64>().map_err(|_| wrong_type(&key));
        match key.as_str() {
            "map" => flags.map = Some(value.extract::<PathBuf>().map_err(|_| wrong_type(&key))?),
            "mu" => flags.mu = Some(number()?),
            "wheel" => {
                let name: String = value.extract().map_err(|_| wrong_type(&key))?;
                flags.wheel = name
                    .parse::<WheelChoice>()
                    .map_err(|m| brakeval_usage(options.py(), &key, &m))?;
            }
            "stop_speed" => flags.stop_speed_kmh = number()?,
            "release_speed" => flags.release_speed_kmh = number()?,
            "decel_events" => flags.decel_events_mps2 = Some(number()?),
            "v_nom" => flags.v_nom_kmh = Some(number()?),
            "start_speed" => flags.start_speed_kmh = Some(number()?),
            "mfdd_window" => {
                flags.mfdd_window = value
                    .extract::<(f64, f64)>()
                    .map_err(|_| wrong_type(&key))?
            }
            "pedal_threshold" => flags.pedal_threshold_n = number()?,
            "pressure_threshold" => flags.pressure_threshold_bar = number()?,
            "decel_window" => flags.decel_window_s = Some(number()?),
            "decel_source" => {
                let name: String = value.extract().map_err(|_| wrong_type(&key))?;
                flags.decel_source = match name.as_str() {
                    "speed" => DecelSource::Speed,
                    "accel" => DecelSource::Accel,
                    _ => {
                        return Err(brakeval_usage(
                            options.py(),
                            &key,
                            &format!("`{name}` is not speed or accel"),
                        ))
                    }
                };
            }
            "max_gap" => flags.max_gap_s = number()?,
            "max_gap_error" => flags.max_gap_error_pct = number()?,
            "repair_time" => flags.repair_time = value.extract().map_err(|_| wrong_type(&key))?,
            "memory_limit" => {
                flags.memory_limit_mib = Some(value.extract().map_err(|_| wrong_type(&key))?)
            }
            _ => {
                let names: Vec<&str> = EVAL_OPTIONS.iter().map(|(k, _)| *k).collect();
                return Err(PyTypeError::new_err(format!(
                    "unknown option {key:?}; the options of reading and measuring logs are {}",
                    names.join(", ")
                )));
            }
        }
    }
    Ok(flags)
}

/// A usage error about the option `key`, raised as the library's errors are.
fn brakeval_usage(py: Python<'_>, key: &str, message: &str) -> PyErr {
    crate::errors::to_py(py, &brakeval::Error::usage(key, message), &[])
}
