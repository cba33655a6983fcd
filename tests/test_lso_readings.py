"""The paper's words as options of LsoOptimizer (issue 21): roles by weight, a drawn share of
lionesses, the N + 1 joint king set, a as a crossover probability, the cubs' disturbance
reaching 0, and all of them at once as LsoOptimizer.literal()."""

from __future__ import annotations

import numpy as np
import pytest

import lsoslam
from lsoslam.optimizer import LITERAL_READING

import _ref

LOW, HIGH = -5 * np.ones(3), 5 * np.ones(3)


def _minimize(**kwargs):
    return lsoslam.LsoOptimizer(n_lions=30, iterations=20, seed=2, **kwargs).minimize("sphere", LOW, HIGH)


def test_the_joint_king_set_has_n_points_not_n_per_dimension():
    base, joint = _minimize(), _minimize(king_set="joint")
    # Per iteration the king tries 2 (N/2) = 30 points per dimension, or 30 in all.
    assert base.evaluations - joint.evaluations == 20 * 30 * (3 - 1)
    assert joint.fun < 1.0


def test_a_as_a_probability_crosses_no_pair_at_zero():
    base = _minimize(crossover=0.0)
    none = _minimize(crossover=0.0, crossover_rule="probability")
    # 6 lionesses (0.2 of 30) in 3 pairs: 6 candidates per iteration fewer.
    assert base.evaluations - none.evaluations == 20 * 6
    every = _minimize(crossover=1.0, crossover_rule="probability")
    assert every.evaluations == _minimize().evaluations


def test_a_drawn_share_of_lionesses_changes_the_roles():
    counts = set()
    for seed in range(1, 6):
        res = lsoslam.LsoOptimizer(n_lions=30, iterations=5, seed=seed, lionesses="drawn").minimize("sphere", LOW, HIGH)
        counts.add(res.evaluations)
    # The king's 90 points, the lionesses' pairs and the cubs: their count depends on beta.
    assert len(counts) > 1


def test_roles_by_weight_fall_back_to_fitness_without_weights():
    np.testing.assert_array_equal(_minimize(roles="weight").x, _minimize().x)


def test_the_cubs_schedule_moves_the_result():
    assert not np.array_equal(_minimize(cub_schedule="from-one").x, _minimize().x)


def test_literal_sets_every_reading_and_runs_in_a_filter():
    lit = lsoslam.LsoOptimizer.literal(iterations=3, seed=1)
    for key, value in LITERAL_READING.items():
        assert getattr(lit, key) == value
    assert lit.iterations == 3 and lit.mode == "paper"
    log = _ref.truncate_log(lsoslam.Simulator(seed=1).run(), 1500)
    a = lsoslam.FastSlam2(30, seed=1, optimizer=lit).run(log)
    b = lsoslam.FastSlam2(30, seed=1, optimizer=lsoslam.LsoOptimizer.literal(iterations=3, seed=1), n_threads=2).run(log)
    np.testing.assert_array_equal(a.estimates, b.estimates)
    plain = lsoslam.FastSlam2(30, seed=1, optimizer=lsoslam.LsoOptimizer(iterations=3, seed=1)).run(log)
    assert not np.array_equal(a.estimates, plain.estimates)


@pytest.mark.parametrize("key", ["roles", "lionesses", "king_set", "crossover_rule", "cub_schedule"])
def test_each_reading_is_checked_by_name(key):
    with pytest.raises(ValueError, match=key):
        lsoslam.LsoOptimizer(**{key: "sideways"})
