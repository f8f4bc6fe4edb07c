"""brakeval from Python: braking-performance evaluation of bench and road brake-test logs.

The functions call the brakeval library itself (a compiled extension), not the command line, and
take the command line's options by the same names and defaults (``--stop-speed 1`` is
``stop_speed=1``). Logs are read with the GIL released, several at a time on the library's own
threads. Tables come back as pandas (the default), polars or Arrow (``table="polars"``,
``table="arrow"``): the library writes each table as Parquet in memory, the very table
``--format parquet`` writes, and pyarrow reads it column by column, with no copy per row.

>>> import brakeval
>>> log = brakeval.simulate("road_high.mcap", rig="road", surface="high")   # doctest: +SKIP
>>> brakeval.metrics([log])[["file", "v0_kmh", "braking_distance_m"]]       # doctest: +SKIP

Errors raise :class:`BrakevalError`, which carries what the command line prints: the file (or
option), the channel or byte offset, and what would fix it.
"""

from __future__ import annotations

import json
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import (
    TYPE_CHECKING,
    Any,
    Dict,
    Iterable,
    List,
    Literal,
    Optional,
    Sequence,
    Tuple,
    TypedDict,
    Union,
)

if TYPE_CHECKING:  # the annotations are never evaluated at run time (PEP 563)
    from typing_extensions import Unpack

from . import _native
from ._errors import BrakevalError, BrakevalWarning

__version__: str = _native.__version__

__all__ = [
    "BrakevalError",
    "BrakevalWarning",
    "Comparison",
    "EvalOptions",
    "Judgement",
    "compare",
    "compare_manifest",
    "evaluate",
    "inspect",
    "judge",
    "metrics",
    "procedures",
    "read",
    "simulate",
    "summary",
]

PathLike = Union[str, "os.PathLike[str]"]
Paths = Union[PathLike, Iterable[PathLike]]
TableKind = Literal["pandas", "polars", "arrow"]
OnError = Literal["raise", "warn"]


class EvalOptions(TypedDict, total=False):
    """The options of reading and measuring logs, as the command line's (docs/usage.md).

    Each is optional; left out (or ``None``), it takes the command line's default.
    """

    map: PathLike
    """Mapping file (TOML) for logs that do not use the canonical signal names (``--map``)."""
    mu: float
    """Peak adhesion coefficient k of the surface, overriding the log's metadata (``--mu``)."""
    wheel: Literal["mean", "fl", "fr", "rl", "rr"]
    """Wheel of the headline slip figures, or the mean of the wheels present (default mean)."""
    stop_speed: float
    """A stop ends when the reference speed falls below this, km/h (default 0.5)."""
    release_speed: float
    """An application released below this speed and followed by standstill is a stop, km/h (default 5)."""
    decel_events: float
    """Also list sustained decelerations of at least this much outside brake applications, m/s²."""
    v_nom: float
    """Nominal test speed for the corrected distance s·(v_nom/v0)², km/h."""
    start_speed: float
    """Time stops by the fall through this speed when the log has no brake signal, km/h."""
    mfdd_window: Tuple[float, float]
    """MFDD window as fractions of v0, (from, to) (default (0.8, 0.1))."""
    pedal_threshold: float
    """Pedal force marking brake onset, N."""
    pressure_threshold: float
    """Brake pressure marking brake onset, bar."""
    decel_window: float
    """Width of the deceleration estimate behind the peak and the coordination time, s."""
    decel_source: Literal["speed", "accel"]
    """Read peak deceleration and coordination time from the speed or the accelerometer."""
    max_gap: float
    """Longest gap in a channel a figure needs that is bridged, s (default 0.2)."""
    max_gap_error: float
    """A longer reference-speed gap is bridged for a figure it moves by at most this share, %."""
    repair_time: bool
    """Drop samples whose time does not increase instead of failing."""
    memory_limit: int
    """Most memory the samples of one MCAP log may take, MiB."""


def _paths(paths: Optional[Paths]) -> List[str]:
    if paths is None:
        return []
    if isinstance(paths, (str, os.PathLike)):
        return [os.fspath(paths)]
    return [os.fspath(p) for p in paths]


_TABLES = ("pandas", "polars", "arrow")


