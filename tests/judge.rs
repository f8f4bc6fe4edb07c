//! `brakeval judge` on series whose verdicts are known: stops made at constant deceleration in
//! closed form (tests/common), placed a small margin inside or outside each limit of the shipped
//! procedures, runs made invalid one rule at a time, a sequence linked between tests, and an
//! in-house procedure file with FMVSS 122's speed correction.

mod common;

use std::path::{Path, PathBuf};

use brakeval::run::{Run, Signal, Wheel};
use common::{assert_bad, brakeval, path_str, scratch, write_csv, LogSpec, Onset, Profile};
use serde_json::Value;

/// The stop speed `metrics` ends a stop at by default, km/h.
const STOP_SPEED_KMH: f64 = 0.5;

/// A stop from `v0_kmh` whose stopping distance (onset to the stop speed) is `distance_m`, in
/// closed form: the deceleration found by bisection on the profile's distance.
fn stop_with_distance(v0_kmh: f64, distance_m: f64) -> Profile {
    let (mut lo, mut hi) = (0.5, 20.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if Profile::new(v0_kmh, 1.0, mid).braking_distance_m(STOP_SPEED_KMH) > distance_m {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let p = Profile::new(v0_kmh, 1.0, 0.5 * (lo + hi));
    assert!((p.braking_distance_m(STOP_SPEED_KMH) - distance_m).abs() < 1e-9);
    p
}

fn run_of(p: Profile) -> Run {
    let mut spec = LogSpec::road(vec![p], 500.0);
    spec.onset = Onset::Pedal;
    spec.run()
}

fn write(dir: &Path, name: &str, run: &Run) -> PathBuf {
    write_csv(run, dir, name)
}

fn judge_json(args: &[&str]) -> (i32, Value) {
    let mut all: Vec<&str> = vec!["judge"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--format", "json"]);
    let out = brakeval(&all);
    assert!(!out.stderr.contains("panicked"), "{}", out.stderr);
    let json: Value = serde_json::from_str(&out.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}):\n{}\n{}", out.stdout, out.stderr));
    (out.status, json)
}

fn requirement<'a>(json: &'a Value, test: &str, id: &str) -> &'a Value {
    json["requirements"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["test"] == test && r["id"] == id)
        .unwrap_or_else(|| panic!("no requirement {test}/{id} in {json:#}"))
}

/// Six cold stops from 100 km/h, each `offset_m` from FMVSS 135's 70 m.
fn cold_series(dir: &Path, offset_m: f64) -> Vec<PathBuf> {
    (0..6)
        .map(|i| {
            write(
                dir,
                &format!("cold_{i}.csv"),
                &run_of(stop_with_distance(100.0, 70.0 + offset_m + 0.01 * i as f64)),
            )
        })
        .collect()
}

/// `judge fmvss135 LOGS --test cold-effectiveness --load GVWR`.
fn cold_args(logs: &[PathBuf]) -> Vec<&str> {
    let mut args: Vec<&str> = vec!["judge", "fmvss135"];
    args.extend(logs.iter().map(|p| path_str(p)));
    args.extend(["--test", "cold-effectiveness", "--load", "GVWR"]);
    args
}

#[test]
fn fmvss135_cold_effectiveness_passes_just_inside_70_m_and_fails_just_outside() {
    let dir = scratch();
    for (offset, verdict, status) in [(-0.25, "pass", 0), (0.25, "fail", 1)] {
        let sub = dir.path().join(format!("{offset}"));
        std::fs::create_dir(&sub).unwrap();
        let logs = cold_series(&sub, offset);
        let mut args: Vec<&str> = vec!["fmvss135"];
        args.extend(logs.iter().map(|p| path_str(p)));
        args.extend(["--test", "cold-effectiveness", "--load", "GVWR"]);
        let (code, json) = judge_json(&args);
        assert_eq!(json["verdict"], verdict, "{json:#}");
        assert_eq!(code, status);
        let r = requirement(&json, "cold-effectiveness", "stopping-distance");
        assert_eq!(r["clause"], "S7.5.3");
        assert_eq!(r["limit"].as_f64().unwrap(), 70.0);
        // At least one stop counts: the shortest, the first log's.
        let measured = r["measured"].as_f64().unwrap();
        assert!(
            (measured - (70.0 + offset)).abs() < 0.02,
            "measured {measured}"
        );
        assert!((r["margin"].as_f64().unwrap() + offset).abs() < 0.02);
        assert_eq!(r["runs"].as_array().unwrap().len(), 1);
        // The wheels turn (slip ≤ 25 %): no lock, on every stop.
        let lock = requirement(&json, "cold-effectiveness", "wheel-lock");
        assert_eq!(lock["status"], "pass", "{lock:#}");
        assert_eq!(lock["runs"].as_array().unwrap().len(), 1);
        assert_eq!(json["runs"].as_array().unwrap().len(), 6);
        assert!(json["runs"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["valid"] == true));
    }
}

