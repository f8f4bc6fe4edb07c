//! The report of `compare -o DIR`: what was compared (files, rigs, rates, metadata), both sides'
//! figures side by side, the difference table in the paper's Table 4 layout, the audit of a
//! printed table, the notes — and the plots that show the same.

use super::{Block, Report, Table};
use crate::analysis::compare::{
    cell, conditions, AuditCell, ConditionFigures, Difference, LogInfo,
};
use crate::analysis::repeats::RepeatDifference;
use crate::analysis::traces::StopTrace;
use crate::export::differences::{repeat_cells, repeat_notes};
use crate::metrics::figure::paper_figures;
use crate::metrics::figure::PAPER_KEYS;
use crate::number;
use crate::plot;

/// Everything a compare report shows.
pub struct CompareReport<'a> {
    /// The bench side's figures, one row per condition.
    pub bench: &'a [ConditionFigures],
    /// The road side's figures, one row per condition.
    pub road: &'a [ConditionFigures],
    /// The differences, one per condition and figure, road as reference.
    pub differences: &'a [Difference],
    /// Cells compared with a printed table, and those that disagree (`None`: no printed table).
    pub audit: Option<(usize, &'a [AuditCell])>,
    /// The input logs (none when both sides are tables).
    pub logs: &'a [LogInfo],
    /// The input tables.
    pub tables: &'a [String],
    /// (bench, road) traces of each condition both sides have as logs.
    pub traces: &'a [(StopTrace, StopTrace)],
    /// Warnings about the inputs (a log whose metadata names the other side), shown first.
    pub warnings: &'a [String],
    /// With repeated stops: each difference over them, and each side's stops (a row per stop)
    /// that `bench` and `road` are the means of.
    pub repeats: Option<(
        &'a [RepeatDifference],
        &'a [ConditionFigures],
        &'a [ConditionFigures],
    )>,
}

/// File-name-safe, distinct names for conditions' plots: letters, digits and '-' kept, the rest
/// '_'; names that would still clash (also by case alone, for case-insensitive file systems)
/// get `-2`, `-3`, ...
pub fn plot_slugs(conditions: &[&str]) -> Vec<String> {
    let mut taken: Vec<String> = Vec::new();
    conditions
        .iter()
        .map(|c| {
            let base: String = c
                .chars()
                .map(|ch| {
                    if ch.is_alphanumeric() || ch == '-' {
                        ch
                    } else {
                        '_'
                    }
                })
                .collect();
            let mut slug = base.clone();
            let mut k = 1;
            while taken.contains(&slug.to_lowercase()) {
                k += 1;
                slug = format!("{base}-{k}");
            }
            taken.push(slug.to_lowercase());
            slug
        })
        .collect()
}

fn window_note(trace: &StopTrace) -> &'static str {
    if trace.window_40_20_s.is_some() {
        "; the 40→20 km/h window shaded"
    } else {
        "; no 40→20 km/h window in this stop"
    }
}

/// The plots of one condition, a side's only when it has wheel speeds: each wheel against its
/// reference, and its slip, road first. `slug` names the files (see [`plot_slugs`]). Shared with
/// the demo's report.
pub fn condition_plots(bench: &StopTrace, road: &StopTrace, slug: &str) -> Vec<Block> {
    let cond = &road.condition;
    let mut out = Vec::new();
    let sides = [("road", "Road", road), ("bench", "Bench", bench)];
    for (side, title, trace) in sides {
        if !trace.wheels.is_empty() {
            out.push(Block::figure(
                format!("wheel_speed_{side}_{slug}"),
                format!(
                    "{title}, {cond}: each wheel's speed against the {} speed{}.",
                    trace.reference_name(),
                    window_note(trace)
                ),
                plot::wheel_speed::figure(trace),
            ));
        }
    }
    for (side, title, trace) in sides {
        if !trace.wheels.is_empty() {
            out.push(Block::figure(
                format!("slip_{side}_{slug}"),
                format!("{title}, {cond}: slip per wheel against the {} speed, with the 10–20 % band{}.", trace.reference_name(), window_note(trace)),
                plot::slip::figure(trace),
            ));
        }
    }
    out
}

/// The bench's speed over the road's, and the signed differences as bars.
pub fn overlay_plot(traces: &[(&StopTrace, &StopTrace)]) -> Block {
    Block::figure(
        "speed_overlay",
        "Reference speed from brake onset, the bench's (dashed) over the road's, a panel per condition.",
        plot::speed_overlay::figure(traces),
    )
}

