"""The posterior Cramér-Rao bound (Tichavský et al. 1998): the core recursion against an
independent numpy implementation, a linear case against the closed-form Kalman filter, and
the bound against the filters' errors on the paper preset."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lsoslam
from lsoslam import bounds, kernels
from lsoslam.ekf_slam import EkfSlam

import _ref


def _numpy_pcrb(log):
    """EKF-SLAM covariance recursion with every Jacobian at the truth (no state update)."""
    q, r = np.diag(log.motion_noise**2), np.diag(log.observation_noise**2)
    p = np.zeros((3, 3))
    slot, out, prior = {}, [], log.start_pose
    lm_of = {int(i): log.landmarks[k] for k, i in enumerate(log.landmark_ids)}
    for k in range(len(log.dts)):
        g, gu = kernels.bicycle_jacobians(prior, log.true_controls[k], log.dts[k], log.wheelbase)
        f = np.eye(p.shape[0])
        f[:3, :3] = g
        p = f @ p @ f.T
        p[:3, :3] += gu @ q @ gu.T
        pose = log.true_poses[k]
        new = []
        for row in log.observations[log.observations[:, 0] == k]:
            i = int(row[3])
            if i in slot:
                _, hv, hf = kernels.range_bearing_jacobians(pose, lm_of[i])
                h = np.zeros((2, p.shape[0]))
                h[:, :3], h[:, 3 + 2 * slot[i] : 5 + 2 * slot[i]] = hv, hf
                s = h @ p @ h.T + r
                kg = p @ h.T @ np.linalg.inv(s)
                p = p - kg @ s @ kg.T
            else:
                new.append(i)
        for i in new:
            z, hv, hf = kernels.range_bearing_jacobians(pose, lm_of[i])
            gz = np.linalg.inv(hf)
            gv = -gz @ hv
            n = p.shape[0]
            big = np.zeros((n + 2, n + 2))
            big[:n, :n] = p
            big[n:, n:] = gv @ p[:3, :3] @ gv.T + gz @ r @ gz.T
            big[n:, :n] = gv @ p[:3, :]
            big[:n, n:] = big[n:, :n].T
            p = big
            slot[i] = len(slot)
        out.append(p[:3, :3].copy())
        prior = pose
    return np.array(out)


def test_matches_numpy_recursion(paper_log):
    log = _ref.truncate_log(paper_log, 1200)
    b = bounds.pcrb(log)
    ref = _numpy_pcrb(log)
    assert b.shape == (1200, 3, 3)
    np.testing.assert_allclose(b, ref, rtol=1e-8, atol=1e-12)


def _straight_log(n=40, dt=0.5, speed=2.0, every=4, landmark_x=100.0):
    """Driving along x (heading 0, steer 0) towards a landmark straight ahead."""
    x = speed * dt * np.arange(1, n + 1)
    poses = np.column_stack([x, np.zeros(n), np.zeros(n)])
    controls = np.tile([speed, 0.0], (n, 1))
    steps = np.arange(every - 1, n, every)
    obs = np.column_stack([steps, landmark_x - x[steps], np.zeros(len(steps)), np.zeros(len(steps))])
    return lsoslam.Log(
        times=dt * np.arange(1, n + 1), dts=np.full(n, dt), true_poses=poses, controls=controls, true_controls=controls,
        observations=obs, landmarks=np.array([[landmark_x, 0.0]]), waypoints=np.zeros((0, 2)), start_pose=np.zeros(3),
        wheelbase=4.0, motion_noise=np.array([0.3, 0.02]), observation_noise=np.array([0.1, 0.01]), max_range=200.0,
    )


def test_linear_case_equals_kalman_filter():
    # Along x the problem is linear: x' = x + v dt + dt w, range = m_x - x + e, and it
    # decouples from (y, heading, m_y); the bound's x variance is the scalar Kalman filter's
    # on [x, m_x] (landmark initialised from its first range).
    log = _straight_log()
    b = bounds.pcrb(log)
    # White control noise: a control held for dt has variance sigma^2 * noise_dt / dt.
    qx = log.dts[0] ** 2 * log.motion_noise[0] ** 2 * log.noise_dt / log.dts[0]
    rr = log.observation_noise[0] ** 2
    p = np.zeros((1, 1))
    h = np.array([[-1.0, 1.0]])
    expected = []
    for k in range(len(log.dts)):
        p = p.copy()
        p[0, 0] += qx
        if k in set(log.observations[:, 0].astype(int)):
            if p.shape[0] == 1:
                p = np.array([[p[0, 0], p[0, 0]], [p[0, 0], p[0, 0] + rr]])
            else:
                s = h @ p @ h.T + rr
                kg = p @ h.T / s
                p = (np.eye(2) - kg @ h) @ p
        expected.append(p[0, 0])
    np.testing.assert_allclose(b[:, 0, 0], expected, rtol=1e-12)
    np.testing.assert_allclose(b[:, 0, 1:], 0.0, atol=1e-15)
    # The bound's x variance shrinks at each observation relative to dead reckoning.
    assert b[-1, 0, 0] < qx * len(log.dts)


def test_requires_truth(paper_log):
    with pytest.raises(ValueError, match="true_poses"):
        bounds.pcrb(dataclasses.replace(paper_log, true_poses=None, true_controls=None))
    with pytest.raises(ValueError):
        bounds.pcrb(dataclasses.replace(paper_log, landmarks=paper_log.landmarks[:3], landmark_ids=None))


def test_bound_below_filter_errors_and_positive_definite():
    logs = [lsoslam.Simulator(preset="paper", seed=s).run() for s in range(1, 6)]
    b = bounds.pcrb(logs[0])
    eig = np.linalg.eigvalsh(b[1:])
    assert (eig > 0).all()
    np.testing.assert_allclose(b, np.swapaxes(b, 1, 2), atol=1e-12)
    bound = bounds.pcrb_position_error(logs[0]).mean()
    ekf = [lsoslam.metrics.evaluate(log, EkfSlam().run(log))["rmse_position"] for log in logs]
    fs2 = [lsoslam.metrics.evaluate(log, lsoslam.FastSlam2(n_particles=100, seed=s).run(log))["rmse_position"] for s, log in enumerate(logs, 1)]
    assert bound < np.mean(ekf), (bound, ekf)
    assert bound < np.mean(fs2), (bound, fs2)


def test_pcrb_mean_error_is_the_expected_norm_of_the_bound_gaussian(monkeypatch):
    """Against closed forms (isotropic: sqrt(pi/2) sigma; one axis: sqrt(2/pi) sigma) and a
    Monte Carlo mean for an elongated, rotated covariance."""
    rot = np.array([[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]])
    cases = np.zeros((3, 3, 3))
    cases[0, :2, :2] = 4.0 * np.eye(2)
    cases[1, 0, 0] = 9.0
    cases[2, :2, :2] = rot @ np.diag([5.0, 0.2]) @ rot.T
    monkeypatch.setattr(bounds, "pcrb", lambda log, **kw: cases)
    got = bounds.pcrb_mean_error(None)
    assert got.shape == (3,)
    assert got[0] == pytest.approx(np.sqrt(np.pi / 2) * 2.0, rel=1e-12)
    assert got[1] == pytest.approx(np.sqrt(2 / np.pi) * 3.0, rel=1e-3)
    z = np.random.default_rng(3).standard_normal((400_000, 2)) @ np.linalg.cholesky(cases[2, :2, :2]).T
    assert got[2] == pytest.approx(np.linalg.norm(z, axis=1).mean(), rel=5e-3)


def test_pcrb_mean_error_lies_below_the_rms_bound_on_the_paper_preset():
    """The expected norm is at most the RMS (Jensen) and at least sqrt(2/pi) times it."""
    log = lsoslam.Simulator(preset="paper", seed=1).run()
    mean_err, rms = bounds.pcrb_mean_error(log), bounds.pcrb_position_error(log)
    assert np.all(mean_err <= rms + 1e-12)
    assert np.all(mean_err >= np.sqrt(2 / np.pi) * rms - 1e-12)
    assert 2.2 < mean_err.mean() < 2.45
