"""Shared fixtures: the repository's logs, logs simulated once per session, and the brakeval
command line (the release build `cargo test --release` makes), to hold the package to."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

import brakeval

REPO = Path(__file__).resolve().parents[2]
FIXTURES = REPO / "tests" / "fixtures"


def cli_binary() -> Path:
    """The brakeval binary: $BRAKEVAL_BIN, or the release build in the repository."""
    path = Path(os.environ.get("BRAKEVAL_BIN", REPO / "target" / "release" / "brakeval"))
    if not path.exists():
        pytest.fail(f"{path}: no brakeval binary; build it with `cargo build --release`")
    return path


def cli(*args: object, expect: tuple = (0,), check: bool = True) -> subprocess.CompletedProcess:
    """Run the command line; its stdout, stderr and exit status, which must be one of `expect`
    unless `check` is off."""
    done = subprocess.run(
        [str(cli_binary()), *map(str, args)], capture_output=True, text=True, cwd=REPO
    )
    if check and done.returncode not in expect:
        raise AssertionError(f"brakeval {args}: exit {done.returncode}: {done.stderr}")
    return done


def cli_json(*args: object) -> dict:
    return json.loads(cli(*args, "--format", "json").stdout)


# Every ingest format, as files another implementation wrote where there is one: MCAP from the
# Python mcap package (JSON messages), mcap-ros2-support (CDR) and mcap-protobuf-support;
# MDF4 from asammdf; a VBOX file; a DAQ's CSV read by pandas; with the mapping each needs.
FORMAT_CASES = {
    "mcap-json (python mcap)": (FIXTURES / "py_reference_zstd.mcap", {}),
    "mcap-cdr (mcap-ros2-support)": (
        FIXTURES / "ros2_reference.mcap",
        {"map": FIXTURES / "ros2_reference.toml"},
    ),
    "mcap-protobuf (mcap-protobuf-support)": (
        FIXTURES / "protobuf_reference.mcap",
        {"map": FIXTURES / "protobuf_reference.toml"},
    ),
    "mdf4 (asammdf)": (FIXTURES / "mdf4" / "stop.mf4", {}),
    "vbox": (FIXTURES / "vbo" / "synthetic_pitbox.vbo", {"start_speed": 40.0}),
    "csv (semicolon, decimal comma)": (
        FIXTURES / "csv" / "pandas_semicolon.csv",
        {"map": FIXTURES / "csv" / "pandas_semicolon.toml"},
    ),
    "csv (multi-rate)": (FIXTURES / "csv" / "pandas_multirate.csv", {}),
}


def flags(options: dict) -> list:
    """The command line's spelling of Python options: start_speed=40 is --start-speed 40."""
    out: list = []
    for key, value in options.items():
        if isinstance(value, tuple):
            value = ",".join(map(str, value))
        if value is True:
            out.append("--" + key.replace("_", "-"))
        else:
            out += ["--" + key.replace("_", "-"), value]
    return out


@pytest.fixture(scope="session")
def simulated(tmp_path_factory) -> dict:
    """Road and em-bench stops on the three surfaces, at 200 Hz, simulated once."""
    root = tmp_path_factory.mktemp("simulated")
    logs = {}
    for rig in ("road", "bench"):
        for surface in ("high", "split", "low"):
            logs[(rig, surface)] = brakeval.simulate(
                root / f"{rig}_{surface}.mcap", rig=rig, surface=surface, rate=200.0
            )
    return logs
