"""Odometry calibration: scale and lag fitted against the reference, and applied."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lsoslam
from lsoslam import _core
from lsoslam.calibration import OdometryFit, OdometryModel, after_window, apply_odometry_calibration, fit_odometry

SPEED_SCALE, TURN_SCALE, LAG = 0.9, 0.94, 0.23


def _unicycle_log(seed: int = 0, duration: float = 200.0, dt: float = 0.01) -> lsoslam.Log:
    """Commands that change every 0.5 s; the vehicle drives them scaled and LAG s late."""
    rng = np.random.default_rng(seed)
    n = int(round(duration / dt))
    times = dt * np.arange(1, n + 1)
    hold = int(round(0.5 / dt))
    v = np.repeat(rng.uniform(0.0, 0.4, n // hold + 1), hold)[:n]
    w = np.repeat(rng.uniform(-0.8, 0.8, n // hold + 1), hold)[:n]
    commands = np.column_stack([v, w])
    raw = lsoslam.Log(
        times=times, dts=np.full(n, dt), true_poses=np.zeros((n, 3)), controls=commands,
        true_controls=None, observations=np.zeros((0, 4)), landmarks=np.zeros((0, 2)),
        waypoints=np.zeros((0, 2)), start_pose=np.zeros(3), wheelbase=float("nan"),
        motion_noise=np.array([0.1, 0.1]), observation_noise=np.array([0.1, 0.1]),
        max_range=5.0, motion_model="unicycle",
    )
    truth = OdometryFit(SPEED_SCALE, TURN_SCALE, LAG, 0, 0, 0, 0, 0, 1.0, duration, "test")
    driven = apply_odometry_calibration(raw, truth).controls
    pose, poses = np.zeros(3), np.empty((n, 3))
    for k in range(n):
        pose = _core.motion_predict("unicycle", float("nan"), {}, pose, driven[k], dt)
        poses[k] = pose
    return dataclasses.replace(raw, true_poses=poses, true_controls=driven)


@pytest.fixture(scope="module")
def log() -> lsoslam.Log:
    return _unicycle_log()


def test_recovers_the_scales_and_lag_it_was_made_with(log):
    fit = fit_odometry(log, duration=120.0)
    assert fit.speed_scale == pytest.approx(SPEED_SCALE, abs=0.01)
    assert fit.turn_scale == pytest.approx(TURN_SCALE, abs=0.01)
    assert fit.lag == pytest.approx(LAG, abs=0.01)
    assert fit.residual_heading < 0.2 * fit.residual_heading_raw
    assert fit.residual_translation < fit.residual_translation_raw
    assert fit.reference == "true_poses" and 55 <= fit.n_windows <= 60
    assert all(isinstance(getattr(fit, f.name), (float, int, str)) for f in dataclasses.fields(fit))


def test_calibrated_dead_reckoning_follows_the_truth(log):
    fit = fit_odometry(log, duration=60.0)
    calibrated = apply_odometry_calibration(log, fit)
    late = after_window(log, 60.0)
    assert late.sum() == len(log) - 6000
    raw_err = np.hypot(*(log.dead_reckoning()[:, :2] - log.true_poses[:, :2]).T)[late].mean()
    cal_err = np.hypot(*(calibrated.dead_reckoning()[:, :2] - log.true_poses[:, :2]).T)[late].mean()
    assert cal_err < 0.1 * raw_err, (cal_err, raw_err)
    assert calibrated.metadata["odometry_calibration"]["lag"] == fit.lag
    np.testing.assert_array_equal(calibrated.true_poses, log.true_poses)


def test_a_sub_step_lag_mixes_neighbouring_commands():
    log = _unicycle_log(duration=5.0, dt=0.1)
    fit = OdometryFit(1.0, 2.0, 0.05, 0, 0, 0, 0, 0, 1.0, 1.0, "x")
    out = apply_odometry_calibration(log, fit).controls
    c = log.controls
    np.testing.assert_allclose(out[1:, 0], 0.5 * (c[1:, 0] + c[:-1, 0]))
    np.testing.assert_allclose(out[1:, 1], c[1:, 1] + c[:-1, 1])
    np.testing.assert_allclose(out[0], [c[0, 0], 2 * c[0, 1]])


def test_padding_of_the_reference_is_not_fitted(log):
    poses = log.true_poses.copy()
    poses[9000:] = poses[8999]  # ground truth that ends early, held constant by a reader
    padded = dataclasses.replace(log, true_poses=poses)
    fit = fit_odometry(padded, duration=200.0)
    assert fit.turn_scale == pytest.approx(TURN_SCALE, abs=0.01)
    assert fit.n_windows == 44


def test_a_position_reference_is_used_without_true_poses(log):
    keep = slice(None, None, 10)
    ref = {"name": "gps", "times": log.times[keep], "positions": log.true_poses[keep, :2]}
    fit = fit_odometry(dataclasses.replace(log, true_poses=None, reference=ref), duration=120.0)
    assert fit.reference == "gps"
    assert fit.speed_scale == pytest.approx(SPEED_SCALE, abs=0.03)
    assert fit.lag == pytest.approx(LAG, abs=0.05)


def test_refuses_what_it_cannot_fit(log):
    with pytest.raises(ValueError, match="unicycle"):
        fit_odometry(lsoslam.Simulator(seed=1).run())
    with pytest.raises(ValueError, match="true_poses or a reference"):
        fit_odometry(dataclasses.replace(log, true_poses=None))
    with pytest.raises(ValueError, match="at least 3 windows"):
        fit_odometry(log, duration=3.0)
    with pytest.raises(ValueError, match="duration"):
        fit_odometry(log, duration=-1.0)
    with pytest.raises(ValueError, match="fit"):
        apply_odometry_calibration(log, {"lag": 0.1})


def test_a_model_applies_as_the_fit_it_came_from(log):
    fit = fit_odometry(log, duration=60.0)
    model = fit.model
    assert (model.speed_scale, model.turn_scale, model.lag) == (fit.speed_scale, fit.turn_scale, fit.lag)
    assert "60 s" in model.source and "true_poses" in model.source
    np.testing.assert_array_equal(apply_odometry_calibration(log, model).controls, apply_odometry_calibration(log, fit).controls)
    out = apply_odometry_calibration(log, OdometryModel(0.5, 2.0, 0.0, "hand"))
    np.testing.assert_allclose(out.controls, np.asarray(log.controls) * [0.5, 2.0], rtol=1e-9, atol=1e-9)  # cumulative sums
    assert out.metadata["odometry_calibration"]["source"] == "hand"


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"speed_scale": 0.0}, "speed_scale: expected a number > 0"),
        ({"turn_scale": float("nan")}, "turn_scale: expected a finite number"),
        ({"turn_scale": -1.0}, "turn_scale: expected a number > 0"),
        ({"lag": 11.0}, "lag: expected a number <= 10"),
        ({"lag": "0.2"}, "lag: expected a real number"),
        ({"source": 3}, "source: expected a string"),
    ],
)
def test_a_model_out_of_range_is_refused(kwargs, match):
    args = {"speed_scale": 1.0, "turn_scale": 1.0, "lag": 0.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        OdometryModel(**args)
