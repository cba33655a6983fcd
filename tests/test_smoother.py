"""The batch smoother: the batched core models it evaluates, a problem with a known answer, the paper log."""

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


MODELS = [("bicycle", {}), ("unicycle", {}), ("ackermann", ACKERMANN_PARAMS)]


@pytest.mark.parametrize("model,params", MODELS)
def test_batched_motion_is_the_single_step_kernel(model, params):
    rng = np.random.default_rng(0)
    poses, controls, dts = _random_states(rng, 200)
    f = kernels.motion_predict(model, poses, controls, dts, 2.5, params)
    fx, fu = kernels.motion_jacobians(model, poses, controls, dts, 2.5, params)
    assert f.shape == (200, 3) and fx.shape == (200, 3, 3) and fu.shape == (200, 3, 2)
    for k in range(len(poses)):
        # The same core function on the same numbers: bit for bit.
        np.testing.assert_array_equal(f[k], kernels.motion_predict(model, poses[k], controls[k], dts[k], 2.5, params))
        gx, gu = kernels.motion_jacobians(model, poses[k], controls[k], dts[k], 2.5, params)
        np.testing.assert_array_equal(fx[k], gx)
        np.testing.assert_array_equal(fu[k], gu)
    assert ((-np.pi <= f[:, 2]) & (f[:, 2] < np.pi)).all()


def test_batched_bicycle_is_equation_14():
    rng = np.random.default_rng(1)
    poses, controls, dts = _random_states(rng, 200)
    f = kernels.bicycle_predict(poses, controls, dts, 2.5)
    fx, fu = kernels.bicycle_jacobians(poses, controls, dts, 2.5)
    np.testing.assert_array_equal(f, kernels.motion_predict("bicycle", poses, controls, dts, 2.5))
    for k in range(len(poses)):
        want = _ref.bicycle_predict(poses[k], controls[k], dts[k], 2.5)
        np.testing.assert_allclose(f[k, :2], want[:2], rtol=0, atol=1e-12)
        assert abs(_ref.angle_diff(f[k, 2], want[2])) < 1e-12
        gx, gu = _ref.bicycle_jacobians(poses[k], controls[k], dts[k], 2.5)
        np.testing.assert_allclose(fx[k], gx, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fu[k], gu, rtol=0, atol=1e-12)


