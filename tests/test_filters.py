"""The filters end to end: determinism, stepping versus run(), accuracy against the figures of
Bailey's code and the paper, metrics, simulator facts and output shapes."""

from __future__ import annotations

import numpy as np
import pytest

import lsoslam
from lsoslam import metrics

import _ref

FILTERS = [lsoslam.FastSlam2, lsoslam.FastSlam1]
RESULT_ARRAYS = (
    "estimates",
    "covariances",
    "neff",
    "neff_steps",
    "resampled",
    "landmarks",
    "landmark_covariances",
    "landmark_ids",
)


def assert_results_identical(a, b):
    for name in RESULT_ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype, name
        np.testing.assert_array_equal(x, y, err_msg=name)
    assert a.stats == b.stats


# -- determinism --------------------------------------------------------------------------------


@pytest.mark.parametrize("cls", FILTERS)
def test_same_seed_is_bit_identical_across_thread_counts(cls, short_log):
    """5000 particles is above the internal parallel thresholds (512 predict, 256 update) and
    spans 20 reduction chunks of 256."""
    one = cls(n_particles=5000, seed=17, n_threads=1)
    two = cls(n_particles=5000, seed=17, n_threads=2)
    r1, r2 = one.run(short_log), two.run(short_log)
    assert_results_identical(r1, r2)
    np.testing.assert_array_equal(one.particles, two.particles)
    np.testing.assert_array_equal(one.weights, two.weights)
    # Non-trivial: particles spread, the set was resampled at least once.
    assert r1.stats["resamples"] > 0
    assert np.ptp(one.particles[:, 0]) > 0
    # And again with the same filter object (run() resets first).
    assert_results_identical(r1, one.run(short_log))


@pytest.mark.parametrize("cls", FILTERS)
def test_different_seeds_differ(cls, short_log):
    a = cls(n_particles=100, seed=1).run(short_log)
    b = cls(n_particles=100, seed=2).run(short_log)
    assert not np.array_equal(a.estimates, b.estimates)
    assert np.isfinite(a.estimates).all() and np.isfinite(b.estimates).all()


@pytest.mark.parametrize("cls", FILTERS)
@pytest.mark.parametrize("n_particles", [100, 300, 1200])
def test_stepping_reproduces_run(cls, n_particles, medium_log):
    """reset(log) then predict/update step by step gives run(log) bit for bit (300 particles
    takes the parallel update path; 1200 the parallel prediction and five reduction chunks,
    where run() predicts FastSLAM 1.0's steps between updates in one go)."""
    log = medium_log
    slam = cls(n_particles=n_particles, seed=8)
    ref = slam.run(log)
    slam.reset(log)
    estimates, neff, neff_steps, resampled = [], [], [], []
    for k in range(len(log)):
        slam.predict(log.controls[k], log.dts[k])
        obs = log.observations_at(k)
        if len(obs):
            report = slam.update(obs)
            if report["neff"] is not None:
                neff.append(report["neff"])
                neff_steps.append(k)
                resampled.append(report["resampled"])
        estimates.append(slam.estimate)
    np.testing.assert_array_equal(np.array(estimates), ref.estimates)
    np.testing.assert_array_equal(np.array(neff), ref.neff)
    np.testing.assert_array_equal(np.array(neff_steps), ref.neff_steps)
    np.testing.assert_array_equal(np.array(resampled), ref.resampled)
    np.testing.assert_array_equal(slam.landmarks, ref.landmarks)
    np.testing.assert_array_equal(slam.landmark_ids, ref.landmark_ids)
    assert slam.stats["resamples"] == ref.stats["resamples"] > 0


def test_observations_at_matches_the_log(medium_log):
    log = medium_log
    rows = [log.observations_at(k) for k in range(len(log))]
    assert sum(len(r) for r in rows) == len(log.observations)
    stacked = np.vstack([np.column_stack([np.full(len(r), k), r]) for k, r in enumerate(rows) if len(r)])
    np.testing.assert_array_equal(stacked, log.observations)


