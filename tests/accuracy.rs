//! Figures against answers known in closed form (docs/targets.md, "Metric accuracy"): stops with a
//! pressure-build delay, a jerk ramp and constant deceleration, at 100 Hz and 1 kHz, with and
//! without noise, as CSV and MCAP, on the road and on the bench; slip traces with computable RMS
//! and 10–20 % share.

mod common;

use std::path::Path;

use common::*;

const STOP_SPEED_KMH: f64 = 0.5;

#[derive(Debug, Clone, Copy)]
enum Format {
    Csv,
    Mcap,
}

fn write(spec: &LogSpec, format: Format, dir: &Path, name: &str) -> std::path::PathBuf {
    let run = spec.run();
    match format {
        Format::Csv => write_csv(&run, dir, &format!("{name}.csv")),
        Format::Mcap => write_mcap(&run, dir, &format!("{name}.mcap")),
    }
}

/// Tolerances of one accuracy check.
struct Tol {
    distance_m: f64,
    time_s: f64,
    rel: f64,
    coordination_s: f64,
}

/// docs/targets.md ("Metric accuracy"): distance within 1 cm, time within 1 ms, MFDD within 0.5 %.
/// The coordination time (not among those targets) carries the bias of the 0.1 s deceleration
/// window at the ramp's end.
const TARGETS: Tol = Tol {
    distance_m: 0.01,
    time_s: 0.001,
    rel: 0.005,
    coordination_s: 0.002,
};

/// With noise, the coordination time rests on a deceleration differentiated from a noisy speed:
/// √2·σ/0.1 s ≈ 0.14 m/s² at σ = 0.01 m/s, crossed on a 40 m/s³ ramp: about 3.5 ms per sigma.
const NOISY: Tol = Tol {
    coordination_s: 0.011,
    ..TARGETS
};

fn check_stop(stop: &serde_json::Value, p: &Profile, tol: &Tol, what: &str) {
    let close = |key: &str, got: f64, want: f64, abs: f64| {
        assert!(
            (got - want).abs() <= abs,
            "{what}: {key} = {got}, closed form {want}, |error| {:.3e} > {abs:e}",
            (got - want).abs()
        );
    };
    close("v0_kmh", num(stop, "v0_kmh"), p.v0_mps * 3.6, 0.05);
    close(
        "braking_time_s",
        num(stop, "braking_time_s"),
        p.braking_time_s(STOP_SPEED_KMH),
        tol.time_s,
    );
    close(
        "braking_distance_m",
        num(stop, "braking_distance_m"),
        p.braking_distance_m(STOP_SPEED_KMH),
        tol.distance_m,
    );
    close(
        "mfdd_mps2",
        num(stop, "mfdd_mps2"),
        p.mfdd_mps2(),
        tol.rel * p.mfdd_mps2(),
    );
    close("z_al", num(stop, "z_al"), p.z_al(), tol.rel * p.z_al());
    close(
        "coordination_time_s",
        num(stop, "coordination_time_s"),
        p.coordination_time_s(),
        tol.coordination_s,
    );
    let mean = p.v0_mps / p.braking_time_s(STOP_SPEED_KMH);
    close(
        "mean_decel_mps2",
        num(stop, "mean_decel_mps2"),
        mean,
        tol.rel * mean,
    );
}

fn one_stop() -> Profile {
    // Onset between samples at both rates.
    Profile::new(50.0, 1.23456, 6.0)
}

