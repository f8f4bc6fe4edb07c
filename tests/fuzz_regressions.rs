// Inputs the fuzz targets (fuzz/, docs/fuzzing.md) crashed on once, replayed through the same
// target code in the normal test run: tests/fixtures/fuzz/TARGET/ holds those of TARGET. Each
// must now end in an error (or a result), not a panic. scripts/fuzz.sh also gives them to the
// fuzzer as seeds.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

#[allow(dead_code)]
#[path = "../fuzz/src/lib.rs"]
mod targets;

fn inputs(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/fuzz")
        .join(target);
    let mut files: Vec<PathBuf> = match std::fs::read_dir(&dir) {
        Ok(entries) => entries
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_file())
            .collect(),
        Err(_) => Vec::new(),
    };
    files.sort();
    files
}

/// Every kept input of `target` through the target; the test fails naming each input that panics.
fn replay(target: &str) {
    let (_, run) = targets::TARGETS
        .iter()
        .find(|(name, _)| *name == target)
        .expect("a fuzz target");
    let mut panicked = Vec::new();
    for path in inputs(target) {
        let bytes = std::fs::read(&path).unwrap();
        if catch_unwind(AssertUnwindSafe(|| run(&bytes))).is_err() {
            panicked.push(path.display().to_string());
        }
    }
    assert!(panicked.is_empty(), "{target}: panicked on {panicked:?}");
}

#[test]
fn every_target_has_a_test_here() {
    let source = include_str!("fuzz_regressions.rs");
    for (name, _) in targets::TARGETS {
        assert!(
            source.contains(&format!("fn {name}() {{")),
            "no regression test for fuzz target {name}"
        );
    }
    // And every kept input belongs to a target.
    for entry in
        std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz"))
            .into_iter()
            .flatten()
    {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            targets::TARGETS.iter().any(|(t, _)| *t == name),
            "tests/fixtures/fuzz/{name} is not a fuzz target"
        );
    }
}

#[test]
fn mcap_ingest() {
    replay("mcap_ingest");
}

#[test]
fn mdf4_ingest() {
    replay("mdf4_ingest");
}

#[test]
fn mcap_inspect() {
    replay("mcap_inspect");
}

#[test]
fn csv_ingest() {
    replay("csv_ingest");
}

#[test]
fn vbo_ingest() {
    replay("vbo_ingest");
}

#[test]
fn mapping() {
    replay("mapping");
}

#[test]
fn params() {
    replay("params");
}

#[test]
fn ros2_cdr() {
    replay("ros2_cdr");
}

#[test]
fn ros2_message() {
    replay("ros2_message");
}

#[test]
fn protobuf() {
    replay("protobuf");
}

#[test]
fn protobuf_message() {
    replay("protobuf_message");
}

// ---------------------------------------------------------------- what the fixes say

/// The error of `brakeval metrics` on a kept input of mcap_ingest.
fn mcap_error(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/fuzz/mcap_ingest")
        .join(name);
    let error = brakeval::ingest::read_run(&path, &Default::default())
        .expect_err("a damaged log")
        .to_string();
    assert!(
        error.contains(&path.display().to_string()),
        "the error names the file: {error}"
    );
    error
}

#[test]
fn a_string_length_beyond_its_record_is_an_error_before_anything_is_allocated() {
    // The mcap crate reserves the length a string claims before it reads the string: these logs
    // had it reserve 1.5 and 1.9 GB.
    // The first of them also claims an uncompressed size past the chunk limit, which is checked
    // first, from the chunk's fixed fields.
    let error = mcap_error("oom-chunk-compression-length.mcap");
    assert!(error.contains("at byte offset 39: the chunk claims 13176042152279459937 uncompressed bytes, more than brakeval accepts (32 MiB)"), "{error}");
    let error = mcap_error("oom-metadata-string-length.mcap");
    assert!(error.contains("at byte offset 664: cannot parse the record: the metadata record's metadata value 2 claims 1919311716 bytes, but only 571 of the record's 658 are left: the file is damaged"), "{error}");
}

