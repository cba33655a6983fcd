"""Property tests with hostile inputs across the public entry points.

Every rejected call must raise ``ValueError`` or ``TypeError`` (never pyo3's
``PanicException``, a ``BaseException``) with a message naming the argument, and must leave
a filter exactly as it was: same particles, weights, map and estimate, and the same random
stream (checked by feeding the same valid step to the filter and to a twin that never saw
the bad call). Accepted inputs (int and float32 dtypes, non-contiguous and transposed arrays)
must give the same result as a C-contiguous float64 copy.

Hypothesis runs derandomised, so the examples are the same on every run.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import lsoslam
from lsoslam import kernels as K

SETTINGS = dict(derandomize=True, database=None, deadline=None, suppress_health_check=[HealthCheck.too_slow])
FEW = settings(max_examples=40, **SETTINGS)
SOME = settings(max_examples=100, **SETTINGS)
MANY = settings(max_examples=500, **SETTINGS)

BAD_DTYPES = ("object", "complex", "bool", "str")


def _lso_fastslam2(**kw):
    return lsoslam.FastSlam2(optimizer=lsoslam.LsoOptimizer(iterations=2, seed=3), **kw)


def _ml_fastslam2(**kw):
    return lsoslam.FastSlam2(data_association="ml", **kw)


# Filter factories: the swarm step and ML association consume extra random draws / state.
FILTERS = (
    pytest.param(lsoslam.FastSlam2, id="fastslam2"),
    pytest.param(lsoslam.FastSlam1, id="fastslam1"),
    pytest.param(_lso_fastslam2, id="lso-fastslam2"),
    pytest.param(_ml_fastslam2, id="ml-fastslam2"),
)


# ------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------


def expect_reject(fn, *names):
    """``fn()`` must raise ValueError or TypeError naming one of ``names``."""
    try:
        fn()
    except BaseException as exc:  # noqa: BLE001 - PanicException is a BaseException
        if not isinstance(exc, (ValueError, TypeError)):
            pytest.fail(f"expected ValueError/TypeError, got {type(exc).__module__}.{type(exc).__name__}: {exc}")
        msg = str(exc)
        assert any(n in msg for n in names), f"message does not name {names}: {msg!r}"
        return exc
    pytest.fail(f"expected a ValueError/TypeError naming {names}, nothing was raised")


def bad_dtype(value, kind: str) -> np.ndarray:
    """``value`` (array_like of numbers) converted to a rejected dtype, same shape."""
    a = np.asarray(value, dtype=float)
    if kind == "object":
        return a.astype(object)
    if kind == "complex":
        return a.astype(complex)
    if kind == "bool":
        return a != 0
    return a.astype(str)


def strided(a: np.ndarray) -> np.ndarray:
    """A non-contiguous view equal to ``a`` (every other element of a larger buffer)."""
    a = np.asarray(a, dtype=float)
    big = np.zeros(a.shape[:-1] + (2 * a.shape[-1],)) if a.ndim else np.zeros(2)
    if a.ndim == 0:
        return a
    big[..., ::2] = a
    view = big[..., ::2]
    assert not view.flags.c_contiguous or a.size <= 1
    return view


def fortran(a: np.ndarray) -> np.ndarray:
    """A transposed (Fortran-ordered) view equal to ``a``."""
    a = np.asarray(a, dtype=float)
    return np.asfortranarray(a) if a.ndim < 2 else np.ascontiguousarray(a.T).T


def snapshot(slam) -> dict:
    return {
        "particles": np.array(slam.particles),
        "weights": np.array(slam.weights),
        "landmarks": np.array(slam.landmarks),
        "landmark_ids": np.array(slam.landmark_ids),
        "estimate": np.array(slam.estimate),
    }


def assert_same(a: dict, b: dict) -> None:
    for k in a:
        assert a[k].shape == b[k].shape and np.array_equal(a[k], b[k], equal_nan=True), f"{k} changed"


VALID_CONTROL = np.array([3.0, 0.05])
VALID_OBS = np.array([[10.0, 0.3, 0.0], [12.0, -0.4, 1.0], [8.0, 0.1, 7.0]])
NEXT_OBS = np.array([[10.2, 0.28, 0.0], [11.5, -0.35, 1.0], [9.0, 1.0, 4.0]])


def make_filter(cls=lsoslam.FastSlam2, n=16, seed=7):
    """A filter that has moved and mapped a few landmarks (so resampling and the map matter)."""
    slam = cls(n_particles=n, seed=seed, neff_threshold=1.0)
    slam.predict(VALID_CONTROL, 0.1)
    slam.update(VALID_OBS)
    slam.predict(VALID_CONTROL, 0.1)
    return slam


def check_rejected_and_unchanged(cls, bad_call, *names):
    """``bad_call(slam)`` is rejected, naming ``names``; state and random stream untouched."""
    slam, twin = make_filter(cls), make_filter(cls)
    before = snapshot(slam)
    assert_same(before, snapshot(twin))
    expect_reject(lambda: bad_call(slam), *names)
    assert_same(before, snapshot(slam))
    for s in (slam, twin):
        s.predict(VALID_CONTROL, 0.1)
        s.update(NEXT_OBS)
    assert_same(snapshot(twin), snapshot(slam))


def check_same_as_contiguous(cls, call, variant, reference):
    """``call(slam, variant)`` and ``call(twin, reference)`` give identical states/results."""
    slam, twin = make_filter(cls), make_filter(cls)
    out_a = call(slam, variant)
    out_b = call(twin, reference)
    assert out_a == out_b
    assert_same(snapshot(twin), snapshot(slam))


# ------------------------------------------------------------------------------------------
# observation sets for update()
# ------------------------------------------------------------------------------------------

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
nonfinite = st.sampled_from([math.nan, math.inf, -math.inf])


@st.composite
def valid_obs(draw, k_min=0, k_max=6):
    k = draw(st.integers(k_min, k_max))
    ids = draw(st.lists(st.integers(0, 50), min_size=k, max_size=k, unique=True))
    rows = [
        [draw(st.floats(0.01, 1e3)), draw(st.floats(-4 * math.pi, 4 * math.pi)), float(i)]
        for i in ids
    ]
    return np.array(rows, dtype=float).reshape(k, 3)


@st.composite
def hostile_obs(draw):
    """An observation set with exactly one kind of defect (and its description)."""
    z = draw(valid_obs(k_min=1, k_max=5))
    k = z.shape[0]
    i = draw(st.integers(0, k - 1))
    kind = draw(
        st.sampled_from(
            ["nonfinite", "range", "bearing", "neg_id", "frac_id", "dup_id", "shape", "dtype", "ndim"]
        )
    )
    z = z.copy()
    if kind == "nonfinite":
        z[i, draw(st.integers(0, 2))] = draw(nonfinite)
    elif kind == "range":
        z[i, 0] = draw(st.floats(-1e6, 0.0))
    elif kind == "bearing":
        z[i, 1] = draw(st.floats(4 * math.pi * (1 + 1e-12), 1e6)) * draw(st.sampled_from([-1, 1]))
    elif kind == "neg_id":
        z[i, 2] = -float(draw(st.integers(1, 10**6)))
    elif kind == "frac_id":
        z[i, 2] = draw(st.integers(0, 1000)) + draw(st.sampled_from([0.5, 0.25, 1e-3, 0.999]))
    elif kind == "dup_id":
        if k == 1:
            z = np.vstack([z, z])
        else:
            z[(i + 1) % k, 2] = z[i, 2]
    elif kind == "shape":
        cols = draw(st.sampled_from([1, 2, 4, 5]))
        z = np.ones((k, cols))
    elif kind == "dtype":
        return bad_dtype(z, draw(st.sampled_from(BAD_DTYPES))), kind
    else:
        z = draw(st.sampled_from([z.ravel(), z[..., None], np.float64(1.0)]))
    return z, kind


# ------------------------------------------------------------------------------------------
# FastSlam1/2: update
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("cls", FILTERS)
@SOME
@given(bad=hostile_obs())
def test_update_rejects_hostile_observations(cls, bad):
    z, _ = bad
    check_rejected_and_unchanged(cls, lambda s: s.update(z), "observations")


@pytest.mark.parametrize("cls", FILTERS)
@FEW
@given(z=valid_obs(k_min=1))
def test_update_accepts_in_range_bearings(cls, z):
    """Bearings anywhere within [-4 pi, 4 pi] are accepted (and wrapped)."""
    slam = make_filter(cls)
    slam.update(z)
    assert np.isfinite(snapshot(slam)["estimate"]).all()


@pytest.mark.parametrize("cls", FILTERS)
@pytest.mark.parametrize("empty", [np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), np.zeros((0, 3), dtype=np.float32), np.zeros((3, 0)).T])
def test_update_empty_changes_nothing(cls, empty):
    slam, twin = make_filter(cls), make_filter(cls)
    before = snapshot(slam)
    out = slam.update(empty)
    assert out["n_known"] == 0 and out["n_new"] == 0 and not out["resampled"]
    assert_same(before, snapshot(slam))
    for s in (slam, twin):
        s.predict(VALID_CONTROL, 0.1)
        s.update(NEXT_OBS)
    assert_same(snapshot(twin), snapshot(slam))


@pytest.mark.parametrize("cls", FILTERS)
@FEW
@given(z=valid_obs(k_min=1), layout=st.sampled_from(["int", "float32", "strided", "fortran"]))
def test_update_layouts_match_contiguous(cls, z, layout):
    if layout == "int":
        z = np.round(z)
        z[:, 0] = np.maximum(z[:, 0], 1.0)
        z[:, 1] = np.clip(z[:, 1], -12.0, 12.0)  # rounding must not leave [-4 pi, 4 pi]
        variant = z.astype(np.int64)
    elif layout == "float32":
        z = z.astype(np.float32).astype(np.float64)  # the reference: the same float32 values
        z[:, 1] = np.clip(z[:, 1], -4 * math.pi * (1 - 1e-6), 4 * math.pi * (1 - 1e-6))
        variant = z.astype(np.float32)
        z = variant.astype(np.float64)
    elif layout == "strided":
        variant = strided(z)
    else:
        variant = fortran(z)
    assert np.array_equal(np.asarray(variant, dtype=float), z)
    check_same_as_contiguous(cls, lambda s, a: s.update(a), variant, np.ascontiguousarray(z, dtype=np.float64))


# ------------------------------------------------------------------------------------------
# FastSlam1/2: predict
# ------------------------------------------------------------------------------------------


@st.composite
def hostile_control(draw):
    kind = draw(st.sampled_from(["nonfinite", "shape", "dtype"]))
    u = np.array([draw(finite), draw(st.floats(-1.0, 1.0))])
    if kind == "nonfinite":
        u[draw(st.integers(0, 1))] = draw(nonfinite)
        return u
    if kind == "shape":
        return draw(st.sampled_from([np.zeros(1), np.zeros(3), np.zeros((2, 1)), np.zeros((1, 2)), np.float64(1.0), np.zeros(0)]))
    return bad_dtype(u, draw(st.sampled_from(BAD_DTYPES)))


bad_dt = st.one_of(
    st.floats(-1e6, 0.0),
    nonfinite,
    st.sampled_from([True, "0.1", None, [0.1], np.array([0.1]), 1j]),
)


@pytest.mark.parametrize("cls", FILTERS)
@SOME
@given(u=hostile_control())
def test_predict_rejects_hostile_control(cls, u):
    check_rejected_and_unchanged(cls, lambda s: s.predict(u, 0.1), "control")


@pytest.mark.parametrize("cls", FILTERS)
@SOME
@given(dt=bad_dt)
def test_predict_rejects_bad_dt(cls, dt):
    check_rejected_and_unchanged(cls, lambda s: s.predict(VALID_CONTROL, dt), "dt")


@pytest.mark.parametrize("cls", FILTERS)
@FEW
@given(
    u=st.tuples(st.integers(-20, 20), st.integers(-1, 1)),
    layout=st.sampled_from(["int", "float32", "strided", "int32-dt", "float32-dt"]),
)
def test_predict_layouts_match_contiguous(cls, u, layout):
    ref = np.array(u, dtype=float)
    dt, ref_dt = 0.125, 0.125  # exactly representable in float32
    variant = ref
    if layout == "int":
        variant = np.array(u, dtype=np.int64)
    elif layout == "float32":
        variant = ref.astype(np.float32)
    elif layout == "strided":
        variant = strided(ref)
    elif layout == "int32-dt":
        dt, ref_dt = np.int32(1), 1.0
    else:
        dt = np.float32(0.125)
    check_same_as_contiguous(
        cls, lambda s, a: s.predict(a[0], a[1]), (variant, dt), (ref, ref_dt)
    )


# ------------------------------------------------------------------------------------------
# Constructors
# ------------------------------------------------------------------------------------------

bad_counts = st.one_of(
    st.integers(-(10**6), 0),
    st.integers(10_000_001, 10**18),
    st.sampled_from([1.5, 2.0, True, "10", None, math.nan, np.float64(4.0)]),
)


@pytest.mark.parametrize("cls", FILTERS)
@SOME
@given(n=bad_counts)
def test_constructor_rejects_bad_particle_counts(cls, n):
    expect_reject(lambda: cls(n_particles=n), "n_particles")


@st.composite
def bad_noise(draw, positive):
    kind = draw(st.sampled_from(["neg", "zero", "nonfinite", "shape", "dtype"] if positive else ["neg", "nonfinite", "shape", "dtype"]))
    v = np.array([draw(st.floats(0.01, 10.0)), draw(st.floats(0.01, 10.0))])
    i = draw(st.integers(0, 1))
    if kind == "neg":
        v[i] = -draw(st.floats(1e-300, 1e6))
    elif kind == "zero":
        v[i] = 0.0
    elif kind == "nonfinite":
        v[i] = draw(nonfinite)
    elif kind == "shape":
        return draw(st.sampled_from([v[:1], np.ones(3), v[None, :], 0.1]))
    else:
        return bad_dtype(v, draw(st.sampled_from(BAD_DTYPES)))
    return v


@pytest.mark.parametrize("cls", FILTERS)
@SOME
@given(noise=bad_noise(positive=True))
def test_constructor_rejects_bad_observation_noise(cls, noise):
    expect_reject(lambda: cls(n_particles=4, observation_noise=noise), "observation_noise")


@pytest.mark.parametrize("cls", FILTERS)
@SOME
@given(noise=bad_noise(positive=False))
def test_constructor_rejects_bad_motion_noise(cls, noise):
    expect_reject(lambda: cls(n_particles=4, motion_noise=noise), "motion_noise")


@pytest.mark.parametrize("cls", FILTERS)
def test_constructor_accepts_zero_motion_noise(cls):
    slam = cls(n_particles=4, motion_noise=[0.0, 0.0], seed=1)
    slam.predict([1.0, 0.0], 1.0)
    p = slam.particles
    assert np.allclose(p, p[0])  # noise-free: every particle moves the same


@pytest.mark.parametrize("cls", FILTERS)
@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"seed": -1}, "seed"),
        ({"seed": 2**64}, "seed"),
        ({"seed": 1.0}, "seed"),
        ({"neff_threshold": 1.5}, "neff_threshold"),
        ({"neff_threshold": math.nan}, "neff_threshold"),
        ({"wheelbase": 0.0}, "wheelbase"),
        ({"wheelbase": -4.0}, "wheelbase"),
        ({"wheelbase": math.inf}, "wheelbase"),
        ({"start_pose": [0.0, 0.0, math.nan]}, "start_pose"),
        ({"start_pose": [0.0, 0.0]}, "start_pose"),
        ({"start_pose": np.array([0, 0, 1], dtype=complex)}, "start_pose"),
        ({"resampling": "bogus"}, "resampling"),
        ({"n_threads": 0}, "n_threads"),
        ({"gate_reject": 0.0}, "gate_reject"),
        ({"gate_reject": 5.0, "gate_augment": 1.0}, "gate_augment"),
        ({"search_radius": -1.0}, "search_radius"),
        ({"optimizer": object()}, "optimizer"),
        ({"feature_management": {"bogus": 1.0}}, "feature_management"),
    ],
)
def test_constructor_rejects_bad_options(cls, kwargs, name):
    expect_reject(lambda: cls(n_particles=4, **kwargs), name)


@pytest.mark.parametrize("cls", FILTERS)
@pytest.mark.parametrize("layout", ["int", "float32", "strided"])
def test_constructor_array_layouts(cls, layout):
    ref = np.array([1.0, -2.0, 0.5])
    noise = np.array([0.25, 0.125])
    variants = {
        "int": (np.array([1, -2, 0]), np.array([1, 2])),
        "float32": (ref.astype(np.float32), noise.astype(np.float32)),
        "strided": (strided(ref), strided(noise)),
    }
    pose, nz = variants[layout]
    a = cls(n_particles=8, seed=3, start_pose=pose, motion_noise=nz)
    b = cls(n_particles=8, seed=3, start_pose=np.asarray(pose, dtype=float).copy(), motion_noise=np.asarray(nz, dtype=float).copy())
    for s in (a, b):
        s.predict(VALID_CONTROL, 0.1)
        s.update(VALID_OBS)
    assert_same(snapshot(b), snapshot(a))


# ------------------------------------------------------------------------------------------
# run(log)
# ------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_log() -> lsoslam.Log:
    log = lsoslam.Simulator(preset="paper", seed=5).run()
    t = 300
    obs = log.observations[log.observations[:, 0] < t]
    return lsoslam.Log(
        times=log.times[:t], dts=log.dts[:t], true_poses=log.true_poses[:t], controls=log.controls[:t],
        true_controls=log.true_controls[:t], observations=obs, landmarks=log.landmarks,
        waypoints=log.waypoints, start_pose=log.start_pose, wheelbase=log.wheelbase,
        motion_noise=log.motion_noise, observation_noise=log.observation_noise,
        max_range=log.max_range, landmark_ids=log.landmark_ids, motion_model=log.motion_model,
    )


def with_observations(log: lsoslam.Log, obs: np.ndarray) -> lsoslam.Log:
    fields = {k: getattr(log, k) for k in (
        "times", "dts", "true_poses", "controls", "true_controls", "landmarks", "waypoints",
        "start_pose", "wheelbase", "motion_noise", "observation_noise", "max_range",
        "landmark_ids", "motion_model",
    )}
    return lsoslam.Log(observations=obs, **fields)


@pytest.mark.parametrize("cls", FILTERS)
@pytest.mark.parametrize("defect", ["range0", "range_neg", "bearing", "neg_id", "frac_id", "dup_id"])
def test_run_rejects_hostile_log_observations(cls, tiny_log, defect):
    obs = np.array(tiny_log.observations)
    assert len(obs) >= 2 and obs[0, 0] == obs[1, 0]
    if defect == "range0":
        obs[1, 1] = 0.0
    elif defect == "range_neg":
        obs[1, 1] = -3.0
    elif defect == "bearing":
        obs[1, 2] = 4 * math.pi + 0.5
    elif defect == "neg_id":
        obs[1, 3] = -2.0
    elif defect == "frac_id":
        obs[1, 3] = 2.5
    else:
        obs[1, 3] = obs[0, 3]
    if defect in ("range0", "range_neg", "neg_id", "frac_id"):
        # The Log refuses these rows when built (issue 18) ...
        with pytest.raises(ValueError, match="Log.observations: row 1: expected"):
            with_observations(tiny_log, obs)
        # ... and the filters still refuse them in a Log altered after construction.
        bad = with_observations(tiny_log, tiny_log.observations)
        object.__setattr__(bad, "observations", obs)
    else:
        bad = with_observations(tiny_log, obs)
    check_rejected_and_unchanged(cls, lambda s: s.run(bad), "observations")


@pytest.mark.parametrize("cls", FILTERS)
@pytest.mark.parametrize("bad", [None, "log", {"controls": []}, np.zeros((3, 2))])
def test_run_rejects_non_logs(cls, bad):
    check_rejected_and_unchanged(cls, lambda s: s.run(bad), "log")


@pytest.mark.parametrize("cls", FILTERS)
def test_run_matches_stepping(cls, tiny_log):
    """run(log) on a filter that saw junk first equals a fresh filter's run(log)."""
    a, b = make_filter(cls), cls(n_particles=16, seed=7, neff_threshold=1.0)
    expect_reject(lambda: a.update([[1.0, 20.0, 0.0]]), "observations")
    ra, rb = a.run(tiny_log), b.run(tiny_log)
    assert np.array_equal(ra.estimates, rb.estimates) and np.array_equal(ra.landmarks, rb.landmarks)
    assert_same(snapshot(b), snapshot(a))


