//! Fidelity of the simulator against the paper: the calibrated paper truck (the demo's default)
//! on the three surfaces on the road and on the bench (`em`, and `coupled`), each condition the
//! mean of the calibration's pedal-apply repeats run through `metrics`, next to the paper's
//! Table 3 (road) and Table 2 (bench), and simulated bench against simulated road.
//!
//! `cargo bench --bench fidelity` prints the Markdown tables kept in docs/simulator-usage.md,
//! "Fidelity": the braking figures; the slip figures against Tables 2 and 3; how far apart the
//! bench's front and rear drums run (mech, em, coupled); and the road and bench stops' speed,
//! as real time over wall time (the median of [`SPEED_RUNS`] runs).
//!
//! `FIDELITY_TABLES=speed` (or a comma-separated list of figures, slip, drums, speed) prints
//! only those tables; `FIDELITY_PARAMS=FILE.toml` runs another parameter file than the
//! calibrated truck.

use brakeval::analysis::calibrate::mean_figures;
use brakeval::analysis::demo::{paper_value, PAPER_TABLE2, PAPER_TABLE3};
use brakeval::run::{Signal, Wheel};
use brakeval::sim::{InertiaMode, Rig, Scenario, SimParams, Surface};

/// The parameters: the calibrated paper truck, or the file `FIDELITY_PARAMS` names (to time
/// two builds on the same truck).
fn params() -> SimParams {
    match std::env::var_os("FIDELITY_PARAMS") {
        Some(path) => SimParams::load(std::path::Path::new(&path)).expect("a parameter file"),
        None => SimParams::paper_truck(),
    }
}

/// Whether to print `table` (figures, slip, drums, speed): every table unless
/// `FIDELITY_TABLES` lists some, comma-separated.
fn wanted(table: &str) -> bool {
    std::env::var("FIDELITY_TABLES").map_or(true, |v| v.split(',').any(|t| t.trim() == table))
}

/// Runs of each stop timed for its speed; the median is reported.
const SPEED_RUNS: usize = 15;

/// The cells `figures` of a paper table (`PAPER_TABLE2`, `PAPER_TABLE3`) for a surface.
fn paper<const N: usize>(table: &str, surface: Surface, figures: [&str; N]) -> [f64; N] {
    figures.map(|f| paper_value(table, surface.name(), f).expect("a cell of the paper's table"))
}

/// Time s, distance m, MFDD m/s², as the braking-figure table reads them.
const BRAKING: [&str; 3] = ["braking_time_s", "braking_distance_m", "mfdd_mps2"];
/// Slip RMS % and 10–20 % share.
const SLIP: [&str; 2] = ["slip_rms_pct", "slip_optimal_pct"];

/// Time s, distance m, MFDD m/s², slip RMS %, 10–20 % share: the mean of the calibration's
/// pedal-apply repeats.
fn figures(rig: Rig, surface: Surface) -> [f64; 5] {
    let sc = Scenario {
        rig,
        surface,
        ..Scenario::default()
    };
    let mean = mean_figures(&params(), &sc, surface.name()).expect("simulates");
    let get = |f: &str| mean.values.get(f).copied().flatten().unwrap_or(f64::NAN);
    [
        get("braking_time_s"),
        get("braking_distance_m"),
        get("mfdd_mps2"),
        get("slip_rms_pct"),
        get("slip_optimal_pct"),
    ]
}

/// How far apart the front and rear drums run in the nominal stop: |front axle's mean drum
/// speed − rear axle's| over the four drums' mean, while braking, as (mean, worst) above
/// 20 km/h and the worst from 20 down to 5 km/h, in %.
fn drum_spread(mode: InertiaMode, surface: Surface) -> [f64; 3] {
    let sc = Scenario {
        rig: Rig::Bench(mode),
        surface,
        ..Scenario::default()
    };
    let out = brakeval::sim::simulate(&params(), &sc).expect("simulates");
    let drum = |w: Wheel| out.run.get(Signal::DrumSpeed(w)).expect("drum speed");
    let (fl, fr, rl, rr) = (
        drum(Wheel::Fl),
        drum(Wheel::Fr),
        drum(Wheel::Rl),
        drum(Wheel::Rr),
    );
    let trigger = out.run.get(Signal::BrakeTrigger).expect("trigger");
    let (mut sum, mut n, mut worst_high, mut worst_low) = (0.0, 0usize, 0.0f64, 0.0f64);
    for i in 0..fl.len() {
        let (front, rear) = ((fl[i] + fr[i]) / 2.0, (rl[i] + rr[i]) / 2.0);
        let mean_kmh = (front + rear) / 2.0 * 3.6;
        if trigger[i] < 0.5 || mean_kmh <= 5.0 {
            continue;
        }
        let spread = (front - rear).abs() / ((front + rear) / 2.0) * 100.0;
        if mean_kmh > 20.0 {
            sum += spread;
            n += 1;
            worst_high = worst_high.max(spread);
        } else {
            worst_low = worst_low.max(spread);
        }
    }
    [sum / n as f64, worst_high, worst_low]
}

