//! Putting signals sampled on their own clocks onto one time base. NaN source samples (a message
//! that lacked the field, a blank CSV cell) are skipped, without copying the source.
//!
//! A source is defined only from its first to its last valid sample: before and after, the
//! result is NaN (the channel started late or ended early), never a value carried out to the
//! ends. Ingest's `finish` decides what such stretches become.

use crate::signal::lerp;

/// Walks the valid (non-NaN) source samples in step with increasing destination times.
struct ValidWalk<'a> {
    src_t: &'a [f64],
    src_v: &'a [f64],
    /// The latest valid sample at or before the current time (or the first valid one).
    at: usize,
    /// The valid sample after `at`, if any.
    next: Option<usize>,
    /// Time of the first and the last valid sample.
    first_s: f64,
    last_s: f64,
}

impl<'a> ValidWalk<'a> {
    fn new(src_t: &'a [f64], src_v: &'a [f64]) -> Option<Self> {
        let first = src_v.iter().position(|v| !v.is_nan())?;
        let last = src_v.iter().rposition(|v| !v.is_nan())?;
        let mut walk = ValidWalk {
            src_t,
            src_v,
            at: first,
            next: None,
            first_s: src_t[first],
            last_s: src_t[last],
        };
        walk.next = walk.valid_from(first + 1);
        Some(walk)
    }

    fn valid_from(&self, k: usize) -> Option<usize> {
        (k..self.src_v.len()).find(|&i| !self.src_v[i].is_nan())
    }

    fn advance_to(&mut self, t: f64) {
        while let Some(n) = self.next {
            if self.src_t[n] > t {
                break;
            }
            self.at = n;
            self.next = self.valid_from(n + 1);
        }
    }

    /// Is `t` inside the source's own span, first to last valid sample?
    fn covers(&self, t: f64) -> bool {
        t >= self.first_s && t <= self.last_s
    }
}

/// Linear interpolation of `(src_t, src_v)` at every `dst_t`; NaN before the first and after the
/// last valid source sample. Both time vectors must be increasing (at the valid samples); the
/// walk is a single merge pass.
pub fn interpolate(src_t: &[f64], src_v: &[f64], dst_t: &[f64]) -> Vec<f64> {
    let Some(mut walk) = ValidWalk::new(src_t, src_v) else {
        return vec![f64::NAN; dst_t.len()];
    };
    dst_t
        .iter()
        .map(|&t| {
            if !walk.covers(t) {
                return f64::NAN;
            }
            walk.advance_to(t);
            let (i, v_i) = (walk.at, src_v[walk.at]);
            match walk.next {
                Some(n) if t > src_t[i] => lerp(t, (src_t[i], v_i), (src_t[n], src_v[n])),
                _ => v_i,
            }
        })
        .collect()
}

/// Zero-order hold: the latest valid source value at or before each `dst_t`; NaN before the
/// first and after the last valid source sample. For binary signals, which must never be
/// interpolated.
pub fn hold(src_t: &[f64], src_v: &[f64], dst_t: &[f64]) -> Vec<f64> {
    let Some(mut walk) = ValidWalk::new(src_t, src_v) else {
        return vec![f64::NAN; dst_t.len()];
    };
    dst_t
        .iter()
        .map(|&t| {
            if !walk.covers(t) {
                return f64::NAN;
            }
            walk.advance_to(t);
            src_v[walk.at]
        })
        .collect()
}

/// Set to NaN the values at destination times that fall strictly inside a hole of the source:
/// two consecutive valid source samples further apart than `longer_than_s`. Interpolation would
/// bridge such a hole with a straight line that was never measured; NaN leaves the decision to
/// ingest's `finish`, as for any other stretch without samples.
pub fn blank_holes(
    src_t: &[f64],
    src_v: &[f64],
    dst_t: &[f64],
    values: &mut [f64],
    longer_than_s: f64,
) {
    let mut prev: Option<f64> = None;
    let mut k = 0;
    for (&t, _) in src_t.iter().zip(src_v).filter(|(_, v)| !v.is_nan()) {
        if let Some(p) = prev.filter(|p| t - p > longer_than_s) {
            while k < dst_t.len() && dst_t[k] <= p {
                k += 1;
            }
            while k < dst_t.len() && dst_t[k] < t {
                values[k] = f64::NAN;
                k += 1;
            }
        }
        prev = Some(t);
    }
}

