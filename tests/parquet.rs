//! `--format parquet`: the stops, brake events, summaries and difference tables as Parquet, read
//! back by brakeval and by pandas (pyarrow), and a campaign's shards summarised as one.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::*;

fn log(dir: &Path, name: &str, condition: &str, decel: f64, noise: f64) -> PathBuf {
    let mut run = LogSpec {
        noise_mps: noise,
        seed: (decel * 100.0) as u64,
        ..LogSpec::road(vec![Profile::new(80.0, 1.0, decel)], 500.0)
    }
    .run();
    run.meta.condition = Some(condition.to_string());
    run.meta.tags.insert(
        "driver".into(),
        if decel > 5.0 {
            "anna".into()
        } else {
            "ben".into()
        },
    );
    write_mcap(&run, dir, name)
}

fn campaign(dir: &Path) -> Vec<PathBuf> {
    [
        ("high", 7.0),
        ("high", 7.4),
        ("high", 7.8),
        ("low", 2.0),
        ("low", 2.3),
    ]
    .iter()
    .enumerate()
    .map(|(i, (c, a))| log(dir, &format!("{c}_{i}.mcap"), c, *a, 0.01))
    .collect()
}

fn run_ok(args: &[&str]) -> Output {
    let out = brakeval(args);
    assert_eq!(out.status, 0, "{args:?}: {}", out.stderr);
    out
}

