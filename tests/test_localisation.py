"""Localisation mode: the particle filters started from a given landmark map."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import lsoslam
from lsoslam import metrics


@pytest.fixture(scope="module")
def log() -> lsoslam.Log:
    return lsoslam.Simulator(seed=3).run()


@pytest.mark.parametrize("cls", [lsoslam.FastSlam2, lsoslam.FastSlam1])
def test_a_fixed_true_map_never_moves_and_beats_slam(log, cls):
    slam = cls(n_particles=30, seed=2).run(log)
    local = cls(n_particles=30, seed=2, landmark_map=(log.landmark_ids, log.landmarks)).run(log)
    np.testing.assert_array_equal(local.landmark_ids, log.landmark_ids)
    np.testing.assert_array_equal(local.landmarks, log.landmarks)
    assert np.all(local.landmark_covariances == 0.0)
    assert np.isfinite(local.estimates).all()
    e_slam, e_local = metrics.ape(log, slam)["mean"], metrics.ape(log, local)["mean"]
    assert e_local < 0.5 * e_slam, (e_local, e_slam)


def test_a_pickled_localising_filter_continues_identically(log):
    f = lsoslam.FastSlam2(n_particles=20, seed=5, landmark_map=(log.landmark_ids, log.landmarks))
    f.reset(log)
    def steps(filt, k0, k1):
        for k in range(k0, k1):
            filt.predict(log.controls[k], float(log.dts[k]))
            filt.update(log.observations_at(k))
    steps(f, 0, 800)
    g = pickle.loads(pickle.dumps(f))
    steps(f, 800, 1600)
    steps(g, 800, 1600)
    np.testing.assert_array_equal(f.particles, g.particles)
    np.testing.assert_array_equal(f.log_weights, g.log_weights)
    np.testing.assert_array_equal(g.landmarks, log.landmarks)
    assert g.landmark_map[0].tolist() == log.landmark_ids.tolist()


def test_unknown_ids_are_mapped_and_an_uncertain_map_is_refined(log):
    half = len(log.landmark_ids) // 2
    given = (log.landmark_ids[:half], log.landmarks[:half])
    res = lsoslam.FastSlam2(n_particles=20, seed=1, landmark_map=given, landmark_map_covariance=0.05).run(log)
    np.testing.assert_array_equal(res.landmark_ids[:half], log.landmark_ids[:half])
    assert set(res.landmark_ids[half:].tolist()) <= set(log.landmark_ids[half:].tolist())
    assert len(res.landmark_ids) > half
    assert not np.array_equal(res.landmarks[:half], log.landmarks[:half])
    assert (res.landmark_covariances[:half, 0, 0] < 0.05).all()
    covs = np.repeat(np.eye(2)[None] * 0.05, half, axis=0)
    same = lsoslam.FastSlam2(n_particles=20, seed=1, landmark_map=given, landmark_map_covariance=covs).run(log)
    np.testing.assert_array_equal(same.estimates, res.estimates)


def test_the_map_survives_reset_and_is_in_the_parameters():
    f = lsoslam.FastSlam2(n_particles=5, landmark_map=([7, 9], [[1.0, 2.0], [3.0, 4.0]]))
    assert f.landmark_ids.tolist() == [7, 9]
    f.predict(np.array([1.0, 0.0]), 0.1)
    f.update(np.array([[3.0, 0.5, 7.0], [2.0, -0.2, 11.0]]))
    assert f.landmark_ids.tolist() == [7, 9, 11]
    np.testing.assert_array_equal(f.landmarks[:2], [[1.0, 2.0], [3.0, 4.0]])
    f.reset()
    assert f.landmark_ids.tolist() == [7, 9]
    assert f.landmark_map_covariance == 0.0
    assert lsoslam.FastSlam2().landmark_map is None


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"landmark_map": ([1, 1], [[0, 0], [1, 1]])}, "distinct ids"),
        ({"landmark_map": ([1, 2], [[0, 0], [np.nan, 1]])}, "finite"),
        ({"landmark_map": ([1, 2, 3], [[0, 0], [1, 1]])}, "landmark_map ids"),
        ({"landmark_map": ([-1], [[0, 0]])}, "integer >= 0"),
        ({"landmark_map": ([1.5], [[0, 0]])}, "integer >= 0"),
        ({"landmark_map": "map"}, "landmark_map"),
        ({"landmark_map": ([1], [[0, 0]]), "landmark_map_covariance": -1.0}, "landmark_map_covariance"),
        ({"landmark_map": ([1], [[0, 0]]), "landmark_map_covariance": [[[1.0, 2.0], [2.0, 1.0]]]}, "semi-definite"),
        ({"landmark_map": ([1, 2], [[0, 0], [1, 1]]), "landmark_map_covariance": np.zeros((3, 2, 2))}, "(2, 2, 2)"),
        ({"landmark_map_covariance": 1.0}, "applies only with a landmark_map"),
    ],
)
def test_bad_maps_are_refused_with_a_message(kwargs, message):
    with pytest.raises(ValueError, match=None) as info:
        lsoslam.FastSlam2(n_particles=3, **kwargs)
    assert message in str(info.value), str(info.value)
