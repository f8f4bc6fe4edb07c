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
//! Stops as drivers end them (docs/figures.md, "Stops as drivers end them"): an application
//! released below [`MetricsConfig::release_speed_kmh`] (5 km/h by default) and followed by
//! standstill with no re-acceleration is a stop, timed to standstill, with a note saying when it
//! was released. Standstill is the reference speed falling below the stop speed, raised above the
//! speed's own noise at rest where that noise is larger ([`Standstill`]).
//!
//! An onset channel already on at its first sample while the vehicle moves (a topic published only
//! while braking; a log that starts inside an application) gives an onset at that sample, known to
//! one sample period, with a note.
//!
//! Release: the brake signal that gave the onset going off — a sampled trigger falling below 0.5,
//! a pedal force or the highest brake pressure falling below [`RELEASE_FRACTION`] of its onset
//! threshold. With exact trigger times the sampled `brake_trigger` gives the release, else the pedal
//! force, else the brake pressure; with none of them, and with the start-speed onset, no release is
//! known and every application is a stop, as the speed alone tells.

use std::borrow::Cow;

use crate::error::{Error, Result};
use crate::metrics_config::{MetricsConfig, DECEL_EVENT_MIN_S};
use crate::run::{Run, Signal, Source, Wheel};
use crate::sensor::{without_hold, Channel};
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
    /// A sustained deceleration with no brake application (`--decel-events`): where the
    /// speed's slope reaches the level asked for.
    Speed,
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
            OnsetSource::Speed => "speed",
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
        let drums: Vec<(Wheel, &[f64])> = Wheel::ALL
            .iter()
            .filter_map(|&w| run.get(Signal::DrumSpeed(w)).map(|v| (w, v)))
            .collect();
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
        let (speed_mps, description, channels) = if run.source() == Source::Bench
            && !drums.is_empty()
        {
            let drums: Vec<(Wheel, Cow<[f64]>)> = drums
                .iter()
                .map(|&(w, v)| (w, as_reported(Signal::DrumSpeed(w), v)))
                .collect();
            let n = drums.len() as f64;
            let mean = (0..run.len())
                .map(|i| drums.iter().map(|(_, v)| v[i]).sum::<f64>() / n)
                .collect();
            let names: Vec<&str> = drums.iter().map(|(w, _)| w.name()).collect();
            let channels = drums.iter().map(|(w, _)| Signal::DrumSpeed(*w)).collect();
            (
                Cow::Owned(mean),
                format!("mean of drum_speed_{{{}}}_mps", names.join(",")),
                channels,
            )
        } else if let Some(v) = run.get(Signal::VehicleSpeed) {
            (
                as_reported(Signal::VehicleSpeed, v),
                "vehicle_speed_mps".to_string(),
                vec![Signal::VehicleSpeed],
            )
        } else {
            return Err(Error::input(&run.label, "no vehicle_speed_mps to measure a road run against; map the log's speed channel with --map"));
        };
        let smooth_mps = moving_average(&run.time_s, &speed_mps, cfg.smooth_half_width_s);
        Ok(Reference {
            speed_mps,
            smooth_mps,
            description,
            channels,
            held,
        })
    }

    /// When the reference speed falls through `level` after `from_s` (see [`fall_time`]).
    pub fn fall_time(
        &self,
        time_s: &[f64],
        level: f64,
        from_s: f64,
        cfg: &MetricsConfig,
    ) -> Option<f64> {
        fall_time(
            time_s,
            &self.speed_mps,
            &self.smooth_mps,
            level,
            from_s,
            cfg.crossing_fit_s,
        )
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
    /// The speed the end was looked for at, m/s: the stop speed, or above it the noise at rest
    /// ([`Standstill`]).
    pub stop_speed_mps: f64,
    /// When the brake was released just before standstill (the application still counts as a
    /// stop); `None` when it was held to standstill.
    pub early_release: Option<EarlyRelease>,
    /// Why the onset is not an edge of its channel, when it is not (the channel is on at its
    /// first sample).
    pub onset_note: Option<String>,
}

