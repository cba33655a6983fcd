"""Error metrics of a run against its ground truth (the paper's Tables 2-4).

Pose errors are computed only at the steps where the log has a pose reference
(``Log.truth_valid``; every step when it is None): a reader may fill ``true_poses`` beyond
the end of a ground-truth recording, and those steps are not scored. Per-step arrays are
NaN there; summaries report ``coverage``, the fraction of steps with a reference, and
``coverage_time``, the fraction of the run's time (sum of ``dts``) they cover.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from . import _core
from ._core import wrap_angles
from .log import Log
from .result import RunResult


# Largest distance (m) at which an estimated landmark of an "ml" map counts as a true one.
MATCH_DISTANCE = 5.0

# Two-sided 95% interval of chi-square with 3 degrees of freedom (scipy.stats.chi2.ppf at
# 0.025 and 0.975), the band a consistent filter's pose NEES falls in 95% of the time.
NEES_BAND_3DOF = (0.2158, 9.3484)


@functools.lru_cache(maxsize=16)
def nees_band(dof: int = 3) -> tuple[float, float]:
    """Two-sided 95% interval of chi-square(``dof``): scipy's if importable, else the 3-dof constants.

    Cached: ``evaluate`` asks for it on every run, and scipy's ``ppf`` costs more than the
    rest of the NEES summary."""
    try:
        from scipy.stats import chi2
    except ImportError:
        if dof != 3:
            raise ValueError("nees_band: without scipy only dof=3 is known") from None
        return NEES_BAND_3DOF
    return float(chi2.ppf(0.025, dof)), float(chi2.ppf(0.975, dof))


def truth_mask(log: Log) -> np.ndarray:
    """The steps with a pose reference, boolean shape (T,): ``log.truth_valid``, or every
    step when it is None.

    Raises
    ------
    ValueError
        If the log has no ``true_poses``.
    """
    if log.true_poses is None:
        raise ValueError("log.true_poses: this log has no pose ground truth")
    return np.ones(len(log), dtype=bool) if log.truth_valid is None else np.asarray(log.truth_valid, dtype=bool)


def coverage(log: Log) -> dict:
    """How much of the run has a pose reference.

    Returns
    -------
    dict
        ``coverage``: fraction of control steps with a reference; ``coverage_time``:
        fraction of the run's time (``sum(dts)``) in those steps; ``steps``: their number.

    Raises
    ------
    ValueError
        If the log has no ``true_poses``, or no step has a reference (nothing to score).
    """
    mask = _valid_steps(log)
    return {"coverage": float(mask.mean()), "coverage_time": float(log.dts[mask].sum() / log.dts.sum()),
            "steps": int(mask.sum())}


def reference_poses(log: Log) -> np.ndarray | None:
    """``log.true_poses`` with NaN rows where there is no reference (for plots: a line
    breaks there), or None without true poses."""
    if log.true_poses is None:
        return None
    poses = np.array(log.true_poses, dtype=float)
    poses[~truth_mask(log)] = np.nan
    return poses


def position_errors(log: Log, result: RunResult) -> np.ndarray:
    """Euclidean position error after each control step (paper eq. 16), shape (T,); NaN at
    steps without a pose reference (``log.truth_valid``)."""
    mask = _check(log, result)
    err = np.full(len(log), np.nan)
    err[mask] = np.hypot(*(result.estimates[mask, :2] - log.true_poses[mask, :2]).T)
    return err


def match_landmarks(estimated: np.ndarray, truth: np.ndarray, max_distance: float = MATCH_DISTANCE) -> list[tuple[int, int]]:
    """One-to-one matching of estimated to true landmarks, nearest pairs first (greedy),
    pairs farther than ``max_distance`` left unmatched. Returns ``(estimated row, true
    row)`` pairs."""
    est = np.asarray(estimated, dtype=float).reshape(-1, 2)
    tru = np.asarray(truth, dtype=float).reshape(-1, 2)
    if not len(est) or not len(tru):
        return []
    d = np.hypot(est[:, None, 0] - tru[None, :, 0], est[:, None, 1] - tru[None, :, 1])
    pairs, used_e, used_t = [], set(), set()
    for flat in np.argsort(d, axis=None, kind="stable"):
        i, j = divmod(int(flat), len(tru))
        if d[i, j] > max_distance:
            break
        if i not in used_e and j not in used_t:
            pairs.append((i, j))
            used_e.add(i)
            used_t.add(j)
    return pairs


def landmark_errors(log: Log, result: RunResult) -> tuple[np.ndarray, np.ndarray]:
    """Distance of each mapped landmark from the truth.

    With known association landmarks are matched by id; with ``"ml"`` (whose map carries
    its own numbering) by :func:`match_landmarks`. Returns ``(ids (L,), errors (L,))``: the
    log's ids of the matched landmarks and their errors.
    """
    if result.data_association == "ml":
        pairs = match_landmarks(result.landmarks, log.landmarks)
        ids = np.array([log.landmark_ids[j] for _, j in pairs], dtype=np.int64)
        errors = np.array([np.hypot(*(result.landmarks[i] - log.landmarks[j])) for i, j in pairs])
        return ids, errors
    row_of = {int(i): k for k, i in enumerate(log.landmark_ids)}
    keep = [k for k, i in enumerate(result.landmark_ids) if int(i) in row_of]
    ids = result.landmark_ids[keep]
    truth = log.landmarks[[row_of[int(i)] for i in ids]] if len(ids) else np.zeros((0, 2))
    return ids, np.hypot(*(result.landmarks[keep] - truth).T) if len(ids) else np.zeros(0)


def rigid_alignment(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rotation ``R`` (2, 2) and translation ``t`` (2,) minimising
    ``sum |R source_i + t - target_i|^2`` (Kabsch / Umeyama without scale)."""
    src = np.asarray(source, dtype=float).reshape(-1, 2)
    dst = np.asarray(target, dtype=float).reshape(-1, 2)
    if len(src) != len(dst) or len(src) < 2:
        raise ValueError(f"expected two sets of at least 2 matching points, got {len(src)} and {len(dst)}")
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    u, _, vt = np.linalg.svd((dst - mu_d).T @ (src - mu_s))
    d = np.sign(np.linalg.det(u @ vt))
    rot = u @ np.diag([1.0, d]) @ vt
    return rot, mu_d - rot @ mu_s