/// Median spacing of the valid samples, s (NaN with fewer than two).
pub fn median_valid_step(src_t: &[f64], src_v: &[f64]) -> f64 {
    let valid: Vec<f64> = src_t
        .iter()
        .zip(src_v)
        .filter(|(_, v)| !v.is_nan())
        .map(|(t, _)| *t)
        .collect();
    crate::signal::median_step(&valid)
}

/// Whether a signal is a speed that may cover a dropout of the reference speed's clock: a wheel's
/// or a drum's (the metrics judge whether it does, stop by stop). Only their samples join the time
/// base in [`fill_dropouts`], so that a clock of exact event times (a brake topic written at its
/// edges) leaves the time base as it is.
pub fn covers_speed(signal: crate::run::Signal) -> bool {
    matches!(
        signal,
        crate::run::Signal::WheelSpeed(_) | crate::run::Signal::DrumSpeed(_)
    )
}

/// The time base where the reference speed's own clock dropped frames ([`fill_dropouts`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Filled {
    /// The base's timestamps with the others' inside its dropouts merged in.
    pub time_s: Vec<f64>,
    /// For each timestamp, whether it is one of the base's own.
    pub own: Vec<bool>,
    /// What the dropouts were and how many samples were kept, for the ingest notes.
    pub note: String,
}

impl Filled {
    /// A base channel's samples spread onto the filled time base: NaN (no sample) at the
    /// timestamps that are not the base's own.
    pub fn spread(&self, values: &[f64]) -> Vec<f64> {
        let mut source = values.iter();
        self.own
            .iter()
            .map(|&o| {
                if o {
                    source.next().copied().unwrap_or(f64::NAN)
                } else {
                    f64::NAN
                }
            })
            .collect()
    }

    /// How many timestamps were put into the dropouts.
    pub fn inserted(&self) -> usize {
        self.own.iter().filter(|o| !**o).count()
    }
}

/// The time base where the reference speed's own clock (`base`, named `base_name` in the note)
/// dropped frames: the timestamps of `others` (clocks that carry a speed, [`covers_speed`]) that
/// fall strictly inside its dropouts (steps longer than [`super::TIME_GAP_STEPS`] × its median
/// step) merged in. Without them the samples that the other channels have inside a dropout
/// (wheel speeds at 31 Hz while a 10 Hz CAN speed missed four frames) would be interpolated away;
/// kept, the reference channel has a gap of its own there, which ingest's `finish` bridges and the
/// metrics judge per stop, where another speed channel may cover it. `None`: no dropout, or no
/// other sample inside one; the base is then the time base as it is.
pub fn fill_dropouts(base_name: &str, base: &[f64], others: &[&[f64]]) -> Option<Filled> {
    fill_dropouts_of(base_name, base, &super::step_gaps(None, base), others)
}

/// [`fill_dropouts`] of a base whose dropouts are known.
fn fill_dropouts_of(
    base_name: &str,
    base: &[f64],
    dropouts: &[crate::run::Gap],
    others: &[&[f64]],
) -> Option<Filled> {
    if dropouts.is_empty() || others.is_empty() {
        return None;
    }
    let mut inserted: Vec<f64> = Vec::new();
    for gap in dropouts {
        for times in others {
            let from = times.partition_point(|&t| t <= gap.from_s);
            let to = times.partition_point(|&t| t < gap.to_s);
            inserted.extend(
                times[from..to.max(from)]
                    .iter()
                    .copied()
                    .filter(|t| t.is_finite()),
            );
        }
    }
    if inserted.is_empty() {
        return None;
    }
    inserted.sort_by(f64::total_cmp);
    inserted.dedup();
    let mut time_s = Vec::with_capacity(base.len() + inserted.len());
    let mut own = Vec::with_capacity(base.len() + inserted.len());
    let (mut i, mut k) = (0, 0);
    while i < base.len() || k < inserted.len() {
        if k == inserted.len() || (i < base.len() && base[i] <= inserted[k]) {
            time_s.push(base[i]);
            own.push(true);
            i += 1;
        } else {
            time_s.push(inserted[k]);
            own.push(false);
            k += 1;
        }
    }
    let note = format!(
        "time base: the clock of the reference speed ({base_name}) has {}; the {} sample(s) other channels have inside them are kept on the time base, where the reference is a gap of its own",
        super::describe_gaps(dropouts),
        inserted.len()
    );
    Some(Filled { time_s, own, note })
}

