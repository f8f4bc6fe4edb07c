//! How often a stop's true error lies within 1, 2 and 3 of its stated standard uncertainties, over
//! seeded noisy logs whose answers are known in closed form (the accuracy benchmark's generator):
//! shared by the coverage benchmark and its test.

use brakeval::metrics_config::MetricsConfig;
use brakeval::run::Wheel;

use crate::common::{LogSpec, Onset, Profile, SLIPS};

/// One way of recording the stops.
#[derive(Debug, Clone, Copy)]
pub struct Recording {
    pub rate_hz: f64,
    pub noise_mps: f64,
    pub onset: Onset,
}

/// A figure's coverage over many logs.
#[derive(Debug, Clone)]
pub struct Coverage {
    pub key: &'static str,
    /// Logs with the figure and its uncertainty.
    pub n: usize,
    /// How many had |error| ≤ 1, 2, 3 u.
    pub within: [usize; 3],
    /// Median stated u and RMS true error, in the figure's unit.
    pub median_u: f64,
    pub rms_error: f64,
}

impl Coverage {
    /// The share within `k` u, %.
    pub fn share_pct(&self, k: usize) -> f64 {
        100.0 * self.within[k - 1] as f64 / self.n.max(1) as f64
    }
}

/// The figures whose coverage is measured, with their true value for a profile.
pub const KEYS: [&str; 10] = [
    "t0_s",
    "v0_kmh",
    "braking_time_s",
    "braking_distance_m",
    "mean_decel_mps2",
    "mfdd_mps2",
    "z_al",
    "adhesion_utilization",
    "slip_rms_pct",
    "slip_optimal_pct",
];

fn truth(p: &Profile, key: &str, mu: f64, slip_wheels: &[usize]) -> f64 {
    let t_b = p.t0_s + p.delay_s;
    match key {
        "t0_s" => p.t0_s,
        "v0_kmh" => p.v0_mps * 3.6,
        "braking_time_s" => p.braking_time_s(0.5),
        "braking_distance_m" => p.braking_distance_m(0.5),
        "mean_decel_mps2" => p.v0_mps / p.braking_time_s(0.5),
        "mfdd_mps2" => p.mfdd_mps2(),
        "z_al" => p.z_al(),
        "adhesion_utilization" => p.z_al() / mu,
        "slip_rms_pct" => {
            let (a, b) = p.window_40_20();
            slip_wheels
                .iter()
                .map(|&w| SLIPS[w].rms_pct(a, b, t_b))
                .sum::<f64>()
                / slip_wheels.len() as f64
        }
        "slip_optimal_pct" => {
            let (a, b) = p.window_40_20();
            slip_wheels
                .iter()
                .map(|&w| SLIPS[w].optimal_pct_on(a, b, t_b, 100_000))
                .sum::<f64>()
                / slip_wheels.len() as f64
        }
        _ => unreachable!("no closed form for {key}"),
    }
}

/// Coverage of each of `keys` over `seeds` logs recorded as `rec`.
pub fn measure(rec: Recording, seeds: u64, keys: &[&'static str]) -> Vec<Coverage> {
    let cfg = MetricsConfig::default();
    // The headline slip: one wheel's, or the mean of the four.
    let slip_wheels: Vec<usize> = match cfg.wheel {
        brakeval::metrics_config::WheelChoice::One(w) => vec![w.index()],
        brakeval::metrics_config::WheelChoice::Mean => {
            Wheel::ALL.iter().map(|w| w.index()).collect()
        }
    };
    let mut out: Vec<(Coverage, Vec<f64>, f64)> = keys
        .iter()
        .map(|&key| {
            (
                Coverage {
                    key,
                    n: 0,
                    within: [0; 3],
                    median_u: f64::NAN,
                    rms_error: f64::NAN,
                },
                Vec::new(),
                0.0,
            )
        })
        .collect();
    for seed in 0..seeds {
        // The accuracy benchmark's spread of conditions.
        let u = |k: u64| ((seed * 7919 + k * 104729) % 1000) as f64 / 1000.0;
        let p = Profile::new(50.0 + 50.0 * u(1), 1.0 + 0.1 * u(2), 3.0 + 6.0 * u(3));
        let spec = LogSpec {
            noise_mps: rec.noise_mps,
            seed,
            onset: rec.onset,
            start_s: 0.000_37 * (seed % 29) as f64,
            ..LogSpec::road(vec![p], rec.rate_hz)
        };
        let mu = spec.mu.unwrap();
        let stops = brakeval::metrics::compute(&spec.run(), &cfg).expect("figures");
        let s = &stops[0];
        let json = serde_json::to_value(s).unwrap();
        for (cov, us, sq) in out.iter_mut() {
            let (Some(value), Some(&stated)) = (json[cov.key].as_f64(), s.uncertainty.get(cov.key))
            else {
                continue;
            };
            let error = value - truth(&p, cov.key, mu, &slip_wheels);
            cov.n += 1;
            for k in 1..=3 {
                if error.abs() <= k as f64 * stated {
                    cov.within[k - 1] += 1;
                }
            }
            us.push(stated);
            *sq += error * error;
        }
    }
    out.into_iter()
        .map(|(mut cov, mut us, sq)| {
            us.sort_by(f64::total_cmp);
            cov.median_u = us.get(us.len() / 2).copied().unwrap_or(f64::NAN);
            cov.rms_error = (sq / cov.n.max(1) as f64).sqrt();
            cov
        })
        .collect()
}
