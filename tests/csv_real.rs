//! CSV as DAQs and plot or export tools write them (docs/signals.md, "Multi-rate CSV with blank
//! cells"): one row per timestamp of any channel with blanks where a channel has no sample, quoted
//! names holding commas, semicolons and decimal commas, AiM-style metadata and units rows; and one
//! multi-rate export written by pandas (tests/fixtures/csv/make_csv_fixtures.py). Every fixture is
//! made from a stop whose figures are known in closed form.

mod common;

use std::path::{Path, PathBuf};

use brakeval::ingest::{read_run, IngestOptions, Mapping};
use common::*;

const STOP_SPEED_KMH: f64 = 0.5;

// ---------------------------------------------------------------- fixtures

/// Columns sampled together on one clock: `offset_s + k / rate_hz`, from `from_s` to `to_s`.
struct Clock<'a> {
    columns: Vec<String>,
    rate_hz: f64,
    offset_s: f64,
    from_s: f64,
    to_s: f64,
    values: Box<dyn Fn(f64) -> Vec<f64> + 'a>,
}

/// A multi-rate export: the header (time first) and one row per timestamp of any clock, with a
/// cell only for the columns of the clock that sampled there.
struct Export {
    header: Vec<String>,
    rows: Vec<(f64, Vec<Option<f64>>)>,
}

fn export(clocks: &[Clock]) -> Export {
    let mut header = vec!["time_s".to_string()];
    let mut first_column = Vec::new();
    for c in clocks {
        first_column.push(header.len() - 1);
        header.extend(c.columns.iter().cloned());
    }
    let width = header.len() - 1;
    let mut rows: Vec<(f64, Vec<Option<f64>>)> = Vec::new();
    for (i, c) in clocks.iter().enumerate() {
        let mut k = (((c.from_s - c.offset_s) * c.rate_hz).ceil().max(0.0)) as usize;
        loop {
            let t = c.offset_s + k as f64 / c.rate_hz;
            if t > c.to_s {
                break;
            }
            let mut cells = vec![None; width];
            for (j, v) in (c.values)(t).into_iter().enumerate() {
                cells[first_column[i] + j] = Some(v);
            }
            rows.push((t, cells));
            k += 1;
        }
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(
        rows.windows(2).all(|w| w[0].0 < w[1].0),
        "the clocks must not share a timestamp"
    );
    Export { header, rows }
}

/// How an export is written out.
struct Style<'a> {
    delimiter: char,
    decimal_comma: bool,
    /// Quote every cell (AiM does).
    quote_all: bool,
    line_end: &'a str,
    /// Lines before the header, written as they are.
    preamble: &'a [&'a str],
    /// Header names to write instead of the canonical ones (already quoted where needed).
    header: Option<&'a [&'a str]>,
    /// A units row after the header, and blank lines after it.
    units: Option<&'a [&'a str]>,
    blank_lines_before_data: usize,
    bom: bool,
}

impl Default for Style<'_> {
    fn default() -> Self {
        Style {
            delimiter: ',',
            decimal_comma: false,
            quote_all: false,
            line_end: "\n",
            preamble: &[],
            header: None,
            units: None,
            blank_lines_before_data: 0,
            bom: false,
        }
    }
}

