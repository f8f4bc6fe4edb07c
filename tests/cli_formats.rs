mod common;

// Output formats and the flags that shape the figures: csv, json, md, table, -o, --v-nom, --mu,
// --wheel, several files, --help.

use std::path::{Path, PathBuf};

use common::{
    brakeval, metrics, metrics_json, num, path_str, scratch, write_csv, write_mcap, LogSpec,
    Output, Profile, SLIPS,
};

#[track_caller]
fn ok(out: Output) -> String {
    assert!(
        !out.stderr.contains("panicked"),
        "brakeval panicked:\n{}",
        out.stderr
    );
    assert_eq!(out.status, 0, "brakeval failed:\n{}", out.stderr);
    out.stdout
}

/// Equal to within 2 units in the last place: serde_json (without `float_roundtrip`) may read a
/// printed number back one ULP off, so exact equality would test the reader, not brakeval.
fn same_f64(a: f64, b: f64) -> bool {
    a.is_finite() && b.is_finite() && (a.to_bits() as i64 - b.to_bits() as i64).abs() <= 2
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-12)
}

/// Two road stops (60 and 50 km/h) at 500 Hz, as MCAP (with metadata: condition, k = 0.78).
fn two_stops(dir: &Path, name: &str) -> PathBuf {
    let spec = LogSpec::road(
        vec![Profile::new(60.0, 1.0, 7.0), Profile::new(50.0, 6.0, 6.0)],
        500.0,
    );
    write_mcap(&spec.run(), dir, name)
}

fn one_stop(dir: &Path, name: &str, v0_kmh: f64) -> (Profile, PathBuf) {
    let p = Profile::new(v0_kmh, 1.0, 6.5);
    (
        p,
        write_mcap(&LogSpec::road(vec![p], 1000.0).run(), dir, name),
    )
}

const PAPER_TABLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/src/analysis/paper/table2_bench.csv"
);

// ---------------------------------------------------------------- csv

/// `--format csv`: the paper's columns first (checked against the paper's own table), one row per
/// stop, and every figure equal to the JSON output's.
#[test]
fn csv_format_matches_paper_columns_and_json() {
    let dir = scratch();
    let log = two_stops(dir.path(), "two.mcap");
    let text = ok(metrics(&[&log], &["--format", "csv"]));
    assert!(
        text.starts_with("condition,braking_time_s,braking_distance_m,mfdd_mps2,adhesion_utilization,slip_rms_pct,slip_optimal_pct,"),
        "header: {}",
        text.lines().next().unwrap_or_default()
    );

    let paper = std::fs::read_to_string(PAPER_TABLE).expect("the paper's table 2");
    let paper_header: Vec<&str> = paper
        .lines()
        .next()
        .unwrap()
        .trim_end_matches('\r')
        .split(',')
        .collect();
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(&header[..7], paper_header.as_slice());

    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    let stops = metrics_json(&[&log], &[]);
    assert_eq!(rows.len(), 2, "one row per stop");
    assert_eq!(stops.len(), 2);
    let idx = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    for (row, stop) in rows.iter().zip(&stops) {
        assert_eq!(&row[idx("condition")], stop["condition"].as_str().unwrap());
        assert_eq!(&row[idx("file")], stop["file"].as_str().unwrap());
        assert_eq!(
            row[idx("stop")].parse::<u64>().unwrap(),
            stop["stop"].as_u64().unwrap()
        );
        for key in [
            "braking_time_s",
            "braking_distance_m",
            "mfdd_mps2",
            "adhesion_utilization",
            "slip_rms_pct",
            "slip_optimal_pct",
            "v0_kmh",
            "t0_s",
            "t_end_s",
            "corrected_distance_m",
            "mean_decel_mps2",
            "peak_decel_mps2",
            "coordination_time_s",
            "z_al",
            "k",
        ] {
            let cell = &row[idx(key)];
            match stop[key].as_f64() {
                Some(v) => {
                    let c = cell
                        .parse::<f64>()
                        .unwrap_or_else(|_| panic!("{key}: {cell:?}"));
                    assert!(same_f64(c, v), "{key}: CSV {c}, JSON {v}");
                }
                None => assert_eq!(cell, "", "{key} is null in JSON"),
            }
        }
        for w in ["fl", "fr", "rl", "rr"] {
            for key in ["slip_rms_pct", "slip_optimal_pct"] {
                let cell: f64 = row[idx(&format!("{key}_{w}"))].parse().unwrap();
                let json = stop["wheels"][w][key].as_f64().unwrap();
                assert!(same_f64(cell, json), "{key}_{w}: CSV {cell}, JSON {json}");
            }
        }
    }
    // The two stops really are different stops.
    assert!((rows[0][idx("v0_kmh")].parse::<f64>().unwrap() - 60.0).abs() < 0.01);
    assert!((rows[1][idx("v0_kmh")].parse::<f64>().unwrap() - 50.0).abs() < 0.01);
}

