//! `brakeval._native`: the library's functions for the Python package (python/brakeval/), which
//! gives them their signatures, type hints and docstrings. Each reads and measures logs with the
//! GIL released, and hands back what the command line's outputs hold: tables as Parquet bytes
//! (the same tables `--format parquet` writes, read into Arrow without a copy per row), documents
//! as the JSON the command line prints. Errors are raised as `brakeval.BrakevalError`.

mod errors;
mod options;

use std::collections::BTreeMap;
use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use brakeval::analysis::comparison::{self, Files, SideOptions};
use brakeval::analysis::inputs;
use brakeval::analysis::judge::{self as judging, procedure::Procedure, JudgeOptions};
use brakeval::error::Error;
use brakeval::export::{differences, exporter, judgement, Format};
use brakeval::metrics::{EventMetrics, StopMetrics, WithoutBraking};
use brakeval::stop_tables;

use errors::{raise, to_py};

/// An error as Python's side takes it apart: kind, file (or option), message.
type ErrorRow = (String, String, String);

fn rows(errors: &[Error]) -> Vec<ErrorRow> {
    errors.iter().map(errors::row).collect()
}

/// A table as Parquet bytes, made by `write` (the GIL released).
fn parquet_bytes(
    py: Python<'_>,
    write: impl FnOnce(&mut Vec<u8>) -> std::io::Result<()> + Send,
) -> PyResult<Py<PyBytes>> {
    let mut bytes = Vec::new();
    py.detach(|| write(&mut bytes))
        .map_err(|e| to_py(py, &Error::output("table", e.to_string()), &[]))?;
    Ok(PyBytes::new(py, &bytes).unbind())
}

/// One log read and measured: the JSON `brakeval metrics --format json` prints for it.
#[pyfunction]
#[pyo3(signature = (path, options=None))]
fn evaluate(
    py: Python<'_>,
    path: PathBuf,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let settings = raise(py, options::flags(options)?.options())?;
    let json = py.detach(|| {
        brakeval::evaluate(&path, &settings)
            .map(|e| exporter(Format::Json).render_evaluation(&e.evaluation))
    });
    raise(py, json)
}

/// Many logs measured: their stops and events, what could not be read, and the logs without
/// braking; the tables are built from it on demand.
#[pyclass(frozen, module = "brakeval._native")]
struct Measured {
    stops: Vec<StopMetrics>,
    events: Vec<EventMetrics>,
    metadata: BTreeMap<String, BTreeMap<String, String>>,
    without_braking: Vec<WithoutBraking>,
    errors: Vec<Error>,
    logs: usize,
}

#[pymethods]
impl Measured {
    /// The stops table as Parquet bytes: the table `brakeval metrics --format parquet` writes.
    fn stops_parquet(&self, py: Python<'_>) -> PyResult<Py<PyBytes>> {
        parquet_bytes(py, |bytes| {
            stop_tables::write_frame(stop_tables::stops_frame(&self.stops, &self.metadata), bytes)
        })
    }

    /// The brake events table as Parquet bytes: what `--events-parquet` writes.
    fn events_parquet(&self, py: Python<'_>) -> PyResult<Py<PyBytes>> {
        parquet_bytes(py, |bytes| {
            stop_tables::write_frame(stop_tables::events_frame(&self.events), bytes)
        })
    }

    /// Write the stops table to `path` as Parquet, atomically: a campaign's shard.
    fn write_stops(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let written = py.detach(|| {
            stop_tables::write_file(stop_tables::stops_frame(&self.stops, &self.metadata), &path)
        });
        raise(py, written)
    }

    /// The inputs that could not be read: (kind, file, message) each, in input order.
    #[getter]
    fn errors(&self) -> Vec<ErrorRow> {
        rows(&self.errors)
    }

    /// The logs in which no brake application was found: (file, why) each.
    #[getter]
    fn without_braking(&self) -> Vec<(String, String)> {
        self.without_braking
            .iter()
            .map(|w| (w.file.clone(), w.note.clone()))
            .collect()
    }

    /// The number of stops.
    #[getter]
    fn stop_count(&self) -> usize {
        self.stops.len()
    }

    /// The number of logs read.
    #[getter]
    fn log_count(&self) -> usize {
        self.logs
    }
}

