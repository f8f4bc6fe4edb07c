//! The demo's tables (CSV, in the layout of the paper's tables), its report and the plots the
//! report shows.

use super::compare::{self as compare_report, report_table};
use super::{Block, Report, Table};
use crate::analysis::compare::ConditionFigures;
// The paper's own Tables 2 and 3, for the report's side-by-side view.
use crate::analysis::demo::{
    Demo, PaperCheck, CYCLE_PLOT_S, FIDELITY_LIMIT_PCT, PAPER_TABLE2, PAPER_TABLE3, SLIP_LIMIT_PCT,
    VERDICT_LOAD, VERDICT_PROCEDURE, VERDICT_TEST, VERDICT_V0_KMH,
};
use crate::metrics::figure::paper_figures;
use crate::metrics::figure::PAPER_KEYS;
use crate::number;
use crate::plot;

fn cell(v: Option<f64>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

/// Rows of figures in the layout of the paper's Tables 2 and 3: condition, then the six figures.
pub fn figures_csv(rows: &[ConditionFigures]) -> String {
    let mut w = ::csv::Writer::from_writer(Vec::new());
    w.write_record(std::iter::once("condition").chain(PAPER_KEYS))
        .expect("memory");
    for r in rows {
        let mut record = vec![r.condition.clone()];
        record.extend(
            PAPER_KEYS
                .iter()
                .map(|f| cell(r.values.get(f).copied().flatten())),
        );
        w.write_record(&record).expect("memory");
    }
    String::from_utf8(w.into_inner().expect("memory")).expect("UTF-8")
}

/// The bench's inertia modes on high μ: their figures (condition = mode), then the gap between
/// front and rear drums and the differences against the road.
pub fn modes_csv(demo: &Demo) -> String {
    let mut w = ::csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = std::iter::once("condition".to_string())
        .chain(PAPER_KEYS.iter().map(|f| f.to_string()))
        .collect();
    header.push("front_rear_gap_kmh".into());
    header.extend(PAPER_KEYS.iter().map(|f| format!("{f}_difference_pct")));
    w.write_record(&header).expect("memory");
    for m in &demo.modes {
        let mut record = vec![m.figures.condition.clone()];
        record.extend(
            PAPER_KEYS
                .iter()
                .map(|f| cell(m.figures.values.get(f).copied().flatten())),
        );
        record.push(m.front_rear_gap_kmh.to_string());
        record.extend(PAPER_KEYS.iter().map(|f| {
            cell(
                m.differences
                    .iter()
                    .find(|d| d.figure == *f)
                    .and_then(|d| d.difference_pct),
            )
        }));
        w.write_record(&record).expect("memory");
    }
    String::from_utf8(w.into_inner().expect("memory")).expect("UTF-8")
}

/// FTP-75 wheel-torque errors, % (condition = bench mode).
pub fn cycle_csv(demo: &Demo) -> Option<String> {
    let rows = demo.cycle.as_ref()?;
    let mut text =
        String::from("condition,torque_error_first_50_s_pct,torque_error_whole_cycle_pct\n");
    for r in rows {
        text.push_str(&format!(
            "{},{},{}\n",
            r.mode.name(),
            r.first_50_s_pct,
            r.whole_cycle_pct
        ));
    }
    Some(text)
}

/// The layout of the paper's Tables 2 and 3, each condition's simulated row above the paper's.
fn figures_table(rows: &[ConditionFigures], paper: &str) -> Table {
    let paper_rows: Vec<Vec<&str>> = paper
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let mut t = Table::new(
        ["condition", ""]
            .map(String::from)
            .into_iter()
            .chain(paper_figures().iter().map(|f| f.label()))
            .collect(),
    );
    t.numeric[1] = false;
    for r in rows {
        let mut simulated = vec![r.condition.clone(), "simulated".into()];
        simulated.extend(
            PAPER_KEYS
                .iter()
                .map(|f| number::fixed(r.values.get(f).copied().flatten(), 2)),
        );
        t.row(simulated);
        let paper_row = paper_rows
            .iter()
            .find(|p| p.first() == Some(&r.condition.as_str()));
        let mut printed = vec![String::new(), "paper".into()];
        printed.extend((0..PAPER_KEYS.len()).map(|k| {
            paper_row
                .and_then(|p| p.get(k + 1))
                .copied()
                .filter(|s| !s.is_empty())
                .unwrap_or("—")
                .to_string()
        }));
        t.row(printed);
    }
    t
}

/// The FTP-75 comparison an earlier run (with the schedule) left in the report directory.
pub struct EarlierCycle {
    /// Its `ftp75_torque.csv`.
    pub csv: String,
    /// Whether its `plots/ftp75_torque.svg` and `.png` are there.
    pub plot_kept: bool,
}

fn cycle_table<'a>(rows: impl Iterator<Item = (&'a str, f64, f64)>) -> Table {
    let mut t = Table::new(
        ["mode", "first 50 s %", "whole cycle %"]
            .map(String::from)
            .to_vec(),
    );
    for (mode, first, whole) in rows {
        t.row(vec![
            mode.into(),
            format!("{first:.2}"),
            format!("{whole:.2}"),
        ]);
    }
    t
}

