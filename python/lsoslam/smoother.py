"""Batch smoothing: full SLAM over a whole log as one sparse nonlinear least-squares problem.

The filters estimate each pose from the data up to it; :func:`smooth` estimates every pose
and every landmark jointly from all the data, past and future (Gauss-Newton with
Levenberg-Marquardt damping on the sparse normal equations). It is the reference the
filters are measured against: the best any estimator can do with the log's data and models.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np

from . import _core
from ._validate import as_array, as_float, as_int, as_noise
from .kernels import wrap_angle
from .log import MOTION_MODELS, Log
from .result import RunResult

__all__ = ["smooth"]

# The regulariser of the motion covariance, as a fraction of the typical per-step variance.
REGULARIZER = 1e-3

_LAMBDA_INITIAL = 1e-6
_LAMBDA_MAX = 1e12


class _Motion:
    """The log's motion model over all T steps at once: the core's model, one call an array.

    It calls the batched kernels of ``_core`` (those behind :func:`lsoslam.kernels.motion_predict`)
    without the kernels' range checks: the controls and step lengths are the log's, and
    a pose of a trial step far out must cost a lot (and be rejected), not raise.
    """

    def __init__(self, log: Log) -> None:
        self.model = log.motion_model
        self.wheelbase = log.wheelbase
        self.params = dict(log.motion_params)
        self.controls = np.ascontiguousarray(log.controls, dtype=float)
        self.dts = np.ascontiguousarray(log.dts, dtype=float)

    def predict(self, poses: np.ndarray) -> np.ndarray:
        """``f (T, 3)``: step k applied at ``poses[k]``, heading wrapped."""
        return _core.motion_predict_batch(self.model, self.wheelbase, self.params, poses, self.controls, self.dts)

    def jacobians(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(d f/d pose (T, 3, 3), d f/d control (T, 3, 2))`` at ``poses``."""
        return _core.motion_jacobians_batch(self.model, self.wheelbase, self.params, poses, self.controls, self.dts)


# The filters' input limits (the core's): ranges, controls and step lengths within 1e6,
# bearings within 4 pi. A Log itself guarantees positive ranges and step lengths in (0, 1e6] s.
_MAX_MAGNITUDE = 1e6
_MAX_BEARING = 4.0 * np.pi


def _check_log(log: Log) -> None:
    """Refuses what the filters refuse, before any work: the smoother's motion and sensor
    models are the filters', and beyond these limits their Jacobians overflow."""
    obs = log.observations
    checks = (
        ("log.observations", obs[:, 1] > _MAX_MAGNITUDE, "a range <= 1e6 m", obs[:, 1]),
        ("log.observations", np.abs(obs[:, 2]) > _MAX_BEARING, "a bearing within +-4 pi rad", obs[:, 2]),
        ("log.controls", (np.abs(log.controls) > _MAX_MAGNITUDE).any(axis=1), "components within +-1e6", log.controls),
    )
    for name, bad, expected, values in checks:
        if bad.any():
            k = int(np.argmax(bad))
            got = values[k].tolist()
            raise ValueError(f"{name}: row {k}: expected {expected}, got {got!r}")


def _batched_inverse_cholesky(s: np.ndarray) -> np.ndarray:
    """``W`` with ``W' W = S^-1`` for each (3, 3) block: the inverse of the Cholesky factor."""
    return np.linalg.inv(np.linalg.cholesky(s))


