# %% [markdown]
# # A stop read, judged and plotted
#
# A notebook in the percent format (Jupyter, VS Code and jupytext open it as cells; `python3
# examples/judge_a_stop.py` runs it whole, and the test suite runs it so that it cannot rot).
# It needs the package (`python3 -m pip install ./python`) and matplotlib.
#
# The log here is simulated, so that the example needs no file: the paper's light truck
# stopping from 80 km/h on a dry road, logged at 500 Hz as MCAP. Put your own log's path in
# `log` instead: MCAP, CSV, VBOX or MDF4, with `map="your.toml"` where its channels have their
# own names.

# %%
import os
import tempfile
from pathlib import Path

import matplotlib

if "MPLBACKEND" not in os.environ and not os.environ.get("DISPLAY"):
    matplotlib.use("Agg")  # no screen: the plot goes to a file only
import matplotlib.pyplot as plt

import brakeval

work = Path(os.environ.get("BRAKEVAL_EXAMPLE_DIR") or tempfile.mkdtemp(prefix="brakeval-"))
log = brakeval.simulate(work / "type0_road.mcap", rig="road", surface="high", v0=80.0, rate=500.0)

# %% [markdown]
# ## What the log holds

# %%
held = brakeval.inspect(log)
print(held["format"], held["bytes"], "bytes")

# %% [markdown]
# ## Its stops and their figures (one row per stop; pandas)

# %%
stops = brakeval.metrics([log])
stops[["file", "v0_kmh", "braking_time_s", "braking_distance_m", "mfdd_mps2", "slip_rms_pct"]]

# %% [markdown]
# ## Judged against UN R13's Type-0 test for an N1 vehicle, unladen
#
# One stop from 80 km/h: s ≤ 0.15·v + v²/130 and a mean fully developed deceleration of at
# least 5.0 m/s².

# %%
verdict = brakeval.judge("r13", [log], test="type0-n1", load="unladen")
print("verdict:", verdict.verdict)
for r in verdict.requirements:
    print(f"  {r['id']:<22} {r['status']:<5} measured {r['measured']:.2f} {r['unit']}, limit {r['limit']:.2f}")

# %% [markdown]
# ## The stop, plotted from the returned tables
#
# `brakeval.read` gives the log's samples on its time base, in SI units; the stop's row gives
# where the braking starts and ends.

# %%
stop = stops.iloc[0]
samples = brakeval.read(log)
shown = samples[(samples["time_s"] > stop["t0_s"] - 0.3) & (samples["time_s"] < stop["t_end_s"] + 0.3)]

fig, (speed, pressure) = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
speed.plot(shown["time_s"], shown["vehicle_speed_mps"] * 3.6, label="vehicle")
for wheel in ("fl", "rl"):
    speed.plot(shown["time_s"], shown[f"wheel_speed_{wheel}_mps"] * 3.6, lw=0.8, label=f"wheel {wheel}")
for t, what in ((stop["t0_s"], "onset"), (stop["t_end_s"], "standstill")):
    speed.axvline(t, color="grey", ls="--", lw=0.8)
    speed.annotate(what, (t, 82), fontsize=8)
speed.set_ylabel("speed, km/h")
speed.set_title(
    f"{stop['braking_distance_m']:.1f} m in {stop['braking_time_s']:.2f} s, "
    f"MFDD {stop['mfdd_mps2']:.2f} m/s² — R13 Type-0: {verdict.verdict}"
)
speed.legend(fontsize=8)
pressure.plot(shown["time_s"], shown["brake_pressure_fl_pa"] / 1e5, label="front left")
pressure.plot(shown["time_s"], shown["brake_pressure_rl_pa"] / 1e5, label="rear left")
pressure.set_ylabel("brake pressure, bar")
pressure.set_xlabel("time, s")
pressure.legend(fontsize=8)
fig.tight_layout()
figure = work / "stop.png"
fig.savefig(figure, dpi=100)
print("plotted to", figure)
