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

use super::adhesion::Window;
use super::{StopContext, WheelSlip};
use crate::metrics_config::WheelChoice;
use crate::run::{Signal, Source, Wheel};
use crate::sensor::{significant, Channel, Recording};
use crate::signal::{local_line, segments};

/// The noise (standard deviation) left on a slip reference, m/s: 0.1 % slip at 20 km/h.
pub const REFERENCE_NOISE_MPS: f64 = 0.005;
/// The widest window a slip reference is smoothed over, s.
pub const MAX_REFERENCE_WINDOW_S: f64 = 0.5;

/// The slip band ABS aims for, %.
pub const OPTIMAL_BAND_PCT: (f64, f64) = (10.0, 20.0);

/// Each wheel's slip figures over the 40→20 km/h window: every wheel `None` without a window, and a
/// wheel `None`, with a note, without its speed or its reference. With them, the standard
/// uncertainty of each wheel's figures (see [`uncertainty`]).
pub fn compute(
    ctx: &mut StopContext,
    window: Option<Window>,
) -> (BTreeMap<Wheel, Option<WheelSlip>>, BTreeMap<Wheel, SlipU>) {
    let (mut out, mut u) = (BTreeMap::new(), BTreeMap::new());
    let Some(window) = window else {
        for wheel in Wheel::ALL {
            out.insert(wheel, None);
        }
        return (out, u);
    };
    let time = &ctx.run.time_s;
    // Only the samples of the window (and one either side) are turned into slip.
    let lo = time
        .partition_point(|&t| t < window.t40_s)
        .saturating_sub(1);
    let hi = (time.partition_point(|&t| t <= window.t20_s) + 1).min(time.len());
    // On the road the four wheels share one reference.
    let (run, reference) = (ctx.run, ctx.reference);
    let road_reference = (run.source() == Source::Road).then(|| {
        reference_for_slip(
            ctx,
            &reference.speed_mps,
            &reference.description,
            lo..hi,
            Some(ctx.speed_channel),
        )
    });
    for wheel in Wheel::ALL {
        let figures = wheel_slip(ctx, wheel, window, lo..hi, road_reference.as_ref());
        out.insert(wheel, figures.map(|(f, _)| f));
        if let Some((_, wheel_u)) = figures {
            u.insert(wheel, wheel_u);
        }
    }
    (out, u)
}

/// A slip reference at the window's samples, and what its noise is.
struct SlipReference {
    /// The reference speed at the samples, m/s.
    values: Vec<f64>,
    /// The reference channel as recorded (its updates' noise and period).
    channel: Channel,
    /// The noise left on `values`, m/s (less than the channel's where it was smoothed).
    sigma_mps: f64,
}

fn wheel_slip(
    ctx: &mut StopContext,
    wheel: Wheel,
    window: Window,
    samples: std::ops::Range<usize>,
    road_reference: Option<&SlipReference>,
) -> Option<(WheelSlip, SlipU)> {
    let run = ctx.run;
    let key = format!("wheels.{wheel}");
    let Some(wheel_speed) = run.get(Signal::WheelSpeed(wheel)) else {
        ctx.note(
            &key,
            missing_wheels(run).unwrap_or_else(|| format!("no wheel_speed_{wheel}_mps")),
        );
        return None;
    };
    let drum_reference;
    let reference = match road_reference {
        Some(r) => r,
        None => match run.get(Signal::DrumSpeed(wheel)) {
            Some(d) => {
                drum_reference = reference_for_slip(
                    ctx,
                    d,
                    &Signal::DrumSpeed(wheel).canonical(),
                    samples.clone(),
                    None,
                );
                &drum_reference
            }
            None => {
                ctx.note(
                    &key,
                    format!("bench run without drum_speed_{wheel}_mps, the wheel's slip reference"),
                );
                return None;
            }
        },
    };
    let time = &run.time_s;
    let (lo, hi) = (samples.start, samples.end);
    let slip: Vec<f64> = (lo..hi)
        .map(|i| {
            let r = reference.values[i - lo];
            if r > 0.0 {
                (r - wheel_speed[i]) / r * 100.0
            } else {
                f64::NAN
            }
        })
        .collect();
    let (mut duration, mut square, mut inside) = (0.0, 0.0, 0.0);
    for (dt, a, b) in segments(&time[lo..hi], &slip, window.t40_s, window.t20_s) {
        duration += dt;
        square += dt * (a * a + a * b + b * b) / 3.0;
        inside += dt * fraction_in_band(a, b, OPTIMAL_BAND_PCT);
    }
    if !(duration > 0.0) || !square.is_finite() {
        ctx.note(
            &key,
            "the reference speed is not positive inside the 40→20 km/h window",
        );
        return None;
    }
    let figures = WheelSlip {
        slip_rms_pct: (square / duration).sqrt(),
        slip_optimal_pct: inside / duration * 100.0,
    };
    let wheel_channel = Channel::estimate(&time[samples.clone()], &wheel_speed[samples]);
    let noise = SlipNoise {
        wheel: wheel_channel,
        reference_update_sigma: reference.channel.update_sigma,
        reference_update_period_s: reference.channel.update_period_s,
        reference_sigma: reference.sigma_mps,
    };
    let u = uncertainty(
        &time[lo..hi],
        &slip,
        &reference.values,
        window,
        figures,
        &noise,
    );
    Some((figures, u))
}

