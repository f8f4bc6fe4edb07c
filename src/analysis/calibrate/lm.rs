//! Levenberg–Marquardt over a residual closure, with box bounds and a finite-difference
//! Jacobian: the numerics of `brakeval calibrate`, written for any residual function.
//!
//! Minimises ½·Σ rᵢ(x)² over lᵢ ≤ xᵢ ≤ uᵢ. Internally every finitely bounded parameter is
//! scaled to its bound range, u = (x − l)/(u − l) ∈ [0, 1], so that a brake gain of 3e-4 N·m/Pa
//! and a slip stiffness of 85 000 N weigh alike in the damping and in the step length; an
//! unbounded parameter is used as it is.
//!
//! Bounds are kept by projection: a trial point is the damped Gauss–Newton step clipped to the
//! box, and a parameter that sits on a bound with the gradient pushing it outward is frozen for
//! that step (its column is taken out of the normal equations), so the step of the others is not
//! spent against a wall. The fit says which parameters end on a bound.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rayon::prelude::*;

/// How the step ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The weighted SSR fell by less than `ftol` (relative) in an accepted step, and the
    /// linearised model predicted no more.
    SsrConverged,
    /// The accepted step moved every scaled parameter by less than `xtol`, and the linearised
    /// model predicted no gain beyond `ftol`.
    StepConverged,
    /// The projected gradient is below `gtol`: a (bounded) stationary point.
    GradientConverged,
    /// No step improved the SSR even with the largest damping.
    NoImprovingStep,
    /// `max_iterations` Jacobians were computed.
    MaxIterations,
}

impl Stop {
    /// How the fit ended, in words (for reports).
    pub fn describe(self) -> &'static str {
        match self {
            Stop::SsrConverged => "converged: the weighted SSR stopped falling",
            Stop::StepConverged => "converged: the step became negligible",
            Stop::GradientConverged => "converged: the projected gradient vanished",
            Stop::NoImprovingStep => "stopped: no step lowers the weighted SSR (a local minimum at the finite-difference resolution)",
            Stop::MaxIterations => "stopped: the iteration limit was reached",
        }
    }
}

/// How a fit runs: its iteration limit, finite-difference steps, stopping tolerances and initial
/// damping.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// Most outer iterations (Jacobian evaluations).
    pub max_iterations: usize,
    /// Finite-difference step of a bounded parameter, as a fraction of its bound range.
    pub fd_step_of_range: f64,
    /// Finite-difference step of an unbounded parameter, relative to max(|x|, 1).
    pub fd_step_unbounded: f64,
    /// Relative SSR decrease below which an accepted step ends the fit.
    pub ftol: f64,
    /// Scaled step length below which an accepted step ends the fit.
    pub xtol: f64,
    /// Projected-gradient infinity norm below which the fit ends.
    pub gtol: f64,
    /// Initial damping λ, relative to the diagonal of JᵀJ (Marquardt's scaling).
    pub initial_lambda: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            max_iterations: 100,
            fd_step_of_range: 1e-6,
            fd_step_unbounded: 1e-7,
            ftol: 1e-12,
            xtol: 1e-10,
            gtol: 1e-12,
            initial_lambda: 1e-3,
        }
    }
}

/// What an iteration reports to a progress display.
#[derive(Debug, Clone, Copy)]
pub struct Iteration {
    /// The iteration, from 1.
    pub iteration: usize,
    /// Σ rᵢ² at the start of the iteration.
    pub ssr: f64,
    /// Residual evaluations so far, the Jacobians' included.
    pub evaluations: usize,
}

