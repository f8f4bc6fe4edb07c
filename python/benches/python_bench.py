"""The Python package's figures, each against a baseline run side by side on the same machine:

1. import time: `import brakeval` in a fresh interpreter, against `import json` (the interpreter's
   own start) and `import pyarrow.parquet` (what the first table loads);
2. the time to a 10 000-stop DataFrame from measured logs (the library's Parquet table read by
   pyarrow, then pandas or polars), against the same stops' JSON document parsed and flattened
   row by row (`pandas.json_normalize`), the way a wrapper of the command line would;
3. a campaign on Dask distributed (a LocalCluster of two worker processes, one thread each)
   against one local `brakeval.metrics` over the same logs (the library's own threads, one per
   core).

    python3 python/benches/python_bench.py            # BENCH_STOPS=10000 BENCH_LOGS=2000

Exits 1 when the 10 000-stop DataFrame takes a second or more (the package's target).
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def import_time(statement: str, repeats: int = 9) -> float:
    return median_time(
        lambda: subprocess.run([sys.executable, "-c", statement], check=True), repeats
    )


def own_import_time(module: str, repeats: int = 9) -> float:
    """The module's own import, cumulative over what it imports, from `python -X importtime`."""
    times = []
    for _ in range(repeats):
        done = subprocess.run(
            [sys.executable, "-X", "importtime", "-c", f"import {module}"],
            check=True, capture_output=True, text=True,
        )
        # "import time: self [us] | cumulative | imported package"; the module's own line is last.
        line = [l for l in done.stderr.splitlines() if l.rstrip().endswith(f"| {module}")][-1]
        times.append(int(line.split("|")[1]) / 1e6)
    return statistics.median(times)


def main() -> int:
    import brakeval
    from brakeval import _native

    stops_wanted = int(os.environ.get("BENCH_STOPS", "10000"))
    logs_wanted = int(os.environ.get("BENCH_LOGS", "2000"))
    work = Path(tempfile.mkdtemp(prefix="brakeval-bench-"))
    print(f"machine: {os.cpu_count()} cores; Python {sys.version.split()[0]}")
    try:
        # 1. Import.
        base = import_time("import json")
        arrow = import_time("import pyarrow.parquet")
        ours = import_time("import brakeval")
        print("\nimport, fresh interpreter (median of 9):")
        print(f"  python -c 'import json'            {base * 1e3:7.1f} ms")
        print(f"  python -c 'import pyarrow.parquet' {arrow * 1e3:7.1f} ms")
        print(f"  python -c 'import brakeval'        {ours * 1e3:7.1f} ms")
        print(f"  brakeval's own import (-X importtime, cumulative) {own_import_time('brakeval') * 1e3:6.1f} ms;"
              f" pyarrow.parquet's {own_import_time('pyarrow.parquet') * 1e3:6.1f} ms (loaded at the first table)")

        # 2. A 10 000-stop DataFrame.
        log = brakeval.simulate(work / "stop.mcap", rig="road", surface="split", rate=100.0)
        start = time.perf_counter()
        measured = _native.measure([str(log)] * stops_wanted, None, {})
        measure_s = time.perf_counter() - start
        assert measured.stop_count == stops_wanted, measured.stop_count

        def pandas_frame():
            return brakeval._table(measured.stops_parquet(), "pandas")

        def polars_frame():
            return brakeval._table(measured.stops_parquet(), "polars")

        def arrow_table():
            return brakeval._table(measured.stops_parquet(), "arrow")

        frame = pandas_frame()
        assert len(frame) == stops_wanted
        one_log = json.loads(_native.evaluate(str(log), {}))
        text = json.dumps({"stops": one_log["stops"] * stops_wanted})

        def row_by_row():
            import pandas as pd

            # What a wrapper of `brakeval metrics --format json` would do: parse the document
            # and flatten each stop's record (wheels, uncertainties) into columns.
            return pd.json_normalize(json.loads(text)["stops"])

        to_pandas = median_time(pandas_frame, 5)
        to_polars = median_time(polars_frame, 5)
        to_arrow = median_time(arrow_table, 5)
        baseline = median_time(row_by_row, 5)
        print(f"\n{stops_wanted} stops: measured in {measure_s:.2f} s ({stops_wanted / measure_s:.0f} logs/s); then the table (median of 5):")
        print(f"  pandas DataFrame   {to_pandas * 1e3:7.1f} ms")
        print(f"  polars DataFrame   {to_polars * 1e3:7.1f} ms")
        print(f"  Arrow table        {to_arrow * 1e3:7.1f} ms")
        print(f"  baseline: the JSON document parsed and flattened row by row (pandas.json_normalize) {baseline * 1e3:7.1f} ms (×{baseline / to_pandas:.1f} the pandas DataFrame's time)")

        # 3. The engine against one local run.
        originals = [
            brakeval.simulate(work / f"orig_{k}.mcap", rig=("road", "bench")[k % 2],
                              surface=("high", "split", "low")[k % 3], seed=k, rate=100.0)
            for k in range(20)
        ]
        logs = []
        for i in range(logs_wanted):
            copy = work / "campaign" / f"{i // 500:03d}" / f"stop_{i:05d}.mcap"
            copy.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(originals[i % len(originals)], copy)
            logs.append(copy)
        start = time.perf_counter()
        local = brakeval.metrics(logs, table="polars")
        local_s = time.perf_counter() - start
        from dask.distributed import Client, LocalCluster

        from brakeval import campaign

        start = time.perf_counter()
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, Client(cluster) as client:
            up_s = time.perf_counter() - start
            start = time.perf_counter()
            shards = campaign.run(logs, work / "tables", client=client, shard_size=250)
            engine_s = time.perf_counter() - start
        import polars as pl

        engine = pl.concat([pl.read_parquet(p) for p in shards])
        assert engine.equals(local), "the engine's stops are one local run's"
        print(f"\n{logs_wanted} logs (one stop each, 100 Hz MCAP), {len(shards)} shards of 250:")
        print(f"  one local run, brakeval.metrics      {local_s:6.2f} s ({logs_wanted / local_s:.0f} logs/s)")
        print(f"  Dask LocalCluster, 2 workers × 1 thread {engine_s:6.2f} s ({logs_wanted / engine_s:.0f} logs/s; ×{engine_s / local_s:.2f} the local run), plus {up_s:.1f} s to start the cluster")
        print("  the shards together equal the local run's table: yes")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if to_pandas >= 1.0:
        print(f"\nMISSED: a {stops_wanted}-stop pandas DataFrame took {to_pandas:.2f} s, the target is under 1 s")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
