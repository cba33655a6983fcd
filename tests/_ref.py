"""Independent numpy references for the tests: the models written out from the paper's
equations (14) and (15) and Probabilistic Robotics, sharing no code with lsoslam.

Nothing here imports lsoslam.
"""

from __future__ import annotations

import dataclasses

import numpy as np

TWO_PI = 2.0 * np.pi


def wrap(angle):
    """Wrap into [-pi, pi) with numpy's floored modulo."""
    return (np.asarray(angle, dtype=float) + np.pi) % TWO_PI - np.pi


def angle_diff(a, b):
    """Smallest signed difference ``a - b`` of two angles."""
    return wrap(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))


# -- motion model (paper eq. 14, Bailey's vehicle_model) ------------------------------------


def bicycle_predict(pose, control, dt, wheelbase):
    x, y, phi = (float(v) for v in pose)
    speed, steer = (float(v) for v in control)
    return np.array(
        [
            x + speed * dt * np.cos(phi + steer),
            y + speed * dt * np.sin(phi + steer),
            float(wrap(phi + speed * dt * np.sin(steer) / wheelbase)),
        ]
    )


def bicycle_jacobians(pose, control, dt, wheelbase):
    """Analytic d f / d pose (3, 3) and d f / d control (3, 2), derived by hand."""
    phi = float(pose[2])
    speed, steer = (float(v) for v in control)
    d = speed * dt
    s, c = np.sin(phi + steer), np.cos(phi + steer)
    gv = np.array([[1.0, 0.0, -d * s], [0.0, 1.0, d * c], [0.0, 0.0, 1.0]])
    gu = np.array(
        [
            [dt * c, -d * s],
            [dt * s, d * c],
            [dt * np.sin(steer) / wheelbase, d * np.cos(steer) / wheelbase],
        ]
    )
    return gv, gu


# -- range-bearing sensor (paper eq. 15) ----------------------------------------------------


def range_bearing(pose, landmark):
    dx = float(landmark[0]) - float(pose[0])
    dy = float(landmark[1]) - float(pose[1])
    return np.array([np.hypot(dx, dy), float(wrap(np.arctan2(dy, dx) - float(pose[2])))])


def h_landmark_jacobian(pose, landmark):
    """d [range, bearing] / d landmark (2, 2)."""
    dx = float(landmark[0]) - float(pose[0])
    dy = float(landmark[1]) - float(pose[1])
    q = dx * dx + dy * dy
    r = np.sqrt(q)
    return np.array([[dx / r, dy / r], [-dy / q, dx / q]])


def h_pose_jacobian(pose, landmark):
    """d [range, bearing] / d pose (2, 3)."""
    dx = float(landmark[0]) - float(pose[0])
    dy = float(landmark[1]) - float(pose[1])
    q = dx * dx + dy * dy
    r = np.sqrt(q)
    return np.array([[-dx / r, -dy / r, 0.0], [dy / q, -dx / q, -1.0]])


def bearing_residual(a, b):
    """``a - b`` for [range, bearing] vectors, bearing wrapped (for filterpy's ``residual``)."""
    y = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    y[1] = wrap(y[1])
    return y


# -- random inputs ---------------------------------------------------------------------------


def random_spd(rng, dim, scale=1.0, min_eig=1e-3):
    """A random symmetric positive definite matrix with eigenvalues in [min_eig, 1] * scale."""
    q, _ = np.linalg.qr(rng.normal(size=(dim, dim)))
    eig = rng.uniform(min_eig, 1.0, size=dim)
    return scale * (q * eig) @ q.T


# -- logs ------------------------------------------------------------------------------------


def truncate_log(log, n_steps):
    """The first ``n_steps`` steps of a log (observations made after them dropped)."""
    keep = log.observations[:, 0] < n_steps
    return dataclasses.replace(
        log,
        times=log.times[:n_steps],
        dts=log.dts[:n_steps],
        true_poses=log.true_poses[:n_steps],
        controls=log.controls[:n_steps],
        true_controls=log.true_controls[:n_steps],
        observations=log.observations[keep],
    )
