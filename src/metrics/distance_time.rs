//! Braking time, braking distance, corrected distance and mean deceleration.

use super::StopContext;
use crate::units::{kmh_to_mps, mps_to_kmh};

/// Time and distance figures of one stop; all `None` when the stop is cut off (no t_end).
pub struct DistanceTime {
    /// t_end − t0, s.
    pub braking_time_s: Option<f64>,
    /// Distance from t0 to t_end, m.
    pub braking_distance_m: Option<f64>,
    /// The braking distance scaled to the nominal speed, s · (v_nom / v0)², m; `None` without a
    /// nominal speed.
    pub corrected_distance_m: Option<f64>,
    /// v0 / braking time, m/s²; `None` when the braking time is 0.
    pub mean_decel_mps2: Option<f64>,
}

/// Braking time, braking distance, corrected distance and mean deceleration of the stop; each one
/// that cannot be computed is `None`, with a note.
pub fn compute(ctx: &mut StopContext) -> DistanceTime {
    let Some(t_end) = ctx.stop.t_end_s else {
        let last = *ctx.run.time_s.last().expect("a run has samples");
        let v_last = mps_to_kmh(ctx.reference.smooth_mps.last().copied().unwrap_or(f64::NAN));
        let why = format!(
            "the log ends at {last:.3} s at {v_last:.2} km/h, before the speed fell below the stop speed ({} km/h): the stop is cut off",
            {
                let kmh = mps_to_kmh(ctx.stop.stop_speed_mps);
                if (kmh - ctx.cfg.stop_speed_kmh).abs() < 1e-9 { ctx.cfg.stop_speed_kmh.to_string() } else { format!("{kmh:.2}") }
            }
        );
        for key in [
            "braking_time_s",
            "braking_distance_m",
            "corrected_distance_m",
            "mean_decel_mps2",
        ] {
            ctx.note(key, why.clone());
        }
        return DistanceTime {
            braking_time_s: None,
            braking_distance_m: None,
            corrected_distance_m: None,
            mean_decel_mps2: None,
        };
    };
    let time = t_end - ctx.stop.t0_s;
    let distance = ctx.distance_since_onset(t_end);
    let corrected = match ctx.cfg.v_nom_kmh {
        Some(v_nom) => Some(distance * (kmh_to_mps(v_nom) / ctx.stop.v0_mps).powi(2)),
        None => {
            ctx.note("corrected_distance_m", "no nominal speed: give --v-nom KMH");
            None
        }
    };
    // A speed already at the stop speed at onset (v0, fitted to the samples before it, above it)
    // ends the stop where it starts: no time to divide by.
    let mean_decel = if time > 0.0 {
        Some(ctx.stop.v0_mps / time)
    } else {
        ctx.note(
            "mean_decel_mps2",
            "the braking time is 0 s: the speed was at the stop speed at onset already",
        );
        None
    };
    DistanceTime {
        braking_time_s: Some(time),
        braking_distance_m: Some(distance),
        corrected_distance_m: corrected,
        mean_decel_mps2: mean_decel,
    }
}
