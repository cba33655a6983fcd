"""No silent NaN (issue 18, items 9-12): model magnitudes bounded at construction, tampered
filter states refused on load, EKF-SLAM pickled and its belief validated, and the kernels
refusing the inputs where a step is undefined."""

import copy
import math
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import lsoslam
from lsoslam import kernels as K
from _ref import truncate_log


@pytest.fixture(scope="module")
def log(paper_log):
    return truncate_log(paper_log, 1500)


def expect_value_error(call, *fragments):
    with pytest.raises(ValueError) as info:
        call()
    message = str(info.value)
    assert "\n" not in message, message
    for fragment in fragments:
        assert fragment in message, message
    return message


def step(f, log, ks):
    for k in ks:
        f.predict(log.controls[k], log.dts[k])
        z = log.observations_at(k)
        if len(z):
            f.update(z)


# -- 9: model magnitudes -----------------------------------------------------------------

HUGE = st.floats(min_value=1.0000001e6, max_value=1e308, allow_nan=False)
TINY = st.floats(min_value=1e-320, max_value=9.99999e-7, allow_nan=False)
CLASSES = [lsoslam.FastSlam1, lsoslam.FastSlam2]


@pytest.mark.parametrize("cls", CLASSES)
@pytest.mark.parametrize("name", ["motion_noise", "observation_noise"])
@settings(max_examples=25, deadline=None)
@given(bad=st.one_of(HUGE, TINY), index=st.integers(0, 1))
def test_noise_beyond_the_limits_is_refused_at_construction(cls, name, bad, index):
    noise = [0.1, 0.01]
    noise[index] = bad
    msg = expect_value_error(lambda: cls(4, **{name: noise}), name)
    assert len(msg) < 300, msg  # floats print as numbers, not 300-digit integers


@pytest.mark.parametrize("cls", CLASSES)
@settings(max_examples=25, deadline=None)
@given(bad=st.one_of(HUGE, TINY))
def test_wheelbase_beyond_the_limits_is_refused_at_construction(cls, bad):
    expect_value_error(lambda: cls(4, wheelbase=bad), "wheelbase")


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(motion_noise=[1e200, 1e200]), "motion_noise"),
        (dict(observation_noise=[1e200] * 2), "observation_noise"),
        (dict(wheelbase=1e-300), "wheelbase"),
    ],
)
def test_the_issue_reproducers_are_value_errors(kwargs, name):
    expect_value_error(lambda: lsoslam.FastSlam2(20, **kwargs), name)
    expect_value_error(lambda: lsoslam.EkfSlam(**kwargs), name)


def test_the_simulator_bounds_its_noise():
    expect_value_error(lambda: lsoslam.Simulator(motion_noise=[1e200, 0.1]), "motion_noise")
    expect_value_error(lambda: lsoslam.Simulator(observation_noise=[0.1, 1e7]), "observation_noise")
    # Zero noise is still a valid simulation.
    assert len(lsoslam.Simulator(observation_noise=[0.0, 0.0], waypoints=[[40.0, 0.0]]).run().controls)


@pytest.mark.parametrize("kwargs", [dict(motion_noise=[1e6, 1e6]), dict(observation_noise=[1e6, 1e6]), dict(wheelbase=1e-6), dict(wheelbase=1e6)])
def test_at_the_limits_the_filters_stay_finite(log, kwargs):
    out = lsoslam.FastSlam2(10, seed=1, **kwargs).run(log)
    assert np.isfinite(out.estimates).all() and np.isfinite(out.covariances).all()


def test_ackermann_offsets_and_wheelbase_are_bounded():
    expect_value_error(lambda: K.motion_predict("ackermann", [0, 0, 0], [1, 0.1], 0.1, 2.0, {"encoder_offset": 1e200}), "encoder_offset")
    expect_value_error(lambda: K.motion_predict("ackermann", [0, 0, 0], [1, 0.1], 0.1, 1e-300), "wheelbase")
    assert np.isfinite(K.motion_predict("ackermann", [0, 0, 0], [1, 0.1], 0.1, 2.0, {"encoder_offset": 0.5})).all()


# -- 10: tampered filter states ---------------------------------------------------------


@pytest.fixture(scope="module")
def saved(log):
    f = lsoslam.FastSlam2(6, seed=2, feature_management=True)
    step(f, log, range(400))
    return f, pickle.dumps(f)


def tampered(saved, key, index, value):
    state = pickle.loads(saved[1]).__getstate__()
    core = dict(state["_core_state"])
    arr = np.array(core[key], copy=True)
    arr[index] = value
    core[key] = arr
    return dict(state, _core_state=core)


