//! Property tests (proptest): the numerical building blocks against brute-force references,
//! logs written and read back, figures that must not depend on where the clock starts or on the
//! sample rate beyond a stated tolerance, and readers and decoders fed bytes they never expected.
//!
//! Runs are reproducible: every property starts from the same seed (`PROPTEST_RNG_SEED` picks
//! another, `PROPTEST_CASES` another number of cases), and proptest's failure-persistence files
//! are off. A fixed seed already replays every case on every run, so a file of past failures would
//! add nothing; instead, each failure a property found was shrunk and is kept below as an ordinary
//! `#[test]` (the `regression_*` tests), where it documents the bug it caught.

mod common;

use brakeval::config::MetricsConfig;
use brakeval::run::{Run, Signal};
use brakeval::signal;
use brakeval::stops::{find_applications, Reference};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

// ---------------------------------------------------------------- configuration

/// The seed every property starts from, unless `PROPTEST_RNG_SEED` names another.
const SEED: u64 = 0x6272_616b_6576_616c;

/// `cases` cases (or `PROPTEST_CASES`), a fixed seed, no persistence files.
fn config(cases: u32) -> ProptestConfig {
    let from_env = ProptestConfig::default();
    ProptestConfig {
        cases: if std::env::var_os("PROPTEST_CASES").is_some() { from_env.cases } else { cases },
        rng_seed: match from_env.rng_seed {
            RngSeed::Random => RngSeed::Fixed(SEED),
            fixed => fixed,
        },
        failure_persistence: None,
        ..from_env
    }
}

// ---------------------------------------------------------------- strategies

/// A strictly increasing time base of `n` samples: a start anywhere within ±1000 s and steps
/// from 1 ms to 1 s, spread evenly in their logarithm (so that a log mixes dense and sparse
/// stretches, as a dropout does).
fn time_base(n: usize) -> impl Strategy<Value = Vec<f64>> {
    (-1000.0..1000.0f64, prop::collection::vec(-3.0..0.0f64, n - 1)).prop_map(|(start, exponents)| {
        let mut t = vec![start];
        for e in exponents {
            let last = *t.last().unwrap();
            t.push(last + 10f64.powf(e));
        }
        t
    })
}

/// A time base and values on it (within ±100), 2 to 40 samples.
fn sampled() -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    (2usize..40).prop_flat_map(|n| (time_base(n), prop::collection::vec(-100.0..100.0f64, n)))
}

fn max_abs(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |m, v| m.max(v.abs()))
}

// ---------------------------------------------------------------- references

/// Linear interpolation found by scanning every segment for the one holding `t` (held beyond the
/// ends), written as the weighted mean of its two ends.
fn scan_interp(time: &[f64], values: &[f64], t: f64) -> f64 {
    let n = time.len();
    if t <= time[0] {
        return values[0];
    }
    if t >= time[n - 1] {
        return values[n - 1];
    }
    for i in 0..n - 1 {
        let (a, b) = (time[i], time[i + 1]);
        if a <= t && t <= b {
            return (values[i] * (b - t) + values[i + 1] * (t - a)) / (b - a);
        }
    }
    unreachable!("t lies inside the time base")
}

/// Where the first segment of the piecewise-linear signal from `from` on reaches `reached`:
/// `(segment start, segment end)`, or `Some((from, from))` when it holds at `from` already.
/// Every segment is looked at, from the one that holds `from` to the last.
fn scan_first_reaching(time: &[f64], values: &[f64], from: f64, reached: impl Fn(f64) -> bool) -> Option<(f64, f64)> {
    let n = time.len();
    if from > time[n - 1] {
        return None;
    }
    if reached(scan_interp(time, values, from)) {
        return Some((from.max(time[0]), from.max(time[0])));
    }
    let mut start = from;
    for i in 0..n {
        if time[i] < from {
            continue;
        }
        if reached(values[i]) {
            return Some((start, time[i]));
        }
        start = time[i];
    }
    None
}