def test_simulator_truth_is_seed_independent_but_noise_is_not():
    a = lsoslam.Simulator(seed=1).run()
    b = lsoslam.Simulator(seed=2).run()
    np.testing.assert_array_equal(a.true_poses, b.true_poses)
    np.testing.assert_array_equal(a.true_controls, b.true_controls)
    np.testing.assert_array_equal(a.landmarks, b.landmarks)
    assert not np.array_equal(a.controls, b.controls)
    # The same detections (ids and steps): only the measurement noise differs.
    np.testing.assert_array_equal(a.observations[:, [0, 3]], b.observations[:, [0, 3]])
    assert not np.array_equal(a.observations[:, 1:3], b.observations[:, 1:3])
    c = lsoslam.Simulator(seed=1).run()
    np.testing.assert_array_equal(a.controls, c.controls)
    np.testing.assert_array_equal(a.observations, c.observations)


# -- accuracy against the literature ---------------------------------------------------------------


def _errors(cls, preset, seeds, **sim):
    errs, neffs = [], []
    for s in seeds:
        log = lsoslam.Simulator(preset, seed=s, **sim).run()
        res = cls(n_particles=100, seed=s).run(log)
        assert np.isfinite(res.estimates).all(), f"non-finite estimate, seed {s}"
        assert np.isfinite(res.covariances).all(), f"non-finite covariance, seed {s}"
        m = metrics.evaluate(log, res)
        errs.append(m["mean_localization_error"])
        neffs.append(m["neff_mean"])
    return np.array(errs), np.array(neffs)


def test_fastslam2_accuracy_on_the_paper_preset():
    """Bailey's code: 2.05 m mean localisation error over 5 seeds (1.4 to 3.6 m per seed),
    mean Neff 81.8 of 100 particles."""
    errs, neffs = _errors(lsoslam.FastSlam2, "paper", range(1, 11))
    assert errs.mean() > 1.0 and errs.mean() < 5.0, errs
    assert (errs < 15.0).all(), errs
    assert 75.0 <= neffs.mean() <= 88.0, neffs


def test_fastslam2_accuracy_on_the_bailey_preset():
    """Bailey's configfile (steer noise 3 deg), one loop: 3.90 m in Bailey's code."""
    errs, _ = _errors(lsoslam.FastSlam2, "bailey", range(1, 11), loops=1)
    assert errs.mean() > 1.5 and errs.mean() < 7.0, errs


def test_fastslam1_is_finite_and_reasonable():
    errs, _ = _errors(lsoslam.FastSlam1, "paper", range(1, 11))
    assert errs.mean() < 10.0, errs


# -- metrics -----------------------------------------------------------------------------------------


def test_metrics_are_consistent(paper_log):
    log = paper_log
    res = lsoslam.FastSlam2(n_particles=50, seed=3).run(log)
    m = metrics.evaluate(log, res)
    for key in (
        "mean_localization_error",
        "localization_error_variance",
        "rmse_x",
        "rmse_y",
        "rmse_landmarks",
        "neff_mean",
    ):
        assert key in m and np.isfinite(m[key]), key
    err = metrics.position_errors(log, res)
    ref_err = np.sqrt(((res.estimates[:, :2] - log.true_poses[:, :2]) ** 2).sum(axis=1))
    np.testing.assert_allclose(err, ref_err, rtol=1e-12)
    assert m["mean_localization_error"] == pytest.approx(err.mean(), rel=1e-12)
    assert m["localization_error_variance"] == pytest.approx(err.var(), rel=1e-12)
    assert m["rmse_x"] ** 2 + m["rmse_y"] ** 2 == pytest.approx(m["rmse_position"] ** 2, rel=1e-12)
    assert m["rmse_x"] == pytest.approx(np.sqrt(np.mean((res.estimates[:, 0] - log.true_poses[:, 0]) ** 2)), rel=1e-12)
    assert m["neff_mean"] == pytest.approx(res.neff.mean(), rel=1e-12)
    assert m["max_localization_error"] == pytest.approx(err.max())
    assert m["final_localization_error"] == pytest.approx(err[-1])
    # Landmark RMSE matched by id, computed here from the truth.
    truth = {int(i): p for i, p in zip(log.landmark_ids, log.landmarks)}
    d = np.array([np.hypot(*(res.landmarks[k] - truth[int(i)])) for k, i in enumerate(res.landmark_ids)])
    assert m["rmse_landmarks"] == pytest.approx(np.sqrt(np.mean(d**2)), rel=1e-12)
    assert m["n_landmarks_mapped"] == len(np.unique(log.observations[:, 3]))
    heading_err = _ref.angle_diff(res.estimates[:, 2], log.true_poses[:, 2])
    assert m["rmse_heading"] == pytest.approx(np.sqrt(np.mean(heading_err**2)), rel=1e-9)


