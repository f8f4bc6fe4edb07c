//! Stops as drivers end them and logs as loggers write them (docs/figures.md, "Stops as drivers
//! end them"): a brake released just before standstill, GNSS speed noise at rest, a CAN speed that
//! drops out for a frame, a row written twice, an onset channel published only while braking, logs
//! with no braking at all, sustained decelerations without a brake, and reasons said once.
//! Every expected figure is worked out here in closed form from the profile the log was made from.

mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use common::*;

const KMH: f64 = 1.0 / 3.6;

/// A CSV log of `rows` (time_s, then the columns of `header` after `time_s`).
fn csv(dir: &Path, name: &str, header: &str, rows: &[Vec<f64>]) -> PathBuf {
    let mut text = format!("{header}\n");
    for row in rows {
        let cells: Vec<String> = row
            .iter()
            .map(|v| {
                if v.is_nan() {
                    String::new()
                } else {
                    format!("{v}")
                }
            })
            .collect();
        writeln!(text, "{}", cells.join(",")).unwrap();
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Seeded standard-normal noise, the same on every run.
fn normal_noise(n: usize) -> Vec<f64> {
    use rand::SeedableRng;
    use rand_distr::Distribution;
    let mut rng = rand::rngs::StdRng::seed_from_u64(20);
    let normal = rand_distr::Normal::new(0.0, 1.0).unwrap();
    (0..n).map(|_| normal.sample(&mut rng)).collect()
}

fn json(out: &Output) -> serde_json::Value {
    assert_eq!(out.status, 0, "brakeval failed:\n{}", out.stderr);
    serde_json::from_str(&out.stdout).expect("JSON output")
}

/// A pit-box stop from 60 km/h at 6 m/s², the pedal released at 2.4 km/h, the car rolling to rest
/// at 1.5 m/s², then a GNSS speed at rest that reads 0.4 km/h ± 0.15 km/h.
struct PitStop {
    rate_hz: f64,
    t0_s: f64,
}

impl PitStop {
    const DECEL: f64 = 6.0;
    const ROLL: f64 = 1.5;
    const V0: f64 = 60.0 * KMH;
    const V_RELEASE: f64 = 2.4 * KMH;
    const REST_LEVEL: f64 = 0.4 * KMH;
    const REST_SIGMA: f64 = 0.15 * KMH;

    fn t_release(&self) -> f64 {
        self.t0_s + (Self::V0 - Self::V_RELEASE) / Self::DECEL
    }

    fn t_rest(&self) -> f64 {
        self.t_release() + Self::V_RELEASE / Self::ROLL
    }

    fn speed(&self, t: f64) -> f64 {
        if t <= self.t0_s {
            Self::V0
        } else if t <= self.t_release() {
            Self::V0 - Self::DECEL * (t - self.t0_s)
        } else {
            (Self::V_RELEASE - Self::ROLL * (t - self.t_release())).max(0.0)
        }
    }

    /// Rows of time, GNSS speed (km/h), pedal force (N); the pedal is exactly 50 N at t0, so the
    /// interpolated onset is t0.
    fn rows(&self) -> Vec<Vec<f64>> {
        let dt = 1.0 / self.rate_hz;
        let n = ((self.t_rest() + 6.0) * self.rate_hz) as usize;
        let noise = normal_noise(n);
        (0..n)
            .map(|k| {
                let t = k as f64 * dt;
                let mut v = self.speed(t);
                if t > self.t_rest() {
                    v = (Self::REST_LEVEL + Self::REST_SIGMA * noise[k]).abs();
                }
                let pedal = if t < self.t0_s - 1e-9 {
                    0.0
                } else if t < self.t0_s + 1e-9 {
                    50.0
                } else if t < self.t_release() {
                    300.0
                } else {
                    0.0
                };
                vec![t, v / KMH, pedal]
            })
            .collect()
    }
}

#[test]
fn a_brake_released_just_before_standstill_is_a_stop_timed_to_standstill() {
    let dir = scratch();
    let pit = PitStop {
        rate_hz: 25.0,
        t0_s: 2.0,
    };
    let path = csv(
        dir.path(),
        "pit.csv",
        "time_s,vehicle_speed_kmh,pedal_force_n",
        &pit.rows(),
    );
    let doc = json(&metrics(&[&path], &["--format", "json"]));
    let stops = doc["stops"].as_array().unwrap();
    assert_eq!(stops.len(), 1, "one stop, not a brake event: {doc}");
    assert!(doc["events"].as_array().unwrap().is_empty(), "{doc}");
    let stop = &stops[0];
    let end_note = stop["notes"]["t_end_s"].as_str().unwrap();
    // Released between two samples: the interpolated release is within a sample period (0.24 m/s
    // of speed at 6 m/s²) after the true one at 2.4 km/h.
    let released: f64 = end_note
        .split("released at ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap();
    assert!((1.4..=2.4).contains(&released), "{end_note}");
    assert!(end_note.contains("before standstill"), "{end_note}");
    // Standstill is judged against the noise at rest: the GNSS speed at rest reads 0.4 ± 0.15 km/h,
    // so the vehicle stands below about 0.4 + 3 × 0.15 = 0.85 km/h, not the bare 0.5 km/h it keeps
    // crossing at rest.
    assert!(end_note.contains("standstill below"), "{end_note}");
    let threshold = PitStop::REST_LEVEL + 3.0 * PitStop::REST_SIGMA;
    let t_end = pit.t_release() + (PitStop::V_RELEASE - threshold) / PitStop::ROLL;
    let braking_time = num(stop, "braking_time_s");
    // The threshold is measured from the log's own samples: within a sample period of the nominal.
    assert!(
        (braking_time - (t_end - pit.t0_s)).abs() < 0.06,
        "braking time {braking_time} vs {}",
        t_end - pit.t0_s
    );
    // MFDD lies wholly in the 6 m/s² phase.
    let mfdd = num(stop, "mfdd_mps2");
    assert!((mfdd / PitStop::DECEL - 1.0).abs() < 0.005, "MFDD {mfdd}");
    // With a release speed below 2.4 km/h the same application is a brake event, as before.
    let doc = json(&metrics(
        &[&path],
        &["--format", "json", "--release-speed", "2"],
    ));
    assert!(
        doc["stops"].as_array().unwrap().is_empty() && doc["events"].as_array().unwrap().len() == 1,
        "{doc}"
    );
}

#[test]
fn a_re_acceleration_after_the_release_keeps_the_application_an_event() {
    let dir = scratch();
    let pit = PitStop {
        rate_hz: 25.0,
        t0_s: 2.0,
    };
    // After the release at 2.4 km/h the driver drives off again: 1 m/s² up to 20 km/h.
    let rows: Vec<Vec<f64>> = pit
        .rows()
        .into_iter()
        .map(|mut r| {
            if r[0] > pit.t_release() {
                r[1] = (PitStop::V_RELEASE + 1.0 * (r[0] - pit.t_release())).min(20.0 * KMH) / KMH;
            }
            r
        })
        .collect();
    let path = csv(
        dir.path(),
        "drive_off.csv",
        "time_s,vehicle_speed_kmh,pedal_force_n",
        &rows,
    );
    let doc = json(&metrics(&[&path], &["--format", "json"]));
    assert!(doc["stops"].as_array().unwrap().is_empty(), "{doc}");
    assert_eq!(doc["events"].as_array().unwrap().len(), 1, "{doc}");
}

/// A 25 Hz log whose vehicle speed is a CAN channel updated at 10 Hz (held across rows), braked
/// from 50 km/h at 5 m/s² by a pedal, reading 0.0 for one CAN frame at about 8 km/h.
#[test]
fn a_speed_frame_that_drops_to_zero_is_removed_and_does_not_end_the_stop() {
    let dir = scratch();
    let (t0, v0, decel) = (1.0, 50.0 * KMH, 5.0);
    let t_stop = t0 + v0 / decel;
    let speed = |t: f64| {
        if t <= t0 {
            v0
        } else {
            (v0 - decel * (t - t0)).max(0.0)
        }
    };
    let t_drop = t0 + (v0 - 8.0 * KMH) / decel;
    let rows: Vec<Vec<f64>> = (0..((t_stop + 3.0) * 25.0) as usize)
        .map(|k| {
            let t = k as f64 / 25.0;
            let frame_t = (t * 10.0).floor() / 10.0; // the CAN frame the row holds
            let mut v = speed(frame_t);
            if (frame_t - (t_drop * 10.0).floor() / 10.0).abs() < 1e-9 {
                v = 0.0;
            }
            let pedal = if t >= t0 - 1e-9 && t < t_stop + 1.0 {
                if t < t0 + 1e-9 {
                    50.0
                } else {
                    300.0
                }
            } else {
                0.0
            };
            vec![t, v / KMH, pedal]
        })
        .collect();
    let path = csv(
        dir.path(),
        "can.csv",
        "time_s,vehicle_speed_kmh,pedal_force_n",
        &rows,
    );
    let doc = json(&metrics(&[&path], &["--format", "json"]));
    let stop = &doc["stops"][0];
    let notes = stop["notes"]["ingest"].as_str().unwrap();
    assert!(
        notes.contains("vehicle_speed_mps: 1 dropout(s) removed"),
        "{notes}"
    );
    let braking_time = num(stop, "braking_time_s");
    // The stop ends at standstill (less the 0.5 km/h stop speed), not at the dropout 1.6 s before.
    let expected = (v0 - 0.5 * KMH) / decel;
    assert!(
        (braking_time - expected).abs() < 0.1,
        "braking time {braking_time}, expected {expected}"
    );
}

#[test]
fn an_exactly_repeated_row_is_dropped_and_a_repeated_time_with_other_values_is_an_error() {
    let dir = scratch();
    let p = Profile::new(60.0, 1.0, 6.0);
    let mut rows: Vec<Vec<f64>> = (0..((p.t_standstill() + 1.0) * 100.0) as usize)
        .map(|k| k as f64 / 100.0)
        .map(|t| vec![t, p.speed(t), p.pedal_force(t, 50.0)])
        .collect();
    rows.insert(4, rows[3].clone());
    let path = csv(
        dir.path(),
        "repeat.csv",
        "time_s,vehicle_speed_mps,pedal_force_n",
        &rows,
    );
    let doc = json(&metrics(&[&path], &["--format", "json"]));
    let stop = &doc["stops"][0];
    let ingest = stop["notes"]["ingest"].as_str().unwrap();
    assert!(
        ingest.contains("1 exact duplicate sample(s) dropped") && ingest.contains("row 6"),
        "{ingest}"
    );
    assert!((num(stop, "braking_time_s") - p.braking_time_s(0.5)).abs() < 1e-3);

    rows[4][1] += 0.5;
    let path = csv(
        dir.path(),
        "clash.csv",
        "time_s,vehicle_speed_mps,pedal_force_n",
        &rows,
    );
    assert_bad(
        &metrics(&[&path], &[]),
        &["clash.csv", "time is repeated at row 6", "--repair-time"],
    );
}

#[test]
fn an_exact_duplicate_sample_of_an_mcap_log_is_dropped() {
    let dir = scratch();
    let log = common::LogSpec::road(vec![Profile::new(80.0, 1.0, 7.0)], 100.0);
    let mut run = log.run();
    for values in run.signals.values_mut() {
        let v = values[10];
        values.insert(10, v);
    }
    run.time_s.insert(10, run.time_s[10]);
    let path = write_mcap(&run, dir.path(), "dup.mcap");
    let doc = json(&metrics(&[&path], &["--format", "json"]));
    let ingest = doc["stops"][0]["notes"]["ingest"].as_str().unwrap();
    assert!(
        ingest.contains("/vehicle: 1 exact duplicate message(s) dropped"),
        "{ingest}"
    );
    assert!(!ingest.contains("--repair-time"), "{ingest}");
}

/// A brake-command channel published only while braking: blank in every row before the
/// application, 1 from its first sample, at 64 km/h.
#[test]
fn an_onset_channel_that_starts_on_gives_the_onset_at_its_first_sample() {
    let dir = scratch();
    let p = Profile {
        v0_mps: 64.0 * KMH,
        t0_s: 3.0,
        delay_s: 0.0,
        ramp_s: 0.0,
        decel_mps2: 6.0,
    };
    let rows: Vec<Vec<f64>> = (0..((p.t_standstill() + 1.0) * 100.0) as usize)
        .map(|k| k as f64 / 100.0)
        .map(|t| {
            vec![
                t,
                p.speed(t),
                if t >= p.t0_s - 1e-9 { 1.0 } else { f64::NAN },
            ]
        })
        .collect();
    let path = csv(
        dir.path(),
        "command.csv",
        "time_s,vehicle_speed_mps,brake_trigger",
        &rows,
    );
    let doc = json(&metrics(&[&path], &["--format", "json"]));
    let stops = doc["stops"].as_array().unwrap();
    assert_eq!(stops.len(), 1, "{doc}");
    let stop = &stops[0];
    assert!((num(stop, "t0_s") - p.t0_s).abs() < 1e-9);
    assert!(
        (num(stop, "onset_uncertainty_s") - 0.01).abs() < 1e-12,
        "one sample period"
    );
    let onset = stop["notes"]["onset"].as_str().unwrap();
    assert!(
        onset.contains("brake_trigger is already on at its first sample (3.000 s)"),
        "{onset}"
    );
    assert!(onset.contains("published only while braking"), "{onset}");
    // The gap before the channel's first sample does not void the timing: its cost is the onset's u.
    assert!(
        (num(stop, "braking_time_s") - p.braking_time_s(0.5)).abs() < 2e-3,
        "{stop}"
    );
    assert!(stop["uncertainty"]["braking_time_s"].as_f64().unwrap() >= 0.01 / 3f64.sqrt() - 1e-12);
}

/// A highway stretch: 62 km/h down to 41 km/h at 2.3 m/s² (ACC), the pedal never touched.
fn highway(dir: &Path) -> PathBuf {
    let (v0, v1, decel, t0) = (62.0 * KMH, 41.0 * KMH, 2.3, 5.0);
    let t1 = t0 + (v0 - v1) / decel;
    let speed = |t: f64| {
        if t <= t0 {
            v0
        } else if t <= t1 {
            v0 - decel * (t - t0)
        } else {
            v1
        }
    };
    let rows: Vec<Vec<f64>> = (0..((t1 + 5.0) * 50.0) as usize)
        .map(|k| k as f64 / 50.0)
        .map(|t| vec![t, speed(t), 0.0])
        .collect();
    csv(
        dir,
        "highway.csv",
        "time_s,vehicle_speed_mps,pedal_force_n",
        &rows,
    )
}

#[test]
fn a_log_without_braking_is_a_result_not_an_error() {
    let dir = scratch();
    let quiet = highway(dir.path());
    let out = metrics(&[&quiet], &["--format", "json"]);
    let doc = json(&out);
    assert!(
        doc["stops"].as_array().unwrap().is_empty() && doc["events"].as_array().unwrap().is_empty()
    );
    let note = doc["without_braking"][0]["note"].as_str().unwrap();
    assert!(
        note.contains("pedal_force_n never rose through the onset threshold of 50 N"),
        "{note}"
    );
    assert!(note.contains("41.0 to 62.0 km/h"), "{note}");
    assert!(
        out.stderr.contains("note: ") && out.stderr.contains("highway.csv: no brake application"),
        "{}",
        out.stderr
    );

    // Every format says so; a batch with a good log exits 0 and names the quiet one.
    for format in ["table", "md", "jsonl", "csv"] {
        let out = metrics(&[&quiet], &["--format", format]);
        assert_eq!(out.status, 0, "{format}: {}", out.stderr);
        let said = format!("{}{}", out.stdout, out.stderr);
        assert!(said.contains("no brake application"), "{format}: {said}");
    }
    let good = write_csv(
        &common::LogSpec::road(vec![Profile::new(80.0, 1.0, 7.0)], 100.0).run(),
        dir.path(),
        "good.csv",
    );
    let out = metrics(&[&good, &quiet], &["--format", "json"]);
    let doc = json(&out);
    assert_eq!(doc["stops"].as_array().unwrap().len(), 1);
    assert!(doc["without_braking"][0]["file"]
        .as_str()
        .unwrap()
        .ends_with("highway.csv"));
    // What needs stops (a comparison, a golden check) still refuses it, saying why.
    let out = brakeval(&["compare", path_str(&good), path_str(&quiet)]);
    assert_bad(
        &out,
        &["highway.csv", "no stop found", "pedal_force_n never rose"],
    );
}

#[test]
fn decelerations_without_a_brake_are_listed_when_asked_for() {
    let dir = scratch();
    let quiet = highway(dir.path());
    let doc = json(&metrics(
        &[&quiet],
        &["--format", "json", "--decel-events", "2"],
    ));
    let events = doc["events"].as_array().unwrap();
    assert_eq!(events.len(), 1, "{doc}");
    let e = &events[0];
    assert_eq!(e["onset"], "speed");
    // Read from the slope over ±0.25 s: the ends lie within the window's half width of the
    // profile's corners, and the mean deceleration between them is the profile's.
    assert!((num(e, "t0_s") - 5.0).abs() <= 0.26, "{e}");
    assert!((num(e, "mean_decel_mps2") - 2.3).abs() < 0.05, "{e}");
    assert!(
        (num(e, "v0_kmh") - 62.0).abs() < 1.0 && (num(e, "v_release_kmh") - 41.0).abs() < 1.0,
        "{e}"
    );
    assert!(
        e["notes"]["onset"]
            .as_str()
            .unwrap()
            .contains("no brake application"),
        "{e}"
    );
    // A deceleration that is too gentle, or too short, is not listed.
    let doc = json(&metrics(
        &[&quiet],
        &["--format", "json", "--decel-events", "3"],
    ));
    assert!(doc["events"].as_array().unwrap().is_empty(), "{doc}");
}

#[test]
fn a_reason_is_said_once_with_the_figures_it_voids() {
    let dir = scratch();
    // A road log without wheel speeds, cut off at 10 km/h.
    let p = Profile::new(80.0, 1.0, 7.0);
    let t_cut = p.time_at(10.0 * KMH);
    let rows: Vec<Vec<f64>> = (0..(t_cut * 100.0) as usize)
        .map(|k| k as f64 / 100.0)
        .map(|t| vec![t, p.speed(t), p.pedal_force(t, 50.0)])
        .collect();
    let path = csv(
        dir.path(),
        "cut.csv",
        "time_s,vehicle_speed_mps,pedal_force_n",
        &rows,
    );
    let doc = json(&metrics(&[&path], &["--format", "json"]));
    let stop = &doc["stops"][0];
    let voided = stop["voided"].as_object().expect("a voided map");
    let cut: Vec<(&String, &serde_json::Value)> = voided
        .iter()
        .filter(|(reason, _)| reason.contains("the stop is cut off"))
        .collect();
    assert_eq!(cut.len(), 1, "{voided:?}");
    let figures: Vec<&str> = cut[0]
        .1
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert_eq!(
        figures,
        [
            "braking_time_s",
            "braking_distance_m",
            "corrected_distance_m",
            "mean_decel_mps2"
        ]
    );
    let wheels: Vec<(&String, &serde_json::Value)> = voided
        .iter()
        .filter(|(reason, _)| reason.contains("no wheel speed"))
        .collect();
    assert_eq!(wheels.len(), 1, "{voided:?}");
    assert_eq!(
        wheels[0].1.as_array().unwrap().len(),
        6,
        "four wheels and the two headline figures: {voided:?}"
    );
    let text = serde_json::to_string(stop).unwrap();
    assert_eq!(text.matches("the stop is cut off").count(), 1, "{text}");
    assert_eq!(text.matches("no wheel speed").count(), 1, "{text}");
    assert!(!text.contains("no wheel_speed_fl_mps"), "{text}");
}
