//! The standard uncertainty (k = 1) of a stop's figures (docs/figures.md, "Uncertainty"), keyed
//! like the figures. It is built from what the log itself says of how well each figure is known:
//!
//! - the onset: 0 for a trigger known at its own time; for an interpolated threshold crossing of
//!   the pedal force or a brake pressure, that signal's noise over its slope; for the first sample
//!   of a sampled trigger, whose edge lies anywhere in the sample period before it, the RMS of
//!   that error, period/√3;
//! - each crossing of a speed level (the stop's end, v_b and v_e of the MFDD, 40 and 20 km/h): the
//!   noise of the reference speed, measured over the stop as the scatter of the sensor's updates
//!   about a local curve ([`Channel::estimate`]), through the straight line the crossing was
//!   placed by (its leverage at the crossing, over its slope), counting the sensor's updates and
//!   not the log's samples of a held or interpolated speed;
//! - the integral of that noise over a distance, σ·√(update period · duration).
//!
//! These are propagated to time, distance, MFDD, z_AL and ε by first-order (linear) propagation,
//! the sources taken as independent. Peak deceleration and coordination time carry none: the
//! maximum of an estimate over a stop, and the time it first reaches a level, are not figures a
//! local noise propagates to simply. The slip figures' uncertainty is worked out with the slip
//! itself ([`super::slip`]).

use std::collections::BTreeMap;

use super::slip::SlipU;
use super::{StopContext, StopMetrics, WheelSlip};
use crate::run::{Signal, Wheel};
use crate::sensor::Channel;
use crate::signal::{fall_crossing, linear_fit, Crossing};
use crate::stops::{onset_signal, OnsetSource};
use crate::units::kmh_to_mps;

/// The noise of a speed (or distance) channel over a stop, as the crossings need it.
#[derive(Debug, Clone, Copy)]
pub struct Noise {
    /// One update's standard deviation, in the channel's unit.
    pub sigma: f64,
    /// Time between the sensor's updates, s.
    pub update_period_s: f64,
    /// How many log samples one update spans (1 when every sample is an update).
    pub samples_per_update: f64,
}

impl Noise {
    /// The noise of `values` over the samples from `from_s` to `to_s`.
    pub fn of(time_s: &[f64], values: &[f64], from_s: f64, to_s: f64) -> Noise {
        let range = time_s.partition_point(|&t| t < from_s)..time_s.partition_point(|&t| t <= to_s);
        Noise::of_channel(&Channel::estimate(&time_s[range.clone()], &values[range]))
    }

    /// The noise of a channel already examined.
    pub fn of_channel(channel: &Channel) -> Noise {
        let samples_per_update = if channel.sample_step_s > 0.0 {
            (channel.update_period_s / channel.sample_step_s).max(1.0)
        } else {
            1.0
        };
        Noise {
            sigma: channel.update_sigma,
            update_period_s: channel.update_period_s,
            samples_per_update,
        }
    }

    /// The standard uncertainty of the time a crossing was placed at, s: the noise at the
    /// crossing through the line's leverage there, over its slope. A crossing taken from the
    /// smoothed signal (no line) is known to a sample step's rounding, step/√12.
    pub fn of_crossing(&self, crossing: &Crossing, sample_step_s: f64) -> f64 {
        match crossing.fit {
            Some(line) => {
                let leverage =
                    line.leverage(crossing.t_s - line.origin_s) * self.samples_per_update;
                self.sigma * leverage.sqrt() / line.slope.abs()
            }
            None => sample_step_s / 12f64.sqrt(),
        }
    }

    /// The standard uncertainty of the integral of the channel over `duration_s`.
    pub fn of_integral(&self, duration_s: f64) -> f64 {
        self.sigma * (self.update_period_s * duration_s.max(0.0)).sqrt()
    }
}