/// What the noise on a wheel's slip is made of.
struct SlipNoise {
    /// The wheel speed channel over the window.
    wheel: Channel,
    /// One update's noise of the reference as recorded, m/s, and its update period, s: what the
    /// integral of the reference's noise over the window depends on, smoothed or not.
    reference_update_sigma: f64,
    reference_update_period_s: f64,
    /// The noise left on the reference the slip is taken against, m/s.
    reference_sigma: f64,
}

/// The standard uncertainty of a wheel's slip figures from the noise of the wheel speed and of
/// its reference (docs/figures.md, "Uncertainty"). The noise σ_s of the slip at each sample is
/// 100·√(σ_w² + ((100 − s)/100 · σ_r)²)/v_r. RMS: R² is the mean of (s + n)², whose noise term
/// 2·mean(s·n) has the variance (4/T²)·Σ Δ·∫ s²·σ² dt over the wheel's and the reference's
/// noise (Δ their update periods), and whose mean(n²) adds mean(σ_s²) (a bias, taken into u
/// rather than subtracted). Share at 10–20 %: each piece of the window is inside the band with
/// probability p from a normal σ_s about the measured slip, and the share's variance is
/// Σ p(1 − p)·dt·Δ / T².
fn uncertainty(
    time_s: &[f64],
    slip: &[f64],
    reference: &[f64],
    window: Window,
    figures: WheelSlip,
    noise: &SlipNoise,
) -> SlipU {
    let sigma_w = noise.wheel.update_sigma;
    let per_sample = |i: usize| {
        let (s, r) = (slip[i], reference[i]);
        let wheel = 100.0 * sigma_w / r;
        let reference_raw = (100.0 - s) * noise.reference_update_sigma / r;
        let reference_left = (100.0 - s) * noise.reference_sigma / r;
        (
            wheel * wheel,
            reference_raw * reference_raw,
            reference_left * reference_left,
        )
    };
    let (wheel_var, reference_var, left_var): (Vec<f64>, Vec<f64>, Vec<f64>) = {
        let mut out = (
            Vec::with_capacity(slip.len()),
            Vec::with_capacity(slip.len()),
            Vec::with_capacity(slip.len()),
        );
        for i in 0..slip.len() {
            let (a, b, c) = per_sample(i);
            out.0.push(a);
            out.1.push(b);
            out.2.push(c);
        }
        out
    };
    let pieces =
        |values: &[f64]| segments(time_s, values, window.t40_s, window.t20_s).collect::<Vec<_>>();
    let (s_pieces, w_pieces, r_pieces, l_pieces) = (
        pieces(slip),
        pieces(&wheel_var),
        pieces(&reference_var),
        pieces(&left_var),
    );
    let correlation_s = noise
        .wheel
        .update_period_s
        .max(noise.reference_update_period_s);
    let (mut duration, mut wheel_term, mut reference_term, mut mean_var, mut share_var) =
        (0.0, 0.0, 0.0, 0.0, 0.0);
    for (((&(dt, a, b), &(_, wa, wb)), &(_, ra, rb)), &(_, la, lb)) in
        s_pieces.iter().zip(&w_pieces).zip(&r_pieces).zip(&l_pieces)
    {
        let (s, var_w, var_r, var_left) = (
            0.5 * (a + b),
            0.5 * (wa + wb),
            0.5 * (ra + rb),
            0.5 * (la + lb),
        );
        duration += dt;
        wheel_term += dt * s * s * var_w;
        reference_term += dt * s * s * var_r;
        mean_var += dt * (var_w + var_left);
        let sigma = (var_w + var_left).sqrt();
        if sigma > 0.0 {
            let p = normal_share(s, sigma, OPTIMAL_BAND_PCT);
            share_var += p * (1.0 - p) * dt * correlation_s.max(dt);
        }
    }
    if !(duration > 0.0) {
        return SlipU {
            figures: WheelSlip {
                slip_rms_pct: f64::NAN,
                slip_optimal_pct: f64::NAN,
            },
            rms_from_reference_pct: 0.0,
            rms_bias_pct: 0.0,
        };
    }
    let r = figures.slip_rms_pct;
    let mean_var = mean_var / duration;
    // Straight lines between samples cut the arcs of a slip that oscillates (ABS): over a
    // piece the chord is off the curve by s''·Δ²/12 on average, which moves R² by
    // (1/6T)·Σ s·Δ²s''·Δ, read from the second differences of the trace (none at its ends).
    let curvature = (1..slip.len().saturating_sub(1))
        .filter(|&i| time_s[i] >= window.t40_s && time_s[i] <= window.t20_s)
        .map(|i| {
            let (h1, h2) = (time_s[i] - time_s[i - 1], time_s[i + 1] - time_s[i]);
            // Δ²·s'' from the three samples around i, on their own spacing.
            let second =
                2.0 * (h1 * slip[i + 1] - (h1 + h2) * slip[i] + h2 * slip[i - 1]) / (h1 + h2);
            slip[i] * second * 0.5 * (h1 + h2)
        })
        .sum::<f64>()
        / (6.0 * duration);
    let (rms_u, rms_u_reference, rms_bias_pct) = if r > 0.0 {
        let own = 4.0 / (duration * duration) * noise.wheel.update_period_s * wheel_term;
        let reference =
            4.0 / (duration * duration) * noise.reference_update_period_s * reference_term;
        let bias = (mean_var + curvature) / (2.0 * r);
        (
            ((own + reference).sqrt() / (2.0 * r)).hypot(bias),
            reference.sqrt() / (2.0 * r),
            bias,
        )
    } else {
        (mean_var.sqrt(), 0.0, 0.0)
    };
    SlipU {
        figures: WheelSlip {
            slip_rms_pct: rms_u,
            slip_optimal_pct: 100.0 * share_var.sqrt() / duration,
        },
        rms_from_reference_pct: rms_u_reference,
        rms_bias_pct,
    }
}

