//! Braking rate with ABS and adhesion utilisation (ECE R13 Annex 13):
//! z_AL = 0.566 / t(40→20 km/h), ε = z_AL / k.

use super::StopContext;
use crate::metrics_config::MetricsConfig;
use crate::stops::Reference;
use crate::units::{kmh_to_mps, mps_to_kmh};

/// The window from 40 to 20 km/h, as times, shared by z_AL and the slip figures.
#[derive(Debug, Clone, Copy)]
pub struct Window {
    /// When the reference speed falls through 40 km/h, s.
    pub t40_s: f64,
    /// When it then falls through 20 km/h, s.
    pub t20_s: f64,
}

/// The 40→20 km/h window of a stop from `v0_kmh` with onset `t0_s`, or why there is none.
pub fn find_window(
    time_s: &[f64],
    reference: &Reference,
    t0_s: f64,
    v0_kmh: f64,
    cfg: &MetricsConfig,
) -> Result<Window, String> {
    if v0_kmh < 40.0 {
        return Err(format!(
            "v0 = {v0_kmh:.1} km/h is below 40 km/h: the 40→20 km/h window is not covered"
        ));
    }
    let t40 = reference.fall_time(time_s, kmh_to_mps(40.0), t0_s, cfg);
    let t20 = t40.and_then(|t| reference.fall_time(time_s, kmh_to_mps(20.0), t, cfg));
    match (t40, t20) {
        (Some(t40_s), Some(t20_s)) if t20_s > t40_s => Ok(Window { t40_s, t20_s }),
        _ => Err("the speed did not fall from 40 to 20 km/h in this stop".to_string()),
    }
}

/// The stop's window; where there is none, the figures taken over it say why.
pub fn window_40_20(ctx: &mut StopContext) -> Option<Window> {
    match find_window(
        &ctx.run.time_s,
        ctx.reference,
        ctx.stop.t0_s,
        mps_to_kmh(ctx.stop.v0_mps),
        ctx.cfg,
    ) {
        Ok(window) => Some(window),
        Err(why) => {
            for key in [
                "z_al",
                "adhesion_utilization",
                "slip_rms_pct",
                "slip_optimal_pct",
            ] {
                ctx.note(key, why.clone());
            }
            None
        }
    }
}

/// (z_AL, k, ε)
pub fn compute(
    ctx: &mut StopContext,
    window: Option<Window>,
) -> (Option<f64>, Option<f64>, Option<f64>) {
    let z_al = window.map(|w| 0.566 / (w.t20_s - w.t40_s));
    let meta_mu = ctx.run.meta.mu;
    let k = match (ctx.cfg.mu, meta_mu) {
        (Some(k), _) => Some(k),
        (None, Some(mu)) => match mu.uniform_value() {
            Some(k) => Some(k),
            None => {
                ctx.note(
                    "adhesion_utilization",
                    format!("split-μ (fl {}, fr {}, rl {}, rr {}): ε = z_AL/k is defined for one surface; report the split-μ figures instead", mu.0[0], mu.0[1], mu.0[2], mu.0[3]),
                );
                return (z_al, None, None);
            }
        },
        (None, None) => {
            ctx.note(
                "adhesion_utilization",
                "no peak adhesion coefficient k: give --mu K, or put mu in the run metadata",
            );
            return (z_al, None, None);
        }
    };
    (z_al, k, z_al.zip(k).map(|(z, k)| z / k))
}
