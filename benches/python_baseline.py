#!/usr/bin/env python3
"""Python baseline for the brakeval ingest benchmark.

This is the plain script a test engineer would write with mcap, pandas and
numpy to get braking metrics out of a log. It is timed next to brakeval, so
it is kept straightforward on purpose: no numba, no multiprocessing, no
hand-written decoding.

Usage:
    python3 benches/python_baseline.py LOG.mcap|LOG.csv [MORE ...]

For each stop it prints one JSON line:
    {"file", "stop", "v0_kmh", "braking_time_s", "braking_distance_m", "mfdd_mps2"}
and at the end one line {"rows", "seconds"}. "rows" counts the messages
decoded (MCAP) or the CSV rows read. "seconds" is the wall time of the whole
job (ingest + metrics), not counting interpreter start-up and imports.

Inputs:
  MCAP  JSON-encoded topics /vehicle, /wheels and /brake. /wheels and /brake
        are put onto the /vehicle time base (np.interp for continuous
        signals, hold-last for brake_trigger). Onsets are the times of the
        /brake messages where the trigger goes 0 -> 1.
  CSV   canonical headers (time_s, vehicle_speed_mps, wheel_speed_*_mps, ...,
        brake_trigger, pedal_force_n). An onset is the first sample at 1.

Metrics, per stop:
  v0        speed interpolated at the onset t0
  t_end     first time after t0 the speed drops below 0.5 km/h (linear
            interpolation of the crossing)
  distance  trapezoid integral of speed from t0 to t_end
  MFDD      (vb^2 - ve^2) / (25.92 (se - sb)), v in km/h, s in m, with
            vb = 0.8 v0, ve = 0.1 v0, and sb/se the distances at the first
            crossings of vb/ve
"""

import json
import sys
import time

import numpy as np
import pandas as pd
from mcap.reader import make_reader

STOP_SPEED_MPS = 0.5 / 3.6
trapezoid = getattr(np, "trapezoid", None) or np.trapz


def load_mcap(path):
    """Return (vehicle-time-base DataFrame, onset times, messages decoded)."""
    rows = {}
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages():
            rows.setdefault(channel.topic, []).append(json.loads(message.data))
    frames = {topic: pd.DataFrame(r).sort_values("time_s", kind="stable")
              for topic, r in rows.items()}
    n_msgs = sum(len(r) for r in rows.values())

    df = frames["/vehicle"].reset_index(drop=True)
    t = df["time_s"].to_numpy()

    wheels = frames.get("/wheels")
    if wheels is not None:
        for col in wheels.columns.drop("time_s"):
            df[col] = np.interp(t, wheels["time_s"], wheels[col])

    brake = frames["/brake"]
    df["pedal_force_n"] = np.interp(t, brake["time_s"], brake["pedal_force_n"])
    held = pd.merge_asof(df[["time_s"]], brake[["time_s", "brake_trigger"]],
                         on="time_s", direction="backward")
    df["brake_trigger"] = held["brake_trigger"].fillna(0).astype(int).to_numpy()

    # Onsets come from the raw /brake stream, so the edge keeps its own time.
    trig = brake["brake_trigger"].to_numpy()
    edges = np.flatnonzero((trig[1:] == 1) & (trig[:-1] == 0)) + 1
    if len(trig) and trig[0] == 1:
        edges = np.r_[0, edges]
    onsets = brake["time_s"].to_numpy()[edges]
    return df, onsets, n_msgs


def load_csv(path):
    """Return (DataFrame, onset times, rows read)."""
    df = pd.read_csv(path)
    trig = df["brake_trigger"].to_numpy()
    edges = np.flatnonzero((trig[1:] == 1) & (trig[:-1] == 0)) + 1
    if len(trig) and trig[0] == 1:
        edges = np.r_[0, edges]
    return df, df["time_s"].to_numpy()[edges], len(df)


def crossing(t, v, i, level):
    """Time where v falls through `level` between samples i-1 and i."""
    return t[i - 1] + (v[i - 1] - level) * (t[i] - t[i - 1]) / (v[i - 1] - v[i])


def stop_metrics(t, v, t0):
    """Metrics of the stop starting at t0, or None if there is no stop."""
    v0 = np.interp(t0, t, v)
    # The stop curve: the point at t0, then every sample after it.
    tt = np.r_[t0, t[t > t0]]
    vv = np.r_[v0, v[t > t0]]
    below = np.flatnonzero(vv < STOP_SPEED_MPS)
    if v0 < STOP_SPEED_MPS or len(below) == 0:
        return None  # already standing, or the log ends before standstill
    j = below[0]
    t_end = crossing(tt, vv, j, STOP_SPEED_MPS)
    ts = np.r_[tt[:j], t_end]
    vs = np.r_[vv[:j], STOP_SPEED_MPS]
    distance = trapezoid(vs, ts)

    # Cumulative distance, then the first crossings of 0.8 v0 and 0.1 v0.
    s = np.r_[0.0, np.cumsum(0.5 * (vs[1:] + vs[:-1]) * np.diff(ts))]

    def dist_at(level):
        j = np.flatnonzero(vs <= level)[0]
        tc = crossing(ts, vs, j, level)
        return s[j - 1] + 0.5 * (vs[j - 1] + level) * (tc - ts[j - 1])

    vb, ve = 0.8 * v0, 0.1 * v0
    if ve >= STOP_SPEED_MPS:
        sb, se = dist_at(vb), dist_at(ve)
        mfdd = ((vb * 3.6) ** 2 - (ve * 3.6) ** 2) / (25.92 * (se - sb))
    else:
        mfdd = None  # stop too slow: 0.1 v0 is below the stop speed
    return {
        "v0_kmh": v0 * 3.6,
        "braking_time_s": t_end - t0,
        "braking_distance_m": distance,
        "mfdd_mps2": mfdd,
    }


def main(paths):
    start = time.perf_counter()
    total_rows = 0
    for path in paths:
        if path.lower().endswith(".mcap"):
            df, onsets, n = load_mcap(path)
        else:
            df, onsets, n = load_csv(path)
        total_rows += n
        t = df["time_s"].to_numpy(dtype=float)
        v = df["vehicle_speed_mps"].to_numpy(dtype=float)
        for k, t0 in enumerate(onsets, start=1):
            m = stop_metrics(t, v, t0)
            if m is not None:
                print(json.dumps({"file": path, "stop": k, **m}))
    print(json.dumps({"rows": total_rows,
                      "seconds": time.perf_counter() - start}))


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