def test_metrics_reject_a_result_of_another_log(paper_log, short_log):
    res = lsoslam.FastSlam2(n_particles=10, seed=1).run(short_log)
    with pytest.raises(ValueError, match="steps"):
        metrics.evaluate(paper_log, res)


# -- simulator facts ---------------------------------------------------------------------------------


def test_one_loop_of_the_paper_preset(paper_log):
    log = paper_log
    assert len(log) == log.n_steps == 8779
    assert log.landmarks.shape == (35, 2)
    assert log.waypoints.shape == (17, 2)
    lm, wp = lsoslam.scenarios.webmap()
    np.testing.assert_array_equal(log.landmarks, lm)
    np.testing.assert_array_equal(log.waypoints, wp)
    # The vehicle ends within the waypoint tolerance of the last waypoint.
    assert np.hypot(*(log.true_poses[-1, :2] - wp[-1])) < 1.0


def test_bailey_preset_drives_two_loops():
    log = lsoslam.Simulator(preset="bailey", seed=1).run()
    assert len(log) == 17382
    np.testing.assert_allclose(log.motion_noise, [0.3, np.deg2rad(3.0)])


def test_observation_timing():
    """Bailey's accumulator: eight additions of 0.025 are 0.19999999999999998 < 0.2, so it
    observes every 9th step; "exact" observes every 8th."""
    acc = 0.0
    n = 0
    while acc < 8 * 0.025:
        acc += 0.025
        n += 1
    assert n == 9
    for timing, period in (("accumulated", 9), ("exact", 8)):
        log = lsoslam.Simulator(seed=1, **({} if timing == "accumulated" else {"observation_timing": timing})).run()
        steps = np.unique(log.observations[:, 0]).astype(int)
        assert ((steps + 1) % period == 0).all(), timing
        # not a coarser period: consecutive instants one period apart occur
        assert (np.diff(steps) == period).sum() > 0.5 * len(steps), timing


def test_observations_are_the_visible_landmarks(paper_log):
    """At each observation instant the sensor reports exactly the landmarks within 30 m and in
    front of the true pose (Bailey's get_observations), with the stated noise."""
    log = paper_log
    steps = np.arange(8, len(log), 9)
    rel = log.landmarks[None, :, :] - log.true_poses[steps, None, :2]
    heading = log.true_poses[steps, 2][:, None]
    rmax = log.max_range
    visible = (
        (np.abs(rel[..., 0]) < rmax)
        & (np.abs(rel[..., 1]) < rmax)
        & (rel[..., 0] * np.cos(heading) + rel[..., 1] * np.sin(heading) > 0)
        & ((rel**2).sum(axis=-1) < rmax**2)
    )
    observed = np.zeros_like(visible)
    row_of_step = {int(s): k for k, s in enumerate(steps)}
    for step, _, _, lid in log.observations:
        observed[row_of_step[int(step)], int(lid)] = True
    np.testing.assert_array_equal(observed, visible)
    # Measurement noise: residuals against the noise-free measurement from the true pose.
    res = []
    for step, r, b, lid in log.observations:
        z = _ref.range_bearing(log.true_poses[int(step)], log.landmarks[int(lid)])
        res.append([r - z[0], float(_ref.angle_diff(b, z[1]))])
    res = np.array(res)
    assert np.abs(res.mean(axis=0) / log.observation_noise).max() < 0.15
    np.testing.assert_allclose(res.std(axis=0), [0.1, np.deg2rad(1.0)], rtol=0.1)
    assert (np.abs(log.observations[:, 2]) < np.pi + 1e-12).all()


def test_true_poses_follow_the_bicycle_model(paper_log):
    log = paper_log
    pose = log.start_pose
    for k in range(len(log)):
        pose = _ref.bicycle_predict(pose, log.true_controls[k], log.dts[k], log.wheelbase)
        # numpy and Rust may round differently; re-anchor on the truth every step
        np.testing.assert_allclose(pose[:2], log.true_poses[k, :2], rtol=0, atol=1e-9)
        assert abs(float(_ref.angle_diff(pose[2], log.true_poses[k, 2]))) < 1e-12
        pose = log.true_poses[k]
    # Speed 3 m/s; steering within Bailey's limits (30 deg, 20 deg/s).
    np.testing.assert_array_equal(log.true_controls[:, 0], 3.0)
    assert np.abs(log.true_controls[:, 1]).max() <= np.deg2rad(30) + 1e-12
    rate = np.abs(np.diff(np.concatenate([[0.0], log.true_controls[:, 1]]))) / log.dts
    assert rate.max() <= np.deg2rad(20) + 1e-9


