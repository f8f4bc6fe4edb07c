//! Simulator speed: simulated seconds per wall second (real-time factor) of road and bench stops
//! at 1 kHz output, in-process (the log is built, not written).
//!
//! `cargo bench --bench simulate` (BENCH_REPEATS, default 5).

use std::time::Instant;

use brakeval::sim::{simulate, InertiaMode, Rig, Scenario, SimParams, Surface};

fn main() {
    let repeats: usize = std::env::var("BENCH_REPEATS").ok().and_then(|s| s.parse().ok()).unwrap_or(5);
    let params = SimParams::default();
    println!("brakeval simulator speed, 1 kHz output, median of {repeats} runs\n");
    println!("{:<22} {:>8} {:>12} {:>10} {:>12} {:>14}", "run", "surface", "simulated s", "wall ms", "steps", "real-time ×");
    for rig in [Rig::Road, Rig::Bench(InertiaMode::Mech), Rig::Bench(InertiaMode::Em), Rig::Bench(InertiaMode::Coupled), Rig::Quarter { equivalent_mu: 0.5 }] {
        for surface in [Surface::High, Surface::Split, Surface::Low] {
            if matches!(rig, Rig::Quarter { .. }) && surface != Surface::High {
                continue;
            }
            let sc = Scenario { rig, surface, ..Scenario::default() };
            let mut walls = Vec::new();
            let mut outcome = None;
            for _ in 0..repeats {
                let start = Instant::now();
                let o = simulate(&params, &sc).expect("simulates");
                walls.push(start.elapsed().as_secs_f64());
                outcome = Some(o);
            }
            walls.sort_by(f64::total_cmp);
            let wall = walls[walls.len() / 2];
            let o = outcome.unwrap();
            let name = match rig {
                Rig::Road => "road".to_string(),
                Rig::Bench(m) => format!("bench {}", m.name()),
                Rig::Quarter { .. } => "quarter".to_string(),
            };
            println!(
                "{:<22} {:>8} {:>12.2} {:>10.2} {:>12} {:>14.0}",
                name,
                surface.name(),
                o.simulated_s,
                wall * 1e3,
                o.steps,
                o.simulated_s / wall
            );
        }
    }
}
