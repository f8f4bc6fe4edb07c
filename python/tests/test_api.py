"""The package against the command line on the same files: the same figures, tables and
documents, every ingest format, the options by the command line's names, and bad input raised
with the message the command line prints."""

from __future__ import annotations

import json
import threading
import time
import warnings

import pyarrow.parquet as pq
import pytest

import brakeval
from brakeval import BrakevalError, BrakevalWarning

from conftest import FIXTURES, FORMAT_CASES, cli, cli_json, flags


@pytest.mark.parametrize("case", list(FORMAT_CASES))
def test_metrics_is_the_clis_parquet_table_in_every_format(case, tmp_path):
    path, options = FORMAT_CASES[case]
    ours = brakeval.metrics([path], table="arrow", **options)
    out = tmp_path / "cli.parquet"
    cli("metrics", path, *flags(options), "--format", "parquet", "-o", out)
    theirs = pq.read_table(out)
    assert ours.num_rows == theirs.num_rows >= 1
    assert ours.column_names == theirs.column_names
    assert ours.equals(theirs), case


@pytest.mark.parametrize("case", list(FORMAT_CASES))
def test_evaluate_is_the_clis_json_in_every_format(case):
    path, options = FORMAT_CASES[case]
    ours = brakeval.evaluate(path, **options)
    assert ours == cli_json("metrics", path, *flags(options))
    assert ours["stops"], case


@pytest.mark.parametrize("case", list(FORMAT_CASES))
def test_inspect_is_the_clis_json(case):
    path, _ = FORMAT_CASES[case]
    assert brakeval.inspect(path) == cli_json("inspect", path)


@pytest.mark.parametrize(
    "options",
    [
        {"mu": 0.6, "wheel": "rl", "v_nom": 45.0},
        {"mfdd_window": (0.9, 0.2), "stop_speed": 1.0, "decel_source": "accel"},
        {"decel_window": 0.05, "pressure_threshold": 2.0, "max_gap": 0.1, "repair_time": True,
         "release_speed": 3.0, "memory_limit": 64, "decel_events": 2.0, "start_speed": 45.0},
    ],
)
def test_options_reach_the_library_as_the_flags_do(options, simulated):
    log = simulated[("road", "split")]
    ours = brakeval.evaluate(log, **options)
    assert ours == cli_json("metrics", log, *flags(options))
    assert ours != brakeval.evaluate(log), "the options change the figures"


def test_the_options_are_the_command_lines():
    names = [name for name, _ in brakeval._native.option_names()]
    assert names == list(brakeval.EvalOptions.__annotations__)
    helptext = cli("metrics", "--help").stdout
    for name in names:
        assert "--" + name.replace("_", "-") in helptext, name


def test_metrics_in_polars_and_pandas_hold_the_same_figures(simulated):
    logs = list(simulated.values())
    frame = brakeval.metrics(logs)
    polars_frame = brakeval.metrics(logs, table="polars")
    assert len(frame) == polars_frame.height == len(logs)
    assert list(frame["braking_distance_m"]) == polars_frame["braking_distance_m"].to_list()
    assert sorted(set(frame["condition"])) == ["high", "low", "split"]


def test_compare_is_the_clis_document_and_table(simulated, tmp_path):
    bench, road = simulated[("bench", "high")], simulated[("road", "high")]
    ours = brakeval.compare(bench, road, table="arrow")
    assert ours.document == cli_json("compare", bench, road)
    out = tmp_path / "differences.parquet"
    cli("compare", bench, road, "--format", "parquet", "-o", out)
    assert ours.differences.equals(pq.read_table(out))
    figures = ours.differences.column("figure").to_pylist()
    assert "braking_distance_m" in figures


def test_compare_over_conditions_is_the_clis(simulated):
    surfaces = ("high", "split", "low")
    bench = [simulated[("bench", s)] for s in surfaces]
    road = [simulated[("road", s)] for s in surfaces]
    ours = brakeval.compare(bench, road)
    assert ours.document == cli_json("compare", "--bench", *bench, "--road", *road)
    assert set(ours.differences["condition"]) == set(surfaces)