/// The rows of a `ftp75_torque.csv` as [`cycle_csv`] writes it; `None` if it is not one.
fn parse_cycle_csv(csv: &str) -> Option<Vec<(&str, f64, f64)>> {
    let mut lines = csv.lines();
    if lines.next()? != "condition,torque_error_first_50_s_pct,torque_error_whole_cycle_pct" {
        return None;
    }
    lines
        .map(|l| {
            let mut cells = l.split(',');
            let (mode, first, whole) = (
                cells.next()?,
                cells.next()?.parse().ok()?,
                cells.next()?.parse().ok()?,
            );
            Some((mode, first, whole))
        })
        .collect()
}

const CYCLE_DEFINITION: &str = "Mean |T_bench − T_road| / mean |T_road|, T the net wheel torque (driving minus braking, all wheels) \
     the driver needs to follow the cycle (the paper: ≈ 8.5 % for mech, < 2 % for em, over the first 50 s).";

const CYCLE_CAPTION: &str = "Net wheel torque over the first 50 s of FTP-75: the road (solid, drawn last) and each bench mode \
     (dashed). The cycle starts with 20 s at idle, the brakes held; `coupled` lies under the road.";

/// The demo report: road and bench figures beside the paper's Tables 3 and 2, the differences in
/// the layout of Table 4, the checks against the paper, the plots, the inertia modes and the FTP-75
/// torque comparison. Without the UDDS schedule that last is `udds_hint`, then `earlier_cycle`'s
/// table (and plot) when an earlier run left one.
pub fn report(demo: &Demo, udds_hint: &str, earlier_cycle: Option<&EarlierCycle>) -> Report {
    let mut r = Report {
        title: "The paper's conditions, simulated".into(),
        metadata: vec![
            ("generated by".into(), format!("`brakeval demo` {}", env!("CARGO_PKG_VERSION"))),
            ("vehicle".into(), "the light truck of the paper's Table 1, full ABS, from 50 km/h".into()),
            ("parameters".into(), demo.parameters.clone()),
            ("surfaces".into(), {
                let (high, low) = demo.surface_mu;
                format!("high φ = {high:.3}, split ({high:.3} left / {low:.3} right), low φ = {low:.3} (the paper measured 0.78 and 0.27)")
            }),
            ("bench".into(), "double drum, electromechanical inertia compensation (`em`), placement angles for 0.61, 0.24, 0.21 g".into()),
            ("reference".into(), "the road run".into()),
        ],
        blocks: Vec::new(),
    };
    r.push(Block::Text(format!(
        "Each run is simulated and measured through `brakeval metrics`. A condition's figures are the mean of {} stops whose \
         pedal apply time is spread over ±{:.0} %, as the calibration takes them (one stop's figures move by a few per cent \
         with the phase of its ABS cycles); the plots show the nominal stop. The CSV tables beside this report are its data; \
         the test suite regenerates them and checks them against these copies, so a change in the physics or the metrics \
         shows up as a diff.",
        crate::analysis::calibrate::REPEATS,
        crate::analysis::calibrate::PEDAL_RAMP_SPREAD * 100.0
    )));
    r.push(Block::Heading(
        "Road (the analogue of the paper's Table 3)".into(),
    ));
    r.push(Block::Table(figures_table(&demo.road, PAPER_TABLE3)));
    r.push(Block::Heading("Bench, em (the analogue of Table 2)".into()));
    r.push(Block::Table(figures_table(&demo.bench, PAPER_TABLE2)));
    r.push(Block::Heading(
        "Bench against road, % (the analogue of Table 4; road as reference)".into(),
    ));
    r.push(Block::Text(
        "difference_pct = |bench − road| / |road| · 100.".into(),
    ));
    r.push(Block::Table(report_table(&demo.differences)));
    r.push(compare_report::difference_plot(&demo.differences));
    push_paper_checks(&mut r, &demo.paper_checks, &demo.paper_slip_checks);
    let pairs: Vec<_> = demo.traces.iter().map(|c| (&c.bench, &c.road)).collect();
    r.push(compare_report::overlay_plot(&pairs));
    let conditions: Vec<&str> = demo
        .traces
        .iter()
        .map(|c| c.road.condition.as_str())
        .collect();
    for (c, slug) in demo
        .traces
        .iter()
        .zip(compare_report::plot_slugs(&conditions))
    {
        r.push(Block::Subheading(format!("Condition {}", c.road.condition)));
        r.blocks
            .extend(compare_report::condition_plots(&c.bench, &c.road, &slug));
    }

    r.push(Block::Heading("The bench's inertia modes on high μ".into()));
    let mut t = Table::new(
        [
            "mode",
            "braking time s",
            "distance m",
            "MFDD m/s²",
            "front–rear drum gap km/h",
            "time vs road %",
            "distance vs road %",
            "MFDD vs road %",
        ]
        .map(String::from)
        .to_vec(),
    );
    for m in &demo.modes {
        let v = |f: &str| m.figures.values.get(f).copied().flatten();
        let d = |f: &str| {
            m.differences
                .iter()
                .find(|x| x.figure == f)
                .and_then(|x| x.signed_pct)
        };
        t.row(vec![
            m.mode.name().into(),
            number::fixed(v("braking_time_s"), 2),
            number::fixed(v("braking_distance_m"), 2),
            number::fixed(v("mfdd_mps2"), 2),
            format!("{:.2}", m.front_rear_gap_kmh),
            number::fixed(d("braking_time_s"), 1),
            number::fixed(d("braking_distance_m"), 1),
            number::fixed(d("mfdd_mps2"), 1),
        ]);
    }
    r.push(Block::Table(t));
    r.push(Block::Text(
        "`mech`: flywheels only, motors free — front and rear drums drift apart. `em`: the paper's compensation; each \
         motor compensates its own drum from that drum's deceleration (eq. 26), so a drum slows at its own tyre's share of \
         its quarter's dynamic load, and the drums part as far as the front and rear axles use different shares. \
         `coupled`: all four drums follow one virtual vehicle."
            .into(),
    ));
    if let Some(high) = demo
        .traces
        .iter()
        .find(|c| c.road.condition == "high")
        .filter(|_| !demo.drums.is_empty())
    {
        r.push(Block::figure(
            "drum_speeds_modes",
            "Mean front and mean rear drum speed under each mode, with the road vehicle's speed (dashed).",
            plot::drum_speeds::figure(&demo.drums, &high.road),
        ));
    }

    r.push(Block::Heading(
        "FTP-75 wheel torque, bench against road".into(),
    ));
    match &demo.cycle {
        Some(rows) => {
            r.push(Block::Text(CYCLE_DEFINITION.into()));
            r.push(Block::Table(cycle_table(rows.iter().map(|row| {
                (row.mode.name(), row.first_50_s_pct, row.whole_cycle_pct)
            }))));
            if let Some(series) = &demo.cycle_torque {
                let title = format!(
                    "FTP-75, first {} s: wheel torque on the road and on the bench",
                    CYCLE_PLOT_S.1
                );
                r.push(Block::figure(
                    "ftp75_torque",
                    CYCLE_CAPTION,
                    plot::cycle_torque::figure(&title, series),
                ));
            }
        }
        None => {
            r.push(Block::Text(udds_hint.trim().into()));
            if let Some((earlier, rows)) =
                earlier_cycle.and_then(|e| parse_cycle_csv(&e.csv).map(|rows| (e, rows)))
            {
                r.push(Block::Text(format!(
                    "The table{} below {} from an earlier run with the schedule, kept beside this report as {} written. {CYCLE_DEFINITION}",
                    if earlier.plot_kept { " and the plot" } else { "" },
                    if earlier.plot_kept { "are" } else { "is" },
                    if earlier.plot_kept { "they were" } else { "it was" },
                )));
                r.push(Block::Table(cycle_table(rows.into_iter())));
                if earlier.plot_kept {
                    r.push(Block::KeptFigure {
                        name: "ftp75_torque".into(),
                        caption: CYCLE_CAPTION.into(),
                    });
                }
            }
        }
    }
    if !demo.verdicts.is_empty() {
        r.push(Block::Heading(format!(
            "Verdicts: UN R13 Type-0 ({VERDICT_TEST}), road and bench"
        )));
        r.push(Block::Text(format!(
            "The paper's truck is a 2460 kg light truck, a UN N1 vehicle: brakeval judges its stop on high μ from the prescribed {VERDICT_V0_KMH} km/h against `brakeval judge {VERDICT_PROCEDURE}`'s `{VERDICT_TEST}` test ({VERDICT_LOAD}, the truck at its curb weight), once on the road and once on the `em` bench. The numbers of the shipped R13 file are from secondary sources and marked unconfirmed."
        )));
        let judged: Vec<(&str, &crate::analysis::judge::Judgement)> =
            demo.verdicts.iter().map(|(l, j)| (l.as_str(), j)).collect();
        r.blocks
            .extend(super::judge::side_by_side(&judged, "verdict_distances"));
    }
    if !demo.warnings.is_empty() {
        r.push(Block::Heading("Warnings".into()));
        r.push(Block::List(demo.warnings.clone()));
    }
    r
}

