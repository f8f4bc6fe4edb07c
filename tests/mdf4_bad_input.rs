//! Damaged and hostile MDF4 files through the CLI: each exits with status 2, never panics, and
//! the message names the file, the block and its byte offset.

mod common;
mod mdf4_build;

use std::path::{Path, PathBuf};

use common::{assert_bad, metrics, path_str, scratch};
use mdf4_build::{patch_link, stop_rows, Builder, Data, Dg, Offsets};

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// A stop in one sorted data group: time, `vehicle_speed` (km/h) and `pedal_force` (N, 300 N
/// from the onset at 0.5 s).
fn stop_group(data: impl FnOnce(Vec<u8>) -> Data) -> Dg {
    let rows: Vec<Vec<f64>> = stop_rows()
        .into_iter()
        .map(|r| vec![r[0], r[1], if r[0] < 0.5 { 0.0 } else { 300.0 }])
        .collect();
    mdf4_build::f64_group(
        "Vehicle",
        &[("vehicle_speed", "km/h"), ("pedal_force", "N")],
        &rows,
        data,
    )
}

fn stop_file() -> (Vec<u8>, Offsets) {
    Builder::file("4.10", &[stop_group(Data::Dt)])
}

#[test]
fn a_sound_hand_built_file_reads() {
    let dir = scratch();
    let (bytes, _) = stop_file();
    let path = write(dir.path(), "good.mf4", &bytes);
    let out = metrics(&[&path], &["--format", "json"]);
    assert_eq!(out.status, 0, "{}", out.stderr);
    assert!(out.stdout.contains("\"stops\""), "{}", out.stdout);
}

#[test]
fn a_link_outside_the_file() {
    let dir = scratch();
    let (mut bytes, at) = stop_file();
    let cn = at.cn[0][0][1];
    let len = bytes.len() as u64;
    patch_link(&mut bytes, cn, 2, len + 4096);
    let path = write(dir.path(), "link.mf4", &bytes);
    assert_bad(
        &metrics(&[&path], &[]),
        &[
            path_str(&path),
            &format!("the CN block at byte offset {cn}"),
            "cn_tx_name",
            &format!("byte offset {}", len + 4096),
            "outside the file",
        ],
    );
}

#[test]
fn loops_in_the_dg_and_cn_lists() {
    let dir = scratch();
    let (mut bytes, at) =
        Builder::file("4.10", &[stop_group(Data::Dt), stop_group(|_| Data::None)]);
    patch_link(&mut bytes, at.dg[1], 0, at.dg[0]);
    let path = write(dir.path(), "dg_loop.mf4", &bytes);
    assert_bad(
        &metrics(&[&path], &[]),
        &[
            path_str(&path),
            "DG list loops",
            &format!("the DG block at byte offset {}", at.dg[1]),
            &format!("byte offset {}", at.dg[0]),
        ],
    );

    let (mut bytes, at) = stop_file();
    let cns = &at.cn[0][0];
    patch_link(&mut bytes, cns[2], 0, cns[0]);
    let path = write(dir.path(), "cn_loop.mf4", &bytes);
    assert_bad(
        &metrics(&[&path], &[]),
        &[
            path_str(&path),
            "CN list loops",
            &format!("the CN block at byte offset {}", cns[2]),
        ],
    );

    // A DL list whose next link points back to itself.
    let (mut bytes, at) = Builder::file("4.10", &[stop_group(|r| Data::Dl(vec![Data::Dt(r)]))]);
    let dl = *at.data[0].last().unwrap();
    patch_link(&mut bytes, dl, 0, dl);
    let path = write(dir.path(), "dl_loop.mf4", &bytes);
    assert_bad(
        &metrics(&[&path], &[]),
        &[
            path_str(&path),
            "DL list loops",
            &format!("the DL block at byte offset {dl}"),
        ],
    );
}

