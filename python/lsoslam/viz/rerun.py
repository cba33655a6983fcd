"""Rerun visualisation of lsoslam runs: a finished run in bulk, or a filter stepped live.

:func:`log_run` sends a finished :class:`~lsoslam.RunResult` with its :class:`~lsoslam.Log`
column by column (``rr.send_columns``); :func:`log_filter` drives a filter step by step and
logs the particle cloud as it goes; :func:`blueprint` lays out a map beside the metrics.

Needs rerun-sdk 0.41 (``pip install 'lsoslam[viz]'``). Data go to an ``.rrd`` file (``path``)
or to a stream the caller made, e.g. one spawned to a viewer::

    import rerun as rr
    from lsoslam.viz import rerun as lviz

    rec = rr.RecordingStream("lsoslam")
    rec.spawn()
    lviz.log_run(log, res, recording=rec)

Timelines: ``step`` (sequence, the control step), ``time`` (duration, ``log.times``) and, for
the swarm diagnostics only, ``swarm_iteration`` (running index over all swarm iterations).

Coordinates: rerun's 2D view has y pointing down, so every map entity goes through one
helper, :func:`_to_view`, that negates y; the viewer then shows the map with y up, as the
paper's figures do. Positions read back from a recording are therefore ``[x, -y]``.
"""

from __future__ import annotations

import math
import uuid
from typing import Any

import numpy as np

try:
    import rerun as rr
    import rerun.blueprint as rrb
except ImportError:  # pragma: no cover - exercised only without the extra
    raise ImportError("lsoslam.viz.rerun needs rerun-sdk: pip install 'lsoslam[viz]'") from None

SUPPORTED_RERUN = ((0, 41), (0, 42))


def _check_version(version: str) -> None:
    try:
        major_minor = tuple(int(p) for p in version.split(".")[:2])
    except ValueError:
        major_minor = None
    lo, hi = SUPPORTED_RERUN
    if major_minor is None or not (lo <= major_minor < hi):
        raise ImportError(
            f"lsoslam.viz.rerun supports rerun-sdk >=0.41,<0.42, found {version}: "
            "pip install 'lsoslam[viz]' (or 'rerun-sdk>=0.41,<0.42')"
        )


_check_version(getattr(rr, "__version__", "unknown"))

from .._core import wrap_angles  # noqa: E402
from .. import metrics as _metrics  # noqa: E402

__all__ = [
    "ENTITIES",
    "blueprint",
    "log_filter",
    "log_run",
]

# -- entity paths ------------------------------------------------------------------------

TRUE_TRAJECTORY = "world/truth/trajectory"
ESTIMATED_TRAJECTORY = "world/estimate/trajectory"
ESTIMATED_POSE = "world/estimate/pose"
DEAD_RECKONING_TRAJECTORY = "world/dead_reckoning/trajectory"
TRUE_LANDMARKS = "world/landmarks/true"
ESTIMATED_LANDMARKS = "world/landmarks/estimated"
LANDMARK_ELLIPSES = "world/landmarks/ellipses"
PARTICLES = "world/particles"
OBSERVATIONS = "world/observations"
NEFF = "metrics/neff"
POSITION_ERROR = "metrics/position_error"
HEADING_ERROR = "metrics/heading_error"
NEES = "metrics/nees"
SWARM_BEST = "swarm/best_fitness"
SWARM_MEAN = "swarm/mean_fitness"
SWARM_DIVERSITY = "swarm/diversity"

#: Every entity path this module may log.
ENTITIES = (
    TRUE_TRAJECTORY,
    ESTIMATED_TRAJECTORY,
    ESTIMATED_POSE,
    DEAD_RECKONING_TRAJECTORY,
    TRUE_LANDMARKS,
    ESTIMATED_LANDMARKS,
    LANDMARK_ELLIPSES,
    PARTICLES,
    OBSERVATIONS,
    NEFF,
    POSITION_ERROR,
    HEADING_ERROR,
    NEES,
    SWARM_BEST,
    SWARM_MEAN,
    SWARM_DIVERSITY,
)