/// An application released close to standstill and followed by standstill without re-acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EarlyRelease {
    /// When the brake was released, s.
    pub release_s: f64,
    /// The reference speed at the release, m/s.
    pub v_release_mps: f64,
}

/// The speed below which the vehicle stands: the configured stop speed, or, where the reference
/// speed's noise at rest is larger (a GNSS speed at rest reads 0.05–0.6 km/h with spikes), its
/// level at rest plus [`REST_NOISE_SIGMAS`] standard deviations, capped at [`REST_PROBE_KMH`].
#[derive(Debug, Clone, PartialEq)]
pub struct Standstill {
    /// Below this the vehicle stands, m/s.
    pub speed_mps: f64,
    /// A vehicle stands still until its speed rises this much above `speed_mps`, m/s: the
    /// hysteresis that keeps noise at rest from reading as a re-acceleration.
    pub hysteresis_mps: f64,
    /// How the threshold was found, when it is not the configured stop speed.
    pub note: Option<String>,
}

/// Samples whose smoothed speed is below this are taken as the vehicle at rest when the speed's
/// noise at rest is measured, km/h; the standstill threshold is never raised above it.
pub const REST_PROBE_KMH: f64 = 3.0;

/// The standstill threshold lies this many standard deviations of the noise at rest above its level.
pub const REST_NOISE_SIGMAS: f64 = 3.0;

/// A sample is at rest only where the speed's slope over ±0.25 s is below this, m/s²: the end of
/// a stop (even rolled out at 1 m/s²) is not rest, and GNSS noise at rest stays well below it.
const REST_MAX_SLOPE_MPS2: f64 = 0.5;

/// At least this long at rest, s, before the noise at rest is trusted.
const REST_MIN_S: f64 = 1.0;

/// After an early release the vehicle must reach standstill within this, s, to count as a stop.
pub const EARLY_RELEASE_MAX_ROLL_S: f64 = 5.0;

impl Standstill {
    /// The standstill threshold of a run's reference speed (see [`Standstill`]).
    pub fn of(run: &Run, reference: &Reference, cfg: &MetricsConfig) -> Standstill {
        let configured = kmh_to_mps(cfg.stop_speed_kmh);
        let probe = kmh_to_mps(REST_PROBE_KMH);
        let plain = Standstill {
            speed_mps: configured,
            hysteresis_mps: configured,
            note: None,
        };
        // At rest: slow, and not slowing down or speeding up (the last metres of a stop are not
        // noise at rest), judged over ±0.25 s so that the noise itself does not count as a slope.
        let slope = crate::signal::window_slope(
            &run.time_s,
            &reference.smooth_mps,
            DECEL_EVENT_HALF_WIDTH_S,
        );
        let mut rest: Vec<f64> = (0..run.len())
            .filter(|&i| {
                reference.smooth_mps[i] < probe
                    && slope[i].abs() < REST_MAX_SLOPE_MPS2
                    && reference.speed_mps[i].is_finite()
            })
            .map(|i| reference.speed_mps[i])
            .collect();
        if rest.len() < 10 || rest.len() as f64 * run.sample_period_s() < REST_MIN_S {
            return plain;
        }
        rest.sort_by(f64::total_cmp);
        let level = rest[rest.len() / 2];
        let mut deviations: Vec<f64> = rest.iter().map(|v| (v - level).abs()).collect();
        deviations.sort_by(f64::total_cmp);
        // The median absolute deviation, scaled to a normal σ: robust to the spikes GNSS speeds show.
        let sigma = 1.4826 * deviations[deviations.len() / 2];
        let noisy = level + REST_NOISE_SIGMAS * sigma;
        if noisy <= configured {
            return Standstill {
                hysteresis_mps: configured.max(REST_NOISE_SIGMAS * sigma),
                ..plain
            };
        }
        let speed_mps = noisy.min(probe);
        Standstill {
            speed_mps,
            hysteresis_mps: (REST_NOISE_SIGMAS * sigma).max(configured),
            note: Some(format!(
                "standstill below {:.2} km/h: the reference speed at rest reads {:.2} km/h ± {:.2} km/h (median and σ from the MAD of {} samples at rest: below {REST_PROBE_KMH} km/h, slope under {REST_MAX_SLOPE_MPS2} m/s²), above the stop speed of {} km/h; the threshold is {REST_NOISE_SIGMAS} σ above that level{}",
                mps_to_kmh(speed_mps),
                mps_to_kmh(level),
                mps_to_kmh(sigma),
                rest.len(),
                cfg.stop_speed_kmh,
                if noisy > probe { format!(", capped at {REST_PROBE_KMH} km/h") } else { String::new() }
            )),
        }
    }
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
    /// Why the onset is not an edge of its channel, when it is not (see [`Stop::onset_note`]).
    pub onset_note: Option<String>,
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
    /// Where the vehicle counts as standing.
    pub standstill: Option<Standstill>,
}