/// Real time over wall time of the nominal stop on `rig`: the median of [`SPEED_RUNS`] runs.
fn speed(rig: Rig, surface: Surface) -> f64 {
    let sc = Scenario {
        rig,
        surface,
        ..Scenario::default()
    };
    let p = params();
    let mut ratios: Vec<f64> = (0..SPEED_RUNS)
        .map(|_| {
            let start = std::time::Instant::now();
            let out = brakeval::sim::simulate(&p, &sc).expect("simulates");
            out.simulated_s / start.elapsed().as_secs_f64()
        })
        .collect();
    ratios.sort_by(f64::total_cmp);
    ratios[SPEED_RUNS / 2]
}

fn pct(a: f64, b: f64) -> String {
    format!("{:+.1} %", (a - b) / b * 100.0)
}

fn main() {
    if wanted("figures") {
        braking_figures();
    }
    if wanted("slip") {
        slip_figures();
    }
    if wanted("drums") {
        drum_spreads();
    }
    if wanted("speed") {
        speeds();
    }
}

fn braking_figures() {
    println!("| surface | figure | paper road (T3) | sim road | vs T3 | paper bench (T2) | sim bench em | vs T2 | em vs sim road | sim bench coupled | coupled vs sim road |");
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for surface in [Surface::High, Surface::Split, Surface::Low] {
        let (t3, t2) = (
            paper(PAPER_TABLE3, surface, BRAKING),
            paper(PAPER_TABLE2, surface, BRAKING),
        );
        let road = figures(Rig::Road, surface);
        let em = figures(Rig::Bench(InertiaMode::Em), surface);
        let coupled = figures(Rig::Bench(InertiaMode::Coupled), surface);
        for (k, name) in ["braking time s", "braking distance m", "MFDD m/s²"]
            .iter()
            .enumerate()
        {
            println!(
                "| {} | {name} | {:.2} | {:.2} | {} | {:.2} | {:.2} | {} | {} | {:.2} | {} |",
                surface.name(),
                t3[k],
                road[k],
                pct(road[k], t3[k]),
                t2[k],
                em[k],
                pct(em[k], t2[k]),
                pct(em[k], road[k]),
                coupled[k],
                pct(coupled[k], road[k]),
            );
        }
    }
}

fn slip_figures() {
    println!();
    println!("| surface | figure | paper road (T3) | sim road | vs T3 | paper bench (T2) | sim bench em | vs T2 |");
    println!("|---|---|---:|---:|---:|---:|---:|---:|");
    for surface in [Surface::High, Surface::Low] {
        let (t3, t2) = (
            paper(PAPER_TABLE3, surface, SLIP),
            paper(PAPER_TABLE2, surface, SLIP),
        );
        let road = figures(Rig::Road, surface);
        let em = figures(Rig::Bench(InertiaMode::Em), surface);
        for (k, name) in ["slip RMS %", "10–20 % slip share %"].iter().enumerate() {
            println!(
                "| {} | {name} | {:.2} | {:.2} | {} | {:.2} | {:.2} | {} |",
                surface.name(),
                t3[k],
                road[3 + k],
                pct(road[3 + k], t3[k]),
                t2[k],
                em[3 + k],
                pct(em[3 + k], t2[k]),
            );
        }
    }
}

fn drum_spreads() {
    println!();
    println!("| bench | surface | front–rear drum spread above 20 km/h, mean | worst | worst 20→5 km/h |");
    println!("|---|---|---:|---:|---:|");
    for (mode, name) in [
        (InertiaMode::Mech, "mech"),
        (InertiaMode::Em, "em"),
        (InertiaMode::Coupled, "coupled"),
    ] {
        for surface in [Surface::High, Surface::Split, Surface::Low] {
            let [mean, worst, low] = drum_spread(mode, surface);
            println!(
                "| {name} | {} | {mean:.2} % | {worst:.2} % | {low:.2} % |",
                surface.name()
            );
        }
    }
}

fn speeds() {
    println!();
    println!("| stop | real time × (median of {SPEED_RUNS}) |");
    println!("|---|---:|");
    for surface in [Surface::High, Surface::Split, Surface::Low] {
        println!(
            "| road {} | {:.0} |",
            surface.name(),
            speed(Rig::Road, surface)
        );
    }
    for surface in [Surface::High, Surface::Split, Surface::Low] {
        println!(
            "| bench em {} | {:.0} |",
            surface.name(),
            speed(Rig::Bench(InertiaMode::Em), surface)
        );
    }
}