class _Problem:
    def __init__(self, log: Log, motion_noise: np.ndarray, observation_noise: np.ndarray) -> None:
        self.t = t = len(log)
        self.start = np.asarray(log.start_pose, dtype=float)
        self.motion = _Motion(log)
        obs = np.asarray(log.observations, dtype=float)
        self.obs_step = obs[:, 0].astype(np.int64)
        self.z = obs[:, 1:3].copy()
        raw_ids = obs[:, 3].astype(np.int64)
        ids, first = np.unique(raw_ids, return_index=True)
        order = np.argsort(first, kind="stable")
        self.landmark_ids = ids[order]  # first-seen order
        self.first_obs = first[order]
        slot = np.empty(len(ids), dtype=np.int64)
        slot[order] = np.arange(len(ids))
        self.obs_landmark = slot[np.searchsorted(ids, raw_ids)]
        self.n_landmarks = len(ids)
        self.n_obs = len(obs)
        self.n_vars = 3 * t + 2 * self.n_landmarks

        # Motion covariance in the frame of the previous pose. The models are SE(2)
        # equivariant (rigid-body motion), so the xy rows of d f/d control rotate with the
        # heading and Rl(phi) Gu Q Gu' Rl(phi)' does not depend on the pose: evaluate Gu at
        # the identity pose. Rotation leaves eps * I unchanged, so whitening the rotated
        # residual by this constant covariance is exactly the global-frame factor with
        # covariance Gu Q Gu' + eps I, and the cost is a fixed function of the unknowns.
        _, gu = self.motion.jacobians(np.zeros((t, 3)))
        q = np.asarray(motion_noise, dtype=float) ** 2
        s = np.einsum("nik,k,njk->nij", gu, q, gu)
        typical = float(np.mean(np.trace(s, axis1=1, axis2=2))) / 3.0 if t else 0.0
        if not typical > 0.0:
            raise ValueError(f"motion_noise: expected a motion noise that makes the controls uncertain, got {list(motion_noise)}")
        self.eps = REGULARIZER * typical
        s = s + self.eps * np.eye(3)
        self.w_motion = _batched_inverse_cholesky(s)  # (T, 3, 3)
        self.w_obs = 1.0 / np.asarray(observation_noise, dtype=float)  # diagonal R^-1/2

        # Sparsity pattern of the whitened Jacobian: motion rows 3k..3k+2 (columns of pose k
        # and of pose k-1), then observation rows (columns of the pose and the landmark).
        k = np.arange(t)
        r3 = 3 * k[:, None, None] + np.arange(3)[None, :, None]
        c3 = 3 * k[:, None, None] + np.arange(3)[None, None, :]
        rows_a, cols_a = np.broadcast_to(r3, (t, 3, 3)), np.broadcast_to(c3, (t, 3, 3))
        rows_b, cols_b = rows_a[1:], cols_a[:-1]
        i = np.arange(self.n_obs)
        r2 = 3 * t + 2 * i[:, None, None] + np.arange(2)[None, :, None]
        cv = 3 * self.obs_step[:, None, None] + np.arange(3)[None, None, :]
        cf = 3 * t + 2 * self.obs_landmark[:, None, None] + np.arange(2)[None, None, :]
        rows_v, cols_v = np.broadcast_to(r2, (self.n_obs, 2, 3)), np.broadcast_to(cv, (self.n_obs, 2, 3))
        rows_f, cols_f = np.broadcast_to(r2, (self.n_obs, 2, 2)), np.broadcast_to(cf, (self.n_obs, 2, 2))
        self.rows = np.concatenate([a.ravel() for a in (rows_a, rows_b, rows_v, rows_f)])
        self.cols = np.concatenate([a.ravel() for a in (cols_a, cols_b, cols_v, cols_f)])
        self.n_rows = 3 * t + 2 * self.n_obs

    # residuals ------------------------------------------------------------------------

    def _previous(self, poses: np.ndarray) -> np.ndarray:
        return np.vstack([self.start[None, :], poses[:-1]])

    def residuals(self, poses: np.ndarray, landmarks: np.ndarray, jacobian: bool = False) -> Any:
        prev = self._previous(poses)
        d = poses - self.motion.predict(prev)
        d[:, 2] = wrap_angle(d[:, 2])
        c, s = np.cos(prev[:, 2]), np.sin(prev[:, 2])
        rl = np.zeros((self.t, 3, 3))  # blockdiag(Rot(-phi_prev), 1)
        rl[:, 0, 0] = rl[:, 1, 1] = c
        rl[:, 0, 1] = s
        rl[:, 1, 0] = -s
        rl[:, 2, 2] = 1.0
        e_motion = np.einsum("nij,njk,nk->ni", self.w_motion, rl, d)
        m = landmarks[self.obs_landmark]
        p = poses[self.obs_step]
        if jacobian:
            h, hv, hf = _core.range_bearing_jacobians_batch(p, m)
        else:
            h = _core.range_bearing_batch(p, m)
        dz = self.z - h
        dz[:, 1] = wrap_angle(dz[:, 1])
        e_obs = dz * self.w_obs
        r = np.concatenate([e_motion.ravel(), e_obs.ravel()])
        if not jacobian:
            return r
        a = np.einsum("nij,njk->nik", self.w_motion, rl)  # d e / d pose_k
        # d e / d pose_{k-1} = W (-Rl Fx + (dRl/dphi d) e_phi')
        drot = np.zeros((self.t, 3))
        drot[:, 0] = -s * d[:, 0] + c * d[:, 1]
        drot[:, 1] = -c * d[:, 0] - s * d[:, 1]
        fx, _ = self.motion.jacobians(prev)
        inner = -np.einsum("nij,njk->nik", rl, fx)
        inner[:, :, 2] += drot
        b = np.einsum("nij,njk->nik", self.w_motion, inner)[1:]
        jv = -hv * self.w_obs[None, :, None]
        jf = -hf * self.w_obs[None, :, None]
        data = np.concatenate([a.ravel(), b.ravel(), jv.ravel(), jf.ravel()])
        from scipy import sparse

        jac = sparse.csr_matrix((data, (self.rows, self.cols)), shape=(self.n_rows, self.n_vars))
        return r, jac

    def initial_landmarks(self, poses: np.ndarray) -> np.ndarray:
        """Each landmark from its first observation at ``poses``."""
        i = self.first_obs
        p = poses[self.obs_step[i]]
        rng, brg = self.z[i, 0], self.z[i, 1]
        ang = p[:, 2] + brg
        return np.stack([p[:, 0] + rng * np.cos(ang), p[:, 1] + rng * np.sin(ang)], axis=1)

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return x[: 3 * self.t].reshape(self.t, 3), x[3 * self.t :].reshape(self.n_landmarks, 2)