#[test]
fn clean_road_stop_meets_the_design_targets_at_100_hz_and_1_khz() {
    let dir = scratch();
    for rate in [100.0, 1000.0] {
        for format in [Format::Csv, Format::Mcap] {
            let spec = LogSpec::road(vec![one_stop()], rate);
            let path = write(&spec, format, dir.path(), &format!("road_{rate}"));
            let stops = metrics_json(&[&path], &[]);
            assert_eq!(stops.len(), 1);
            let stop = &stops[0];
            assert_eq!(stop["onset"], "trigger_event");
            assert!((num(stop, "t0_s") - 1.23456).abs() < 1e-9);
            check_stop(
                stop,
                &one_stop(),
                &TARGETS,
                &format!("{format:?} {rate} Hz"),
            );
            // The plateau is reached and held: the peak is the set deceleration.
            assert!(
                (num(stop, "peak_decel_mps2") - 6.0).abs() < 0.01 * 6.0,
                "peak {}",
                stop["peak_decel_mps2"]
            );
            // k from the MCAP metadata (a CSV carries none), ε = z_AL / k.
            if let Format::Mcap = format {
                assert!(
                    (num(stop, "adhesion_utilization") - num(stop, "z_al") / 0.78).abs() < 1e-12
                );
            }
        }
    }
}

#[test]
fn noisy_road_stop_meets_the_design_targets() {
    // White noise on every speed: 0.01 m/s (0.036 km/h) at 1 kHz, 0.003 m/s (0.01 km/h, the
    // resolution of a 100 Hz GNSS speed sensor) at 100 Hz.
    let dir = scratch();
    for (rate, noise) in [(1000.0, 0.01), (100.0, 0.003)] {
        for seed in [1, 2, 3] {
            let spec = LogSpec {
                noise_mps: noise,
                seed,
                ..LogSpec::road(vec![one_stop()], rate)
            };
            let path = write(
                &spec,
                Format::Mcap,
                dir.path(),
                &format!("noisy_{rate}_{seed}"),
            );
            let stops = metrics_json(&[&path], &[]);
            check_stop(
                &stops[0],
                &one_stop(),
                &NOISY,
                &format!("noisy {rate} Hz seed {seed}"),
            );
        }
    }
}

#[test]
fn heavier_noise_at_100_hz_stays_within_its_statistical_bound() {
    // At 100 Hz with 0.01 m/s of noise, the stop's end can be timed no better than about 1 ms
    // (one sigma of a straight line fitted to the ~11 samples of the last 0.1 s at 6 m/s²), so the
    // bound here is three sigma. Distance and MFDD still meet the design targets.
    let dir = scratch();
    let tol = Tol {
        time_s: 0.003,
        ..NOISY
    };
    for seed in 1..=5 {
        let spec = LogSpec {
            noise_mps: 0.01,
            seed,
            ..LogSpec::road(vec![one_stop()], 100.0)
        };
        let path = write(&spec, Format::Csv, dir.path(), &format!("noisy100_{seed}"));
        let stops = metrics_json(&[&path], &[]);
        check_stop(
            &stops[0],
            &one_stop(),
            &tol,
            &format!("noisy 100 Hz seed {seed}"),
        );
    }
}

#[test]
fn other_decelerations_and_speeds() {
    let dir = scratch();
    for (v0, decel) in [(80.0, 8.0), (50.0, 2.2), (100.0, 9.0)] {
        let p = Profile::new(v0, 0.777, decel);
        let spec = LogSpec::road(vec![p], 1000.0);
        let path = write(&spec, Format::Csv, dir.path(), &format!("v{v0}_a{decel}"));
        let stops = metrics_json(&[&path], &[]);
        check_stop(
            &stops[0],
            &p,
            &TARGETS,
            &format!("{v0} km/h at {decel} m/s²"),
        );
    }
}

#[test]
fn two_stops_in_one_log_are_both_found() {
    let first = Profile::new(50.0, 1.0051, 6.0);
    let second = Profile::new(60.0, first.t_standstill() + 6.0037, 4.0);
    let dir = scratch();
    for format in [Format::Csv, Format::Mcap] {
        let spec = LogSpec::road(vec![first, second], 100.0);
        let path = write(&spec, format, dir.path(), "two");
        let stops = metrics_json(&[&path], &[]);
        assert_eq!(stops.len(), 2, "{format:?}");
        check_stop(&stops[0], &first, &TARGETS, "first stop");
        check_stop(&stops[1], &second, &TARGETS, "second stop");
        assert_eq!(stops[1]["stop"], 2);
    }
}

