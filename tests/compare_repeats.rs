//! `brakeval compare` over repeated stops: each side's mean per condition, Welch's interval of
//! each difference, a manifest of the campaign's files, the report's spread plot, and the
//! library's comparison of the same files, which is the command's.

mod common;

use std::path::{Path, PathBuf};

use common::*;

fn log(dir: &Path, bench: bool, name: &str, condition: &str, decel: f64) -> PathBuf {
    let stops = vec![Profile::new(80.0, 1.0, decel)];
    let spec = if bench {
        LogSpec::bench(stops, 500.0)
    } else {
        LogSpec::road(stops, 500.0)
    };
    let mut run = spec.run();
    run.meta.condition = Some(condition.to_string());
    write_mcap(&run, dir, name)
}

struct Campaign {
    bench: Vec<PathBuf>,
    road: Vec<PathBuf>,
}

fn campaign(dir: &Path) -> Campaign {
    let bench = [6.0, 6.3, 6.6]
        .iter()
        .enumerate()
        .map(|(i, &a)| log(dir, true, &format!("b_high_{i}.mcap"), "high", a));
    let road = [7.0, 7.1, 7.2, 7.3]
        .iter()
        .enumerate()
        .map(|(i, &a)| log(dir, false, &format!("r_high_{i}.mcap"), "high", a));
    let mut c = Campaign {
        bench: bench.collect(),
        road: road.collect(),
    };
    c.bench.push(log(dir, true, "b_low.mcap", "low", 3.0));
    c.road.push(log(dir, false, "r_low.mcap", "low", 3.1));
    c
}

fn compare_json(c: &Campaign, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["compare", "--bench"];
    args.extend(c.bench.iter().map(|p| path_str(p)));
    args.push("--road");
    args.extend(c.road.iter().map(|p| path_str(p)));
    args.extend(extra);
    args.extend(["--format", "json"]);
    let out = brakeval(&args);
    assert_eq!(out.status, 0, "{}", out.stderr);
    serde_json::from_str(&out.stdout).unwrap()
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    (
        mean,
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt(),
    )
}

/// The means and Welch's interval are those of the stops' own figures, worked out here; the
/// difference table is that of the means; the sides braking 6.3 against 7.15 m/s² differ beyond
/// their scatter on every time figure.
#[test]
fn welch_over_repeats_from_the_stops_figures() {
    let dir = scratch();
    let c = campaign(dir.path());
    let time_of = |files: &[PathBuf]| -> Vec<f64> {
        metrics_json(&files.iter().map(PathBuf::as_path).collect::<Vec<_>>(), &[])
            .iter()
            .map(|s| num(s, "braking_time_s"))
            .collect()
    };
    let (b, r) = (time_of(&c.bench[..3]), time_of(&c.road[..4]));
    let ((mb, sb), (mr, sr)) = (mean_sd(&b), mean_sd(&r));
    let (vb, vr) = (sb * sb / 3.0, sr * sr / 4.0);
    let se = (vb + vr).sqrt();
    let dof = (vb + vr).powi(2) / (vb * vb / 2.0 + vr * vr / 3.0);

    let doc = compare_json(&c, &[]);
    let repeats = doc["repeats"].as_array().expect("repeats in the JSON");
    let d = repeats
        .iter()
        .find(|d| d["condition"] == "high" && d["figure"] == "braking_time_s")
        .unwrap();
    assert_eq!(d["bench"]["n"], 3);
    assert_eq!(d["road"]["n"], 4);
    assert!((d["bench"]["mean"].as_f64().unwrap() - mb).abs() < 1e-12);
    assert!((d["difference"].as_f64().unwrap() - (mb - mr)).abs() < 1e-12);
    assert!((d["standard_error"].as_f64().unwrap() - se).abs() < 1e-12);
    assert!((d["dof"].as_f64().unwrap() - dof).abs() < 1e-9);
    let (lo, hi) = (
        d["ci95"][0].as_f64().unwrap(),
        d["ci95"][1].as_f64().unwrap(),
    );
    let t = (hi - (mb - mr)) / se;
    // t(0.975, dof) for dof between 2 and 5: 4.303 … 2.571.
    assert!(
        t > 2.5 && t < 4.4 && ((mb - mr) - lo - t * se).abs() < 1e-9,
        "t {t}, dof {dof}"
    );
    assert_eq!(
        d["excludes_zero"], true,
        "bench at 6.3 m/s², road at 7.15: {d}"
    );
    // The difference table is of the means.
    let cell = doc["differences"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["condition"] == "high" && d["figure"] == "braking_time_s")
        .unwrap();
    assert!(
        (cell["bench"].as_f64().unwrap() - mb).abs() < 1e-12
            && (cell["road"].as_f64().unwrap() - mr).abs() < 1e-12
    );
    // The uncertainty of a mean is its standard error.
    assert!((cell["bench_u"].as_f64().unwrap() - sb / 3f64.sqrt()).abs() < 1e-12);

    let low = repeats
        .iter()
        .find(|d| d["condition"] == "low" && d["figure"] == "braking_time_s")
        .unwrap();
    assert!(low["ci95"].is_null() && low["excludes_zero"].is_null());
    assert!(
        low["note"].as_str().unwrap().contains("one repeat"),
        "{low}"
    );
}

