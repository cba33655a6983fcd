"""The single steps of the models and filters, for checking them one at a time and for
building your own filters. Each validates its arguments like the classes do.

Noise is given as standard deviations ``[range (m), bearing (rad)]``; poses are
``[x, y, heading]``. As in the filters, positions, controls, ranges and noise beyond 1e6 (and
covariances beyond 1e12) are rejected, and a measurement needs 0 < range and |bearing| <= 4 pi.

The motion and sensor models also take many rows at once (poses ``(T, 3)`` with controls
``(T, 2)`` and step lengths ``(T,)``, or poses ``(N, 3)`` with landmarks ``(N, 2)``) and return
the results stacked along a first axis: the same core functions, called in one loop in Rust.

Where a step is undefined, it raises ``ValueError`` rather than return NaN: a landmark closer
than 1e-6 m to the pose (the bearing and the Jacobians divide by the distance), a covariance
that is not symmetric positive semi-definite, a uniform outside [0, 1). The filters handle the
same situations themselves (they skip a degenerate EKF step and count it).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _core
from ._validate import as_array, as_choice, as_float, as_noise

__all__ = [
    "wrap_angle",
    "bicycle_predict",
    "bicycle_jacobians",
    "motion_predict",
    "motion_jacobians",
    "range_bearing",
    "range_bearing_jacobians",
    "landmark_update",
    "pose_proposal_update",
    "new_landmark",
    "resample",
]


# The magnitudes the filters accept (their validation): beyond them squares overflow.
_MAX = 1e6
_MAX_COV = 1e12
# The closest a landmark may be to the pose (m): the sensor model divides by the distance.
_MIN_DISTANCE = 1.0 / _MAX
# Relative round-off allowed in a covariance's symmetry and smallest eigenvalue.
_COV_TOLERANCE = 1e-9


def _bounded(value: Any, name: str, shape: tuple, limit: float = _MAX) -> np.ndarray:
    arr = as_array(value, name, shape)
    if (np.abs(arr) > limit).any():
        raise ValueError(f"{name}: expected values within +-{limit:g}, got {arr.tolist()}")
    return arr


def _covariance(value: Any, name: str, n: int) -> np.ndarray:
    """A bounded ``(n, n)`` covariance, symmetric and positive semi-definite up to round-off."""
    arr = _bounded(value, name, (n, n), _MAX_COV)
    scale = max(float(np.abs(arr).max()), 1e-300)  # below this, entries are round-off of zero
    if np.abs(arr - arr.T).max() > _COV_TOLERANCE * scale:
        raise ValueError(f"{name}: expected a symmetric matrix, got {arr.tolist()}")
    low = float(np.linalg.eigvalsh(0.5 * (arr + arr.T)).min())
    if low < -_COV_TOLERANCE * scale:
        raise ValueError(f"{name}: expected a positive semi-definite matrix, got smallest eigenvalue {low:.6g}")
    return arr


def _apart(poses: np.ndarray, landmarks: np.ndarray, name: str) -> None:
    """Every landmark at least ``_MIN_DISTANCE`` from its pose's position."""
    d = np.hypot(*(np.atleast_2d(landmarks) - np.atleast_2d(poses)[:, :2]).T)
    bad = np.flatnonzero(~(d >= _MIN_DISTANCE))
    if bad.size:
        where = f" at row {bad[0]}" if np.ndim(poses) == 2 else ""
        raise ValueError(
            f"{name}: expected a landmark at least {_MIN_DISTANCE:g} m from the pose, got distance {d[bad[0]]:.6g} m{where} "
            "(the range-bearing model is undefined at the pose)"
        )


def _finite(out: tuple, what: str) -> tuple:
    """``out`` when every array in it is finite; a step that overflowed is an error, not NaN."""
    if not all(np.isfinite(a).all() for a in out):
        raise ValueError(f"{what}: the step overflowed (non-finite result); the inputs are too far apart in scale")
    return out


def _measurement(z: Any) -> np.ndarray:
    """``[range, bearing]`` as the filters accept it: 0 < range <= 1e6 m, |bearing| <= 4 pi."""
    arr = as_array(z, "z", (2,))
    if not (0.0 < arr[0] <= _MAX) or abs(arr[1]) > 4 * np.pi:
        raise ValueError(f"z: expected a range in (0, 1e6] m and a bearing within +-4 pi rad, got {arr.tolist()}")
    return arr


def _noise(value: Any) -> np.ndarray:
    arr = as_noise(value, "observation_noise", positive=True)
    if (arr > _MAX).any():
        raise ValueError(f"observation_noise: expected standard deviations <= {_MAX:g}, got {arr.tolist()}")
    return arr


