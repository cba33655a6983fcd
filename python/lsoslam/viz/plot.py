"""Static figures with matplotlib: trajectories and maps with covariance ellipses, Neff and
error over time, and comparisons across algorithms and particle counts (the paper's Figures
4 to 6). Every ``plot_*`` function follows matplotlib's habits: it draws into the ``ax`` it is
given, else into pyplot's current Axes (``plt.gca()``, a new figure if there is none), and
returns that Axes; save with ``ax.figure.savefig(path)`` (or :func:`save`, which also applies
``tight_layout``). Maps are drawn with y up and equal aspect. The studies, which write files
and should leave pyplot's figures alone, pass an Axes from :func:`offscreen_axes`.

Covariance ellipses are drawn at a stated confidence: the 2-D region holding that probability
of a Gaussian, scale ``k = sqrt(-2 ln(1 - confidence))`` (the chi-square quantile with 2
degrees of freedom; 2.448 for 95%).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

#: Default confidence of covariance ellipses.
CONFIDENCE = 0.95


def ellipse_scale(confidence: float = CONFIDENCE) -> float:
    """``k`` such that ``d' P^-1 d <= k^2`` holds ``confidence`` of a 2-D Gaussian."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: expected a probability in (0, 1), got {confidence}")
    return math.sqrt(-2.0 * math.log1p(-confidence))


def covariance_ellipse(mean: Any, cov: Any, confidence: float = CONFIDENCE, points: int = 64) -> np.ndarray:
    """Boundary of the ``confidence`` region of ``N(mean, cov)`` in 2-D, shape (points + 1, 2)
    (closed)."""
    mean = np.asarray(mean, dtype=float).reshape(2)
    cov = np.asarray(cov, dtype=float).reshape(2, 2)
    values, vectors = np.linalg.eigh(0.5 * (cov + cov.T))
    radii = ellipse_scale(confidence) * np.sqrt(np.clip(values, 0.0, None))
    t = np.linspace(0.0, 2.0 * np.pi, points + 1)
    circle = np.stack([np.cos(t), np.sin(t)], axis=1)
    return mean + (circle * radii) @ vectors.T


def ensure_axes(ax: Any = None, figsize: tuple[float, float] = (8, 5)) -> Any:
    """``ax`` itself, or pyplot's current Axes when ``ax`` is None (``plt.gca()``; when no
    figure is open, one of ``figsize`` is made first). Every ``plot_*`` function here starts
    from it, so a call without ``ax`` shows up in a notebook or ``plt.show()``."""
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    if not plt.get_fignums():
        plt.figure(figsize=figsize)
    return plt.gca()


def offscreen_axes(figsize: tuple[float, float] = (8, 5)) -> Any:
    """The Axes of a new ``figsize`` figure on its own Agg canvas, outside pyplot: for code
    that only saves the figure to a file (the studies), and must not leave figures open in
    pyplot's global state."""
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig.subplots()


def plot_map(
    true_poses: Any,
    landmarks: Any,
    estimates: Mapping[str, Mapping[str, Any]] | None = None,
    *,
    ax: Any = None,
    confidence: float | None = CONFIDENCE,
    title: str | None = None,
    walls: Any = None,
) -> Any:
    """True trajectory and landmarks, and per label an estimated trajectory and map.

    Parameters
    ----------
    true_poses : array_like, shape (T, 3) or (T, 2)
    landmarks : array_like, shape (M, 2)
    estimates : mapping label -> dict
        Each with ``"poses"`` (T, 3) and optionally ``"landmarks"`` (L, 2) and
        ``"landmark_covariances"`` (L, 2, 2) (ellipses at ``confidence``; None: none).
    ax : matplotlib Axes, optional
        Drawn into; default ``plt.gca()``.
    confidence : float or None
        Probability of the ellipses; None draws none.
    title : str, optional
    walls : array_like, shape (S, 2, 2), optional
        Wall segments to draw (grey), as in :class:`lsoslam.scenarios.Scenario`.

    Returns
    -------
    matplotlib Axes
    """
    ax = ensure_axes(ax, (8, 8))
    if walls is not None:
        for k, (a, b) in enumerate(np.asarray(walls, dtype=float).reshape(-1, 2, 2)):
            ax.plot([a[0], b[0]], [a[1], b[1]], "-", color="0.55", lw=2.0, label="walls" if k == 0 else None)
    truth = np.asarray(true_poses, dtype=float)
    lm = np.asarray(landmarks, dtype=float).reshape(-1, 2)
    ax.plot(truth[:, 0], truth[:, 1], "k-", lw=1.5, label="true trajectory")
    if len(lm):
        ax.plot(lm[:, 0], lm[:, 1], "k*", ms=9, label="true landmarks")
    markers = ("o", "s", "^", "v", "D")
    for k, (label, est) in enumerate((estimates or {}).items()):
        poses = np.asarray(est["poses"], dtype=float)
        (line,) = ax.plot(poses[:, 0], poses[:, 1], lw=0.9, label=f"{label} trajectory")
        colour = line.get_color()
        if est.get("landmarks") is not None and len(est["landmarks"]):
            m = np.asarray(est["landmarks"], dtype=float)
            ax.plot(m[:, 0], m[:, 1], markers[k % len(markers)], mfc="none", color=colour, label=f"{label} map")
            covs = est.get("landmark_covariances")
            if confidence is not None and covs is not None:
                for mean, cov in zip(m, np.asarray(covs, dtype=float)):
                    e = covariance_ellipse(mean, cov, confidence)
                    ax.plot(e[:, 0], e[:, 1], lw=0.7, color=colour)
    ax.set_aspect("equal", adjustable="datalim")
    note = f"; ellipses {100 * confidence:g}%" if confidence is not None and estimates else ""
    ax.set(xlabel="x (m)", ylabel="y (m)", title=(title or "trajectories and maps") + note)
    ax.legend(fontsize=8)
    return ax