/// The uncertainty of every figure of `m` that has one, keyed like the figures; the headline
/// and per-wheel slip figures' from `slip_u` (keys `slip_rms_pct` and `wheels.fl.slip_rms_pct`).
pub fn of_stop(
    ctx: &StopContext,
    m: &StopMetrics,
    slip_u: &BTreeMap<Wheel, SlipU>,
    headline_u: Option<WheelSlip>,
) -> BTreeMap<String, f64> {
    let mut u = BTreeMap::new();
    let (run, cfg, stop) = (ctx.run, ctx.cfg, ctx.stop);
    let time = &run.time_s;
    let step = ctx.sample_period_s;
    let t_last = time[time.len() - 1];
    let speed = &ctx.reference.speed_mps;
    let noise = Noise::of_channel(&ctx.speed_channel);
    let crossing = |level: f64, from_s: f64| {
        fall_crossing(
            time,
            speed,
            &ctx.reference.smooth_mps,
            level,
            from_s,
            cfg.crossing_fit_s,
        )
        .map(|c| (c.t_s, noise.of_crossing(&c, step)))
    };

    // Onset, and v0 from the line fitted to the samples before it.
    let u_t0 = onset_u(ctx, &noise);
    u.insert("t0_s".to_string(), u_t0);
    let v0 = stop.v0_mps;
    let u_v0 = match linear_fit(time, speed, stop.t0_s - cfg.v0_fit_s, stop.t0_s) {
        Some(line) => {
            let from_noise =
                noise.sigma * (line.leverage(stop.t0_s) * noise.samples_per_update).sqrt();
            from_noise.hypot(line.slope * u_t0)
        }
        None => noise.sigma,
    };
    u.insert("v0_kmh".to_string(), u_v0 * 3.6);

    // End, time, distance and what is scaled from them.
    let decel_mps2 = m.mfdd_mps2.or(m.mean_decel_mps2).unwrap_or(0.0);
    let distance_noise = run
        .get(Signal::Distance)
        .map(|d| Noise::of(time, d, stop.t0_s, stop.t_end_s.unwrap_or(t_last)));
    let distance_u = |from: (f64, f64, f64), to: (f64, f64, f64)| {
        // (time, its uncertainty, the speed there) at either end of the distance.
        let ends = (from.2 * from.1).hypot(to.2 * to.1);
        let travelled = match distance_noise {
            Some(d) => d.sigma * 2f64.sqrt(),
            // The noise integrated, and the trapezoid rule's own error on a speed whose slope
            // goes from about 0 to the deceleration: Δ²/12 · a, Δ the spacing of the points
            // integrated (the sensor's updates).
            None => noise
                .of_integral(to.0 - from.0)
                .hypot(noise.update_period_s.powi(2) / 12.0 * decel_mps2),
        };
        ends.hypot(travelled)
    };
    let stop_speed = stop.stop_speed_mps;
    if let (Some(_), Some((t_end, u_end))) = (m.t_end_s, crossing(stop_speed, stop.t0_s)) {
        u.insert("t_end_s".to_string(), u_end);
        let u_time = u_t0.hypot(u_end);
        let u_distance = distance_u((stop.t0_s, u_t0, v0), (t_end, u_end, stop_speed));
        if m.braking_time_s.is_some() {
            u.insert("braking_time_s".to_string(), u_time);
        }
        if let Some(s) = m.braking_distance_m {
            u.insert("braking_distance_m".to_string(), u_distance);
            if let Some(c) = m.corrected_distance_m {
                u.insert(
                    "corrected_distance_m".to_string(),
                    c * (u_distance / s).hypot(2.0 * u_v0 / v0),
                );
            }
        }
        if let (Some(a), Some(t)) = (m.mean_decel_mps2, m.braking_time_s) {
            u.insert(
                "mean_decel_mps2".to_string(),
                a * (u_v0 / v0).hypot(u_time / t),
            );
        }
    }

    // MFDD: the distance between the crossings of v_b and v_e.
    if let Some(mfdd) = m.mfdd_mps2 {
        let (v_b, v_e) = (cfg.mfdd_from * v0, cfg.mfdd_to * v0);
        if let Some((t_b, u_b)) = crossing(v_b, stop.t0_s) {
            if let Some((t_e, u_e)) = crossing(v_e, t_b) {
                let ds = ctx.distance_since_onset(t_e) - ctx.distance_since_onset(t_b);
                u.insert(
                    "mfdd_mps2".to_string(),
                    mfdd * distance_u((t_b, u_b, v_b), (t_e, u_e, v_e)) / ds,
                );
            }
        }
    }

    // z_AL and ε: the time from 40 to 20 km/h.
    if let Some(z) = m.z_al {
        if let Some((t40, u40)) = crossing(kmh_to_mps(40.0), stop.t0_s) {
            if let Some((t20, u20)) = crossing(kmh_to_mps(20.0), t40) {
                let u_z = z * u40.hypot(u20) / (t20 - t40);
                u.insert("z_al".to_string(), u_z);
                if let Some(k) = m.k.filter(|_| m.adhesion_utilization.is_some()) {
                    u.insert("adhesion_utilization".to_string(), u_z / k);
                }
            }
        }
    }

    // Slip, as the slip module found it.
    for (wheel, w) in slip_u {
        if m.wheels.get(wheel).copied().flatten().is_some() {
            u.insert(
                format!("wheels.{wheel}.slip_rms_pct"),
                w.figures.slip_rms_pct,
            );
            u.insert(
                format!("wheels.{wheel}.slip_optimal_pct"),
                w.figures.slip_optimal_pct,
            );
        }
    }
    if let Some(h) = headline_u {
        if m.slip_rms_pct.is_some() {
            u.insert("slip_rms_pct".to_string(), h.slip_rms_pct);
            u.insert("slip_optimal_pct".to_string(), h.slip_optimal_pct);
        }
    }
    u.retain(|_, v| v.is_finite());
    u
}

