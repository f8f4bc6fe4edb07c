//! Hostile inputs that try to make brakeval allocate without bound: decompression bombs, records
//! and chunks that claim more than any log needs, a CSV without line ends. Each must fail with
//! exit status 2 and an error naming the byte offset, and the process's peak resident memory
//! (from `wait4`) must stay under 256 MB.

mod common;
mod mdf4_build;

use std::io::Write;
use std::path::Path;
use std::process::Stdio;

use common::{path_str, scratch};

/// The peak memory allowed on any hostile input.
const PEAK_LIMIT_BYTES: u64 = 256 << 20;

struct Outcome {
    status: i32,
    stderr: String,
    peak_rss_bytes: u64,
}

/// Run `brakeval ARGS` and measure its peak resident set size.
fn run_measured(args: &[&str], dir: &Path) -> Outcome {
    let stderr_path = dir.join("stderr.txt");
    let stderr = std::fs::File::create(&stderr_path).unwrap();
    // Forked, not vforked (see common::run_measured), so the peak is the child's own.
    let (status, peak_rss_bytes) = common::run_measured(args, Stdio::from(stderr));
    Outcome {
        status,
        stderr: std::fs::read_to_string(&stderr_path).unwrap(),
        peak_rss_bytes,
    }
}

fn assert_refused(out: &Outcome, fragments: &[&str]) {
    assert!(
        !out.stderr.contains("panicked"),
        "brakeval panicked:\n{}",
        out.stderr
    );
    assert_eq!(
        out.status, 2,
        "expected exit status 2; stderr:\n{}",
        out.stderr
    );
    for f in fragments {
        assert!(
            out.stderr.contains(f),
            "stderr lacks {f:?}:\n{}",
            out.stderr
        );
    }
    assert!(
        out.peak_rss_bytes < PEAK_LIMIT_BYTES,
        "peak memory {} MB, over {} MB; stderr:\n{}",
        out.peak_rss_bytes >> 20,
        PEAK_LIMIT_BYTES >> 20,
        out.stderr
    );
    eprintln!(
        "peak memory {:.1} MB: {}",
        out.peak_rss_bytes as f64 / 1e6,
        out.stderr.lines().next().unwrap_or("")
    );
}

// --- MCAP records, written by hand so that they can lie ---------------------------------------

fn record(opcode: u8, body: &[u8], out: &mut Vec<u8>) {
    out.push(opcode);
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(body);
}

