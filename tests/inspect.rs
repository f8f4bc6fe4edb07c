//! `brakeval inspect`: what a log holds, the suggested mapping, and that the mapping reads the log.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use brakeval::ingest::Mapping;
use brakeval::run::{Signal, Wheel};
use common::*;
use serde_json::Value;

/// `brakeval inspect LOG --format json [--emit-map MAP]`, which must succeed.
fn inspect(log: &Path, map: Option<&Path>) -> Value {
    let mut args = vec!["inspect", path_str(log), "--format", "json"];
    if let Some(m) = map {
        args.extend(["--emit-map", path_str(m)]);
    }
    let out = brakeval(&args);
    assert_eq!(out.status, 0, "inspect failed: {}", out.stderr);
    serde_json::from_str(&out.stdout).expect("JSON on stdout")
}

fn guess<'a>(doc: &'a Value, signal: &str) -> &'a Value {
    doc["suggested_mapping"]["signals"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g["signal"] == signal)
        .unwrap_or_else(|| {
            panic!(
                "no guess for {signal}: {}",
                doc["suggested_mapping"]["toml"].as_str().unwrap()
            )
        })
}

fn column<'a>(doc: &'a Value, name: &str) -> &'a Value {
    doc["csv"]["columns"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

fn topic<'a>(doc: &'a Value, name: &str) -> &'a Value {
    doc["mcap"]["topics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["topic"] == name)
        .unwrap_or_else(|| panic!("no topic {name}"))
}

fn field<'a>(topic: &'a Value, path: &str) -> &'a Value {
    topic["fields"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["path"] == path)
        .unwrap_or_else(|| panic!("no field {path} in {topic}"))
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-12)
}

/// The figures of the log's one stop, with the mapping file.
fn one_stop(log: &Path, extra: &[&str]) -> Value {
    let stops = metrics_json(&[log], extra);
    assert_eq!(stops.len(), 1, "one stop expected");
    stops[0].clone()
}

/// Same figures, to rounding: the mapping read the log as the canonical layout reads it.
#[track_caller]
fn same_figures(a: &Value, b: &Value, keys: &[&str]) {
    for k in keys {
        assert!(
            close(num(a, k), num(b, k), 1e-6),
            "{k}: {} vs {}",
            a[k],
            b[k]
        );
    }
}

const FIGURES: &[&str] = &[
    "v0_kmh",
    "braking_time_s",
    "braking_distance_m",
    "mfdd_mps2",
    "slip_rms_pct",
];

/// A CSV as a German-locale export writes it (pandas' `sep=";"`, `decimal=","`): inspect finds
/// the delimiter and the decimal comma as the reader would read them, and its mapping, with the
/// `[csv]` section it writes, gives the figures the hand-written mapping gives.
#[test]
fn a_semicolon_csv_with_decimal_commas_is_found_and_its_mapping_reads_it() {
    let dir = scratch();
    let log = repo_root().join("tests/fixtures/csv/pandas_semicolon.csv");
    let map = dir.path().join("semicolon.toml");
    let doc = inspect(&log, Some(&map));
    assert_eq!(doc["csv"]["delimiter"], ";");
    assert_eq!(doc["csv"]["decimal_comma"], true);
    assert_eq!(doc["csv"]["header_row"], 1);
    assert_eq!(column(&doc, "Pedalkraft; Fahrer [N]")["max"], 400.0);
    let emitted = std::fs::read_to_string(&map).unwrap();
    assert!(
        emitted.contains("[csv]\ndelimiter = \";\"\ndecimal_comma = true\n"),
        "{emitted}"
    );
    let by_hand = repo_root().join("tests/fixtures/csv/pandas_semicolon.toml");
    let with_emitted = one_stop(&log, &["--map", path_str(&map)]);
    let with_hand = one_stop(&log, &["--map", path_str(&by_hand)]);
    same_figures(&with_emitted, &with_hand, FIGURES);
}

