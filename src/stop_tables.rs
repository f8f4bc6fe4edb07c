//! The metrics as typed tables, through polars: the stops and the brake events, written as
//! Parquet and read back. Typed columns, units in the column names (those of the CSV tables),
//! nulls for what cannot be computed. One schema per kind of table, the same whatever the data,
//! so that the shards of a campaign written apart can be read as one table:
//!
//! - stops ([`stops_frame`]): `file`, `stop`, `source`, `condition`, `onset`, `slip_wheel`, every
//!   figure, each wheel's slip, the uncertainties (`u_`), `notes`, and the run's metadata as a
//!   JSON object in `metadata` (its keys differ from log to log);
//! - brake events ([`events_frame`]): the columns of their CSV table.
//!
//! A stops table written in row groups ([`StopWriter`]) streams: each group is written as it is
//! made. (Summaries and difference tables: `export::parquet`.)

use std::collections::BTreeMap;
use std::io::Write;

use polars::prelude::*;

use crate::error::{Error, Result};
use crate::metrics::figure::FIGURES;
use crate::metrics::{condition_of, event_condition, EventMetrics, StopMetrics};
use crate::run::Wheel;

/// A text column.
pub fn text(name: &str, values: Vec<Option<String>>) -> Column {
    Column::new(name.into(), values)
}

/// A number column (non-finite values as nulls).
pub fn number(name: &str, values: Vec<Option<f64>>) -> Column {
    Column::new(
        name.into(),
        values
            .into_iter()
            .map(|v| v.filter(|v| v.is_finite()))
            .collect::<Vec<_>>(),
    )
}

/// A count column.
pub fn count(name: &str, values: Vec<u32>) -> Column {
    Column::new(name.into(), values)
}

/// A stop's or event's notes in one cell, `key: text | key: text`.
pub fn notes(
    notes: &BTreeMap<String, String>,
    voided: &BTreeMap<String, Vec<String>>,
) -> Option<String> {
    let mut cells = crate::metrics::notes::voided_lines(voided);
    cells.extend(notes.iter().map(|(k, v)| format!("{k}: {v}")));
    (!cells.is_empty()).then(|| cells.join(" | "))
}

/// Columns of one length as a table.
pub fn frame(height: usize, columns: Vec<Column>) -> DataFrame {
    DataFrame::new(height, columns).expect("columns of one length")
}

/// The stops as a table; `metadata` gives each stop's run metadata (by the stop's file).
pub fn stops_frame(
    stops: &[StopMetrics],
    metadata: &BTreeMap<String, BTreeMap<String, String>>,
) -> DataFrame {
    let n = stops.len();
    let mut columns = vec![
        text("file", stops.iter().map(|s| Some(s.file.clone())).collect()),
        count("stop", stops.iter().map(|s| s.stop as u32).collect()),
        text(
            "source",
            stops.iter().map(|s| Some(s.source.to_string())).collect(),
        ),
        text(
            "condition",
            stops.iter().map(|s| Some(condition_of(s))).collect(),
        ),
        text(
            "onset",
            stops.iter().map(|s| Some(s.onset.to_string())).collect(),
        ),
        text(
            "slip_wheel",
            stops
                .iter()
                .map(|s| Some(s.slip_wheel.to_string()))
                .collect(),
        ),
    ];
    columns.extend(
        FIGURES
            .iter()
            .map(|f| number(f.key, stops.iter().map(|s| (f.value)(s)).collect())),
    );
    for w in Wheel::ALL {
        let slip = |s: &StopMetrics| s.wheels.get(&w).copied().flatten();
        columns.push(number(
            &format!("slip_rms_pct_{w}"),
            stops
                .iter()
                .map(|s| slip(s).map(|f| f.slip_rms_pct))
                .collect(),
        ));
        columns.push(number(
            &format!("slip_optimal_pct_{w}"),
            stops
                .iter()
                .map(|s| slip(s).map(|f| f.slip_optimal_pct))
                .collect(),
        ));
    }
    columns.extend(FIGURES.iter().filter(|f| f.u).map(|f| {
        number(
            &f.u_column(),
            stops.iter().map(|s| f.uncertainty(s)).collect(),
        )
    }));
    for w in Wheel::ALL {
        for figure in ["slip_rms_pct", "slip_optimal_pct"] {
            let key = format!("wheels.{w}.{figure}");
            columns.push(number(
                &format!("u_{figure}_{w}"),
                stops
                    .iter()
                    .map(|s| s.uncertainty.get(&key).copied())
                    .collect(),
            ));
        }
    }
    columns.push(text(
        "notes",
        stops.iter().map(|s| notes(&s.notes, &s.voided)).collect(),
    ));
    columns.push(text(
        "metadata",
        stops
            .iter()
            .map(|s| {
                metadata
                    .get(&s.file)
                    .filter(|m| !m.is_empty())
                    .map(|m| serde_json::to_string(m).expect("text serialises"))
            })
            .collect(),
    ));
    frame(n, columns)
}