// ---------------------------------------------------------------- json

/// `--format json`: brakeval, schema, stops; every key of docs/figures.md ("Figures of a stop"),
/// `wheels` keyed exactly fl, fr, rl, rr, and `notes`.
#[test]
fn json_format_has_every_key() {
    let dir = scratch();
    let log = two_stops(dir.path(), "two.mcap");
    let doc: serde_json::Value =
        serde_json::from_str(&ok(metrics(&[&log], &["--format", "json"]))).expect("JSON");
    assert_eq!(doc["brakeval"], env!("CARGO_PKG_VERSION"));
    assert_eq!(doc["schema"], 1);
    let stops = doc["stops"].as_array().expect("stops");
    assert_eq!(stops.len(), 2);
    for stop in stops {
        for key in [
            "v0_kmh",
            "braking_time_s",
            "braking_distance_m",
            "corrected_distance_m",
            "mfdd_mps2",
            "mean_decel_mps2",
            "peak_decel_mps2",
            "coordination_time_s",
            "z_al",
            "adhesion_utilization",
            "slip_rms_pct",
            "slip_optimal_pct",
        ] {
            let v = stop.get(key).unwrap_or_else(|| panic!("no key {key}"));
            assert!(v.is_number() || v.is_null(), "{key} = {v}");
        }
        // Every figure of this clean 60/50 km/h stop is a number, except the corrected distance
        // (no --v-nom), which is null with a note.
        for key in [
            "v0_kmh",
            "braking_time_s",
            "braking_distance_m",
            "mfdd_mps2",
            "z_al",
            "adhesion_utilization",
            "slip_rms_pct",
        ] {
            assert!(stop[key].is_number(), "{key} = {}", stop[key]);
        }
        assert!(stop["corrected_distance_m"].is_null());
        let wheels = stop["wheels"].as_object().expect("wheels object");
        let keys: Vec<&str> = wheels.keys().map(String::as_str).collect();
        assert_eq!(keys, ["fl", "fr", "rl", "rr"]);
        for (w, figures) in wheels {
            assert!(
                figures["slip_rms_pct"].is_number() && figures["slip_optimal_pct"].is_number(),
                "{w}: {figures}"
            );
        }
        let notes = stop["notes"].as_object().expect("notes object");
        assert!(notes["corrected_distance_m"]
            .as_str()
            .unwrap()
            .contains("--v-nom"));
    }
}

// ---------------------------------------------------------------- figures shaped by flags

/// `--v-nom 50` on a 52 km/h stop: corrected distance = distance · (50 / v0)².
#[test]
fn v_nom_corrects_the_distance() {
    let dir = scratch();
    let (_, log) = one_stop(dir.path(), "v52.mcap", 52.0);
    let stop = &metrics_json(&[&log], &["--v-nom", "50"])[0];
    let v0 = num(stop, "v0_kmh");
    assert!((v0 - 52.0).abs() < 0.01, "v0 = {v0}");
    let want = num(stop, "braking_distance_m") * (50.0 / v0).powi(2);
    let got = num(stop, "corrected_distance_m");
    assert!(close(got, want, 1e-12), "corrected {got}, expected {want}");
    assert!(got < num(stop, "braking_distance_m"));
}

