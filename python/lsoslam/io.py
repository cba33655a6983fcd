"""Trajectory files: the TUM format, for evaluation tools such as ``evo``.

A TUM trajectory file has one pose per line, ``timestamp tx ty tz qx qy qz qw``, separated by
spaces; lines starting with ``#`` are comments. The planar poses ``[x, y, heading]`` of this
package are written with ``tz = 0`` and the rotation about z by the heading:
``qx = qy = 0, qz = sin(heading / 2), qw = cos(heading / 2)``.
"""

from __future__ import annotations

import codecs
import os
from pathlib import Path

import numpy as np

from ._validate import as_array

__all__ = ["read_tum", "write_tum", "write_tum_result"]

_HEADER = "# timestamp tx ty tz qx qy qz qw"


def write_tum(path: str | os.PathLike, times, poses, *, header: bool = True) -> None:
    """Write planar poses as a TUM trajectory.

    Parameters
    ----------
    path : path
        The file to write (overwritten).
    times : array_like, shape (T,)
        Timestamps (s).
    poses : array_like, shape (T, 3)
        Poses ``[x, y, heading]`` (m, m, rad).
    header : bool
        Write a ``# timestamp tx ty tz qx qy qz qw`` comment line first.
    """
    t = as_array(times, "times", (None,))
    p = as_array(poses, "poses", (len(t), 3))
    half = p[:, 2] / 2.0
    table = np.column_stack(
        [t, p[:, 0], p[:, 1], np.zeros(len(t)), np.zeros(len(t)), np.zeros(len(t)), np.sin(half), np.cos(half)]
    )
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        if header:
            fh.write(_HEADER + "\n")
        for row in table:
            fh.write(" ".join(repr(float(v)) for v in row) + "\n")


def read_tum(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Read a TUM trajectory as planar poses.

    The file is read as the dataset readers read text (see :mod:`lsoslam.datasets`): lines end
    at ``\n`` or ``\r\n`` only, a UTF-8 byte-order mark is ignored, ``#`` lines are comments,
    and every field is an ASCII decimal number (``nan``, ``inf``, ``1_0`` and non-ASCII digits
    are refused). Fields may be separated by spaces, tabs or commas.

    Returns
    -------
    times : ndarray, shape (T,)
    poses : ndarray, shape (T, 3)
        ``[tx, ty, yaw]`` with the yaw of the quaternion (its rotation about z) in [-pi, pi);
        ``tz`` and any roll/pitch are ignored.

    Raises
    ------
    ValueError
        ``"{path}:{line}: expected ..."`` for a line without 8 numbers or with a zero
        quaternion, a timestamp below the one before it, a number beyond +-1e12, or a file
        that is not UTF-8 text.
    """
    from .datasets._text import read_bytes, read_table

    path = Path(path)
    data, start = read_bytes(path)
    try:
        # Checked whole, so a binary file is refused with its path and line before any parsing.
        codecs.decode(memoryview(data)[start:], "utf-8")
    except UnicodeDecodeError as exc:
        at = start + exc.start
        line = data[:at].count(b"\n") + 1
        raise ValueError(f"{path}:{line}: expected UTF-8 text, got byte 0x{data[at]:02x}") from None
    if b"," in data:
        data = data.replace(b",", b" ")  # same length: line numbers and offsets are kept
    table, lines = read_table(path, _COLUMNS, data=data)
    back = np.diff(table[:, 0]) < 0
    if back.any():
        i = int(np.argmax(back)) + 1
        raise ValueError(
            f"{path}:{lines[i]}: expected non-decreasing timestamps, got {float(table[i, 0])!r} after {float(table[i - 1, 0])!r} (line {lines[i - 1]})"
        )
    zero = (table[:, 4:8] == 0.0).all(axis=1)
    if zero.any():
        raise ValueError(f"{path}:{lines[int(np.argmax(zero))]}: expected a non-zero quaternion")
    q = table[:, 4:8] / np.linalg.norm(table[:, 4:8], axis=1, keepdims=True)
    qx, qy, qz, qw = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    yaw = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    yaw = (yaw + np.pi) % (2 * np.pi) - np.pi
    return table[:, 0].copy(), np.column_stack([table[:, 1], table[:, 2], yaw])


_COLUMNS = ("timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw")


def write_tum_result(path: str | os.PathLike, log, result, *, header: bool = True) -> None:
    """Write a filter's estimates (``result.estimates``) at ``log.times`` as a TUM trajectory."""
    estimates = np.asarray(result.estimates)
    if estimates.shape != (len(log.times), 3):
        raise ValueError(
            f"result.estimates: expected shape ({len(log.times)}, 3) to match log.times, got {estimates.shape}"
        )
    write_tum(path, log.times, estimates, header=header)
