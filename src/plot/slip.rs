//! Slip over the stop, one panel per wheel, with the 10–20 % band ABS aims for and the
//! 40→20 km/h window the slip figures are taken over.

use super::chart::{Band, Figure, Line, Panel, BLUE, GREEN, GREY};
use crate::analysis::traces::{StopTrace, SLIP_MIN_REFERENCE_KMH};
use crate::metrics::slip::OPTIMAL_BAND_PCT;

/// A panel per wheel of `trace`: slip in % over seconds since brake onset, the 10–20 % band and the
/// 40→20 km/h window shaded; the y range is the same in every panel.
pub fn figure(trace: &StopTrace) -> Figure {
    let reference = trace.reference_name();
    // Locked wheels reach 100 %; otherwise keep the band readable.
    let highest = trace
        .wheels
        .iter()
        .flat_map(|w| w.slip_pct.iter().copied())
        .filter(|s| s.is_finite())
        .fold(0.0, f64::max);
    let lowest = trace
        .wheels
        .iter()
        .flat_map(|w| w.slip_pct.iter().copied())
        .filter(|s| s.is_finite())
        .fold(0.0, f64::min);
    let y_range = (
        lowest.clamp(-20.0, -2.0),
        (highest.min(100.0) + 5.0).max(35.0),
    );
    let panels = trace
        .wheels
        .iter()
        .map(|w| {
            let points = trace
                .time_s
                .iter()
                .copied()
                .zip(w.slip_pct.iter().copied())
                .collect();
            let mut panel = Panel::lines(
                w.wheel.name(),
                "time since brake onset (s)",
                "slip (%)",
                vec![Line::new("slip", BLUE, points)],
            );
            panel.y_range = Some(y_range);
            panel.x_range = trace
                .time_s
                .first()
                .zip(trace.time_s.last())
                .map(|(a, b)| (*a, *b));
            panel.y_bands.push(Band {
                from: OPTIMAL_BAND_PCT.0,
                to: OPTIMAL_BAND_PCT.1,
                label: "10–20 % band".into(),
                color: GREEN,
            });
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
            "{}: slip = (v_{reference} − v_wheel)/v_{reference}, not drawn below {SLIP_MIN_REFERENCE_KMH} km/h",
            trace.describe()
        ),
        columns: 2,
        panel_size: (560, 330),
        panels,
    }
}