fn figure_label(figure: &str) -> &str {
    match figure {
        "braking_time_s" => "braking time",
        "braking_distance_m" => "braking distance",
        "mfdd_mps2" => "MFDD",
        "slip_rms_pct" => "slip RMS",
        "slip_optimal_pct" => "10–20 % slip share",
        other => other,
    }
}

/// Where the prediction holds and where not: the table of the checked figures against the
/// paper, then each miss in words, with what is known of its cause; then the slip figures.
fn push_paper_checks(r: &mut Report, checks: &[PaperCheck], slip_checks: &[PaperCheck]) {
    r.push(Block::Heading(
        "Against the paper: where the prediction holds".into(),
    ));
    r.push(Block::Text(format!(
        "The road is calibrated to Table 3; the bench is never fitted, so its figures are the model's prediction. \
         Signed differences, %; a cell holds within {FIDELITY_LIMIT_PCT:.0} % (the paper's own Table 4 reaches 10.3 %)."
    )));
    push_check_table(r, checks, FIDELITY_LIMIT_PCT);
    r.push(Block::Text(format!(
        "The slip figures over 40→20 km/h (split μ has none in the paper), which rest on the controller's cycle: \
         the paper's truck's ABS and the model's share it only in kind, so a cell holds within {SLIP_LIMIT_PCT:.0} %."
    )));
    push_check_table(r, slip_checks, SLIP_LIMIT_PCT);
}

