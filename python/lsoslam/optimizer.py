"""Swarm optimisers: the lion swarm (``LsoOptimizer``), the GFA step (``GfaOptimizer``), a
standard particle swarm (``PsoOptimizer``) and the firefly algorithm (``FireflyOptimizer``).

Each runs as the swarm step of a swarm FastSLAM 2.0 (``FastSlam2(optimizer=...)``) and as a
general optimiser (:meth:`SwarmOptimizer.minimize`). The core validates every parameter and
owns the defaults; the signatures below read them from it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from . import _core
from ._validate import as_array

BUILTIN_OBJECTIVES = ("sphere", "rosenbrock", "rastrigin", "ackley")


@dataclass(frozen=True)
class OptimizeResult:
    """What :meth:`SwarmOptimizer.minimize` found.

    Attributes
    ----------
    x : ndarray, shape (D,)
        The best position.
    fun : float
        The objective at ``x``.
    history : dict of ndarray, each shape (iterations,)
        ``best`` and ``mean`` objective of the population and its ``diversity`` (mean distance
        from the centroid) after each iteration.
    evaluations : int
        Objective evaluations, including the initial pride.
    """

    x: np.ndarray
    fun: float
    history: dict
    evaluations: int


class SwarmOptimizer:
    """Base of the swarm optimisers: a core optimiser built by name from its parameters.

    Parameters are validated by the core (a value out of its domain is a ``ValueError``
    naming it) and read back as attributes (``opt.iterations``). Subclasses only declare
    their signature; :meth:`defaults` gives the core's defaults.
    """

    #: The core's name of the optimiser; the filter's algorithm is ``f"{name}-fastslam2"``.
    name: ClassVar[str] = ""

    def __init__(self, **params: Any) -> None:
        core = _core.SwarmOptimizer(self.name, params)
        object.__setattr__(self, "_core", core)
        # The values as the core read them: plain Python numbers, defaults filled in.
        object.__setattr__(self, "_params", core.parameters)

    @classmethod
    def defaults(cls) -> dict:
        """The core's default parameters, by name."""
        return dict(_core.optimizer_defaults(cls.name))

    @property
    def parameters(self) -> dict:
        """Every parameter of this optimiser as the core read it."""
        return dict(self._params)

    def __getattr__(self, key: str) -> Any:
        params = self.__dict__.get("_params")
        if params is not None and key in params:
            return params[key]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {key!r}")

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is immutable: build a new one with {key}={value!r}")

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
            The search box (finite, ``lower < upper``); the initial population is uniform in
            it and moves are clipped to it.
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
        if isinstance(f, str):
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
        return dict(self._params)

    def __setstate__(self, state: dict) -> None:
        SwarmOptimizer.__init__(self, **state)

    def __copy__(self) -> SwarmOptimizer:
        return self

    def __deepcopy__(self, memo: dict) -> SwarmOptimizer:
        return self

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and other.parameters == self.parameters  # type: ignore[attr-defined]

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.parameters.items())
        return f"{type(self).__name__}({args})"


_LSO = _core.optimizer_defaults("lso")
_GFA = _core.optimizer_defaults("gfa")
_PSO = _core.optimizer_defaults("pso")
_FIREFLY = _core.optimizer_defaults("firefly")