#[test]
fn pedal_force_threshold_gives_the_onset_between_samples() {
    let dir = scratch();
    let spec = LogSpec {
        onset: Onset::Pedal,
        ..LogSpec::road(vec![one_stop()], 100.0)
    };
    let path = write(&spec, Format::Csv, dir.path(), "pedal");
    let stops = metrics_json(&[&path], &[]);
    assert_eq!(stops[0]["onset"], "pedal_force");
    assert!(
        (num(&stops[0], "t0_s") - 1.23456).abs() < 1e-9,
        "t0 {}",
        stops[0]["t0_s"]
    );
    check_stop(&stops[0], &one_stop(), &TARGETS, "pedal onset");
}

#[test]
fn sampled_trigger_is_known_to_one_sample_and_says_so() {
    let dir = scratch();
    let spec = LogSpec {
        onset: Onset::Sampled,
        ..LogSpec::road(vec![one_stop()], 100.0)
    };
    let path = write(&spec, Format::Csv, dir.path(), "sampled");
    let stop = &metrics_json(&[&path], &[])[0];
    assert_eq!(stop["onset"], "trigger_sample");
    // The first sample with the trigger on: 1.24 s; the edge lies in the sample period before it.
    assert!((num(stop, "t0_s") - 1.24).abs() < 1e-9);
    assert!((num(stop, "onset_uncertainty_s") - 0.01).abs() < 1e-9);
    assert!(stop["notes"]["onset"]
        .as_str()
        .unwrap()
        .contains("one sample period"));
    // Time is short by the onset's lateness; distance by the way travelled in it.
    let late = 1.24 - 1.23456;
    let p = one_stop();
    assert!((num(stop, "braking_time_s") - (p.braking_time_s(STOP_SPEED_KMH) - late)).abs() < 1e-3);
    assert!(
        (num(stop, "braking_distance_m")
            - (p.braking_distance_m(STOP_SPEED_KMH) - late * p.v0_mps))
            .abs()
            < 0.01
    );
}

/// Slip figures of every wheel against the closed form, over the true 40→20 km/h window.
fn check_slip(stop: &serde_json::Value, p: &Profile, rms_tol: f64, share_tol: f64, what: &str) {
    let (a, b) = p.window_40_20();
    let t_b = p.t0_s + p.delay_s;
    let mut rms_sum = 0.0;
    for (i, wheel) in ["fl", "fr", "rl", "rr"].iter().enumerate() {
        let figures = &stop["wheels"][wheel];
        let rms = figures["slip_rms_pct"]
            .as_f64()
            .unwrap_or_else(|| panic!("{what}: no slip for {wheel}: {}", stop["notes"]));
        let share = figures["slip_optimal_pct"].as_f64().unwrap();
        let want_rms = SLIPS[i].rms_pct(a, b, t_b);
        let want_share = SLIPS[i].optimal_pct(a, b, t_b);
        assert!(
            (rms - want_rms).abs() < rms_tol,
            "{what} {wheel}: RMS {rms} vs {want_rms}"
        );
        assert!(
            (share - want_share).abs() < share_tol,
            "{what} {wheel}: share {share} vs {want_share}"
        );
        rms_sum += want_rms;
    }
    // Headline: the mean of the wheels.
    assert!((num(stop, "slip_rms_pct") - rms_sum / 4.0).abs() < rms_tol);
}

#[test]
fn road_slip_rms_and_optimal_share_match_the_closed_form() {
    let dir = scratch();
    for (rate, rms_tol, share_tol) in [(1000.0, 0.01, 0.2), (100.0, 0.1, 1.0)] {
        let spec = LogSpec::road(vec![one_stop()], rate);
        let path = write(&spec, Format::Mcap, dir.path(), &format!("slip_{rate}"));
        let stop = &metrics_json(&[&path], &[])[0];
        check_slip(
            stop,
            &one_stop(),
            rms_tol,
            share_tol,
            &format!("road {rate} Hz"),
        );
    }
}

