"""Ctrl-C during the long native calls: a real SIGINT (os.kill, so the C-level handler runs
and the core's poll sees it) stops the call with KeyboardInterrupt long before it would
have finished, and the object is usable afterwards.

Each test first times the uninterrupted call, then sends SIGINT a tenth of that time into
the same call and requires the KeyboardInterrupt well within half of it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import lsoslam
import pytest

from lsoslam import EkfSlam, FastSlam1, FastSlam2, LsoOptimizer, Simulator

pytestmark = pytest.mark.skipif(
    threading.current_thread() is not threading.main_thread() or not hasattr(signal, "setitimer"),
    reason="signals reach Python only on the main thread of a POSIX process",
)

ROOT = Path(__file__).resolve().parents[1]


def timed(call: Callable[[], Any]) -> tuple[float, Any]:
    start = time.perf_counter()
    out = call()
    return time.perf_counter() - start, out


def interrupted_after(call: Callable[[], Any], delay: float) -> float:
    """Seconds from the start of ``call`` to its KeyboardInterrupt, SIGINT sent at ``delay``."""
    timer = threading.Timer(delay, os.kill, (os.getpid(), signal.SIGINT))
    start = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            call()
        return time.perf_counter() - start
    finally:
        timer.join()


def calibrated(call: Callable[[int], Any], size: int, least: float = 0.6) -> tuple[int, float, Any]:
    """Doubles ``size`` until the uninterrupted ``call(size)`` takes at least ``least``
    seconds (on any machine); returns the size, that time and the call's result."""
    while True:
        full, out = timed(lambda: call(size))
        if full >= least or size > 2**24:
            return size, full, out
        size *= 2


def assert_prompt(full: float, call: Callable[[], Any]) -> None:
    assert full > 0.3, f"the uninterrupted call took only {full:.3f} s: too short to interrupt"
    elapsed = interrupted_after(call, 0.1 * full)
    assert elapsed < 0.5 * full, f"KeyboardInterrupt after {elapsed:.3f} s of a {full:.3f} s call"


def long_log(loops: int, seed: int = 2):
    return Simulator(seed=seed, loops=loops).run()


@pytest.mark.parametrize("cls", [FastSlam1, FastSlam2])
@pytest.mark.parametrize("n_threads", [1, 2])
def test_particle_filter_run_stops_and_keeps_its_state(cls: type, n_threads: int) -> None:
    log = long_log(1)
    n, full, expected = calibrated(lambda n: cls(n_particles=n, seed=3, n_threads=n_threads).run(log), 200)
    f = cls(n_particles=n, seed=3, n_threads=n_threads)
    for _ in range(5):
        f.predict(np.array([2.0, 0.05]), 0.1)
    before = (f.estimate.copy(), f.particles.copy())
    assert_prompt(full, lambda: f.run(log))
    # The state as before the call, and a later run as a fresh filter's.
    np.testing.assert_array_equal(f.estimate, before[0])
    np.testing.assert_array_equal(f.particles, before[1])
    again = f.run(log)
    np.testing.assert_array_equal(again.estimates, expected.estimates)
    np.testing.assert_array_equal(again.landmarks, expected.landmarks)


def test_ekf_slam_run_stops_and_keeps_its_state() -> None:
    loops, full, expected = calibrated(lambda loops: EkfSlam().run(long_log(loops)), 4)
    log = long_log(loops)
    f = EkfSlam()
    f.predict([2.0, 0.05], 0.1)
    before = f.state.copy()
    assert_prompt(full, lambda: f.run(log))
    np.testing.assert_array_equal(f.state, before)
    np.testing.assert_array_equal(f.run(log).estimates, expected.estimates)


def test_simulator_run_stops() -> None:
    loops, full, expected = calibrated(lambda loops: Simulator(seed=4, loops=loops).run(), 8)
    sim = Simulator(seed=4, loops=loops)
    assert_prompt(full, sim.run)
    np.testing.assert_array_equal(sim.run().true_poses, expected.true_poses)


def test_builtin_minimize_stops() -> None:
    lo, hi = -np.ones(4), np.ones(4)
    iterations, full, expected = calibrated(lambda i: LsoOptimizer(n_lions=20, iterations=i, seed=5).minimize("sphere", lo, hi), 10_000)
    opt = LsoOptimizer(n_lions=20, iterations=iterations, seed=5)
    assert_prompt(full, lambda: opt.minimize("sphere", lo, hi))
    again = opt.minimize("sphere", lo, hi)
    np.testing.assert_array_equal(again.x, expected.x)


def test_python_objective_minimize_stops() -> None:
    lo, hi = -np.ones(3), np.ones(3)

    def f(x: np.ndarray) -> np.ndarray:
        return (x * x).sum(axis=1)

    iterations, full, expected = calibrated(lambda i: LsoOptimizer(n_lions=20, iterations=i, seed=5).minimize(f, lo, hi), 2_000)
    opt = LsoOptimizer(n_lions=20, iterations=iterations, seed=5)
    assert_prompt(full, lambda: opt.minimize(f, lo, hi))
    np.testing.assert_array_equal(opt.minimize(f, lo, hi).x, expected.x)


def running_native(pid: int) -> bool:
    tasks = Path(f"/proc/{pid}/task")
    try:
        return any((t / "comm").read_text().strip() == "lsoslam-run" for t in tasks.iterdir())
    except OSError:
        return False


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs /proc to see the run start")
@pytest.mark.parametrize(
    "args",
    [
        ["run", "--particles", "3000", "--loops", "3"],
        # compare's runs are on worker threads, which never see the signal: the command must
        # still end at once rather than after the runs in flight.
        ["compare", "--particles", "3000", "--runs", "4", "--workers", "2", "--quiet"],
    ],
    ids=["run", "compare"],
)
def test_cli_exits_130_with_one_line(args: list[str], tmp_path: Path) -> None:
    # The package the tests import (installed, or the source tree with its built module).
    env = {**os.environ, "PYTHONPATH": str(Path(lsoslam.__file__).resolve().parent.parent)}
    cmd = [sys.executable, "-m", "lsoslam", *args]
    proc = subprocess.Popen(cmd, env=env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # Wait until a run is under way: its worker thread is named "lsoslam-run".
        deadline = time.monotonic() + 60
        while not running_native(proc.pid):
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        start = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
        latency = time.perf_counter() - start
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert err.splitlines() == ["lsoslam: interrupted"], err
    assert latency < 2.0, f"exit {latency:.2f} s after SIGINT"
