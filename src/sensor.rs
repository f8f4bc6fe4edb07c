//! What a recorded channel really is, learnt from its own samples: how often the sensor updates
//! it (a 30 Hz CAN speed logged at 1 kHz repeats each value for about 33 samples; a slower MCAP
//! topic put on a faster time base is a straight line between its own samples), the step its
//! values come in (0.01 m/s, 0.01 km/h = 0.00278 m/s, ...), and the white noise on it. The
//! deceleration estimate and the slip reference size their windows from these, so that a figure
//! follows the vehicle and not the sensor.

use crate::signal::{lerp, median_step};
use crate::units::{mps_to_kmh, MPS_PER_KMH};

/// How a log holds a channel between the sensor's updates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Recording {
    /// Every log sample is an update.
    Sampled,
    /// Each update is repeated until the next (sample-and-hold).
    Held,
    /// Straight lines between the updates (a slower channel interpolated onto the time base).
    Interpolated,
}

/// What was learnt about one channel over a stretch of log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Channel {
    /// How the log holds the channel between the sensor's updates.
    pub recording: Recording,
    /// Median step between the log's samples, s.
    pub sample_step_s: f64,
    /// Median time between the sensor's updates, s (the sample step when every sample is one).
    pub update_period_s: f64,
    /// The step the values come in, in the channel's unit; 0 when none was found.
    pub quantum: f64,
    /// Standard deviation of the white noise on each update besides quantisation.
    pub noise_sigma: f64,
    /// Standard deviation of one update's error, noise and rounding together: the scatter of the
    /// updates about a smooth curve, and no less than the rounding error quantum/√12.
    pub update_sigma: f64,
}

/// Variance gains of the estimators in [`crate::signal`] on a channel with `update_sigma` σ at
/// f updates per second, over a half width h (continuous limit of evenly spread updates):
/// slope of the weighted line var = 15/7 · σ²/(f h³); its value at the centre 3/5 · σ²/(f h);
/// the biweight mean 5/7 · σ²/(f h).
const SLOPE_GAIN: f64 = 15.0 / 7.0;
const LEVEL_GAIN: f64 = 0.6;
const MEAN_GAIN: f64 = 5.0 / 7.0;

impl Channel {
    /// The channel over the given samples (pass a stretch where it moves: a stop's braking part).
    pub fn estimate(time_s: &[f64], values: &[f64]) -> Channel {
        let step = median_step(time_s);
        let mut channel = Channel {
            recording: Recording::Sampled,
            sample_step_s: step,
            update_period_s: step,
            quantum: 0.0,
            noise_sigma: 0.0,
            update_sigma: 0.0,
        };
        if time_s.len() < 5 || !(step > 0.0) {
            return channel;
        }
        (channel.recording, channel.update_period_s) = recording_of(time_s, values, step);
        let (t, v) = channel.updates(time_s, values);
        // The ends of a stretch and the points put back on a line are not values the sensor sent.
        channel.quantum = match channel.recording {
            Recording::Interpolated => quantum_of(&corner_points(time_s, values, step).1),
            _ => quantum_of(&v),
        };
        // The scatter holds the noise and whatever rounding error differs from one update to the
        // next; a stretch where every change is the same number of steps hides its rounding
        // from it, so one update's error is taken as no less than the rounding error q/√12.
        let scatter = scatter_of(&t, &v);
        let rounding = channel.quantum / 12f64.sqrt();
        channel.noise_sigma = (scatter * scatter - rounding * rounding).max(0.0).sqrt();
        channel.update_sigma = scatter.max(rounding);
        channel
    }

    /// The sensor's updates within the given samples, as (time, value): every sample; the first
    /// sample of each held value, plus one per update period while a value is held longer (the
    /// sensor repeated it); or the corners of the straight lines, where two lines meet.
    pub fn updates(&self, time_s: &[f64], values: &[f64]) -> (Vec<f64>, Vec<f64>) {
        match self.recording {
            Recording::Sampled => (time_s.to_vec(), values.to_vec()),
            Recording::Held => held_updates(time_s, values, self.update_period_s),
            Recording::Interpolated => {
                corners(time_s, values, self.sample_step_s, self.update_period_s)
            }
        }
    }

    /// The sensor's update rate, Hz.
    pub fn update_rate_hz(&self) -> f64 {
        1.0 / self.update_period_s
    }

    /// Standard deviation of [`crate::signal::local_line`]'s slope over ±`half_width_s`.
    pub fn slope_sigma(&self, half_width_s: f64) -> f64 {
        self.update_sigma * (SLOPE_GAIN * self.update_period_s / half_width_s.powi(3)).sqrt()
    }

    /// Standard deviation of [`crate::signal::local_line`]'s value at the centre.
    pub fn level_sigma(&self, half_width_s: f64) -> f64 {
        self.update_sigma * (LEVEL_GAIN * self.update_period_s / half_width_s).sqrt()
    }

    /// Standard deviation of [`crate::signal::local_mean`].
    pub fn mean_sigma(&self, half_width_s: f64) -> f64 {
        self.update_sigma * (MEAN_GAIN * self.update_period_s / half_width_s).sqrt()
    }

