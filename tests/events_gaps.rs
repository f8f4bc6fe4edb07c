//! Brake events (applications released before standstill) and gaps judged where they matter
//! (docs/figures.md, "Stops and brake events" and "Gaps"), on synthetic logs whose answers are
//! known in closed form.

mod common;

use brakeval::ingest::{finish, IngestOptions};
use brakeval::metrics_config::{MetricsConfig, WheelChoice};
use brakeval::run::{Run, RunMeta, Signal, Source, SurfaceMu, Wheel};
use common::*;

const STOP_SPEED_KMH: f64 = 0.5;

// ---------------------------------------------------------------- a drive with brake events

/// Cruising speed between applications, m/s.
const CRUISE_MPS: f64 = 60.0 / 3.6;
/// The speed the first two applications are released at, m/s.
const RELEASE_MPS: f64 = 30.0 / 3.6;
/// Acceleration back to the cruising speed after a release, m/s².
const ACCEL_MPS2: f64 = 2.0;

/// One brake application of the drive: deceleration from the cruising speed, starting exactly
/// at onset, down to `release_mps` (0: a full stop, held for `hold_s` after standstill).
#[derive(Debug, Clone, Copy)]
struct Application {
    onset_s: f64,
    decel_mps2: f64,
    release_mps: f64,
}

impl Application {
    /// When the speed reaches the release speed (or standstill).
    fn end_s(&self) -> f64 {
        self.onset_s + (CRUISE_MPS - self.release_mps) / self.decel_mps2
    }

    fn duration_s(&self) -> f64 {
        self.end_s() - self.onset_s
    }

    fn distance_m(&self) -> f64 {
        (CRUISE_MPS.powi(2) - self.release_mps.powi(2)) / (2.0 * self.decel_mps2)
    }

    fn energy_j_per_kg(&self) -> f64 {
        0.5 * (CRUISE_MPS.powi(2) - self.release_mps.powi(2))
    }
}

/// Two applications released at 30 km/h (3 and 4 m/s²), each followed by an acceleration back to
/// 60 km/h and a stretch of cruising, then a full stop at 6 m/s² held for 1 s after standstill.
/// Onsets fall between samples.
fn drive() -> (Vec<Application>, f64) {
    let first = Application {
        onset_s: 2.003_7,
        decel_mps2: 3.0,
        release_mps: RELEASE_MPS,
    };
    let back = |a: &Application| a.end_s() + (CRUISE_MPS - a.release_mps) / ACCEL_MPS2 + 1.5;
    let second = Application {
        onset_s: back(&first) + 0.004_1,
        decel_mps2: 4.0,
        release_mps: RELEASE_MPS,
    };
    let stop = Application {
        onset_s: back(&second) + 0.002_3,
        decel_mps2: 6.0,
        release_mps: 0.0,
    };
    let hold_s = 1.0;
    (vec![first, second, stop], hold_s)
}

fn drive_speed(apps: &[Application], t: f64) -> f64 {
    let mut v = CRUISE_MPS;
    for a in apps {
        if t < a.onset_s {
            break;
        }
        if t < a.end_s() {
            return CRUISE_MPS - a.decel_mps2 * (t - a.onset_s);
        }
        if a.release_mps == 0.0 {
            return 0.0;
        }
        v = (a.release_mps + ACCEL_MPS2 * (t - a.end_s())).min(CRUISE_MPS);
    }
    v
}

