//! `brakeval calibrate`: recovering known parameters from figures simulated with them (as a
//! target table and as road logs), the fitted file read back by `simulate` and `demo`, and every
//! bad input refused with exit 2 and a message naming it.

mod common;

use std::path::Path;

use brakeval::analysis::calibrate::{simulate_figures, targets::CONDITIONS, Target};
use brakeval::sim::SimParams;
use common::*;

/// The simulated stops are logged at this rate in the tests: the integration step stays 1 ms, and
/// the metrics still resolve the stop (its figures move by well under 1 % against 1000 Hz).
const RATE: &str = "200";

/// The "true" truck of the recovery tests: both surfaces' friction away from the defaults (0.78,
/// 0.27). The braking time jumps by up to 0.4 s with small changes of the brake gains (measured:
/// 2.55 s against 2.13 s for a rear gain 18 % higher), a staircase no local fit of a few
/// iterations climbs reliably; the tests fit the friction, which moves every figure smoothly.
fn truth() -> SimParams {
    let mut p = SimParams::default();
    p.surface.high_mu = 0.70;
    p.surface.low_mu = 0.31;
    p
}

const TRUTH_TOML: &str = "[surface]\nhigh_mu = 0.70\nlow_mu = 0.31\n";

/// Fit high_mu and low_mu from the defaults.
const FIT_MU: &str = "max_iterations = 12\n[parameters]\n\"surface.high_mu\" = { min = 0.4, max = 1.0 }\n\"surface.low_mu\" = { min = 0.15, max = 0.4 }\n";

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

fn figures_of(
    p: &SimParams,
    condition: &str,
) -> std::collections::BTreeMap<&'static str, Option<f64>> {
    let (name, surface) = CONDITIONS
        .iter()
        .copied()
        .find(|(c, _)| *c == condition)
        .unwrap();
    let t = Target {
        condition: name,
        surface,
        figures: Default::default(),
        stops: 1,
    };
    simulate_figures(p, &t, RATE.parse().unwrap())
        .expect("simulates")
        .values
}

fn load(path: &Path) -> SimParams {
    let text = std::fs::read_to_string(path).unwrap();
    let p: SimParams = toml::from_str(&text).expect("a parameter file");
    p.validate().expect("valid");
    p
}

fn json(out: &Output) -> serde_json::Value {
    assert_eq!(out.status, 0, "{}", out.stderr);
    serde_json::from_str(&out.stdout).expect("JSON on stdout")
}

/// The fitted figures reproduce their targets, by the command's own account and re-simulated
/// from the written file: their RMS relative residual within `rms_tol`, each within `max_tol`.
/// The two differ because a figure can jump at an ABS switching event: at the recovered
/// high_mu = 0.7001 instead of 0.70, the split-μ MFDD comes out 5.4 % lower (measured), while
/// the RMS over all figures is below 2 %.
fn assert_reproduces(report: &serde_json::Value, params: &SimParams, rms_tol: f64, max_tol: f64) {
    let rows = report["figures"].as_array().unwrap();
    assert!(!rows.is_empty());
    let (mut squares, mut worst) = (0.0, 0.0f64);
    for row in rows {
        let (condition, figure) = (
            row["condition"].as_str().unwrap(),
            row["figure"].as_str().unwrap(),
        );
        let target = row["target"].as_f64().unwrap();
        let resimulated = figures_of(params, condition)[figure].expect("figure");
        let residual = (resimulated - target) / target;
        squares += residual * residual;
        worst = worst.max(residual.abs());
        assert!(
            residual.abs() < max_tol,
            "{condition} {figure}: {resimulated} against {target}\n{report:#}"
        );
        let fitted = row["fitted"].as_f64().unwrap();
        assert!(
            (fitted - resimulated).abs() < 1e-9 * target.abs(),
            "the report's fitted {figure} is not the file's"
        );
    }
    let rms = (squares / rows.len() as f64).sqrt();
    eprintln!(
        "re-simulated: RMS relative residual {:.2} %, worst {:.2} %",
        rms * 100.0,
        worst * 100.0
    );
    assert!(rms < rms_tol, "RMS relative residual {rms}\n{report:#}");
}