#[test]
fn a_canonical_csv_is_read_as_is_and_its_mapping_maps_nothing() {
    let dir = scratch();
    let p = Profile::new(80.0, 1.0, 7.0);
    let log = write_csv(&LogSpec::road(vec![p], 500.0).run(), dir.path(), "road.csv");
    let map = dir.path().join("road.toml");
    let doc = inspect(&log, Some(&map));
    assert_eq!(doc["format"], "csv");
    assert_eq!(
        doc["bytes"].as_u64().unwrap(),
        std::fs::metadata(&log).unwrap().len()
    );
    let header = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string();
    let names: Vec<&str> = doc["csv"]["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(names.join(","), header);
    let rows = std::fs::read_to_string(&log).unwrap().lines().count() as u64 - 1;
    assert_eq!(doc["csv"]["rows"].as_u64().unwrap(), rows);
    assert_eq!(doc["csv"]["time_column"], "time_s");
    let v = column(&doc, "vehicle_speed_mps");
    assert_eq!(v["signal"], "vehicle_speed_mps");
    assert_eq!(v["unit"], "mps");
    assert_eq!(v["non_blank"].as_u64().unwrap(), rows);
    assert!((v["rate_hz"].as_f64().unwrap() - 500.0).abs() < 1e-6);
    assert!(
        close(v["max"].as_f64().unwrap(), 80.0 / 3.6, 1e-12) && v["min"].as_f64().unwrap() == 0.0
    );
    // brake_trigger_time_s holds one cell: one non-blank, no step, no rate.
    let events = column(&doc, "brake_trigger_time_s");
    assert_eq!(
        (events["non_blank"].as_u64(), events["signal"].as_str()),
        (Some(1), Some("brake_trigger_time_s"))
    );
    assert!(events["rate_hz"].is_null());
    // Nothing to map: every signal is read by its canonical name.
    let s = &doc["suggested_mapping"];
    assert!(
        s["signals"].as_array().unwrap().is_empty() && s["time"].is_null(),
        "{s}"
    );
    assert!(s["canonical"]
        .as_array()
        .unwrap()
        .iter()
        .any(|c| c.as_str().unwrap().starts_with("vehicle_speed_mps")));
    let mapping = Mapping::load(&map).unwrap();
    assert!(mapping.signals.is_empty() && mapping.time_column.is_none());
    same_figures(
        &one_stop(&log, &["--map", path_str(&map)]),
        &one_stop(&log, &[]),
        FIGURES,
    );
}

#[test]
fn a_daq_csv_with_quoted_names_is_mapped_and_the_mapping_finds_the_stop() {
    let dir = scratch();
    let p = Profile::new(80.0, 1.0, 7.0);
    let spec = LogSpec {
        onset: Onset::Pedal,
        ..LogSpec::road(vec![p], 500.0)
    };
    let canonical = write_csv(&spec.run(), dir.path(), "canonical.csv");
    let log = dir.path().join("daq.csv");
    renamed_csv(
        &canonical,
        &log,
        &[
            ("time_s", "Time [ms]", 1000.0),
            ("vehicle_speed_mps", "Speed, GPS (km/h)", 3.6),
            ("wheel_speed_fl_mps", "WheelSpd_FL", 1.0),
            ("wheel_speed_fr_mps", "WheelSpd_FR", 1.0),
            ("wheel_speed_rl_mps", "WheelSpd_RL", 1.0),
            ("wheel_speed_rr_mps", "WheelSpd_RR", 1.0),
            ("pedal_force_n", "Pedal force, \"driver\" [N]", 1.0),
        ],
    );
    assert!(
        std::fs::read_to_string(&log)
            .unwrap()
            .starts_with("Time [ms],\"Speed, GPS (km/h)\",WheelSpd_FL"),
        "the names are quoted"
    );
    let map = dir.path().join("daq.toml");
    let doc = inspect(&log, Some(&map));
    // Names as CSV parses them: the quotes gone, the comma and the inner quotes kept.
    let names: Vec<&str> = doc["csv"]["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "Time [ms]",
            "Speed, GPS (km/h)",
            "WheelSpd_FL",
            "WheelSpd_FR",
            "WheelSpd_RL",
            "WheelSpd_RR",
            "Pedal force, \"driver\" [N]"
        ]
    );
    assert_eq!(
        (
            doc["csv"]["time_column"].as_str(),
            doc["csv"]["time_unit"].as_str()
        ),
        (Some("Time [ms]"), Some("ms"))
    );
    let speed = column(&doc, "Speed, GPS (km/h)");
    assert_eq!(speed["unit"], "kmh");
    assert!(speed["signal"].is_null());
    assert!(
        (speed["rate_hz"].as_f64().unwrap() - 500.0).abs() < 1e-6,
        "the rate in Hz from the ms column: {}",
        speed["rate_hz"]
    );
    assert!(close(speed["max"].as_f64().unwrap(), 80.0, 1e-12));

    let s = &doc["suggested_mapping"];
    assert_eq!(s["time"]["column"], "Time [ms]");
    assert_eq!(s["time"]["unit"], "ms");
    assert_eq!(
        guess(&doc, "vehicle_speed_mps")["column"],
        "Speed, GPS (km/h)"
    );
    assert_eq!(guess(&doc, "vehicle_speed_mps")["unit"], "kmh");
    for w in ["fl", "fr", "rl", "rr"] {
        let g = guess(&doc, &format!("wheel_speed_{w}_mps"));
        assert_eq!(g["column"], format!("WheelSpd_{}", w.to_uppercase()));
        assert!(
            g["unit"].is_null() && g["why"].as_str().unwrap().contains("mps assumed"),
            "{g}"
        );
    }
    assert_eq!(guess(&doc, "pedal_force_n")["unit"], "n");
    let not_found: Vec<&str> = s["not_found"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert!(
        not_found.contains(&"brake_trigger") && not_found.contains(&"accel_x_mps2"),
        "{not_found:?}"
    );

    // The file written is the one shown, a mapping brakeval loads, and it reads the log as the
    // canonical layout reads it.
    assert_eq!(
        std::fs::read_to_string(&map).unwrap(),
        s["toml"].as_str().unwrap()
    );
    let mapping = Mapping::load(&map).unwrap();
    assert_eq!(mapping.time_column.as_deref(), Some("Time [ms]"));
    assert!(close(
        mapping.signal(Signal::VehicleSpeed).unwrap().to_si,
        1.0 / 3.6,
        1e-15
    ));
    assert_eq!(
        mapping
            .signal(Signal::PedalForce)
            .unwrap()
            .column
            .as_deref(),
        Some("Pedal force, \"driver\" [N]")
    );
    let stop = one_stop(&log, &["--map", path_str(&map)]);
    same_figures(&stop, &one_stop(&canonical, &[]), FIGURES);
    assert!(
        (num(&stop, "braking_time_s") - p.braking_time_s(0.5)).abs() < 0.005,
        "{}",
        stop["braking_time_s"]
    );
}

/// Messages per topic, counted by the mcap crate's own reader.
fn count_messages(path: &Path) -> BTreeMap<String, u64> {
    let bytes = std::fs::read(path).unwrap();
    let mut counts = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        *counts.entry(m.unwrap().channel.topic.clone()).or_default() += 1;
    }
    counts
}

