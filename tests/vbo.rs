//! Racelogic VBOX logs read natively: a log written here whose stop is known in closed form, and
//! a public VBOX HD2 log (tests/fixtures/vbo/PROVENANCE.md) whose MFDD is computed here from its
//! speed and pressure columns, independently of brakeval's code.

mod common;

use std::path::{Path, PathBuf};

use brakeval::ingest::{read_run, IngestOptions, Mapping};
use brakeval::run::{Signal, Wheel};
use common::*;

fn fixture(name: &str) -> PathBuf {
    repo_root().join("tests/fixtures/vbo").join(name)
}

/// The mapping a user writes for the CAN brake pressure: the unit comes from [channel units].
const PRESSURE_MAP: &str = "[signals.brake_pressure_fl_pa]\ncolumn = \"Brake_Pressure_Front\"\n";

fn write_map(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("vbox.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The constants of tests/fixtures/vbo/make_synthetic.py.
const V0_KMH: f64 = 60.0;
const DECEL_MPS2: f64 = 6.0;
const T0_S: f64 = 2.0;
const RATE_HZ: f64 = 25.0;
const STEP_BAR: f64 = 30.0;
const THRESHOLD_BAR: f64 = 1.0;

#[test]
fn the_synthetic_stop_gives_its_closed_form_figures() {
    let dir = scratch();
    let map = write_map(dir.path(), PRESSURE_MAP);
    let log = fixture("synthetic_pitbox.vbo");
    // The brake is released at 2.5 km/h: with a stop speed of 3 km/h the stop ends while it is on,
    // which gives closed-form figures. The one exactly repeated row is dropped with a note.
    let stop_kmh = 3.0;
    let stops = metrics_json(&[&log], &["--map", path_str(&map), "--stop-speed", "3"]);
    assert_eq!(stops.len(), 1, "{stops:?}");
    let s = &stops[0];
    // Onset: the held pressure steps from 0 to 30 bar between the rows at T0 - 1/25 s and T0;
    // the 1 bar crossing is interpolated between them.
    let t_on = T0_S - 1.0 / RATE_HZ + THRESHOLD_BAR / STEP_BAR / RATE_HZ;
    let v0 = V0_KMH / 3.6;
    let v_end = stop_kmh / 3.6;
    let t_end = T0_S + (v0 - v_end) / DECEL_MPS2;
    let braking_time = t_end - t_on;
    let distance = v0 * (T0_S - t_on) + (v0 * v0 - v_end * v_end) / (2.0 * DECEL_MPS2);
    let close = |key: &str, want: f64, tol: f64| {
        let got = num(s, key);
        assert!(
            (got - want).abs() <= tol,
            "{key}: {got} vs {want} (±{tol}); notes: {}",
            s["notes"]
        );
    };
    close("v0_kmh", V0_KMH, 0.01);
    close("mfdd_mps2", DECEL_MPS2, 0.01);
    close("braking_time_s", braking_time, 0.005);
    close("braking_distance_m", distance, 0.02);
    close("mean_decel_mps2", v0 / braking_time, 0.01);
    eprintln!(
        "synthetic: MFDD {} (closed form {DECEL_MPS2}), braking time {} ({braking_time:.4}), distance {} ({distance:.4})",
        s["mfdd_mps2"], s["braking_time_s"], s["braking_distance_m"]
    );
    assert!(
        s["notes"]["ingest"]
            .as_str()
            .unwrap()
            .contains("1 exact duplicate sample(s) dropped"),
        "{}",
        s["notes"]
    );
    // With the default stop speed, the application released at 2.5 km/h is still a stop, timed
    // to standstill, and says when it was released.
    let stops = metrics_json(&[&log], &["--map", path_str(&map)]);
    assert_eq!(stops.len(), 1, "{stops:?}");
    let end = stops[0]["notes"]["t_end_s"].as_str().unwrap_or_default();
    assert!(
        end.contains("before standstill") && end.contains("released at"),
        "{}",
        stops[0]["notes"]
    );
    assert!(
        num(&stops[0], "braking_time_s") > braking_time,
        "timed to standstill, past the 3 km/h crossing"
    );
}

#[test]
fn the_reader_keeps_the_rows_converts_units_and_tags_the_run() {
    let mapping = Mapping::parse(PRESSURE_MAP, "vbox.toml").unwrap();
    let options = IngestOptions {
        mapping: Some(mapping),
        ..Default::default()
    };
    let run = read_run(&fixture("synthetic_pitbox.vbo"), &options).unwrap();
    // 201 rows, one of them written twice (an exact duplicate, dropped with a note).
    assert_eq!(run.len(), 201);
    // Through midnight: 23:59:55.00 to 00:00:03.00 is 8 s.
    assert!(
        (run.time_s[run.len() - 1] - 8.0).abs() < 1e-6,
        "{}",
        run.time_s[run.len() - 1]
    );
    let speed = run.get(Signal::VehicleSpeed).unwrap();
    assert!((speed[0] - 60.0 / 3.6).abs() < 1e-9, "velocity kmh is km/h");
    let pressure = run.get(Signal::BrakePressure(Wheel::Fl)).unwrap();
    // 30 bar at the CAN update at T0, 0.01 bar more at each update, the last at 4.6 s (the
    // update at 4.7 s is at 1.7 km/h, below the 2.5 km/h release): 30.26 bar.
    let max = pressure.iter().cloned().fold(0.0, f64::max);
    assert!(
        (max - 30.26e5).abs() < 1e-3,
        "bar from [channel units]: {max}"
    );
    assert_eq!(
        run.meta.tags["vbox.unit_info.type"],
        "VBVDHD2-V12 2cam HDMI 25Hz"
    );
    assert_eq!(run.meta.tags["vbox.gnss.engine"], "uBlox synthetic");
    assert_eq!(run.meta.tags["vbox.created"], "23/12/2026 @ 23:59:55");
    let notes = run.ingest_notes.join("\n");
    assert!(
        notes.contains("22 units for 33 channels") && notes.contains("last 22"),
        "{notes}"
    );
    // The CAN channels are not interpolated away: the pressure is held between 10 Hz updates.
    let repeats = pressure.windows(2).filter(|w| w[0] == w[1]).count();
    assert!(
        repeats > pressure.len() / 2,
        "{repeats} of {}",
        pressure.len()
    );
}

#[test]
fn a_unit_the_mapping_gives_must_agree_with_the_files() {
    let dir = scratch();
    let map = write_map(dir.path(), &format!("{PRESSURE_MAP}unit = \"kPa\"\n"));
    let out = metrics(
        &[&fixture("synthetic_pitbox.vbo")],
        &["--map", path_str(&map)],
    );
    assert_bad(
        &out,
        &[
            "unit = \"kpa\"",
            "Brake_Pressure_Front",
            "bar",
            "one of them is wrong",
        ],
    );
    // The short name of [column names] names the channel as well; a name it lacks is refused.
    let map = write_map(
        dir.path(),
        "[signals.brake_pressure_fl_pa]\ncolumn = \"Brake_Pressure_Frnt\"\n",
    );
    let out = metrics(
        &[&fixture("synthetic_pitbox.vbo")],
        &["--map", path_str(&map)],
    );
    assert_bad(
        &out,
        &[
            "\"Brake_Pressure_Frnt\" is not a channel",
            "Brake_Pressure_Front",
        ],
    );
}

/// The columns of a VBOX file's rows, read here without brakeval: (header names, rows).
fn columns_of(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let header: Vec<String> = text
        .split("[header]\n")
        .nth(1)
        .unwrap()
        .split("\n\n")
        .next()
        .unwrap()
        .lines()
        .map(|l| l.trim().to_string())
        .collect();
    let data = text.split("[data]\n").nth(1).unwrap();
    let rows = data
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split_whitespace()
                .map(|f| f.parse::<f64>().unwrap())
                .collect()
        })
        .collect();
    (header, rows)
}