def wrap_angle(angle: Any) -> Any:
    """Wrap angles (scalar or any array) into [-pi, pi); the library's one wrap function."""
    arr = as_array(angle, "angle", (None,) * np.ndim(angle), finite=False)
    out = _core.wrap_angles(arr)
    return float(out) if np.ndim(angle) == 0 else out


def bicycle_predict(pose: Any, control: Any, dt: Any, wheelbase: float) -> np.ndarray:
    """Next pose of the bicycle model (paper eq. 14), heading wrapped.

    One step: ``pose`` (3,), ``control`` (2,) ``[speed, steer]``, ``dt`` > 0 -> (3,). Or T
    steps at once: ``pose`` (T, 3), ``control`` (T, 2), ``dt`` (T,) or one number -> (T, 3).
    """
    return motion_predict("bicycle", pose, control, dt, _wb(wheelbase))


def bicycle_jacobians(pose: Any, control: Any, dt: Any, wheelbase: float) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of :func:`bicycle_predict`: ``(d/d pose (3, 3), d/d control (3, 2))``, or
    ``((T, 3, 3), (T, 3, 2))`` for T steps."""
    return motion_jacobians("bicycle", pose, control, dt, _wb(wheelbase))


def motion_predict(model: str, pose: Any, control: Any, dt: Any, wheelbase: float, params: dict | None = None) -> np.ndarray:
    """Next pose under a named vehicle model, as the filters predict with ``Log.motion_model``.

    Parameters
    ----------
    model : str
        ``"bicycle"``, ``"unicycle"`` or ``"ackermann"`` (see :class:`lsoslam.Log`).
    pose, control, dt
        One step (``(3,)``, ``(2,)``, a number > 0) or T steps (``(T, 3)``, ``(T, 2)``,
        ``(T,)`` or one number).
    wheelbase : float
        The axle distance (m); unused by the unicycle.
    params : dict, optional
        The model's ``Log.motion_params`` (Ackermann offsets).

    Returns
    -------
    ndarray, shape (3,) or (T, 3)
        The next pose(s), headings wrapped into [-pi, pi).
    """
    poses, controls, dts, many = _motion_steps(pose, control, dt)
    if many:
        return _core.motion_predict_batch(model, wheelbase, params, poses, controls, dts)
    return _core.motion_predict(model, wheelbase, params, poses, controls, dts)


def motion_jacobians(model: str, pose: Any, control: Any, dt: Any, wheelbase: float, params: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of :func:`motion_predict`: ``(d/d pose (3, 3), d/d control (3, 2))``, or
    ``((T, 3, 3), (T, 3, 2))`` for T steps."""
    poses, controls, dts, many = _motion_steps(pose, control, dt)
    if many:
        return _core.motion_jacobians_batch(model, wheelbase, params, poses, controls, dts)
    return _core.motion_jacobians(model, wheelbase, params, poses, controls, dts)


def range_bearing(pose: Any, landmark: Any) -> np.ndarray:
    """Noise-free ``[range, bearing]`` of ``landmark`` from ``pose`` (paper eq. 15), bearing
    wrapped: (3,) and (2,) -> (2,), or N pairs (N, 3) and (N, 2) -> (N, 2)."""
    poses, landmarks, many = _sightings(pose, landmark)
    return _core.range_bearing_batch(poses, landmarks) if many else _core.range_bearing(poses, landmarks)