#[test]
fn bench_slip_is_measured_against_each_wheels_own_drum() {
    let dir = scratch();
    let spec = LogSpec::bench(vec![one_stop()], 1000.0);
    for format in [Format::Csv, Format::Mcap] {
        let path = write(&spec, format, dir.path(), "bench");
        let stop = &metrics_json(&[&path], &[])[0];
        assert_eq!(stop["source"], "bench");
        // The drums' mean is the profile (offsets sum to zero): vehicle figures are exact.
        check_stop(stop, &one_stop(), &TARGETS, &format!("bench {format:?}"));
        check_slip(stop, &one_stop(), 0.01, 0.2, &format!("bench {format:?}"));
    }
    // The test can tell the references apart: against the drums' mean the fl wheel (drum +2 %)
    // would show about 1.7 percentage points more slip, far outside the tolerance above.
    let (a, b) = one_stop().window_40_20();
    let own = SLIPS[0].rms_pct(a, b, one_stop().t0_s + one_stop().delay_s);
    let wrong = SlipTrace {
        mean_pct: 100.0 - (100.0 - SLIPS[0].mean_pct) * (1.0 + DRUM_OFFSETS[0]),
        ..SLIPS[0]
    };
    assert!((wrong.rms_pct(a, b, one_stop().t0_s + one_stop().delay_s) - own).abs() > 1.0);
}

#[test]
fn noisy_bench_stop_at_1_khz() {
    let dir = scratch();
    let spec = LogSpec {
        noise_mps: 0.01,
        ..LogSpec::bench(vec![one_stop()], 1000.0)
    };
    let path = write(&spec, Format::Mcap, dir.path(), "bench_noisy");
    let stop = &metrics_json(&[&path], &[])[0];
    check_stop(stop, &one_stop(), &NOISY, "noisy bench");
    // Noise of 0.01 m/s at ~8 m/s is ~0.1 % slip per sample; the window's RMS barely moves.
    check_slip(stop, &one_stop(), 0.05, 1.0, "noisy bench");
}

/// The closed-form stop of tests/fixtures/make_py_reference.py: its profile and truth.
fn py_reference() -> (Profile, serde_json::Value) {
    let root = repo_root().join("tests/fixtures");
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("py_reference.json")).unwrap())
            .unwrap();
    let f = |k: &str| truth[k].as_f64().unwrap();
    let p = Profile {
        v0_mps: f("v0_mps"),
        t0_s: f("t0_s"),
        delay_s: f("delay_s"),
        ramp_s: f("ramp_s"),
        decel_mps2: f("decel_mps2"),
    };
    (p, truth)
}

/// The reference stop's figures, slip included: mean + A·sin(2π·8 Hz·(t − t_b)) on every wheel,
/// within `slip_pct` of its RMS over 40→20 km/h.
fn check_reference_stop(
    stop: &serde_json::Value,
    p: &Profile,
    truth: &serde_json::Value,
    slip_pct: f64,
    name: &str,
) {
    assert_eq!(num(stop, "k"), 0.78);
    check_stop(stop, p, &TARGETS, name);
    let f = |k: &str| truth[k].as_f64().unwrap();
    let (a, b) = p.window_40_20();
    for wheel in ["fl", "fr", "rl", "rr"] {
        let trace = SlipTrace {
            mean_pct: truth["slip_mean"][wheel].as_f64().unwrap() * 100.0,
            amp_pct: f("slip_amplitude") * 100.0,
            freq_hz: f("slip_frequency_hz"),
        };
        let rms = stop["wheels"][wheel]["slip_rms_pct"].as_f64().unwrap();
        let want = trace.rms_pct(a, b, p.t0_s + p.delay_s);
        assert!(
            (rms - want).abs() < slip_pct,
            "{name} {wheel}: {rms} vs {want}"
        );
    }
}

#[test]
fn python_written_mcap_reads_with_closed_form_figures() {
    // Written by the PyPI `mcap` package (tests/fixtures/make_py_reference.py), not by brakeval.
    let root = repo_root().join("tests/fixtures");
    let (p, truth) = py_reference();
    for name in ["py_reference_zstd.mcap", "py_reference_lz4.mcap"] {
        let stops = metrics_json(&[&root.join(name)], &[]);
        assert_eq!(stops.len(), 1);
        let stop = &stops[0];
        assert_eq!(stop["source"], "road");
        assert_eq!(stop["condition"], "high");
        // The wheels at 200 Hz, put on the 100 Hz /vehicle time base.
        check_reference_stop(stop, &p, &truth, 0.1, name);
    }
}