#[test]
fn too_few_stops_are_incomplete_unless_one_already_passes() {
    let dir = scratch();
    // Three stops all outside: three more could still pass, so nothing is decided.
    let logs = cold_series(dir.path(), 0.5);
    let mut args: Vec<&str> = vec!["fmvss135"];
    args.extend(logs[..3].iter().map(|p| path_str(p)));
    args.extend(["--test", "cold-effectiveness", "--load", "GVWR"]);
    let (code, json) = judge_json(&args);
    assert_eq!(json["verdict"], "incomplete", "{json:#}");
    assert_eq!(code, 1);
    let r = requirement(&json, "cold-effectiveness", "stopping-distance");
    assert_eq!(r["status"], "incomplete");
    assert!(r["pass"].is_null());
    // One stop inside decides "at least one" with no more stops.
    let inside = write(
        dir.path(),
        "inside.csv",
        &run_of(stop_with_distance(100.0, 65.0)),
    );
    let (_, json) = judge_json(&[
        "fmvss135",
        path_str(&inside),
        "--test",
        "cold-effectiveness",
        "--load",
        "GVWR",
    ]);
    let r = requirement(&json, "cold-effectiveness", "stopping-distance");
    assert_eq!(r["status"], "pass");
    // …while the wheel-lock rule, held on all six, is still open.
    assert_eq!(
        requirement(&json, "cold-effectiveness", "wheel-lock")["status"],
        "incomplete"
    );
    assert_eq!(json["verdict"], "incomplete");
}

#[test]
fn r13h_type0_mfdd_is_judged_at_its_limit() {
    let dir = scratch();
    for (decel, status) in [(6.45, "pass"), (6.41, "fail")] {
        let log = write(
            dir.path(),
            &format!("type0_{decel}.csv"),
            &run_of(Profile::new(100.0, 1.0, decel)),
        );
        let (code, json) = judge_json(&[
            "r13h",
            path_str(&log),
            "--test",
            "type0-engine-disconnected",
            "--load",
            "laden",
        ]);
        let r = requirement(&json, "type0-engine-disconnected", "mfdd");
        assert_eq!(r["status"], status, "{r:#}");
        assert!((r["measured"].as_f64().unwrap() - decel).abs() < 2e-3);
        assert_eq!(r["limit"].as_f64().unwrap(), 6.43);
        assert_eq!(r["confirmed"], false);
        assert_eq!(code, if status == "pass" { 0 } else { 1 });
    }
}

fn reasons(json: &Value) -> Vec<String> {
    json["runs"][0]["reasons"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_str().unwrap().to_string())
        .collect()
}

fn type0(dir: &Path, name: &str, run: &Run) -> Value {
    let log = write(dir, name, run);
    judge_json(&[
        "r13h",
        path_str(&log),
        "--test",
        "type0-engine-disconnected",
        "--load",
        "laden",
    ])
    .1
}

#[test]
fn a_run_is_invalid_below_98_percent_of_the_speed_outside_the_force_range_or_accelerating() {
    let dir = scratch();
    let ok = type0(dir.path(), "ok.csv", &run_of(Profile::new(98.2, 1.0, 7.0)));
    assert_eq!(ok["runs"][0]["valid"], true, "{ok:#}");
    assert_eq!(ok["verdict"], "pass");

    let slow = type0(
        dir.path(),
        "slow.csv",
        &run_of(Profile::new(97.5, 1.0, 7.0)),
    );
    assert_eq!(slow["runs"][0]["valid"], false);
    assert!(
        reasons(&slow)[0].contains("below 98 % of the prescribed 100 km/h"),
        "{slow:#}"
    );
    // No valid stop: nothing can be judged.
    assert_eq!(slow["verdict"], "incomplete");

    let mut hard = run_of(Profile::new(100.0, 1.0, 7.0));
    let force = hard.signals.get_mut(&Signal::PedalForce).unwrap();
    force.iter_mut().for_each(|f| *f *= 1.3); // 400 N → 520 N
    let hard = type0(dir.path(), "hard.csv", &hard);
    assert!(
        reasons(&hard)[0].contains("control force 520 N outside 65–500 N"),
        "{hard:#}"
    );

    // Half-way through the stop the vehicle gains 2 km/h in 0.5 s, then brakes on as before.
    let profile = Profile::new(100.0, 1.0, 7.0);
    let mut speeding = run_of(profile);
    let t = speeding.time_s.clone();
    let gain_mps = 2.0 / 3.6;
    let resume_s = 2.5 - gain_mps / profile.decel_mps2;
    for (i, v) in speeding
        .signals
        .get_mut(&Signal::VehicleSpeed)
        .unwrap()
        .iter_mut()
        .enumerate()
    {
        if t[i] > 2.5 && t[i] <= 3.0 {
            *v = profile.speed(2.5) + gain_mps * (t[i] - 2.5) / 0.5;
        } else if t[i] > 3.0 {
            *v = profile.speed(t[i] - 3.0 + resume_s);
        }
    }
    let speeding = type0(dir.path(), "speeding.csv", &speeding);
    assert_eq!(speeding["runs"][0]["valid"], false);
    assert!(
        reasons(&speeding)[0].contains("accelerated inside the stop"),
        "{speeding:#}"
    );
}