#[test]
fn a_dz_block_that_inflates_past_its_stated_size() {
    let dir = scratch();
    let (bytes, at) = Builder::file(
        "4.10",
        &[stop_group(|r| {
            let claim = Some(r.len() as u64 - 24);
            Data::Dz {
                bytes: r,
                columns: Some(24),
                claim,
            }
        })],
    );
    let dz = at.data[0][0];
    let path = write(dir.path(), "dz.mf4", &bytes);
    assert_bad(
        &metrics(&[&path], &[]),
        &[
            path_str(&path),
            &format!("the DZ block at byte offset {dz}"),
            "inflates to more than",
        ],
    );
    // Damaged deflate data.
    let mut broken = bytes.clone();
    let at = dz as usize + 24 + 24 + 10;
    broken[at..at + 8].copy_from_slice(&[0xff; 8]);
    let path = write(dir.path(), "dz_broken.mf4", &broken);
    assert_bad(
        &metrics(&[&path], &[]),
        &[
            path_str(&path),
            &format!("the DZ block at byte offset {dz}"),
        ],
    );
}

#[test]
fn a_record_longer_than_its_data_block() {
    let dir = scratch();
    let (bytes, at) = Builder::file(
        "4.10",
        &[stop_group(|mut r| {
            r.truncate(r.len() - 8);
            Data::Dt(r)
        })],
    );
    let dt = at.data[0][0];
    let path = write(dir.path(), "record.mf4", &bytes);
    assert_bad(
        &metrics(&[&path], &[]),
        &[
            path_str(&path),
            "end inside a record",
            &format!("the DT block at byte offset {dt}"),
            "16 bytes of a record of 24 bytes",
        ],
    );
    // A group that claims more records than its data holds (whole records).
    let (bytes, at) = Builder::file(
        "4.10",
        &[stop_group(|mut r| {
            r.truncate(r.len() - 24 * 10);
            Data::Dt(r)
        })],
    );
    let path = write(dir.path(), "count.mf4", &bytes);
    assert_bad(
        &metrics(&[&path], &[]),
        &[
            path_str(&path),
            &format!("the DG block at byte offset {}", at.dg[0]),
            "states 301 records",
            "hold 291",
        ],
    );
}

#[test]
fn conversions_and_data_types_it_does_not_read() {
    let dir = scratch();
    let map = write(
        dir.path(),
        "map.toml",
        b"[signals.pedal_force_n]\ncolumn = \"pedal_force\"\n",
    );
    for (what, edit, fragment) in [
        (
            "algebraic",
            (|g: &mut Dg| g.groups[0].channels[2].conversion = Some((3, vec![]))) as fn(&mut Dg),
            "algebraic",
        ),
        (
            "unknown conversion",
            |g: &mut Dg| g.groups[0].channels[2].conversion = Some((42, vec![])),
            "cc_type 42",
        ),
        (
            "byte array",
            |g: &mut Dg| g.groups[0].channels[2].data_type = 10,
            "byte array",
        ),
        (
            "unknown data type",
            |g: &mut Dg| g.groups[0].channels[2].data_type = 77,
            "cn_data_type 77",
        ),
        (
            "odd float",
            |g: &mut Dg| g.groups[0].channels[2].bit_count = 24,
            "float of 24 bits",
        ),
    ] {
        let mut group = stop_group(Data::Dt);
        edit(&mut group);
        let (bytes, at) = Builder::file("4.10", &[group]);
        let cn = at.cn[0][0][2];
        let path = write(
            dir.path(),
            &format!("{}.mf4", what.replace(' ', "_")),
            &bytes,
        );
        // Mapped: an error naming the channel and its block.
        assert_bad(
            &metrics(&[&path], &["--map", path_str(&map)]),
            &[
                path_str(&path),
                "\"pedal_force\"",
                &format!("CN block at byte offset {cn}"),
                fragment,
            ],
        );
        // Not mapped: the channel is skipped with a note, the stop measured (timed by speed, as
        // the log has no other onset then).
        let out = metrics(&[&path], &["--format", "json", "--start-speed", "60"]);
        assert_eq!(out.status, 0, "{what}: {}", out.stderr);
        assert!(
            out.stdout.contains("pedal_force") && out.stdout.contains("skipped"),
            "{what}: {}",
            out.stdout
        );
    }
}

