//! Long gaps in the reference speed during a braking, bridged when the error they can cause is
//! known to be small (docs/figures.md, "Gaps").
//!
//! A gap longer than `--max-gap` in the reference speed (or in the time base, the reference
//! channel's own frames) voids the figures that need it, unless its worst case is known: inside
//! the gap the vehicle, braked, does not speed up, and does not decelerate harder than
//! [`DECEL_FACTOR`] times the hardest it was seen to around the gap (the mean over the gap, and
//! over [`AROUND_S`] before and after it). Every speed trace that keeps to those two limits and
//! meets the samples at both ends lies between two extremes: the lower one brakes at the limit
//! from the gap's first sample and then runs at the second's speed, the upper one runs on at the
//! first sample's speed and brakes at the limit into the second. Each figure of the stop is
//! computed on both extremes and on the straight line that bridges the gap ([`bounds`]); the
//! largest difference is the figure's worst-case error from the gap. Within
//! `--max-gap-error` (a share of the figure) the gap is bridged: the figure keeps its value, a
//! note says by how much it could be off, and a uniform distribution over ± that bound, bound/√3,
//! joins its standard uncertainty. Past it the figure is null, the note saying why.
//!
//! Where other speed channels have samples inside a gap of a reference channel (wheel speeds
//! while a CAN speed drops frames; the other drums of a bench), the gap takes their shape, offset
//! to meet the channel at both ends, and the extremes are that shape ± how far the difference
//! strayed around the gap, inside the envelope, when that band is the narrower ([`covers`]).
//!
//! Only gaps that start at or after the onset are bounded so: before it the vehicle may be
//! accelerating, and v0 is read there. The three traces are evaluated as the stop itself is
//! (the same onset, standstill and crossing rules) on the stretch of the log around it, so that
//! the figures differ only by what happens inside the gaps.

use std::collections::BTreeMap;

use super::StopMetrics;
use crate::metrics_config::MetricsConfig;
use crate::run::{Gap, Quantity, Run, Signal, Wheel};
use crate::signal::{interp, lerp};
use crate::stops::{Applications, Reference};

/// The deceleration inside a gap is at most this many times the hardest seen around it.
pub const DECEL_FACTOR: f64 = 1.5;
/// How long before and after a gap its surrounding deceleration is measured, s.
pub const AROUND_S: f64 = 0.25;
/// How much of the log around a stop its extreme traces are evaluated on, before its onset and
/// after its end, s: enough for the onset, standstill and crossing rules to see what they see in
/// the whole log.
const CONTEXT_S: f64 = 10.0;
/// Points inserted into one gap of the time base, at least and at most.
const MIN_POINTS_PER_GAP: usize = 200;
const MAX_POINTS_PER_GAP: usize = 100_000;

/// One gap of the reference speed bounded by its envelope.
#[derive(Debug, Clone, PartialEq)]
pub struct Enveloped {
    /// The gap (of the time base or of a reference channel).
    pub gap: Gap,
    /// The hardest deceleration allowed inside it, m/s².
    pub decel_max_mps2: f64,
    /// The other speed channels that gave its shape, when they did ([`covers`]).
    pub cover: Option<CoverShape>,
}

/// What other speed channels say of a gap in a reference channel.
#[derive(Debug, Clone, PartialEq)]
pub struct CoverShape {
    /// The channels whose mean gives the shape inside the gap.
    pub channels: Vec<Signal>,
    /// How far the reference channel may be from that shape inside the gap, m/s: the most its
    /// difference from the shape strayed from its value at the gap's ends, over as long as the gap
    /// (at least [`AROUND_S`]) before and after it.
    pub spread_mps: f64,
}

/// A long gap of a reference channel covered by other speed channels: inside it the channel is
/// read as their mean, offset to meet its own samples at both ends and kept inside the gap's
/// envelope ([`covers`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Cover {
    /// The gap, of one reference channel.
    pub gap: Gap,
    /// What covers it.
    pub shape: CoverShape,
    /// The channel's values inside the gap: (sample index on the time base, m/s).
    fill: Vec<(usize, f64)>,
}