/// ECE R13-H MFDD from a speed trace (km/h) and a brake pressure (bar), computed here: onset at
/// the 1 bar crossing of the pressure, v0 the speed there, the 0.8 v0 and 0.1 v0 crossings and
/// the distance between them, all by linear interpolation and the trapezoid rule on the rows.
fn independent_mfdd(time_s: &[f64], speed_kmh: &[f64], pressure_bar: &[f64]) -> (f64, f64) {
    let lerp = |i: usize, f: f64, x: &[f64]| x[i] + f * (x[i + 1] - x[i]);
    let i_on = (0..time_s.len() - 1)
        .find(|&i| pressure_bar[i] < 1.0 && pressure_bar[i + 1] >= 1.0)
        .unwrap();
    let f_on = (1.0 - pressure_bar[i_on]) / (pressure_bar[i_on + 1] - pressure_bar[i_on]);
    let v0 = lerp(i_on, f_on, speed_kmh);
    let crossing = |level: f64| {
        let i = (i_on..time_s.len() - 1)
            .find(|&i| speed_kmh[i] >= level && speed_kmh[i + 1] < level)
            .unwrap();
        (
            i,
            (speed_kmh[i] - level) / (speed_kmh[i] - speed_kmh[i + 1]),
        )
    };
    // Distance from the first row to (i, f), m.
    let distance = |i: usize, f: f64| {
        let mut s = 0.0;
        for k in 0..i {
            s += 0.5 * (speed_kmh[k] + speed_kmh[k + 1]) / 3.6 * (time_s[k + 1] - time_s[k]);
        }
        let v_at = lerp(i, f, speed_kmh);
        s + 0.5 * (speed_kmh[i] + v_at) / 3.6 * f * (time_s[i + 1] - time_s[i])
    };
    let (vb, ve) = (0.8 * v0, 0.1 * v0);
    let (ib, fb) = crossing(vb);
    let (ie, fe) = crossing(ve);
    let mfdd = (vb * vb - ve * ve) / (25.92 * (distance(ie, fe) - distance(ib, fb)));
    (v0, mfdd)
}