/// Every stop and brake event in the run, with what was noticed along the way.
pub fn find_applications(
    run: &Run,
    reference: &Reference,
    cfg: &MetricsConfig,
) -> Result<Applications> {
    let onsets = onset_candidates(run, reference, cfg)?;
    let release = release_signal(run, onsets.source, cfg);
    let time = &run.time_s;
    let (t_first, t_last) = (time[0], time[time.len() - 1]);
    let standstill = Standstill::of(run, reference, cfg);
    let stop_speed = standstill.speed_mps;
    let mut found = Applications {
        onset_channels: onsets.channels,
        release_channels: release
            .as_ref()
            .map(|r| r.channels.clone())
            .unwrap_or_default(),
        release_rule: release.as_ref().map(|r| r.rule.clone()),
        ..Applications::default()
    };
    let mut busy_until = f64::NEG_INFINITY;
    let first_on = onsets.first_on.as_ref().map(|f| f.t_s);
    for t0 in first_on.into_iter().chain(onsets.times) {
        if t0 < t_first || t0 > t_last || t0 < busy_until {
            continue; // outside the log, or a re-application during an application in progress
        }
        let released = release.as_ref().and_then(|r| r.after(time, t0));
        let v0 = initial_speed(time, &reference.speed_mps, t0, cfg.v0_fit_s);
        if v0 <= stop_speed {
            if Some(t0) == first_on {
                continue; // the log starts with the brake on at rest: no application to measure
            }
            found.notes.push(format!(
                "brake onset at {t0:.3} s ignored: the vehicle was already standing ({:.2} km/h)",
                mps_to_kmh(v0)
            ));
            if let Some((t_release, _)) = released {
                busy_until = t_release;
            }
            continue;
        }
        let t_end = reference.fall_time(time, stop_speed, t0, cfg);
        let (onset, mut onset_uncertainty_s, mut onset_note) =
            (onsets.source, onsets.uncertainty_s, None);
        if let Some(on) = onsets.first_on.as_ref().filter(|f| f.t_s == t0) {
            onset_uncertainty_s = on.uncertainty_s;
            onset_note = Some(format!(
                "{} is already on at its first sample ({t0:.3} s), with the vehicle at {:.2} km/h{}: t0 is that sample, known to one sample period ({:.4} s), taking the channel to start as the brake comes on",
                on.channel,
                mps_to_kmh(v0),
                if on.starts_late { " (the channel starts there: a topic published only while braking)" } else { " (the log starts there)" },
                on.uncertainty_s
            ));
        }
        match released {
            // Released before the speed fell below the stop speed: a brake event, unless released
            // close to standstill and followed by it without re-acceleration (a driver who lifts at
            // 2 km/h): a stop, timed to standstill. When the speed is not known at the release (a
            // long gap in it holds the release, or it has no sample after), the vehicle may have
            // stopped unseen: a stop, whose figures the gap voids.
            Some((release_s, release_uncertainty_s))
                if t_end.is_none_or(|t| t > release_s)
                    && !speed_unknown_at(run, reference, release_s, cfg) =>
            {
                let v_release_mps =
                    initial_speed(time, &reference.speed_mps, release_s, cfg.v0_fit_s);
                let rolled_to_standstill = t_end.filter(|&t| {
                    v_release_mps <= kmh_to_mps(cfg.release_speed_kmh)
                        && t - release_s <= EARLY_RELEASE_MAX_ROLL_S
                        && !accelerates(
                            time,
                            &reference.smooth_mps,
                            release_s,
                            t,
                            v_release_mps + standstill.hysteresis_mps,
                        )
                });
                if let Some(t) = rolled_to_standstill {
                    let early_release = Some(EarlyRelease {
                        release_s,
                        v_release_mps,
                    });
                    found.stops.push(Stop {
                        t0_s: t0,
                        onset,
                        onset_uncertainty_s,
                        v0_mps: v0,
                        t_end_s: Some(t),
                        stop_speed_mps: stop_speed,
                        early_release,
                        onset_note,
                    });
                    busy_until = t;
                    continue;
                }
                found.events.push(Event {
                    t0_s: t0,
                    onset,
                    onset_uncertainty_s,
                    release_s,
                    release_uncertainty_s,
                    v0_mps: v0,
                    v_release_mps,
                    onset_note,
                });
                busy_until = release_s;
            }
            _ => {
                found.stops.push(Stop {
                    t0_s: t0,
                    onset,
                    onset_uncertainty_s,
                    v0_mps: v0,
                    t_end_s: t_end,
                    stop_speed_mps: stop_speed,
                    early_release: None,
                    onset_note,
                });
                match t_end {
                    Some(t) => busy_until = released.map_or(t, |(r, _)| r.max(t)),
                    None => break,
                }
            }
        }
    }
    found.standstill = Some(standstill);
    Ok(found)
}