/// The standard uncertainty of t0, s (see the module notes).
fn onset_u(ctx: &StopContext, speed_noise: &Noise) -> f64 {
    let (run, stop) = (ctx.run, ctx.stop);
    let time = &run.time_s;
    let t0 = stop.t0_s;
    if stop.onset_note.is_some() {
        // On at the channel's first sample: the edge lies anywhere in the period before it.
        return stop.onset_uncertainty_s / 3f64.sqrt();
    }
    match stop.onset {
        OnsetSource::TriggerEvent => 0.0,
        // The edge lies anywhere in the sample period before the first sample that shows it.
        OnsetSource::TriggerSample => stop.onset_uncertainty_s / 3f64.sqrt(),
        OnsetSource::PedalForce | OnsetSource::BrakePressure => {
            let Some(values) = onset_signal(run, stop.onset) else {
                return f64::NAN;
            };
            // The signal's own noise, over the quarter second either side of the crossing.
            let noise = Noise::of(time, &values, t0 - 0.25, t0 + 0.25);
            interpolated_u(time, &values, t0, noise.sigma)
        }
        // Stops never start at a deceleration without a brake application.
        OnsetSource::Speed => stop.onset_uncertainty_s,
        OnsetSource::StartSpeed => {
            // The smoothed speed's noise: the moving average over its window's updates.
            let half_width = ctx.cfg.smooth_half_width_s;
            let averaged = (2.0 * half_width / speed_noise.update_period_s).max(1.0);
            interpolated_u(
                time,
                &ctx.reference.smooth_mps,
                t0,
                speed_noise.sigma / averaged.sqrt(),
            )
        }
    }
}

/// The uncertainty of a crossing at `t` interpolated between the two samples around it, each
/// with noise `sigma`: the interpolated value's noise over the slope between them.
fn interpolated_u(time: &[f64], values: &[f64], t: f64, sigma: f64) -> f64 {
    if time.len() < 2 {
        return f64::NAN;
    }
    // The interval that ends at or after t: a crossing at a sample is interpolated up to it.
    let i = time.partition_point(|&x| x < t).clamp(1, time.len() - 1) - 1;
    let (dt, dv) = (time[i + 1] - time[i], values[i + 1] - values[i]);
    let f = ((t - time[i]) / dt).clamp(0.0, 1.0);
    sigma * ((1.0 - f).powi(2) + f * f).sqrt() * dt / dv.abs()
}