STEP = "step"
TIME = "time"
SWARM_ITERATION = "swarm_iteration"

#: sqrt(chi2.ppf(0.95, 2)): the 95% ellipse of a 2D Gaussian is ``k`` standard deviations.
ELLIPSE_SCALE_95 = math.sqrt(5.991464547107979)

_ELLIPSE_POINTS = 48
_HEADING_ARROW = 3.0  # length of the estimated heading arrow (m)

_COLOURS = {
    "truth": (40, 40, 40),
    "estimate": (214, 39, 40),
    "dead_reckoning": (255, 127, 14),
    "landmarks_true": (31, 119, 180),
    "landmarks_est": (214, 39, 40),
    "ellipses": (214, 39, 40, 160),
    "particles": (148, 103, 189),
    "observations": (44, 160, 44, 140),
    "neff": (31, 119, 180),
    "position_error": (214, 39, 40),
    "heading_error": (148, 103, 189),
    "nees": (140, 86, 75),
    "swarm_best": (44, 160, 44),
    "swarm_mean": (255, 127, 14),
    "swarm_diversity": (23, 190, 207),
}


# -- helpers -----------------------------------------------------------------------------


def _to_view(xy: Any) -> np.ndarray:
    """World ``[..., x, y]`` (y up) to rerun's 2D view (y down): negate y. Used for every map entity."""
    return np.asarray(xy, dtype=float)[..., :2] * np.array([1.0, -1.0])


def _truth_strips(log: Any) -> list[np.ndarray]:
    """The true trajectory in view coordinates, one strip per run of steps with a pose
    reference (``Log.truth_valid``): steps a reader filled in are not drawn."""
    valid = _metrics.truth_mask(log)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], valid.astype(np.int8), [0]])))
    return [_to_view(log.true_poses[a:b]) for a, b in zip(edges[::2], edges[1::2])]


def _ellipses(means: np.ndarray, covariances: np.ndarray, scale: float = ELLIPSE_SCALE_95) -> np.ndarray:
    """Closed ``scale``-sigma ellipses, shape (L, P+1, 2), in world coordinates."""
    means = np.asarray(means, dtype=float).reshape(-1, 2)
    covs = np.asarray(covariances, dtype=float).reshape(-1, 2, 2)
    t = np.linspace(0.0, 2.0 * np.pi, _ELLIPSE_POINTS + 1)
    circle = np.stack([np.cos(t), np.sin(t)], axis=-1)  # (P+1, 2)
    sym = 0.5 * (covs + np.swapaxes(covs, 1, 2))
    vals, vecs = np.linalg.eigh(sym)
    axes = vecs * (scale * np.sqrt(np.clip(vals, 0.0, None)))[:, None, :]  # columns scaled
    return means[:, None, :] + np.einsum("pj,lij->lpi", circle, axes)


