"""A campaign on Dask distributed (a LocalCluster of two worker processes): one task per shard of
logs, each writing a Parquet shard, reduced by brakeval's summary, the CLI's and a polars query;
every reduce equal to one local run over all the logs."""

from __future__ import annotations

import os
from pathlib import Path

import polars as pl
import pyarrow.parquet as pq
import pytest

import brakeval
from brakeval import campaign

from conftest import cli

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    root = tmp_path_factory.mktemp("campaign")
    out = []
    for seed in (1, 2):
        for rig in ("road", "bench"):
            for surface in ("high", "split", "low"):
                out.append(
                    brakeval.simulate(
                        root / f"{rig}_{surface}_{seed}.mcap",
                        rig=rig, surface=surface, seed=seed, rate=200.0,
                    )
                )
    return out


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    with cluster, distributed.Client(cluster) as c:
        yield c


def test_the_engines_shards_hold_one_runs_stops(logs, client, tmp_path):
    records = campaign.run_shards(logs, tmp_path / "tables", client=client, shard_size=5)
    written = [Path(r["output"]) for r in records]
    assert [p.name for p in written] == ["shard-00000.parquet", "shard-00001.parquet", "shard-00002.parquet"]
    assert [r["logs"] for r in records] == [5, 5, 2] and sum(r["stops"] for r in records) == 12
    # The tasks ran in the workers' processes, not in this one.
    workers = set(client.run(os.getpid).values())
    assert len(workers) == 2 and os.getpid() not in workers
    assert {r["pid"] for r in records} <= workers
    local = brakeval.metrics(logs, table="polars")
    engine = pl.concat([pl.read_parquet(p) for p in written])
    assert engine.height == local.height == len(logs)
    assert engine.equals(local)


def test_the_reduces_over_the_shards_equal_one_local_run(logs, client, tmp_path):
    tables = tmp_path / "tables"
    campaign.run(logs, tables, client=client, shard_size=4)
    local_summary = brakeval.summary(logs, by=["condition", "source"], table="arrow")
    assert brakeval.summary(tables, by=["condition", "source"], table="arrow").equals(local_summary)
    out = tmp_path / "cli_summary.parquet"
    cli("summary", tables, "--by", "condition,source", "--format", "parquet", "-o", out)
    assert pq.read_table(out).equals(local_summary)
    local = brakeval.metrics(logs, table="polars")
    expected = (
        local.group_by("condition")
        .agg(
            pl.len().alias("n"),
            pl.col("braking_distance_m").mean().alias("mean_braking_distance_m"),
        )
        .sort("condition")
    )
    reduced = campaign.query(tables).select(expected.columns)
    assert reduced["condition"].to_list() == expected["condition"].to_list() == ["high", "low", "split"]
    assert reduced["n"].to_list() == expected["n"].to_list() == [4, 4, 4]
    # The same stops summed in another order: equal to the last bits or nearly.
    for got, want in zip(reduced["mean_braking_distance_m"], expected["mean_braking_distance_m"]):
        assert got == pytest.approx(want, rel=1e-12)


def test_a_shard_with_a_bad_log_fails_its_task_with_the_error(logs, client, tmp_path):
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(logs[0].read_bytes()[:2000])
    with pytest.raises(brakeval.BrakevalError) as raised:
        campaign.run([*logs[:2], bad], tmp_path / "tables", client=client, shard_size=2)
    assert raised.value.file == str(bad)
    assert not (tmp_path / "tables" / "shard-00001.parquet").exists()
