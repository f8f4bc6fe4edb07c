//! Wheel slip over the 40→20 km/h window: RMS and the share of time at 10–20 % slip.
//!
//! s = (v_ref − v_wheel) / v_ref · 100 %, v_ref the vehicle speed on the road and the wheel's own
//! drum on the bench. Both figures integrate the piecewise-linear slip trace exactly, so they do
//! not depend on where the samples fall.
//!
//! The reference is a large mass: its speed is smooth, and what a sensor adds to it (a held CAN
//! value going stale for an update period, white noise) would show as slip. Where the reference
//! is held, or noisier than [`REFERENCE_NOISE_MPS`], it is replaced by a straight line fitted
//! through its own updates around each sample, over the narrowest window that brings its noise
//! to that level ([`smoothed_reference`]). Wheel speeds are used as recorded: ABS cycles are
//! real.

use std::collections::BTreeMap;

use super::{StopContext, WheelSlip};
use super::adhesion::Window;
use super::sensor::{significant, Channel, Recording};
use crate::config::WheelChoice;
use crate::run::{Signal, Source, Wheel};
use crate::signal::{local_line, segments};

/// The noise (standard deviation) left on a slip reference, m/s: 0.1 % slip at 20 km/h.
pub const REFERENCE_NOISE_MPS: f64 = 0.005;
/// The widest window a slip reference is smoothed over, s.
pub const MAX_REFERENCE_WINDOW_S: f64 = 0.5;

/// The slip band ABS aims for, %.
pub const OPTIMAL_BAND_PCT: (f64, f64) = (10.0, 20.0);

/// Each wheel's slip figures over the 40→20 km/h window: every wheel `None` without a window, and a
/// wheel `None`, with a note, without its speed or its reference.
pub fn compute(ctx: &mut StopContext, window: Option<Window>) -> BTreeMap<Wheel, Option<WheelSlip>> {
    let mut out = BTreeMap::new();
    let Some(window) = window else {
        for wheel in Wheel::ALL {
            out.insert(wheel, None);
        }
        return out;
    };
    let time = &ctx.run.time_s;
    // Only the samples of the window (and one either side) are turned into slip.
    let lo = time.partition_point(|&t| t < window.t40_s).saturating_sub(1);
    let hi = (time.partition_point(|&t| t <= window.t20_s) + 1).min(time.len());
    // On the road the four wheels share one reference.
    let (run, reference) = (ctx.run, ctx.reference);
    let road_reference =
        (run.source() == Source::Road).then(|| reference_for_slip(ctx, &reference.speed_mps, &reference.description, lo..hi));
    for wheel in Wheel::ALL {
        let figures = wheel_slip(ctx, wheel, window, lo..hi, road_reference.as_deref());
        out.insert(wheel, figures);
    }
    out
}

fn wheel_slip(ctx: &mut StopContext, wheel: Wheel, window: Window, samples: std::ops::Range<usize>, road_reference: Option<&[f64]>) -> Option<WheelSlip> {
    let run = ctx.run;
    let key = format!("wheels.{wheel}");
    let Some(wheel_speed) = run.get(Signal::WheelSpeed(wheel)) else {
        ctx.note(&key, format!("no wheel_speed_{wheel}_mps"));
        return None;
    };
    let drum_reference;
    let reference = match road_reference {
        Some(r) => r,
        None => match run.get(Signal::DrumSpeed(wheel)) {
            Some(d) => {
                drum_reference = reference_for_slip(ctx, d, &Signal::DrumSpeed(wheel).canonical(), samples.clone());
                &drum_reference
            }
            None => {
                ctx.note(&key, format!("bench run without drum_speed_{wheel}_mps, the wheel's slip reference"));
                return None;
            }
        },
    };
    let time = &run.time_s;
    let (lo, hi) = (samples.start, samples.end);
    let slip: Vec<f64> = (lo..hi)
        .map(|i| {
            let r = reference[i - lo];
            if r > 0.0 { (r - wheel_speed[i]) / r * 100.0 } else { f64::NAN }
        })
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

/// The reference speed at the given samples, for slip: as recorded, or smoothed (see the module
/// notes), with a note saying so.
fn reference_for_slip(ctx: &mut StopContext, reference: &[f64], name: &str, samples: std::ops::Range<usize>) -> Vec<f64> {
    let run = ctx.run;
    let time = &run.time_s;
    let t0 = ctx.stop.t0_s;
    let t_end = ctx.stop.t_end_s.unwrap_or(time[time.len() - 1]);
    let braking = time.partition_point(|&t| t < t0)..time.partition_point(|&t| t <= t_end);
    let channel = Channel::estimate(&time[braking.clone()], &reference[braking]);
    // The 40→20 km/h window may reach past the stop's own samples (a stop speed above 20 km/h,
    // a speed that rose again after the stop's end): the reference is smoothed over both.
    let window = ctx.window.start.min(samples.start)..ctx.window.end.max(samples.end);
    let inside = samples.start - window.start..samples.end - window.start;
    match smoothed_reference(&channel, &time[window.clone()], &reference[window], inside) {
        Some((values, half_width)) => {
            ctx.note(
                "reference",
                format!(
                    "for slip, {name} is a local linear fit over {} s around each sample (noise left {} m/s); {name}: {}; wheel speeds as recorded",
                    significant(2.0 * half_width),
                    significant(channel.level_sigma(half_width)),
                    channel.describe("m/s")
                ),
            );
            values
        }
        None => reference[samples].to_vec(),
    }
}

/// A slip reference smoothed at the samples `at` of `time_s`, and the half width used; `None` when the channel is
/// updated at every sample and its noise is already below [`REFERENCE_NOISE_MPS`], so that it is
/// used as recorded. The window spans at least four updates of a held or interpolated channel
/// and two samples otherwise, and at most [`MAX_REFERENCE_WINDOW_S`].
pub fn smoothed_reference(channel: &Channel, time_s: &[f64], values: &[f64], at: std::ops::Range<usize>) -> Option<(Vec<f64>, f64)> {
    let held = channel.recording == Recording::Held;
    if !held && channel.update_sigma <= REFERENCE_NOISE_MPS {
        return None;
    }
    let least = if channel.recording == Recording::Sampled { 2.0 * channel.sample_step_s } else { 2.0 * channel.update_period_s };
    let half_width = channel.level_half_width(REFERENCE_NOISE_MPS).max(least).min(0.5 * MAX_REFERENCE_WINDOW_S);
    let (update_time, update_values) = channel.updates(time_s, values);
    let smooth =
        at.map(|i| local_line(&update_time, &update_values, time_s[i], half_width).map_or(values[i], |(level, _)| level)).collect();
    Some((smooth, half_width))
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
pub fn headline(ctx: &mut StopContext, wheels: &BTreeMap<Wheel, Option<WheelSlip>>) -> (Option<f64>, Option<f64>) {
    match ctx.cfg.wheel {
        WheelChoice::One(w) => {
            let figures = wheels.get(&w).copied().flatten();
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
