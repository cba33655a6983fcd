"""EKF-SLAM: one predict + one update of the joint state against filterpy's
``ExtendedKalmanFilter`` built by hand, and accuracy on the paper preset against Bailey's
EKF-SLAM numbers (2.49 to 3.31 m per seed, 2.48 m over 20 seeds)."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter

import lsoslam
from lsoslam import kernels
from lsoslam.ekf_slam import EkfSlam

import _ref

WHEELBASE = 4.0
Q_SIGMA = np.array([0.3, np.deg2rad(1.5)])
R_SIGMA = np.array([0.1, np.deg2rad(1.0)])


def _joint_h(x, slot):
    """filterpy's HJacobian and Hx for a range-bearing observation of landmark ``slot``."""
    fm = 3 + 2 * slot
    _, hv, hf = kernels.range_bearing_jacobians(x[:3], x[fm : fm + 2])
    h = np.zeros((2, x.size))
    h[:, :3] = hv
    h[:, fm : fm + 2] = hf
    return h


def _residual(a, b):
    return np.array([a[0] - b[0], kernels.wrap_angle(a[1] - b[1])])


@pytest.mark.parametrize("case", range(5))
def test_one_step_matches_filterpy(case):
    rng = np.random.default_rng(case)
    x0 = np.array([1.0, 2.0, 0.3, 12.0, 6.0, -4.0, 9.0]) + rng.normal(scale=0.5, size=7)
    p0 = _ref.random_spd(rng, 7, scale=0.5)
    ids = np.array([4, 9])
    control, dt = np.array([3.0, rng.uniform(-0.3, 0.3)]), 0.2

    # The reference adds Q_SIGMA per step of dt: the same noise with noise_dt = dt.
    f = EkfSlam(motion_noise=Q_SIGMA, observation_noise=R_SIGMA, wheelbase=WHEELBASE, noise_dt=dt)
    f.set_state(x0, p0, ids)

    ekf = ExtendedKalmanFilter(dim_x=7, dim_z=2)
    ekf.x = x0.copy()
    ekf.P = p0.copy()
    g, gu = kernels.bicycle_jacobians(x0[:3], control, dt, WHEELBASE)
    ekf.F = np.eye(7)
    ekf.F[:3, :3] = g
    ekf.Q = np.zeros((7, 7))
    ekf.Q[:3, :3] = gu @ np.diag(Q_SIGMA**2) @ gu.T

    def predict_x(u=0):
        ekf.x = ekf.x.copy()
        ekf.x[:3] = kernels.bicycle_predict(ekf.x[:3], control, dt, WHEELBASE)

    ekf.predict_x = predict_x
    ekf.predict()
    f.predict(control, dt)
    np.testing.assert_allclose(f.state, ekf.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(f.state_covariance, ekf.P, rtol=0, atol=1e-12)

    # One observation of landmark id 4 (slot 0); on odd cases an innovation of 3.1 rad, so
    # the measured bearing wraps and only a wrapping residual recovers it.
    z = kernels.range_bearing(ekf.x[:3], ekf.x[3:5]) + rng.normal(scale=[0.2, 0.05])
    if case % 2:
        zb = kernels.range_bearing(ekf.x[:3], ekf.x[3:5])[1]
        z[1] = kernels.wrap_angle(zb + np.copysign(3.1, zb))
        assert abs(z[1] - zb) > np.pi  # the raw difference is off by 2 pi
    ekf.update(z, lambda x: _joint_h(x, 0), lambda x: kernels.range_bearing(x[:3], x[3:5]), R=np.diag(R_SIGMA**2), residual=_residual)
    report = f.update(np.array([[z[0], z[1], 4.0]]))
    assert report["n_updated"] == 1 and report["n_new"] == 0
    expected = ekf.x.copy()
    expected[2] = kernels.wrap_angle(expected[2])
    np.testing.assert_allclose(f.state[:2], expected[:2], rtol=0, atol=1e-9)
    assert abs(_ref.angle_diff(f.state[2], expected[2])) < 1e-9
    np.testing.assert_allclose(f.state[3:], expected[3:], rtol=0, atol=1e-9)
    np.testing.assert_allclose(f.state_covariance, ekf.P, rtol=0, atol=1e-9)
    np.testing.assert_allclose(f.state_covariance, f.state_covariance.T, rtol=0, atol=0)


def test_new_landmark_is_augmented_with_bailey_covariance():
    f = EkfSlam(motion_noise=Q_SIGMA, observation_noise=R_SIGMA, wheelbase=WHEELBASE)
    for _ in range(10):
        f.predict([3.0, 0.1], 0.025)
    pose, pvv = f.estimate, f.P
    z = np.array([10.0, 0.5])
    f.update([[z[0], z[1], 7]])
    m = kernels.new_landmark(pose, z, R_SIGMA)[0]
    s, c = np.sin(pose[2] + z[1]), np.cos(pose[2] + z[1])
    gv = np.array([[1.0, 0.0, -z[0] * s], [0.0, 1.0, z[0] * c]])
    gz = np.array([[c, -z[0] * s], [s, z[0] * c]])
    p = f.state_covariance
    np.testing.assert_allclose(f.state[3:], m, atol=1e-12)
    np.testing.assert_allclose(p[3:, 3:], gv @ pvv @ gv.T + gz @ np.diag(R_SIGMA**2) @ gz.T, atol=1e-12)
    np.testing.assert_allclose(p[3:, :3], gv @ pvv, atol=1e-12)
    assert list(f.landmark_ids) == [7]


def test_validation():
    with pytest.raises(ValueError):
        EkfSlam(data_association="nn")
    with pytest.raises(ValueError):
        EkfSlam(observation_noise=[0.0, 0.1])
    with pytest.raises(ValueError):
        EkfSlam(gate_reject=5.0, gate_augment=4.0)
    f = EkfSlam()
    with pytest.raises(ValueError):
        f.set_state(np.zeros(6), np.eye(6), [1])
    with pytest.raises(ValueError):
        f.update([[-1.0, 0.0, 0]])
    with pytest.raises(ValueError):
        f.run("not a log")


@pytest.fixture(scope="module")
def paper_logs():
    return [lsoslam.Simulator(preset="paper", seed=s).run() for s in range(1, 6)]


def test_accuracy_on_paper_preset(paper_logs):
    errors = {}
    for da in ("known", "ml"):
        errors[da] = []
        for log in paper_logs:
            res = EkfSlam(data_association=da).run(log)
            assert res.algorithm == "ekf-slam" and res.n_particles == 1 and res.data_association == da
            assert res.neff.size == 0 and len(res) == len(log.dts)
            m = lsoslam.metrics.evaluate(log, res)
            assert np.isfinite(res.estimates).all() and np.isfinite(res.covariances).all()
            errors[da].append(m["mean_localization_error"])
    known, ml = np.array(errors["known"]), np.array(errors["ml"])
    assert ((known >= 1.5) & (known <= 4.5)).all(), known
    assert 2.0 <= known.mean() <= 3.5, known
    assert np.isfinite(ml).all() and ml.mean() <= 2.0 * known.mean(), (ml, known)


def test_run_matches_stepping(paper_logs):
    log = _ref.truncate_log(paper_logs[0], 400)
    res = EkfSlam().run(log)
    f = EkfSlam()
    f.reset(log)
    for k in range(len(log.dts)):
        f.predict(log.controls[k], log.dts[k])
        rows = log.observations[log.observations[:, 0] == k]
        if len(rows):
            f.update(rows[:, 1:])
    np.testing.assert_array_equal(f.estimate, res.estimates[-1])
    np.testing.assert_array_equal(f.landmarks, res.landmarks)