/// `--mu 0.5` overrides the log's k = 0.78: k is 0.5 and ε = z_AL / 0.5.
#[test]
fn mu_flag_overrides_metadata() {
    let dir = scratch();
    let (_, log) = one_stop(dir.path(), "mu.mcap", 60.0);
    let meta = &metrics_json(&[&log], &[])[0];
    assert_eq!(num(meta, "k"), 0.78);
    assert!(close(
        num(meta, "adhesion_utilization"),
        num(meta, "z_al") / 0.78,
        1e-12
    ));
    let flagged = &metrics_json(&[&log], &["--mu", "0.5"])[0];
    assert_eq!(num(flagged, "k"), 0.5);
    assert!(close(
        num(flagged, "adhesion_utilization"),
        num(flagged, "z_al") / 0.5,
        1e-12
    ));
    assert_eq!(num(flagged, "z_al"), num(meta, "z_al"));
}

/// `--wheel rl`: the headline slip is the rl wheel's (and that is the rl trace's closed form);
/// `--wheel mean`: the mean of the four wheels.
#[test]
fn wheel_flag_picks_the_headline_slip() {
    let dir = scratch();
    let (p, log) = one_stop(dir.path(), "wheel.mcap", 60.0);
    let rl = &metrics_json(&[&log], &["--wheel", "rl"])[0];
    assert_eq!(rl["slip_wheel"], "rl");
    assert_eq!(
        num(rl, "slip_rms_pct"),
        num(&rl["wheels"]["rl"], "slip_rms_pct")
    );
    assert_eq!(
        num(rl, "slip_optimal_pct"),
        num(&rl["wheels"]["rl"], "slip_optimal_pct")
    );
    let (t40, t20) = p.window_40_20();
    let t_b = p.t0_s + p.delay_s;
    let want_rms = SLIPS[2].rms_pct(t40, t20, t_b);
    let want_opt = SLIPS[2].optimal_pct(t40, t20, t_b);
    assert!(
        (num(rl, "slip_rms_pct") - want_rms).abs() < 0.02,
        "rl RMS {} vs {want_rms}",
        rl["slip_rms_pct"]
    );
    assert!(
        (num(rl, "slip_optimal_pct") - want_opt).abs() < 0.2,
        "rl optimal {} vs {want_opt}",
        rl["slip_optimal_pct"]
    );

    let mean = &metrics_json(&[&log], &["--wheel", "mean"])[0];
    assert_eq!(mean["slip_wheel"], "mean");
    for key in ["slip_rms_pct", "slip_optimal_pct"] {
        let avg = ["fl", "fr", "rl", "rr"]
            .iter()
            .map(|w| num(&mean["wheels"][*w], key))
            .sum::<f64>()
            / 4.0;
        assert!(
            close(num(mean, key), avg, 1e-12),
            "{key}: {} vs mean {avg}",
            mean[key]
        );
        assert!(
            (num(mean, key) - num(rl, key)).abs() > 0.1,
            "{key}: mean and rl should differ on this log"
        );
    }
}

// ---------------------------------------------------------------- md and table