/// Read and measure the logs `paths` (and the manifest's), in parallel, as `brakeval metrics`.
#[pyfunction]
#[pyo3(signature = (paths, manifest=None, options=None))]
fn measure(
    py: Python<'_>,
    paths: Vec<PathBuf>,
    manifest: Option<PathBuf>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Measured> {
    let settings = raise(py, options::flags(options)?.options())?;
    let resolved = py.detach(|| inputs::resolve(&paths, manifest.as_deref()));
    let inputs::Resolved { files, mut errors } = raise(py, resolved)?;
    let results = py.detach(|| {
        brakeval::batch::map(&files, &brakeval::batch::no_progress, |path| {
            brakeval::evaluate(path, &settings)
        })
    });
    let mut measured = Measured {
        stops: Vec::new(),
        events: Vec::new(),
        metadata: BTreeMap::new(),
        without_braking: Vec::new(),
        errors: Vec::new(),
        logs: 0,
    };
    for result in results {
        match result {
            Ok(evaluated) => {
                measured.logs += 1;
                measured
                    .metadata
                    .insert(evaluated.run.label, evaluated.run.meta.tags);
                let e = evaluated.evaluation;
                measured.stops.extend(e.stops);
                measured.events.extend(e.events);
                measured.without_braking.extend(e.without_braking);
            }
            Err(e) => errors.push(e),
        }
    }
    measured.errors = errors;
    Ok(measured)
}

/// What `compare` hands back: the JSON document, the difference table as Parquet, the warnings
/// and the files that could not be read.
type ComparedSides = (String, Py<PyBytes>, Vec<String>, Vec<ErrorRow>);

/// Bench against road: the JSON `brakeval compare --format json` prints, the difference table
/// `--format parquet` writes (Parquet bytes), the warnings, and the
/// files of a campaign that could not be read. `pair` says that `bench` and `road` are one file
/// each, compared as `brakeval compare BENCH ROAD`; otherwise they are `--bench` and `--road`.
#[pyfunction]
#[pyo3(signature = (bench, road, pair, conditions, manifest, printed, bench_map, road_map, bench_mu, road_mu, options=None))]
#[allow(clippy::too_many_arguments)]
fn compare(
    py: Python<'_>,
    bench: Vec<PathBuf>,
    road: Vec<PathBuf>,
    pair: bool,
    conditions: Vec<String>,
    manifest: Option<PathBuf>,
    printed: Option<PathBuf>,
    bench_map: Option<PathBuf>,
    road_map: Option<PathBuf>,
    bench_mu: Option<f64>,
    road_mu: Option<f64>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<ComparedSides> {
    let flags = options::flags(options)?;
    let side_options = SideOptions {
        bench: raise(py, flags.side(bench_map.as_deref(), bench_mu, "--bench-mu"))?,
        road: raise(py, flags.side(road_map.as_deref(), road_mu, "--road-mu"))?,
        traces: false,
    };
    let files = match (&manifest, pair) {
        (Some(m), _) => raise(py, Files::manifest(m))?,
        (None, true) => match (bench.as_slice(), road.as_slice()) {
            ([bench], [road]) => Files::Pair {
                bench: bench.clone(),
                road: road.clone(),
            },
            _ => {
                let e = Error::usage("compare", "a pair is one bench file and one road file");
                return Err(to_py(py, &e, &[]));
            }
        },
        (None, false) => raise(py, Files::lists(&bench, &road, &conditions))?,
    };
    let (warnings, failed, compared) = py.detach(|| {
        let sides = comparison::read_sides(&files, &side_options, &brakeval::batch::no_progress);
        let compared = (|| {
            sides.ready()?;
            let compared = sides.compare()?;
            let printed = printed
                .as_deref()
                .map(brakeval::analysis::compare::read_table)
                .transpose()?;
            let audit = printed
                .as_ref()
                .map(|p| brakeval::analysis::compare::audit(&compared.differences, p, 0.01));
            let json = differences::render(
                Format::Json,
                &differences::Comparison {
                    differences: &compared.differences,
                    audit: audit.as_ref().map(|(n, cells)| (*n, cells.as_slice())),
                    repeats: compared.repeats.as_deref(),
                },
            );
            Ok((compared, json))
        })();
        (sides.warnings.clone(), sides.errors.clone(), compared)
    });
    // A comparison that cannot be made says why, with the files that could not be read.
    let (compared, json) = compared.map_err(|e| to_py(py, &e, &failed))?;
    let table = parquet_bytes(py, |bytes| {
        stop_tables::write_frame(
            brakeval::export::parquet::differences_frame(&compared.differences),
            bytes,
        )
    })?;
    Ok((json, table, warnings, rows(&failed)))
}

/// Repeated stops summarised by group: the table `brakeval summary --format parquet` writes, as
/// Parquet bytes, and the inputs that could not be read.
#[pyfunction]
#[pyo3(signature = (inputs_given, by, options=None))]
fn summary(
    py: Python<'_>,
    inputs_given: Vec<PathBuf>,
    by: Vec<String>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<(Py<PyBytes>, Vec<ErrorRow>)> {
    let settings = raise(py, options::flags(options)?.options())?;
    let summarised = py.detach(|| {
        let inputs::Resolved { files, mut errors } = inputs::resolve(&inputs_given, None)?;
        let summarised = inputs::summarise(&files, &by, &settings, &brakeval::batch::no_progress);
        errors.extend(summarised.errors);
        Ok((summarised.groups, errors))
    });
    let (groups, errors) = raise(py, summarised)?;
    // No stops to summarise: the unreadable inputs are why, if there are any (whatever
    // `on_error` says, there is no table to give).
    let groups = groups
        .and_then(|g| {
            if g.is_empty() {
                Err(errors
                    .first()
                    .cloned()
                    .unwrap_or_else(|| Error::usage("summary", inputs::NO_STOPS)))
            } else {
                Ok(g)
            }
        })
        .map_err(|e| to_py(py, &e, &errors))?;
    let table = parquet_bytes(py, |bytes| {
        stop_tables::write_frame(brakeval::export::parquet::summary_frame(&groups), bytes)
    })?;
    Ok((table, rows(&errors)))
}

/// A series held to a procedure: the JSON `brakeval judge --format json` prints, and the exit
/// status the command would give (0 pass, 1 fail or incomplete). `junit` also writes the JUnit
/// XML there.
#[pyfunction]
#[pyo3(signature = (procedure, logs, test, load, manifest, vmax, vehicle_width, vehicle_length, junit, options=None))]
#[allow(clippy::too_many_arguments)]
fn judge(
    py: Python<'_>,
    procedure: String,
    logs: Vec<PathBuf>,
    test: Option<String>,
    load: Option<String>,
    manifest: Option<PathBuf>,
    vmax: Option<f64>,
    vehicle_width: Option<f64>,
    vehicle_length: Option<f64>,
    junit: Option<PathBuf>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<(String, i32)> {
    let settings = raise(py, options::flags(options)?.options())?;
    let judged = py.detach(|| -> std::result::Result<(String, i32), Vec<Error>> {
        let one = |e: Error| vec![e];
        let procedure = Procedure::load(&procedure).map_err(one)?;
        let judge_options =
            JudgeOptions::checked(vmax, vehicle_width, vehicle_length).map_err(one)?;
        let assignments = judging::series(
            &procedure,
            &logs,
            test.as_deref(),
            load.as_deref(),
            manifest.as_deref(),
        )
        .map_err(one)?;
        let judgement = judging::judge_files(
            &procedure,
            &assignments,
            &settings,
            &judge_options,
            &brakeval::batch::no_progress,
        )?;
        if let Some(path) = &junit {
            brakeval::write::atomic_write_text(path, &judgement::junit(&judgement)).map_err(one)?;
        }
        Ok((judgement::json(&judgement), judgement.exit_code()))
    });
    // Several logs that could not be read: one error saying so, with each in `errors`.
    judged.map_err(|errors| {
        let rest = if errors.len() > 1 {
            errors.as_slice()
        } else {
            &[]
        };
        to_py(py, &judging::one_error(&errors), rest)
    })
}

/// A log's samples as a table (Parquet bytes): `time_s` and every signal, in SI units.
#[pyfunction]
#[pyo3(signature = (path, options=None))]
fn read(
    py: Python<'_>,
    path: PathBuf,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Py<PyBytes>> {
    let settings = raise(py, options::flags(options)?.options())?;
    let run = py.detach(|| brakeval::ingest::read_run(&path, &settings.ingest));
    let run = raise(py, run)?;
    parquet_bytes(py, |bytes| {
        stop_tables::write_frame(stop_tables::run_frame(&run), bytes)
    })
}

/// What a log holds, and the suggested mapping: the JSON `brakeval inspect --format json` prints.
#[pyfunction]
fn inspect(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    let json = py
        .detach(|| brakeval::inspect::inspect(&path).map(|i| brakeval::export::inspect::json(&i)));
    raise(py, json)
}

/// The options of reading and measuring logs, by their Python names: name → what it takes.
#[pyfunction]
fn option_names() -> Vec<(&'static str, &'static str)> {
    options::EVAL_OPTIONS.to_vec()
}

/// The shipped procedures and their tests: (procedure, title, [test ids]).
#[pyfunction]
fn procedures() -> Vec<(String, String, Vec<String>)> {
    Procedure::shipped()
        .into_iter()
        .map(|p| {
            let tests = p.tests.iter().map(|t| t.id.clone()).collect();
            (p.id, p.title, tests)
        })
        .collect()
}

mod simulate;

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Measured>()?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(measure, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(summary, m)?)?;
    m.add_function(wrap_pyfunction!(judge, m)?)?;
    m.add_function(wrap_pyfunction!(inspect, m)?)?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(option_names, m)?)?;
    m.add_function(wrap_pyfunction!(procedures, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