#[test]
fn an_mcap_from_another_writer_shows_its_topics_fields_and_metadata() {
    let log = repo_root().join("tests/fixtures/py_reference_zstd.mcap");
    let truth: Value = serde_json::from_str(
        &std::fs::read_to_string(repo_root().join("tests/fixtures/py_reference.json")).unwrap(),
    )
    .unwrap();
    let dir = scratch();
    let map = dir.path().join("py.toml");
    let doc = inspect(&log, Some(&map));
    assert_eq!(doc["format"], "mcap");
    let m = &doc["mcap"];
    assert!(
        m["library"].as_str().unwrap().starts_with("mcap-python"),
        "{}",
        m["library"]
    );
    let counts = count_messages(&log);
    assert_eq!(
        m["messages"].as_u64().unwrap(),
        counts.values().sum::<u64>()
    );
    for (name, rate_key) in [
        ("/vehicle", "vehicle_rate_hz"),
        ("/wheels", "wheel_rate_hz"),
        ("/brake", "brake_rate_hz"),
    ] {
        let t = topic(&doc, name);
        assert_eq!(t["messages"].as_u64(), counts.get(name).copied(), "{name}");
        assert_eq!(
            (
                t["message_encoding"].as_str(),
                t["schema_encoding"].as_str()
            ),
            (Some("json"), Some("jsonschema"))
        );
        let rate = t["rate_hz"].as_f64().unwrap();
        assert!(
            (rate - truth[rate_key].as_f64().unwrap()).abs() < 1e-6,
            "{name}: {rate} Hz"
        );
        assert_eq!(t["first_log_time_ns"].as_u64(), Some(0), "{name}");
        assert!(t["decoder_error"].is_null() && t["decode_errors"] == 0);
    }
    let v = field(topic(&doc, "/vehicle"), "vehicle_speed_mps");
    assert_eq!(
        (v["kind"].as_str(), v["unit"].as_str()),
        (Some("number"), Some("mps"))
    );
    assert!(
        close(
            v["max"].as_f64().unwrap(),
            truth["v0_mps"].as_f64().unwrap(),
            1e-12
        ) && v["min"].as_f64().unwrap() == 0.0
    );
    let time = field(topic(&doc, "/vehicle"), "time_s");
    assert!(
        (time["max"].as_f64().unwrap() - truth["log_end_s"].as_f64().unwrap()).abs() < 0.01,
        "{time}"
    );
    assert_eq!(
        field(topic(&doc, "/brake"), "pedal_force_n")["max"].as_f64(),
        truth["pedal_force_max_n"].as_f64()
    );
    let meta = m["metadata"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["name"] == "brakeval.run")
        .expect("brakeval.run");
    assert_eq!(meta["entries"]["condition"], "high");
    assert_eq!(meta["entries"]["source"], "road");
    // brakeval reads this log as it is: the mapping maps nothing and changes nothing.
    let s = &doc["suggested_mapping"];
    assert!(s["signals"].as_array().unwrap().is_empty(), "{s}");
    assert_eq!(s["canonical"].as_array().unwrap().len(), 9, "{s}");
    assert!(Mapping::load(&map).unwrap().signals.is_empty());
    let stop = one_stop(&log, &["--map", path_str(&map)]);
    same_figures(&stop, &one_stop(&log, &[]), FIGURES);
    assert!((num(&stop, "braking_time_s") - 2.4867).abs() < 0.001);
    // The table names the same things.
    let out = brakeval(&["inspect", path_str(&log)]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    for needle in [
        "/vehicle",
        "/wheels",
        "/brake",
        "vehicle_speed_mps",
        "brakeval.run",
        "Suggested mapping",
    ] {
        assert!(
            out.stdout.contains(needle),
            "the table lacks {needle}:\n{}",
            out.stdout
        );
    }
}

/// A run as a ROS-style stack records it in JSON: an Odometry topic, wheel speeds as an array of
/// four, a brake message with a switch and a nested pedal force, an IMU; every message timed by
/// its `header.stamp` ({sec, nanosec}).
fn ros_style_json_mcap(run: &brakeval::run::Run, path: &Path) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("ros2")
        .create(file)
        .unwrap();
    let channel = |w: &mut mcap::Writer<_>, topic: &str, schema: &str| {
        let s = w
            .add_schema(schema, "jsonschema", br#"{"type":"object"}"#)
            .unwrap();
        w.add_channel(s, topic, "json", &BTreeMap::new()).unwrap()
    };
    let odom = channel(&mut w, "/odom", "nav_msgs/msg/Odometry");
    let wheels = channel(&mut w, "/vehicle/wheel_speeds", "acme_msgs/msg/WheelSpeeds");
    let brake = channel(&mut w, "/vehicle/brake", "acme_msgs/msg/Brake");
    let imu = channel(&mut w, "/imu", "sensor_msgs/msg/Imu");
    let speed = run.get(Signal::VehicleSpeed).unwrap();
    let pedal = run.get(Signal::PedalForce).unwrap();
    let n = run.time_s.len();
    let mut sequence = 0;
    for i in 0..n {
        let t = run.time_s[i];
        let ns = (t * 1e9).round() as u64;
        let header = format!(
            r#"{{"stamp":{{"sec":{},"nanosec":{}}},"frame_id":"base_link"}}"#,
            ns / 1_000_000_000,
            ns % 1_000_000_000
        );
        let (lo, hi) = (i.saturating_sub(1), (i + 1).min(n - 1));
        let accel = (speed[hi] - speed[lo]) / (run.time_s[hi] - run.time_s[lo]);
        let wheel: Vec<String> = Wheel::ALL
            .iter()
            .map(|&w| format!("{}", run.get(Signal::WheelSpeed(w)).unwrap()[i]))
            .collect();
        let messages = [
            (
                odom,
                format!(
                    r#"{{"header":{header},"child_frame_id":"base_link","twist":{{"twist":{{"linear":{{"x":{},"y":0.0,"z":0.0}},"angular":{{"x":0.0,"y":0.0,"z":0.01}}}}}}}}"#,
                    speed[i]
                ),
            ),
            (
                wheels,
                format!(r#"{{"header":{header},"speeds":[{}]}}"#, wheel.join(",")),
            ),
            (
                brake,
                format!(
                    r#"{{"header":{header},"brake_switch":{},"pedal":{{"force_n":{}}}}}"#,
                    pedal[i] >= 50.0,
                    pedal[i]
                ),
            ),
            (
                imu,
                format!(
                    r#"{{"header":{header},"linear_acceleration":{{"x":{accel},"y":0.1,"z":9.81}}}}"#
                ),
            ),
        ];
        for (channel_id, text) in messages {
            sequence += 1;
            let h = mcap::records::MessageHeader {
                channel_id,
                sequence,
                log_time: ns,
                publish_time: ns,
            };
            w.write_to_known_channel(&h, text.as_bytes()).unwrap();
        }
    }
    w.finish().unwrap();
}

#[test]
fn a_json_mcap_with_nested_fields_is_mapped_to_its_topics_and_the_mapping_finds_the_stop() {
    let dir = scratch();
    let p = Profile::new(80.0, 1.0, 7.0);
    let run = LogSpec {
        onset: Onset::Pedal,
        ..LogSpec::road(vec![p], 200.0)
    }
    .run();
    let log = dir.path().join("ros_style.mcap");
    ros_style_json_mcap(&run, &log);
    let map = dir.path().join("ros_style.toml");
    let doc = inspect(&log, Some(&map));
    assert_eq!(doc["mcap"]["profile"], "ros2");
    let n = run.time_s.len() as u64;
    for name in ["/odom", "/vehicle/wheel_speeds", "/vehicle/brake", "/imu"] {
        let t = topic(&doc, name);
        assert_eq!(t["messages"].as_u64(), Some(n), "{name}");
        assert!(
            (t["rate_hz"].as_f64().unwrap() - 200.0).abs() < 1e-3,
            "{name}: {}",
            t["rate_hz"]
        );
        let stamp = field(t, "header.stamp");
        assert_eq!(stamp["kind"], "time");
        // Ranges come from the sample of messages: past the first 1000, every 2nd one.
        let last = run.time_s[run.time_s.len() - 1];
        assert!(
            (last - stamp["max"].as_f64().unwrap()).abs() <= 2.0 / 200.0 + 1e-9,
            "{stamp}"
        );
        assert!(stamp["min"].as_f64().unwrap().abs() < 1e-9);
    }
    let odom = topic(&doc, "/odom");
    assert_eq!(odom["schema_name"], "nav_msgs/msg/Odometry");
    let x = field(odom, "twist.twist.linear.x");
    assert_eq!(
        (x["kind"].as_str(), x["unit"].as_str()),
        (Some("number"), Some("mps")),
        "ROS units"
    );
    assert!(close(x["max"].as_f64().unwrap(), 80.0 / 3.6, 1e-12));
    let wheels = topic(&doc, "/vehicle/wheel_speeds");
    for i in 0..4 {
        field(wheels, &format!("speeds[{i}]"));
    }
    assert_eq!(
        field(topic(&doc, "/vehicle/brake"), "brake_switch")["kind"],
        "bool"
    );

    let s = &doc["suggested_mapping"];
    let source = |signal: &str| {
        let g = guess(&doc, signal);
        (
            g["topic"].as_str().unwrap().to_string(),
            g["field"].as_str().unwrap().to_string(),
        )
    };
    assert_eq!(
        source("vehicle_speed_mps"),
        ("/odom".into(), "twist.twist.linear.x".into())
    );
    assert_eq!(guess(&doc, "vehicle_speed_mps")["unit"], "mps");
    assert!(guess(&doc, "vehicle_speed_mps")["why"]
        .as_str()
        .unwrap()
        .contains("ROS messages are in SI units"));
    for (i, w) in ["fl", "fr", "rl", "rr"].iter().enumerate() {
        let name = format!("wheel_speed_{w}_mps");
        assert_eq!(
            source(&name),
            ("/vehicle/wheel_speeds".into(), format!("speeds[{i}]"))
        );
        assert!(guess(&doc, &name)["why"]
            .as_str()
            .unwrap()
            .contains("order fl, fr, rl, rr is assumed"));
    }
    assert_eq!(
        source("brake_trigger"),
        ("/vehicle/brake".into(), "brake_switch".into())
    );
    assert_eq!(
        source("pedal_force_n"),
        ("/vehicle/brake".into(), "pedal.force_n".into())
    );
    assert_eq!(guess(&doc, "pedal_force_n")["unit"], "n");
    assert_eq!(
        source("accel_x_mps2"),
        ("/imu".into(), "linear_acceleration.x".into())
    );
    // header.stamp is read by default: no [time] section.
    assert!(s["time"].is_null());
    assert!(
        s["toml"]
            .as_str()
            .unwrap()
            .contains("header.stamp is its time"),
        "{}",
        s["toml"]
    );

    let mapping = Mapping::load(&map).unwrap();
    assert_eq!(
        mapping
            .signal(Signal::WheelSpeed(Wheel::Rl))
            .unwrap()
            .field
            .as_deref(),
        Some("speeds[2]")
    );
    // Read through the mapping, the log gives the figures of the same run in brakeval's layout.
    let stop = one_stop(&log, &["--map", path_str(&map)]);
    let canonical = write_mcap(&run, dir.path(), "canonical.mcap");
    same_figures(&stop, &one_stop(&canonical, &[]), FIGURES);
    assert_eq!(
        stop["wheels"]["rl"]["slip_rms_pct"]
            .as_f64()
            .map(|v| (v * 1e6).round()),
        one_stop(&canonical, &[])["wheels"]["rl"]["slip_rms_pct"]
            .as_f64()
            .map(|v| (v * 1e6).round())
    );
}

#[test]
fn json_keys_are_stable() {
    let dir = scratch();
    let csv = write_csv(
        &LogSpec::road(vec![Profile::new(60.0, 1.0, 7.0)], 100.0).run(),
        dir.path(),
        "r.csv",
    );
    let mcap = write_mcap(
        &LogSpec::road(vec![Profile::new(60.0, 1.0, 7.0)], 100.0).run(),
        dir.path(),
        "r.mcap",
    );
    let keys = |v: &Value| v.as_object().unwrap().keys().cloned().collect::<Vec<_>>();
    for (log, format) in [(&csv, "csv"), (&mcap, "mcap")] {
        let doc = inspect(log, None);
        assert_eq!(
            keys(&doc),
            [
                "brakeval",
                "bytes",
                "csv",
                "file",
                "format",
                "mcap",
                "schema",
                "suggested_mapping"
            ]
        );
        assert_eq!(doc["schema"], 1);
        assert_eq!(doc["format"], format);
        assert!(doc[if format == "csv" { "mcap" } else { "csv" }].is_null());
        assert_eq!(
            keys(&doc["suggested_mapping"]),
            ["canonical", "not_found", "signals", "time", "toml"]
        );
    }
    let doc = inspect(&csv, None);
    assert_eq!(
        keys(&doc["csv"]),
        [
            "columns",
            "decimal_comma",
            "delimiter",
            "header_row",
            "rows",
            "time_column",
            "time_unit",
            "units_row"
        ]
    );
    assert_eq!(
        keys(&doc["csv"]["columns"][0]),
        [
            "held",
            "max",
            "min",
            "name",
            "non_blank",
            "note",
            "numbers",
            "quantum",
            "rate_hz",
            "signal",
            "unit",
            "update_rate_hz"
        ]
    );
    let doc = inspect(&mcap, None);
    assert_eq!(
        keys(&doc["mcap"]),
        [
            "attachments",
            "chunks",
            "library",
            "messages",
            "metadata",
            "profile",
            "topics"
        ]
    );
    assert_eq!(
        keys(&doc["mcap"]["topics"][0]),
        [
            "channel_id",
            "decode_errors",
            "decoder_error",
            "fields",
            "first_decode_error",
            "first_log_time_ns",
            "last_log_time_ns",
            "leaves_not_listed",
            "message_encoding",
            "messages",
            "messages_visited",
            "rate_hz",
            "schema_encoding",
            "schema_name",
            "topic"
        ]
    );
    assert_eq!(
        keys(&doc["mcap"]["topics"][0]["fields"][0]),
        [
            "count",
            "held",
            "kind",
            "max",
            "min",
            "path",
            "quantum",
            "unit",
            "update_rate_hz"
        ]
    );
    let doc = inspect(&repo_root().join("tests/fixtures/mdf4/named.mf4"), None);
    assert_eq!(
        keys(&doc),
        [
            "brakeval",
            "bytes",
            "csv",
            "file",
            "format",
            "mcap",
            "mdf4",
            "schema",
            "suggested_mapping"
        ]
    );
    assert_eq!(
        keys(&doc["mdf4"]),
        ["groups", "notes", "program", "tags", "version"]
    );
    assert_eq!(
        keys(&doc["mdf4"]["groups"][0]),
        ["acq_name", "channels", "first_s", "label", "last_s", "rate_hz", "records", "source"]
    );
    assert_eq!(
        keys(&doc["mdf4"]["groups"][0]["channels"][0]),
        [
            "held",
            "max",
            "min",
            "name",
            "quantum",
            "readable",
            "signal",
            "source",
            "unit",
            "update_rate_hz"
        ]
    );
}

#[track_caller]
fn assert_exit_2(args: &[&str], fragments: &[&str]) {
    let out = brakeval(args);
    assert!(!out.stderr.contains("panicked"), "{}", out.stderr);
    assert_eq!(out.status, 2, "{args:?}: {}", out.stderr);
    for f in fragments {
        assert!(out.stderr.contains(f), "stderr lacks {f:?}: {}", out.stderr);
    }
}

#[test]
fn what_is_not_a_log_or_is_cut_short_is_exit_2_naming_the_file_and_offset() {
    let dir = scratch();
    let png = dir.path().join("picture.png");
    std::fs::write(&png, b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR").unwrap();
    assert_exit_2(&["inspect", path_str(&png)], &[path_str(&png), "NUL"]);
    let text = dir.path().join("notes.txt");
    std::fs::write(&text, "these are my notes\nnothing here is a log\n").unwrap();
    assert_exit_2(
        &["inspect", path_str(&text)],
        &[path_str(&text), "not a CSV header row"],
    );
    let empty = dir.path().join("empty.csv");
    std::fs::write(&empty, "").unwrap();
    assert_exit_2(&["inspect", path_str(&empty)], &[path_str(&empty), "empty"]);
    let ragged = dir.path().join("ragged.csv");
    std::fs::write(&ragged, "t,v\n0,1\n1,2,3\n").unwrap();
    assert_exit_2(
        &["inspect", path_str(&ragged)],
        &[path_str(&ragged), "row 3"],
    );

    let bytes = std::fs::read(repo_root().join("tests/fixtures/py_reference_zstd.mcap")).unwrap();
    for cut in [bytes.len() / 2, bytes.len() - 5, 5] {
        let path: PathBuf = dir.path().join(format!("cut_{cut}.mcap"));
        std::fs::write(&path, &bytes[..cut]).unwrap();
        assert_exit_2(
            &["inspect", path_str(&path)],
            &[path_str(&path), "byte", "truncated"],
        );
    }
    // A damaged chunk: a byte of the first chunk's compressed records flipped.
    let mut damaged = bytes.clone();
    let mut pos = 8;
    while damaged[pos] != 0x06 {
        pos += 9 + u64::from_le_bytes(damaged[pos + 1..pos + 9].try_into().unwrap()) as usize;
    }
    let chunk_len = u64::from_le_bytes(damaged[pos + 1..pos + 9].try_into().unwrap()) as usize;
    damaged[pos + 9 + chunk_len * 3 / 4] ^= 0x55;
    let path = dir.path().join("damaged.mcap");
    std::fs::write(&path, &damaged).unwrap();
    assert_exit_2(
        &["inspect", path_str(&path)],
        &[path_str(&path), &format!("the chunk at byte offset {pos}")],
    );

    let good = write_csv(
        &LogSpec::road(vec![Profile::new(60.0, 1.0, 7.0)], 100.0).run(),
        dir.path(),
        "good.csv",
    );
    assert_exit_2(
        &[
            "inspect",
            path_str(&good),
            "--emit-map",
            "/nonexistent-dir/m.toml",
        ],
        &["/nonexistent-dir/m.toml"],
    );
    assert_exit_2(
        &["inspect", path_str(&good), "--format", "csv"],
        &["--format"],
    );
    assert_exit_2(
        &["inspect", path_str(&dir.path().join("missing.csv"))],
        &["missing.csv"],
    );
}

#[test]
fn messages_that_do_not_decode_are_counted_and_a_channel_without_a_decoder_is_named() {
    let dir = scratch();
    let path = dir.path().join("mixed.mcap");
    let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    let mut w = mcap::WriteOptions::new().create(file).unwrap();
    let json = w.add_schema("acme.Speed", "jsonschema", b"{}").unwrap();
    let speed = w
        .add_channel(json, "/speed", "json", &BTreeMap::new())
        .unwrap();
    let other = w
        .add_channel(0, "/custom", "x-acme-binary", &BTreeMap::new())
        .unwrap();
    for (i, text) in [
        r#"{"v_kmh": 10}"#,
        "not json",
        r#"{"v_kmh": 30}"#,
        r#"{"v_kmh": 20}"#,
    ]
    .iter()
    .enumerate()
    {
        let ns = i as u64 * 10_000_000;
        for channel_id in [speed, other] {
            let h = mcap::records::MessageHeader {
                channel_id,
                sequence: i as u32,
                log_time: ns,
                publish_time: ns,
            };
            w.write_to_known_channel(&h, text.as_bytes()).unwrap();
        }
    }
    w.finish().unwrap();
    let doc = inspect(&path, None);
    let t = topic(&doc, "/speed");
    assert_eq!(
        (
            t["messages"].as_u64(),
            t["messages_visited"].as_u64(),
            t["decode_errors"].as_u64()
        ),
        (Some(4), Some(4), Some(1))
    );
    assert!(
        t["first_decode_error"]
            .as_str()
            .unwrap()
            .starts_with("message 2 (log time 10000000 ns)"),
        "{}",
        t["first_decode_error"]
    );
    assert!((t["rate_hz"].as_f64().unwrap() - 100.0).abs() < 1e-9);
    let v = field(t, "v_kmh");
    assert_eq!(
        (
            v["count"].as_u64(),
            v["min"].as_f64(),
            v["max"].as_f64(),
            v["unit"].as_str()
        ),
        (Some(3), Some(10.0), Some(30.0), Some("kmh"))
    );
    let c = topic(&doc, "/custom");
    assert_eq!(c["messages"].as_u64(), Some(4));
    assert!(c["schema_name"].is_null() && c["fields"].as_array().unwrap().is_empty());
    assert!(
        c["decoder_error"]
            .as_str()
            .unwrap()
            .contains("x-acme-binary"),
        "{}",
        c["decoder_error"]
    );
    // The speed is found by its name and unit even on a topic of its own.
    assert_eq!(guess(&doc, "vehicle_speed_mps")["field"], "v_kmh");
    assert_eq!(guess(&doc, "vehicle_speed_mps")["unit"], "kmh");
    let toml = doc["suggested_mapping"]["toml"].as_str().unwrap();
    assert!(
        toml.contains("/custom (channel 2) is not decoded"),
        "{toml}"
    );
}

#[test]
fn a_stop_is_written_as_json_and_a_drive_cycle_as_cdr_unless_told() {
    let dir = scratch();
    let schedule = dir.path().join("ramp.csv");
    std::fs::write(
        &schedule,
        "time_s,speed_kmh\n0,0\n5,30\n10,30\n14,0\n16,0\n",
    )
    .unwrap();
    let cases: [(&[&str], &str); 3] = [
        (&["--rig", "road", "--rate", "100"], "json"),
        (
            &[
                "--rig",
                "bench",
                "--cycle-file",
                path_str(&schedule),
                "--rate",
                "50",
            ],
            "cdr",
        ),
        (
            &[
                "--rig",
                "bench",
                "--cycle-file",
                path_str(&schedule),
                "--rate",
                "50",
                "--encoding",
                "json",
            ],
            "json",
        ),
    ];
    for (i, (args, expected)) in cases.iter().enumerate() {
        let log = dir.path().join(format!("log_{i}.mcap"));
        let mut all = vec!["simulate"];
        all.extend(args.iter().copied());
        all.extend(["-o", path_str(&log)]);
        let r = brakeval(&all);
        assert_eq!(r.status, 0, "{all:?}: {}", r.stderr);
        let doc = inspect(&log, None);
        assert_eq!(
            topic(&doc, "/vehicle")["message_encoding"].as_str(),
            Some(*expected),
            "{all:?}"
        );
    }
}

#[test]
fn brakevals_own_logs_in_every_encoding_need_no_mapping() {
    let dir = scratch();
    for (encoding, time_field, schema_encoding) in [
        ("json", "time_s", "jsonschema"),
        ("cdr", "header.stamp", "ros2msg"),
        ("protobuf", "timestamp", "protobuf"),
    ] {
        let log = dir.path().join(format!("road_{encoding}.mcap"));
        let r = brakeval(&[
            "simulate",
            "--rig",
            "road",
            "--surface",
            "high",
            "--encoding",
            encoding,
            "-o",
            path_str(&log),
        ]);
        assert_eq!(r.status, 0, "{}", r.stderr);
        let map = dir.path().join(format!("road_{encoding}.toml"));
        let doc = inspect(&log, Some(&map));
        let vehicle = topic(&doc, "/vehicle");
        assert_eq!(
            (
                vehicle["message_encoding"].as_str(),
                vehicle["schema_encoding"].as_str()
            ),
            (Some(encoding), Some(schema_encoding))
        );
        assert!(
            vehicle["decoder_error"].is_null() && vehicle["decode_errors"] == 0,
            "{vehicle}"
        );
        let time = field(vehicle, time_field);
        assert_eq!(
            time["kind"],
            if encoding == "json" { "number" } else { "time" },
            "{encoding}"
        );
        assert!(
            close(
                field(vehicle, "vehicle_speed_mps")["max"].as_f64().unwrap(),
                50.0 / 3.6,
                1e-9
            ),
            "{encoding}"
        );
        let s = &doc["suggested_mapping"];
        assert!(
            s["signals"].as_array().unwrap().is_empty() && s["time"].is_null(),
            "{encoding}: {s}"
        );
        assert!(
            s["toml"]
                .as_str()
                .unwrap()
                .contains(&format!("each message's {time_field} is its time")),
            "{}",
            s["toml"]
        );
        same_figures(
            &one_stop(&log, &["--map", path_str(&map)]),
            &one_stop(&log, &[]),
            FIGURES,
        );
    }
}

fn vbo_channel<'a>(doc: &'a Value, name: &str) -> &'a Value {
    doc["vbo"]["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no VBOX channel {name}"))
}

