//! Finding every stop in a run: brake onset t0 and the end, when the reference speed falls below
//! the stop speed.
//!
//! Onset, best source first (DESIGN §4): trigger edges known at their own time (an MCAP `/brake`
//! message, a `brake_trigger_time_s` column); the threshold crossing of the pedal force or of the
//! highest brake pressure, interpolated between samples; the first sample of a sampled binary
//! `brake_trigger` (known only to one sample period); the fall through a configured start speed.
//! One source serves a whole run, so that the stops in a log are measured alike.

use std::borrow::Cow;

use crate::config::MetricsConfig;
use crate::error::{Error, Result};
use crate::run::{Run, Signal, Source, Wheel};
use crate::metrics::sensor::{without_hold, Channel};
use crate::signal::{fall_time, interp, linear_fit_at, moving_average};
use crate::units::kmh_to_mps;

/// Where a stop's onset time came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnsetSource {
    TriggerEvent,
    PedalForce,
    BrakePressure,
    TriggerSample,
    StartSpeed,
}

impl OnsetSource {
    pub fn name(self) -> &'static str {
        match self {
            OnsetSource::TriggerEvent => "trigger_event",
            OnsetSource::PedalForce => "pedal_force",
            OnsetSource::BrakePressure => "brake_pressure",
            OnsetSource::TriggerSample => "trigger_sample",
            OnsetSource::StartSpeed => "start_speed",
        }
    }
}

/// The speed a run's vehicle figures are measured against.
#[derive(Debug, Clone)]
pub struct Reference<'r> {
    /// Raw reference speed, m/s, on the run's time base: integrated for distances. Borrowed
    /// from the run when it is one channel as recorded; a held channel is read as straight
    /// lines through its sensor's updates (see [`without_hold`]).
    pub speed_mps: Cow<'r, [f64]>,
    /// The same, smoothed by a centred moving average (exact on constant deceleration): where it
    /// crosses a level is where the crossing of the stop's end, the MFDD and the 40→20 km/h
    /// windows is looked for, before a straight-line fit to the raw samples refines it.
    pub smooth_mps: Vec<f64>,
    /// What it is, for the notes: "vehicle_speed_mps" or "mean of drum_speed_{..}_mps".
    pub description: String,
    /// The channels that were held in the log, and what was found of them.
    pub held: Vec<(Signal, Channel)>,
}

