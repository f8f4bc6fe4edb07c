//! Bench against road over repeated stops (docs/figures.md, "Comparisons over repeats"): when a
//! condition is measured more than once on a side, each side's figures are the mean of its
//! repeats, and each difference carries the 95 % interval of bench − road by Welch's t (unequal
//! variances, Welch–Satterthwaite degrees of freedom) and whether it excludes zero.

use std::collections::BTreeMap;

use serde::Serialize;

use super::compare::ConditionFigures;
use super::summary::{t_quantile, Stats};
use crate::metrics::figure::PAPER_KEYS;

/// One figure of one condition, compared over its repeats.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RepeatDifference {
    /// The condition.
    pub condition: String,
    /// The figure's key.
    pub figure: &'static str,
    /// The bench side's statistics over its repeats; `None` when no repeat has the figure.
    pub bench: Option<Stats>,
    /// The road side's.
    pub road: Option<Stats>,
    /// Mean of the bench repeats − mean of the road repeats, in the figure's unit.
    pub difference: Option<f64>,
    /// Its standard error, √(s_b²/n_b + s_r²/n_r).
    pub standard_error: Option<f64>,
    /// Welch–Satterthwaite degrees of freedom.
    pub dof: Option<f64>,
    /// The 95 % interval of the difference, difference ± t(0.975, dof)·standard error; `None`
    /// when a side has fewer than two repeats (see `note`).
    pub ci95: Option<(f64, f64)>,
    /// Whether that interval leaves zero out: the sides differ beyond their scatter.
    pub excludes_zero: Option<bool>,
    /// Why there is no interval.
    pub note: Option<String>,
}

/// Whether some condition is measured more than once on a side: then the sides are compared
/// over repeats.
pub fn has_repeats(bench: &[ConditionFigures], road: &[ConditionFigures]) -> bool {
    let repeated = |side: &[ConditionFigures]| {
        side.iter()
            .enumerate()
            .any(|(i, c)| side[..i].iter().any(|d| d.condition == c.condition))
    };
    repeated(bench) || repeated(road)
}

/// Each condition's repeats on one side, in the order each condition is first met.
fn by_condition(side: &[ConditionFigures]) -> Vec<(String, Vec<&ConditionFigures>)> {
    let mut out: Vec<(String, Vec<&ConditionFigures>)> = Vec::new();
    for c in side {
        match out.iter_mut().find(|(name, _)| *name == c.condition) {
            Some((_, members)) => members.push(c),
            None => out.push((c.condition.clone(), vec![c])),
        }
    }
    out
}

fn stats(members: &[&ConditionFigures], figure: &str) -> Option<Stats> {
    let values: Vec<f64> = members
        .iter()
        .filter_map(|c| c.values.get(figure).copied().flatten())
        .collect();
    Stats::of(&values)
}

/// One figures row per condition: the mean of its repeats, with the standard error of that mean
/// (s/√n) as its uncertainty where there are two repeats or more; a single repeat keeps its own.
pub fn means(side: &[ConditionFigures]) -> Vec<ConditionFigures> {
    by_condition(side)
        .into_iter()
        .map(|(condition, members)| {
            let mut values = BTreeMap::new();
            let mut uncertainty = BTreeMap::new();
            for &figure in PAPER_KEYS.iter() {
                let s = stats(&members, figure);
                values.insert(figure, s.map(|s| s.mean));
                match (s, members.as_slice()) {
                    (
                        Some(Stats {
                            sd: Some(sd), n, ..
                        }),
                        _,
                    ) => {
                        uncertainty.insert(figure, sd / (n as f64).sqrt());
                    }
                    (Some(_), [one]) => {
                        if let Some(&u) = one.uncertainty.get(figure) {
                            uncertainty.insert(figure, u);
                        }
                    }
                    _ => {}
                }
            }
            ConditionFigures {
                condition,
                values,
                uncertainty,
            }
        })
        .collect()
}

/// Every figure of every condition both sides have, compared over repeats (the bench side's
/// order of conditions). Conditions on one side only are left to the difference table, which
/// names them.
pub fn differences(bench: &[ConditionFigures], road: &[ConditionFigures]) -> Vec<RepeatDifference> {
    let road_groups = by_condition(road);
    let mut out = Vec::new();
    for (condition, bench_members) in by_condition(bench) {
        let Some((_, road_members)) = road_groups.iter().find(|(c, _)| *c == condition) else {
            continue;
        };
        for &figure in PAPER_KEYS.iter() {
            let (b, r) = (stats(&bench_members, figure), stats(road_members, figure));
            out.push(welch(condition.clone(), figure, b, r));
        }
    }
    out
}

