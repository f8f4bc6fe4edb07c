//! FTP-75 on the road and on the bench (mech, em, coupled): the net wheel torque the driver needs
//! to follow the cycle, bench against road (the paper's §4.1: ≈ 8.5 % mean error for mech,
//! < 2 % for em), over the first 50 s and over the whole cycle, and the wall time of each run.
//!
//! `cargo bench --bench cycle`. The UDDS schedule is read from BRAKEVAL_UDDS, else from
//! `src/sim/udds.tsv` in the repository (the EPA's uddscol.txt, public domain) unless BRAKEVAL_UDDS names another.

use std::time::Instant;

use brakeval::sim::scenario::torque_error_pct;
use brakeval::sim::{cycle, simulate, InertiaMode, Rig, Scenario, SimParams};

fn main() {
    let path = std::env::var("BRAKEVAL_UDDS").unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/src/sim/udds.tsv").to_string());
    let Ok(text) = std::fs::read_to_string(&path) else {
        println!("no UDDS schedule at {path}: set BRAKEVAL_UDDS to the EPA's uddscol.txt");
        return;
    };
    let udds = cycle::parse(&text, &path).expect("UDDS parses");
    let ftp75 = cycle::ftp75(&udds).expect("FTP-75 from the UDDS");
    let params = SimParams::default();
    let run = |rig: Rig| {
        let sc = Scenario { rig, cycle: Some(ftp75.clone()), rate_hz: 100.0, ..Scenario::default() };
        let start = Instant::now();
        let outcome = simulate(&params, &sc).expect("simulates");
        (outcome, start.elapsed().as_secs_f64())
    };
    let (road, road_wall) = run(Rig::Road);
    println!("FTP-75 ({:.0} s, {:.2} km), 100 Hz log, 1 ms steps", ftp75.duration_s(), ftp75.distance_m() / 1e3);
    println!();
    println!("| run | wall s | real-time × | torque error, first 50 s | torque error, whole cycle |");
    println!("|---|---:|---:|---:|---:|");
    println!("| road | {road_wall:.2} | {:.0} | — | — |", road.simulated_s / road_wall);
    for mode in [InertiaMode::Mech, InertiaMode::Em, InertiaMode::Coupled] {
        let (bench, wall) = run(Rig::Bench(mode));
        let first = torque_error_pct(&road.run, &bench.run, 0.0, 50.0).unwrap_or(f64::NAN);
        let whole = torque_error_pct(&road.run, &bench.run, 0.0, ftp75.end_s()).unwrap_or(f64::NAN);
        println!("| bench {} | {wall:.2} | {:.0} | {first:.2} % | {whole:.2} % |", mode.name(), bench.simulated_s / wall);
        for w in bench.warnings {
            println!("  warning: {w}");
        }
    }
    println!();
    println!("torque error = mean |T_bench − T_road| / mean |T_road|, T the net wheel torque (driving minus braking, all wheels)");
}