/// A manifest names the files; one that is missing is reported, the others compared, exit 2.
#[test]
fn a_manifest_with_a_missing_file() {
    let dir = scratch();
    let c = campaign(dir.path());
    let name = |p: &PathBuf| p.file_name().unwrap().to_str().unwrap().to_string();
    let mut manifest = String::from("side,condition,file\n");
    for p in &c.bench {
        manifest.push_str(&format!("bench,,{}\n", name(p)));
    }
    for p in &c.road {
        manifest.push_str(&format!("road,,{}\n", name(p)));
    }
    manifest.push_str("road,high,r_high_9.mcap\n");
    let path = dir.path().join("campaign.csv");
    std::fs::write(&path, manifest).unwrap();
    let out = brakeval(&["compare", "--manifest", path_str(&path), "--format", "json"]);
    assert_eq!(out.status, 2, "{}", out.stderr);
    assert!(out.stderr.contains("r_high_9.mcap"), "{}", out.stderr);
    let doc: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    assert_eq!(
        doc["repeats"],
        compare_json(&c, &[])["repeats"],
        "the manifest's comparison is that of the same files on the command line"
    );

    std::fs::write(&path, "side,file\nrig,a.mcap\n").unwrap();
    assert_bad(
        &brakeval(&["compare", "--manifest", path_str(&path)]),
        &["campaign.csv", "row 2", "bench nor road"],
    );
}

/// The report of a campaign has the repeats' table, their CSV and the spread plot; Markdown and
/// the table layout carry the repeats after Table 4.
#[test]
fn the_report_shows_the_spread() {
    let dir = scratch();
    let c = campaign(dir.path());
    let report = dir.path().join("report");
    let mut args = vec!["compare", "--bench"];
    args.extend(c.bench.iter().map(|p| path_str(p)));
    args.push("--road");
    args.extend(c.road.iter().map(|p| path_str(p)));
    let mut with_report = args.clone();
    with_report.extend(["-o", path_str(&report)]);
    assert_eq!(brakeval(&with_report).status, 0);
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(
        md.contains("## Over repeats") && md.contains("| high | braking_time_s | 3 | 4 |"),
        "{md}"
    );
    let csv = std::fs::read_to_string(report.join("repeats.csv")).unwrap();
    assert!(
        csv.starts_with("condition,figure,bench_n,bench_mean,bench_sd,road_n"),
        "{csv}"
    );
    assert!(check_report_dir(&report).iter().any(|p| p == "repeats"));
    let labels = svg_texts(&report.join("plots/repeats.svg"));
    assert!(
        labels.iter().any(|t| t == "bench") && labels.iter().any(|t| t == "high"),
        "{labels:?}"
    );

    args.extend(["--format", "md"]);
    let out = brakeval(&args);
    assert!(
        out.stdout.contains("Over repeats") && out.stdout.contains("| excludes 0 |"),
        "{}",
        out.stdout
    );
}