/// Welch's interval of the difference of two means.
pub fn welch(
    condition: String,
    figure: &'static str,
    bench: Option<Stats>,
    road: Option<Stats>,
) -> RepeatDifference {
    let mut d = RepeatDifference {
        condition,
        figure,
        bench,
        road,
        difference: None,
        standard_error: None,
        dof: None,
        ci95: None,
        excludes_zero: None,
        note: None,
    };
    let (Some(b), Some(r)) = (bench, road) else {
        d.note = Some(
            match (bench, road) {
                (None, None) => "missing on both sides",
                (None, _) => "missing on the bench side",
                _ => "missing on the road side",
            }
            .to_string(),
        );
        return d;
    };
    d.difference = Some(b.mean - r.mean);
    let (Some(sb), Some(sr)) = (b.sd, r.sd) else {
        let sides: Vec<&str> = [("bench", b.n), ("road", r.n)]
            .iter()
            .filter(|(_, n)| *n < 2)
            .map(|(s, _)| *s)
            .collect();
        d.note = Some(format!(
            "one repeat on the {} side: no spread to estimate, so no interval; repeat the condition",
            sides.join(" and the ")
        ));
        return d;
    };
    let (vb, vr) = (sb * sb / b.n as f64, sr * sr / r.n as f64);
    let se = (vb + vr).sqrt();
    d.standard_error = Some(se);
    if se == 0.0 {
        // Repeats that agree to the last digit: the difference is known exactly.
        d.ci95 = Some((b.mean - r.mean, b.mean - r.mean));
        d.excludes_zero = Some(b.mean != r.mean);
        d.note =
            Some("no scatter on either side: the interval is the difference itself".to_string());
        return d;
    }
    let dof = (vb + vr).powi(2) / (vb * vb / (b.n - 1) as f64 + vr * vr / (r.n - 1) as f64);
    let half = t_quantile(0.975, dof) * se;
    let diff = b.mean - r.mean;
    d.dof = Some(dof);
    d.ci95 = Some((diff - half, diff + half));
    d.excludes_zero = Some(diff - half > 0.0 || diff + half < 0.0);
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Welch's test on a textbook pair: bench 27.5, 21.0, 19.0, 23.6, 17.0 (variance 16.772) and
    /// road 27.1, 22.0, 20.8, 23.4, 23.4 (variance 5.598): difference −1.72, se 2.1152, dof 6.40.
    #[test]
    fn welch_interval_of_known_samples() {
        let b = Stats::of(&[27.5, 21.0, 19.0, 23.6, 17.0]).unwrap();
        let r = Stats::of(&[27.1, 22.0, 20.8, 23.4, 23.4]).unwrap();
        let d = welch("c".into(), "braking_time_s", Some(b), Some(r));
        let diff = b.mean - r.mean;
        let (vb, vr) = (b.sd.unwrap().powi(2) / 5.0, r.sd.unwrap().powi(2) / 5.0);
        let se = (vb + vr).sqrt();
        let dof = (vb + vr).powi(2) / (vb * vb / 4.0 + vr * vr / 4.0);
        assert!((d.difference.unwrap() - diff).abs() < 1e-12 && (diff + 1.72).abs() < 1e-9);
        assert!((d.standard_error.unwrap() - se).abs() < 1e-12);
        assert!(
            (d.dof.unwrap() - dof).abs() < 1e-9 && (dof - 6.4025).abs() < 1e-3,
            "dof {dof}"
        );
        assert!((se - 2.1152).abs() < 1e-4, "se {se}");
        // t(0.975, 6.35) ≈ 2.41 (between 2.447 at 6 and 2.365 at 7).
        let (lo, hi) = d.ci95.unwrap();
        let t = (hi - diff) / se;
        assert!(t > 2.365 && t < 2.447, "t {t}");
        assert!((lo - (diff - t * se)).abs() < 1e-9);
        assert_eq!(d.excludes_zero, Some(false));
    }

    #[test]
    fn one_repeat_gives_no_interval() {
        let b = Stats::of(&[2.0, 2.1]).unwrap();
        let r = Stats::of(&[2.5]).unwrap();
        let d = welch("c".into(), "braking_time_s", Some(b), Some(r));
        assert!(d.ci95.is_none() && d.excludes_zero.is_none());
        assert!(d.note.unwrap().contains("one repeat on the road side"));
    }

    #[test]
    fn clearly_different_sides_exclude_zero() {
        let b = Stats::of(&[2.00, 2.01, 1.99, 2.02]).unwrap();
        let r = Stats::of(&[2.50, 2.49, 2.51]).unwrap();
        let d = welch("c".into(), "braking_time_s", Some(b), Some(r));
        assert_eq!(d.excludes_zero, Some(true));
        assert!(d.ci95.unwrap().1 < 0.0);
    }
}