/// What the envelopes of its gaps do to one stop's figures.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StopBounds {
    /// The stop's onset, s: which stop these are.
    pub t0_s: f64,
    /// The gaps bounded.
    pub gaps: Vec<Enveloped>,
    /// Per figure key (and `wheels.fl` … for each wheel's slip RMS): the worst-case error the
    /// gaps can cause, in the figure's unit. A figure missing here could not be bounded (it is
    /// null on one of the traces).
    pub error: BTreeMap<String, f64>,
}

impl StopBounds {
    /// Whether the gap is one of those bounded.
    pub fn covers(&self, gap: &Gap) -> bool {
        self.gaps.iter().any(|e| e.gap == *gap)
    }

    /// The bounded gaps among `gaps`.
    pub fn among<'a>(&'a self, gaps: &'a [&Gap]) -> impl Iterator<Item = &'a Enveloped> + 'a {
        self.gaps.iter().filter(move |e| gaps.contains(&&e.gap))
    }
}

/// The reference channel's values inside the covered gaps, in place of the straight lines ingest
/// bridged them with.
pub fn filled(run: &Run, covers: &[Cover]) -> Run {
    let mut out = run.clone();
    for cover in covers {
        let Some(signal) = cover.gap.signal else {
            continue;
        };
        if let Some(values) = out.signals.get_mut(&signal) {
            for &(i, v) in &cover.fill {
                values[i] = v;
            }
        }
    }
    out
}

/// Long gaps in the stops of one log past which no cover is looked for (a log that drops frames
/// all the time): the envelope alone bounds them, at a cost that stays linear.
const MAX_COVERED_GAPS: usize = 256;

/// The gaps of one channel and of the time base, sorted by their start, for "does any overlap".
struct GapIndex {
    from_s: Vec<f64>,
    /// The latest end among the gaps up to each one.
    max_to_s: Vec<f64>,
}

impl GapIndex {
    fn of<'g>(gaps: impl Iterator<Item = &'g Gap>) -> Self {
        let mut spans: Vec<(f64, f64)> = gaps.map(|g| (g.from_s, g.to_s)).collect();
        spans.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut latest = f64::NEG_INFINITY;
        let max_to_s = spans.iter().map(|s| {
            latest = latest.max(s.1);
            latest
        });
        GapIndex {
            max_to_s: max_to_s.collect(),
            from_s: spans.iter().map(|s| s.0).collect(),
        }
    }

    /// Whether a gap starts before `hi` and ends after `lo` (with `lo == hi`: holds `t` strictly inside).
    fn overlaps(&self, lo: f64, hi: f64) -> bool {
        let k = self.from_s.partition_point(|&f| f < hi);
        k > 0 && self.max_to_s[k - 1] > lo
    }
}

/// A [`GapIndex`] per channel, built when first asked for.
struct GapIndexes<'g> {
    gaps: &'g [Gap],
    built: std::cell::RefCell<BTreeMap<Signal, std::rc::Rc<GapIndex>>>,
}

impl GapIndexes<'_> {
    fn of(&self, signal: Signal) -> std::rc::Rc<GapIndex> {
        let mut built = self.built.borrow_mut();
        built
            .entry(signal)
            .or_insert_with(|| {
                std::rc::Rc::new(GapIndex::of(
                    self.gaps
                        .iter()
                        .filter(|g| g.signal.is_none_or(|x| x == signal)),
                ))
            })
            .clone()
    }
}

