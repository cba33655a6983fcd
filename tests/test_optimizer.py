"""The swarm optimisers (LSO, GFA, PSO): standalone optimisation, validation, defaults from the
core, and as the swarm step of the swarm FastSLAM 2.0 variants."""

import inspect
import pickle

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


@pytest.mark.parametrize("make", [lambda: lsoslam.LsoOptimizer(iterations=0), lambda: lsoslam.GfaOptimizer(iterations=0), lambda: lsoslam.PsoOptimizer(iterations=0), lambda: lsoslam.FireflyOptimizer(iterations=0)])
@pytest.mark.parametrize("weighting", ["sample", "marginal"])
def test_zero_iterations_is_fastslam2_bit_for_bit(short_log, make, weighting):
    plain = lsoslam.FastSlam2(40, seed=3, weighting=weighting).run(short_log)
    swarm = lsoslam.FastSlam2(40, seed=3, weighting=weighting, optimizer=make()).run(short_log)
    for field in ("estimates", "covariances", "neff", "landmarks", "landmark_covariances"):
        np.testing.assert_array_equal(getattr(plain, field), getattr(swarm, field))


@pytest.mark.parametrize("make,name", [(lambda s: lsoslam.LsoOptimizer(iterations=3, seed=s), "lso-fastslam2"), (lambda s: lsoslam.GfaOptimizer(iterations=3, seed=s), "gfa-fastslam2"), (lambda s: lsoslam.PsoOptimizer(iterations=3, seed=s), "pso-fastslam2"), (lambda s: lsoslam.FireflyOptimizer(iterations=3, seed=s), "firefly-fastslam2")])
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


OPTIMIZERS = [lsoslam.LsoOptimizer, lsoslam.GfaOptimizer, lsoslam.PsoOptimizer, lsoslam.FireflyOptimizer]


@pytest.mark.parametrize("cls", OPTIMIZERS)
def test_signature_defaults_are_the_cores(cls):
    """Every parameter the core reads is in the Python signature, with the core's default."""
    signature = inspect.signature(cls.__init__).parameters
    core = lsoslam._core.optimizer_defaults(cls.name)
    assert [k for k in signature if k != "self"] == list(core)
    for key, value in core.items():
        assert signature[key].default == value, key
        assert getattr(cls(), key) == value


@pytest.mark.parametrize("cls,size", [(lsoslam.LsoOptimizer, "n_lions"), (lsoslam.GfaOptimizer, "population"), (lsoslam.PsoOptimizer, "swarm_size"), (lsoslam.FireflyOptimizer, "swarm_size")])
def test_every_optimizer_minimizes_and_a_seed_fixes_the_result(cls, size):
    lower, upper = -5 * np.ones(3), 5 * np.ones(3)
    start = np.min(sphere(np.random.default_rng(0).uniform(lower, upper, (30, 3))))
    res = cls(iterations=150, seed=2, **{size: 30}).minimize(sphere, lower, upper)
    assert res.fun < 1e-2 < start
    assert (np.diff(res.history["best"]) <= 0).all()
    again = cls(iterations=150, seed=2, **{size: 30}).minimize("sphere", lower, upper)
    np.testing.assert_array_equal(res.x, again.x)
    other = cls(iterations=150, seed=3, **{size: 30}).minimize("sphere", lower, upper)
    assert not np.array_equal(res.x, other.x)


@pytest.mark.parametrize(
    "kwargs,word",
    [
        ({"swarm_size": 1}, "swarm_size"),
        ({"inertia": 1.5}, "inertia"),
        ({"cognitive": -1.0}, "cognitive"),
        ({"social": float("nan")}, "social"),
        ({"velocity_fraction": 0.0}, "velocity_fraction"),
        ({"iterations": -1}, "iterations"),
        ({"iterations": 2.5}, "iterations"),
        ({"inertia": True}, "inertia"),
        ({"inertia": "high"}, "inertia"),
        ({"seed": 2**64}, "seed"),
        ({"swarm_size": 10**12}, "swarm_size"),
        ({"iterations": 10**7}, "iterations"),
    ],
)
def test_pso_rejects_bad_parameters_by_name(kwargs, word):
    with pytest.raises(ValueError, match=word):
        lsoslam.PsoOptimizer(**kwargs)


def test_unknown_parameters_and_names_are_refused():
    with pytest.raises(TypeError):
        lsoslam.PsoOptimizer(n_lions=3)  # a Python signature: not PSO's parameter
    with pytest.raises(ValueError, match="n_lions"):
        lsoslam._core.SwarmOptimizer("pso", {"n_lions": 3})
    with pytest.raises(ValueError, match="optimizer"):
        lsoslam._core.SwarmOptimizer("bees", {})
    assert lsoslam._core.optimizer_names() == ["lso", "gfa", "pso", "firefly"]


@pytest.mark.parametrize("cls", OPTIMIZERS)
def test_optimizers_pickle_compare_and_print(cls):
    opt = cls(iterations=4, seed=9)
    back = pickle.loads(pickle.dumps(opt))
    assert back == opt and back is not opt
    assert back != cls(iterations=5, seed=9)
    assert repr(back).startswith(f"{cls.__name__}(") and "iterations=4" in repr(back)
    assert back.parameters == {**cls.defaults(), "iterations": 4, "seed": 9}


@pytest.mark.parametrize(
    "kwargs,word",
    [
        ({"swarm_size": 1}, "swarm_size"),
        ({"attractiveness": 1.5}, "attractiveness"),
        ({"absorption": -1.0}, "absorption"),
        ({"randomness": float("nan")}, "randomness"),
        ({"randomness_decay": 0.0}, "randomness_decay"),
        ({"randomness_decay": 1.2}, "randomness_decay"),
    ],
)
def test_firefly_rejects_bad_parameters_by_name(kwargs, word):
    with pytest.raises(ValueError, match=word):
        lsoslam.FireflyOptimizer(**kwargs)
