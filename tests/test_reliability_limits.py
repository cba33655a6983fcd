"""Size limits that turn would-be aborts (allocations of hundreds of gigabytes, capacity
overflows) and hours-long runs into a prompt ``ValueError``: the swarm's ``minimize``, the
simulator's log, and the particle filter's state loader.

The reproducers that aborted the interpreter run in a child process with a 4 GB address
space limit and a timeout, so a regression fails the test instead of killing pytest or
exhausting the machine.
"""

import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import lsoslam

LIMIT_BYTES = 4_000_000_000


def _limit_memory() -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (LIMIT_BYTES, LIMIT_BYTES))


def run_guarded(code: str, timeout: float = 60.0) -> str:
    """Run ``code`` in a child interpreter with limited memory; return its stdout.

    The child must exit normally (an abort, a signal or a timeout fails the test).
    """
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=_limit_memory,
        env={"PYTHONPATH": ":".join(sys.path), "RUST_BACKTRACE": "0"},
    )
    assert out.returncode == 0, f"exit {out.returncode}: {out.stderr[-2000:]}"
    return out.stdout


# -- item 1: the king's line search of LsoOptimizer.minimize ---------------------------------


def test_minimize_refuses_a_king_search_of_d_squared_n_coordinates_within_a_second():
    out = run_guarded(
        """
        import time
        import numpy as np
        import lsoslam
        opt = lsoslam.LsoOptimizer(n_lions=10, iterations=5)
        t = time.perf_counter()
        try:
            opt.minimize("sphere", -np.ones(10**5), np.ones(10**5))
        except ValueError as e:
            print("ValueError", time.perf_counter() - t, e)
        """
    )
    assert out.startswith("ValueError"), out
    seconds, message = out.split(" ", 2)[1:]
    assert float(seconds) < 1.0
    assert "n_lions" in message and "D = 100000" in message
    assert str(10 * 10**5 * 10**5) in message  # the cost, 2 (n / 2) D^2


def test_minimize_refuses_a_callable_objective_before_calling_it():
    out = run_guarded(
        """
        import numpy as np
        import lsoslam
        calls = []
        def f(x):
            calls.append(x.shape)
            return np.zeros(len(x))
        try:
            lsoslam.LsoOptimizer(n_lions=30, iterations=1).minimize(f, -np.ones(10**4), np.ones(10**4))
        except ValueError as e:
            print("ValueError", len(calls), e)
        """
    )
    assert out.startswith("ValueError 0 "), out
    assert "n_lions = 30" in out


def test_minimize_in_a_thousand_dimensions_still_runs():
    opt = lsoslam.LsoOptimizer(n_lions=10, iterations=5, seed=2)
    lo, hi = -np.ones(1000), np.ones(1000)
    result = opt.minimize("sphere", lo, hi)
    assert result.x.shape == (1000,)
    assert np.isfinite(result.fun)
    # The search moved: the best objective falls over the iterations.
    assert result.history["best"][-1] < result.history["best"][0]


def test_the_original_mode_is_not_subject_to_the_kings_budget():
    # It costs n D per iteration.
    out = run_guarded(
        """
        import numpy as np
        import lsoslam
        original = lsoslam.LsoOptimizer(n_lions=10, iterations=2, mode="original")
        print(original.minimize("sphere", -np.ones(10**5), np.ones(10**5)).fun)
        """
    )
    assert np.isfinite(float(out))


# -- item 2: the simulator's log -------------------------------------------------------------


def test_simulating_a_million_loops_is_refused_before_simulating():
    out = run_guarded(
        """
        import time
        import lsoslam
        t = time.perf_counter()
        try:
            lsoslam.Simulator(loops=10**6).run()
        except ValueError as e:
            print("ValueError", time.perf_counter() - t, e)
        """
    )
    assert out.startswith("ValueError"), out
    seconds, message = out.split(" ", 2)[1:]
    assert float(seconds) < 1.0
    assert "loops" in message and "max_steps_per_waypoint" in message