class LsoOptimizer(SwarmOptimizer):
    """Lion swarm optimisation (Liu et al.; the paper's Sections 3 and 4).

    Parameters
    ----------
    n_lions : int
        Pride size for :meth:`minimize` (>= 2). Default 30. As a FastSLAM swarm step the
        pride is the particle set and this is not used.
    iterations : int
        Iterations ``T`` (>= 0). Default 10; 0 makes ``FastSlam2(optimizer=...)`` exactly
        FastSLAM 2.0. The paper gives no value.
    mode : {"paper", "original"}
        ``"paper"`` (default): the paper's Section 4: king line search (eq. 10), lioness
        crossover (eqs. 11-12), cubs toward the king (eq. 13). ``"original"``: LSO as in the
        paper's Section 3 (eqs. 6-9).
    variant : {"faithful", "invariant"}
        ``"faithful"`` (default): moves ``c (1 + alpha gamma)`` as written, whose spread grows
        with the distance from the coordinate origin. ``"invariant"``: ``c + alpha gamma``,
        the same wherever the problem sits.
    roles : {"fitness", "weight"}
        What ranks the lions into king, lionesses and cubs: this iteration's fitness (default)
        or, as the paper words it, the particles' importance weights (fitness in
        :meth:`minimize`, which has none).
    lionesses : {"fixed", "drawn"}
        ``"fixed"`` (default): ``adult_fraction`` of the pride; ``"drawn"``: a fraction drawn
        uniformly in (0, 0.5) per call, as Section 3 states it.
    king_set : {"per-dimension", "joint"}
        Eq. (10)'s ``x +- j Delta``: along each dimension in turn (default), or in every
        dimension at once, the text's "set with the number N + 1".
    crossover_rule : {"blend", "probability"}
        ``"blend"`` (default): ``crossover`` is a fixed blend of each lioness pair;
        ``"probability"``: the crossover probability the text calls it (a pair is crossed with
        that probability, by a blend weight drawn in [0, 1]).
    cub_schedule : {"from-zero", "from-one"}
        ``t`` in the cubs' ``alpha_c = step (T - t) / T``: ``0..T-1`` (default; never 0) or
        ``1..T`` (0 at the last iteration).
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

    name = "lso"

    def __init__(
        self,
        n_lions: int = _LSO["n_lions"],
        iterations: int = _LSO["iterations"],
        *,
        mode: str = _LSO["mode"],
        variant: str = _LSO["variant"],
        roles: str = _LSO["roles"],
        lionesses: str = _LSO["lionesses"],
        king_set: str = _LSO["king_set"],
        crossover_rule: str = _LSO["crossover_rule"],
        cub_schedule: str = _LSO["cub_schedule"],
        adult_fraction: float = _LSO["adult_fraction"],
        step_fraction: float = _LSO["step_fraction"],
        crossover: float = _LSO["crossover"],
        king_step_fraction: float = _LSO["king_step_fraction"],
        king_step_max: float = _LSO["king_step_max"],
        seed: int = _LSO["seed"],
    ) -> None:
        super().__init__(
            n_lions=n_lions,
            iterations=iterations,
            mode=mode,
            variant=variant,
            roles=roles,
            lionesses=lionesses,
            king_set=king_set,
            crossover_rule=crossover_rule,
            cub_schedule=cub_schedule,
            adult_fraction=adult_fraction,
            step_fraction=step_fraction,
            crossover=crossover,
            king_step_fraction=king_step_fraction,
            king_step_max=king_step_max,
            seed=seed,
        )

    @classmethod
    def literal(cls, **overrides: Any) -> "LsoOptimizer":
        """The paper's words taken literally where the code's defaults read them otherwise:
        roles by weight, the share of lionesses drawn in (0, 0.5), the king's set of N + 1
        joint points, ``a`` as a crossover probability, the cubs' disturbance reaching 0.
        Any parameter can still be given (``overrides``)."""
        return cls(**{**LITERAL_READING, **overrides})


#: The options of :meth:`LsoOptimizer.literal`.
LITERAL_READING = {"roles": "weight", "lionesses": "drawn", "king_set": "joint", "crossover_rule": "probability",
                   "cub_schedule": "from-one"}


class GfaOptimizer(SwarmOptimizer):
    """The gravitational-field step of GFA-FastSLAM 2.0 (the paper's reference [33]).

    **A reconstruction** from the paper's description, since [33]'s equations are not
    public: the heaviest particle (the "central dust") attracts every other by a movement
    factor ``lambda = attraction (1 - m_i / m_c) U(0, 1)`` and a rotation by
    ``phi = rotation (T - t) / T U(-1, 1)`` about it; headings blend toward the centre's by
    ``lambda``; a particle closer than ``min_radius`` is pushed out to it; a move is kept
    only if it raises the particle's fitness (likelihood under its own map). In a filter the
    masses are the particles' weights; in :meth:`minimize` the fitness rescaled between the
    worst and the best member, the rotation acting in the plane of the first two dimensions.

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
    population : int
        Population size for :meth:`minimize` (>= 2). Default 30; not used in a filter.
    seed : int
    """

    name = "gfa"

    def __init__(
        self,
        iterations: int = _GFA["iterations"],
        *,
        attraction: float = _GFA["attraction"],
        rotation: float = _GFA["rotation"],
        min_radius: float = _GFA["min_radius"],
        population: int = _GFA["population"],
        seed: int = _GFA["seed"],
    ) -> None:
        super().__init__(
            iterations=iterations,
            attraction=attraction,
            rotation=rotation,
            min_radius=min_radius,
            population=population,
            seed=seed,
        )


class PsoOptimizer(SwarmOptimizer):
    """Particle swarm optimisation: the global-best swarm of Kennedy and Eberhart with Clerc
    and Kennedy's constriction coefficients, as in the PSO-FastSLAM variants the paper cites
    (its references 18 and 25).

    Each member keeps a velocity (zero at the start) and its best position ``p``; per
    iteration and dimension ``v = w v + c1 r1 (p - x) + c2 r2 (g - x)``, clamped to
    ``+-velocity_fraction (high - low)`` of the search box (the bounds, or the particle set's
    bounding box), and ``x = x + v``; headings move on the circle. As a FastSLAM swarm step
    the sampled poses are the swarm and the fitness is the likelihood under each particle's
    own map, as for LSO; each particle ends at its best position.

    Parameters
    ----------
    swarm_size : int
        Swarm size for :meth:`minimize` (>= 2). Default 30; not used in a filter.
    iterations : int
        Iterations (>= 0). Default 10; 0 makes the filter exactly FastSLAM 2.0.
    inertia : float
        ``w`` in [0, 1]. Default 0.7298.
    cognitive, social : float
        ``c1`` and ``c2``, >= 0. Default 1.49618 each.
    velocity_fraction : float
        Velocity limit as a fraction of the search box, > 0. Default 0.2.
    seed : int
    """

    name = "pso"

    def __init__(
        self,
        swarm_size: int = _PSO["swarm_size"],
        iterations: int = _PSO["iterations"],
        *,
        inertia: float = _PSO["inertia"],
        cognitive: float = _PSO["cognitive"],
        social: float = _PSO["social"],
        velocity_fraction: float = _PSO["velocity_fraction"],
        seed: int = _PSO["seed"],
    ) -> None:
        super().__init__(
            swarm_size=swarm_size,
            iterations=iterations,
            inertia=inertia,
            cognitive=cognitive,
            social=social,
            velocity_fraction=velocity_fraction,
            seed=seed,
        )


class FireflyOptimizer(SwarmOptimizer):
    """The firefly algorithm (Yang 2009), the optimiser of the firefly-optimised FastSLAM the
    paper cites (its reference 29).

    A firefly's brightness is its fitness. Per iteration each firefly moves toward every
    brighter one, ``x_i += attractiveness exp(-absorption r^2) (x_j - x_i)`` with ``r`` the
    distance in widths of the search box (the bounds, or the particle set's bounding box),
    then takes a random step ``randomness * randomness_decay**t`` of the box width times
    ``U(-1/2, 1/2)``; headings move on the circle. As a FastSLAM swarm step the sampled poses
    are the swarm and the fitness is the likelihood under each particle's own map, as for LSO;
    each particle ends at the best position it visited.

    Parameters
    ----------
    swarm_size : int
        Swarm size for :meth:`minimize` (>= 2). Default 30; not used in a filter.
    iterations : int
        Iterations (>= 0). Default 10; 0 makes the filter exactly FastSLAM 2.0.
    attractiveness : float
        ``beta0`` in [0, 1]: the pull at distance zero. Default 1.
    absorption : float
        ``gamma`` >= 0 on the box-normalised squared distance. Default 1.
    randomness : float
        ``alpha0`` >= 0, the random step as a fraction of the box width. Default 0.2.
    randomness_decay : float
        ``delta`` in (0, 1], the random step's factor per iteration. Default 0.97.
    seed : int
    """

    name = "firefly"

    def __init__(
        self,
        swarm_size: int = _FIREFLY["swarm_size"],
        iterations: int = _FIREFLY["iterations"],
        *,
        attractiveness: float = _FIREFLY["attractiveness"],
        absorption: float = _FIREFLY["absorption"],
        randomness: float = _FIREFLY["randomness"],
        randomness_decay: float = _FIREFLY["randomness_decay"],
        seed: int = _FIREFLY["seed"],
    ) -> None:
        super().__init__(
            swarm_size=swarm_size,
            iterations=iterations,
            attractiveness=attractiveness,
            absorption=absorption,
            randomness=randomness,
            randomness_decay=randomness_decay,
            seed=seed,
        )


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
