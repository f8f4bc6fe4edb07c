//! The difference table as bars: one group per figure, one bar per condition, signed so that a
//! bench that brakes too hard and one that brakes too softly look different.

use super::chart::{Bars, Content, Figure, Panel, BLUE, GREEN, ORANGE, PURPLE, RED};
use crate::analysis::compare::{cell, conditions, Difference};
use crate::metrics::figure::paper_figures;
use crate::metrics::figure::PAPER_KEYS;

/// The signed differences, (bench − road)/|road| · 100, as bars: a group per figure, a bar per
/// condition.
pub fn figure(differences: &[Difference]) -> Figure {
    let conditions = conditions(differences);
    let palette = [ORANGE, BLUE, GREEN, PURPLE, RED];
    let series = conditions
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let values = PAPER_KEYS
                .iter()
                .map(|f| cell(differences, c, f).and_then(|d| d.signed_pct))
                .collect();
            (c.to_string(), palette[k % palette.len()], values)
        })
        .collect();
    let panel = Panel {
        title: "(bench − road) / |road| per figure and condition".into(),
        x_label: "figure".into(),
        y_label: "difference to road (%)".into(),
        x_range: None,
        y_range: None,
        x_bands: Vec::new(),
        y_bands: Vec::new(),
        content: Content::Bars(Bars {
            categories: paper_figures().iter().map(|f| f.axis.to_string()).collect(),
            series,
        }),
        legend: Default::default(),
    };
    Figure {
        title: "Bench against road: differences, road as reference".into(),
        columns: 1,
        panel_size: (900, 420),
        panels: vec![panel],
    }
}
