//! A reference speed with long frame dropouts during a braking (docs/figures.md, "Long gaps in
//! the reference speed, bounded"): bridged where the worst case a braking across the gap allows
//! stays within --max-gap-error, and that worst case joins the uncertainty; voided past it.

mod common;

use std::path::{Path, PathBuf};

use common::*;
use serde_json::Value;

const V0_KMH: f64 = 60.0;
const T0_S: f64 = 2.0;
const DECEL_MPS2: f64 = 6.0;

fn speed_mps(t: f64) -> f64 {
    let v0 = V0_KMH / 3.6;
    if t < T0_S {
        v0
    } else {
        (v0 - DECEL_MPS2 * (t - T0_S)).max(0.0)
    }
}

/// A 10 Hz vehicle speed (km/h, 4 decimals) at constant deceleration from t0, with the frames
/// strictly inside each `(from, to)` dropped; the onset is an exact trigger time.
fn gappy_log(dir: &Path, name: &str, dropped: &[(f64, f64)]) -> PathBuf {
    let mut text = String::from("time_s,vehicle_speed_kmh,brake_trigger_time_s\n");
    for i in 0..=80 {
        let t = i as f64 * 0.1;
        if dropped.iter().any(|&(a, b)| t > a + 1e-9 && t < b - 1e-9) {
            continue;
        }
        let trigger = if i == 0 {
            format!("{T0_S}")
        } else {
            String::new()
        };
        text.push_str(&format!("{t:.3},{:.4},{trigger}\n", speed_mps(t) * 3.6));
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn one_stop(log: &Path, extra: &[&str]) -> Value {
    let stops = metrics_json(&[log], extra);
    assert_eq!(stops.len(), 1, "one stop expected");
    stops[0].clone()
}

/// The closed-form braking distance to the stop speed (0.5 km/h).
fn closed_distance_m() -> f64 {
    let (v0, vs) = (V0_KMH / 3.6, 0.5 / 3.6);
    (v0 * v0 - vs * vs) / (2.0 * DECEL_MPS2)
}

/// The distance bound of one gap of length g at mean deceleration ā with the limit A = 1.5 ā.
fn distance_bound_m(g: f64) -> f64 {
    let (mean, limit) = (DECEL_MPS2, 1.5 * DECEL_MPS2);
    g * g / 2.0 * (limit - mean) * mean / limit
}

#[test]
fn a_dropout_inside_the_braking_is_bridged_within_its_worst_case_and_that_joins_the_uncertainty() {
    let dir = scratch();
    // 0.4 s without frames from 3.0 s: 6 m/s² before, across and after.
    let log = gappy_log(dir.path(), "gap.csv", &[(3.0, 3.4)]);
    let stop = one_stop(&log, &[]);
    let bound = distance_bound_m(0.4);
    assert!((bound - 0.16).abs() < 1e-12);
    let distance = num(&stop, "braking_distance_m");
    // The straight line bridges this braking exactly; the true distance is inside the bound.
    assert!(
        (distance - closed_distance_m()).abs() <= bound,
        "{distance} vs {}",
        closed_distance_m()
    );
    let note = why(&stop, "braking_distance_m");
    assert!(
        note.contains("within its worst case") && note.contains("between 0 and 9.00 m/s²"),
        "{note}"
    );
    assert!(note.contains("at most 0.16 m"), "{note}");
    let u = stop["uncertainty"]["braking_distance_m"].as_f64().unwrap();
    assert!(
        u >= bound / 3f64.sqrt() - 1e-9,
        "u {u} must hold the bound's {}",
        bound / 3f64.sqrt()
    );
    // The MFDD (0.8 v0 → 0.1 v0 spans the gap) is bridged too; the end is not in the gap.
    let mfdd = num(&stop, "mfdd_mps2");
    assert!((mfdd - DECEL_MPS2).abs() < 0.01, "{mfdd}");
    assert!(
        why(&stop, "t_end_s").contains("the same on every braking the gap allows"),
        "{}",
        why(&stop, "t_end_s")
    );
    // What the extremes change by their whole range is not kept.
    assert!(stop["peak_decel_mps2"].is_null());
    assert!(
        why(&stop, "peak_decel_mps2").contains("--max-gap-error"),
        "{}",
        why(&stop, "peak_decel_mps2")
    );

    // --max-gap-error 0: every long gap voids, as before.
    let strict = one_stop(&log, &["--max-gap-error", "0"]);
    assert!(strict["braking_distance_m"].is_null() && strict["mfdd_mps2"].is_null());
    assert!(
        why(&strict, "braking_distance_m").contains("longer than the 0.2 s bridged"),
        "{}",
        why(&strict, "braking_distance_m")
    );
}

#[test]
fn a_gap_whose_worst_case_is_past_the_share_allowed_voids_and_says_so() {
    let dir = scratch();
    // 1.2 s without frames: the distance bound is 1.44 m, 6 % of 23 m.
    let log = gappy_log(dir.path(), "long.csv", &[(2.5, 3.7)]);
    let stop = one_stop(&log, &[]);
    assert!(stop["braking_distance_m"].is_null());
    let note = why(&stop, "braking_distance_m");
    assert!(
        note.contains("can move the figure by more than the 1 % bridged (--max-gap-error)"),
        "{note}"
    );
    // Allowed 10 %, it is bridged with its bound.
    let lenient = one_stop(&log, &["--max-gap-error", "10"]);
    let distance = num(&lenient, "braking_distance_m");
    let bound = distance_bound_m(1.2);
    assert!(
        (distance - closed_distance_m()).abs() <= bound,
        "{distance}"
    );
    assert!(
        lenient["uncertainty"]["braking_distance_m"]
            .as_f64()
            .unwrap()
            >= bound / 3f64.sqrt() - 1e-9
    );
}

#[test]
fn a_gap_before_the_onset_is_not_bounded() {
    let dir = scratch();
    // From 1.5 to 2.3 s: v0 is read in it, and the vehicle may have been doing anything.
    let log = gappy_log(dir.path(), "before.csv", &[(1.5, 2.3)]);
    let stop = one_stop(&log, &[]);
    assert!(stop["v0_kmh"].is_null());
    assert!(stop["braking_distance_m"].is_null());
    assert!(
        !why(&stop, "braking_distance_m").contains("--max-gap-error"),
        "{}",
        why(&stop, "braking_distance_m")
    );
}

/// A 25 Hz CAN speed (km/h, 2 decimals) that reads 0 below 7 km/h, as a VBOX's CAN vehicle speed.
fn cut_log(dir: &Path) -> PathBuf {
    let mut text = String::from("time_s,vehicle_speed_kmh,brake_trigger_time_s\n");
    for i in 0..=200 {
        let t = i as f64 * 0.04;
        let kmh = speed_mps(t) * 3.6;
        let trigger = if i == 0 {
            format!("{T0_S}")
        } else {
            String::new()
        };
        text.push_str(&format!(
            "{t:.3},{:.2},{trigger}\n",
            if kmh < 7.0 { 0.0 } else { kmh }
        ));
    }
    let path = dir.join("cut.csv");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_speed_that_cuts_to_zero_below_its_floor_does_not_end_the_stop_early() {
    let dir = scratch();
    let log = cut_log(dir.path());
    let (v0, vs) = (V0_KMH / 3.6, 0.5 / 3.6);
    let closed_time_s = (v0 - vs) / DECEL_MPS2;
    // The cut from 7.3 km/h at 4.44 s is extrapolated to standstill at the 6 m/s² before it:
    // 0.324 s more, which a stop ended by the 0 would lose.
    let stop = one_stop(&log, &["--max-gap-error", "5"]);
    let ingest = why(&stop, "ingest");
    assert!(
        ingest.contains("cut to 0 faster than any vehicle stops")
            && ingest.contains("at 4.440 s (from 7.3 km/h"),
        "{ingest}"
    );
    let time = num(&stop, "braking_time_s");
    let u_time = stop["uncertainty"]["braking_time_s"].as_f64().unwrap();
    assert!(
        (time - closed_time_s).abs() < 0.01,
        "{time} vs {closed_time_s}"
    );
    // Its worst case: braked at up to 1.5 × 6 m/s² from the cut, or not at all until the end.
    assert!(
        u_time > 0.05 && (time - closed_time_s).abs() < 3.0 * u_time,
        "{u_time}"
    );
    assert!(
        why(&stop, "braking_time_s").contains("within its worst case"),
        "{}",
        why(&stop, "braking_time_s")
    );
    let distance = num(&stop, "braking_distance_m");
    assert!((distance - closed_distance_m()).abs() < 0.01, "{distance}");
    // At the default 1 %, the braking time is that uncertain (±0.125 s of 2.75 s): null, and why.
    let strict = one_stop(&log, &[]);
    assert!(
        strict["braking_time_s"].is_null(),
        "{}",
        strict["braking_time_s"]
    );
    assert!(
        why(&strict, "braking_time_s").contains("--max-gap-error"),
        "{}",
        why(&strict, "braking_time_s")
    );
    assert!((num(&strict, "braking_distance_m") - closed_distance_m()).abs() < 0.01);
}

/// A braking whose deceleration swings, 6 ± 2 m/s² at 1.25 Hz, from `T0_S`: speed and distance in
/// closed form, τ after the onset.
fn swinging(tau: f64) -> (f64, f64) {
    let (v0, omega) = (V0_KMH / 3.6, 2.0 * std::f64::consts::PI * 1.25);
    let tau = tau.max(0.0);
    let v = v0 - DECEL_MPS2 * tau - 2.0 / omega * (1.0 - (omega * tau).cos());
    let s =
        v0 * tau - DECEL_MPS2 * tau * tau / 2.0 - 2.0 / omega * (tau - (omega * tau).sin() / omega);
    (v, s)
}

/// The swinging braking's distance to the stop speed (0.5 km/h), by bisection on its speed.
fn swinging_distance_m() -> f64 {
    let (mut lo, mut hi) = (0.0, 10.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if swinging(mid).0 > 0.5 / 3.6 {
            lo = mid
        } else {
            hi = mid
        }
    }
    swinging(lo).1
}

/// A multi-rate CSV: a 10 Hz vehicle speed (km/h, 4 decimals) with the frames strictly inside
/// each dropout missing, and, when `wheels`, four wheel speeds at 31.25 Hz rolling at 2 % slip
/// (m/s, 4 decimals), which have samples inside the dropouts.
fn covered_log(dir: &Path, name: &str, dropped: &[(f64, f64)], wheels: bool) -> PathBuf {
    let speed = |t: f64| {
        if t < T0_S {
            V0_KMH / 3.6
        } else {
            swinging(t - T0_S).0.max(0.0)
        }
    };
    let mut rows: Vec<(f64, Option<f64>, Option<f64>)> = Vec::new();
    for i in 0..=80 {
        let t = i as f64 * 0.1;
        if !dropped.iter().any(|&(a, b)| t > a + 1e-9 && t < b - 1e-9) {
            rows.push((t, Some(speed(t) * 3.6), None));
        }
    }
    if wheels {
        for i in 0..=250 {
            let t = i as f64 * 0.032;
            rows.push((t, None, Some(0.98 * speed(t))));
        }
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut text = String::from("time_s,vehicle_speed_kmh,brake_trigger_time_s");
    if wheels {
        text.push_str(
            ",wheel_speed_fl_mps,wheel_speed_fr_mps,wheel_speed_rl_mps,wheel_speed_rr_mps",
        );
    }
    text.push('\n');
    for (k, (t, kmh, wheel)) in rows.iter().enumerate() {
        let kmh = kmh.map_or(String::new(), |v| format!("{v:.4}"));
        let trigger = if k == 0 {
            format!("{T0_S}")
        } else {
            String::new()
        };
        text.push_str(&format!("{t:.3},{kmh},{trigger}"));
        if wheels {
            let w = wheel.map_or(String::new(), |v| format!("{v:.4}"));
            text.push_str(&format!(",{w},{w},{w},{w}"));
        }
        text.push('\n');
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// The CAN speed misses 0.4 s three times while the deceleration swings: on its own, a straight
/// line across each gap may be off by more than the 1 % allowed, and the distance is null; with
/// wheel speeds that have samples inside the gaps, the gaps take the wheels' shape, the distance
/// is within its (narrower) bound of the closed form, and the note names the channels.
#[test]
fn gaps_that_the_wheel_speeds_cover_take_their_shape() {
    let dir = scratch();
    // One period of the swing apart, each where the speed sags below the straight line.
    let dropped = [(2.2, 2.6), (3.0, 3.4), (3.8, 4.2)];
    let truth = swinging_distance_m();

    let alone = one_stop(&covered_log(dir.path(), "alone.csv", &dropped, false), &[]);
    assert!(
        alone["braking_distance_m"].is_null(),
        "{}",
        alone["braking_distance_m"]
    );
    assert!(
        why(&alone, "braking_distance_m").contains("--max-gap-error"),
        "{}",
        why(&alone, "braking_distance_m")
    );

    let covered = one_stop(&covered_log(dir.path(), "covered.csv", &dropped, true), &[]);
    let distance = num(&covered, "braking_distance_m");
    let u = covered["uncertainty"]["braking_distance_m"]
        .as_f64()
        .unwrap();
    let note = why(&covered, "braking_distance_m");
    assert!(
        note.contains("with the shape of wheel_speed_fl_mps, wheel_speed_fr_mps, wheel_speed_rl_mps, wheel_speed_rr_mps") && note.contains("within its worst case"),
        "{note}"
    );
    // The bound: the figure moves by at most `bound` (u holds bound/√3), and the truth is inside.
    let bound = u * 3f64.sqrt();
    assert!(
        (distance - truth).abs() <= bound,
        "{distance} vs {truth}, bound {bound}"
    );
    assert!(
        (distance - truth).abs() < 0.02,
        "the wheels' shape reads the distance to 2 cm: {distance} vs {truth}"
    );
    assert!(bound < 0.01 * truth, "{bound}");
    // The same gaps bridged straight (no wheels, any error allowed) are each off by 4/ω² = 6.5 cm,
    // the swing's sag below the chord.
    let straight = one_stop(
        &covered_log(dir.path(), "straight.csv", &dropped, false),
        &["--max-gap-error", "100"],
    );
    let straight_error = num(&straight, "braking_distance_m") - truth;
    let sag_m = 3.0 * 4.0 / (2.0 * std::f64::consts::PI * 1.25f64).powi(2);
    assert!(
        (straight_error - sag_m).abs() < 0.02,
        "straight {straight_error} vs {sag_m}"
    );
}

/// The same braking from an MCAP file the Python `mcap` writer wrote
/// (tests/fixtures/make_gappy_mcap.py): the /vehicle topic misses its messages inside the three
/// dropouts, /wheels at 31.25 Hz goes on. Their samples inside the dropouts join the time base,
/// and the gaps take the wheels' shape.
#[test]
fn an_mcap_vehicle_topic_that_drops_messages_is_covered_by_the_wheels_topic() {
    let log = repo_root().join("tests/fixtures/gappy_reference.mcap");
    let stop = one_stop(&log, &[]);
    let ingest = why(&stop, "ingest");
    assert!(
        ingest.contains(
            "time base: the clock of the reference speed (/vehicle) has 3 gap(s), longest 0.400 s"
        ),
        "{ingest}"
    );
    let distance = num(&stop, "braking_distance_m");
    let truth = swinging_distance_m();
    assert!((distance - truth).abs() < 0.02, "{distance} vs {truth}");
    let bound = stop["uncertainty"]["braking_distance_m"].as_f64().unwrap() * 3f64.sqrt();
    assert!(
        (distance - truth).abs() <= bound && bound < 0.01 * truth,
        "{distance} vs {truth}, bound {bound}"
    );
    assert!(
        why(&stop, "braking_distance_m").contains("with the shape of wheel_speed_fl_mps"),
        "{}",
        why(&stop, "braking_distance_m")
    );
}