fn param(report: &serde_json::Value, path: &str) -> serde_json::Value {
    report["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["path"] == path)
        .cloned()
        .unwrap_or_else(|| panic!("{path}"))
}

#[test]
fn recovers_known_parameters_from_a_target_table() {
    let dir = scratch();
    let truth = truth();
    // The target table: the truth's figures, time, distance, MFDD and ε (what the paper's table has).
    let mut csv = String::from(
        "condition,braking_time_s,braking_distance_m,mfdd_mps2,adhesion_utilization\n",
    );
    for c in ["high", "split", "low"] {
        let f = figures_of(&truth, c);
        let cell = |k: &str| f[k].map(|v| format!("{v:.6}")).unwrap_or_default();
        csv.push_str(&format!(
            "{c},{},{},{},{}\n",
            cell("braking_time_s"),
            cell("braking_distance_m"),
            cell("mfdd_mps2"),
            cell("adhesion_utilization")
        ));
    }
    let (table, fit, out, report_md) = (
        dir.path().join("target.csv"),
        dir.path().join("fit.toml"),
        dir.path().join("fitted.toml"),
        dir.path().join("fitted.fit.md"),
    );
    write(&table, &csv);
    write(&fit, FIT_MU);
    let start = figures_of(&SimParams::default(), "high")["braking_distance_m"].unwrap();
    let target = figures_of(&truth, "high")["braking_distance_m"].unwrap();
    assert!(
        ((start - target) / target).abs() > 0.05,
        "the defaults already meet the target: the test would prove nothing"
    );
    let r = brakeval(&[
        "calibrate",
        "--target",
        path_str(&table),
        "--fit",
        path_str(&fit),
        "-o",
        path_str(&out),
        "--format",
        "json",
        "--rate",
        RATE,
    ]);
    let report = json(&r);
    let fitted = load(&out);
    assert_reproduces(&report, &fitted, 0.05, 0.08);
    // μ sets the deceleration on every surface and is identifiable; within 5 % of the truth.
    for (path, want, got) in [
        (
            "surface.high_mu",
            truth.surface.high_mu,
            fitted.surface.high_mu,
        ),
        (
            "surface.low_mu",
            truth.surface.low_mu,
            fitted.surface.low_mu,
        ),
    ] {
        assert!(
            ((got - want) / want).abs() < 0.05,
            "{path}: {got} against the truth {want}\n{report:#}"
        );
        assert_eq!(param(&report, path)["fitted"].as_f64(), Some(got));
    }
    assert!(
        report["weighted_ssr"].as_f64().unwrap()
            < report["weighted_ssr_start"].as_f64().unwrap() * 0.1,
        "{report:#}"
    );
    // The fitted file starts with its header and the report beside it has every section.
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.starts_with("# brakeval parameter file, fitted by `brakeval calibrate`"),
        "{text}"
    );
    assert!(text.contains("target.csv") && text.contains("surface.high_mu"));
    let md = std::fs::read_to_string(&report_md).expect("the report beside the output");
    for section in [
        "## Figures",
        "### Not reached",
        "## Parameters",
        "condition number of the identified parameters' JᵀJ",
        "iterations:",
        "wall time:",
    ] {
        assert!(md.contains(section), "report lacks {section}:\n{md}");
    }
    // m = 11 residuals, n = 2: standard errors are determined.
    assert_eq!(report["residual_count"], 11);
    assert!(
        param(&report, "surface.high_mu")["standard_error"]
            .as_f64()
            .is_some_and(|s| s > 0.0 && s < 0.1),
        "{report:#}"
    );

    // (d) The file is what `simulate --params` and `demo --params` read.
    let log = dir.path().join("road_high.mcap");
    let r = brakeval(&[
        "simulate",
        "--rig",
        "road",
        "--surface",
        "high",
        "--params",
        path_str(&out),
        "--rate",
        RATE,
        "-o",
        path_str(&log),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    let stops = metrics_json(&[&log], &[]);
    let distance = stops[0]["braking_distance_m"].as_f64().unwrap();
    // The CLI's log is the library's stop with the fitted parameters (the calibration's figures
    // are the mean over pedal-apply repeats; one stop is what `simulate` writes).
    let sc = brakeval::sim::Scenario {
        surface: brakeval::sim::Surface::High,
        rate_hz: RATE.parse().unwrap(),
        ..Default::default()
    };
    let one = brakeval::sim::simulate(&fitted, &sc).unwrap().run;
    let expected = brakeval::metrics::compute(&one, &Default::default()).unwrap()[0]
        .braking_distance_m
        .unwrap();
    assert!(
        (distance - expected).abs() < 1e-6,
        "{distance} against {expected}"
    );
    let demo_dir = dir.path().join("demo");
    let r = brakeval(&[
        "demo",
        "-o",
        path_str(&demo_dir),
        "--params",
        path_str(&out),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    let road = std::fs::read_to_string(demo_dir.join("table3_road.csv")).unwrap();
    let high: Vec<&str> = road
        .lines()
        .find(|l| l.starts_with("high,"))
        .unwrap()
        .split(',')
        .collect();
    let header: Vec<&str> = road.lines().next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "braking_distance_m")
        .unwrap();
    let demo_distance: f64 = high[col].parse().unwrap();
    // The demo logs at 1000 Hz: the same stop, sampled finer.
    assert!(
        ((demo_distance - distance) / distance).abs() < 0.01,
        "demo {demo_distance} against {distance}"
    );
    let default_distance = figures_of(&SimParams::default(), "high")["braking_distance_m"].unwrap();
    assert!(
        ((demo_distance - default_distance) / default_distance).abs() > 0.03,
        "the demo ignored --params"
    );
}

#[test]
fn calibrates_against_road_logs() {
    let dir = scratch();
    let truth_file = dir.path().join("truth.toml");
    write(&truth_file, TRUTH_TOML);
    // Two seeds of high μ (averaged), and a CSV log whose condition comes from its file name.
    let logs = [
        ("road_high_1.mcap", "high", "1"),
        ("road_high_2.mcap", "high", "2"),
        ("road_low.csv", "low", "1"),
    ];
    for (name, surface, seed) in logs {
        let path = dir.path().join(name);
        let r = brakeval(&[
            "simulate",
            "--rig",
            "road",
            "--surface",
            surface,
            "--params",
            path_str(&truth_file),
            "--seed",
            seed,
            "--rate",
            RATE,
            "-o",
            path_str(&path),
        ]);
        assert_eq!(r.status, 0, "{}", r.stderr);
    }
    let fit = dir.path().join("fit.toml");
    // The logs give the slip figures too; weighted 0 here, as the table test has none: their
    // staircase in μ leaves a local minimum near high_mu = 0.74 that a short fit can stop in.
    write(
        &fit,
        &format!("{FIT_MU}[weights]\nslip_rms_pct = 0\nslip_optimal_pct = 0\n"),
    );
    let out = dir.path().join("from_logs.toml");
    let report_file = dir.path().join("elsewhere.md");
    let mut args = vec!["calibrate", "--target"];
    let paths: Vec<String> = logs
        .iter()
        .map(|(n, _, _)| dir.path().join(n).display().to_string())
        .collect();
    args.extend(paths.iter().map(String::as_str));
    args.extend([
        "--fit",
        path_str(&fit),
        "-o",
        path_str(&out),
        "--report",
        path_str(&report_file),
        "--format",
        "json",
        "--rate",
        RATE,
    ]);
    let report = json(&brakeval(&args));
    assert!(report_file.exists() && !dir.path().join("from_logs.fit.md").exists());
    let conditions: std::collections::BTreeSet<&str> = report["figures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["condition"].as_str().unwrap())
        .collect();
    assert_eq!(conditions, ["high", "low"].into_iter().collect());
    assert!(
        report["figures"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| !r["figure"].as_str().unwrap().starts_with("slip")),
        "weight 0 is no residual"
    );
    let fitted = load(&out);
    // The high-μ braking time is the figure with the largest steps (it jumps by 10-20 % within
    // 1 % of μ, in the stop's last km/h): allowed 12 % here, and 8 % RMS over all (measured 6.8 %).
    assert_reproduces(&report, &fitted, 0.08, 0.12);
    assert!(
        (fitted.surface.high_mu - 0.70).abs() < 0.035,
        "{}",
        fitted.surface.high_mu
    );
    // Measured: 0.280 against the truth 0.31. The CSV and MCAP logs of one stop give the same
    // figures; what differs from the table test (0.309) is the objective: no split stop and no
    // low-μ ε (a CSV carries no μ), and with fewer figures the low-μ braking time's steps leave
    // a local minimum 10 % below the truth that the fit stops in.
    assert!(
        (fitted.surface.low_mu - 0.31).abs() < 0.035,
        "{}",
        fitted.surface.low_mu
    );
}

#[test]
fn a_target_out_of_reach_is_said_plainly() {
    let dir = scratch();
    // A high-μ stop in 1 m cannot be had with μ ≤ 1: the bound holds and the miss is listed.
    let (table, fit, out) = (
        dir.path().join("t.csv"),
        dir.path().join("fit.toml"),
        dir.path().join("p.toml"),
    );
    write(&table, "condition,braking_distance_m\nhigh,1.0\n");
    write(
        &fit,
        "max_iterations = 4\n[parameters]\n\"surface.high_mu\" = { min = 0.5, max = 1.0 }\n",
    );
    let r = brakeval(&[
        "calibrate",
        "--target",
        path_str(&table),
        "--fit",
        path_str(&fit),
        "-o",
        path_str(&out),
        "--rate",
        RATE,
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    assert!(
        r.stdout
            .contains("not reached (|residual| > 10 %): high braking_distance_m"),
        "{}",
        r.stdout
    );
    let md = std::fs::read_to_string(dir.path().join("p.fit.md")).unwrap();
    assert!(
        md.contains("| `surface.high_mu` |") && md.contains("| max |"),
        "{md}"
    );
    // m = n = 1: no residual variance, so no standard error.
    assert!(md.contains("not determined"), "{md}");
}

#[test]
fn bad_inputs_exit_2_naming_the_item() {
    let dir = scratch();
    let table = dir.path().join("table.csv");
    write(&table, "condition,braking_time_s\nhigh,2.5\n");
    let out = dir.path().join("p.toml");
    let calibrate_with_fit = |name: &str, text: &str| {
        let fit = dir.path().join(name);
        write(&fit, text);
        brakeval(&[
            "calibrate",
            "--target",
            path_str(&table),
            "--fit",
            path_str(&fit),
            "-o",
            path_str(&out),
        ])
    };
    let fit_cases: [(&str, &str, &[&str]); 12] = [
        (
            "unknown.toml",
            "[parameters]\n\"brake.no_such_gain\" = { min = 0, max = 1 }\n",
            &["unknown.toml", "brake.no_such_gain", "no such parameter"],
        ),
        (
            "section.toml",
            "[parameters]\n\"wheels.mu\" = { min = 0, max = 1 }\n",
            &["section.toml", "wheels.mu", "no section `wheels`"],
        ),
        (
            "bool.toml",
            "[parameters]\n\"abs.rear_select_low\" = { min = 0, max = 1 }\n",
            &["bool.toml", "abs.rear_select_low", "not a number"],
        ),
        (
            "order.toml",
            "[parameters]\n\"surface.high_mu\" = { min = 0.9, max = 0.5 }\n",
            &[
                "order.toml",
                "surface.high_mu",
                "min = 0.9 must be below max = 0.5",
            ],
        ),
        (
            "excl.toml",
            "[parameters]\n\"surface.high_mu\" = { min = 0.9, max = 1.2 }\n",
            &[
                "excl.toml",
                "surface.high_mu",
                "start value 0.78",
                "outside [0.9, 1.2]",
            ],
        ),
        (
            "nan.toml",
            "[parameters]\n\"surface.high_mu\" = { min = nan, max = 1.2 }\n",
            &["nan.toml", "surface.high_mu", "finite"],
        ),
        (
            "weight.toml",
            "[weights]\nmfdd_mps2 = inf\n",
            &["weight.toml", "[weights] mfdd_mps2", "finite"],
        ),
        (
            "figure.toml",
            "[weights]\nstopping_time = 1\n",
            &["figure.toml", "stopping_time", "not a figure"],
        ),
        (
            "key.toml",
            "max_iteration = 3\n",
            &["key.toml", "max_iteration"],
        ),
        (
            "search0.toml",
            "[search]\nevaluations = 0\n",
            &["search0.toml", "[search] evaluations = 0", "must be 1 to"],
        ),
        (
            "batch.toml",
            "[search]\nevaluations = 100\nbatch = -2\n",
            &["batch.toml", "[search] batch = -2"],
        ),
        (
            "searchkey.toml",
            "[search]\nevaluations = 100\nevaluation = 100\n",
            &["searchkey.toml", "unknown field", "evaluation"],
        ),
    ];
    for (name, text, fragments) in fit_cases {
        assert_bad(&calibrate_with_fit(name, text), fragments);
    }
    // A start file that is not a valid parameter file is named too.
    write(
        &dir.path().join("bad_start.toml"),
        "[surface]\nhigh_mu = 7\n",
    );
    assert_bad(
        &calibrate_with_fit("start.toml", "start = \"bad_start.toml\"\n"),
        &["bad_start.toml", "high_mu"],
    );

    let calibrate_table = |name: &str, text: &str| {
        let t = dir.path().join(name);
        write(&t, text);
        brakeval(&["calibrate", "--target", path_str(&t), "-o", path_str(&out)])
    };
    assert_bad(
        &calibrate_table("wet.csv", "condition,braking_time_s\nwet,2.5\n"),
        &["wet.csv", "unknown condition `wet`"],
    );
    assert_bad(
        &calibrate_table("col.csv", "condition,stopping_time_s\nhigh,2.5\n"),
        &["col.csv", "unknown column `stopping_time_s`"],
    );
    assert_bad(
        &calibrate_table(
            "empty.csv",
            "condition,braking_time_s,mfdd_mps2\nhigh,,\nlow,,\n",
        ),
        &["empty.csv", "no usable target"],
    );
    assert_bad(
        &calibrate_table("text.csv", "condition,braking_time_s\nhigh,fast\n"),
        &["text.csv", "`fast` is not a number"],
    );
    assert_bad(
        &calibrate_table("zero.csv", "condition,braking_time_s\nhigh,0\n"),
        &["zero.csv", "cannot be a target"],
    );
    // Every figure weighted 0: nothing left to fit.
    assert_bad(
        &calibrate_with_fit("zero_w.toml", "[weights]\nbraking_time_s = 0\n"),
        &["no usable target", "weight 0"],
    );
    // A log with no condition anywhere.
    let log = dir.path().join("run.csv");
    let r = brakeval(&[
        "simulate",
        "--rig",
        "road",
        "--rate",
        RATE,
        "-o",
        path_str(&log),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    assert_bad(
        &brakeval(&[
            "calibrate",
            "--target",
            path_str(&log),
            "-o",
            path_str(&out),
        ]),
        &["run.csv", "names no condition"],
    );
    // A bench log is not a road target.
    let bench = dir.path().join("bench_high.mcap");
    let r = brakeval(&[
        "simulate",
        "--rig",
        "bench",
        "--rate",
        RATE,
        "-o",
        path_str(&bench),
    ]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    assert_bad(
        &brakeval(&[
            "calibrate",
            "--target",
            path_str(&bench),
            "-o",
            path_str(&out),
        ]),
        &["bench_high.mcap", "road runs"],
    );
    // The output must be a .toml, and nothing is written on an error.
    assert_bad(
        &brakeval(&[
            "calibrate",
            "--target",
            path_str(&table),
            "-o",
            path_str(&dir.path().join("p.json")),
        ]),
        &["p.json", ".toml"],
    );
    assert!(!out.exists(), "an output was written despite the errors");
    // demo --params refuses a bad file before simulating.
    assert_bad(
        &brakeval(&[
            "demo",
            "-o",
            path_str(&dir.path().join("d")),
            "--params",
            path_str(&dir.path().join("bad_start.toml")),
        ]),
        &["bad_start.toml", "high_mu"],
    );
}

/// The demo's calibrated truck is what its committed fit file gives: the command in
/// `docs/paper_truck_fit.toml`, run again, writes the same parameters.
#[test]
fn the_committed_paper_truck_is_reproduced_by_its_fit_file() {
    let dir = tempfile::tempdir().unwrap();
    let root = repo_root();
    let out_path = dir.path().join("truck.toml");
    let out = brakeval(&[
        "calibrate",
        "--target",
        path_str(&root.join("src/analysis/paper/table3_road.csv")),
        "--fit",
        path_str(&root.join("docs/paper_truck_fit.toml")),
        "-o",
        path_str(&out_path),
        "--report",
        path_str(&dir.path().join("truck.fit.md")),
    ]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    let refitted = load(&out_path);
    assert_eq!(
        refitted,
        SimParams::paper_truck(),
        "rerun the command in docs/paper_truck_fit.toml"
    );
}
