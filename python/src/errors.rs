//! The library's errors raised in Python as `brakeval.BrakevalError` (python/brakeval/_errors.py),
//! which carries what the command line prints: the file (or option), the kind, and the message
//! with its channel and byte offset.

use pyo3::prelude::*;

use brakeval::error::{Error, ErrorKind};

/// The option a command-line flag is called in Python: `--stop-speed` is `stop_speed`.
fn python_name(subject: &str) -> String {
    if subject.starts_with("--") {
        subject.replace("--", "").replace('-', "_")
    } else {
        subject.to_string()
    }
}

fn kind_name(kind: &ErrorKind) -> &'static str {
    match kind {
        ErrorKind::Input => "input",
        ErrorKind::Usage => "usage",
        ErrorKind::Output => "output",
        _ => "input",
    }
}

/// An error as the Python side takes it apart: kind, file (or option), message.
pub fn row(e: &Error) -> (String, String, String) {
    (
        kind_name(&e.kind).to_string(),
        python_name(&e.subject),
        e.message.clone(),
    )
}

/// `error` as a `BrakevalError`, with `others` (further errors of the same call, such as the
/// other logs of a batch that could not be read) as its `errors`.
pub fn to_py(py: Python<'_>, error: &Error, others: &[Error]) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let class = py.import("brakeval._errors")?.getattr("BrakevalError")?;
        let rest: Vec<_> = others.iter().map(row).collect();
        let (kind, subject, message) = row(error);
        let value = class.call1((kind, subject, message, rest))?;
        Ok(PyErr::from_value(value))
    };
    build().unwrap_or_else(|e| e)
}

/// A library result in Python: its error raised as a `BrakevalError`.
pub fn raise<T>(py: Python<'_>, result: brakeval::Result<T>) -> PyResult<T> {
    result.map_err(|e| to_py(py, &e, &[]))
}
