"""Odometry calibration against a run's reference: scale and lag of the controls.

Real odometry is biased. On MRCLAM the robots turn 0.92-0.97 times what their commands say,
and the Vicon ground truth follows the commands 0.20-0.25 s late; a filter that dead-reckons
with the raw commands carries that error into its map. :func:`fit_odometry` fits, for a
unicycle log (controls ``[speed, turn rate]``), the model

    effective control at time t = [speed_scale * v(t - lag), turn_scale * omega(t - lag)]

by least squares over short windows of the run's first ``duration`` seconds, against the
log's reference (``true_poses`` where they are valid, else ``log.reference``), and
:func:`apply_odometry_calibration` returns the log with its controls so corrected.

This uses ground truth. A filter run on a calibrated log is not SLAM from scratch on the
calibration window (it has seen the reference there); score it only after the window
(:func:`after_window`), and say that the odometry was calibrated when quoting its numbers.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ._validate import as_float
from .log import Log

__all__ = ["OdometryFit", "OdometryModel", "after_window", "apply_odometry_calibration", "fit_odometry"]


@dataclass(frozen=True)
class OdometryModel:
    """A correction of a unicycle's commands: scales and a lag, from a fit or a platform.

    The effective control at time ``t`` is
    ``[speed_scale * v(t - lag), turn_scale * omega(t - lag)]``.

    Attributes
    ----------
    speed_scale, turn_scale : float
        Factors on the commanded speed and turn rate (finite, > 0; 1: unbiased).
    lag : float
        Seconds by which the motion follows the commands (finite, ``|lag| <= 10``).
    source : str
        Where the numbers come from (recorded in the corrected log's metadata).
    """

    speed_scale: float
    turn_scale: float
    lag: float
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("speed_scale", "turn_scale"):
            value = getattr(self, name)
            as_float(value, name, low=0.0, low_open=True)
        as_float(self.lag, "lag", low=-_MAX_LAG, high=_MAX_LAG)
        if not isinstance(self.source, str):
            raise ValueError(f"source: expected a string, got {type(self.source).__name__}")


# The largest lag a model may carry (s): far beyond any odometry's, small against a run.
_MAX_LAG = 10.0


@dataclass(frozen=True)
class OdometryFit:
    """The result of :func:`fit_odometry`.

    Attributes
    ----------
    speed_scale, turn_scale : float
        Factors on the commanded speed and turn rate (1: unbiased).
    lag : float
        Seconds by which the motion follows the commands (> 0: the vehicle moves later).
    residual_translation : float
        Root mean square of the windows' translation residuals after the fit (m).
    residual_heading : float
        Root mean square of the windows' heading residuals after the fit (rad).
    residual_translation_raw, residual_heading_raw : float
        The same for the uncalibrated controls (scales 1, lag 0), for comparison.
    n_windows : int
        Windows used.
    window : float
        Window length (s).
    duration : float
        The span of the log the fit used, from its start (s).
    reference : str
        ``"true_poses"`` or the name of ``log.reference``.
    """

    speed_scale: float
    turn_scale: float
    lag: float
    residual_translation: float
    residual_heading: float
    residual_translation_raw: float
    residual_heading_raw: float
    n_windows: int
    window: float
    duration: float
    reference: str

    @property
    def model(self) -> OdometryModel:
        """The fitted correction, to apply to this log or to other runs of the vehicle."""
        return OdometryModel(self.speed_scale, self.turn_scale, self.lag, f"fitted on the first {self.duration:g} s against {self.reference}")


def fit_odometry(
    log: Log,
    duration: float = 120.0,
    *,
    window: float = 2.0,
    max_lag: float = 0.5,
    lag_step: float = 0.005,
) -> OdometryFit:
    """Fit the odometry's speed scale, turn scale and lag on the log's first ``duration`` s.

    The span is cut into windows of ``window`` seconds. In each, the reference gives the
    heading change and the translation; the shifted commands give
    ``turn_scale * integral omega(t - lag) dt`` and
    ``speed_scale * integral v(t - lag) [cos theta(t), sin theta(t)] dt`` with ``theta`` the
    reference heading, so for each candidate lag both scales are linear least squares.
    The lag minimises the windows' heading residuals plus their translation residuals over
    a grid of ``lag_step`` in ``[-max_lag, max_lag]`` (refined by a parabola through the
    best three).

    Parameters
    ----------
    log : Log
        A unicycle log (``motion_model="unicycle"``) with ``true_poses``, or with a
        ``reference`` that has ``times`` and ``positions`` (headings then come from the
        direction of travel).
    duration : float
        Seconds from the log's start to fit on (> 0). Default 120.
    window : float
        Window length (s, > 0). Default 2.
    max_lag : float
        Largest lag magnitude tried (s, >= 0). Default 0.5.
    lag_step : float
        Grid step of the lag (s, > 0). Default 0.005.

    Returns
    -------
    OdometryFit

    Raises
    ------
    ValueError
        If the log is not a unicycle log, has no reference, or the span holds fewer than
        three windows with reference and motion.

    Notes
    -----
    The fit uses ground truth: a run on the calibrated log is not SLAM from scratch on the
    first ``duration`` seconds. Evaluate it after them (:func:`after_window`).
    """
    if not isinstance(log, Log):
        raise ValueError(f"log: expected an lsoslam.Log, got {type(log).__name__}")
    if log.motion_model != "unicycle":
        raise ValueError(f"log.motion_model: expected 'unicycle' (controls [speed, turn rate]), got {log.motion_model!r}")
    duration = as_float(duration, "duration", low=0.0, low_open=True)
    window = as_float(window, "window", low=0.0, low_open=True)
    max_lag = as_float(max_lag, "max_lag", low=0.0)
    lag_step = as_float(lag_step, "lag_step", low=0.0, low_open=True)
    ref_t, ref_xy, ref_h, name = _reference(log)
    t0 = float(log.times[0] - log.dts[0])
    keep = (ref_t >= t0) & (ref_t <= t0 + duration)
    ref_t, ref_xy, ref_h = ref_t[keep], ref_xy[keep], ref_h[keep]
    if ref_t.size < 2:
        raise ValueError(f"log: expected reference poses within the first {duration:g} s, got {ref_t.size}")
    # Window edges on the reference's own samples (no interpolation of the reference).
    edges = [0]
    for i in range(1, ref_t.size):
        if ref_t[i] - ref_t[edges[-1]] >= window:
            edges.append(i)
    starts, ends = np.array(edges[:-1]), np.array(edges[1:])
    # A window straddling a gap in the reference (more than twice its length) is dropped.
    ok = (ref_t[ends] - ref_t[starts]) <= 2.0 * window
    starts, ends = starts[ok], ends[ok]
    # A fine time grid per window for the translation integral.
    fine_dt = min(0.01, window / 20.0)
    dh_ref = _wrap(ref_h[ends] - ref_h[starts])
    dp_ref = ref_xy[ends] - ref_xy[starts]
    cum = _Cumulative(log)
    moving = np.abs(cum.integral(1, ref_t[starts], ref_t[ends])) > 1e-3
    turning = np.abs(dh_ref) > 0.0
    use = moving | turning
    starts, ends, dh_ref, dp_ref = starts[use], ends[use], dh_ref[use], dp_ref[use]
    if starts.size < 3:
        raise ValueError(f"log: expected at least 3 windows of {window:g} s with reference and motion in the first {duration:g} s, got {starts.size}")
    grids = [np.arange(ref_t[a], ref_t[b], fine_dt) for a, b in zip(starts, ends)]
    grid = np.concatenate(grids)
    owner = np.concatenate([np.full(g.size, k) for k, g in enumerate(grids)])
    widths = np.concatenate([np.diff(np.append(g, ref_t[b])) for g, b in zip(grids, ends)])
    # arange can end a hair before the window's end: drop the empty cells that leaves.
    cells = widths > 1e-9
    grid, owner, widths = grid[cells], owner[cells], widths[cells]
    mid = grid + 0.5 * widths
    heading_mid = np.interp(mid, ref_t, np.unwrap(ref_h))
    direction = np.column_stack([np.cos(heading_mid), np.sin(heading_mid)])

    def residuals(lag: float, scales: tuple[float, float] | None = None) -> tuple[float, float, float, float]:
        turn = cum.integral(1, ref_t[starts] - lag, ref_t[ends] - lag)
        speed = cum.average(0, grid - lag, grid + widths - lag) * widths
        move = np.column_stack([np.bincount(owner, speed * direction[:, i], minlength=starts.size) for i in (0, 1)])
        if scales is None:
            s_w = float(turn @ dh_ref / (turn @ turn)) if turn @ turn > 0 else 1.0
            flat, target = move.ravel(), dp_ref.ravel()
            s_v = float(flat @ target / (flat @ flat)) if flat @ flat > 0 else 1.0
        else:
            s_v, s_w = scales
        e_h = _wrap(dh_ref - s_w * turn)
        e_p = np.hypot(*(dp_ref - s_v * move).T)
        return s_v, s_w, float(np.sqrt(np.mean(e_p**2))), float(np.sqrt(np.mean(e_h**2)))

    lags = np.arange(-max_lag, max_lag + 0.5 * lag_step, lag_step) if max_lag > 0 else np.zeros(1)
    # Heading in radians and translation in metres added: over a window of a few seconds a
    # radian of heading error and a metre of position error are both gross, and the lag is
    # set mostly by the heading (the turn rate changes faster than the speed).
    costs = []
    for lag in lags:
        _, _, rp, rh = residuals(float(lag))
        costs.append(rp**2 + rh**2)
    costs = np.array(costs)
    k = int(np.argmin(costs))
    lag = float(lags[k])  # a Python float, as every field of the result
    if 0 < k < len(lags) - 1:
        c0, c1, c2 = costs[k - 1 : k + 2]
        denominator = c0 - 2 * c1 + c2
        if denominator > 0:
            lag += float(0.5 * lag_step * (c0 - c2) / denominator)
    s_v, s_w, rp, rh = residuals(lag)
    _, _, rp0, rh0 = residuals(0.0, (1.0, 1.0))
    return OdometryFit(
        speed_scale=s_v,
        turn_scale=s_w,
        lag=lag,
        residual_translation=rp,
        residual_heading=rh,
        residual_translation_raw=rp0,
        residual_heading_raw=rh0,
        n_windows=int(starts.size),
        window=window,
        duration=duration,
        reference=name,
    )


def apply_odometry_calibration(log: Log, fit: OdometryFit | OdometryModel) -> Log:
    """The log with its controls scaled and delayed by ``fit``.

    Step ``k`` (from ``times[k] - dts[k]`` to ``times[k]``) gets
    ``[speed_scale, turn_scale]`` times the average of the commands over
    ``(times[k] - dts[k] - lag, times[k] - lag]``: the commands are held piecewise constant
    over their own steps, so a lag that is not a whole number of steps mixes two commands in
    proportion. Before the log's start the first command is held; after its end, the last.
    Everything else is unchanged; ``metadata["odometry_calibration"]`` records the model.

    Parameters
    ----------
    log : Log
        A unicycle log.
    fit : OdometryFit or OdometryModel
        From :func:`fit_odometry` (on this log or another run of the same vehicle), or a
        platform's model such as :data:`lsoslam.datasets.MRCLAM_ODOMETRY`.

    Returns
    -------
    Log
    """
    if not isinstance(log, Log):
        raise ValueError(f"log: expected an lsoslam.Log, got {type(log).__name__}")
    if isinstance(fit, OdometryFit):
        model = fit.model
    elif isinstance(fit, OdometryModel):
        model = fit
    else:
        raise ValueError(f"fit: expected an lsoslam.calibration.OdometryFit or OdometryModel, got {type(fit).__name__}")
    if log.motion_model != "unicycle":
        raise ValueError(f"log.motion_model: expected 'unicycle' (controls [speed, turn rate]), got {log.motion_model!r}")
    cum = _Cumulative(log)
    end = np.asarray(log.times, dtype=float) - model.lag
    begin = end - np.asarray(log.dts, dtype=float)
    controls = np.column_stack([cum.average(0, begin, end) * model.speed_scale, cum.average(1, begin, end) * model.turn_scale])
    metadata = dict(log.metadata)
    metadata["odometry_calibration"] = dataclasses.asdict(fit)
    return dataclasses.replace(log, controls=controls, metadata=metadata)


def after_window(log: Log, duration: float) -> np.ndarray:
    """Boolean mask of the steps that end after the log's first ``duration`` seconds: where
    a run on a log calibrated over that span may be scored."""
    duration = as_float(duration, "duration", low=0.0)
    t0 = float(log.times[0] - log.dts[0])
    return np.asarray(log.times) > t0 + duration


class _Cumulative:
    """Integrals of a log's piecewise-constant controls: ``controls[k]`` over
    ``(times[k] - dts[k], times[k]]``, held constant before the first step and after the
    last."""

    def __init__(self, log: Log) -> None:
        self.edges = np.concatenate([[log.times[0] - log.dts[0]], log.times]).astype(float)
        self.controls = np.asarray(log.controls, dtype=float)
        self.cum = np.vstack([np.zeros(2), np.cumsum(self.controls * np.asarray(log.dts, dtype=float)[:, None], axis=0)])

    def at(self, column: int, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        inside = np.interp(t, self.edges, self.cum[:, column])
        lo, hi = self.edges[0], self.edges[-1]
        before = (t - lo) * self.controls[0, column]
        after = self.cum[-1, column] + (t - hi) * self.controls[-1, column]
        return np.where(t < lo, before, np.where(t > hi, after, inside))

    def integral(self, column: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return self.at(column, b) - self.at(column, a)

    def average(self, column: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return self.integral(column, a, b) / (np.asarray(b) - np.asarray(a))


def _reference(log: Log) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """Reference times, positions and headings: the true poses where valid (finite, not
    the constant padding a reader holds beyond the ground truth's span), else
    ``log.reference`` with headings from the direction of travel."""
    if log.true_poses is not None:
        poses = np.asarray(log.true_poses, dtype=float)
        valid = np.isfinite(poses).all(axis=1)
        mask = log.metadata.get("true_pose_valid") if isinstance(log.metadata, dict) else None
        if mask is not None and np.shape(mask) == valid.shape:
            valid &= np.asarray(mask, dtype=bool)
        valid &= ~_held(poses)
        return np.asarray(log.times, dtype=float)[valid], poses[valid, :2], poses[valid, 2], "true_poses"
    if log.reference is not None:
        t = np.asarray(log.reference["times"], dtype=float)
        xy = np.asarray(log.reference["positions"], dtype=float)
        step = np.diff(xy, axis=0)
        moving = np.hypot(*step.T) > 1e-3
        heading = np.arctan2(step[:, 1], step[:, 0])
        # Headings only where the vehicle moves, at the midpoints of the reference's steps.
        mid = 0.5 * (t[1:] + t[:-1])
        return mid[moving], 0.5 * (xy[1:] + xy[:-1])[moving], heading[moving], str(log.reference.get("name", "reference"))
    raise ValueError("log: expected true_poses or a reference to calibrate against, got neither")


def _held(poses: np.ndarray) -> np.ndarray:
    """Rows at the start or end of ``poses`` that repeat their neighbour exactly: the padding
    of a reference held constant outside its span (a real vehicle at rest still jitters)."""
    out = np.zeros(len(poses), dtype=bool)
    same = np.all(poses[1:] == poses[:-1], axis=1)
    k = len(same)
    while k > 0 and same[k - 1]:
        out[k] = True
        k -= 1
    k = 0
    while k < len(same) and same[k]:
        out[k] = True
        k += 1
    return out


def _wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi
