//! Metric accuracy against closed-form answers (DESIGN §7): the worst and RMS error of braking
//! time, braking distance and MFDD over many seeded logs, clean and noisy, at 100 Hz and 1 kHz,
//! with the onset known between samples (trigger event).
//!
//! `cargo bench --bench accuracy` (BENCH_SEEDS, default 200).

#[path = "../tests/common/mod.rs"]
mod common;

use brakeval::config::MetricsConfig;
use common::{LogSpec, Profile};

struct Stats {
    worst: f64,
    sum_sq: f64,
    n: usize,
}

impl Stats {
    fn new() -> Self {
        Stats { worst: 0.0, sum_sq: 0.0, n: 0 }
    }
    fn add(&mut self, e: f64) {
        self.worst = self.worst.max(e.abs());
        self.sum_sq += e * e;
        self.n += 1;
    }
    fn rms(&self) -> f64 {
        (self.sum_sq / self.n as f64).sqrt()
    }
}

fn main() {
    let seeds: u64 = std::env::var("BENCH_SEEDS").ok().and_then(|s| s.parse().ok()).unwrap_or(200);
    let cfg = MetricsConfig::default();
    println!("brakeval metric accuracy against closed form, {seeds} logs per row (onset t0 drawn between samples,");
    println!("v0 50–100 km/h, deceleration 3–9 m/s², 0.12 s pressure build-up, 0.15 s jerk ramp)\n");
    println!(
        "{:>7} {:>10} | {:>11} {:>11} | {:>11} {:>11} | {:>10} {:>10}",
        "rate", "noise m/s", "time worst", "time RMS", "dist worst", "dist RMS", "MFDD worst", "MFDD RMS"
    );
    for (rate, noise) in [(100.0, 0.0), (1000.0, 0.0), (100.0, 0.003), (100.0, 0.01), (1000.0, 0.01), (1000.0, 0.03)] {
        let (mut time, mut dist, mut mfdd) = (Stats::new(), Stats::new(), Stats::new());
        for seed in 0..seeds {
            // Deterministic spread of conditions from the seed.
            let u = |k: u64| ((seed * 7919 + k * 104729) % 1000) as f64 / 1000.0;
            let p = Profile::new(50.0 + 50.0 * u(1), 1.0 + 0.1 * u(2), 3.0 + 6.0 * u(3));
            let spec = LogSpec { noise_mps: noise, seed, ..LogSpec::road(vec![p], rate) };
            let run = spec.run();
            let stops = brakeval::metrics::compute(&run, &cfg).expect("figures");
            let s = &stops[0];
            time.add(s.braking_time_s.unwrap() - p.braking_time_s(0.5));
            dist.add(s.braking_distance_m.unwrap() - p.braking_distance_m(0.5));
            mfdd.add(s.mfdd_mps2.unwrap() / p.mfdd_mps2() - 1.0);
        }
        println!(
            "{:>6.0}Hz {:>10.3} | {:>9.3}ms {:>9.3}ms | {:>9.2}mm {:>9.2}mm | {:>9.3}% {:>9.3}%",
            rate,
            noise,
            time.worst * 1e3,
            time.rms() * 1e3,
            dist.worst * 1e3,
            dist.rms() * 1e3,
            mfdd.worst * 100.0,
            mfdd.rms() * 100.0
        );
    }
    println!("\ntargets: braking time within 1 ms, braking distance within 10 mm, MFDD within 0.5 %");
}