    /// The half width at which the slope's standard deviation is `target` (0 on a clean channel).
    pub fn slope_half_width(&self, target: f64) -> f64 {
        (SLOPE_GAIN * self.update_sigma.powi(2) * self.update_period_s / (target * target)).cbrt()
    }

    /// The half width at which the line's value at the centre has standard deviation `target`.
    pub fn level_half_width(&self, target: f64) -> f64 {
        LEVEL_GAIN * self.update_sigma.powi(2) * self.update_period_s / (target * target)
    }

    /// The half width at which the biweight mean has standard deviation `target`.
    pub fn mean_half_width(&self, target: f64) -> f64 {
        MEAN_GAIN * self.update_sigma.powi(2) * self.update_period_s / (target * target)
    }

    /// For the notes, e.g. "updates at 30 Hz, held in a 1000 Hz log, quantised at 0.01 m/s,
    /// noise σ 0.002 m/s". A speed's quantum is given in km/h too.
    pub fn describe(&self, unit: &str) -> String {
        let log_hz = rate(1.0 / self.sample_step_s);
        let mut text = match self.recording {
            Recording::Sampled => format!("updated at every sample ({log_hz} Hz)"),
            Recording::Held => format!(
                "updates at {} Hz, held in a {log_hz} Hz log",
                rate(self.update_rate_hz())
            ),
            Recording::Interpolated => {
                format!(
                    "updates at {} Hz, straight lines between them on a {log_hz} Hz time base",
                    rate(self.update_rate_hz())
                )
            }
        };
        if self.quantum > 0.0 {
            text.push_str(&format!(
                ", quantised at {} {unit}",
                significant(self.quantum)
            ));
            if unit == "m/s" {
                text.push_str(&format!(
                    " ({} km/h)",
                    significant(mps_to_kmh(self.quantum))
                ));
            }
        }
        if self.quantum > 0.0 && self.update_sigma <= self.quantum {
            // Rounding alone scatters the updates by up to about one step about a smooth curve:
            // noise that small cannot be told from it.
            text.push_str(&format!(
                ", scatter {} {unit}, no more than rounding",
                significant(self.update_sigma)
            ));
        } else {
            text.push_str(&format!(
                ", noise σ {} {unit}",
                significant(self.noise_sigma)
            ));
        }
        text
    }
}

/// A held channel as the sensor reported it: straight lines through its updates, each at the
/// first sample that shows it (the staircase of a held log lags the sensor by half an update
/// period on average, which every time, distance and crossing would carry). `None`, with the
/// channel left as recorded, when it is not held.
pub fn without_hold(time_s: &[f64], values: &[f64]) -> Option<(Vec<f64>, Channel)> {
    // Whether it is held is cheap to tell (most samples repeat the one before); the rest of the
    // estimate only when it is.
    let repeats = values.windows(2).filter(|w| w[1] == w[0]).count();
    if values.len() < 5 || (repeats as f64) < 0.4 * (values.len() - 1) as f64 {
        return None;
    }
    let step = median_step(time_s);
    if !(step > 0.0) || recording_of(time_s, values, step).0 != Recording::Held {
        return None;
    }
    let channel = Channel::estimate(time_s, values);
    let (update_time, update_values) = channel.updates(time_s, values);
    let mut k = 0;
    let lines = time_s
        .iter()
        .map(|&t| {
            while k + 1 < update_time.len() && update_time[k + 1] <= t {
                k += 1;
            }
            match (update_time.get(k), update_time.get(k + 1)) {
                (Some(&a), Some(&b)) if t >= a => {
                    lerp(t, (a, update_values[k]), (b, update_values[k + 1]))
                }
                _ => values_at_ends(&update_time, &update_values, t),
            }
        })
        .collect();
    Some((lines, channel))
}

/// Before the first update its value, after the last one its value.
fn values_at_ends(update_time: &[f64], update_values: &[f64], t: f64) -> f64 {
    if t < update_time[0] {
        update_values[0]
    } else {
        update_values[update_values.len() - 1]
    }
}

/// A rate for the notes: whole hertz from 10 Hz up, one decimal below.
fn rate(hz: f64) -> String {
    crate::number::fixed(Some(hz), if hz >= 9.95 { 0 } else { 1 })
}

/// A step or a scatter for the notes: three significant digits ([`crate::number::significant`]);
/// below 0.0001, "< 0.0001" (a clean channel's scatter is rounding, not noise).
pub fn significant(x: f64) -> String {
    if x != 0.0 && x.abs() < 1e-4 {
        return "< 0.0001".to_string();
    }
    crate::number::significant(x, 3)
}

