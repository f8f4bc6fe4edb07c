//! `brakeval check`: exit 0 inside tolerance, 1 outside, 2 on bad input; the diff; JUnit XML.

mod common;

use common::*;

/// A golden table made from simulated logs, and the logs.
fn golden(dir: &std::path::Path) -> (std::path::PathBuf, Vec<std::path::PathBuf>) {
    let logs: Vec<_> = ["high", "low"]
        .iter()
        .map(|s| {
            let p = dir.join(format!("road_{s}.mcap"));
            let r = brakeval(&[
                "simulate",
                "--rig",
                "road",
                "--surface",
                s,
                "-o",
                path_str(&p),
            ]);
            assert_eq!(r.status, 0, "{}", r.stderr);
            p
        })
        .collect();
    let golden = dir.join("golden.csv");
    let mut args = vec!["metrics"];
    args.extend(logs.iter().map(|p| path_str(p)));
    args.extend(["--format", "csv", "-o", path_str(&golden)]);
    let r = brakeval(&args);
    assert_eq!(r.status, 0, "{}", r.stderr);
    (golden, logs)
}

#[test]
fn the_same_runs_pass_and_a_moved_figure_fails_with_a_readable_diff() {
    let dir = scratch();
    let (golden, logs) = golden(dir.path());
    let mut args = vec!["check", path_str(&golden)];
    args.extend(logs.iter().map(|p| path_str(p)));
    let r = brakeval(&args);
    assert_eq!(r.status, 0, "{}{}", r.stdout, r.stderr);
    assert!(r.stdout.contains(" 0 failed"), "{}", r.stdout);

    // Move the high-μ braking distance by 10 cm in the golden table.
    let text = std::fs::read_to_string(&golden).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[1].split(',').map(String::from).collect();
    assert_eq!(cells[0], "high");
    let d: f64 = cells[2].parse().unwrap();
    cells[2] = (d + 0.1).to_string();
    lines[1] = cells.join(",");
    let moved = dir.path().join("moved.csv");
    std::fs::write(&moved, lines.join("\n") + "\n").unwrap();
    let mut args = vec!["check", path_str(&moved)];
    args.extend(logs.iter().map(|p| path_str(p)));
    let xml = dir.path().join("results.xml");
    args.extend(["--abs", "0.05", "--junit", path_str(&xml)]);
    let r = brakeval(&args);
    assert_eq!(r.status, 1, "{}{}", r.stdout, r.stderr);
    assert!(
        r.stdout.contains("FAIL high braking_distance_m"),
        "{}",
        r.stdout
    );
    assert!(
        r.stdout.contains("-0.1"),
        "the diff shows the move: {}",
        r.stdout
    );

    // The JUnit file parses and names the failure.
    let text = std::fs::read_to_string(&xml).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("JUnit XML parses");
    let failures: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("failure"))
        .collect();
    assert_eq!(failures.len(), 1);
    let case = failures[0].parent().unwrap();
    assert_eq!(case.attribute("name"), Some("braking_distance_m"));
    assert_eq!(case.attribute("classname"), Some("high"));
    assert_eq!(doc.root_element().attribute("failures"), Some("1"));

    // A tolerance file that allows 20 cm on distances lets it pass.
    let tol = dir.path().join("tol.toml");
    std::fs::write(
        &tol,
        "default = { rel = 1e-9 }\n[figures]\nbraking_distance_m = { abs = 0.2 }\n",
    )
    .unwrap();
    let mut args = vec!["check", path_str(&moved)];
    args.extend(logs.iter().map(|p| path_str(p)));
    args.extend(["--tol", path_str(&tol)]);
    assert_eq!(brakeval(&args).status, 0);
}

#[test]
fn bad_input_is_exit_2_and_a_missing_condition_is_a_failure() {
    let dir = scratch();
    let (golden, logs) = golden(dir.path());
    let malformed = dir.path().join("malformed.csv");
    std::fs::write(&malformed, "condition,braking_time_s\nhigh,quick\n").unwrap();
    let r = brakeval(&["check", path_str(&malformed), path_str(&logs[0])]);
    assert_eq!(r.status, 2);
    assert!(r.stderr.contains("quick"), "{}", r.stderr);
    let tol = dir.path().join("bad.toml");
    std::fs::write(&tol, "default = { relative = 0.1 }\n").unwrap();
    let r = brakeval(&[
        "check",
        path_str(&golden),
        path_str(&logs[0]),
        "--tol",
        path_str(&tol),
    ]);
    assert_eq!(r.status, 2, "{}", r.stderr);
    assert!(r.stderr.contains("bad.toml"));
    // Only the high-μ log: the low condition is missing, which fails the check (exit 1).
    let r = brakeval(&["check", path_str(&golden), path_str(&logs[0])]);
    assert_eq!(r.status, 1);
    assert!(
        r.stdout.contains("condition low is missing"),
        "{}",
        r.stdout
    );
}

