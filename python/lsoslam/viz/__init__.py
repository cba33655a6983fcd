"""Visualisation of lsoslam runs.

* :mod:`~lsoslam.viz.plot`: matplotlib figures (part of the plain install);
* :mod:`~lsoslam.viz.rerun`: rerun recordings; its functions need rerun-sdk
  (``pip install 'lsoslam[viz]'``) and say so when it is missing.

Both submodules load on first use (``lsoslam.viz.plot`` works after ``import lsoslam``), and
neither imports its optional dependency until a function needs it.
"""

from __future__ import annotations

import importlib
from typing import Any

_SUBMODULES = ("plot", "rerun")
__all__ = list(_SUBMODULES)


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
