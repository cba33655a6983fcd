"""What the studies share to report results: aligned text tables, numbers as text, labels,
strict JSON, CSV files and a line describing the machine.

Numbers are printed with four decimals (``num``), or in scientific notation from 1e5 on, and
``None`` as ``-``; an interval as ``mean +- half-width`` (``pm``). Labels come from the
algorithm registry (:func:`lsoslam.algorithms.label`).
"""

from __future__ import annotations

import csv
import math
import os
import platform
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import algorithms

__all__ = ["jsonable", "label", "machine", "num", "pm", "text_table", "write_csv"]


def label(name: str) -> str:
    """The registry label of an algorithm (``"LSO-FastSLAM 2.0"``), else ``name`` itself."""
    return algorithms.label(name)


def num(v: Any, digits: int = 4) -> str:
    """A number as table text: ``digits`` decimals, ``%.3e`` from 1e5, ``-`` for None, ``nan``
    for a non-finite float."""
    if v is None:
        return "-"
    if isinstance(v, float) and not math.isfinite(v):
        return "nan"
    return f"{v:.3e}" if abs(v) >= 1e5 else f"{v:.{digits}f}"


def pm(mean: float, half: float) -> str:
    """``mean +- half`` with :func:`num`."""
    return f"{num(mean)} +- {num(half)}"


def text_table(title: str, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A titled table: columns aligned to their widest cell, an ``algorithm`` or ``run`` column to the
    left and every other column to the right, a dashed line under the header."""
    cells = [[str(c) for c in header]] + [[str(c) for c in row] for row in rows]
    widths = [max(len(row[k]) for row in cells) for k in range(len(header))]
    left = [h in ("algorithm", "run") for h in header]

    def line(row: list[str]) -> str:
        return "  ".join(c.ljust(w) if lf else c.rjust(w) for c, w, lf in zip(row, widths, left)).rstrip()

    sep = "  ".join("-" * w for w in widths)
    return "\n".join([title, line(cells[0]), sep, *(line(r) for r in cells[1:])])


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy scalars as Python numbers, tuples as lists, keys as strings and
    non-finite floats as None, so ``json.dumps(..., allow_nan=False)`` writes strict JSON."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def write_csv(path: str | os.PathLike, columns: Sequence[str], rows: Sequence[dict]) -> Path:
    """Write ``rows`` (dicts; keys beyond ``columns`` ignored) as CSV with a header; returns the path."""
    path = Path(path)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    return path


#: A timed row whose median run takes more than this multiple of its best is flagged under its
#: table (`lsoslam bench`, with and without `--peers`): the machine's speed changed while it ran.
#: On a quiet machine the two are within about 15%, two-thread rows the widest.
SPREAD_LIMIT = 1.25


def machine() -> str:
    """A one-line description of this machine: CPU model, logical cores, Python version."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), cpu)
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} logical cores, Python {platform.python_version()}"
