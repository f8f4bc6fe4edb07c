//! Numerical building blocks on sampled signals: interpolation, level crossings, integrals, filters.
//! Every function takes `time_s` and values as parallel slices with time strictly increasing.

/// Median of the sample steps, s (robust against an odd gap).
pub fn median_step(time_s: &[f64]) -> f64 {
    if time_s.len() < 2 {
        return f64::NAN;
    }
    let mut steps: Vec<f64> = time_s.windows(2).map(|w| w[1] - w[0]).collect();
    let mid = steps.len() / 2;
    *steps.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Index `i` with `time_s[i] <= t < time_s[i+1]`, clamped to the valid interval range.
pub fn interval_index(time_s: &[f64], t: f64) -> usize {
    let n = time_s.len();
    debug_assert!(n >= 2);
    let upper = time_s.partition_point(|&x| x <= t);
    upper.saturating_sub(1).min(n - 2)
}

/// The straight line through `(t0, v0)` and `(t1, v1)`, at `t`. Every linear interpolation in
/// brakeval is this one expression, so two of them never differ in the last bit.
#[inline]
pub fn lerp(t: f64, (t0, v0): (f64, f64), (t1, v1): (f64, f64)) -> f64 {
    v0 + (t - t0) / (t1 - t0) * (v1 - v0)
}

/// Linear interpolation at `t` (values beyond the ends are held).
pub fn interp(time_s: &[f64], values: &[f64], t: f64) -> f64 {
    let n = time_s.len();
    if n == 1 || t <= time_s[0] {
        return values[0];
    }
    if t >= time_s[n - 1] {
        return values[n - 1];
    }
    let i = interval_index(time_s, t);
    lerp(t, (time_s[i], values[i]), (time_s[i + 1], values[i + 1]))
}

/// The first time at or after `from_s` where `values` falls to or below `level`, linearly
/// interpolated between the samples around the crossing. `None` when it never does.
pub fn first_fall_below(time_s: &[f64], values: &[f64], level: f64, from_s: f64) -> Option<f64> {
    first_crossing(time_s, values, level, from_s, |v| v <= level)
}

/// The time a noisy falling signal passes through `level` after `from_s`: found first on the
/// smoothed signal, then refined by a straight line fitted to the raw samples within `±fit_s`
/// (those above `level / 2`, and none after the smoothed signal falls below it, so that a
/// standstill right after the crossing does not bend the line). On a straight segment the refinement is exact, and it averages the noise of every
/// sample in the window instead of taking the first one to dip below.
pub fn fall_time(
    time_s: &[f64],
    raw: &[f64],
    smooth: &[f64],
    level: f64,
    from_s: f64,
    fit_s: f64,
) -> Option<f64> {
    fall_crossing(time_s, raw, smooth, level, from_s, fit_s).map(|c| c.t_s)
}

/// A level crossing found by [`fall_crossing`], with the straight line that placed it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// When the signal passes through the level, s.
    pub t_s: f64,
    /// The line fitted to the raw samples around it (time from the smoothed crossing); `None`
    /// when there were too few samples, the line did not fall, or it crossed outside its window,
    /// and the smoothed crossing stands.
    pub fit: Option<LineFit>,
}

/// [`fall_time`], with the line it was refined by (for its uncertainty).
pub fn fall_crossing(
    time_s: &[f64],
    raw: &[f64],
    smooth: &[f64],
    level: f64,
    from_s: f64,
    fit_s: f64,
) -> Option<Crossing> {
    let t_c = first_fall_below(time_s, smooth, level, from_s)?;
    let smoothed = Crossing {
        t_s: t_c,
        fit: None,
    };
    if fit_s <= 0.0 {
        return Some(smoothed);
    }
    let lo = time_s.partition_point(|&t| t < (t_c - fit_s).max(from_s));
    let hi = time_s.partition_point(|&t| t <= t_c + fit_s);
    // The samples still above half the level, and none after the smoothed signal falls below
    // it: past a standstill right after the crossing, a raw sample that noise lifts above half
    // the level would tilt the line.
    let start = time_s.partition_point(|&t| t < t_c);
    let hi = (start..hi).find(|&i| smooth[i] < 0.5 * level).unwrap_or(hi);
    let points = (lo..hi)
        .filter(|&i| raw[i] >= 0.5 * level)
        .map(|i| (time_s[i] - t_c, raw[i]));
    let Some(line) = LineFit::through(points).filter(|l| l.n >= 3) else {
        return Some(smoothed);
    };
    if !(line.slope < 0.0) {
        return Some(smoothed);
    }
    let offset = line.t_mean + (level - line.v_mean) / line.slope;
    // A line that crosses before `from_s` says the signal was at the level there already.
    Some(if offset.abs() < fit_s {
        Crossing {
            t_s: (t_c + offset).max(from_s),
            fit: Some(LineFit {
                origin_s: t_c,
                ..line
            }),
        }
    } else {
        smoothed
    })
}

