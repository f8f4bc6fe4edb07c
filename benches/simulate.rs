//! Simulator speed: simulated seconds per second (real-time factor) of road and bench stops at
//! 1 kHz output, in-process (the rows kept in memory, not written), by the wall clock and by the
//! thread's CPU time (on a shared machine the CPU time is the steadier of the two).
//!
//! `cargo bench --bench simulate` (BENCH_REPEATS, default 5).

use std::time::Instant;

use brakeval::sim::{simulate, InertiaMode, Rig, Scenario, SimParams, Surface};

/// CPU time of the calling thread, s.
fn thread_cpu_s() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: t is a live local for clock_gettime to fill in.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

fn main() {
    let repeats: usize = std::env::var("BENCH_REPEATS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let params = SimParams::default();
    println!("brakeval simulator speed, 1 kHz output, median of {repeats} runs\n");
    println!(
        "{:<16} {:>8} {:>12} {:>9} {:>8} {:>8} {:>12} {:>11}",
        "run", "surface", "simulated s", "wall ms", "cpu ms", "steps", "real-time ×", "cpu-time ×"
    );
    for rig in [
        Rig::Road,
        Rig::Bench(InertiaMode::Mech),
        Rig::Bench(InertiaMode::Em),
        Rig::Bench(InertiaMode::Coupled),
        Rig::Quarter { equivalent_mu: 0.5 },
    ] {
        for surface in [Surface::High, Surface::Split, Surface::Low] {
            if matches!(rig, Rig::Quarter { .. }) && surface != Surface::High {
                continue;
            }
            let sc = Scenario {
                rig,
                surface,
                ..Scenario::default()
            };
            let mut walls = Vec::new();
            let mut cpus = Vec::new();
            let mut outcome = None;
            for _ in 0..repeats {
                let (start, cpu_start) = (Instant::now(), thread_cpu_s());
                let o = simulate(&params, &sc).expect("simulates");
                walls.push(start.elapsed().as_secs_f64());
                cpus.push(thread_cpu_s() - cpu_start);
                outcome = Some(o);
            }
            walls.sort_by(f64::total_cmp);
            cpus.sort_by(f64::total_cmp);
            let (wall, cpu) = (walls[walls.len() / 2], cpus[cpus.len() / 2]);
            let o = outcome.unwrap();
            let name = match rig {
                Rig::Road => "road".to_string(),
                Rig::Bench(m) => format!("bench {}", m.name()),
                Rig::Quarter { .. } => "quarter".to_string(),
            };
            println!(
                "{:<16} {:>8} {:>12.2} {:>9.2} {:>8.2} {:>8} {:>12.0} {:>11.0}",
                name,
                surface.name(),
                o.simulated_s,
                wall * 1e3,
                cpu * 1e3,
                o.steps,
                o.simulated_s / wall,
                o.simulated_s / cpu
            );
        }
    }
}
