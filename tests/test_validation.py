"""Bad input is a ValueError that says what was expected, never a Rust panic, and a rejected
call leaves a filter exactly as it was (including its random streams)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lsoslam


def expect_value_error(fn, *fragments):
    """Call ``fn``; it must raise ``ValueError`` (not a pyo3 ``PanicException``, which derives
    from ``BaseException`` and would slip past ``except Exception``) whose message contains
    every fragment."""
    try:
        fn()
    except BaseException as exc:  # noqa: BLE001 - a panic must be seen, not propagated
        assert type(exc).__name__ != "PanicException", f"Rust panicked: {exc}"
        assert isinstance(exc, ValueError), f"expected ValueError, got {type(exc).__name__}: {exc}"
        msg = str(exc)
        for frag in fragments:
            assert frag in msg, f"{frag!r} not in message {msg!r}"
        return exc
    raise AssertionError("no exception raised")


# -- Simulator -------------------------------------------------------------------------------

SIMULATOR_CASES = [
    ("bad preset", dict(preset="table1"), ("preset", "'paper'", "'bailey'", "'table1'")),
    ("negative motion noise", dict(motion_noise=[-0.3, 0.01]), ("motion_noise", ">= 0")),
    ("negative observation noise", dict(observation_noise=[0.1, -0.01]), ("observation_noise", ">= 0")),
    ("noise of wrong length", dict(motion_noise=[0.3, 0.01, 0.2]), ("motion_noise", "(2,)")),
    ("unknown parameter", dict(sped=3.0), ("unknown simulator parameter 'sped'", "speed", "loops")),
    ("loops=0", dict(loops=0), ("loops", ">= 1")),
    ("loops=1.5", dict(loops=1.5), ("loops", "integer")),
    ("loops=2.0", dict(loops=2.0), ("loops", "integer")),
    ("loops=True", dict(loops=True), ("loops", "integer")),
    ("loops='2'", dict(loops="2"), ("loops", "integer")),
    ("landmarks (M, 3)", dict(landmarks=np.zeros((4, 3))), ("landmarks", "(N, 2)", "(4, 3)")),
    ("landmarks 1-d", dict(landmarks=np.zeros(6)), ("landmarks", "(N, 2)")),
    ("NaN landmark", dict(landmarks=[[1.0, 2.0], [np.inf, 0.0]]), ("landmarks", "finite")),
    ("NaN in waypoints", dict(waypoints=[[10.0, 0.0], [np.nan, 5.0]]), ("waypoints", "finite")),
    ("empty waypoints", dict(waypoints=np.zeros((0, 2))), ("waypoints", "at least one")),
    ("empty waypoint list", dict(waypoints=[]), ("waypoints", "(N, 2)")),
    ("complex waypoints", dict(waypoints=np.zeros((2, 2), dtype=complex)), ("waypoints", "real")),
    ("NaN start pose", dict(start_pose=[0.0, np.nan, 0.0]), ("start_pose", "finite")),
    ("seed -1", dict(seed=-1), ("seed", ">= 0")),
    ("seed 2**64", dict(seed=2**64), ("seed", "<=")),
    ("seed 1.0", dict(seed=1.0), ("seed", "integer")),
    ("speed 0", dict(speed=0.0), ("speed", "> 0")),
    ("dt negative", dict(dt=-0.025), ("dt", "> 0")),
    ("max_range NaN", dict(max_range=np.nan), ("max_range", "finite")),
    ("observe_every 0", dict(observe_every=0), ("observe_every", ">= 1")),
    ("bad timing", dict(observation_timing="sometimes"), ("observation_timing", "'exact'")),
]


@pytest.mark.parametrize("kwargs,fragments", [c[1:] for c in SIMULATOR_CASES], ids=[c[0] for c in SIMULATOR_CASES])
def test_simulator_rejects(kwargs, fragments):
    kwargs = dict(kwargs)
    preset = kwargs.pop("preset", "paper")
    expect_value_error(lambda: lsoslam.Simulator(preset, **kwargs).run(), *fragments)


@pytest.mark.parametrize("name", ["loops", "max_steps_per_waypoint"])
def test_simulator_rejects_huge_integers(name):
    with pytest.raises(ValueError, match=name):
        lsoslam.Simulator(**{name: 2**70})


def test_every_simulated_log_can_be_filtered():
    log = lsoslam.Simulator(seed=1, observation_noise=[2.0, 0.01]).run()
    res = lsoslam.FastSlam2(n_particles=10, seed=1).run(log)
    assert np.isfinite(res.estimates).all()


def test_simulator_accepts_int_and_float32_arrays():
    lm = np.array([[10, 3], [25, -4], [40, 2]])
    wp = np.array([[30, 0], [50, 10]])
    a = lsoslam.Simulator(seed=4, landmarks=lm, waypoints=wp.astype(np.float32), start_pose=np.array([0, 0, 0])).run()
    b = lsoslam.Simulator(seed=4, landmarks=lm.astype(float), waypoints=wp.astype(float), start_pose=np.zeros(3)).run()
    np.testing.assert_array_equal(a.true_poses, b.true_poses)
    np.testing.assert_array_equal(a.observations, b.observations)
    assert len(a.observations) > 0


def test_waypoint_unreachable_names_the_waypoint():
    """Table 1's steering limits (10 deg, 15 deg/s) cannot drive the webmap."""
    limits = dict(max_steer=np.deg2rad(10), max_steer_rate=np.deg2rad(15), max_steps_per_waypoint=5000)
    with pytest.raises(lsoslam.WaypointUnreachableError) as info:
        lsoslam.Simulator(**limits).run()
    exc = info.value
    assert isinstance(exc, RuntimeError)
    msg = str(exc)
    _, waypoints = lsoslam.scenarios.webmap()
    index = next(k for k in range(len(waypoints)) if f"waypoint {k} " in msg)
    wx, wy = waypoints[index]
    assert f"({wx:.3f}, {wy:.3f})" in msg, msg
    assert "5000" in msg
    # The waypoints before it are drivable with the same limits; with it, the run fails there.
    if index > 0:
        log = lsoslam.Simulator(waypoints=waypoints[:index], **limits).run()
        assert np.hypot(*(log.true_poses[-1, :2] - waypoints[index - 1])) < 1.0
    with pytest.raises(lsoslam.WaypointUnreachableError, match=f"waypoint {index} "):
        lsoslam.Simulator(waypoints=waypoints[: index + 1], **limits).run()