#[test]
fn a_public_hd2_pit_box_stop_matches_an_independent_mfdd() {
    let log = fixture("hd2_pitbox.vbo");
    let (header, rows) = columns_of(&log);
    assert_eq!(header.len(), 33);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let time = |hhmmss: f64| {
        let h = (hhmmss / 10_000.0).floor();
        let m = ((hhmmss - h * 10_000.0) / 100.0).floor();
        h * 3600.0 + m * 60.0 + (hhmmss - h * 10_000.0 - m * 100.0)
    };
    let t: Vec<f64> = rows
        .iter()
        .map(|r| time(r[col("time")]) - time(rows[0][col("time")]))
        .collect();
    let v: Vec<f64> = rows.iter().map(|r| r[col("velocity kmh")]).collect();
    let p: Vec<f64> = rows
        .iter()
        .map(|r| r[col("Brake_Pressure_Front")])
        .collect();
    let (v0, mfdd) = independent_mfdd(&t, &v, &p);

    let dir = scratch();
    let map = write_map(dir.path(), PRESSURE_MAP);
    // The driver lifts at 3.2 km/h, below the release speed of 5 km/h: a stop all the same.
    let stops = metrics_json(&[&log], &["--map", path_str(&map)]);
    assert_eq!(stops.len(), 1, "{stops:?}");
    let s = &stops[0];
    assert!(
        s["notes"]["t_end_s"]
            .as_str()
            .unwrap_or_default()
            .contains("released at"),
        "{}",
        s["notes"]
    );
    eprintln!("independent: v0 {v0:.3} km/h, MFDD {mfdd:.4} m/s²; brakeval: v0 {} km/h, MFDD {} m/s² (u {})", s["v0_kmh"], s["mfdd_mps2"], s["uncertainty"]["mfdd_mps2"]);
    assert!(
        (num(s, "v0_kmh") - v0).abs() < 0.1,
        "v0 {} vs {v0}",
        s["v0_kmh"]
    );
    // Within 2 % (brakeval takes its crossings from a local fit on the 25 Hz GNSS speed).
    assert!(
        (num(s, "mfdd_mps2") - mfdd).abs() <= 0.02 * mfdd,
        "MFDD {} vs {mfdd}",
        s["mfdd_mps2"]
    );
}

#[test]
fn a_vbox_log_without_a_mapping_is_read_by_its_gnss_speed() {
    // No brake channel is mapped: the stop is found by the start speed, or not at all; the log is
    // read, its GNSS speed is the reference, and nothing fails on the module channels.
    let out = brakeval(&[
        "metrics",
        path_str(&fixture("hd2_pitbox.vbo")),
        "--format",
        "json",
    ]);
    assert!(!out.stderr.contains("panicked"), "{}", out.stderr);
    assert!(
        out.status == 0 || out.stderr.contains("brake"),
        "{}",
        out.stderr
    );
    let run = read_run(&fixture("hd2_pitbox.vbo"), &IngestOptions::default()).unwrap();
    assert_eq!(run.len(), 161);
    assert!(run.has(Signal::VehicleSpeed) && !run.has(Signal::BrakePressure(Wheel::Fl)));
    assert!((run.time_s[160] - 6.4).abs() < 1e-6);
}