#[test]
fn a_wheel_locked_longer_than_a_tenth_of_a_second_above_15_kmh_fails() {
    let dir = scratch();
    for (locked_s, status) in [(0.06, "pass"), (0.16, "fail")] {
        let mut run = run_of(stop_with_distance(100.0, 60.0));
        let t = run.time_s.clone();
        let wheel = run.signals.get_mut(&Signal::WheelSpeed(Wheel::Rl)).unwrap();
        for (i, w) in wheel.iter_mut().enumerate() {
            if t[i] >= 2.0 && t[i] < 2.0 + locked_s {
                *w = 0.0;
            }
        }
        let log = write(dir.path(), &format!("lock_{locked_s}.csv"), &run);
        let (_, json) = judge_json(&[
            "fmvss135",
            path_str(&log),
            "--test",
            "cold-effectiveness",
            "--load",
            "GVWR",
        ]);
        let r = requirement(&json, "cold-effectiveness", "wheel-lock");
        let measured = r["measured"].as_f64().unwrap();
        assert!((measured - locked_s).abs() < 0.003, "{r:#}");
        if status == "fail" {
            assert_eq!(r["status"], "fail");
            assert_eq!(json["verdict"], "fail");
        } else {
            // One stop of six, all of which must hold: not yet decided.
            assert_eq!(r["status"], "incomplete");
            assert!(r["margin"].as_f64().unwrap() > 0.0);
        }
    }
}

#[test]
fn the_hot_stop_is_held_to_60_percent_of_the_shortest_gvwr_cold_stops_deceleration() {
    let dir = scratch();
    // Cold GVWR stops: the shortest is 55 m; an LLVW stop at 50 m must not be the reference.
    let mut lines = vec!["file,test,load,order".to_string()];
    for (i, (s, load)) in [(58.0, "GVWR"), (55.0, "GVWR"), (50.0, "LLVW")]
        .iter()
        .enumerate()
    {
        let name = format!("cold_{i}.csv");
        write(dir.path(), &name, &run_of(stop_with_distance(100.0, *s)));
        lines.push(format!("{name},cold-effectiveness,{load},{i}"));
    }
    // s ≤ 0.10·v + (s_c − 0.10·v)/0.60 = 10 + 45/0.6 = 85 m at v = 100 km/h.
    let limit = 10.0 + 45.0 / 0.6;
    for (offset, status) in [(-0.3, "pass"), (0.3, "fail")] {
        let hot = format!("hot_{offset}.csv");
        write(
            dir.path(),
            &hot,
            &run_of(stop_with_distance(100.0, limit + offset)),
        );
        write(
            dir.path(),
            "hot_2.csv",
            &run_of(stop_with_distance(100.0, 80.0)),
        );
        let mut manifest = lines.clone();
        manifest.push(format!("{hot},hot-performance,GVWR,10"));
        manifest.push("hot_2.csv,hot-performance,GVWR,11".into());
        let path = dir.path().join("series.csv");
        std::fs::write(&path, manifest.join("\n") + "\n").unwrap();
        let (_, json) = judge_json(&["fmvss135", "--manifest", path_str(&path)]);
        let r = requirement(&json, "hot-performance", "hot-stop-1-deceleration");
        assert_eq!(r["clause"], "S7.14.4(a)");
        assert!((r["limit"].as_f64().unwrap() - limit).abs() < 0.02, "{r:#}");
        assert_eq!(r["status"], status, "{r:#}");
        assert!(r["runs"][0]
            .as_str()
            .unwrap()
            .ends_with(&format!("{hot}#1")));
        assert!(
            r["notes"].to_string().contains("cold_1.csv#1"),
            "the reference is the shortest GVWR cold stop: {r:#}"
        );
        // S7.14.4(b): at least one of the two hot stops within 89 m.
        assert_eq!(
            requirement(&json, "hot-performance", "stopping-distance")["status"],
            "pass"
        );
    }
}

#[test]
fn an_in_house_procedure_with_the_fmvss122_correction_is_judged_without_code() {
    let dir = scratch();
    let procedure = dir.path().join("inhouse.toml");
    std::fs::write(
        &procedure,
        r#"
id = "inhouse"
title = "Panic stop from 80 km/h"
source = "in-house test spec 7"

[[test]]
id = "panic-stop"
title = "Panic stop"
clause = "7.1"
speed_kmh = 80
stops = 1
counts = "all"

  [[test.requirement]]
  id = "distance"
  clause = "7.1.2"
  kind = "stopping-distance"
  a = 0.1
  b = 0.0060
  correction = "fmvss122"
"#,
    )
    .unwrap();
    // Made at 83 km/h with s_a = 45 m: S_s = 0.1·80 + (45 − 0.1·83)·80²/83² = 42.1 m, inside
    // 0.1·80 + 0.006·80² = 46.4 m.
    let made = stop_with_distance(83.0, 45.0);
    let log = write(dir.path(), "panic.csv", &run_of(made));
    let (code, json) = judge_json(&[path_str(&procedure), path_str(&log), "--test", "panic-stop"]);
    let r = requirement(&json, "panic-stop", "distance");
    let expected = 0.1 * 80.0 + (45.0 - 0.1 * 83.0) * 80.0 * 80.0 / (83.0 * 83.0);
    assert!(
        (r["measured"].as_f64().unwrap() - expected).abs() < 0.03,
        "{r:#}"
    );
    assert_eq!(r["correction"], "fmvss122");
    assert_eq!(r["limit"].as_f64().unwrap(), 0.1 * 80.0 + 0.006 * 6400.0);
    assert_eq!(json["verdict"], "pass");
    assert_eq!(code, 0);
    // 6 km/h off the test speed: the correction does not hold and the stop is not judged on it.
    let far = write(
        dir.path(),
        "far.csv",
        &run_of(stop_with_distance(86.0, 50.0)),
    );
    let (_, json) = judge_json(&[path_str(&procedure), path_str(&far), "--test", "panic-stop"]);
    let r = requirement(&json, "panic-stop", "distance");
    assert_eq!(r["status"], "not-judged", "{r:#}");
    assert!(r["notes"]
        .to_string()
        .contains("FMVSS 122 correction does not hold"));
}

