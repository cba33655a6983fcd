"""observation_noise_scale (issue 21): a FastSLAM that trusts each measurement less than the
sensor deserves, and so is consistent (pose NEES in its band) where the plain one is not."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import lsoslam


@pytest.fixture(scope="module")
def logs():
    return [lsoslam.Simulator(preset="paper", seed=s).run() for s in (1, 2, 3)]


@pytest.mark.parametrize("cls", [lsoslam.FastSlam2, lsoslam.FastSlam1])
def test_the_scale_is_the_same_filter_as_scaled_noise(logs, cls):
    log = logs[0]
    scaled = cls(20, seed=4, observation_noise_scale=2.0).run(log)
    explicit = cls(20, seed=4, observation_noise=2.0 * np.asarray(log.observation_noise)).run(log)
    np.testing.assert_array_equal(scaled.estimates, explicit.estimates)
    plain = cls(20, seed=4).run(log)
    np.testing.assert_array_equal(plain.estimates, cls(20, seed=4, observation_noise_scale=1.0).run(log).estimates)
    assert not np.array_equal(plain.estimates, scaled.estimates)


def test_inflating_the_sensor_noise_makes_fastslam2_consistent(logs):
    band = {}
    for k in (1.0, 2.0):
        band[k] = np.mean([lsoslam.metrics.evaluate(log, lsoslam.FastSlam2(100, seed=s, observation_noise_scale=k).run(log))["nees_in_band"]
                           for s, log in enumerate(logs, 1)])
    assert band[2.0] > 0.8 and band[2.0] > band[1.0] + 0.2


def test_systematic_resampling_with_a_smaller_scale_is_consistent_and_more_accurate(logs):
    # docs/experiment.md: on the paper preset, systematic resampling with a factor of 1.5.
    runs = {}
    for name, options in (("plain", {}), ("tuned", {"resampling": "systematic", "observation_noise_scale": 1.5})):
        runs[name] = [lsoslam.metrics.evaluate(log, lsoslam.FastSlam2(100, seed=s, **options).run(log))
                      for s, log in enumerate(logs, 1)]
    band = {k: np.mean([m["nees_in_band"] for m in v]) for k, v in runs.items()}
    error = {k: np.mean([m["mean_localization_error"] for m in v]) for k, v in runs.items()}
    assert band["tuned"] > 0.8 and band["tuned"] > band["plain"] + 0.2
    assert error["tuned"] < error["plain"]


def test_the_scale_survives_pickling_and_is_checked(logs):
    log = logs[0]
    f = lsoslam.FastSlam2(10, seed=1, observation_noise_scale=1.5)
    f.reset(log)
    for k in range(300):
        f.predict(log.controls[k], log.dts[k])
        z = log.observations_at(k)
        if len(z):
            f.update(z)
    g = pickle.loads(pickle.dumps(f))
    assert g.observation_noise_scale == 1.5
    for k in range(300, 400):
        for h in (f, g):
            h.predict(log.controls[k], log.dts[k])
            z = log.observations_at(k)
            if len(z):
                h.update(z)
    np.testing.assert_array_equal(f.estimate, g.estimate)
    for bad, match in ((0.0, "> 0.0"), (-1.0, "> 0.0"), (101.0, "<= 100"), (float("nan"), "finite"), ("2", "real number")):
        with pytest.raises(ValueError, match=f"observation_noise_scale: expected .*{match}"):
            lsoslam.FastSlam2(10, observation_noise_scale=bad)