def _check(table: TableKind, on_error: OnError = "raise") -> None:
    """Refuse a table kind or error mode that does not exist before any log is read."""
    if table not in _TABLES:
        raise ValueError(f"table={table!r}: expected 'pandas', 'polars' or 'arrow'")
    if on_error not in ("raise", "warn"):
        raise ValueError(f"on_error={on_error!r}: expected 'raise' or 'warn'")


def _table(parquet: bytes, kind: TableKind) -> Any:
    """A table the library wrote as Parquet, as the frame asked for."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrow = pq.read_table(pa.BufferReader(parquet))
    if kind == "arrow":
        return arrow
    if kind == "pandas":
        return arrow.to_pandas()
    import polars as pl

    return pl.from_arrow(arrow)


def _failed(errors: Sequence[Tuple[str, str, str]], on_error: OnError) -> None:
    """The inputs that could not be read: raised together, or each a warning."""
    if not errors:
        return
    if on_error == "raise":
        kind, file, detail = errors[0]
        raise BrakevalError(kind, file, detail, errors[1:])
    for kind, file, detail in errors:
        warnings.warn(f"{file}: {detail}", BrakevalWarning, stacklevel=3)


def evaluate(path: PathLike, **options: Unpack[EvalOptions]) -> Dict[str, Any]:
    """Read one log and measure it, as ``brakeval metrics LOG --format json``.

    Returns the document that command prints: ``stops`` (each stop's figures, with its notes,
    uncertainties and per-wheel slip), ``events`` (applications released before standstill) and
    ``without_braking`` (why no application was found, if none was). A figure that cannot be
    computed is ``None`` and a note says why.
    """
    return json.loads(_native.evaluate(os.fspath(path), options))


def metrics(
    paths: Optional[Paths] = None,
    *,
    manifest: Optional[PathLike] = None,
    events: bool = False,
    table: TableKind = "pandas",
    on_error: OnError = "raise",
    **options: Unpack[EvalOptions],
) -> Any:
    """The stops of many logs as one table, as ``brakeval metrics ... --format parquet``.

    ``paths`` are logs (CSV, MCAP, VBOX, MDF4, told apart by content) or directories of them;
    ``manifest`` a file naming more. They are read in parallel with the GIL released. The table
    has one row per stop, the CLI's columns (``braking_distance_m``, ``u_braking_distance_m``,
    ``slip_rms_pct_fl``, ...), and each run's metadata (``file``, ``source``, ``condition``,
    ``metadata`` as JSON). With ``events=True`` it is the brake events' table instead
    (``--events-parquet``).

    A log that cannot be read raises :class:`BrakevalError` (every failed log in its
    ``errors``) unless ``on_error="warn"``, which warns for each and returns the others.
    """
    _check(table, on_error)
    measured = _native.measure(_paths(paths), _fspath(manifest), options)
    _failed(measured.errors, on_error)
    for file, why in measured.without_braking:
        warnings.warn(f"{file}: {why}", BrakevalWarning, stacklevel=2)
    parquet = measured.events_parquet() if events else measured.stops_parquet()
    return _table(parquet, table)


def _fspath(path: Optional[PathLike]) -> Optional[str]:
    return None if path is None else os.fspath(path)


@dataclass
class Comparison:
    """Bench against road (``brakeval compare``), the road as the reference."""

    differences: Any
    """The difference table (``--format parquet``): condition, figure, bench, road, the
    difference in % and its note, one row per condition and figure."""
    document: Dict[str, Any]
    """What ``--format json`` prints: the differences, and the ``audit`` of a printed table and
    the ``repeats`` (Welch intervals) where they apply."""
    warnings: List[str] = field(default_factory=list)
    """What a reader should be warned of (a log given as the other rig's)."""


def compare(
    bench: Paths,
    road: Paths,
    *,
    conditions: Optional[Sequence[str]] = None,
    printed: Optional[PathLike] = None,
    bench_map: Optional[PathLike] = None,
    road_map: Optional[PathLike] = None,
    bench_mu: Optional[float] = None,
    road_mu: Optional[float] = None,
    table: TableKind = "pandas",
    on_error: OnError = "raise",
    **options: Unpack[EvalOptions],
) -> Comparison:
    """Bench against road, as ``brakeval compare``: |bench − road| / |road| · 100 per figure.

    ``bench`` and ``road`` are one log or metrics table each (``compare BENCH ROAD``), or lists
    of them (``--bench ... --road ...``, paired by ``conditions`` when given, else by each log's
    condition; repeats of a condition are compared over their repeats). ``printed`` audits a
    printed difference table. ``bench_map``/``road_map`` and ``bench_mu``/``road_mu`` set one
    side's mapping and k instead of ``map`` and ``mu``.
    """
    _check(table, on_error)
    bench_paths, road_paths = _paths(bench), _paths(road)
    pair = isinstance(bench, (str, os.PathLike)) and isinstance(road, (str, os.PathLike))
    compared = _native.compare(
        bench_paths,
        road_paths,
        pair,
        list(conditions or []),
        None,
        _fspath(printed),
        _fspath(bench_map),
        _fspath(road_map),
        bench_mu,
        road_mu,
        options,
    )
    return _comparison(*compared, table, on_error)


def _comparison(document, differences, noticed, errors, table, on_error) -> Comparison:
    """What the extension's ``compare`` gave, as a :class:`Comparison`."""
    _failed(errors, on_error)
    return Comparison(_table(differences, table), json.loads(document), list(noticed))


def compare_manifest(
    manifest: PathLike,
    *,
    printed: Optional[PathLike] = None,
    table: TableKind = "pandas",
    on_error: OnError = "raise",
    **options: Unpack[EvalOptions],
) -> Comparison:
    """Bench against road over a campaign manifest (CSV ``side,condition,file``), as
    ``brakeval compare --manifest FILE``."""
    _check(table, on_error)
    compared = _native.compare(
        [], [], False, [], os.fspath(manifest), _fspath(printed), None, None, None, None, options
    )
    return _comparison(*compared, table, on_error)


def summary(
    inputs: Paths,
    *,
    by: Union[str, Sequence[str]] = ("condition",),
    table: TableKind = "pandas",
    on_error: OnError = "raise",
    **options: Unpack[EvalOptions],
) -> Any:
    """Repeated stops summarised, as ``brakeval summary ... --format parquet``.

    ``inputs`` are logs, metrics tables (CSV), metrics JSON or Parquet shards (such as
    :func:`metrics` or a campaign writes), or directories of them. The stops are grouped by
    ``by`` (``condition`` by default; any label or metadata key), and each figure of each group
    has n, mean, standard deviation, min, max and the 95 % interval of the mean (Student t).
    With no stop in any input there is no table to give: that raises, whatever ``on_error``
    says, naming the first input that could not be read if one could not.
    """
    _check(table, on_error)
    labels = [by] if isinstance(by, str) else list(by)
    parquet, errors = _native.summary(_paths(inputs), labels, options)
    _failed(errors, on_error)
    return _table(parquet, table)


@dataclass
class Judgement:
    """A series held to a test procedure (``brakeval judge``)."""

    verdict: str
    """``pass``, ``fail``, or ``incomplete`` (a test with too few valid stops to decide)."""
    exit_code: int
    """What ``brakeval judge`` exits with: 0 pass, 1 fail or incomplete."""
    document: Dict[str, Any]
    """What ``--format json`` prints: ``tests``, ``requirements`` (each with its clause, rule,
    ``measured``, ``limit``, ``margin`` and ``status``), ``runs`` (each stop's validity and why)."""

    @property
    def passed(self) -> bool:
        """Whether every requirement judged passed."""
        return self.verdict == "pass"

    @property
    def requirements(self) -> List[Dict[str, Any]]:
        """Each requirement: its test, clause, rule, ``measured``, ``limit`` and ``status``."""
        return self.document["requirements"]

    @property
    def runs(self) -> List[Dict[str, Any]]:
        """Each stop: its log, test, load, validity and why."""
        return self.document["runs"]


def judge(
    procedure: Union[str, PathLike],
    logs: Optional[Paths] = None,
    *,
    test: Optional[str] = None,
    load: Optional[str] = None,
    manifest: Optional[PathLike] = None,
    vmax: Optional[float] = None,
    vehicle_width: Optional[float] = None,
    vehicle_length: Optional[float] = None,
    junit: Optional[PathLike] = None,
    **options: Unpack[EvalOptions],
) -> Judgement:
    """Hold a series of runs to a test procedure, as ``brakeval judge``.

    ``procedure`` is a shipped one (``fmvss135``, ``r13h``, ``r13``; see :func:`procedures`) or
    a procedure file (TOML, docs/judge.md). Each log is put into ``test`` (with ``load``), or
    assigned by ``manifest`` (CSV ``file,test[,load][,order]``), or by its own ``test`` tag.
    ``vmax`` gives the speed of tests that follow from it; ``vehicle_width`` and
    ``vehicle_length`` a lane rule's vehicle. ``junit`` also writes JUnit XML there.
    A log that cannot be read raises: no verdict is given for a series with runs missing.
    """
    document, code = _native.judge(
        os.fspath(procedure),
        _paths(logs),
        test,
        load,
        _fspath(manifest),
        vmax,
        vehicle_width,
        vehicle_length,
        _fspath(junit),
        options,
    )
    parsed = json.loads(document)
    return Judgement(parsed["verdict"], code, parsed)


def procedures() -> Dict[str, Dict[str, Any]]:
    """The shipped procedures: id → its title and the ids of its tests (``judge --list``)."""
    return {pid: {"title": title, "tests": tests} for pid, title, tests in _native.procedures()}


def inspect(path: PathLike) -> Dict[str, Any]:
    """What a log holds, as ``brakeval inspect LOG --format json``: its format, channels or
    columns (rate, range, unit, the canonical signal each already is) and a suggested mapping
    (``suggested_mapping``, with the TOML to start from)."""
    return json.loads(_native.inspect(os.fspath(path)))


def read(path: PathLike, *, table: TableKind = "pandas", **options: Unpack[EvalOptions]) -> Any:
    """A log's samples as a table: ``time_s``, then every signal by its canonical name in SI
    units (``vehicle_speed_mps``, ``wheel_speed_fl_mps``, ``brake_pressure_fl_pa``), on the log's common
    time base, as the metrics read it (with ``map`` and ``repair_time`` applied). For plotting a
    stop from a row of :func:`metrics` (its ``t0_s`` and ``t_end_s``)."""
    _check(table)
    return _table(_native.read(os.fspath(path), options), table)


def simulate(
    output: PathLike,
    *,
    rig: Literal["road", "bench", "quarter"] = "road",
    inertia: Literal["mech", "em", "coupled"] = "em",
    surface: Literal["high", "low", "split"] = "high",
    v0: float = 50.0,
    set_decel: Optional[float] = None,
    equivalent_mu: float = 0.5,
    cycle: Optional[Literal["ftp75"]] = None,
    cycle_file: Optional[PathLike] = None,
    seed: int = 1,
    rate: float = 1000.0,
    params: Optional[PathLike] = None,
    compression: Literal["zstd", "lz4", "none"] = "zstd",
    encoding: Optional[Literal["json", "cdr", "protobuf"]] = None,
) -> Path:
    """Simulate one ABS stop of the paper's light truck (or a drive cycle) and write it as a log,
    as ``brakeval simulate``: ``output`` ends in ``.mcap``, ``.csv`` or ``.mf4``.

    ``rig`` is the road, the double-drum ``bench`` (with its ``inertia`` emulation) or one wheel
    on its drums (``quarter``, at ``equivalent_mu``); ``surface`` high (φ = 0.78), low (0.27) or
    split; ``v0`` in km/h; ``rate`` the log's rate, Hz; ``params`` a TOML of parameter
    overrides. The same seed gives the same bytes. The simulator's warnings (a placement angle
    clamped, the motor torque limit reached) are issued as :class:`BrakevalWarning`. Returns the
    output's path.
    """
    noticed = _native.simulate(
        os.fspath(output),
        rig,
        inertia,
        surface,
        float(v0),
        set_decel,
        float(equivalent_mu),
        cycle,
        _fspath(cycle_file),
        int(seed),
        float(rate),
        _fspath(params),
        compression,
        encoding,
    )
    for w in noticed:
        warnings.warn(w, BrakevalWarning, stacklevel=2)
    return Path(output)