/// The signed differences as bars ([`plot::difference_bars`]), drawn as `plots/differences`.
pub fn difference_plot(differences: &[Difference]) -> Block {
    Block::figure(
        "differences",
        "Signed differences, (bench − road)/|road| · 100, per figure and condition; a null is a figure missing on a side.",
        plot::difference_bars::figure(differences),
    )
}

fn side_by_side(c: &CompareReport) -> Table {
    let mut t = Table::new(
        [
            "condition",
            "figure",
            "bench",
            "road",
            "bench − road",
            "signed %",
            "|difference| %",
        ]
        .map(String::from)
        .to_vec(),
    );
    t.numeric[1] = false;
    for d in c.differences {
        let delta = d.bench.zip(d.road).map(|(b, r)| b - r);
        // The difference's uncertainty: both sides', independent; with one side's only, that.
        let delta_u = match (d.bench_u, d.road_u) {
            (Some(b), Some(r)) => Some(b.hypot(r)),
            (b, r) => b.or(r),
        };
        t.row(vec![
            d.condition.clone(),
            format!("`{}`", d.figure),
            number::with_uncertainty(d.bench, d.bench_u, 3),
            number::with_uncertainty(d.road, d.road_u, 3),
            number::with_uncertainty(delta, delta_u, 3),
            number::fixed(d.signed_pct, 2),
            number::fixed(d.difference_pct, 2),
        ]);
    }
    t
}

fn inputs(c: &CompareReport) -> Table {
    let mut t = Table::new(
        [
            "side",
            "file",
            "rig (metadata)",
            "condition",
            "rate Hz",
            "duration s",
            "stops",
        ]
        .map(String::from)
        .to_vec(),
    );
    t.numeric = vec![false, false, false, false, true, true, true];
    for log in c.logs {
        t.row(vec![
            log.side.name().into(),
            format!("`{}`", log.file),
            match log.metadata_source {
                Some(s) => s.name().to_string(),
                None => format!("— (channels suggest {})", log.source.name()),
            },
            log.conditions.join(", "),
            format!("{:.0}", log.rate_hz),
            format!("{:.2}", log.duration_s),
            log.stops.to_string(),
        ]);
    }
    t
}

