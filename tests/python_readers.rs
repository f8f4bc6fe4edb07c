mod common;

// The logs brakeval writes, read by another implementation: the Python reference decoders
// (mcap-ros2-support parses our ros2msg schemas and decodes the CDR, mcap-protobuf-support builds
// the message classes from our FileDescriptorSet), through tests/fixtures/read_with_python.py.
// CI installs those packages (.ci/run); without them this test fails, it does not skip.

use std::process::Command;

use common::{brakeval, path_str, repo_root, scratch};

#[test]
fn python_decoders_read_every_encoding_brakeval_writes() {
    let dir = scratch();
    let mut logs = Vec::new();
    for encoding in ["json", "cdr", "protobuf"] {
        let path = dir.path().join(format!("bench_{encoding}.mcap"));
        let out = brakeval(&[
            "simulate",
            "--rig",
            "bench",
            "--surface",
            "split",
            "--rate",
            "100",
            "--encoding",
            encoding,
            "-o",
            path_str(&path),
        ]);
        assert_eq!(out.status, 0, "{}", out.stderr);
        logs.push(path);
    }
    let script = repo_root().join("tests/fixtures/read_with_python.py");
    let out = Command::new("python3")
        .arg(&script)
        .args(&logs)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "the Python decoders failed (pip install mcap mcap-ros2-support mcap-protobuf-support protobuf):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let docs: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON line per log"))
        .collect();
    assert_eq!(docs.len(), 3);
    assert_eq!(
        docs[1]["profile"], "ros2",
        "a CDR log says it is a ROS 2 recording"
    );
    let json = docs[0]["topics"].as_object().unwrap();
    assert!(json.len() >= 5, "{json:?}");
    for (doc, encoding, time_key, schema_prefix) in [
        (&docs[1], "cdr", "header.stamp", "brakeval_msgs/msg/"),
        (&docs[2], "protobuf", "timestamp", "brakeval."),
    ] {
        let topics = doc["topics"].as_object().unwrap();
        assert_eq!(
            topics.keys().collect::<Vec<_>>(),
            json.keys().collect::<Vec<_>>(),
            "{encoding}"
        );
        for (topic, want) in json {
            let got = &topics[topic];
            assert_eq!(got["encoding"], encoding);
            assert!(
                got["schema"].as_str().unwrap().starts_with(schema_prefix),
                "{topic}: {}",
                got["schema"]
            );
            assert_eq!(got["messages"], want["messages"], "{encoding} {topic}");
            for end in ["first", "last"] {
                let (want, got) = (
                    want[end].as_object().unwrap(),
                    got[end].as_object().unwrap(),
                );
                let close = |a: f64, b: f64, what: &str| {
                    assert!(
                        (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                        "{encoding} {topic} {end} {what}: {a} vs {b}"
                    )
                };
                close(
                    got[time_key].as_f64().unwrap(),
                    want["time_s"].as_f64().unwrap(),
                    time_key,
                );
                for (field, value) in want.iter().filter(|(k, _)| *k != "time_s") {
                    let got = got
                        .get(field)
                        .unwrap_or_else(|| panic!("{encoding} {topic} {end}: no field {field}"));
                    close(got.as_f64().unwrap(), value.as_f64().unwrap(), field);
                }
            }
        }
    }
}
