//! `brakeval summary`: repeated stops grouped by condition (or `--by`), with n, mean, standard
//! deviation, min, max and the 95 % interval of the mean, from logs, metrics tables or metrics
//! JSON, in every format.

mod common;

use std::path::{Path, PathBuf};

use common::*;

/// A log of one stop from 80 km/h at `decel` m/s², filed under `condition`, with `tags`.
fn log(dir: &Path, name: &str, condition: &str, decel: f64, tags: &[(&str, &str)]) -> PathBuf {
    let mut run = LogSpec::road(vec![Profile::new(80.0, 1.0, decel)], 500.0).run();
    run.meta.condition = Some(condition.to_string());
    for (k, v) in tags {
        run.meta.tags.insert(k.to_string(), v.to_string());
    }
    write_mcap(&run, dir, name)
}

fn campaign(dir: &Path) -> Vec<PathBuf> {
    vec![
        log(dir, "high_1.mcap", "high", 7.0, &[("driver", "anna")]),
        log(dir, "high_2.mcap", "high", 7.5, &[("driver", "ben")]),
        log(dir, "high_3.mcap", "high", 8.0, &[("driver", "anna")]),
        log(dir, "low_1.mcap", "low", 2.0, &[("driver", "ben")]),
        log(dir, "low_2.mcap", "low", 2.5, &[("driver", "anna")]),
        log(dir, "split_1.mcap", "split", 4.0, &[("driver", "ben")]),
    ]
}

fn summary_json(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["summary"];
    all.extend_from_slice(args);
    all.extend(["--format", "json"]);
    let out = brakeval(&all);
    assert_eq!(out.status, 0, "{}", out.stderr);
    serde_json::from_str(&out.stdout).unwrap()
}

fn group<'a>(doc: &'a serde_json::Value, label: &str, value: &str) -> &'a serde_json::Value {
    doc["groups"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g["key"][label] == value)
        .unwrap_or_else(|| panic!("no group {label}={value}: {doc}"))
}

