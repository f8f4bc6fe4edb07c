//! Wheel speed against its reference over the stop, one panel per wheel: on the bench the
//! wheel's own drum, on the road the vehicle. Where the two part is where the wheel slips.

use super::chart::{Band, Figure, Line, Panel, BLUE, GREY, ORANGE};
use crate::analysis::traces::StopTrace;

/// A panel per wheel of `trace`: its speed and its reference speed, km/h, over seconds since brake
/// onset, the 40→20 km/h window shaded.
pub fn figure(trace: &StopTrace) -> Figure {
    let reference = trace.reference_name();
    let panels = trace
        .wheels
        .iter()
        .map(|w| {
            let points = |v: &[f64]| {
                trace
                    .time_s
                    .iter()
                    .copied()
                    .zip(v.iter().copied())
                    .collect()
            };
            let mut panel = Panel::lines(
                w.wheel.name(),
                "time since brake onset (s)",
                "speed (km/h)",
                vec![
                    Line::new(
                        format!("{reference} speed"),
                        ORANGE,
                        points(&w.reference_speed_kmh),
                    ),
                    Line::new("wheel speed", BLUE, points(&w.wheel_speed_kmh)),
                ],
            );
            if let Some((a, b)) = trace.window_40_20_s {
                panel.x_bands.push(Band {
                    from: a,
                    to: b,
                    label: "40→20 km/h".into(),
                    color: GREY,
                });
            }
            panel
        })
        .collect();
    Figure {
        title: format!(
            "{}: wheel speed against {reference} speed",
            trace.describe()
        ),
        columns: 2,
        panel_size: (560, 330),
        panels,
    }
}