def range_bearing_jacobians(pose: Any, landmark: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(z (2,), dz/d pose (2, 3), dz/d landmark (2, 2))``, or ``((N, 2), (N, 2, 3),
    (N, 2, 2))`` for N pairs."""
    poses, landmarks, many = _sightings(pose, landmark)
    _apart(poses, landmarks, "landmark")
    return _core.range_bearing_jacobians_batch(poses, landmarks) if many else _core.range_bearing_jacobians(poses, landmarks)


def landmark_update(mean: Any, cov: Any, pose: Any, z: Any, observation_noise: Any) -> tuple[np.ndarray, ...]:
    """EKF update of one landmark from a measurement at a known pose (Joseph form).

    Returns ``(mean (2,), cov (2, 2), residual (2,), innovation_cov (2, 2))``. ``cov`` must be
    symmetric positive semi-definite and ``mean`` at least 1e-6 m from the pose.
    """
    mean, pose = _bounded(mean, "mean", (2,)), _bounded(pose, "pose", (3,))
    cov = _covariance(cov, "cov", 2)
    _apart(pose, mean, "mean")
    out = _core.landmark_update(mean, cov, pose, _measurement(z), _noise(observation_noise))
    return _finite(out, "landmark_update")


def pose_proposal_update(pose: Any, pose_cov: Any, landmark_mean: Any, landmark_cov: Any, z: Any, observation_noise: Any) -> tuple[np.ndarray, np.ndarray]:
    """One FastSLAM 2.0 proposal step: EKF update of the pose by one mapped landmark with
    measurement covariance ``Hf Pf Hf' + R``. Returns ``(pose (3,), pose_cov (3, 3))``. Both
    covariances must be symmetric positive semi-definite and the landmark at least 1e-6 m
    from the pose."""
    pose, landmark_mean = _bounded(pose, "pose", (3,)), _bounded(landmark_mean, "landmark_mean", (2,))
    pose_cov = _covariance(pose_cov, "pose_cov", 3)
    landmark_cov = _covariance(landmark_cov, "landmark_cov", 2)
    _apart(pose, landmark_mean, "landmark_mean")
    out = _core.pose_proposal_update(pose, pose_cov, landmark_mean, landmark_cov, _measurement(z), _noise(observation_noise))
    return _finite(out, "pose_proposal_update")


def new_landmark(pose: Any, z: Any, observation_noise: Any) -> tuple[np.ndarray, np.ndarray]:
    """A new landmark from a measurement: ``(mean (2,), cov (2, 2))`` with
    ``cov = G R G'``, ``G = Hf^-1`` (Probabilistic Robotics Table 13.2)."""
    return _core.new_landmark(_bounded(pose, "pose", (3,)), _measurement(z), _noise(observation_noise))


def resample(weights: Any, scheme: str, uniforms: Any) -> np.ndarray:
    """Resampled indices for normalised ``weights`` using the given U(0, 1) draws, consumed
    as ``filterpy.monte_carlo`` does (systematic: 1; stratified, multinomial: N; residual:
    the N - sum(floor(N w)) residual draws), each in [0, 1)."""
    scheme = as_choice(scheme, "scheme", ("systematic", "stratified", "multinomial", "residual"))
    w = as_array(weights, "weights", (None,))
    if (w < 0).any() or not np.isclose(w.sum(), 1.0, rtol=1e-9, atol=1e-12):
        raise ValueError(f"weights: expected non-negative weights summing to 1, got sum {w.sum()}")
    u = as_array(uniforms, "uniforms", (None,))
    bad = np.flatnonzero(~((u >= 0.0) & (u < 1.0)))
    if bad.size:
        raise ValueError(f"uniforms: expected draws in [0, 1), got {u[bad[0]]} at index {bad[0]}")
    return _core.resample(w, scheme, u)


def _dt(dt: float) -> float:
    return as_float(dt, "dt", low=0.0, low_open=True)


def _wb(wheelbase: float) -> float:
    return as_float(wheelbase, "wheelbase", low=0.0, low_open=True)


def _motion_steps(pose: Any, control: Any, dt: Any) -> tuple[np.ndarray, np.ndarray, Any, bool]:
    """``(pose, control, dt, False)`` for one step; ``(poses, controls, dts, True)`` for T
    steps (a pose of shape (T, 3)), a single ``dt`` repeated."""
    if np.ndim(pose) != 2:
        return _bounded(pose, "pose", (3,)), _bounded(control, "control", (2,)), _dt(dt), False
    poses = _bounded(pose, "pose", (None, 3))
    t = len(poses)
    controls = _matching(control, "control", poses)
    if np.ndim(dt) == 0:
        return poses, controls, np.full(t, _dt(dt)), True
    dts = as_array(dt, "dt", (t,))
    bad = np.flatnonzero(~(dts > 0.0))
    if bad.size:
        raise ValueError(f"dt: expected step lengths > 0, got {dts[bad[0]]} at index {bad[0]}")
    return poses, controls, dts, True


def _sightings(pose: Any, landmark: Any) -> tuple[np.ndarray, np.ndarray, bool]:
    """``(pose, landmark, False)`` for one pair, ``(poses, landmarks, True)`` for N."""
    if np.ndim(pose) != 2:
        return _bounded(pose, "pose", (3,)), _bounded(landmark, "landmark", (2,)), False
    poses = _bounded(pose, "pose", (None, 3))
    return poses, _matching(landmark, "landmark", poses), True


def _matching(value: Any, name: str, poses: np.ndarray) -> np.ndarray:
    """``value`` as ``(T, 2)``, one row per row of the ``(T, 3)`` poses."""
    try:
        return _bounded(value, name, (len(poses), 2))
    except ValueError as exc:
        raise ValueError(f"{exc} (pose has shape {poses.shape}: a batch takes one {name} row per pose row)") from None
