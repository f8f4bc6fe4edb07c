//! Repeated stops summarised (docs/figures.md, "Summaries of repeated stops"): the stops grouped
//! by condition, or by any label they carry (`--by`), and for each figure of each group n, mean,
//! standard deviation, min, max and the 95 % interval of the mean (Student t). Numbers only.

use std::collections::BTreeMap;

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};

use crate::error::{Error, Result};
use crate::metrics::figure::{summary_figures, Figure};
use crate::metrics::{condition_of, StopMetrics};

/// One stop as a summary sees it: its labels (condition, file, source, onset, and whatever the
/// log's metadata or the table's text columns hold) and its figures.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Observation {
    /// Text labels by name: what `--by` groups on.
    pub labels: BTreeMap<String, String>,
    /// The summarised figures ([`summary_figures`]) by key; `None` for a null.
    pub values: BTreeMap<&'static str, Option<f64>>,
}

impl Observation {
    /// A measured stop, with the labels of its run's metadata (`tags`) besides its own.
    pub fn of_stop(stop: &StopMetrics, tags: &BTreeMap<String, String>) -> Observation {
        let mut labels: BTreeMap<String, String> = tags.clone();
        labels.insert("condition".into(), condition_of(stop));
        labels.insert("file".into(), stop.file.clone());
        labels.insert("source".into(), stop.source.to_string());
        labels.insert("onset".into(), stop.onset.to_string());
        labels.insert("slip_wheel".into(), stop.slip_wheel.to_string());
        let values = summary_figures()
            .map(|f| (f.key, (f.value)(stop).filter(|v| v.is_finite())))
            .collect();
        Observation { labels, values }
    }
}

/// A figure's statistics over one group.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stats {
    /// Stops with the figure (not null).
    pub n: usize,
    /// Their mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1); `None` with one stop.
    pub sd: Option<f64>,
    /// Smallest and largest.
    pub min: f64,
    /// Largest.
    pub max: f64,
    /// The 95 % interval of the mean, mean ± t(0.975, n − 1)·sd/√n; `None` with one stop.
    pub ci95: Option<(f64, f64)>,
}

impl Stats {
    /// The statistics of `values`; `None` when there are none.
    pub fn of(values: &[f64]) -> Option<Stats> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let sd = (n > 1).then(|| {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        });
        let ci95 = sd.map(|sd| {
            let half = t_quantile_975(n - 1) * sd / (n as f64).sqrt();
            (mean - half, mean + half)
        });
        Some(Stats {
            n,
            mean,
            sd,
            min,
            max,
            ci95,
        })
    }
}

/// The 97.5 % quantile of Student's t with `dof` degrees of freedom (a two-sided 95 % interval).
pub fn t_quantile_975(dof: usize) -> f64 {
    t_quantile(0.975, dof as f64)
}

/// The `p` quantile of Student's t with `dof` (possibly fractional, as Welch's) degrees of freedom.
pub fn t_quantile(p: f64, dof: f64) -> f64 {
    StudentsT::new(0.0, 1.0, dof)
        .map(|t| t.inverse_cdf(p))
        .unwrap_or(f64::NAN)
}