/// Held when most samples repeat the one before, the values change at most every 1.5 samples,
/// and by more than one rounding step at a time (a fast channel rounded coarsely also repeats
/// its values, but steps through every one of them); interpolated when most samples continue
/// the straight line of the two before and are not all on one rounding lattice; the period is
/// the median time between changes (held) or between corners (interpolated).
fn recording_of(time_s: &[f64], values: &[f64], step: f64) -> (Recording, f64) {
    let n = values.len();
    let changes: Vec<usize> = (1..n).filter(|&i| values[i] != values[i - 1]).collect();
    if (changes.len() as f64) <= 0.6 * (n - 1) as f64 {
        if changes.len() >= 3 {
            let period = fundamental_period(
                changes
                    .windows(2)
                    .map(|w| time_s[w[1]] - time_s[w[0]])
                    .collect(),
            );
            let changed: Vec<f64> = std::iter::once(values[0])
                .chain(changes.iter().map(|&i| values[i]))
                .collect();
            // These values were each repeated: a step of their own even if every change is the same.
            let quantum = lattice_step(&changed, false);
            let typical_change = median(changed.windows(2).map(|w| (w[1] - w[0]).abs()).collect());
            if period > 1.5 * step && !(quantum > 0.0 && typical_change < 1.5 * quantum) {
                return (Recording::Held, period);
            }
        }
        return (Recording::Sampled, step);
    }
    let bends = bends(time_s, values, step);
    if (bends.len() as f64) <= 0.5 * (n - 2) as f64 && !on_corner_lattice(time_s, values, step) {
        // A corner between two samples bends the line at both: count each run of bends once.
        let corners: Vec<usize> = bends
            .iter()
            .enumerate()
            .filter(|&(k, &i)| k == 0 || bends[k - 1] + 1 != i)
            .map(|(_, &i)| i)
            .collect();
        if corners.len() >= 3 {
            let period = fundamental_period(
                corners
                    .windows(2)
                    .map(|w| time_s[w[1]] - time_s[w[0]])
                    .collect(),
            );
            if period > 1.5 * step {
                return (Recording::Interpolated, period);
            }
        }
    }
    (Recording::Sampled, step)
}

/// Whether every sample sits on the rounding lattice of the corners' values: then the samples
/// are the sensor's own, however regular their steps (straight lines between rounded updates
/// leave the lattice between them).
fn on_corner_lattice(time_s: &[f64], values: &[f64], step: f64) -> bool {
    let (_, corner_values) = corner_points(time_s, values, step);
    // Too few corners for a step of their own: the samples' step, if they have one.
    let (q, origin) = match quantum_of(&corner_values) {
        q if q > 0.0 => (q, corner_values[0]),
        _ => (quantum_of(values), values[0]),
    };
    q > 0.0
        && values.iter().all(|&v| {
            let x = (v - origin) / q;
            (x - x.round()).abs() < 0.01
        })
}

/// Samples `i` where the slope into the next sample differs from the slope into this one by
/// more than rounding.
fn bends(time_s: &[f64], values: &[f64], step: f64) -> Vec<usize> {
    let n = values.len();
    let tolerance = 1e-9 * scale(values) / step;
    // Times far from zero (a ROS log's epoch seconds) are stored to a few tenths of a
    // microsecond: each is off by up to one unit in its last place (ε·|t| at most) for each time
    // it was rounded, twice at most (a stamp made in floating point, then kept to whole
    // nanoseconds), so the difference of two by 2·ε·|t|, and the slope over it by that fraction
    // of its own length. Any more would also pass over the bends of a clean curve, whose slope
    // changes little from one sample to the next in a fast log.
    let time_precision_s = 2.0 * f64::EPSILON * time_s.iter().fold(1.0, |m: f64, t| m.max(t.abs()));
    let slope = |i: usize| (values[i + 1] - values[i]) / (time_s[i + 1] - time_s[i]);
    let jitter =
        |i: usize, slope: f64| slope.abs() * time_precision_s / (time_s[i + 1] - time_s[i]);
    (1..n.saturating_sub(1))
        .filter(|&i| {
            let (a, b) = (slope(i - 1), slope(i));
            (b - a).abs() > tolerance + jitter(i - 1, a) + jitter(i, b)
        })
        .collect()
}

fn scale(values: &[f64]) -> f64 {
    values.iter().fold(1.0, |m: f64, v| m.max(v.abs()))
}

/// The period behind intervals that are each a whole number of it, give or take a log sample
/// (an update whose value did not change, or that lies on the line through its neighbours,
/// leaves a double interval): the total time over the total count of periods, each interval
/// counted in units of the lower quartile.
fn fundamental_period(mut intervals: Vec<f64>) -> f64 {
    if intervals.is_empty() {
        return f64::NAN;
    }
    intervals.sort_by(f64::total_cmp);
    let unit = intervals[(intervals.len() - 1) / 4];
    let periods: f64 = intervals.iter().map(|&i| (i / unit).round().max(1.0)).sum();
    intervals.iter().sum::<f64>() / periods
}

fn median(mut x: Vec<f64>) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    let mid = x.len() / 2;
    *x.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// The updates of a held channel. A held value that lasts several update periods was sent again