impl<'r> Reference<'r> {
    /// Vehicle speed on the road; on the bench the mean of the drum speeds present (each drum is
    /// its wheel's road), falling back to the vehicle speed channel.
    pub fn of(run: &'r Run, cfg: &MetricsConfig) -> Result<Reference<'r>> {
        let drums: Vec<(Wheel, &[f64])> =
            Wheel::ALL.iter().filter_map(|&w| run.get(Signal::DrumSpeed(w)).map(|v| (w, v))).collect();
        let mut held = Vec::new();
        let mut as_reported = |signal: Signal, values: &'r [f64]| -> Cow<'r, [f64]> {
            match without_hold(&run.time_s, values) {
                Some((lines, channel)) => {
                    held.push((signal, channel));
                    Cow::Owned(lines)
                }
                None => Cow::Borrowed(values),
            }
        };
        let (speed_mps, description) = if run.source() == Source::Bench && !drums.is_empty() {
            let drums: Vec<(Wheel, Cow<[f64]>)> = drums.iter().map(|&(w, v)| (w, as_reported(Signal::DrumSpeed(w), v))).collect();
            let n = drums.len() as f64;
            let mean = (0..run.len()).map(|i| drums.iter().map(|(_, v)| v[i]).sum::<f64>() / n).collect();
            let names: Vec<&str> = drums.iter().map(|(w, _)| w.name()).collect();
            (Cow::Owned(mean), format!("mean of drum_speed_{{{}}}_mps", names.join(",")))
        } else if let Some(v) = run.get(Signal::VehicleSpeed) {
            (as_reported(Signal::VehicleSpeed, v), "vehicle_speed_mps".to_string())
        } else {
            return Err(Error::input(&run.label, "no vehicle_speed_mps to measure a road run against; map the log's speed channel with --map"));
        };
        let smooth_mps = moving_average(&run.time_s, &speed_mps, cfg.smooth_half_width_s);
        Ok(Reference { speed_mps, smooth_mps, description, held })
    }

    /// When the reference speed falls through `level` after `from_s` (see [`fall_time`]).
    pub fn fall_time(&self, time_s: &[f64], level: f64, from_s: f64, cfg: &MetricsConfig) -> Option<f64> {
        fall_time(time_s, &self.speed_mps, &self.smooth_mps, level, from_s, cfg.crossing_fit_s)
    }
}

/// One stop: onset and end.
#[derive(Debug, Clone, PartialEq)]
pub struct Stop {
    pub t0_s: f64,
    pub onset: OnsetSource,
    /// How well t0 is known: 0 for interpolated or exact onsets, one sample period for a sampled trigger.
    pub onset_uncertainty_s: f64,
    pub v0_mps: f64,
    /// `None` when the log ends before the speed falls below the stop speed.
    pub t_end_s: Option<f64>,
}

/// Every stop in the run, with what was noticed along the way.
pub fn find_stops(run: &Run, reference: &Reference, cfg: &MetricsConfig) -> Result<(Vec<Stop>, Vec<String>)> {
    let (onset, candidates, uncertainty) = onset_candidates(run, reference, cfg)?;
    let time = &run.time_s;
    let (t_first, t_last) = (time[0], time[time.len() - 1]);
    let stop_speed = kmh_to_mps(cfg.stop_speed_kmh);
    let mut stops: Vec<Stop> = Vec::new();
    let mut notes = Vec::new();
    let mut busy_until = f64::NEG_INFINITY;
    for t0 in candidates {
        if t0 < t_first || t0 > t_last || t0 < busy_until {
            continue; // outside the log, or a re-application during a stop in progress
        }
        let v0 = initial_speed(time, &reference.speed_mps, t0, cfg.v0_fit_s);
        if v0 <= stop_speed {
            notes.push(format!("brake onset at {t0:.3} s ignored: the vehicle was already standing ({:.2} km/h)", v0 * 3.6));
            continue;
        }
        let t_end = reference.fall_time(time, stop_speed, t0, cfg);
        stops.push(Stop { t0_s: t0, onset, onset_uncertainty_s: uncertainty, v0_mps: v0, t_end_s: t_end });
        match t_end {
            Some(t) => busy_until = t,
            None => break,
        }
    }
    Ok((stops, notes))
}

/// v0: the reference speed at t0 from a straight line fitted to the samples just before it, which
/// keeps sensor noise out of every figure scaled by v0.
pub fn initial_speed(time: &[f64], speed: &[f64], t0: f64, fit_s: f64) -> f64 {
    linear_fit_at(time, speed, t0 - fit_s, t0, t0).unwrap_or_else(|| interp(time, speed, t0))
}

fn onset_candidates(run: &Run, reference: &Reference, cfg: &MetricsConfig) -> Result<(OnsetSource, Vec<f64>, f64)> {
    let time = &run.time_s;
    if !run.trigger_events_s.is_empty() {
        return Ok((OnsetSource::TriggerEvent, run.trigger_events_s.clone(), 0.0));
    }
    if let Some(force) = run.get(Signal::PedalForce) {
        return Ok((OnsetSource::PedalForce, rising_crossings(time, force, cfg.pedal_threshold_n), 0.0));
    }
    let pressures: Vec<&[f64]> = Wheel::ALL.iter().filter_map(|&w| run.get(Signal::BrakePressure(w))).collect();
    if !pressures.is_empty() {
        let highest: Vec<f64> =
            (0..time.len()).map(|i| pressures.iter().map(|p| p[i]).fold(f64::NEG_INFINITY, f64::max)).collect();
        return Ok((OnsetSource::BrakePressure, rising_crossings(time, &highest, cfg.pressure_threshold_pa), 0.0));
    }
    if let Some(trigger) = run.get(Signal::BrakeTrigger) {
        let edges = (1..time.len()).filter(|&i| trigger[i - 1] < 0.5 && trigger[i] >= 0.5).map(|i| time[i]).collect();
        return Ok((OnsetSource::TriggerSample, edges, run.sample_period_s()));
    }
    if let Some(start_kmh) = cfg.start_speed_kmh {
        let level = kmh_to_mps(start_kmh);
        let s = &reference.smooth_mps;
        let edges = (1..time.len())
            .filter(|&i| s[i - 1] > level && s[i] <= level)
            .map(|i| time[i - 1] + (s[i - 1] - level) / (s[i - 1] - s[i]) * (time[i] - time[i - 1]))
            .collect();
        return Ok((OnsetSource::StartSpeed, edges, 0.0));
    }
    Err(Error::input(
        &run.label,
        "no brake onset signal: the log has no brake_trigger, brake_trigger_time_s, pedal_force_n or brake_pressure_*_pa; map one with --map, or time stops by speed with --start-speed KMH",
    ))
}

/// Times where `values` rises through `level`, interpolated between samples.
fn rising_crossings(time: &[f64], values: &[f64], level: f64) -> Vec<f64> {
    (1..time.len())
        .filter(|&i| values[i - 1] < level && values[i] >= level)
        .map(|i| time[i - 1] + (level - values[i - 1]) / (values[i] - values[i - 1]) * (time[i] - time[i - 1]))
        .collect()
}
