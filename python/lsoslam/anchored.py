"""A particle filter re-anchored by the batch smoother at fixed intervals: still causal.

FastSLAM corrects a map only through the particles it keeps. When the map's rotation is wrong
and no measurement can tell for a while (a robot turning on the spot without landmarks, as
MRCLAM Dataset 7's robot 1 does), its particles come to agree on that rotation and keep it
after the data have fixed it. :func:`run` stops the filter every ``every`` seconds, solves
the batch smoother (:func:`lsoslam.smoother.smooth`) on everything measured so far, and
restarts the filter from the smoothed pose and map. Each estimate still uses only the data up
to its own time, as a filter's does; the smoother has only the past at each anchor. Each anchor
solves every step so far, so a run costs time growing with the square of its length.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np

from ._validate import as_float, as_int, constructor_keywords
from .filters import FastSlam1, FastSlam2
from .log import Log
from .result import RunResult
from .smoother import smooth

__all__ = ["run", "segment_seed"]


def segment_seed(seed: int, segment: int) -> int:
    """The filter seed of segment ``segment`` (0 keeps ``seed``, so one segment is the
    plain filter's run); the others are drawn from ``numpy.random.SeedSequence([seed,
    segment])``, below 2**63."""
    if segment == 0:
        return int(seed)
    word = np.random.SeedSequence([int(seed), int(segment)]).generate_state(1, dtype=np.uint64)[0]
    return int(word) & (2**63 - 1)


def _restarted(template: FastSlam2 | FastSlam1, **changes: Any) -> FastSlam2 | FastSlam1:
    """A new filter of the template's class with its constructor arguments and ``changes``."""
    cls = type(template)
    refused = FastSlam1.FASTSLAM2_ONLY if cls is FastSlam1 else ()
    kwargs = {k: getattr(template, k) for k in constructor_keywords(cls) if hasattr(template, k) and k not in refused}
    kwargs.update(changes)
    return cls(**kwargs)