#[test]
fn a_file_cut_in_the_middle_of_a_block() {
    let dir = scratch();
    let (bytes, at) = stop_file();
    // The DG block is the last one written: the file ends 30 bytes into it.
    let dg = at.dg[0];
    assert_eq!(bytes.len() as u64, dg + 64);
    let path = write(dir.path(), "cut.mf4", &bytes[..dg as usize + 30]);
    assert_bad(
        &metrics(&[&path], &[]),
        &[
            path_str(&path),
            &format!("the DG block at byte offset {dg} claims 64 bytes"),
            "past the end of the file",
        ],
    );
    // Cut inside a block header: the link to it is refused.
    let path = write(dir.path(), "cut_header.mf4", &bytes[..dg as usize + 10]);
    assert_bad(
        &metrics(&[&path], &[]),
        &[
            path_str(&path),
            "hd_dg_first",
            &format!("byte offset {dg}"),
            "truncated",
        ],
    );
    let path = write(dir.path(), "cut_id.mf4", &bytes[..40]);
    assert_bad(
        &metrics(&[&path], &[]),
        &[path_str(&path), "ID block", "truncated"],
    );
    // Cut inside the data (the blocks after it are gone too).
    let dt = at.data[0][0];
    let path = write(dir.path(), "cut_data.mf4", &bytes[..dt as usize + 100]);
    assert_bad(
        &metrics(&[&path], &[]),
        &[path_str(&path), "byte offset", "truncated"],
    );
}

#[test]
fn versions_and_formats_it_does_not_read() {
    let dir = scratch();
    let (bytes, _) = stop_file();
    let mut v3 = bytes.clone();
    v3[8..16].copy_from_slice(b"3.30    ");
    let path = write(dir.path(), "old.mdf", &v3);
    assert_bad(
        &metrics(&[&path], &[]),
        &[path_str(&path), "MDF version 3.30", "MDF 3.x", "convert"],
    );
    let mut unfinished = bytes.clone();
    unfinished[..8].copy_from_slice(b"UnFinMF ");
    let path = write(dir.path(), "open.mf4", &unfinished);
    assert_bad(
        &metrics(&[&path], &[]),
        &[path_str(&path), "UnFinMF", "finalise"],
    );
    let path = write(
        dir.path(),
        "fake.mf4",
        b"time_s,vehicle_speed_mps\n0,1\n1,0\n",
    );
    assert_bad(
        &metrics(&[&path], &[]),
        &[path_str(&path), "not an MDF4 file"],
    );
    let mut wrong = bytes.clone();
    wrong[64..68].copy_from_slice(b"##XX");
    let path = write(dir.path(), "no_hd.mf4", &wrong);
    assert_bad(
        &metrics(&[&path], &[]),
        &[path_str(&path), "byte offset 64", "HD"],
    );
}

#[test]
fn a_record_id_no_group_has() {
    let dir = scratch();
    let mut group = stop_group(Data::Dt);
    group.record_id_bytes = 1;
    group.groups[0].record_id = 3;
    // Records without their IDs: the first byte of the first time (0.0) reads as ID 0.
    let (bytes, at) = Builder::file("4.10", &[group]);
    let path = write(dir.path(), "ids.mf4", &bytes);
    assert_bad(
        &metrics(&[&path], &[]),
        &[
            path_str(&path),
            "record ID 0",
            &format!("the DT block at byte offset {}", at.data[0][0]),
            "at byte 0 of the records",
        ],
    );
}
