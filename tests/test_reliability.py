"""Pickling and copying mid-run, determinism across threads, degenerate weights, extreme
inputs and concurrent use from Python threads."""

import copy
import pickle
import threading

import numpy as np
import pytest

import lsoslam
from _ref import truncate_log


@pytest.fixture(scope="module")
def log(paper_log):
    return truncate_log(paper_log, 3000)


def step(filters, log, ks):
    for k in ks:
        for f in filters:
            f.predict(log.controls[k], log.dts[k])
            z = log.observations_at(k)
            if len(z):
                f.update(z)


FILTERS = {
    "fastslam2": lambda: lsoslam.FastSlam2(40, seed=3),
    "fastslam1": lambda: lsoslam.FastSlam1(40, seed=3),
    "ml+fm": lambda: lsoslam.FastSlam2(40, seed=3, data_association="ml", feature_management=True),
    "lso": lambda: lsoslam.FastSlam2(40, seed=3, optimizer=lsoslam.LsoOptimizer(iterations=2, seed=1)),
    "gfa": lambda: lsoslam.FastSlam2(40, seed=3, optimizer=lsoslam.GfaOptimizer(iterations=2, seed=1)),
}


@pytest.mark.parametrize("name", list(FILTERS))
def test_pickled_and_copied_filters_continue_bit_for_bit(log, name):
    a = FILTERS[name]()
    a.reset(log)
    step([a], log, range(1500))
    b = pickle.loads(pickle.dumps(a))
    c = copy.deepcopy(a)
    step([a, b, c], log, range(1500, 3000))
    for other in (b, c):
        for attr in ("particles", "weights", "estimate", "landmarks", "landmark_covariances", "log_weights"):
            np.testing.assert_array_equal(getattr(a, attr), getattr(other, attr), err_msg=attr)
        assert a.stats == other.stats


def test_a_pickled_filter_is_independent_of_the_original(log):
    a = lsoslam.FastSlam2(20, seed=1)
    a.reset(log)
    step([a], log, range(500))
    b = pickle.loads(pickle.dumps(a))
    before = b.particles.copy()
    step([a], log, range(500, 700))
    np.testing.assert_array_equal(b.particles, before)


def test_logs_results_and_optimisers_pickle(log):
    res = lsoslam.FastSlam2(10, seed=1).run(log)
    for obj, field in ((log, "observations"), (res, "estimates")):
        back = pickle.loads(pickle.dumps(obj))
        np.testing.assert_array_equal(getattr(back, field), getattr(obj, field))
    opt = pickle.loads(pickle.dumps(lsoslam.LsoOptimizer(n_lions=12, iterations=7, variant="invariant", seed=4)))
    assert (opt.n_lions, opt.iterations, opt.variant, opt.seed) == (12, 7, "invariant", 4)
    a = opt.minimize("sphere", -np.ones(2), np.ones(2))
    b = lsoslam.LsoOptimizer(n_lions=12, iterations=7, variant="invariant", seed=4).minimize("sphere", -np.ones(2), np.ones(2))
    np.testing.assert_array_equal(a.x, b.x)
    gfa = pickle.loads(pickle.dumps(lsoslam.GfaOptimizer(3, attraction=0.3, seed=2)))
    assert (gfa.iterations, gfa.attraction, gfa.seed) == (3, 0.3, 2)


@pytest.mark.parametrize("make", [FILTERS["fastslam2"], FILTERS["ml+fm"]])
def test_same_seed_same_bits_with_1_2_and_8_threads(log, make):
    runs = []
    for threads in (1, 2, 8):
        f = make()
        f.n_threads = threads
        f.n_particles = 5000  # above the parallel thresholds, 20 reduction chunks
        runs.append(f.run(truncate_log(log, 600)))
    for other in runs[1:]:
        np.testing.assert_array_equal(runs[0].estimates, other.estimates)
        np.testing.assert_array_equal(runs[0].landmarks, other.landmarks)