#[test]
fn junit_has_one_case_per_requirement_and_markdown_and_csv_carry_the_verdicts() {
    let dir = scratch();
    let logs = cold_series(dir.path(), 0.25);
    let junit = dir.path().join("verdicts.xml");
    let mut args = cold_args(&logs);
    args.extend(["--junit", path_str(&junit)]);
    let out = brakeval(&args);
    assert_eq!(out.status, 1, "{}", out.stderr);
    assert!(out.stdout.contains("verdict: fail"), "{}", out.stdout);
    // Read back as XML: one suite (the test at its load), a case per requirement, the failing
    // one carrying its measured figure and limit.
    let xml = std::fs::read_to_string(&junit).unwrap();
    let doc = roxmltree::Document::parse(&xml).unwrap();
    let suites: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("testsuite"))
        .collect();
    assert_eq!(suites.len(), 1, "{xml}");
    assert_eq!(
        suites[0].attribute("name"),
        Some("cold-effectiveness (GVWR)")
    );
    // Distance and wheel lock of S7.5, and the yaw and lane of every stop (S6.5.4.2).
    assert_eq!(suites[0].attribute("tests"), Some("4"));
    assert_eq!(suites[0].attribute("failures"), Some("1"));
    let cases: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("testcase"))
        .collect();
    assert_eq!(cases.len(), 4);
    let failed: Vec<_> = cases
        .iter()
        .filter_map(|c| {
            c.children()
                .find(|n| n.has_tag_name("failure"))
                .map(|f| (c, f))
        })
        .collect();
    assert_eq!(failed.len(), 1);
    assert_eq!(
        failed[0].0.attribute("name"),
        Some("stopping-distance S7.5.3")
    );
    let message = failed[0].1.attribute("message").unwrap();
    assert!(
        message.contains("measured 70.25 m, limit 70.00 m, margin -0.25"),
        "{message}"
    );
    // The lock rule holds on all six: a case with nothing in it.
    let lock = cases
        .iter()
        .find(|c| c.attribute("name") == Some("wheel-lock S7.5.2(d)"))
        .unwrap();
    assert_eq!(lock.children().filter(|n| n.is_element()).count(), 0);
    // These logs have no yaw rate: the yaw rule is skipped, not failed.
    let yaw = cases
        .iter()
        .find(|c| c.attribute("name") == Some("yaw-angle S6.5.4.2"))
        .unwrap();
    assert!(yaw.children().any(|n| n.has_tag_name("skipped")));
    let mut md = args.clone();
    md.truncate(md.len() - 2);
    md.extend(["--format", "md"]);
    let out = brakeval(&md);
    assert!(out.stdout.contains("**Verdict: fail.**"), "{}", out.stdout);
    let mut csv = md.clone();
    csv.truncate(csv.len() - 1);
    csv.push("csv");
    let out = brakeval(&csv);
    let mut rows = out.stdout.lines();
    assert!(rows
        .next()
        .unwrap()
        .starts_with("procedure,test,load,requirement,clause"));
    assert!(
        out.stdout.contains("stopping-distance,S7.5.3,true"),
        "{}",
        out.stdout
    );
}

