"""Checks the ``lsoslam`` subcommands make before any work.

A study may run for minutes; an output folder under a regular file, a missing input or a
particle count the core refuses must fail at once, in one line, not after the runs (or as a
traceback). Every check raises a one-line ``ValueError`` naming the option, what was
expected and what was got; numbers the filters take are checked by building a filter with
them (:func:`lsoslam.algorithms.check_params` and the core's own limits), so the messages are
the library's. Nothing here creates a file or folder.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .. import algorithms as registry


def output_folder(path: str | os.PathLike, option: str = "--out") -> Path:
    """A folder the study can create (with its parents) or write into.

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        If ``path`` is an existing file, lies under a file, or its nearest existing
        folder is not writable.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{option}: expected a folder, got {str(p)!r}, which is a file")
    _writable_ancestor(p, option)
    return p


def output_file(path: str | os.PathLike, option: str) -> Path:
    """A file the command can write (overwriting one that exists), in an existing folder.

    Raises
    ------
    ValueError
        If ``path`` is a folder, its folder does not exist or is a file, or is not writable.
    """
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{option}: expected a file name, got {str(p)!r}, which is a folder")
    if p.exists() and not os.access(p, os.W_OK):
        raise ValueError(f"{option}: expected a writable file, got {str(p)!r}, which is read-only")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise ValueError(f"{option}: expected a file in an existing folder, got {str(p)!r} ({str(parent)!r} does not exist)")
    if not parent.is_dir():
        raise ValueError(f"{option}: expected a file in a folder, got {str(p)!r} ({str(parent)!r} is a file)")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{option}: expected a file in a writable folder, got {str(p)!r} ({str(parent)!r} is not writable)")
    return p


def input_folder(path: str | os.PathLike, option: str = "path") -> Path:
    """An existing, readable folder.

    Raises
    ------
    ValueError
        If ``path`` does not exist, is a file, or cannot be listed.
    """
    p = Path(path)
    if not p.exists():
        raise ValueError(f"{option}: expected an existing folder, got {str(p)!r}, which does not exist")
    if not p.is_dir():
        raise ValueError(f"{option}: expected a folder, got {str(p)!r}, which is a file")
    if not os.access(p, os.R_OK | os.X_OK):
        raise ValueError(f"{option}: expected a readable folder, got {str(p)!r}")
    return p


def at_least(value: int | float, option: str, minimum: int | float) -> None:
    """``value >= minimum`` (NaN fails), else a ValueError naming ``option``."""
    if not value >= minimum:
        kind = "an integer" if isinstance(minimum, int) and isinstance(value, int) else "a number"
        raise ValueError(f"{option}: expected {kind} >= {minimum}, got {value!r}")


def filters(
    algorithms: Sequence[str],
    particles: Iterable[int],
    seeds: Iterable[int] = (1,),
    params: Mapping[str, Mapping[str, Any]] | None = None,
    threads: Iterable[int | None] = (None,),
    **filter_kwargs: Any,
) -> None:
    """Every filter a study will build can be built: each algorithm with its ``params`` and
    ``filter_kwargs``, each particle count, each seed and each thread count.

    Particle counts, seeds and thread counts are checked on a plain FastSLAM 2.0 (the core
    checks them alike for every algorithm), one at a time, so a large count costs one
    allocation, not one per algorithm.

    Raises
    ------
    ValueError
        The registry's or the core's message for the first value refused.
    """
    params = dict(params or {})
    registry.check_params({a: {**filter_kwargs, **params.get(a, {})} for a in dict.fromkeys(algorithms)})
    base = registry.get("fastslam2")
    seeds = list(seeds)
    for n in dict.fromkeys(particles):
        base.make(n, seeds[0] if seeds else 1)
    for s in dict.fromkeys(seeds):
        base.make(1, s)
    for t in dict.fromkeys(threads):
        base.make(1, 1, n_threads=t)


def _writable_ancestor(p: Path, option: str) -> None:
    """The nearest existing folder of ``p`` (``p`` itself if it exists) is a writable folder."""
    probe = p.absolute()
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise ValueError(f"{option}: expected a folder, got {str(p)!r}, which is under the file {str(probe)!r}")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ValueError(f"{option}: expected a writable folder, got {str(p)!r} ({str(probe)!r} is not writable)")
