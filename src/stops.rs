//! Finding every brake application in a run: onset t0, and how it ended. An application held to
//! standstill (the reference speed falls below the stop speed before the brake is released) is a
//! stop; one released before standstill is a brake event, which ends at its release
//! (docs/figures.md, "Stops and brake events").
//!
//! Onset, best source first (docs/figures.md, "Onset, best source first"): trigger edges known at
//! their own time (an MCAP `/brake` message, a `brake_trigger_time_s` column); the threshold
//! crossing of the pedal force or of the highest brake pressure, interpolated between samples; the
//! first sample of a sampled binary `brake_trigger` (known only to one sample period); the fall
//! through a configured start speed.
//! One source serves a whole run, so that the stops in a log are measured alike.
//!
//! Release: the brake signal that gave the onset going off — a sampled trigger falling below 0.5,
//! a pedal force or the highest brake pressure falling below [`RELEASE_FRACTION`] of its onset
//! threshold. With exact trigger times the sampled `brake_trigger` gives the release, else the pedal
//! force, else the brake pressure; with none of them, and with the start-speed onset, no release is
//! known and every application is a stop, as the speed alone tells.

use std::borrow::Cow;

use crate::config::MetricsConfig;
use crate::error::{Error, Result};
use crate::run::{Run, Signal, Source, Wheel};
use crate::metrics::sensor::{without_hold, Channel};
use crate::signal::{fall_time, interp, linear_fit_at, moving_average};
use crate::units::{kmh_to_mps, mps_to_kmh};

/// A pedal force or brake pressure application is released when the signal falls below this
/// fraction of its onset threshold (25 N and 0.5 bar by default): the hysteresis keeps a signal
/// that hovers at the threshold from making a string of releases and re-applications.
pub const RELEASE_FRACTION: f64 = 0.5;

/// Where a stop's onset time came from.
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnsetSource {
    /// Trigger edges known at their own time (MCAP `/brake` messages, a `brake_trigger_time_s`
    /// column): exact.
    TriggerEvent,
    /// The pedal force rising through its threshold, interpolated.
    PedalForce,
    /// The highest brake pressure rising through its threshold, interpolated.
    BrakePressure,
    /// The first sample of a sampled `brake_trigger` at 0.5 or above: known to one sample period.
    TriggerSample,
    /// The smoothed reference speed falling through the configured start speed, interpolated.
    StartSpeed,
}

impl OnsetSource {
    /// The name in the outputs: `trigger_event`, `pedal_force`, `brake_pressure`, `trigger_sample`
    /// or `start_speed`.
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

impl std::fmt::Display for OnsetSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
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
    /// The channels it is made of: a gap in any of them is a gap in the reference.
    pub channels: Vec<Signal>,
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
        let (speed_mps, description, channels) = if run.source() == Source::Bench && !drums.is_empty() {
            let drums: Vec<(Wheel, Cow<[f64]>)> = drums.iter().map(|&(w, v)| (w, as_reported(Signal::DrumSpeed(w), v))).collect();
            let n = drums.len() as f64;
            let mean = (0..run.len()).map(|i| drums.iter().map(|(_, v)| v[i]).sum::<f64>() / n).collect();
            let names: Vec<&str> = drums.iter().map(|(w, _)| w.name()).collect();
            let channels = drums.iter().map(|(w, _)| Signal::DrumSpeed(*w)).collect();
            (Cow::Owned(mean), format!("mean of drum_speed_{{{}}}_mps", names.join(",")), channels)
        } else if let Some(v) = run.get(Signal::VehicleSpeed) {
            (as_reported(Signal::VehicleSpeed, v), "vehicle_speed_mps".to_string(), vec![Signal::VehicleSpeed])
        } else {
            return Err(Error::input(&run.label, "no vehicle_speed_mps to measure a road run against; map the log's speed channel with --map"));
        };
        let smooth_mps = moving_average(&run.time_s, &speed_mps, cfg.smooth_half_width_s);
        Ok(Reference { speed_mps, smooth_mps, description, channels, held })
    }

    /// When the reference speed falls through `level` after `from_s` (see [`fall_time`]).
    pub fn fall_time(&self, time_s: &[f64], level: f64, from_s: f64, cfg: &MetricsConfig) -> Option<f64> {
        fall_time(time_s, &self.speed_mps, &self.smooth_mps, level, from_s, cfg.crossing_fit_s)
    }
}

