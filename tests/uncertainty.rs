//! The standard uncertainty of a stop's figures (docs/figures.md, "Uncertainty"): its coverage
//! over noisy logs with answers in closed form, its size on clean logs, and where it is shown.

mod common;
#[path = "common/coverage.rs"]
mod coverage;

use common::*;
use coverage::{measure, Recording, KEYS};

/// Over seeded noisy logs, the share of true errors within 1, 2 and 3 u is near 68, 95 and
/// 99.7 %: within what 120 logs can tell (a binomial's 2σ at 68 % is ±8.5 points).
#[test]
fn stated_uncertainties_cover_the_true_errors() {
    let recordings = [
        Recording {
            rate_hz: 1000.0,
            noise_mps: 0.03,
            onset: Onset::Event,
        },
        Recording {
            rate_hz: 100.0,
            noise_mps: 0.01,
            onset: Onset::Pedal,
        },
    ];
    let mut failures = Vec::new();
    for rec in recordings {
        for c in measure(rec, 120, &KEYS) {
            if c.key == "t0_s" {
                continue; // exact and interpolated onsets: u and error both about 0
            }
            assert_eq!(
                c.n, 120,
                "{}: a stop without the figure or its uncertainty",
                c.key
            );
            let (one, two, three) = (c.share_pct(1), c.share_pct(2), c.share_pct(3));
            if !(58.0..=80.0).contains(&one) || two < 88.0 || three < 97.0 {
                failures.push(format!(
                    "{rec:?} {}: {one:.1} / {two:.1} / {three:.1} % (u {:.2e}, RMS error {:.2e})",
                    c.key, c.median_u, c.rms_error
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "coverage off:\n{}",
        failures.join("\n")
    );
}

/// A sampled trigger's onset error is uniform over one period before the first sample: its u is
/// that error's RMS, period/√3, and every error is within 2 u.
#[test]
fn a_sampled_trigger_onset_is_known_to_its_period() {
    let c = measure(
        Recording {
            rate_hz: 100.0,
            noise_mps: 0.0,
            onset: Onset::Sampled,
        },
        60,
        &["t0_s"],
    )
    .remove(0);
    assert!(
        (c.median_u - 0.01 / 3f64.sqrt()).abs() < 1e-6,
        "u(t0) {}",
        c.median_u
    );
    assert_eq!(c.share_pct(2), 100.0);
    assert!(
        (40.0..75.0).contains(&c.share_pct(1)),
        "{} % within 1 u",
        c.share_pct(1)
    );
}

/// On clean 1 kHz logs the uncertainty of time stays below 1 ms and of distance below 1 cm.
#[test]
fn clean_logs_state_small_uncertainties() {
    for c in measure(
        Recording {
            rate_hz: 1000.0,
            noise_mps: 0.0,
            onset: Onset::Event,
        },
        20,
        &["braking_time_s", "braking_distance_m", "mfdd_mps2"],
    ) {
        assert_eq!(c.n, 20);
        let bound = match c.key {
            "braking_time_s" => 1e-3,
            "braking_distance_m" => 1e-2,
            _ => 1e-3,
        };
        assert!(
            c.median_u < bound && c.rms_error <= bound,
            "{}: u {} error {}",
            c.key,
            c.median_u,
            c.rms_error
        );
    }
}

/// JSON carries `uncertainty` keyed like the figures, CSV `u_` columns, Markdown "±".
#[test]
fn the_uncertainty_is_in_every_format() {
    let dir = scratch();
    let p = Profile::new(80.0, 1.0, 6.0);
    let run = LogSpec {
        noise_mps: 0.01,
        ..LogSpec::road(vec![p], 200.0)
    }
    .run();
    let log = write_csv(&run, dir.path(), "noisy.csv");

    let stops = metrics_json(&[&log], &["--mu", "0.78"]);
    let u = &stops[0]["uncertainty"];
    for key in [
        "t0_s",
        "v0_kmh",
        "braking_time_s",
        "braking_distance_m",
        "mfdd_mps2",
        "z_al",
        "adhesion_utilization",
        "slip_rms_pct",
        "wheels.rl.slip_rms_pct",
    ] {
        let value = u[key]
            .as_f64()
            .unwrap_or_else(|| panic!("no uncertainty for {key}: {u}"));
        assert!(value >= 0.0 && value.is_finite(), "{key}: {value}");
    }
    assert!(
        u["braking_distance_m"].as_f64().unwrap() > 0.0,
        "a noisy log's distance is not exact"
    );
    assert!(
        u.get("peak_decel_mps2").is_none(),
        "peak deceleration has no stated uncertainty"
    );

    let csv = metrics(&[&log], &["--format", "csv"]);
    assert_eq!(csv.status, 0, "{}", csv.stderr);
    let mut reader = ::csv::Reader::from_reader(csv.stdout.as_bytes());
    let header = reader.headers().unwrap().clone();
    let row = reader.records().next().unwrap().unwrap();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}: {header:?}"))
    };
    let u_distance: f64 = row[column("u_braking_distance_m")].parse().unwrap();
    assert_eq!(
        u_distance,
        u["braking_distance_m"].as_f64().unwrap(),
        "CSV and JSON state the same u"
    );
    assert!(
        header.iter().all(|h| h != "u_peak_decel_mps2"),
        "no column for a figure without an uncertainty"
    );
    assert!(header.iter().any(|h| h == "u_slip_rms_pct_fl"));

    let md = metrics(&[&log], &["--format", "md"]);
    assert_eq!(md.status, 0, "{}", md.stderr);
    assert!(md.stdout.contains(" ± "), "{}", md.stdout);
}

/// A figure a gap voids loses its uncertainty with it; a stop cut off has no time or distance u.
#[test]
fn a_null_figure_has_no_uncertainty() {
    let dir = scratch();
    let p = Profile::new(80.0, 1.0, 6.0);
    // The log ends a second into the stop: no end, no time, no distance.
    let run = LogSpec {
        duration_s: 2.0,
        noise_mps: 0.01,
        ..LogSpec::road(vec![p], 200.0)
    }
    .run();
    let log = write_csv(&run, dir.path(), "cut.csv");
    let stops = metrics_json(&[&log], &[]);
    let u = &stops[0]["uncertainty"];
    for key in [
        "t_end_s",
        "braking_time_s",
        "braking_distance_m",
        "mean_decel_mps2",
    ] {
        assert!(stops[0][key].is_null(), "{key} should be null");
        assert!(u.get(key).is_none(), "{key} is null but has u {}", u[key]);
    }
    assert!(u["v0_kmh"].as_f64().is_some());
}