/// A least-squares straight line through points, and the sums its uncertainty is made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    /// The time the points' times are counted from, s.
    pub origin_s: f64,
    /// How many points.
    pub n: usize,
    /// Mean time of the points, from `origin_s`, s.
    pub t_mean: f64,
    /// Mean value of the points.
    pub v_mean: f64,
    /// Slope, value per second.
    pub slope: f64,
    /// Σ (t − t̄)², s².
    pub stt: f64,
    /// Standard deviation of the points about the line, √(Σ r² / (n − 2)); 0 with two points.
    pub residual_sigma: f64,
}

impl LineFit {
    /// The line through `(t, v)` points (two passes: means first, then centred sums, so that
    /// nothing is lost to cancellation); `None` with fewer than two points or all at one time.
    pub fn through(points: impl Iterator<Item = (f64, f64)> + Clone) -> Option<LineFit> {
        let (mut n, mut st, mut sv) = (0usize, 0.0, 0.0);
        for (t, v) in points.clone() {
            n += 1;
            st += t;
            sv += v;
        }
        if n < 2 {
            return None;
        }
        let (t_mean, v_mean) = (st / n as f64, sv / n as f64);
        let (mut stt, mut stv, mut svv) = (0.0, 0.0, 0.0);
        for (t, v) in points {
            let (dt, dv) = (t - t_mean, v - v_mean);
            stt += dt * dt;
            stv += dt * dv;
            svv += dv * dv;
        }
        if !(stt > 0.0) {
            return None;
        }
        let slope = stv / stt;
        let residual_sigma = if n > 2 {
            ((svv - slope * stv).max(0.0) / (n - 2) as f64).sqrt()
        } else {
            0.0
        };
        Some(LineFit {
            origin_s: 0.0,
            n,
            t_mean,
            v_mean,
            slope,
            stt,
            residual_sigma,
        })
    }

    /// The line's value at `t` (counted as the points' times were).
    pub fn at(&self, t: f64) -> f64 {
        self.v_mean + self.slope * (t - self.t_mean)
    }

    /// The leverage of `t`: the line's variance at `t` in units of one point's, 1/n + (t − t̄)²/Σ(t − t̄)².
    pub fn leverage(&self, t: f64) -> f64 {
        1.0 / self.n as f64 + (t - self.t_mean).powi(2) / self.stt
    }
}

/// The first time at or after `from_s` where `values` rises to or above `level`, interpolated.
pub fn first_rise_above(time_s: &[f64], values: &[f64], level: f64, from_s: f64) -> Option<f64> {
    first_crossing(time_s, values, level, from_s, |v| v >= level)
}

/// The first time at or after `from_s` where `reached(value)` holds, interpolated to `level`
/// between the sample before and the sample where it first holds.
fn first_crossing(
    time_s: &[f64],
    values: &[f64],
    level: f64,
    from_s: f64,
    reached: impl Fn(f64) -> bool,
) -> Option<f64> {
    let n = time_s.len();
    if n < 2 {
        return None;
    }
    let start = time_s.partition_point(|&x| x < from_s);
    if start >= n {
        return None;
    }
    // The value at from_s itself may already be past the level.
    let v_from = interp(time_s, values, from_s);
    if reached(v_from) {
        return Some(from_s.max(time_s[0]));
    }
    let (mut t_prev, mut v_prev) = (from_s, v_from);
    for i in start..n {
        let (t, v) = (time_s[i], values[i]);
        if reached(v) {
            if v_prev == v {
                return Some(t);
            }
            return Some(t_prev + (v_prev - level) / (v_prev - v) * (t - t_prev));
        }
        t_prev = t;
        v_prev = v;
    }
    None
}

/// Cumulative trapezoid integral from the first sample: `out[i] = ∫ values dt` up to `time_s[i]`.
pub fn cumulative_integral(time_s: &[f64], values: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(values.len());
    let mut acc = 0.0;
    out.push(0.0);
    for i in 1..values.len() {
        acc += 0.5 * (values[i] + values[i - 1]) * (time_s[i] - time_s[i - 1]);
        out.push(acc);
    }
    out
}