def restore(state):
    f = lsoslam.FastSlam2.__new__(lsoslam.FastSlam2)
    f.__setstate__(state)
    return f


@pytest.mark.parametrize(
    "key, index, value, fragment",
    [
        ("pose_covs", 3, -np.eye(3), "particle 3"),
        ("pose_covs", 1, np.diag([1.0, 1.0, -1e-3]), "particle 1"),
        ("pose_covs", 0, np.array([[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), "symmetric"),
        ("landmark_covs", 0, -np.eye(2), "particle 0"),
        ("landmark_covs", 0, np.array([[1.0, 3.0], [3.0, 1.0]]), "semi-definite"),
        ("landmark_evidence", 0, math.nan, "particle 0"),
        ("landmark_evidence", 0, math.inf, "landmark_evidence"),
        ("poses", (2, 0), math.nan, "particle 2"),
        ("log_weights", 1, math.nan, "log weights"),
    ],
)
def test_a_tampered_state_is_refused_naming_field_and_particle(saved, key, index, value, fragment):
    state = tampered(saved, key, index, value)
    field = key if key not in ("log_weights",) else "state"
    expect_value_error(lambda: restore(state), field, fragment)


def test_a_state_for_another_particle_count_is_refused_before_allocation(saved):
    state = pickle.loads(saved[1]).__getstate__()
    core = dict(state["_core_state"])
    core["poses"] = np.zeros((7, 3))
    expect_value_error(lambda: restore(dict(state, _core_state=core)), "poses", "expected 6 particles")
    core = dict(state["_core_state"])
    sizes = np.array(core["map_sizes"], copy=True)
    sizes[0], sizes[1] = 2**62, 2**62
    core["map_sizes"] = sizes
    expect_value_error(lambda: restore(dict(state, _core_state=core)), "map_sizes")


def test_an_untampered_state_still_continues_bit_for_bit(saved, log):
    a, blob = saved
    b = pickle.loads(blob)
    c = pickle.loads(blob)
    step(b, log, range(400, 600))
    step(c, log, range(400, 600))
    assert np.array_equal(b.particles, c.particles)


# -- 11: EKF-SLAM pickling and set_state ------------------------------------------------


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_ekf_slam_pickles_and_continues_bit_for_bit(log, how):
    a = lsoslam.EkfSlam(wheelbase=log.wheelbase, motion_noise=log.motion_noise, observation_noise=log.observation_noise)
    step(a, log, range(700))
    b = pickle.loads(pickle.dumps(a)) if how == "pickle" else copy.deepcopy(a)
    assert b.landmark_ids.size > 0
    step(a, log, range(700, 1500))
    step(b, log, range(700, 1500))
    assert np.array_equal(a.state, b.state)
    assert np.array_equal(a.state_covariance, b.state_covariance)
    assert np.array_equal(a.landmark_ids, b.landmark_ids)


def test_ekf_slam_pickle_after_run_keeps_the_logs_models(log):
    a = lsoslam.EkfSlam()
    a.run(log)
    b = pickle.loads(pickle.dumps(a))
    assert b._models_in_force == a._models_in_force
    for f in (a, b):
        f.predict([3.0, 0.1], 0.025)
    assert np.array_equal(a.state, b.state) and np.array_equal(a.state_covariance, b.state_covariance)


def test_a_full_ekf_run_restores(paper_log):
    # The covariance of a whole run passes the semi-definiteness check (round-off included).
    a = lsoslam.EkfSlam()
    a.run(paper_log)
    b = pickle.loads(pickle.dumps(a))
    assert np.array_equal(a.state_covariance, b.state_covariance)


@pytest.mark.parametrize(
    "state, cov, ids, fragment",
    [
        (np.zeros(5), -np.eye(5), [1], "semi-definite"),
        (np.zeros(5), np.diag([1.0, 1.0, 1.0, 1.0, -1e-3]), [1], "semi-definite"),
        (np.zeros(5), np.eye(5) + np.triu(np.ones((5, 5)), 1), [1], "symmetric"),
        (np.zeros(7), np.eye(7), [1], "state"),
    ],
)
def test_ekf_set_state_refuses_a_bad_belief(state, cov, ids, fragment):
    f = lsoslam.EkfSlam()
    before = f.state.copy()
    expect_value_error(lambda: f.set_state(state, cov, ids), fragment)
    assert np.array_equal(f.state, before)
    # The binding checks it too, without the Python wrapper's shape check.
    expect_value_error(lambda: f._core.set_state(np.asarray(state, float), np.asarray(cov, float), np.asarray(ids)), fragment)


def test_ekf_set_state_accepts_a_semi_definite_belief():
    f = lsoslam.EkfSlam()
    cov = np.zeros((5, 5))
    cov[3:, 3:] = np.eye(2)
    f.set_state(np.array([0, 0, 0, 5.0, 1.0]), cov, [1])
    assert f.landmark_ids.tolist() == [1]


# -- 12: kernels -----------------------------------------------------------------------

R = [0.1, 0.01]


@settings(max_examples=40, deadline=None)
@given(
    x=st.floats(-1e5, 1e5),
    y=st.floats(-1e5, 1e5),
    off=st.floats(0.0, 9.9e-7),
    angle=st.floats(-math.pi, math.pi),
)
def test_kernels_refuse_a_landmark_at_the_pose(x, y, off, angle):
    lm = [x + off * math.cos(angle), y + off * math.sin(angle)]
    if math.hypot(lm[0] - x, lm[1] - y) >= 1e-6:
        return
    pose = [x, y, 0.2]
    expect_value_error(lambda: K.range_bearing_jacobians(pose, lm), "landmark")
    expect_value_error(lambda: K.landmark_update(lm, np.eye(2) * 0.01, pose, [1.0, 0.0], R), "mean")
    expect_value_error(lambda: K.pose_proposal_update(pose, np.eye(3) * 0.01, lm, np.eye(2) * 0.01, [1.0, 0.0], R), "landmark_mean")


def test_kernels_issue_reproducers():
    expect_value_error(lambda: K.range_bearing_jacobians([1, 2, 0.3], [1, 2]), "landmark")
    expect_value_error(lambda: K.landmark_update([1e-9, 0], np.eye(2) * 0.01, [0, 0, 0], [1e-9, 0], R), "mean")
    expect_value_error(lambda: K.landmark_update([0, 0], np.eye(2) * 0.01, [0, 0, 0], [1, 0], R), "mean")
    expect_value_error(lambda: K.pose_proposal_update([0, 0, 0], np.eye(3) * 0.01, [0, 0], np.eye(2) * 0.01, [1, 0], R), "landmark_mean")
    expect_value_error(lambda: K.landmark_update([1, 0], -np.eye(2), [0, 0, 0], [1, 0], R), "cov", "semi-definite")
    expect_value_error(lambda: K.resample([0.5, 0.5], "systematic", [5.0]), "uniforms", "[0, 1)")
    # A batch names the row.
    expect_value_error(lambda: K.range_bearing_jacobians(np.zeros((2, 3)), [[1, 0], [0, 0]]), "row 1")


@settings(max_examples=40, deadline=None)
@given(
    a=st.floats(-10, 10),
    b=st.floats(-10, 10),
    c=st.floats(-10, 10),
)
def test_landmark_update_accepts_exactly_the_psd_covariances(a, b, c):
    cov = np.array([[a, b], [b, c]])
    psd = np.linalg.eigvalsh(cov).min() >= -1e-9 * max(np.abs(cov).max(), 1e-300)
    call = lambda: K.landmark_update([5.0, 1.0], cov, [0, 0, 0], [5.1, 0.2], R)  # noqa: E731
    if psd:
        out = call()
        assert all(np.isfinite(o).all() for o in out)
    else:
        expect_value_error(call, "cov")


@pytest.mark.parametrize("u", [-0.1, 1.0, 5.0])
@pytest.mark.parametrize("scheme", ["systematic", "stratified", "multinomial", "residual"])
def test_resample_refuses_uniforms_outside_the_unit_interval(scheme, u):
    w = [0.25, 0.25, 0.25, 0.25]
    expect_value_error(lambda: K.resample(w, scheme, [0.5, 0.5, 0.5, u]), "uniforms")


def test_kernels_still_agree_with_the_filters_on_valid_input():
    mean, cov, res, s = K.landmark_update([5.0, 1.0], np.eye(2) * 0.04, [0, 0, 0], [5.1, 0.2], R)
    assert np.isfinite(mean).all() and np.all(np.linalg.eigvalsh(cov) > 0)
    pose, pcov = K.pose_proposal_update([0, 0, 0], np.zeros((3, 3)), [5.0, 1.0], np.eye(2) * 0.04, [5.1, 0.2], R)
    assert np.array_equal(pcov, np.zeros((3, 3))) and np.array_equal(pose, [0, 0, 0])
