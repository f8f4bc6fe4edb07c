# Type hints of the compiled extension (python/src/lib.rs). The public API is brakeval/__init__.py.
from typing import Any, Dict, List, Optional, Tuple

__version__: str

ErrorRow = Tuple[str, str, str]

class Measured:
    def stops_parquet(self) -> bytes: ...
    def events_parquet(self) -> bytes: ...
    def write_stops(self, path: str) -> None: ...
    @property
    def errors(self) -> List[ErrorRow]: ...
    @property
    def without_braking(self) -> List[Tuple[str, str]]: ...
    @property
    def stop_count(self) -> int: ...
    @property
    def log_count(self) -> int: ...

def evaluate(path: str, options: Optional[Dict[str, Any]] = None) -> str: ...
def measure(paths: List[str], manifest: Optional[str] = None, options: Optional[Dict[str, Any]] = None) -> Measured: ...
def compare(
    bench: List[str],
    road: List[str],
    pair: bool,
    conditions: List[str],
    manifest: Optional[str],
    printed: Optional[str],
    bench_map: Optional[str],
    road_map: Optional[str],
    bench_mu: Optional[float],
    road_mu: Optional[float],
    options: Optional[Dict[str, Any]] = None,
) -> Tuple[str, bytes, List[str], List[ErrorRow]]: ...
def summary(inputs_given: List[str], by: List[str], options: Optional[Dict[str, Any]] = None) -> Tuple[bytes, List[ErrorRow]]: ...
def judge(
    procedure: str,
    logs: List[str],
    test: Optional[str],
    load: Optional[str],
    manifest: Optional[str],
    vmax: Optional[float],
    vehicle_width: Optional[float],
    vehicle_length: Optional[float],
    junit: Optional[str],
    options: Optional[Dict[str, Any]] = None,
) -> Tuple[str, int]: ...
def inspect(path: str) -> str: ...
def read(path: str, options: Optional[Dict[str, Any]] = None) -> bytes: ...
def option_names() -> List[Tuple[str, str]]: ...
def procedures() -> List[Tuple[str, str, List[str]]]: ...
def simulate(
    output: str,
    rig: str,
    inertia: str,
    surface: str,
    v0: float,
    set_decel: Optional[float],
    equivalent_mu: float,
    cycle: Optional[str],
    cycle_file: Optional[str],
    seed: int,
    rate: float,
    params: Optional[str],
    compression: str,
    encoding: Optional[str],
) -> List[str]: ...