# ------------------------------------------------------------------------------------------
# Simulator
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"preset": "bogus"}, "preset"),
        ({"seed": -1}, "seed"),
        ({"seed": 2**64}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"landmarks": np.zeros((3, 3))}, "landmarks"),
        ({"landmarks": np.array([[0.0, math.nan]])}, "landmarks"),
        ({"landmarks": np.array([[0, 1]], dtype=complex)}, "landmarks"),
        ({"landmarks": np.array([[0, 1]], dtype=object)}, "landmarks"),
        ({"landmarks": np.array([["0", "1"]])}, "landmarks"),
        ({"landmarks": np.array([[True, False]])}, "landmarks"),
        ({"waypoints": np.zeros((0, 2))}, "waypoints"),
        ({"waypoints": np.array([[math.inf, 0.0]])}, "waypoints"),
        ({"start_pose": [0.0, 0.0, math.inf]}, "start_pose"),
        ({"start_pose": [0.0, 0.0]}, "start_pose"),
        ({"dt": 0.0}, "dt"),
        ({"dt": -0.025}, "dt"),
        ({"dt": math.nan}, "dt"),
        ({"speed": math.inf}, "speed"),
        ({"wheelbase": 0.0}, "wheelbase"),
        ({"max_range": -1.0}, "max_range"),
        ({"motion_noise": [-0.1, 0.1]}, "motion_noise"),
        ({"observation_noise": [0.1, math.nan]}, "observation_noise"),
        ({"observe_every": 0}, "observe_every"),
        ({"observation_timing": "sometimes"}, "observation_timing"),
        ({"bogus": 1.0}, "bogus"),
    ],
)
def test_simulator_rejects(kwargs, name):
    expect_reject(lambda: lsoslam.Simulator(**kwargs).run(), name)