#[test]
fn ros2_and_protobuf_mcap_written_by_python_read_with_closed_form_figures() {
    // The same stop as py_reference_*.mcap, as a ROS 2 bag (mcap-ros2-support: CDR, Odometry,
    // header stamps, a float64[4] array) and as a protobuf log (mcap-protobuf-support: Timestamp,
    // nested and repeated fields, proto3 defaults), by tests/fixtures/make_stack_reference.py.
    let root = repo_root().join("tests/fixtures");
    let (p, truth) = py_reference();
    let stack: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("stack_reference.json")).unwrap())
            .unwrap();
    let epoch_s = stack["epoch_s"].as_f64().unwrap();
    for name in ["ros2_reference", "protobuf_reference"] {
        let map = root.join(format!("{name}.toml"));
        let stops = metrics_json(
            &[&root.join(format!("{name}.mcap"))],
            &["--map", map.to_str().unwrap()],
        );
        assert_eq!(stops.len(), 1, "{name}");
        let stop = &stops[0];
        assert_eq!(stop["onset"], "trigger_event", "{name}");
        // Timed by the stamps, not by the recorder's log time (2–7 ms late, drifting).
        assert!(
            (num(stop, "t0_s") - (epoch_s + p.t0_s)).abs() < 1e-6,
            "{name}: t0 {}",
            num(stop, "t0_s") - epoch_s
        );
        // The protobuf log has its wheels at 100 Hz, the bag at 200 Hz.
        check_reference_stop(stop, &p, &truth, 0.15, name);
    }
}

#[test]
fn source_is_inferred_from_drum_channels_when_metadata_is_silent() {
    let dir = scratch();
    let mut run = LogSpec::bench(vec![one_stop()], 100.0).run();
    run.meta.source = None;
    let path = write_csv(&run, dir.path(), "nometa.csv");
    let stop = &metrics_json(&[&path], &[])[0];
    assert_eq!(stop["source"], "bench");
}

#[test]
fn a_csv_larger_than_one_parse_slice_gives_the_same_figures_as_mcap() {
    // CSV is parsed in 8 MiB slices cut at line ends: a longer log must read as one.
    let mut stops = vec![Profile::new(50.0, 2.3456, 6.0)];
    for k in 1..4 {
        let prev = *stops.last().unwrap();
        stops.push(Profile::new(
            50.0 + 10.0 * k as f64,
            prev.t_standstill() + 12.0 + 0.0013 * k as f64,
            5.0,
        ));
    }
    let spec = LogSpec {
        noise_mps: 0.01,
        ..LogSpec::bench(stops.clone(), 1000.0)
    };
    let run = spec.run();
    let dir = scratch();
    let csv = write_csv(&run, dir.path(), "long.csv");
    let mcap = write_mcap(&run, dir.path(), "long.mcap");
    assert!(
        std::fs::metadata(&csv).unwrap().len() > 8 << 20,
        "the CSV must span several slices"
    );
    let from_csv = metrics_json(&[&csv], &[]);
    let from_mcap = metrics_json(&[&mcap], &[]);
    assert_eq!(from_csv.len(), stops.len());
    for (i, (a, b)) in from_csv.iter().zip(&from_mcap).enumerate() {
        for key in [
            "v0_kmh",
            "braking_time_s",
            "braking_distance_m",
            "mfdd_mps2",
            "z_al",
            "slip_rms_pct",
        ] {
            assert!(
                (num(a, key) - num(b, key)).abs() < 1e-9,
                "stop {i} {key}: CSV {} vs MCAP {}",
                a[key],
                b[key]
            );
        }
        check_stop(a, &stops[i], &NOISY, &format!("long log stop {i}"));
    }
}