/// One stop: onset and end.
#[derive(Debug, Clone, PartialEq)]
pub struct Stop {
    /// Onset, s.
    pub t0_s: f64,
    /// Where t0 came from.
    pub onset: OnsetSource,
    /// How well t0 is known: 0 for interpolated or exact onsets, one sample period for a sampled trigger.
    pub onset_uncertainty_s: f64,
    /// Reference speed at onset, m/s, from a straight line fitted to the samples before it
    /// ([`initial_speed`]).
    pub v0_mps: f64,
    /// `None` when the log ends before the speed falls below the stop speed.
    pub t_end_s: Option<f64>,
}

/// One brake event: an application released before standstill, from onset to release.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Onset, s.
    pub t0_s: f64,
    /// Where t0 came from.
    pub onset: OnsetSource,
    /// How well t0 is known, s: as for a [`Stop`].
    pub onset_uncertainty_s: f64,
    /// When the brake was released, s (see the module notes for which signal tells).
    pub release_s: f64,
    /// How well the release is known: 0 when interpolated, one sample period for a sampled trigger.
    pub release_uncertainty_s: f64,
    /// Reference speed at onset, m/s, from a straight line fitted to the samples before it
    /// ([`initial_speed`]).
    pub v0_mps: f64,
    /// The speed at release, from the same straight-line fit as v0.
    pub v_release_mps: f64,
}

/// Every brake application of a run, with the channels its onsets and releases were read from.
#[derive(Debug, Clone, Default)]
pub struct Applications {
    /// The stops, in time order.
    pub stops: Vec<Stop>,
    /// The brake events, in time order.
    pub events: Vec<Event>,
    /// Onsets that were ignored, and why.
    pub notes: Vec<String>,
    /// The channels the onsets come from (none for exact trigger times; the reference speed is
    /// judged on its own).
    pub onset_channels: Vec<Signal>,
    /// The channels the releases come from (none when no release is known).
    pub release_channels: Vec<Signal>,
    /// How releases are found, for the notes; `None` when they are not.
    pub release_rule: Option<String>,
}

/// Every stop and brake event in the run, with what was noticed along the way.
pub fn find_applications(run: &Run, reference: &Reference, cfg: &MetricsConfig) -> Result<Applications> {
    let onsets = onset_candidates(run, reference, cfg)?;
    let release = release_signal(run, onsets.source, cfg);
    let time = &run.time_s;
    let (t_first, t_last) = (time[0], time[time.len() - 1]);
    let stop_speed = kmh_to_mps(cfg.stop_speed_kmh);
    let mut found = Applications {
        onset_channels: onsets.channels,
        release_channels: release.as_ref().map(|r| r.channels.clone()).unwrap_or_default(),
        release_rule: release.as_ref().map(|r| r.rule.clone()),
        ..Applications::default()
    };
    let mut busy_until = f64::NEG_INFINITY;
    for t0 in onsets.times {
        if t0 < t_first || t0 > t_last || t0 < busy_until {
            continue; // outside the log, or a re-application during an application in progress
        }
        let released = release.as_ref().and_then(|r| r.after(time, t0));
        let v0 = initial_speed(time, &reference.speed_mps, t0, cfg.v0_fit_s);
        if v0 <= stop_speed {
            found.notes.push(format!("brake onset at {t0:.3} s ignored: the vehicle was already standing ({:.2} km/h)", mps_to_kmh(v0)));
            if let Some((t_release, _)) = released {
                busy_until = t_release;
            }
            continue;
        }
        let t_end = reference.fall_time(time, stop_speed, t0, cfg);
        let (onset, onset_uncertainty_s) = (onsets.source, onsets.uncertainty_s);
        match released {
            // Released before the speed fell below the stop speed: a brake event. When the speed
            // is not known at the release (a long gap in it holds the release, or it has no sample
            // after), the vehicle may have stopped unseen: a stop, whose figures the gap voids.
            Some((release_s, release_uncertainty_s))
                if t_end.is_none_or(|t| t > release_s) && !speed_unknown_at(run, reference, release_s, cfg) =>
            {
                let v_release_mps = initial_speed(time, &reference.speed_mps, release_s, cfg.v0_fit_s);
                found.events.push(Event { t0_s: t0, onset, onset_uncertainty_s, release_s, release_uncertainty_s, v0_mps: v0, v_release_mps });
                busy_until = release_s;
            }
            _ => {
                found.stops.push(Stop { t0_s: t0, onset, onset_uncertainty_s, v0_mps: v0, t_end_s: t_end });
                match t_end {
                    Some(t) => busy_until = released.map_or(t, |(r, _)| r.max(t)),
                    None => break,
                }
            }
        }
    }
    Ok(found)
}