// ---------------------------------------------------------------- 1. interpolation, crossings, integrals

proptest! {
    #![proptest_config(config(400))]

    /// `interp` is the scanned interpolation, reproduces every sample exactly, holds the end
    /// values beyond the ends and stays between the two samples around `t`.
    #[test]
    fn interp_matches_a_scan_of_every_segment((time, values) in sampled(), queries in prop::collection::vec(-0.2..1.2f64, 1..20)) {
        let (first, last) = (time[0], time[time.len() - 1]);
        let tol = 4.0 * f64::EPSILON * max_abs(&values);
        for (t, v) in time.iter().zip(&values) {
            prop_assert_eq!(signal::interp(&time, &values, *t), *v, "at the sample {}", t);
        }
        for q in queries {
            let t = first + q * (last - first);
            let got = signal::interp(&time, &values, t);
            let want = scan_interp(&time, &values, t);
            prop_assert!((got - want).abs() <= tol, "at {t}: {got} against {want}");
            let i = time.partition_point(|&x| x <= t).clamp(1, time.len() - 1);
            let (lo, hi) = (values[i - 1].min(values[i]), values[i - 1].max(values[i]));
            prop_assert!(got >= lo - tol && got <= hi + tol, "at {t}: {got} outside [{lo}, {hi}]");
        }
    }

    /// The ingest resamplers (`timebase::interpolate`, `hold`) skip NaN source samples and are
    /// NaN outside the valid samples' span, against a scan over the valid samples; `blank_holes`
    /// blanks exactly the destination times strictly inside a hole longer than its limit.
    #[test]
    fn resampling_onto_a_time_base_matches_a_scan(
        (src_t, src_v) in sampled(),
        missing in prop::collection::vec(any::<bool>(), 40),
        dst in prop::collection::vec(-0.2..1.2f64, 1..30),
        limit in 0.001..2.0f64,
    ) {
        use brakeval::ingest::timebase;
        let src_v: Vec<f64> = src_v.iter().zip(&missing).map(|(v, m)| if *m { f64::NAN } else { *v }).collect();
        let (first, last) = (src_t[0], src_t[src_t.len() - 1]);
        let mut dst_t: Vec<f64> = dst.iter().map(|q| first + q * (last - first)).collect();
        // Some destination times on source samples, where both must be exact.
        dst_t.extend(src_t.iter().step_by(3));
        dst_t.sort_by(f64::total_cmp);
        dst_t.dedup();
        let valid: Vec<(f64, f64)> = src_t.iter().zip(&src_v).filter(|(_, v)| !v.is_nan()).map(|(t, v)| (*t, *v)).collect();
        let interpolated = timebase::interpolate(&src_t, &src_v, &dst_t);
        let held = timebase::hold(&src_t, &src_v, &dst_t);
        let mut blanked = interpolated.clone();
        timebase::blank_holes(&src_t, &src_v, &dst_t, &mut blanked, limit);
        let tol = 4.0 * f64::EPSILON * max_abs(&valid.iter().map(|p| p.1).collect::<Vec<_>>());
        for (k, &t) in dst_t.iter().enumerate() {
            let inside = !valid.is_empty() && t >= valid[0].0 && t <= valid[valid.len() - 1].0;
            if !inside {
                prop_assert!(interpolated[k].is_nan() && held[k].is_nan(), "at {t}, outside the valid span");
                continue;
            }
            let vt: Vec<f64> = valid.iter().map(|p| p.0).collect();
            let vv: Vec<f64> = valid.iter().map(|p| p.1).collect();
            let want = scan_interp(&vt, &vv, t);
            prop_assert!((interpolated[k] - want).abs() <= tol, "interpolate at {t}: {} against {want}", interpolated[k]);
            let latest = valid.iter().rev().find(|p| p.0 <= t).unwrap().1;
            prop_assert_eq!(held[k], latest, "hold at {}", t);
            if let Some(&(_, v)) = valid.iter().find(|p| p.0 == t) {
                prop_assert_eq!(interpolated[k], v, "interpolate on the sample at {}", t);
            }
            let in_hole = valid.windows(2).any(|w| w[1].0 - w[0].0 > limit && w[0].0 < t && t < w[1].0);
            prop_assert_eq!(blanked[k].is_nan(), in_hole, "blank_holes at {} (limit {})", t, limit);
        }
    }

    /// `first_fall_below` and `first_rise_above` find the first segment (from `from_s` on) that
    /// reaches the level, and a time in it where the interpolated signal is at the level; `None`
    /// exactly when no segment reaches it.
    #[test]
    fn level_crossings_match_a_scan_of_every_segment(
        (time, values) in sampled(),
        level_at in 0.0..1.0f64,
        from_at in -0.2..1.2f64,
    ) {
        let (first, last) = (time[0], time[time.len() - 1]);
        let from = first + from_at * (last - first);
        let (lo, hi) = (values.iter().cloned().fold(f64::INFINITY, f64::min), values.iter().cloned().fold(f64::NEG_INFINITY, f64::max));
        let level = lo + level_at * (hi - lo);
        let tol_v = 8.0 * f64::EPSILON * (max_abs(&values) + level.abs());
        for falls in [true, false] {
            let got = if falls {
                signal::first_fall_below(&time, &values, level, from)
            } else {
                signal::first_rise_above(&time, &values, level, from)
            };
            let reached = |v: f64| if falls { v <= level } else { v >= level };
            let want = scan_first_reaching(&time, &values, from, reached);
            match (got, want) {
                (None, None) => {}
                (Some(t), Some((a, b))) => {
                    let slack = 4.0 * f64::EPSILON * t.abs().max(1.0);
                    prop_assert!(t >= a - slack && t <= b + slack, "falls {falls}: {t} outside the first reaching segment [{a}, {b}]");
                    prop_assert!(t >= from.max(first) - slack, "falls {falls}: {t} before {from}");
                    if a < b {
                        // A time is known to its last bit, so the value there to the slope times it.
                        let slope = (scan_interp(&time, &values, b) - scan_interp(&time, &values, a)) / (b - a);
                        let v = scan_interp(&time, &values, t);
                        let tol = tol_v + slope.abs() * slack;
                        prop_assert!((v - level).abs() <= tol, "falls {falls}: the signal is {v} at {t}, not {level}");
                    }
                }
                (got, want) => prop_assert!(false, "falls {falls}: got {got:?}, the scan found {want:?}"),
            }
        }
    }

    /// `fall_time` on a straight falling line that stands still after reaching 0, on an uneven
    /// time base: exact, whatever the fit window (the refinement fits only samples on the line).
    #[test]
    fn fall_time_is_exact_on_a_straight_line(
        time in (12usize..60).prop_flat_map(time_base),
        v0 in 1.0..60.0f64,
        zero_at in 0.3..1.5f64,
        sample_at in 0.0..1.0f64,
        level_at in 0.0..1.0f64,
        fit_s in 0.0..0.5f64,
    ) {
        let t_start = time[0];
        let slope = v0 / (zero_at * (time[time.len() - 1] - t_start));
        let line = |t: f64| v0 - slope * (t - t_start);
        let raw: Vec<f64> = time.iter().map(|&t| line(t).max(0.0)).collect();
        // The level lies between two samples on the line: between the last sample above it and a
        // sample at standstill the line is not known (no estimator could know it).
        let on_line = raw.iter().take_while(|&&v| v > 0.0).count();
        prop_assume!(on_line >= 2);
        let j = 1 + ((sample_at * (on_line - 1) as f64) as usize).min(on_line - 2);
        let level = raw[j] + level_at * (raw[j - 1] - raw[j]);
        prop_assume!(level > raw[j] && level < raw[j - 1]);
        let exact = t_start + (v0 - level) / slope;
        let got = signal::fall_time(&time, &raw, &raw, level, t_start, fit_s);
        let got = got.expect("the line falls through the level");
        prop_assert!((got - exact).abs() <= 1e-9 * (1.0 + exact.abs()), "{got} against {exact}");
    }

    /// The trapezoid integral of a quadratic v = c0 + c1·t + c2·t² on an uneven time base, in
    /// closed form: the exact integral plus the trapezoid rule's own error, c2/6 · Σ h³ (exact for
    /// c2 = 0). `integral_at` agrees with it at the samples, and between samples is the exact
    /// integral of the straight line through the two samples around.
    #[test]
    fn integrals_match_closed_forms(
        time in (2usize..40).prop_flat_map(time_base),
        c in prop::array::uniform3(-10.0..10.0f64),
        queries in prop::collection::vec(0.0..1.0f64, 1..10),
    ) {
        let f = |t: f64| c[0] + c[1] * t + c[2] * t * t;
        let antiderivative = |t: f64| c[0] * t + c[1] * t * t / 2.0 + c[2] * t * t * t / 3.0;
        let values: Vec<f64> = time.iter().map(|&t| f(t)).collect();
        let cumulative = signal::cumulative_integral(&time, &values);
        let t0 = time[0];
        // Rounding: each term of the closed form is of the size of the antiderivative's terms.
        let scale = |t: f64| c[0].abs() * t.abs() + c[1].abs() * t * t + c[2].abs() * t.abs().powi(3) + c[0].abs() * t0.abs() + c[1].abs() * t0 * t0 + c[2].abs() * t0.abs().powi(3);
        let mut cubes = 0.0;
        for i in 0..time.len() {
            if i > 0 {
                cubes += (time[i] - time[i - 1]).powi(3);
            }
            let want = antiderivative(time[i]) - antiderivative(t0) + c[2] / 6.0 * cubes;
            let tol = 64.0 * f64::EPSILON * (i as f64 + 1.0) * (scale(time[i]) + (c[2] * cubes).abs());
            prop_assert!((cumulative[i] - want).abs() <= tol, "at sample {i}: {} against {want}", cumulative[i]);
            let at = signal::integral_at(&time, &values, &cumulative, time[i]);
            prop_assert!((at - cumulative[i]).abs() <= tol, "integral_at on sample {i}: {at} against {}", cumulative[i]);
        }
        let last = time[time.len() - 1];
        for q in queries {
            let t = t0 + q * (last - t0);
            let i = time.partition_point(|&x| x <= t).clamp(1, time.len() - 1) - 1;
            // The trapezoid of the piece from the sample before to t, on the interpolated value.
            let want = cumulative[i] + 0.5 * (values[i] + scan_interp(&time, &values, t)) * (t - time[i]);
            let got = signal::integral_at(&time, &values, &cumulative, t);
            let tol = 64.0 * f64::EPSILON * (time.len() as f64) * (scale(t) + (c[2] * cubes).abs() + 1.0);
            prop_assert!((got - want).abs() <= tol, "integral_at {t}: {got} against {want}");
            if c[2] == 0.0 {
                let exact = antiderivative(t) - antiderivative(t0);
                prop_assert!((got - exact).abs() <= tol, "integral_at {t} of a line: {got} against {exact}");
            }
        }
    }

    /// `segments` cuts the window into contiguous pieces of the interpolated signal whose
    /// trapezoids add up to the difference of `integral_at` at the window's ends.
    #[test]
    fn segments_cover_the_window_and_add_up((time, values) in sampled(), a in 0.0..1.0f64, b in 0.0..1.0f64) {
        let (first, last) = (time[0], time[time.len() - 1]);
        let (from, to) = (first + a.min(b) * (last - first), first + a.max(b) * (last - first));
        let pieces: Vec<(f64, f64, f64)> = signal::segments(&time, &values, from, to).collect();
        let cumulative = signal::cumulative_integral(&time, &values);
        let span: f64 = pieces.iter().map(|p| p.0).sum();
        let area: f64 = pieces.iter().map(|(dt, x0, x1)| 0.5 * dt * (x0 + x1)).sum();
        let want = signal::integral_at(&time, &values, &cumulative, to) - signal::integral_at(&time, &values, &cumulative, from);
        let tol = 64.0 * f64::EPSILON * time.len() as f64 * max_abs(&values) * (last - first + first.abs());
        prop_assert!((span - (to - from)).abs() <= 1e-12 * (1.0 + last.abs()), "span {span} against {}", to - from);
        prop_assert!((area - want).abs() <= tol, "area {area} against {want}");
        // The pieces run from `from` through every sample strictly inside the window to `to`.
        let mut points = vec![(from, signal::interp(&time, &values, from))];
        points.extend(time.iter().zip(&values).filter(|(t, _)| **t > from && **t < to).map(|(t, v)| (*t, *v)));
        points.push((to, signal::interp(&time, &values, to)));
        let want_pieces: Vec<(f64, f64, f64)> =
            points.windows(2).map(|w| (w[1].0 - w[0].0, w[0].1, w[1].1)).filter(|p| p.0 > 0.0).collect();
        prop_assert_eq!(&pieces, &want_pieces);
        let tol_v = 4.0 * f64::EPSILON * max_abs(&values);
        for (t, v) in [points[0], points[points.len() - 1]] {
            prop_assert!((v - scan_interp(&time, &values, t)).abs() <= tol_v, "the window's end at {t}");
        }
    }

    /// The median step is the middle of the sorted steps (the upper one of an even count).
    #[test]
    fn median_step_is_the_middle_of_the_sorted_steps(time in (2usize..40).prop_flat_map(time_base)) {
        let mut steps: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
        steps.sort_by(f64::total_cmp);
        prop_assert_eq!(signal::median_step(&time), steps[steps.len() / 2]);
    }

    /// The line estimators are exact on a straight line, on any spacing of the samples:
    /// `linear_fit_at`, `local_line` (value and slope), `window_slope`; `moving_average` on an
    /// even spacing.
    #[test]
    fn line_estimators_are_exact_on_a_line(
        time in (6usize..40).prop_flat_map(time_base),
        intercept in -50.0..50.0f64,
        slope in -20.0..20.0f64,
        centre_at in 0.0..1.0f64,
        half_at in 0.05..1.0f64,
    ) {
        let t0 = time[0];
        let line = |t: f64| intercept + slope * (t - t0);
        let values: Vec<f64> = time.iter().map(|&t| line(t)).collect();
        let (first, last) = (time[0], time[time.len() - 1]);
        let centre = first + centre_at * (last - first);
        let half = half_at * (last - first);
        let tol = 1e-9 * (1.0 + intercept.abs() + slope.abs() * (last - first));
        let fit = signal::linear_fit_at(&time, &values, centre - half, centre + half, centre);
        let inside = time.iter().filter(|&&t| t >= centre - half && t <= centre + half).count();
        prop_assert_eq!(fit.is_some(), inside >= 2);
        if let Some(v) = fit {
            prop_assert!((v - line(centre)).abs() <= tol * (1.0 + t0.abs()), "linear_fit_at: {v} against {}", line(centre));
        }
        if let Some((v, s)) = signal::local_line(&time, &values, centre, half) {
            prop_assert!((v - line(centre)).abs() <= tol, "local_line value: {v} against {}", line(centre));
            prop_assert!((s - slope).abs() <= tol / (last - first).min(half), "local_line slope: {s} against {slope}");
        }
        for s in signal::window_slope(&time, &values, half) {
            prop_assert!((s - slope).abs() <= 1e-6 * (1.0 + slope.abs()), "window_slope: {s} against {slope}");
        }
        let step = (last - first) / (time.len() - 1) as f64;
        let even: Vec<f64> = (0..time.len()).map(|i| first + i as f64 * step).collect();
        let even_values: Vec<f64> = even.iter().map(|&t| line(t)).collect();
        for (m, v) in signal::moving_average(&even, &even_values, half).iter().zip(&even_values) {
            prop_assert!((m - v).abs() <= tol, "moving_average: {m} against {v}");
        }
    }
}

