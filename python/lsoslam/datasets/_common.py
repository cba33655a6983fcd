"""Helpers shared by the data-set readers: text tables, number checks, angles, step attachment.

Every malformed input is a ``ValueError`` that starts with ``"{path}:{line}:"`` (1-based line
numbers). The names are public so that the reader modules can import them; the module itself
is private to :mod:`lsoslam.datasets`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ._text import MAX_VALUE, fields, parse_number, read_bytes, read_table, show
from ._text import lines as text_lines

__all__ = ["MAX_VALUE", "read_table", "records", "parse_float", "parse_int"]

# The filters' limits (docs/reliability.md): positions, controls and ranges within 1e6,
# bearings within 4 pi. A value beyond them loads nowhere, so the readers refuse it at its line.
MAX_MAGNITUDE = 1e6
MAX_ANGLE = 4 * math.pi


def records(path: Path) -> list[tuple[int, list[bytes]]]:
    """The data lines of ``path`` as (1-based line number, fields), for files whose lines are
    not all numbers (the Freiburg log). Lines, comments and fields follow :mod:`._text`."""
    data, start = read_bytes(Path(path))
    out = []
    for n, line in text_lines(data, start):
        f = fields(line)
        if f is not None:
            out.append((n, f))
    return out


def parse_float(path: Path, line: int, token: bytes, what: str, limit: float = MAX_VALUE) -> float:
    return parse_number(path, line, token, what, limit)


def parse_int(path: Path, line: int, token: bytes, what: str, limit: float = MAX_VALUE) -> int:
    value = parse_number(path, line, token, what, limit)
    if value != int(value):
        raise ValueError(f"{path}:{line}: expected an integer for {what}, got {show(token)}")
    return int(value)


def check_integral(path: Path, values: np.ndarray, lines: np.ndarray, col: int, what: str) -> np.ndarray:
    v = values[:, col]
    bad = v != np.round(v)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{path}:{lines[i]}: expected an integer for {what}, got {float(v[i])!r}")
    return v.astype(np.int64)


def check_increasing(path: Path, t: np.ndarray, lines: np.ndarray, what: str = "time") -> None:
    bad = np.diff(t) <= 0
    if bad.any():
        i = int(np.argmax(bad)) + 1
        raise ValueError(
            f"{path}:{lines[i]}: expected {what} increasing, got {float(t[i])!r} after {float(t[i - 1])!r} (line {lines[i - 1]})"
        )


def check_not_decreasing(path: Path, t: np.ndarray, lines: np.ndarray, what: str = "time") -> None:
    bad = np.diff(t) < 0
    if bad.any():
        i = int(np.argmax(bad)) + 1
        raise ValueError(
            f"{path}:{lines[i]}: expected {what} not decreasing, got {float(t[i])!r} after {float(t[i - 1])!r} (line {lines[i - 1]})"
        )


def merge_repeated_times(path: Path, t: np.ndarray, lines: np.ndarray, what: str = "time") -> np.ndarray:
    """Rows to keep of a table whose ``t`` may repeat but must not go back: of each run of rows
    with the same time only the last is kept (a zero-length interval carries nothing; the
    later row is the newer value). Time going back is refused at its line."""
    d = np.diff(t)
    back = d < 0
    if back.any():
        i = int(np.argmax(back)) + 1
        raise ValueError(
            f"{path}:{lines[i]}: expected {what} increasing (rows with a repeated time are merged), "
            f"got {float(t[i])!r} after {float(t[i - 1])!r} (line {lines[i - 1]})"
        )
    keep = np.ones(len(t), dtype=bool)
    keep[:-1] = d != 0
    return keep


def check_gaps(path: Path, t: np.ndarray, lines: np.ndarray, limit: float, what: str = "time") -> None:
    """Refuse a step between consecutive (increasing) times longer than ``limit`` seconds."""
    bad = ~(np.diff(t) <= limit)
    if bad.any():
        i = int(np.argmax(bad)) + 1
        raise ValueError(
            f"{path}:{lines[i]}: expected {what} at most {limit:g} s after the row before, "
            f"got {float(t[i])!r} after {float(t[i - 1])!r} (line {lines[i - 1]})"
        )


def check_range(path: Path, values: np.ndarray, lines: np.ndarray, lo: float, hi: float, what: str, *, open_lo: bool = False) -> None:
    """Refuse values outside ``[lo, hi]`` (``(lo, hi]`` with ``open_lo``) at their line."""
    ok = (values > lo if open_lo else values >= lo) & (values <= hi)
    if not ok.all():
        i = int(np.argmax(~ok))
        bracket = "(" if open_lo else "["
        raise ValueError(f"{path}:{lines[i]}: expected {what} in {bracket}{lo:g}, {hi:g}], got {float(values[i])!r}")


def wrap(a: np.ndarray | float) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def step_times(t_all: np.ndarray, keep: np.ndarray, last_dt: float) -> tuple[float, np.ndarray, np.ndarray]:
    """``(t0, times, dts)`` of the steps that start at the kept rows of increasing ``t_all``.

    Step ``k`` runs from its row's time to the next row's (the last row of the file gets
    ``last_dt``); ``times`` are end times relative to the first kept row, ``t0``. The end of
    step ``k`` is exactly the start of step ``k + 1`` (both are the same difference
    ``t - t0``), so a measurement made at a row's time goes to the step that ends there.
    """
    t0 = float(t_all[keep][0])
    rel = t_all - t0
    ends = np.empty(len(rel))
    ends[:-1] = rel[1:]
    ends[-1] = rel[-1] + last_dt
    times = ends[keep]
    return t0, times, times - rel[keep]


def attach(times: np.ndarray, dts: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The step each time ``t`` falls in: the first step ending at or after it, so that
    ``times[k] - dts[k] < t <= times[k]`` (the condition :class:`~lsoslam.Log` checks for
    ``observation_times``, computed the same way).

    Returns ``(steps, before, after)``: ``before`` marks times at or before the start of their
    step (before the first step, or within round-off of a step boundary), ``after`` times
    after the last step's end; both are to be dropped (``steps`` is clipped there).
    """
    k = np.searchsorted(times, t, side="left")
    after = k >= len(times)
    k = np.minimum(k, len(times) - 1)
    before = ~after & ~(t > times[k] - dts[k])
    return k, before, after


def noise(value, default) -> np.ndarray:
    arr = np.asarray(default if value is None else value, dtype=float)
    if arr.shape != (2,) or not np.isfinite(arr).all() or (arr < 0).any():
        raise ValueError(f"expected two standard deviations >= 0, got {value!r}")
    return arr


def window(t_rel: np.ndarray, start: float | None, stop: float | None, path: Path) -> np.ndarray:
    """Boolean mask of the samples with ``start <= t_rel < stop``."""
    lo = -math.inf if start is None else float(start)
    hi = math.inf if stop is None else float(stop)
    if math.isnan(lo) or math.isnan(hi) or hi <= lo:
        raise ValueError(f"expected a time window with start < stop, got start={start!r}, stop={stop!r}")
    mask = (t_rel >= lo) & (t_rel < hi)
    if not mask.any():
        raise ValueError(
            f"{path}: no control in the window [{lo}, {hi}) s; the log spans [0, {float(t_rel[-1])}] s"
        )
    return mask
