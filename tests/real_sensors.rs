//! Peak deceleration, coordination time and slip from channels as real sensors deliver them:
//! CAN speeds at 10, 30 and 50 Hz in 0.01 m/s or 0.01 km/h steps, held in a 1 kHz log, drawn as
//! lines on a 1 kHz time base or logged at their own rate; white noise of 0.02 m/s at 1 kHz; an
//! accelerometer with noise. Stops known in closed form (tests/common `Profile`: a 0.12 s
//! pressure build-up, a 0.15 s jerk ramp to 6 m/s², then constant to standstill), run through
//! the `brakeval` binary.
//!
//! What the estimator can do, and so what is asserted (worst errors over the phases and seeds
//! below; `cargo bench --bench accuracy` gives the spread over 200 stops per recording):
//! - peak deceleration within 2.5 % of the true 6 m/s² on clean CAN channels, within 3 % with
//!   noise (white 0.02 m/s at 1 kHz, 0.005 m/s on a CAN speed, CAN frames 2 ms late) and 1.5 %
//!   from the accelerometer. The maximum of an estimate with noise σ reads about 2.5 σ high;
//!   the window is sized for σ ≤ 0.75 % of the deceleration. (The 0.1 s finite difference of
//!   the first release read 8 m/s² on the jittered 30 Hz channel, +33 %.)
//! - coordination time (true 0.2325 s) within 8 ms at 30 and 50 Hz, with white noise and from
//!   the accelerometer, 10–12 ms with noise or jitter on a CAN speed; at 10 Hz, where the
//!   0.15 s rise of the deceleration lasts one and a half updates and the window must span four
//!   (0.4 s), it comes out 15–35 ms late (asserted within 55 ms).

mod common;
#[path = "common/sensors.rs"]
mod sensors;

use brakeval::run::Signal;
use common::*;
use sensors::{Logged, Sensor, CENTI_KMH};

const PEAK_DECEL_MPS2: f64 = 6.0;

fn one_stop() -> Profile {
    Profile::new(50.0, 1.23456, PEAK_DECEL_MPS2)
}

/// The profile's deceleration at `t`, m/s² (positive while braking).
fn decel_at(p: &Profile, t: f64) -> f64 {
    let tau = t - (p.t0_s + p.delay_s);
    if tau <= 0.0 || t >= p.t_standstill() {
        0.0
    } else {
        p.decel_mps2 * (tau / p.ramp_s).min(1.0)
    }
}

/// The figures of one log through the binary, and its stop.
fn measure(
    run: &brakeval::run::Run,
    dir: &std::path::Path,
    name: &str,
    extra: &[&str],
) -> serde_json::Value {
    let path = write_csv(run, dir, &format!("{name}.csv"));
    let stops = metrics_json(&[&path], extra);
    assert_eq!(stops.len(), 1, "{name}");
    stops[0].clone()
}

struct Errors {
    peak_rel: f64,
    coordination_s: f64,
}

fn errors(stop: &serde_json::Value, p: &Profile) -> Errors {
    Errors {
        peak_rel: num(stop, "peak_decel_mps2") / p.decel_mps2 - 1.0,
        coordination_s: num(stop, "coordination_time_s") - p.coordination_time_s(),
    }
}

fn peak_note(stop: &serde_json::Value) -> &str {
    stop["notes"]["peak_decel_mps2"]
        .as_str()
        .expect("a note on the peak deceleration")
}

fn reference_note(stop: &serde_json::Value) -> &str {
    stop["notes"]["reference"]
        .as_str()
        .expect("a note on the reference")
}

