//! Calibration of the simulator to road figures: nonlinear least squares (Levenberg–Marquardt,
//! [`lm`]) on relative residuals (simulated − target)/target of the paper's Table 3 figures, over
//! a chosen set of [`SimParams`] fields addressed by dotted path (`brake.front_gain_nm_per_pa`).
//!
//! A parameter is set generically: the parameter set is serialised to a TOML value, the path is
//! set there, and the value is read back and validated, so any real-valued field of any section
//! can be fitted without a list of fields here.
//!
//! A fit file may ask for a global [`search`] first, whose best point the local fit starts from.

pub mod lm;
pub mod search;
pub mod targets;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::analysis::compare::ConditionFigures;
use crate::error::{Error, Result};
use crate::metrics::figure::PAPER_KEYS;
use crate::metrics_config::MetricsConfig;
use crate::sim::{self, Rig, Scenario, SimParams};
use crate::text::first_repeat;
pub use targets::{Target, Targets};

/// A fitted parameter: its dotted path and bounds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamSpec {
    /// Dotted path of a [`SimParams`] field, e.g. `brake.front_gain_nm_per_pa`.
    pub path: String,
    /// Lower bound, in the field's unit.
    pub min: f64,
    /// Upper bound, in the field's unit.
    pub max: f64,
}

/// The parameters fitted when the fit file names none: the brake gains (the deceleration the
/// pedal can ask for), the ABS's dump and rebuild slip thresholds (how deep into the slip curve
/// the controller lets a wheel go before it dumps, and how far it must recover before pressure
/// is rebuilt: together the adhesion used and the slip figures) and its low-μ slip window (how
/// much narrower that is on a slippery surface), the wheel-pressure build and dump time
/// constants (how fast each ABS cycle moves the pressure), the brake system's response delay
/// (the time at the initial speed before the brakes act), the split-μ yaw-moment build-up (how
/// fast the high side may follow above the low side), the surfaces' peak friction and the slip
/// stiffness (where on the slip axis the peak lies). Twelve, fewer than the 15 figures of
/// Table 3. The rebuild pulse times are left out on purpose: the ABS runs every 1 ms, so a
/// pulse length acts in whole milliseconds and its finite difference would be zero or a jump.
pub fn default_parameters() -> Vec<ParamSpec> {
    let p = |path: &str, min: f64, max: f64| ParamSpec {
        path: path.into(),
        min,
        max,
    };
    vec![
        // Per wheel: 1e-4 brakes the front axle to about 0.3 g at 10 MPa, 1e-3 to about 3 g.
        p("brake.front_gain_nm_per_pa", 1.0e-4, 1.0e-3),
        p("brake.rear_gain_nm_per_pa", 2.0e-5, 4.0e-4),
        // The rebuild slip may not exceed the dump slip: the two ranges meet at 0.12, so any pair
        // inside the bounds is a valid parameter file (and both defaults lie inside).
        p("abs.slip_dump_ratio", 0.12, 0.40),
        p("abs.slip_rebuild_max_ratio", 0.03, 0.12),
        // The low-μ window: from a third of the slip window to all of it (off, the default).
        p("abs.low_mu_slip_scale", 0.3, 1.0),
        // Wheel-cylinder build and dump time constants: 5 ms (a fast valve) to 100 ms.
        p("brake.build_time_constant_s", 0.005, 0.1),
        p("brake.dump_time_constant_s", 0.005, 0.1),
        // Up to 0.4 s: a hydraulic system responds within a few tenths of a second (UN R13,
        // Annex 6, allows a compressed-air system 0.6 s to 75 % of its cylinder pressure).
        p("brake.response_delay_s", 0.0, 0.4),
        // The high side's allowance above the low side on split μ: one pulse every 8 ms (half
        // the free build rate) to one a second.
        p("abs.yaw_build_pulse_period_s", 0.008, 1.0),
        p("surface.high_mu", 0.4, 1.2),
        // low_mu ≤ high_mu is a rule of the parameter file: the bounds keep it.
        p("surface.low_mu", 0.1, 0.4),
        // 5 to 33 times the nominal load (the tyre check allows 1–100).
        p("tire.kx_n_per_unit_slip", 30_000.0, 200_000.0),
    ]
}