/// The summary's statistics are those of the stops' own figures, worked out here: mean, sample
/// standard deviation, extremes, and mean ± t(0.975, n − 1)·sd/√n with t(0.975, 2) = 4.302653.
#[test]
fn statistics_are_those_of_the_stops() {
    let dir = scratch();
    let logs = campaign(dir.path());
    let stops = metrics_json(&logs.iter().map(PathBuf::as_path).collect::<Vec<_>>(), &[]);
    let times: Vec<f64> = stops
        .iter()
        .filter(|s| s["condition"] == "high")
        .map(|s| num(s, "braking_time_s"))
        .collect();
    assert_eq!(times.len(), 3);
    let mean = times.iter().sum::<f64>() / 3.0;
    let sd = (times.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
    let half = 4.302652729911275 * sd / 3f64.sqrt();

    let paths: Vec<&str> = logs.iter().map(|p| path_str(p)).collect();
    let doc = summary_json(&paths);
    let high = group(&doc, "condition", "high");
    assert_eq!(high["stops"], 3);
    let t = &high["figures"]["braking_time_s"];
    assert_eq!(t["n"], 3);
    assert!((t["mean"].as_f64().unwrap() - mean).abs() < 1e-12, "{t}");
    assert!((t["sd"].as_f64().unwrap() - sd).abs() < 1e-12, "{t}");
    assert!(
        (t["ci95"][0].as_f64().unwrap() - (mean - half)).abs() < 1e-9,
        "{t}"
    );
    assert!(
        (t["ci95"][1].as_f64().unwrap() - (mean + half)).abs() < 1e-9,
        "{t}"
    );
    let min = times.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(t["min"].as_f64().unwrap(), min);
    // The closed form agrees: a stop from 80 km/h at a = 7, 7.5, 8 m/s².
    let closed: f64 = [7.0, 7.5, 8.0]
        .iter()
        .map(|&a| Profile::new(80.0, 1.0, a).braking_time_s(0.5))
        .sum::<f64>()
        / 3.0;
    assert!((t["mean"].as_f64().unwrap() - closed).abs() < 1e-3);
}

/// A condition with one stop has no spread: sd and interval null, and a note says why.
#[test]
fn one_repeat_has_no_interval() {
    let dir = scratch();
    let logs = campaign(dir.path());
    let doc = summary_json(&[path_str(&logs[5])]);
    let split = group(&doc, "condition", "split");
    assert_eq!(split["figures"]["braking_time_s"]["n"], 1);
    assert!(split["figures"]["braking_time_s"]["sd"].is_null());
    assert!(split["figures"]["braking_time_s"]["ci95"].is_null());
    assert!(
        split["notes"][0].as_str().unwrap().contains("one stop"),
        "{split}"
    );
}

/// Logs, the metrics table made of them, metrics JSON and JSON lines, and the directory holding
/// the logs all give one summary.
#[test]
fn every_input_gives_the_same_summary() {
    let dir = scratch();
    let logs = campaign(dir.path());
    let paths: Vec<&str> = logs.iter().map(|p| path_str(p)).collect();
    let from_logs = summary_json(&paths);
    let out = scratch();
    for (format, name) in [("csv", "m.csv"), ("json", "m.json"), ("jsonl", "m.jsonl")] {
        let file = out.path().join(name);
        let mut args = vec!["metrics"];
        args.extend(&paths);
        args.extend(["--format", format, "-o", path_str(&file)]);
        assert_eq!(brakeval(&args).status, 0);
        let from_file = summary_json(&[path_str(&file)]);
        assert_eq!(
            from_file["groups"], from_logs["groups"],
            "summary of the {format} output differs from that of the logs"
        );
    }
    assert_eq!(
        summary_json(&[path_str(dir.path())])["groups"],
        from_logs["groups"],
        "a directory of the logs"
    );
}

/// `--by` groups on any label, a metadata tag included, and several labels at once.
#[test]
fn grouping_by_metadata_labels() {
    let dir = scratch();
    let logs = campaign(dir.path());
    let paths: Vec<&str> = logs.iter().map(|p| path_str(p)).collect();
    let mut args = paths.clone();
    args.extend(["--by", "driver"]);
    let doc = summary_json(&args);
    assert_eq!(group(&doc, "driver", "anna")["stops"], 3);
    assert_eq!(group(&doc, "driver", "ben")["stops"], 3);
    let mut args = paths.clone();
    args.extend(["--by", "condition,driver"]);
    let doc = summary_json(&args);
    assert_eq!(doc["groups"].as_array().unwrap().len(), 5);

    let mut args = vec!["summary"];
    args.extend(&paths);
    args.extend(["--by", "weather"]);
    assert_bad(&brakeval(&args), &["weather", "driver", "condition"]);
}

/// A missing input is reported, the others are summarised, and the exit status is 2.
#[test]
fn a_missing_input_is_reported_and_the_rest_summarised() {
    let dir = scratch();
    let logs = campaign(dir.path());
    let missing = dir.path().join("high_4.mcap");
    let out = brakeval(&[
        "summary",
        path_str(&logs[0]),
        path_str(&missing),
        path_str(&logs[1]),
        "--format",
        "csv",
    ]);
    assert_eq!(out.status, 2, "{}", out.stderr);
    assert!(
        out.stderr.contains("high_4.mcap") && out.stderr.contains("No such file"),
        "{}",
        out.stderr
    );
    assert!(
        out.stdout
            .lines()
            .any(|l| l.starts_with("high,2,braking_time_s,2,")),
        "{}",
        out.stdout
    );
}

/// Table, Markdown, CSV and JSON lines carry the same groups.
#[test]
fn every_format() {
    let dir = scratch();
    let logs = campaign(dir.path());
    let paths: Vec<&str> = logs.iter().map(|p| path_str(p)).collect();
    let run = |format: &str| {
        let mut args = vec!["summary"];
        args.extend(&paths);
        args.extend(["--format", format]);
        let out = brakeval(&args);
        assert_eq!(out.status, 0, "{}", out.stderr);
        out.stdout
    };
    let csv = run("csv");
    let mut reader = ::csv::Reader::from_reader(csv.as_bytes());
    assert_eq!(
        reader.headers().unwrap().iter().collect::<Vec<_>>(),
        [
            "condition",
            "stops",
            "figure",
            "n",
            "mean",
            "sd",
            "min",
            "max",
            "ci95_low",
            "ci95_high",
            "notes"
        ]
    );
    assert_eq!(
        reader.records().count(),
        3 * 12,
        "a row per condition and figure"
    );
    let md = run("md");
    assert!(md.starts_with("| condition | stops | figure |"), "{md}");
    assert!(md.contains("| low | 2 | braking time s | 2 |"), "{md}");
    let table = run("table");
    assert!(
        table.lines().next().unwrap().starts_with("condition"),
        "{table}"
    );
    assert!(table.contains("split: one stop"), "{table}");
    let jsonl = run("jsonl");
    assert_eq!(jsonl.lines().count(), 3);
    let first: serde_json::Value = serde_json::from_str(jsonl.lines().next().unwrap()).unwrap();
    assert_eq!(first["key"]["condition"], "high");
}