#[test]
fn a_vbox_log_shows_its_channels_real_update_rates_and_steps_and_its_mapping_finds_the_stop() {
    let dir = scratch();
    let log = repo_root().join("tests/fixtures/vbo/synthetic_pitbox.vbo");
    let map = dir.path().join("vbox.toml");
    let doc = inspect(&log, Some(&map));
    assert_eq!(doc["format"], "vbo");
    assert_eq!(doc["vbo"]["rows"], 202, "every row, the repeated one too");
    assert!((doc["vbo"]["rate_hz"].as_f64().unwrap() - 25.0).abs() < 1e-6);
    // Header name, short name, unit (in the name, or from [channel units] for the last 22).
    let speed = vbo_channel(&doc, "velocity kmh");
    assert_eq!(
        (
            speed["short_name"].as_str(),
            speed["unit"].as_str(),
            speed["signal"].as_str()
        ),
        (Some("velocity"), Some("km/h"), Some("vehicle_speed_mps"))
    );
    assert!(
        (speed["update_rate_hz"].as_f64().unwrap() - 25.0).abs() < 1e-6 && speed["held"] == false,
        "{speed}"
    );
    let pressure = vbo_channel(&doc, "Brake_Pressure_Front");
    assert_eq!(pressure["unit"], "bar");
    assert_eq!(pressure["standard"], false);
    // The CAN pressure is held across the 25 Hz rows and updates at 10 Hz, in 0.01 bar steps.
    assert_eq!(pressure["held"], true, "{pressure}");
    let hz = pressure["update_rate_hz"].as_f64().unwrap();
    assert!((hz - 10.0).abs() < 0.5, "{hz}");
    assert_eq!(pressure["quantum"].as_f64(), Some(0.01));
    assert_eq!(vbo_channel(&doc, "Engine_Speed")["unit"], "RPM");
    assert_eq!(vbo_channel(&doc, "sampleperiod")["unit"], Value::Null);
    assert_eq!(
        doc["vbo"]["tags"]["vbox.unit_info.type"],
        "VBVDHD2-V12 2cam HDMI 25Hz"
    );
    // The mapping: the CAN pressure by its VBOX name; the combined acceleration is left out.
    let p = guess(&doc, "brake_pressure_fl_pa");
    assert_eq!(
        (p["column"].as_str(), p["unit"].as_str()),
        (Some("Brake_Pressure_Front"), Some("bar"))
    );
    let toml = doc["suggested_mapping"]["toml"].as_str().unwrap();
    assert!(
        doc["suggested_mapping"]["signals"]
            .as_array()
            .unwrap()
            .iter()
            .all(|g| g["signal"] != "accel_x_mps2"),
        "{toml}"
    );
    assert!(
        toml.contains("\"ComboAcc\" is left out: it is never negative"),
        "{toml}"
    );
    assert!(doc["suggested_mapping"]["canonical"]
        .as_array()
        .unwrap()
        .iter()
        .any(|c| c == "vehicle_speed_mps (channel velocity kmh)"));
    // The file it writes reads the log and finds the stop.
    let stops = metrics_json(
        &[&log],
        &[
            "--map",
            path_str(&map),
            "--stop-speed",
            "3",
            "--repair-time",
        ],
    );
    assert_eq!(stops.len(), 1);
    assert!(
        (num(&stops[0], "mfdd_mps2") - 6.0).abs() < 0.01,
        "{}",
        stops[0]["mfdd_mps2"]
    );
}