def test_summary_is_the_clis_table(simulated, tmp_path):
    logs = list(simulated.values())
    ours = brakeval.summary(logs, by=["condition", "source"], table="arrow")
    out = tmp_path / "summary.parquet"
    cli("summary", *logs, "--by", "condition,source", "--format", "parquet", "-o", out)
    assert ours.equals(pq.read_table(out))
    assert ours.num_rows > 0


def test_judge_is_the_clis_verdict(tmp_path):
    log = brakeval.simulate(tmp_path / "type0.mcap", v0=80.0, rate=200.0)
    junit = tmp_path / "ours.xml"
    ours = brakeval.judge("r13", [log], test="type0-n1", load="unladen", junit=junit)
    cli_junit = tmp_path / "cli.xml"
    done = cli(
        "judge", "r13", log, "--test", "type0-n1", "--load", "unladen",
        "--format", "json", "--junit", cli_junit, expect=(0, 1),
    )
    assert ours.document == json.loads(done.stdout)
    assert ours.exit_code == done.returncode == 0
    assert ours.passed and ours.verdict == "pass"
    assert junit.read_bytes() == cli_junit.read_bytes()
    distance = next(r for r in ours.requirements if r["id"] == "stopping-distance")
    assert distance["status"] == "pass"


def test_judge_incomplete_exits_1_as_the_cli_does(simulated):
    log = simulated[("road", "high")]  # 50 km/h: not the 80 km/h the test prescribes
    ours = brakeval.judge("r13", [log], test="type0-n1", load="unladen")
    done = cli("judge", "r13", log, "--test", "type0-n1", "--load", "unladen", expect=(0, 1))
    assert ours.exit_code == done.returncode == 1
    assert not ours.passed


def test_procedures_are_the_shipped_ones():
    shipped = brakeval.procedures()
    assert set(shipped) == {"fmvss135", "r13h", "r13"}
    assert "type0-n1" in shipped["r13"]["tests"]
    listing = cli("judge", "--list").stdout
    for pid, p in shipped.items():
        for test in p["tests"]:
            assert test in listing, (pid, test)


@pytest.mark.parametrize(
    "name, kwargs",
    [
        ("bench_coupled_split.mcap", {"rig": "bench", "inertia": "coupled", "surface": "split"}),
        ("road_low_cdr.mcap", {"rig": "road", "surface": "low", "encoding": "cdr", "seed": 7}),
        ("quarter.csv", {"rig": "quarter", "equivalent_mu": 0.6}),
        ("road_high.mf4", {"rig": "road", "v0": 60.0}),
    ],
)
def test_simulate_writes_the_clis_bytes(name, kwargs, tmp_path):
    ours = brakeval.simulate(tmp_path / ("py_" + name), rate=200.0, **kwargs)
    theirs = tmp_path / ("cli_" + name)
    cli("simulate", "--rate", 200, *flags(kwargs), "-o", theirs)
    assert ours.read_bytes() == theirs.read_bytes()


def test_read_gives_the_samples_the_metrics_measure(simulated):
    log = simulated[("road", "high")]
    samples = brakeval.read(log)
    assert samples.columns[0] == "time_s"
    assert {"vehicle_speed_mps", "wheel_speed_fl_mps", "brake_pressure_fl_pa"} <= set(samples.columns)
    stop = brakeval.metrics([log]).iloc[0]
    before = samples[samples["time_s"] <= stop["t0_s"]]
    assert before["vehicle_speed_mps"].iloc[-1] * 3.6 == pytest.approx(stop["v0_kmh"], abs=0.5)
    # 200 Hz: the time base steps 5 ms.
    assert samples["time_s"].diff().median() == pytest.approx(0.005, rel=1e-9)


def test_a_truncated_log_raises_what_the_cli_prints(simulated, tmp_path):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(simulated[("road", "high")].read_bytes()[:3000])
    with pytest.raises(BrakevalError) as raised:
        brakeval.metrics([cut])
    done = cli("metrics", cut, check=False)
    assert done.returncode == 2
    assert f"brakeval: error: {raised.value}" in done.stderr.splitlines()
    assert raised.value.kind == "input" and raised.value.file == str(cut)