/// Half width of the slope window sustained decelerations are read with, s: long enough to
/// average a CAN speed's steps and a GNSS speed's noise, short against the 1 s they must last.
pub const DECEL_EVENT_HALF_WIDTH_S: f64 = 0.25;

/// The sustained decelerations of at least `level_mps2` held at least [`DECEL_EVENT_MIN_S`]
/// outside every stop and brake event of `found` (`--decel-events`): events with onset
/// [`OnsetSource::Speed`]. The slope of the reference speed (over ±[`DECEL_EVENT_HALF_WIDTH_S`])
/// is at or above the level for the time asked; each end is where that slope passes half the
/// median deceleration held in between (the middle of the ramp a box window makes of a step),
/// and is known to the half width.
pub fn deceleration_events(
    run: &Run,
    reference: &Reference,
    found: &Applications,
    level_mps2: f64,
    cfg: &MetricsConfig,
) -> Vec<Event> {
    let time = &run.time_s;
    let slope = crate::signal::window_slope(time, &reference.smooth_mps, DECEL_EVENT_HALF_WIDTH_S);
    let busy: Vec<(f64, f64)> = found
        .stops
        .iter()
        .map(|s| (s.t0_s, s.t_end_s.unwrap_or(f64::INFINITY)))
        .chain(found.events.iter().map(|e| (e.t0_s, e.release_s)))
        .collect();
    let standing = found
        .standstill
        .as_ref()
        .map_or(kmh_to_mps(cfg.stop_speed_kmh), |s| s.speed_mps);
    let mut events = Vec::new();
    let mut i = 0;
    while i < time.len() {
        if !(-slope[i] >= level_mps2) {
            i += 1;
            continue;
        }
        let start = i;
        while i < time.len() && -slope[i] >= level_mps2 {
            i += 1;
        }
        let end = i;
        if time[end - 1] - time[start] < DECEL_EVENT_MIN_S {
            continue;
        }
        // The window's slope ramps over its whole width across a change of deceleration: the
        // change itself lies where the slope passes half the deceleration held in between.
        let mut held: Vec<f64> = slope[start..end].iter().map(|s| -s).collect();
        held.sort_by(f64::total_cmp);
        let half = 0.5 * held[held.len() / 2];
        let (mut a, mut b) = (start, end - 1);
        while a > 0 && -slope[a - 1] >= half {
            a -= 1;
        }
        while b + 1 < time.len() && -slope[b + 1] >= half {
            b += 1;
        }
        let edge = |k: usize, outward: usize| {
            let (s0, s1) = (-slope[outward], -slope[k]);
            if s1 == s0 {
                time[k]
            } else {
                time[outward] + (half - s0) / (s1 - s0) * (time[k] - time[outward])
            }
        };
        let t0 = if a > 0 { edge(a, a - 1) } else { time[a] };
        let t1 = if b + 1 < time.len() {
            edge(b, b + 1)
        } else {
            time[b]
        };
        let overlaps = busy.iter().any(|&(a, b)| t0 < b && t1 > a);
        if overlaps {
            continue;
        }
        let v0 = initial_speed(time, &reference.speed_mps, t0, cfg.v0_fit_s);
        if v0 <= standing {
            continue;
        }
        let v_release_mps = initial_speed(time, &reference.speed_mps, t1, cfg.v0_fit_s);
        events.push(Event {
            t0_s: t0,
            onset: OnsetSource::Speed,
            onset_uncertainty_s: DECEL_EVENT_HALF_WIDTH_S,
            release_s: t1,
            release_uncertainty_s: DECEL_EVENT_HALF_WIDTH_S,
            v0_mps: v0,
            v_release_mps,
            onset_note: Some(format!(
                "a deceleration of at least {level_mps2} m/s² held from {t0:.3} s to {t1:.3} s with no brake application (--decel-events): read from the slope of the reference speed over ±{DECEL_EVENT_HALF_WIDTH_S} s, so each end is known to about that"
            )),
        });
    }
    events
}