def aligned_landmark_errors(log: Log, result: RunResult) -> np.ndarray:
    """Landmark errors after the rigid alignment of the estimated map onto the true one
    (landmarks matched by id; known association only). For logs whose start pose is not in
    the frame of the landmark ground truth (e.g. MRCLAM without pose ground truth)."""
    if result.data_association != "known":
        raise ValueError("aligned_landmark_errors: needs known association (landmarks matched by id)")
    row_of = {int(i): k for k, i in enumerate(log.landmark_ids)}
    keep = [k for k, i in enumerate(result.landmark_ids) if int(i) in row_of]
    est = result.landmarks[keep]
    truth = log.landmarks[[row_of[int(result.landmark_ids[k])] for k in keep]]
    rot, t = rigid_alignment(est, truth)
    return np.hypot(*((est @ rot.T + t) - truth).T)


def pose_nees(log: Log, result: RunResult) -> np.ndarray:
    """Normalised estimation error squared of the pose per step, shape (T,).

    ``e' P^-1 e`` with ``e`` the pose error (heading wrapped) and ``P`` the estimate's
    covariance; NaN where ``P`` is numerically singular (smallest eigenvalue below 1e-12
    times the largest). For a consistent filter it follows a
    chi-square distribution with 3 degrees of freedom (mean 3). NaN too at steps without a
    pose reference (``log.truth_valid``).
    """
    mask = _check(log, result)
    err = result.estimates[mask] - log.true_poses[mask]
    err[:, 2] = wrap_angles(np.ascontiguousarray(err[:, 2]))
    # Only numerically positive definite covariances: a depleted particle set (many copies
    # of few poses) gives a near-singular covariance whose inverse is round-off.
    # Non-finite covariances (a method that reports none) give NaN, like singular ones.
    # The condition is decided in the core (lsoslam_core::nees), mostly from a Cholesky
    # factor; only near-singular covariances need their eigenvalues.
    covariances = np.ascontiguousarray(result.covariances[mask], dtype=float)
    out = np.full(len(log), np.nan)
    out[mask] = _core.pose_nees(np.ascontiguousarray(err), covariances)
    return out