# -- filter constructors -------------------------------------------------------------------------

CONSTRUCTOR_CASES = [
    ("n_particles=0", dict(n_particles=0), ("n_particles", "[1, 10000000]")),
    ("n_particles=-1", dict(n_particles=-1), ("n_particles", "integer")),
    ("n_particles=2.5", dict(n_particles=2.5), ("n_particles", "integer")),
    ("n_particles=True", dict(n_particles=True), ("n_particles", "integer")),
    ("n_particles='10'", dict(n_particles="10"), ("n_particles", "integer")),
    ("neff_threshold=1.5", dict(neff_threshold=1.5), ("neff_threshold", "[0, 1]")),
    ("neff_threshold=-0.1", dict(neff_threshold=-0.1), ("neff_threshold", "[0, 1]")),
    ("neff_threshold=NaN", dict(neff_threshold=np.nan), ("neff_threshold", "[0, 1]", "NaN")),
    ("bad resampling", dict(resampling="roulette"), ("resampling", '"systematic"', '"roulette"')),
    ("resampling=None", dict(resampling=None), ("resampling", '"stratified"')),
    ("negative observation noise", dict(observation_noise=[-0.1, 0.01]), ("observation_noise", "> 0")),
    ("zero observation noise", dict(observation_noise=[0.1, 0.0]), ("observation_noise", "> 0")),
    ("negative motion noise", dict(motion_noise=[0.3, -0.01]), ("motion_noise", ">= 0")),
    ("seed -1", dict(seed=-1), ("seed", "[0, 2**64)")),
    ("seed 0.5", dict(seed=0.5), ("seed", "integer")),
    ("wheelbase 0", dict(wheelbase=0.0), ("wheelbase", "[1e-6, 1e6]")),
    ("start pose shape", dict(start_pose=[0.0, 0.0]), ("start_pose", "(3,)")),
    ("n_threads 0", dict(n_threads=0), ("n_threads", ">= 1")),
]


@pytest.mark.parametrize("cls", [lsoslam.FastSlam2, lsoslam.FastSlam1])
@pytest.mark.parametrize("kwargs,fragments", [c[1:] for c in CONSTRUCTOR_CASES], ids=[c[0] for c in CONSTRUCTOR_CASES])
def test_constructor_rejects(cls, kwargs, fragments):
    expect_value_error(lambda: cls(**kwargs), *fragments)