/// A CAN speed of the given rate and step, recorded as `logged`, for several phases of its
/// updates against the onset: the worst errors of peak and coordination time.
fn can_speed(rate_hz: f64, quantum: f64, logged: Logged, noise: f64) -> (f64, f64, String) {
    let dir = scratch();
    let p = one_stop();
    let (mut worst_peak, mut worst_coordination, mut notes) = (0.0f64, 0.0f64, String::new());
    for k in 0..4 {
        let log_hz = if logged == Logged::OwnRate {
            rate_hz
        } else {
            1000.0
        };
        // At its own rate the log's samples are the updates: shift the stop against them instead.
        let onset = p.t0_s + 0.0071 * k as f64;
        let p = Profile { t0_s: onset, ..p };
        let mut run = LogSpec::road(vec![p], log_hz).run();
        let sensor = Sensor {
            phase_s: 0.0037 + 0.0091 * k as f64,
            noise,
            seed: k,
            ..Sensor::new(rate_hz, quantum)
        };
        sensor.record(&mut run, Signal::VehicleSpeed, &|t| p.speed(t), logged);
        let stop = measure(&run, dir.path(), &format!("can_{rate_hz}_{k}"), &[]);
        let e = errors(&stop, &p);
        worst_peak = worst_peak.max(e.peak_rel.abs());
        worst_coordination = worst_coordination.max(e.coordination_s.abs());
        notes = format!("{}\n{}", peak_note(&stop), reference_note(&stop));
        eprintln!("{rate_hz} Hz q {quantum} {logged:?} noise {noise} phase {k}: peak {:+.2} %, coordination {:+.1} ms", 100.0 * e.peak_rel, 1e3 * e.coordination_s);
    }
    (worst_peak, worst_coordination, notes)
}

#[test]
fn can_speeds_held_in_a_1_khz_log() {
    for (rate_hz, peak_tol, coordination_tol) in [
        (10.0, 0.025, 0.055),
        (30.0, 0.025, 0.008),
        (50.0, 0.025, 0.008),
    ] {
        for quantum in [0.01, CENTI_KMH] {
            let (peak, coordination, note) = can_speed(rate_hz, quantum, Logged::Held, 0.0);
            assert!(
                peak <= peak_tol,
                "{rate_hz} Hz, step {quantum}: peak off by {:.2} %",
                100.0 * peak
            );
            assert!(
                coordination <= coordination_tol,
                "{rate_hz} Hz, step {quantum}: coordination off by {:.1} ms",
                1e3 * coordination
            );
            // The reference is read as straight lines through the updates, and the notes say so.
            assert!(note.contains(&format!("vehicle_speed_mps is held in the log (updates at {rate_hz:.0} Hz, held in a 1000 Hz log")), "{note}");
            assert!(
                note.contains("local linear fit to vehicle_speed_mps over "),
                "{note}"
            );
            assert!(
                note.contains(&format!("vehicle_speed_mps: updates at {rate_hz:.0} Hz")),
                "{note}"
            );
        }
    }
}

#[test]
fn a_jittered_30_hz_can_speed_reads_the_car() {
    // CAN frames reach the logger up to 2 ms late: a centred 0.1 s difference then spans three
    // updates or four, and reads up to a third high (8 m/s² for 6). The estimate reads the car.
    let dir = scratch();
    let p = one_stop();
    for seed in 1..=3 {
        let mut run = LogSpec::road(vec![p], 1000.0).run();
        let can = Sensor {
            phase_s: 0.0123,
            jitter_s: 0.002,
            seed,
            ..Sensor::new(30.0, 0.01)
        };
        can.record(
            &mut run,
            Signal::VehicleSpeed,
            &|t| p.speed(t),
            Logged::Held,
        );
        let speed = run.get(Signal::VehicleSpeed).unwrap();
        let difference = brakeval::signal::window_slope(&run.time_s, speed, 0.05);
        let old_peak = run
            .time_s
            .iter()
            .zip(&difference)
            .filter(|(&t, _)| t > p.t0_s && t < p.t_standstill())
            .map(|(_, &a)| -a)
            .fold(0.0, f64::max);
        assert!(
            old_peak > 1.25 * PEAK_DECEL_MPS2,
            "seed {seed}: the 0.1 s difference reads {old_peak}"
        );
        let stop = measure(&run, dir.path(), &format!("jitter_{seed}"), &[]);
        let e = errors(&stop, &p);
        eprintln!("jittered 30 Hz seed {seed}: 0.1 s difference {old_peak:.2} m/s²; peak {:+.2} %, coordination {:+.1} ms", 100.0 * e.peak_rel, 1e3 * e.coordination_s);
        assert!(
            e.peak_rel.abs() <= 0.03,
            "seed {seed}: peak off by {:.2} %",
            100.0 * e.peak_rel
        );
        assert!(
            e.coordination_s.abs() <= 0.01,
            "seed {seed}: coordination off by {:.1} ms",
            1e3 * e.coordination_s
        );
    }
}

