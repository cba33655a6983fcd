"""The single steps of the models and filters, for checking them one at a time and for
building your own filters. Each validates its arguments like the classes do.

Noise is given as standard deviations ``[range (m), bearing (rad)]``; poses are
``[x, y, heading]``. As in the filters, positions, controls, ranges and noise beyond 1e6 (and
covariances beyond 1e12) are rejected, and a measurement needs 0 < range and |bearing| <= 4 pi.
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


def _bounded(value: Any, name: str, shape: tuple, limit: float = _MAX) -> np.ndarray:
    arr = as_array(value, name, shape)
    if (np.abs(arr) > limit).any():
        raise ValueError(f"{name}: expected values within +-{limit:g}, got {arr.tolist()}")
    return arr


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


def bicycle_predict(pose: Any, control: Any, dt: float, wheelbase: float) -> np.ndarray:
    """Next pose of the bicycle model (paper eq. 14)."""
    return _core.bicycle_predict(_bounded(pose, "pose", (3,)), _bounded(control, "control", (2,)), _dt(dt), _wb(wheelbase))


def bicycle_jacobians(pose: Any, control: Any, dt: float, wheelbase: float) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of :func:`bicycle_predict`: ``(d/d pose (3, 3), d/d control (3, 2))``."""
    return _core.bicycle_jacobians(_bounded(pose, "pose", (3,)), _bounded(control, "control", (2,)), _dt(dt), _wb(wheelbase))


def range_bearing(pose: Any, landmark: Any) -> np.ndarray:
    """Noise-free ``[range, bearing]`` of ``landmark`` from ``pose`` (paper eq. 15)."""
    return _core.range_bearing(_bounded(pose, "pose", (3,)), _bounded(landmark, "landmark", (2,)))


def range_bearing_jacobians(pose: Any, landmark: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(z (2,), dz/d pose (2, 3), dz/d landmark (2, 2))``."""
    return _core.range_bearing_jacobians(_bounded(pose, "pose", (3,)), _bounded(landmark, "landmark", (2,)))


def landmark_update(mean: Any, cov: Any, pose: Any, z: Any, observation_noise: Any) -> tuple[np.ndarray, ...]:
    """EKF update of one landmark from a measurement at a known pose (Joseph form).

    Returns ``(mean (2,), cov (2, 2), residual (2,), innovation_cov (2, 2))``.
    """
    return _core.landmark_update(
        _bounded(mean, "mean", (2,)),
        _bounded(cov, "cov", (2, 2), _MAX_COV),
        _bounded(pose, "pose", (3,)),
        _measurement(z),
        _noise(observation_noise),
    )


def pose_proposal_update(pose: Any, pose_cov: Any, landmark_mean: Any, landmark_cov: Any, z: Any, observation_noise: Any) -> tuple[np.ndarray, np.ndarray]:
    """One FastSLAM 2.0 proposal step: EKF update of the pose by one mapped landmark with
    measurement covariance ``Hf Pf Hf' + R``. Returns ``(pose (3,), pose_cov (3, 3))``."""
    return _core.pose_proposal_update(
        _bounded(pose, "pose", (3,)),
        _bounded(pose_cov, "pose_cov", (3, 3), _MAX_COV),
        _bounded(landmark_mean, "landmark_mean", (2,)),
        _bounded(landmark_cov, "landmark_cov", (2, 2), _MAX_COV),
        _measurement(z),
        _noise(observation_noise),
    )


def new_landmark(pose: Any, z: Any, observation_noise: Any) -> tuple[np.ndarray, np.ndarray]:
    """A new landmark from a measurement: ``(mean (2,), cov (2, 2))`` with
    ``cov = G R G'``, ``G = Hf^-1`` (Probabilistic Robotics Table 13.2)."""
    return _core.new_landmark(_bounded(pose, "pose", (3,)), _measurement(z), _noise(observation_noise))


def resample(weights: Any, scheme: str, uniforms: Any) -> np.ndarray:
    """Resampled indices for normalised ``weights`` using the given U(0, 1) draws, consumed
    as ``filterpy.monte_carlo`` does (systematic: 1; stratified, multinomial: N; residual:
    the N - sum(floor(N w)) residual draws)."""
    scheme = as_choice(scheme, "scheme", ("systematic", "stratified", "multinomial", "residual"))
    w = as_array(weights, "weights", (None,))
    if (w < 0).any() or not np.isclose(w.sum(), 1.0, rtol=1e-9, atol=1e-12):
        raise ValueError(f"weights: expected non-negative weights summing to 1, got sum {w.sum()}")
    return _core.resample(w, scheme, as_array(uniforms, "uniforms", (None,)))


def _dt(dt: float) -> float:
    return as_float(dt, "dt", low=0.0, low_open=True)


def _wb(wheelbase: float) -> float:
    return as_float(wheelbase, "wheelbase", low=0.0, low_open=True)