def test_control_noise_has_the_stated_deviation(paper_log):
    noise = paper_log.controls - paper_log.true_controls
    np.testing.assert_allclose(noise.std(axis=0), [0.3, np.deg2rad(1.5)], rtol=0.05)
    assert np.abs(noise.mean(axis=0) / paper_log.motion_noise).max() < 0.05
    # independent of each other
    assert abs(np.corrcoef(noise.T)[0, 1]) < 0.05


def test_log_fields_have_the_documented_shapes(paper_log):
    log = paper_log
    t = len(log)
    shapes = {
        "times": (t,),
        "dts": (t,),
        "true_poses": (t, 3),
        "controls": (t, 2),
        "true_controls": (t, 2),
        "landmarks": (35, 2),
        "waypoints": (17, 2),
        "start_pose": (3,),
        "motion_noise": (2,),
        "observation_noise": (2,),
        "landmark_ids": (35,),
    }
    for name, shape in shapes.items():
        assert getattr(log, name).shape == shape, name
    assert log.observations.ndim == 2 and log.observations.shape[1] == 4 and len(log.observations) > 0
    np.testing.assert_allclose(log.times, np.cumsum(log.dts), rtol=1e-12)
    np.testing.assert_array_equal(log.landmark_ids, np.arange(35))
    assert (np.diff(log.observations[:, 0]) >= 0).all()
    assert log.wheelbase == 4.0 and log.max_range == 30.0
    np.testing.assert_allclose(log.motion_noise, [0.3, np.deg2rad(1.5)])
    np.testing.assert_allclose(log.observation_noise, [0.1, np.deg2rad(1.0)])
    with pytest.raises(ValueError):
        log.controls[0, 0] = 1.0  # read-only


# -- result and state shapes -----------------------------------------------------------------------


@pytest.mark.parametrize("cls", FILTERS)
def test_run_result_shapes(cls, medium_log):
    log = medium_log
    n = 64
    slam = cls(n_particles=n, seed=4)
    res = slam.run(log)
    t = len(log)
    # Expected counts from the log itself: mapped ids, and updates that see a mapped id.
    seen, weighted_steps = set(), []
    for k in np.unique(log.observations[:, 0]).astype(int):
        ids = set(log.observations_at(k)[:, 2].astype(int))
        if ids & seen:
            weighted_steps.append(k)
        seen |= ids
    u, l_ = len(weighted_steps), len(seen)
    assert res.estimates.shape == (t, 3)
    assert res.covariances.shape == (t, 3, 3)
    assert res.neff.shape == res.neff_steps.shape == res.resampled.shape == (u,)
    np.testing.assert_array_equal(res.neff_steps, weighted_steps)
    assert res.resampled.dtype == bool
    assert res.landmarks.shape == (l_, 2)
    assert res.landmark_covariances.shape == (l_, 2, 2)
    assert res.landmark_ids.dtype == np.int64 and sorted(res.landmark_ids) == sorted(seen)
    # ids in the order first seen
    first_seen = list(dict.fromkeys(log.observations[:, 3].astype(int)))
    np.testing.assert_array_equal(res.landmark_ids, first_seen)
    assert len(res) == t
    assert res.algorithm == {"FastSlam2": "fastslam2", "FastSlam1": "fastslam1"}[cls.__name__]
    assert res.n_particles == n and res.seed == 4 and res.elapsed > 0
    assert set(res.stats) == {"resamples", "degenerate_resets", "skipped_ekf_steps"}
    assert res.stats["resamples"] == int(res.resampled.sum())
    assert ((res.neff >= 1.0 - 1e-9) & (res.neff <= n + 1e-9)).all()
    # Resampled exactly when Neff fell below the threshold (0.75 N by default).
    np.testing.assert_array_equal(res.resampled, res.neff < 0.75 * n)
    # Covariances symmetric positive semi-definite.
    np.testing.assert_allclose(res.covariances, np.swapaxes(res.covariances, 1, 2), rtol=0, atol=1e-15)
    assert np.linalg.eigvalsh(res.covariances).min() > -1e-12
    assert np.linalg.eigvalsh(res.landmark_covariances).min() > 0


