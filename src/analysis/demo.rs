//! The paper's conditions, simulated, measured and compared: the analogues of its Tables 2, 3
//! and 4, the bench's three inertia modes against the road, and — with a UDDS schedule — the
//! FTP-75 wheel-torque comparison of its §4.1.

use crate::analysis::compare::{self, ConditionFigures, Difference};
use crate::analysis::judge::procedure::Procedure;
use crate::analysis::judge::{self, Assignment, JudgeOptions, Judgement};
use crate::analysis::traces::{self, DrumTrace, Series, StopTrace};
use crate::error::{Error, Result};
use crate::evaluate::Evaluated;
use crate::metrics_config::MetricsConfig;
use crate::sim::{self, InertiaMode, Rig, Scenario, SimParams, Surface};
use crate::units::mps_to_kmh;

/// One bench mode's stop on high μ against the road's.
#[derive(Debug, Clone)]
pub struct ModeRow {
    /// The bench's inertia mode.
    pub mode: InertiaMode,
    /// The mode's figures on high μ, filed under the mode's name.
    pub figures: ConditionFigures,
    /// Those figures against the road's high-μ stop.
    pub differences: Vec<Difference>,
    /// Largest gap between the front and rear drums' mean speeds during the stop, km/h.
    pub front_rear_gap_kmh: f64,
}

/// FTP-75 wheel-torque errors of one bench mode against the road, %.
#[derive(Debug, Clone)]
pub struct CycleRow {
    /// The bench's inertia mode.
    pub mode: InertiaMode,
    /// Over the first 50 s; NaN when it cannot be computed.
    pub first_50_s_pct: f64,
    /// Over the whole cycle; NaN when it cannot be computed.
    pub whole_cycle_pct: f64,
}

/// What the demo's plots show of one condition.
#[derive(Debug, Clone)]
pub struct ConditionTraces {
    /// The nominal bench stop (`em` mode).
    pub bench: StopTrace,
    /// The nominal road stop.
    pub road: StopTrace,
}

/// The paper's Tables 2 (bench), 3 (road) and 4 (their difference, %), as CSV.
pub const PAPER_TABLE2: &str = include_str!("paper/table2_bench.csv");
/// Table 3: the road figures.
pub const PAPER_TABLE3: &str = include_str!("paper/table3_road.csv");
/// Table 4: the printed |bench − road| differences, %.
pub const PAPER_TABLE4: &str = include_str!("paper/table4_difference_pct.csv");

/// The figures the paper's prediction is judged on, and the limit it is judged by, %.
pub const CHECKED_FIGURES: [&str; 3] = ["braking_time_s", "braking_distance_m", "mfdd_mps2"];
/// The largest |difference| from the paper at which a checked figure still holds, %.
pub const FIDELITY_LIMIT_PCT: f64 = 10.0;
/// The slip figures the prediction is judged on too, with their own limit: they rest on the
/// controller's cycle, which the paper's truck's ABS and the model's share only in kind.
pub const CHECKED_SLIP_FIGURES: [&str; 2] = ["slip_rms_pct", "slip_optimal_pct"];
/// The largest |difference| from the paper at which a slip figure still holds, %.
pub const SLIP_LIMIT_PCT: f64 = 25.0;

/// One figure of one condition against the paper: signed relative differences, %.
#[derive(Debug, Clone)]
pub struct PaperCheck {
    /// The condition: high, split or low.
    pub condition: String,
    /// The figure's key.
    pub figure: &'static str,
    /// Simulated road against Table 3.
    pub road_vs_table3_pct: Option<f64>,
    /// Simulated bench (`em`) against Table 2: the model's prediction, never fitted.
    pub bench_vs_table2_pct: Option<f64>,
    /// Simulated bench against simulated road, the analogue of Table 4 (signed here).
    pub bench_vs_road_pct: Option<f64>,
    /// Table 4's printed |difference|.
    pub table4_pct: Option<f64>,
    /// The paper's own bench against its road, Table 2 against Table 3 (signed).
    pub paper_bench_vs_road_pct: Option<f64>,
}

