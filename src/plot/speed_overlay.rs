//! The bench's and the road's reference speed over the stop, overlaid, one panel per condition:
//! how closely the bench reproduces the road's deceleration.

use super::chart::{Figure, Line, Panel, BLUE, ORANGE};
use crate::analysis::traces::StopTrace;

/// `pairs`: (bench, road) per condition.
pub fn figure(pairs: &[(&StopTrace, &StopTrace)]) -> Figure {
    let points = |t: &StopTrace| {
        t.time_s
            .iter()
            .copied()
            .zip(t.reference_speed_kmh.iter().copied())
            .collect()
    };
    let mut panels: Vec<Panel> = pairs
        .iter()
        .map(|(bench, road)| {
            Panel::lines(
                road.condition.clone(),
                "time since brake onset (s)",
                "speed (km/h)",
                vec![
                    Line::new(
                        format!("road: {}", road.reference_label),
                        ORANGE,
                        points(road),
                    ),
                    Line::new(
                        format!("bench: {}", bench.reference_label),
                        BLUE,
                        points(bench),
                    )
                    .dashed(),
                ],
            )
        })
        .collect();
    super::chart::share_x(&mut panels);
    Figure {
        title: "Bench against road: reference speed from brake onset".into(),
        columns: pairs.len().clamp(1, 3),
        // One condition gets the width three would share.
        panel_size: if pairs.len() == 1 {
            (900, 420)
        } else {
            (460, 340)
        },
        panels,
    }
}