fn render(e: &Export, style: &Style) -> String {
    let number = |v: f64| {
        let text = format!("{v}");
        let text = if style.decimal_comma {
            text.replace('.', ",")
        } else {
            text
        };
        if style.quote_all {
            format!("\"{text}\"")
        } else {
            text
        }
    };
    let d = style.delimiter.to_string();
    let mut out = String::new();
    if style.bom {
        out.push('\u{feff}');
    }
    for line in style.preamble {
        out.push_str(line);
        out.push_str(style.line_end);
    }
    let header: Vec<String> = match style.header {
        Some(h) => h.iter().map(|s| s.to_string()).collect(),
        None => e.header.clone(),
    };
    out.push_str(&header.join(&d));
    out.push_str(style.line_end);
    if let Some(units) = style.units {
        out.push_str(&units.join(&d));
        out.push_str(style.line_end);
    }
    for _ in 0..style.blank_lines_before_data {
        out.push_str(style.line_end);
    }
    for (t, cells) in &e.rows {
        let mut line = vec![number(*t)];
        line.extend(cells.iter().map(|c| c.map_or(String::new(), number)));
        out.push_str(&line.join(&d));
        out.push_str(style.line_end);
    }
    out
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn the_stop() -> Profile {
    // Onset between samples of every clock.
    Profile::new(50.0, 1.23456, 6.0)
}

/// Wheel speed as `LogSpec` makes it: the vehicle speed less the wheel's slip trace while braking.
fn wheel_speed(p: &Profile, slip: &SlipTrace, t: f64) -> f64 {
    let v = p.speed(t);
    let slipping = t >= p.t0_s && t < p.t_standstill() && v > 0.5;
    v * (1.0
        - if slipping {
            slip.at(t, p.t0_s + p.delay_s)
        } else {
            0.0
        } / 100.0)
}

/// Pedal force as `LogSpec` makes it (threshold 50 N crossed exactly at t0), released 0.5 s
/// after standstill.
fn pedal_force(p: &Profile, t: f64) -> f64 {
    if t < p.t_standstill() + 0.5 {
        p.pedal_force(t, 50.0)
    } else {
        0.0
    }
}

const WHEELS: [&str; 4] = ["fl", "fr", "rl", "rr"];

/// The plot-tool export of the task: speed at 50 Hz, pedal force at 200 Hz, the four wheel
/// speeds at 100 Hz, on clocks offset from each other, so that every row holds one clock's cells.
/// `wheels_from_to`: the span the wheel speeds were logged (a channel that starts late or ends
/// early).
fn plot_tool_export(wheels_from_to: (f64, f64)) -> Export {
    let p = the_stop();
    let end = p.t_standstill() + 1.0;
    export(&[
        Clock {
            columns: vec!["vehicle_speed_kmh".into()],
            rate_hz: 50.0,
            offset_s: 0.0031,
            from_s: 0.0,
            to_s: end,
            values: Box::new(move |t| vec![p.speed(t) * 3.6]),
        },
        Clock {
            columns: vec!["pedal_force_n".into()],
            rate_hz: 200.0,
            offset_s: 0.0007,
            from_s: 0.0,
            to_s: end,
            values: Box::new(move |t| vec![pedal_force(&p, t)]),
        },
        Clock {
            columns: WHEELS
                .iter()
                .map(|w| format!("wheel_speed_{w}_kmh"))
                .collect(),
            rate_hz: 100.0,
            offset_s: 0.0013,
            from_s: wheels_from_to.0,
            to_s: wheels_from_to.1.min(end),
            values: Box::new(move |t| SLIPS.iter().map(|s| wheel_speed(&p, s, t) * 3.6).collect()),
        },
    ])
}

fn full_span() -> (f64, f64) {
    (0.0, f64::INFINITY)
}

// ---------------------------------------------------------------- checks

/// The tolerances tests/accuracy.rs holds its coarsest rate (100 Hz) to: docs/targets.md ("Metric
/// accuracy"), distance within 1 cm, time within 1 ms, MFDD within 0.5 %; coordination time within
/// 2 ms, peak deceleration within 1 %; slip RMS within 0.1 and the 10–20 % share within 1 point.
const COORDINATION_S: f64 = 0.002;
const DISTANCE_M: f64 = 0.01;
const TIME_S: f64 = 0.001;
const REL: f64 = 0.005;
const SLIP_RMS_PCT: f64 = 0.1;
const SLIP_SHARE_PCT: f64 = 1.0;

fn check_figures(stop: &serde_json::Value, p: &Profile, what: &str) {
    let close = |key: &str, want: f64, abs: f64| {
        let got = num(stop, key);
        assert!(
            (got - want).abs() <= abs,
            "{what}: {key} = {got}, closed form {want}, |error| {:.3e} > {abs:e}",
            (got - want).abs()
        );
    };
    assert_eq!(stop["onset"], "pedal_force", "{what}");
    close("t0_s", p.t0_s, 1e-9);
    close("v0_kmh", p.v0_mps * 3.6, 0.05);
    close("braking_time_s", p.braking_time_s(STOP_SPEED_KMH), TIME_S);
    close(
        "braking_distance_m",
        p.braking_distance_m(STOP_SPEED_KMH),
        DISTANCE_M,
    );
    close("mfdd_mps2", p.mfdd_mps2(), REL * p.mfdd_mps2());
    close("z_al", p.z_al(), REL * p.z_al());
    let mean = p.v0_mps / p.braking_time_s(STOP_SPEED_KMH);
    close("mean_decel_mps2", mean, REL * mean);
    close(
        "coordination_time_s",
        p.coordination_time_s(),
        COORDINATION_S,
    );
    close("peak_decel_mps2", p.decel_mps2, 0.01 * p.decel_mps2);
}

/// Slip RMS against the closed form. The 10–20 % share is measured on the 50 Hz time base, where
/// the 5–8 Hz slip traces are 6 to 10 samples a cycle and straight lines between samples cut
/// their peaks (up to 5 points off the closed form, whatever the reader): it is held against the
/// same stop logged densely at the time base's instants, which has that sampling and no other.
fn check_slip(
    stop: &serde_json::Value,
    p: &Profile,
    slips: &[SlipTrace; 4],
    base: &[f64],
    dir: &Path,
    what: &str,
) {
    let (a, b) = p.window_40_20();
    let t_b = p.t0_s + p.delay_s;
    let dense = one_stop(&dense_at(base, p, slips, dir), &[]);
    for (i, wheel) in WHEELS.iter().enumerate() {
        let figures = &stop["wheels"][wheel];
        let rms = figures["slip_rms_pct"]
            .as_f64()
            .unwrap_or_else(|| panic!("{what}: no slip for {wheel}: {}", stop["notes"]));
        let share = figures["slip_optimal_pct"].as_f64().unwrap();
        let want_rms = slips[i].rms_pct(a, b, t_b);
        let want_share = dense["wheels"][wheel]["slip_optimal_pct"].as_f64().unwrap();
        assert!(
            (rms - want_rms).abs() < SLIP_RMS_PCT,
            "{what} {wheel}: RMS {rms} vs {want_rms}"
        );
        assert!(
            (share - want_share).abs() < SLIP_SHARE_PCT,
            "{what} {wheel}: share {share} vs {want_share} logged densely"
        );
    }
}

/// The time base a log is read onto.
fn time_base(log: &Path, map: Option<&Path>) -> Vec<f64> {
    let mapping = map.map(|m| Mapping::load(m).unwrap());
    read_run(
        log,
        &IngestOptions {
            mapping,
            ..Default::default()
        },
    )
    .unwrap()
    .time_s
}

/// The stop of `p` with slip traces `slips`, every channel sampled at the instants `base`, as a
/// canonical dense CSV in `dir`.
fn dense_at(base: &[f64], p: &Profile, slips: &[SlipTrace; 4], dir: &Path) -> PathBuf {
    let mut text = String::from("time_s,vehicle_speed_mps,pedal_force_n,wheel_speed_fl_mps,wheel_speed_fr_mps,wheel_speed_rl_mps,wheel_speed_rr_mps\n");
    for &t in base {
        let wheels: Vec<String> = slips
            .iter()
            .map(|s| wheel_speed(p, s, t).to_string())
            .collect();
        text += &format!(
            "{t},{},{},{}\n",
            p.speed(t),
            pedal_force(p, t),
            wheels.join(",")
        );
    }
    write(dir, "dense_at_the_time_base.csv", &text)
}

fn one_stop(path: &Path, extra: &[&str]) -> serde_json::Value {
    let stops = metrics_json(&[path], extra);
    assert_eq!(stops.len(), 1, "{}: {stops:?}", path.display());
    stops.into_iter().next().unwrap()
}

/// The figures brakeval reports for a stop, for comparing two readings of one log.
fn figures(stop: &serde_json::Value) -> Vec<(String, serde_json::Value)> {
    let keys = [
        "t0_s",
        "v0_kmh",
        "braking_time_s",
        "braking_distance_m",
        "mfdd_mps2",
        "z_al",
        "peak_decel_mps2",
        "coordination_time_s",
    ];
    let mut out: Vec<(String, serde_json::Value)> = keys
        .iter()
        .map(|k| (k.to_string(), stop[k].clone()))
        .collect();
    for w in WHEELS {
        out.push((
            format!("slip_rms_pct {w}"),
            stop["wheels"][w]["slip_rms_pct"].clone(),
        ));
    }
    out
}

// ---------------------------------------------------------------- multi-rate

/// The plot-tool export (rows interleaved, blank where a channel has no sample) reads with the
/// closed-form figures, on the 50 Hz time base of the vehicle speed. Before, it failed with "a gap
/// of … s of blank or NaN samples".
#[test]
fn plot_tool_multi_rate_export_gives_the_closed_form_figures() {
    let dir = scratch();
    let e = plot_tool_export(full_span());
    // Every row holds the cells of one clock only.
    assert!(e
        .rows
        .iter()
        .all(|(_, cells)| cells.iter().filter(|c| c.is_some()).count() <= 4));
    let path = write(
        dir.path(),
        "plot_export.csv",
        &render(&e, &Style::default()),
    );
    let stop = one_stop(&path, &[]);
    let p = the_stop();
    check_figures(&stop, &p, "plot-tool export");
    check_slip(
        &stop,
        &p,
        &SLIPS,
        &time_base(&path, None),
        dir.path(),
        "plot-tool export",
    );
    let note = stop["notes"]["ingest"].as_str().unwrap_or_default();
    assert!(
        note.contains("multi-rate CSV") && note.contains("samples of vehicle_speed_kmh"),
        "{note}"
    );
    assert!(
        note.contains("pedal_force_n (") && note.contains("wheel_speed_rl_kmh ("),
        "{note}"
    );

    // The time base is the speed's own 50 Hz clock.
    let run = read_run(&path, &IngestOptions::default()).unwrap();
    let speed_rows = e.rows.iter().filter(|(_, c)| c[0].is_some()).count();
    assert_eq!(run.time_s.len(), speed_rows);
    assert!((run.sample_period_s() - 0.02).abs() < 1e-9);
    assert!((run.time_s[0] - 0.0031).abs() < 1e-12);
}

/// Wheel speeds logged from 0.6 s (before the stop) to 0.3 s after standstill, in a log that runs
/// on for 1 s: not an error, a note for each end, and the same figures (the window 40→20 km/h is
/// inside their span).
#[test]
fn a_channel_that_starts_late_or_ends_early_is_not_an_error() {
    let dir = scratch();
    let p = the_stop();
    let e = plot_tool_export((0.6, p.t_standstill() + 0.3));
    let path = write(
        dir.path(),
        "late_wheels.csv",
        &render(&e, &Style::default()),
    );
    let stop = one_stop(&path, &[]);
    check_figures(&stop, &p, "late wheels");
    check_slip(
        &stop,
        &p,
        &SLIPS,
        &time_base(&path, None),
        dir.path(),
        "late wheels",
    );
    let note = stop["notes"]["ingest"].as_str().unwrap_or_default();
    for w in WHEELS {
        assert!(
            note.contains(&format!("wheel_speed_{w}_mps: "))
                && note.contains("held from the nearest sample at the log's ends"),
            "{note}"
        );
    }
    // Recorded as gaps of the wheels, before 0.6 s and after standstill + 0.3 s: outside the window.
    let run = read_run(&path, &IngestOptions::default()).unwrap();
    for w in brakeval::run::Wheel::ALL {
        let gaps: Vec<_> = run
            .gaps
            .iter()
            .filter(|g| g.signal == Some(brakeval::run::Signal::WheelSpeed(w)))
            .collect();
        assert_eq!(gaps.len(), 2, "{w}: {gaps:?}");
        assert!(
            gaps[0].from_s < 0.01 && (gaps[0].to_s - 0.6).abs() < 0.011,
            "{gaps:?}"
        );
    }
}

/// A hole of 0.5 s in the wheel speeds' own samples, inside the stop, is not bridged by a straight
/// line unnoticed: it is a gap of the channel, which voids the slip figures of those wheels.
#[test]
fn a_long_hole_in_a_channel_is_not_interpolated_across() {
    let dir = scratch();
    let mut e = plot_tool_export(full_span());
    e.rows
        .retain(|(t, cells)| !(cells[2].is_some() && *t > 1.6 && *t < 2.1));
    let path = write(dir.path(), "hole.csv", &render(&e, &Style::default()));
    let stop = one_stop(&path, &[]);
    check_figures(&stop, &the_stop(), "wheel hole");
    assert!(stop["wheels"]["fl"].is_null(), "{}", stop["wheels"]);
    let note = why(&stop, "wheels.fl");
    assert!(
        note.contains("wheel_speed_fl_mps") && note.contains("40→20 km/h"),
        "{note}"
    );
}

/// A gap in the reference speed's own samples is a gap in the time base: it voids the stop's speed
/// figures, with the reason.
#[test]
fn a_long_hole_in_the_reference_speed_names_its_rows() {
    let dir = scratch();
    let mut e = plot_tool_export(full_span());
    e.rows
        .retain(|(t, cells)| !(cells[0].is_some() && *t > 1.6 && *t < 2.1));
    let path = write(dir.path(), "speed_hole.csv", &render(&e, &Style::default()));
    // The plain rule, without bounding the gap by the braking around it (tests/gappy_reference.rs).
    let stop = one_stop(&path, &["--max-gap-error", "0"]);
    for key in ["braking_time_s", "braking_distance_m", "mfdd_mps2"] {
        assert!(stop[key].is_null(), "{key} = {}", stop[key]);
        let note = why(&stop, key);
        assert!(
            note.contains("reference speed") && note.contains("0.520 s"),
            "{key}: {note}"
        );
    }
}

/// A dense CSV (no blank cell) reads as before: every row is on the time base, no note about
/// rates.
#[test]
fn a_dense_csv_has_every_row_on_the_time_base() {
    let dir = scratch();
    let run = LogSpec::road(vec![the_stop()], 100.0).run();
    let path = write_csv(&run, dir.path(), "dense.csv");
    let read = read_run(&path, &IngestOptions::default()).unwrap();
    assert_eq!(read.time_s, run.time_s);
    assert_eq!(
        read.get(brakeval::run::Signal::VehicleSpeed),
        run.get(brakeval::run::Signal::VehicleSpeed)
    );
    assert!(
        !read.ingest_notes.iter().any(|n| n.contains("multi-rate")),
        "{:?}",
        read.ingest_notes
    );
}

// ---------------------------------------------------------------- layout options

/// The mapping file of the hand-named exports below: names only, units from the names' own
/// spelling in `unit`, or from a units row.
fn mapping_text(names: [&str; 7], with_units: bool, csv: &str) -> String {
    let unit = |u: &str| {
        if with_units {
            format!("unit = \"{u}\"\n")
        } else {
            String::new()
        }
    };
    let mut text = format!(
        "[run]\nsource = \"road\"\n\n{csv}\n[time]\ncolumn = {:?}\n\n",
        names[0]
    );
    text += &format!(
        "[signals.vehicle_speed_mps]\ncolumn = {:?}\n{}\n",
        names[1],
        unit("km/h")
    );
    text += &format!("[signals.pedal_force_n]\ncolumn = {:?}\n\n", names[2]);
    for (i, w) in WHEELS.iter().enumerate() {
        text += &format!(
            "[signals.wheel_speed_{w}_mps]\ncolumn = {:?}\n{}\n",
            names[3 + i],
            unit("km/h")
        );
    }
    text
}

/// A header with quoted names holding commas and escaped quotes, after a byte-order mark, with
/// CRLF line ends, mapped by a mapping file: the same figures as the canonical export.
#[test]
fn quoted_names_with_commas_and_escaped_quotes_are_mapped() {
    let dir = scratch();
    let e = plot_tool_export(full_span());
    let reference = one_stop(
        &write(dir.path(), "canonical.csv", &render(&e, &Style::default())),
        &[],
    );
    let header = [
        "\"Time, s\"",
        "\"Speed, km/h\"",
        "\"Pedal \"\"F\"\", N\"",
        "\"Wheel FL, km/h\"",
        "\"Wheel FR, km/h\"",
        "\"Wheel RL, km/h\"",
        "\"Wheel RR, km/h\"",
    ];
    let style = Style {
        header: Some(&header),
        line_end: "\r\n",
        bom: true,
        ..Style::default()
    };
    let path = write(dir.path(), "quoted.csv", &render(&e, &style));
    let names = [
        "Time, s",
        "Speed, km/h",
        "Pedal \"F\", N",
        "Wheel FL, km/h",
        "Wheel FR, km/h",
        "Wheel RL, km/h",
        "Wheel RR, km/h",
    ];
    let map = write(dir.path(), "quoted.toml", &mapping_text(names, true, ""));
    let stop = one_stop(&path, &["--map", path_str(&map)]);
    assert_eq!(figures(&stop), figures(&reference));
    check_figures(&stop, &the_stop(), "quoted header");
}

/// Semicolons between cells and decimal commas (a German or French DAQ), named by `[csv]`: the
/// same figures as the canonical export.
#[test]
fn semicolons_and_decimal_commas() {
    let dir = scratch();
    let e = plot_tool_export(full_span());
    let reference = one_stop(
        &write(dir.path(), "canonical.csv", &render(&e, &Style::default())),
        &[],
    );
    let style = Style {
        delimiter: ';',
        decimal_comma: true,
        ..Style::default()
    };
    let text = render(&e, &style);
    assert!(text.contains(";13,8"), "decimal commas are written");
    let path = write(dir.path(), "semicolon.csv", &text);
    let map = write(
        dir.path(),
        "de.toml",
        "[csv]\ndelimiter = \";\"\ndecimal_comma = true\n",
    );
    let stop = one_stop(&path, &["--map", path_str(&map)]);
    assert_eq!(figures(&stop), figures(&reference));
    // Tabs and pipes are delimiters too.
    for (delimiter, spelling) in [('\t', "\\t"), ('|', "|")] {
        let path = write(
            dir.path(),
            "other.csv",
            &render(
                &e,
                &Style {
                    delimiter,
                    ..Style::default()
                },
            ),
        );
        let map = write(
            dir.path(),
            "other.toml",
            &format!("[csv]\ndelimiter = \"{spelling}\"\n"),
        );
        assert_eq!(
            figures(&one_stop(&path, &["--map", path_str(&map)])),
            figures(&reference),
            "{spelling:?}"
        );
    }
}

/// An AiM-style export: quoted metadata lines, a blank line, the header, a units row, a blank
/// line, every cell quoted. The block is found without `header_line`, kept as the run's tags, and
/// the mapped columns take their units from the units row.
#[test]
fn aim_style_export_with_metadata_and_units_row() {
    let dir = scratch();
    let e = plot_tool_export(full_span());
    let reference = one_stop(
        &write(dir.path(), "canonical.csv", &render(&e, &Style::default())),
        &[],
    );
    let preamble = [
        "\"Format\",\"AiM CSV File\"",
        "\"Session\",\"Brake test 3\"",
        "\"Vehicle\",\"Test truck\"",
        "\"Date\",\"Monday, March 3, 2025\"",
        "\"Sample Rate\",\"200\"",
        "\"Beacon Markers\",\"12.345\",\"45.678\"",
        "",
    ];
    let header = [
        "\"Time\"",
        "\"GPS Speed\"",
        "\"Pedal Force\"",
        "\"WheelSpd FL\"",
        "\"WheelSpd FR\"",
        "\"WheelSpd RL\"",
        "\"WheelSpd RR\"",
    ];
    let units = [
        "\"s\"", "\"km/h\"", "\"N\"", "\"km/h\"", "\"km/h\"", "\"km/h\"", "\"km/h\"",
    ];
    let style = Style {
        quote_all: true,
        preamble: &preamble,
        header: Some(&header),
        units: Some(&units),
        blank_lines_before_data: 1,
        line_end: "\r\n",
        ..Style::default()
    };
    let path = write(dir.path(), "aim.csv", &render(&e, &style));
    let names = [
        "Time",
        "GPS Speed",
        "Pedal Force",
        "WheelSpd FL",
        "WheelSpd FR",
        "WheelSpd RL",
        "WheelSpd RR",
    ];
    let map = write(dir.path(), "aim.toml", &mapping_text(names, false, ""));
    let stop = one_stop(&path, &["--map", path_str(&map)]);
    assert_eq!(figures(&stop), figures(&reference));

    let mapping = Mapping::load(&map).unwrap();
    let run = read_run(
        &path,
        &IngestOptions {
            mapping: Some(mapping.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(
        run.meta.tags.get("Format").map(String::as_str),
        Some("AiM CSV File")
    );
    assert_eq!(
        run.meta.tags.get("Vehicle").map(String::as_str),
        Some("Test truck")
    );
    assert_eq!(
        run.meta.tags.get("Beacon Markers").map(String::as_str),
        Some("12.345, 45.678")
    );

    // The same units given in the mapping file too: they agree, the same figures.
    let both = write(dir.path(), "aim_units.toml", &mapping_text(names, true, ""));
    assert_eq!(
        figures(&one_stop(&path, &["--map", path_str(&both)])),
        figures(&reference)
    );
}

/// `header_line` for an export with metadata lines that no rule could tell from a header; the
/// units row is named explicitly, and its units apply (the time in ms).
#[test]
fn header_line_and_units_row_given_in_the_mapping() {
    let dir = scratch();
    let e = plot_tool_export(full_span());
    let reference = one_stop(
        &write(dir.path(), "canonical.csv", &render(&e, &Style::default())),
        &[],
    );
    let mut in_ms = Export {
        header: e.header.clone(),
        rows: e
            .rows
            .iter()
            .map(|(t, c)| (t * 1000.0, c.clone()))
            .collect(),
    };
    in_ms.header[0] = "t".into();
    let preamble = [
        "DAQ export v2, channels 1-7, 3 groups",
        "operator;A. N. Other",
    ];
    let header = ["t", "v", "F", "n1", "n2", "n3", "n4"];
    let units = [
        "[ms]", "[km/h]", "[N]", "[km/h]", "[km/h]", "[km/h]", "[km/h]",
    ];
    let style = Style {
        preamble: &preamble,
        header: Some(&header),
        units: Some(&units),
        ..Style::default()
    };
    let path = write(dir.path(), "daq.csv", &render(&in_ms, &style));
    let map = write(
        dir.path(),
        "daq.toml",
        &mapping_text(header, false, "[csv]\nheader_line = 3\nunits_row = true\n"),
    );
    let stop = one_stop(&path, &["--map", path_str(&map)]);
    for ((k, a), (_, b)) in figures(&stop).iter().zip(figures(&reference)) {
        let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
        assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{k}: {a} vs {b}");
    }
}

// ---------------------------------------------------------------- written by pandas

/// Multi-rate exports written by pandas (tests/fixtures/csv/make_csv_fixtures.py), NaN written as
/// blank cells: one comma-separated with canonical names, one with semicolons, decimal commas and
/// DAQ names read through a mapping file. The expected answers are the script's own, checked here
/// against the closed forms of tests/common.
#[test]
fn pandas_written_multi_rate_exports_read_with_the_expected_answers() {
    let root = repo_root().join("tests/fixtures/csv");
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("pandas_expected.json")).unwrap())
            .unwrap();
    let f = |k: &str| {
        truth[k]
            .as_f64()
            .unwrap_or_else(|| panic!("{k} in pandas_expected.json"))
    };
    let p = Profile {
        v0_mps: f("v0_mps"),
        t0_s: f("t0_s"),
        delay_s: f("delay_s"),
        ramp_s: f("ramp_s"),
        decel_mps2: f("decel_mps2"),
    };
    let expected = &truth["expected"];
    let e = |k: &str| {
        expected[k]
            .as_f64()
            .unwrap_or_else(|| panic!("expected.{k} in pandas_expected.json"))
    };
    // The script's answers are the closed forms.
    assert!((e("braking_time_s") - p.braking_time_s(STOP_SPEED_KMH)).abs() < 1e-9);
    assert!((e("braking_distance_m") - p.braking_distance_m(STOP_SPEED_KMH)).abs() < 1e-9);
    assert!((e("mfdd_mps2") - p.mfdd_mps2()).abs() < 1e-12);
    assert!((e("z_al") - p.z_al()).abs() < 1e-12);
    let slips: [SlipTrace; 4] = std::array::from_fn(|i| {
        let s = &truth["slip"][WHEELS[i]];
        SlipTrace {
            mean_pct: s["mean_pct"].as_f64().unwrap(),
            amp_pct: s["amp_pct"].as_f64().unwrap(),
            freq_hz: s["freq_hz"].as_f64().unwrap(),
        }
    });
    let (a, b) = p.window_40_20();
    for (i, w) in WHEELS.iter().enumerate() {
        let want = expected["slip_rms_pct"][w].as_f64().unwrap();
        assert!(
            (want - slips[i].rms_pct(a, b, p.t0_s + p.delay_s)).abs() < 1e-9,
            "{w}"
        );
    }

    let comma = root.join("pandas_multirate.csv");
    let semicolon = root.join("pandas_semicolon.csv");
    let map = root.join("pandas_semicolon.toml");
    let from_comma = one_stop(&comma, &[]);
    let from_semicolon = one_stop(&semicolon, &["--map", path_str(&map)]);
    let dir = scratch();
    for (stop, base, what) in [
        (&from_comma, time_base(&comma, None), "pandas, comma"),
        (
            &from_semicolon,
            time_base(&semicolon, Some(&map)),
            "pandas, semicolon",
        ),
    ] {
        assert!(
            (num(stop, "braking_time_s") - e("braking_time_s")).abs() <= TIME_S,
            "{what}: {}",
            stop["braking_time_s"]
        );
        assert!(
            (num(stop, "braking_distance_m") - e("braking_distance_m")).abs() <= DISTANCE_M,
            "{what}: {}",
            stop["braking_distance_m"]
        );
        assert!(
            (num(stop, "mfdd_mps2") - e("mfdd_mps2")).abs() <= REL * e("mfdd_mps2"),
            "{what}: {}",
            stop["mfdd_mps2"]
        );
        assert!(
            (num(stop, "z_al") - e("z_al")).abs() <= REL * e("z_al"),
            "{what}: {}",
            stop["z_al"]
        );
        check_figures(stop, &p, what);
        check_slip(stop, &p, &slips, &base, dir.path(), what);
    }
    // The two files hold the same numbers.
    assert_eq!(figures(&from_comma), figures(&from_semicolon));
}

// ---------------------------------------------------------------- bad input

/// A header whose quote is not closed: exit 2 naming the row and the column it opens.
#[test]
fn unterminated_quote_in_the_header() {
    let dir = scratch();
    let path = write(
        dir.path(),
        "open_quote.csv",
        "time_s,\"Speed, km/h,brake_trigger\n0,1,0\n0.01,1,0\n",
    );
    assert_bad(
        &metrics(&[&path], &[]),
        &[path_str(&path), "row 1, column 2", "quote", "not closed"],
    );
}

/// A semicolon file read with the default delimiter: one column found, and the message says so
/// and names `[csv] delimiter`.
#[test]
fn a_delimiter_that_does_not_match() {
    let dir = scratch();
    let e = plot_tool_export(full_span());
    let path = write(
        dir.path(),
        "semicolon.csv",
        &render(
            &e,
            &Style {
                delimiter: ';',
                decimal_comma: true,
                ..Style::default()
            },
        ),
    );
    let out = metrics(&[&path], &[]);
    assert_bad(
        &out,
        &[
            path_str(&path),
            "row 1, column 1",
            "one column",
            "[csv] delimiter = \";\"",
            "--map",
        ],
    );
    // And a comma file read with `delimiter = ";"`.
    let comma = write(dir.path(), "comma.csv", &render(&e, &Style::default()));
    let map = write(dir.path(), "semi.toml", "[csv]\ndelimiter = \";\"\n");
    assert_bad(
        &metrics(&[&comma], &["--map", path_str(&map)]),
        &[path_str(&comma), "row 1, column 1", "delimiter = \",\""],
    );
}

/// A units row with a unit brakeval does not know, for a used column: exit 2 naming the row, the
/// column and the unit.
#[test]
fn units_row_with_an_unknown_unit() {
    let dir = scratch();
    let e = plot_tool_export(full_span());
    let header = ["Time", "Speed", "Pedal", "FL", "FR", "RL", "RR"];
    let units = ["s", "furlong/h", "N", "km/h", "km/h", "km/h", "km/h"];
    let path = write(
        dir.path(),
        "furlong.csv",
        &render(
            &e,
            &Style {
                header: Some(&header),
                units: Some(&units),
                ..Style::default()
            },
        ),
    );
    let map = write(dir.path(), "m.toml", &mapping_text(header, false, ""));
    assert_bad(
        &metrics(&[&path], &["--map", path_str(&map)]),
        &[
            path_str(&path),
            "row 2, column Speed",
            "`furlong/h`",
            "km/h",
        ],
    );
}

/// The mapping file and the units row disagree on a unit: exit 2 naming both.
#[test]
fn units_row_contradicting_the_mapping_file() {
    let dir = scratch();
    let e = plot_tool_export(full_span());
    let header = ["Time", "Speed", "Pedal", "FL", "FR", "RL", "RR"];
    let units = ["s", "m/s", "N", "km/h", "km/h", "km/h", "km/h"];
    let path = write(
        dir.path(),
        "conflict.csv",
        &render(
            &e,
            &Style {
                header: Some(&header),
                units: Some(&units),
                ..Style::default()
            },
        ),
    );
    let map = write(dir.path(), "m.toml", &mapping_text(header, true, ""));
    assert_bad(
        &metrics(&[&path], &["--map", path_str(&map)]),
        &[
            path_str(&path),
            "column Speed",
            path_str(&map),
            "row 2",
            "`m/s`",
        ],
    );
}

/// `1.234,5` (a thousands point and a decimal comma) in a semicolon file read without
/// `decimal_comma`: exit 2 naming the row, the column and the cell.
#[test]
fn a_number_with_a_thousands_separator() {
    let dir = scratch();
    let e = plot_tool_export(full_span());
    let mut text = render(
        &e,
        &Style {
            delimiter: ';',
            ..Style::default()
        },
    );
    // The first row from row 41 on with a pedal force gets a thousands separator in it.
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let at = (40..lines.len())
        .find(|&i| !lines[i].split(';').nth(2).unwrap().is_empty())
        .unwrap();
    let row = at + 1;
    let mut cells: Vec<String> = lines[at].split(';').map(String::from).collect();
    cells[2] = "1.234,5".into();
    lines[at] = cells.join(";");
    text = lines.join("\n") + "\n";
    let path = write(dir.path(), "thousands.csv", &text);
    let map = write(dir.path(), "semi.toml", "[csv]\ndelimiter = \";\"\n");
    let out = metrics(&[&path], &["--map", path_str(&map)]);
    assert_bad(
        &out,
        &[
            path_str(&path),
            &format!("row {row}, column pedal_force_n"),
            "`1.234,5` is not a number",
            "thousands separator",
        ],
    );
    // Decimal commas without `decimal_comma = true`: the hint names it.
    let path = write(
        dir.path(),
        "decimal_comma.csv",
        &render(
            &e,
            &Style {
                delimiter: ';',
                decimal_comma: true,
                ..Style::default()
            },
        ),
    );
    assert_bad(
        &metrics(&[&path], &["--map", path_str(&map)]),
        &[
            path_str(&path),
            "row 2, column time_s",
            "decimal_comma = true",
        ],
    );
}

/// Layout options the mapping file cannot hold: exit 2 naming the mapping file.
#[test]
fn bad_csv_sections_in_the_mapping_file() {
    let dir = scratch();
    let log = write(
        dir.path(),
        "log.csv",
        &render(&plot_tool_export(full_span()), &Style::default()),
    );
    for (text, needle) in [
        ("[csv]\ndelimiter = \",;\"\n", "is not one of"),
        (
            "[csv]\ndecimal_comma = true\n",
            "needs a delimiter other than",
        ),
        ("[csv]\nheader_line = 0\n", "counted from 1"),
        ("[csv]\nquote = \"'\"\n", "not a valid mapping file"),
    ] {
        let map = write(dir.path(), "bad.toml", text);
        assert_bad(
            &metrics(&[&log], &["--map", path_str(&map)]),
            &[path_str(&map), needle],
        );
    }
}