@pytest.mark.parametrize("layout", ["int", "float32", "strided", "fortran"])
def test_simulator_layouts_match_contiguous(layout):
    lm = np.array([[10.0, 2.0], [20.0, -4.0], [35.0, 1.0], [50.0, 6.0]])
    wp = np.array([[60.0, 0.0]])
    conv = {
        "int": lambda a: a.astype(np.int64),
        "float32": lambda a: a.astype(np.float32),
        "strided": strided,
        "fortran": fortran,
    }[layout]
    kw = dict(preset="paper", seed=2, loops=1)
    a = lsoslam.Simulator(landmarks=conv(lm), waypoints=conv(wp), **kw).run()
    b = lsoslam.Simulator(landmarks=lm.copy(), waypoints=wp.copy(), **kw).run()
    assert np.array_equal(a.observations, b.observations)
    assert np.array_equal(a.true_poses, b.true_poses)


# ------------------------------------------------------------------------------------------
# kernels
# ------------------------------------------------------------------------------------------

POSE = np.array([1.0, -2.0, 0.3])
LM = np.array([5.0, 1.0])
COV2 = np.array([[0.5, 0.1], [0.1, 0.4]])
COV3 = np.diag([0.2, 0.3, 0.05])
Z = np.array([4.8, 0.35])
R = np.array([0.1, 0.02])