/// A value of a paper table in the layout of `table3_road.csv`.
pub fn paper_value(table: &str, condition: &str, figure: &str) -> Option<f64> {
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next()?.split(',').collect();
    let column = header.iter().position(|h| *h == figure)?;
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .find(|cells| cells.first() == Some(&condition))
        .and_then(|cells| cells.get(column)?.parse().ok())
}

fn signed_pct(value: Option<f64>, reference: Option<f64>) -> Option<f64> {
    match (value, reference) {
        (Some(v), Some(r)) if r != 0.0 => Some((v - r) / r.abs() * 100.0),
        _ => None,
    }
}

/// Each of `figures` of each condition against the paper's tables (a condition the paper gives
/// no value of a figure for, as split μ's slip, is left out).
pub fn paper_checks(
    road: &[ConditionFigures],
    bench: &[ConditionFigures],
    figures: &[&'static str],
) -> Vec<PaperCheck> {
    let mut checks = Vec::new();
    for r in road {
        let b = bench.iter().find(|b| b.condition == r.condition);
        for &figure in figures {
            let (table3, table2) = (
                paper_value(PAPER_TABLE3, &r.condition, figure),
                paper_value(PAPER_TABLE2, &r.condition, figure),
            );
            if table3.is_none() && table2.is_none() {
                continue;
            }
            let road_value = r.values.get(figure).copied().flatten();
            let bench_value = b.and_then(|b| b.values.get(figure).copied().flatten());
            checks.push(PaperCheck {
                condition: r.condition.clone(),
                figure,
                road_vs_table3_pct: signed_pct(road_value, table3),
                bench_vs_table2_pct: signed_pct(bench_value, table2),
                bench_vs_road_pct: signed_pct(bench_value, road_value),
                table4_pct: paper_value(PAPER_TABLE4, &r.condition, figure),
                paper_bench_vs_road_pct: signed_pct(table2, table3),
            });
        }
    }
    checks
}

/// The stretch of FTP-75 the paper compares wheel torque over, s.
pub const CYCLE_PLOT_S: (f64, f64) = (0.0, 50.0);

/// Everything the demo report shows.
#[derive(Debug, Clone)]
pub struct Demo {
    /// What the simulations were parameterised by, in words.
    pub parameters: String,
    /// The surfaces' peak adhesion coefficients (high, low) the runs used.
    pub surface_mu: (f64, f64),
    /// Simulated road figures per condition (the mean over the repeats).
    pub road: Vec<ConditionFigures>,
    /// Simulated bench figures (`em` mode) per condition.
    pub bench: Vec<ConditionFigures>,
    /// Bench against road, per condition and figure.
    pub differences: Vec<Difference>,
    /// Each inertia mode on high μ against the road.
    pub modes: Vec<ModeRow>,
    /// The FTP-75 wheel-torque errors per mode; `None` without a UDDS schedule.
    pub cycle: Option<Vec<CycleRow>>,
    /// The warnings of the `em` bench stops, per condition (e.g. a clamped placement angle).
    pub warnings: Vec<String>,
    /// The nominal stops' traces, per condition.
    pub traces: Vec<ConditionTraces>,
    /// The high-μ stop's drum speeds under each inertia mode.
    pub drums: Vec<DrumTrace>,
    /// Wheel torque over [`CYCLE_PLOT_S`]: the road, then each bench mode.
    pub cycle_torque: Option<Vec<Series>>,
    /// The checked figures against the paper's tables.
    pub paper_checks: Vec<PaperCheck>,
    /// The slip figures against the paper's tables.
    pub paper_slip_checks: Vec<PaperCheck>,
    /// The paper truck held to [`VERDICT_PROCEDURE`]'s [`VERDICT_TEST`]: on the road, then on
    /// the `em` bench.
    pub verdicts: Vec<(String, Judgement)>,
}

/// The procedure the demo judges the paper truck against. The truck is a light truck of 2460 kg
/// (the paper's Table 1), a UN category N1 vehicle, whose service brake UN Regulation No. 13
/// tests in its Type-0 test from 80 km/h: one stop each on road and bench, so the demo asks of
/// the verdict what it asks of the figures, whether the bench gives the road's.
pub const VERDICT_PROCEDURE: &str = "r13";
/// See [`VERDICT_PROCEDURE`].
pub const VERDICT_TEST: &str = "type0-n1";
/// The paper's truck is simulated at its curb weight.
pub const VERDICT_LOAD: &str = "unladen";
/// The prescribed speed of [`VERDICT_TEST`], km/h.
pub const VERDICT_V0_KMH: f64 = 80.0;

/// The paper truck's Type-0 stop on high μ from [`VERDICT_V0_KMH`], simulated on the road and on
/// the `em` bench and judged.
fn verdicts(params: &SimParams) -> Result<Vec<(String, Judgement)>> {
    let procedure = Procedure::load(VERDICT_PROCEDURE)?;
    let cfg = MetricsConfig::default();
    let locks = judge::lock_speeds_kmh(&procedure);
    let mut out = Vec::new();
    for (label, rig) in [
        ("road", Rig::Road),
        ("bench em", Rig::Bench(InertiaMode::Em)),
    ] {
        let outcome = sim::simulate(
            params,
            &Scenario {
                rig,
                surface: Surface::High,
                v0_kmh: VERDICT_V0_KMH,
                ..Scenario::default()
            },
        )
        .map_err(|m| Error::usage("demo", m))?;
        let mut run = outcome.run;
        run.label = format!("simulated {label}");
        let evaluation = crate::metrics::evaluate(&run, &cfg)?;
        let stops = judge::stops_of(&Evaluated { run, evaluation }, &cfg, &locks, None);
        let assignment = Assignment {
            path: std::path::PathBuf::from(&stops.file),
            test: Some(VERDICT_TEST.into()),
            load: Some(VERDICT_LOAD.into()),
            order: None,
        };
        let judged = judge::judge(&procedure, &[(assignment, stops)], &JudgeOptions::default())?;
        out.push((label.to_string(), judged));
    }
    Ok(out)
}

/// The nominal stop's traces, for the plots.
fn trace_of(run: &crate::run::Run, what: &str) -> Result<StopTrace> {
    let cfg = MetricsConfig::default();
    let stops = crate::metrics::compute(run, &cfg)?;
    let stop = stops
        .first()
        .ok_or_else(|| Error::input(what, "the simulated run has no stop"))?;
    traces::of_stop(run, stop, &cfg)
}

/// A condition's figures as the calibration takes them: the mean over
/// [`crate::analysis::calibrate::REPEATS`] stops whose pedal apply time is spread by a few per cent, since
/// one stop's figures move by a few per cent with the phase of its ABS cycles. The plots show
/// the nominal stop.
fn mean_figures(params: &SimParams, rig: Rig, surface: Surface) -> Result<ConditionFigures> {
    let base = Scenario {
        rig,
        surface,
        ..Scenario::default()
    };
    let mut figures = crate::analysis::calibrate::mean_figures(params, &base, surface.name())
        .map_err(|m| Error::usage("demo", m))?;
    figures.condition = surface.name().to_string();
    Ok(figures)
}

fn simulate_stop(params: &SimParams, rig: Rig, surface: Surface) -> Result<sim::Outcome> {
    sim::simulate(
        params,
        &Scenario {
            rig,
            surface,
            ..Scenario::default()
        },
    )
    .map_err(|m| Error::usage("demo", m))
}

fn front_rear_gap_kmh(run: &crate::run::Run) -> f64 {
    use crate::run::{Signal, Wheel};
    let d = |w| run.get(Signal::DrumSpeed(w)).unwrap_or(&[]);
    let (fl, fr, rl, rr) = (d(Wheel::Fl), d(Wheel::Fr), d(Wheel::Rl), d(Wheel::Rr));
    let v = run.get(Signal::VehicleSpeed).unwrap_or(&[]);
    let t0 = run.trigger_events_s.first().copied().unwrap_or(0.0);
    (0..fl.len().min(v.len()))
        .filter(|&i| run.time_s[i] >= t0 && mps_to_kmh(v[i]) > 5.0)
        .map(|i| mps_to_kmh(((fl[i] + fr[i]) / 2.0 - (rl[i] + rr[i]) / 2.0).abs()))
        .fold(0.0, f64::max)
}

/// Run the demo. `parameters` says in words what `params` is (for the report); `udds` enables
/// the FTP-75 comparison.
pub fn run(
    params: &SimParams,
    parameters: &str,
    udds: Option<&sim::cycle::Schedule>,
) -> Result<Demo> {
    let mut road = Vec::new();
    let mut bench = Vec::new();
    let mut warnings = Vec::new();
    let mut condition_traces = Vec::new();
    for surface in [Surface::High, Surface::Split, Surface::Low] {
        let r = simulate_stop(params, Rig::Road, surface)?;
        let b = simulate_stop(params, Rig::Bench(InertiaMode::Em), surface)?;
        warnings.extend(
            b.warnings
                .iter()
                .map(|w| format!("bench {}: {w}", surface.name())),
        );
        let road_trace = trace_of(&r.run, "road")?;
        let bench_trace = trace_of(&b.run, "bench")?;
        road.push(mean_figures(params, Rig::Road, surface)?);
        bench.push(mean_figures(params, Rig::Bench(InertiaMode::Em), surface)?);
        condition_traces.push(ConditionTraces {
            bench: bench_trace,
            road: road_trace,
        });
    }
    let differences = compare::differences(&bench, &road)?;

    let road_high = road
        .iter()
        .find(|f| f.condition == "high")
        .cloned()
        .expect("high was simulated");
    let mut modes = Vec::new();
    let mut drums = Vec::new();
    for mode in [InertiaMode::Mech, InertiaMode::Em, InertiaMode::Coupled] {
        let outcome = simulate_stop(params, Rig::Bench(mode), Surface::High)?;
        drums.extend(traces::drums_of(&outcome.run, mode.name()));
        let mut figures = mean_figures(params, Rig::Bench(mode), Surface::High)?;
        figures.condition = "high".into();
        let differences = compare::differences(
            std::slice::from_ref(&figures),
            std::slice::from_ref(&road_high),
        )?;
        figures.condition = mode.name().into();
        modes.push(ModeRow {
            mode,
            figures,
            differences,
            front_rear_gap_kmh: front_rear_gap_kmh(&outcome.run),
        });
    }

    let mut cycle_torque = None;
    let cycle = match udds {
        None => None,
        Some(udds) => {
            let ftp75 = sim::cycle::ftp75(udds).map_err(|m| Error::input("UDDS schedule", m))?;
            let drive = |rig| {
                let sc = Scenario {
                    rig,
                    cycle: Some(ftp75.clone()),
                    rate_hz: 100.0,
                    ..Scenario::default()
                };
                sim::simulate(params, &sc).map_err(|m| Error::usage("demo", m))
            };
            let road_run = drive(Rig::Road)?.run;
            let mut rows = Vec::new();
            let mut torque: Vec<Series> =
                traces::series_of(&road_run, "wheel_torque_nm", "road", CYCLE_PLOT_S)
                    .into_iter()
                    .collect();
            for mode in [InertiaMode::Mech, InertiaMode::Em, InertiaMode::Coupled] {
                let bench_run = drive(Rig::Bench(mode))?.run;
                torque.extend(traces::series_of(
                    &bench_run,
                    "wheel_torque_nm",
                    &format!("bench {}", mode.name()),
                    CYCLE_PLOT_S,
                ));
                let error = |from, to| {
                    sim::scenario::torque_error_pct(&road_run, &bench_run, from, to)
                        .unwrap_or(f64::NAN)
                };
                rows.push(CycleRow {
                    mode,
                    first_50_s_pct: error(0.0, 50.0),
                    whole_cycle_pct: error(0.0, ftp75.end_s()),
                });
            }
            cycle_torque = Some(torque);
            Some(rows)
        }
    };
    let paper_slip_checks = paper_checks(&road, &bench, &CHECKED_SLIP_FIGURES);
    let paper_checks = paper_checks(&road, &bench, &CHECKED_FIGURES);
    let verdicts = verdicts(params)?;
    Ok(Demo {
        parameters: parameters.to_string(),
        surface_mu: (params.surface.high_mu, params.surface.low_mu),
        road,
        bench,
        differences,
        modes,
        cycle,
        warnings,
        traces: condition_traces,
        drums,
        cycle_torque,
        paper_checks,
        paper_slip_checks,
        verdicts,
    })
}
