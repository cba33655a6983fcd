"""Whitespace-separated numeric text files, read fast and refused exactly.

The rules every text reader of this package follows:

- A file is bytes. A UTF-8 byte-order mark at its start is ignored. Lines end at ``\\n``
  (``\\r\\n`` too: one ``\\r`` before the ``\\n``, or at the end of the file, belongs to the
  line ending); no other character ends a line (``\\x0c``, ``\\x85``, U+2028 do not), so the
  line numbers in messages are an editor's.
- A line that is empty or only spaces and tabs is blank; a line whose first character other
  than a space or tab is ``#`` is a comment and may hold any bytes. Both are skipped.
- Every other line is a data line: fields separated by spaces and tabs, each an ASCII decimal
  number ``[+-]digits[.digits][(e|E)[+-]digits]`` (or ``.digits``). Python's ``float()`` also
  takes ``1_0``, ``inf``, ``nan`` and non-ASCII digits; these are refused.
- The first malformed line is a ``ValueError`` starting with ``"{path}:{line}: "`` (1-based).

:func:`read_table` checks the bytes with numpy and parses with ``np.loadtxt`` (hundreds of
thousands of lines per second, about 3x the file's size in memory: docs/reliability.md); only
when that fast path fails does the line-by-line reader run, to name the first bad line. The
line-by-line reader is the definition: the fast path returns rows only where its checks
guarantee the same rows (data lines hold only number and separator bytes, and ``np.loadtxt``
converts each field whole with the same grammar), which tests/test_readers.py checks with
hypothesis.
"""

from __future__ import annotations

import io
import math
import re
import warnings
from pathlib import Path

import numpy as np