/// The standard uncertainty of a wheel's slip figures, and the part of the RMS's that the noise
/// of its reference makes: on the road the four wheels share one, so that part does not average
/// out over them.
#[derive(Debug, Clone, Copy)]
pub struct SlipU {
    /// The uncertainty of each figure, %.
    pub figures: WheelSlip,
    /// The reference's part of the RMS's uncertainty, %.
    pub rms_from_reference_pct: f64,
    /// The RMS's expected offset, %, signed: what the noise adds to it and what straight lines
    /// through a curved trace take from it. The same on every wheel alike, it does not average out.
    pub rms_bias_pct: f64,
}

/// The probability that a normal value of mean `mean` and deviation `sigma` lies in `[lo, hi]`.
fn normal_share(mean: f64, sigma: f64, (lo, hi): (f64, f64)) -> f64 {
    let cdf = |x: f64| {
        0.5 * statrs::function::erf::erfc(-(x - mean) / (sigma * std::f64::consts::SQRT_2))
    };
    (cdf(hi) - cdf(lo)).clamp(0.0, 1.0)
}

/// The reference speed at the given samples, for slip: as recorded, or smoothed (see the module
/// notes), with a note saying so.
fn reference_for_slip(
    ctx: &mut StopContext,
    reference: &[f64],
    name: &str,
    samples: std::ops::Range<usize>,
    channel: Option<Channel>,
) -> SlipReference {
    let run = ctx.run;
    let time = &run.time_s;
    let t0 = ctx.stop.t0_s;
    let t_end = ctx.stop.t_end_s.unwrap_or(time[time.len() - 1]);
    let braking = time.partition_point(|&t| t < t0)..time.partition_point(|&t| t <= t_end);
    // The reference speed's channel is the stop's, examined already; a drum's is its own.
    let channel =
        channel.unwrap_or_else(|| Channel::estimate(&time[braking.clone()], &reference[braking]));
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
            SlipReference {
                values,
                channel,
                sigma_mps: channel.level_sigma(half_width),
            }
        }
        None => SlipReference {
            values: reference[samples].to_vec(),
            channel,
            sigma_mps: channel.update_sigma,
        },
    }
}