/// Weights of the figures' residuals: time, distance and MFDD in full, adhesion utilisation and
/// the slip figures half (they depend on the slip estimate and μ, which the paper measured less
/// directly than speed and distance).
pub fn default_weights() -> BTreeMap<&'static str, f64> {
    PAPER_KEYS
        .iter()
        .map(|&f| {
            (
                f,
                if matches!(f, "braking_time_s" | "braking_distance_m" | "mfdd_mps2") {
                    1.0
                } else {
                    0.5
                },
            )
        })
        .collect()
}

/// A residual above this (relative) is listed as a target not reached.
pub const NOT_REACHED: f64 = 0.10;

/// The fit file (`--fit FIT.toml`).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct FitFile {
    start: Option<PathBuf>,
    max_iterations: Option<i64>,
    #[serde(default)]
    parameters: BTreeMap<String, Bounds>,
    #[serde(default)]
    weights: BTreeMap<String, f64>,
    search: Option<SearchFile>,
}

/// `[search]` of a fit file.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct SearchFile {
    evaluations: i64,
    batch: Option<i64>,
    seed: Option<i64>,
}

/// Candidates per round of the search when the fit file does not say: six for each of two
/// cores, and few enough that the step size adapts every few seconds.
pub const SEARCH_BATCH: usize = 12;

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct Bounds {
    min: f64,
    max: f64,
}

/// What to fit and how.
#[derive(Debug, Clone)]
pub struct FitSpec {
    /// The parameter set the fit starts from; every field not fitted keeps its value.
    pub start: SimParams,
    /// Where the start came from (a file, or the defaults).
    pub start_label: String,
    /// The fields fitted, with their bounds.
    pub parameters: Vec<ParamSpec>,
    /// Weight of each figure's squared residual; a figure of weight 0 (or none) is not fitted.
    pub weights: BTreeMap<&'static str, f64>,
    /// Most LM iterations (1 to 10 000 in a fit file).
    pub max_iterations: usize,
    /// The global search before the local fit, if any.
    pub search: Option<search::SearchOptions>,
}

/// The default iteration limit: enough for the default parameters to settle from the
/// defaults (the paper's truck: about 10), with room.
pub const MAX_ITERATIONS: usize = 30;

impl FitSpec {
    /// The fit when the fit file says nothing: from the default parameters, [`default_parameters`]
    /// with [`default_weights`], at most [`MAX_ITERATIONS`].
    pub fn defaults() -> FitSpec {
        FitSpec {
            start: SimParams::default(),
            start_label: "the default parameters".into(),
            parameters: default_parameters(),
            weights: default_weights(),
            max_iterations: MAX_ITERATIONS,
            search: None,
        }
    }