# name -> (function, {argument: valid value}, scalar arguments in order)
KERNELS = {
    "bicycle_predict": (K.bicycle_predict, {"pose": POSE, "control": VALID_CONTROL}, {"dt": 0.1, "wheelbase": 4.0}),
    "bicycle_jacobians": (K.bicycle_jacobians, {"pose": POSE, "control": VALID_CONTROL}, {"dt": 0.1, "wheelbase": 4.0}),
    "range_bearing": (K.range_bearing, {"pose": POSE, "landmark": LM}, {}),
    "range_bearing_jacobians": (K.range_bearing_jacobians, {"pose": POSE, "landmark": LM}, {}),
    "landmark_update": (K.landmark_update, {"mean": LM, "cov": COV2, "pose": POSE, "z": Z, "observation_noise": R}, {}),
    "pose_proposal_update": (
        K.pose_proposal_update,
        {"pose": POSE, "pose_cov": COV3, "landmark_mean": LM, "landmark_cov": COV2, "z": Z, "observation_noise": R},
        {},
    ),
    "new_landmark": (K.new_landmark, {"pose": POSE, "z": Z, "observation_noise": R}, {}),
}


def call_kernel(name, **override):
    fn, arrays, scalars = KERNELS[name]
    args = {**arrays, **scalars, **override}
    return fn(*[args[k] for k in list(arrays) + list(scalars)])


