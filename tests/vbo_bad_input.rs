//! Bad VBOX input through the CLI: every case exits with status 2, never panics, and names the
//! file, the row (its line) and the byte offset, and what is wrong.

mod common;

use std::path::{Path, PathBuf};

use common::{assert_bad, brakeval, metrics, path_str, scratch};

/// A small valid log: a stop from 36 km/h at 5 m/s² at 10 Hz, then rest.
fn good_text() -> String {
    let mut text = String::from("File created on 23/12/2026 @ 12:00:00\n\n[header]\nsatellites\ntime\nvelocity kmh\nBrake_Pressure\n\n[channel units]\nbar\n\n[column names]\nsats time velocity Brake_Pressure\n\n[data]\n");
    for i in 0..60 {
        let t = i as f64 * 0.1;
        let v = (10.0 - 5.0 * (t - 1.0).max(0.0)).max(0.0) * 3.6;
        let p = if t >= 1.0 && v > 0.0 { 40.0 } else { 0.0 };
        let s = 12.0 * 3600.0 + t;
        let (h, m, sec) = (
            (s / 3600.0).floor(),
            ((s % 3600.0) / 60.0).floor(),
            s % 60.0,
        );
        text.push_str(&format!("011 {h:02}{m:02}{sec:06.3} {v:07.3} {p:+.6E}\n"));
    }
    text
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Line number and byte offset of the first line of `text` that starts with `prefix`.
fn line_of(text: &str, prefix: &str) -> (usize, usize) {
    let mut offset = 0;
    for (i, line) in text.split_inclusive('\n').enumerate() {
        if line.starts_with(prefix) {
            return (i + 1, offset);
        }
        offset += line.len();
    }
    panic!("no line starts with {prefix:?}");
}

fn map(dir: &Path) -> PathBuf {
    write(
        dir,
        "map.toml",
        "[signals.brake_pressure_fl_pa]\ncolumn = \"Brake_Pressure\"\n",
    )
}

#[test]
fn the_good_log_is_read() {
    let dir = scratch();
    let log = write(dir.path(), "good.vbo", &good_text());
    let out = metrics(
        &[&log],
        &["--map", path_str(&map(dir.path())), "--format", "json"],
    );
    assert_eq!(out.status, 0, "{}", out.stderr);
    let doc: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let mfdd = doc["stops"][0]["mfdd_mps2"].as_f64().unwrap();
    assert!((mfdd - 5.0).abs() < 0.05, "{mfdd}");
}

#[test]
fn a_row_with_the_wrong_number_of_fields_is_named_by_line_and_offset() {
    let dir = scratch();
    let text = good_text().replace("011 120001.500 ", "011 120001.500 1.0 ");
    let (line, offset) = line_of(&text, "011 120001.500");
    let log = write(dir.path(), "fields.vbo", &text);
    let out = metrics(&[&log], &[]);
    assert_bad(
        &out,
        &[
            path_str(&log),
            &format!("row at line {line} (byte offset {offset}) has 5 fields"),
            "lists 4 channels",
        ],
    );
}

#[test]
fn a_number_that_does_not_parse_is_named_by_line_offset_and_channel() {
    let dir = scratch();
    let good = good_text();
    let (line, offset) = line_of(&good, "011 120002.000");
    let row = good.lines().nth(line - 1).unwrap().to_string();
    let bad_row = row.replacen("+", "+x", 1);
    let text = good.replace(&row, &bad_row);
    let log = write(dir.path(), "number.vbo", &text);
    let out = metrics(&[&log], &[]);
    assert_bad(
        &out,
        &[
            path_str(&log),
            &format!("line {line} (byte offset {offset}), field 4 (Brake_Pressure)"),
            "is not a number",
        ],
    );
}

#[test]
fn a_file_cut_in_the_middle_of_a_row_says_so() {
    let dir = scratch();
    let good = good_text();
    let (line, offset) = line_of(&good, "011 120003.000");
    // Cut after the time field of that row.
    let text = &good[..offset + "011 120003.000 01".len()];
    let log = write(dir.path(), "cut.vbo", text);
    let out = metrics(&[&log], &[]);
    assert_bad(
        &out,
        &[
            path_str(&log),
            &format!("ends in the middle of the row at line {line} (byte offset {offset})"),
            "3 of its 4 fields",
            "cut short",
        ],
    );
}

#[test]
fn missing_sections_and_column_names_that_do_not_match_are_refused() {
    let dir = scratch();
    let good = good_text();
    let no_data = &good[..good.find("[data]").unwrap()];
    let log = write(dir.path(), "no_data.vbo", no_data);
    assert_bad(
        &metrics(&[&log], &[]),
        &[
            path_str(&log),
            "no [data] section",
            &format!("byte offset {}", no_data.len()),
        ],
    );

    let no_header = good.replace(
        "[header]\nsatellites\ntime\nvelocity kmh\nBrake_Pressure\n",
        "",
    );
    let log = write(dir.path(), "no_header.vbo", &no_header);
    assert_bad(
        &metrics(&[&log], &[]),
        &[path_str(&log), "no [header] section"],
    );

    let more_names = good.replace(
        "sats time velocity Brake_Pressure",
        "sats time velocity Brake_Pressure extra",
    );
    let log = write(dir.path(), "names.vbo", &more_names);
    let (line, _) = line_of(&more_names, "sats time");
    assert_bad(
        &metrics(&[&log], &[]),
        &[
            path_str(&log),
            &format!("[column names] (line {line}) names 5 columns"),
            "lists 4 channels",
        ],
    );

    let bad_time = good.replace("011 120002.000", "011 126102.000");
    let log = write(dir.path(), "time.vbo", &bad_time);
    let (line, offset) = line_of(&bad_time, "011 126102.000");
    assert_bad(
        &metrics(&[&log], &[]),
        &[
            &format!("line {line} (byte offset {offset})"),
            "not a UTC time of day HHMMSS.SSS",
        ],
    );

    let many: String = (0..5000).map(|i| format!("c{i}\n")).collect();
    let log = write(
        dir.path(),
        "many.vbo",
        &format!("File created on x\n[header]\ntime\n{many}[data]\n"),
    );
    assert_bad(
        &metrics(&[&log], &[]),
        &[path_str(&log), "more than 4096 channels", "byte offset"],
    );
}

#[test]
fn inspect_refuses_the_same_input_alike() {
    let dir = scratch();
    let text = good_text().replace("011 120001.500 ", "011 120001.500 1.0 ");
    let (line, offset) = line_of(&text, "011 120001.500");
    let log = write(dir.path(), "fields.vbo", &text);
    let out = brakeval(&["inspect", path_str(&log)]);
    assert_bad(
        &out,
        &[
            path_str(&log),
            &format!("row at line {line} (byte offset {offset}) has 5 fields"),
        ],
    );
}