/// `--format md`: a header row and a `|---` separator with the same number of cells, one row per
/// stop, figures rounded as printed.
#[test]
fn markdown_format() {
    let dir = scratch();
    let log = two_stops(dir.path(), "two.mcap");
    let text = ok(metrics(&[&log], &["--format", "md"]));
    let lines: Vec<&str> = text.lines().collect();
    let cells = |l: &str| {
        l.trim()
            .trim_matches('|')
            .split('|')
            .map(|c| c.trim().to_string())
            .collect::<Vec<_>>()
    };
    assert!(
        lines[0].starts_with('|') && lines[0].ends_with('|'),
        "{}",
        lines[0]
    );
    assert!(lines[1].starts_with("|---"), "{}", lines[1]);
    let header = cells(lines[0]);
    assert_eq!(cells(lines[1]).len(), header.len());
    assert!(
        header.contains(&"condition".to_string()) && header.contains(&"v0 km/h".to_string()),
        "{header:?}"
    );
    let rows: Vec<Vec<String>> = lines[2..]
        .iter()
        .take_while(|l| l.starts_with('|'))
        .map(|l| cells(l))
        .collect();
    assert_eq!(rows.len(), 2, "one row per stop");
    let v0 = header.iter().position(|h| h == "v0 km/h").unwrap();
    // A clean log: v0 exact, its uncertainty 0.
    assert_eq!(rows[0][v0], "60.00 ± 0");
    assert_eq!(rows[1][v0], "50.00 ± 0");
    assert!(rows.iter().all(|r| r.len() == header.len()));
}

/// `--format table`: aligned text, every line of the table as wide as the header, the columns
/// where the header puts them, and the first column holding what its header says.
#[test]
fn table_format_is_aligned() {
    let dir = scratch();
    let a = two_stops(dir.path(), "alpha.mcap");
    let b = write_csv(
        &LogSpec::road(vec![Profile::new(55.0, 1.0, 6.0)], 500.0).run(),
        dir.path(),
        "beta.csv",
    );
    let text = ok(metrics(&[&a, &b], &["--format", "table"]));
    let lines: Vec<&str> = text
        .lines()
        .take_while(|l| !l.starts_with("notes:"))
        .collect();
    assert_eq!(lines.len(), 4, "header and three stops:\n{text}");
    let width = lines[0].chars().count();
    for l in &lines {
        assert_eq!(l.chars().count(), width, "misaligned line {l:?}\n{text}");
    }
    // The v0 column: right-aligned under its header.
    let end = lines[0].find("v0 km/h").expect("v0 header") + "v0 km/h".len();
    let v0_at = |l: &str| l[..end].split_whitespace().last().unwrap().to_string();
    assert_eq!(
        [v0_at(lines[1]), v0_at(lines[2]), v0_at(lines[3])],
        ["60.00", "50.00", "55.00"]
    );
    // The first column holds what its header says.
    let first: Vec<&str> = lines
        .iter()
        .map(|l| l.split_whitespace().next().unwrap())
        .collect();
    match first[0] {
        "file" => assert!(
            first[1].contains("alpha") && first[3].contains("beta"),
            "file column holds {first:?}"
        ),
        "condition" => assert_eq!(&first[1..], ["synthetic", "synthetic", "beta"]),
        other => panic!("unexpected first column {other}"),
    }
}

// ---------------------------------------------------------------- several files

/// Several files in one call: one stop object per stop per file, in input order, `file` naming
/// each.
#[test]
fn several_files_in_input_order() {
    let dir = scratch();
    let two = two_stops(dir.path(), "b_two.mcap");
    let (_, one) = one_stop(dir.path(), "a_one.mcap", 45.0);
    let csv = write_csv(
        &LogSpec::road(vec![Profile::new(70.0, 1.0, 7.5)], 500.0).run(),
        dir.path(),
        "c.csv",
    );
    let stops = metrics_json(&[&two, &one, &csv], &[]);
    let got: Vec<(String, u64, i64)> = stops
        .iter()
        .map(|st| {
            (
                st["file"].as_str().unwrap().to_string(),
                st["stop"].as_u64().unwrap(),
                num(st, "v0_kmh").round() as i64,
            )
        })
        .collect();
    let want = vec![
        (path_str(&two).to_string(), 1, 60),
        (path_str(&two).to_string(), 2, 50),
        (path_str(&one).to_string(), 1, 45),
        (path_str(&csv).to_string(), 1, 70),
    ];
    assert_eq!(got, want);
}

