"""Progress bars for long work: the ``lsoslam`` subcommands and the study functions.

One place decides how a bar looks and when it shows: tqdm on stderr, shown only when
``enabled`` and stderr is a terminal (tqdm's ``disable=None``), so a redirected run, a pipe,
a CI log or a test prints nothing. ``--quiet`` on the command line and ``progress=False`` in
Python pass ``enabled=False``.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable
from typing import Any

__all__ = ["bar"]


def bar(iterable: Iterable[Any] | None = None, *, total: int | None = None, desc: str | None = None,
        unit: str = "run", enabled: bool = True) -> Any:
    """A tqdm bar on stderr over ``iterable`` (or to ``update()`` by hand with ``total``).

    Parameters
    ----------
    iterable : iterable, optional
        What to iterate over; omit it to call ``update(n)`` by hand.
    total : int, optional
        Number of items (default ``len(iterable)`` where it has one).
    desc : str, optional
        Label on the left of the bar.
    unit : str
        What one item is (``"run"``, ``"seed"``).
    enabled : bool
        False: no output at all. True: a bar when stderr is a terminal, nothing otherwise.

    Returns
    -------
    tqdm.tqdm
        Iterate over it, or use it as a context manager and call ``update``.
    """
    from tqdm import tqdm

    # disable=None: tqdm turns itself off when stderr is not a terminal.
    return tqdm(iterable, total=total, desc=desc, unit=unit, file=sys.stderr, leave=False,
                disable=None if enabled else True, dynamic_ncols=True)