#[test]
fn unknown_procedures_tests_and_unassigned_logs_are_bad_input() {
    let dir = scratch();
    let log = write(dir.path(), "a.csv", &run_of(Profile::new(100.0, 1.0, 7.0)));
    assert_bad(
        &brakeval(&["judge", "fmvss999", path_str(&log), "--test", "x"]),
        &["fmvss999", "fmvss135, r13h, r13"],
    );
    assert_bad(
        &brakeval(&["judge", "fmvss135", path_str(&log), "--test", "cold"]),
        &["no test \"cold\"", "cold-effectiveness", "recovery"],
    );
    assert_bad(
        &brakeval(&["judge", "fmvss135", path_str(&log)]),
        &["a.csv", "no test given", "--test NAME"],
    );
    assert_bad(
        &brakeval(&[
            "judge",
            "fmvss135",
            path_str(&log),
            "--test",
            "cold-effectiveness",
            "--load",
            "half",
        ]),
        &["GVWR, LLVW", "\"half\""],
    );
    assert_bad(
        &brakeval(&[
            "judge",
            "r13h",
            path_str(&log),
            "--test",
            "type0-engine-connected",
        ]),
        &["--vmax"],
    );
    let manifest = dir.path().join("series.csv");
    std::fs::write(
        &manifest,
        "file,test\na.csv,cold-effectiveness\ngone.csv,cold-effectiveness\n",
    )
    .unwrap();
    assert_bad(
        &brakeval(&["judge", "fmvss135", "--manifest", path_str(&manifest)]),
        &["gone.csv"],
    );
    let procedure = |name: &str, text: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let head = "id = \"x\"\ntitle = \"x\"\nsource = \"x\"\n[[test]]\nid = \"t\"\ntitle = \"t\"\nclause = \"1\"\nspeed_kmh = 50\nstops = 1\ncounts = \"all\"\n";
    let formula = procedure(
        "formula.toml",
        &format!("{head}[[test.requirement]]\nid = \"r\"\nclause = \"1\"\nkind = \"stopping-distance\"\na = 0.1\nb = \"0.0060·v²\"\n"),
    );
    assert_bad(
        &brakeval(&["judge", path_str(&formula), path_str(&log), "--test", "t"]),
        &["formula.toml", "not a valid procedure file", "invalid type"],
    );
    let dangling = procedure(
        "dangling.toml",
        &format!("{head}[[link]]\nid = \"l\"\ntest = \"t\"\nclause = \"2\"\nkind = \"mfdd-ratio\"\nmin_fraction = 0.6\nreference_test = \"cold\"\n"),
    );
    assert_bad(
        &brakeval(&["judge", path_str(&dangling), path_str(&log), "--test", "t"]),
        &[
            "dangling.toml",
            "link \"l\"",
            "no test \"cold\"",
            "the tests are t",
        ],
    );
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "id = \"x\"\ntitle = \"x\"\nsource = \"x\"\n[[test]]\nid = \"t\"\ntitle = \"t\"\nclause = \"1\"\nspeed_kmh = 50\nstops = 1\ncounts = \"all\"\n[[test.requirement]]\nid = \"r\"\nclause = \"1\"\nkind = \"stopping-distance\"\na = 0.1\nbb = 0.006\n").unwrap();
    assert_bad(
        &brakeval(&["judge", path_str(&bad), path_str(&log), "--test", "t"]),
        &["bad.toml", "not a valid procedure file", "bb"],
    );
}

const FADE_PROCEDURE: &str = r#"
id = "fade"
title = "Cold stop, then a fade series"
source = "in-house"

[[test]]
id = "cold"
title = "Cold stop"
clause = "1"
speed_kmh = 100
stops = 1
counts = "best"

  [[test.requirement]]
  id = "mfdd"
  clause = "1.1"
  kind = "mfdd"
  min_mps2 = 5.0

[[test]]
id = "fade"
title = "Fade series"
clause = "2"
speed_kmh = 100
stops = 5
counts = "all"

  [[test.requirement]]
  id = "mfdd"
  clause = "2.1"
  kind = "mfdd"
  min_mps2 = 5.0
"#;

#[test]
fn a_fade_series_gives_its_trend_hot_over_cold_and_gain() {
    let dir = scratch();
    let procedure = dir.path().join("fade.toml");
    std::fs::write(&procedure, FADE_PROCEDURE).unwrap();
    let cold = Profile::new(100.0, 1.0, 7.5);
    let mut lines = vec!["file,test,order".to_string()];
    write(dir.path(), "cold.csv", &run_of(cold));
    lines.push("cold.csv,cold,0".into());
    let decels = [7.0, 6.8, 6.6, 6.4, 6.2];
    for (i, d) in decels.iter().enumerate() {
        write(
            dir.path(),
            &format!("fade_{i}.csv"),
            &run_of(Profile::new(100.0, 1.0, *d)),
        );
        lines.push(format!("fade_{i}.csv,fade,{}", i + 1));
    }
    let manifest = dir.path().join("series.csv");
    std::fs::write(&manifest, lines.join("\n") + "\n").unwrap();
    let (code, json) = judge_json(&[path_str(&procedure), "--manifest", path_str(&manifest)]);
    assert_eq!(json["verdict"], "pass", "{json:#}");
    assert_eq!(code, 0);
    let fade = json["tests"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["id"] == "fade")
        .unwrap();
    let series = &fade["series"];
    // MFDD falls by 0.2 m/s² a stop, exactly: the least-squares slope is −0.2.
    assert!(
        (series["fade_mps2_per_stop"].as_f64().unwrap() + 0.2).abs() < 2e-3,
        "{series:#}"
    );
    assert!((series["last_over_first"].as_f64().unwrap() - 6.2 / 7.0).abs() < 1e-3);
    assert!((series["hot_over_cold"].as_f64().unwrap() - 7.0 / 7.5).abs() < 1e-3);
    // The pedal force rises from 50 N at onset at 2000 N/s to 400 N and holds to standstill:
    // its mean over the stop, over the MFDD, is the gain.
    let p = Profile::new(100.0, 1.0, 7.0);
    let t = p.braking_time_s(STOP_SPEED_KMH);
    let ramp_s = 350.0 / 2000.0;
    let mean_force = (225.0 * ramp_s + 400.0 * (t - ramp_s)) / t;
    let run = &json["runs"][1];
    assert!(
        (run["control_force_mean_n"].as_f64().unwrap() / mean_force - 1.0).abs() < 0.01,
        "{run:#}"
    );
    assert!((run["gain_n_per_mps2"].as_f64().unwrap() / (mean_force / 7.0) - 1.0).abs() < 0.01);
    // The synthetic wheels' slip, 12 ± 5 % at 8 Hz on the front left from t_b = onset + 0.12 s,
    // passes 10 % at once and first falls back by 5 points after its peak at a quarter period:
    // read from the wheel speeds (the log has no ABS channel), ABS starts there.
    assert_eq!(run["abs_start_from"], "wheel slip", "{run:#}");
    let peak_s = 0.12 + 1.0 / (4.0 * 8.0);
    assert!(
        (run["abs_start_s"].as_f64().unwrap() - peak_s).abs() < 0.003,
        "{run:#}"
    );
    assert!(run["abs_start_pressure_pa"].is_null());
}