def _central(fn, x, h, angular=None):
    """d fn / d x column by column for a batch: perturbing column j of every row at once."""
    cols = []
    for j in range(x.shape[1]):
        xp, xm = x.copy(), x.copy()
        xp[:, j] += h
        xm[:, j] -= h
        d = fn(xp) - fn(xm)
        if angular is not None:
            d[:, angular] = kernels.wrap_angle(d[:, angular])
        cols.append(d / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("model,params", MODELS)
def test_batched_motion_jacobians_match_finite_differences(model, params):
    rng = np.random.default_rng(2)
    poses, controls, dts = _random_states(rng, 100)
    fx, fu = kernels.motion_jacobians(model, poses, controls, dts, 2.5, params)
    num_x = _central(lambda p: kernels.motion_predict(model, p, controls, dts, 2.5, params), poses, 1e-6, angular=2)
    num_u = _central(lambda u: kernels.motion_predict(model, poses, u, dts, 2.5, params), controls, 1e-6, angular=2)
    np.testing.assert_allclose(fx, num_x, rtol=0, atol=1e-7)
    np.testing.assert_allclose(fu, num_u, rtol=0, atol=1e-7)
    assert np.abs(fu).max() > 0.1  # the check is not vacuous


def test_batched_range_bearing_is_the_single_pair_kernel():
    rng = np.random.default_rng(3)
    poses, _, _ = _random_states(rng, 200)
    landmarks = poses[:, :2] + rng.uniform(-30, 30, (200, 2))
    z = kernels.range_bearing(poses, landmarks)
    z2, hv, hf = kernels.range_bearing_jacobians(poses, landmarks)
    assert z.shape == (200, 2) and hv.shape == (200, 2, 3) and hf.shape == (200, 2, 2)
    for k in range(len(poses)):
        np.testing.assert_array_equal(z[k], kernels.range_bearing(poses[k], landmarks[k]))
        want, wv, wf = kernels.range_bearing_jacobians(poses[k], landmarks[k])
        np.testing.assert_array_equal(z2[k], want)
        np.testing.assert_array_equal(hv[k], wv)
        np.testing.assert_array_equal(hf[k], wf)
        np.testing.assert_allclose(z[k], _ref.range_bearing(poses[k], landmarks[k]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(z, z2, rtol=0, atol=1e-12)
    num_v = _central(lambda p: kernels.range_bearing(p, landmarks), poses, 1e-6, angular=1)
    num_f = _central(lambda m: kernels.range_bearing(poses, m), landmarks, 1e-6, angular=1)
    np.testing.assert_allclose(hv, num_v, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(hf, num_f, rtol=1e-6, atol=1e-8)


def test_batched_kernels_validate_like_the_single_ones():
    rng = np.random.default_rng(4)
    poses, controls, dts = _random_states(rng, 5)
    np.testing.assert_array_equal(kernels.bicycle_predict(poses, controls, 0.1, 2.5), kernels.bicycle_predict(poses, controls, np.full(5, 0.1), 2.5))
    with pytest.raises(ValueError, match="control.*pose"):
        kernels.bicycle_predict(poses, controls[:4], dts, 2.5)
    with pytest.raises(ValueError, match="control.*pose"):
        kernels.bicycle_predict(poses, controls[0], dts, 2.5)
    with pytest.raises(ValueError, match="dt.*> 0.*index 3"):
        kernels.bicycle_predict(poses, controls, np.where(np.arange(5) == 3, 0.0, dts), 2.5)
    with pytest.raises(ValueError, match="dt"):
        kernels.bicycle_predict(poses, controls, dts[:4], 2.5)
    with pytest.raises(ValueError, match="pose"):
        kernels.bicycle_jacobians(np.full((5, 3), 2e6), controls, dts, 2.5)
    with pytest.raises(ValueError, match="control"):
        kernels.motion_predict("bicycle", poses, np.where(np.arange(5)[:, None] == 2, np.nan, controls), dts, 2.5)
    with pytest.raises(ValueError, match="landmark.*pose"):
        kernels.range_bearing(poses, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="motion_model"):
        kernels.motion_predict("tricycle", poses, controls, dts, 2.5)
    # The core's domain checks, row by row: a steer the car cannot make.
    steer = controls.copy()
    steer[2, 1] = 1.6
    with pytest.raises(ValueError, match="controls: row 2"):
        kernels.motion_predict("ackermann", poses, steer, dts, 2.5, ACKERMANN_PARAMS)
    with pytest.raises(ValueError, match="controls: expected 5 rows, one per pose, got 4"):
        _core.motion_predict_batch("bicycle", 2.5, None, poses, controls[:4], dts)
    with pytest.raises(ValueError, match="dts: expected 5 rows, one per pose, got 4"):
        _core.motion_jacobians_batch("bicycle", 2.5, None, poses, controls, dts[:4])
    with pytest.raises(ValueError, match="landmarks: expected 5 rows, one per pose, got 4"):
        _core.range_bearing_jacobians_batch(poses, np.zeros((4, 2)))


@pytest.mark.parametrize("model,params", MODELS)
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


@pytest.mark.parametrize("model,params", MODELS)
def test_jacobian_matches_finite_differences(short_log, model, params):
    log = dataclasses.replace(_ref.truncate_log(short_log, 120), motion_model=model, motion_params=params)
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


def _consistent_log(model="bicycle", params=None, control=(2.0, 0.0)):
    """Noise-free data that the log's own model explains exactly: the truth costs nothing."""
    t, dt = 60, 0.1
    controls = np.tile(control, (t, 1))
    poses = np.empty((t, 3))
    pose = np.zeros(3)
    for k in range(t):
        pose = kernels.motion_predict(model, pose, controls[k], dt, 4.0, params)
        poses[k] = pose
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
        motion_model=model,
        motion_params=params or {},
    )


@pytest.mark.parametrize(
    "model,params,control",
    [("bicycle", {}, (2.0, 0.0)), ("bicycle", {}, (2.0, 0.3)), ("unicycle", {}, (2.0, 0.4)), ("ackermann", ACKERMANN_PARAMS, (2.0, 0.3))],
)
# tolerance=0 runs every solve: at the exact optimum rounding keeps the cost from reaching 0.
@pytest.mark.filterwarnings("ignore:smoother. not converged:RuntimeWarning")
def test_recovers_the_truth_of_consistent_noise_free_data(model, params, control):
    log = _consistent_log(model, params, control)
    assert abs(log.true_poses[-1, 2]) > 0.1 or control[1] == 0.0  # a curved track where asked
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


def test_unicycle_log(short_log):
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


def test_a_run_that_does_not_converge_says_so(short_log):
    with pytest.warns(RuntimeWarning, match="not converged after 1 linear solves .*initial=result.estimates"):
        res = smoother.smooth(short_log, max_iterations=1, tolerance=0.0)
    assert not res.stats["converged"]
    # Started from a guess already, the remedy is more iterations only.
    with pytest.warns(RuntimeWarning, match=r"linear solves \(cost [^)]*\); raise max_iterations$"):
        smoother.smooth(short_log, initial=res.estimates, max_iterations=1, tolerance=0.0)
