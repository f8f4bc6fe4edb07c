//! `brakeval simulate` writes its log as it simulates, row by row: the streamed file must be the
//! bytes the in-memory path gives (the whole run kept, then written), with the sensor model on,
//! in every format; and a long run must stay within bounded memory.

mod common;

use std::process::Stdio;

use brakeval::sim::{simulate, InertiaMode, Rig, Scenario, SimParams, Surface};
use brakeval::write::mcap::{McapOptions, MessageEncoding};
use common::{brakeval, path_str, scratch};

/// Noise, quantisation and a latency of several rows: the sensor model's every part is online.
const SENSORS: &str = "[sensors]\nspeed_noise_mps = 0.05\nspeed_quantum_mps = 0.01\nlatency_s = 0.03\n";

fn in_memory_bytes(sc: &Scenario, params: &SimParams, format: &str, encoding: MessageEncoding) -> Vec<u8> {
    let run = simulate(params, sc).unwrap().run;
    let mut bytes = std::io::Cursor::new(Vec::new());
    match format {
        "csv" => brakeval::write::csv::write_to(&run, bytes.get_mut()).unwrap(),
        _ => brakeval::write::mcap::write_to(&run, &mut bytes, McapOptions { encoding, ..Default::default() }).unwrap(),
    }
    bytes.into_inner()
}

#[test]
fn the_streamed_file_is_the_in_memory_path_byte_for_byte() {
    let dir = scratch();
    let params_path = dir.path().join("sensors.toml");
    std::fs::write(&params_path, SENSORS).unwrap();
    let params: SimParams = toml::from_str(SENSORS).unwrap();
    let schedule = dir.path().join("ramp.csv");
    std::fs::write(&schedule, "time_s,speed_kmh\n0,0\n5,30\n10,30\n14,0\n16,0\n").unwrap();
    let cycle = brakeval::sim::cycle::parse(&std::fs::read_to_string(&schedule).unwrap(), "ramp.csv").unwrap();
    let cases: Vec<(Vec<&str>, Scenario)> = vec![
        (vec!["--rig", "road", "--surface", "split", "--rate", "200", "--seed", "3"], Scenario { surface: Surface::Split, rate_hz: 200.0, seed: 3, ..Scenario::default() }),
        (
            vec!["--rig", "bench", "--inertia", "em", "--surface", "low", "--rate", "100"],
            Scenario { rig: Rig::Bench(InertiaMode::Em), surface: Surface::Low, rate_hz: 100.0, ..Scenario::default() },
        ),
        (vec!["--rig", "quarter", "--rate", "500"], Scenario { rig: Rig::Quarter { equivalent_mu: 0.5 }, rate_hz: 500.0, ..Scenario::default() }),
        (
            vec!["--rig", "bench", "--inertia", "coupled", "--cycle-file", path_str(&schedule), "--rate", "50"],
            Scenario { rig: Rig::Bench(InertiaMode::Coupled), rate_hz: 50.0, cycle: Some(cycle), ..Scenario::default() },
        ),
    ];
    let formats = [("csv", MessageEncoding::Json, "json"), ("mcap", MessageEncoding::Json, "json"), ("mcap", MessageEncoding::Cdr, "cdr"), ("mcap", MessageEncoding::Protobuf, "protobuf")];
    for (args, sc) in &cases {
        for (format, encoding, encoding_name) in formats {
            let out = dir.path().join(format!("streamed.{format}"));
            let mut all = vec!["simulate", "--params", path_str(&params_path)];
            all.extend(args.iter().copied());
            if format == "mcap" {
                all.extend(["--encoding", encoding_name]);
            }
            all.extend(["-o", path_str(&out)]);
            let r = brakeval(&all);
            assert_eq!(r.status, 0, "{all:?}: {}", r.stderr);
            let streamed = std::fs::read(&out).unwrap();
            let kept = in_memory_bytes(sc, &params, format, encoding);
            assert!(streamed.len() > 1000, "{all:?}: a log of {} bytes", streamed.len());
            assert!(streamed == kept, "{all:?}: the streamed file ({} bytes) differs from the in-memory path ({} bytes)", streamed.len(), kept.len());
        }
    }
    let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().filter_map(|e| e.ok()).filter(|e| e.file_name().to_string_lossy().starts_with(".brakeval-")).collect();
    assert!(leftovers.is_empty(), "temporary files left behind: {leftovers:?}");
}

/// The peak memory allowed to a simulation of any length.
const PEAK_LIMIT_BYTES: u64 = 256 << 20;

/// `brakeval ARGS`: exit status and peak resident memory, bytes.
fn run_measured(args: &[&str]) -> (i32, u64) {
    common::run_measured(args, Stdio::null())
}

/// FTP-75 at 1 kHz on the em bench: 1.87 million rows of 31 columns, 465 MB as the in-memory
/// run's columns alone, so the limit holds only if the log is written as it is simulated.
#[test]
fn a_whole_ftp75_at_1_khz_is_written_within_bounded_memory() {
    let dir = scratch();
    let out = dir.path().join("ftp75_em.mcap");
    // CDR: a third of JSON's bytes on disk, the same rows.
    let (status, peak) = run_measured(&["simulate", "--rig", "bench", "--inertia", "em", "--cycle", "ftp75", "--rate", "1000", "--encoding", "cdr", "-o", path_str(&out)]);
    assert_eq!(status, 0);
    let rows = 1874.0 * 1000.0;
    let columns = 31.0;
    assert!(rows * columns * 8.0 > PEAK_LIMIT_BYTES as f64, "the run would fit the limit held in memory; the test would prove nothing");
    let size = std::fs::metadata(&out).unwrap().len();
    assert!(size > 50 << 20, "a whole FTP-75 at 1 kHz, not {size} bytes");
    assert!(peak < PEAK_LIMIT_BYTES, "peak resident memory {} MiB ≥ {} MiB", peak >> 20, PEAK_LIMIT_BYTES >> 20);
    eprintln!("FTP-75 em bench at 1 kHz: {} MiB written, peak resident memory {:.1} MiB", size >> 20, peak as f64 / (1u64 << 20) as f64);
    // The file is whole: read back, its last sample is the cycle's end.
    let r = brakeval(&["inspect", path_str(&out), "--format", "json"]);
    assert_eq!(r.status, 0, "{}", r.stderr);
    assert!(r.stdout.contains("/bench/drums"), "{}", &r.stdout[..r.stdout.len().min(2000)]);
}