def test_fastslam2_rejects_bad_weighting_and_fastslam1_any_weighting():
    expect_value_error(lambda: lsoslam.FastSlam2(weighting="optimal"), "weighting", '"sample"', '"marginal"')
    expect_value_error(lambda: lsoslam.FastSlam1(weighting="sample"), "weighting", "FastSlam2")


def test_constructor_accepts_numpy_integers():
    slam = lsoslam.FastSlam2(np.int64(7), seed=np.uint64(3), n_threads=np.int32(1))
    assert slam.particles.shape == (7, 3)


# -- state preservation ----------------------------------------------------------------------------


def snapshot(slam):
    return {
        "particles": slam.particles,
        "weights": slam.weights,
        "log_weights": slam.log_weights,
        "estimate": slam.estimate,
        "P": slam.P,
        "neff": np.array(slam.neff),
        "landmark_ids": slam.landmark_ids,
        "landmarks": slam.landmarks,
        "landmark_covariances": slam.landmark_covariances,
        "stats": np.array(sorted(slam.stats.items()), dtype=object),
    }


def assert_same_state(a, b):
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def advanced(cls, log, n_steps=120, **kwargs):
    """A filter stepped through the first steps of a log: particles spread, weights uneven,
    landmarks mapped."""
    slam = cls(n_particles=300, seed=21, neff_threshold=0.3, **kwargs)
    slam.reset(log)
    for k in range(n_steps):
        slam.predict(log.controls[k], log.dts[k])
        obs = log.observations_at(k)
        if len(obs):
            slam.update(obs)
    return slam


def continue_steps(slam, log, start, n_steps=60):
    out = []
    for k in range(start, start + n_steps):
        slam.predict(log.controls[k], log.dts[k])
        obs = log.observations_at(k)
        if len(obs):
            slam.update(obs)
        out.append(slam.estimate)
    return np.array(out)


def known_id(slam):
    return float(slam.landmark_ids[0])


BAD_PREDICTS = [
    ("control shape (3,)", lambda s: ([3.0, 0.0, 0.1], 0.025), ("control", "(2,)", "(3,)")),
    ("control shape (2, 1)", lambda s: (np.ones((2, 1)), 0.025), ("control", "(2,)")),
    ("control NaN", lambda s: ([np.nan, 0.0], 0.025), ("control", "finite")),
    ("control inf", lambda s: ([3.0, -np.inf], 0.025), ("control", "finite")),
    ("dt=0", lambda s: ([3.0, 0.0], 0.0), ("dt", "> 0")),
    ("dt<0", lambda s: ([3.0, 0.0], -0.025), ("dt", "> 0")),
    ("dt NaN", lambda s: ([3.0, 0.0], np.nan), ("dt", "finite")),
    ("dt inf", lambda s: ([3.0, 0.0], np.inf), ("dt", "finite")),
    ("dt string", lambda s: ([3.0, 0.0], "0.025"), ("dt", "real number")),
    ("dt array", lambda s: ([3.0, 0.0], np.array([0.025])), ("dt", "real number")),
    ("object dtype", lambda s: (np.array([3.0, 0.0], dtype=object), 0.025), ("control", "dtype object")),
    ("complex dtype", lambda s: (np.array([3.0, 0.0], dtype=complex), 0.025), ("control", "complex")),
    ("bool dtype", lambda s: (np.array([True, False]), 0.025), ("control", "bool")),
    ("string", lambda s: ("ab", 0.025), ("control", "real numeric")),
    ("ragged", lambda s: ([[1.0], [2.0, 3.0]], 0.025), ("control",)),
]


@pytest.mark.parametrize("cls", [lsoslam.FastSlam2, lsoslam.FastSlam1])
@pytest.mark.parametrize("make,fragments", [c[1:] for c in BAD_PREDICTS], ids=[c[0] for c in BAD_PREDICTS])
def test_rejected_predict_changes_nothing(cls, make, fragments, medium_log):
    slam = advanced(cls, medium_log)
    twin = advanced(cls, medium_log)
    before = snapshot(slam)
    control, dt = make(slam)
    expect_value_error(lambda: slam.predict(control, dt), *fragments)
    assert_same_state(before, snapshot(slam))
    # The random streams did not move either: both continue identically.
    np.testing.assert_array_equal(continue_steps(slam, medium_log, 120), continue_steps(twin, medium_log, 120))