/// Samples taken together on one clock: an MDF channel group, a topic. `signals` are on
/// `time_s` (NaN: that sample is missing or invalid).
#[derive(Debug, Clone, Default)]
pub struct Clocked {
    /// What the clock is, for notes (`channel group "Speed"`).
    pub name: String,
    /// Its timestamps, s, strictly increasing.
    pub time_s: Vec<f64>,
    /// Each signal's samples, one per timestamp.
    pub signals: Vec<(crate::run::Signal, Vec<f64>)>,
}

/// Put signals sampled on their own clocks onto the reference time base, as the MCAP reader puts
/// topics: the time base is the clock holding the reference speed (drum speeds on a bench, else
/// the vehicle speed; `source` says which, `None`: a bench when there are drum speeds); signals on
/// that clock are taken as they are (continuous ones) or held over their missing samples (binary
/// ones); signals on other clocks are interpolated (continuous) or held (binary), after the
/// dropouts of their own clock are recorded as gaps ([`super::step_gaps`]) with a note. A brake
/// trigger's rising edges are kept at their own times in `run.trigger_events_s`. `None`: no clock
/// has a reference speed (the caller says what the log lacks); `run` is then unchanged. Where the
/// base clock dropped frames, the other clocks' samples inside the dropouts join the time base
/// ([`fill_dropouts`]).
pub fn onto_reference(
    clocks: Vec<Clocked>,
    source: Option<crate::run::Source>,
    run: &mut crate::run::Run,
) -> Option<crate::run::Signal> {
    use crate::run::{Gap, Quantity, Signal, Source, Wheel};
    let present = |s: Signal| {
        clocks.iter().position(|c| {
            c.signals
                .iter()
                .any(|(x, v)| *x == s && v.iter().any(|v| !v.is_nan()))
        })
    };
    let bench = source == Some(Source::Bench)
        || (source.is_none()
            && Wheel::ALL
                .iter()
                .any(|&w| present(Signal::DrumSpeed(w)).is_some()));
    let mut candidates: Vec<Signal> = Vec::new();
    if bench {
        candidates.extend(Wheel::ALL.map(Signal::DrumSpeed));
    }
    candidates.push(Signal::VehicleSpeed);
    let (reference, base) = candidates
        .into_iter()
        .find_map(|s| present(s).map(|c| (s, c)))?;
    let mut clocks = clocks;
    run.time_s = std::mem::take(&mut clocks[base].time_s);
    // The dropouts of the time base's own clock: where other clocks' samples may join it, and
    // the gaps of the clocks that tick with it (a logger that writes several groups per sample).
    let base_dropouts = super::step_gaps(None, &run.time_s);
    let filled = {
        let others: Vec<&[f64]> = clocks
            .iter()
            .enumerate()
            .filter(|(i, c)| *i != base && c.signals.iter().any(|(s, _)| covers_speed(*s)))
            .map(|(_, c)| c.time_s.as_slice())
            .collect();
        fill_dropouts_of(&clocks[base].name, &run.time_s, &base_dropouts, &others)
    };
    if let Some(filled) = filled {
        for (_, values) in clocks[base].signals.iter_mut() {
            *values = filled.spread(values);
        }
        run.ingest_notes.push(filled.note);
        run.time_s = filled.time_s;
    }
    for (i, clock) in clocks.into_iter().enumerate() {
        let on_base = i == base;
        let same_clock = !on_base && clock.time_s == run.time_s;
        let times: &[f64] = if on_base { &run.time_s } else { &clock.time_s };
        // The dropouts of the clock itself, found once for the signals without missing samples.
        let mut clock_gaps: Option<Vec<Gap>> = if same_clock {
            Some(base_dropouts.clone())
        } else {
            None
        };
        let mut edges = Vec::new();
        let mut notes = Vec::new();
        let mut gaps = Vec::new();
        let mut resampled = Vec::new();
        for (signal, values) in clock.signals {
            if signal == Signal::BrakeTrigger {
                let mut last = 0.0;
                for (t, &v) in times.iter().zip(&values) {
                    if v.is_nan() {
                        continue;
                    }
                    if v >= 0.5 && last < 0.5 {
                        edges.push(*t);
                    }
                    last = v;
                }
            }
            let binary = signal.quantity() == Quantity::Binary;
            let values = if on_base && !binary {
                values // already on the time base; missing samples are bridged by ingest's finish
            } else {
                if !on_base {
                    let own: Vec<Gap> = if values.iter().all(|v| !v.is_nan()) {
                        let clock = clock_gaps.get_or_insert_with(|| super::step_gaps(None, times));
                        clock
                            .iter()
                            .map(|g| Gap {
                                signal: Some(signal),
                                ..g.clone()
                            })
                            .collect()
                    } else {
                        let valid: Vec<f64> = times
                            .iter()
                            .zip(&values)
                            .filter(|(_, v)| !v.is_nan())
                            .map(|(t, _)| *t)
                            .collect();
                        super::step_gaps(Some(signal), &valid)
                    };
                    if !own.is_empty() {
                        notes.push(format!(
                            "{signal}: {} on the own clock of {}; {} across",
                            super::describe_gaps(&own),
                            clock.name,
                            if binary { "held" } else { "interpolated" }
                        ));
                    }
                    gaps.extend(own);
                }
                if same_clock && values.iter().all(|v| !v.is_nan()) {
                    values // sampled at the base's own times: interpolation or hold would return them
                } else if binary {
                    hold(times, &values, &run.time_s)
                } else {
                    interpolate(times, &values, &run.time_s)
                }
            };
            resampled.push((signal, values));
        }
        run.trigger_events_s.extend(edges);
        run.ingest_notes.extend(notes);
        run.gaps.extend(gaps);
        run.signals.extend(resampled);
    }
    Some(reference)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn same(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| x == y || (x.is_nan() && y.is_nan()))
    }

    #[test]
    fn interpolates_and_holds_inside_the_source_span() {
        let src_t = [0.0, 1.0, 2.0];
        let src_v = [0.0, 10.0, 20.0];
        let dst = [0.0, 0.5, 1.0, 1.25, 2.0];
        assert_eq!(
            interpolate(&src_t, &src_v, &dst),
            vec![0.0, 5.0, 10.0, 12.5, 20.0]
        );
        assert_eq!(hold(&src_t, &src_v, &dst), vec![0.0, 0.0, 10.0, 10.0, 20.0]);
    }

    #[test]
    fn undefined_before_the_first_and_after_the_last_sample() {
        let src_t = [1.0, 2.0, 3.0];
        let src_v = [10.0, 20.0, 30.0];
        let dst = [0.0, 0.999, 1.0, 2.5, 3.0, 3.001, 4.0];
        let nan = f64::NAN;
        assert!(same(
            &interpolate(&src_t, &src_v, &dst),
            &[nan, nan, 10.0, 25.0, 30.0, nan, nan]
        ));
        assert!(same(
            &hold(&src_t, &src_v, &dst),
            &[nan, nan, 10.0, 20.0, 30.0, nan, nan]
        ));
    }

    #[test]
    fn skips_missing_samples() {
        let src_t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let src_v = [f64::NAN, 10.0, f64::NAN, 30.0, f64::NAN];
        let dst = [0.0, 1.0, 1.5, 2.0, 3.0, 4.0];
        let nan = f64::NAN;
        // The span is that of the valid samples (1 to 3 s), not of the rows.
        assert!(same(
            &interpolate(&src_t, &src_v, &dst),
            &[nan, 10.0, 15.0, 20.0, 30.0, nan]
        ));
        assert!(same(
            &hold(&src_t, &src_v, &dst),
            &[nan, 10.0, 10.0, 10.0, 30.0, nan]
        ));
        assert!(interpolate(&src_t, &[f64::NAN; 5], &dst)
            .iter()
            .all(|v| v.is_nan()));
        assert!(hold(&src_t, &[f64::NAN; 5], &dst)
            .iter()
            .all(|v| v.is_nan()));
    }

    #[test]
    fn holes_longer_than_the_limit_are_left_undefined() {
        // Samples every 0.1 s, but none from 0.3 to 1.0 s.
        let src_t = [0.0, 0.1, 0.2, 0.3, 1.0, 1.1];
        let src_v = [0.0, 1.0, 2.0, 3.0, 10.0, 11.0];
        let dst = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1];
        let mut values = interpolate(&src_t, &src_v, &dst);
        blank_holes(&src_t, &src_v, &dst, &mut values, 0.25);
        let defined: Vec<bool> = values.iter().map(|v| v.is_finite()).collect();
        // 0.3 and 1.0 s are samples; 0.4–0.9 s lie inside the hole.
        let want = [
            true, true, true, true, false, false, false, false, false, false, true, true,
        ];
        assert_eq!(defined, want);
        // A limit above the hole leaves the interpolation alone.
        let mut kept = interpolate(&src_t, &src_v, &dst);
        blank_holes(&src_t, &src_v, &dst, &mut kept, 0.8);
        assert!(kept.iter().all(|v| v.is_finite()));
        assert!((median_valid_step(&src_t, &src_v) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn a_dropout_of_the_base_clock_keeps_the_covering_samples_inside_it() {
        use crate::run::{Run, Signal, Wheel};
        // A 10 Hz vehicle speed that misses the frames from 0.3 to 0.7 s; a 25 Hz wheel speed.
        let base_t: Vec<f64> = [0.0, 0.1, 0.2, 0.3, 0.7, 0.8, 0.9, 1.0].to_vec();
        let wheel_t: Vec<f64> = (0..=25).map(|i| i as f64 * 0.04).collect();
        let filled = fill_dropouts("speed", &base_t, &[&wheel_t])
            .expect("one dropout with wheel samples inside");
        let inside: Vec<f64> = filled
            .time_s
            .iter()
            .zip(&filled.own)
            .filter(|(_, o)| !**o)
            .map(|(t, _)| *t)
            .collect();
        assert_eq!(inside.len(), 10, "0.32 … 0.68 s: {inside:?}");
        assert_eq!(filled.inserted(), 10);
        assert!(inside.iter().all(|&t| t > 0.3 && t < 0.7));
        assert!(filled.time_s.windows(2).all(|w| w[0] < w[1]));
        // The base's own samples where its timestamps are, NaN where the others' are.
        let spread = filled.spread(&base_t);
        for ((v, t), own) in spread.iter().zip(&filled.time_s).zip(&filled.own) {
            assert_eq!(v.is_nan(), !own, "at {t}");
            assert!(!own || v == t, "at {t}: {v}");
        }
        assert!(
            filled
                .note
                .contains("(speed) has 1 gap(s), longest 0.400 s")
                && filled.note.contains("the 10 sample(s)"),
            "{}",
            filled.note
        );
        // No dropout, or nothing inside it: the base as it is.
        assert!(fill_dropouts("wheel", &wheel_t, &[&base_t]).is_none());
        assert!(fill_dropouts("speed", &base_t, &[&[0.05, 0.95][..]]).is_none());

        // Through onto_reference: the speed is a gap of its own, the wheel keeps its samples.
        let speed: Vec<f64> = base_t.iter().map(|t| 20.0 - 5.0 * t).collect();
        let wheel: Vec<f64> = wheel_t.iter().map(|t| 19.0 - 5.0 * t).collect();
        let clocks = vec![
            Clocked {
                name: "speed".into(),
                time_s: base_t.clone(),
                signals: vec![(Signal::VehicleSpeed, speed)],
            },
            Clocked {
                name: "wheels".into(),
                time_s: wheel_t.clone(),
                signals: vec![(Signal::WheelSpeed(Wheel::Fl), wheel)],
            },
        ];
        let mut run = Run::default();
        assert_eq!(
            onto_reference(clocks, None, &mut run),
            Some(Signal::VehicleSpeed)
        );
        assert_eq!(run.time_s.len(), base_t.len() + 10);
        let v = run.get(Signal::VehicleSpeed).unwrap();
        let w = run.get(Signal::WheelSpeed(Wheel::Fl)).unwrap();
        for (i, &t) in run.time_s.iter().enumerate() {
            assert!((w[i] - (19.0 - 5.0 * t)).abs() < 1e-9, "the wheel at {t}");
            assert_eq!(v[i].is_nan(), t > 0.3 && t < 0.7, "the speed at {t}");
        }
        assert!(
            run.ingest_notes
                .iter()
                .any(|n| n
                    .contains("time base: the clock of the reference speed (speed) has 1 gap(s)")),
            "{:?}",
            run.ingest_notes
        );
    }
}