/// The long gaps, inside the braking of the stops, of the reference channels that other speed
/// channels cover without a gap of their own: the other reference channels (the other drums of
/// a bench), else the wheel speeds. Inside the gap the channel is read as their mean plus the
/// difference at the gap's ends, interpolated. That shape is kept to only where it says more
/// than the straight line does: it must agree with the envelope ([`DECEL_FACTOR`]) within its
/// spread, and its band (the shape ± the spread, inside the envelope) must be narrower than the
/// envelope. A wheel that slips changes the difference, and with it the spread: under ABS
/// cycling the band may be no narrower, and the straight line stays.
pub fn covers(
    run: &Run,
    reference: &Reference,
    found: &Applications,
    cfg: &MetricsConfig,
) -> Vec<Cover> {
    let time = &run.time_s;
    let mut out = Vec::new();
    let in_stops = long_gaps_in_stops(run, reference, found, cfg);
    if in_stops.len() > MAX_COVERED_GAPS {
        return out;
    }
    let index = GapIndexes {
        gaps: &run.gaps,
        built: std::cell::RefCell::new(BTreeMap::new()),
    };
    for (_, gap) in in_stops {
        let Some(signal) = gap.signal else { continue }; // the time base has no samples inside
        let Some(own) = run.get(signal) else { continue };
        let Some(decel_max_mps2) = envelope(run, reference, gap) else {
            continue;
        };
        let (t1, t2) = (gap.from_s, gap.to_s);
        let around_s = (t2 - t1).max(AROUND_S);
        let clear = |s: Signal| {
            s != signal && run.has(s) && !index.of(s).overlaps(t1 - around_s, t2 + around_s)
        };
        let mut channels: Vec<Signal> = reference
            .channels
            .iter()
            .copied()
            .filter(|&s| clear(s))
            .collect();
        if channels.is_empty() {
            channels = Wheel::ALL
                .map(Signal::WheelSpeed)
                .into_iter()
                .filter(|&s| clear(s))
                .collect();
        }
        if channels.is_empty() {
            continue;
        }
        let shape = |t: f64| {
            channels
                .iter()
                .map(|&c| interp(time, run.get(c).expect("present"), t))
                .sum::<f64>()
                / channels.len() as f64
        };
        let difference = |t: f64| interp(time, own, t) - shape(t);
        let (d1, d2) = (difference(t1), difference(t2));
        // How far the difference strays from its value at each end, on the channel's own samples.
        let own_gaps = index.of(signal);
        let measured = |t: f64| !own_gaps.overlaps(t, t);
        let side = |from: f64, to: f64, at_end: f64| {
            let (a, b) = (
                time.partition_point(|&t| t < from),
                time.partition_point(|&t| t <= to),
            );
            (a..b)
                .filter(|&i| measured(time[i]))
                .map(|i| (own[i] - shape(time[i]) - at_end).abs())
                .fold(0.0, f64::max)
        };
        let spread_mps = side(t1 - around_s, t1, d1).max(side(t2, t2 + around_s, d2));
        let ends = ((t1, interp(time, own, t1)), (t2, interp(time, own, t2)));
        let inside = time.partition_point(|&t| t <= t1)..time.partition_point(|&t| t < t2);
        if inside.is_empty() || !spread_mps.is_finite() {
            continue;
        }
        let (mut agrees, mut band_mps, mut envelope_mps) = (true, 0.0f64, 0.0f64);
        let mut fill = Vec::with_capacity(inside.len());
        for i in inside {
            let t = time[i];
            let estimate = shape(t) + lerp(t, (t1, d1), (t2, d2));
            let (lower, upper) = (
                trace_value(Trace::Lower, t, ends.0, ends.1, decel_max_mps2),
                trace_value(Trace::Upper, t, ends.0, ends.1, decel_max_mps2),
            );
            agrees &= estimate.is_finite()
                && estimate - spread_mps <= upper + 1e-9
                && estimate + spread_mps >= lower - 1e-9;
            let v = estimate.clamp(lower, upper.max(lower));
            band_mps = band_mps
                .max((v - (v - spread_mps).max(lower)).max((v + spread_mps).min(upper) - v));
            let line = trace_value(Trace::Line, t, ends.0, ends.1, decel_max_mps2);
            envelope_mps = envelope_mps.max((line - lower).max(upper - line));
            fill.push((i, v));
        }
        if agrees && band_mps < envelope_mps {
            out.push(Cover {
                gap: gap.clone(),
                shape: CoverShape {
                    channels,
                    spread_mps,
                },
                fill,
            });
        }
    }
    out
}