#[test]
fn inspect_checks_the_records_inside_a_chunk_too() {
    // An attachment index inside a chunk (with the chunk's CRC right) whose name claims 909 MB:
    // the mcap crate's chunk reader parsed it, reserving that, before the CRC was checked.
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/fuzz/mcap_inspect/oom-attachment-index-in-chunk.mcap");
    let error = brakeval::inspect::inspect(&path)
        .expect_err("a damaged log")
        .to_string();
    // Named as `metrics` names it: inspect walks the records with the reader's walk.
    assert!(error.contains("at the chunk at byte offset 46, record at offset 2441 of its decompressed data: cannot parse the record: the attachment index record's name claims 908722176 bytes, but only 6104 of the record's 6148 are left"), "{error}");
}

#[test]
fn a_metadata_map_is_checked_pair_by_pair_as_the_crate_reads_it() {
    // A map whose last key ends past the map's end: the mcap crate still reads that key's value,
    // whose length (the bytes "prot") claimed 1.95 GB, and reserved it. The check walked the map
    // entry by entry and stopped at its end, before that value.
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/fuzz/mcap_inspect/oom-metadata-value-after-the-map-end.mcap");
    let error = brakeval::inspect::inspect(&path)
        .expect_err("a damaged log")
        .to_string();
    assert!(error.contains("at byte offset 42: cannot parse the record: the metadata record's metadata value 3 claims 1953460848 bytes"), "{error}");
}

#[test]
fn timestamps_decades_apart_do_not_make_a_time_base_of_them() {
    // A ROS 2 log whose mutated stamps run from -658 152 109 s to 1.7e9 s (its chunk CRCs
    // zeroed, "not computed", so that this build reads it as the fuzz build, which skips CRCs,
    // did). Found when ingest could still size a time base by the span; now the gaps are
    // bridged and noted, and the run holds about as many samples as the log has messages.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let mapping = brakeval::ingest::Mapping::load(&dir.join("ros2_reference.toml")).unwrap();
    let options = brakeval::ingest::IngestOptions {
        mapping: Some(mapping),
        ..Default::default()
    };
    let run = brakeval::ingest::read_run(
        &dir.join("fuzz/mcap_ingest/oom-timestamps-decades-apart.mcap"),
        &options,
    )
    .expect("a log with gaps");
    assert!(run.len() < 10_000, "{} samples", run.len());
    assert!(
        run.ingest_notes
            .iter()
            .any(|n| n.contains("gap(s), longest 2358152108.830 s")),
        "{:?}",
        run.ingest_notes
    );
}

#[test]
fn an_mdf4_master_time_no_clock_reads_is_an_error() {
    // A mutated master time: 6.5e170 s after 0.35 s in the 100 Hz "Speed" group. With
    // --repair-time the samples after it were dropped as not advancing, and the stop's
    // deceleration estimate then counted its grid points over 6.5e170 s: the count, cast to
    // usize and one added, overflowed. The reader now refuses such a time.
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/fuzz/mdf4_ingest/crash-master-time-6e170-s.mf4");
    for repair_time in [false, true] {
        let options = brakeval::ingest::IngestOptions {
            repair_time,
            ..Default::default()
        };
        let error = brakeval::ingest::read_run(&path, &options)
            .expect_err("a damaged log")
            .to_string();
        assert!(
            error.contains(&path.display().to_string()),
            "the error names the file: {error}"
        );
        assert!(
            error.contains("channel group \"Speed\" (CG block at byte offset 8168): its time at sample 36 is 6.458632840178382e170 s")
                && error.contains("master channel \"time\" (CN block at byte offset 7696)"),
            "{error}"
        );
    }
}

#[test]
fn a_dz_block_stating_an_inflated_length_near_2_64_is_refused_by_the_dz_limit() {
    // The bound on a DZ block's compressed length, computed from the inflated length it states
    // (18 446 744 039 349 815 296 bytes here), overflowed before the 32 MiB limit was checked.
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/fuzz/mdf4_ingest/crash-dz-inflated-length-near-2-64.mf4");
    let error = brakeval::ingest::read_run(&path, &Default::default())
        .expect_err("a damaged log")
        .to_string();
    assert!(
        error.contains("the DZ block at byte offset 3144 claims to inflate to 18446744039349815296 bytes, more than brakeval accepts for one DZ block (32 MiB)"),
        "{error}"
    );
}