def _rays(pose: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Segments from ``pose`` to each measured landmark position, shape (K, 2, 2), world coordinates."""
    pose = np.asarray(pose, dtype=float)
    ang = pose[2] + z[:, 1]
    ends = pose[:2] + z[:, :1] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    starts = np.broadcast_to(pose[:2], ends.shape)
    return np.stack([starts, ends], axis=1)


def _new_recording(application_id: str) -> rr.RecordingStream:
    return rr.RecordingStream(application_id, recording_id=uuid.uuid4())


def _open(recording: rr.RecordingStream | None, path: Any, application_id: str, with_blueprint: bool) -> rr.RecordingStream:
    if recording is not None and path is not None:
        raise ValueError("pass either recording or path, not both (to write a file from your own stream, call recording.save(path) first)")
    if recording is not None and not isinstance(recording, rr.RecordingStream):
        raise ValueError(f"recording: expected a rerun.RecordingStream or None, got {type(recording).__name__}")
    bp = blueprint() if with_blueprint else None
    if recording is None:
        rec = _new_recording(application_id)
        if path is not None:
            rec.save(path, default_blueprint=bp)
            return rec
    else:
        rec = recording
    if bp is not None:
        rec.send_blueprint(bp, make_active=False, make_default=True)
    return rec


def _close(rec: rr.RecordingStream, path: Any) -> None:
    """Flush; with a file, close it so that it is complete (footer written) on return."""
    rec.flush()
    if path is not None:
        rec.disconnect()


def _style_series(rec: rr.RecordingStream, entity: str, colour: str, name: str) -> None:
    rec.log(entity, rr.SeriesLines(colors=[_COLOURS[colour]], names=[name], widths=[1.5]), static=True)


def _send_scalars(rec: rr.RecordingStream, entity: str, steps: np.ndarray, times: np.ndarray, values: np.ndarray) -> None:
    if len(values) == 0:
        return
    rec.send_columns(
        entity,
        indexes=[rr.TimeColumn(STEP, sequence=np.asarray(steps, dtype=np.int64)), rr.TimeColumn(TIME, duration=np.asarray(times, dtype=float))],
        columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)),
    )


def _log_static_scene(rec: rr.RecordingStream, log: Any) -> None:
    rec.log(TRUE_TRAJECTORY, rr.LineStrips2D(_truth_strips(log), colors=[_COLOURS["truth"]], radii=[0.15], labels=["truth"]), static=True)
    rec.log(
        TRUE_LANDMARKS,
        rr.Points2D(_to_view(log.landmarks), colors=[_COLOURS["landmarks_true"]], radii=[0.6], labels=[str(int(i)) for i in log.landmark_ids], show_labels=False),
        static=True,
    )
    rec.log(OBSERVATIONS, rr.LineStrips2D.from_fields(colors=[_COLOURS["observations"]], radii=[0.05]), static=True)
    rec.log(ESTIMATED_POSE, rr.Points2D.from_fields(colors=[_COLOURS["estimate"]], radii=[0.8]), static=True)
    rec.log(ESTIMATED_POSE, rr.Arrows2D.from_fields(colors=[_COLOURS["estimate"]], radii=[0.2]), static=True)


def _map_entities(ids: np.ndarray, means: np.ndarray, covs: np.ndarray) -> tuple[rr.Points2D, rr.LineStrips2D]:
    labels = [str(int(i)) for i in ids]
    points = rr.Points2D(_to_view(means).reshape(-1, 2), colors=[_COLOURS["landmarks_est"]], radii=[0.4], labels=labels, show_labels=False)
    strips = rr.LineStrips2D(_to_view(_ellipses(means, covs)) if len(means) else [], colors=[_COLOURS["ellipses"]], radii=[0.08], labels=labels, show_labels=False)
    return points, strips


# -- public API --------------------------------------------------------------------------


def blueprint() -> rrb.Blueprint:
    """The default layout: the map (``world/**``) beside a column of time series.

    Returns
    -------
    rerun.blueprint.Blueprint
        A horizontal split: a :class:`rerun.blueprint.Spatial2DView` of ``world`` (two
        thirds of the width) and a vertical stack of :class:`rerun.blueprint.TimeSeriesView`
        of ``metrics/neff``, ``metrics/position_error``, ``metrics/heading_error``,
        ``metrics/nees`` and ``swarm/**``; the time panel follows the ``step`` timeline.
    """
    series = [
        rrb.TimeSeriesView(origin=NEFF, name="Neff"),
        rrb.TimeSeriesView(origin=POSITION_ERROR, name="position error (m)"),
        rrb.TimeSeriesView(origin=HEADING_ERROR, name="heading error (rad)"),
        rrb.TimeSeriesView(origin=NEES, name="pose NEES"),
        rrb.TimeSeriesView(origin="swarm", contents="$origin/**", name="swarm"),
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(origin="world", contents="$origin/**", name="map (y up)"),
            rrb.Vertical(*series),
            column_shares=[2, 1],
        ),
        rrb.TimePanel(timeline=STEP),
        collapse_panels=False,
    )


def log_run(
    log: Any,
    result: Any,
    *,
    recording: rr.RecordingStream | None = None,
    path: Any = None,
    application_id: str = "lsoslam",
    dead_reckoning: bool = True,
    blueprint: bool = True,
) -> rr.RecordingStream:
    """Log a finished run to rerun, column by column.

    Static (timeless): the true, estimated and dead-reckoning trajectories
    (``LineStrips2D``), the true landmarks and the final map with its 95% covariance
    ellipses (``k = sqrt(chi2.ppf(0.95, 2))`` standard deviations). On the ``step`` and
    ``time`` timelines: the current estimated pose (``world/estimate/pose``, a point and a
    heading arrow per step), the observation rays from the true pose to each measured
    landmark position (one batch per observation step), and the series ``metrics/neff`` (at
    ``result.neff_steps``), ``metrics/position_error``, ``metrics/heading_error`` (wrapped,
    signed, rad), ``metrics/nees`` (steps where it is defined). With a swarm optimiser
    (``result.swarm_history`` non-empty) also ``swarm/best_fitness``, ``swarm/mean_fitness``
    and ``swarm/diversity``, with the extra timeline ``swarm_iteration``.

    Map entities have y negated (see :func:`_to_view`) so the 2D view, y down, shows y up.

    Parameters
    ----------
    log : Log
        The log the run was made on.
    result : RunResult
        The run.
    recording : rerun.RecordingStream, optional
        Stream to log to (e.g. one connected to a viewer with ``spawn``). Default: a new
        stream with a fresh recording id.
    path : str or path-like, optional
        Write an ``.rrd`` file there (with :func:`blueprint` as default blueprint); the file
        is complete, and the stream disconnected, when the function returns. Not together
        with ``recording``.
    application_id : str
        Application id of a new stream. Default ``"lsoslam"``.
    dead_reckoning : bool
        Also log the dead-reckoning trajectory (``log.dead_reckoning()``). Default True.
    blueprint : bool
        Send :func:`blueprint` as the default layout. Default True.

    Returns
    -------
    rerun.RecordingStream
        The stream logged to (flushed).

    Raises
    ------
    ValueError
        If ``result`` is not a run of ``log``, or both ``recording`` and ``path`` are given.
    """
    errors = _metrics.position_errors(log, result)  # also checks the pair
    rec = _open(recording, path, application_id, blueprint)

    steps = np.arange(len(log), dtype=np.int64)
    times = np.asarray(log.times, dtype=float)

    # static scene
    _log_static_scene(rec, log)
    rec.log(ESTIMATED_TRAJECTORY, rr.LineStrips2D([_to_view(result.estimates)], colors=[_COLOURS["estimate"]], radii=[0.12], labels=[result.algorithm]), static=True)
    if dead_reckoning:
        rec.log(
            DEAD_RECKONING_TRAJECTORY,
            rr.LineStrips2D([_to_view(log.dead_reckoning())], colors=[_COLOURS["dead_reckoning"]], radii=[0.1], labels=["dead reckoning"]),
            static=True,
        )
    points, strips = _map_entities(result.landmark_ids, result.landmarks, result.landmark_covariances)
    rec.log(ESTIMATED_LANDMARKS, points, static=True)
    rec.log(LANDMARK_ELLIPSES, strips, static=True)

    # current pose, one row per step: a point and a heading arrow
    est = np.asarray(result.estimates, dtype=float)
    heading = _HEADING_ARROW * np.stack([np.cos(est[:, 2]), np.sin(est[:, 2])], axis=-1)
    index = [rr.TimeColumn(STEP, sequence=steps), rr.TimeColumn(TIME, duration=times)]
    rec.send_columns(
        ESTIMATED_POSE,
        indexes=index,
        columns=[
            *rr.Points2D.columns(positions=_to_view(est)),
            *rr.Arrows2D.columns(origins=_to_view(est), vectors=_to_view(heading)),
        ],
    )

    # observation rays: one batch of segments per observation step
    obs = np.asarray(log.observations, dtype=float)
    if len(obs):
        obs_steps = obs[:, 0].astype(np.int64)
        poses = np.asarray(log.true_poses, dtype=float)[obs_steps]
        ang = poses[:, 2] + obs[:, 2]
        ends = poses[:, :2] + obs[:, 1:2] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        segments = _to_view(np.stack([poses[:, :2], ends], axis=1))  # (K, 2, 2)
        uniq, counts = np.unique(obs_steps, return_counts=True)  # rows are ordered by step
        rec.send_columns(
            OBSERVATIONS,
            indexes=[rr.TimeColumn(STEP, sequence=uniq), rr.TimeColumn(TIME, duration=times[uniq])],
            columns=rr.LineStrips2D.columns(strips=segments).partition(counts),
        )

    # time series
    for entity, colour, name in (
        (NEFF, "neff", "Neff"),
        (POSITION_ERROR, "position_error", "position error (m)"),
        (HEADING_ERROR, "heading_error", "heading error (rad)"),
        (NEES, "nees", "pose NEES"),
    ):
        _style_series(rec, entity, colour, name)
    neff_steps = np.asarray(result.neff_steps, dtype=np.int64)
    _send_scalars(rec, NEFF, neff_steps, times[neff_steps], result.neff)
    # Errors only at the steps with a pose reference (NaN elsewhere).
    valid = np.isfinite(errors)
    _send_scalars(rec, POSITION_ERROR, steps[valid], times[valid], errors[valid])
    dh = wrap_angles(np.ascontiguousarray(est[valid, 2] - np.asarray(log.true_poses)[valid, 2], dtype=float))
    _send_scalars(rec, HEADING_ERROR, steps[valid], times[valid], dh)
    nees = _metrics.pose_nees(log, result)
    ok = np.isfinite(nees)
    _send_scalars(rec, NEES, steps[ok], times[ok], nees[ok])

    history = getattr(result, "swarm_history", None)
    if history is not None:
        history = np.asarray(history, dtype=float).reshape(-1, 5)
        if len(history):
            h_steps = history[:, 0].astype(np.int64)
            h_index = [
                rr.TimeColumn(STEP, sequence=h_steps),
                rr.TimeColumn(TIME, duration=times[np.clip(h_steps, 0, len(times) - 1)]),
                rr.TimeColumn(SWARM_ITERATION, sequence=np.arange(len(history), dtype=np.int64)),
            ]
            for entity, colour, name, col in (
                (SWARM_BEST, "swarm_best", "best fitness", 2),
                (SWARM_MEAN, "swarm_mean", "mean fitness", 3),
                (SWARM_DIVERSITY, "swarm_diversity", "diversity", 4),
            ):
                _style_series(rec, entity, colour, name)
                rec.send_columns(entity, indexes=h_index, columns=rr.Scalars.columns(scalars=history[:, col]))

    _close(rec, path)
    return rec


def log_filter(
    log: Any,
    slam: Any,
    *,
    path: Any = None,
    recording: rr.RecordingStream | None = None,
    every: int = 1,
    application_id: str = "lsoslam",
    blueprint: bool = True,
) -> dict:
    """Run ``slam`` step by step over ``log`` and log it live, as a step-by-step loop would.

    The filter is reset to the log first (``slam.reset(log)``), so the run reproduces
    ``slam.run(log)``. Logged with ``set_time`` on the ``step`` and ``time`` timelines: at
    every step the estimated pose and ``metrics/position_error``; at every observation step
    the rays from the true pose and ``metrics/neff`` (when the update changed the weights);
    at every ``every``-th observation update (and the last) the particle cloud
    (``world/particles``, radius growing with ``sqrt(N w)`` for weight ``w`` of ``N``) and the current map with its 95% ellipses. The true trajectory and
    landmarks are static; the estimated trajectory is logged (static) at the end.

    Map entities have y negated (see :func:`_to_view`) so the 2D view, y down, shows y up.

    Parameters
    ----------
    log : Log
        The inputs to step through.
    slam : FastSlam1 or FastSlam2
        The filter (any object with ``reset``, ``predict``, ``update``, ``particles``,
        ``weights``, ``estimate``, ``landmarks``, ``landmark_covariances``, ``landmark_ids``).
    path : str or path-like, optional
        Write an ``.rrd`` file there, complete on return. Not together with ``recording``.
    recording : rerun.RecordingStream, optional
        Stream to log to. Default: a new stream.
    every : int
        Log the particles and map at every ``every``-th observation update (>= 1). Default 1.
    application_id : str
        Application id of a new stream.
    blueprint : bool
        Send :func:`blueprint` as the default layout. Default True.

    Returns
    -------
    dict
        What the run recorded, as :class:`~lsoslam.RunResult` names it: ``estimates``
        (T, 3), ``neff`` (U,), ``neff_steps`` (U,), ``landmarks`` (L, 2),
        ``landmark_covariances`` (L, 2, 2), ``landmark_ids`` (L,), plus ``recording`` (the
        stream) and ``particle_steps`` (the steps the particle cloud was logged at).
    """
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise ValueError(f"every: expected an integer >= 1, got {every!r}")
    every = int(every)
    rec = _open(recording, path, application_id, blueprint)
    _log_static_scene(rec, log)
    _style_series(rec, NEFF, "neff", "Neff")
    _style_series(rec, POSITION_ERROR, "position_error", "position error (m)")

    slam.reset(log)
    n_steps = len(log)
    estimates = np.empty((n_steps, 3))
    neff, neff_steps, particle_steps = [], [], []
    obs_steps = set(np.unique(np.asarray(log.observations)[:, 0].astype(np.int64)).tolist())
    last_obs = max(obs_steps) if obs_steps else -1
    n_updates = 0
    truth = np.asarray(log.true_poses, dtype=float)
    valid = _metrics.truth_mask(log)

    for k in range(n_steps):
        slam.predict(log.controls[k], float(log.dts[k]))
        rec.set_time(STEP, sequence=k)
        rec.set_time(TIME, duration=float(log.times[k]))
        if k in obs_steps:
            z = log.observations_at(k)
            info = slam.update(z)
            rec.log(OBSERVATIONS, rr.LineStrips2D(_to_view(_rays(truth[k], z))))
            if info.get("neff") is not None:
                neff.append(float(info["neff"]))
                neff_steps.append(k)
                rec.log(NEFF, rr.Scalars(float(info["neff"])))
            if n_updates % every == 0 or k == last_obs:
                particles = np.asarray(slam.particles, dtype=float)
                w = np.asarray(slam.weights, dtype=float)
                radii = 0.15 * np.sqrt(np.clip(w * len(w), 0.05, 50.0))
                rec.log(PARTICLES, rr.Points2D(_to_view(particles), radii=radii, colors=[_COLOURS["particles"]]))
                points, strips = _map_entities(slam.landmark_ids, slam.landmarks, slam.landmark_covariances)
                rec.log(ESTIMATED_LANDMARKS, points)
                rec.log(LANDMARK_ELLIPSES, strips)
                particle_steps.append(k)
            n_updates += 1
        est = np.asarray(slam.estimate, dtype=float)
        estimates[k] = est
        vec = _HEADING_ARROW * np.array([[math.cos(est[2]), math.sin(est[2])]])
        rec.log(ESTIMATED_POSE, rr.Points2D(_to_view(est[None])), rr.Arrows2D(origins=_to_view(est[None]), vectors=_to_view(vec)))
        if valid[k]:
            rec.log(POSITION_ERROR, rr.Scalars(float(np.hypot(*(est[:2] - truth[k, :2])))))

    rec.log(ESTIMATED_TRAJECTORY, rr.LineStrips2D([_to_view(estimates)], colors=[_COLOURS["estimate"]], radii=[0.12]), static=True)
    _close(rec, path)
    return {
        "estimates": estimates,
        "neff": np.asarray(neff, dtype=float),
        "neff_steps": np.asarray(neff_steps, dtype=np.int64),
        "landmarks": np.asarray(slam.landmarks, dtype=float).reshape(-1, 2),
        "landmark_covariances": np.asarray(slam.landmark_covariances, dtype=float).reshape(-1, 2, 2),
        "landmark_ids": np.asarray(slam.landmark_ids, dtype=np.int64),
        "recording": rec,
        "particle_steps": np.asarray(particle_steps, dtype=np.int64),
    }
