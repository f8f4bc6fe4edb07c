//! `brakeval demo` regenerates the committed report's tables, and `brakeval check` holds them to
//! the committed copies: a change in physics or metrics shows up here as a diff.

mod common;

use common::*;

#[test]
fn the_demo_reproduces_the_committed_tables() {
    let dir = scratch();
    // The README's main command ("The two commands"): no input, the UDDS schedule brakeval carries.
    let args = vec!["demo", "-o", path_str(dir.path())];
    let r = brakeval(&args);
    assert_eq!(r.status, 0, "{}", r.stderr);
    let golden = repo_root().join("reports/paper-demo");
    let tables = [
        "table2_bench.csv",
        "table3_road.csv",
        "table4_difference_pct.csv",
        "inertia_modes.csv",
        "ftp75_torque.csv",
    ];
    for table in tables {
        let (g, a) = (golden.join(table), dir.path().join(table));
        let r = brakeval(&[
            "check",
            path_str(&g),
            path_str(&a),
            "--rel",
            "1e-6",
            "--abs",
            "1e-9",
        ]);
        assert_eq!(r.status, 0, "{table} moved:\n{}{}", r.stdout, r.stderr);
    }
    let report = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(report.contains("\n## Bench against road"));
    let plots = check_report_dir(dir.path());
    for want in [
        "differences",
        "speed_overlay",
        "drum_speeds_modes",
        "slip_road_split",
        "wheel_speed_bench_low",
    ] {
        assert!(
            plots.iter().any(|p| p == want),
            "{want} missing from {plots:?}"
        );
    }
    let drums = svg_texts(&dir.path().join("plots/drum_speeds_modes.svg"));
    for label in [
        "mech",
        "em",
        "coupled",
        "front drums (mean)",
        "rear drums (mean)",
        "speed (km/h)",
    ] {
        assert!(
            drums.iter().any(|t| t == label),
            "drum plot lacks `{label}`: {drums:?}"
        );
    }
    assert!(
        plots.iter().any(|p| p == "ftp75_torque"),
        "the FTP-75 plot: {plots:?}"
    );
    // The committed report is what the README's main command ("The two commands") writes, to
    // the byte: every file, tables, report, page and plots, and no other; so that running it
    // leaves `git status` clean.
    let (committed, written) = (files_under(&golden), files_under(dir.path()));
    assert_eq!(
        committed.keys().collect::<Vec<_>>(),
        written.keys().collect::<Vec<_>>(),
        "the demo writes other files than are committed"
    );
    let differ: Vec<&String> = committed
        .iter()
        .filter(|(name, bytes)| written[*name] != **bytes)
        .map(|(name, _)| name)
        .collect();
    assert!(differ.is_empty(), "{differ:?} differ from the committed reports/paper-demo/: rerun `cargo run --release -- demo`");
}

/// Every file under `dir`, by its path relative to `dir`, with its bytes.
fn files_under(dir: &std::path::Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut files = std::collections::BTreeMap::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(at) = pending.pop() {
        for entry in std::fs::read_dir(&at).unwrap().flatten() {
            let path = entry.path();
            if path.is_dir() {
                pending.push(path);
            } else {
                let name = path
                    .strip_prefix(dir)
                    .unwrap()
                    .to_string_lossy()
                    .into_owned();
                files.insert(name, std::fs::read(&path).unwrap());
            }
        }
    }
    files
}
