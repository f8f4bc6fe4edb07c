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
//! Only gaps that start at or after the onset are bounded so: before it the vehicle may be
//! accelerating, and v0 is read there. The three traces are evaluated as the stop itself is
//! (the same onset, standstill and crossing rules) on the stretch of the log around it, so that
//! the figures differ only by what happens inside the gaps.

use std::collections::BTreeMap;

use super::StopMetrics;
use crate::config::MetricsConfig;
use crate::run::{Gap, Quantity, Run, Wheel};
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
}

/// Which trace a gap is bridged with.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Trace {
    Line,
    Lower,
    Upper,
}

/// The reference channel's value inside a gap from `(t1, v1)` to `(t2, v2)` at `t`, on `trace`.
fn trace_value(trace: Trace, t: f64, (t1, v1): (f64, f64), (t2, v2): (f64, f64), decel_max_mps2: f64) -> f64 {
    match trace {
        Trace::Line => lerp(t, (t1, v1), (t2, v2)),
        Trace::Lower => (v1 - decel_max_mps2 * (t - t1)).max(v2),
        Trace::Upper => (v2 + decel_max_mps2 * (t2 - t)).min(v1),
    }
}

/// The long gaps of the reference inside each stop's braking, and each figure's worst-case
/// error from them (see the module doc). Stops without such gaps are left out.
pub fn bounds(run: &Run, reference: &Reference, found: &Applications, cfg: &MetricsConfig) -> Vec<StopBounds> {
    let long: Vec<&Gap> = run
        .gaps
        .iter()
        .filter(|g| g.duration_s() > cfg.max_gap_s && g.signal.is_none_or(|s| reference.channels.contains(&s)))
        .collect();
    if long.is_empty() || run.len() < 2 {
        return Vec::new();
    }
    let t_last = run.time_s[run.len() - 1];
    let speed = |t: f64| interp(&run.time_s, &reference.speed_mps, t);
    let mut out = Vec::new();
    for stop in &found.stops {
        let end = stop.t_end_s.map_or(t_last, |t| t + cfg.crossing_fit_s);
        let mut gaps = Vec::new();
        for gap in long.iter().filter(|g| g.from_s >= stop.t0_s && g.from_s < end) {
            let (t1, t2) = (gap.from_s, gap.to_s);
            let (v1, v2) = (speed(t1), speed(t2));
            if !(v1.is_finite() && v2.is_finite()) || v2 > v1 + 1e-9 {
                gaps.clear();
                break; // a braked vehicle that sped up across the gap: no bound holds
            }
            let before = (speed((t1 - AROUND_S).max(run.time_s[0])) - v1) / AROUND_S;
            let after = (v2 - speed((t2 + AROUND_S).min(t_last))) / AROUND_S;
            let across = (v1 - v2) / (t2 - t1);
            let hardest = [before, after, across].into_iter().filter(|a| a.is_finite()).fold(0.0, f64::max);
            gaps.push(Enveloped { gap: (*gap).clone(), decel_max_mps2: DECEL_FACTOR * hardest });
        }
        if gaps.is_empty() {
            continue;
        }
        let from = (stop.t0_s - CONTEXT_S).max(run.time_s[0]);
        let to = (end + CONTEXT_S).min(t_last);
        let relaxed = MetricsConfig { max_gap_s: f64::INFINITY, decel_events_mps2: None, ..cfg.clone() };
        let figures_on = |trace: Trace| -> Option<StopMetrics> {
            let run = with_trace(run, reference, &gaps, trace, from, to);
            let stops = super::evaluate_plain(&run, &relaxed).ok()?.stops;
            stops.into_iter().min_by(|a, b| (a.t0_s - stop.t0_s).abs().total_cmp(&(b.t0_s - stop.t0_s).abs())).filter(|s| (s.t0_s - stop.t0_s).abs() < 0.5)
        };
        let (Some(line), lower, upper) = (figures_on(Trace::Line), figures_on(Trace::Lower), figures_on(Trace::Upper)) else {
            continue;
        };
        let mut error = BTreeMap::new();
        let extremes: Vec<&StopMetrics> = [&lower, &upper].into_iter().flatten().collect();
        if extremes.len() == 2 {
            let figures = super::figure::FIGURES.iter().filter(|f| f.slot.is_some()).map(|f| f.key.to_string());
            for key in figures.chain(Wheel::ALL.map(|w| format!("wheels.{w}"))) {
                if let Some(e) = worst(&line, &extremes, |m| m.value_of(&key)) {
                    error.insert(key, e);
                }
            }
        }
        out.push(StopBounds { t0_s: stop.t0_s, gaps, error });
    }
    out
}

/// The largest difference of a figure between the straight-line trace and the extremes; none
/// when it is null on any of them.
fn worst(line: &StopMetrics, extremes: &[&StopMetrics], value: impl Fn(&StopMetrics) -> Option<f64>) -> Option<f64> {
    let at = value(line)?;
    extremes.iter().map(|m| value(m).map(|v| (v - at).abs())).try_fold(0.0, |acc: f64, e| e.map(|e| acc.max(e)))
}

/// The stretch `[from, to]` of the run, with the reference channels inside the bounded gaps on
/// `trace`; where the time base itself has the gap, points are put into it at the log's sample
/// period (the other channels interpolated there, binary ones held).
fn with_trace(run: &Run, reference: &Reference, gaps: &[Enveloped], trace: Trace, from: f64, to: f64) -> Run {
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
        let Some(next) = run.time_s.get(i + 1).copied().filter(|_| i + 1 < last) else { continue };
        let in_time_base_gap = gaps.iter().any(|e| e.gap.signal.is_none() && e.gap.from_s == t && e.gap.to_s == next);
        if in_time_base_gap && step > 0.0 && step.is_finite() {
            // At least MIN_POINTS_PER_GAP, so that the extremes' corners are resolved: the
            // trapezoid rule rounds a corner off by about A h² / 8 over a step h.
            let n = (((next - t) / step).ceil() as usize).clamp(MIN_POINTS_PER_GAP, MAX_POINTS_PER_GAP);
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
                if binary { original[k - 1] } else { interp(window, original, t) }
            })
            .collect();
        if reference.channels.contains(signal) {
            for e in gaps.iter().filter(|e| e.gap.signal.is_none() || e.gap.signal == Some(*signal)) {
                let (t1, t2) = (e.gap.from_s, e.gap.to_s);
                let ends = ((t1, interp(window, original, t1)), (t2, interp(window, original, t2)));
                let lo = time_s.partition_point(|&t| t <= t1);
                let hi = time_s.partition_point(|&t| t < t2);
                for j in lo..hi {
                    out[j] = trace_value(trace, time_s[j], ends.0, ends.1, e.decel_max_mps2);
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
        trigger_events_s: run.trigger_events_s.iter().copied().filter(|t| (from..=to).contains(t)).collect(),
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
        let area = |trace: Trace| (0..4000).map(|i| trace_value(trace, 1.0 + (i as f64 + 0.5) * 1e-4, a, b, limit) * 1e-4).sum::<f64>();
        let closed = 0.4f64.powi(2) / 2.0 * (limit - 6.0) * 6.0 / limit;
        assert!((area(Trace::Upper) - area(Trace::Line) - closed).abs() < 1e-6, "{} vs {closed}", area(Trace::Upper) - area(Trace::Line));
        assert!((area(Trace::Line) - area(Trace::Lower) - closed).abs() < 1e-6);
    }
}