// ---------------------------------------------------------------- -o

/// `-o out.json`: the file holds the document, stdout is empty, and no temporary file is left.
#[test]
fn output_file_is_written_atomically() {
    let dir = scratch();
    let log = two_stops(dir.path(), "two.mcap");
    let out_path = dir.path().join("out.json");
    let out = metrics(&[&log], &["--format", "json", "-o", path_str(&out_path)]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    assert!(out.stdout.is_empty(), "stdout: {}", out.stdout);
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out_path).unwrap()).unwrap();
    let printed: serde_json::Value =
        serde_json::from_str(&ok(metrics(&[&log], &["--format", "json"]))).unwrap();
    assert_eq!(written, printed);
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["out.json", "two.mcap"]);

    // Written again over an existing file: replaced, still nothing left behind.
    let out = metrics(&[&log], &["--format", "csv", "-o", path_str(&out_path)]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    assert!(std::fs::read_to_string(&out_path)
        .unwrap()
        .starts_with("condition,"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

/// `-o` into a directory that does not exist: exit 2 naming the path; nothing is created.
#[test]
fn output_into_missing_directory() {
    let dir = scratch();
    let log = two_stops(dir.path(), "two.mcap");
    let target = dir.path().join("missing").join("out.json");
    let out = metrics(&[&log], &["-o", path_str(&target)]);
    assert!(!out.stderr.contains("panicked"), "{}", out.stderr);
    assert_eq!(out.status, 2, "{}", out.stderr);
    assert!(
        out.stderr.contains(path_str(&target)) && out.stderr.contains("missing"),
        "{}",
        out.stderr
    );
    assert!(!dir.path().join("missing").exists());
}

// ---------------------------------------------------------------- --help

/// `metrics --help` exits 0 and mentions every flag (and the choices of --wheel and --format).
#[test]
fn help_mentions_every_flag() {
    let out = brakeval(&["metrics", "--help"]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    for flag in [
        "--map",
        "--mu",
        "--wheel",
        "--stop-speed",
        "--v-nom",
        "--start-speed",
        "--mfdd-window",
        "--pedal-threshold",
        "--pressure-threshold",
        "--decel-window",
        "--max-gap",
        "--repair-time",
        "--format",
        "-o, --output",
        "--events-csv",
        "--help",
    ] {
        assert!(out.stdout.contains(flag), "--help does not mention {flag}");
    }
    for choice in ["fl", "fr", "rl", "rr", "mean", "table", "json", "csv", "md"] {
        assert!(
            out.stdout.contains(choice),
            "--help does not mention {choice}"
        );
    }
}

// JSON lines: one compact object per stop per line, for every log of a batch (in any order).
#[test]
fn jsonl_streams_one_object_per_stop() {
    let dir = scratch();
    let mut paths = Vec::new();
    for i in 0..6 {
        let spec = LogSpec::road(
            vec![Profile::new(50.0 + i as f64, 1.0 + 0.01 * i as f64, 6.0)],
            100.0,
        );
        paths.push(write_csv(&spec.run(), dir.path(), &format!("log{i}.csv")));
    }
    let refs: Vec<&std::path::Path> = paths.iter().map(|p| p.as_path()).collect();
    let out = ok(metrics(&refs, &["--format", "jsonl"]));
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).expect("each line is JSON"))
        .collect();
    assert_eq!(lines.len(), 6);
    let mut files: Vec<String> = lines
        .iter()
        .map(|l| l["file"].as_str().unwrap().to_string())
        .collect();
    files.sort();
    let mut want: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    want.sort();
    assert_eq!(files, want);
    // The batch in JSON keeps the order of the command line.
    let doc = metrics_json(&refs, &[]);
    let order: Vec<&str> = doc.iter().map(|s| s["file"].as_str().unwrap()).collect();
    assert_eq!(order, paths.iter().map(|p| path_str(p)).collect::<Vec<_>>());
}
