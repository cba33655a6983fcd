"""The batch smoother: its vectorised models, a problem with a known answer, the paper log."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lsoslam
from lsoslam import _core, kernels, metrics, smoother

import _ref

ACKERMANN_PARAMS = {"encoder_offset": 0.76, "sensor_offset": (3.78, 0.5)}


def _random_states(rng, n):
    poses = np.column_stack([rng.uniform(-50, 50, n), rng.uniform(-50, 50, n), rng.uniform(-4, 4, n)])
    controls = np.column_stack([rng.uniform(0.0, 5.0, n), rng.uniform(-0.6, 0.6, n)])
    dts = rng.uniform(0.01, 0.5, n)
    return poses, controls, dts


def test_vectorised_bicycle_matches_kernels():
    rng = np.random.default_rng(0)
    poses, controls, dts = _random_states(rng, 200)
    f = smoother.bicycle_predict(poses, controls, dts, 2.5)
    fx, fu = smoother.bicycle_jacobians(poses, controls, dts, 2.5)
    for k in range(len(poses)):
        want = kernels.bicycle_predict(poses[k], controls[k], dts[k], 2.5)
        np.testing.assert_allclose(f[k, :2], want[:2], rtol=0, atol=1e-12)
        assert abs(kernels.wrap_angle(f[k, 2] - want[2])) < 1e-12
        assert -np.pi <= f[k, 2] < np.pi
        gx, gu = kernels.bicycle_jacobians(poses[k], controls[k], dts[k], 2.5)
        np.testing.assert_allclose(fx[k], gx, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fu[k], gu, rtol=0, atol=1e-12)


def test_vectorised_range_bearing_matches_kernels():
    rng = np.random.default_rng(1)
    poses, _, _ = _random_states(rng, 200)
    landmarks = poses[:, :2] + rng.uniform(-30, 30, (200, 2))
    z = smoother.range_bearing(poses, landmarks)
    z2, hv, hf = smoother.range_bearing_jacobians(poses, landmarks)
    np.testing.assert_array_equal(z, z2)
    for k in range(len(poses)):
        want, wv, wf = kernels.range_bearing_jacobians(poses[k], landmarks[k])
        np.testing.assert_allclose(z[k], kernels.range_bearing(poses[k], landmarks[k]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(z[k], want, rtol=0, atol=1e-12)
        np.testing.assert_allclose(hv[k], wv, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(hf[k], wf, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("model,params", [("bicycle", {}), ("unicycle", {}), ("ackermann", ACKERMANN_PARAMS)])
def test_motion_covariance_is_constant_in_the_previous_pose_frame(model, params):
    # The smoother whitens the motion residual in the previous pose's frame with a constant
    # covariance: valid because each model's d f / d control rotates with the heading.
    rng = np.random.default_rng(2)
    poses, controls, dts = _random_states(rng, 20)
    for k in range(len(poses)):
        p, u, dt = poses[k], controls[k], float(dts[k])
        _, gu = _core.motion_jacobians(model, 2.5, params, p, u, dt)
        _, gu0 = _core.motion_jacobians(model, 2.5, params, np.zeros(3), u, dt)
        c, s = np.cos(p[2]), np.sin(p[2])
        rl = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        np.testing.assert_allclose(rl @ gu, gu0, rtol=1e-9, atol=1e-12)


def test_jacobian_matches_finite_differences(short_log):
    log = _ref.truncate_log(short_log, 120)
    prob = smoother._Problem(log, log.motion_noise, log.observation_noise)
    poses = log.true_poses + np.random.default_rng(3).normal(0.0, 0.05, (len(log), 3))
    x = np.concatenate([poses.ravel(), prob.initial_landmarks(poses).ravel()])
    _, jac = prob.residuals(*prob.split(x), jacobian=True)
    jac = jac.toarray()
    h = 1e-6
    num = np.empty_like(jac)
    for i in range(len(x)):
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        num[:, i] = (prob.residuals(*prob.split(xp)) - prob.residuals(*prob.split(xm))) / (2 * h)
    np.testing.assert_allclose(jac, num, rtol=0, atol=1e-6 * np.abs(jac).max())


def _straight_line_log():
    t, dt, speed = 60, 0.1, 2.0
    controls = np.tile([speed, 0.0], (t, 1))
    poses = np.column_stack([speed * dt * np.arange(1, t + 1), np.zeros(t), np.zeros(t)])
    landmark = np.array([6.0, 4.0])
    rows = []
    for k in range(0, t, 5):
        z = kernels.range_bearing(poses[k], landmark)
        rows.append([k, z[0], z[1], 7])
    return lsoslam.Log(
        times=dt * np.arange(1, t + 1),
        dts=np.full(t, dt),
        true_poses=poses,
        controls=controls,
        true_controls=controls,
        observations=np.array(rows),
        landmarks=landmark[None, :],
        waypoints=np.array([[0.0, 0.0], [20.0, 0.0]]),
        start_pose=np.zeros(3),
        wheelbase=4.0,
        motion_noise=[0.3, np.deg2rad(1.5)],
        observation_noise=[0.1, np.deg2rad(1.0)],
        max_range=30.0,
        landmark_ids=np.array([7]),
    )


def test_recovers_the_truth_of_consistent_noise_free_data():
    log = _straight_line_log()
    initial = log.true_poses + np.random.default_rng(4).normal(0.0, [0.3, 0.3, 0.05], (len(log), 3))
    res = smoother.smooth(log, initial=initial, max_iterations=50, tolerance=0.0)
    np.testing.assert_allclose(res.estimates, log.true_poses, rtol=0, atol=1e-6)
    np.testing.assert_allclose(res.landmarks, log.landmarks, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(res.landmark_ids, [7])
    assert res.stats["final_cost"] < 1e-12 < res.stats["initial_cost"]


@pytest.fixture(scope="module")
def paper_runs():
    runs = {}
    for seed in (1, 2, 3):
        log = lsoslam.Simulator(preset="paper", seed=seed).run()
        fs2 = lsoslam.FastSlam2(n_particles=100, seed=seed).run(log)
        runs[seed] = (log, fs2, smoother.smooth(log), smoother.smooth(log, initial=fs2.estimates))
    return runs


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_paper_log_beats_fastslam2(paper_runs, seed):
    log, fs2, res, _ = paper_runs[seed]
    ours, theirs = metrics.evaluate(log, res), metrics.evaluate(log, fs2)
    assert ours["mean_localization_error"] < theirs["mean_localization_error"]
    assert np.isnan(ours["nees_mean"])  # covariances are not computed
    assert ours["n_landmarks_mapped"] == ours["n_landmarks_matched"] == len(np.unique(log.observations[:, 3]))
    costs = np.array(res.stats["costs"])
    assert (np.diff(costs) <= 0).all()
    assert costs[0] == res.stats["initial_cost"] and costs[-1] == res.stats["final_cost"]
    assert res.stats["converged"] and res.stats["iterations"] <= 30


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_paper_log_same_optimum_from_dead_reckoning_and_fastslam2(paper_runs, seed):
    _, _, from_dr, from_fs2 = paper_runs[seed]
    a, b = from_dr.stats["final_cost"], from_fs2.stats["final_cost"]
    assert abs(a - b) <= 1e-3 * a
    assert (np.diff(from_fs2.stats["costs"]) <= 0).all()


def test_result_shapes(paper_runs):
    log, _, res, _ = paper_runs[1]
    t, n_l = len(log), len(res.landmark_ids)
    assert res.estimates.shape == (t, 3) and res.covariances.shape == (t, 3, 3)
    assert res.landmarks.shape == (n_l, 2) and res.landmark_covariances.shape == (n_l, 2, 2)
    assert res.landmark_ids.dtype == np.int64 and res.neff.shape == (0,)
    assert res.neff_steps.dtype == np.int64 and res.resampled.dtype == bool
    assert res.algorithm == "smoother" and res.n_particles == 1 and res.seed == 0 and res.elapsed > 0
    # First-seen order.
    ids = log.observations[:, 3].astype(np.int64)
    _, first = np.unique(ids, return_index=True)
    np.testing.assert_array_equal(res.landmark_ids, ids[np.sort(first)])
    assert (np.abs(res.estimates[:, 2]) <= np.pi).all()


def test_log_without_true_poses(short_log):
    log = dataclasses.replace(short_log, true_poses=None, true_controls=None)
    res = smoother.smooth(log)
    with_truth = smoother.smooth(short_log)
    np.testing.assert_array_equal(res.estimates, with_truth.estimates)
    assert np.isnan(metrics.evaluate(log, res)["mean_localization_error"])


def test_unicycle_falls_back_to_the_core(short_log):
    log = _ref.truncate_log(short_log, 400)
    v, g = log.controls.T
    turn = v * np.sin(g) / log.wheelbase
    uni = dataclasses.replace(log, motion_model="unicycle", controls=np.column_stack([v, turn]))
    res = smoother.smooth(uni)
    assert np.isfinite(res.estimates).all() and res.stats["final_cost"] < res.stats["initial_cost"]
    assert (np.diff(res.stats["costs"]) <= 0).all()


def test_validation(short_log):
    bad = dataclasses.replace(short_log)
    object.__setattr__(bad, "motion_model", "tricycle")
    with pytest.raises(ValueError, match="bicycle"):
        smoother.smooth(bad)
    with pytest.raises(ValueError, match="log"):
        smoother.smooth(short_log.controls)
    with pytest.raises(ValueError, match="initial"):
        smoother.smooth(short_log, initial=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="initial"):
        smoother.smooth(short_log, initial=np.full((len(short_log), 3), np.nan))
    with pytest.raises(ValueError, match="observation_noise"):
        smoother.smooth(short_log, observation_noise=[0.0, 0.1])
    with pytest.raises(ValueError, match="motion_noise"):
        smoother.smooth(short_log, motion_noise=[0.0, 0.0])
    with pytest.raises(ValueError, match="max_iterations"):
        smoother.smooth(short_log, max_iterations=-1)
