//! The time series a report shows of one stop: reference speed, each wheel's speed against its
//! own reference (its drum on the bench, the vehicle on the road), and its slip, on a time axis
//! that starts at brake onset, thinned to what a plot can show. Computed here, drawn in `plot/`.

use crate::error::Result;
use crate::metrics::adhesion::find_window;
use crate::metrics::StopMetrics;
use crate::metrics_config::MetricsConfig;
use crate::run::{Run, Signal, Source, Wheel};
use crate::stops::Reference;
use crate::units::mps_to_kmh;

/// Below this reference speed slip is not drawn: (v_ref − v_wheel)/v_ref grows without meaning
/// as v_ref goes to zero.
pub const SLIP_MIN_REFERENCE_KMH: f64 = 3.0;

/// Points kept per trace.
pub const MAX_POINTS: usize = 1000;

/// One wheel's traces over a stop, on the stop's time axis.
#[derive(Debug, Clone)]
pub struct WheelTrace {
    /// Which wheel.
    pub wheel: Wheel,
    /// The wheel's speed, km/h.
    pub wheel_speed_kmh: Vec<f64>,
    /// The wheel's drum on the bench, the vehicle speed on the road.
    pub reference_speed_kmh: Vec<f64>,
    /// NaN where the reference is below [`SLIP_MIN_REFERENCE_KMH`].
    pub slip_pct: Vec<f64>,
}

/// The traces of one stop, for the plots.
#[derive(Debug, Clone)]
pub struct StopTrace {
    /// The log's path; empty for a simulated run.
    pub file: String,
    /// The condition it is filed under: the stop's metadata condition, or the file's stem.
    pub condition: String,
    /// Bench or road.
    pub source: Source,
    /// Seconds since brake onset.
    pub time_s: Vec<f64>,
    /// The stop's reference speed (vehicle speed on the road, mean drum speed on the bench).
    pub reference_speed_kmh: Vec<f64>,
    /// What the reference speed is, for legends: "vehicle speed" or "mean drum speed".
    pub reference_label: &'static str,
    /// The wheels that have a speed channel (and, on the bench, a drum).
    pub wheels: Vec<WheelTrace>,
    /// The 40→20 km/h window, seconds since onset.
    pub window_40_20_s: Option<(f64, f64)>,
}

impl StopTrace {
    /// What each wheel is measured against, for legends: its drum on the bench (a bench run
    /// without drum channels has no wheel traces), the vehicle on the road.
    pub fn reference_name(&self) -> &'static str {
        match self.source {
            Source::Bench => "drum",
            Source::Road => "vehicle",
        }
    }

    /// "bench high", with the log's file name when there is one: for titles.
    pub fn describe(&self) -> String {
        let file = std::path::Path::new(&self.file)
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        if file.is_empty() {
            format!("{} {}", self.source.name(), self.condition)
        } else {
            format!("{} {} ({file})", self.source.name(), self.condition)
        }
    }
}

/// Every `stride`-th index of `lo..hi`, so that at most about `max_points` remain.
fn thinned(lo: usize, hi: usize, max_points: usize) -> impl Iterator<Item = usize> {
    let stride = (hi - lo).div_ceil(max_points.max(1)).max(1);
    (lo..hi).step_by(stride)
}

/// The traces of `stop` (one of `run`'s), from half a second before onset to half a second after
/// its end.
pub fn of_stop(run: &Run, stop: &StopMetrics, cfg: &MetricsConfig) -> Result<StopTrace> {
    let reference = Reference::of(run, cfg)?;
    let time = &run.time_s;
    let t0 = stop.t0_s;
    let end = stop.t_end_s.unwrap_or(time[time.len() - 1]);
    let lo = time.partition_point(|&t| t < t0 - 0.5);
    let hi = time
        .partition_point(|&t| t <= end + 0.5)
        .max(lo + 1)
        .min(time.len());
    let idx: Vec<usize> = thinned(lo, hi, MAX_POINTS).collect();

    let kmh = |v: &[f64]| idx.iter().map(|&i| mps_to_kmh(v[i])).collect::<Vec<_>>();
    let mut wheels = Vec::new();
    for wheel in Wheel::ALL {
        let Some(speed) = run.get(Signal::WheelSpeed(wheel)) else {
            continue;
        };
        let wheel_reference: &[f64] = match run.source() {
            Source::Bench => match run.get(Signal::DrumSpeed(wheel)) {
                Some(d) => d,
                None => continue,
            },
            Source::Road => &reference.speed_mps,
        };
        let slip_pct = idx
            .iter()
            .map(|&i| {
                let r = wheel_reference[i];
                if mps_to_kmh(r) >= SLIP_MIN_REFERENCE_KMH {
                    (r - speed[i]) / r * 100.0
                } else {
                    f64::NAN
                }
            })
            .collect();
        wheels.push(WheelTrace {
            wheel,
            wheel_speed_kmh: kmh(speed),
            reference_speed_kmh: kmh(wheel_reference),
            slip_pct,
        });
    }

    // The same window the slip and adhesion figures are taken over.
    let window_40_20_s = find_window(time, &reference, t0, stop.v0_kmh.unwrap_or(0.0), cfg)
        .ok()
        .map(|w| (w.t40_s - t0, w.t20_s - t0));
    Ok(StopTrace {
        file: run.label.clone(),
        condition: crate::metrics::condition_of(stop),
        source: run.source(),
        time_s: idx.iter().map(|&i| time[i] - t0).collect(),
        reference_speed_kmh: kmh(&reference.speed_mps),
        reference_label: if reference.description.starts_with("mean of drum_speed") {
            "mean drum speed"
        } else {
            "vehicle speed"
        },
        wheels,
        window_40_20_s,
    })
}