#[test]
fn can_speeds_at_their_own_rate() {
    for (rate_hz, peak_tol, coordination_tol) in [
        (10.0, 0.025, 0.055),
        (30.0, 0.025, 0.008),
        (50.0, 0.025, 0.008),
    ] {
        for quantum in [0.01, CENTI_KMH] {
            let (peak, coordination, note) = can_speed(rate_hz, quantum, Logged::OwnRate, 0.0);
            assert!(
                peak <= peak_tol,
                "{rate_hz} Hz, step {quantum}: peak off by {:.2} %",
                100.0 * peak
            );
            assert!(
                coordination <= coordination_tol,
                "{rate_hz} Hz, step {quantum}: coordination off by {:.1} ms",
                1e3 * coordination
            );
            assert!(
                note.contains(&format!("updated at every sample ({rate_hz:.0} Hz)")),
                "{note}"
            );
        }
    }
}

#[test]
fn can_speeds_drawn_as_lines_on_a_1_khz_time_base() {
    // What ingest makes of a slower MCAP topic on a faster time base. (With a little noise on
    // the sensor: on a perfectly straight stretch the updates leave no corner to be found, and
    // the line is then taken sample by sample, which fits it just as well.)
    for (rate_hz, coordination_tol) in [(10.0, 0.055), (30.0, 0.008)] {
        let (peak, coordination, note) = can_speed(rate_hz, 0.01, Logged::Interpolated, 0.002);
        assert!(
            peak <= 0.025,
            "{rate_hz} Hz: peak off by {:.2} %",
            100.0 * peak
        );
        assert!(
            coordination <= coordination_tol,
            "{rate_hz} Hz: coordination off by {:.1} ms",
            1e3 * coordination
        );
        assert!(
            note.contains(&format!(
                "updates at {rate_hz:.0} Hz, straight lines between them on a 1000 Hz time base"
            )),
            "{note}"
        );
    }
}

#[test]
fn noisy_can_speeds() {
    // The sensor's own noise, 0.005 m/s, before rounding.
    for rate_hz in [30.0, 50.0] {
        let (peak, coordination, _) = can_speed(rate_hz, 0.01, Logged::Held, 0.005);
        assert!(
            peak <= 0.03,
            "{rate_hz} Hz: peak off by {:.2} %",
            100.0 * peak
        );
        assert!(
            coordination <= 0.012,
            "{rate_hz} Hz: coordination off by {:.1} ms",
            1e3 * coordination
        );
    }
}

#[test]
fn white_noise_at_1_khz() {
    let dir = scratch();
    let p = one_stop();
    for seed in 1..=5 {
        let spec = LogSpec {
            noise_mps: 0.02,
            seed,
            ..LogSpec::road(vec![p], 1000.0)
        };
        let stop = measure(&spec.run(), dir.path(), &format!("white_{seed}"), &[]);
        let e = errors(&stop, &p);
        eprintln!(
            "white noise seed {seed}: peak {:+.2} %, coordination {:+.1} ms",
            100.0 * e.peak_rel,
            1e3 * e.coordination_s
        );
        assert!(
            e.peak_rel.abs() <= 0.03,
            "seed {seed}: peak off by {:.2} %",
            100.0 * e.peak_rel
        );
        assert!(
            e.coordination_s.abs() <= 0.008,
            "seed {seed}: coordination off by {:.1} ms",
            1e3 * e.coordination_s
        );
        let note = peak_note(&stop);
        assert!(
            note.contains("updated at every sample (1000 Hz)") && note.contains("noise σ 0.0"),
            "{note}"
        );
    }
}