def run(
    slam: FastSlam2 | FastSlam1,
    log: Log,
    *,
    every: float = 100.0,
    landmark_variance: float | None = None,
    max_iterations: int = 100,
) -> RunResult:
    """Run ``slam`` over ``log`` in segments of ``every`` seconds, each started from the batch
    smoother's solution of the data before it.

    Segment 0 is ``slam.run`` on the first ``every`` seconds. At the end of each segment the
    smoother solves all the steps so far (started from the previous anchor's solution and the
    filter's estimates since), and the next segment is a new filter of ``slam``'s class and
    parameters that starts at the smoothed pose, with the smoothed landmarks as its given map
    (each with the covariance the ending segment's filter had for it, or ``landmark_variance``
    times the identity; refined as it observes them; new landmarks are mapped as usual), and
    its own seed (:func:`segment_seed`).

    Parameters
    ----------
    slam : FastSlam2 or FastSlam1
        The filter and its parameters (its own state is not used or changed). Known data
        association, and no ``landmark_map`` of its own.
    log : Log
    every : float
        Segment length (s, > 0). Longer than the log: the result is ``slam.run(log)``.
    landmark_variance : float, optional
        Variance of each smoothed landmark's coordinates in the next segment's map (m^2,
        >= 0). Default None: the covariance the filter had for that landmark at the anchor.
    max_iterations : int
        The smoother's limit of linear solves at each anchor (>= 1).

    Returns
    -------
    RunResult
        ``estimates`` and ``covariances`` (T rows): each segment's filter estimates, causal.
        ``neff``, ``neff_steps`` (steps of the whole log), ``resampled`` and ``swarm_history``
        of all segments; the map of the last segment. ``algorithm`` is ``"anchored-"`` and the
        filter's; ``seed`` is ``slam.seed``. ``stats``: the filters' counters summed, and
        ``anchors``, one dict per anchor: ``step`` (the last step solved), ``time``,
        ``iterations``, ``final_cost``, ``converged``, ``seconds``.

    Raises
    ------
    ValueError
        For a filter that is not FastSlam2 or FastSlam1, maximum-likelihood association or a
        filter with a given map (the smoother needs the landmark ids), or a parameter out of
        range.

    Warns
    -----
    RuntimeWarning
        Once, naming the anchors, when the smoother did not converge at some of them.
    """
    if not isinstance(slam, (FastSlam2, FastSlam1)):
        raise ValueError(f"slam: expected an lsoslam.FastSlam2 or FastSlam1, got {type(slam).__name__}")
    if not isinstance(log, Log):
        raise ValueError(f"log: expected an lsoslam.Log, got {type(log).__name__}")
    if slam.data_association != "known":
        raise ValueError("slam: expected data_association='known' (the smoother associates by landmark id), "
                         f"got {slam.data_association!r}")
    if slam.landmark_map is not None:
        raise ValueError("slam: expected a filter without a landmark_map (each segment's map is the smoother's)")
    every = as_float(every, "every", low=0.0, low_open=True)
    if landmark_variance is not None:
        landmark_variance = as_float(landmark_variance, "landmark_variance", low=0.0)
    max_iterations = as_int(max_iterations, "max_iterations", minimum=1)

    elapsed_since = log.times - (log.times[0] - log.dts[0])
    # Segment j holds the steps whose end time lies in (j * every, (j + 1) * every]. The
    # anchors depend only on the times before them, never on where the log ends (causality).
    edges = np.arange(1, int(elapsed_since[-1] // every) + 1) * every
    bounds = sorted({0, *(int(np.searchsorted(elapsed_since, e, side="right")) for e in edges), len(log)})

    started = time.perf_counter()
    parts: list[RunResult] = []
    solved = np.zeros((0, 3))
    anchors: list[dict] = []
    anchor_map: tuple[np.ndarray, np.ndarray] | None = None
    for j, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])):
        if j == 0:
            filt = _restarted(slam)
        else:
            filt = _restarted(slam, seed=segment_seed(slam.seed, j), start_pose=solved[-1],
                              landmark_map=anchor_map, landmark_map_covariance=anchor_cov)
        part = filt.run(log.window(a, b, start_pose=None if j == 0 else solved[-1]))
        parts.append(part)
        if b == len(log):
            break
        # The previous anchor's solution (steps before `a`), then this segment's estimates.
        initial = np.vstack([solved, part.estimates])
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            sm = smooth(log.window(0, b), initial=initial, max_iterations=max_iterations)
        solved = np.asarray(sm.estimates)
        anchor_map = (np.asarray(sm.landmark_ids), np.asarray(sm.landmarks))
        if landmark_variance is None:
            # Every landmark the smoother solved is in the segment's map: it was given to the
            # segment (solved at an earlier anchor) or first seen during it.
            cov = dict(zip(part.landmark_ids.tolist(), part.landmark_covariances))
            anchor_cov = np.array([cov[i] for i in anchor_map[0].tolist()]).reshape(-1, 2, 2)
        else:
            anchor_cov = landmark_variance
        anchors.append({"step": b - 1, "time": float(log.times[b - 1]), "iterations": int(sm.stats["iterations"]),
                        "final_cost": float(sm.stats["final_cost"]), "converged": bool(sm.stats["converged"]),
                        "seconds": time.perf_counter() - t0})

    unconverged = [f"{x['time']:.0f} s" for x in anchors if not x["converged"]]
    if unconverged:
        warnings.warn(f"anchored run: the smoother did not converge in {max_iterations} solves at the anchors of "
                      f"{', '.join(unconverged)}; raise max_iterations", RuntimeWarning, stacklevel=2)
    offsets = bounds[: len(parts)]
    stats: dict[str, Any] = {}
    for p in parts:
        for k, v in p.stats.items():
            stats[k] = stats.get(k, 0) + v
    stats["anchors"] = anchors
    history = [p.swarm_history.copy() for p in parts]
    for h, a in zip(history, offsets):
        h[:, 0] += a
    last = parts[-1]
    return RunResult(
        estimates=np.vstack([p.estimates for p in parts]),
        covariances=np.concatenate([p.covariances for p in parts]),
        neff=np.concatenate([p.neff for p in parts]),
        neff_steps=np.concatenate([np.asarray(p.neff_steps) + a for p, a in zip(parts, offsets)]).astype(np.int64),
        resampled=np.concatenate([p.resampled for p in parts]),
        landmarks=last.landmarks,
        landmark_covariances=last.landmark_covariances,
        landmark_ids=last.landmark_ids,
        algorithm=f"anchored-{slam.algorithm}",
        n_particles=slam.n_particles,
        seed=slam.seed,
        elapsed=time.perf_counter() - started,
        swarm_history=np.vstack(history),
        data_association="known",
        stats=stats,
    )
