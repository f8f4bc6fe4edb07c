//! Metric accuracy against closed-form answers (docs/targets.md, "Metric accuracy"): the worst and
//! RMS error of braking time, braking distance and MFDD over many seeded logs, clean and noisy, at
//! 100 Hz and 1 kHz, with the onset known between samples (trigger event); then peak deceleration
//! and coordination time from speeds and an accelerometer as real sensors record them, against the
//! 0.1 s finite difference of the first release.
//!
//! `cargo bench --bench accuracy` (BENCH_SEEDS, default 200).

#[path = "../tests/common/mod.rs"]
mod common;
#[path = "../tests/common/sensors.rs"]
mod sensors;

use brakeval::metrics_config::{DecelSource, MetricsConfig};
use brakeval::run::{Run, Signal};
use brakeval::signal::window_slope;
use common::{LogSpec, Profile};
use sensors::{Logged, Sensor, CENTI_KMH};

struct Stats {
    worst: f64,
    sum_sq: f64,
    n: usize,
}

impl Stats {
    fn new() -> Self {
        Stats {
            worst: 0.0,
            sum_sq: 0.0,
            n: 0,
        }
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

/// The profile's deceleration at `t`, m/s².
fn decel_at(p: &Profile, t: f64) -> f64 {
    let tau = t - (p.t0_s + p.delay_s);
    if tau <= 0.0 || t >= p.t_standstill() {
        0.0
    } else {
        p.decel_mps2 * (tau / p.ramp_s).min(1.0)
    }
}

/// A way of recording a stop: the log's rate, and what its channels are made of.
struct Scenario {
    name: &'static str,
    log_hz: f64,
    speed: Option<(Sensor, Logged)>,
    white_noise_mps: f64,
    accelerometer: Option<Sensor>,
}

impl Scenario {
    fn run(&self, p: &Profile, seed: u64) -> Run {
        let spec = LogSpec {
            noise_mps: self.white_noise_mps,
            seed,
            ..LogSpec::road(vec![*p], self.log_hz)
        };
        let mut run = spec.run();
        let phase = (seed % 97) as f64 * 0.00113;
        if let Some((sensor, logged)) = self.speed {
            Sensor {
                phase_s: phase,
                seed,
                ..sensor
            }
            .record(&mut run, Signal::VehicleSpeed, &|t| p.speed(t), logged);
        }
        if let Some(sensor) = self.accelerometer {
            Sensor { seed, ..sensor }.record(
                &mut run,
                Signal::AccelX,
                &|t| -decel_at(p, t),
                Logged::OwnRate,
            );
        }
        run
    }
}

fn real_sensors(seeds: u64) {
    // CAN frames reach the logger up to 2 ms late.
    let can = |rate_hz, quantum, logged| {
        Some((
            Sensor {
                jitter_s: 0.002,
                ..Sensor::new(rate_hz, quantum)
            },
            logged,
        ))
    };
    let scenarios = [
        Scenario {
            name: "1 kHz, clean",
            log_hz: 1000.0,
            speed: None,
            white_noise_mps: 0.0,
            accelerometer: None,
        },
        Scenario {
            name: "1 kHz, white noise 0.01 m/s",
            log_hz: 1000.0,
            speed: None,
            white_noise_mps: 0.01,
            accelerometer: None,
        },
        Scenario {
            name: "1 kHz, white noise 0.02 m/s",
            log_hz: 1000.0,
            speed: None,
            white_noise_mps: 0.02,
            accelerometer: None,
        },
        Scenario {
            name: "100 Hz, white noise 0.01 m/s",
            log_hz: 100.0,
            speed: None,
            white_noise_mps: 0.01,
            accelerometer: None,
        },
        Scenario {
            name: "CAN 10 Hz, 0.01 km/h, held at 1 kHz",
            log_hz: 1000.0,
            speed: can(10.0, CENTI_KMH, Logged::Held),
            white_noise_mps: 0.0,
            accelerometer: None,
        },
        Scenario {
            name: "CAN 30 Hz, 0.01 km/h, held at 1 kHz",
            log_hz: 1000.0,
            speed: can(30.0, CENTI_KMH, Logged::Held),
            white_noise_mps: 0.0,
            accelerometer: None,
        },
        Scenario {
            name: "CAN 50 Hz, 0.01 km/h, held at 1 kHz",
            log_hz: 1000.0,
            speed: can(50.0, CENTI_KMH, Logged::Held),
            white_noise_mps: 0.0,
            accelerometer: None,
        },
        Scenario {
            name: "CAN 30 Hz, 0.01 m/s, held at 1 kHz",
            log_hz: 1000.0,
            speed: can(30.0, 0.01, Logged::Held),
            white_noise_mps: 0.0,
            accelerometer: None,
        },
        Scenario {
            name: "CAN 30 Hz, 0.01 m/s + 0.005 m/s noise, held",
            log_hz: 1000.0,
            speed: Some((
                Sensor {
                    noise: 0.005,
                    jitter_s: 0.002,
                    ..Sensor::new(30.0, 0.01)
                },
                Logged::Held,
            )),
            white_noise_mps: 0.0,
            accelerometer: None,
        },
        Scenario {
            name: "CAN 30 Hz, 0.01 m/s, lines at 1 kHz",
            log_hz: 1000.0,
            speed: can(30.0, 0.01, Logged::Interpolated),
            white_noise_mps: 0.0,
            accelerometer: None,
        },
        Scenario {
            name: "CAN 30 Hz, 0.01 m/s, at 30 Hz",
            log_hz: 30.0,
            speed: Some((Sensor::new(30.0, 0.01), Logged::OwnRate)),
            white_noise_mps: 0.0,
            accelerometer: None,
        },
        Scenario {
            name: "CAN 10 Hz, 0.01 m/s, at 10 Hz",
            log_hz: 10.0,
            speed: Some((Sensor::new(10.0, 0.01), Logged::OwnRate)),
            white_noise_mps: 0.0,
            accelerometer: None,
        },
        Scenario {
            name: "accelerometer 1 kHz, 0.2 m/s² noise",
            log_hz: 1000.0,
            speed: None,
            white_noise_mps: 0.0,
            accelerometer: Some(Sensor {
                noise: 0.2,
                ..Sensor::new(1000.0, 0.0)
            }),
        },
    ];
    println!("\npeak deceleration and coordination time, {seeds} logs per row (v0 50–100 km/h, 3–9 m/s²; the sensor's");
    println!("phase against the onset drawn per log, CAN frames up to 2 ms late); \"0.1 s diff\": the first release's");
    println!("finite difference, for comparison\n");
    println!(
        "{:<44} | {:>10} {:>10} {:>13} | {:>11} {:>11} | {:>8}",
        "recording",
        "peak worst",
        "peak mean",
        "0.1 s diff worst",
        "coord worst",
        "coord mean",
        "window"
    );
    for sc in &scenarios {
        let cfg = MetricsConfig {
            decel_source: if sc.accelerometer.is_some() {
                DecelSource::Accel
            } else {
                DecelSource::Speed
            },
            ..MetricsConfig::default()
        };
        let (mut peak, mut coordination, mut old_peak) = (Stats::new(), Stats::new(), Stats::new());
        let (mut peak_sum, mut coordination_sum, mut widths) = (0.0, 0.0, Vec::new());
        for seed in 0..seeds {
            let u = |k: u64| ((seed * 7919 + k * 104729) % 1000) as f64 / 1000.0;
            let p = Profile::new(50.0 + 50.0 * u(1), 1.0 + 0.1 * u(2), 3.0 + 6.0 * u(3));
            let run = sc.run(&p, seed);
            let stops = brakeval::metrics::compute(&run, &cfg).expect("figures");
            let s = &stops[0];
            let e_peak = s.peak_decel_mps2.unwrap() / p.decel_mps2 - 1.0;
            let e_coordination = s.coordination_time_s.unwrap() - p.coordination_time_s();
            peak.add(e_peak);
            coordination.add(e_coordination);
            peak_sum += e_peak;
            coordination_sum += e_coordination;
            let note = &s.notes["peak_decel_mps2"];
            if let Some(w) = note
                .split(" over ")
                .nth(1)
                .and_then(|r| r.split(' ').next())
                .and_then(|w| w.parse::<f64>().ok())
            {
                widths.push(w);
            }
            // The first release: the speed's drop over a centred 0.1 s, its maximum over the stop.
            let speed = run.get(Signal::VehicleSpeed).unwrap();
            let old = window_slope(&run.time_s, speed, 0.05);
            let old_max = run
                .time_s
                .iter()
                .zip(&old)
                .filter(|(&t, _)| t >= p.t0_s && t <= p.t_standstill())
                .map(|(_, &a)| -a)
                .fold(f64::MIN, f64::max);
            old_peak.add(old_max / p.decel_mps2 - 1.0);
        }
        widths.sort_by(f64::total_cmp);
        let window = match (widths.first(), widths.last()) {
            (Some(a), Some(b)) if a == b => format!("{a} s"),
            (Some(a), Some(b)) => format!("{a}–{b} s"),
            _ => "—".into(),
        };
        println!(
            "{:<44} | {:>9.2}% {:>+9.2}% {:>15.1}% | {:>9.1}ms {:>+9.1}ms | {:>8}",
            sc.name,
            peak.worst * 100.0,
            peak_sum / seeds as f64 * 100.0,
            old_peak.worst * 100.0,
            coordination.worst * 1e3,
            coordination_sum / seeds as f64 * 1e3,
            window
        );
    }
    println!("\nthe accelerometer row reads --decel-source accel; its \"0.1 s diff\" is of the clean speed");
}

fn main() {
    let seeds: u64 = std::env::var("BENCH_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let cfg = MetricsConfig::default();
    println!("brakeval metric accuracy against closed form, {seeds} logs per row (onset t0 drawn between samples,");
    println!(
        "v0 50–100 km/h, deceleration 3–9 m/s², 0.12 s pressure build-up, 0.15 s jerk ramp)\n"
    );
    println!(
        "{:>7} {:>10} | {:>11} {:>11} | {:>11} {:>11} | {:>10} {:>10}",
        "rate",
        "noise m/s",
        "time worst",
        "time RMS",
        "dist worst",
        "dist RMS",
        "MFDD worst",
        "MFDD RMS"
    );
    for (rate, noise) in [
        (100.0, 0.0),
        (1000.0, 0.0),
        (100.0, 0.003),
        (100.0, 0.01),
        (1000.0, 0.01),
        (1000.0, 0.03),
    ] {
        let (mut time, mut dist, mut mfdd) = (Stats::new(), Stats::new(), Stats::new());
        for seed in 0..seeds {
            // Deterministic spread of conditions from the seed.
            let u = |k: u64| ((seed * 7919 + k * 104729) % 1000) as f64 / 1000.0;
            let p = Profile::new(50.0 + 50.0 * u(1), 1.0 + 0.1 * u(2), 3.0 + 6.0 * u(3));
            let spec = LogSpec {
                noise_mps: noise,
                seed,
                ..LogSpec::road(vec![p], rate)
            };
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
    println!(
        "\ntargets: braking time within 1 ms, braking distance within 10 mm, MFDD within 0.5 %"
    );
    real_sensors(seeds);
}