#[test]
fn the_accelerometer_when_asked() {
    let dir = scratch();
    let p = one_stop();
    for seed in 1..=3 {
        let mut run = LogSpec::road(vec![p], 1000.0).run();
        // Braking is negative acceleration; 0.2 m/s² of noise (a MEMS sensor on a vibrating body).
        let accelerometer = Sensor {
            noise: 0.2,
            seed,
            ..Sensor::new(1000.0, 0.0)
        };
        accelerometer.record(
            &mut run,
            Signal::AccelX,
            &|t| -decel_at(&p, t),
            Logged::OwnRate,
        );
        let stop = measure(
            &run,
            dir.path(),
            &format!("accel_{seed}"),
            &["--decel-source", "accel"],
        );
        let e = errors(&stop, &p);
        eprintln!(
            "accelerometer seed {seed}: peak {:+.2} %, coordination {:+.1} ms",
            100.0 * e.peak_rel,
            1e3 * e.coordination_s
        );
        assert!(
            e.peak_rel.abs() <= 0.015,
            "seed {seed}: peak off by {:.2} %",
            100.0 * e.peak_rel
        );
        assert!(
            e.coordination_s.abs() <= 0.008,
            "seed {seed}: coordination off by {:.1} ms",
            1e3 * e.coordination_s
        );
        let note = peak_note(&stop);
        assert!(
            note.starts_with("mean of −accel_x_mps2 over ")
                && note.contains("accel_x_mps2: updated at every sample"),
            "{note}"
        );
    }
    // The same log read from the speed: the accelerometer's noise is not in it.
    let mut run = LogSpec::road(vec![p], 1000.0).run();
    Sensor {
        noise: 5.0,
        ..Sensor::new(1000.0, 0.0)
    }
    .record(
        &mut run,
        Signal::AccelX,
        &|t| -decel_at(&p, t),
        Logged::OwnRate,
    );
    let stop = measure(&run, dir.path(), "accel_unused", &[]);
    assert!((num(&stop, "peak_decel_mps2") - PEAK_DECEL_MPS2).abs() < 1e-6);
    assert!(peak_note(&stop).starts_with("local linear fit to vehicle_speed_mps"));
}

#[test]
fn the_accelerometer_asked_for_but_not_logged_is_an_input_error() {
    let dir = scratch();
    let path = write_csv(
        &LogSpec::road(vec![one_stop()], 100.0).run(),
        dir.path(),
        "no_accel.csv",
    );
    let out = metrics(&[&path], &["--decel-source", "accel"]);
    assert_eq!(out.status, 2, "{}", out.stderr);
    assert!(
        out.stderr.contains("no_accel.csv")
            && out.stderr.contains("no accel_x_mps2")
            && out.stderr.contains("--decel-source speed"),
        "{}",
        out.stderr
    );
}

#[test]
fn a_forced_window_is_used_and_said_to_be() {
    // On the held 30 Hz channel the old 0.1 s window reads the sensor: its three or four updates
    // per window show as 6 or 8 m/s². Forced, the local fit over 0.1 s still sees every update
    // at its own time, so it stays near the truth; the note says the width was forced.
    let dir = scratch();
    let p = one_stop();
    let mut run = LogSpec::road(vec![p], 1000.0).run();
    Sensor {
        phase_s: 0.0123,
        ..Sensor::new(30.0, 0.01)
    }
    .record(
        &mut run,
        Signal::VehicleSpeed,
        &|t| p.speed(t),
        Logged::Held,
    );
    let stop = measure(&run, dir.path(), "forced", &["--decel-window", "0.3"]);
    let note = peak_note(&stop);
    assert!(
        note.starts_with(
            "local linear fit to vehicle_speed_mps over 0.3 s (width forced by --decel-window"
        ),
        "{note}"
    );
    assert!(
        (num(&stop, "peak_decel_mps2") / PEAK_DECEL_MPS2 - 1.0).abs() < 0.015,
        "{}",
        stop["peak_decel_mps2"]
    );
    let out = metrics(&[&dir.path().join("forced.csv")], &["--decel-window", "0"]);
    assert_eq!(out.status, 2, "{}", out.stderr);
}

