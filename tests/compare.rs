//! `brakeval compare`: the paper's Table 4 from its Tables 2 and 3 (a golden test), logs against
//! logs, and the errors.

mod common;

use common::*;

fn tables() -> (String, String, String) {
    let dir = repo_root().join("src/analysis/paper");
    let p = |n: &str| dir.join(n).display().to_string();
    (
        p("table2_bench.csv"),
        p("table3_road.csv"),
        p("table4_difference_pct.csv"),
    )
}

#[test]
fn table_4_is_reproduced_and_its_three_inconsistent_cells_are_named() {
    let (t2, t3, t4) = tables();
    let out = brakeval(&["compare", &t2, &t3, "--printed", &t4, "--format", "json"]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    let doc: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    assert_eq!(doc["reference"], "road");
    let audit = &doc["audit"];
    assert_eq!(audit["compared"], 15);
    let cells: Vec<(String, String, f64, f64, f64)> = audit["disagreeing"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["condition"].as_str().unwrap().to_string(),
                c["figure"].as_str().unwrap().to_string(),
                c["printed_pct"].as_f64().unwrap(),
                c["computed_pct"].as_f64().unwrap(),
                c["bench_reference_pct"].as_f64().unwrap(),
            )
        })
        .collect();
    // docs/figures.md ("The paper's Table 4, audited"): 12 of 15 agree; high slip RMS computes 9.78
    // (printed 9.75); the low braking distance (5.83) and MFDD (3.65) match only with the bench as
    // reference (5.51, 3.52).
    assert_eq!(cells.len(), 3, "{cells:?}");
    let find = |cond: &str, fig: &str| {
        cells
            .iter()
            .find(|c| c.0 == cond && c.1 == fig)
            .unwrap_or_else(|| panic!("{cond} {fig} not named"))
    };
    let c = find("high", "slip_rms_pct");
    assert!((c.3 - 9.78).abs() < 0.005 && c.2 == 9.75);
    let c = find("low", "braking_distance_m");
    assert!((c.3 - 5.83).abs() < 0.005 && (c.4 - 5.51).abs() < 0.005);
    let c = find("low", "mfdd_mps2");
    assert!((c.3 - 3.65).abs() < 0.005 && (c.4 - 3.52).abs() < 0.005);
    // Split-μ has no adhesion or slip figures: null differences with a note.
    let split_slip = doc["differences"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["condition"] == "split" && d["figure"] == "slip_rms_pct")
        .unwrap();
    assert!(split_slip["difference_pct"].is_null());
    assert_eq!(split_slip["note"], "missing on both sides");
}

