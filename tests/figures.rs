//! The figures of a stop are described once (`brakeval::metrics::figure`): the tables, the CSV
//! columns and the golden checks are derived from that list, and a stop's figures read back
//! from JSON as the same values.

use brakeval::analysis::check;
use brakeval::export::{exporter, Format};
use brakeval::metrics::figure::{paper_figures, FIGURES};
use brakeval::metrics::{self, StopMetrics};
use brakeval::sim::{simulate, InertiaMode, Rig, Scenario, SimParams, Surface};
use brakeval::MetricsConfig;

/// A stop on the road and one on the bench, with every figure there is.
fn stops() -> Vec<StopMetrics> {
    let mut out = Vec::new();
    for (rig, condition) in [(Rig::Road, "road"), (Rig::Bench(InertiaMode::Em), "bench")] {
        let scenario = Scenario {
            rig,
            surface: Surface::High,
            rate_hz: 500.0,
            ..Scenario::default()
        };
        let run = simulate(&SimParams::default(), &scenario).unwrap().run;
        let mut stops = metrics::compute(&run, &MetricsConfig::default()).unwrap();
        stops
            .iter_mut()
            .for_each(|s| s.condition = Some(condition.to_string()));
        out.extend(stops);
    }
    out
}

#[test]
fn the_golden_check_reads_a_stop_as_its_csv_row_says() {
    let stops = stops();
    let csv = exporter(Format::Csv).render(&stops);
    let from_csv = check::parse_table(&csv, "csv").unwrap();
    let direct = check::table_of(&stops, "stops").unwrap();
    assert_eq!(direct, from_csv);
    // Every figure is a column of both, and there is something in it.
    for f in FIGURES {
        assert!(
            direct[0].1.contains_key(f.key),
            "{} is not in the table",
            f.key
        );
    }
    assert!(direct
        .iter()
        .all(|(_, v)| v["braking_distance_m"].is_some() && v["slip_rms_pct_fl"].is_some()));
}

#[test]
fn the_csv_header_begins_with_the_paper_columns_and_names_every_figure() {
    let csv = exporter(Format::Csv).render(&stops());
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let paper: Vec<&str> = std::iter::once("condition")
        .chain(paper_figures().iter().map(|f| f.key))
        .collect();
    assert_eq!(header[..paper.len()], paper[..]);
    for f in FIGURES {
        assert_eq!(
            header.iter().filter(|h| **h == f.key).count(),
            1,
            "{}",
            f.key
        );
    }
}

#[test]
fn a_stop_reads_back_from_its_json_as_the_same_values() {
    for stop in stops() {
        let json = serde_json::to_string(&stop).unwrap();
        let back: StopMetrics = serde_json::from_str(&json).unwrap();
        assert_eq!(back, stop);
        // The enums are written as the names the documents use.
        let value: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert!(
            matches!(value["source"].as_str(), Some("road" | "bench")),
            "{json}"
        );
        assert_eq!(value["slip_wheel"], "mean");
        assert!(value["wheels"].get("fl").is_some(), "{json}");
    }
}

#[test]
fn every_figure_is_read_from_its_own_field() {
    let stop = &stops()[0];
    let json: serde_json::Value = serde_json::to_value(stop).unwrap();
    for f in FIGURES {
        assert_eq!((f.value)(stop), json[f.key].as_f64(), "{}", f.key);
    }
}