/// A finished fit: where it ended, why, and how well the data determine each parameter.
#[derive(Debug, Clone)]
pub struct Fit {
    /// The fitted parameters, in their own units, within the bounds.
    pub x: Vec<f64>,
    /// The residuals at `x`.
    pub residuals: Vec<f64>,
    /// Σ rᵢ² at the start and at the end (the residuals as the closure returns them).
    pub start_ssr: f64,
    /// Σ rᵢ² at `x`.
    pub ssr: f64,
    /// Outer iterations run.
    pub iterations: usize,
    /// Calls of the residual function, the Jacobians' included.
    pub evaluations: usize,
    /// Why the fit ended.
    pub stop: Stop,
    /// Per parameter: -1 at its lower bound, +1 at its upper bound, 0 inside. Within
    /// [`AT_BOUND`] of its bound range counts as at it: a fit pressing on a bound stops a hair
    /// short of it, and reporting that parameter as free would hide where the fit wanted to go.
    pub at_bound: Vec<i8>,
    /// Per parameter: whether any residual moves with it (a non-zero Jacobian column). One that
    /// none does is not identified by the data: it keeps its start and is left out of the
    /// covariance, so that the others' standard errors and the conditioning describe what the
    /// data do determine.
    pub identified: Vec<bool>,
    /// Per parameter, the standard error from (JᵀJ)⁻¹·s² over the identified parameters, in the
    /// parameter's own units; `None` for one not identified, and for all when m ≤ k or the
    /// identified parameters' JᵀJ is singular (k the identified parameters).
    pub standard_errors: Vec<Option<f64>>,
    /// Condition number of the identified parameters' JᵀJ, scaled to their bound ranges
    /// (infinite when singular, or when none is identified).
    pub condition_number: f64,
    /// s² = SSR/(m − k), when m > k.
    pub residual_variance: Option<f64>,
}

/// Why a fit could not be run at all.
#[derive(Debug, Clone, PartialEq)]
pub enum LmError {
    /// Bounds, start or sizes are inconsistent.
    Setup(String),
    /// The residual function failed where it has to succeed (start, or a Jacobian column).
    Residual(String),
}

impl std::fmt::Display for LmError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LmError::Setup(m) | LmError::Residual(m) => f.write_str(m),
        }
    }
}

/// The share of a parameter's bound range within which it counts as at the bound.
pub const AT_BOUND: f64 = 1e-4;

/// A relative eigenvalue below which JᵀJ counts as singular: its inverse would amplify the
/// rounding of the finite differences beyond any meaning.
const SINGULAR_RCOND: f64 = 1e-12;

/// The scaling between a parameter and its internal coordinate.
#[derive(Debug, Clone, Copy)]
struct Scale {
    lo: f64,
    hi: f64,
    range: f64,
}

impl Scale {
    fn bounded(self) -> bool {
        self.range.is_finite()
    }
    fn to_internal(self, x: f64) -> f64 {
        if self.bounded() {
            (x - self.lo) / self.range
        } else {
            x
        }
    }
    fn to_external(self, u: f64) -> f64 {
        if self.bounded() {
            // Exactly on the bounds at u = 0 and u = 1, whatever the rounding.
            if u <= 0.0 {
                self.lo
            } else if u >= 1.0 {
                self.hi
            } else {
                (self.lo + u * self.range).clamp(self.lo, self.hi)
            }
        } else {
            u.clamp(self.lo, self.hi)
        }
    }
    /// Internal coordinate range: [0, 1] when bounded, else the (possibly half-infinite) bounds.
    fn internal_bounds(&self) -> (f64, f64) {
        if self.bounded() {
            (0.0, 1.0)
        } else {
            (self.lo, self.hi)
        }
    }
    /// d x / d u.
    fn dx_du(&self) -> f64 {
        if self.bounded() {
            self.range
        } else {
            1.0
        }
    }
}