/// The integral of the piecewise-linear `values` from the first sample to `t`, exact inside an
/// interval (the speed is linear there, so the distance is quadratic). `cumulative` is
/// [`cumulative_integral`] of the same signal.
pub fn integral_at(time_s: &[f64], values: &[f64], cumulative: &[f64], t: f64) -> f64 {
    let n = time_s.len();
    if n == 1 {
        return 0.0;
    }
    let t = t.clamp(time_s[0], time_s[n - 1]);
    let i = interval_index(time_s, t);
    let tau = t - time_s[i];
    let dt = time_s[i + 1] - time_s[i];
    let slope = (values[i + 1] - values[i]) / dt;
    cumulative[i] + values[i] * tau + 0.5 * slope * tau * tau
}

/// Centred moving average over `±half_width_s` (exact on straight-line segments, which is what
/// a stop at constant deceleration is). Ends use the samples that exist.
pub fn moving_average(time_s: &[f64], values: &[f64], half_width_s: f64) -> Vec<f64> {
    let n = values.len();
    let step = median_step(time_s);
    let half = if step.is_finite() && step > 0.0 {
        (half_width_s / step).round() as usize
    } else {
        0
    };
    if half == 0 || n < 3 {
        return values.to_vec();
    }
    let mut prefix = Vec::with_capacity(n + 1);
    prefix.push(0.0);
    let mut acc = 0.0;
    for &v in values {
        acc += v;
        prefix.push(acc);
    }
    (0..n)
        .map(|i| {
            // Shrink the window symmetrically at the ends so it stays centred.
            let h = half.min(i).min(n - 1 - i);
            (prefix[i + h + 1] - prefix[i - h]) / (2 * h + 1) as f64
        })
        .collect()
}

/// Least-squares straight line through the samples in `[t_from, t_to]`, evaluated at `t_eval`.
/// `None` with fewer than two samples in the window.
pub fn linear_fit_at(
    time_s: &[f64],
    values: &[f64],
    t_from: f64,
    t_to: f64,
    t_eval: f64,
) -> Option<f64> {
    linear_fit(time_s, values, t_from, t_to)
        .map(|line| line.at(t_eval))
        .or_else(|| {
            // All points at one time: their mean.
            let range =
                time_s.partition_point(|&x| x < t_from)..time_s.partition_point(|&x| x <= t_to);
            (range.len() >= 2)
                .then(|| values[range.clone()].iter().sum::<f64>() / range.len() as f64)
        })
}

/// The least-squares line through the samples with `t_from <= t <= t_to` (absolute times);
/// `None` with fewer than two samples.
pub fn linear_fit(time_s: &[f64], values: &[f64], t_from: f64, t_to: f64) -> Option<LineFit> {
    let lo = time_s.partition_point(|&x| x < t_from);
    let hi = time_s.partition_point(|&x| x <= t_to);
    LineFit::through((lo..hi).map(|i| (time_s[i], values[i])))
}

/// Mean slope over a centred window: `(v(t + h) − v(t − h)) / 2h` at every sample, with `v`
/// interpolated linearly (the window shrinks at the log's ends). A box-kernel derivative: it never
/// overshoots a step in deceleration (unlike a Butterworth), and it is exact on straight segments.
pub fn window_slope(time_s: &[f64], values: &[f64], half_width_s: f64) -> Vec<f64> {
    let n = values.len();
    if n < 2 {
        return vec![0.0; n];
    }
    let (t_first, t_last) = (time_s[0], time_s[n - 1]);
    let (mut lo, mut hi) = (0usize, 0usize);
    // Both window ends only move forward: two monotone pointers make this a single pass.
    let at = |pointer: &mut usize, t: f64| {
        while *pointer + 2 < n && time_s[*pointer + 1] <= t {
            *pointer += 1;
        }
        let i = *pointer;
        let f = ((t - time_s[i]) / (time_s[i + 1] - time_s[i])).clamp(0.0, 1.0);
        values[i] + f * (values[i + 1] - values[i])
    };
    (0..n)
        .map(|i| {
            let t = time_s[i];
            let h = half_width_s.min(t - t_first).min(t_last - t);
            if h <= 0.0 {
                let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
                return (values[b] - values[a]) / (time_s[b] - time_s[a]);
            }
            let v_lo = at(&mut lo, t - h);
            let v_hi = at(&mut hi, t + h);
            (v_hi - v_lo) / (2.0 * h)
        })
        .collect()
}

