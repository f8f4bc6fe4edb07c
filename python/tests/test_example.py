"""The notebook-shaped example in examples/ runs whole, and says what it should."""

from __future__ import annotations

import runpy

import pytest

from conftest import REPO

pytest.importorskip("matplotlib")


def test_the_example_reads_judges_and_plots_a_stop(tmp_path, monkeypatch):
    monkeypatch.setenv("BRAKEVAL_EXAMPLE_DIR", str(tmp_path))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    ran = runpy.run_path(str(REPO / "examples" / "judge_a_stop.py"))
    assert ran["verdict"].verdict == "pass"
    stop = ran["stop"]
    assert stop["v0_kmh"] == pytest.approx(80.0, abs=0.5)
    # What was plotted starts before the onset, at the initial speed.
    shown = ran["shown"]
    assert shown["vehicle_speed_mps"].iloc[0] * 3.6 == pytest.approx(80.0, abs=0.5)
    assert shown["time_s"].iloc[0] < stop["t0_s"] < stop["t_end_s"] < shown["time_s"].iloc[-1]
    png = tmp_path / "stop.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