/// at each: one point per period, spread evenly between the change that started it and the one
/// that ended it. The stretch's first value started before the stretch, so its points are laid
/// back from the change that ends it; the last value's points forward from the change that
/// started it.
fn held_updates(time_s: &[f64], values: &[f64], period: f64) -> (Vec<f64>, Vec<f64>) {
    let n = values.len();
    let mut starts: Vec<usize> = vec![0];
    starts.extend((1..n).filter(|&i| values[i] != values[i - 1]));
    let (mut t_out, mut v_out) = (
        Vec::with_capacity(starts.len() * 2),
        Vec::with_capacity(starts.len() * 2),
    );
    let nearest = |target: f64, lo: usize, hi: usize| {
        let p = lo + time_s[lo..hi].partition_point(|&t| t < target);
        match p {
            p if p >= hi => hi - 1,
            p if p > lo && target - time_s[p - 1] < time_s[p] - target => p - 1,
            p => p,
        }
    };
    for (k, &s) in starts.iter().enumerate() {
        let e = starts.get(k + 1).copied().unwrap_or(n);
        let mut points: Vec<usize> = Vec::new();
        // Each point is a sample of the stretch, so there are no more points than samples: a value
        // held across a jump of the log's clock would otherwise ask for one per period of the jump.
        let samples = e - s;
        if k == 0 && e < n {
            // Laid back from the change at e.
            let count = (((time_s[e] - time_s[0]) / period + 1e-6).floor() as usize).min(samples);
            points.extend(
                (1..=count)
                    .rev()
                    .map(|j| nearest(time_s[e] - j as f64 * period, s, e)),
            );
        } else if e == n {
            points.push(s);
            let count =
                (((time_s[n - 1] - time_s[s]) / period + 1e-6).floor() as usize).min(samples);
            points.extend((1..=count).map(|j| nearest(time_s[s] + j as f64 * period, s, e)));
        } else {
            points.push(s);
            let duration = time_s[e] - time_s[s];
            let count = ((duration / period).round() as usize).clamp(1, samples.max(1));
            points.extend(
                (1..count).map(|j| nearest(time_s[s] + duration * j as f64 / count as f64, s, e)),
            );
        }
        let mut last = None;
        for i in points {
            if last.is_none_or(|l| i > l) {
                t_out.push(time_s[i]);
                v_out.push(values[s]);
                last = Some(i);
            }
        }
    }
    (t_out, v_out)
}

/// The updates of a channel drawn as straight lines between them: the first and last samples,
/// and every corner. A corner on a sample is that sample; a corner between two samples bends the
/// line at both, and is where the lines before and after it meet. Where the lines bend at three
/// samples or more in a row, those samples are kept as they are. An update that happened to lie
/// on the line through its neighbours makes no corner: where corners are several update periods
/// apart, one point per period is put back on the line between them.
fn corners(time_s: &[f64], values: &[f64], step: f64, period: f64) -> (Vec<f64>, Vec<f64>) {
    let n = values.len();
    let (inner_t, inner_v) = corner_points(time_s, values, step);
    let (mut t_out, mut v_out) = (vec![time_s[0]], vec![values[0]]);
    for (t, v) in inner_t.into_iter().zip(inner_v) {
        if t > *t_out.last().unwrap() {
            t_out.push(t);
            v_out.push(v);
        }
    }
    if *t_out.last().unwrap() < time_s[n - 1] {
        t_out.push(time_s[n - 1]);
        v_out.push(values[n - 1]);
    }
    let (mut t_all, mut v_all) = (
        Vec::with_capacity(t_out.len()),
        Vec::with_capacity(v_out.len()),
    );
    for k in 0..t_out.len() {
        t_all.push(t_out[k]);
        v_all.push(v_out[k]);
        if let (Some(&t_next), Some(&v_next)) = (t_out.get(k + 1), v_out.get(k + 1)) {
            // No more points than the log has samples between the corners (corners across a jump
            // of the log's clock would otherwise ask for one per period of the jump).
            let between = time_s.partition_point(|&t| t < t_next)
                - time_s.partition_point(|&t| t <= t_out[k]);
            let count = (((t_next - t_out[k]) / period).round() as usize).min(between + 1);
            for j in 1..count {
                let f = j as f64 / count as f64;
                t_all.push(t_out[k] + f * (t_next - t_out[k]));
                v_all.push(v_out[k] + f * (v_next - v_out[k]));
            }
        }
    }
    (t_all, v_all)
}

/// The corners of a channel drawn as straight lines (see [`corners`]), in time order.
fn corner_points(time_s: &[f64], values: &[f64], step: f64) -> (Vec<f64>, Vec<f64>) {
    let (mut t_out, mut v_out) = (Vec::new(), Vec::new());
    let bends = bends(time_s, values, step);
    let slope = |i: usize| (values[i + 1] - values[i]) / (time_s[i + 1] - time_s[i]);
    let mut k = 0;
    while k < bends.len() {
        let a = bends[k];
        let mut b = a;
        while k + 1 < bends.len() && bends[k + 1] == b + 1 {
            k += 1;
            b += 1;
        }
        k += 1;
        match b - a {
            0 => {
                t_out.push(time_s[a]);
                v_out.push(values[a]);
            }
            1 => {
                let (left, right) = (slope(a - 1), slope(b));
                let t =
                    (values[b] - values[a] + left * time_s[a] - right * time_s[b]) / (left - right);
                if t.is_finite() && t >= time_s[a] && t <= time_s[b] {
                    t_out.push(t);
                    v_out.push(values[a] + left * (t - time_s[a]));
                } else {
                    t_out.extend([time_s[a], time_s[b]]);
                    v_out.extend([values[a], values[b]]);
                }
            }
            _ => {
                t_out.extend_from_slice(&time_s[a..=b]);
                v_out.extend_from_slice(&values[a..=b]);
            }
        }
    }
    (t_out, v_out)
}

