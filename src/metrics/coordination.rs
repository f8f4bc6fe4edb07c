//! Peak deceleration and coordination time, both read from one deceleration estimate per stop
//! that follows the vehicle, not the sensor (docs/figures.md, "Deceleration estimate").
//!
//! A short finite difference measures the sensor: on a 30 Hz CAN speed held in a 1 kHz log, a
//! 0.1 s window holds three or four updates, and reads 6 or 8 m/s² where the car brakes at 6;
//! white noise of 0.02 m/s at 1 kHz lifts the maximum of such a trace by a fifth. So the channel
//! is looked at first ([`Channel`]: its real update rate, quantisation step and noise, over the
//! stop's braking part), the estimate is built from the sensor's own updates only (a held value
//! is one update, not thirty), and its window is sized from what was found:
//!
//! - speed: the slope of a straight line fitted to the updates within ±w/2, weighted 1 − u²
//!   ([`local_line`]); accelerometer: the biweight mean of −accel_x within ±w/2
//!   ([`local_mean`]), the same smoothing the line's slope applies to a speed;
//! - w is the narrowest window whose estimate has a noise (from the update rate, the noise σ
//!   and the rounding step q/√12) of at most [`NOISE_FRACTION`] of the stop's deceleration level
//!   (the MFDD), and never asks for less than [`NOISE_FLOOR_MPS2`]; it spans at least
//!   [`MIN_UPDATES`] update periods, and stays within [`MIN_WINDOW_S`]..[`MAX_WINDOW_S`];
//!   `--decel-window` forces it.
//!
//! The peak is the maximum of that estimate over the stop. The maximum of a noisy trace is
//! biased upwards by about 2.5–3 standard deviations of its noise over a stop's plateau; nothing
//! is subtracted for that — the window is chosen so that this bias stays near 2 % of the level.
//! A wider window would cut it further but smear the rise of the deceleration, which is what
//! the coordination time measures: the window is the narrowest that meets the noise target.

use std::borrow::Cow;

use super::StopContext;
use crate::metrics_config::DecelSource;
use crate::run::Signal;
use crate::sensor::{significant, Channel};
use crate::signal::{first_rise_above, local_line, local_mean};

/// The estimate's noise (standard deviation), as a fraction of the stop's deceleration level.
pub const NOISE_FRACTION: f64 = 0.0075;
/// ... but never asked to be below this, m/s².
pub const NOISE_FLOOR_MPS2: f64 = 0.02;
/// The window's bounds, s: the narrowest is the conventional 0.1 s, which leaves the body's
/// pitch and suspension oscillations out of the figure.
pub const MIN_WINDOW_S: f64 = 0.1;
/// The widest window, s.
pub const MAX_WINDOW_S: f64 = 1.0;
/// The window spans at least this many of the channel's update periods.
pub const MIN_UPDATES: f64 = 4.0;

/// The figures read from a stop's deceleration estimate.
pub struct DecelFigures {
    /// Maximum of the estimate over the stop, m/s²; `None` when the stop has too few updates for an
    /// estimate.
    pub peak_decel_mps2: Option<f64>,
    /// t0 to the first time the estimate reaches 75 % of the MFDD, s; `None` without the MFDD or
    /// when it is never reached.
    pub coordination_time_s: Option<f64>,
}

/// A stop's deceleration estimate on a grid from t0 to the stop's end.
struct DecelTrace {
    time_s: Vec<f64>,
    decel_mps2: Vec<f64>,
    /// How it was made, for the notes.
    description: String,
}

/// Peak deceleration over the stop, and the coordination time: t0 to the first time the
/// deceleration reaches 75 % of the MFDD. `level_mps2` (the MFDD, else the mean deceleration)
/// sizes the estimate's window.
pub fn compute(
    ctx: &mut StopContext,
    mfdd_mps2: Option<f64>,
    level_mps2: Option<f64>,
) -> DecelFigures {
    let trace = decel_trace(ctx, level_mps2);
    let t0 = ctx.stop.t0_s;
    let peak = trace
        .decel_mps2
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let peak = peak.is_finite().then_some(peak);
    match peak {
        Some(_) => ctx.note(
            "peak_decel_mps2",
            format!(
                "{}; the coordination time is read from the same estimate",
                trace.description
            ),
        ),
        None => ctx.note(
            "peak_decel_mps2",
            format!(
                "{}: too few updates in the stop for an estimate",
                trace.description
            ),
        ),
    }
    let coordination = match (mfdd_mps2, peak) {
        (Some(mfdd), Some(_)) => {
            let t = first_rise_above(&trace.time_s, &trace.decel_mps2, 0.75 * mfdd, t0);
            if t.is_none() {
                ctx.note(
                    "coordination_time_s",
                    "the deceleration never reached 75 % of the MFDD",
                );
            }
            t.map(|t| t - t0)
        }
        (Some(_), None) => {
            ctx.note(
                "coordination_time_s",
                "no deceleration estimate (see peak_decel_mps2)",
            );
            None
        }
        (None, _) => {
            ctx.note("coordination_time_s", "needs the MFDD");
            None
        }
    };
    DecelFigures {
        peak_decel_mps2: peak,
        coordination_time_s: coordination,
    }
}

