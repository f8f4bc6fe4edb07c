//! `compare -o DIR` and `demo` write report directories: report.md, a self-contained
//! index.html with the plots inline, and every plot as PNG and SVG with labelled axes.

mod common;

use common::*;

fn simulated_pair(
    dir: &std::path::Path,
    surface: &str,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let (bench, road) = (
        dir.join(format!("bench_{surface}.mcap")),
        dir.join(format!("road_{surface}.mcap")),
    );
    for (rig, path) in [("bench", &bench), ("road", &road)] {
        let r = brakeval(&[
            "simulate",
            "--rig",
            rig,
            "--surface",
            surface,
            "-o",
            path_str(path),
        ]);
        assert_eq!(r.status, 0, "{}", r.stderr);
    }
    (bench, road)
}

#[test]
fn a_log_pair_gives_a_report_with_every_plot() {
    let dir = scratch();
    let (bench, road) = simulated_pair(dir.path(), "high");
    let out_dir = dir.path().join("reports/run-1");
    let r = brakeval(&[
        "compare",
        path_str(&bench),
        path_str(&road),
        "-o",
        path_str(&out_dir),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    assert!(
        r.stdout.contains("difference_pct"),
        "the table still goes to stdout: {}",
        r.stdout
    );
    let names = check_report_dir(&out_dir);
    for want in [
        "differences",
        "speed_overlay",
        "wheel_speed_bench_high",
        "wheel_speed_road_high",
        "slip_bench_high",
        "slip_road_high",
    ] {
        assert!(
            names.iter().any(|n| n == want),
            "{want} missing from {names:?}"
        );
    }
    // Axes carry units; the slip plot marks the band and the window; the drum is the bench's reference.
    let plots = out_dir.join("plots");
    let slip = svg_texts(&plots.join("slip_bench_high.svg"));
    for label in [
        "time since brake onset (s)",
        "slip (%)",
        "10–20 % band",
        "40→20 km/h",
    ] {
        assert!(
            slip.iter().any(|t| t == label),
            "slip plot lacks `{label}`: {slip:?}"
        );
    }
    let speeds = svg_texts(&plots.join("wheel_speed_bench_high.svg"));
    for label in ["speed (km/h)", "drum speed", "wheel speed", "fl", "rr"] {
        assert!(
            speeds.iter().any(|t| t == label),
            "wheel speed plot lacks `{label}`: {speeds:?}"
        );
    }
    let road_speeds = svg_texts(&plots.join("wheel_speed_road_high.svg"));
    assert!(
        road_speeds.iter().any(|t| t == "vehicle speed"),
        "{road_speeds:?}"
    );
    let bars = svg_texts(&plots.join("differences.svg"));
    assert!(
        bars.iter().any(|t| t == "difference to road (%)") && bars.iter().any(|t| t == "MFDD"),
        "{bars:?}"
    );

    let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(
        md.contains(path_str(&bench)) && md.contains(path_str(&road)),
        "the report names its inputs"
    );
    assert!(md.contains("inertia = em"), "the logs' metadata is shown");
    let csv = std::fs::read_to_string(out_dir.join("differences.csv")).unwrap();
    assert!(csv.starts_with("condition,braking_time_s,"), "{csv}");
    // The report's numbers are the comparison's numbers.
    let json = brakeval(&[
        "compare",
        path_str(&bench),
        path_str(&road),
        "--format",
        "json",
    ]);
    let doc: serde_json::Value = serde_json::from_str(&json.stdout).unwrap();
    let time = doc["differences"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["figure"] == "braking_time_s")
        .unwrap();
    let cell = format!("| high | {:.2} |", time["difference_pct"].as_f64().unwrap());
    assert!(md.contains(&cell), "{cell} not in the report");
}

#[test]
fn tables_give_a_report_with_the_audit_and_null_bars() {
    let dir = repo_root().join("src/analysis/paper");
    let p = |n: &str| dir.join(n).display().to_string();
    let out = scratch();
    let out_dir = out.path().join("paper");
    let r = brakeval(&[
        "compare",
        &p("table2_bench.csv"),
        &p("table3_road.csv"),
        "--printed",
        &p("table4_difference_pct.csv"),
        "-o",
        path_str(&out_dir),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    let names = check_report_dir(&out_dir);
    assert_eq!(names, vec!["differences"], "tables have no traces to plot");
    let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(md.contains("12 of 15 printed cells agree"), "{md}");
    assert!(
        md.contains("| low | `braking_distance_m` | 5.51 | 5.83 | 5.51 |"),
        "{md}"
    );
    // Split-μ has no adhesion or slip figures: drawn as null, not as a zero bar.
    let bars = svg_texts(&out_dir.join("plots/differences.svg"));
    assert_eq!(bars.iter().filter(|t| *t == "null").count(), 3, "{bars:?}");
}

#[test]
fn an_output_file_name_still_means_one_file() {
    let dir = repo_root().join("src/analysis/paper");
    let p = |n: &str| dir.join(n).display().to_string();
    let out = scratch();
    let md = out.path().join("differences.md");
    let r = brakeval(&[
        "compare",
        &p("table2_bench.csv"),
        &p("table3_road.csv"),
        "--format",
        "md",
        "-o",
        path_str(&md),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    assert!(std::fs::read_to_string(&md)
        .unwrap()
        .starts_with("| condition |"));
    assert!(r.stdout.is_empty());
}

#[test]
fn an_unwritable_report_directory_is_exit_2() {
    let dir = repo_root().join("src/analysis/paper");
    let p = |n: &str| dir.join(n).display().to_string();
    let out = scratch();
    let blocker = out.path().join("a-file");
    std::fs::write(&blocker, "").unwrap();
    let target = blocker.join("report");
    let r = brakeval(&[
        "compare",
        &p("table2_bench.csv"),
        &p("table3_road.csv"),
        "-o",
        path_str(&target),
    ]);
    assert_eq!(r.status, 2, "{}", r.stderr);
    assert!(r.stderr.contains(path_str(&target)), "{}", r.stderr);
}

#[test]
fn several_conditions_share_one_report() {
    let dir = scratch();
    let (bh, rh) = simulated_pair(dir.path(), "high");
    let (bl, rl) = simulated_pair(dir.path(), "low");
    let out_dir = dir.path().join("two");
    let r = brakeval(&[
        "compare",
        "--bench",
        path_str(&bh),
        path_str(&bl),
        "--road",
        path_str(&rh),
        path_str(&rl),
        "--conditions",
        "dry",
        "wet",
        "-o",
        path_str(&out_dir),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    let names = check_report_dir(&out_dir);
    for want in ["slip_road_dry", "slip_road_wet", "wheel_speed_bench_wet"] {
        assert!(
            names.iter().any(|n| n == want),
            "{want} missing from {names:?}"
        );
    }
    let overlay = svg_texts(&out_dir.join("plots/speed_overlay.svg"));
    assert!(
        overlay.iter().any(|t| t == "dry") && overlay.iter().any(|t| t == "wet"),
        "{overlay:?}"
    );
}

#[test]
fn logs_without_wheel_speeds_get_no_wheel_plots() {
    let dir = scratch();
    let write = |name: &str, decel: f64| {
        let p = Profile::new(60.0, 1.0, decel);
        let mut text = String::from("time_s,vehicle_speed_mps,brake_trigger\n");
        for i in 0..=6000 {
            let t = i as f64 * 1e-3;
            text.push_str(&format!("{t},{},{}\n", p.speed(t), u8::from(t >= 1.0)));
        }
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let (bench, road) = (write("bench.csv", 6.5), write("road.csv", 6.0));
    let out_dir = dir.path().join("plain");
    let r = brakeval(&[
        "compare",
        "--bench",
        path_str(&bench),
        "--road",
        path_str(&road),
        "--conditions",
        "dry",
        "-o",
        path_str(&out_dir),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    let names = check_report_dir(&out_dir);
    assert_eq!(names, vec!["differences", "speed_overlay"]);
    let bars = svg_texts(&out_dir.join("plots/differences.svg"));
    assert_eq!(
        bars.iter().filter(|t| *t == "null").count(),
        3,
        "ε and both slip figures are null: {bars:?}"
    );
    // Without drum channels the bench is measured against its vehicle speed, and says so.
    let overlay = svg_texts(&out_dir.join("plots/speed_overlay.svg"));
    assert!(
        overlay.iter().any(|t| t == "bench: vehicle speed"),
        "{overlay:?}"
    );
    let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(md.contains("missing on both sides"), "{md}");
}

#[test]
fn the_demo_fails_fast_on_an_unwritable_directory() {
    let out = scratch();
    let blocker = out.path().join("a-file");
    std::fs::write(&blocker, "").unwrap();
    let target = blocker.join("demo");
    let started = std::time::Instant::now();
    let r = brakeval(&["demo", "-o", path_str(&target)]);
    assert_eq!(r.status, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains(path_str(&target)) && r.stderr.contains("cannot create"),
        "{}",
        r.stderr
    );
    // The simulations take several seconds; failing takes milliseconds.
    assert!(
        started.elapsed().as_secs_f64() < 5.0,
        "it should fail before simulating"
    );
}

#[test]
fn a_second_report_into_the_same_directory_leaves_nothing_of_the_first() {
    let dir = scratch();
    let (bh, rh) = simulated_pair(dir.path(), "high");
    let (bl, rl) = simulated_pair(dir.path(), "low");
    let out_dir = dir.path().join("again");
    let both = [
        "compare",
        "--bench",
        path_str(&bh),
        path_str(&bl),
        "--road",
        path_str(&rh),
        path_str(&rl),
        "-o",
        path_str(&out_dir),
    ];
    assert_eq!(brakeval(&both).status, 0);
    assert!(out_dir.join("plots/slip_road_low.png").exists());
    let r = brakeval(&[
        "compare",
        path_str(&bh),
        path_str(&rh),
        "-o",
        path_str(&out_dir),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    let names = check_report_dir(&out_dir); // plots/ holds exactly this report's plots
    assert!(!names.iter().any(|n| n.ends_with("_low")), "{names:?}");
}

#[test]
fn kept_plots_stay_stale_plots_go_and_other_files_are_left() {
    use brakeval::report::{Block, Report};
    let dir = scratch();
    let plots = dir.path().join("plots");
    std::fs::create_dir_all(&plots).unwrap();
    for f in ["kept.svg", "kept.png", "old.svg", "old.png"] {
        std::fs::write(
            plots.join(f),
            if f.ends_with(".svg") {
                "<svg xmlns=\"http://www.w3.org/2000/svg\"/>"
            } else {
                ""
            },
        )
        .unwrap();
    }
    std::fs::write(dir.path().join("notes.txt"), "the user's").unwrap();
    let report = Report {
        title: "t".into(),
        metadata: vec![],
        blocks: vec![Block::KeptFigure {
            name: "kept".into(),
            caption: "earlier".into(),
        }],
    };
    brakeval::report::files::write_report_dir(
        dir.path(),
        &report,
        &[("a.csv".into(), "x\n".into())],
    )
    .unwrap();
    assert!(plots.join("kept.svg").exists() && plots.join("kept.png").exists());
    assert!(!plots.join("old.svg").exists() && !plots.join("old.png").exists());
    assert!(dir.path().join("notes.txt").exists() && dir.path().join("a.csv").exists());
    let html = std::fs::read_to_string(dir.path().join("index.html")).unwrap();
    assert!(
        html.contains("<figure id=\"kept\">\n<svg xmlns"),
        "the kept plot is inlined: {html}"
    );
}

#[test]
fn condition_names_that_clash_as_file_names_get_distinct_plots() {
    let dir = scratch();
    let (b1, r1) = simulated_pair(dir.path(), "high");
    let (b2, r2) = simulated_pair(dir.path(), "low");
    let out_dir = dir.path().join("clash");
    let r = brakeval(&[
        "compare",
        "--bench",
        path_str(&b1),
        path_str(&b2),
        "--road",
        path_str(&r1),
        path_str(&r2),
        "--conditions",
        "dry/a",
        "Dry a",
        "-o",
        path_str(&out_dir),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    let names = check_report_dir(&out_dir);
    assert!(
        names.iter().any(|n| n == "slip_road_dry_a")
            && names.iter().any(|n| n == "slip_road_Dry_a-2"),
        "{names:?}"
    );
}

/// Two pairs named alike are two repeats of one condition: compared over them, not refused.
#[test]
fn a_condition_named_twice_is_compared_over_its_repeats() {
    let dir = scratch();
    let (b1, r1) = simulated_pair(dir.path(), "high");
    let (b2, r2) = simulated_pair(dir.path(), "low");
    let r = brakeval(&[
        "compare",
        "--bench",
        path_str(&b1),
        path_str(&b2),
        "--road",
        path_str(&r1),
        path_str(&r2),
        "--conditions",
        "dry",
        "dry",
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    assert!(
        r.stdout.contains("Over repeats")
            && r.stdout.lines().filter(|l| l.starts_with("dry ")).count() >= 6,
        "{}",
        r.stdout
    );
}

#[test]
fn a_stop_from_below_40_kmh_says_it_has_no_window() {
    let dir = scratch();
    let (bench, road) = (dir.path().join("b.mcap"), dir.path().join("r.mcap"));
    for (rig, path) in [("bench", &bench), ("road", &road)] {
        let r = brakeval(&[
            "simulate",
            "--rig",
            rig,
            "--surface",
            "high",
            "--v0",
            "30",
            "-o",
            path_str(path),
        ]);
        assert_eq!(r.status, 0, "{}", r.stderr);
    }
    let out_dir = dir.path().join("slow");
    let r = brakeval(&[
        "compare",
        "--bench",
        path_str(&bench),
        "--road",
        path_str(&road),
        "--conditions",
        "slow",
        "-o",
        path_str(&out_dir),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    check_report_dir(&out_dir);
    let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(
        md.contains("no 40→20 km/h window in this stop") && !md.contains("window shaded"),
        "{md}"
    );
    let slip = svg_texts(&out_dir.join("plots/slip_road_slow.svg"));
    assert!(
        !slip.iter().any(|t| t == "40→20 km/h"),
        "no window is drawn: {slip:?}"
    );
}

#[test]
fn a_log_given_as_the_wrong_side_is_reported_with_a_warning() {
    let dir = scratch();
    let (bench, road) = simulated_pair(dir.path(), "high");
    let out_dir = dir.path().join("swapped");
    let r = brakeval(&[
        "compare",
        "--bench",
        path_str(&road),
        "--road",
        path_str(&bench),
        "--conditions",
        "high",
        "-o",
        path_str(&out_dir),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    let warnings = md.split("## Warnings").nth(1).expect("a Warnings section");
    assert!(
        warnings.contains("given as the bench side, but its metadata says it is a road run"),
        "{md}"
    );
    assert!(
        md.contains(&format!("| bench | `{}` | road |", path_str(&road))),
        "the rig column shows the metadata: {md}"
    );
}