    /// Read a fit file; every item is checked, and a wrong one is an error naming the file and
    /// the item. A `start` parameter file (relative to the fit file) is read by [`SimParams::load`].
    pub fn load(path: &Path) -> Result<FitSpec> {
        let label = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            Error::usage(&label, format!("cannot read the fit file: {e}")).caused_by(e)
        })?;
        let file: FitFile = toml::from_str(&text)
            .map_err(|e| Error::usage(&label, format!("not a valid fit file: {e}")))?;
        let mut spec = FitSpec::defaults();
        if let Some(start) = &file.start {
            let start = if start.is_relative() {
                path.parent().unwrap_or(Path::new(".")).join(start)
            } else {
                start.clone()
            };
            spec.start = SimParams::load(&start)?;
            spec.start_label = start.display().to_string();
        }
        if let Some(n) = file.max_iterations {
            if !(1..=10_000).contains(&n) {
                return Err(Error::usage(
                    &label,
                    format!("max_iterations = {n}: must be 1 to 10000"),
                ));
            }
            spec.max_iterations = n as usize;
        }
        if let Some(sf) = file.search {
            let within = |what: &str, n: i64, lo: i64, hi: i64| {
                if (lo..=hi).contains(&n) {
                    Ok(n)
                } else {
                    Err(Error::usage(
                        &label,
                        format!("[search] {what} = {n}: must be {lo} to {hi}"),
                    ))
                }
            };
            spec.search = Some(search::SearchOptions {
                evaluations: within("evaluations", sf.evaluations, 1, 1_000_000)? as usize,
                batch: within("batch", sf.batch.unwrap_or(SEARCH_BATCH as i64), 1, 10_000)?
                    as usize,
                seed: within("seed", sf.seed.unwrap_or(1), 0, i64::MAX)? as u64,
            });
        }
        for (name, &w) in &file.weights {
            let figure = PAPER_KEYS
                .iter()
                .copied()
                .find(|f| f == name)
                .ok_or_else(|| {
                    Error::usage(
                        &label,
                        format!(
                            "[weights] {name}: not a figure; weights are for {}",
                            PAPER_KEYS.join(", ")
                        ),
                    )
                })?;
            if !(w.is_finite() && w >= 0.0) {
                return Err(Error::usage(
                    &label,
                    format!("[weights] {name} = {w}: must be a finite number ≥ 0"),
                ));
            }
            spec.weights.insert(figure, w);
        }
        if !file.parameters.is_empty() {
            spec.parameters = file
                .parameters
                .iter()
                .map(|(path, b)| ParamSpec {
                    path: path.clone(),
                    min: b.min,
                    max: b.max,
                })
                .collect();
        }
        spec.check(&label)?;
        Ok(spec)
    }

    /// Every parameter exists, is a real number, and has finite bounds min < max around its
    /// start value. `label`: the file the parameters come from, for the message.
    pub fn check(&self, label: &str) -> Result<()> {
        let value = to_value(&self.start)?;
        for p in &self.parameters {
            let start = get_path(&value, &p.path)
                .map_err(|m| Error::usage(label, format!("[parameters] {}: {m}", p.path)))?;
            if !(p.min.is_finite() && p.max.is_finite()) {
                return Err(Error::usage(
                    label,
                    format!(
                        "[parameters] {}: bounds {} .. {} must be finite numbers",
                        p.path, p.min, p.max
                    ),
                ));
            }
            if p.min >= p.max {
                return Err(Error::usage(
                    label,
                    format!(
                        "[parameters] {}: min = {} must be below max = {}",
                        p.path, p.min, p.max
                    ),
                ));
            }
            if !(p.min..=p.max).contains(&start) {
                return Err(Error::usage(
                    label,
                    format!(
                        "[parameters] {}: the start value {start} (from {}) is outside [{}, {}]",
                        p.path, self.start_label, p.min, p.max
                    ),
                ));
            }
        }
        let paths: Vec<&str> = self.parameters.iter().map(|p| p.path.as_str()).collect();
        if let Some((i, path)) = first_repeat(&paths) {
            return Err(Error::usage(
                label,
                format!("[parameters] {path}: named twice (entry {})", i + 1),
            ));
        }
        Ok(())
    }
}

fn to_value(p: &SimParams) -> Result<toml::Value> {
    toml::Value::try_from(p).map_err(|e| {
        Error::usage("parameters", format!("cannot be represented as TOML: {e}")).caused_by(e)
    })
}

fn walk<'a>(value: &'a toml::Value, path: &str) -> std::result::Result<&'a toml::Value, String> {
    let mut at = value;
    for (depth, key) in path.split('.').enumerate() {
        at = at.as_table().and_then(|t| t.get(key)).ok_or_else(|| {
            let known = at
                .as_table()
                .map(|t| t.keys().cloned().collect::<Vec<_>>().join(", "))
                .unwrap_or_default();
            if depth == 0 {
                format!("no such parameter: no section `{key}` (sections: {known})")
            } else {
                format!("no such parameter: no field `{key}` there")
            }
        })?;
    }
    Ok(at)
}

/// The real number at a dotted path of a parameter set serialised as TOML.
pub fn get_path(value: &toml::Value, path: &str) -> std::result::Result<f64, String> {
    match walk(value, path)? {
        toml::Value::Float(x) => Ok(*x),
        toml::Value::Integer(_) => {
            Err("an integer field; only real-valued fields can be fitted".into())
        }
        other => {
            let kind = other.type_str();
            let article = if kind.starts_with(['a', 'e', 'i', 'o', 'u']) {
                "an"
            } else {
                "a"
            };
            Err(format!(
                "not a number but {article} {kind}; only real-valued fields can be fitted"
            ))
        }
    }
}

