"""`RunResult`: what a filter recorded over a whole log; `UpdateReport`: what one update did."""

from __future__ import annotations

from dataclasses import dataclass, field

from typing import Any

import numpy as np

__all__ = ["RunResult", "UpdateReport"]


@dataclass(frozen=True, eq=False)
class RunResult:
    """The outputs of :meth:`FastSlam2.run` (and of every filter's ``run``).

    Attributes
    ----------
    estimates : ndarray, shape (T, 3)
        Pose estimate after each control step: weighted mean position, circular weighted
        mean heading.
    covariances : ndarray, shape (T, 3, 3)
        Covariance of each estimate (weighted particle spread plus the particles' own
        predicted pose covariances).
    neff : ndarray, shape (U,)
        Effective sample size ``1 / sum(w**2)`` at each update that changed the weights
        (an observation of an already mapped landmark), before resampling.
    neff_steps : ndarray, shape (U,)
        Control step of each ``neff`` entry.
    resampled : ndarray of bool, shape (U,)
        Whether the set was resampled at that update.
    landmarks : ndarray, shape (L, 2)
        Final map: per landmark, the weighted mean of the particles' estimates.
    landmark_covariances : ndarray, shape (L, 2, 2)
        Covariance of each map estimate (moment-matched mixture).
    landmark_ids : ndarray of int64, shape (L,)
        Landmark id of each map row, in the order first seen.
    algorithm : str
        Which filter produced it.
    n_particles : int
    seed : int
    elapsed : float
        Wall time of the run (s).
    data_association : str
        ``"known"`` or ``"ml"``; with ``"ml"`` the map is the best particle's and its ids
        are its own slot numbers, not the log's landmark ids.
    swarm_history : ndarray, shape (S, 5)
        LSO / GFA-FastSLAM 2.0: one row per swarm iteration, ``[step, iteration,
        best_fitness, mean_fitness, diversity]`` (fitness: log-likelihood under the
        particles' own maps; diversity: mean distance of the poses from their centroid).
        Empty, shape (0, 5), without an optimiser.
    stats : dict
        Counters: ``resamples``, ``degenerate_resets`` (updates after which every weight
        had underflowed and weights were reset to uniform), ``skipped_ekf_steps``.
    """

    estimates: np.ndarray
    covariances: np.ndarray
    neff: np.ndarray
    neff_steps: np.ndarray
    resampled: np.ndarray
    landmarks: np.ndarray
    landmark_covariances: np.ndarray
    landmark_ids: np.ndarray
    algorithm: str
    n_particles: int
    seed: int
    elapsed: float
    swarm_history: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))
    data_association: str = "known"
    stats: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.estimates.shape[0])

    def __repr__(self) -> str:
        # A summary, not the arrays: a REPL shows it on one line.
        return (f"RunResult({self.algorithm!r}, n_particles={self.n_particles}, seed={self.seed}, "
                f"steps={len(self)}, landmarks={len(self.landmarks)}, updates={len(self.neff)}, "
                f"data_association={self.data_association!r}, elapsed={self.elapsed:.3g} s)")


class UpdateReport(dict):
    """What one :meth:`FastSlam2.update` did: a dict with a one-line repr.

    Keys (read as ``report["neff"]``, as any dict): ``n_known``, ``n_new``, ``neff`` (None
    when the weights did not change), ``resampled``, ``degenerate``; EKF-SLAM's have its own
    counts. The repr is one line, so a step loop typed at a REPL prints one short line per
    update (assign it, ``_ = slam.update(z)``, to print nothing).
    """

    def __repr__(self) -> str:
        return f"UpdateReport({', '.join(f'{k}={_short(v)}' for k, v in self.items())})"


def _short(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, np.ndarray):
        return f"<array {value.shape}>"
    return repr(value)