BOM = b"\xef\xbb\xbf"
_NUMBER = re.compile(rb"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_NON_FINITE = re.compile(rb"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_SEPARATOR = re.compile(rb"[ \t]+")

# Bytes a data line may hold (its line ending aside): the number grammar's and the separators.
_DATA_BYTE = np.zeros(256, dtype=bool)
_DATA_BYTE[list(b"0123456789+-.eE \t")] = True

_CHUNK = 1 << 24  # bytes per slice of the byte checks, so their temporaries stay small


def read_bytes(path: Path) -> tuple[bytes, int]:
    """The file's bytes and the offset of its text (3 after a UTF-8 byte-order mark, else 0)."""
    data = Path(path).read_bytes()
    return data, (len(BOM) if data.startswith(BOM) else 0)


def show(token: bytes) -> str:
    """A field as it is quoted in messages: decoded, undecodable bytes as escapes, shortened."""
    s = token.decode("utf-8", "backslashreplace")
    return repr(s if len(s) <= 40 else s[:37] + "...")


def lines(data: bytes, start: int = 0):
    """``(1-based line number, content)`` of every line, without its ``\\n`` or ``\\r\\n``."""
    n = 0
    pos = start
    end = len(data)
    while pos < end:
        nl = data.find(b"\n", pos)
        stop = end if nl < 0 else nl
        n += 1
        line = data[pos:stop]
        if line.endswith(b"\r"):
            line = line[:-1]
        yield n, line
        pos = stop + 1


def fields(line: bytes) -> list[bytes] | None:
    """The fields of a data line, or None for a blank or comment line."""
    s = line.strip(b" \t")
    if not s or s.startswith(b"#"):
        return None
    return _SEPARATOR.split(s)


def parse_number(path: Path, line: int, token: bytes, what: str, limit: float) -> float:
    """One field as a float, refused unless it is an ASCII decimal number within +-``limit``."""
    if _NUMBER.fullmatch(token) is None:
        if _NON_FINITE.fullmatch(token):
            raise ValueError(f"{path}:{line}: expected a finite number within +-{limit:g} for {what}, got {show(token)}")
        raise ValueError(f"{path}:{line}: expected a number, got {show(token)} for {what} (ASCII decimal digits only)")
    value = float(token)
    if not (math.isfinite(value) and abs(value) <= limit):
        raise ValueError(f"{path}:{line}: expected a finite number within +-{limit:g} for {what}, got {show(token)}")
    return value


def _slow_table(path: Path, data: bytes, start: int, columns: tuple[str, ...], limits: tuple[float, ...]):
    c = len(columns)
    rows: list[list[float]] = []
    numbers: list[int] = []
    for n, line in lines(data, start):
        f = fields(line)
        if f is None:
            continue
        if len(f) != c:
            raise ValueError(f"{path}:{n}: expected {c} columns ({' '.join(columns)}), got {len(f)}")
        rows.append([parse_number(path, n, tok, name, lim) for tok, name, lim in zip(f, columns, limits)])
        numbers.append(n)
    return np.asarray(rows, dtype=float).reshape(-1, c), np.asarray(numbers, dtype=np.int64)


def _line_spans(arr: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per line: start, end of its content (line ending excluded), and whether it is data."""
    size = len(arr)
    nl = np.flatnonzero(arr == 10)
    starts = np.concatenate([[0], nl + 1])
    ends = np.concatenate([nl, [size]])
    if starts[-1] == size:  # nothing after the last newline
        starts, ends = starts[:-1], ends[:-1]
    if len(starts) == 0:
        return starts, ends, np.zeros(0, dtype=bool)
    ends = ends - ((ends > starts) & (arr[np.maximum(ends - 1, 0)] == 13))
    # The first byte that is not a space or tab: one pass per leading blank, on the lines
    # that still have one (real files indent by a few spaces at most).
    pos = starts.copy()
    active = np.flatnonzero(pos < ends)
    while active.size:
        c = arr[pos[active]]
        active = active[(c == 32) | (c == 9)]
        pos[active] += 1
        active = active[pos[active] < ends[active]]
    nonblank = pos < ends
    first = arr[np.minimum(pos, size - 1)]
    return starts, ends, nonblank & (first != 35)


_ALLOWED = bytes(sorted(set(b"0123456789+-.eE \t\r\n")))


def _data_lines_clean(data: bytes, start: int, starts: np.ndarray, ends: np.ndarray, is_data: np.ndarray) -> bool:
    """Whether every byte of every data line's content is a number or separator byte.

    Quick count first (``bytes.translate`` deletes the allowed bytes, at memory speed): the
    other bytes must all lie in comment lines, and every ``\r`` must end a line. Otherwise each
    such byte is looked up to its line: fine in a comment, fatal in a data line.
    """
    rest = len(data.translate(None, _ALLOWED)) - len(data[:start].translate(None, _ALLOWED))
    lone_cr = data.count(b"\r", start) - data.count(b"\r\n", start) - data.endswith(b"\r")
    if lone_cr == 0:
        other = np.flatnonzero(~is_data)
        if len(other) <= 10_000:
            spans = zip(starts[other].tolist(), ends[other].tolist())
            in_comments = sum(len(data[start + a : start + b].translate(None, _ALLOWED)) for a, b in spans)
            if rest == in_comments:
                return True
    arr = np.frombuffer(data, dtype=np.uint8)[start:]
    for lo in range(0, len(arr), _CHUNK):
        part = arr[lo : lo + _CHUNK]
        odd = np.flatnonzero(~_DATA_BYTE[part])
        if odd.size == 0:
            continue
        odd += lo
        line = np.searchsorted(starts, odd, side="right") - 1
        inside = odd < ends[line]  # not the line ending
        if (is_data[line] & inside).any():
            return False
    return True


def _fast_table(data: bytes, start: int, c: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The rows and 1-based line numbers, or None when the file needs the line-by-line reader."""
    arr = np.frombuffer(data, dtype=np.uint8)[start:]
    starts, ends, is_data = _line_spans(arr)
    n_data = int(is_data.sum())
    numbers = np.flatnonzero(is_data) + 1
    if n_data == 0:
        return np.zeros((0, c)), numbers
    if not _data_lines_clean(data, start, starts, ends, is_data):
        return None
    fh = io.BytesIO(data)
    fh.seek(start)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            values = np.loadtxt(fh, comments="#", encoding="latin1", ndmin=2, dtype=float)
    except (ValueError, UserWarning):
        return None
    if values.shape != (n_data, c):
        return None
    return values, numbers


def read_table(
    path: str | Path, columns: tuple[str, ...], limits: tuple[float, ...] | None = None, *, data: bytes | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """A whitespace-separated numeric table with exactly ``len(columns)`` fields per data line.

    Parameters
    ----------
    path : path
        The file (named in messages).
    columns : tuple of str
        Column names, for messages.
    limits : tuple of float, optional
        Largest magnitude accepted per column (default 1e12 each).
    data : bytes, optional
        The file's bytes if already read (then ``path`` is only named).

    Returns
    -------
    values : ndarray, shape (n, c)
    lines : ndarray of int64, shape (n,)
        The 1-based line number of each row.
    """
    path = Path(path)
    c = len(columns)
    limits = tuple(float(x) for x in (limits or (MAX_VALUE,) * c))
    if data is None:
        data, start = read_bytes(path)
    else:
        start = len(BOM) if data.startswith(BOM) else 0
    fast = _fast_table(data, start, c)
    if fast is None:
        return _slow_table(path, data, start, columns, limits)
    values, numbers = fast
    bad = ~(np.abs(values) <= np.asarray(limits))  # also catches NaN
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise ValueError(
            f"{path}:{numbers[i]}: expected a finite number within +-{limits[j]:g} for {columns[j]}, got {float(values[i, j])!r}"
        )
    return values, numbers


# Largest magnitude accepted for a number in a data file unless a column says otherwise:
# epoch times are about 1e9 s; beyond this, differences and squares lose all precision.
MAX_VALUE = 1e12
