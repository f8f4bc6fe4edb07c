//! `brakeval demo` regenerates the committed report's tables, and `brakeval check` holds them to
//! the committed copies: a change in physics or metrics shows up here as a diff.

mod common;

use common::*;

#[test]
fn the_demo_reproduces_the_committed_tables() {
    let dir = scratch();
    let udds = std::env::var("BRAKEVAL_UDDS").unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/udds.tsv").to_string());
    let have_udds = std::path::Path::new(&udds).exists();
    let mut args = vec!["demo", "-o", path_str(dir.path())];
    if have_udds {
        args.extend(["--udds", udds.as_str()]);
    } else {
        eprintln!("no UDDS schedule: the FTP-75 table is not checked");
    }
    let r = brakeval(&args);
    assert_eq!(r.status, 0, "{}", r.stderr);
    let golden = repo_root().join("reports/paper-demo");
    let mut tables = vec!["table2_bench.csv", "table3_road.csv", "table4_difference_pct.csv", "inertia_modes.csv"];
    if have_udds {
        tables.push("ftp75_torque.csv");
    }
    for table in tables {
        let (g, a) = (golden.join(table), dir.path().join(table));
        let r = brakeval(&["check", path_str(&g), path_str(&a), "--rel", "1e-6", "--abs", "1e-9"]);
        assert_eq!(r.status, 0, "{table} moved:\n{}{}", r.stdout, r.stderr);
    }
    let report = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(report.contains("\n## Bench against road"));
    let plots = check_report_dir(dir.path());
    for want in ["differences", "speed_overlay", "drum_speeds_modes", "slip_road_split", "wheel_speed_bench_low"] {
        assert!(plots.iter().any(|p| p == want), "{want} missing from {plots:?}");
    }
    let drums = svg_texts(&dir.path().join("plots/drum_speeds_modes.svg"));
    for label in ["mech", "em", "coupled", "front drums (mean)", "rear drums (mean)", "speed (km/h)"] {
        assert!(drums.iter().any(|t| t == label), "drum plot lacks `{label}`: {drums:?}");
    }
    assert_eq!(plots.iter().any(|p| p == "ftp75_torque"), have_udds, "the FTP-75 plot comes with the schedule");

    // Rerun without the schedule into the same directory (the README's main command on a checkout
    // whose committed report has FTP-75): the earlier FTP-75 table and plot stay, shown as such.
    if have_udds {
        let r = brakeval(&["demo", "-o", path_str(dir.path())]);
        assert_eq!(r.status, 0, "{}", r.stderr);
        let (g, a) = (golden.join("ftp75_torque.csv"), dir.path().join("ftp75_torque.csv"));
        let r = brakeval(&["check", path_str(&g), path_str(&a), "--rel", "1e-6", "--abs", "1e-9"]);
        assert_eq!(r.status, 0, "the earlier FTP-75 table was kept:\n{}{}", r.stdout, r.stderr);
        let report = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
        assert!(report.contains("uddscol.txt") && report.contains("from an earlier run with the schedule"), "{report}");
        let plots = check_report_dir(dir.path());
        assert!(plots.iter().any(|p| p == "ftp75_torque"), "the earlier plot is still shown: {plots:?}");
    }
    if !have_udds {
        assert!(report.contains("uddscol.txt"), "the report says how to add the schedule");
    }
}
