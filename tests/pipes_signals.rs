//! Closed pipes and interrupts: `brakeval … | head` ends quietly, and Ctrl-C leaves no partial
//! output file behind.

mod common;

use std::os::fd::{FromRawFd, OwnedFd};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{path_str, scratch, write_mcap, LogSpec, Profile};

/// A pipe whose reader has gone already: every write to it fails with `EPIPE`.
fn closed_pipe() -> Stdio {
    let mut fds = [0; 2];
    // SAFETY: `fds` has room for the two descriptors pipe() writes.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
    // SAFETY: both descriptors are fresh and owned here; the reader is closed at once.
    let (reader, writer) = unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) };
    drop(reader);
    Stdio::from(writer)
}

fn run_into_closed_pipe(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_brakeval"))
        .args(args)
        .stdout(closed_pipe())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_reader_that_goes_away_ends_the_output_quietly() {
    let dir = scratch();
    let stops = vec![Profile::new(60.0, 2.0, 6.0), Profile::new(50.0, 20.0, 5.0)];
    let logs: Vec<_> = (0..4)
        .map(|k| {
            write_mcap(
                &LogSpec {
                    duration_s: 35.0,
                    ..LogSpec::road(stops.clone(), 200.0)
                }
                .run(),
                dir.path(),
                &format!("r{k}.mcap"),
            )
        })
        .collect();
    let a = path_str(&logs[0]);
    let one = vec![Profile::new(50.0, 2.0, 6.0)];
    let bench = write_mcap(
        &LogSpec {
            duration_s: 15.0,
            ..LogSpec::bench(one.clone(), 200.0)
        }
        .run(),
        dir.path(),
        "bench.mcap",
    );
    let road = write_mcap(
        &LogSpec {
            duration_s: 15.0,
            ..LogSpec::road(one, 200.0)
        }
        .run(),
        dir.path(),
        "road.mcap",
    );
    let golden = dir.path().join("golden.csv");
    let made = Command::new(env!("CARGO_BIN_EXE_brakeval"))
        .args([
            "metrics",
            path_str(&road),
            "--format",
            "csv",
            "-o",
            path_str(&golden),
        ])
        .status()
        .unwrap();
    assert!(made.success());
    let all: Vec<&str> = logs.iter().map(|p| path_str(p)).collect();
    let mut cases: Vec<Vec<&str>> = vec![
        [&["metrics"][..], &all].concat(),
        [&["metrics", "--format", "jsonl"][..], &all].concat(),
        [&["metrics", "--format", "md"][..], &all].concat(),
        vec!["compare", path_str(&bench), path_str(&road)],
        vec!["check", path_str(&golden), path_str(&road)],
        vec!["inspect", a],
    ];
    cases.push(vec!["inspect", a, "--format", "json"]);
    for args in cases {
        let (status, stderr) = run_into_closed_pipe(&args);
        assert!(!stderr.contains("panicked"), "{args:?} panicked:\n{stderr}");
        assert_eq!(status, Some(0), "{args:?}: stderr:\n{stderr}");
        assert!(!stderr.contains("error"), "{args:?}: stderr:\n{stderr}");
    }
}

#[test]
fn stderr_closed_is_no_panic() {
    // A log that fails writes its error to a stderr nobody reads; the status still says so.
    let dir = scratch();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "nothing useful\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_brakeval"))
        .args(["metrics", path_str(&bad)])
        .stdout(Stdio::null())
        .stderr(closed_pipe())
        .status()
        .unwrap();
    assert_eq!(out.code(), Some(2));
}

#[test]
fn an_interrupt_while_writing_leaves_no_partial_file() {
    let dir = scratch();
    let output = dir.path().join("ftp75.mcap");
    let mut child = Command::new(env!("CARGO_BIN_EXE_brakeval"))
        .args([
            "simulate",
            "--rig",
            "road",
            "--cycle",
            "ftp75",
            "--rate",
            "200",
            "-o",
            path_str(&output),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the output's temporary file to appear: the write has begun.
    let started = Instant::now();
    let temporary = loop {
        let found = std::fs::read_dir(dir.path())
            .unwrap()
            .flatten()
            .find(|e| e.file_name().to_string_lossy().starts_with(".brakeval-"));
        if let Some(entry) = found {
            break entry.path();
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "simulate ended before it began writing"
        );
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "no temporary file appeared"
        );
        std::thread::sleep(Duration::from_millis(2));
    };
    // SAFETY: sending a signal to our own child.
    assert_eq!(
        unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) },
        0
    );
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "interrupted simulate exits 130");
    assert!(
        !temporary.exists(),
        "the temporary file {} is left",
        temporary.display()
    );
    assert!(!output.exists(), "a partial output is left");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert!(left.is_empty(), "files left: {left:?}");
}