/// One group of stops and the statistics of each figure over it.
#[derive(Debug, Clone)]
pub struct Group {
    /// The grouping labels and their values, in the order of `--by`.
    pub key: Vec<(String, String)>,
    /// How many stops the group holds.
    pub stops: usize,
    /// Each summarised figure ([`summary_figures`]); `None` when no stop of the group has it.
    pub figures: Vec<(&'static Figure, Option<Stats>)>,
    /// What is worth knowing: one repeat (no spread), figures null on some stops.
    pub notes: Vec<String>,
}

/// What a stop lacking one of the `--by` labels is filed under.
pub const NO_LABEL: &str = "(none)";

/// The stops grouped by the labels `by` (in the order each group is first met) and summarised.
/// A label no stop carries is an error naming the labels there are.
pub fn summarise(observations: &[Observation], by: &[String]) -> Result<Vec<Group>> {
    if by.is_empty() {
        return Err(Error::usage(
            "summary",
            "--by names no label; give one, e.g. --by condition",
        ));
    }
    for label in by {
        if !observations.iter().any(|o| o.labels.contains_key(label)) {
            let mut known: Vec<&str> = observations
                .iter()
                .flat_map(|o| o.labels.keys().map(String::as_str))
                .collect();
            known.sort_unstable();
            known.dedup();
            return Err(Error::usage(
                "summary",
                format!(
                    "no stop has the label `{label}` to group by; the stops have {}",
                    known.join(", ")
                ),
            ));
        }
    }
    let mut order: Vec<Vec<(String, String)>> = Vec::new();
    let mut members: BTreeMap<Vec<(String, String)>, Vec<&Observation>> = BTreeMap::new();
    for o in observations {
        let key: Vec<(String, String)> = by
            .iter()
            .map(|l| {
                (
                    l.clone(),
                    o.labels
                        .get(l)
                        .cloned()
                        .unwrap_or_else(|| NO_LABEL.to_string()),
                )
            })
            .collect();
        if !members.contains_key(&key) {
            order.push(key.clone());
        }
        members.entry(key).or_default().push(o);
    }
    Ok(order
        .into_iter()
        .map(|key| {
            let stops = &members[&key];
            let mut notes = Vec::new();
            if stops.len() == 1 {
                notes.push("one stop: no spread to estimate, so no standard deviation or interval; repeat the condition".to_string());
            }
            let figures = summary_figures()
                .map(|f| {
                    let values: Vec<f64> = stops.iter().filter_map(|o| o.values.get(f.key).copied().flatten()).collect();
                    if !values.is_empty() && values.len() < stops.len() {
                        notes.push(format!("{}: null on {} of {} stops (their notes say why)", f.key, stops.len() - values.len(), stops.len()));
                    } else if values.len() == 1 && stops.len() > 1 {
                        notes.push(format!("{}: on one stop only: no interval", f.key));
                    }
                    (f, Stats::of(&values))
                })
                .collect();
            Group { stops: stops.len(), key, figures, notes }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_of_known_samples() {
        let s = Stats::of(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!((s.n, s.mean, s.min, s.max), (4, 2.5, 1.0, 4.0));
        let sd = (5.0f64 / 3.0).sqrt();
        assert!((s.sd.unwrap() - sd).abs() < 1e-12);
        // t(0.975, 3) = 3.182446305284263
        let half = 3.182446305284263 * sd / 2.0;
        let (lo, hi) = s.ci95.unwrap();
        assert!(
            (lo - (2.5 - half)).abs() < 1e-9 && (hi - (2.5 + half)).abs() < 1e-9,
            "{lo} {hi}"
        );
        let one = Stats::of(&[7.0]).unwrap();
        assert_eq!((one.sd, one.ci95), (None, None));
        assert!(Stats::of(&[]).is_none());
    }

    #[test]
    fn student_t_quantiles() {
        // Tables: t(0.975, 1) = 12.706, t(0.975, 10) = 2.228, t(0.975, ∞) → 1.960.
        assert!((t_quantile_975(1) - 12.7062).abs() < 1e-3);
        assert!((t_quantile_975(10) - 2.2281).abs() < 1e-3);
        assert!((t_quantile_975(100_000) - 1.95998).abs() < 1e-3);
    }

    fn obs(condition: &str, time: Option<f64>) -> Observation {
        Observation {
            labels: [("condition".to_string(), condition.to_string())]
                .into_iter()
                .collect(),
            values: [("braking_time_s", time)].into_iter().collect(),
        }
    }

    #[test]
    fn groups_in_the_order_met_with_notes() {
        let observations = [
            obs("high", Some(2.0)),
            obs("low", Some(6.0)),
            obs("high", Some(2.2)),
            obs("high", None),
        ];
        let groups = summarise(&observations, &["condition".to_string()]).unwrap();
        assert_eq!(groups.len(), 2);
        assert_eq!(
            groups[0].key,
            [("condition".to_string(), "high".to_string())]
        );
        assert_eq!(groups[0].stops, 3);
        let time = groups[0]
            .figures
            .iter()
            .find(|(f, _)| f.key == "braking_time_s")
            .unwrap()
            .1
            .unwrap();
        assert_eq!(time.n, 2);
        assert!((time.mean - 2.1).abs() < 1e-12);
        assert!(
            groups[0].notes.iter().any(|n| n.contains("null on 1 of 3")),
            "{:?}",
            groups[0].notes
        );
        assert!(groups[1].notes.iter().any(|n| n.starts_with("one stop")));
        assert!(summarise(&observations, &["driver".to_string()])
            .unwrap_err()
            .to_string()
            .contains("the stops have condition"));
    }
}