/// One signal over time, for plots of runs that are not stops (a drive cycle's torque).
#[derive(Debug, Clone)]
pub struct Series {
    /// The legend label.
    pub name: String,
    /// Time of the run, s.
    pub time_s: Vec<f64>,
    /// The channel's values, in its unit.
    pub values: Vec<f64>,
}

/// An extra channel of `run` between `from_s` and `to_s`, thinned.
pub fn series_of(
    run: &Run,
    channel: &str,
    name: &str,
    (from_s, to_s): (f64, f64),
) -> Option<Series> {
    let values = run.extra.get(channel)?;
    let time = &run.time_s;
    let lo = time.partition_point(|&t| t < from_s);
    let hi = time.partition_point(|&t| t <= to_s);
    (hi > lo).then(|| {
        let idx: Vec<usize> = thinned(lo, hi, 4 * MAX_POINTS).collect();
        Series {
            name: name.into(),
            time_s: idx.iter().map(|&i| time[i]).collect(),
            values: idx.iter().map(|&i| values[i]).collect(),
        }
    })
}

/// A simulated bench stop's mean front and mean rear drum speed, km/h, over seconds since onset
/// (the first brake trigger), until the drums stand.
#[derive(Debug, Clone)]
pub struct DrumTrace {
    /// The legend label (the inertia mode's name in the demo).
    pub label: String,
    /// Seconds since onset.
    pub time_s: Vec<f64>,
    /// Mean speed of the front drums, km/h.
    pub front_kmh: Vec<f64>,
    /// Mean speed of the rear drums, km/h.
    pub rear_kmh: Vec<f64>,
}

/// The drum trace of a run that has all four drum channels, from half a second before onset to half
/// a second after the drums stand; `None` without them.
pub fn drums_of(run: &Run, label: &str) -> Option<DrumTrace> {
    let d = |w| run.get(Signal::DrumSpeed(w));
    let (fl, fr, rl, rr) = (d(Wheel::Fl)?, d(Wheel::Fr)?, d(Wheel::Rl)?, d(Wheel::Rr)?);
    let time = &run.time_s;
    let t0 = run
        .trigger_events_s
        .first()
        .copied()
        .or(time.first().copied())?;
    if time.is_empty() || t0 > time[time.len() - 1] {
        return None;
    }
    let front: Vec<f64> = (0..time.len())
        .map(|i| mps_to_kmh((fl[i] + fr[i]) / 2.0))
        .collect();
    let rear: Vec<f64> = (0..time.len())
        .map(|i| mps_to_kmh((rl[i] + rr[i]) / 2.0))
        .collect();
    let lo = time.partition_point(|&t| t < t0 - 0.5);
    let standing = (lo..time.len())
        .find(|&i| time[i] > t0 && front[i].max(rear[i]) < 0.5)
        .unwrap_or(time.len() - 1);
    let hi = time
        .partition_point(|&t| t <= time[standing] + 0.5)
        .max(lo + 1)
        .min(time.len());
    let idx: Vec<usize> = thinned(lo, hi, MAX_POINTS).collect();
    Some(DrumTrace {
        label: label.into(),
        time_s: idx.iter().map(|&i| time[i] - t0).collect(),
        front_kmh: idx.iter().map(|&i| front[i]).collect(),
        rear_kmh: idx.iter().map(|&i| rear[i]).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_first_sample_and_bounds_the_count() {
        let kept: Vec<usize> = thinned(10, 10_010, 1500).collect();
        assert_eq!(kept[0], 10);
        assert!(kept.len() <= 1500 && kept.len() > 1000, "{}", kept.len());
        assert_eq!(thinned(0, 5, 1500).count(), 5);
    }
}
