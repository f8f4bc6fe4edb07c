//! Coverage of the stated uncertainties (docs/figures.md, "Uncertainty"): over many seeded logs with
//! answers in closed form, the share of true errors within 1, 2 and 3 standard uncertainties, to be
//! near 68, 95 and 99.7 %; and the median u on clean logs.
//!
//! `cargo bench --bench coverage` (BENCH_SEEDS, default 400).

#[path = "../tests/common/mod.rs"]
mod common;
#[path = "../tests/common/coverage.rs"]
mod coverage;

use common::Onset;
use coverage::{measure, Recording, KEYS};

fn main() {
    let seeds: u64 = std::env::var("BENCH_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(400);
    println!("brakeval uncertainty coverage, {seeds} logs per row (v0 50–100 km/h, 3–9 m/s², onset between samples)\n");
    println!(
        "{:<34} {:<22} | {:>6} {:>6} {:>6} | {:>11} {:>11}",
        "recording", "figure", "1 u", "2 u", "3 u", "median u", "RMS error"
    );
    let recordings = [
        (
            "1 kHz, noise 0.01 m/s, trigger event",
            Recording {
                rate_hz: 1000.0,
                noise_mps: 0.01,
                onset: Onset::Event,
            },
        ),
        (
            "1 kHz, noise 0.03 m/s, trigger event",
            Recording {
                rate_hz: 1000.0,
                noise_mps: 0.03,
                onset: Onset::Event,
            },
        ),
        (
            "100 Hz, noise 0.01 m/s, trigger event",
            Recording {
                rate_hz: 100.0,
                noise_mps: 0.01,
                onset: Onset::Event,
            },
        ),
        (
            "100 Hz, noise 0.01 m/s, sampled trigger",
            Recording {
                rate_hz: 100.0,
                noise_mps: 0.01,
                onset: Onset::Sampled,
            },
        ),
        (
            "100 Hz, noise 0.01 m/s, pedal force",
            Recording {
                rate_hz: 100.0,
                noise_mps: 0.01,
                onset: Onset::Pedal,
            },
        ),
    ];
    for (name, rec) in recordings {
        for c in measure(rec, seeds, &KEYS) {
            if c.n == 0 {
                continue;
            }
            println!(
                "{:<34} {:<22} | {:>5.1}% {:>5.1}% {:>5.1}% | {:>11.3e} {:>11.3e}",
                name,
                c.key,
                c.share_pct(1),
                c.share_pct(2),
                c.share_pct(3),
                c.median_u,
                c.rms_error
            );
        }
        println!();
    }
    println!("clean logs (no noise): the median u");
    for (name, rec) in [
        (
            "1 kHz, clean, trigger event",
            Recording {
                rate_hz: 1000.0,
                noise_mps: 0.0,
                onset: Onset::Event,
            },
        ),
        (
            "100 Hz, clean, trigger event",
            Recording {
                rate_hz: 100.0,
                noise_mps: 0.0,
                onset: Onset::Event,
            },
        ),
    ] {
        let cov = measure(
            rec,
            seeds.min(100),
            &["braking_time_s", "braking_distance_m"],
        );
        println!(
            "{:<34} time {:.3e} s, distance {:.3e} m",
            name, cov[0].median_u, cov[1].median_u
        );
    }
}