def outputs_equal(a, b) -> bool:
    a = a if isinstance(a, tuple) else (a,)
    b = b if isinstance(b, tuple) else (b,)
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


KERNEL_ARRAY_ARGS = [(k, a) for k, (_, arrays, _) in KERNELS.items() for a in arrays]
KERNEL_SCALAR_ARGS = [(k, a) for k, (_, _, scalars) in KERNELS.items() for a in scalars]


@pytest.mark.parametrize("kernel, arg", KERNEL_ARRAY_ARGS)
@pytest.mark.parametrize("defect", ["nan", "inf", "shape", "ndim", *BAD_DTYPES])
def test_kernels_reject_hostile_arrays(kernel, arg, defect):
    v = np.asarray(KERNELS[kernel][1][arg], dtype=float)
    if defect in ("nan", "inf"):
        bad = v.copy()
        bad.flat[-1] = math.nan if defect == "nan" else -math.inf
    elif defect == "shape":
        bad = np.ones(v.shape[:-1] + (v.shape[-1] + 1,))
    elif defect == "ndim":
        bad = v[None]
    else:
        bad = bad_dtype(v, defect)
    expect_reject(lambda: call_kernel(kernel, **{arg: bad}), arg)


@pytest.mark.parametrize("kernel, arg", [(k, "observation_noise") for k in ("landmark_update", "pose_proposal_update", "new_landmark")])
@pytest.mark.parametrize("noise", [[0.0, 0.1], [0.1, 0.0], [-0.1, 0.1], [0.1, -1e-300]])
def test_kernels_reject_nonpositive_noise(kernel, arg, noise):
    expect_reject(lambda: call_kernel(kernel, **{arg: np.array(noise)}), arg)