/// Whether the reference speed is missing at `t`: a gap in it (or in the time base) longer than
/// the bridged length holds `t`.
fn speed_unknown_at(run: &Run, reference: &Reference, t: f64, cfg: &MetricsConfig) -> bool {
    run.gaps.iter().any(|g| {
        g.signal.is_none_or(|s| reference.channels.contains(&s)) && g.duration_s() > cfg.max_gap_s && g.from_s < t && t <= g.to_s
    })
}

/// v0: the reference speed at t0 from a straight line fitted to the samples just before it, which
/// keeps sensor noise out of every figure scaled by v0. (The speed at a release is taken alike.)
pub fn initial_speed(time: &[f64], speed: &[f64], t0: f64, fit_s: f64) -> f64 {
    linear_fit_at(time, speed, t0 - fit_s, t0, t0).unwrap_or_else(|| interp(time, speed, t0))
}

/// The candidate onset times of a run, and what they were read from.
struct Onsets {
    source: OnsetSource,
    times: Vec<f64>,
    uncertainty_s: f64,
    channels: Vec<Signal>,
}

fn onset_candidates(run: &Run, reference: &Reference, cfg: &MetricsConfig) -> Result<Onsets> {
    let time = &run.time_s;
    if !run.trigger_events_s.is_empty() {
        return Ok(Onsets { source: OnsetSource::TriggerEvent, times: run.trigger_events_s.clone(), uncertainty_s: 0.0, channels: Vec::new() });
    }
    if let Some(force) = run.get(Signal::PedalForce) {
        let times = rising_crossings(time, force, cfg.pedal_threshold_n);
        return Ok(Onsets { source: OnsetSource::PedalForce, times, uncertainty_s: 0.0, channels: vec![Signal::PedalForce] });
    }
    if let Some((highest, channels)) = highest_pressure(run) {
        let times = rising_crossings(time, &highest, cfg.pressure_threshold_pa);
        return Ok(Onsets { source: OnsetSource::BrakePressure, times, uncertainty_s: 0.0, channels });
    }
    if let Some(trigger) = run.get(Signal::BrakeTrigger) {
        let times = (1..time.len()).filter(|&i| trigger[i - 1] < 0.5 && trigger[i] >= 0.5).map(|i| time[i]).collect();
        return Ok(Onsets {
            source: OnsetSource::TriggerSample,
            times,
            uncertainty_s: run.sample_period_s(),
            channels: vec![Signal::BrakeTrigger],
        });
    }
    if let Some(start_kmh) = cfg.start_speed_kmh {
        let level = kmh_to_mps(start_kmh);
        let s = &reference.smooth_mps;
        let times = (1..time.len())
            .filter(|&i| s[i - 1] > level && s[i] <= level)
            .map(|i| time[i - 1] + (s[i - 1] - level) / (s[i - 1] - s[i]) * (time[i] - time[i - 1]))
            .collect();
        return Ok(Onsets { source: OnsetSource::StartSpeed, times, uncertainty_s: 0.0, channels: Vec::new() });
    }
    Err(Error::input(
        &run.label,
        "no brake onset signal: the log has no brake_trigger, brake_trigger_time_s, pedal_force_n or brake_pressure_*_pa; map one with --map, or time stops by speed with --start-speed KMH",
    ))
}

