//! The paper's conditions, simulated, measured and compared: the analogues of its Tables 2, 3
//! and 4, the bench's three inertia modes against the road, and — with a UDDS schedule — the
//! FTP-75 wheel-torque comparison of its §4.1.

use crate::compare::{self, ConditionFigures, Difference};
use crate::config::MetricsConfig;
use crate::error::{Error, Result};
use crate::sim::{self, InertiaMode, Rig, Scenario, SimParams, Surface};

/// One bench mode's stop on high μ against the road's.
#[derive(Debug, Clone)]
pub struct ModeRow {
    pub mode: InertiaMode,
    pub figures: ConditionFigures,
    pub differences: Vec<Difference>,
    /// Largest gap between the front and rear drums' mean speeds during the stop, km/h.
    pub front_rear_gap_kmh: f64,
}

/// FTP-75 wheel-torque errors of one bench mode against the road, %.
#[derive(Debug, Clone)]
pub struct CycleRow {
    pub mode: InertiaMode,
    pub first_50_s_pct: f64,
    pub whole_cycle_pct: f64,
}

#[derive(Debug, Clone)]
pub struct Demo {
    pub road: Vec<ConditionFigures>,
    pub bench: Vec<ConditionFigures>,
    pub differences: Vec<Difference>,
    pub modes: Vec<ModeRow>,
    pub cycle: Option<Vec<CycleRow>>,
    pub warnings: Vec<String>,
}

fn figures_of(run: &crate::run::Run, what: &str) -> Result<ConditionFigures> {
    let stops = crate::metrics::compute(run, &MetricsConfig::default())?;
    let stop = stops.first().ok_or_else(|| Error::input(what, "the simulated run has no stop"))?;
    Ok(ConditionFigures::from_stop(stop))
}

fn simulate_stop(params: &SimParams, rig: Rig, surface: Surface) -> Result<sim::Outcome> {
    sim::simulate(params, &Scenario { rig, surface, ..Scenario::default() }).map_err(|m| Error::usage("demo", m))
}

fn front_rear_gap_kmh(run: &crate::run::Run) -> f64 {
    use crate::run::{Signal, Wheel};
    let d = |w| run.get(Signal::DrumSpeed(w)).unwrap_or(&[]);
    let (fl, fr, rl, rr) = (d(Wheel::Fl), d(Wheel::Fr), d(Wheel::Rl), d(Wheel::Rr));
    let v = run.get(Signal::VehicleSpeed).unwrap_or(&[]);
    let t0 = run.trigger_events_s.first().copied().unwrap_or(0.0);
    (0..fl.len().min(v.len()))
        .filter(|&i| run.time_s[i] >= t0 && v[i] * 3.6 > 5.0)
        .map(|i| ((fl[i] + fr[i]) / 2.0 - (rl[i] + rr[i]) / 2.0).abs() * 3.6)
        .fold(0.0, f64::max)
}

/// Run the demo. `udds` enables the FTP-75 comparison.
pub fn run(params: &SimParams, udds: Option<&sim::cycle::Schedule>) -> Result<Demo> {
    let mut road = Vec::new();
    let mut bench = Vec::new();
    let mut warnings = Vec::new();
    for surface in [Surface::High, Surface::Split, Surface::Low] {
        let r = simulate_stop(params, Rig::Road, surface)?;
        let b = simulate_stop(params, Rig::Bench(InertiaMode::Em), surface)?;
        warnings.extend(b.warnings.iter().map(|w| format!("bench {}: {w}", surface.name())));
        road.push(figures_of(&r.run, "road")?);
        bench.push(figures_of(&b.run, "bench")?);
    }
    let differences = compare::differences(&bench, &road)?;

    let road_high = road.iter().find(|f| f.condition == "high").cloned().expect("high was simulated");
    let mut modes = Vec::new();
    for mode in [InertiaMode::Mech, InertiaMode::Em, InertiaMode::Coupled] {
        let outcome = simulate_stop(params, Rig::Bench(mode), Surface::High)?;
        let mut figures = figures_of(&outcome.run, mode.name())?;
        figures.condition = "high".into();
        let differences = compare::differences(std::slice::from_ref(&figures), std::slice::from_ref(&road_high))?;
        figures.condition = mode.name().into();
        modes.push(ModeRow { mode, figures, differences, front_rear_gap_kmh: front_rear_gap_kmh(&outcome.run) });
    }

    let cycle = match udds {
        None => None,
        Some(udds) => {
            let ftp75 = sim::cycle::ftp75(udds).map_err(|m| Error::input("UDDS schedule", m))?;
            let drive = |rig| {
                let sc = Scenario { rig, cycle: Some(ftp75.clone()), rate_hz: 100.0, ..Scenario::default() };
                sim::simulate(params, &sc).map_err(|m| Error::usage("demo", m))
            };
            let road_run = drive(Rig::Road)?.run;
            let mut rows = Vec::new();
            for mode in [InertiaMode::Mech, InertiaMode::Em, InertiaMode::Coupled] {
                let bench_run = drive(Rig::Bench(mode))?.run;
                let error = |from, to| sim::scenario::torque_error_pct(&road_run, &bench_run, from, to).unwrap_or(f64::NAN);
                rows.push(CycleRow { mode, first_50_s_pct: error(0.0, 50.0), whole_cycle_pct: error(0.0, ftp75.end_s()) });
            }
            Some(rows)
        }
    };
    Ok(Demo { road, bench, differences, modes, cycle, warnings })
}