/// The step the values come in: the greatest common divisor of the changes from one update to
/// the next and of the first value (a value is a whole number of steps from zero unless the
/// sensor adds an offset; with a few dozen changes of a similar size, their divisor alone may be
/// a multiple of the step), refined by least squares over the changes, when every change is a
/// whole number of it (within 1 %). 0 with fewer than eight changes, when no such step exists (unquantised
/// values, or a noise finer than the rounding), or when every change is the same number of it
/// and no value repeats between changes (a clean straight line: its step says nothing about
/// rounding).
fn quantum_of(values: &[f64]) -> f64 {
    // A value repeated between two changes is evidence of rounding by itself (a constant
    // stretch at the start or the end is not: a clean cruise or standstill).
    let changes: Vec<usize> = (1..values.len())
        .filter(|&i| values[i] != values[i - 1])
        .collect();
    let repeats = changes.windows(2).any(|w| w[1] - w[0] >= 2);
    lattice_step(values, !repeats)
}

/// [`quantum_of`], optionally accepting changes that are all the same number of steps.
fn lattice_step(values: &[f64], varied: bool) -> f64 {
    let steps: Vec<f64> = values
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|&d| d > 0.0)
        .collect();
    if steps.len() < 8 {
        return 0.0;
    }
    let tolerance = 1e-7 * scale(values);
    let mut g = steps[0];
    for &d in steps[1..]
        .iter()
        .chain(std::iter::once(&values[0].abs()))
        .filter(|&&d| d > 0.0)
    {
        g = float_gcd(g, d, tolerance);
        // A step within a hundred times the arithmetic's rounding is no step: unquantised values.
        if g <= 100.0 * tolerance {
            return 0.0;
        }
    }
    let (mut num, mut den) = (0.0, 0.0);
    let first = (steps[0] / g).round();
    let mut all_alike = true;
    for &d in &steps {
        let k = (d / g).round();
        if !(1.0..=1e6).contains(&k) {
            return 0.0;
        }
        all_alike &= k == first;
        num += k * d;
        den += k * k;
    }
    if varied && all_alike {
        return 0.0;
    }
    let g = num / den;
    let whole = steps
        .iter()
        .all(|&d| ((d / g) - (d / g).round()).abs() <= 0.01);
    match plausible_step(g) {
        q if whole && q > 100.0 * tolerance => q,
        _ => 0.0,
    }
}

/// Sensors round to steps of 1, 2 or 5 times a power of ten (or of two) in their own unit: m/s,
/// km/h or mph. A common divisor that is none of these but a whole multiple of one (0.03 m/s
/// from a few dozen changes that happen to be multiples of three steps of 0.01 m/s) is taken
/// for the largest such step that divides it up to ten times; otherwise it is kept as found.
fn plausible_step(g: f64) -> f64 {
    let units = [1.0, MPS_PER_KMH, 0.44704];
    let candidates = units.iter().flat_map(|&unit| {
        (-6..=1)
            .flat_map(move |e| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(e) * unit))
            .chain((1..=12).map(move |k| unit / f64::powi(2.0, k)))
    });
    let divides = |d: f64| {
        let k = g / d;
        (1.0 - 1e-6..=10.0).contains(&k) && (k - k.round()).abs() < 1e-4
    };
    candidates
        .filter(|&d| divides(d))
        .fold(None, |best: Option<f64>, d| {
            Some(best.map_or(d, |b| b.max(d)))
        })
        .unwrap_or(g)
}

/// Euclid's algorithm on non-negative numbers, a remainder within `tolerance` of 0 or of the
/// divisor counting as none.
fn float_gcd(a: f64, b: f64, tolerance: f64) -> f64 {
    let (mut a, mut b) = (a.max(b), a.min(b));
    while b > tolerance {
        let r = a % b;
        let r = if b - r <= tolerance { 0.0 } else { r };
        a = b;
        b = r;
    }
    a
}

