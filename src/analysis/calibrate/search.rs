//! A global search before the local fit: a (1+λ) evolution strategy inside the bounds.
//!
//! The ABS switches valves at slip and deceleration thresholds, so the figures are a rough
//! function of its parameters: staircases at fine scale, and at coarse scale basins that a
//! local fit started in the wrong one never leaves (the paper's truck, from its start at a
//! weighted SSR of 1.56: a local fit alone over a similar parameter set stopped at 0.34, a
//! search and then the local fit reach 0.022). The search looks for a good start
//! by sampling: each round mutates the best point found so far into `batch` candidates (each
//! coordinate, with probability ½, moved by a normal step of σ times its bound range, clipped
//! to the bounds), evaluates them in parallel, and keeps the best if it improves. σ grows by
//! a fifth after a round that improved and shrinks by 15 % after one that did not (a success
//! rule: large steps while they pay, small ones near a minimum), within [0.005, 0.2].
//!
//! The candidates come from a seeded ChaCha8 generator and are judged in their order, so a
//! search is the same on any number of threads. A candidate the simulator refuses (a
//! parameter set that fails validation, a stop that gives no figure) counts as no
//! improvement.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;

/// How long and how wide the search runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchOptions {
    /// Candidates evaluated in all (rounded up to whole rounds).
    pub evaluations: usize,
    /// Candidates per round (λ).
    pub batch: usize,
    /// Seed of the candidates' generator.
    pub seed: u64,
}

/// Where a search ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Searched {
    /// The best point found (the start if nothing beat it).
    pub x: Vec<f64>,
    /// The cost at the start.
    pub start_cost: f64,
    /// The cost at `x`.
    pub cost: f64,
    /// Candidates evaluated, the start not counted.
    pub evaluations: usize,
    /// Rounds whose best candidate improved on the best so far.
    pub improvements: usize,
}

/// The step size's start, bounds and adaptation (see the module documentation).
const SIGMA_START: f64 = 0.08;
const SIGMA_MIN: f64 = 0.005;
const SIGMA_MAX: f64 = 0.2;
const SIGMA_GROW: f64 = 1.2;
const SIGMA_SHRINK: f64 = 0.85;