/// One table of checks and, below it, each cell beyond `limit_pct` in words.
fn push_check_table(r: &mut Report, checks: &[PaperCheck], limit_pct: f64) {
    let mut t = Table::new(
        [
            "condition",
            "figure",
            "road vs Table 3 %",
            "bench vs Table 2 %",
            "bench vs road %",
            "paper's Table 4 %",
        ]
        .map(String::from)
        .to_vec(),
    );
    t.numeric[1] = false;
    for c in checks {
        t.row(vec![
            c.condition.clone(),
            figure_label(c.figure).into(),
            number::signed(c.road_vs_table3_pct, 1),
            number::signed(c.bench_vs_table2_pct, 1),
            number::signed(c.bench_vs_road_pct, 1),
            c.table4_pct.map_or("—".into(), |v| format!("{v:.2}")),
        ]);
    }
    r.push(Block::Table(t));
    let off = |v: Option<f64>| v.is_some_and(|v| v.abs() > limit_pct);
    let mut misses = Vec::new();
    for c in checks {
        let what = format!("{} {}", c.condition, figure_label(c.figure));
        if off(c.road_vs_table3_pct) {
            misses.push(format!(
                "{what}: the simulated road is {} % off Table 3 (for the calibrated truck, the nearest its fit came: docs/paper_truck.fit.md).",
                number::signed(c.road_vs_table3_pct, 1)
            ));
        }
        if off(c.bench_vs_table2_pct) {
            misses.push(format!(
                "{what}: the predicted bench is {} % off Table 2.{}",
                number::signed(c.bench_vs_table2_pct, 1),
                bench_miss_cause(c)
            ));
        }
        if off(c.bench_vs_road_pct) {
            let why = if c.condition == "split" {
                ": with `em` each drum emulates its own quarter of the vehicle, so the four drums run at four speeds where the \
                 road vehicle has one; the low-side drums, braked by the little friction their slipping tyres transmit, end the stop \
                 in a tail (`coupled`, which ties the drums to one vehicle, has none)"
            } else {
                ""
            };
            misses.push(format!(
                "{what}: the bench is {} % off the road{why}.",
                number::signed(c.bench_vs_road_pct, 1)
            ));
        }
    }
    if misses.is_empty() {
        r.push(Block::Text(format!(
            "Every cell holds within {limit_pct:.0} %."
        )));
    } else {
        r.push(Block::Text("Where it does not hold:".into()));
        r.push(Block::List(misses));
    }
}