BAD_UPDATES = [
    ("shape (K, 2)", lambda s: np.array([[10.0, 0.1], [12.0, 0.2]]), ("observations", "(N, 3)", "(2, 2)")),
    ("shape (3,)", lambda s: np.array([10.0, 0.1, 1.0]), ("observations", "(N, 3)")),
    ("NaN range", lambda s: [[np.nan, 0.1, known_id(s)]], ("observations", "finite")),
    ("NaN bearing", lambda s: [[10.0, np.nan, known_id(s)]], ("observations", "finite")),
    ("range 0", lambda s: [[0.0, 0.1, known_id(s)]], ("observations", "range > 0")),
    ("range < 0", lambda s: [[-5.0, 0.1, known_id(s)]], ("observations", "range > 0")),
    ("negative id", lambda s: [[10.0, 0.1, -1.0]], ("observations", "id", ">= 0")),
    ("fractional id", lambda s: [[10.0, 0.1, 2.5]], ("observations", "id", "integer")),
    ("inf id", lambda s: [[10.0, 0.1, np.inf]], ("observations", "finite")),
    ("duplicate id", lambda s: [[10.0, 0.1, known_id(s)], [11.0, 0.2, known_id(s)]], ("observations", "twice")),
    ("bearing 100 rad", lambda s: [[10.0, 100.0, known_id(s)]], ("observations", "bearing")),
    # A valid first row must not be applied when a later row is rejected.
    ("bad second row", lambda s: [[10.0, 0.1, known_id(s)], [0.0, 0.2, 99.0]], ("observations", "row 1")),
    ("object dtype", lambda s: np.array([[10.0, 0.1, 1.0]], dtype=object), ("observations", "dtype object")),
    ("complex dtype", lambda s: np.array([[10.0, 0.1, 1.0]], dtype=complex), ("observations", "complex")),
]


@pytest.mark.parametrize("cls", [lsoslam.FastSlam2, lsoslam.FastSlam1])
@pytest.mark.parametrize("make,fragments", [c[1:] for c in BAD_UPDATES], ids=[c[0] for c in BAD_UPDATES])
def test_rejected_update_changes_nothing(cls, make, fragments, medium_log):
    slam = advanced(cls, medium_log)
    twin = advanced(cls, medium_log)
    # Predicted but not yet updated: FastSLAM 2.0 particles carry pose covariances here.
    slam.predict(medium_log.controls[120], medium_log.dts[120])
    twin.predict(medium_log.controls[120], medium_log.dts[120])
    before = snapshot(slam)
    assert len(before["landmark_ids"]) > 0
    expect_value_error(lambda: slam.update(make(slam)), *fragments)
    assert_same_state(before, snapshot(slam))
    np.testing.assert_array_equal(continue_steps(slam, medium_log, 121), continue_steps(twin, medium_log, 121))


@pytest.mark.parametrize("bad", ["log.npz", {"controls": np.zeros((3, 2))}, None, 3])
def test_run_rejects_non_log_and_keeps_state(bad, medium_log):
    slam = advanced(lsoslam.FastSlam2, medium_log)
    before = snapshot(slam)
    expect_value_error(lambda: slam.run(bad), "log", "lsoslam.Log")
    assert_same_state(before, snapshot(slam))


def test_reset_rejects_non_log_and_keeps_state(medium_log):
    slam = advanced(lsoslam.FastSlam1, medium_log)
    before = snapshot(slam)
    expect_value_error(lambda: slam.reset("medium_log"), "log", "lsoslam.Log")
    assert_same_state(before, snapshot(slam))


def test_run_rejects_log_the_filter_cannot_use_and_keeps_state(medium_log):
    """A noise-free sensor is a valid simulation but not a filter model; a log with a
    non-positive time step is not a valid input."""
    noiseless = lsoslam.Simulator(seed=1, observation_noise=[0.0, 0.0], waypoints=[[40.0, 0.0]]).run()
    slam = advanced(lsoslam.FastSlam2, medium_log)
    before = snapshot(slam)
    expect_value_error(lambda: slam.run(noiseless), "observation_noise", "> 0")
    assert_same_state(before, snapshot(slam))

    dts = medium_log.dts.copy()
    dts[7] = 0.0
    # The Log refuses it when built (issue 18), naming the step ...
    expect_value_error(lambda: dataclasses.replace(medium_log, dts=dts), "Log.dts", "index 7")
    # ... and the filter still refuses one altered after construction.
    bad_dt = dataclasses.replace(medium_log)
    object.__setattr__(bad_dt, "dts", dts)
    expect_value_error(lambda: slam.run(bad_dt), "dt", "step 7")
    assert_same_state(before, snapshot(slam))


