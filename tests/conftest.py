"""Shared logs. Simulating a loop takes milliseconds; the logs are read-only, so one copy per
session is safe to share."""

from __future__ import annotations

import pytest

import lsoslam

import _ref


@pytest.fixture(scope="session")
def paper_log() -> lsoslam.Log:
    """The paper preset, one loop, seed 1."""
    return lsoslam.Simulator(preset="paper", seed=1).run()


@pytest.fixture(scope="session")
def short_log() -> lsoslam.Log:
    """The first 1000 steps of the paper preset with seed 3 (111 observation instants)."""
    return _ref.truncate_log(lsoslam.Simulator(preset="paper", seed=3).run(), 1000)


@pytest.fixture(scope="session")
def medium_log() -> lsoslam.Log:
    """The first 2000 steps of the paper preset with seed 2."""
    return _ref.truncate_log(lsoslam.Simulator(preset="paper", seed=2).run(), 2000)


@pytest.fixture(autouse=True)
def _no_figures_left_open():
    """Plots drawn without ``ax`` land on pyplot's current figure: close every figure after
    each test, so no test draws on another's."""
    yield
    import sys

    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close("all")
