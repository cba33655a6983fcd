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

__all__ = ["pcrb", "pcrb_position_error"]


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