/// Searches for a lower `cost` inside `[lower, upper]` from `x0`. `cost` must succeed at `x0`
/// with a finite value, and `x0` must lie inside bounds of its own length (else an error);
/// elsewhere an error or a non-finite cost counts as no improvement. `on_round` sees the
/// candidates evaluated so far and the best cost.
pub fn search<F>(
    cost: F,
    x0: &[f64],
    lower: &[f64],
    upper: &[f64],
    options: &SearchOptions,
    mut on_round: impl FnMut(usize, f64),
) -> Result<Searched, String>
where
    F: Fn(&[f64]) -> Result<f64, String> + Sync,
{
    if options.batch == 0 {
        return Err("the search needs at least one candidate per round".into());
    }
    if lower.len() != x0.len() || upper.len() != x0.len() {
        return Err(format!(
            "the search has {} parameters but {} lower and {} upper bounds",
            x0.len(),
            lower.len(),
            upper.len()
        ));
    }
    if let Some(i) = (0..x0.len()).find(|&i| !(lower[i] <= x0[i] && x0[i] <= upper[i])) {
        return Err(format!(
            "parameter {}: the start {} is outside [{}, {}]",
            i + 1,
            x0[i],
            lower[i],
            upper[i]
        ));
    }
    let start_cost = cost(x0)?;
    if !start_cost.is_finite() {
        return Err(format!("the cost at the start is {start_cost}"));
    }
    let mut best = x0.to_vec();
    let mut best_cost = start_cost;
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut sigma = SIGMA_START;
    let (mut evaluations, mut improvements) = (0, 0);
    while evaluations < options.evaluations {
        let candidates: Vec<Vec<f64>> = (0..options.batch)
            .map(|_| {
                best.iter()
                    .enumerate()
                    .map(|(i, &x)| {
                        // Both draws are made for every coordinate, so that a candidate's
                        // coordinates do not shift the generator for the next one's.
                        let moved = rng.random_bool(0.5);
                        let step: f64 = rng.sample(StandardNormal);
                        if moved {
                            (x + sigma * step * (upper[i] - lower[i])).clamp(lower[i], upper[i])
                        } else {
                            x
                        }
                    })
                    .collect()
            })
            .collect();
        let costs: Vec<Option<f64>> = candidates
            .par_iter()
            .map(|x| cost(x).ok().filter(|c| c.is_finite()))
            .collect();
        evaluations += candidates.len();
        let mut improved = false;
        for (x, c) in candidates.into_iter().zip(costs) {
            if let Some(c) = c {
                if c < best_cost {
                    best_cost = c;
                    best = x;
                    improved = true;
                }
            }
        }
        if improved {
            improvements += 1;
            sigma = (sigma * SIGMA_GROW).min(SIGMA_MAX);
        } else {
            sigma = (sigma * SIGMA_SHRINK).max(SIGMA_MIN);
        }
        on_round(evaluations, best_cost);
    }
    Ok(Searched {
        x: best,
        start_cost,
        cost: best_cost,
        evaluations,
        improvements,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(evaluations: usize, seed: u64) -> SearchOptions {
        SearchOptions {
            evaluations,
            batch: 8,
            seed,
        }
    }

    /// A bowl with many local minima (Rastrigin), whose global minimum is at (1, −2).
    fn rastrigin(x: &[f64]) -> Result<f64, String> {
        let c = [1.0, -2.0];
        Ok(x.iter()
            .zip(c)
            .map(|(&v, c)| {
                let d = v - c;
                d * d + 10.0 * (1.0 - (2.0 * std::f64::consts::PI * d).cos())
            })
            .sum())
    }

    #[test]
    fn finds_the_basin_a_local_fit_would_miss() {
        // From (4, 3), every neighbouring point is uphill for a local method: the start sits in
        // a local minimum of cost ≈ 34.
        let (lo, hi) = ([-5.0, -5.0], [5.0, 5.0]);
        let start = [4.0, 3.0];
        let found = search(rastrigin, &start, &lo, &hi, &options(2000, 1), |_, _| {}).unwrap();
        assert!(found.start_cost > 30.0, "{found:?}");
        assert!(found.cost < 1.0, "{found:?}");
        assert!((found.x[0] - 1.0).abs() < 0.5 && (found.x[1] + 2.0).abs() < 0.5);
        assert_eq!(found.evaluations, 2000);
    }

    #[test]
    fn the_same_seed_gives_the_same_search_and_another_seed_another() {
        let from_the_local_minimum = |seed| {
            let bounds = ([-5.0, -5.0], [5.0, 5.0]);
            search(
                rastrigin,
                &[4.0, 3.0],
                &bounds.0,
                &bounds.1,
                &options(400, seed),
                |_, _| {},
            )
            .unwrap()
        };
        let (a, b, c) = (
            from_the_local_minimum(7),
            from_the_local_minimum(7),
            from_the_local_minimum(8),
        );
        assert_eq!(a, b);
        assert_ne!(a.x, c.x);
    }

    #[test]
    fn stays_inside_the_bounds_and_skips_refused_candidates() {
        // Lowest at the upper bound, which the search must reach and not pass (its steps are
        // clipped there), while every candidate below −0.5 is refused.
        let refusing = |x: &[f64]| {
            if x[0] < -0.5 {
                Err("refused".to_string())
            } else {
                Ok(-x[0])
            }
        };
        let found = search(
            refusing,
            &[0.0],
            &[-1.0],
            &[1.0],
            &options(400, 3),
            |_, _| {},
        )
        .unwrap();
        assert!(found.x[0] <= 1.0 && found.x[0] > 0.95, "{found:?}");
        // Refused beyond 0.5, inside the bounds: the best stays at or below it.
        let capped = |x: &[f64]| {
            if x[0] > 0.5 {
                Err("refused".to_string())
            } else {
                Ok(-x[0])
            }
        };
        let found = search(capped, &[0.0], &[-1.0], &[1.0], &options(400, 3), |_, _| {}).unwrap();
        assert!(found.x[0] <= 0.5 && found.x[0] > 0.3, "{found:?}");
        // A start the cost refuses, one outside the bounds, bounds of another length and a cost
        // that is not finite at the start are errors, not searches.
        assert!(search(capped, &[0.9], &[-1.0], &[1.0], &options(8, 3), |_, _| {}).is_err());
        assert!(search(capped, &[2.0], &[-1.0], &[1.0], &options(8, 3), |_, _| {}).is_err());
        assert!(search(
            capped,
            &[0.0, 0.0],
            &[-1.0],
            &[1.0],
            &options(8, 3),
            |_, _| {}
        )
        .is_err());
        let nan = |_: &[f64]| Ok(f64::NAN);
        assert!(search(nan, &[0.0], &[-1.0], &[1.0], &options(8, 3), |_, _| {}).is_err());
    }

    #[test]
    fn reports_each_round() {
        let mut rounds = Vec::new();
        search(
            rastrigin,
            &[4.0, 3.0],
            &[-5.0; 2],
            &[5.0; 2],
            &options(20, 1),
            |n, c| rounds.push((n, c)),
        )
        .unwrap();
        // 20 candidates in rounds of 8: three rounds, the last one whole.
        assert_eq!(rounds.iter().map(|r| r.0).collect::<Vec<_>>(), [8, 16, 24]);
    }
}
