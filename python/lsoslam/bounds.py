"""The posterior Cramér-Rao bound (PCRB) of the pose for landmark SLAM.

Tichavský, Muravchik and Nehorai (1998), "Posterior Cramér-Rao bounds for discrete-time
nonlinear filtering", IEEE Trans. Signal Processing 46(5). For additive Gaussian noise and a
deterministic true trajectory the filtering information matrix obeys
``J_{k+1} = (F J_k^-1 F' + Q)^-1 + H' R^-1 H`` with every Jacobian at the true state; for
the joint pose + static map state with known association this is the EKF-SLAM covariance
recursion evaluated at the truth, with no state update. The start pose is known exactly; a
landmark enters at its first observation with the augmentation covariance at the truth (the
limit of an uninformative prior).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _core
from ._validate import as_noise
from .log import Log

__all__ = ["pcrb", "pcrb_mean_error", "pcrb_position_error"]


def pcrb(log: Log, *, motion_noise: Any = None, observation_noise: Any = None) -> np.ndarray:
    """The PCRB of the pose after every control step, shape (T, 3, 3).

    Needs ``log.true_poses``, ``log.true_controls`` and the true landmarks of every observed
    id (``ValueError`` otherwise). Noise defaults to the log's (with its ``noise_dt``).
    Observations count at the end of their step (``observation_times`` are not used).
    """
    if not isinstance(log, Log):
        raise ValueError(f"log: expected an lsoslam.Log, got {type(log).__name__}")
    if log.true_poses is None or log.true_controls is None:
        raise ValueError("log: the PCRB needs true_poses and true_controls (this log has none)")
    q = log.motion_noise if motion_noise is None else as_noise(motion_noise, "motion_noise", positive=False)
    r = log.observation_noise if observation_noise is None else as_noise(observation_noise, "observation_noise", positive=True)
    return _core.pcrb(
        log.motion_model,
        float(log.wheelbase),
        dict(log.motion_params),
        [float(v) for v in log.start_pose],
        log.true_poses,
        log.true_controls,
        log.dts,
        log.observations,
        np.asarray(log.landmark_ids, dtype=np.int64),
        log.landmarks,
        [float(v) for v in q],
        [float(v) for v in r],
        float(log.noise_dt),
    )


def pcrb_position_error(log: Log, **kwargs: Any) -> np.ndarray:
    """``sqrt(trace)`` of the position block of :func:`pcrb`, shape (T,): the bound on the
    RMS position error of any unbiased estimator at each step."""
    b = pcrb(log, **kwargs)
    return np.sqrt(np.clip(b[:, 0, 0] + b[:, 1, 1], 0.0, None))


def pcrb_mean_error(log: Log, **kwargs: Any) -> np.ndarray:
    """Expected position error norm of an estimator whose errors are Gaussian with the
    covariance of :func:`pcrb`, shape (T,) (m): what "mean localization error" would be for an
    efficient unbiased filter, step by step.

    For a position error ``e ~ N(0, C)`` with eigenvalues ``l1, l2`` of ``C``,
    ``E|e| = sqrt(pi / 2) * mean over theta of sqrt(l1 cos^2 theta + l2 sin^2 theta)``
    (``|e|`` is a Rayleigh radius times the ellipse's radius in a uniform direction); the mean
    over the direction is taken on 64 equally spaced angles: a relative error of 5e-9 for an
    ellipse of axis ratio 5, 4e-4 for a degenerate one (``l2 = 0``). It is the floor to compare
    a causal filter's mean error with, for Gaussian errors; a smoother, which uses later
    measurements too, can go below it.
    """
    b = pcrb(log, **kwargs)
    eig = np.clip(np.linalg.eigvalsh(b[:, :2, :2]), 0.0, None)
    theta = (np.arange(_DIRECTIONS) + 0.5) * (2.0 * np.pi / _DIRECTIONS)
    radius = np.sqrt(eig[:, :1] * np.cos(theta) ** 2 + eig[:, 1:] * np.sin(theta) ** 2)
    return np.sqrt(np.pi / 2.0) * radius.mean(axis=1)


# Directions of the quadrature in pcrb_mean_error: more than a smooth periodic integrand
# of a 2x2 covariance needs (the error falls geometrically with the count).
_DIRECTIONS = 64