fn decel_trace(ctx: &StopContext, level_mps2: Option<f64>) -> DecelTrace {
    let run = ctx.run;
    let w = ctx.window.clone();
    let time = &run.time_s[w.clone()];
    let t0 = ctx.stop.t0_s;
    let t_end = ctx.stop.t_end_s.unwrap_or(time[time.len() - 1]);
    let (name, values, unit): (&str, Cow<[f64]>, &str) = match ctx.cfg.decel_source {
        DecelSource::Speed => (
            &ctx.reference.description,
            Cow::Borrowed(&ctx.reference.speed_mps[w.clone()]),
            "m/s",
        ),
        DecelSource::Accel => {
            // Checked for the whole run before any stop is measured.
            let accel = run.get(Signal::AccelX).expect("accel_x_mps2 present");
            ("accel_x_mps2", Cow::Borrowed(&accel[w.clone()]), "m/s²")
        }
    };
    // The channel as it moves: from onset to the stop's end.
    let braking = time.partition_point(|&t| t < t0)..time.partition_point(|&t| t <= t_end);
    let channel = match ctx.cfg.decel_source {
        DecelSource::Speed => ctx.speed_channel,
        DecelSource::Accel => Channel::estimate(&time[braking.clone()], &values[braking]),
    };
    let (update_time, update_values) = channel.updates(time, &values);

    let target = level_mps2.map_or(NOISE_FLOOR_MPS2, |a| {
        (NOISE_FRACTION * a).max(NOISE_FLOOR_MPS2)
    });
    let (half_width, noise) =
        match ctx.cfg.decel_source {
            DecelSource::Speed => {
                let h = ctx.cfg.decel_window_s.map(|w| 0.5 * w).unwrap_or_else(|| {
                    bounded_half_width(&channel, channel.slope_half_width(target))
                });
                (h, channel.slope_sigma(h))
            }
            DecelSource::Accel => {
                let h = ctx.cfg.decel_window_s.map(|w| 0.5 * w).unwrap_or_else(|| {
                    bounded_half_width(&channel, channel.mean_half_width(target))
                });
                (h, channel.mean_sigma(h))
            }
        };
    let width = 2.0 * half_width;
    let estimator = match ctx.cfg.decel_source {
        DecelSource::Speed => format!("local linear fit to {name} over {} s", significant(width)),
        DecelSource::Accel => format!("mean of −accel_x_mps2 over {} s", significant(width)),
    };
    let (noise_text, target_text) = (significant(noise), significant(target));
    let why = if ctx.cfg.decel_window_s.is_some() {
        format!("width forced by --decel-window, estimate noise {noise_text} m/s²")
    } else if noise > 1.01 * target {
        format!("the widest allowed, estimate noise {noise_text} m/s², above the target {target_text} m/s²")
    } else if noise < 0.99 * target {
        format!("the narrowest allowed, at least {MIN_WINDOW_S} s and {MIN_UPDATES} updates; estimate noise {noise_text} m/s², within the target {target_text} m/s²")
    } else {
        format!("sized for an estimate noise of {target_text} m/s²")
    };
    let mut description = format!("{estimator} ({why}); {name}: {}", channel.describe(unit));
    if width < MIN_UPDATES * channel.update_period_s {
        description.push_str(&format!(
            "; the window spans fewer than {MIN_UPDATES} updates"
        ));
    }

    // A grid fine enough for the smooth estimate: a tenth of the half width (its maximum and
    // its crossing, interpolated, are then off by well under 0.1 %). Where the channel has no
    // update within the window (a stretch where the log's clock jumped) there is no estimate:
    // the grid goes on where the window reaches the next update, so that the work follows the
    // updates, not the length of the stretch.
    let step = half_width / 10.0;
    // Grid points t0 + k·step for k < count, then t_end. The cast saturates (NaN: 0) and the
    // count stays below usize::MAX, so that k, which runs to count + 1, cannot overflow. A stop
    // of more steps than that (its clock jumped by 1e17 s or more) has its grid cut there, then
    // its last point at t_end.
    let count = (((t_end - t0) / step).floor() as usize)
        .saturating_add(1)
        .min(usize::MAX - 1);
    let (mut grid, mut decel) = (Vec::new(), Vec::new());
    let mut k = 0;
    while k <= count {
        let t = if k < count {
            t0 + k as f64 * step
        } else {
            t_end
        };
        k += 1;
        if grid.last().is_some_and(|&last| t <= last) {
            continue;
        }
        let next_update = update_time.partition_point(|&u| u <= t - half_width);
        match update_time.get(next_update) {
            Some(&u) if u >= t + half_width => {
                // Nothing within ±half_width of t: skip to the first grid point whose window holds u.
                k = k.max((((u - half_width - t0) / step).floor() as usize).min(count));
                continue;
            }
            None => k = k.max(count),
            _ => {}
        }
        let estimate = match ctx.cfg.decel_source {
            DecelSource::Speed => {
                local_line(&update_time, &update_values, t, half_width).map(|(_, slope)| -slope)
            }
            DecelSource::Accel => {
                local_mean(&update_time, &update_values, t, half_width).map(|a| -a)
            }
        };
        if let Some(d) = estimate {
            grid.push(t);
            decel.push(d);
        }
    }
    DecelTrace {
        time_s: grid,
        decel_mps2: decel,
        description,
    }
}

/// The noise-sized half width within the bounds: at least [`MIN_UPDATES`] update periods and
/// [`MIN_WINDOW_S`] wide, at most [`MAX_WINDOW_S`].
fn bounded_half_width(channel: &Channel, noise_half_width_s: f64) -> f64 {
    let least = (0.5 * MIN_WINDOW_S).max(0.5 * MIN_UPDATES * channel.update_period_s);
    noise_half_width_s.max(least).min(0.5 * MAX_WINDOW_S)
}