/// The long gaps of the reference channels that start inside a stop's braking (from its onset to
/// its end and the crossing fit after it), with their stop's onset.
fn long_gaps_in_stops<'r>(
    run: &'r Run,
    reference: &Reference,
    found: &Applications,
    cfg: &MetricsConfig,
) -> Vec<(f64, &'r Gap)> {
    let Some(&t_last) = run.time_s.last() else {
        return Vec::new();
    };
    let long: Vec<&Gap> = run
        .gaps
        .iter()
        .filter(|g| {
            g.duration_s() > cfg.max_gap_s
                && g.signal.is_none_or(|s| reference.channels.contains(&s))
        })
        .collect();
    let mut out = Vec::new();
    for stop in &found.stops {
        let end = stop.t_end_s.map_or(t_last, |t| t + cfg.crossing_fit_s);
        out.extend(
            long.iter()
                .filter(|g| g.from_s >= stop.t0_s && g.from_s < end)
                .map(|g| (stop.t0_s, *g)),
        );
    }
    out
}

/// The hardest deceleration allowed inside a gap of the reference ([`DECEL_FACTOR`] × the hardest
/// around it); `None` when the speed at its ends is not finite, or rose across it (a braked
/// vehicle that sped up: no bound holds).
fn envelope(run: &Run, reference: &Reference, gap: &Gap) -> Option<f64> {
    let (first, last) = (run.time_s[0], run.time_s[run.len() - 1]);
    let speed = |t: f64| interp(&run.time_s, &reference.speed_mps, t);
    let (t1, t2) = (gap.from_s, gap.to_s);
    let (v1, v2) = (speed(t1), speed(t2));
    if !(v1.is_finite() && v2.is_finite()) || v2 > v1 + 1e-9 {
        return None;
    }
    let before = (speed((t1 - AROUND_S).max(first)) - v1) / AROUND_S;
    let after = (v2 - speed((t2 + AROUND_S).min(last))) / AROUND_S;
    let across = (v1 - v2) / (t2 - t1);
    let hardest = [before, after, across]
        .into_iter()
        .filter(|a| a.is_finite())
        .fold(0.0, f64::max);
    Some(DECEL_FACTOR * hardest)
}

/// Which trace a gap is bridged with.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Trace {
    Line,
    Lower,
    Upper,
}

/// The reference channel's value inside a gap from `(t1, v1)` to `(t2, v2)` at `t`, on `trace`.
fn trace_value(
    trace: Trace,
    t: f64,
    (t1, v1): (f64, f64),
    (t2, v2): (f64, f64),
    decel_max_mps2: f64,
) -> f64 {
    match trace {
        Trace::Line => lerp(t, (t1, v1), (t2, v2)),
        Trace::Lower => (v1 - decel_max_mps2 * (t - t1)).max(v2),
        Trace::Upper => (v2 + decel_max_mps2 * (t2 - t)).min(v1),
    }
}

/// The long gaps of the reference inside each stop's braking, and each figure's worst-case
/// error from them (see the module doc). Stops without such gaps are left out. `covers` are the
/// gaps whose values `run` already holds from other speed channels ([`covers`], [`filled`]):
/// their extremes are that shape ± its spread, inside the envelope.
pub fn bounds(
    run: &Run,
    reference: &Reference,
    found: &Applications,
    cfg: &MetricsConfig,
    covers: &[Cover],
) -> Vec<StopBounds> {
    if run.len() < 2 {
        return Vec::new();
    }
    let t_last = run.time_s[run.len() - 1];
    let in_stops = long_gaps_in_stops(run, reference, found, cfg);
    let mut out = Vec::new();
    for stop in &found.stops {
        let end = stop.t_end_s.map_or(t_last, |t| t + cfg.crossing_fit_s);
        let mut gaps = Vec::new();
        for (_, gap) in in_stops.iter().filter(|(t0, _)| *t0 == stop.t0_s) {
            let Some(decel_max_mps2) = envelope(run, reference, gap) else {
                gaps.clear();
                break;
            };
            let cover = covers
                .iter()
                .find(|c| c.gap == **gap)
                .map(|c| c.shape.clone());
            gaps.push(Enveloped {
                gap: (*gap).clone(),
                decel_max_mps2,
                cover,
            });
        }
        if gaps.is_empty() {
            continue;
        }
        let from = (stop.t0_s - CONTEXT_S).max(run.time_s[0]);
        let to = (end + CONTEXT_S).min(t_last);
        let relaxed = MetricsConfig {
            max_gap_s: f64::INFINITY,
            decel_events_mps2: None,
            ..cfg.clone()
        };
        let figures_on = |trace: Trace| -> Option<StopMetrics> {
            let run = with_trace(run, reference, &gaps, trace, from, to);
            let stops = super::evaluate_plain(&run, &relaxed).ok()?.stops;
            stops
                .into_iter()
                .min_by(|a, b| {
                    (a.t0_s - stop.t0_s)
                        .abs()
                        .total_cmp(&(b.t0_s - stop.t0_s).abs())
                })
                .filter(|s| (s.t0_s - stop.t0_s).abs() < 0.5)
        };
        let (Some(line), lower, upper) = (
            figures_on(Trace::Line),
            figures_on(Trace::Lower),
            figures_on(Trace::Upper),
        ) else {
            continue;
        };
        let mut error = BTreeMap::new();
        let extremes: Vec<&StopMetrics> = [&lower, &upper].into_iter().flatten().collect();
        if extremes.len() == 2 {
            let figures = super::figure::FIGURES
                .iter()
                .filter(|f| f.slot.is_some())
                .map(|f| f.key.to_string());
            for key in figures.chain(Wheel::ALL.map(|w| format!("wheels.{w}"))) {
                if let Some(e) = worst(&line, &extremes, |m| m.value_of(&key)) {
                    error.insert(key, e);
                }
            }
        }
        out.push(StopBounds {
            t0_s: stop.t0_s,
            gaps,
            error,
        });
    }
    out
}