def test_log_rejects_inconsistent_arrays(short_log):
    expect_value_error(lambda: dataclasses.replace(short_log, controls=short_log.controls[:-1]), "Log.controls")
    obs = short_log.observations[::-1].copy()
    expect_value_error(lambda: dataclasses.replace(short_log, observations=obs), "Log.observations", "ordered")
    past = short_log.observations.copy()
    past[-1, 0] = len(short_log)
    expect_value_error(lambda: dataclasses.replace(short_log, observations=past), "Log.observations", "[0, T)")


# -- accepted dtypes --------------------------------------------------------------------------------


@pytest.mark.parametrize("cls", [lsoslam.FastSlam2, lsoslam.FastSlam1])
def test_int_and_float32_inputs_work_like_float64(cls):
    """int and float32 arrays are converted to float64 (exactly), so they step the filter
    exactly as the equal float64 values do."""
    a = cls(n_particles=50, seed=2)
    b = cls(n_particles=50, seed=2)
    c32 = np.array([3.0, 0.05], dtype=np.float32)
    a.predict(np.array([3, 0]), 1)
    b.predict(np.array([3.0, 0.0]), 1.0)
    a.predict(c32, np.float32(0.25))
    b.predict(c32.astype(np.float64), float(np.float32(0.25)))
    z_int = np.array([[12, 0, 4], [20, 1, 9]])
    z32 = np.array([[11.9, 0.01, 4], [20.1, 0.99, 9]], dtype=np.float32)
    a.update(z_int)
    b.update(z_int.astype(float))
    a.predict([3.0, 0.0], 0.25)
    b.predict([3.0, 0.0], 0.25)
    ra = a.update(z32)
    rb = b.update(z32.astype(np.float64))
    assert ra == rb and ra["n_known"] == 2
    assert_same_state(snapshot(a), snapshot(b))
    assert np.ptp(a.particles[:, 0]) > 0  # the steps did something


def test_empty_update_is_a_no_op():
    slam = lsoslam.FastSlam2(n_particles=20, seed=1)
    slam.predict([3.0, 0.1], 0.5)
    before = snapshot(slam)
    report = slam.update(np.zeros((0, 3)))
    assert report["n_known"] == 0 and report["n_new"] == 0 and report["neff"] is None
    assert_same_state(before, snapshot(slam))


def test_kernels_validate_their_arguments():
    k = lsoslam.kernels
    expect_value_error(lambda: k.bicycle_predict([0, 0], [1, 0], 0.1, 4.0), "pose", "(3,)")
    expect_value_error(lambda: k.bicycle_predict([0, 0, 0], [1, 0], 0.0, 4.0), "dt", "> 0")
    expect_value_error(lambda: k.bicycle_predict([0, 0, 0], [1, 0], 0.1, -4.0), "wheelbase", "> 0")
    expect_value_error(lambda: k.landmark_update([1, 1], np.eye(3), [0, 0, 0], [1, 0], [0.1, 0.1]), "cov", "(2, 2)")
    expect_value_error(lambda: k.landmark_update([1, 1], np.eye(2), [0, 0, 0], [1, 0], [0.1, 0.0]), "observation_noise", "> 0")
    expect_value_error(lambda: k.new_landmark([0, 0, 0], [np.nan, 0], [0.1, 0.1]), "z", "finite")
    expect_value_error(lambda: k.resample([0.5, 0.6], "systematic", [0.3]), "weights", "summing to 1")
    expect_value_error(lambda: k.resample([0.5, 0.5], "roulette", [0.3]), "scheme")
    expect_value_error(lambda: k.resample([0.5, 0.5], "stratified", [0.3]), "uniforms", "needs 2")
    expect_value_error(lambda: k.resample([1.5, -0.5], "systematic", [0.3]), "weights", "non-negative")