/// The release time of an application: its end, or `hold_s` after a full stop.
fn release_s(a: &Application, hold_s: f64) -> f64 {
    if a.release_mps == 0.0 {
        a.end_s() + hold_s
    } else {
        a.end_s()
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Brake {
    /// A pedal force: 2000 N/s ramps crossing 50 N at onset and 25 N (the release level) at release.
    Pedal,
    /// Exact trigger times and a sampled brake_trigger (1 from onset to release).
    Trigger,
}

fn drive_run(brake: Brake, rate_hz: f64) -> (Run, Vec<Application>, f64) {
    let (apps, hold_s) = drive();
    let end_s = release_s(apps.last().unwrap(), hold_s) + 1.0;
    let n = (end_s * rate_hz) as usize + 1;
    let time_s: Vec<f64> = (0..n).map(|i| i as f64 / rate_hz).collect();
    let mut run = Run {
        time_s: time_s.clone(),
        ..Default::default()
    };
    run.meta = RunMeta {
        source: Some(Source::Road),
        mu: Some(SurfaceMu::uniform(0.8)),
        condition: Some("drive".into()),
        ..Default::default()
    };
    run.signals.insert(
        Signal::VehicleSpeed,
        time_s.iter().map(|&t| drive_speed(&apps, t)).collect(),
    );
    match brake {
        Brake::Pedal => {
            let force = |t: f64| {
                apps.iter()
                    .map(|a| {
                        let rise = 50.0 + 2000.0 * (t - a.onset_s);
                        let fall = 25.0 + 2000.0 * (release_s(a, hold_s) - t);
                        rise.min(fall).clamp(0.0, 400.0)
                    })
                    .fold(0.0, f64::max)
            };
            run.signals.insert(
                Signal::PedalForce,
                time_s.iter().map(|&t| force(t)).collect(),
            );
        }
        Brake::Trigger => {
            let on = |t: f64| {
                apps.iter()
                    .any(|a| t >= a.onset_s && t < release_s(a, hold_s))
            };
            run.signals.insert(
                Signal::BrakeTrigger,
                time_s
                    .iter()
                    .map(|&t| if on(t) { 1.0 } else { 0.0 })
                    .collect(),
            );
            run.trigger_events_s = apps.iter().map(|a| a.onset_s).collect();
        }
    }
    (run, apps, hold_s)
}

fn document(out: &Output) -> serde_json::Value {
    assert!(!out.stderr.contains("panicked"), "{}", out.stderr);
    assert_eq!(out.status, 0, "brakeval failed: {}", out.stderr);
    serde_json::from_str(&out.stdout).expect("a JSON document")
}

#[track_caller]
fn close(what: &str, got: f64, want: f64, abs: f64) {
    assert!(
        (got - want).abs() <= abs,
        "{what} = {got}, expected {want} (|error| {:.2e} > {abs:e})",
        (got - want).abs()
    );
}

/// Two applications released at 30 km/h, then a full stop: two brake events with the closed-form
/// speeds, duration, distance, deceleration and energy per unit mass, and one stop with its ECE
/// figures. The events are not stops.
#[test]
fn released_applications_are_events_and_the_full_stop_is_a_stop() {
    let dir = scratch();
    let (run, apps, _) = drive_run(Brake::Pedal, 100.0);
    let log = write_csv(&run, dir.path(), "drive.csv");
    let doc = document(&metrics(&[&log], &["--format", "json"]));
    assert_eq!(doc["schema"], 1);
    let (stops, events) = (
        doc["stops"].as_array().unwrap(),
        doc["events"].as_array().unwrap(),
    );
    assert_eq!(events.len(), 2, "{events:#?}");
    assert_eq!(stops.len(), 1, "{stops:#?}");

    for (i, (event, app)) in events.iter().zip(&apps).enumerate() {
        let what = |key: &str| format!("event {} {key}", i + 1);
        assert_eq!(event["event"], i as u64 + 1);
        assert_eq!(event["onset"], "pedal_force");
        close(&what("t0_s"), num(event, "t0_s"), app.onset_s, 1e-9);
        close(
            &what("t_release_s"),
            num(event, "t_release_s"),
            app.end_s(),
            1e-9,
        );
        close(&what("v0_kmh"), num(event, "v0_kmh"), 60.0, 1e-6);
        close(
            &what("v_release_kmh"),
            num(event, "v_release_kmh"),
            30.0,
            1e-6,
        );
        close(
            &what("duration_s"),
            num(event, "duration_s"),
            app.duration_s(),
            1e-9,
        );
        close(
            &what("distance_m"),
            num(event, "distance_m"),
            app.distance_m(),
            1e-3,
        );
        close(
            &what("mean_decel_mps2"),
            num(event, "mean_decel_mps2"),
            app.decel_mps2,
            1e-6,
        );
        close(
            &what("energy_j_per_kg"),
            num(event, "energy_j_per_kg"),
            app.energy_j_per_kg(),
            1e-4,
        );
        assert!(
            event["notes"]["release"].as_str().unwrap().contains("25 N"),
            "{}",
            event["notes"]
        );
    }

    let stop = &stops[0];
    let full = apps[2];
    let l = STOP_SPEED_KMH / 3.6;
    close("stop t0_s", num(stop, "t0_s"), full.onset_s, 1e-9);
    close("stop v0_kmh", num(stop, "v0_kmh"), 60.0, 1e-6);
    close(
        "stop braking_time_s",
        num(stop, "braking_time_s"),
        (CRUISE_MPS - l) / full.decel_mps2,
        1e-3,
    );
    close(
        "stop braking_distance_m",
        num(stop, "braking_distance_m"),
        (CRUISE_MPS.powi(2) - l * l) / (2.0 * full.decel_mps2),
        0.01,
    );
    close(
        "stop mfdd_mps2",
        num(stop, "mfdd_mps2"),
        full.decel_mps2,
        0.005 * full.decel_mps2,
    );
    close(
        "stop z_al",
        num(stop, "z_al"),
        0.566 / ((20.0 / 3.6) / full.decel_mps2),
        0.005,
    );
}

/// With exact trigger times, the release is where the sampled brake_trigger falls: known to one
/// sample period, and the figures follow within what that period allows.
#[test]
fn trigger_events_release_where_the_sampled_trigger_falls() {
    let dir = scratch();
    let (run, apps, _) = drive_run(Brake::Trigger, 100.0);
    let log = write_mcap(&run, dir.path(), "drive.mcap");
    let doc = document(&metrics(&[&log], &["--format", "json"]));
    let (stops, events) = (
        doc["stops"].as_array().unwrap(),
        doc["events"].as_array().unwrap(),
    );
    assert_eq!((events.len(), stops.len()), (2, 1), "{doc:#}");
    for (event, app) in events.iter().zip(&apps) {
        assert_eq!(event["onset"], "trigger_event");
        close("t0_s", num(event, "t0_s"), app.onset_s, 1e-9);
        let late = num(event, "t_release_s") - app.end_s();
        assert!(
            (0.0..=0.01 + 1e-9).contains(&late),
            "released {late} s after the trigger fell"
        );
        close(
            "release_uncertainty_s",
            num(event, "release_uncertainty_s"),
            0.01,
            1e-9,
        );
        // Past the release the speed rises at 2 m/s²: one sample period of it.
        close("v_release_kmh", num(event, "v_release_kmh"), 30.0, 0.1);
        close(
            "distance_m",
            num(event, "distance_m"),
            app.distance_m(),
            RELEASE_MPS * 0.01 + 1e-3,
        );
    }
}

/// Every format shows both: JSON lines tell an event line by its kind; table and Markdown have a
/// second table of events; the CSV table holds the stop only (so compare and check read it as
/// before), and `--events-csv` writes the events with the JSON's figures.
#[test]
fn every_format_shows_stops_and_events() {
    let dir = scratch();
    let (run, _, _) = drive_run(Brake::Pedal, 100.0);
    let log = write_csv(&run, dir.path(), "drive.csv");
    let doc = document(&metrics(&[&log], &["--format", "json"]));

    let out = metrics(&[&log], &["--format", "jsonl"]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    let lines: Vec<serde_json::Value> = out
        .stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let kinds: Vec<&str> = lines.iter().map(|l| l["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["stop", "event", "event"]);
    assert_eq!(lines[1]["distance_m"], doc["events"][0]["distance_m"]);

    let table = metrics(&[&log], &["--format", "table"]).stdout;
    let at = table
        .find("brake events (released before standstill):")
        .unwrap_or_else(|| panic!("{table}"));
    let events_table: Vec<&str> = table[at..]
        .lines()
        .skip(1)
        .take_while(|l| !l.starts_with("notes:"))
        .collect();
    assert_eq!(events_table.len(), 3, "a header and two events:\n{table}");
    assert!(
        events_table[0].contains("energy J/kg") && events_table[1].contains("30.00"),
        "{table}"
    );
    assert_eq!(
        table[..at].lines().filter(|l| !l.is_empty()).count(),
        2,
        "a header and one stop:\n{table}"
    );

    let md = metrics(&[&log], &["--format", "md"]).stdout;
    let at = md
        .find("Brake events (released before standstill):")
        .unwrap_or_else(|| panic!("{md}"));
    let rows: Vec<&str> = md[at..].lines().filter(|l| l.starts_with('|')).collect();
    assert_eq!(rows.len(), 4, "header, separator, two events:\n{md}");
    assert_eq!(
        md[..at].lines().filter(|l| l.starts_with('|')).count(),
        3,
        "header, separator, one stop:\n{md}"
    );

    let out = metrics(&[&log], &["--format", "csv"]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    assert!(
        out.stdout.starts_with("condition,braking_time_s,"),
        "{}",
        out.stdout
    );
    assert_eq!(
        out.stdout.lines().count(),
        2,
        "the header and the one stop:\n{}",
        out.stdout
    );
    assert!(
        out.stderr.contains("2 brake event(s)") && out.stderr.contains("--events-csv"),
        "{}",
        out.stderr
    );

    let events_path = dir.path().join("events.csv");
    let out = metrics(
        &[&log],
        &["--format", "csv", "--events-csv", path_str(&events_path)],
    );
    assert_eq!(out.status, 0, "{}", out.stderr);
    assert!(!out.stderr.contains("--events-csv"), "{}", out.stderr);
    let mut reader = csv::Reader::from_path(&events_path).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    assert!(header[0] == "file" && header[1] == "event", "{header:?}");
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 2);
    let idx = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    for (row, event) in rows.iter().zip(doc["events"].as_array().unwrap()) {
        for key in [
            "t0_s",
            "t_release_s",
            "v0_kmh",
            "v_release_kmh",
            "duration_s",
            "distance_m",
            "mean_decel_mps2",
            "energy_j_per_kg",
        ] {
            // JSON numbers are read back to within an ulp or two.
            let (cell, json) = (row[idx(key)].parse::<f64>().unwrap(), num(event, key));
            assert!(
                (cell - json).abs() <= 1e-12 * json.abs().max(1.0),
                "{key}: CSV {cell}, JSON {json}"
            );
        }
    }
    // The stops table still reads as a metrics table, stop for stop.
    let table_path = dir.path().join("stops.csv");
    assert_eq!(
        metrics(&[&log], &["--format", "csv", "-o", path_str(&table_path)]).status,
        0
    );
    let out = brakeval(&["check", path_str(&table_path), path_str(&log)]);
    assert_eq!(out.status, 0, "{}{}", out.stdout, out.stderr);
}

/// A log of brake events and no stop: `metrics` reports them (exit 0); `check` and `compare`,
/// which need stops, refuse it with exit 2 saying why.
#[test]
fn events_without_a_stop() {
    let dir = scratch();
    let (mut run, apps, _) = drive_run(Brake::Pedal, 100.0);
    // End the log while cruising after the second release.
    let keep = run
        .time_s
        .iter()
        .filter(|&&t| t < apps[2].onset_s - 0.5)
        .count();
    run.time_s.truncate(keep);
    run.signals.values_mut().for_each(|v| v.truncate(keep));
    let log = write_csv(&run, dir.path(), "events_only.csv");
    let doc = document(&metrics(&[&log], &["--format", "json"]));
    assert_eq!(doc["stops"].as_array().unwrap().len(), 0);
    assert_eq!(doc["events"].as_array().unwrap().len(), 2);
    let table = metrics(&[&log], &[]);
    assert_eq!(table.status, 0);
    assert!(table.stdout.starts_with("brake events"), "{}", table.stdout);

    let golden = dir.path().join("golden.csv");
    std::fs::write(&golden, "condition,braking_time_s\ndrive,2.0\n").unwrap();
    for out in [
        brakeval(&["check", path_str(&golden), path_str(&log)]),
        brakeval(&[
            "compare",
            "--bench",
            path_str(&log),
            "--road",
            path_str(&log),
        ]),
    ] {
        assert!(!out.stderr.contains("panicked"), "{}", out.stderr);
        assert_eq!(out.status, 2, "{}", out.stderr);
        assert!(
            out.stderr.contains("no stop found")
                && out
                    .stderr
                    .contains("2 brake application(s) released before standstill"),
            "{}",
            out.stderr
        );
    }
}

/// A pedal that dips below the onset threshold but not below the release level is one application.
#[test]
fn a_pedal_hovering_at_the_threshold_is_one_application() {
    let dir = scratch();
    let (mut run, apps, _) = drive_run(Brake::Pedal, 100.0);
    let first = apps[0];
    let force = run.signals.get_mut(&Signal::PedalForce).unwrap();
    for (i, &t) in run.time_s.iter().enumerate() {
        if t > first.onset_s + 0.5 && t < first.end_s() - 0.5 {
            // 30..70 N: across the onset threshold many times, never below the release level.
            force[i] = 50.0 + 20.0 * (t * 40.0).sin();
        }
    }
    let log = write_csv(&run, dir.path(), "hover.csv");
    let doc = document(&metrics(&[&log], &["--format", "json"]));
    assert_eq!(doc["events"].as_array().unwrap().len(), 2, "{doc:#}");
    close(
        "release",
        num(&doc["events"][0], "t_release_s"),
        first.end_s(),
        1e-9,
    );
}

// ---------------------------------------------------------------- gaps

/// A road stop from 60 km/h at 7 m/s², onset at 1.0 s, 100 Hz; the log runs on to `end_s`.
fn parked_after(end_s: f64) -> (Profile, Run) {
    let p = Profile::new(60.0, 1.0, 7.0);
    let spec = LogSpec {
        duration_s: end_s,
        ..LogSpec::road(vec![p], 100.0)
    };
    (p, spec.run())
}

/// Drop every sample strictly inside (from, to): the reference channel's frames did not come.
fn drop_samples(run: &mut Run, from_s: f64, to_s: f64) {
    let keep: Vec<bool> = run
        .time_s
        .iter()
        .map(|&t| !(t > from_s && t < to_s))
        .collect();
    let filter = |v: &mut Vec<f64>| {
        let mut k = keep.iter();
        v.retain(|_| *k.next().unwrap());
    };
    filter(&mut run.time_s);
    run.signals.values_mut().for_each(filter);
}

/// Blank every sample of `signal` strictly inside (from, to).
fn blank(run: &mut Run, signal: Signal, from_s: f64, to_s: f64) {
    let time = run.time_s.clone();
    let values = run.signals.get_mut(&signal).unwrap();
    for (v, &t) in values.iter_mut().zip(&time) {
        if t > from_s && t < to_s {
            *v = f64::NAN;
        }
    }
}

fn check_exact(stop: &serde_json::Value, p: &Profile, what: &str) {
    close(
        &format!("{what} v0_kmh"),
        num(stop, "v0_kmh"),
        p.v0_mps * 3.6,
        0.05,
    );
    close(
        &format!("{what} braking_time_s"),
        num(stop, "braking_time_s"),
        p.braking_time_s(STOP_SPEED_KMH),
        1e-3,
    );
    close(
        &format!("{what} braking_distance_m"),
        num(stop, "braking_distance_m"),
        p.braking_distance_m(STOP_SPEED_KMH),
        0.01,
    );
    close(
        &format!("{what} mfdd_mps2"),
        num(stop, "mfdd_mps2"),
        p.mfdd_mps2(),
        0.005 * p.mfdd_mps2(),
    );
    close(
        &format!("{what} z_al"),
        num(stop, "z_al"),
        p.z_al(),
        0.005 * p.z_al(),
    );
}

/// A CAN log whose speed frames drop out for 1.4 s while the car is parked, long after the stop:
/// the log is evaluated, the stop's figures are exact, and the ingest note says where the gap was.
/// Both as blank speed cells and as missing rows (a gap of the time base).
#[test]
fn a_speed_dropout_while_parked_is_only_a_note() {
    let dir = scratch();
    for (name, missing_rows) in [("blank_cells.csv", false), ("missing_rows.csv", true)] {
        let (p, mut run) = parked_after(12.0);
        if missing_rows {
            drop_samples(&mut run, 8.0, 9.4);
        } else {
            blank(&mut run, Signal::VehicleSpeed, 8.0, 9.4);
        }
        let log = write_csv(&run, dir.path(), name);
        let doc = document(&metrics(&[&log], &["--format", "json"]));
        let stops = doc["stops"].as_array().unwrap();
        assert_eq!(stops.len(), 1, "{name}");
        check_exact(&stops[0], &p, name);
        let note = stops[0]["notes"]["ingest"].as_str().unwrap_or_default();
        // Missing rows are a gap of the time base; blank speed cells in rows where the other
        // channels have samples, a gap of the speed channel, those rows kept on the time base.
        let what = if missing_rows {
            "time:"
        } else {
            "vehicle_speed_mps: 139 blank or NaN sample(s)"
        };
        assert!(
            note.contains(what) && note.contains("longest 1.400 s from 8.000 s to 9.400 s"),
            "{name}: {note}"
        );
        assert!(
            stops[0]["notes"].get("gaps").is_none(),
            "{name}: the gap is not in the stop"
        );
    }
}

/// Two stops; the time base has a 0.5 s gap in the middle of the second one's braking. The second
/// stop is reported with its v0 (measured before the gap) and every other figure null, the note
/// naming the gap; the first stop is exact and the same as without the gap.
#[test]
fn a_long_gap_voids_only_the_stop_it_is_in() {
    let dir = scratch();
    let profiles = vec![Profile::new(60.0, 1.0, 7.0), Profile::new(50.0, 6.0, 6.0)];
    let spec = LogSpec::road(profiles.clone(), 100.0);
    let clean = write_csv(&spec.run(), dir.path(), "clean.csv");
    let mut run = spec.run();
    drop_samples(&mut run, 6.8, 7.3); // the samples at 6.80 s and 7.30 s stay
    let log = write_csv(&run, dir.path(), "gap.csv");

    let clean_stops = metrics_json(&[&clean], &[]);
    // The plain rule, without bounding the gap by the braking around it (tests/gappy_reference.rs).
    let stops = metrics_json(&[&log], &["--max-gap-error", "0"]);
    assert_eq!(stops.len(), 2);
    check_exact(&stops[0], &profiles[0], "first stop");
    for key in [
        "braking_time_s",
        "braking_distance_m",
        "mfdd_mps2",
        "z_al",
        "coordination_time_s",
        "peak_decel_mps2",
    ] {
        assert_eq!(stops[0][key], clean_stops[0][key], "{key}");
    }
    let second = &stops[1];
    close("second v0_kmh", num(second, "v0_kmh"), 50.0, 0.05);
    for key in [
        "t_end_s",
        "braking_time_s",
        "braking_distance_m",
        "mfdd_mps2",
        "mean_decel_mps2",
        "peak_decel_mps2",
        "coordination_time_s",
        "z_al",
        "adhesion_utilization",
        "slip_rms_pct",
        "slip_optimal_pct",
    ] {
        assert!(second[key].is_null(), "{key} = {}", second[key]);
        let note = why(second, key);
        assert!(
            note.contains("the time base")
                && note.contains("from 6.800 s to 7.300 s")
                && note.contains("0.500 s"),
            "{key}: {note}"
        );
    }
    for w in ["fl", "fr", "rl", "rr"] {
        assert!(second["wheels"][w].is_null(), "{w}");
    }
}

/// A 0.11 s gap of the time base in the constant-deceleration phase: bridged (the speed is a
/// straight line there, so the figures stay exact) with a note on the figures.
#[test]
fn a_short_gap_is_bridged_with_a_note() {
    let dir = scratch();
    let (p, mut run) = parked_after(4.5);
    drop_samples(&mut run, 2.0, 2.11);
    let log = write_csv(&run, dir.path(), "short.csv");
    let stops = metrics_json(&[&log], &[]);
    check_exact(&stops[0], &p, "bridged stop");
    for key in ["braking_distance_m", "mfdd_mps2", "z_al"] {
        let note = why(&stops[0], key);
        assert!(
            note.contains("the time base")
                && note.contains("bridged across a 0.110 s gap from 2.000 s to 2.110 s"),
            "{key}: {note}"
        );
    }
}

/// The log's speed ends in the middle of the stop (other channels go on): the stop is still
/// reported, v0 measured, every figure after null with the reason; it is not taken for a brake
/// event, though the trigger is released while the speed is unknown.
#[test]
fn speed_that_ends_mid_stop_leaves_the_stop_with_null_figures() {
    let dir = scratch();
    let (_, mut run) = parked_after(4.5);
    let last = *run.time_s.last().unwrap();
    blank(&mut run, Signal::VehicleSpeed, 2.0, f64::INFINITY);
    let log = write_csv(&run, dir.path(), "speed_ends.csv");
    let doc = document(&metrics(&[&log], &["--format", "json"]));
    assert_eq!(doc["events"].as_array().unwrap().len(), 0);
    let stops = doc["stops"].as_array().unwrap();
    assert_eq!(stops.len(), 1);
    close("v0_kmh", num(&stops[0], "v0_kmh"), 60.0, 1e-6);
    let cut = why(&stops[0], "braking_time_s");
    assert!(
        cut.contains("the log ends at 2.000 s") && cut.contains("cut off"),
        "{cut}"
    );
    for key in ["braking_time_s", "braking_distance_m", "mfdd_mps2", "z_al"] {
        assert!(stops[0][key].is_null(), "{key}");
        let note = why(&stops[0], key);
        // Blank speed cells are no samples: the speed's time base ends at 2 s, and so does the stop.
        assert!(
            !note.is_empty(),
            "{key}: no reason given (the other channels went on to {last:.3} s)"
        );
    }
}

/// A stop whose rear-left wheel speed has 0.3 s of blank cells inside the 40→20 km/h window.
fn wheel_gap_run() -> (Run, Run) {
    let p = Profile::new(60.0, 1.0, 7.0);
    let clean = LogSpec::road(vec![p], 100.0).run();
    let (t40, t20) = p.window_40_20();
    let mut gapped = clean.clone();
    let mid = 0.5 * (t40 + t20);
    blank(
        &mut gapped,
        Signal::WheelSpeed(Wheel::Rl),
        mid - 0.15,
        mid + 0.15,
    );
    (clean, gapped)
}

/// Through the command: only the rear-left slip is null (with the reason), the other wheels are
/// as on the clean log, and so is every vehicle figure; the mean headline slip needs the rear left
/// too and is null, the front-left headline is not.
#[test]
fn a_wheel_speed_gap_voids_only_that_wheels_slip() {
    let dir = scratch();
    let (clean, gapped) = wheel_gap_run();
    let clean_log = write_csv(&clean, dir.path(), "clean.csv");
    let log = write_csv(&gapped, dir.path(), "wheel_gap.csv");
    let want = &metrics_json(&[&clean_log], &[])[0];
    let got = &metrics_json(&[&log], &[])[0];
    assert!(got["wheels"]["rl"].is_null());
    let note = why(got, "wheels.rl");
    assert!(
        note.contains("wheel_speed_rl_mps") && note.contains("40→20 km/h"),
        "{note}"
    );
    for w in ["fl", "fr", "rr"] {
        assert_eq!(got["wheels"][w], want["wheels"][w], "{w}");
    }
    for key in [
        "v0_kmh",
        "braking_time_s",
        "braking_distance_m",
        "mfdd_mps2",
        "z_al",
        "adhesion_utilization",
    ] {
        assert_eq!(got[key], want[key], "{key}");
    }
    assert!(
        got["slip_rms_pct"].is_null() && why(got, "slip_rms_pct").contains("wheel_speed_rl_mps")
    );
    let front_left = &metrics_json(&[&log], &["--wheel", "fl"])[0];
    assert_eq!(
        front_left["slip_rms_pct"],
        want["wheels"]["fl"]["slip_rms_pct"]
    );
}

/// The same from an MCAP log, where the dropped samples are /wheels messages without the field:
/// the reader records the dropout on the topic's own clock before interpolating across it.
#[test]
fn a_wheel_speed_dropout_in_an_mcap_topic_voids_only_that_wheels_slip() {
    let dir = scratch();
    let (clean, gapped) = wheel_gap_run();
    let want = &metrics_json(&[&write_mcap(&clean, dir.path(), "clean.mcap")], &[])[0];
    let got = &metrics_json(&[&write_mcap(&gapped, dir.path(), "wheel_gap.mcap")], &[])[0];
    assert!(got["wheels"]["rl"].is_null(), "{}", got["wheels"]);
    assert!(why(got, "wheels.rl").contains("wheel_speed_rl_mps"));
    for w in ["fl", "fr", "rr"] {
        assert_eq!(got["wheels"][w], want["wheels"][w], "{w}");
    }
    assert_eq!(got["braking_distance_m"], want["braking_distance_m"]);
}

/// The same through the library, on the run as ingest finishes it (whatever a reader did with
/// the blank cells): one gap recorded, the wheel's figures voided, the others kept.
#[test]
fn a_wheel_speed_gap_through_the_library() {
    let (clean, mut gapped) = wheel_gap_run();
    gapped.label = "wheel gap".into();
    finish(&mut gapped, &IngestOptions::default()).unwrap();
    assert_eq!(gapped.gaps.len(), 1, "{:?}", gapped.gaps);
    assert_eq!(gapped.gaps[0].signal, Some(Signal::WheelSpeed(Wheel::Rl)));
    assert!(
        (gapped.gaps[0].duration_s() - 0.31).abs() < 1e-9,
        "{:?}",
        gapped.gaps[0]
    );
    let cfg = MetricsConfig {
        wheel: WheelChoice::One(Wheel::Rr),
        ..MetricsConfig::default()
    };
    let want = &brakeval::metrics::compute(&clean, &cfg).unwrap()[0];
    let got = &brakeval::metrics::compute(&gapped, &cfg).unwrap()[0];
    assert_eq!(got.wheels[&Wheel::Rl], None);
    assert_eq!(got.wheels[&Wheel::Fl], want.wheels[&Wheel::Fl]);
    assert_eq!(
        got.slip_rms_pct, want.slip_rms_pct,
        "the rear-right headline does not need the rear left"
    );
    assert_eq!(got.braking_distance_m, want.braking_distance_m);
    // A longer bridge allowed: the rear left has figures again, with a note.
    let lenient = MetricsConfig {
        max_gap_s: 0.5,
        ..cfg
    };
    let bridged = &brakeval::metrics::compute(&gapped, &lenient).unwrap()[0];
    // (Bridged across 0.31 s of a 0.79 s window of 5 Hz slip oscillation, its figures are not
    // those of the clean log: that is what the note is for.)
    assert!(bridged.wheels[&Wheel::Rl].is_some_and(|f| f.slip_rms_pct.is_finite()));
    assert_eq!(bridged.wheels[&Wheel::Fl], want.wheels[&Wheel::Fl]);
    assert!(
        bridged.notes["wheels.rl"].contains("bridged across a 0.310 s gap"),
        "{}",
        bridged.notes["wheels.rl"]
    );
}

/// A 0.4 s gap in the pedal force around the onset: t0 is only known to lie in the gap, so the
/// figures timed from it (and v0, and the MFDD scaled by it) are null; z_AL and slip, timed by the
/// speed alone, stay as on the clean log.
#[test]
fn an_onset_channel_gap_at_the_onset_voids_the_timing() {
    let dir = scratch();
    let p = Profile::new(60.0, 1.0, 7.0);
    let spec = LogSpec {
        onset: Onset::Pedal,
        ..LogSpec::road(vec![p], 100.0)
    };
    let clean = write_csv(&spec.run(), dir.path(), "clean.csv");
    let mut run = spec.run();
    blank(&mut run, Signal::PedalForce, 0.8, 1.2);
    let log = write_csv(&run, dir.path(), "pedal_gap.csv");
    let want = &metrics_json(&[&clean], &[])[0];
    let got = &metrics_json(&[&log], &[])[0];
    for key in [
        "v0_kmh",
        "braking_time_s",
        "braking_distance_m",
        "mean_decel_mps2",
        "mfdd_mps2",
        "coordination_time_s",
    ] {
        assert!(got[key].is_null(), "{key} = {}", got[key]);
        assert!(
            why(got, key).contains("pedal_force_n (the onset signal, at t0)"),
            "{key}"
        );
    }
    for key in ["z_al", "slip_rms_pct", "t_end_s"] {
        assert_eq!(got[key], want[key], "{key}");
    }
}