#[test]
fn held_can_speeds_time_and_measure_the_stop_as_the_sensor_saw_it() {
    // As recorded, the staircase of a held speed lags the sensor by half an update period: at
    // 30 Hz the braking time came out 19 ms long and the distance 0.22 m long, at 10 Hz 77 ms
    // and 0.69 m. Read as straight lines through the updates, the distance is within 2 cm;
    // the end of the stop within 2 ms at 30 Hz, and at 10 Hz within 25 ms (the standstill falls
    // between two updates 0.1 s apart, and the line between them reaches the stop speed late).
    let dir = scratch();
    let p = one_stop();
    for (rate_hz, time_tol) in [(30.0, 0.002), (10.0, 0.025)] {
        let mut run = LogSpec::road(vec![p], 1000.0).run();
        Sensor {
            phase_s: 0.0123,
            ..Sensor::new(rate_hz, 0.01)
        }
        .record(
            &mut run,
            Signal::VehicleSpeed,
            &|t| p.speed(t),
            Logged::Held,
        );
        let stop = measure(&run, dir.path(), "held_times", &[]);
        let time_error = num(&stop, "braking_time_s") - p.braking_time_s(0.5);
        let distance_error = num(&stop, "braking_distance_m") - p.braking_distance_m(0.5);
        eprintln!(
            "{rate_hz} Hz held: time {:+.1} ms, distance {:+.3} m",
            1e3 * time_error,
            distance_error
        );
        assert!(
            time_error.abs() <= time_tol,
            "{rate_hz} Hz: braking time off by {:.1} ms",
            1e3 * time_error
        );
        assert!(
            distance_error.abs() <= 0.02,
            "{rate_hz} Hz: braking distance off by {distance_error:.3} m"
        );
        assert!((num(&stop, "mfdd_mps2") / p.mfdd_mps2() - 1.0).abs() < 0.005);
    }
}

#[test]
fn bench_slip_against_held_drum_speeds_matches_the_clean_log() {
    // Each wheel's slip is measured against its own drum. Drum speeds held at 30 Hz in the 1 kHz
    // log (each its own phase), used as recorded, put about one point on the slip RMS; through
    // the local linear fit it stays within 0.05.
    let dir = scratch();
    let p = one_stop();
    let spec = LogSpec::bench(vec![p], 1000.0);
    let clean = slip_rms(&measure(&spec.run(), dir.path(), "bench_clean", &[]));
    let mut run = spec.run();
    for (k, wheel) in brakeval::run::Wheel::ALL.into_iter().enumerate() {
        let offset = 1.0 + DRUM_OFFSETS[k];
        let sensor = Sensor {
            phase_s: 0.004 + 0.0071 * k as f64,
            ..Sensor::new(30.0, 0.01)
        };
        sensor.record(
            &mut run,
            Signal::DrumSpeed(wheel),
            &|t| p.speed(t) * offset,
            Logged::Held,
        );
    }
    let stop = measure(&run, dir.path(), "bench_held", &[]);
    for (k, (g, c)) in slip_rms(&stop).iter().zip(&clean).enumerate() {
        eprintln!("bench held drums [{k}]: {g:.4} vs clean {c:.4}");
        assert!(
            (g - c).abs() <= 0.05,
            "[{k}]: slip RMS {g:.4} against {c:.4} on the clean log"
        );
    }
    let note = reference_note(&stop);
    for wheel in ["fl", "fr", "rl", "rr"] {
        assert!(
            note.contains(&format!(
                "for slip, drum_speed_{wheel}_mps is a local linear fit over "
            )),
            "{note}"
        );
    }
}

