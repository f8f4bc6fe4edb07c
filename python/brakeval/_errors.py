"""The errors brakeval raises: what the command line prints as ``brakeval: error: ...``."""

from __future__ import annotations

import re
from typing import List, Optional, Sequence, Tuple


class BrakevalError(ValueError):
    """A log, an option or an output that brakeval cannot work with.

    ``str(error)`` is what ``brakeval`` prints after ``brakeval: error:`` (the file, then what is
    wrong and what would fix it), but that an option is named as Python names it
    (``stop_speed``, where the command line says ``--stop-speed``). The parts:

    - ``kind``: ``"input"`` (a log or table that is unreadable, malformed or lacks a channel),
      ``"usage"`` (an option or configuration file), or ``"output"``;
    - ``file``: the file the error is about, or the option (``stop_speed``);
    - ``detail``: what is wrong, naming the channel, row or byte offset;
    - ``offset``: the byte offset the detail names, if it names one;
    - ``errors``: with several inputs, every one that failed, as ``BrakevalError`` each (this
      one first).
    """

    def __init__(
        self,
        kind: str,
        file: str,
        detail: str,
        others: Sequence[Tuple[str, str, str]] = (),
    ) -> None:
        super().__init__(f"{file}: {detail}")
        self.kind = kind
        self.file = file
        self.detail = detail
        found = re.search(r"byte offset (\d+)", detail)
        self.offset: Optional[int] = int(found.group(1)) if found else None
        self.errors: List[BrakevalError] = [self] + [
            BrakevalError(k, f, d) for (k, f, d) in others if (k, f, d) != (kind, file, detail)
        ]

    def __reduce__(self):  # pickled across processes (a Dask worker's error reaches the client)
        rest = [(e.kind, e.file, e.detail) for e in self.errors[1:]]
        return (BrakevalError, (self.kind, self.file, self.detail, rest))


class BrakevalWarning(UserWarning):
    """Something brakeval noticed and went on: a log without braking, an input skipped."""
