//! Fidelity of the simulator against the paper: the calibrated paper truck (the demo's default)
//! on the three surfaces on the road and on the bench (`em`, and `coupled`), each condition the
//! mean of the calibration's pedal-apply repeats run through `metrics`, next to the paper's
//! Table 3 (road) and Table 2 (bench), and simulated bench against simulated road.
//!
//! `cargo bench --bench fidelity` prints the Markdown table kept in docs/simulator-usage.md,
//! "Fidelity".

use brakeval::analysis::calibrate::mean_figures;
use brakeval::sim::{InertiaMode, Rig, Scenario, SimParams, Surface};

/// The paper's Tables 2 (bench) and 3 (road): time s, distance m, MFDD m/s², per surface.
fn paper(table: &str, surface: Surface) -> [f64; 3] {
    let path = format!("{}/src/analysis/paper/{table}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("paper table fixture");
    let row = text
        .lines()
        .find(|l| l.starts_with(surface.name()))
        .expect("surface row");
    let cells: Vec<f64> = row
        .split(',')
        .skip(1)
        .take(3)
        .map(|c| c.parse().unwrap())
        .collect();
    [cells[0], cells[1], cells[2]]
}

fn figures(rig: Rig, surface: Surface) -> [f64; 3] {
    let sc = Scenario {
        rig,
        surface,
        ..Scenario::default()
    };
    let mean = mean_figures(&SimParams::paper_truck(), &sc, surface.name()).expect("simulates");
    let get = |f: &str| mean.values.get(f).copied().flatten().unwrap_or(f64::NAN);
    [
        get("braking_time_s"),
        get("braking_distance_m"),
        get("mfdd_mps2"),
    ]
}

fn pct(a: f64, b: f64) -> String {
    format!("{:+.1} %", (a - b) / b * 100.0)
}

fn main() {
    println!("| surface | figure | paper road (T3) | sim road | vs T3 | paper bench (T2) | sim bench em | vs T2 | em vs sim road | sim bench coupled | coupled vs sim road |");
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for surface in [Surface::High, Surface::Split, Surface::Low] {
        let (t3, t2) = (
            paper("table3_road.csv", surface),
            paper("table2_bench.csv", surface),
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