def error_statistics(errors: np.ndarray) -> dict:
    """evo's statistics of an error sequence: ``rmse, mean, median, std, min, max``."""
    e = np.asarray(errors, dtype=float)
    if not e.size:
        return {k: math.nan for k in ("rmse", "mean", "median", "std", "min", "max")}
    return {
        "rmse": float(np.sqrt(np.mean(e**2))),
        "mean": float(e.mean()),
        "median": float(np.median(e)),
        "std": float(e.std()),
        "min": float(e.min()),
        "max": float(e.max()),
    }


def ape(log: Log, result: RunResult) -> dict:
    """Absolute position error against the log's true poses, with no alignment beyond the
    shared start pose (evo's APE, translation part).

    Only the steps with a pose reference are scored (``log.truth_valid``).

    Returns
    -------
    dict
        :func:`error_statistics` of those steps' errors, and ``coverage`` and
        ``coverage_time`` (see :func:`coverage`).

    Raises
    ------
    ValueError
        Without true poses, for a result of another log, or when no step has a reference.
    """
    err = position_errors(log, result)
    cov = coverage(log)
    return {**error_statistics(err[np.isfinite(err)]), "coverage": cov["coverage"], "coverage_time": cov["coverage_time"]}


def aligned_ape(log: Log, result: RunResult) -> dict:
    """Absolute position error after the rigid alignment (rotation and translation, no
    scale) of the estimated trajectory onto the true one (evo's ``ape --align``).

    Both the alignment and the errors use only the steps with a pose reference
    (``log.truth_valid``). An estimate that drifted by one rotation early in the run (the
    usual failure on real odometry) scores its shape here, not the rotation.

    Returns
    -------
    dict
        :func:`error_statistics` of the aligned errors, ``rotation`` (rad, the alignment's
        angle), ``coverage`` and ``coverage_time`` (see :func:`coverage`).

    Raises
    ------
    ValueError
        Without true poses, for a result of another log, or with fewer than 2 steps with
        a reference.
    """
    mask = _check(log, result)
    est, truth = result.estimates[mask, :2], log.true_poses[mask, :2]
    rot, t = rigid_alignment(est, truth)
    cov = coverage(log)
    return {**error_statistics(np.hypot(*((est @ rot.T + t) - truth).T)), "rotation": float(math.atan2(rot[1, 0], rot[0, 0])),
            "coverage": cov["coverage"], "coverage_time": cov["coverage_time"]}


def reference_errors(log: Log, result: RunResult) -> np.ndarray:
    """Position error against ``log.reference`` (e.g. GPS) at its times within the run, the
    estimate interpolated linearly between control steps; shape (R',). Reference points
    outside the run's time span are not scored (the estimate is not extrapolated)."""
    if log.reference is None:
        raise ValueError("log.reference: this log has no reference positions")
    _check_lengths(log, result)
    t, xy = log.reference["times"], log.reference["positions"]
    inside = (t >= log.times[0]) & (t <= log.times[-1])
    est = np.stack([np.interp(t[inside], log.times, result.estimates[:, i]) for i in (0, 1)], axis=1)
    return np.hypot(*(est - xy[inside]).T)


def reference_coverage(log: Log) -> float:
    """Fraction of control steps whose time lies within the time span of ``log.reference``
    (what :func:`reference_errors` can score)."""
    if log.reference is None:
        raise ValueError("log.reference: this log has no reference positions")
    t = log.reference["times"]
    if not len(t) or not len(log):
        return 0.0
    return float(np.mean((log.times >= t.min()) & (log.times <= t.max())))