fn set_path(value: &mut toml::Value, path: &str, x: f64) -> std::result::Result<(), String> {
    let mut at = value;
    let keys: Vec<&str> = path.split('.').collect();
    for key in &keys[..keys.len() - 1] {
        at = at
            .as_table_mut()
            .and_then(|t| t.get_mut(*key))
            .ok_or_else(|| format!("{path}: no such parameter"))?;
    }
    let slot = at
        .as_table_mut()
        .and_then(|t| t.get_mut(keys[keys.len() - 1]))
        .ok_or_else(|| format!("{path}: no such parameter"))?;
    *slot = toml::Value::Float(x);
    Ok(())
}

/// `base` with each parameter set to its value, validated.
pub fn apply(
    base: &toml::Value,
    parameters: &[ParamSpec],
    x: &[f64],
) -> std::result::Result<SimParams, String> {
    let mut value = base.clone();
    for (p, &v) in parameters.iter().zip(x) {
        set_path(&mut value, &p.path, v)?;
    }
    let params: SimParams = value
        .try_into()
        .map_err(|e: toml::de::Error| e.to_string())?;
    params.validate()?;
    Ok(params)
}

/// How a condition's simulated figures are taken: the mean over this many stops whose pedal
/// apply time is spread evenly over ±[`PEDAL_RAMP_SPREAD`] of the scenario's (as repeated real
/// stops scatter). One stop's figures move by a few per cent, in steps, with the phase of its
/// ABS cycles (a high-μ stop's MFDD moved 5 % between μ 0.70 and 0.7001), so a single stop is a
/// jagged objective whose finite differences point anywhere; over four repeats the jumps
/// average out, and the fit converges on the trend.
pub const REPEATS: usize = 4;
/// The relative spread of the pedal apply time over the repeats.
pub const PEDAL_RAMP_SPREAD: f64 = 0.06;

/// The road figures the simulator gives for a condition, measured as `demo` measures them: the
/// mean over [`REPEATS`] stops (a figure missing from any repeat is missing).
pub fn simulate_figures(
    params: &SimParams,
    target: &Target,
    rate_hz: f64,
) -> std::result::Result<ConditionFigures, String> {
    let base = Scenario {
        rig: Rig::Road,
        surface: target.surface,
        rate_hz,
        ..Scenario::default()
    };
    mean_figures(params, &base, target.condition)
}

/// The figures of `base`'s stop as the mean over [`REPEATS`] stops whose pedal apply time is
/// spread over ±[`PEDAL_RAMP_SPREAD`] (a figure missing from any repeat is missing). `what`
/// names the stop in a message.
pub fn mean_figures(
    params: &SimParams,
    base: &Scenario,
    what: &str,
) -> std::result::Result<ConditionFigures, String> {
    let mut sum: Option<ConditionFigures> = None;
    for i in 0..REPEATS {
        // Evenly from −spread to +spread.
        let offset = if REPEATS > 1 {
            -1.0 + 2.0 * i as f64 / (REPEATS - 1) as f64
        } else {
            0.0
        };
        let sc = Scenario {
            pedal_ramp_s: base.pedal_ramp_s * (1.0 + PEDAL_RAMP_SPREAD * offset),
            ..base.clone()
        };
        let outcome = sim::simulate(params, &sc)?;
        let stops = crate::metrics::compute(&outcome.run, &MetricsConfig::default())
            .map_err(|e| e.to_string())?;
        let stop = stops
            .first()
            .ok_or_else(|| format!("the simulated {what} stop has no stop"))?;
        let figures = ConditionFigures::from_stop(stop);
        sum = Some(match sum {
            None => figures,
            Some(mut acc) => {
                for (key, value) in acc.values.iter_mut() {
                    *value = value
                        .zip(figures.values.get(key).copied().flatten())
                        .map(|(a, b)| a + b);
                }
                acc
            }
        });
    }
    let mut mean = sum.ok_or("no repeats")?;
    for value in mean.values.values_mut() {
        *value = value.map(|v| v / REPEATS as f64);
    }
    Ok(mean)
}

