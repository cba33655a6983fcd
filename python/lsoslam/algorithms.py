"""The algorithm registry: every filter the command line, the studies and the notebooks name.

One entry per algorithm: its canonical name, its label, the names it also answers to, the
filter and optimiser classes that build it, and the optimiser parameters a study may vary
(read from the optimiser's signature, so a default lives in one place). Everything that
names an algorithm (``lsoslam run``, ``compare``, ``sweep``, ``tradeoff``, ``bench``,
``dataset`` and :mod:`lsoslam.studies`) goes through :func:`get`, so adding an optimiser
takes one entry in ``_ENTRIES`` below and nothing else in Python.

Example::

    from lsoslam import algorithms
    lso = algorithms.get("LSO")            # any alias, any case
    slam = lso.make(100, seed=1, iterations=5, n_threads=1)
    slam.algorithm                         # 'lso-fastslam2'
    lso.parameters["step_fraction"]        # 0.1, LsoOptimizer's default
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import re
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Mapping

from ._validate import constructor_keywords

__all__ = ["Algorithm", "check_params", "cli_name", "entries", "get", "label", "names", "resolve"]


@dataclass(frozen=True)
class Algorithm:
    """One registry entry.

    Attributes
    ----------
    name : str
        Canonical name, as :attr:`FastSlam2.algorithm` reports it (``"lso-fastslam2"``).
    label : str
        Human-readable name for tables and legends (``"LSO-FastSLAM 2.0"``).
    short : str
        Compact name for narrow tables (``lsoslam bench``'s first column: ``"lso"``).
    aliases : tuple of str
        Further names :func:`get` accepts. The canonical name, the label and the short name
        are always accepted; matching ignores case, spaces, ``-``, ``_`` and a ``.0``
        after a digit.
    filter_name : str
        The filter class, by its name in the ``lsoslam`` namespace.
    optimizer_name : str or None
        The optimiser class, by its name in the ``lsoslam`` namespace; None for a plain
        filter. Resolved when first used (the package imports this module).
    minimize_only : tuple of str
        Optimiser parameters that apply to ``minimize`` only (the population size: in a
        filter the swarm is the particle set); not :attr:`parameters`.
    cost : float
        Time per particle relative to FastSLAM 2.0, as ``lsoslam bench`` measures it; the
        studies schedule long tasks first with it. Only an ordering hint.
    particle_filter : bool
        Whether the filter is a particle filter. EKF-SLAM is not: :meth:`make` builds it
        without a particle count, seed or thread count (it is deterministic and serial).
    """

    name: str
    label: str
    short: str
    aliases: tuple[str, ...] = ()
    filter_name: str = "FastSlam2"
    optimizer_name: str | None = None
    minimize_only: tuple[str, ...] = ()
    cost: float = 1.0
    particle_filter: bool = True

    @property
    def filter_class(self) -> type:
        """The filter class (``lsoslam.FastSlam1``, ``lsoslam.FastSlam2`` or ``lsoslam.EkfSlam``)."""
        return _resolve_class(self.filter_name, self.name)

    @property
    def optimizer_class(self) -> type | None:
        """The optimiser class, or None for a plain filter.

        Raises
        ------
        ImportError
            If this build of lsoslam has no such class.
        """
        return None if self.optimizer_name is None else _resolve_class(self.optimizer_name, self.name)

    @property
    def parameters(self) -> Mapping[str, Any]:
        """The optimiser's keyword parameters a study may vary, name -> default, in the
        order of its signature: every parameter but ``seed`` (set from the filter's seed)
        and :attr:`minimize_only`. Empty for a plain filter."""
        cls = self.optimizer_class
        if cls is None:
            return MappingProxyType({})
        skip = {"self", "seed", *self.minimize_only}
        params = {
            p.name: p.default
            for p in inspect.signature(cls).parameters.values()
            if p.name not in skip and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
        }
        return MappingProxyType(params)

    @property
    def filter_parameters(self) -> tuple[str, ...]:
        """Keyword arguments :meth:`make` passes on to the filter class (``n_threads``,
        ``data_association``, ...), sorted: its constructor's, but ``n_particles``,
        ``seed`` and ``optimizer``, which :meth:`make` sets."""
        return tuple(sorted(constructor_keywords(self.filter_class) - {"n_particles", "seed", "optimizer"}))

    def make(self, n_particles: int, seed: int, **params: Any) -> Any:
        """A filter of this algorithm.

        Parameters
        ----------
        n_particles : int
            Number of particles (ignored by EKF-SLAM).
        seed : int
            Seed of the filter and of its optimiser (ignored by EKF-SLAM).
        **params
            Optimiser parameters (keys of :attr:`parameters`; the others keep the
            optimiser's defaults) and filter arguments (:attr:`filter_parameters`).
            EKF-SLAM ignores ``n_threads``.

        Returns
        -------
        FastSlam1, FastSlam2 or EkfSlam

        Raises
        ------
        ValueError
            For a parameter that neither the optimiser nor the filter takes, or a value
            they reject.
        """
        swept = self.parameters
        accepted = self.filter_parameters
        if not self.particle_filter:
            params = {k: v for k, v in params.items() if k != "n_threads"}
        optimizer_params = {k: v for k, v in params.items() if k in swept}
        filter_params = {k: v for k, v in params.items() if k not in optimizer_params}
        unknown = sorted(set(filter_params) - set(accepted))
        if unknown:
            raise ValueError(
                f"{self.name}: unknown parameter(s) {', '.join(unknown)}; optimiser parameters: "
                f"{', '.join(swept) or '(none)'}; filter parameters: {', '.join(accepted)}"
            )
        if not self.particle_filter:
            return self.filter_class(**filter_params)
        cls = self.optimizer_class
        if cls is not None:
            filter_params["optimizer"] = cls(**optimizer_params, seed=seed)
        return self.filter_class(n_particles, seed=seed, **filter_params)


# The registry, in the order tables list the algorithms. `cost`: rough per-particle time
# over FastSLAM 2.0's at 100 particles with the optimisers' default iterations, as
# `lsoslam bench` shows it; it orders work and affects no result.
_ENTRIES: tuple[Algorithm, ...] = (
    Algorithm("fastslam1", "FastSLAM 1.0", "fastslam1", aliases=("fs1",), filter_name="FastSlam1"),
    Algorithm("fastslam2", "FastSLAM 2.0", "fastslam2", aliases=("fs2",)),
    Algorithm("lso-fastslam2", "LSO-FastSLAM 2.0", "lso", aliases=("lso-fs2",), optimizer_name="LsoOptimizer",
              minimize_only=("n_lions",), cost=10.0),
    Algorithm("gfa-fastslam2", "GFA-FastSLAM 2.0", "gfa", aliases=("gfa-fs2",), optimizer_name="GfaOptimizer",
              minimize_only=("population",), cost=3.0),
    Algorithm("pso-fastslam2", "PSO-FastSLAM 2.0", "pso", aliases=("pso-fs2",), optimizer_name="PsoOptimizer",
              minimize_only=("swarm_size",), cost=4.0),
    Algorithm("firefly-fastslam2", "Firefly-FastSLAM 2.0", "firefly", aliases=("firefly-fs2", "fa-fastslam2"),
              optimizer_name="FireflyOptimizer", minimize_only=("swarm_size",), cost=4.0),
    # The joint-Gaussian reference: one state whatever the particle count, so the studies
    # that vary N (bench, tradeoff) leave it out of their defaults (names(particles=True)).
    Algorithm("ekf-slam", "EKF-SLAM", "ekf", aliases=("ekfslam",), filter_name="EkfSlam", cost=0.1,
              particle_filter=False),
)


def _key(name: str) -> str:
    """The form names are matched in: lower case, without separators, ``2.0`` as ``2``."""
    key = re.sub(r"[\s_\-]+", "", str(name).lower())
    return re.sub(r"(\d)\.0(?!\d)", r"\1", key)


def _index(entries: tuple[Algorithm, ...]) -> dict[str, Algorithm]:
    index: dict[str, Algorithm] = {}
    for entry in entries:
        for alias in (entry.name, entry.label, entry.short, *entry.aliases):
            other = index.setdefault(_key(alias), entry)
            if other is not entry:
                raise ValueError(f"algorithm registry: {alias!r} names both {other.name} and {entry.name}")
    return index


_BY_KEY = _index(_ENTRIES)


def get(name: str | Algorithm) -> Algorithm:
    """The entry of an algorithm given by its canonical name, label, short name or alias.

    Parameters
    ----------
    name : str or Algorithm
        E.g. ``"lso-fastslam2"``, ``"LSO"``, ``"lso_fastslam2"``, ``"FastSLAM 2.0"``. An
        entry is returned as it is.

    Returns
    -------
    Algorithm

    Raises
    ------
    ValueError
        For a name no entry answers to; the message lists the canonical names.
    """
    if isinstance(name, Algorithm):
        return name
    entry = _BY_KEY.get(_key(name)) if isinstance(name, str) else None
    if entry is None:
        raise ValueError(f"algorithm: expected one of {', '.join(names())} (or an alias), got {name!r}")
    return entry


def resolve(name: str | Algorithm) -> str:
    """The canonical name of an algorithm given by any name :func:`get` accepts."""
    return get(name).name


def cli_name(text: str) -> str:
    """:func:`resolve` as an argparse ``type=``: the canonical name, or a usage error that
    lists the valid names."""
    try:
        return resolve(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def label(name: str) -> str:
    """The label of an algorithm, or ``name`` itself if no entry answers to it (tables also
    list references such as EKF-SLAM that are not filters of the registry)."""
    try:
        return get(name).label
    except ValueError:
        return name


def names(particles: bool = False) -> tuple[str, ...]:
    """The canonical names, in registry order; with ``particles``, the particle filters'
    only (what a study over particle counts runs by default)."""
    return tuple(e.name for e in _ENTRIES if e.particle_filter or not particles)


def entries() -> tuple[Algorithm, ...]:
    """Every entry, in registry order."""
    return _ENTRIES


def check_params(params: Mapping[str, Mapping[str, Any]] | None) -> dict[str, dict[str, Any]]:
    """Per-algorithm keyword arguments of :meth:`Algorithm.make`, keyed by canonical name.

    A study takes them before minutes of runs; each set is checked here by building a
    one-particle filter with it, so a bad value fails at once rather than inside a worker.
    ``seed`` is dropped: a study seeds every run itself.

    Parameters
    ----------
    params : mapping, optional
        Algorithm (any name :func:`get` accepts) -> keyword arguments.

    Returns
    -------
    dict
        Canonical name -> a copy of its arguments.

    Raises
    ------
    ValueError
        For an unknown algorithm, two keys naming one algorithm, or arguments that
        :meth:`Algorithm.make` rejects.
    """
    out: dict[str, dict[str, Any]] = {}
    for name, kwargs in (params or {}).items():
        entry = get(name)
        if entry.name in out:
            raise ValueError(f"params: {name!r} names {entry.name}, which is given twice")
        kwargs = {k: v for k, v in dict(kwargs or {}).items() if k != "seed"}
        entry.make(1, 0, **kwargs)
        out[entry.name] = kwargs
    return out


def _resolve_class(class_name: str, algorithm: str) -> type:
    # Looked up in the package namespace at use, not imported here: the package imports the
    # registry, so importing the filters from it would be a cycle.
    package = importlib.import_module(__package__ or "lsoslam")
    cls = getattr(package, class_name, None)
    if not isinstance(cls, type):
        raise ImportError(f"{algorithm} needs lsoslam.{class_name}, which this build of lsoslam does not have")
    return cls