@pytest.mark.parametrize(
    "optimizer",
    [lambda: lsoslam.LsoOptimizer(iterations=3, seed=5), lambda: lsoslam.GfaOptimizer(iterations=3, seed=5)],
    ids=["lso", "gfa"],
)
def test_swarm_step_same_bits_with_1_2_and_8_threads(log, optimizer):
    # 400 particles: above the update's parallel threshold (256), and every swarm batch
    # (the king's 3N, the cubs, GFA's N - 1) spans several parallel evaluation chunks of 64.
    short = truncate_log(log, 400)
    runs = [lsoslam.FastSlam2(400, seed=3, optimizer=optimizer(), n_threads=t).run(short) for t in (1, 2, 8)]
    assert len(runs[0].swarm_history) > 0
    for other in runs[1:]:
        np.testing.assert_array_equal(runs[0].estimates, other.estimates)
        np.testing.assert_array_equal(runs[0].landmarks, other.landmarks)
        np.testing.assert_array_equal(runs[0].neff, other.neff)


def test_on_degenerate_is_validated_and_weights_never_go_nan_on_outliers(log):
    # Observations far from every particle's prediction (a kidnapped robot): in the log
    # domain the weights stay finite and normalised; the reset/raise paths themselves are
    # tested in the core (filter::tests), where all-zero weights can be forced.
    f = lsoslam.FastSlam2(20, seed=1, on_degenerate="raise", observation_noise=(0.01, 0.001))
    f.reset(log)
    step([f], log, range(1000))
    ids = f.landmark_ids
    outlier = np.array([[25.0, 2.5, ids[0]], [3.0, -2.0, ids[1]]])
    for _ in range(20):
        f.update(outlier)
    assert np.isfinite(f.weights).all() and abs(f.weights.sum() - 1) < 1e-12
    assert np.isfinite(f.estimate).all()
    with pytest.raises(ValueError, match="on_degenerate"):
        lsoslam.FastSlam2(10, on_degenerate="ignore")


@pytest.mark.parametrize("bad", [[[1e300, 0.0, 3]], [[2e6, 0.0, 3]]])
def test_absurd_ranges_are_rejected_before_they_poison_the_state(bad):
    f = lsoslam.FastSlam2(10, seed=1)
    with pytest.raises(ValueError, match="range"):
        f.update(bad)
    assert np.isfinite(f.estimate).all() and len(f.landmarks) == 0
    with pytest.raises(ValueError, match="control"):
        f.predict([1e308, 0.1], 0.1)
    with pytest.raises(ValueError, match="dt"):
        f.predict([1.0, 0.1], 1e9)


def test_separate_filters_in_threads_match_sequential_runs(log):
    short = truncate_log(log, 1500)
    expected = [lsoslam.FastSlam2(50, seed=s).run(short).estimates for s in range(4)]
    results = [None] * 4

    def work(i):
        results[i] = lsoslam.FastSlam2(50, seed=i).run(short).estimates

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for got, want in zip(results, expected):
        np.testing.assert_array_equal(got, want)


def test_run_releases_the_gil(paper_log):
    # While a long run() is in Rust, another Python thread keeps running.
    ticks = []
    done = threading.Event()

    def long_run():
        lsoslam.FastSlam2(3000, seed=1, n_threads=1).run(paper_log)
        done.set()

    t = threading.Thread(target=long_run)
    t.start()
    while not done.is_set():
        ticks.append(1)
        done.wait(0.001)
    t.join()
    assert len(ticks) > 10


def test_a_state_of_another_format_version_fails_naming_both(log):
    a = lsoslam.FastSlam2(10, seed=1)
    a.reset(log)
    step([a], log, range(50))
    state = a.__getstate__()
    assert state["_core_state"]["version"] == 2
    # A pickle from before versioning: no version, the pending prediction as its own keys.
    old = dict(state, _core_state={k: v for k, v in state["_core_state"].items() if k != "version"})
    old["_core_state"].update(pending_offset=np.zeros(3), pending_cov=np.zeros((3, 3)), pending_steps=0)
    b = lsoslam.FastSlam2.__new__(lsoslam.FastSlam2)
    with pytest.raises(ValueError, match="version 1 found, version 2 expected"):
        b.__setstate__(old)
    newer = dict(state, _core_state=dict(state["_core_state"], version=3))
    with pytest.raises(ValueError, match="version 3 found, version 2 expected"):
        lsoslam.FastSlam2.__new__(lsoslam.FastSlam2).__setstate__(newer)
