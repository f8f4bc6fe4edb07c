//! The spread of repeated stops: a panel per figure, a strip of dots per side and condition, each
//! side's mean as a bar across its strip.

use super::chart::{Content, Figure, Panel, Strips, BLUE, ORANGE};
use crate::analysis::compare::ConditionFigures;
use crate::metrics::figure::paper_figures;

/// The paper's figures of both sides' repeats (a row per stop), over `conditions`.
pub fn figure(
    conditions: &[String],
    bench: &[ConditionFigures],
    road: &[ConditionFigures],
) -> Figure {
    let values = |side: &[ConditionFigures], key: &str| -> Vec<Vec<f64>> {
        conditions
            .iter()
            .map(|c| {
                side.iter()
                    .filter(|r| r.condition == *c)
                    .filter_map(|r| r.values.get(key).copied().flatten())
                    .collect()
            })
            .collect()
    };
    let panels = paper_figures()
        .iter()
        .map(|f| Panel {
            title: f.label(),
            x_label: "condition".into(),
            // A symbol for a unit (ε, z_AL) is the axis' name already.
            y_label: if f.unit.is_empty() || f.unit == f.axis {
                f.axis.to_string()
            } else {
                format!("{} ({})", f.axis, f.unit)
            },
            x_range: None,
            y_range: None,
            x_bands: Vec::new(),
            y_bands: Vec::new(),
            content: Content::Strips(Strips {
                categories: conditions.to_vec(),
                series: vec![
                    ("bench".into(), ORANGE, values(bench, f.key)),
                    ("road".into(), BLUE, values(road, f.key)),
                ],
            }),
            legend: Default::default(),
        })
        .collect();
    Figure {
        title: "Repeats: each stop's figure per side and condition, the bar their mean".into(),
        columns: 3,
        panel_size: (420, 340),
        panels,
    }
}