def plot_run(log: Any, *results: Any, ax: Any = None, confidence: float | None = CONFIDENCE, dead_reckoning: bool = False, title: str | None = None) -> Any:
    """:func:`plot_map` of a :class:`~lsoslam.Log` and any number of its
    :class:`~lsoslam.RunResult`s (labelled by the registry's label, ``"FastSLAM 2.0"``), optionally with dead reckoning.
    The true trajectory is drawn only where the log has a pose reference
    (``Log.truth_valid``); a simulated scenario's walls (``log.metadata["walls"]``) are drawn too."""
    from ..algorithms import label as algorithm_label
    from ..metrics import reference_poses

    estimates: dict[str, dict] = {}
    if dead_reckoning:
        estimates["dead reckoning"] = {"poses": log.dead_reckoning()}
    for res in results:
        name = algorithm_label(res.algorithm)
        label = name if name not in estimates else f"{name} (seed {res.seed}, N {res.n_particles})"
        estimates[label] = {"poses": res.estimates, "landmarks": res.landmarks, "landmark_covariances": res.landmark_covariances}
    return plot_map(reference_poses(log), log.landmarks, estimates, ax=ax, confidence=confidence, title=title,
                    walls=log.metadata.get("walls"))


def plot_neff(neff: Mapping[str, Any], *, ax: Any = None, n_particles: int | None = None, title: str | None = None) -> Any:
    """Neff per weighted update for each label, with each mean as a dashed line.

    Neff exists only at the updates that change the weights, so it is drawn per update (a
    line through the steps between updates would show values never computed).
    """
    ax = ensure_axes(ax, (8, 4))
    for k, (label, values) in enumerate(neff.items()):
        v = np.asarray(values, dtype=float)
        colour = f"C{k}"
        ax.plot(np.arange(1, len(v) + 1), v, lw=0.7, color=colour, label=f"{label} (mean {v.mean():.1f})")
        ax.axhline(v.mean(), color=colour, ls="--", lw=1.2)
    if n_particles is not None:
        ax.axhline(n_particles, color="0.5", lw=0.8)
    ax.set(xlabel="weighted update", ylabel="Neff", title=title or "effective sample size")
    ax.legend()
    return ax


def plot_error(errors: Mapping[str, Any], *, times: Any = None, ax: Any = None, bound: Any = None, bound_label: str = "bound", ylabel: str = "position error (m)", title: str | None = None) -> Any:
    """Error per control step (or against ``times``) for each label; ``bound`` (T,) draws a
    reference such as a lower bound."""
    ax = ensure_axes(ax, (8, 4))
    for label, values in errors.items():
        v = np.asarray(values, dtype=float)
        x = np.arange(len(v)) if times is None else np.asarray(times, dtype=float)
        ax.plot(x, v, lw=0.8, label=label)
    if bound is not None:
        b = np.asarray(bound, dtype=float)
        x = np.arange(len(b)) if times is None else np.asarray(times, dtype=float)
        ax.plot(x, b, "k--", lw=1.0, label=bound_label)
    ax.set(xlabel="control step" if times is None else "time (s)", ylabel=ylabel, title=title or "error over time")
    ax.legend()
    return ax


def plot_comparison(rows: Sequence[Mapping[str, Any]], *, metric: str = "mean_localization_error", ax: Any = None, ylabel: str | None = None, title: str | None = None) -> Any:
    """A metric against the particle count per algorithm, with 95% intervals, from rows with
    ``algorithm``, ``particles``, ``metric`` and ``metric + "_ci95"`` (as
    :meth:`ExperimentResult.table2` returns)."""
    ax = ensure_axes(ax, (7, 4.5))
    algorithms = list(dict.fromkeys(r["algorithm"] for r in rows))
    for alg in algorithms:
        sel = sorted((r for r in rows if r["algorithm"] == alg), key=lambda r: r["particles"])
        n = np.array([r["particles"] for r in sel], dtype=float)
        y = np.array([r[metric] for r in sel], dtype=float)
        e = np.array([r.get(f"{metric}_ci95", np.nan) for r in sel], dtype=float)
        ax.errorbar(n, y, yerr=np.nan_to_num(e), marker="o", capsize=3, label=alg)
    ax.set(xlabel="particles", ylabel=ylabel or metric.replace("_", " "), title=title or f"{metric.replace('_', ' ')}, mean and 95% interval")
    ax.legend()
    return ax


def save(ax: Any, path: Any, dpi: int = 120) -> Any:
    """Save the figure of ``ax`` to ``path`` (format by extension) after ``tight_layout``;
    returns the path. The same as ``ax.figure.tight_layout(); ax.figure.savefig(path,
    dpi=dpi)``."""
    fig = ax.figure
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path