/// The signal an interpolated onset was read from: the pedal force, or the highest brake pressure
/// at each sample; `None` for the other sources.
pub fn onset_signal(run: &Run, onset: OnsetSource) -> Option<Cow<'_, [f64]>> {
    match onset {
        OnsetSource::PedalForce => run.get(Signal::PedalForce).map(Cow::Borrowed),
        OnsetSource::BrakePressure => highest_pressure(run).map(|(highest, _)| Cow::Owned(highest)),
        _ => None,
    }
}

/// The highest of the brake pressures present at each sample, and which channels they are.
fn highest_pressure(run: &Run) -> Option<(Vec<f64>, Vec<Signal>)> {
    let pressures: Vec<(Signal, &[f64])> =
        Wheel::ALL.iter().filter_map(|&w| run.get(Signal::BrakePressure(w)).map(|p| (Signal::BrakePressure(w), p))).collect();
    if pressures.is_empty() {
        return None;
    }
    let highest = (0..run.len()).map(|i| pressures.iter().map(|(_, p)| p[i]).fold(f64::NEG_INFINITY, f64::max)).collect();
    Some((highest, pressures.iter().map(|(s, _)| *s).collect()))
}

/// The brake signal whose going off marks a release.
struct ReleaseSignal<'r> {
    values: Cow<'r, [f64]>,
    /// Below this the brake is off.
    off_level: f64,
    /// A binary signal's release is known to one sample period; a continuous one's is interpolated.
    binary_period_s: Option<f64>,
    channels: Vec<Signal>,
    rule: String,
}

impl ReleaseSignal<'_> {
    /// The first release after `t0`: where the signal, having been on, falls below the off level.
    /// Returns the time and how well it is known.
    fn after(&self, time: &[f64], t0: f64) -> Option<(f64, f64)> {
        let start = time.partition_point(|&t| t <= t0).max(1);
        let v = &self.values;
        let i = (start..time.len()).find(|&i| v[i - 1] >= self.off_level && v[i] < self.off_level)?;
        Some(match self.binary_period_s {
            Some(period) => (time[i], period),
            None => {
                let f = (v[i - 1] - self.off_level) / (v[i - 1] - v[i]);
                ((time[i - 1] + f * (time[i] - time[i - 1])).max(t0), 0.0)
            }
        })
    }
}

fn release_signal<'r>(run: &'r Run, onset: OnsetSource, cfg: &MetricsConfig) -> Option<ReleaseSignal<'r>> {
    let trigger = || {
        run.get(Signal::BrakeTrigger).map(|v| ReleaseSignal {
            values: Cow::Borrowed(v),
            off_level: 0.5,
            binary_period_s: Some(run.sample_period_s()),
            channels: vec![Signal::BrakeTrigger],
            rule: "released at the first sample where brake_trigger falls below 0.5 (known to one sample period)".into(),
        })
    };
    let pedal = || {
        run.get(Signal::PedalForce).map(|v| {
            let off = RELEASE_FRACTION * cfg.pedal_threshold_n;
            ReleaseSignal {
                values: Cow::Borrowed(v),
                off_level: off,
                binary_period_s: None,
                channels: vec![Signal::PedalForce],
                rule: format!("released where pedal_force_n falls below {off} N ({RELEASE_FRACTION} × the onset threshold), interpolated"),
            }
        })
    };
    let pressure = || {
        highest_pressure(run).map(|(highest, channels)| {
            let off = RELEASE_FRACTION * cfg.pressure_threshold_pa;
            ReleaseSignal {
                values: Cow::Owned(highest),
                off_level: off,
                binary_period_s: None,
                channels,
                rule: format!(
                    "released where the highest brake pressure falls below {} bar ({RELEASE_FRACTION} × the onset threshold), interpolated",
                    off / 1e5
                ),
            }
        })
    };
    match onset {
        OnsetSource::TriggerEvent => trigger().or_else(pedal).or_else(pressure),
        OnsetSource::PedalForce => pedal(),
        OnsetSource::BrakePressure => pressure(),
        OnsetSource::TriggerSample => trigger(),
        OnsetSource::StartSpeed => None,
    }
}

