"""Helpers shared by the data-set readers: text tables, number checks, angles, step attachment.

Every malformed input is a ``ValueError`` that starts with ``"{path}:{line}:"`` (1-based line
numbers). The names are public so that the reader modules can import them; the module itself
is private to :mod:`lsoslam.datasets`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def read_lines(path: Path) -> list[tuple[int, list[str]]]:
    """The non-comment, non-blank lines of ``path`` as (1-based line number, fields)."""
    with open(path, encoding="utf-8", errors="replace", newline=None) as fh:
        text = fh.read()
    out = []
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        out.append((n, s.split()))
    return out


# Largest magnitude accepted for any number in a data file: epoch times are about 1e9 s and
# coordinates metres; beyond this differences and squares would overflow downstream.
MAX_VALUE = 1e12


def parse_float(path: Path, line: int, token: str, what: str) -> float:
    try:
        value = float(token)
    except ValueError:
        raise ValueError(f"{path}:{line}: expected a number for {what}, got {token!r}") from None
    if not math.isfinite(value) or abs(value) > MAX_VALUE:
        raise ValueError(f"{path}:{line}: expected a finite number within +-{MAX_VALUE:g} for {what}, got {token!r}")
    return value


def parse_int(path: Path, line: int, token: str, what: str) -> int:
    value = parse_float(path, line, token, what)
    if value != int(value):
        raise ValueError(f"{path}:{line}: expected an integer for {what}, got {token!r}")
    return int(value)


def read_table(path: Path, columns: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """A whitespace-separated numeric table with exactly ``len(columns)`` fields per line.

    Returns ``(values (n, c), line numbers (n,))``.
    """
    path = Path(path)
    rows = read_lines(path)
    c = len(columns)
    values = np.empty((len(rows), c))
    lines = np.empty(len(rows), dtype=np.int64)
    for i, (n, fields) in enumerate(rows):
        if len(fields) != c:
            raise ValueError(f"{path}:{n}: expected {c} columns ({' '.join(columns)}), got {len(fields)}")
        try:
            values[i] = [float(f) for f in fields]
        except ValueError:
            for f, name in zip(fields, columns):
                parse_float(path, n, f, name)  # raises with the offending field
            raise  # pragma: no cover
        bad = ~np.isfinite(values[i]) | (np.abs(values[i]) > MAX_VALUE)
        if bad.any():
            k = int(np.argmax(bad))
            raise ValueError(f"{path}:{n}: expected a finite number within +-{MAX_VALUE:g} for {columns[k]}, got {fields[k]!r}")
        lines[i] = n
    return values, lines


def check_integral(path: Path, values: np.ndarray, lines: np.ndarray, col: int, what: str) -> np.ndarray:
    v = values[:, col]
    bad = v != np.round(v)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{path}:{lines[i]}: expected an integer for {what}, got {v[i]!r}")
    return v.astype(np.int64)


def check_increasing(path: Path, t: np.ndarray, lines: np.ndarray, what: str = "time") -> None:
    bad = np.diff(t) <= 0
    if bad.any():
        i = int(np.argmax(bad)) + 1
        raise ValueError(
            f"{path}:{lines[i]}: expected {what} increasing, got {t[i]!r} after {t[i - 1]!r} (line {lines[i - 1]})"
        )


def wrap(a: np.ndarray | float) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def attach(step_ends: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the latest step whose end time is <= ``t`` (0 for times before the first end)."""
    return np.maximum(np.searchsorted(step_ends, t, side="right") - 1, 0)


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