/// Why a run has no brake application: the onset channel and the threshold it never reached while
/// the vehicle moved, and the speeds the log covers. For the note a log without braking gets.
pub fn no_braking_note(
    run: &Run,
    reference: &Reference,
    found: &Applications,
    cfg: &MetricsConfig,
) -> String {
    let highest = |v: &[f64]| {
        v.iter()
            .copied()
            .filter(|x| x.is_finite())
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let channel = if !run.trigger_events_s.is_empty() {
        format!(
            "none of the {} brake trigger time(s) falls where the vehicle moves",
            run.trigger_events_s.len()
        )
    } else if let Some(force) = run.get(Signal::PedalForce) {
        format!("pedal_force_n never rose through the onset threshold of {} N (--pedal-threshold) while the vehicle moved; its highest is {:.1} N", cfg.pedal_threshold_n, highest(force))
    } else if let Some((p, channels)) = highest_pressure(run) {
        let names: Vec<String> = channels.iter().map(|c| c.canonical()).collect();
        format!(
            "the brake pressure ({}) never rose through the onset threshold of {} bar (--pressure-threshold) while the vehicle moved; its highest is {:.2} bar",
            names.join(", "),
            cfg.pressure_threshold_pa / 1e5,
            highest(&p) / 1e5
        )
    } else if run.has(Signal::BrakeTrigger) {
        "brake_trigger never switched on (≥ 0.5) while the vehicle moved".to_string()
    } else if let Some(start) = cfg.start_speed_kmh {
        format!("the speed never fell through the start speed of {start} km/h (--start-speed)")
    } else {
        "the log has no brake signal (brake_trigger, pedal_force_n, brake_pressure_*_pa); only decelerations were looked for".to_string()
    };
    let speeds = reference
        .speed_mps
        .iter()
        .copied()
        .filter(|v| v.is_finite());
    let (lo, hi) = speeds.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    let mut note = format!(
        "no brake application: {channel}; {} reads {:.1} to {:.1} km/h over {:.1} s",
        reference.description,
        mps_to_kmh(lo),
        mps_to_kmh(hi),
        run.time_s[run.time_s.len() - 1] - run.time_s[0]
    );
    for n in &found.notes {
        note.push_str("; ");
        note.push_str(n);
    }
    note
}

/// Whether the smoothed speed rises above `level` between `from_s` and `to_s`: a re-acceleration.
fn accelerates(time: &[f64], smooth_mps: &[f64], from_s: f64, to_s: f64, level: f64) -> bool {
    let (a, b) = (
        time.partition_point(|&t| t < from_s),
        time.partition_point(|&t| t <= to_s),
    );
    smooth_mps[a..b].iter().any(|&v| v > level)
}

/// Whether the reference speed is missing at `t`: a gap in it (or in the time base) longer than
/// the bridged length holds `t`.
fn speed_unknown_at(run: &Run, reference: &Reference, t: f64, cfg: &MetricsConfig) -> bool {
    run.gaps.iter().any(|g| {
        g.signal.is_none_or(|s| reference.channels.contains(&s))
            && g.duration_s() > cfg.max_gap_s
            && g.from_s < t
            && t <= g.to_s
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
    /// The onset channel is on at its first sample: an onset there.
    first_on: Option<FirstOn>,
}

/// An onset channel that is on at its first sample.
struct FirstOn {
    /// The first sample's time, s.
    t_s: f64,
    /// One sample period of the time base, s.
    uncertainty_s: f64,
    /// The channel, for the note.
    channel: String,
    /// Whether the channel starts after the log does (else the log starts with the brake on).
    starts_late: bool,
}

/// Whether `values` (of the channels `channels`) is at or above `level` at the channel's first
/// sample: the first sample after the gap a late start leaves at the log's beginning.
fn first_on(
    run: &Run,
    channels: &[Signal],
    values: &[f64],
    level: f64,
    name: String,
) -> Option<FirstOn> {
    let time = &run.time_s;
    let late = run
        .gaps
        .iter()
        .filter(|g| g.signal.is_some_and(|s| channels.contains(&s)) && g.from_s <= time[0])
        .map(|g| g.to_s)
        .fold(None, |a: Option<f64>, t| Some(a.map_or(t, |a| a.max(t))));
    let i = late
        .map_or(0, |t| time.partition_point(|&x| x < t))
        .min(time.len() - 1);
    (values[i] >= level).then(|| FirstOn {
        t_s: time[i],
        uncertainty_s: run.sample_period_s(),
        channel: name,
        starts_late: late.is_some(),
    })
}

fn onset_candidates(run: &Run, reference: &Reference, cfg: &MetricsConfig) -> Result<Onsets> {
    let time = &run.time_s;
    if !run.trigger_events_s.is_empty() {
        return Ok(Onsets {
            source: OnsetSource::TriggerEvent,
            times: run.trigger_events_s.clone(),
            uncertainty_s: 0.0,
            channels: Vec::new(),
            first_on: None,
        });
    }
    if let Some(force) = run.get(Signal::PedalForce) {
        let times = rising_crossings(time, force, cfg.pedal_threshold_n);
        let channels = vec![Signal::PedalForce];
        let first_on = first_on(
            run,
            &channels,
            force,
            cfg.pedal_threshold_n,
            "pedal_force_n".into(),
        );
        return Ok(Onsets {
            source: OnsetSource::PedalForce,
            times,
            uncertainty_s: 0.0,
            channels,
            first_on,
        });
    }
    if let Some((highest, channels)) = highest_pressure(run) {
        let times = rising_crossings(time, &highest, cfg.pressure_threshold_pa);
        let first_on = first_on(
            run,
            &channels,
            &highest,
            cfg.pressure_threshold_pa,
            "the highest brake pressure".into(),
        );
        return Ok(Onsets {
            source: OnsetSource::BrakePressure,
            times,
            uncertainty_s: 0.0,
            channels,
            first_on,
        });
    }
    if let Some(trigger) = run.get(Signal::BrakeTrigger) {
        let times = (1..time.len())
            .filter(|&i| trigger[i - 1] < 0.5 && trigger[i] >= 0.5)
            .map(|i| time[i])
            .collect();
        let channels = vec![Signal::BrakeTrigger];
        let first_on = first_on(run, &channels, trigger, 0.5, "brake_trigger".into());
        return Ok(Onsets {
            source: OnsetSource::TriggerSample,
            times,
            uncertainty_s: run.sample_period_s(),
            channels,
            first_on,
        });
    }
    if let Some(start_kmh) = cfg.start_speed_kmh {
        let level = kmh_to_mps(start_kmh);
        let s = &reference.smooth_mps;
        let times = (1..time.len())
            .filter(|&i| s[i - 1] > level && s[i] <= level)
            .map(|i| time[i - 1] + (s[i - 1] - level) / (s[i - 1] - s[i]) * (time[i] - time[i - 1]))
            .collect();
        return Ok(Onsets {
            source: OnsetSource::StartSpeed,
            times,
            uncertainty_s: 0.0,
            channels: Vec::new(),
            first_on: None,
        });
    }
    if cfg.decel_events_mps2.is_some() {
        // Decelerations are looked for without a brake signal: no application to find.
        return Ok(Onsets {
            source: OnsetSource::Speed,
            times: Vec::new(),
            uncertainty_s: 0.0,
            channels: Vec::new(),
            first_on: None,
        });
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
    let pressures: Vec<(Signal, &[f64])> = Wheel::ALL
        .iter()
        .filter_map(|&w| {
            run.get(Signal::BrakePressure(w))
                .map(|p| (Signal::BrakePressure(w), p))
        })
        .collect();
    if pressures.is_empty() {
        return None;
    }
    let highest = (0..run.len())
        .map(|i| {
            pressures
                .iter()
                .map(|(_, p)| p[i])
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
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
        let i =
            (start..time.len()).find(|&i| v[i - 1] >= self.off_level && v[i] < self.off_level)?;
        Some(match self.binary_period_s {
            Some(period) => (time[i], period),
            None => {
                let f = (v[i - 1] - self.off_level) / (v[i - 1] - v[i]);
                ((time[i - 1] + f * (time[i] - time[i - 1])).max(t0), 0.0)
            }
        })
    }
}

fn release_signal<'r>(
    run: &'r Run,
    onset: OnsetSource,
    cfg: &MetricsConfig,
) -> Option<ReleaseSignal<'r>> {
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
        OnsetSource::StartSpeed | OnsetSource::Speed => None,
    }
}

/// Times where `values` rises through `level`, interpolated between samples.
fn rising_crossings(time: &[f64], values: &[f64], level: f64) -> Vec<f64> {
    (1..time.len())
        .filter(|&i| values[i - 1] < level && values[i] >= level)
        .map(|i| {
            time[i - 1]
                + (level - values[i - 1]) / (values[i] - values[i - 1]) * (time[i] - time[i - 1])
        })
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
        let pedal = |t: f64| {
            if (1.0..2.0).contains(&t) || (5.0..9.0).contains(&t) {
                100.0
            } else {
                0.0
            }
        };
        let mut run = Run {
            label: "test".into(),
            ..Default::default()
        };
        run.signals.insert(
            Signal::VehicleSpeed,
            time_s.iter().map(|&t| speed(t)).collect(),
        );
        run.signals.insert(
            Signal::PedalForce,
            time_s.iter().map(|&t| pedal(t)).collect(),
        );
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
        assert!(
            (event.t0_s - 0.995).abs() < 1e-9 && (event.release_s - 1.9975).abs() < 1e-9,
            "{event:?}"
        );
        assert!(
            (event.v_release_mps - (20.0 - 5.0 * 0.9975)).abs() < 1e-9,
            "{event:?}"
        );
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
        let cfg = MetricsConfig {
            start_speed_kmh: Some(18.0 * 3.6),
            ..MetricsConfig::default()
        };
        let found = applications(&run, &cfg);
        assert!(found.events.is_empty());
        assert_eq!(found.stops.len(), 1, "{:?}", found.stops);
    }
}