/// The compare report: warnings, inputs, the difference table and its plot, the audit, both sides'
/// figures, the notes, and the traces of the conditions both sides have as logs.
pub fn report(c: &CompareReport) -> Report {
    let files = |logs: &[&str]| {
        logs.iter()
            .map(|f| format!("`{f}`"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let bench_files: Vec<&str> = c
        .logs
        .iter()
        .filter(|l| l.side == crate::run::Source::Bench)
        .map(|l| l.file.as_str())
        .collect();
    let road_files: Vec<&str> = c
        .logs
        .iter()
        .filter(|l| l.side == crate::run::Source::Road)
        .map(|l| l.file.as_str())
        .collect();
    let conditions: Vec<&str> = c.bench.iter().map(|b| b.condition.as_str()).collect();
    let mut metadata = vec![(
        "generated by".to_string(),
        format!("`brakeval compare` {}", env!("CARGO_PKG_VERSION")),
    )];
    if !bench_files.is_empty() {
        metadata.push(("bench".into(), files(&bench_files)));
        metadata.push(("road".into(), files(&road_files)));
    }
    if !c.tables.is_empty() {
        metadata.push((
            "tables".into(),
            files(&c.tables.iter().map(String::as_str).collect::<Vec<_>>()),
        ));
    }
    metadata.push(("conditions".into(), conditions.join(", ")));
    metadata.push((
        "reference".into(),
        "the road: difference_pct = |bench − road| / |road| · 100".into(),
    ));
    let mut r = Report {
        title: "Bench against road".into(),
        metadata,
        blocks: Vec::new(),
    };

    if !c.warnings.is_empty() {
        r.push(Block::Heading("Warnings".into()));
        r.push(Block::List(c.warnings.to_vec()));
    }
    if !c.logs.is_empty() {
        r.push(Block::Heading("Inputs".into()));
        r.push(Block::Table(inputs(c)));
        let metadata: Vec<String> = c
            .logs
            .iter()
            .filter(|l| !l.tags.is_empty())
            .map(|l| {
                let tags: Vec<String> = l.tags.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                format!("{} `{}`: {}", l.side.name(), l.file, tags.join(", "))
            })
            .collect();
        if !metadata.is_empty() {
            r.push(Block::Subheading("Metadata of the logs".into()));
            r.push(Block::List(metadata));
        }
    }
    r.push(Block::Heading(
        "Differences (the layout of the paper's Table 4)".into(),
    ));
    if c.repeats.is_some() {
        r.push(Block::Text("A condition was repeated: each side's figure is the mean of its repeats; their spread and the interval of each difference follow under \"Over repeats\".".into()));
    }
    r.push(Block::Table(report_table(c.differences)));
    r.push(difference_plot(c.differences));
    if let Some((repeats, bench, road)) = c.repeats {
        r.push(Block::Heading("Over repeats".into()));
        r.push(Block::Text(
            "Each side's mean over its repeats of a condition, and the 95 % interval of bench − road by Welch's t (unequal variances). Where the interval leaves 0 out, the bench and the road differ by more than their stops scatter.".into(),
        ));
        let (header, rows) = repeat_cells(repeats);
        let mut t = Table::new(header);
        t.numeric = (0..t.numeric.len()).map(|i| (2..8).contains(&i)).collect();
        for row in rows {
            t.row(row);
        }
        r.push(Block::Table(t));
        let notes = repeat_notes(repeats);
        if !notes.is_empty() {
            r.push(Block::List(notes));
        }
        let names: Vec<String> = conditions.iter().map(|c| c.to_string()).collect();
        r.push(Block::figure(
            "repeats",
            "Each stop's figure per side and condition; the bar is the side's mean.",
            plot::repeats::figure(&names, bench, road),
        ));
    }
    if let Some((compared, cells)) = c.audit {
        r.push(Block::Subheading(
            "The printed difference table, audited".into(),
        ));
        r.push(Block::Text(format!(
            "{} of {compared} printed cells agree with the differences computed from the two sides within 0.01.",
            compared - cells.len()
        )));
        if !cells.is_empty() {
            let mut t = Table::new(
                [
                    "condition",
                    "figure",
                    "printed %",
                    "computed % (road reference)",
                    "with bench as reference %",
                ]
                .map(String::from)
                .to_vec(),
            );
            t.numeric[1] = false;
            for a in cells {
                t.row(vec![
                    a.condition.clone(),
                    format!("`{}`", a.figure),
                    format!("{:.2}", a.printed_pct),
                    format!("{:.2}", a.computed_pct),
                    number::fixed(a.bench_reference_pct, 2),
                ]);
            }
            r.push(Block::Table(t));
        }
    }
    r.push(Block::Heading("Both sides' figures".into()));
    if c.differences
        .iter()
        .any(|d| d.bench_u.is_some() || d.road_u.is_some())
    {
        r.push(Block::Text(
            "± is the standard uncertainty (k = 1) a stop states for its figure from its log (docs/figures.md, \"Uncertainty\"); the difference's combines both sides'.".into(),
        ));
    }
    r.push(Block::Table(side_by_side(c)));
    let notes: Vec<String> = c
        .differences
        .iter()
        .filter_map(|d| {
            d.note
                .as_ref()
                .map(|n| format!("{} `{}`: {n}", d.condition, d.figure))
        })
        .collect();
    if !notes.is_empty() {
        r.push(Block::Subheading(
            "Differences that cannot be computed".into(),
        ));
        r.push(Block::List(notes));
    }
    let log_notes: Vec<String> = c
        .logs
        .iter()
        .flat_map(|l| {
            l.notes
                .iter()
                .map(move |n| format!("{} `{}`: {n}", l.side.name(), l.file))
        })
        .collect();
    if !log_notes.is_empty() {
        r.push(Block::Subheading("Notes on the logs".into()));
        r.push(Block::List(log_notes));
    }
    if !c.traces.is_empty() {
        r.push(Block::Heading("Traces".into()));
        let pairs: Vec<_> = c.traces.iter().map(|(b, r)| (b, r)).collect();
        r.push(overlay_plot(&pairs));
        let conditions: Vec<&str> = c
            .traces
            .iter()
            .map(|(_, road)| road.condition.as_str())
            .collect();
        for ((bench, road), slug) in c.traces.iter().zip(plot_slugs(&conditions)) {
            r.push(Block::Subheading(format!("Condition {}", road.condition)));
            r.blocks.extend(condition_plots(bench, road, &slug));
        }
    }
    r
}
/// The paper's Table 4 layout for a report: a row per condition, |difference| in % per figure.
pub fn report_table(differences: &[Difference]) -> Table {
    let headers = paper_figures().iter().map(|f| format!("{} %", f.name));
    let mut t = Table::new(
        std::iter::once("condition".to_string())
            .chain(headers)
            .collect(),
    );
    for c in conditions(differences) {
        let mut row = vec![c.to_string()];
        row.extend(
            PAPER_KEYS
                .iter()
                .map(|f| number::fixed(cell(differences, c, f).and_then(|d| d.difference_pct), 2)),
        );
        t.row(row);
    }
    t
}