/// Times where `values` rises through `level`, interpolated between samples.
fn rising_crossings(time: &[f64], values: &[f64], level: f64) -> Vec<f64> {
    (1..time.len())
        .filter(|&i| values[i - 1] < level && values[i] >= level)
        .map(|i| time[i - 1] + (level - values[i - 1]) / (values[i] - values[i - 1]) * (time[i] - time[i - 1]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 10 s at 100 Hz: 20 m/s, braked at 5 m/s² from 1 s to 2 s (released at 15 m/s), again from
    /// 5 s to standstill at 8 s; the pedal at 100 N while braked and for 1 s after standstill.
    fn run() -> Run {
        let time_s: Vec<f64> = (0..=1000).map(|i| i as f64 / 100.0).collect();
        let speed = |t: f64| match t {
            t if t < 1.0 => 20.0,
            t if t < 2.0 => 20.0 - 5.0 * (t - 1.0),
            t if t < 5.0 => 15.0,
            t => (15.0 - 5.0 * (t - 5.0)).max(0.0),
        };
        let pedal = |t: f64| if (1.0..2.0).contains(&t) || (5.0..9.0).contains(&t) { 100.0 } else { 0.0 };
        let mut run = Run { label: "test".into(), ..Default::default() };
        run.signals.insert(Signal::VehicleSpeed, time_s.iter().map(|&t| speed(t)).collect());
        run.signals.insert(Signal::PedalForce, time_s.iter().map(|&t| pedal(t)).collect());
        run.time_s = time_s;
        run
    }

    fn applications(run: &Run, cfg: &MetricsConfig) -> Applications {
        let reference = Reference::of(run, cfg).unwrap();
        find_applications(run, &reference, cfg).unwrap()
    }

    #[test]
    fn released_before_standstill_is_an_event() {
        let found = applications(&run(), &MetricsConfig::default());
        assert_eq!(found.events.len(), 1);
        assert_eq!(found.stops.len(), 1);
        let event = &found.events[0];
        // The pedal steps between samples: onset and release are interpolated inside the step.
        assert!((event.t0_s - 0.995).abs() < 1e-9 && (event.release_s - 1.9975).abs() < 1e-9, "{event:?}");
        assert!((event.v_release_mps - (20.0 - 5.0 * 0.9975)).abs() < 1e-9, "{event:?}");
        assert_eq!(found.release_channels, [Signal::PedalForce]);
        assert!((found.stops[0].t0_s - 4.995).abs() < 1e-9);
    }

    #[test]
    fn trigger_times_release_by_the_pedal_when_there_is_no_sampled_trigger() {
        let mut run = run();
        run.trigger_events_s = vec![1.0, 5.0];
        let found = applications(&run, &MetricsConfig::default());
        assert_eq!((found.events.len(), found.stops.len()), (1, 1));
        assert_eq!(found.events[0].onset, OnsetSource::TriggerEvent);
        assert!((found.events[0].release_s - 1.9975).abs() < 1e-9);
        // With neither a sampled trigger nor a pedal nor a pressure, no release is known: each
        // onset is a stop, ended by the speed alone (the first one only at the second's standstill).
        run.signals.remove(&Signal::PedalForce);
        let found = applications(&run, &MetricsConfig::default());
        assert!(found.events.is_empty() && found.release_rule.is_none());
        assert_eq!(found.stops.len(), 1);
        assert!(found.stops[0].t_end_s.unwrap() > 7.9);
    }

    #[test]
    fn the_start_speed_onset_has_no_release() {
        let mut run = run();
        run.signals.remove(&Signal::PedalForce);
        let cfg = MetricsConfig { start_speed_kmh: Some(18.0 * 3.6), ..MetricsConfig::default() };
        let found = applications(&run, &cfg);
        assert!(found.events.is_empty());
        assert_eq!(found.stops.len(), 1, "{:?}", found.stops);
    }
}
