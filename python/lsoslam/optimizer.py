"""Swarm optimisers: the lion swarm (``LsoOptimizer``) and the GFA step (``GfaOptimizer``).

Both run as the swarm step of LSO- and GFA-FastSLAM 2.0 (``FastSlam2(optimizer=...)``), and
``LsoOptimizer`` also as a general optimiser (:meth:`LsoOptimizer.minimize`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _core
from ._validate import as_array, as_choice, as_float, as_int, as_seed

BUILTIN_OBJECTIVES = ("sphere", "rosenbrock", "rastrigin", "ackley")


@dataclass(frozen=True)
class OptimizeResult:
    """What :meth:`LsoOptimizer.minimize` found.

    Attributes
    ----------
    x : ndarray, shape (D,)
        The best position.
    fun : float
        The objective at ``x``.
    history : dict of ndarray, each shape (iterations,)
        ``best`` and ``mean`` objective of the pride and its ``diversity`` (mean distance
        from the centroid) after each iteration.
    evaluations : int
        Objective evaluations, including the initial pride.
    """

    x: np.ndarray
    fun: float
    history: dict
    evaluations: int


class LsoOptimizer:
    """Lion swarm optimisation (Liu et al.; the paper's Sections 3 and 4).

    Parameters
    ----------
    n_lions : int
        Pride size for :meth:`minimize` (>= 2). Default 30. As a FastSLAM swarm step the
        pride is the particle set and this is not used.
    iterations : int
        Iterations ``T`` (>= 0). Default 10; 0 makes ``FastSlam2(optimizer=...)`` exactly
        FastSLAM 2.0. The paper gives no value; 10 inner iterations cost about as much as
        the FastSLAM 2.0 update itself at 100 particles.
    mode : {"paper", "original"}
        ``"paper"`` (default): the paper's Section 4: king line search (eq. 10), lioness
        crossover (eqs. 11-12), cubs toward the king (eq. 13). ``"original"``: LSO as in the
        paper's Section 3 (eqs. 6-9).
    variant : {"faithful", "invariant"}
        ``"faithful"`` (default): moves ``c (1 + alpha gamma)`` as written, whose spread grows
        with the distance from the coordinate origin. ``"invariant"``: ``c + alpha gamma``,
        the same wherever the problem sits.
    adult_fraction : float
        Fraction ``beta`` of lionesses, in [0, 0.5]. Default 0.2.
    step_fraction : float
        ``step = step_fraction * (high - low)`` per dimension, > 0. Default 0.1.
    crossover : float
        ``a`` of eqs. (11-12), in [0, 1]. Default 0.7 (the paper's).
    king_step_fraction : float
        ``Delta = king_step_fraction * high`` in eq. (10), > 0. Default 1e-4 (the paper's).
    king_step_max : float
        ``Delta_max`` of eq. (10), > 0, in the search space's units. Default ``inf`` (the
        paper gives no value).
    seed : int
        Seed of the optimiser's stream.
    """

    def __init__(
        self,
        n_lions: int = 30,
        iterations: int = 10,
        *,
        mode: str = "paper",
        variant: str = "faithful",
        adult_fraction: float = 0.2,
        step_fraction: float = 0.1,
        crossover: float = 0.7,
        king_step_fraction: float = 1e-4,
        king_step_max: float = math.inf,
        seed: int = 0,
    ) -> None:
        self.n_lions = as_int(n_lions, "n_lions", minimum=2, maximum=10_000_000)
        self.iterations = as_int(iterations, "iterations", minimum=0, maximum=1_000_000)
        self.mode = as_choice(mode, "mode", ("paper", "original"))
        self.variant = as_choice(variant, "variant", ("faithful", "invariant"))
        self.adult_fraction = as_float(adult_fraction, "adult_fraction", low=0.0, high=0.5)
        self.step_fraction = as_float(step_fraction, "step_fraction", low=0.0, low_open=True)
        self.crossover = as_float(crossover, "crossover", low=0.0, high=1.0)
        self.king_step_fraction = as_float(king_step_fraction, "king_step_fraction", low=0.0, low_open=True)
        if isinstance(king_step_max, bool) or not isinstance(king_step_max, (int, float)) or not king_step_max > 0:
            raise ValueError(f"king_step_max: expected a number > 0 (inf allowed), got {king_step_max!r}")
        self.king_step_max = float(king_step_max)
        self.seed = as_seed(seed)
        self._core = _core.LsoOptimizer(
            self.n_lions,
            self.iterations,
            self.mode,
            self.variant,
            self.adult_fraction,
            self.step_fraction,
            self.crossover,
            self.king_step_fraction,
            self.king_step_max,
            self.seed,
        )

    def minimize(
        self,
        f: str | Callable[[np.ndarray], Any],
        lower: Any,
        upper: Any,
        observer: Callable[[dict], None] | None = None,
    ) -> OptimizeResult:
        """Minimise ``f`` over the box ``[lower, upper]``.

        Parameters
        ----------
        f : str or callable
            A built-in objective evaluated in Rust (``"sphere"``, ``"rosenbrock"``,
            ``"rastrigin"``, ``"ackley"``), or a callable taking an ``(n, D)`` array of
            candidates and returning ``(n,)`` objective values.
        lower, upper : array_like, shape (D,)
            The search box (finite, ``lower < upper``); the initial pride is uniform in it
            and moves are clipped to it.
        observer : callable, optional
            Called after every iteration with a dict ``iteration, best_fitness,
            mean_fitness, diversity, evaluations`` (fitness is minus the objective).
            Python callables only.

        Returns
        -------
        OptimizeResult
        """
        lo = as_array(lower, "lower", (None,))
        hi = as_array(upper, "upper", (lo.shape[0],))
        if lo.shape[0] == 0 or (lo >= hi).any():
            raise ValueError("lower, upper: expected at least one dimension and lower < upper in each")
        with np.errstate(over="ignore"):
            if not np.isfinite(hi - lo).all():
                raise ValueError("lower, upper: expected a box whose width upper - lower is finite in each dimension")
        if isinstance(f, str):
            as_choice(f, "f", BUILTIN_OBJECTIVES)
            if observer is not None:
                raise ValueError("observer: only supported with a Python callable objective")
            out = self._core.minimize_builtin(f, lo, hi)
        elif callable(f):
            out = self._core.minimize_callable(_checked_objective(f), lo, hi, observer)
        else:
            raise ValueError(f"f: expected a callable or one of {BUILTIN_OBJECTIVES}, got {f!r}")
        history = {k: out[k] for k in ("best", "mean", "diversity")}
        return OptimizeResult(x=out["x"], fun=float(out["fun"]), history=history, evaluations=int(out["evaluations"]))

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "_core"}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state.pop("n_lions"), state.pop("iterations"), **state)

    def __repr__(self) -> str:
        return f"LsoOptimizer(n_lions={self.n_lions}, iterations={self.iterations}, mode={self.mode!r}, variant={self.variant!r}, seed={self.seed})"


def _checked_objective(f: Callable[[np.ndarray], Any]) -> Callable[[np.ndarray], np.ndarray]:
    """``f`` with its values checked like every other input: real numbers, shape (n,)."""

    def checked(x: np.ndarray) -> np.ndarray:
        values = np.asarray(f(x))
        if values.dtype.kind not in "fiu":
            raise ValueError(f"f: expected it to return real numbers of shape ({len(x)},), got dtype {values.dtype}")
        if values.shape != (len(x),):
            raise ValueError(f"f: expected it to return shape ({len(x)},), got {values.shape}")
        return values.astype(np.float64, copy=False)

    return checked


class GfaOptimizer:
    """The gravitational-field step of GFA-FastSLAM 2.0 (the paper's reference [33]).

    **A reconstruction** from the paper's description, since [33]'s equations are not
    public: the heaviest particle (the "central dust") attracts every other by a movement
    factor ``lambda = attraction (1 - m_i / m_c) U(0, 1)`` and a rotation by
    ``phi = rotation (T - t) / T U(-1, 1)`` about it; headings blend toward the centre's by
    ``lambda``; a particle closer than ``min_radius`` is pushed out to it; a move is kept
    only if it raises the particle's fitness (likelihood under its own map).

    Parameters
    ----------
    iterations : int
        Iterations (>= 0). Default 5; 0 makes the filter exactly FastSLAM 2.0.
    attraction : float
        ``lambda0`` in [0, 1]. Default 0.5.
    rotation : float
        ``phi0`` (rad), >= 0. Default 0.2.
    min_radius : float
        Repulsion radius (m), >= 0. Default 0.01.
    seed : int
    """

    def __init__(self, iterations: int = 5, *, attraction: float = 0.5, rotation: float = 0.2, min_radius: float = 0.01, seed: int = 0) -> None:
        self.iterations = as_int(iterations, "iterations", minimum=0, maximum=1_000_000)
        self.attraction = as_float(attraction, "attraction", low=0.0, high=1.0)
        self.rotation = as_float(rotation, "rotation", low=0.0)
        self.min_radius = as_float(min_radius, "min_radius", low=0.0)
        self.seed = as_seed(seed)
        self._core = _core.GfaOptimizer(self.iterations, self.attraction, self.rotation, self.min_radius, self.seed)

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "_core"}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state.pop("iterations"), **state)

    def __repr__(self) -> str:
        return f"GfaOptimizer(iterations={self.iterations}, attraction={self.attraction}, rotation={self.rotation}, min_radius={self.min_radius}, seed={self.seed})"