/// The largest difference of a figure between the straight-line trace and the extremes; none
/// when it is null on any of them.
fn worst(
    line: &StopMetrics,
    extremes: &[&StopMetrics],
    value: impl Fn(&StopMetrics) -> Option<f64>,
) -> Option<f64> {
    let at = value(line)?;
    extremes
        .iter()
        .map(|m| value(m).map(|v| (v - at).abs()))
        .try_fold(0.0, |acc: f64, e| e.map(|e| acc.max(e)))
}

/// The stretch `[from, to]` of the run, with the reference channels inside the bounded gaps on
/// `trace`; where the time base itself has the gap, points are put into it at the log's sample
/// period (the other channels interpolated there, binary ones held).
fn with_trace(
    run: &Run,
    reference: &Reference,
    gaps: &[Enveloped],
    trace: Trace,
    from: f64,
    to: f64,
) -> Run {
    let first = run.time_s.partition_point(|&t| t < from);
    let last = run.time_s.partition_point(|&t| t <= to);
    let step = run.sample_period_s();
    let mut time_s: Vec<f64> = Vec::with_capacity(last - first);
    // Whether each new sample is one of the run's (else a point put into a gap of the time base).
    let mut is_original: Vec<bool> = Vec::with_capacity(last - first);
    for i in first..last {
        let t = run.time_s[i];
        time_s.push(t);
        is_original.push(true);
        let Some(next) = run.time_s.get(i + 1).copied().filter(|_| i + 1 < last) else {
            continue;
        };
        let in_time_base_gap = gaps
            .iter()
            .any(|e| e.gap.signal.is_none() && e.gap.from_s == t && e.gap.to_s == next);
        if in_time_base_gap && step > 0.0 && step.is_finite() {
            // At least MIN_POINTS_PER_GAP, so that the extremes' corners are resolved: the
            // trapezoid rule rounds a corner off by about A h² / 8 over a step h.
            let n =
                (((next - t) / step).ceil() as usize).clamp(MIN_POINTS_PER_GAP, MAX_POINTS_PER_GAP);
            for k in 1..n {
                time_s.push(t + (next - t) * k as f64 / n as f64);
                is_original.push(false);
            }
        }
    }
    let window = &run.time_s[first..last];
    let mut signals = BTreeMap::new();
    for (signal, values) in &run.signals {
        let original = &values[first..last];
        let binary = signal.quantity() == Quantity::Binary;
        let mut k = 0;
        let mut out: Vec<f64> = time_s
            .iter()
            .zip(&is_original)
            .map(|(&t, &orig)| {
                if orig {
                    k += 1;
                    return original[k - 1];
                }
                if binary {
                    original[k - 1]
                } else {
                    interp(window, original, t)
                }
            })
            .collect();
        if reference.channels.contains(signal) {
            for e in gaps
                .iter()
                .filter(|e| e.gap.signal.is_none() || e.gap.signal == Some(*signal))
            {
                let (t1, t2) = (e.gap.from_s, e.gap.to_s);
                let ends = (
                    (t1, interp(window, original, t1)),
                    (t2, interp(window, original, t2)),
                );
                let lo = time_s.partition_point(|&t| t <= t1);
                let hi = time_s.partition_point(|&t| t < t2);
                for j in lo..hi {
                    let limit = trace_value(trace, time_s[j], ends.0, ends.1, e.decel_max_mps2);
                    out[j] = match (&e.cover, trace) {
                        // The run holds the shape the other channels gave; the extremes are it ± its spread.
                        (Some(_), Trace::Line) => out[j],
                        (Some(c), Trace::Lower) => (out[j] - c.spread_mps).max(limit),
                        (Some(c), Trace::Upper) => (out[j] + c.spread_mps).min(limit),
                        (None, _) => limit,
                    };
                }
            }
        }
        signals.insert(*signal, out);
    }
    let extra = BTreeMap::new();
    Run {
        label: run.label.clone(),
        time_s,
        signals,
        trigger_events_s: run
            .trigger_events_s
            .iter()
            .copied()
            .filter(|t| (from..=to).contains(t))
            .collect(),
        meta: run.meta.clone(),
        extra,
        ingest_notes: Vec::new(),
        gaps: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gap_index_finds_overlaps_of_nested_and_overlapping_gaps() {
        let gap = |from_s, to_s| Gap {
            signal: None,
            from_s,
            to_s,
        };
        let gaps = [gap(5.0, 6.0), gap(1.0, 4.0), gap(2.0, 2.5)];
        let index = GapIndex::of(gaps.iter());
        for (t, inside) in [
            (0.5, false),
            (1.0, false),
            (1.5, true),
            (2.2, true),
            (3.0, true),
            (4.0, false),
            (4.5, false),
            (5.5, true),
            (6.5, false),
        ] {
            assert_eq!(index.overlaps(t, t), inside, "{t}");
        }
        assert!(index.overlaps(4.2, 5.1) && !index.overlaps(4.2, 4.9) && index.overlaps(3.9, 4.5));
        assert!(!GapIndex::of([].iter()).overlaps(0.0, 10.0));
    }

    #[test]
    fn the_extreme_traces_keep_to_the_limits_and_meet_both_ends() {
        let (a, b) = ((1.0, 20.0), (1.4, 17.6)); // 6 m/s² across the gap
        let limit = 9.0;
        for trace in [Trace::Line, Trace::Lower, Trace::Upper] {
            assert!((trace_value(trace, 1.0, a, b, limit) - 20.0).abs() < 1e-12);
            assert!((trace_value(trace, 1.4, a, b, limit) - 17.6).abs() < 1e-12);
        }
        // Lower: 9 m/s² from the start until 17.6 m/s; upper: 20 m/s until 9 m/s² reaches 17.6.
        assert!((trace_value(Trace::Lower, 1.3, a, b, limit) - 17.6).abs() < 1e-12);
        assert!((trace_value(Trace::Lower, 1.1, a, b, limit) - 19.1).abs() < 1e-12);
        assert!((trace_value(Trace::Upper, 1.1, a, b, limit) - 20.0).abs() < 1e-12);
        assert!((trace_value(Trace::Upper, 1.3, a, b, limit) - 18.5).abs() < 1e-12);
        // The distance between the extremes and the line is (g²/2)(A − ā)ā/A each way.
        let area = |trace: Trace| {
            (0..4000)
                .map(|i| trace_value(trace, 1.0 + (i as f64 + 0.5) * 1e-4, a, b, limit) * 1e-4)
                .sum::<f64>()
        };
        let closed = 0.4f64.powi(2) / 2.0 * (limit - 6.0) * 6.0 / limit;
        assert!(
            (area(Trace::Upper) - area(Trace::Line) - closed).abs() < 1e-6,
            "{} vs {closed}",
            area(Trace::Upper) - area(Trace::Line)
        );
        assert!((area(Trace::Line) - area(Trace::Lower) - closed).abs() < 1e-6);
    }
}