/// The residuals fitted: (simulated − target)/|target|, figure by figure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FigureRow {
    /// The road condition: high, split or low.
    pub condition: &'static str,
    /// The figure's key (a column of Table 3).
    pub figure: &'static str,
    /// The target value, in the figure's unit.
    pub target: f64,
    /// The weight of its squared residual.
    pub weight: f64,
    /// Simulated with the start parameters; `None` when the simulated stop gives no such figure.
    pub start: Option<f64>,
    /// Simulated with the fitted parameters; `None` when the simulated stop gives no such figure.
    pub fitted: Option<f64>,
    /// (fitted − target)/|target|.
    pub residual: Option<f64>,
}

/// One fitted parameter: start, fitted value, standard error and bounds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamRow {
    /// Its dotted path.
    pub path: String,
    /// Its start value, in the field's unit.
    pub start: f64,
    /// Its fitted value.
    pub fitted: f64,
    /// Standard error of the fitted value, in the field's unit; `None` when not identified or not
    /// determined.
    pub standard_error: Option<f64>,
    /// Whether any fitted figure moves with it (see [`lm::Fit::identified`]).
    pub identified: bool,
    /// Its lower bound.
    pub min: f64,
    /// Its upper bound.
    pub max: f64,
    /// "min", "max" or none.
    pub at_bound: Option<&'static str>,
}

/// What the global search did.
#[derive(Debug, Clone, Serialize)]
pub struct SearchReport {
    /// Candidates evaluated (each simulates [`REPEATS`] stops per target condition).
    pub evaluations: usize,
    /// Candidates per round.
    pub batch: usize,
    /// The generator's seed.
    pub seed: u64,
    /// Rounds that improved on the best point so far.
    pub improvements: usize,
    /// Σ wᵢ·rᵢ² at the start.
    pub weighted_ssr_start: f64,
    /// Σ wᵢ·rᵢ² at the search's best point, where the local fit starts.
    pub weighted_ssr: f64,
}

/// Everything a fit report says.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The target files, as given.
    pub targets: Vec<String>,
    /// Where the start parameters came from (a file, or the defaults).
    pub start: String,
    /// Every residual fitted, condition by condition, figure by figure.
    pub figures: Vec<FigureRow>,
    /// Every fitted parameter, in the fit spec's order.
    pub parameters: Vec<ParamRow>,
    /// Residuals (m) and parameters (n).
    pub residual_count: usize,
    /// Parameters fitted (n).
    pub parameter_count: usize,
    /// Σ wᵢ·rᵢ² at the start.
    pub weighted_ssr_start: f64,
    /// Σ wᵢ·rᵢ² at the fit.
    pub weighted_ssr: f64,
    /// s² = weighted SSR/(m − k), k the identified parameters, when m > k.
    pub residual_variance: Option<f64>,
    /// Of the identified parameters' JᵀJ, scaled to their bound ranges; `null` when singular.
    pub condition_number: Option<f64>,
    /// The global search before the local fit, if the fit file asked for one.
    pub search: Option<SearchReport>,
    /// LM iterations run.
    pub iterations: usize,
    /// Residual evaluations; each simulates [`REPEATS`] stops per target condition.
    pub evaluations: usize,
    /// Why the fit ended, in words ([`lm::Stop::describe`]).
    pub stop: &'static str,
    /// Wall-clock time of the fit, s.
    pub wall_time_s: f64,
    /// Output rate of the simulated stops, Hz.
    pub rate_hz: f64,
    /// The fitted parameter set (not serialised: [`params_file`] writes it).
    #[serde(skip)]
    pub fitted: SimParams,
}

impl Report {
    /// Figures whose residual exceeds [`NOT_REACHED`] (or that the fitted set does not produce).
    pub fn not_reached(&self) -> Vec<&FigureRow> {
        self.figures
            .iter()
            .filter(|r| r.weight > 0.0 && r.residual.is_none_or(|v| v.abs() > NOT_REACHED))
            .collect()
    }
}

