//! A drive cycle's wheel torque on the road and on the bench under each inertia mode, over the
//! stretch the paper compares (the first 50 s of FTP-75).

use super::chart::{Figure, Legend, Line, Panel, BLUE, GREEN, GREY, ORANGE, PURPLE};
use crate::analysis::traces::Series;

/// `series[0]` is the road, the reference, drawn solid and last (on top); the others are bench
/// modes, dashed.
pub fn figure(title: &str, series: &[Series]) -> Figure {
    let palette = [GREY, ORANGE, BLUE, GREEN, PURPLE];
    let mut lines: Vec<Line> = series
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let line = Line::new(
                s.name.clone(),
                palette[k % palette.len()],
                s.time_s
                    .iter()
                    .copied()
                    .zip(s.values.iter().copied())
                    .collect(),
            );
            if k == 0 {
                line
            } else {
                line.dashed()
            }
        })
        .collect();
    if !lines.is_empty() {
        let road = lines.remove(0);
        lines.push(road);
    }
    let mut panel = Panel::lines(
        "net wheel torque, all wheels (driving − braking)",
        "cycle time (s)",
        "torque (N·m)",
        lines,
    );
    // The cycle starts at idle, brakes held: the space above that stretch is free.
    panel.legend = Legend::MiddleLeft;
    Figure {
        title: title.into(),
        columns: 1,
        panel_size: (1000, 420),
        panels: vec![panel],
    }
}