#[test]
fn abs_starts_where_the_valves_first_dump_and_the_wheel_speeds_show_it_too() {
    use brakeval::analysis::judge::stop_figures;
    use brakeval::sim::{simulate, Scenario, SimParams};
    use brakeval::MetricsConfig;
    let stop = simulate(
        &SimParams::default(),
        &Scenario {
            v0_kmh: 80.0,
            rate_hz: 500.0,
            ..Scenario::default()
        },
    )
    .unwrap();
    let run = stop.run;
    let cfg = MetricsConfig::default();
    let evaluation = brakeval::metrics::evaluate(&run, &cfg).unwrap();
    let s = &evaluation.stops[0];
    let reference = brakeval::stops::Reference::of(&run, &cfg).ok();
    let figures = stop_figures::of(&run, s, reference.as_ref(), &[], None);
    // The simulator's run carries its valves: the first dump after onset, found here on its own.
    let dump = (0..run.len())
        .find(|&i| {
            run.time_s[i] >= s.t0_s
                && Wheel::ALL
                    .iter()
                    .any(|w| run.extra[&format!("abs_phase_{w}")][i] == 2.0)
        })
        .expect("the stop has ABS cycles");
    let pressure = Wheel::ALL
        .iter()
        .map(|&w| run.get(Signal::BrakePressure(w)).unwrap()[dump])
        .fold(f64::MIN, f64::max);
    assert_eq!(figures.abs_start_from, Some("abs channel"));
    assert_eq!(figures.abs_start_pressure_pa, Some(pressure));
    let at_s = run.time_s[dump] - s.t0_s;
    assert!((figures.abs_start_s.unwrap() - at_s).abs() < 1e-9);
    // Written as CSV, the valves are not read back: the wheel speeds show the first release, at
    // the peak of the slip the valve's dump ends.
    let dir = scratch();
    let log = write(dir.path(), "road.csv", &run);
    let (_, json) = judge_json(&[
        "r13",
        path_str(&log),
        "--test",
        "type0-n1",
        "--load",
        "laden",
    ]);
    let read = &json["runs"][0];
    assert_eq!(read["abs_start_from"], "wheel slip", "{read:#}");
    let from_slip = read["abs_start_s"].as_f64().unwrap();
    assert!(
        (from_slip - at_s).abs() <= 0.01,
        "valves {at_s} s, wheel slip {from_slip} s"
    );
}

#[test]
fn a_report_directory_holds_the_verdict_its_plots_and_tables() {
    let dir = scratch();
    let logs = cold_series(dir.path(), 0.25);
    let report = dir.path().join("report");
    let mut args = cold_args(&logs);
    args.extend(["-o", path_str(&report)]);
    let out = brakeval(&args);
    assert_eq!(out.status, 1, "{}", out.stderr);
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(md.contains("Verdict: fail"), "{md}");
    assert!(md.contains("S7.5.3"));
    for file in [
        "index.html",
        "verdict.json",
        "verdict.csv",
        "plots/distances.svg",
        "plots/fade.png",
    ] {
        assert!(report.join(file).is_file(), "{file} missing");
    }
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("verdict.json")).unwrap())
            .unwrap();
    assert_eq!(json["verdict"], "fail");
}

/// `run` with a constant yaw rate from `from_s` to standstill, zero before.
fn yawing(mut run: Run, from_s: f64, until_s: f64, rate_rps: f64) -> Run {
    let yaw = run
        .time_s
        .iter()
        .map(|&t| {
            if t >= from_s && t <= until_s {
                rate_rps
            } else {
                0.0
            }
        })
        .collect();
    run.signals.insert(Signal::YawRate, yaw);
    run
}