def evaluate(log: Log, result: RunResult) -> dict:
    """The paper's metrics of one run, and a few more; NaN for what the log cannot tell
    (no true poses, no landmarks).

    Pose errors use only the steps with a pose reference (``log.truth_valid``; the
    means, RMSEs, maximum and NEES are over those steps, the final error is the last of
    them).

    Returns
    -------
    dict
        ``mean_localization_error``: mean over control steps of the position error (m,
        Tables 2 and 3); ``localization_error_variance``: its variance (m^2, Table 3);
        ``rmse_x``, ``rmse_y`` (m, Table 4); ``rmse_landmarks``: RMS distance of the final
        map from the truth over mapped landmarks, matched by id (m, Tables 2 and 4);
        ``neff_mean``: mean effective sample size over weighted updates (Figure 4);
        ``rmse_position`` (m), ``rmse_heading`` (rad), ``max_localization_error`` (m),
        ``final_localization_error`` (m), ``n_landmarks_mapped``, ``n_landmarks_matched``
        (mapped landmarks matched to a true one: by id, or with ``"ml"`` association one to
        one within 5 m), ``nees_mean`` and ``nees_median`` (pose NEES, 3 for a consistent
        filter), ``nees_in_band`` (fraction of steps inside the 95% chi-square(3) band),
        ``reference_rmse`` and ``reference_mean`` (against ``log.reference``, e.g. GPS),
        ``coverage`` and ``coverage_time`` (fractions of steps and of time with a pose
        reference, see :func:`coverage`), ``reference_coverage`` (fraction of steps
        within the reference's time span), ``elapsed`` (s).

    Raises
    ------
    ValueError
        For a result of another log, or a log with true poses but no step with a
        reference (nothing to score).
    """
    _check_lengths(log, result)
    nan = math.nan
    out: dict = dict.fromkeys(
        ("mean_localization_error", "localization_error_variance", "rmse_x", "rmse_y", "rmse_position", "rmse_heading",
         "max_localization_error", "final_localization_error", "nees_mean", "nees_median", "nees_in_band",
         "coverage", "coverage_time"), nan)
    if log.true_poses is not None:
        mask = _check(log, result)
        err = position_errors(log, result)[mask]
        dx, dy = (result.estimates[mask, :2] - log.true_poses[mask, :2]).T
        dh = wrap_angles(np.ascontiguousarray(result.estimates[mask, 2] - log.true_poses[mask, 2]))
        nees = pose_nees(log, result)[mask]
        finite = nees[np.isfinite(nees)]
        out.update({k: v for k, v in coverage(log).items() if k != "steps"})
        lo, hi = nees_band(3)
        out.update({
            "mean_localization_error": float(err.mean()),
            "localization_error_variance": float(err.var()),
            "rmse_x": float(np.sqrt(np.mean(dx**2))),
            "rmse_y": float(np.sqrt(np.mean(dy**2))),
            "rmse_position": float(np.sqrt(np.mean(err**2))),
            "rmse_heading": float(np.sqrt(np.mean(dh**2))),
            "max_localization_error": float(err.max()),
            "final_localization_error": float(err[-1]),
            "nees_mean": float(finite.mean()) if finite.size else nan,
            "nees_median": float(np.median(finite)) if finite.size else nan,
            "nees_in_band": float(np.mean((finite >= lo) & (finite <= hi))) if finite.size else nan,
        })
    _, lm_err = landmark_errors(log, result)
    ref = reference_errors(log, result) if log.reference is not None else np.zeros(0)
    out.update({
        "rmse_landmarks": float(np.sqrt(np.mean(lm_err**2))) if lm_err.size else nan,
        "neff_mean": float(result.neff.mean()) if result.neff.size else nan,
        "n_landmarks_mapped": int(len(result.landmark_ids)),
        "n_landmarks_matched": int(len(lm_err)),
        "reference_rmse": float(np.sqrt(np.mean(ref**2))) if ref.size else nan,
        "reference_mean": float(ref.mean()) if ref.size else nan,
        "reference_coverage": reference_coverage(log) if log.reference is not None else nan,
        "elapsed": float(result.elapsed),
    })
    return out


def _check(log: Log, result: RunResult) -> np.ndarray:
    """The steps with a reference, after checking the pair; at least one."""
    _check_lengths(log, result)
    return _valid_steps(log)


def _valid_steps(log: Log) -> np.ndarray:
    mask = truth_mask(log)
    if not mask.any():
        what = "the log has no steps" if not len(log) else f"none of its {len(log)} steps has one (log.truth_valid)"
        raise ValueError(f"log.true_poses: expected at least one step with a pose reference to score, but {what}")
    return mask


def _check_lengths(log: Log, result: RunResult) -> None:
    if not isinstance(log, Log) or not isinstance(result, RunResult):
        raise ValueError("expected (Log, RunResult)")
    if len(result) != len(log):
        raise ValueError(f"result has {len(result)} steps but the log has {len(log)}: expected a result of this log")