@pytest.mark.parametrize(
    "overrides",
    [{"dt": 1e3, "max_steps_per_waypoint": 10**9}, {"max_steps_per_waypoint": 10**7 + 1}, {"loops": 10**7 + 1}],
)
def test_step_counts_past_the_log_limit_are_refused_at_construction(overrides):
    name = "loops" if "loops" in overrides else "max_steps_per_waypoint"
    with pytest.raises(ValueError, match=name):
        lsoslam.Simulator(**overrides)


def test_limits_leave_ordinary_runs_alone():
    assert len(lsoslam.Simulator(loops=2, seed=1).run().dts) == 17_382  # as the bailey preset
    # The largest budget accepted is the log's limit.
    lsoslam.Simulator(max_steps_per_waypoint=10**7)


# -- item 3: the filter state loader ---------------------------------------------------------


@pytest.fixture
def filt():
    return lsoslam.FastSlam2(5, seed=1)


def test_state_with_a_billion_particles_is_refused_before_allocating():
    out = run_guarded(
        """
        import numpy as np
        import lsoslam
        f = lsoslam.FastSlam2(5)
        state = f._core.get_state()
        # A broadcast view: 24 GB as rows, 24 bytes of memory.
        state["poses"] = np.broadcast_to(np.zeros(3), (10**9, 3))
        try:
            f._core.set_state(state)
        except ValueError as e:
            print("ValueError", e)
        """
    )
    assert out.startswith("ValueError"), out
    assert "n_particles" in out and "1000000000" in out


@pytest.mark.parametrize(
    "sizes",
    [
        [2**62, 2**62, 2**62, 2**62, 0],  # the sum overflows
        [2**63 - 1, 1, 0, 0, 0],  # the sum wraps to a small number
        [-1, 1, 0, 0, 0],  # negative
        [3, 0, 0, 0, 0],  # more landmarks than landmark_means has rows
    ],
)
def test_state_map_sizes_are_checked_with_exact_arithmetic(filt, sizes):
    state = filt._core.get_state()
    state["map_sizes"] = np.array(sizes, dtype=np.int64)
    with pytest.raises(ValueError, match="map_sizes"):
        filt._core.set_state(state)


def test_refused_states_leave_the_filter_usable(filt):
    state = filt._core.get_state()
    for bad in (
        dict(state, poses=np.zeros((6, 3))),
        dict(state, map_sizes=np.array([2**62] * 4 + [0])),
    ):
        with pytest.raises(ValueError):
            filt._core.set_state(bad)
    filt.predict([3.0, 0.0], 0.025)
    assert np.all(np.isfinite(filt.estimate))
    filt._core.set_state(filt._core.get_state())


def test_pickled_filter_with_a_billion_particles_is_refused():
    f = lsoslam.FastSlam2(5)
    s = f.__getstate__()
    s["_params"] = dict(s["_params"], n_particles=10**9)
    g = lsoslam.FastSlam2.__new__(lsoslam.FastSlam2)
    with pytest.raises(ValueError, match="n_particles"):
        g.__setstate__(s)


def test_state_timing_is_immediate(filt):
    state = filt._core.get_state()
    state["poses"] = np.broadcast_to(np.zeros(3), (10**7, 3))
    t = time.perf_counter()
    with pytest.raises(ValueError, match="n_particles"):
        filt._core.set_state(state)
    assert time.perf_counter() - t < 1.0


def test_the_issues_ten_thousand_dimensions_are_refused_at_once():
    # Issue 18, item 1: 10 lions in 10**4 dimensions need 10**9 king candidates per
    # iteration (minutes of work): refused before any evaluation, naming the cost.
    with pytest.raises(ValueError, match=r"n_lions.*D = 10000"):
        lsoslam.LsoOptimizer(n_lions=10, iterations=5).minimize("sphere", -np.ones(10**4), np.ones(10**4))