#[test]
fn the_yaw_angle_of_every_stop_is_held_to_15_degrees_and_the_path_to_an_in_house_lane() {
    let dir = scratch();
    let p = stop_with_distance(100.0, 60.0);
    let t_end = p.t0_s + p.braking_time_s(STOP_SPEED_KMH);
    let duration = t_end - p.t0_s;
    for (angle_deg, status) in [(14.7_f64, "pass"), (15.3, "fail")] {
        let rate = angle_deg.to_radians() / duration;
        let log = write(
            dir.path(),
            &format!("yaw_{angle_deg}.csv"),
            &yawing(run_of(p), p.t0_s, t_end + 1.0, rate),
        );
        let mut args = cold_args(std::slice::from_ref(&log));
        args.extend(["--format", "json"]);
        let out = brakeval(&args);
        let json: Value = serde_json::from_str(&out.stdout).unwrap();
        let r = requirement(&json, "cold-effectiveness", "yaw-angle");
        assert_eq!(r["clause"], "S6.5.4.2");
        // The yaw rate is sampled at 500 Hz: the angle is known to a sample's turn.
        assert!(
            (r["measured"].as_f64().unwrap() - angle_deg).abs() < 0.05,
            "{r:#}"
        );
        if status == "fail" {
            assert_eq!(r["status"], "fail");
        } else {
            assert_eq!(
                r["status"], "incomplete",
                "one stop of six, all must hold: {r:#}"
            );
        }
        let d = &json["runs"][0]["directional"];
        // Straight before the onset: no bias seen, so no uncertainty from it.
        assert_eq!(d["u_yaw_angle_deg"].as_f64(), Some(0.0), "{d:#}");
    }

    // The path: y = ∫ v·sin(r·(t − t0)) dt, here by Simpson's rule on the closed-form speed.
    let rate = 2.0_f64.to_radians() / duration;
    let n = 20_000;
    let h = duration / n as f64;
    let f = |k: usize| {
        let t = p.t0_s + k as f64 * h;
        p.speed(t) * (rate * (t - p.t0_s)).sin()
    };
    let y: f64 = (0..=n)
        .map(|k| {
            let w = if k == 0 || k == n {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            w * f(k)
        })
        .sum::<f64>()
        * h
        / 3.0;
    let procedure = dir.path().join("lane.toml");
    std::fs::write(
        &procedure,
        format!(
            "id = \"lane\"\ntitle = \"lane\"\nsource = \"in-house\"\n[[test]]\nid = \"stop\"\ntitle = \"stop\"\nclause = \"1\"\nspeed_kmh = 100\nstops = 1\ncounts = \"all\"\n[[test.requirement]]\nid = \"lane\"\nclause = \"1.1\"\nkind = \"lateral-deviation\"\nmax_m = {}\n",
            y + 0.05
        ),
    )
    .unwrap();
    let log = write(
        dir.path(),
        "drift.csv",
        &yawing(run_of(p), p.t0_s, t_end + 1.0, rate),
    );
    let (code, json) = judge_json(&[path_str(&procedure), path_str(&log), "--test", "stop"]);
    let r = requirement(&json, "stop", "lane");
    assert!(
        (r["measured"].as_f64().unwrap() - y).abs() < 0.01,
        "y {y}: {r:#}"
    );
    assert_eq!(r["status"], "pass");
    assert_eq!(code, 0);

    // FMVSS 135's lane: a 2 × 5 m vehicle's farthest corner reaches y + 1·cos ψ + 2.5·sin ψ at
    // the end of the stop (everything grows with ψ), against half of the 3.5 m lane.
    let psi = 2.0_f64.to_radians();
    let reach = y + psi.cos() + 2.5 * psi.sin();
    let mut args = cold_args(std::slice::from_ref(&log));
    args.extend([
        "--vehicle-width",
        "2",
        "--vehicle-length",
        "5",
        "--format",
        "json",
    ]);
    let out = brakeval(&args);
    let json: Value =
        serde_json::from_str(&out.stdout).unwrap_or_else(|_| panic!("{}", out.stderr));
    let lane = requirement(&json, "cold-effectiveness", "lane");
    assert!(
        (lane["measured"].as_f64().unwrap() - reach).abs() < 0.01,
        "{reach}: {lane:#}"
    );
    assert_eq!(lane["limit"].as_f64().unwrap(), 1.75);
    assert_eq!(
        lane["status"],
        if reach <= 1.75 { "incomplete" } else { "fail" },
        "{lane:#}"
    );
    // Without the vehicle's size the lane is not judged, and says what is missing.
    let (_, json) = judge_json(&cold_args(std::slice::from_ref(&log))[1..]);
    let lane = requirement(&json, "cold-effectiveness", "lane");
    assert_eq!(lane["status"], "not-judged");
    assert!(
        lane["notes"].to_string().contains("--vehicle-width"),
        "{lane:#}"
    );
}

/// `judge r13h LOG --test split-mu --load unladen`, as JSON.
fn judge_split_mu(log: &std::path::Path) -> serde_json::Value {
    judge_json(&[
        "r13h",
        path_str(log),
        "--test",
        "split-mu",
        "--load",
        "unladen",
    ])
    .1
}

#[test]
fn a_simulated_split_mu_stop_is_judged_on_its_own_path_and_steering() {
    use brakeval::sim::{simulate, Scenario, SimParams, Surface};
    use brakeval::MetricsConfig;
    let stop = simulate(
        &SimParams::default(),
        &Scenario {
            surface: Surface::Split,
            v0_kmh: 50.0,
            rate_hz: 500.0,
            ..Scenario::default()
        },
    )
    .unwrap();
    let run = stop.run;
    let evaluation = brakeval::metrics::evaluate(&run, &MetricsConfig::default()).unwrap();
    let s = &evaluation.stops[0];
    let t_end = s.t_end_s.unwrap();
    let inside: Vec<usize> = (0..run.len())
        .filter(|&i| run.time_s[i] >= s.t0_s && run.time_s[i] <= t_end)
        .collect();
    let first = inside[0];
    let channel = |signal| run.get(signal).expect("the road rig logs it");
    let (heading, lateral, steering) = (
        channel(Signal::Heading),
        channel(Signal::LateralPosition),
        channel(Signal::SteeringWheelAngle),
    );
    let largest = |v: &[f64], until: f64| {
        inside
            .iter()
            .filter(|&&i| run.time_s[i] <= until)
            .map(|&i| (v[i] - v[first]).abs())
            .fold(0.0, f64::max)
    };
    let yaw_max_deg = largest(heading, f64::INFINITY).to_degrees();
    let path_max_m = largest(lateral, f64::INFINITY);
    let steering_2s_deg = largest(steering, run.time_s[first] + 2.0).to_degrees();
    let steering_deg = largest(steering, f64::INFINITY).to_degrees();
    // A split-μ stop turns the truck and its driver steers against it.
    assert!(
        yaw_max_deg > 0.5 && steering_deg > 10.0,
        "{yaw_max_deg}° {steering_deg}°"
    );

    // The logged heading is the simulator's integral of its yaw rate: the yaw rate's trapezoid
    // on the 500 Hz samples gives the same angle.
    let yaw = channel(Signal::YawRate);
    let integrated: f64 = inside
        .windows(2)
        .map(|p| 0.5 * (yaw[p[0]] + yaw[p[1]]) * (run.time_s[p[1]] - run.time_s[p[0]]))
        .sum();
    let logged = heading[*inside.last().unwrap()] - heading[first];
    assert!(
        (integrated - logged).abs().to_degrees() < 0.01,
        "{integrated} {logged}"
    );

    let dir = scratch();
    let log = write(dir.path(), "split.csv", &run);
    let json = judge_split_mu(&log);
    let d = &json["runs"][0]["directional"];
    assert_eq!(d["yaw_from"], "heading", "{d:#}");
    assert_eq!(d["lateral_from"], "lateral position");
    let close = |key: &str, want: f64| {
        let got = d[key].as_f64().unwrap();
        assert!(
            (got - want).abs() <= 1e-9 * want.abs().max(1.0),
            "{key}: {got} against {want}"
        );
    };
    close("yaw_angle_max_deg", yaw_max_deg);
    close("lateral_deviation_max_m", path_max_m);
    close("steering_correction_first_2s_deg", steering_2s_deg);
    close("steering_correction_deg", steering_deg);
    let r = requirement(&json, "split-mu", "steering-first-2s");
    assert_eq!(
        r["measured"].as_f64().unwrap(),
        d["steering_correction_first_2s_deg"].as_f64().unwrap()
    );
    assert_eq!(
        r["status"],
        if steering_2s_deg <= 120.0 {
            "pass"
        } else {
            "fail"
        }
    );
    assert_eq!(r["confirmed"], false);

    // Without the heading and position channels the same stop's path comes from its yaw rate:
    // the heading's path, which leaves out the side slip.
    let mut yaw_only = run.clone();
    yaw_only.signals.remove(&Signal::Heading);
    yaw_only.signals.remove(&Signal::LateralPosition);
    let log = write(dir.path(), "split_yaw.csv", &yaw_only);
    let json = judge_split_mu(&log);
    let d = &json["runs"][0]["directional"];
    assert_eq!(d["yaw_from"], "yaw rate");
    assert!(
        (d["yaw_angle_max_deg"].as_f64().unwrap() - yaw_max_deg).abs() < 0.01,
        "{d:#}"
    );
    let from_yaw = d["lateral_deviation_max_m"].as_f64().unwrap();
    // That path is ∫ v·sin ψ dt on the heading, here on the logged heading and speed.
    let speed = channel(Signal::VehicleSpeed);
    let (mut y, mut y_max) = (0.0_f64, 0.0_f64);
    for p in inside.windows(2) {
        let (a, b) = (p[0], p[1]);
        let term = |i: usize| speed[i] * (heading[i] - heading[first]).sin();
        y += 0.5 * (term(a) + term(b)) * (run.time_s[b] - run.time_s[a]);
        y_max = y_max.max(y.abs());
    }
    assert!(
        (from_yaw - y_max).abs() < 0.01,
        "{from_yaw} against {y_max}"
    );
    // The simulator's own path has the side slip too, which turns the body's velocity back
    // towards the line: the heading's path is the larger.
    assert!(from_yaw > path_max_m, "{from_yaw} {path_max_m}");
}