/// The brake events as a table.
pub fn events_frame(events: &[EventMetrics]) -> DataFrame {
    let n = events.len();
    let f = |get: fn(&EventMetrics) -> Option<f64>| events.iter().map(get).collect::<Vec<_>>();
    let columns = vec![
        text(
            "file",
            events.iter().map(|e| Some(e.file.clone())).collect(),
        ),
        count("event", events.iter().map(|e| e.event as u32).collect()),
        text(
            "condition",
            events.iter().map(|e| Some(event_condition(e))).collect(),
        ),
        text(
            "source",
            events.iter().map(|e| Some(e.source.to_string())).collect(),
        ),
        text(
            "onset",
            events.iter().map(|e| Some(e.onset.to_string())).collect(),
        ),
        number("onset_uncertainty_s", f(|e| Some(e.onset_uncertainty_s))),
        number("t0_s", f(|e| Some(e.t0_s))),
        number("t_release_s", f(|e| Some(e.t_release_s))),
        number(
            "release_uncertainty_s",
            f(|e| Some(e.release_uncertainty_s)),
        ),
        number("v0_kmh", f(|e| e.v0_kmh)),
        number("v_release_kmh", f(|e| e.v_release_kmh)),
        number("duration_s", f(|e| e.duration_s)),
        number("distance_m", f(|e| e.distance_m)),
        number("mean_decel_mps2", f(|e| e.mean_decel_mps2)),
        number("energy_j_per_kg", f(|e| e.energy_j_per_kg)),
        text(
            "notes",
            events.iter().map(|e| notes(&e.notes, &e.voided)).collect(),
        ),
    ];
    frame(n, columns)
}

fn io_error(e: PolarsError) -> std::io::Error {
    std::io::Error::other(e.to_string())
}
/// A run's samples as a table: `time_s`, then each signal by its canonical name (in SI units,
/// `speed_mps`), then the channels outside the canonical set by their own names; one row per
/// sample of the common time base, as the metrics see it (a gap in a channel bridged on it).
pub fn run_frame(run: &crate::run::Run) -> DataFrame {
    let column =
        |name: &str, values: &[f64]| number(name, values.iter().map(|&v| Some(v)).collect());
    let mut columns = vec![column("time_s", &run.time_s)];
    columns.extend(
        run.signals
            .iter()
            .map(|(signal, values)| column(&signal.canonical(), values)),
    );
    columns.extend(run.extra.iter().map(|(name, values)| column(name, values)));
    frame(run.time_s.len(), columns)
}

/// Write one table to `w` as Parquet (zstd compressed, one row group per 64 Ki rows).
pub fn write_frame(mut df: DataFrame, w: &mut dyn Write) -> std::io::Result<()> {
    ParquetWriter::new(w)
        .with_compression(ParquetCompression::Zstd(None))
        .finish(&mut df)
        .map(|_| ())
        .map_err(io_error)
}

/// Write one table to `path` as Parquet, atomically.
pub fn write_file(df: DataFrame, path: &std::path::Path) -> Result<()> {
    crate::write::atomic_write(path, |w| write_frame(df, w))
}

/// A stops table written a row group at a time: each [`StopWriter::write`] is a row group,
/// written as it comes, so that a campaign's table never has to be held whole.
pub struct StopWriter<'w> {
    writer: polars::io::parquet::write::BatchedWriter<&'w mut dyn Write>,
    rows: usize,
}

impl<'w> StopWriter<'w> {
    /// A writer of the stops table (its schema: that of [`stops_frame`]) into `w`.
    pub fn new(w: &'w mut dyn Write) -> std::io::Result<StopWriter<'w>> {
        let schema = stops_frame(&[], &BTreeMap::new()).schema().as_ref().clone();
        let writer = ParquetWriter::new(w)
            .with_compression(ParquetCompression::Zstd(None))
            .batched(&schema)
            .map_err(io_error)?;
        Ok(StopWriter { writer, rows: 0 })
    }

    /// Write these stops as one row group (none when there are no stops).
    pub fn write(
        &mut self,
        stops: &[StopMetrics],
        metadata: &BTreeMap<String, BTreeMap<String, String>>,
    ) -> std::io::Result<()> {
        if stops.is_empty() {
            return Ok(());
        }
        self.rows += stops.len();
        self.writer
            .write_batch(&stops_frame(stops, metadata))
            .map_err(io_error)
    }

    /// Finish the file (its footer); the number of stops written.
    pub fn finish(self) -> std::io::Result<usize> {
        self.writer.finish().map_err(io_error)?;
        Ok(self.rows)
    }
}

/// Read a Parquet file into a table.
pub fn read_file(path: &std::path::Path) -> Result<DataFrame> {
    let label = path.display().to_string();
    let file = std::fs::File::open(path)
        .map_err(|e| Error::input(&label, format!("cannot open: {e}")).caused_by(e))?;
    ParquetReader::new(file)
        .finish()
        .map_err(|e| Error::input(&label, format!("not a readable Parquet file: {e}")))
}

/// Whether a file is Parquet (its first bytes are the magic `PAR1`).
pub fn is_parquet(head: &[u8]) -> bool {
    head.starts_with(b"PAR1")
}

/// Read a stops table (a shard of a campaign) and check it has the schema brakeval writes: a
/// column missing, of another type, or not brakeval's is an error naming the file and the column.
pub fn read_stops(path: &std::path::Path) -> Result<DataFrame> {
    let label = path.display().to_string();
    let df = read_file(path)?;
    let expected = stops_frame(&[], &BTreeMap::new());
    for want in expected.columns() {
        match df.column(want.name()) {
            Err(_) => {
                return Err(Error::input(&label, format!(
                    "column {} is missing: not a stops table as `brakeval metrics --format parquet` writes it, or one of another version (the shards of a campaign must share one schema)",
                    want.name()
                )))
            }
            Ok(have) if have.dtype() != want.dtype() => {
                return Err(Error::input(&label, format!("column {} is {} where a stops table has {}: the shards of a campaign must share one schema", want.name(), have.dtype(), want.dtype())))
            }
            Ok(_) => {}
        }
    }
    if let Some(extra) = df
        .get_column_names()
        .into_iter()
        .find(|name| expected.column(name.as_str()).is_err())
    {
        return Err(Error::input(&label, format!("column {extra} is not one of a stops table's: the shards of a campaign must share one schema")));
    }
    Ok(df)
}