fn string(s: &str, out: &mut Vec<u8>) {
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

fn header(out: &mut Vec<u8>) {
    out.extend_from_slice(b"\x89MCAP0\r\n");
    let mut body = Vec::new();
    string("", &mut body);
    string("hostile", &mut body);
    record(0x01, &body, out);
}

/// A chunk record whose header claims `declared` uncompressed bytes.
fn chunk(declared: u64, compression: &str, data: &[u8], out: &mut Vec<u8>) {
    let mut body = Vec::new();
    body.extend_from_slice(&0u64.to_le_bytes()); // message start time
    body.extend_from_slice(&0u64.to_le_bytes()); // message end time
    body.extend_from_slice(&declared.to_le_bytes());
    body.extend_from_slice(&0u32.to_le_bytes()); // no CRC
    string(compression, &mut body);
    body.extend_from_slice(&(data.len() as u64).to_le_bytes());
    body.extend_from_slice(data);
    record(0x06, &body, out);
}

fn footer(out: &mut Vec<u8>) {
    record(0x02, &[0u8; 20], out);
    out.extend_from_slice(b"\x89MCAP0\r\n");
}

/// `bytes` zeros, zstd-compressed in a stream (never held whole).
fn zstd_zeros(bytes: u64) -> Vec<u8> {
    let mut encoder = zstd::stream::write::Encoder::new(Vec::new(), 3).unwrap();
    let piece = vec![0u8; 1 << 20];
    for _ in 0..bytes >> 20 {
        encoder.write_all(&piece).unwrap();
    }
    encoder.finish().unwrap()
}

fn lz4_zeros(bytes: u64) -> Vec<u8> {
    let mut encoder = lz4::EncoderBuilder::new().build(Vec::new()).unwrap();
    let piece = vec![0u8; 1 << 20];
    for _ in 0..bytes >> 20 {
        encoder.write_all(&piece).unwrap();
    }
    let (out, result) = encoder.finish();
    result.unwrap();
    out
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> String {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path_str(&path).to_string()
}

fn zstd_bomb_claiming_a_small_chunk(dir: &Path) {
    // A chunk that claims 100 bytes and decompresses to 3 GiB.
    let mut file = Vec::new();
    header(&mut file);
    let at = file.len();
    chunk(100, "zstd", &zstd_zeros(3 << 30), &mut file);
    footer(&mut file);
    assert!(file.len() < 200_000, "the bomb is {} bytes", file.len());
    let path = write(dir, "bomb.mcap", &file);
    let out = run_measured(&["metrics", &path], dir);
    assert_refused(
        &out,
        &[&format!("byte offset {at}"), "100 bytes its header says"],
    );
}

fn zstd_bomb_claiming_the_largest_chunk_accepted(dir: &Path) {
    let mut file = Vec::new();
    header(&mut file);
    let at = file.len();
    chunk(
        brakeval::ingest::mcap::MAX_CHUNK_BYTES,
        "zstd",
        &zstd_zeros(1 << 30),
        &mut file,
    );
    footer(&mut file);
    let path = write(dir, "bomb.mcap", &file);
    let out = run_measured(&["metrics", &path], dir);
    assert_refused(
        &out,
        &[&format!("byte offset {at}"), "decompresses to more than"],
    );
}

fn lz4_bomb(dir: &Path) {
    let mut file = Vec::new();
    header(&mut file);
    let at = file.len();
    chunk(1000, "lz4", &lz4_zeros(512 << 20), &mut file);
    footer(&mut file);
    let path = write(dir, "bomb.mcap", &file);
    let out = run_measured(&["metrics", &path], dir);
    assert_refused(
        &out,
        &[&format!("byte offset {at}"), "decompresses to more than"],
    );
}

fn chunk_claiming_a_terabyte(dir: &Path) {
    let mut file = Vec::new();
    header(&mut file);
    let at = file.len();
    chunk(1 << 40, "zstd", &zstd_zeros(1 << 20), &mut file);
    footer(&mut file);
    let path = write(dir, "big.mcap", &file);
    for command in ["metrics", "inspect"] {
        let out = run_measured(&[command, &path], dir);
        assert_refused(
            &out,
            &[
                &format!("byte offset {at}"),
                "1099511627776 uncompressed bytes",
                "32 MiB",
            ],
        );
    }
}

fn record_claiming_more_than_the_file(dir: &Path) {
    let mut file = Vec::new();
    header(&mut file);
    let at = file.len();
    file.push(0x03); // a schema record
    file.extend_from_slice(&(u64::MAX - 3).to_le_bytes());
    file.extend_from_slice(&[0u8; 64]);
    let path = write(dir, "claims.mcap", &file);
    let out = run_measured(&["metrics", &path], dir);
    assert_refused(&out, &[&format!("byte offset {at}"), "claims"]);
}

/// Honest chunks, each declaring its true size, of messages that brakeval reads: the file is
/// small and decodes to far more samples than a file of its size may.
fn honest_chunks_that_expand_without_end(dir: &Path) {
    let mut file = Vec::new();
    header(&mut file);
    let mut schema = Vec::new();
    schema.extend_from_slice(&1u16.to_le_bytes());
    string("brakeval.Vehicle", &mut schema);
    string("jsonschema", &mut schema);
    schema.extend_from_slice(&2u32.to_le_bytes());
    schema.extend_from_slice(b"{}");
    record(0x03, &schema, &mut file);
    let mut channel = Vec::new();
    channel.extend_from_slice(&1u16.to_le_bytes()); // channel id
    channel.extend_from_slice(&1u16.to_le_bytes()); // schema id
    string("/vehicle", &mut channel);
    string("json", &mut channel);
    channel.extend_from_slice(&0u32.to_le_bytes()); // no metadata
    record(0x04, &channel, &mut file);
    // One chunk's records: the same message over and over, up to the largest chunk accepted.
    let payload = br#"{"time_s":1.0,"vehicle_speed_mps":13.9}"#;
    let mut message = vec![1, 0, 0, 0, 0, 0];
    message.extend_from_slice(&[0u8; 16]); // log and publish time
    message.extend_from_slice(payload);
    let mut records = Vec::new();
    while records.len() + message.len() + 9 <= brakeval::ingest::mcap::MAX_CHUNK_BYTES as usize {
        record(0x05, &message, &mut records);
    }
    let compressed = zstd::bulk::compress(&records, 19).unwrap();
    let declared = records.len() as u64;
    drop(records);
    let first = file.len();
    for _ in 0..60 {
        chunk(declared, "zstd", &compressed, &mut file);
    }
    footer(&mut file);
    assert!(file.len() < 4_000_000, "the file is {} bytes", file.len());
    let path = write(dir, "expands.mcap", &file);
    drop(file);
    let out = run_measured(&["metrics", &path], dir);
    assert_refused(
        &out,
        &["byte offset", "decompression bomb", "--memory-limit"],
    );
    // The error comes before the end: the chunks after it are never decoded.
    let offset: u64 = out
        .stderr
        .split("byte offset ")
        .nth(1)
        .and_then(|s| s.split(':').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        offset > first as u64 && offset < first as u64 + 59 * compressed.len() as u64,
        "{}",
        out.stderr
    );
}

fn csv_without_line_ends(dir: &Path) {
    let mut text = b"time_s,vehicle_speed_mps\n0,1\n".to_vec();
    let at = text.len();
    text.extend(std::iter::repeat_n(b'1', 40 << 20));
    let path = write(dir, "one_line.csv", &text);
    let out = run_measured(&["metrics", &path], dir);
    assert_refused(&out, &[&format!("byte offset {at}"), "longer than 1 MiB"]);
}

fn vbo_without_line_ends(dir: &Path) {
    let mut text = b"File created on 23/12/2026 @ 12:00:00\n[header]\ntime\nvelocity kmh\n[data]\n120000.00 010.000\n".to_vec();
    let at = text.len();
    text.extend(std::iter::repeat_n(b'1', 40 << 20));
    let path = write(dir, "one_line.vbo", &text);
    for command in ["metrics", "inspect"] {
        let out = run_measured(&[command, &path], dir);
        assert_refused(&out, &[&format!("byte offset {at}"), "longer than 1 MiB"]);
    }
}

// --- MDF4 files, built by hand (tests/mdf4_build) -----------------------------------------

/// A zlib stream of `bytes` zero bytes, made in pieces.
fn zlib_zeros(bytes: u64) -> Vec<u8> {
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    let zeros = vec![0u8; 1 << 20];
    let mut left = bytes;
    while left > 0 {
        let n = left.min(zeros.len() as u64) as usize;
        z.write_all(&zeros[..n]).unwrap();
        left -= n as u64;
    }
    z.finish().unwrap()
}

/// One sorted data group of f64 time and f64 `vehicle_speed` (km/h) records.
fn mdf4_speed_group(cycle_count: u64, data: mdf4_build::Data) -> mdf4_build::Dg {
    let mut dg = mdf4_build::f64_group("Speed", &[("vehicle_speed", "km/h")], &[], |_| data);
    dg.groups[0].cycle_count = cycle_count;
    dg
}

/// The data section of a DZ block of `zipped` deflate data that states `claim` bytes.
fn mdf4_dz(claim: u64, zipped: &[u8]) -> Vec<u8> {
    let mut data = b"DT".to_vec();
    data.extend_from_slice(&[0, 0, 0, 0, 0, 0]);
    data.extend_from_slice(&claim.to_le_bytes());
    data.extend_from_slice(&(zipped.len() as u64).to_le_bytes());
    data.extend_from_slice(zipped);
    data
}

fn mdf4_dz_claiming_a_small_size(dir: &Path) {
    // A DZ block that states 160 bytes and inflates to 2 GiB, after the file's other blocks.
    let (bytes, at) =
        mdf4_build::Builder::file("4.10", &[mdf4_speed_group(10, mdf4_build::Data::None)]);
    let mut b = mdf4_build::Builder { bytes };
    let dz = b.block(b"DZ", &[], &mdf4_dz(160, &zlib_zeros(2 << 30)));
    b.patch_link(at.dg[0], 2, dz);
    assert!(
        b.bytes.len() < 4 << 20,
        "the bomb is {} bytes",
        b.bytes.len()
    );
    let path = write(dir, "bomb.mf4", &b.bytes);
    let out = run_measured(&["metrics", &path], dir);
    assert_refused(
        &out,
        &[
            &format!("the DZ block at byte offset {dz}"),
            "for 160 inflated ones",
        ],
    );
}

fn mdf4_cg_claiming_billions_of_records(dir: &Path) {
    let records = mdf4_build::f64_records(&mdf4_build::stop_rows());
    let (file, at) = mdf4_build::Builder::file(
        "4.10",
        &[mdf4_speed_group(
            4_000_000_000,
            mdf4_build::Data::Dt(records),
        )],
    );
    let path = write(dir, "billions.mf4", &file);
    let out = run_measured(&["metrics", &path], dir);
    assert_refused(
        &out,
        &[
            &format!("the DG block at byte offset {}", at.dg[0]),
            "states 4000000000 records",
            "hold 301",
        ],
    );
}

fn mdf4_honest_dz_blocks_that_expand_without_end(dir: &Path) {
    // 100 DZ blocks in a DL list, each honestly inflating to 4 MiB of zero records: 400 MiB of
    // samples from a file of a few hundred kB.
    let block = 4u64 << 20;
    let part = mdf4_dz(block, &zlib_zeros(block));
    let (bytes, at) = mdf4_build::Builder::file(
        "4.10",
        &[mdf4_speed_group(100 * block / 16, mdf4_build::Data::None)],
    );
    let mut b = mdf4_build::Builder { bytes };
    let dzs: Vec<u64> = (0..100).map(|_| b.block(b"DZ", &[], &part)).collect();
    let mut links = vec![0u64];
    links.extend(&dzs);
    let mut dl = vec![0u8; 4];
    dl.extend_from_slice(&(dzs.len() as u32).to_le_bytes());
    for k in 0..dzs.len() as u64 {
        dl.extend_from_slice(&(k * block).to_le_bytes());
    }
    let dl_at = b.block(b"DL", &links, &dl);
    b.patch_link(at.dg[0], 2, dl_at);
    assert!(
        b.bytes.len() < 2 << 20,
        "the file is {} bytes",
        b.bytes.len()
    );
    let path = write(dir, "expands.mf4", &b.bytes);
    let out = run_measured(&["metrics", &path], dir);
    assert_refused(&out, &["DZ block at byte offset", "decompression bomb"]);
}

/// One test runs every case in turn, so that no other test's buffers are held when a case's
/// process starts (a child's peak memory counts what its parent holds at the fork).
#[test]
fn hostile_inputs_fail_cleanly_within_bounded_memory() {
    let dir = scratch();
    type Case = (&'static str, fn(&Path));
    let cases: [Case; 11] = [
        (
            "zstd bomb claiming a small chunk",
            zstd_bomb_claiming_a_small_chunk,
        ),
        (
            "zstd bomb claiming the largest chunk accepted",
            zstd_bomb_claiming_the_largest_chunk_accepted,
        ),
        ("lz4 bomb", lz4_bomb),
        ("chunk claiming a terabyte", chunk_claiming_a_terabyte),
        (
            "record claiming more than the file",
            record_claiming_more_than_the_file,
        ),
        (
            "honest chunks that expand without end",
            honest_chunks_that_expand_without_end,
        ),
        ("CSV without line ends", csv_without_line_ends),
        ("VBOX without line ends", vbo_without_line_ends),
        (
            "MDF4 DZ block claiming a small size",
            mdf4_dz_claiming_a_small_size,
        ),
        (
            "MDF4 channel group claiming billions of records",
            mdf4_cg_claiming_billions_of_records,
        ),
        (
            "MDF4 honest DZ blocks that expand without end",
            mdf4_honest_dz_blocks_that_expand_without_end,
        ),
    ];
    for (name, case) in cases {
        eprintln!("{name}:");
        case(dir.path());
    }
}