def test_hostile_files_raise_with_their_offset():
    hostile = sorted((FIXTURES / "fuzz" / "mcap_ingest").iterdir())
    assert hostile
    offsets = 0
    for path in hostile:
        with pytest.raises(BrakevalError) as raised:
            brakeval.evaluate(path)
        done = cli("metrics", path, check=False)
        assert done.returncode == 2
        assert f"brakeval: error: {raised.value}" in done.stderr.splitlines(), path
        offsets += raised.value.offset is not None
    assert offsets > 0, "some of them name a byte offset, read into .offset"


def test_a_bad_option_names_it_by_its_python_name(simulated):
    log = simulated[("road", "high")]
    with pytest.raises(BrakevalError) as raised:
        brakeval.metrics([log], stop_speed=-1.0)
    assert raised.value.kind == "usage" and raised.value.file == "stop_speed"
    assert "positive" in raised.value.detail
    with pytest.raises(BrakevalError, match="mfdd_window"):
        brakeval.evaluate(log, mfdd_window=(0.1, 0.8))
    with pytest.raises(BrakevalError, match="wheel"):
        brakeval.evaluate(log, wheel="left")
    with pytest.raises(TypeError, match="stop_speed"):
        brakeval.evaluate(log, stopspeed=1.0)
    with pytest.raises(TypeError, match="mu: expected a number"):
        brakeval.evaluate(log, mu="high")
    with pytest.raises(BrakevalError, match="rig"):
        brakeval.simulate(log.parent / "never_written.mcap", rig="track")
    assert not (log.parent / "never_written.mcap").exists()
    with pytest.raises(ValueError, match="table='excel'"):
        brakeval.metrics([log], table="excel")
    with pytest.raises(ValueError, match="on_error='ignore'"):
        brakeval.summary([log], on_error="ignore")


def test_failed_logs_raise_together_or_warn(simulated, tmp_path):
    good = simulated[("road", "high")]
    missing = [tmp_path / "gone_1.mcap", tmp_path / "gone_2.mcap"]
    with pytest.raises(BrakevalError) as raised:
        brakeval.metrics([good, *missing])
    assert [e.file for e in raised.value.errors] == [str(p) for p in missing]
    with pytest.warns(BrakevalWarning, match="gone_2"):
        frame = brakeval.metrics([good, *missing], on_error="warn")
    assert list(frame["file"]) == [str(good)]


def test_a_log_without_braking_is_a_warning_not_an_error(tmp_path):
    quiet = tmp_path / "cruise.csv"
    quiet.write_text("time_s,vehicle_speed_mps,brake_pressure_fl_pa\n" + "".join(
        f"{i / 100},{20.0},0\n" for i in range(500)
    ))
    with pytest.warns(BrakevalWarning, match="cruise.csv"):
        frame = brakeval.metrics([quiet])
    assert len(frame) == 0
    assert brakeval.evaluate(quiet)["without_braking"]


def test_the_gil_is_released_while_logs_are_read(simulated):
    logs = [str(simulated[("road", "split")])] * 200
    done = threading.Event()
    took = []

    def measure():
        start = time.perf_counter()
        brakeval._native.measure(logs, None, {})
        took.append(time.perf_counter() - start)
        done.set()

    worker = threading.Thread(target=measure)
    worker.start()
    last = time.perf_counter()
    longest_pause, turns = 0.0, 0
    while not done.is_set():
        now = time.perf_counter()
        longest_pause = max(longest_pause, now - last)
        last = now
        turns += 1
    worker.join()
    # Held through the native call, the GIL would stop this loop for the whole call; released,
    # the loop pauses only for the interpreter's switches (5 ms each) and the call's edges, and
    # turns hundreds of thousands of times a second.
    assert took[0] > 0.2, "a call long enough to tell"
    assert longest_pause < took[0] / 4, (longest_pause, took[0])
    assert turns / took[0] > 100_000, (turns, took[0])