@pytest.mark.parametrize("kernel, arg", KERNEL_SCALAR_ARGS)
@pytest.mark.parametrize("bad", [0.0, -0.1, -1e300, math.nan, math.inf, True, "0.1", None, 1j, [0.1]])
def test_kernels_reject_bad_scalars(kernel, arg, bad):
    expect_reject(lambda: call_kernel(kernel, **{arg: bad}), arg)


@pytest.mark.parametrize("kernel, arg", KERNEL_ARRAY_ARGS)
@pytest.mark.parametrize("layout", ["float32", "strided", "fortran", "int"])
def test_kernels_layouts_match_contiguous(kernel, arg, layout):
    v = np.asarray(KERNELS[kernel][1][arg], dtype=float)
    if layout == "float32":
        v = v.astype(np.float32).astype(np.float64)
        variant = v.astype(np.float32)
    elif layout == "int":
        v = np.round(v * 4) / 4 + 0.0
        v = np.where(np.abs(v) < 0.25, 1.0, np.round(v))  # nonzero integers (covariances stay PD-ish)
        if v.ndim == 2:
            v = np.diag(np.diag(v))
        variant = v.astype(np.int64)
    elif layout == "strided":
        variant = strided(v)
    else:
        variant = fortran(v)
    assert np.array_equal(np.asarray(variant, dtype=float), v)
    a = call_kernel(kernel, **{arg: variant})
    b = call_kernel(kernel, **{arg: np.ascontiguousarray(v)})
    assert outputs_equal(a, b)


@pytest.mark.parametrize("scheme", ["systematic", "stratified", "multinomial", "residual"])
@pytest.mark.parametrize(
    "weights, uniforms, name",
    [
        ([0.5, 0.5], None, "uniforms"),
        ([0.5, math.nan], [0.5, 0.5], "weights"),
        ([1.5, -0.5], [0.5, 0.5], "weights"),
        ([0.3, 0.3], [0.5, 0.5], "weights"),
        ([[0.5, 0.5]], [0.5, 0.5], "weights"),
        (np.array([0.5, 0.5], dtype=complex), [0.5, 0.5], "weights"),
        ([0.5, 0.5], [math.inf, 0.5], "uniforms"),
        ([0.5, 0.5], np.array(["a", "b"]), "uniforms"),
    ],
)
def test_resample_rejects(scheme, weights, uniforms, name):
    expect_reject(lambda: K.resample(weights, scheme, uniforms), name)


def test_resample_rejects_bad_scheme():
    expect_reject(lambda: K.resample([0.5, 0.5], "bogus", [0.5, 0.5]), "scheme")


@pytest.mark.parametrize("scheme", ["systematic", "stratified", "multinomial", "residual"])
@pytest.mark.parametrize("layout", ["float32", "strided"])
def test_resample_layouts(scheme, layout):
    w = np.array([0.125, 0.25, 0.5, 0.125])
    u = np.array([0.5, 0.25, 0.75, 0.125])
    conv = (lambda a: a.astype(np.float32)) if layout == "float32" else strided
    assert np.array_equal(K.resample(conv(w), scheme, conv(u)), K.resample(w, scheme, u))


# ------------------------------------------------------------------------------------------
# wrap_angle
# ------------------------------------------------------------------------------------------

any_finite = st.floats(allow_nan=False, allow_infinity=False)


@MANY
@given(a=any_finite)
@example(a=math.pi)
@example(a=-math.pi)
@example(a=3 * math.pi)
@example(a=-3 * math.pi)
@example(a=np.nextafter(math.pi, 0))
@example(a=np.nextafter(-math.pi, 0))
@example(a=-1e-300)
@example(a=1.7976931348623157e308)
@example(a=-1.7976931348623157e308)
def test_wrap_angle_range_and_idempotent(a):
    w = K.wrap_angle(a)
    assert isinstance(w, float)
    assert -math.pi <= w < math.pi, w
    assert K.wrap_angle(w) == w


@MANY
@given(a=st.floats(-math.pi, math.pi, exclude_max=True))
def test_wrap_angle_identity_in_range(a):
    assert K.wrap_angle(a) == a


@MANY
@given(a=st.floats(-1e3, 1e3), k=st.integers(-(10**6), 10**6))
@example(a=0.0, k=10**6)
@example(a=math.pi - 1e-9, k=-(10**6))
def test_wrap_angle_periodic(a, k):
    b = a + 2 * math.pi * k
    wa, wb = K.wrap_angle(a), K.wrap_angle(b)
    tol = 8 * (abs(b) + abs(a) + 2 * math.pi) * np.finfo(float).eps
    d = abs(wa - wb)
    assert min(d, 2 * math.pi - d) <= tol, (a, k, wa, wb)


