"""Control noise is a rate and observations are used at their own time (issue 17, items 3-4).

A step's noise must not depend on how time is cut into steps, and a filter given an
observation's own time must predict to it, update, and predict the rest of the step.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lsoslam

import _ref


@pytest.fixture(scope="module")
def log() -> lsoslam.Log:
    return lsoslam.Simulator(seed=3, loops=1).run()



def test_a_step_cut_in_two_adds_the_variance_of_the_whole() -> None:
    # Straight motion from a known pose: the along-track and heading variances are linear in
    # the control covariance, so two half steps must add what one whole step adds when the
    # noise is a rate (half of it if the noise were per step). The cross-track variance
    # also picks up the first half's heading error over the second half (a term of order
    # dt^3), so it only agrees to a few percent.
    whole, halves = lsoslam.EkfSlam(), lsoslam.EkfSlam()
    u = np.array([3.0, 0.0])
    whole.predict(u, 0.1)
    halves.predict(u, 0.05)
    halves.predict(u, 0.05)
    for i in (0, 2):
        assert halves.P[i, i] == pytest.approx(whole.P[i, i], rel=1e-9)
    assert halves.P[1, 1] == pytest.approx(whole.P[1, 1], rel=0.05)
    assert whole.P[2, 2] > 0


def test_the_default_period_keeps_the_paper_noise(log: lsoslam.Log) -> None:
    assert log.noise_dt == 0.025 and np.all(log.dts == 0.025)
    explicit = lsoslam.FastSlam2(20, seed=2, noise_dt=0.025).run(_ref.truncate_log(log, 800))
    default = lsoslam.FastSlam2(20, seed=2).run(_ref.truncate_log(log, 800))
    np.testing.assert_array_equal(explicit.estimates, default.estimates)
    other = lsoslam.FastSlam2(20, seed=2, noise_dt=0.1).run(_ref.truncate_log(log, 800))
    assert not np.array_equal(other.estimates, default.estimates)


def test_the_simulator_noise_is_a_rate() -> None:
    # Halving dt at a fixed noise_dt must leave the dead-reckoning drift per second alone:
    # the per-step deviation grows by sqrt(2), not stays fixed.
    def heading_drift(dt: float) -> float:
        drifts = []
        for seed in range(6):
            log = lsoslam.Simulator(seed=seed, dt=dt, observe_every=8).run()
            n = int(round(60.0 / dt))
            diff = log.dead_reckoning()[:n, 2] - log.true_poses[:n, 2]
            drifts.append(np.angle(np.exp(1j * diff[-1])))
        return float(np.sqrt(np.mean(np.square(drifts))))

    coarse, fine = heading_drift(0.05), heading_drift(0.025)
    assert 0.5 < fine / coarse < 2.0


def _with_times(log: lsoslam.Log, fraction: float) -> lsoslam.Log:
    steps = log.observations[:, 0].astype(int)
    times = log.times[steps] - fraction * log.dts[steps]
    return dataclasses.replace(log, observation_times=times)


@pytest.mark.parametrize("make", [lambda: lsoslam.FastSlam2(30, seed=4), lambda: lsoslam.FastSlam1(30, seed=4), lambda: lsoslam.EkfSlam()])
def test_observations_at_their_own_time_match_stepping(log: lsoslam.Log, make) -> None:
    short = _with_times(_ref.truncate_log(log, 400), 0.4)
    ran = make().run(short)
    stepped = make()
    stepped.reset(short) if hasattr(stepped, "reset") else None
    lags = short.observation_lags()
    rows = short.observations
    for k in range(len(short)):
        mine = rows[:, 0] == k
        if mine.any():
            lag = float(lags[mine][0])
            stepped.predict(short.controls[k], float(short.dts[k]) - lag)
            stepped.update(rows[mine, 1:])
            stepped.predict(short.controls[k], lag)
        else:
            stepped.predict(short.controls[k], float(short.dts[k]))
    np.testing.assert_allclose(stepped.estimate, ran.estimates[-1], rtol=0, atol=1e-9)


def test_observations_at_the_step_end_change_nothing(log: lsoslam.Log) -> None:
    short = _ref.truncate_log(log, 400)
    at_end = _with_times(short, 0.0)
    a = lsoslam.FastSlam2(30, seed=5).run(short)
    b = lsoslam.FastSlam2(30, seed=5).run(at_end)
    np.testing.assert_array_equal(a.estimates, b.estimates)
    c = lsoslam.FastSlam2(30, seed=5).run(_with_times(short, 0.5))
    assert not np.array_equal(a.estimates, c.estimates)


def test_observation_times_outside_their_step_are_refused(log: lsoslam.Log) -> None:
    short = _ref.truncate_log(log, 400)
    steps = short.observations[:, 0].astype(int)
    with pytest.raises(ValueError, match="observation_times: row 0: expected a time within its step"):
        dataclasses.replace(short, observation_times=short.times[steps] + 0.01)
    backwards = short.times[steps].copy()
    backwards[1] = backwards[0] - 0.001
    with pytest.raises(ValueError, match="observation_times"):
        dataclasses.replace(short, observation_times=backwards)