#[test]
fn the_csv_output_has_table_4s_layout_and_values() {
    let (t2, t3, t4) = tables();
    let out = brakeval(&["compare", &t2, &t3, "--format", "csv"]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    let printed = std::fs::read_to_string(&t4).unwrap();
    assert_eq!(
        out.stdout.lines().next(),
        printed.lines().next(),
        "same header as Table 4"
    );
    let mut agree = 0;
    for (got, want) in out.stdout.lines().skip(1).zip(printed.lines().skip(1)) {
        for (g, w) in got.split(',').zip(want.split(',')).skip(1) {
            match (g.parse::<f64>(), w.parse::<f64>()) {
                (Ok(g), Ok(w)) if (g - w).abs() <= 0.01 => agree += 1,
                (Ok(_), Ok(_)) => {}
                _ => assert_eq!(g, w, "both null"),
            }
        }
    }
    assert_eq!(agree, 12);
}

#[test]
fn logs_compare_through_metrics() {
    let dir = scratch();
    let (bench, road) = (dir.path().join("bench.mcap"), dir.path().join("road.mcap"));
    for (rig, path) in [("bench", &bench), ("road", &road)] {
        let r = brakeval(&[
            "simulate",
            "--rig",
            rig,
            "--surface",
            "low",
            "-o",
            path_str(path),
        ]);
        assert_eq!(r.status, 0, "{}", r.stderr);
    }
    let out = brakeval(&[
        "compare",
        path_str(&bench),
        path_str(&road),
        "--format",
        "json",
    ]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    let doc: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let (b, r) = (metrics_json(&[&bench], &[]), metrics_json(&[&road], &[]));
    let time = doc["differences"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["figure"] == "braking_time_s")
        .unwrap();
    assert_eq!(time["condition"], "low");
    let want = (num(&b[0], "braking_time_s") - num(&r[0], "braking_time_s"))
        / num(&r[0], "braking_time_s")
        * 100.0;
    assert!((time["signed_pct"].as_f64().unwrap() - want).abs() < 1e-9);
    assert!((time["difference_pct"].as_f64().unwrap() - want.abs()).abs() < 1e-9);
}

#[test]
fn conditions_that_do_not_pair_up_are_an_error() {
    let (t2, _, _) = tables();
    let dir = scratch();
    let other = dir.path().join("other.csv");
    std::fs::write(&other, "condition,braking_time_s\nwet,3.1\n").unwrap();
    let out = brakeval(&["compare", &t2, path_str(&other)]);
    assert_eq!(out.status, 2);
    assert!(
        out.stderr.contains("one side only") && out.stderr.contains("wet"),
        "{}",
        out.stderr
    );
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "condition,braking_time_s\nhigh,fast\n").unwrap();
    let out = brakeval(&["compare", &t2, path_str(&bad)]);
    assert_eq!(out.status, 2);
    assert!(
        out.stderr.contains("row 2") && out.stderr.contains("fast"),
        "{}",
        out.stderr
    );
}

#[test]
fn several_conditions_at_once_pair_by_position_and_take_their_names() {
    let dir = scratch();
    let mut files = Vec::new();
    for rig in ["bench", "road"] {
        for surface in ["high", "low"] {
            let p = dir.path().join(format!("{rig}_{surface}.mcap"));
            let r = brakeval(&[
                "simulate",
                "--rig",
                rig,
                "--surface",
                surface,
                "-o",
                path_str(&p),
            ]);
            assert_eq!(r.status, 0, "{}", r.stderr);
            files.push(p);
        }
    }
    let f: Vec<&str> = files.iter().map(|p| path_str(p)).collect();
    let out = brakeval(&[
        "compare",
        "--bench",
        f[0],
        f[1],
        "--road",
        f[2],
        f[3],
        "--conditions",
        "dry",
        "ptfe",
        "--format",
        "csv",
    ]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    let conditions: Vec<&str> = out
        .stdout
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(conditions, ["dry", "ptfe"]);
    // Without names, the logs' own conditions pair them.
    let out = brakeval(&[
        "compare", "--bench", f[0], f[1], "--road", f[2], f[3], "--format", "csv",
    ]);
    assert_eq!(
        out.stdout
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap())
            .collect::<Vec<_>>(),
        ["high", "low"]
    );
    // Named, the files pair up one to one.
    let out = brakeval(&[
        "compare",
        "--bench",
        f[0],
        "--road",
        f[2],
        f[3],
        "--conditions",
        "dry",
        "ptfe",
    ]);
    assert_eq!(out.status, 2);
    assert!(out.stderr.contains("pair up one to one"), "{}", out.stderr);
    // Unnamed, a condition on one side only is named.
    let out = brakeval(&["compare", "--bench", f[0], "--road", f[2], f[3]]);
    assert_eq!(out.status, 2);
    assert!(
        out.stderr.contains("conditions low are on one side only"),
        "{}",
        out.stderr
    );
    // Sides swapped: compared all the same, with a warning naming the file.
    let out = brakeval(&["compare", f[2], f[0]]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    assert!(
        out.stderr.contains("warning") && out.stderr.contains("given as the bench side"),
        "{}",
        out.stderr
    );
    let out = brakeval(&["compare", f[0], f[2]]);
    assert!(!out.stderr.contains("warning"), "{}", out.stderr);
}

#[test]
fn an_unwritable_output_is_exit_2() {
    let (t2, t3, _) = tables();
    let out = brakeval(&[
        "compare",
        &t2,
        &t3,
        "-o",
        "/nonexistent-dir/out.csv",
        "--format",
        "csv",
    ]);
    assert_eq!(out.status, 2);
    assert!(
        out.stderr.contains("/nonexistent-dir/out.csv"),
        "{}",
        out.stderr
    );
}

/// A DAQ's own column names (with the factor from the canonical SI values) and the mapping file
/// that reads them: time in ms, speeds in km/h, names with spaces and brackets.
fn daq_names(rig: &str) -> (Vec<(String, String, f64)>, String) {
    let (time, speed, wheel, drum, trigger) = match rig {
        "bench" => (
            "Zeit",
            "v_Rolle",
            "Rad {} [km/h]",
            Some("Rolle {}"),
            "Bremse",
        ),
        _ => ("t", "GPS speed", "WheelSpd_{}", None, "BrakeSw"),
    };
    let mut renames = vec![
        ("time_s".to_string(), time.to_string(), 1000.0),
        ("vehicle_speed_mps".to_string(), speed.to_string(), 3.6),
        ("brake_trigger".to_string(), trigger.to_string(), 1.0),
    ];
    let mut map = format!(
        "[run]\nsource = \"{rig}\"\ncondition = \"dry\"\n[time]\ncolumn = \"{time}\"\nunit = \"ms\"\n\
         [signals.vehicle_speed_mps]\ncolumn = \"{speed}\"\nunit = \"km/h\"\n[signals.brake_trigger]\ncolumn = \"{trigger}\"\n"
    );
    for w in ["fl", "fr", "rl", "rr"] {
        let name = wheel.replace("{}", &w.to_uppercase());
        renames.push((format!("wheel_speed_{w}_mps"), name.clone(), 3.6));
        map.push_str(&format!(
            "[signals.wheel_speed_{w}_mps]\ncolumn = \"{name}\"\nunit = \"km/h\"\n"
        ));
        if let Some(drum) = drum {
            let name = drum.replace("{}", &w.to_uppercase());
            renames.push((format!("drum_speed_{w}_mps"), name.clone(), 1.0));
            map.push_str(&format!(
                "[signals.drum_speed_{w}_mps]\ncolumn = \"{name}\"\n"
            ));
        }
    }
    (renames, map)
}

/// A bench and a road CSV in the canonical layout, the same runs under each DAQ's own names, and
/// their mapping files.
fn daq_pair(dir: &std::path::Path) -> [std::path::PathBuf; 6] {
    let bench = write_csv(
        &LogSpec::bench(vec![Profile::new(80.0, 1.0, 6.5)], 500.0).run(),
        dir,
        "bench_canonical.csv",
    );
    let road = write_csv(
        &LogSpec::road(vec![Profile::new(80.0, 1.0, 7.0)], 500.0).run(),
        dir,
        "road_canonical.csv",
    );
    let mut out = vec![bench.clone(), road.clone()];
    for (rig, canonical) in [("bench", &bench), ("road", &road)] {
        let (renames, map) = daq_names(rig);
        let renames: Vec<(&str, &str, f64)> = renames
            .iter()
            .map(|(c, n, f)| (c.as_str(), n.as_str(), *f))
            .collect();
        let log = dir.join(format!("{rig}_daq.csv"));
        renamed_csv(canonical, &log, &renames);
        let map_path = dir.join(format!("{rig}.toml"));
        std::fs::write(&map_path, map).unwrap();
        out.extend([log, map_path]);
    }
    out.try_into().unwrap()
}

#[test]
fn logs_that_need_a_mapping_compare_through_each_sides_own() {
    let dir = scratch();
    let [bench_canonical, road_canonical, bench, bench_map, road, road_map] = daq_pair(dir.path());
    let out = brakeval(&[
        "compare",
        path_str(&bench),
        path_str(&road),
        "--bench-map",
        path_str(&bench_map),
        "--road-map",
        path_str(&road_map),
        "--bench-mu",
        "0.8",
        "--road-mu",
        "0.78",
        "--stop-speed",
        "1",
        "--format",
        "json",
    ]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    assert!(!out.stderr.contains("warning"), "{}", out.stderr);
    let doc: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    // The same runs in the canonical layout, measured with each side's options.
    let b = &metrics_json(&[&bench_canonical], &["--mu", "0.8", "--stop-speed", "1"])[0];
    let r = &metrics_json(&[&road_canonical], &["--mu", "0.78", "--stop-speed", "1"])[0];
    let differences = doc["differences"].as_array().unwrap();
    for figure in [
        "braking_time_s",
        "braking_distance_m",
        "mfdd_mps2",
        "adhesion_utilization",
        "slip_rms_pct",
    ] {
        let d = differences
            .iter()
            .find(|d| d["figure"] == figure && d["condition"] == "dry")
            .unwrap_or_else(|| panic!("no {figure}: {doc}"));
        let want = (num(b, figure) - num(r, figure)) / num(r, figure) * 100.0;
        let got = d["signed_pct"]
            .as_f64()
            .unwrap_or_else(|| panic!("{figure}: {d}"));
        assert!((got - want).abs() < 1e-6, "{figure}: {got} vs {want}");
    }
    // Adhesion utilisation takes each side's k: with one k for both it differs.
    let same_k = brakeval(&[
        "compare",
        path_str(&bench),
        path_str(&road),
        "--bench-map",
        path_str(&bench_map),
        "--road-map",
        path_str(&road_map),
        "--mu",
        "0.78",
        "--stop-speed",
        "1",
        "--format",
        "json",
    ]);
    assert_eq!(same_k.status, 0, "{}", same_k.stderr);
    let same_k: serde_json::Value = serde_json::from_str(&same_k.stdout).unwrap();
    let adhesion = |doc: &serde_json::Value| {
        doc["differences"]
            .as_array()
            .unwrap()
            .iter()
            .find(|d| d["figure"] == "adhesion_utilization")
            .unwrap()["signed_pct"]
            .as_f64()
            .unwrap()
    };
    let r_eps = num(r, "adhesion_utilization");
    let b_eps_078 = num(b, "adhesion_utilization") * 0.8 / 0.78; // ε = z / k
    assert!(
        (adhesion(&same_k) - (b_eps_078 - r_eps) / r_eps * 100.0).abs() < 1e-6,
        "{}",
        adhesion(&same_k)
    );

    // Without a mapping the DAQ logs cannot be read; --map applies to both sides, and the road
    // log has no column the bench mapping names.
    let out = brakeval(&["compare", path_str(&bench), path_str(&road)]);
    assert_eq!(out.status, 2);
    assert!(out.stderr.contains("no time column"), "{}", out.stderr);
    let out = brakeval(&[
        "compare",
        path_str(&bench),
        path_str(&road),
        "--map",
        path_str(&bench_map),
    ]);
    assert_eq!(out.status, 2);
    assert!(
        out.stderr.contains(path_str(&road)) && out.stderr.contains("\"Zeit\""),
        "{}",
        out.stderr
    );
    // A side's own mapping overrides --map.
    let out = brakeval(&[
        "compare",
        path_str(&bench),
        path_str(&road),
        "--map",
        path_str(&bench_map),
        "--road-map",
        path_str(&road_map),
    ]);
    assert_eq!(out.status, 0, "{}", out.stderr);
}

#[test]
fn bad_ingest_flags_of_compare_are_exit_2() {
    let dir = scratch();
    let [_, _, bench, bench_map, road, road_map] = daq_pair(dir.path());
    let (b, r, bm, rm) = (
        path_str(&bench),
        path_str(&road),
        path_str(&bench_map),
        path_str(&road_map),
    );
    let missing = dir.path().join("missing.toml");
    for (extra, needle) in [
        (vec!["--bench-mu", "2"], "--bench-mu"),
        (vec!["--road-mu", "-0.5"], "--road-mu"),
        (vec!["--mu", "0"], "--mu"),
        (vec!["--stop-speed", "0"], "--stop-speed"),
        (vec!["--mfdd-window", "0.1,0.8"], "--mfdd-window"),
        (vec!["--road-map", path_str(&missing)], "missing.toml"),
        (vec!["--bench-mapping", bm], "--bench-mapping"),
    ] {
        let mut args = vec!["compare", b, r, "--bench-map", bm];
        if !extra.contains(&"--road-map") {
            args.extend(["--road-map", rm]);
        }
        args.extend(&extra);
        let out = brakeval(&args);
        assert_eq!(out.status, 2, "{extra:?}: {}", out.stderr);
        assert!(
            out.stderr.contains(needle) && !out.stderr.contains("panicked"),
            "{extra:?}: {}",
            out.stderr
        );
    }
}

#[test]
fn ingest_flags_given_with_tables_only_are_named_in_a_warning() {
    let (t2, t3, _) = tables();
    let out = brakeval(&["compare", &t2, &t3, "--stop-speed", "1", "--road-mu", "0.5"]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    assert!(
        out.stderr.contains(
            "warning: --stop-speed, --road-mu applies to logs only; both sides are metrics tables"
        ),
        "{}",
        out.stderr
    );
    let plain = brakeval(&["compare", &t2, &t3]);
    assert_eq!(
        plain.stdout, out.stdout,
        "the tables' figures are used as they are"
    );
    assert!(!plain.stderr.contains("warning"), "{}", plain.stderr);
}

#[test]
fn the_library_compares_two_logs_as_the_command_does() {
    // Constant decelerations of 6 and 5 m/s² from 50 km/h: MFDD is the deceleration itself
    // (docs/figures.md), so the bench's reads (6 − 5) / 5 = +20 % against the road's.
    let dir = scratch();
    let (bench, road) = (Profile::new(50.0, 1.0, 6.0), Profile::new(50.0, 1.0, 5.0));
    let bench_log = write_mcap(
        &LogSpec::bench(vec![bench], 1000.0).run(),
        dir.path(),
        "bench.mcap",
    );
    let road_log = write_mcap(
        &LogSpec::road(vec![road], 1000.0).run(),
        dir.path(),
        "road.mcap",
    );
    let differences =
        brakeval::compare(&bench_log, &road_log, &brakeval::Options::default()).unwrap();
    let cell = |figure: &str| differences.iter().find(|d| d.figure == figure).unwrap();
    let mfdd = cell("mfdd_mps2");
    assert!(
        (mfdd.bench.unwrap() - bench.mfdd_mps2()).abs() < 0.01
            && (mfdd.road.unwrap() - road.mfdd_mps2()).abs() < 0.01,
        "{mfdd:?}"
    );
    assert!((mfdd.signed_pct.unwrap() - 20.0).abs() < 0.2, "{mfdd:?}");
    let distance = cell("braking_distance_m");
    let stop_kmh = brakeval::MetricsConfig::default().stop_speed_kmh;
    let want = (bench.braking_distance_m(stop_kmh) - road.braking_distance_m(stop_kmh))
        / road.braking_distance_m(stop_kmh)
        * 100.0;
    assert!(
        (distance.signed_pct.unwrap() - want).abs() < 0.2,
        "{distance:?} against {want}"
    );

    // The command prints the same cells.
    let out = brakeval(&[
        "compare",
        path_str(&bench_log),
        path_str(&road_log),
        "--format",
        "json",
    ]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    let doc: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let printed = &doc["differences"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["figure"] == "mfdd_mps2")
        .unwrap()["signed_pct"];
    assert_eq!(printed.as_f64(), mfdd.signed_pct);
}