def smooth(
    log: Log,
    *,
    initial: Any = None,
    max_iterations: int = 30,
    tolerance: float = 1e-6,
    motion_noise: Any = None,
    observation_noise: Any = None,
) -> RunResult:
    """Full SLAM over a whole log: every pose and landmark from all the data at once.

    Minimises ``0.5 * sum |r|^2`` over the poses ``x_1..x_T`` (``x_0 = log.start_pose``
    fixed) and every observed landmark (known association by id), with whitened residuals

    * motion, one per step: ``x_k - f(x_{k-1}, u_k, dt_k)`` (heading wrapped) with covariance
      ``Gu Q Gu' + eps I``, ``Q = diag(motion_noise**2)``, ``Gu = d f / d u``;
    * observation, one per row of ``log.observations``: ``z - h(x_k, m_j)`` (bearing
      wrapped) with ``R = diag(observation_noise**2)``.

    The minimum is the smoothing (maximum a posteriori) estimate: the best any method can do
    with all the data, past and future, given the log's models, up to the regulariser ``eps``
    and the linearisation at the optimum. Filters only ever see the past, so on average they
    do worse; the smoother is the yardstick they are measured against.

    Parameters
    ----------
    log : Log
        Any log; it needs no pose ground truth.
    initial : array_like, shape (T, 3), optional
        Initial guess of the poses, e.g. a filter's ``estimates``. Default: dead reckoning
        (:meth:`Log.dead_reckoning`). Landmarks start from their first observation at these
        poses. On real logs, whose dead reckoning drifts by metres, start from a filter: from
        dead reckoning the solver stops in a local minimum (see docs/datasets.md, "The batch
        smoother on Dataset 7").
    max_iterations : int
        Most linear solves (accepted or rejected Levenberg-Marquardt steps). Default 30.
    tolerance : float
        Stop once an accepted step lowers the cost by less than this fraction. Default 1e-6.
    motion_noise : array_like, shape (2,), optional
        Control noise std. devs ``[speed (m/s), steer (rad)]``. Default: the log's.
    observation_noise : array_like, shape (2,), optional
        Sensor noise std. devs ``[range (m), bearing (rad)]`` (> 0). Default: the log's.

    Returns
    -------
    RunResult
        ``estimates`` (T, 3) the smoothed poses; ``landmarks`` (L, 2) and ``landmark_ids``
        (L,) in first-seen order; ``algorithm="smoother"``, ``n_particles=1``, ``seed=0``;
        ``neff``, ``neff_steps``, ``resampled`` empty. ``stats``: ``iterations`` (linear
        solves), ``initial_cost``, ``final_cost``, ``costs`` (the cost after each accepted
        step, starting with the initial one; non-increasing), ``converged``, ``eps``. A run that
        ends without converging also emits a ``RuntimeWarning`` that says so.

        ``covariances`` (T, 3, 3) and ``landmark_covariances`` (L, 2, 2) are **all zero,
        meaning "not computed"**: the marginals of a 26k-unknown problem need a selected
        inversion this module does not do. Zeros rather than NaN because
        :func:`lsoslam.metrics.pose_nees` rejects a singular covariance (NEES NaN) but
        ``numpy.linalg.eigvalsh`` raises on NaN; so ``metrics.evaluate`` works and reports
        NaN NEES.

    Raises
    ------
    ValueError
        On a bad argument, or a ``log.motion_model`` other than ``"bicycle"``,
        ``"unicycle"`` or ``"ackermann"``.

    Notes
    -----
    *The one approximation*: the motion covariance ``Gu Q Gu'`` has rank 2 (three pose
    components driven by two controls), so ``eps I`` with ``eps = 1e-3`` times the mean
    per-step variance (``trace / 3``, :data:`REGULARIZER`) is added before whitening; the
    motion factors then hold the displacement off the reachable directions stiffly rather
    than exactly. (With ``1e-6`` the penalty valley is so narrow and curved that
    Gauss-Newton crawls: not converged after 60 iterations on the paper log; ``1e-3``
    converges in about 10 and moves the optimum by centimetres.)
    (The motion residual is whitened in the frame of the previous pose, where the
    covariance is constant; rotation does not change ``eps I``, so this is the same cost.)

    Solver: Gauss-Newton on the sparse normal equations with Marquardt damping,
    ``(J'J + lambda diag(J'J)) dx = -J'r``, solved with SuperLU (COLAMD ordering); lambda
    is divided by 10 after an accepted step and multiplied by 10 after a rejected one;
    headings are wrapped after each step. The motion model (any of the log's) and the
    sensor are the core's, the ones the filters use, evaluated over all steps in one call
    (the batched forms of :func:`lsoslam.kernels.motion_predict` and
    :func:`lsoslam.kernels.range_bearing_jacobians`).
    """
    start_time = time.perf_counter()
    if not isinstance(log, Log):
        raise ValueError(f"log: expected an lsoslam.Log, got {type(log).__name__}")
    if log.motion_model not in MOTION_MODELS:
        raise ValueError(f"log.motion_model: the smoother supports {MOTION_MODELS}, got {log.motion_model!r}")
    max_iterations = as_int(max_iterations, "max_iterations", minimum=0)
    tolerance = as_float(tolerance, "tolerance", low=0.0)
    qn = np.asarray(log.motion_noise, dtype=float) if motion_noise is None else as_noise(motion_noise, "motion_noise", positive=False)
    rn = as_noise(log.observation_noise if observation_noise is None else observation_noise, "observation_noise", positive=True)
    t = len(log)
    if t == 0:
        raise ValueError("log: expected at least one control step")
    _check_log(log)
    if initial is None:
        poses = log.dead_reckoning()
    else:
        poses = as_array(initial, "initial", (t, 3)).copy()
    poses[:, 2] = wrap_angle(poses[:, 2])

    from scipy import sparse
    from scipy.sparse import linalg as splinalg

    prob = _Problem(log, qn, rn)
    x = np.concatenate([poses.ravel(), prob.initial_landmarks(poses).ravel()])
    heading = np.arange(t) * 3 + 2

    r, jac = prob.residuals(*prob.split(x), jacobian=True)
    cost = 0.5 * float(r @ r)
    costs = [cost]
    lam = _LAMBDA_INITIAL
    iterations = 0
    converged = False
    while iterations < max_iterations:
        h = (jac.T @ jac).tocsc()
        g = jac.T @ r
        diag = h.diagonal()
        diag = np.where(diag > 0, diag, 1.0)
        accepted = False
        while iterations < max_iterations:
            iterations += 1
            a = h + sparse.diags(lam * diag, format="csc")
            dx = splinalg.spsolve(a, -g, permc_spec="COLAMD")
            if not np.isfinite(dx).all():
                lam *= 10.0
                if lam > _LAMBDA_MAX:
                    break
                continue
            x_new = x + dx
            x_new[heading] = wrap_angle(x_new[heading])
            r_new = prob.residuals(*prob.split(x_new))
            cost_new = 0.5 * float(r_new @ r_new)
            if cost_new <= cost:
                accepted = True
                break
            lam *= 10.0
            if lam > _LAMBDA_MAX:
                break
        if not accepted:
            converged = lam > _LAMBDA_MAX  # no step lowers the cost: at a minimum
            break
        decrease = cost - cost_new
        x, cost = x_new, cost_new
        costs.append(cost)
        lam = max(lam / 10.0, 1e-12)
        if decrease <= tolerance * max(costs[-2], np.finfo(float).tiny) or cost == 0.0:
            converged = True
            break
        r, jac = prob.residuals(*prob.split(x), jacobian=True)

    if not converged:
        remedy = ("raise max_iterations" if initial is not None else
                  "raise max_iterations, or start from a filter's estimates (initial=result.estimates), which on "
                  "real logs also keeps the solver out of the local minima dead reckoning leads it to")
        warnings.warn(f"smoother: not converged after {iterations} linear solves (cost {cost:.4g}, from "
                      f"{costs[0]:.4g}); {remedy}", RuntimeWarning, stacklevel=2)
    poses, landmarks = prob.split(x)
    n_l = prob.n_landmarks
    elapsed = time.perf_counter() - start_time
    return RunResult(
        estimates=np.ascontiguousarray(poses),
        covariances=np.zeros((t, 3, 3)),
        neff=np.zeros(0),
        neff_steps=np.zeros(0, dtype=np.int64),
        resampled=np.zeros(0, dtype=bool),
        landmarks=np.ascontiguousarray(landmarks),
        landmark_covariances=np.zeros((n_l, 2, 2)),
        landmark_ids=prob.landmark_ids.astype(np.int64),
        algorithm="smoother",
        n_particles=1,
        seed=0,
        elapsed=elapsed,
        data_association="known",
        stats={
            "iterations": iterations,
            "initial_cost": costs[0],
            "final_cost": cost,
            "costs": costs,
            "converged": bool(converged),
            "eps": prob.eps,
        },
    )