/// Python reads a Parquet file with pandas and prints it as JSON records.
fn pandas_records(path: &Path) -> Vec<serde_json::Value> {
    // json.dumps writes a float's shortest round-trip digits; NaN (a null number) becomes null.
    let script = "import sys, json, math, pandas as pd\n\
df = pd.read_parquet(sys.argv[1])\n\
plain = lambda v: None if isinstance(v, float) and math.isnan(v) else (v.item() if hasattr(v, 'item') else v)\n\
print(json.dumps([{k: plain(v) for k, v in r.items()} for r in df.to_dict(orient='records')]))\n";
    let out = Command::new("python3")
        .args(["-c", script, path.to_str().unwrap()])
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "pandas could not read {}: {} (pip install pandas pyarrow)",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Every figure of every stop reads back from the Parquet table as the double JSON gives, through
/// pandas and pyarrow, with typed columns and the run's metadata.
#[test]
fn stops_read_back_by_pandas() {
    let dir = scratch();
    let logs = campaign(dir.path());
    let paths: Vec<&str> = logs.iter().map(|p| path_str(p)).collect();
    let table = dir.path().join("stops.parquet");
    let mut args = vec!["metrics"];
    args.extend(&paths);
    args.extend(["--format", "parquet", "-o", path_str(&table)]);
    run_ok(&args);
    let stops = metrics_json(&logs.iter().map(PathBuf::as_path).collect::<Vec<_>>(), &[]);
    let rows = pandas_records(&table);
    assert_eq!(rows.len(), stops.len());
    for (row, stop) in rows.iter().zip(&stops) {
        assert_eq!(row["file"], stop["file"]);
        assert_eq!(row["stop"], stop["stop"]);
        assert_eq!(row["condition"], stop["condition"]);
        for key in [
            "v0_kmh",
            "braking_time_s",
            "braking_distance_m",
            "mfdd_mps2",
            "z_al",
            "slip_rms_pct",
            "peak_decel_mps2",
        ] {
            assert_eq!(row[key].as_f64(), stop[key].as_f64(), "{key}");
        }
        assert_eq!(
            row["u_braking_distance_m"].as_f64(),
            stop["uncertainty"]["braking_distance_m"].as_f64()
        );
        assert_eq!(
            row["slip_rms_pct_fl"].as_f64(),
            stop["wheels"]["fl"]["slip_rms_pct"].as_f64()
        );
        assert!(
            row["corrected_distance_m"].is_null(),
            "a null figure is a null cell"
        );
        let metadata: serde_json::Value =
            serde_json::from_str(row["metadata"].as_str().unwrap()).unwrap();
        assert!(metadata["driver"].is_string(), "{metadata}");
    }
    // The column types, as pyarrow sees them.
    let script = "import sys, pyarrow.parquet as pq\ns = pq.read_schema(sys.argv[1])\nprint(s.field('stop').type, s.field('braking_time_s').type, s.field('file').type)\n";
    let out = Command::new("python3")
        .args(["-c", script, path_str(&table)])
        .output()
        .unwrap();
    let types = String::from_utf8_lossy(&out.stdout).trim().to_string();
    // Text is Arrow's string view, as polars writes it.
    assert!(
        types.starts_with("uint32 double ") && types.ends_with("string_view"),
        "{types}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A campaign written as shards apart, and summarised over the directory of shards, gives the
/// summary of one run over all its logs.
#[test]
fn shards_summarise_as_one_run() {
    let dir = scratch();
    let logs = campaign(dir.path());
    let shards = dir.path().join("shards");
    std::fs::create_dir(&shards).unwrap();
    for (k, part) in logs.chunks(2).enumerate() {
        let shard = shards.join(format!("part-{k:05}.parquet"));
        let mut args = vec!["metrics"];
        args.extend(part.iter().map(|p| path_str(p)));
        args.extend(["--format", "parquet", "-o", path_str(&shard)]);
        run_ok(&args);
    }
    let summary = |inputs: &[&str], by: &str| {
        let mut args = vec!["summary"];
        args.extend(inputs);
        args.extend(["--by", by, "--format", "json"]);
        let doc: serde_json::Value = serde_json::from_str(&run_ok(&args).stdout).unwrap();
        doc["groups"].clone()
    };
    let paths: Vec<&str> = logs.iter().map(|p| path_str(p)).collect();
    let groups = summary(&[path_str(&shards)], "condition");
    assert_eq!(groups, summary(&paths, "condition"));
    // The reduce in another engine: pandas over the directory of shards, grouped by condition.
    let script = "import sys, json, pandas as pd\n\
df = pd.read_parquet(sys.argv[1])\n\
g = df.groupby('condition')['braking_time_s']\n\
print(json.dumps({c: [float(m), float(s), int(n)] for c, m, s, n in zip(g.mean().index, g.mean(), g.std(), g.count())}))\n";
    let out = Command::new("python3")
        .args(["-c", script, path_str(&shards)])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let pandas: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for g in groups.as_array().unwrap() {
        let (condition, t) = (
            g["key"]["condition"].as_str().unwrap(),
            &g["figures"]["braking_time_s"],
        );
        let p = &pandas[condition];
        assert_eq!(p[2].as_u64(), t["n"].as_u64(), "{condition}");
        assert!(
            (p[0].as_f64().unwrap() - t["mean"].as_f64().unwrap()).abs() < 1e-12,
            "{condition}: pandas {p}, brakeval {t}"
        );
        assert!(
            (p[1].as_f64().unwrap() - t["sd"].as_f64().unwrap()).abs() < 1e-12,
            "{condition}: pandas {p}, brakeval {t}"
        );
    }
    // The metadata travels in the shards: grouping by it works on them too.
    assert_eq!(
        summary(&[path_str(&shards)], "driver"),
        summary(&paths, "driver")
    );
}

/// A shard of another schema is named, with its column; the other shards are still summarised.
#[test]
fn a_shard_of_another_schema_is_named() {
    let dir = scratch();
    let logs = campaign(dir.path());
    let shards = dir.path().join("shards");
    std::fs::create_dir(&shards).unwrap();
    run_ok(&[
        "metrics",
        path_str(&logs[0]),
        path_str(&logs[1]),
        "--format",
        "parquet",
        "-o",
        path_str(&shards.join("a.parquet")),
    ]);
    // A summary table is Parquet too, but not a stops table.
    run_ok(&[
        "summary",
        path_str(&logs[0]),
        "--format",
        "parquet",
        "-o",
        path_str(&shards.join("b.parquet")),
    ]);
    let out = brakeval(&["summary", path_str(&shards), "--format", "csv"]);
    assert_eq!(out.status, 2, "{}", out.stderr);
    assert!(
        out.stderr.contains("b.parquet")
            && out.stderr.contains("column file is missing")
            && out.stderr.contains("one schema"),
        "{}",
        out.stderr
    );
    assert!(
        out.stdout.contains("high,2,braking_time_s,2,"),
        "{}",
        out.stdout
    );
}

/// Summaries, difference tables and brake events as Parquet, read by pandas; Parquet needs a file.
#[test]
fn summaries_differences_and_events_as_parquet() {
    let dir = scratch();
    let logs = campaign(dir.path());
    let summary = dir.path().join("summary.parquet");
    run_ok(&[
        "summary",
        path_str(&logs[0]),
        path_str(&logs[1]),
        path_str(&logs[2]),
        "--format",
        "parquet",
        "-o",
        path_str(&summary),
    ]);
    let rows = pandas_records(&summary);
    let time = rows
        .iter()
        .find(|r| r["figure"] == "braking_time_s")
        .unwrap();
    assert_eq!(time["condition"], "high");
    assert_eq!(time["n"], 3);
    assert!(time["ci95_low"].as_f64().unwrap() < time["mean"].as_f64().unwrap());

    let bench = write_mcap(
        &{
            let mut run = LogSpec::bench(vec![Profile::new(80.0, 1.0, 6.8)], 500.0).run();
            run.meta.condition = Some("high".into());
            run
        },
        dir.path(),
        "bench_high.mcap",
    );
    let differences = dir.path().join("differences.parquet");
    run_ok(&[
        "compare",
        path_str(&bench),
        path_str(&logs[0]),
        "--format",
        "parquet",
        "-o",
        path_str(&differences),
    ]);
    let rows = pandas_records(&differences);
    assert_eq!(rows.len(), 6, "a row per figure of the paper's tables");
    let t = rows
        .iter()
        .find(|r| r["figure"] == "braking_time_s")
        .unwrap();
    assert!(t["difference_pct"].as_f64().unwrap() > 0.0 && t["u_bench"].as_f64().is_some());

    // A drive cycle's brake events.
    let cycle = dir.path().join("cycle.mcap");
    run_ok(&[
        "simulate",
        "--rig",
        "road",
        "--cycle",
        "ftp75",
        "--rate",
        "50",
        "-o",
        path_str(&cycle),
    ]);
    let events = dir.path().join("events.parquet");
    let stops = dir.path().join("cycle_stops.parquet");
    run_ok(&[
        "metrics",
        path_str(&cycle),
        "--format",
        "parquet",
        "-o",
        path_str(&stops),
        "--events-parquet",
        path_str(&events),
    ]);
    let rows = pandas_records(&events);
    assert!(
        rows.len() > 10 && rows.iter().all(|r| r["duration_s"].as_f64().unwrap() > 0.0),
        "{} events",
        rows.len()
    );

    assert_bad(
        &brakeval(&["metrics", path_str(&logs[0]), "--format", "parquet"]),
        &["-o FILE.parquet"],
    );
    assert_bad(
        &brakeval(&[
            "check",
            path_str(&summary),
            path_str(&logs[0]),
            "--format",
            "parquet",
        ]),
        &["check writes no Parquet"],
    );
}

/// A manifest names the logs (relative to it); a missing one is reported and the rest written.
#[test]
fn metrics_from_a_manifest() {
    let dir = scratch();
    let logs = campaign(dir.path());
    let manifest = dir.path().join("logs.txt");
    let names: Vec<String> = logs
        .iter()
        .map(|p| p.file_name().unwrap().to_str().unwrap().to_string())
        .collect();
    std::fs::write(
        &manifest,
        format!("# the campaign\n{}\nhigh_9.mcap\n", names.join("\n")),
    )
    .unwrap();
    let out = dir.path().join("all.jsonl");
    let r = brakeval(&[
        "metrics",
        "--manifest",
        path_str(&manifest),
        "--format",
        "jsonl",
        "-o",
        path_str(&out),
    ]);
    assert_eq!(r.status, 2, "{}", r.stderr);
    assert!(r.stderr.contains("high_9.mcap"), "{}", r.stderr);
    let lines = std::fs::read_to_string(&out).unwrap();
    assert_eq!(lines.lines().count(), logs.len(), "{lines}");
}

/// A shard another implementation wrote (pandas, through pyarrow) reads as brakeval's own; a
/// file that only starts like Parquet, one cut short, and one whose metadata is not JSON are bad
/// input naming the file, and the other shards are still summarised.
#[test]
fn shards_from_pandas_and_hostile_ones() {
    let dir = scratch();
    let logs = campaign(dir.path());
    let ours = dir.path().join("ours.parquet");
    let mut args = vec!["metrics"];
    args.extend(logs.iter().map(|p| path_str(p)));
    args.extend(["--format", "parquet", "-o", path_str(&ours)]);
    run_ok(&args);
    let theirs = dir.path().join("theirs.parquet");
    let not_json = dir.path().join("not_json.parquet");
    let script = "import sys, pandas as pd\n\
df = pd.read_parquet(sys.argv[1])\n\
df.to_parquet(sys.argv[2], index=False)\n\
df['metadata'] = 'driver=anna'\n\
df.to_parquet(sys.argv[3], index=False)\n";
    let out = Command::new("python3")
        .args([
            "-c",
            script,
            path_str(&ours),
            path_str(&theirs),
            path_str(&not_json),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let groups = |path: &Path| {
        let out = run_ok(&[
            "summary",
            path_str(path),
            "--by",
            "driver",
            "--format",
            "json",
        ]);
        serde_json::from_str::<serde_json::Value>(&out.stdout).unwrap()["groups"].clone()
    };
    assert_eq!(
        groups(&theirs),
        groups(&ours),
        "pyarrow's copy of the table summarises as brakeval's own"
    );

    let bytes = std::fs::read(&ours).unwrap();
    let cut = dir.path().join("cut.parquet");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let junk = dir.path().join("junk.parquet");
    std::fs::write(&junk, [b"PAR1".as_slice(), &[0u8; 64]].concat()).unwrap();
    for (bad, says) in [
        (&cut, "not a readable Parquet file"),
        (&junk, "not a readable Parquet file"),
        (&not_json, "metadata is not a JSON object"),
    ] {
        let out = brakeval(&["summary", path_str(bad), path_str(&ours), "--format", "csv"]);
        assert_eq!(out.status, 2, "{}: {}", bad.display(), out.stderr);
        assert!(
            out.stderr.contains(path_str(bad)) && out.stderr.contains(says),
            "{}",
            out.stderr
        );
        assert!(!out.stderr.contains("panicked"), "{}", out.stderr);
        assert!(
            out.stdout.contains("high,3,braking_time_s,3,"),
            "the good shard is still summarised: {}",
            out.stdout
        );
    }
}
