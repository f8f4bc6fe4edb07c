mod common;

// Bad input: every case exits with status 2 (or the documented behaviour), never panics, and the
// message on stderr names the file and says what is wrong.

use std::path::{Path, PathBuf};

use brakeval::ingest::mcap::write::{ChunkCompression, McapOptions};
use brakeval::run::{Run, RunMeta, Signal, Source, SurfaceMu};
use common::{
    assert_bad, metrics, metrics_json, num, path_str, scratch, why, write_csv, write_mcap, LogSpec,
    Output, Profile,
};
use rand::{RngCore, SeedableRng};

// ---------------------------------------------------------------- helpers

#[track_caller]
fn assert_ok(out: &Output) -> Vec<serde_json::Value> {
    assert!(
        !out.stderr.contains("panicked"),
        "brakeval panicked:\n{}",
        out.stderr
    );
    assert_eq!(out.status, 0, "expected success; stderr:\n{}", out.stderr);
    let doc: serde_json::Value = serde_json::from_str(&out.stdout).expect("JSON on stdout");
    doc["stops"].as_array().expect("stops").clone()
}

/// A plain road stop from 60 km/h at 100 Hz: small enough to edit as text.
fn road_100hz() -> Run {
    LogSpec::road(vec![Profile::new(60.0, 1.0, 7.0)], 100.0).run()
}