/// A road run at a constant 20 m/s whose pedal force takes the given values, for the onset and
/// release finders.
fn pedal_run(time: &[f64], force: &[f64]) -> Run {
    let mut run = Run { label: "pedal".into(), time_s: time.to_vec(), ..Run::default() };
    run.signals.insert(Signal::VehicleSpeed, vec![20.0; time.len()]);
    run.signals.insert(Signal::PedalForce, force.to_vec());
    run
}

/// Where the piecewise-linear signal crosses `level` inside the sample interval ending at `i`,
/// by bisection on the scanned interpolation.
fn bisect_crossing(time: &[f64], values: &[f64], i: usize, level: f64) -> f64 {
    let (mut a, mut b) = (time[i - 1], time[i]);
    let rising = values[i] > values[i - 1];
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        let above = scan_interp(time, values, m) >= level;
        if above == rising {
            b = m;
        } else {
            a = m;
        }
    }
    0.5 * (a + b)
}

proptest! {
    #![proptest_config(config(300))]

    /// Brake applications from a pedal force at constant speed: each onset is where the force
    /// rises through the threshold (50 N), each release where it then falls through half of it
    /// (25 N), both found by bisection on every segment here; an application without a release
    /// ends the list (a stop cut off by the log's end), and onsets during an application are
    /// ignored.
    #[test]
    fn pedal_onsets_and_releases_match_a_scan(
        (time, levels) in (3usize..60).prop_flat_map(|n| (time_base(n), prop::collection::vec(0usize..6, n))),
    ) {
        const FORCES: [f64; 6] = [0.0, 10.0, 25.0, 40.0, 50.0, 300.0];
        let force: Vec<f64> = levels.iter().map(|&k| FORCES[k]).collect();
        let run = pedal_run(&time, &force);
        let cfg = MetricsConfig::default();
        let reference = Reference::of(&run, &cfg).unwrap();
        let found = find_applications(&run, &reference, &cfg).unwrap();

        let (on, off) = (cfg.pedal_threshold_n, 0.5 * cfg.pedal_threshold_n);
        let mut want_events = Vec::new();
        let mut want_stop = None;
        let mut busy = f64::NEG_INFINITY;
        for i in 1..time.len() {
            if !(force[i - 1] < on && force[i] >= on) {
                continue;
            }
            let t0 = if force[i] == on { time[i] } else { bisect_crossing(&time, &force, i, on) };
            if t0 < busy {
                continue;
            }
            let release = (1..time.len())
                .find(|&j| time[j] > t0 && force[j - 1] >= off && force[j] < off)
                .map(|j| if force[j - 1] == off { time[j - 1].max(t0) } else { bisect_crossing(&time, &force, j, off).max(t0) });
            match release {
                Some(r) => {
                    want_events.push((t0, r));
                    busy = r;
                }
                None => {
                    want_stop = Some(t0);
                    break;
                }
            }
        }
        let tol = 1e-9 * (1.0 + time[0].abs() + time[time.len() - 1].abs());
        prop_assert_eq!(found.events.len(), want_events.len(), "events {:?}, expected {:?}", found.events, want_events);
        for (e, (t0, r)) in found.events.iter().zip(&want_events) {
            prop_assert!((e.t0_s - t0).abs() <= tol && (e.release_s - r).abs() <= tol, "{e:?} against onset {t0}, release {r}");
            prop_assert_eq!(e.v0_mps, 20.0);
        }
        prop_assert_eq!(found.stops.len(), usize::from(want_stop.is_some()), "stops {:?}", found.stops);
        if let (Some(stop), Some(t0)) = (found.stops.first(), want_stop) {
            prop_assert!((stop.t0_s - t0).abs() <= tol && stop.t_end_s.is_none(), "{stop:?} against onset {t0}");
        }
    }
}