@MANY
@given(a=st.lists(any_finite, min_size=0, max_size=20), layout=st.sampled_from(["c", "strided", "fortran", "float32"]))
def test_wrap_angle_arrays(a, layout):
    arr = np.array(a, dtype=float)
    ref = np.array([K.wrap_angle(x) for x in arr])
    if layout == "strided":
        v = strided(arr)
    elif layout == "fortran":
        arr = np.resize(arr, (len(a) // 2, 2)) if len(a) >= 2 else arr.reshape(-1, 1)
        ref = np.array([K.wrap_angle(x) for x in arr.ravel()]).reshape(arr.shape)
        v = fortran(arr)
    elif layout == "float32":
        arr = arr[np.abs(arr) <= np.finfo(np.float32).max]  # finite in float32 too
        arr = arr.astype(np.float32)
        v = arr
        ref = np.array([K.wrap_angle(float(x)) for x in arr.astype(np.float64)])
        arr = arr.astype(np.float64)
    else:
        v = arr
    out = K.wrap_angle(v)
    assert out.shape == ref.shape
    assert np.array_equal(out, ref)
    assert ((out >= -math.pi) & (out < math.pi)).all()


@pytest.mark.parametrize("bad", [np.array([1, 2], dtype=complex), np.array([True]), np.array(["a"]), np.array([1.0], dtype=object), "1.0", None, 1j])
def test_wrap_angle_rejects_bad_dtypes(bad):
    expect_reject(lambda: K.wrap_angle(bad), "angle")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_wrap_angle_nonfinite_does_not_panic(value):
    """wrap_angle accepts non-finite input (finite=False): NaN out, or a ValueError, never a panic."""
    try:
        out = K.wrap_angle(value)
    except BaseException as exc:  # noqa: BLE001
        assert isinstance(exc, ValueError) and "angle" in str(exc)
    else:
        assert math.isnan(out)


# ------------------------------------------------------------------------------------------
# LsoOptimizer
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"n_lions": 1}, "n_lions"),
        ({"n_lions": 0}, "n_lions"),
        ({"n_lions": -5}, "n_lions"),
        ({"n_lions": 2.5}, "n_lions"),
        ({"n_lions": 10**12}, "n_lions"),
        ({"iterations": -1}, "iterations"),
        ({"iterations": 1.0}, "iterations"),
        ({"mode": "bogus"}, "mode"),
        ({"variant": "bogus"}, "variant"),
        ({"adult_fraction": 0.6}, "adult_fraction"),
        ({"adult_fraction": math.nan}, "adult_fraction"),
        ({"step_fraction": 0.0}, "step_fraction"),
        ({"step_fraction": -1.0}, "step_fraction"),
        ({"crossover": 1.5}, "crossover"),
        ({"king_step_fraction": 0.0}, "king_step_fraction"),
        ({"king_step_max": 0.0}, "king_step_max"),
        ({"king_step_max": math.nan}, "king_step_max"),
        ({"seed": -1}, "seed"),
        ({"seed": 2**64}, "seed"),
    ],
)
def test_lso_constructor_rejects(kwargs, name):
    expect_reject(lambda: lsoslam.LsoOptimizer(**kwargs), name)


@pytest.mark.parametrize(
    "lower, upper, names",
    [
        ([0.0, 0.0], [1.0], ("upper",)),
        ([], [], ("lower",)),
        ([1.0, 0.0], [0.0, 1.0], ("lower",)),
        ([0.0, 0.0], [0.0, 1.0], ("lower",)),
        ([0.0, math.nan], [1.0, 1.0], ("lower",)),
        ([0.0, 0.0], [1.0, math.inf], ("upper",)),
        (np.array([0, 0], dtype=complex), [1.0, 1.0], ("lower",)),
        ([0.0, 0.0], np.array([True, True]), ("upper",)),
        ([[0.0, 0.0]], [[1.0, 1.0]], ("lower",)),
    ],
)
@pytest.mark.parametrize("f", ["sphere", "callable"])
def test_lso_minimize_rejects_bad_boxes(lower, upper, names, f):
    opt = lsoslam.LsoOptimizer(n_lions=6, iterations=2, seed=1)
    fun = (lambda x: (x**2).sum(axis=1)) if f == "callable" else f
    expect_reject(lambda: opt.minimize(fun, lower, upper), *names)


@pytest.mark.parametrize(
    "f, name",
    [
        ("bogus", "f"),
        (42, "f"),
        (lambda x: np.zeros(len(x) + 1), "f"),
        (lambda x: np.zeros((len(x), 1)), "f"),
        (lambda x: "nope", "f"),
        (lambda x: np.array(["abc"] * len(x)), "f"),
    ],
)
def test_lso_minimize_rejects_bad_objectives(f, name):
    opt = lsoslam.LsoOptimizer(n_lions=6, iterations=2, seed=1)
    expect_reject(lambda: opt.minimize(f, [0.0, 0.0], [1.0, 1.0]), name)


@pytest.mark.parametrize("dtype", [complex, bool, str, object, "none"])
def test_lso_minimize_rejects_non_real_objective_values(dtype):
    opt = lsoslam.LsoOptimizer(n_lions=6, iterations=2, seed=1)
    if dtype == "none":
        f = lambda x: [None] * len(x)  # noqa: E731
    else:
        f = lambda x: ((x**2).sum(axis=1) + 0.5).astype(dtype)  # noqa: E731
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        expect_reject(lambda: opt.minimize(f, [0.0, 0.0], [1.0, 1.0]), "f")


