//! `simulate`: one stop (or a drive cycle) of the simulator written as a log, as
//! `brakeval simulate` does, with its options by the command line's names and values.

use std::path::PathBuf;

use pyo3::prelude::*;

use brakeval::error::Error;
use brakeval::ingest::mcap::write::{ChunkCompression, MessageEncoding};
use brakeval::sim::log::{check_output, LogOptions, Request, RigKind};
use brakeval::sim::{self, InertiaMode, Scenario, SimParams, Surface};

use crate::errors::raise;

/// `value` as one of `names`' choices, or a usage error about `option` listing them.
fn choose<T: Copy>(option: &str, value: &str, names: &[(&str, T)]) -> brakeval::Result<T> {
    names
        .iter()
        .find(|(name, _)| *name == value)
        .map(|(_, choice)| *choice)
        .ok_or_else(|| {
            let names: Vec<&str> = names.iter().map(|(n, _)| *n).collect();
            Error::usage(
                format!("--{option}"),
                format!("`{value}` is not one of {}", names.join(", ")),
            )
        })
}

/// Simulate and write the log `output` (.mcap, .csv or .mf4); the simulator's warnings.
#[pyfunction]
#[pyo3(signature = (output, rig, inertia, surface, v0, set_decel, equivalent_mu, cycle, cycle_file, seed, rate, params, compression, encoding))]
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    py: Python<'_>,
    output: PathBuf,
    rig: &str,
    inertia: &str,
    surface: &str,
    v0: f64,
    set_decel: Option<f64>,
    equivalent_mu: f64,
    cycle: Option<&str>,
    cycle_file: Option<PathBuf>,
    seed: u64,
    rate: f64,
    params: Option<PathBuf>,
    compression: &str,
    encoding: Option<&str>,
) -> PyResult<Vec<String>> {
    let setup = || -> brakeval::Result<(SimParams, Scenario, LogOptions)> {
        let log_options = LogOptions {
            encoding: encoding
                .map(|e| {
                    choose(
                        "encoding",
                        e,
                        &[
                            ("json", MessageEncoding::Json),
                            ("cdr", MessageEncoding::Cdr),
                            ("protobuf", MessageEncoding::Protobuf),
                        ],
                    )
                })
                .transpose()?,
            compression: choose(
                "compression",
                compression,
                &[
                    ("zstd", ChunkCompression::Zstd),
                    ("lz4", ChunkCompression::Lz4),
                    ("none", ChunkCompression::None),
                ],
            )?,
        };
        check_output(&output, &log_options)?;
        let request = Request {
            rig: choose(
                "rig",
                rig,
                &[
                    ("road", RigKind::Road),
                    ("bench", RigKind::Bench),
                    ("quarter", RigKind::Quarter),
                ],
            )?,
            inertia: choose(
                "inertia",
                inertia,
                &[
                    ("mech", InertiaMode::Mech),
                    ("em", InertiaMode::Em),
                    ("coupled", InertiaMode::Coupled),
                ],
            )?,
            surface: choose(
                "surface",
                surface,
                &[
                    ("high", Surface::High),
                    ("low", Surface::Low),
                    ("split", Surface::Split),
                ],
            )?,
            v0_kmh: v0,
            set_decel_g: set_decel,
            equivalent_mu,
            ftp75: cycle
                .map(|c| choose("cycle", c, &[("ftp75", ())]))
                .transpose()?
                .is_some(),
            cycle_file: cycle_file.as_deref(),
            seed,
            rate_hz: rate,
            params: params.as_deref(),
        };
        let (params, scenario) = request.setup()?;
        Ok((params, scenario, log_options))
    };
    let (params, scenario, log_options) = raise(py, setup())?;
    let finished = py.detach(|| {
        // Every error of the scenario is found here, before the output is created.
        let prepared = sim::prepare(&params, &scenario).map_err(|m| Error::usage("simulate", m))?;
        sim::log::write(&output, prepared, scenario.cycle.is_some(), &log_options)
    });
    Ok(raise(py, finished)?.warnings)
}
