"""The research harness: the studies behind the ``lsoslam`` subcommands.

* :mod:`~lsoslam.studies.experiments`: the paper's Monte Carlo experiment (``lsoslam compare``);
* :mod:`~lsoslam.studies.sweep`: one optimiser parameter varied (``lsoslam sweep``);
* :mod:`~lsoslam.studies.tradeoff`: accuracy against time (``lsoslam tradeoff``);
* :mod:`~lsoslam.studies.bench`: timings and memory (``lsoslam bench``);
* :mod:`~lsoslam.studies.dataset_runs`: filters on real data (``lsoslam dataset``);
* :mod:`~lsoslam.studies.checks`: what the subcommands check before any work;
* :mod:`~lsoslam.studies.report`: the tables, labels and JSON they share;
* :mod:`~lsoslam.studies.paper`: the paper's published numbers (``paper_results.json``).

Every study names its algorithms through :mod:`lsoslam.algorithms`. The submodules load on
first use, so importing this package costs nothing.
"""

from __future__ import annotations

import importlib
from typing import Any

_SUBMODULES = ("bench", "checks", "dataset_runs", "experiments", "paper", "report", "sweep", "swarm_table", "tradeoff")
__all__ = list(_SUBMODULES)


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