/// The scatter of the updates about a smooth curve: each interior update against the cubic
/// through its two neighbours on either side (blind to a constant jerk, so the shape of a stop
/// does not count as noise), scaled to one update's standard deviation: the RMS of these
/// residuals, leaving out those beyond 3.5 robust standard deviations (from the median absolute
/// residual), so that the corners of a stop and isolated glitches do not count as noise while a
/// rounding or timing pattern that is not normal still counts for what it is. 0 with fewer than
/// eight residuals.
fn scatter_of(time_s: &[f64], values: &[f64]) -> f64 {
    let n = values.len();
    if n < 12 {
        return 0.0;
    }
    let mut residuals: Vec<f64> = (2..n - 2)
        .filter_map(|k| {
            let others = [k - 2, k - 1, k + 1, k + 2];
            let mut predicted = 0.0;
            let mut gain = 1.0;
            for &j in &others {
                let l: f64 = others
                    .iter()
                    .filter(|&&m| m != j)
                    .map(|&m| (time_s[k] - time_s[m]) / (time_s[j] - time_s[m]))
                    .product();
                predicted += l * values[j];
                gain += l * l;
            }
            let r = (values[k] - predicted) / gain.sqrt();
            r.is_finite().then_some(r.abs())
        })
        .collect();
    if residuals.len() < 8 {
        return 0.0;
    }
    // A normal distribution's median absolute value is 0.6745 σ, its 80th percentile 1.2816 σ:
    // the latter where rounding leaves over half the residuals exactly zero.
    residuals.sort_by(f64::total_cmp);
    let quantile = |p: f64| residuals[((residuals.len() - 1) as f64 * p) as usize];
    // (Zero up to the rounding of the arithmetic.)
    let zero = 1e-9 * scale(values);
    let robust = if quantile(0.5) > zero {
        quantile(0.5) / 0.6745
    } else {
        quantile(0.8) / 1.2816
    };
    if robust <= zero {
        return 0.0;
    }
    let kept: Vec<f64> = residuals
        .into_iter()
        .filter(|&r| r <= 3.5 * robust)
        .collect();
    (kept.iter().map(|r| r * r).sum::<f64>() / kept.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A stop's speed: 14 m/s, falling at 5.9 m/s² from 0.3 s to standstill (not a whole number
    /// of quantisation steps per update, so the rounding differs from one update to the next).
    fn speed(t: f64) -> f64 {
        if t < 0.3 {
            14.0
        } else {
            (14.0 - 5.9 * (t - 0.3)).max(0.0)
        }
    }

    fn quantise(v: f64, q: f64) -> f64 {
        (v / q).round() * q
    }

    /// A sensor updating at `rate_hz` (first update at `phase_s`), quantised at `q` and with
    /// white noise `sigma`, logged at `log_hz` holding each update.
    fn held(
        rate_hz: f64,
        phase_s: f64,
        q: f64,
        sigma: f64,
        log_hz: f64,
        until_s: f64,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let noise = Normal::new(0.0, sigma.max(1e-300)).unwrap();
        let updates: Vec<f64> = (0..)
            .map(|k| phase_s + k as f64 / rate_hz)
            .take_while(|&t| t < until_s)
            .collect();
        let values: Vec<f64> = updates
            .iter()
            .map(|&t| {
                quantise(
                    speed(t)
                        + if sigma > 0.0 {
                            noise.sample(&mut rng)
                        } else {
                            0.0
                        },
                    q,
                )
            })
            .collect();
        let time: Vec<f64> = (0..)
            .map(|i| i as f64 / log_hz)
            .take_while(|&t| t < until_s)
            .collect();
        let logged = time
            .iter()
            .map(|&t| values[updates.partition_point(|&u| u <= t).max(1) - 1])
            .collect();
        (time, logged, updates)
    }

    #[test]
    fn a_held_can_speed_is_seen_at_its_own_rate_and_step() {
        for (rate_hz, q) in [(10.0, 0.01), (30.0, 0.01), (50.0, 0.01 / 3.6)] {
            let (time, values, updates) = held(rate_hz, 0.0123, q, 0.0, 1000.0, 2.6);
            let c = Channel::estimate(&time, &values);
            assert_eq!(c.recording, Recording::Held, "{rate_hz} Hz");
            assert!(
                (c.update_rate_hz() - rate_hz).abs() < 0.002 * rate_hz,
                "{rate_hz} Hz: {}",
                c.update_rate_hz()
            );
            assert!(
                (c.quantum - q).abs() < 1e-9,
                "{rate_hz} Hz: quantum {} for {q}",
                c.quantum
            );
            // Clean but for the log's 1 ms timing of each change (up to 6 m/s² · 0.29 ms) and a
            // rounding that repeats every few updates.
            assert!(c.noise_sigma < 0.005, "{rate_hz} Hz: σ {}", c.noise_sigma);
            // Each update is found within one log sample of when it was made.
            let (t, _) = c.updates(&time, &values);
            let moving: Vec<f64> = updates
                .iter()
                .copied()
                .filter(|&u| u > 0.31 && u < 2.5)
                .collect();
            for u in moving {
                let i = t.partition_point(|&x| x < u - 1e-9);
                assert!(
                    i < t.len() && t[i] - u < 0.001 + 1e-9,
                    "{rate_hz} Hz: update at {u} found at {}",
                    t[i]
                );
            }
        }
    }

    #[test]
    fn a_held_channel_without_its_hold_follows_the_sensor() {
        let (time, values, _) = held(30.0, 0.0123, 0.01, 0.0, 1000.0, 2.6);
        let (lines, channel) = without_hold(&time, &values).expect("held");
        assert_eq!(channel.recording, Recording::Held);
        // Within rounding and the log's 1 ms of the true speed while it falls (the held values
        // lag by up to 33 ms: 0.2 m/s).
        for (&t, &v) in time.iter().zip(&lines).filter(|(&t, _)| t > 0.4 && t < 2.5) {
            assert!(
                (v - speed(t)).abs() < 0.005 + 5.9 * 0.001,
                "{t}: {v} vs {}",
                speed(t)
            );
        }
        let worst_held = time
            .iter()
            .zip(&values)
            .filter(|(&t, _)| t > 0.4 && t < 2.5)
            .map(|(&t, &v)| (v - speed(t)).abs())
            .fold(0.0, f64::max);
        assert!(worst_held > 0.15, "{worst_held}");
        // A channel that is not held is left alone.
        let clean: Vec<f64> = time.iter().map(|&t| speed(t)).collect();
        assert!(without_hold(&time, &clean).is_none());
    }

    #[test]
    fn a_held_value_is_one_update_per_period() {
        // 10 Hz, constant for the first 0.3 s: the constant stretch still counts its updates.
        let (time, values, _) = held(10.0, 0.05, 0.01, 0.0, 1000.0, 2.6);
        let c = Channel::estimate(&time, &values);
        let (t, _) = c.updates(&time, &values);
        let before: Vec<f64> = t.iter().copied().filter(|&t| t < 0.3).collect();
        assert_eq!(before.len(), 3, "{before:?}");
        for (got, want) in before.iter().zip([0.05, 0.15, 0.25]) {
            assert!((got - want).abs() <= 0.0015, "{before:?}");
        }
        assert!(
            t.windows(2)
                .all(|w| w[1] - w[0] > 0.09 && w[1] - w[0] < 0.11 + 1e-9),
            "{t:?}"
        );
    }

    #[test]
    fn a_fast_channel_rounded_coarsely_is_not_taken_for_held() {
        // 1 kHz at 1 m/s², rounded to 0.01 m/s: each value lasts 10 samples, one step at a time.
        let time: Vec<f64> = (0..3000).map(|i| i as f64 * 0.001).collect();
        let values: Vec<f64> = time
            .iter()
            .map(|&t| quantise(14.0 - 1.0 * t, 0.01))
            .collect();
        let c = Channel::estimate(&time, &values);
        assert_eq!(c.recording, Recording::Sampled);
        assert!((c.quantum - 0.01).abs() < 1e-9, "{}", c.quantum);
    }

    #[test]
    fn a_channel_at_its_own_rate_is_every_sample() {
        // At 50 Hz and 0.01 km/h the steps repeat a pattern of five (43, 43, 43, 43, 44 steps of
        // 0.118 m/s): regular, but every sample is the sensor's. At 10 Hz and 3.8 m/s² nearly
        // every step is 38 of 0.01 m/s: a bend only every 2.5 s.
        for (rate_hz, q, decel) in [
            (30.0, 0.01, 5.9),
            (50.0, 0.01 / 3.6, 5.9),
            (10.0, 0.01, 5.9),
            (10.0, 0.01, 3.804),
        ] {
            let (time, values, _) = held(rate_hz, 0.0, q, 0.0, rate_hz, 2.6);
            let values: Vec<f64> = if decel == 5.9 {
                values
            } else {
                time.iter()
                    .map(|&t| quantise(14.0 - decel * t, q))
                    .collect()
            };
            let c = Channel::estimate(&time, &values);
            assert_eq!(c.recording, Recording::Sampled, "{rate_hz} Hz");
            assert!((c.update_rate_hz() - rate_hz).abs() < 1e-6);
            assert_eq!(c.updates(&time, &values).0, time);
        }
    }

    #[test]
    fn white_noise_is_measured_through_quantisation() {
        // σ = 0.02 m/s at 1 kHz, unquantised, then quantised at 0.01 m/s.
        for q in [0.0, 0.01] {
            let mut rng = rand::rngs::StdRng::seed_from_u64(11);
            let noise = Normal::new(0.0, 0.02).unwrap();
            let time: Vec<f64> = (0..2500).map(|i| i as f64 * 0.001).collect();
            let values: Vec<f64> = time
                .iter()
                .map(|&t| {
                    let v = speed(t) + noise.sample(&mut rng);
                    if q > 0.0 {
                        quantise(v, q)
                    } else {
                        v
                    }
                })
                .collect();
            let c = Channel::estimate(&time, &values);
            assert_eq!(c.recording, Recording::Sampled);
            assert!(
                (c.quantum - q).abs() < 1e-9,
                "quantum {} for {q}",
                c.quantum
            );
            assert!(
                (c.noise_sigma - 0.02).abs() < 0.002,
                "σ {} (q {q})",
                c.noise_sigma
            );
        }
    }

    #[test]
    fn a_clean_channel_has_no_noise_and_a_rounding_floor() {
        let time: Vec<f64> = (0..2500).map(|i| i as f64 * 0.001).collect();
        let clean: Vec<f64> = time.iter().map(|&t| speed(t)).collect();
        let c = Channel::estimate(&time, &clean);
        assert_eq!((c.recording, c.quantum), (Recording::Sampled, 0.0));
        assert!(c.update_sigma < 1e-12, "{}", c.update_sigma);
        let rounded: Vec<f64> = clean.iter().map(|&v| quantise(v, 0.01 / 3.6)).collect();
        let c = Channel::estimate(&time, &rounded);
        assert!((c.quantum - 0.01 / 3.6).abs() < 1e-9, "{}", c.quantum);
        // Rounding scatters the samples by up to about a step (a slow sawtooth counts more than
        // its q/√12), and says so rather than calling it noise.
        assert!(
            c.update_sigma >= c.quantum / 12f64.sqrt() && c.update_sigma <= c.quantum,
            "{:?}",
            c
        );
        assert!(
            c.describe("m/s").ends_with("no more than rounding"),
            "{}",
            c.describe("m/s")
        );
    }

    #[test]
    fn an_interpolated_channel_gives_back_its_own_samples() {
        // 30 Hz updates (quantised) drawn as straight lines on a 1 kHz time base.
        let updates: Vec<f64> = (0..78).map(|k| 0.0071 + k as f64 / 30.0).collect();
        let values: Vec<f64> = updates.iter().map(|&t| quantise(speed(t), 0.01)).collect();
        let time: Vec<f64> = (0..2560).map(|i| 0.01 + i as f64 * 0.001).collect();
        let line: Vec<f64> = time
            .iter()
            .map(|&t| crate::signal::interp(&updates, &values, t))
            .collect();
        let c = Channel::estimate(&time, &line);
        assert_eq!(c.recording, Recording::Interpolated);
        assert!(
            (c.update_rate_hz() - 30.0).abs() < 0.01,
            "{}",
            c.update_rate_hz()
        );
        let (t, v) = c.updates(&time, &line);
        // Every update inside the stretch where the line bends is found where it was, with its
        // value, and nothing else is.
        let moving = |t: f64| t > 0.35 && t < 2.3;
        assert_eq!(
            t.iter().filter(|&&t| moving(t)).count(),
            updates.iter().filter(|&&u| moving(u)).count()
        );
        for (k, &u) in updates.iter().enumerate().filter(|&(_, &u)| moving(u)) {
            let i = t.partition_point(|&x| x < u - 1e-6);
            assert!(
                (t[i] - u).abs() < 1e-6 && (v[i] - values[k]).abs() < 1e-6,
                "update {u}: found {} {}",
                t[i],
                v[i]
            );
        }
        assert!((c.quantum - 0.01).abs() < 1e-6, "{}", c.quantum);
    }

    #[test]
    fn noise_gains_match_the_estimators() {
        // The slope's predicted σ against its spread over many noisy straight lines.
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let noise = Normal::new(0.0, 0.01).unwrap();
        let time: Vec<f64> = (0..400).map(|i| i as f64 * 0.0025).collect();
        let (mut slopes, mut levels, mut means) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..400 {
            let values: Vec<f64> = time
                .iter()
                .map(|&t| 3.0 - 2.0 * t + noise.sample(&mut rng))
                .collect();
            let (level, slope) = crate::signal::local_line(&time, &values, 0.5, 0.1).unwrap();
            slopes.push(slope + 2.0);
            levels.push(level - 2.0);
            means.push(crate::signal::local_mean(&time, &values, 0.5, 0.1).unwrap() - 2.0);
        }
        let rms = |x: &[f64]| (x.iter().map(|e| e * e).sum::<f64>() / x.len() as f64).sqrt();
        let c = Channel {
            recording: Recording::Sampled,
            sample_step_s: 0.0025,
            update_period_s: 0.0025,
            quantum: 0.0,
            noise_sigma: 0.01,
            update_sigma: 0.01,
        };
        for (what, got, want) in [
            ("slope", rms(&slopes), c.slope_sigma(0.1)),
            ("level", rms(&levels), c.level_sigma(0.1)),
            ("mean", rms(&means), c.mean_sigma(0.1)),
        ] {
            assert!(
                (got / want - 1.0).abs() < 0.12,
                "{what}: {got} measured, {want} predicted"
            );
        }
        // And the half widths invert them.
        assert!((c.slope_sigma(c.slope_half_width(0.05)) - 0.05).abs() < 1e-12);
        assert!((c.level_sigma(c.level_half_width(0.002)) - 0.002).abs() < 1e-12);
        assert!((c.mean_sigma(c.mean_half_width(0.05)) - 0.05).abs() < 1e-12);
    }

    #[test]
    fn gcd_and_significant_digits() {
        assert!((float_gcd(0.6, 0.12, 1e-9) - 0.12).abs() < 1e-12);
        assert!((float_gcd(0.5, 0.12, 1e-9) - 0.02).abs() < 1e-12);
        assert_eq!(significant(0.01 / 3.6), "0.00278");
        assert_eq!(significant(0.0100), "0.01");
        assert_eq!(significant(0.40), "0.4");
        assert_eq!(significant(123.4), "123");
        assert_eq!(significant(2.5e-8), "< 0.0001");
        assert!((plausible_step(0.03) - 0.01).abs() < 1e-12);
        assert!((plausible_step(0.01 / 3.6) - 0.01 / 3.6).abs() < 1e-12);
        assert!((plausible_step(3.0 / 256.0 / 3.6) - 1.0 / 256.0 / 3.6).abs() < 1e-12);
        assert_eq!(plausible_step(0.0123), 0.0123);
    }
}
