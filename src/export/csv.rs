//! One row per stop. The first columns are those of the paper's tables
//! (`condition,braking_time_s,braking_distance_m,mfdd_mps2,adhesion_utilization,slip_rms_pct,slip_optimal_pct`),
//! so a metrics table lines up with them; everything else follows, then the standard
//! uncertainties (`u_` and the figure's column), then the notes. Blank cells are nulls.
//!
//! Brake events are not rows of that table, which `compare` and `check` read back as stops: they
//! have a table of their own ([`render_events`], `metrics --events-csv FILE`), whose header begins
//! with `file,event,` so that it is never taken for a metrics table.

use super::Exporter;
use crate::metrics::figure::{FIGURES, PAPER_FIGURE_COUNT};
use crate::metrics::{condition_of, event_condition, Evaluation, EventMetrics};
use crate::run::Wheel;

/// One row per stop, the paper's columns first; brake events are left out (they have [`render_events`]).
pub struct CsvExporter;

/// The text columns between the paper's figures and the others.
const TEXT_COLUMNS: [&str; 4] = ["file", "stop", "source", "onset"];

fn cell(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => v.to_string(),
        _ => String::new(),
    }
}

impl Exporter for CsvExporter {
    fn render_evaluation(&self, evaluation: &Evaluation) -> String {
        let stops = &evaluation.stops;
        let (paper, rest) = FIGURES.split_at(PAPER_FIGURE_COUNT);
        let mut header: Vec<String> = std::iter::once("condition")
            .chain(paper.iter().map(|f| f.key))
            .map(String::from)
            .collect();
        header.extend(TEXT_COLUMNS.map(String::from));
        header.extend(rest.iter().map(|f| f.key.to_string()));
        header.push("slip_wheel".into());
        for w in Wheel::ALL {
            header.push(format!("slip_rms_pct_{w}"));
            header.push(format!("slip_optimal_pct_{w}"));
        }
        header.extend(FIGURES.iter().filter(|f| f.u).map(|f| f.u_column()));
        for w in Wheel::ALL {
            header.push(format!("u_slip_rms_pct_{w}"));
            header.push(format!("u_slip_optimal_pct_{w}"));
        }
        header.push("notes".into());

        let mut writer = ::csv::Writer::from_writer(Vec::new());
        writer.write_record(&header).expect("writing to memory");
        for s in stops {
            let mut row = vec![condition_of(s)];
            row.extend(paper.iter().map(|f| cell((f.value)(s))));
            row.extend([
                s.file.clone(),
                s.stop.to_string(),
                s.source.to_string(),
                s.onset.to_string(),
            ]);
            row.extend(rest.iter().map(|f| cell((f.value)(s))));
            row.push(s.slip_wheel.to_string());
            for w in Wheel::ALL {
                let f = s.wheels.get(&w).copied().flatten();
                row.push(cell(f.map(|f| f.slip_rms_pct)));
                row.push(cell(f.map(|f| f.slip_optimal_pct)));
            }
            row.extend(
                FIGURES
                    .iter()
                    .filter(|f| f.u)
                    .map(|f| cell(f.uncertainty(s))),
            );
            for w in Wheel::ALL {
                row.push(cell(
                    s.uncertainty
                        .get(&format!("wheels.{w}.slip_rms_pct"))
                        .copied(),
                ));
                row.push(cell(
                    s.uncertainty
                        .get(&format!("wheels.{w}.slip_optimal_pct"))
                        .copied(),
                ));
            }
            row.push(crate::stop_tables::notes(&s.notes, &s.voided).unwrap_or_default());
            writer.write_record(&row).expect("writing to memory");
        }
        String::from_utf8(writer.into_inner().expect("flushing to memory"))
            .expect("CSV of UTF-8 fields")
    }
}

/// The header of the brake-event table.
pub const EVENT_COLUMNS: [&str; 16] = [
    "file",
    "event",
    "condition",
    "source",
    "onset",
    "onset_uncertainty_s",
    "t0_s",
    "t_release_s",
    "release_uncertainty_s",
    "v0_kmh",
    "v_release_kmh",
    "duration_s",
    "distance_m",
    "mean_decel_mps2",
    "energy_j_per_kg",
    "notes",
];

/// One row per brake event (header only when there is none).
pub fn render_events(events: &[EventMetrics]) -> String {
    let mut writer = ::csv::Writer::from_writer(Vec::new());
    writer
        .write_record(EVENT_COLUMNS)
        .expect("writing to memory");
    for e in events {
        let row = [
            e.file.clone(),
            e.event.to_string(),
            event_condition(e),
            e.source.to_string(),
            e.onset.to_string(),
            e.onset_uncertainty_s.to_string(),
            e.t0_s.to_string(),
            e.t_release_s.to_string(),
            e.release_uncertainty_s.to_string(),
            cell(e.v0_kmh),
            cell(e.v_release_kmh),
            cell(e.duration_s),
            cell(e.distance_m),
            cell(e.mean_decel_mps2),
            cell(e.energy_j_per_kg),
            crate::stop_tables::notes(&e.notes, &e.voided).unwrap_or_default(),
        ];
        writer.write_record(&row).expect("writing to memory");
    }
    String::from_utf8(writer.into_inner().expect("flushing to memory"))
        .expect("CSV of UTF-8 fields")
}