/// Why a predicted bench cell misses Table 2, from the three differences it is made of: the
/// bench against Table 2 is the simulated road against Table 3, times the simulated bench
/// against the simulated road, over the paper's bench against its road.
fn bench_miss_cause(c: &PaperCheck) -> String {
    let (Some(road), Some(sim), Some(paper)) = (
        c.road_vs_table3_pct,
        c.bench_vs_road_pct,
        c.paper_bench_vs_road_pct,
    ) else {
        return String::new();
    };
    let closer = if sim.abs() < paper.abs() {
        ": the model's bench reproduces its road more closely than the paper's bench did its own, so a bench cell \
         misses Table 2 by about the paper's bench–road difference, plus what the road misses Table 3 by"
    } else if c.condition == "split" {
        ": here the simulated bench departs from its road more than the paper's did. With `em` each drum emulates its \
         own quarter of the vehicle, so the four drums run at four speeds where the road vehicle has one; the low-side \
         drums, braked by the little friction their slipping tyres transmit, end the stop in a tail (`coupled`, which \
         ties the drums to one vehicle, has none)"
    } else {
        ": here the simulated bench departs from its road more than the paper's did"
    };
    format!(
        " The paper's own bench was {} % off its road (Table 2 against Table 3), the simulated bench is {} % off the \
         simulated road, and the simulated road {} % off Table 3{closer}.",
        number::signed(Some(paper), 1),
        number::signed(Some(sim), 1),
        number::signed(Some(road), 1),
    )
}
