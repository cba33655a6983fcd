"""One filter used from two threads: while ``run()`` executes on one thread (without the
GIL), every call on the same filter from another thread is refused with a RuntimeError
naming the cause, and the run's result and final state are those of an undisturbed run.
"""

from __future__ import annotations

import copy
import pickle
import threading
import time

import numpy as np
import pytest

from lsoslam import EkfSlam, FastSlam2, Simulator

BUSY = r"busy in run\(\) on another thread"


def run_in_thread(f, log) -> tuple[threading.Thread, dict]:
    box: dict = {}

    def target() -> None:
        try:
            box["result"] = f.run(log)
        except BaseException as exc:  # reported by the test, not lost in the thread
            box["error"] = exc

    t = threading.Thread(target=target)
    t.start()
    return t, box


def wait_until_busy(f, t: threading.Thread) -> None:
    """Until ``f`` refuses a read (its run holds it) or the run thread ended."""
    while t.is_alive():
        try:
            f.estimate
        except RuntimeError:
            return
        time.sleep(0.001)
    pytest.fail("the run ended before another thread could call the filter")


def attempts(f) -> dict:
    """Every kind of call another thread might make, each expected to be refused."""
    return {
        "predict": lambda: f.predict(np.array([1.0, 0.0]), 0.1),
        "update": lambda: f.update(np.array([[5.0, 0.1, 1.0]])),
        "reset": lambda: f.reset(),
        "run": lambda: f.run(Simulator(seed=9).run()),
        "estimate": lambda: f.estimate,
        "map": lambda: f.landmark_ids,
        "pickle": lambda: pickle.dumps(f),
        "deepcopy": lambda: copy.deepcopy(f),
    }


@pytest.mark.parametrize("make", [lambda: FastSlam2(n_particles=600, seed=2), lambda: EkfSlam()], ids=["fastslam2", "ekf_slam"])
def test_calls_during_a_run_are_refused_not_lost(make) -> None:
    loops = 1 if isinstance(make(), FastSlam2) else 12
    log = Simulator(seed=1, loops=loops).run()
    expected = make().run(log)
    f = make()
    t, box = run_in_thread(f, log)
    wait_until_busy(f, t)
    refused = []
    for name, call in attempts(f).items():
        if not t.is_alive():
            break
        with pytest.raises(RuntimeError, match=BUSY):
            call()
        refused.append(name)
    t.join()
    assert "error" not in box, box.get("error")
    assert refused, "no call was made while the run was busy"
    # Nothing of the refused calls reached the filter: the run's result and final state
    # are those of an undisturbed run.
    np.testing.assert_array_equal(box["result"].estimates, expected.estimates)
    np.testing.assert_array_equal(f.estimate, expected.estimates[-1])
    # And the filter serves calls again.
    f.predict(np.array([1.0, 0.0]), 0.1)
    assert np.all(np.isfinite(f.estimate))