/// The points within `half_width_s` of `centre_s` (a slice of `time_s` by index) and their
/// weights: `kernel(u)` of u = (t − centre) / half width, zero at the window's edges, so that an
/// estimate built from them moves smoothly as points enter and leave.
fn kernel_window(time_s: &[f64], centre_s: f64, half_width_s: f64) -> std::ops::Range<usize> {
    let lo = time_s.partition_point(|&t| t <= centre_s - half_width_s);
    let hi = time_s.partition_point(|&t| t < centre_s + half_width_s);
    lo..hi.max(lo)
}

/// Weighted least-squares straight line through the points within `half_width_s` of `centre_s`,
/// weights 1 − u² (Epanechnikov, u the distance from the centre in half widths): `(value, slope)`
/// at the centre. Exact on a straight line whatever the spacing of the points. The slope is a
/// positively weighted mean of the true derivative over the window (on evenly spread points the
/// weights are (1 − u²)², the biweight), so it never overshoots a kink. `None` with fewer than
/// three points of positive weight.
pub fn local_line(
    time_s: &[f64],
    values: &[f64],
    centre_s: f64,
    half_width_s: f64,
) -> Option<(f64, f64)> {
    let range = kernel_window(time_s, centre_s, half_width_s);
    if range.len() < 3 {
        return None;
    }
    // One pass, in time from the centre and values from the window's first: small numbers whose
    // products lose nothing to cancellation.
    let origin = values[range.start];
    let (mut sw, mut st, mut stt, mut sv, mut stv) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in range {
        let dt = time_s[i] - centre_s;
        let u = dt / half_width_s;
        let w = 1.0 - u * u;
        let dv = values[i] - origin;
        sw += w;
        st += w * dt;
        stt += w * dt * dt;
        sv += w * dv;
        stv += w * dt * dv;
    }
    let det = sw * stt - st * st;
    if !(det > 0.0) {
        return None;
    }
    let slope = (sw * stv - st * sv) / det;
    Some((origin + (sv - slope * st) / sw, slope))
}

/// Weighted mean of the points within `half_width_s` of `centre_s`, weights (1 − u²)² (biweight):
/// the same smoothing of a signal that [`local_line`]'s slope applies to the derivative of one.
/// `None` with fewer than three points of positive weight.
pub fn local_mean(time_s: &[f64], values: &[f64], centre_s: f64, half_width_s: f64) -> Option<f64> {
    let range = kernel_window(time_s, centre_s, half_width_s);
    if range.len() < 3 {
        return None;
    }
    let (mut sw, mut sv) = (0.0, 0.0);
    for i in range {
        let u = (time_s[i] - centre_s) / half_width_s;
        let w = (1.0 - u * u) * (1.0 - u * u);
        sw += w;
        sv += w * values[i];
    }
    (sw > 0.0).then(|| sv / sw)
}