@pytest.mark.parametrize("layout", ["int", "float32", "strided"])
@pytest.mark.parametrize("f", ["sphere", "rastrigin"])
def test_lso_minimize_layouts_match_contiguous(layout, f):
    lo, hi = np.array([-2.0, -1.0, -3.0]), np.array([2.0, 4.0, 1.0])
    conv = {"int": lambda a: a.astype(np.int64), "float32": lambda a: a.astype(np.float32), "strided": strided}[layout]
    a = lsoslam.LsoOptimizer(n_lions=8, iterations=5, seed=4).minimize(f, conv(lo), conv(hi))
    b = lsoslam.LsoOptimizer(n_lions=8, iterations=5, seed=4).minimize(f, lo.copy(), hi.copy())
    assert np.array_equal(a.x, b.x) and a.fun == b.fun


@SOME
@given(
    center=st.floats(-1e6, 1e6),
    log_width=st.floats(-6, 12),
    d=st.integers(1, 4),
    f=st.sampled_from(["sphere", "rastrigin", "ackley", "rosenbrock"]),
)
def test_lso_minimize_stays_in_box(center, log_width, d, f):
    w = 10.0**log_width
    lo, hi = np.full(d, center - w), np.full(d, center + w)
    assert (lo < hi).all()
    res = lsoslam.LsoOptimizer(n_lions=6, iterations=3, seed=2).minimize(f, lo, hi)
    assert np.isfinite(res.x).all() and ((res.x >= lo) & (res.x <= hi)).all(), res.x
    assert np.isfinite(res.fun) or f == "rosenbrock"


@pytest.mark.parametrize("f", ["sphere", "callable"])
def test_lso_minimize_huge_finite_box(f):
    lo, hi = np.array([-1e308, 0.0]), np.array([1e308, 1.0])
    fun = (lambda x: (x**2).sum(axis=1)) if f == "callable" else f
    try:
        res = lsoslam.LsoOptimizer(n_lions=5, iterations=2, seed=0).minimize(fun, lo, hi)
    except ValueError as exc:  # rejecting such a box is fine too
        assert "lower" in str(exc) or "upper" in str(exc)
        return
    assert np.isfinite(res.x).all() and ((res.x >= lo) & (res.x <= hi)).all(), res.x


# ------------------------------------------------------------------------------------------
# Huge but finite inputs: the filters bound controls, dt and ranges (1e6); the kernels promise
# to validate "like the classes do", so a huge input must be rejected or give finite output.
# ------------------------------------------------------------------------------------------


def _finite_or_rejected(call, name):
    try:
        out = call()
    except BaseException as exc:  # noqa: BLE001
        assert isinstance(exc, (ValueError, TypeError)), f"{type(exc).__name__}: {exc}"
        assert name in str(exc), str(exc)
        return True
    out = out if isinstance(out, tuple) else (out,)
    return all(np.isfinite(o).all() for o in out)


HUGE_CASES = [(k, a, i) for k, a in KERNEL_ARRAY_ARGS for i in range(np.asarray(KERNELS[k][1][a]).size)] + [
    (k, a, None) for k, a in KERNEL_SCALAR_ARGS
]
@pytest.mark.parametrize("kernel, arg, index", HUGE_CASES)
def test_kernels_huge_finite_inputs(kernel, arg, index):
    if index is None:
        bad = 1e300
    else:
        bad = np.asarray(KERNELS[kernel][1][arg], dtype=float).copy()
        bad.flat[index] = 1e300
    assert _finite_or_rejected(lambda: call_kernel(kernel, **{arg: bad}), arg)


# ------------------------------------------------------------------------------------------
# Measurements given to the kernels: the filters reject ranges <= 0 and |bearing| > 4 pi.
# ------------------------------------------------------------------------------------------

Z_KERNELS = ("landmark_update", "pose_proposal_update", "new_landmark")


@pytest.mark.parametrize("kernel", Z_KERNELS)
@pytest.mark.parametrize("z", [[0.0, 0.3], [-1.0, 0.3], [4.8, 4 * math.pi + 0.1], [4.8, -100.0]])
def test_kernels_reject_bad_measurements(kernel, z):
    expect_reject(lambda: call_kernel(kernel, z=np.array(z)), "z")


@pytest.mark.parametrize("kernel", Z_KERNELS)
@SOME
@given(b=st.floats(-math.pi, math.pi), k=st.integers(-1, 1))
def test_kernels_bearing_periodic(kernel, b, k):
    """A bearing b + 2 pi k (still within +-4 pi) means the same measurement as b."""
    a = call_kernel(kernel, z=np.array([4.8, b]))
    c = call_kernel(kernel, z=np.array([4.8, b + 2 * math.pi * k]))
    for x, y in zip(a, c):
        d = np.asarray(x) - np.asarray(y)
        if kernel == "landmark_update" and x is a[2]:  # residual bearing: equal up to 2 pi
            d = (d + math.pi) % (2 * math.pi) - math.pi
        assert np.allclose(d, 0.0, atol=1e-9 * (1 + np.abs(x).max()))
