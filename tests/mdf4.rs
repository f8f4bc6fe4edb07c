//! ASAM MDF4 logs read against an independent implementation: files Python's asammdf wrote
//! (tests/fixtures/mdf4/make_reference.py), whose values asammdf read back into expected.json;
//! a brake stop whose figures are known in closed form; and files laid out by hand for what
//! asammdf does not write (unsorted records, bit fields, invalidation bits).

mod common;
mod mdf4_build;

use std::path::{Path, PathBuf};

use brakeval::ingest::mdf4::{self, blocks::Reader, FileSource};
use brakeval::ingest::{read_mdf4_bytes, read_run, IngestOptions, Mapping};
use brakeval::run::Signal;
use common::{num, path_str, scratch};
use mdf4_build::{Builder, Cg, Cn, Data, Dg};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/mdf4")
        .join(name)
}

fn expected() -> serde_json::Value {
    let text = std::fs::read_to_string(fixture("expected.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn source(path: &Path) -> FileSource {
    let file = std::fs::File::open(path).unwrap();
    let len = file.metadata().unwrap().len();
    FileSource::new(file, len)
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Equal to the last bit, or within `rel` of each other.
#[track_caller]
fn same(got: &[f64], want: &[f64], rel: f64, what: &str) {
    assert_eq!(
        got.len(),
        want.len(),
        "{what}: {} values read, asammdf reads {}",
        got.len(),
        want.len()
    );
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let ok = if rel == 0.0 {
            g.to_bits() == w.to_bits()
        } else {
            (g - w).abs() <= rel * w.abs().max(1e-300) || g == w
        };
        assert!(ok, "{what}: sample {i} reads {g:?}, asammdf reads {w:?}");
    }
}

/// Every numeric channel of every fixture reads as asammdf reads it: the samples (to the last bit
/// where no conversion applies, within 1e-12 relative where one does) and the timestamps (to the
/// last bit); the value-to-text channel is refused with a note naming it.
#[test]
fn every_channel_reads_as_asammdf_reads_it() {
    let doc = expected();
    let files = doc["files"].as_object().unwrap();
    assert!(files.len() >= 8, "{}", files.len());
    let mut compared = 0;
    for (name, channels) in files {
        let path = fixture(name);
        let file = mdf4::structure(&mut Reader::new(source(&path)), name).unwrap();
        let (values, notes) =
            mdf4::channel_values(source(&path), name, &IngestOptions::default(), |_, _| true)
                .unwrap();
        for channel in channels.as_array().unwrap() {
            let group = channel["group"].as_u64().unwrap() as usize;
            let cname = channel["name"].as_str().unwrap();
            let what = format!("{name}: group {group} channel {cname}");
            // The fixtures have one channel group per data group: asammdf's group is the DG.
            let read = values
                .iter()
                .find(|v| v.at.dg == group && v.at.cg == 0 && v.name == cname);
            if channel.get("text").is_some() {
                assert!(read.is_none(), "{what}: a text channel read as numbers");
                assert!(
                    notes
                        .iter()
                        .any(|n| n.contains(cname) && n.contains("value-to-text")),
                    "{what}: no note; notes: {notes:?}"
                );
                continue;
            }
            let read = read.unwrap_or_else(|| panic!("{what}: not read; notes: {notes:?}"));
            assert_eq!(read.unit, channel["unit"].as_str().unwrap(), "{what}: unit");
            let cn = &file.data_groups[group].channel_groups[0].channels[read.at.cn];
            let rel = if cn.conversion.as_ref().is_none_or(|c| c.cc_type == 0) {
                0.0
            } else {
                1e-12
            };
            same(&read.values, &floats(&channel["samples"]), rel, &what);
            same(
                &read.time_s,
                &floats(&channel["timestamps"]),
                0.0,
                &format!("{what} timestamps"),
            );
            compared += 1;
        }
    }
    assert!(compared >= 25, "{compared} channels compared");
}

/// The compressed and fragmented files are the same log as the plain one, block for block.
#[test]
fn dz_transposed_dz_and_dl_lists_hold_the_same_records() {
    let read = |name: &str| {
        mdf4::channel_values(
            source(&fixture(name)),
            name,
            &IngestOptions::default(),
            |_, _| true,
        )
        .unwrap()
        .0
    };
    let plain = read("multirate.mf4");
    assert_eq!(plain.len(), 3);
    assert_eq!(read("deflate.mf4"), plain);
    assert_eq!(read("transposed.mf4"), plain);
    assert_eq!(read("fragments_dz.mf4"), read("fragments.mf4"));
    // The fragmented files have their records in several blocks: DL lists (under an HL block).
    let bytes = std::fs::read(fixture("fragments_dz.mf4")).unwrap();
    let count = |id: &[u8]| bytes.windows(4).filter(|w| *w == id).count();
    assert!(
        count(b"##DZ") >= 10 && count(b"##DL") >= 2 && count(b"##HL") >= 2,
        "{} DZ {} DL",
        count(b"##DZ"),
        count(b"##DL")
    );
}

/// Linear interpolation as numpy's interp, for the expected values on the time base.
fn interp(t: f64, xs: &[f64], ys: &[f64]) -> f64 {
    if t <= xs[0] {
        return ys[0];
    }
    let j = xs.partition_point(|&x| x <= t).min(xs.len() - 1);
    let (x0, x1, y0, y1) = (xs[j - 1], xs[j], ys[j - 1], ys[j]);
    y0 + (y1 - y0) * (t - x0) / (x1 - x0)
}

/// Three channel groups at 100, 50 and 20 Hz: the time base is the speed group's own clock,
/// the pressure interpolated onto it, the trigger held, its edge kept at its own time.
#[test]
fn channel_groups_go_onto_the_speed_groups_clock() {
    let doc = expected();
    let channels = doc["files"]["multirate.mf4"].as_array().unwrap();
    let by_name = |n: &str| channels.iter().find(|c| c["name"] == n).unwrap();
    let run = read_run(&fixture("multirate.mf4"), &IngestOptions::default()).unwrap();
    let speed = by_name("vehicle_speed");
    let t = floats(&speed["timestamps"]);
    assert_eq!(run.time_s, t);
    let want: Vec<f64> = floats(&speed["samples"]).iter().map(|v| v / 3.6).collect();
    same(
        run.get(Signal::VehicleSpeed).unwrap(),
        &want,
        1e-15,
        "speed m/s",
    );

    let pressure = by_name("brake_pressure_fl");
    let (pt, pv) = (
        floats(&pressure["timestamps"]),
        floats(&pressure["samples"]),
    );
    let got = run
        .get(Signal::BrakePressure(brakeval::run::Wheel::Fl))
        .unwrap();
    for (i, &ti) in t.iter().enumerate() {
        // Before its first sample (0.01 s) the pressure is held from it (ingest's finish).
        let want = if ti < pt[0] {
            pv[0] * 1e5
        } else {
            interp(ti, &pt, &pv) * 1e5
        };
        assert!(
            (got[i] - want).abs() <= 1e-9 * want.abs().max(1.0),
            "pressure at {ti}: {} Pa, want {want}",
            got[i]
        );
    }
    let trigger = by_name("brake_trigger");
    let (tt, tv) = (floats(&trigger["timestamps"]), floats(&trigger["samples"]));
    let edge = tt[tv.iter().position(|&v| v >= 0.5).unwrap()];
    assert_eq!(run.trigger_events_s, [edge]);
    let held = run.get(Signal::BrakeTrigger).unwrap();
    for (i, &ti) in t.iter().enumerate() {
        let want = if ti >= edge { 1.0 } else { 0.0 };
        assert_eq!(held[i], want, "trigger at {ti}");
    }
    assert_eq!(
        run.meta.tags.get("mdf_version").map(String::as_str),
        Some("4.20")
    );
}

/// The data groups of a file are decoded in parallel when what their blocks can hold is well
/// within the memory budget, one after another otherwise: both give the same run. At the
/// tightest limit that admits the file (the decoded columns, 3 groups × 2 columns × 513
/// records × 8 bytes, no more than twice) the groups go one after another.
#[test]
fn data_groups_decoded_in_parallel_and_in_turn_give_the_same_run() {
    let path = fixture("multirate.mf4");
    let parallel = read_run(&path, &IngestOptions::default()).unwrap();
    let limited = |bytes: u64| {
        let options = IngestOptions {
            max_sample_bytes: Some(bytes),
            ..IngestOptions::default()
        };
        read_run(&path, &options)
    };
    let (mut refused, mut admitted) = (0u64, 1u64 << 20);
    assert!(limited(admitted).is_ok());
    while admitted - refused > 1 {
        let mid = (refused + admitted) / 2;
        if limited(mid).is_ok() {
            admitted = mid;
        } else {
            refused = mid;
        }
    }
    let decoded_bytes = (301 + 151 + 61) * 2 * 8;
    assert!(
        (decoded_bytes..2 * decoded_bytes).contains(&admitted),
        "tightest limit {admitted} bytes, decoded columns {decoded_bytes}"
    );
    let err = limited(refused).unwrap_err().to_string();
    assert!(err.contains("--memory-limit"), "{err}");
    let in_turn = limited(admitted).unwrap();
    assert_eq!(format!("{in_turn:?}"), format!("{parallel:?}"));
}

/// `brakeval metrics` on the asammdf-written stop gives its closed-form figures.
#[test]
fn metrics_of_the_stop_match_the_closed_form() {
    let doc = expected();
    let stop = &doc["stop"];
    let (v0_kmh, decel) = (
        stop["v0_kmh"].as_f64().unwrap(),
        stop["decel_mps2"].as_f64().unwrap(),
    );
    let v0 = v0_kmh / 3.6;
    let v_stop = 0.5 / 3.6;
    let path = fixture("stop.mf4");
    let out = common::brakeval(&["metrics", path_str(&path), "--format", "json"]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    let json: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let stops = json["stops"].as_array().unwrap();
    assert_eq!(stops.len(), 1, "{}", out.stdout);
    let s = &stops[0];
    let close = |key: &str, want: f64, tol: f64| {
        let got = num(s, key);
        assert!(
            (got - want).abs() <= tol,
            "{key} = {got}, closed form {want}"
        );
    };
    close("v0_kmh", v0_kmh, 1e-9);
    close("braking_time_s", (v0 - v_stop) / decel, 1e-9);
    close(
        "braking_distance_m",
        (v0 * v0 - v_stop * v_stop) / (2.0 * decel),
        1e-6,
    );
    close("mfdd_mps2", decel, 1e-9);
    close("z_al", 0.566 / ((40.0 - 20.0) / 3.6 / decel), 1e-9);
    close("mean_decel_mps2", v0 / ((v0 - v_stop) / decel), 1e-9);
    // The header's properties are the run's tags.
    let run = read_run(&path, &IngestOptions::default()).unwrap();
    assert_eq!(
        run.meta.tags.get("author").map(String::as_str),
        Some("A. N. Other")
    );
    assert_eq!(
        run.meta.tags.get("project").map(String::as_str),
        Some("brake fixtures")
    );
    assert_eq!(
        run.meta.tags.get("subject").map(String::as_str),
        Some("constant deceleration")
    );
    assert!(
        run.meta
            .tags
            .get("written_by")
            .is_some_and(|t| t.starts_with("asammdf")),
        "{:?}",
        run.meta.tags
    );
    assert!(
        run.meta
            .tags
            .get("start_time")
            .is_some_and(|t| t.starts_with("20") && t.contains('T')),
        "{:?}",
        run.meta.tags
    );
}

/// An unsorted data group: record IDs of each size, a 100 Hz speed group and a 20 Hz trigger
/// group interleaved, in DT blocks of a DL list that cut records in two; the same records
/// sorted read the same.
#[test]
fn unsorted_records_are_sorted_into_their_groups() {
    for id_bytes in [1u8, 2, 4, 8] {
        let mut records = Vec::new();
        let mut want_speed = Vec::new();
        let mut want_trigger = Vec::new();
        for i in 0..=300u32 {
            let t = i as f64 / 100.0;
            let v = 100.0 - 20.0 * t;
            records.extend_from_slice(&1u64.to_le_bytes()[..id_bytes as usize]);
            records.extend_from_slice(&t.to_le_bytes());
            records.extend_from_slice(&v.to_le_bytes());
            want_speed.push((t, v / 3.6));
            if i % 5 == 0 {
                let on = u8::from(t >= 1.0);
                records.extend_from_slice(&7u64.to_le_bytes()[..id_bytes as usize]);
                records.extend_from_slice(&t.to_le_bytes());
                records.push(on);
                want_trigger.push((t, on as f64));
            }
        }
        // Cut into blocks of 37 bytes: records straddle the blocks.
        let parts: Vec<Data> = records.chunks(37).map(|c| Data::Dt(c.to_vec())).collect();
        let speed = Cg {
            acq_name: "Speed".into(),
            record_id: 1,
            cycle_count: want_speed.len() as u64,
            data_bytes: 16,
            inval_bytes: 0,
            flags: 0,
            channels: vec![Cn::time(), Cn::data("vehicle_speed", "km/h", 4, 8, 64)],
        };
        let trigger = Cg {
            acq_name: "Brake".into(),
            record_id: 7,
            cycle_count: want_trigger.len() as u64,
            data_bytes: 9,
            inval_bytes: 0,
            flags: 0,
            channels: vec![Cn::time(), Cn::data("brake_trigger", "", 0, 8, 8)],
        };
        let dg = Dg {
            record_id_bytes: id_bytes,
            groups: vec![speed, trigger],
            data: Data::Dl(parts),
        };
        let (bytes, _) = Builder::file("4.10", &[dg]);
        let run = read_mdf4_bytes(&bytes, "unsorted.mf4", &IngestOptions::default())
            .unwrap_or_else(|e| panic!("{id_bytes}-byte IDs: {e}"));
        let t: Vec<f64> = want_speed.iter().map(|(t, _)| *t).collect();
        assert_eq!(run.time_s, t, "{id_bytes}-byte IDs");
        let v: Vec<f64> = want_speed.iter().map(|(_, v)| *v).collect();
        same(run.get(Signal::VehicleSpeed).unwrap(), &v, 1e-15, "speed");
        assert_eq!(run.trigger_events_s, [1.0], "{id_bytes}-byte IDs");
        let trigger = run.get(Signal::BrakeTrigger).unwrap();
        assert!(t
            .iter()
            .zip(trigger)
            .all(|(&t, &x)| x == if t >= 1.0 { 1.0 } else { 0.0 }));
    }
}

/// Bit fields (any offset, both byte orders, signed), an invalidation bit, a virtual master
/// through a linear conversion, and a DZ block transposed over the record: each value as laid out.
#[test]
fn bit_fields_invalidation_bits_and_a_virtual_master() {
    // Record: bytes 0-1 a little-endian 12-bit signed field at bit offset 3; bytes 2-3 a
    // big-endian 10-bit unsigned field at bit offset 2; byte 4 the invalidation byte (bit 5
    // invalidates the first field).
    let n = 200usize;
    let mut records = Vec::new();
    let mut want_a = Vec::new();
    let mut want_b = Vec::new();
    for i in 0..n {
        let a: i32 = (i as i32 * 37 % 4096) - 2048;
        let b: u32 = (i as u32 * 13) % 1024;
        let invalid = i % 17 == 0;
        let le = ((a as u32 & 0xfff) << 3) as u16;
        let be = ((b << 2) as u16).to_be_bytes();
        records.extend_from_slice(&le.to_le_bytes());
        records.extend_from_slice(&be);
        records.push(if invalid { 1 << 5 } else { 0 });
        want_a.push(if invalid {
            f64::NAN
        } else {
            a as f64 * 0.5 + 10.0
        });
        want_b.push(b as f64);
    }
    let mut a = Cn::data("field_a", "bar", 2, 0, 12);
    a.bit_offset = 3;
    a.flags = 2;
    a.inval_bit_pos = 5;
    a.conversion = Some((1, vec![10.0, 0.5]));
    let mut b = Cn::data("field_b", "", 1, 2, 10);
    b.bit_offset = 2;
    // A virtual master: time = 0.01 s × record index + 0.5.
    let time = Cn {
        channel_type: 3,
        bit_count: 0,
        conversion: Some((1, vec![0.5, 0.01])),
        ..Cn::time()
    };
    let cg = Cg {
        acq_name: "Bits".into(),
        record_id: 0,
        cycle_count: n as u64,
        data_bytes: 4,
        inval_bytes: 1,
        flags: 0,
        channels: vec![time, a, b],
    };
    let half = records.len() / 2 / 5 * 5;
    let data = Data::Dl(vec![
        Data::Dz {
            bytes: records[..half].to_vec(),
            columns: Some(5),
            claim: None,
        },
        Data::Dz {
            bytes: records[half..].to_vec(),
            columns: None,
            claim: None,
        },
    ]);
    let (bytes, _) = Builder::file(
        "4.10",
        &[Dg {
            record_id_bytes: 0,
            groups: vec![cg],
            data,
        }],
    );
    let dir = scratch();
    let path = dir.path().join("bits.mf4");
    std::fs::write(&path, &bytes).unwrap();
    let (values, notes) = mdf4::channel_values(
        source(&path),
        "bits.mf4",
        &IngestOptions::default(),
        |_, _| true,
    )
    .unwrap();
    assert!(notes.is_empty(), "{notes:?}");
    let field = |name: &str| values.iter().find(|v| v.name == name).unwrap();
    let fa = field("field_a");
    for (i, (g, w)) in fa.values.iter().zip(&want_a).enumerate() {
        assert!(
            g == w || (g.is_nan() && w.is_nan()),
            "field_a sample {i}: {g} want {w}"
        );
    }
    assert_eq!(field("field_b").values, want_b);
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01 + 0.5).collect();
    assert_eq!(fa.time_s, t);
}

/// A mapping file names channels of any name, picks one of two of the same name by its group,
/// converts units the mapping gives; a unit of another dimension is an error.
#[test]
fn a_mapping_names_channels_and_picks_groups() {
    let rows = mdf4_build::stop_rows();
    let gps = mdf4_build::f64_group("GPS", &[("Speed", "km/h")], &rows, Data::Dt);
    // The same channel name in a second group, at 10 Hz, in m/s (half the speed: it is not the reference).
    let slow: Vec<Vec<f64>> = rows
        .iter()
        .step_by(10)
        .map(|r| vec![r[0], r[1] / 7.2])
        .collect();
    let can = mdf4_build::f64_group("CAN", &[("Speed", "m/s")], &slow, Data::Dt);
    let (bytes, _) = Builder::file("4.10", &[gps, can]);
    let dir = scratch();
    let path = dir.path().join("two.mf4");
    std::fs::write(&path, &bytes).unwrap();
    let mapping = |text: &str| IngestOptions {
        mapping: Some(Mapping::parse(text, "m.toml").unwrap()),
        ..Default::default()
    };

    let ambiguous = read_run(
        &path,
        &mapping("[signals.vehicle_speed_mps]\ncolumn = \"Speed\"\n"),
    )
    .unwrap_err();
    assert!(
        ambiguous.message.contains("2 channels of that name")
            && ambiguous.message.contains("\"GPS\""),
        "{}",
        ambiguous.message
    );

    let run = read_run(
        &path,
        &mapping("[signals.vehicle_speed_mps]\ncolumn = \"Speed\"\ngroup = \"GPS\"\n"),
    )
    .unwrap();
    assert_eq!(run.len(), rows.len());
    assert!((run.get(Signal::VehicleSpeed).unwrap()[0] - 20.0).abs() < 1e-12);
    let run = read_run(
        &path,
        &mapping("[signals.vehicle_speed_mps]\ncolumn = \"Speed\"\ngroup = \"CAN\"\n"),
    )
    .unwrap();
    assert_eq!(run.len(), slow.len());
    assert!((run.get(Signal::VehicleSpeed).unwrap()[0] - 10.0).abs() < 1e-12);
    // The mapping's unit overrides the file's of the same dimension; another dimension is an error.
    let run = read_run(
        &path,
        &mapping(
            "[signals.vehicle_speed_mps]\ncolumn = \"Speed\"\ngroup = \"CAN\"\nunit = \"mph\"\n",
        ),
    )
    .unwrap();
    assert!((run.get(Signal::VehicleSpeed).unwrap()[0] - 10.0 * 0.44704).abs() < 1e-12);
    let err = read_run(&path, &mapping("[signals.vehicle_speed_mps]\ncolumn = \"Speed\"\ngroup = \"GPS\"\n[signals.pedal_force_n]\ncolumn = \"Speed\"\ngroup = \"CAN\"\nunit = \"N\"\n")).unwrap_err();
    assert!(
        err.message.contains("unit `m/s`") && err.message.contains("measures something else"),
        "{}",
        err.message
    );
    let err = read_run(
        &path,
        &mapping("[signals.vehicle_speed_mps]\ncolumn = \"Velocity\"\n"),
    )
    .unwrap_err();
    assert!(
        err.message.contains("no channel of that name") && err.message.contains("\"Speed\""),
        "{}",
        err.message
    );
    let err = read_run(
        &path,
        &mapping("[signals.vehicle_speed_mps]\ncolumn = \"Speed\"\ngroup = \"ABS\"\n"),
    )
    .unwrap_err();
    assert!(err.message.contains("group \"ABS\""), "{}", err.message);
}

/// Without a mapping, canonical names are read with the file's units (a name's unit suffix must
/// agree with it); channels brakeval cannot read are skipped with a note naming them.
#[test]
fn canonical_names_take_the_files_units() {
    let rows: Vec<Vec<f64>> = mdf4_build::stop_rows()
        .into_iter()
        .map(|r| vec![r[0], r[1], r[1] / 3.6, 1.0])
        .collect();
    let group = mdf4_build::f64_group(
        "Vehicle",
        &[
            ("vehicle_speed", "km/h"),
            ("wheel_speed_fl_mps", "m/s"),
            ("pedal_force", ""),
        ],
        &rows,
        Data::Dt,
    );
    let (bytes, _) = Builder::file("4.10", std::slice::from_ref(&group));
    let err = read_mdf4_bytes(&bytes, "x.mf4", &IngestOptions::default()).unwrap_err();
    assert!(
        err.message.contains("pedal_force") && err.message.contains("no unit"),
        "{}",
        err.message
    );

    let mut ok = group.clone();
    ok.groups[0].channels[3].unit = "kN".into();
    // A string channel: skipped with a note.
    ok.groups[0].channels[3].data_type = 7;
    let (bytes, _) = Builder::file("4.10", &[ok]);
    let run = read_mdf4_bytes(&bytes, "x.mf4", &IngestOptions::default()).unwrap();
    assert!((run.get(Signal::VehicleSpeed).unwrap()[0] - 20.0).abs() < 1e-12);
    assert!(
        (run.get(Signal::WheelSpeed(brakeval::run::Wheel::Fl))
            .unwrap()[0]
            - 20.0)
            .abs()
            < 1e-12
    );
    assert!(!run.has(Signal::PedalForce));
    let notes = run.ingest_notes.join("\n");
    assert!(
        notes.contains("\"pedal_force\"")
            && notes.contains("string (UTF-8)")
            && notes.contains("skipped"),
        "{notes}"
    );

    let mut clash = group;
    clash.groups[0].channels[2].unit = "km/h".into();
    clash.groups[0].channels[3].unit = "N".into();
    let (bytes, _) = Builder::file("4.10", &[clash]);
    let err = read_mdf4_bytes(&bytes, "x.mf4", &IngestOptions::default()).unwrap_err();
    assert!(
        err.message.contains("wheel_speed_fl_mps") && err.message.contains("correct one of them"),
        "{}",
        err.message
    );
}