/// A slip reference smoothed at the samples `at` of `time_s`, and the half width used; `None` when the channel is
/// updated at every sample and its noise is already below [`REFERENCE_NOISE_MPS`], so that it is
/// used as recorded. The window spans at least four updates of a held or interpolated channel
/// and two samples otherwise, and at most [`MAX_REFERENCE_WINDOW_S`].
pub fn smoothed_reference(
    channel: &Channel,
    time_s: &[f64],
    values: &[f64],
    at: std::ops::Range<usize>,
) -> Option<(Vec<f64>, f64)> {
    let held = channel.recording == Recording::Held;
    if !held && channel.update_sigma <= REFERENCE_NOISE_MPS {
        return None;
    }
    let least = if channel.recording == Recording::Sampled {
        2.0 * channel.sample_step_s
    } else {
        2.0 * channel.update_period_s
    };
    let half_width = channel
        .level_half_width(REFERENCE_NOISE_MPS)
        .max(least)
        .min(0.5 * MAX_REFERENCE_WINDOW_S);
    let (update_time, update_values) = channel.updates(time_s, values);
    let smooth = at
        .map(|i| {
            local_line(&update_time, &update_values, time_s[i], half_width)
                .map_or(values[i], |(level, _)| level)
        })
        .collect();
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

/// "the log has no wheel speed (wheel_speed_{fl,fr,rl,rr}_mps)" when it has none at all: a channel
/// the log lacks is named once, not once per wheel.
fn missing_wheels(run: &crate::run::Run) -> Option<String> {
    (!Wheel::ALL.iter().any(|&w| run.has(Signal::WheelSpeed(w)))).then(|| {
        "the log has no wheel speed (wheel_speed_{fl,fr,rl,rr}_mps): no slip figures".to_string()
    })
}

/// The headline figures: the chosen wheel, or the mean of the wheels that have figures.
pub fn headline(
    ctx: &mut StopContext,
    wheels: &BTreeMap<Wheel, Option<WheelSlip>>,
) -> (Option<f64>, Option<f64>) {
    match ctx.cfg.wheel {
        WheelChoice::One(w) => {
            let figures = wheels.get(&w).copied().flatten();
            if figures.is_none() && !ctx.notes.contains_key("slip_rms_pct") {
                ctx.note(
                    "slip_rms_pct",
                    format!("no slip figures for the chosen wheel {w}"),
                );
            }
            (
                figures.map(|f| f.slip_rms_pct),
                figures.map(|f| f.slip_optimal_pct),
            )
        }
        WheelChoice::Mean => {
            let present: Vec<WheelSlip> = wheels.values().flatten().copied().collect();
            if present.is_empty() {
                if !ctx.notes.contains_key("slip_rms_pct") {
                    let why = missing_wheels(ctx.run)
                        .unwrap_or_else(|| "no wheel has slip figures".to_string());
                    ctx.note("slip_rms_pct", why.clone());
                    ctx.note("slip_optimal_pct", why);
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

/// The standard uncertainty of the headline figures: the chosen wheel's, or that of the mean of
/// the wheels that have figures: their own noise averages over them, and on the road the part
/// of their shared reference does not; `None` without figures.
pub fn headline_u(
    ctx: &StopContext,
    wheels: &BTreeMap<Wheel, Option<WheelSlip>>,
    u: &BTreeMap<Wheel, SlipU>,
) -> Option<WheelSlip> {
    match ctx.cfg.wheel {
        WheelChoice::One(w) => u.get(&w).map(|u| u.figures),
        WheelChoice::Mean => {
            let present: Vec<SlipU> = wheels
                .iter()
                .filter(|(_, f)| f.is_some())
                .filter_map(|(w, _)| u.get(w).copied())
                .collect();
            if present.is_empty() {
                return None;
            }
            let n = present.len() as f64;
            let shared = ctx.run.source() == Source::Road;
            // Each wheel's own noise averages out; the shared reference's and the offsets do not.
            let reference = |w: &SlipU| {
                if shared {
                    w.rms_from_reference_pct
                } else {
                    0.0
                }
            };
            let own = present
                .iter()
                .map(|w| {
                    (w.figures.slip_rms_pct.powi(2) - reference(w).powi(2) - w.rms_bias_pct.powi(2))
                        .max(0.0)
                })
                .sum::<f64>();
            let common = present.iter().map(reference).sum::<f64>() / n;
            let bias = present.iter().map(|w| w.rms_bias_pct).sum::<f64>() / n;
            let rms = (own.sqrt() / n).hypot(common).hypot(bias);
            let optimal = present
                .iter()
                .map(|w| w.figures.slip_optimal_pct.powi(2))
                .sum::<f64>()
                .sqrt()
                / n;
            Some(WheelSlip {
                slip_rms_pct: rms,
                slip_optimal_pct: optimal,
            })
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