/// Fit `spec`'s parameters to `targets`. `on_iteration` sees each LM iteration (progress).
pub fn calibrate(
    spec: &FitSpec,
    targets: &Targets,
    rate_hz: f64,
    on_search: impl FnMut(usize, f64),
    on_iteration: impl FnMut(lm::Iteration),
) -> Result<Report> {
    let started = std::time::Instant::now();
    let base = to_value(&spec.start)?;
    let value_of = |p: &ParamSpec| get_path(&base, &p.path).map_err(|m| Error::usage(&p.path, m));
    let x0: Vec<f64> = spec
        .parameters
        .iter()
        .map(value_of)
        .collect::<Result<_>>()?;
    // The residuals, in a fixed order: condition by condition, figure by figure, weight > 0.
    let rows: Vec<(usize, &'static str, f64, f64)> = targets
        .targets
        .iter()
        .enumerate()
        .flat_map(|(i, t)| t.figures.iter().map(move |(&f, &v)| (i, f, v)))
        .filter_map(|(i, f, v)| {
            spec.weights
                .get(f)
                .copied()
                .filter(|&w| w > 0.0)
                .map(|w| (i, f, v, w))
        })
        .collect();
    if rows.is_empty() {
        return Err(Error::usage(
            targets.sources.join(", "),
            "no usable target: every figure given has weight 0",
        ));
    }
    let simulate_all = |params: &SimParams| -> std::result::Result<Vec<ConditionFigures>, String> {
        targets
            .targets
            .par_iter()
            .map(|t| simulate_figures(params, t, rate_hz))
            .collect()
    };
    let residuals = |x: &[f64]| -> std::result::Result<Vec<f64>, String> {
        let params = apply(&base, &spec.parameters, x)?;
        let sims = simulate_all(&params)?;
        rows.iter()
            .map(|&(i, f, target, w)| {
                let sim = sims[i].values.get(f).copied().flatten().ok_or_else(|| {
                    format!(
                        "the simulated {} stop gives no {f}",
                        targets.targets[i].condition
                    )
                })?;
                Ok(w.sqrt() * (sim - target) / target.abs())
            })
            .collect()
    };
    let lower: Vec<f64> = spec.parameters.iter().map(|p| p.min).collect();
    let upper: Vec<f64> = spec.parameters.iter().map(|p| p.max).collect();
    let options = lm::Options {
        max_iterations: spec.max_iterations,
        // The simulator's ABS switches valves at discrete slip and deceleration thresholds, so the
        // figures are piecewise constant at fine scale: a change of a parameter by 1e-6 of its
        // range may move no valve switch (a zero derivative) or just one (a jump). A step of 2 % of
        // the range spans many switching events, so the difference measures the trend of the
        // figure, not its staircase; it costs accuracy only where the figure curves within 2 %.
        fd_step_of_range: 0.02,
        // A step that lowers the SSR by less than this is within the scatter the ABS switching
        // leaves in the figures; more iterations would chase that noise.
        ftol: 1e-5,
        xtol: 1e-4,
        gtol: 1e-10,
        ..lm::Options::default()
    };
    let cannot_evaluate = |m: String| {
        Error::usage(
            &spec.start_label,
            format!("the simulation cannot be evaluated {m}"),
        )
    };
    // The global search, if asked for: the local fit starts where it ends.
    let (x_local, search) = match &spec.search {
        Some(options) => {
            let cost = |x: &[f64]| -> std::result::Result<f64, String> {
                Ok(residuals(x)?.iter().map(|r| r * r).sum())
            };
            let found = search::search(cost, &x0, &lower, &upper, options, on_search)
                .map_err(cannot_evaluate)?;
            let summary = SearchReport {
                evaluations: found.evaluations,
                batch: options.batch,
                seed: options.seed,
                improvements: found.improvements,
                weighted_ssr_start: found.start_cost,
                weighted_ssr: found.cost,
            };
            (found.x, Some(summary))
        }
        None => (x0.clone(), None),
    };
    let fit =
        lm::minimize(residuals, &x_local, &lower, &upper, &options, on_iteration).map_err(|e| {
            match e {
                lm::LmError::Setup(m) => Error::usage("calibrate", m),
                lm::LmError::Residual(m) => cannot_evaluate(m),
            }
        })?;
    let fitted =
        apply(&base, &spec.parameters, &fit.x).map_err(|m| Error::usage("calibrate", m))?;
    let start_sims = simulate_all(&spec.start).map_err(|m| Error::usage(&spec.start_label, m))?;
    let end_sims = simulate_all(&fitted).map_err(|m| Error::usage("calibrate", m))?;
    let figures = rows
        .iter()
        .map(|&(i, figure, target, weight)| {
            let fitted = end_sims[i].values.get(figure).copied().flatten();
            FigureRow {
                condition: targets.targets[i].condition,
                figure,
                target,
                weight,
                start: start_sims[i].values.get(figure).copied().flatten(),
                fitted,
                residual: fitted.map(|v| (v - target) / target.abs()),
            }
        })
        .collect();
    let parameters = spec
        .parameters
        .iter()
        .enumerate()
        .map(|(i, p)| ParamRow {
            path: p.path.clone(),
            start: x0[i],
            fitted: fit.x[i],
            standard_error: fit.standard_errors[i],
            identified: fit.identified[i],
            min: p.min,
            max: p.max,
            at_bound: match fit.at_bound[i] {
                -1 => Some("min"),
                1 => Some("max"),
                _ => None,
            },
        })
        .collect();
    Ok(Report {
        targets: targets.sources.clone(),
        start: spec.start_label.clone(),
        figures,
        parameters,
        residual_count: rows.len(),
        parameter_count: spec.parameters.len(),
        // The start's, not the point the local fit began at after a search.
        weighted_ssr_start: search
            .as_ref()
            .map_or(fit.start_ssr, |s| s.weighted_ssr_start),
        weighted_ssr: fit.ssr,
        residual_variance: fit.residual_variance,
        condition_number: fit
            .condition_number
            .is_finite()
            .then_some(fit.condition_number),
        search,
        iterations: fit.iterations,
        evaluations: fit.evaluations,
        stop: fit.stop.describe(),
        wall_time_s: started.elapsed().as_secs_f64(),
        rate_hz,
        fitted,
    })
}

/// The fitted parameter file: a comment header saying what it was fitted to, then every field.
pub fn params_file(report: &Report, report_name: &str) -> Result<String> {
    let body = toml::to_string(&report.fitted).map_err(|e| {
        Error::usage(
            "calibrate",
            format!("cannot write the parameters as TOML: {e}"),
        )
    })?;
    let names: Vec<&str> = report.parameters.iter().map(|p| p.path.as_str()).collect();
    let conditions: Vec<&str> = {
        let mut c: Vec<&str> = report.figures.iter().map(|r| r.condition).collect();
        c.dedup();
        c
    };
    Ok(format!(
        "# brakeval parameter file, fitted by `brakeval calibrate` to the road figures of {} (conditions {}),\n\
         # from {}: {} fitted ({}), weighted SSR {:.4} -> {:.4}{} in {} iterations.\n\
         # The fit report: {report_name}. Every other field is the start's.\n\n{body}",
        report.targets.join(", "),
        conditions.join(", "),
        report.start,
        names.len(),
        names.join(", "),
        report.weighted_ssr_start,
        report.weighted_ssr,
        report.search.as_ref().map_or(String::new(), |s| format!(
            " (a search of {} candidates, seed {}, then the local fit)",
            s.evaluations, s.seed
        )),
        report.iterations,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_are_addressed_by_path() {
        let v = to_value(&SimParams::default()).unwrap();
        assert_eq!(get_path(&v, "brake.front_gain_nm_per_pa"), Ok(3.3e-4));
        assert!(get_path(&v, "brake.no_such")
            .unwrap_err()
            .contains("no such parameter"));
        assert!(get_path(&v, "nosection.x")
            .unwrap_err()
            .contains("no section `nosection`"));
        assert!(get_path(&v, "abs.rear_select_low")
            .unwrap_err()
            .contains("not a number but a boolean"));
        assert!(get_path(&v, "bench.flywheels_kgm2")
            .unwrap_err()
            .contains("not a number but an array"));
        let specs = vec![ParamSpec {
            path: "tire.kx_n_per_unit_slip".into(),
            min: 1.0,
            max: 2e5,
        }];
        assert_eq!(
            apply(&v, &specs, &[90_000.0])
                .unwrap()
                .tire
                .kx_n_per_unit_slip,
            90_000.0
        );
        // The result is validated: a stiffness below the nominal load is refused.
        assert!(apply(&v, &specs, &[10.0])
            .unwrap_err()
            .contains("kx_n_per_unit_slip"));
    }

    #[test]
    fn the_default_subset_starts_inside_its_bounds() {
        let spec = FitSpec::defaults();
        assert_eq!(spec.check("defaults"), Ok(()));
        // No more parameters than Table 3 has figures (15).
        assert!(spec.parameters.len() <= 15);
    }
}
