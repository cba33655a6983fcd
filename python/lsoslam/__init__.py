"""lsoslam: landmark SLAM with particle filters, with a Rust core.

FastSLAM 1.0 and 2.0, the paper's simulator (Bailey's vehicle on the example webmap), and
the metrics of "LSO-FastSLAM" (Sensors 2022, 22(3), 1297).

Quick start::

    import lsoslam
    log = lsoslam.Simulator(preset="paper", seed=1).run()
    res = lsoslam.FastSlam2(n_particles=100, seed=1).run(log)
    print(lsoslam.metrics.evaluate(log, res))
"""

from . import calibration, kernels, metrics, scenarios
from . import bounds
from . import algorithms
from ._core import DegenerateWeightsError, WaypointUnreachableError, __version__
from .ekf_slam import EkfSlam
from .filters import FastSlam1, FastSlam2
from .log import Log
from .optimizer import FireflyOptimizer, GfaOptimizer, LsoOptimizer, OptimizeResult, PsoOptimizer, SwarmOptimizer
from .result import RunResult
from .simulator import Simulator

__all__ = [
    "algorithms",
    "EkfSlam",
    "bounds",
    "calibration",
    "DegenerateWeightsError",
    "FastSlam1",
    "FastSlam2",
    "GfaOptimizer",
    "LsoOptimizer",
    "OptimizeResult",
    "PsoOptimizer",
    "FireflyOptimizer",
    "SwarmOptimizer",
    "Log",
    "RunResult",
    "Simulator",
    "WaypointUnreachableError",
    "__version__",
    "kernels",
    "metrics",
    "scenarios",
]


# Submodules that load on first use (``lsoslam.smoother``, ``lsoslam.studies``, ...): they
# are reachable after a plain ``import lsoslam`` but cost nothing until touched, so the
# import stays quick and does not load what only the studies or the figures need.
_LAZY_SUBMODULES = ("anchored", "cli", "datasets", "io", "smoother", "stats", "studies", "viz")


def __getattr__(name: str):
    if name in _LAZY_SUBMODULES:
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY_SUBMODULES))
