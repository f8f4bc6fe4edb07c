//! Wheel slip over the 40→20 km/h window: RMS and the share of time at 10–20 % slip.
//!
//! s = (v_ref − v_wheel) / v_ref · 100 %, v_ref the vehicle speed on the road and the wheel's own
//! drum on the bench. Both figures integrate the piecewise-linear slip trace exactly, so they do
//! not depend on where the samples fall.

use std::collections::BTreeMap;

use super::{StopContext, WheelSlip};
use super::adhesion::Window;
use crate::config::WheelChoice;
use crate::run::{Signal, Source, Wheel};
use crate::signal::segments;

/// The slip band ABS aims for, %.
pub const OPTIMAL_BAND_PCT: (f64, f64) = (10.0, 20.0);

pub fn compute(ctx: &mut StopContext, window: Option<Window>) -> BTreeMap<&'static str, Option<WheelSlip>> {
    let mut out = BTreeMap::new();
    for wheel in Wheel::ALL {
        let figures = window.and_then(|w| wheel_slip(ctx, wheel, w));
        out.insert(wheel.name(), figures);
    }
    out
}

fn wheel_slip(ctx: &mut StopContext, wheel: Wheel, window: Window) -> Option<WheelSlip> {
    let run = ctx.run;
    let key = format!("wheels.{wheel}");
    let Some(wheel_speed) = run.get(Signal::WheelSpeed(wheel)) else {
        ctx.note(&key, format!("no wheel_speed_{wheel}_mps"));
        return None;
    };
    let reference = match run.source() {
        Source::Bench => match run.get(Signal::DrumSpeed(wheel)) {
            Some(d) => d,
            None => {
                ctx.note(&key, format!("bench run without drum_speed_{wheel}_mps, the wheel's slip reference"));
                return None;
            }
        },
        Source::Road => &ctx.reference.speed_mps,
    };
    let time = &run.time_s;
    // Only the samples of the window (and one either side) are turned into slip.
    let lo = time.partition_point(|&t| t < window.t40_s).saturating_sub(1);
    let hi = (time.partition_point(|&t| t <= window.t20_s) + 1).min(time.len());
    let slip: Vec<f64> = (lo..hi)
        .map(|i| if reference[i] > 0.0 { (reference[i] - wheel_speed[i]) / reference[i] * 100.0 } else { f64::NAN })
        .collect();
    let (mut duration, mut square, mut inside) = (0.0, 0.0, 0.0);
    for (dt, a, b) in segments(&time[lo..hi], &slip, window.t40_s, window.t20_s) {
        duration += dt;
        square += dt * (a * a + a * b + b * b) / 3.0;
        inside += dt * fraction_in_band(a, b, OPTIMAL_BAND_PCT);
    }
    if !(duration > 0.0) || !square.is_finite() {
        ctx.note(&key, "the reference speed is not positive inside the 40→20 km/h window");
        return None;
    }
    Some(WheelSlip { slip_rms_pct: (square / duration).sqrt(), slip_optimal_pct: inside / duration * 100.0 })
}

/// The fraction of a straight segment from `a` to `b` that lies inside `[lo, hi]`.
fn fraction_in_band(a: f64, b: f64, (lo, hi): (f64, f64)) -> f64 {
    if a == b {
        return if (lo..=hi).contains(&a) { 1.0 } else { 0.0 };
    }
    let (u1, u2) = ((lo - a) / (b - a), (hi - a) / (b - a));
    let (start, end) = (u1.min(u2).max(0.0), u1.max(u2).min(1.0));
    (end - start).max(0.0)
}

/// The headline figures: the chosen wheel, or the mean of the wheels that have figures.
pub fn headline(ctx: &mut StopContext, wheels: &BTreeMap<&'static str, Option<WheelSlip>>) -> (Option<f64>, Option<f64>) {
    match ctx.cfg.wheel {
        WheelChoice::One(w) => {
            let figures = wheels.get(w.name()).copied().flatten();
            if figures.is_none() && !ctx.notes.contains_key("slip_rms_pct") {
                ctx.note("slip_rms_pct", format!("no slip figures for the chosen wheel {w}"));
            }
            (figures.map(|f| f.slip_rms_pct), figures.map(|f| f.slip_optimal_pct))
        }
        WheelChoice::Mean => {
            let present: Vec<WheelSlip> = wheels.values().flatten().copied().collect();
            if present.is_empty() {
                if !ctx.notes.contains_key("slip_rms_pct") {
                    ctx.note("slip_rms_pct", "no wheel has slip figures");
                }
                return (None, None);
            }
            let n = present.len() as f64;
            (
                Some(present.iter().map(|f| f.slip_rms_pct).sum::<f64>() / n),
                Some(present.iter().map(|f| f.slip_optimal_pct).sum::<f64>() / n),
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::fraction_in_band;

    #[test]
    fn band_fractions() {
        assert_eq!(fraction_in_band(0.0, 30.0, (10.0, 20.0)), 1.0 / 3.0);
        assert_eq!(fraction_in_band(30.0, 0.0, (10.0, 20.0)), 1.0 / 3.0);
        assert_eq!(fraction_in_band(12.0, 18.0, (10.0, 20.0)), 1.0);
        assert_eq!(fraction_in_band(25.0, 30.0, (10.0, 20.0)), 0.0);
        assert_eq!(fraction_in_band(15.0, 15.0, (10.0, 20.0)), 1.0);
    }
}