def test_a_dataframe_of_10000_stops(simulated):
    log = simulated[("road", "low")]
    one = brakeval.metrics([log])
    frame = brakeval.metrics([log] * 10_000)
    assert len(frame) == 10_000
    assert (frame["braking_distance_m"] == one["braking_distance_m"].iloc[0]).all()
    assert frame["file"].nunique() == 1


def test_a_bad_series_raises_as_the_cli_refuses_it(simulated, tmp_path):
    log = simulated[("road", "high")]
    with pytest.raises(BrakevalError) as raised:
        brakeval.judge("fmvss135", [log], test="cold")
    done = cli("judge", "fmvss135", log, "--test", "cold", check=False)
    assert done.returncode == 2
    assert f"brakeval: error: --{raised.value}" in done.stderr.splitlines()
    assert raised.value.file == "test" and "cold-effectiveness" in raised.value.detail
    with pytest.raises(BrakevalError, match="vmax"):
        brakeval.judge("r13", [log], test="type0-n1", vmax=-5.0)
    with pytest.raises(BrakevalError, match="vehicle_width/vehicle_length"):
        brakeval.judge("fmvss135", [log], test="cold-effectiveness", vehicle_width=1.8)
    with pytest.raises(BrakevalError, match="r99: no such procedure"):
        brakeval.judge("r99", [log])
    with pytest.raises(BrakevalError) as raised:
        brakeval.judge("r13", [log, tmp_path / "gone.mcap"], test="type0-n1", load="unladen")
    assert raised.value.file == str(tmp_path / "gone.mcap")


def test_bad_simulation_settings_raise_before_a_file_is_made(tmp_path):
    with pytest.raises(BrakevalError) as raised:
        brakeval.simulate(tmp_path / "a.mcap", set_decel=3.0)
    assert raised.value.file == "set_decel" and "3 g must be in (0, 1.5]" in raised.value.detail
    with pytest.raises(BrakevalError, match="encoding"):
        brakeval.simulate(tmp_path / "a.csv", encoding="cdr")
    with pytest.raises(BrakevalError, match=r"\.mcap, \.csv or \.mf4"):
        brakeval.simulate(tmp_path / "a.parquet")
    with pytest.raises(BrakevalError, match="v0"):
        brakeval.simulate(tmp_path / "a.mcap", v0=-10.0)
    assert list(tmp_path.iterdir()) == []


def test_compare_over_a_manifest_is_the_clis(simulated, tmp_path):
    manifest = tmp_path / "campaign.csv"
    rows = ["side,condition,file"]
    for surface in ("high", "low"):
        rows.append(f"bench,{surface},{simulated[('bench', surface)]}")
        rows.append(f"road,{surface},{simulated[('road', surface)]}")
    manifest.write_text("\n".join(rows) + "\n")
    ours = brakeval.compare_manifest(manifest)
    assert ours.document == cli_json("compare", "--manifest", manifest)
    assert set(ours.differences["condition"]) == {"high", "low"}


def test_summary_warns_for_an_unreadable_input_and_summarises_the_rest(simulated, tmp_path):
    logs = [simulated[("road", "high")], simulated[("bench", "high")]]
    gone = tmp_path / "gone.mcap"
    with pytest.raises(BrakevalError) as raised:
        brakeval.summary([*logs, gone])
    assert raised.value.file == str(gone)
    with pytest.warns(BrakevalWarning, match="gone.mcap"):
        frame = brakeval.summary([*logs, gone], on_error="warn", table="arrow")
    assert frame.equals(brakeval.summary(logs, table="arrow"))
    # Nothing to summarise is an error whatever on_error says.
    with pytest.raises(BrakevalError, match="gone.mcap"):
        brakeval.summary([gone], on_error="warn")
    with pytest.raises(BrakevalError) as raised:
        brakeval.summary(logs, by="driver")
    assert raised.value.kind == "usage" and "driver" in str(raised.value)
