"""Campaigns on an engine the user already has: one task per shard of logs, each measuring its
logs with brakeval and writing the stops as a Parquet shard; then one reduce over the shards.

The map step is :func:`write_shard`: a plain function of a list of logs and an output path, so
any engine can run it (a Dask or Ray task, a Spark ``mapPartitions``, a job array). :func:`run`
runs it on Dask distributed. The reduce is :func:`brakeval.summary` (or ``brakeval summary``)
over the directory of shards, or any query engine over ``DIR/*.parquet``, such as
:func:`query`. Every shard has the schema of ``brakeval metrics --format parquet``, so the shards
together hold exactly the rows one run over all the logs gives.

    from dask.distributed import Client
    import brakeval
    from brakeval import campaign

    client = Client("tcp://scheduler:8786")           # the cluster's scheduler
    shards = campaign.run(logs, "s3-mounted/tables/", client=client, shard_size=1000)
    groups = brakeval.summary("s3-mounted/tables/", by="condition")
"""

from __future__ import annotations

import os
import socket
from pathlib import Path
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, Union

from . import PathLike, _failed, _native, _paths

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from . import EvalOptions


def shards(logs: Sequence[PathLike], size: int) -> List[List[str]]:
    """The logs cut into shards of ``size`` (the last may be shorter), in order."""
    if size < 1:
        raise ValueError(f"shard size {size}: must be at least 1")
    paths = _paths(logs)
    return [paths[i : i + size] for i in range(0, len(paths), size)]


def write_shard(logs: Sequence[str], output: str, options: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
    """The map step: measure ``logs`` and write their stops to ``output`` as Parquet, atomically
    (the table ``brakeval metrics --manifest SHARD --format parquet -o OUTPUT`` writes).

    Returns what the shard held and where it was made: ``output``, ``logs``, ``stops``,
    ``host`` and ``pid`` (the worker's machine and process). A log that cannot be read
    raises :class:`brakeval.BrakevalError` (with every failed log of the shard), so that the
    engine reports the task as failed and no shard stands in for logs it lacks.
    """
    measured = _native.measure(list(logs), None, dict(options or {}))
    _failed(measured.errors, "raise")
    measured.write_stops(output)
    return {
        "output": output,
        "logs": measured.log_count,
        "stops": measured.stop_count,
        "host": socket.gethostname(),
        "pid": os.getpid(),
    }


def run(
    logs: Sequence[PathLike],
    out_dir: PathLike,
    *,
    client: Any,
    shard_size: int = 1000,
    **options: Unpack[EvalOptions],
) -> List[Path]:
    """Measure ``logs`` on a Dask cluster: one task per shard of ``shard_size`` logs, each
    writing ``out_dir/shard-NNNNN.parquet``. ``client`` is a ``dask.distributed.Client`` (of a
    ``LocalCluster``, or of a real cluster whose workers see the same paths and have brakeval
    installed). Returns the shards written, in the logs' order (:func:`run_shards` gives each
    shard's record); a task that failed raises its :class:`brakeval.BrakevalError` here.
    """
    return [Path(d["output"]) for d in run_shards(logs, out_dir, client=client, shard_size=shard_size, **options)]


def run_shards(
    logs: Sequence[PathLike],
    out_dir: PathLike,
    *,
    client: Any,
    shard_size: int = 1000,
    **options: Unpack[EvalOptions],
) -> List[Dict[str, Any]]:
    """:func:`run`, returning each shard's record (:func:`write_shard`'s) instead of its path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cut = shards(logs, shard_size)
    outputs = [os.fspath(out / f"shard-{i:05d}.parquet") for i in range(len(cut))]
    # pure=False: two shards of the same logs are still two tasks, each with its own output.
    futures = client.map(write_shard, cut, outputs, options=dict(options), pure=False)
    return client.gather(futures)


def query(out_dir: PathLike, by: Union[str, Sequence[str]] = ("condition",)) -> Any:
    """A reduce in polars over the shards: per group, the number of stops and the mean and sample
    standard deviation of the braking distance, time and MFDD (lazily, a shard at a time)."""
    import polars as pl

    labels = [by] if isinstance(by, str) else list(by)
    figures = ["braking_distance_m", "braking_time_s", "mfdd_mps2"]
    aggregates = [pl.len().alias("n")]
    for f in figures:
        aggregates += [pl.col(f).mean().alias(f"mean_{f}"), pl.col(f).std().alias(f"sd_{f}")]
    return (
        pl.scan_parquet(os.fspath(Path(out_dir) / "*.parquet"))
        .group_by(labels)
        .agg(aggregates)
        .sort(labels)
        .collect()
    )