/// `brakeval compare … --format json`, with its exit status.
fn compare_doc(args: &[&str]) -> (i32, serde_json::Value) {
    let mut argv = vec!["compare"];
    argv.extend(args);
    argv.extend(["--format", "json"]);
    let out = brakeval(&argv);
    let doc = serde_json::from_str(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: no JSON on stdout; stderr:\n{}", out.stderr));
    (out.status, doc)
}

/// The library's comparison is the command's, cell by cell and figure by figure: every value,
/// uncertainty, difference and note of the difference table, and every statistic of the
/// differences over repeats (as JSON, whose numbers read back as the doubles written).
#[track_caller]
fn assert_agree(doc: &serde_json::Value, compared: &brakeval::analysis::comparison::Compared) {
    let cells = doc["differences"].as_array().expect("a difference table");
    assert_eq!(cells.len(), compared.differences.len());
    for (printed, computed) in cells.iter().zip(&compared.differences) {
        assert_eq!(
            *printed,
            serde_json::to_value(computed).unwrap(),
            "{} {}",
            computed.condition,
            computed.figure
        );
    }
    match &compared.repeats {
        Some(repeats) => {
            let printed = doc["repeats"].as_array().expect("repeats in the JSON");
            assert_eq!(printed.len(), repeats.len());
            for (printed, computed) in printed.iter().zip(repeats) {
                assert_eq!(
                    *printed,
                    serde_json::to_value(computed).unwrap(),
                    "{} {} over repeats",
                    computed.condition,
                    computed.figure
                );
            }
        }
        None => assert!(doc["repeats"].is_null(), "{}", doc["repeats"]),
    }
}

/// What the command prints for repeated runs, the library returns for the same inputs: lists of
/// logs with repeats, the same paired by position and named by --conditions, a manifest with a
/// missing file and a condition of its own, and two metrics tables that give a condition more
/// than once (compared over repeats by both, where `brakeval::compare` once refused them).
#[test]
fn the_library_compares_repeats_as_the_command_does() {
    use brakeval::analysis::comparison::{compare_files, Files, SideOptions};
    let dir = scratch();
    let c = campaign(dir.path());
    let options = SideOptions::default();
    let paths = |files: &[PathBuf]| -> Vec<String> {
        files.iter().map(|p| path_str(p).to_string()).collect()
    };

    // --bench … --road …: three and four repeats of high, one of low.
    let mut args = vec!["--bench".to_string()];
    args.extend(paths(&c.bench));
    args.push("--road".into());
    args.extend(paths(&c.road));
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let (status, doc) = compare_doc(&argv);
    assert_eq!(status, 0);
    let (sides, compared) =
        compare_files(&Files::lists(&c.bench, &c.road, &[]).unwrap(), &options).unwrap();
    assert!(sides.errors.is_empty());
    let repeats = compared.repeats.as_ref().expect("compared over repeats");
    let high = repeats
        .iter()
        .find(|d| d.condition == "high" && d.figure == "braking_time_s")
        .unwrap();
    assert_eq!((high.bench.unwrap().n, high.road.unwrap().n), (3, 4));
    assert_eq!(
        compared
            .bench
            .iter()
            .map(|c| c.condition.as_str())
            .collect::<Vec<_>>(),
        ["high", "low"],
        "one row per condition: the means"
    );
    assert_agree(&doc, &compared);

    // Four pairs by position, named so that the first three are repeats of one condition.
    let (bench, road) = (
        [&c.bench[..3], &c.bench[3..]].concat(),
        [&c.road[..3], &c.road[4..]].concat(),
    );
    let conditions: Vec<String> = ["dry", "dry", "dry", "wet"].map(String::from).to_vec();
    let mut args = vec!["--bench".to_string()];
    args.extend(paths(&bench));
    args.push("--road".into());
    args.extend(paths(&road));
    args.push("--conditions".into());
    args.extend(conditions.iter().cloned());
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let (status, doc) = compare_doc(&argv);
    assert_eq!(status, 0);
    let (_, compared) =
        compare_files(&Files::lists(&bench, &road, &conditions).unwrap(), &options).unwrap();
    assert!(compared.differences.iter().any(|d| d.condition == "dry"));
    assert!(compared.repeats.is_some());
    assert_agree(&doc, &compared);

    // A manifest: the low pair renamed, a road file missing (exit 2, the rest compared).
    let name = |p: &PathBuf| p.file_name().unwrap().to_str().unwrap().to_string();
    let mut manifest = String::from("side,condition,file\n");
    for p in &c.bench[..3] {
        manifest.push_str(&format!("bench,,{}\n", name(p)));
    }
    manifest.push_str(&format!("bench,cold,{}\n", name(&c.bench[3])));
    for p in &c.road[..4] {
        manifest.push_str(&format!("road,,{}\n", name(p)));
    }
    manifest.push_str(&format!(
        "road,cold,{}\nroad,high,r_high_9.mcap\n",
        name(&c.road[4])
    ));
    let path = dir.path().join("campaign.csv");
    std::fs::write(&path, manifest).unwrap();
    let (status, doc) = compare_doc(&["--manifest", path_str(&path)]);
    assert_eq!(status, 2, "a missing file");
    let (sides, compared) = compare_files(&Files::manifest(&path).unwrap(), &options).unwrap();
    assert_eq!(sides.errors.len(), 1);
    assert!(
        sides.errors[0].subject.ends_with("r_high_9.mcap"),
        "{}",
        sides.errors[0]
    );
    assert!(compared.differences.iter().any(|d| d.condition == "cold"));
    assert_agree(&doc, &compared);

    // Metrics tables, one a side, whose rows repeat the conditions.
    let table = |files: &[PathBuf], name: &str| -> PathBuf {
        let out = dir.path().join(name);
        let mut args = vec!["metrics".to_string()];
        args.extend(paths(files));
        args.extend(["--format", "csv", "-o", path_str(&out)].map(String::from));
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let run = brakeval(&argv);
        assert_eq!(run.status, 0, "{}", run.stderr);
        out
    };
    let (bench_table, road_table) = (table(&c.bench, "bench.csv"), table(&c.road, "road.csv"));
    let (status, doc) = compare_doc(&[path_str(&bench_table), path_str(&road_table)]);
    assert_eq!(status, 0);
    let differences =
        brakeval::compare(&bench_table, &road_table, &brakeval::Options::default()).unwrap();
    let (_, compared) = compare_files(
        &Files::Pair {
            bench: bench_table.clone(),
            road: road_table.clone(),
        },
        &options,
    )
    .unwrap();
    assert!(compared.repeats.is_some(), "the tables' repeats are pooled");
    assert_eq!(differences, compared.differences);
    assert_agree(&doc, &compared);
}