/// The CSV as a header and rows of cells (brakeval writes no quotes).
fn read_cells(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

fn write_cells(path: &Path, header: &[String], rows: &[Vec<String>]) {
    let mut text = header.join(",");
    text.push('\n');
    for r in rows {
        text.push_str(&r.join(","));
        text.push('\n');
    }
    std::fs::write(path, text).unwrap();
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

/// A CSV of the 100 Hz road stop, edited by `edit` (header, rows).
fn edited_csv(
    dir: &Path,
    name: &str,
    edit: impl FnOnce(&mut Vec<String>, &mut Vec<Vec<String>>),
) -> PathBuf {
    let path = write_csv(&road_100hz(), dir, name);
    let (mut header, mut rows) = read_cells(&path);
    edit(&mut header, &mut rows);
    write_cells(&path, &header, &rows);
    path
}

/// One top-level MCAP record: (offset of its opcode, opcode, body start, body end).
#[derive(Debug, Clone, Copy)]
struct Rec {
    offset: usize,
    opcode: u8,
    body: (usize, usize),
}

fn records(bytes: &[u8]) -> Vec<Rec> {
    let mut out = Vec::new();
    let mut pos = 8;
    loop {
        let opcode = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        out.push(Rec {
            offset: pos,
            opcode,
            body: (pos + 9, pos + 9 + len),
        });
        pos += 9 + len;
        if opcode == 0x02 {
            return out;
        }
    }
}

/// The largest chunk (the one holding the messages): the record and the range of its
/// (compressed) records inside the file.
fn message_chunk(bytes: &[u8]) -> (Rec, std::ops::Range<usize>) {
    let chunk = records(bytes)
        .into_iter()
        .filter(|r| r.opcode == 0x06)
        .max_by_key(|r| r.body.1 - r.body.0)
        .expect("a chunk");
    let b = chunk.body.0;
    // start, end time, uncompressed size (u64 each), uncompressed crc (u32), compression (string)
    let clen = u32::from_le_bytes(bytes[b + 28..b + 32].try_into().unwrap()) as usize;
    let rl = b + 32 + clen;
    let len = u64::from_le_bytes(bytes[rl..rl + 8].try_into().unwrap()) as usize;
    let start = rl + 8;
    assert_eq!(start + len, chunk.body.1);
    (chunk, start..start + len)
}

// ---------------------------------------------------------------- 1. empty files

/// A 0-byte file, named .csv or .mcap, is rejected as empty.
#[test]
fn empty_file_is_rejected() {
    let dir = scratch();
    for name in ["empty.csv", "empty.mcap"] {
        let path = dir.path().join(name);
        std::fs::write(&path, b"").unwrap();
        let out = metrics(&[&path], &[]);
        assert_bad(&out, &[path_str(&path), "empty (0 bytes)"]);
    }
}

// ---------------------------------------------------------------- 2. neither CSV nor MCAP

/// Random binary bytes (with NUL bytes) under any name: not a CSV, MCAP or MDF4 file.
#[test]
fn random_binary_is_neither_csv_nor_mcap() {
    let dir = scratch();
    let mut rng = rand::rngs::StdRng::seed_from_u64(42);
    let mut bytes = vec![0u8; 4096];
    rng.fill_bytes(&mut bytes);
    bytes[17] = 0; // certainly binary
    for name in ["noise.csv", "noise.bin"] {
        let path = dir.path().join(name);
        std::fs::write(&path, &bytes).unwrap();
        assert_bad(
            &metrics(&[&path], &[]),
            &[path_str(&path), "not a CSV, MCAP or MDF4 file"],
        );
    }
    let path = dir.path().join("noise.mcap");
    std::fs::write(&path, &bytes).unwrap();
    assert_bad(
        &metrics(&[&path], &[]),
        &[path_str(&path), "not an MCAP file", "magic"],
    );
}

/// Binary bytes without a single NUL byte: still not taken for a CSV.
#[test]
fn binary_without_nul_bytes_is_not_a_csv() {
    let dir = scratch();
    let mut rng = rand::rngs::StdRng::seed_from_u64(9);
    let bytes: Vec<u8> = (0..4096)
        .map(|_| (rng.next_u32() % 255 + 1) as u8)
        .collect();
    let path = dir.path().join("noise.csv");
    std::fs::write(&path, &bytes).unwrap();
    assert_bad(&metrics(&[&path], &[]), &[path_str(&path), "CSV"]);
}

/// A PNG header, under a .png, a .csv and an .mcap name.
#[test]
fn png_is_neither_csv_nor_mcap() {
    let dir = scratch();
    let mut png = b"\x89PNG\r\n\x1a\n\x00\x00\x00\x0dIHDR\x00\x00\x01\x00\x00\x00\x01\x00\x08\x06\x00\x00\x00".to_vec();
    png.extend_from_slice(&[
        0x5c, 0x72, 0xa8, 0x66, 0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xae, 0x42, 0x60, 0x82,
    ]);
    for name in ["plot.png", "plot.csv"] {
        let path = dir.path().join(name);
        std::fs::write(&path, &png).unwrap();
        assert_bad(
            &metrics(&[&path], &[]),
            &[path_str(&path), "not a CSV, MCAP or MDF4 file"],
        );
    }
    let path = dir.path().join("plot.mcap");
    std::fs::write(&path, &png).unwrap();
    assert_bad(
        &metrics(&[&path], &[]),
        &[path_str(&path), "not an MCAP file"],
    );
}

// ---------------------------------------------------------------- 3. truncated MCAP

/// A valid MCAP cut in the middle, just before the footer and just before the closing magic:
/// the message names the byte offset of the record the cut falls in.
#[test]
fn truncated_mcap_names_the_byte_offset() {
    let dir = scratch();
    let good = write_mcap(&road_100hz(), dir.path(), "good.mcap");
    let bytes = std::fs::read(&good).unwrap();
    let recs = records(&bytes);
    let footer = *recs.last().unwrap();
    assert_eq!(footer.opcode, 0x02);
    let (chunk, payload) = message_chunk(&bytes);
    let cases: Vec<(usize, usize, &str)> = vec![
        // (cut length, offset the message must name, what it must say)
        (8, 8, "before a footer record"),
        (payload.start + payload.len() / 2, chunk.offset, "truncated"),
        (footer.offset, footer.offset, "before a footer record"),
        (bytes.len() - 8, footer.body.1, "closing magic"),
        (bytes.len() - 1, footer.body.1, "closing magic"),
    ];
    for (cut, offset, what) in cases {
        let path = dir.path().join(format!("cut_{cut}.mcap"));
        std::fs::write(&path, &bytes[..cut]).unwrap();
        let out = metrics(&[&path], &[]);
        assert_bad(
            &out,
            &[path_str(&path), &format!("byte offset {offset}"), what],
        );
    }
}

/// A file cut inside the 8 magic bytes is a truncated MCAP too, and the contract asks for the byte
/// offset on every truncation.
#[test]
fn mcap_truncated_inside_the_magic_names_a_byte_offset() {
    let dir = scratch();
    let good = write_mcap(&road_100hz(), dir.path(), "good.mcap");
    let bytes = std::fs::read(&good).unwrap();
    for cut in [1, 4, 7] {
        let path = dir.path().join(format!("cut_{cut}.mcap"));
        std::fs::write(&path, &bytes[..cut]).unwrap();
        assert_bad(
            &metrics(&[&path], &[]),
            &[path_str(&path), "byte offset", "truncated"],
        );
    }
}

// ---------------------------------------------------------------- 4. CRC mismatch

/// Flipping bytes inside a zstd chunk: where the damaged chunk still decompresses to the right
/// length, the chunk CRC catches it ("CRC" and the chunk's offset); elsewhere the decompression
/// fails, again naming the chunk's offset. Never a panic, never a success.
#[test]
fn flipped_byte_in_compressed_chunk_is_caught() {
    let dir = scratch();
    let good = write_mcap(&road_100hz(), dir.path(), "good.mcap");
    let bytes = std::fs::read(&good).unwrap();
    let (chunk, payload) = message_chunk(&bytes);
    let original = zstd::stream::decode_all(&bytes[payload.clone()]).unwrap();
    let mut crc_cases = 0;
    let mut other_cases = 0;
    let step = (payload.len() / 40).max(1);
    for pos in (payload.start + 16..payload.end).step_by(step) {
        let mut damaged = bytes.clone();
        damaged[pos] ^= 0x5a;
        let decoded = zstd::stream::decode_all(&damaged[payload.clone()]);
        let path = dir.path().join(format!("flip_{pos}.mcap"));
        std::fs::write(&path, &damaged).unwrap();
        let out = metrics(&[&path], &[]);
        let offset = format!("byte offset {}", chunk.offset);
        match decoded {
            Ok(d) if d.len() == original.len() && d != original => {
                crc_cases += 1;
                assert_bad(&out, &[path_str(&path), "CRC", &offset]);
            }
            _ => {
                other_cases += 1;
                assert_bad(&out, &[path_str(&path), &offset, "damaged"]);
            }
        }
    }
    assert!(
        crc_cases > 0,
        "no flip left the chunk length intact ({other_cases} other cases)"
    );
}

/// An uncompressed chunk with one digit of a JSON message changed: a chunk CRC mismatch at the
/// chunk's byte offset.
#[test]
fn flipped_byte_in_uncompressed_chunk_fails_the_crc() {
    let dir = scratch();
    let path = dir.path().join("plain.mcap");
    let options = McapOptions {
        compression: ChunkCompression::None,
        chunk_size: 1 << 20,
        ..Default::default()
    };
    brakeval::ingest::mcap::write::write(&road_100hz(), &path, options).unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    let (chunk, payload) = message_chunk(&bytes);
    let needle = b"\"vehicle_speed_mps\":";
    let at = payload.start
        + bytes[payload.clone()]
            .windows(needle.len())
            .position(|w| w == needle)
            .expect("a /vehicle message in the chunk")
        + needle.len();
    assert!(bytes[at].is_ascii_digit(), "a number follows the key");
    bytes[at] = if bytes[at] == b'7' { b'8' } else { b'7' };
    std::fs::write(&path, &bytes).unwrap();
    let out = metrics(&[&path], &[]);
    assert_bad(
        &out,
        &[
            path_str(&path),
            "CRC mismatch",
            &format!("byte offset {}", chunk.offset),
        ],
    );
}

// ---------------------------------------------------------------- 5. no speed channel

/// A CSV with only time_s and brake_trigger.
#[test]
fn csv_without_speed_channel() {
    let dir = scratch();
    let path = dir.path().join("trigger_only.csv");
    let mut text = String::from("time_s,brake_trigger\n");
    for i in 0..300 {
        text.push_str(&format!("{},{}\n", i as f64 / 100.0, u8::from(i >= 100)));
    }
    std::fs::write(&path, text).unwrap();
    assert_bad(
        &metrics(&[&path], &[]),
        &[
            path_str(&path),
            "no speed channel",
            "vehicle_speed_mps",
            "--map",
        ],
    );
}

/// An MCAP with wheels and brake but no /vehicle topic.
#[test]
fn mcap_without_vehicle_topic() {
    let dir = scratch();
    let mut run = road_100hz();
    run.signals.remove(&Signal::VehicleSpeed);
    let path = write_mcap(&run, dir.path(), "no_vehicle.mcap");
    assert_bad(
        &metrics(&[&path], &[]),
        &[path_str(&path), "no speed channel", "/vehicle", "--map"],
    );
}

// ---------------------------------------------------------------- 6. time order

/// Time going backwards at data row k (line k+2 of the file, the header being line 1): exit 2
/// naming that row; --repair-time drops the sample and says so in the notes.
#[test]
fn time_going_backwards() {
    let dir = scratch();
    let k = 30;
    let path = edited_csv(dir.path(), "backwards.csv", |h, rows| {
        let t = col(h, "time_s");
        rows[k][t] = "0.285".into(); // the row before is 0.29
    });
    let out = metrics(&[&path], &[]);
    assert_bad(
        &out,
        &[
            path_str(&path),
            "goes backwards",
            &format!("row {}", k + 2),
            "--repair-time",
        ],
    );

    let stops = assert_ok(&metrics(&[&path], &["--repair-time", "--format", "json"]));
    assert_eq!(stops.len(), 1);
    let notes = stops[0]["notes"]["ingest"]
        .as_str()
        .expect("an ingest note");
    assert!(
        notes.contains("1 sample(s)") && notes.contains("--repair-time"),
        "{notes}"
    );
}

/// A repeated time at data row k, inside the braking (so the row's values differ from the row
/// before): exit 2 naming the row; --repair-time succeeds with a note. (A row repeated exactly is
/// dropped with a note: tests/driver_stops.rs.)
#[test]
fn time_duplicated() {
    let dir = scratch();
    let k = 145;
    let path = edited_csv(dir.path(), "duplicate.csv", |h, rows| {
        let t = col(h, "time_s");
        rows[k][t] = rows[k - 1][t].clone();
    });
    let out = metrics(&[&path], &[]);
    assert_bad(
        &out,
        &[path_str(&path), "is repeated", &format!("row {}", k + 2)],
    );

    let stops = assert_ok(&metrics(&[&path], &["--repair-time", "--format", "json"]));
    let notes = stops[0]["notes"]["ingest"]
        .as_str()
        .expect("an ingest note");
    assert!(
        notes.contains("1 sample(s)") && notes.contains("--repair-time"),
        "{notes}"
    );
}

// ---------------------------------------------------------------- 7. NaN and blank cells

/// Short gaps in the speed column during the constant-deceleration phase: 3 "NaN" cells are
/// bridged, 3 blank cells are rows without a speed sample, left out of the time base (the speed is
/// the reference). Either way: exit 0, a note, and figures as on the clean file.
#[test]
fn short_gaps_in_speed_are_bridged() {
    let dir = scratch();
    let clean = write_csv(&road_100hz(), dir.path(), "clean.csv");
    let reference = &metrics_json(&[&clean], &[])[0];
    for (name, cell) in [("blank.csv", ""), ("nan.csv", "NaN")] {
        let path = edited_csv(dir.path(), name, |h, rows| {
            let v = col(h, "vehicle_speed_mps");
            for row in &mut rows[180..183] {
                row[v] = cell.into(); // 1.80–1.82 s, mid-braking
            }
        });
        let out = metrics(&[&path], &["--format", "json"]);
        let stops = assert_ok(&out);
        let stop = &stops[0];
        let note = stop["notes"]["ingest"].as_str().unwrap_or_default();
        let said = if cell.is_empty() {
            note.contains(
                "time base is the 455 samples of vehicle_speed_mps, which is blank in 3 row(s)",
            )
        } else {
            note.contains("vehicle_speed_mps")
                && note.contains("3 blank or NaN")
                && note.contains("bridged")
        };
        assert!(said, "{name}: {note}");
        for (key, tol) in [
            ("braking_time_s", 1e-3),
            ("braking_distance_m", 0.01),
            ("mfdd_mps2", 0.01),
            ("z_al", 0.005),
        ] {
            let (got, want) = (num(stop, key), num(reference, key));
            assert!(
                (got - want).abs() <= tol,
                "{name}: {key} = {got}, clean file {want}"
            );
        }
    }
}

/// A gap of 0.31 s (> 0.2 s) in the speed column, inside the stop: the log is evaluated (exit 0),
/// and every figure of the stop taken from the speed after onset is null with a note naming the
/// channel and the gap; v0, measured before the gap, stays. With `--max-gap 0.5` the same gap is
/// bridged, with a note.
#[test]
fn long_gap_in_speed_voids_the_stop_figures() {
    let dir = scratch();
    let path = edited_csv(dir.path(), "long_gap.csv", |h, rows| {
        let v = col(h, "vehicle_speed_mps");
        for row in &mut rows[150..180] {
            row[v].clear();
        }
    });
    // --max-gap-error 0: the plain rule, without bounding the gap by the braking around it
    // (tests/gappy_reference.rs).
    let stops = assert_ok(&metrics(
        &[&path],
        &["--format", "json", "--max-gap-error", "0"],
    ));
    assert_eq!(stops.len(), 1);
    let stop = &stops[0];
    assert!(
        (num(stop, "v0_kmh") - 60.0).abs() < 1e-6,
        "v0 comes from before the gap"
    );
    for key in [
        "braking_time_s",
        "braking_distance_m",
        "mfdd_mps2",
        "z_al",
        "slip_rms_pct",
        "t_end_s",
    ] {
        assert!(stop[key].is_null(), "{key} = {}", stop[key]);
        let note = why(stop, key);
        assert!(
            // Blank speed cells are rows without a speed sample: a gap of the time base itself.
            note.contains("reference speed")
                && note.contains("from 1.490 s to 1.800 s")
                && note.contains("0.310 s"),
            "{key}: {note}"
        );
    }
    assert!(stop["wheels"]["fl"].is_null());

    let stops = assert_ok(&metrics(
        &[&path],
        &["--format", "json", "--max-gap", "0.5"],
    ));
    let stop = &stops[0];
    assert!(
        (num(stop, "braking_distance_m") - Profile::new(60.0, 1.0, 7.0).braking_distance_m(0.5))
            .abs()
            < 0.05
    );
    assert!(why(stop, "braking_distance_m").contains("bridged across a 0.310 s gap"));
}

/// A blank time cell at data row k: exit 2, naming time and the row.
#[test]
fn blank_time_cell_is_rejected() {
    let dir = scratch();
    let k = 120;
    let path = edited_csv(dir.path(), "blank_time.csv", |h, rows| {
        let t = col(h, "time_s");
        rows[k][t].clear();
    });
    assert_bad(
        &metrics(&[&path], &[]),
        &[path_str(&path), "time is blank", &format!("row {}", k + 2)],
    );
}

// ---------------------------------------------------------------- 8. no stop

fn plain_run(speed_mps: impl Fn(f64) -> f64, trigger: impl Fn(f64) -> f64) -> Run {
    let time_s: Vec<f64> = (0..300).map(|i| i as f64 / 100.0).collect();
    let mut run = Run {
        meta: RunMeta {
            source: Some(Source::Road),
            mu: Some(SurfaceMu::uniform(0.8)),
            ..Default::default()
        },
        ..Run::default()
    };
    run.signals.insert(
        Signal::VehicleSpeed,
        time_s.iter().map(|&t| speed_mps(t)).collect(),
    );
    run.signals.insert(
        Signal::BrakeTrigger,
        time_s.iter().map(|&t| trigger(t)).collect(),
    );
    run.time_s = time_s;
    run
}

/// The note of a log without braking, from `metrics --format json` (exit 0).
fn without_braking(path: &std::path::Path) -> String {
    let out = metrics(&[path], &["--format", "json"]);
    assert_eq!(
        out.status, 0,
        "a log without braking is a result: {}",
        out.stderr
    );
    let doc: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    assert!(
        doc["stops"].as_array().unwrap().is_empty() && doc["events"].as_array().unwrap().is_empty(),
        "{doc}"
    );
    assert_eq!(doc["without_braking"][0]["file"], path_str(path));
    doc["without_braking"][0]["note"]
        .as_str()
        .unwrap()
        .to_string()
}

/// Moving at 50 km/h, the trigger never on: no stop, and a note naming the trigger, for a CSV and
/// an MCAP; `compare` and `check` need stops and say "no stop found".
#[test]
fn no_stop_when_the_trigger_is_never_on() {
    let dir = scratch();
    let run = plain_run(|_| 50.0 / 3.6, |_| 0.0);
    for path in [
        write_csv(&run, dir.path(), "cruise.csv"),
        write_mcap(&run, dir.path(), "cruise.mcap"),
    ] {
        let note = without_braking(&path);
        assert!(
            note.contains("brake_trigger never switched on") && note.contains("50.0 to 50.0 km/h"),
            "{note}"
        );
        let out = common::brakeval(&["compare", path_str(&path), path_str(&path)]);
        assert_bad(&out, &[path_str(&path), "no stop found"]);
    }
}

/// Standing still, the trigger pressed at 1 s: no stop, the note saying the onset came at rest.
#[test]
fn no_stop_when_the_trigger_is_on_only_at_standstill() {
    let dir = scratch();
    let run = plain_run(|_| 0.0, |t| if t >= 1.0 { 1.0 } else { 0.0 });
    let path = write_csv(&run, dir.path(), "standing.csv");
    let note = without_braking(&path);
    assert!(
        note.contains("brake onset at 1.000 s ignored: the vehicle was already standing"),
        "{note}"
    );
}

// ---------------------------------------------------------------- 9. cut-off stop

/// The log ends at 20 km/h: exit 0, braking time and distance null with a note saying the stop is
/// cut off; MFDD null too (v_e = 6 km/h never reached).
#[test]
fn stop_cut_off_before_standstill() {
    let dir = scratch();
    let p = Profile::new(60.0, 1.0, 7.0);
    let mut spec = LogSpec::road(vec![p], 1000.0);
    spec.duration_s = p.time_at(20.0 / 3.6);
    let path = write_mcap(&spec.run(), dir.path(), "cut_20.mcap");
    let stops = metrics_json(&[&path], &[]);
    assert_eq!(stops.len(), 1);
    let stop = &stops[0];
    for key in [
        "braking_time_s",
        "braking_distance_m",
        "t_end_s",
        "mfdd_mps2",
    ] {
        assert!(stop[key].is_null(), "{key} = {}", stop[key]);
    }
    let said = why(stop, "braking_time_s");
    assert!(said.contains("cut off") && said.contains("20.0"), "{said}");
    assert!(
        why(stop, "mfdd_mps2").contains("6.00 km/h"),
        "{}",
        stop["notes"]
    );
    assert!((num(stop, "v0_kmh") - 60.0).abs() < 0.01);
}

/// The log ends at 3 km/h: braking time null, but MFDD (v_e = 6 km/h was reached) is a number.
#[test]
fn stop_cut_off_after_v_e_keeps_the_mfdd() {
    let dir = scratch();
    let p = Profile::new(60.0, 1.0, 7.0);
    let mut spec = LogSpec::road(vec![p], 1000.0);
    spec.duration_s = p.time_at(3.0 / 3.6);
    let path = write_mcap(&spec.run(), dir.path(), "cut_3.mcap");
    let stop = &metrics_json(&[&path], &[])[0];
    assert!(stop["braking_time_s"].is_null() && stop["braking_distance_m"].is_null());
    assert!(why(stop, "braking_time_s").contains("cut off"));
    assert!(
        (num(stop, "mfdd_mps2") - p.mfdd_mps2()).abs() < 0.03,
        "{}",
        stop["mfdd_mps2"]
    );
}

// ---------------------------------------------------------------- 10. v0 below 40 km/h

/// A 35 km/h stop: z_AL, ε and slip are null with a note; time, distance and MFDD are numbers.
#[test]
fn stop_below_40_kmh() {
    let dir = scratch();
    let p = Profile::new(35.0, 1.0, 6.0);
    let path = write_mcap(
        &LogSpec::road(vec![p], 1000.0).run(),
        dir.path(),
        "slow.mcap",
    );
    let stop = &metrics_json(&[&path], &[])[0];
    for key in [
        "z_al",
        "adhesion_utilization",
        "slip_rms_pct",
        "slip_optimal_pct",
    ] {
        assert!(stop[key].is_null(), "{key} = {}", stop[key]);
        let note = why(stop, key);
        assert!(note.contains("below 40 km/h"), "{key}: {note}");
    }
    assert!((num(stop, "braking_time_s") - p.braking_time_s(0.5)).abs() < 0.005);
    assert!((num(stop, "braking_distance_m") - p.braking_distance_m(0.5)).abs() < 0.02);
    assert!((num(stop, "mfdd_mps2") - p.mfdd_mps2()).abs() < 0.03);
}

// ---------------------------------------------------------------- 11. unknown unit

/// A `vehicle_speed_furlong` column: exit 2 naming the column and the suffix.
#[test]
fn unknown_unit_suffix() {
    let dir = scratch();
    let path = edited_csv(dir.path(), "furlong.csv", |h, _| {
        let v = col(h, "vehicle_speed_mps");
        h[v] = "vehicle_speed_furlong".into();
    });
    assert_bad(
        &metrics(&[&path], &[]),
        &[path_str(&path), "vehicle_speed_furlong", "_furlong", "_kmh"],
    );
}

// ---------------------------------------------------------------- 12. mapping files

/// The mapping names a CSV column the file does not have.
#[test]
fn mapping_names_a_missing_csv_column() {
    let dir = scratch();
    let log = write_csv(&road_100hz(), dir.path(), "log.csv");
    let map = dir.path().join("daq.toml");
    std::fs::write(
        &map,
        "[signals.vehicle_speed_mps]\ncolumn = \"Speed_Correvit\"\nunit = \"km/h\"\n",
    )
    .unwrap();
    let out = metrics(&[&log], &["--map", path_str(&map)]);
    assert_bad(
        &out,
        &[
            path_str(&log),
            path_str(&map),
            "\"Speed_Correvit\"",
            "no such column",
        ],
    );
}

/// The mapping names an MCAP topic the file does not have: "no speed channel", and the message
/// says where the speed was looked for (the mapped topic) and which mapping file sent it there.
#[test]
fn mapping_names_a_missing_mcap_topic() {
    let dir = scratch();
    let log = write_mcap(&road_100hz(), dir.path(), "log.mcap");
    let map = dir.path().join("gps.toml");
    std::fs::write(
        &map,
        "[signals.vehicle_speed_mps]\ntopic = \"/gps\"\nfield = \"speed\"\n",
    )
    .unwrap();
    let out = metrics(&[&log], &["--map", path_str(&map)]);
    assert_bad(&out, &[path_str(&log), "no speed channel", "/gps"]);
    assert_bad(&out, &[path_str(&map)]);
}

/// A mapping file that is not valid TOML: exit 2 naming the mapping file.
#[test]
fn malformed_mapping_file() {
    let dir = scratch();
    let log = write_csv(&road_100hz(), dir.path(), "log.csv");
    let map = dir.path().join("broken.toml");
    std::fs::write(&map, "[signals.vehicle_speed_mps\ncolumn = \n").unwrap();
    let out = metrics(&[&log], &["--map", path_str(&map)]);
    assert_bad(&out, &[path_str(&map), "not a valid mapping file"]);
    assert!(
        out.stdout.is_empty(),
        "nothing is evaluated with a broken mapping: {}",
        out.stdout
    );
}

// ---------------------------------------------------------------- 13. bad flags

fn good_log(dir: &Path) -> PathBuf {
    write_csv(&road_100hz(), dir, "log.csv")
}

/// `--mu 3` is not a friction coefficient.
#[test]
fn flag_mu_out_of_range() {
    let dir = scratch();
    let out = metrics(&[&good_log(dir.path())], &["--mu", "3"]);
    assert_bad(&out, &["--mu", "k = 3", "(0, 1.5]"]);
    assert!(out.stdout.is_empty());
}

/// `--stop-speed -1`: exit 2, and the message is about --stop-speed (not a tip to pass `-- -1`,
/// which would make -1 a log file).
#[test]
fn flag_negative_stop_speed() {
    let dir = scratch();
    let log = good_log(dir.path());
    let out = metrics(&[&log], &["--stop-speed=-1"]);
    assert_bad(&out, &["--stop-speed", "positive", "-1"]);
    let out = metrics(&[&log], &["--stop-speed", "-1"]);
    assert_bad(&out, &["--stop-speed"]);
    assert!(out.stdout.is_empty());
}

/// `--mu -0.5`: exit 2 with a message about --mu.
#[test]
fn flag_negative_mu() {
    let dir = scratch();
    let out = metrics(&[&good_log(dir.path())], &["--mu", "-0.5"]);
    assert_bad(&out, &["--mu"]);
}

/// `--mfdd-window 0.1,0.8`: from must exceed to.
#[test]
fn flag_mfdd_window_reversed() {
    let dir = scratch();
    let out = metrics(&[&good_log(dir.path())], &["--mfdd-window", "0.1,0.8"]);
    assert_bad(&out, &["--mfdd-window", "0 < TO < FROM <= 1"]);
    assert!(out.stdout.is_empty());
}

/// An unknown flag.
#[test]
fn flag_unknown() {
    let dir = scratch();
    let out = metrics(&[&good_log(dir.path())], &["--bogus"]);
    assert_bad(&out, &["--bogus"]);
    assert!(out.stdout.is_empty());
}

// ---------------------------------------------------------------- 14. missing and mixed inputs

/// A file that does not exist.
#[test]
fn nonexistent_input() {
    let dir = scratch();
    let path = dir.path().join("nope.mcap");
    assert_bad(
        &metrics(&[&path], &[]),
        &[path_str(&path), "cannot open", "No such file"],
    );
}

/// A good and a bad file: the good one's stop is printed, the bad one reported, exit 2.
#[test]
fn one_bad_file_among_good_ones() {
    let dir = scratch();
    let good = write_mcap(&road_100hz(), dir.path(), "good.mcap");
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, b"").unwrap();
    let out = metrics(&[&bad, &good], &["--format", "json"]);
    assert_bad(&out, &[path_str(&bad), "empty"]);
    assert!(
        !out.stderr.contains(path_str(&good)),
        "the good file is not reported as an error: {}",
        out.stderr
    );
    let doc: serde_json::Value = serde_json::from_str(&out.stdout).expect("JSON on stdout");
    let stops = doc["stops"].as_array().unwrap();
    assert_eq!(stops.len(), 1);
    assert_eq!(stops[0]["file"], path_str(&good));
    assert!((num(&stops[0], "v0_kmh") - 60.0).abs() < 0.01);
}

// ---------------------------------------------------------------- 15. inputs untouched

/// Reading never changes an input: bytes and modification time are the same after runs that
/// succeed, fail, repair time or write an output.
#[test]
fn inputs_are_never_modified() {
    let dir = scratch();
    let csv = write_csv(&road_100hz(), dir.path(), "log.csv");
    let mcap = write_mcap(&road_100hz(), dir.path(), "log.mcap");
    let broken = edited_csv(dir.path(), "broken.csv", |h, rows| {
        let t = col(h, "time_s");
        rows[40][t] = rows[39][t].clone();
    });
    let map = dir.path().join("m.toml");
    std::fs::write(&map, "[run]\nmu = 0.7\n").unwrap();
    let files = [&csv, &mcap, &broken, &map];
    let before: Vec<(Vec<u8>, std::time::SystemTime)> = files
        .iter()
        .map(|p| {
            (
                std::fs::read(p).unwrap(),
                std::fs::metadata(p).unwrap().modified().unwrap(),
            )
        })
        .collect();
    let out_path = dir.path().join("out.json");
    metrics(&[&csv, &mcap], &["--format", "json"]);
    metrics(&[&broken], &[]);
    metrics(
        &[&broken],
        &[
            "--repair-time",
            "--map",
            path_str(&map),
            "-o",
            path_str(&out_path),
        ],
    );
    metrics(
        &[&csv, &mcap, &broken],
        &["--format", "csv", "-o", path_str(&out_path)],
    );
    for (p, (bytes, mtime)) in files.iter().zip(&before) {
        assert!(
            std::fs::read(p).unwrap() == *bytes,
            "{} changed",
            p.display()
        );
        assert_eq!(
            std::fs::metadata(p).unwrap().modified().unwrap(),
            *mtime,
            "{} touched",
            p.display()
        );
    }
}