#[test]
fn a_channel_that_is_never_negative_is_a_magnitude_not_the_longitudinal_acceleration() {
    let dir = scratch();
    let path = dir.path().join("log.csv");
    let mut text = String::from("Time [s],Speed GPS (km/h),combo_acc_g,AccelY\n");
    for i in 0..200 {
        let t = i as f64 * 0.01;
        text.push_str(&format!(
            "{t},{},{},{}\n",
            60.0 - 20.0 * t,
            0.6 + 0.01 * (i % 7) as f64,
            -0.1 + 0.001 * i as f64
        ));
    }
    std::fs::write(&path, text).unwrap();
    let doc = inspect(&path, None);
    let toml = doc["suggested_mapping"]["toml"].as_str().unwrap();
    assert!(
        doc["suggested_mapping"]["signals"]
            .as_array()
            .unwrap()
            .iter()
            .all(|g| g["signal"] != "accel_x_mps2"),
        "{toml}"
    );
    assert!(
        toml.contains("column \"combo_acc_g\" is left out: it is never negative"),
        "{toml}"
    );
    // A signed one with the same name is mapped.
    let signed = std::fs::read_to_string(&path)
        .unwrap()
        .replacen("0.6", "-0.6", 1);
    std::fs::write(&path, signed).unwrap();
    let doc = inspect(&path, None);
    assert_eq!(guess(&doc, "accel_x_mps2")["column"], "combo_acc_g");
}

