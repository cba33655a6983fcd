"""LsoOptimizer and GfaOptimizer: standalone optimisation, validation, and as the swarm step of
LSO- and GFA-FastSLAM 2.0."""

import numpy as np
import pytest

import lsoslam
from _ref import truncate_log


def sphere(x):
    return np.sum(x**2, axis=1)


@pytest.mark.parametrize("dims", [2, 5, 10])
def test_paper_mode_reaches_1e6_on_the_sphere(dims):
    # Budget: 30 lions, 200 iterations per dimension.
    opt = lsoslam.LsoOptimizer(n_lions=30, iterations=200 * dims, seed=7)
    res = opt.minimize("sphere", -5 * np.ones(dims), 5 * np.ones(dims))
    assert res.fun < 1e-6
    assert res.x.shape == (dims,)
    assert res.history["best"].shape == (200 * dims,)
    # Greedy selection: the best never gets worse.
    assert (np.diff(res.history["best"]) <= 0).all()


@pytest.mark.parametrize("name,dims,bound,target", [("rosenbrock", 2, 2.0, 1e-2), ("rastrigin", 2, 5.12, 1.0), ("ackley", 3, 5.0, 1e-2)])
def test_standard_functions(name, dims, bound, target):
    res = lsoslam.LsoOptimizer(n_lions=40, iterations=600, variant="invariant", seed=3).minimize(name, -bound * np.ones(dims), bound * np.ones(dims))
    assert res.fun < target, (name, res.fun, res.x)


def test_python_callable_equals_builtin_and_observer_sees_every_iteration():
    opt = lsoslam.LsoOptimizer(n_lions=20, iterations=50, seed=5)
    seen = []
    a = opt.minimize(sphere, -np.ones(3), np.ones(3), observer=seen.append)
    b = opt.minimize("sphere", -np.ones(3), np.ones(3))
    np.testing.assert_array_equal(a.x, b.x)
    assert a.fun == b.fun
    assert [s["iteration"] for s in seen] == list(range(50))
    assert seen[-1]["best_fitness"] == pytest.approx(-a.fun)


def test_original_mode_improves_on_the_initial_pride():
    opt = lsoslam.LsoOptimizer(n_lions=30, iterations=100, mode="original", seed=2)
    res = opt.minimize("sphere", -5 * np.ones(4), 5 * np.ones(4))
    start = lsoslam.LsoOptimizer(n_lions=30, iterations=0, mode="original", seed=2).minimize("sphere", -5 * np.ones(4), 5 * np.ones(4))
    assert res.fun < start.fun / 10


def test_faithful_variant_depends_on_the_origin_and_invariant_does_not():
    def shifted(c):
        return np.sum((c - 1000.0) ** 2, axis=1)

    results = {}
    for variant in ("faithful", "invariant"):
        opt = lsoslam.LsoOptimizer(n_lions=30, iterations=60, variant=variant, seed=11)
        near = opt.minimize(sphere, -5 * np.ones(3), 5 * np.ones(3)).fun
        far = opt.minimize(shifted, 995 * np.ones(3), 1005 * np.ones(3)).fun
        results[variant] = (near, far)
    near, far = results["invariant"]
    assert far < 1e-3 and near < 1e-3
    near, far = results["faithful"]
    assert far > 100 * max(near, 1e-12)


def test_callable_errors_propagate():
    def broken(c):
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        lsoslam.LsoOptimizer(iterations=3).minimize(broken, -np.ones(2), np.ones(2))
    with pytest.raises(ValueError, match="shape"):
        lsoslam.LsoOptimizer(iterations=3).minimize(lambda c: np.zeros(len(c) + 1), -np.ones(2), np.ones(2))


@pytest.mark.parametrize(
    "kwargs,word",
    [
        ({"n_lions": 1}, "n_lions"),
        ({"iterations": -1}, "iterations"),
        ({"mode": "lion"}, "mode"),
        ({"variant": "x"}, "variant"),
        ({"adult_fraction": 0.6}, "adult_fraction"),
        ({"crossover": 1.2}, "crossover"),
        ({"step_fraction": 0.0}, "step_fraction"),
        ({"king_step_max": 0.0}, "king_step_max"),
        ({"seed": -3}, "seed"),
    ],
)
def test_lso_rejects_bad_parameters(kwargs, word):
    with pytest.raises(ValueError, match=word):
        lsoslam.LsoOptimizer(**kwargs)


def test_minimize_rejects_bad_bounds_and_gfa_bad_parameters():
    opt = lsoslam.LsoOptimizer(iterations=2)
    with pytest.raises(ValueError, match="lower"):
        opt.minimize("sphere", np.ones(2), np.zeros(2))
    with pytest.raises(ValueError, match="f"):
        opt.minimize("nope", -np.ones(2), np.ones(2))
    with pytest.raises(ValueError, match="attraction"):
        lsoslam.GfaOptimizer(attraction=2.0)
    with pytest.raises(ValueError, match="optimizer"):
        lsoslam.FastSlam2(10, optimizer="lso")
    with pytest.raises(ValueError, match="optimizer"):
        lsoslam.FastSlam1(10, optimizer=lsoslam.LsoOptimizer())


@pytest.fixture(scope="module")
def short_log(paper_log):
    return truncate_log(paper_log, 2000)


@pytest.mark.parametrize("make", [lambda: lsoslam.LsoOptimizer(iterations=0), lambda: lsoslam.GfaOptimizer(iterations=0)])
@pytest.mark.parametrize("weighting", ["sample", "marginal"])
def test_zero_iterations_is_fastslam2_bit_for_bit(short_log, make, weighting):
    plain = lsoslam.FastSlam2(40, seed=3, weighting=weighting).run(short_log)
    swarm = lsoslam.FastSlam2(40, seed=3, weighting=weighting, optimizer=make()).run(short_log)
    for field in ("estimates", "covariances", "neff", "landmarks", "landmark_covariances"):
        np.testing.assert_array_equal(getattr(plain, field), getattr(swarm, field))


@pytest.mark.parametrize("make,name", [(lambda s: lsoslam.LsoOptimizer(iterations=3, seed=s), "lso-fastslam2"), (lambda s: lsoslam.GfaOptimizer(iterations=3, seed=s), "gfa-fastslam2")])
def test_swarm_filters_run_deterministically_and_differ_from_fastslam2(short_log, make, name):
    plain = lsoslam.FastSlam2(40, seed=3).run(short_log)
    a = lsoslam.FastSlam2(40, seed=3, optimizer=make(1)).run(short_log)
    b = lsoslam.FastSlam2(40, seed=3, optimizer=make(1), n_threads=2).run(short_log)
    assert a.algorithm == name
    assert np.isfinite(a.estimates).all()
    np.testing.assert_array_equal(a.estimates, b.estimates)
    assert not np.array_equal(a.estimates, plain.estimates)
    err = lsoslam.metrics.evaluate(short_log, a)["mean_localization_error"]
    assert err < 10.0