/// Headline and per-wheel slip RMS of a stop.
fn slip_rms(stop: &serde_json::Value) -> Vec<f64> {
    let mut out = vec![num(stop, "slip_rms_pct")];
    out.extend(
        ["fl", "fr", "rl", "rr"]
            .iter()
            .map(|w| stop["wheels"][w]["slip_rms_pct"].as_f64().unwrap()),
    );
    out
}

#[test]
fn slip_against_a_held_or_noisy_reference_matches_the_clean_log() {
    let dir = scratch();
    let p = one_stop();
    let clean = slip_rms(&measure(
        &LogSpec::road(vec![p], 1000.0).run(),
        dir.path(),
        "slip_clean",
        &[],
    ));
    // (reference, tolerance on slip RMS in percentage points, what the notes say). As recorded,
    // the held 30 Hz reference is stale by up to one update (0.2 m/s at 6 m/s²) and lifts the
    // slip RMS by about one point, the 10 Hz one by more: it is read as straight lines through
    // its updates. White noise is taken out by a local linear fit; at these slips
    // it inflates the RMS only by about σ²/(2 v² RMS), 0.01 points at 0.05 m/s, and what is left
    // is the noise in timing the 40→20 km/h window.
    let cases: [(&str, Sensor, Logged, f64, &[&str]); 4] = [
        (
            "30 Hz held",
            Sensor {
                phase_s: 0.0123,
                ..Sensor::new(30.0, CENTI_KMH)
            },
            Logged::Held,
            0.05,
            &["vehicle_speed_mps is held in the log"],
        ),
        (
            "10 Hz held",
            Sensor {
                phase_s: 0.0456,
                ..Sensor::new(10.0, 0.01)
            },
            Logged::Held,
            0.1,
            &["vehicle_speed_mps is held in the log"],
        ),
        (
            "1 kHz white noise 0.05 m/s",
            Sensor {
                noise: 0.05,
                ..Sensor::new(1000.0, 0.0)
            },
            Logged::OwnRate,
            0.05,
            &["for slip, vehicle_speed_mps is a local linear fit over "],
        ),
        (
            "30 Hz held with noise",
            Sensor {
                phase_s: 0.0077,
                noise: 0.01,
                ..Sensor::new(30.0, 0.01)
            },
            Logged::Held,
            0.1,
            &[
                "vehicle_speed_mps is held in the log",
                "for slip, vehicle_speed_mps is a local linear fit over ",
            ],
        ),
    ];
    for (what, sensor, logged, tolerance, said) in cases {
        let mut run = LogSpec::road(vec![p], 1000.0).run();
        sensor.record(&mut run, Signal::VehicleSpeed, &|t| p.speed(t), logged);
        let stop = measure(&run, dir.path(), "slip_sensor", &[]);
        let got = slip_rms(&stop);
        for (k, (g, c)) in got.iter().zip(&clean).enumerate() {
            eprintln!("{what} [{k}]: {g:.4} vs clean {c:.4}");
            assert!(
                (g - c).abs() <= tolerance,
                "{what} [{k}]: slip RMS {g:.4} against {c:.4} on the clean log"
            );
        }
        let note = reference_note(&stop);
        let smoothed = said.iter().any(|s| s.starts_with("for slip"));
        assert!(
            said.iter().all(|s| note.contains(s))
                && note.contains("wheel speeds as recorded") == smoothed,
            "{what}: {note}"
        );
    }
    // A clean reference is used as recorded, and the note says nothing of smoothing.
    let stop = measure(
        &LogSpec::road(vec![p], 1000.0).run(),
        dir.path(),
        "slip_clean",
        &[],
    );
    assert_eq!(
        reference_note(&stop),
        "vehicle figures against vehicle_speed_mps"
    );
}