fn mdf4_channel<'a>(doc: &'a Value, group: &str, name: &str) -> &'a Value {
    let groups = doc["mdf4"]["groups"].as_array().unwrap();
    let g = groups
        .iter()
        .find(|g| g["acq_name"] == group)
        .unwrap_or_else(|| panic!("no channel group {group}"));
    g["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no channel {name} in {group}"))
}

#[test]
fn an_mdf4_log_from_asammdf_shows_its_groups_rates_and_steps_and_its_mapping_finds_the_stop() {
    // tests/fixtures/mdf4/make_named.py: a stop from 80 km/h at 6 m/s², t0 = 1 s, channels named
    // as a CAN logger names them, the vehicle speed in two groups.
    let dir = scratch();
    let log = repo_root().join("tests/fixtures/mdf4/named.mf4");
    let map = dir.path().join("named.toml");
    let doc = inspect(&log, Some(&map));
    assert_eq!(doc["format"], "mdf4");
    assert_eq!(doc["mdf4"]["version"], "4.10");
    assert_eq!(doc["mdf4"]["tags"]["author"], "Test driver");
    let groups = doc["mdf4"]["groups"].as_array().unwrap();
    let rate = |name: &str| {
        groups.iter().find(|g| g["acq_name"] == name).unwrap()["rate_hz"]
            .as_f64()
            .unwrap()
    };
    assert!(
        (rate("ESP_01") - 50.0).abs() < 1e-6
            && (rate("GPS") - 10.0).abs() < 1e-6
            && (rate("Brake_01") - 100.0).abs() < 1e-6
    );
    let speed = mdf4_channel(&doc, "ESP_01", "VehicleSpeed");
    assert_eq!(speed["unit"], "km/h");
    assert!(
        (speed["max"].as_f64().unwrap() - 80.0).abs() < 1e-4 && speed["min"] == 0.0,
        "{speed}"
    );
    // The pressure: 0.1 bar counts of a 10 Hz CAN signal held across 100 Hz samples.
    let pressure = mdf4_channel(&doc, "Brake_01", "BrkPrs_FL");
    assert_eq!(pressure["held"], true, "{pressure}");
    assert!(
        (pressure["update_rate_hz"].as_f64().unwrap() - 10.0).abs() < 0.5,
        "{pressure}"
    );
    assert!(
        (pressure["quantum"].as_f64().unwrap() - 0.1).abs() < 1e-9,
        "{pressure}"
    );
    // Nothing is read without a mapping; the suggestion maps the speed (naming its group, since
    // two groups have a VehicleSpeed), the pressure and the switch, and leaves out the magnitude.
    assert!(doc["suggested_mapping"]["canonical"]
        .as_array()
        .unwrap()
        .is_empty());
    let toml = doc["suggested_mapping"]["toml"].as_str().unwrap();
    let v = guess(&doc, "vehicle_speed_mps");
    assert_eq!(
        (v["column"].as_str(), v["unit"].as_str()),
        (Some("VehicleSpeed"), Some("kmh")),
        "{toml}"
    );
    assert!(
        v["group"]
            .as_str()
            .is_some_and(|g| g == "ESP_01" || g == "GPS"),
        "{toml}"
    );
    let p = guess(&doc, "brake_pressure_fl_pa");
    assert_eq!(
        (p["column"].as_str(), p["unit"].as_str()),
        (Some("BrkPrs_FL"), Some("bar")),
        "{toml}"
    );
    assert_eq!(
        guess(&doc, "wheel_speed_rr_mps")["column"],
        "WhlSpd_RR",
        "{toml}"
    );
    assert!(
        toml.contains("\"AccMagnitude\" is left out: it is never negative"),
        "{toml}"
    );
    // The file it writes reads the log, and the stop's figures are the closed form's.
    let stops = metrics_json(&[&log], &["--map", path_str(&map)]);
    assert_eq!(stops.len(), 1, "{toml}");
    let (v0, a, vs) = (80.0 / 3.6, 6.0, 0.5 / 3.6);
    assert!(
        (num(&stops[0], "mfdd_mps2") - a).abs() < 1e-3,
        "{}",
        stops[0]["mfdd_mps2"]
    );
    assert!(
        (num(&stops[0], "braking_time_s") - (v0 - vs) / a).abs() < 0.02,
        "{}",
        stops[0]["braking_time_s"]
    );
    // The table names every group and its channels.
    let out = brakeval(&["inspect", path_str(&log)]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    for text in [
        "MDF 4.10",
        "group \"ESP_01\"",
        "group \"Brake_01\"",
        "BrkPrs_FL",
        "10 held",
    ] {
        assert!(out.stdout.contains(text), "{text} not in:\n{}", out.stdout);
    }
}