fn ssr(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// Minimise Σ r(x)² from `start` within [`lower`, `upper`] (±∞ for none). `residuals` must return
/// the same number of finite values at every point it succeeds at; a failure at a trial point
/// rejects that step, one at the start or at both sides of a Jacobian column is an error.
pub fn minimize<F>(
    residuals: F,
    start: &[f64],
    lower: &[f64],
    upper: &[f64],
    options: &Options,
    mut on_iteration: impl FnMut(Iteration),
) -> Result<Fit, LmError>
where
    F: Fn(&[f64]) -> Result<Vec<f64>, String> + Sync,
{
    let n = start.len();
    if n == 0 || lower.len() != n || upper.len() != n {
        return Err(LmError::Setup(format!(
            "{n} parameters, {} lower and {} upper bounds",
            lower.len(),
            upper.len()
        )));
    }
    let mut scales = Vec::with_capacity(n);
    for i in 0..n {
        let (lo, hi, x) = (lower[i], upper[i], start[i]);
        if lo.is_nan() || hi.is_nan() || !x.is_finite() || lo >= hi || x < lo || x > hi {
            return Err(LmError::Setup(format!("parameter {i}: start {x} is not inside bounds [{lo}, {hi}] (min < max, finite start)")));
        }
        scales.push(Scale {
            lo,
            hi,
            range: hi - lo,
        });
    }
    let evaluations = std::sync::atomic::AtomicUsize::new(0);
    let to_x = |u: &DVector<f64>| -> Vec<f64> {
        u.iter()
            .zip(&scales)
            .map(|(&u, s)| s.to_external(u))
            .collect()
    };
    let eval = |u: &DVector<f64>| -> Result<Vec<f64>, String> {
        evaluations.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let r = residuals(&to_x(u))?;
        if r.iter().any(|v| !v.is_finite()) {
            return Err("a residual is not finite".into());
        }
        Ok(r)
    };
    let mut u =
        DVector::from_iterator(n, start.iter().zip(&scales).map(|(&x, s)| s.to_internal(x)));
    let mut r = eval(&u).map_err(|m| LmError::Residual(format!("at the start: {m}")))?;
    let m = r.len();
    let check_len = |v: Vec<f64>| -> Result<Vec<f64>, String> {
        if v.len() == m {
            Ok(v)
        } else {
            Err(format!("{} residuals where the start gave {m}", v.len()))
        }
    };
    let start_ssr = ssr(&r);
    let mut cost = start_ssr;
    let mut lambda = options.initial_lambda;
    let mut stop = Stop::MaxIterations;
    let mut iterations = 0;
    let mut jac = jacobian(&eval, &check_len, &u, &r, &scales, options)?;
    while iterations < options.max_iterations {
        iterations += 1;
        let rv = DVector::from_column_slice(&r);
        let jtj = jac.transpose() * &jac;
        let grad = jac.transpose() * &rv;
        // Parameters on a bound with the descent direction pointing out of the box are frozen.
        let free: Vec<bool> = (0..n)
            .map(|i| {
                let (lo, hi) = scales[i].internal_bounds();
                !((u[i] <= lo && grad[i] > 0.0) || (u[i] >= hi && grad[i] < 0.0))
            })
            .collect();
        let projected_grad = (0..n)
            .filter(|&i| free[i])
            .map(|i| grad[i].abs())
            .fold(0.0, f64::max);
        on_iteration(Iteration {
            iteration: iterations,
            ssr: cost,
            evaluations: evaluations.load(std::sync::atomic::Ordering::Relaxed),
        });
        if projected_grad <= options.gtol {
            stop = Stop::GradientConverged;
            break;
        }
        let idx: Vec<usize> = (0..n).filter(|&i| free[i]).collect();
        let k = idx.len();
        let max_diag = idx
            .iter()
            .map(|&i| jtj[(i, i)])
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        let mut accepted = None;
        while lambda <= 1e12 {
            let mut a = DMatrix::<f64>::zeros(k, k);
            let mut b = DVector::<f64>::zeros(k);
            for (p, &i) in idx.iter().enumerate() {
                b[p] = -grad[i];
                for (q, &j) in idx.iter().enumerate() {
                    a[(p, q)] = jtj[(i, j)];
                }
                // Marquardt's diagonal scaling, floored so that a parameter with no effect (a
                // zero column, singular JᵀJ) still gets a finite, damped step of zero.
                a[(p, p)] += lambda * jtj[(i, i)].max(1e-9 * max_diag);
            }
            let step = a.cholesky().map(|c| c.solve(&b));
            let Some(step) = step else {
                lambda *= 10.0;
                continue;
            };
            let mut trial = u.clone();
            for (p, &i) in idx.iter().enumerate() {
                let (lo, hi) = scales[i].internal_bounds();
                trial[i] = (u[i] + step[p]).clamp(lo, hi);
            }
            let moved = (&trial - &u).amax();
            if moved == 0.0 {
                // Projection ate the whole step: nothing left to try in this direction.
                lambda *= 10.0;
                continue;
            }
            match eval(&trial).and_then(check_len) {
                Ok(tr) if ssr(&tr) < cost => {
                    accepted = Some((trial, tr, moved));
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        let Some((trial, tr, moved)) = accepted else {
            stop = Stop::NoImprovingStep;
            break;
        };
        let new_cost = ssr(&tr);
        let relative_drop = (cost - new_cost) / cost.max(f64::MIN_POSITIVE);
        // The decrease the linearised model promised for the step taken, ‖r + J·d‖² against ‖r‖².
        // A small actual decrease ends the fit only when this is small too (MINPACK's test): on a
        // non-smooth objective a heavily damped step can gain little where the model still
        // points a long way downhill.
        let d = &trial - &u;
        let predicted_drop =
            -(2.0 * grad.dot(&d) + d.dot(&(&jtj * &d))) / cost.max(f64::MIN_POSITIVE);
        u = trial;
        r = tr;
        cost = new_cost;
        lambda = (lambda / 10.0).max(1e-12);
        jac = jacobian(&eval, &check_len, &u, &r, &scales, options)?;
        if (relative_drop < options.ftol && predicted_drop < options.ftol) || cost == 0.0 {
            stop = Stop::SsrConverged;
            break;
        }
        // Likewise a short step: after rejected trials the damping makes steps short even where
        // the model still predicts a real gain.
        if moved < options.xtol && predicted_drop < options.ftol {
            stop = Stop::StepConverged;
            break;
        }
    }
    let x = to_x(&u);
    let at_bound = (0..n)
        .map(|i| {
            let (lo, hi) = scales[i].internal_bounds();
            // Internal coordinates run over [0, 1] on a bounded parameter: the margin is a share
            // of its range; on an unbounded side it is never reached.
            let margin = if scales[i].bounded() { AT_BOUND } else { 0.0 };
            if u[i] <= lo + margin {
                -1
            } else if u[i] >= hi - margin {
                1
            } else {
                0
            }
        })
        .collect();
    let jtj = jac.transpose() * &jac;
    let largest_diagonal = (0..n).map(|i| jtj[(i, i)]).fold(0.0, f64::max);
    let identified: Vec<bool> = (0..n)
        .map(|i| jtj[(i, i)] > SINGULAR_RCOND * largest_diagonal)
        .collect();
    let kept: Vec<usize> = (0..n).filter(|&i| identified[i]).collect();
    let k = kept.len();
    let jtj_kept = DMatrix::from_fn(k, k, |p, q| jtj[(kept[p], kept[q])]);
    let (emin, emax) = SymmetricEigen::new(jtj_kept.clone())
        .eigenvalues
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &e| {
            (lo.min(e), hi.max(e.abs()))
        });
    let singular = k == 0 || !(emax > 0.0) || emin <= SINGULAR_RCOND * emax;
    let condition_number = if singular { f64::INFINITY } else { emax / emin };
    let residual_variance = (m > k).then(|| cost / (m - k) as f64);
    let mut standard_errors = vec![None; n];
    if let (Some(s2), false) = (residual_variance, singular) {
        if let Some(inv) = jtj_kept.try_inverse() {
            for (p, &i) in kept.iter().enumerate() {
                standard_errors[i] = Some((inv[(p, p)].max(0.0) * s2).sqrt() * scales[i].dx_du());
            }
        }
    }
    Ok(Fit {
        x,
        residuals: r,
        start_ssr,
        ssr: cost,
        iterations,
        evaluations: evaluations.into_inner(),
        stop,
        at_bound,
        identified,
        standard_errors,
        condition_number,
        residual_variance,
    })
}

/// Forward-difference Jacobian in the internal coordinates, its columns evaluated in parallel.
/// The step goes inward from a bound (backward at the upper one), so every point evaluated lies
/// in the box; where the forward point fails, the backward one is tried.
fn jacobian<E, C>(
    eval: &E,
    check_len: &C,
    u: &DVector<f64>,
    r: &[f64],
    scales: &[Scale],
    options: &Options,
) -> Result<DMatrix<f64>, LmError>
where
    E: Fn(&DVector<f64>) -> Result<Vec<f64>, String> + Sync,
    C: Fn(Vec<f64>) -> Result<Vec<f64>, String> + Sync,
{
    let n = u.len();
    let m = r.len();
    let columns: Vec<Result<Vec<f64>, LmError>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let s = &scales[i];
            let h = if s.bounded() {
                options.fd_step_of_range
            } else {
                options.fd_step_unbounded * u[i].abs().max(1.0)
            };
            let (lo, hi) = s.internal_bounds();
            let first = if u[i] + h <= hi { h } else { -h };
            let mut last_error = String::new();
            for dh in [first, -first] {
                let x = u[i] + dh;
                if x < lo || x > hi {
                    continue;
                }
                let mut p = u.clone();
                p[i] = x;
                match eval(&p).and_then(check_len) {
                    Ok(rp) => return Ok(rp.iter().zip(r).map(|(a, b)| (a - b) / dh).collect()),
                    Err(e) => last_error = e,
                }
            }
            Err(LmError::Residual(format!(
                "the finite difference of parameter {i} failed: {last_error}"
            )))
        })
        .collect();
    let mut jac = DMatrix::<f64>::zeros(m, n);
    for (i, col) in columns.into_iter().enumerate() {
        for (row, v) in col?.into_iter().enumerate() {
            jac[(row, i)] = v;
        }
    }
    Ok(jac)
}

#[cfg(test)]
mod tests {
    use super::*;

    const INF: f64 = f64::INFINITY;

    fn fit(
        f: impl Fn(&[f64]) -> Result<Vec<f64>, String> + Sync,
        start: &[f64],
        lo: &[f64],
        hi: &[f64],
    ) -> Fit {
        minimize(f, start, lo, hi, &Options::default(), |_| {}).expect("fits")
    }

    /// y = a + b·t through points whose least-squares line is known in closed form.
    #[test]
    fn linear_least_squares_matches_the_normal_equations() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [1.0, 2.9, 5.2, 7.1, 8.8];
        // Closed form: b = Σ(t−t̄)(y−ȳ)/Σ(t−t̄)², a = ȳ − b·t̄.
        let (tm, ym) = (2.0, y.iter().sum::<f64>() / 5.0);
        let b: f64 = t
            .iter()
            .zip(&y)
            .map(|(t, y)| (t - tm) * (y - ym))
            .sum::<f64>()
            / 10.0;
        let a = ym - b * tm;
        let f = |p: &[f64]| Ok(t.iter().zip(&y).map(|(t, y)| p[0] + p[1] * t - y).collect());
        let out = fit(f, &[0.0, 0.0], &[-INF, -INF], &[INF, INF]);
        assert!(
            (out.x[0] - a).abs() < 1e-7 && (out.x[1] - b).abs() < 1e-7,
            "{:?} against {a}, {b}",
            out.x
        );
        // Standard errors of a straight-line fit: s²·Σt²/(n·Sxx) and s²/Sxx.
        let s2 = out.ssr / 3.0;
        let se: Vec<f64> = out
            .standard_errors
            .iter()
            .map(|s| s.expect("determined"))
            .collect();
        assert!(
            (se[0] - (s2 * 30.0 / (5.0 * 10.0)).sqrt()).abs() < 1e-6,
            "{se:?}"
        );
        assert!((se[1] - (s2 / 10.0).sqrt()).abs() < 1e-6, "{se:?}");
        assert!(out.condition_number.is_finite() && out.condition_number > 1.0);
        assert_eq!(out.at_bound, vec![0, 0]);
    }

    #[test]
    fn rosenbrock_reaches_its_minimum() {
        // r = (10·(y − x²), 1 − x): minimum 0 at (1, 1), through the curved valley.
        let f = |p: &[f64]| Ok(vec![10.0 * (p[1] - p[0] * p[0]), 1.0 - p[0]]);
        let out = fit(f, &[-1.2, 1.0], &[-INF, -INF], &[INF, INF]);
        assert!(
            (out.x[0] - 1.0).abs() < 1e-5 && (out.x[1] - 1.0).abs() < 1e-5,
            "{:?} after {} iterations",
            out.x,
            out.iterations
        );
        assert!(out.ssr < 1e-10);
        // m = n: no residual variance, so no standard errors.
        assert!(out.standard_errors.iter().all(Option::is_none));
    }

    #[test]
    fn exponential_fit_recovers_its_parameters() {
        // y = A·e^(−k·t) sampled exactly, A = 2.5, k = 0.7.
        let t: Vec<f64> = (0..20).map(|i| i as f64 * 0.25).collect();
        let y: Vec<f64> = t.iter().map(|t| 2.5 * (-0.7 * t).exp()).collect();
        let f = |p: &[f64]| {
            Ok(t.iter()
                .zip(&y)
                .map(|(t, y)| p[0] * (-p[1] * t).exp() - y)
                .collect())
        };
        let out = fit(f, &[1.0, 0.1], &[0.0, 0.0], &[10.0, 5.0]);
        assert!(
            (out.x[0] - 2.5).abs() < 1e-6 && (out.x[1] - 0.7).abs() < 1e-6,
            "{:?}",
            out.x
        );
        assert_eq!(out.at_bound, vec![0, 0]);
    }

    #[test]
    fn a_bound_holds_and_is_reported() {
        // Unconstrained minimum at x = 3, y = −1; the box allows x ≤ 2 and y ≥ 0.
        let f = |p: &[f64]| Ok(vec![p[0] - 3.0, p[1] + 1.0, 0.5 * (p[0] + p[1]) - 1.0]);
        let out = fit(f, &[0.5, 0.5], &[0.0, 0.0], &[2.0, 2.0]);
        assert_eq!(out.x, vec![2.0, 0.0]);
        assert_eq!(out.at_bound, vec![1, -1]);
        // One free direction is never found where both are held: the SSR is that of the corner.
        assert!((out.ssr - (1.0 + 1.0 + 0.0)).abs() < 1e-12, "{}", out.ssr);
        // A minimum a hair inside the bound (1e-6 of the range of 2) counts as at it; one 0.5 %
        // inside does not.
        for (minimum, expected) in [(2.0 - 2e-6, 1), (2.0 - 1e-2, 0), (2e-6, -1)] {
            let out = fit(|p: &[f64]| Ok(vec![p[0] - minimum]), &[0.5], &[0.0], &[2.0]);
            assert!(
                (out.x[0] - minimum).abs() < 1e-7,
                "{:?} for {minimum}",
                out.x
            );
            assert_eq!(out.at_bound, vec![expected], "minimum at {minimum}");
        }
    }

    #[test]
    fn a_bound_on_one_parameter_leaves_the_other_free() {
        // Minimum at (3, 1) outside x ≤ 2; the best y for x = 2 is 1 as well (separable).
        let f = |p: &[f64]| Ok(vec![p[0] - 3.0, p[1] - 1.0, 2.0 * (p[1] - 1.0)]);
        let out = fit(f, &[0.0, 0.0], &[-5.0, -5.0], &[2.0, 5.0]);
        assert_eq!(out.at_bound, vec![1, 0]);
        assert!((out.x[1] - 1.0).abs() < 1e-7, "{:?}", out.x);
    }

    #[test]
    fn singular_jacobian_gives_no_standard_errors() {
        // Only a + b is determined: JᵀJ is singular everywhere.
        let f = |p: &[f64]| {
            Ok(vec![
                p[0] + p[1] - 2.0,
                2.0 * (p[0] + p[1]) - 4.1,
                p[0] + p[1] - 1.9,
            ])
        };
        let out = fit(f, &[0.0, 0.0], &[-INF, -INF], &[INF, INF]);
        assert!(
            (out.x[0] + out.x[1] - 12.1 / 6.0).abs() < 1e-6,
            "{:?}",
            out.x
        );
        assert!(out.condition_number.is_infinite());
        assert!(
            out.standard_errors.iter().all(Option::is_none),
            "{:?}",
            out.standard_errors
        );
        assert_eq!(
            out.identified,
            vec![true, true],
            "each moves the residuals; only their sum is determined"
        );
        // And a parameter with no effect at all (a zero column) does not stall the other.
        let g = |p: &[f64]| Ok(vec![p[0] - 1.0, 2.0 * (p[0] - 1.0)]);
        let out = fit(g, &[0.0, 0.3], &[-INF, -INF], &[INF, INF]);
        assert!(
            (out.x[0] - 1.0).abs() < 1e-7 && out.x[1] == 0.3,
            "{:?}",
            out.x
        );
        assert_eq!(out.identified, vec![true, false]);
        // Fitted exactly (s² ≈ 0): the identified parameter's standard error ≈ 0, the other's none.
        assert!(
            out.standard_errors[0].is_some_and(|e| e < 1e-6) && out.standard_errors[1].is_none(),
            "{:?}",
            out.standard_errors
        );
    }

    #[test]
    fn a_parameter_no_residual_depends_on_leaves_the_others_errors_as_without_it() {
        // The straight line of the first test, with a third parameter that nothing depends on.
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [1.0, 2.9, 5.2, 7.1, 8.8];
        let line = |p: &[f64]| Ok(t.iter().zip(&y).map(|(t, y)| p[0] + p[1] * t - y).collect());
        let with_idle = |p: &[f64]| line(&p[..2]);
        let two = fit(line, &[0.0, 0.0], &[-INF, -INF], &[INF, INF]);
        let three = fit(
            with_idle,
            &[0.0, 0.0, 0.7],
            &[-INF, -INF, 0.0],
            &[INF, INF, 1.0],
        );
        assert_eq!(three.identified, vec![true, true, false]);
        assert_eq!(three.x[2], 0.7, "an idle parameter keeps its start");
        for i in 0..2 {
            let (a, b) = (
                two.standard_errors[i].unwrap(),
                three.standard_errors[i].unwrap(),
            );
            assert!(
                (a - b).abs() < 1e-9 * a.max(1.0),
                "parameter {i}: {a} against {b}"
            );
        }
        assert_eq!(three.standard_errors[2], None);
        assert!(
            (two.condition_number - three.condition_number).abs() < 1e-6 * two.condition_number
        );
        let (s2_two, s2_three) = (
            two.residual_variance.unwrap(),
            three.residual_variance.unwrap(),
        );
        assert!(
            (s2_two - s2_three).abs() < 1e-9 * s2_two,
            "s² over the identified parameters: {s2_two} against {s2_three}"
        );
    }

    #[test]
    fn bad_setups_and_failing_residuals_are_errors() {
        let f = |p: &[f64]| Ok(vec![p[0]]);
        let run = |start: &[f64], lo: &[f64], hi: &[f64]| {
            minimize(f, start, lo, hi, &Options::default(), |_| {})
        };
        assert!(matches!(
            run(&[0.5], &[1.0], &[0.0]),
            Err(LmError::Setup(_))
        ));
        assert!(matches!(
            run(&[2.0], &[0.0], &[1.0]),
            Err(LmError::Setup(_))
        ));
        assert!(matches!(
            run(&[f64::NAN], &[0.0], &[1.0]),
            Err(LmError::Setup(_))
        ));
        assert!(matches!(run(&[], &[], &[]), Err(LmError::Setup(_))));
        let failing = |_: &[f64]| Err::<Vec<f64>, _>("no".to_string());
        assert!(matches!(
            minimize(failing, &[0.5], &[0.0], &[1.0], &Options::default(), |_| {}),
            Err(LmError::Residual(_))
        ));
        // A trial point that fails is a rejected step, not an error: the region x > 0.6 fails.
        let walled = |p: &[f64]| {
            if p[0] > 0.6 {
                Err("outside".to_string())
            } else {
                Ok(vec![p[0] - 1.0])
            }
        };
        let out =
            minimize(walled, &[0.0], &[0.0], &[1.0], &Options::default(), |_| {}).expect("fits");
        assert!(out.x[0] <= 0.6 && out.x[0] > 0.5, "{:?}", out.x);
    }
}
