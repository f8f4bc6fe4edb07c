//! The simulated bench's front and rear drum speeds during one stop under each inertia mode,
//! with the road vehicle's speed: under `mech` the axles' drums drift apart, under `em` they
//! hold together, under `coupled` they follow the road.

use super::chart::{Figure, Line, Panel, BLUE, GREY, ORANGE};
use crate::analysis::traces::{DrumTrace, StopTrace};

/// A panel per inertia mode of `modes` (up to three to a row, one x axis for all): the mean front
/// and mean rear drum speed, km/h, over the road vehicle's speed from `road`, dashed.
pub fn figure(modes: &[DrumTrace], road: &StopTrace) -> Figure {
    let zip = |t: &[f64], v: &[f64]| t.iter().copied().zip(v.iter().copied()).collect::<Vec<_>>();
    let mut panels: Vec<Panel> = modes
        .iter()
        .map(|m| {
            Panel::lines(
                m.label.clone(),
                "time since brake onset (s)",
                "speed (km/h)",
                vec![
                    Line::new(
                        "road vehicle",
                        GREY,
                        zip(&road.time_s, &road.reference_speed_kmh),
                    )
                    .dashed(),
                    Line::new("front drums (mean)", BLUE, zip(&m.time_s, &m.front_kmh)),
                    Line::new("rear drums (mean)", ORANGE, zip(&m.time_s, &m.rear_kmh)),
                ],
            )
        })
        .collect();
    super::chart::share_x(&mut panels);
    Figure {
        title: format!(
            "Bench inertia modes, condition {}: front and rear drum speeds",
            road.condition
        ),
        columns: modes.len().clamp(1, 3),
        panel_size: (460, 340),
        panels,
    }
}