#[test]
fn a_log_that_needs_a_mapping_is_checked_through_it_with_the_metrics_options() {
    let dir = scratch();
    let canonical = write_csv(
        &LogSpec::road(vec![Profile::new(70.0, 1.0, 6.8)], 500.0).run(),
        dir.path(),
        "dry.csv",
    );
    let golden = dir.path().join("golden.csv");
    let r = brakeval(&[
        "metrics",
        path_str(&canonical),
        "--stop-speed",
        "1",
        "--mu",
        "0.78",
        "--format",
        "csv",
        "-o",
        path_str(&golden),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    // The same run as a DAQ writes it: its own names, km/h, time in ms.
    let daq = dir.path().join("daq.csv");
    renamed_csv(
        &canonical,
        &daq,
        &[
            ("time_s", "Time [ms]", 1000.0),
            ("vehicle_speed_mps", "Speed (km/h)", 3.6),
            ("wheel_speed_fl_mps", "WS FL", 1.0),
            ("wheel_speed_fr_mps", "WS FR", 1.0),
            ("wheel_speed_rl_mps", "WS RL", 1.0),
            ("wheel_speed_rr_mps", "WS RR", 1.0),
            ("brake_trigger", "Brake", 1.0),
        ],
    );
    let map = dir.path().join("daq.toml");
    let mut text = String::from("[run]\ncondition = \"dry\"\n[time]\ncolumn = \"Time [ms]\"\nunit = \"ms\"\n[signals.vehicle_speed_mps]\ncolumn = \"Speed (km/h)\"\nunit = \"km/h\"\n[signals.brake_trigger]\ncolumn = \"Brake\"\n");
    for w in ["fl", "fr", "rl", "rr"] {
        text.push_str(&format!(
            "[signals.wheel_speed_{w}_mps]\ncolumn = \"WS {}\"\n",
            w.to_uppercase()
        ));
    }
    std::fs::write(&map, text).unwrap();
    let (g, d, m) = (path_str(&golden), path_str(&daq), path_str(&map));

    let r = brakeval(&[
        "check",
        g,
        d,
        "--map",
        m,
        "--stop-speed",
        "1",
        "--mu",
        "0.78",
        "--rel",
        "1e-9",
    ]);
    assert_eq!(r.status, 0, "{}{}", r.stdout, r.stderr);
    assert!(r.stdout.contains(" 0 failed"), "{}", r.stdout);
    // The stop speed moves the braking time and distance: checked with the default, they fail.
    let r = brakeval(&["check", g, d, "--map", m, "--mu", "0.78"]);
    assert_eq!(r.status, 1, "{}{}", r.stdout, r.stderr);
    assert!(
        r.stdout.contains("FAIL dry braking_time_s")
            && r.stdout.contains("FAIL dry braking_distance_m"),
        "{}",
        r.stdout
    );
    // Without the mapping the log cannot be read; bad flags are usage errors.
    let r = brakeval(&["check", g, d]);
    assert_eq!(r.status, 2);
    assert!(
        r.stderr.contains(d) && r.stderr.contains("no time column"),
        "{}",
        r.stderr
    );
    for (flag, value) in [
        ("--stop-speed", "-1"),
        ("--mu", "2"),
        ("--pedal-threshold", "0"),
        ("--map", "/nonexistent/daq.toml"),
    ] {
        let mut args = vec!["check", g, d, flag, value];
        if flag != "--map" {
            args.extend(["--map", m]);
        }
        let r = brakeval(&args);
        assert_eq!(r.status, 2, "{flag} {value}: {}", r.stderr);
        assert!(
            r.stderr
                .contains(if flag == "--map" { value } else { flag }),
            "{}",
            r.stderr
        );
    }
    // With tables only, the options have nothing to act on, and the warning says so.
    let r = brakeval(&["check", g, g, "--stop-speed", "1"]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("warning: --stop-speed applies to logs only"),
        "{}",
        r.stderr
    );
}