/// The pieces of the piecewise-linear signal inside `[t_from, t_to]`, ends interpolated, as
/// `(duration, value at start, value at end)`: what exact integrals over a window are built from.
pub fn segments<'a>(
    time_s: &'a [f64],
    values: &'a [f64],
    t_from: f64,
    t_to: f64,
) -> impl Iterator<Item = (f64, f64, f64)> + 'a {
    let lo = time_s.partition_point(|&x| x <= t_from);
    let hi = time_s.partition_point(|&x| x < t_to);
    let first = (t_from, interp(time_s, values, t_from));
    let last = (t_to, interp(time_s, values, t_to));
    let inner = (lo..hi).map(move |i| (time_s[i], values[i]));
    let points = std::iter::once(first)
        .chain(inner)
        .chain(std::iter::once(last));
    points
        .scan(None, |prev: &mut Option<(f64, f64)>, p| {
            let out = prev.map(|(t0, x0)| (p.0 - t0, x0, p.1));
            *prev = Some(p);
            Some(out)
        })
        .flatten()
        .filter(|(dt, _, _)| *dt > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp() -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..=100).map(|i| i as f64 * 0.01).collect();
        let v: Vec<f64> = t.iter().map(|&t| 10.0 - 4.0 * t).collect();
        (t, v)
    }

    #[test]
    fn crossing_is_exact_on_a_line() {
        let (t, v) = ramp();
        let tc = first_fall_below(&t, &v, 7.0, 0.0).unwrap();
        assert!((tc - 0.75).abs() < 1e-12);
        let tr =
            first_rise_above(&t, &v.iter().map(|x| -x).collect::<Vec<_>>(), -7.0, 0.0).unwrap();
        assert!((tr - 0.75).abs() < 1e-12);
        assert!(first_fall_below(&t, &v, -1.0, 0.0).is_none());
    }

    #[test]
    fn fall_time_is_exact_on_a_line_and_ignores_the_standstill_after_it() {
        let t: Vec<f64> = (0..=200).map(|i| i as f64 * 0.01).collect();
        let v: Vec<f64> = t.iter().map(|&t| (6.0 - 4.0 * t).max(0.0)).collect();
        let smooth = moving_average(&t, &v, 0.02);
        let tc = fall_time(&t, &v, &smooth, 0.14, 0.0, 0.1).unwrap();
        assert!((tc - (6.0 - 0.14) / 4.0).abs() < 1e-9, "{tc}");
    }

    #[test]
    fn integral_between_samples_is_exact_for_linear_speed() {
        let (t, v) = ramp();
        let cum = cumulative_integral(&t, &v);
        let s = integral_at(&t, &v, &cum, 0.4567);
        let exact = 10.0 * 0.4567 - 2.0 * 0.4567 * 0.4567;
        assert!((s - exact).abs() < 1e-12, "{s} vs {exact}");
    }

    #[test]
    fn moving_average_keeps_a_line() {
        let (t, v) = ramp();
        let smooth = moving_average(&t, &v, 0.05);
        for (a, b) in smooth.iter().zip(&v) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn window_slope_is_exact_on_a_line_and_never_overshoots_a_kink() {
        let (t, v) = ramp();
        let slope = window_slope(&t, &v, 0.05);
        assert!(slope.iter().all(|s| (s + 4.0).abs() < 1e-9));
        // Speed falling at 4 m/s² and then standing: the slope stays within [-4, 0].
        let v: Vec<f64> = t.iter().map(|&t| (2.0 - 4.0 * t).max(0.0)).collect();
        let slope = window_slope(&t, &v, 0.05);
        assert!(slope.iter().all(|s| *s >= -4.0 - 1e-9 && *s <= 1e-9));
    }

    #[test]
    fn linear_fit_recovers_a_line() {
        let (t, v) = ramp();
        let at = linear_fit_at(&t, &v, 0.1, 0.3, 0.35).unwrap();
        assert!((at - (10.0 - 4.0 * 0.35)).abs() < 1e-12);
    }

    #[test]
    fn local_line_is_exact_on_a_line_with_uneven_points() {
        let t: Vec<f64> = (0..40)
            .map(|i| 0.033 * i as f64 + 0.004 * ((i * 7) % 5) as f64)
            .collect();
        let v: Vec<f64> = t.iter().map(|&t| 12.0 - 6.0 * t).collect();
        for c in [0.3, 0.5123, 0.9] {
            let (value, slope) = local_line(&t, &v, c, 0.2).unwrap();
            assert!((slope + 6.0).abs() < 1e-9, "{slope}");
            assert!((value - (12.0 - 6.0 * c)).abs() < 1e-9);
        }
        // Too few points: no line.
        assert!(local_line(&t, &v, 0.5, 0.02).is_none());
    }

    #[test]
    fn local_line_slope_never_overshoots_a_kink() {
        // Deceleration steps from 0 to 6 m/s² and back to 0 at standstill.
        let t: Vec<f64> = (0..3000).map(|i| i as f64 * 0.001).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|&t| {
                if t < 1.0 {
                    8.0
                } else {
                    (8.0 - 6.0 * (t - 1.0)).max(0.0)
                }
            })
            .collect();
        for i in (100..2900).step_by(7) {
            let (_, slope) = local_line(&t, &v, t[i], 0.1).unwrap();
            assert!((-6.0 - 1e-9..=1e-9).contains(&slope), "{} s: {slope}", t[i]);
        }
    }

    #[test]
    fn local_mean_keeps_a_constant_and_a_line() {
        let (t, v) = ramp();
        let m = local_mean(&t, &v, 0.5, 0.1).unwrap();
        assert!((m - (10.0 - 4.0 * 0.5)).abs() < 1e-9);
        assert!((local_mean(&t, &vec![3.0; t.len()], 0.42, 0.05).unwrap() - 3.0).abs() < 1e-12);
    }

    #[test]
    fn segments_cover_the_window() {
        let (t, v) = ramp();
        let total: f64 = segments(&t, &v, 0.123, 0.789).map(|(dt, _, _)| dt).sum();
        assert!((total - (0.789 - 0.123)).abs() < 1e-12);
    }
}