@pytest.mark.parametrize("cls", FILTERS)
def test_filter_state_shapes_and_moments(cls, medium_log):
    n = 200
    slam = cls(n_particles=n, seed=6, neff_threshold=0.2)
    slam.run(medium_log)
    x, w = slam.particles, slam.weights
    assert slam.estimate.shape == (3,) and np.array_equal(slam.x, slam.estimate)
    assert x.shape == (n, 3) and w.shape == (n,) and slam.log_weights.shape == (n,)
    assert w.sum() == pytest.approx(1.0, abs=1e-12) and (w >= 0).all()
    assert slam.neff == pytest.approx(1.0 / np.sum(w**2), rel=1e-12)
    np.testing.assert_allclose(w, np.exp(slam.log_weights) / np.exp(slam.log_weights).sum(), rtol=1e-12)
    p = slam.P
    assert p.shape == (3, 3)
    np.testing.assert_array_equal(p, p.T)
    assert np.linalg.eigvalsh(p).min() >= -1e-12 * np.trace(p)
    # Estimate: weighted mean position, circular weighted mean heading.
    np.testing.assert_allclose(slam.estimate[:2], w @ x[:, :2], rtol=1e-12, atol=1e-12)
    heading = np.arctan2(w @ np.sin(x[:, 2]), w @ np.cos(x[:, 2]))
    assert abs(float(_ref.angle_diff(slam.estimate[2], heading))) < 1e-12
    # P = weighted spread about the estimate plus the particles' own predicted covariances
    # (those are zero for FastSLAM 1.0).
    d = x - slam.estimate
    d[:, 2] = _ref.wrap(d[:, 2])
    spread = (w[:, None] * d).T @ d
    if cls is lsoslam.FastSlam1:
        np.testing.assert_allclose(p, spread, rtol=1e-9, atol=1e-15)
    else:
        assert np.linalg.eigvalsh(p - spread).min() >= -1e-12 * np.trace(p)
    lm = slam.landmarks
    assert lm.shape == (len(slam.landmark_ids), 2)
    assert slam.landmark_covariances.shape == (len(lm), 2, 2)


def test_fresh_filter_state():
    slam = lsoslam.FastSlam2(n_particles=10, seed=0, start_pose=[1.0, 2.0, 0.5])
    np.testing.assert_array_equal(slam.particles, np.tile([1.0, 2.0, 0.5], (10, 1)))
    np.testing.assert_array_equal(slam.weights, np.full(10, 0.1))
    assert slam.neff == pytest.approx(10.0)
    assert slam.landmarks.shape == (0, 2) and slam.landmark_ids.shape == (0,)
    np.testing.assert_allclose(slam.estimate, [1.0, 2.0, 0.5], rtol=1e-15)
    np.testing.assert_allclose(slam.P, np.zeros((3, 3)), atol=1e-28)  # round-off of the mean only


@pytest.mark.parametrize("scheme", ["systematic", "stratified", "multinomial", "residual"])
def test_every_resampling_scheme_runs_a_full_log(scheme, paper_log):
    res = lsoslam.FastSlam2(n_particles=100, seed=2, resampling=scheme).run(paper_log)
    assert np.isfinite(res.estimates).all()
    assert res.stats["resamples"] > 0
    assert res.stats["degenerate_resets"] == 0
    assert metrics.evaluate(paper_log, res)["mean_localization_error"] < 10.0


def test_resampling_schemes_are_actually_different(short_log):
    runs = {s: lsoslam.FastSlam2(n_particles=100, seed=2, resampling=s).run(short_log).estimates for s in ("systematic", "stratified", "multinomial", "residual")}
    names = sorted(runs)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert not np.array_equal(runs[a], runs[b]), (a, b)


def test_never_resampling_with_threshold_zero(short_log):
    res = lsoslam.FastSlam2(n_particles=50, seed=1, neff_threshold=0.0).run(short_log)
    assert res.stats["resamples"] == 0 and not res.resampled.any()
    res = lsoslam.FastSlam2(n_particles=50, seed=1, neff_threshold=1.0).run(short_log)
    # Neff equals N only with exactly uniform weights, so with threshold 1 nearly every
    # weighted update resamples.
    assert res.resampled.mean() > 0.9
