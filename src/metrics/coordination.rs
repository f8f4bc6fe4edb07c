//! Peak deceleration and coordination time, both from the deceleration averaged over a centred
//! window (`MetricsConfig::decel_window_s`, 0.1 s by default).

use super::StopContext;
use crate::signal::first_rise_above;

pub struct DecelFigures {
    pub peak_decel_mps2: Option<f64>,
    pub coordination_time_s: Option<f64>,
}

/// Coordination time: t0 to the first time the deceleration reaches 75 % of the MFDD.
pub fn compute(ctx: &mut StopContext, mfdd_mps2: Option<f64>) -> DecelFigures {
    let run = ctx.run;
    let time = &run.time_s[ctx.window.clone()];
    let t0 = ctx.stop.t0_s;
    let t_end = ctx.stop.t_end_s.unwrap_or(time[time.len() - 1]);
    let lo = time.partition_point(|&t| t < t0);
    let hi = time.partition_point(|&t| t <= t_end);
    let peak = ctx.decel_mps2[lo..hi].iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let peak = peak.is_finite().then_some(peak);
    ctx.note(
        "peak_decel_mps2",
        format!("deceleration of the reference speed averaged over a centred {} s window", ctx.cfg.decel_window_s),
    );
    let coordination = match mfdd_mps2 {
        Some(mfdd) => {
            let t = first_rise_above(time, &ctx.decel_mps2, 0.75 * mfdd, t0).filter(|&t| t <= t_end);
            if t.is_none() {
                ctx.note("coordination_time_s", "the deceleration never reached 75 % of the MFDD");
            }
            t.map(|t| t - t0)
        }
        None => {
            ctx.note("coordination_time_s", "needs the MFDD");
            None
        }
    };
    DecelFigures { peak_decel_mps2: peak, coordination_time_s: coordination }
}
