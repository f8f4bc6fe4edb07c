//! One row per stop. The first columns are those of the paper's tables
//! (`condition,braking_time_s,braking_distance_m,mfdd_mps2,adhesion_utilization,slip_rms_pct,slip_optimal_pct`),
//! so a metrics table lines up with them; everything else follows. Blank cells are nulls.
//!
//! Brake events are not rows of that table, which `compare` and `check` read back as stops: they
//! have a table of their own ([`render_events`], `metrics --events-csv FILE`), whose header begins
//! with `file,event,` so that it is never taken for a metrics table.

use super::Exporter;
use crate::metrics::{condition_of, event_condition, EventMetrics, Evaluation};
use crate::run::Wheel;

pub struct CsvExporter;

pub const PAPER_COLUMNS: [&str; 7] = [
    "condition",
    "braking_time_s",
    "braking_distance_m",
    "mfdd_mps2",
    "adhesion_utilization",
    "slip_rms_pct",
    "slip_optimal_pct",
];

fn cell(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => v.to_string(),
        _ => String::new(),
    }
}

impl Exporter for CsvExporter {
    fn render_evaluation(&self, evaluation: &Evaluation) -> String {
        let stops = &evaluation.stops;
        let mut header: Vec<String> = PAPER_COLUMNS.iter().map(|s| s.to_string()).collect();
        header.extend(
            [
                "file", "stop", "source", "onset", "onset_uncertainty_s", "t0_s", "t_end_s", "v0_kmh",
                "corrected_distance_m", "mean_decel_mps2", "peak_decel_mps2", "coordination_time_s", "z_al", "k",
                "slip_wheel",
            ]
            .map(String::from),
        );
        for w in Wheel::ALL {
            header.push(format!("slip_rms_pct_{w}"));
            header.push(format!("slip_optimal_pct_{w}"));
        }
        header.push("notes".into());

        let mut writer = ::csv::Writer::from_writer(Vec::new());
        writer.write_record(&header).expect("writing to memory");
        for s in stops {
            let mut row = vec![
                condition_of(s),
                cell(s.braking_time_s),
                cell(s.braking_distance_m),
                cell(s.mfdd_mps2),
                cell(s.adhesion_utilization),
                cell(s.slip_rms_pct),
                cell(s.slip_optimal_pct),
                s.file.clone(),
                s.stop.to_string(),
                s.source.to_string(),
                s.onset.to_string(),
                s.onset_uncertainty_s.to_string(),
                s.t0_s.to_string(),
                cell(s.t_end_s),
                cell(s.v0_kmh),
                cell(s.corrected_distance_m),
                cell(s.mean_decel_mps2),
                cell(s.peak_decel_mps2),
                cell(s.coordination_time_s),
                cell(s.z_al),
                cell(s.k),
                s.slip_wheel.to_string(),
            ];
            for w in Wheel::ALL {
                let f = s.wheels.get(w.name()).copied().flatten();
                row.push(cell(f.map(|f| f.slip_rms_pct)));
                row.push(cell(f.map(|f| f.slip_optimal_pct)));
            }
            row.push(s.notes.iter().map(|(k, v)| format!("{k}: {v}")).collect::<Vec<_>>().join(" | "));
            writer.write_record(&row).expect("writing to memory");
        }
        String::from_utf8(writer.into_inner().expect("flushing to memory")).expect("CSV of UTF-8 fields")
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
    writer.write_record(EVENT_COLUMNS).expect("writing to memory");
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
            e.notes.iter().map(|(k, v)| format!("{k}: {v}")).collect::<Vec<_>>().join(" | "),
        ];
        writer.write_record(&row).expect("writing to memory");
    }
    String::from_utf8(writer.into_inner().expect("flushing to memory")).expect("CSV of UTF-8 fields")
}
