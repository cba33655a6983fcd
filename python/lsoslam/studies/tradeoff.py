"""Accuracy against time: which filter is most accurate for a given time budget per run.

Every algorithm runs at every particle count on the same simulated logs (one per seed, the
paper preset; common random numbers, so differences between algorithms on one seed are
paired), single-threaded. Per run the filter's wall time (the simulation is not timed) and
the mean localization error are kept. Per (algorithm, N): the mean error with its 95%
Student-t interval over seeds and the median time. Per time budget: for each algorithm the
largest N whose median time fits, its error, the most accurate algorithm and whether its
lead is beyond the intervals.

Run it with ``lsoslam tradeoff``, or::

    from lsoslam.studies.tradeoff import run_tradeoff
    res = run_tradeoff(("fastslam2", "lso"), particles=(10, 100), seeds=5)
    print(res.format_tables())
    res.save("runs/tradeoff")
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import algorithms as registry
from .. import metrics
from ..simulator import Simulator
from ..stats import mean_ci
from .checks import filters as check_filters
from .checks import output_folder
from .report import jsonable, label, machine, num, pm, text_table, write_csv

DEFAULT_PARTICLES = (10, 30, 100, 300, 1000, 3000, 10000)
DEFAULT_BUDGETS = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0)

# Columns of the per-run and per-cell CSV files, in order.
_RUN_COLUMNS = ("algorithm", "particles", "seed", "time_s", "mean_localization_error")
_CELL_COLUMNS = ("algorithm", "particles", "runs", "mean_localization_error", "ci95", "ci_low", "ci_high",
                 "time_median_s", "time_min_s", "time_max_s")
_PICK_COLUMNS = ("budget_s", "algorithm", "particles", "time_median_s", "mean_localization_error", "ci95",
                 "best", "beyond_intervals")


def make_filter(algorithm: str, n_particles: int, seed: int, **params: Any) -> Any:
    """A single-threaded filter of the given algorithm, as the trade-off times it.

    Parameters
    ----------
    algorithm : str
        Any name :func:`lsoslam.algorithms.get` accepts.
    n_particles : int
        Number of particles.
    seed : int
        Seed of the filter and of its optimiser.
    **params
        Keyword arguments of :meth:`~lsoslam.algorithms.Algorithm.make` (optimiser
        parameters; the optimisers' defaults otherwise, as ``lsoslam compare`` runs them).

    Returns
    -------
    FastSlam1 or FastSlam2
    """
    # One thread: the budgets are per run on one core, and a multi-threaded time would
    # depend on the machine's core count and load rather than on the algorithm.
    return registry.get(algorithm).make(n_particles, seed, **{**params, "n_threads": 1})


@dataclass
class TradeoffResult:
    """The outcome of :func:`run_tradeoff`.

    Attributes
    ----------
    runs : list of dict
        One per (algorithm, N, seed) run, in run order: ``algorithm``, ``particles``,
        ``seed``, ``time_s`` (filter wall time) and ``mean_localization_error`` (m).
    algorithms : tuple of str
        Canonical names, in the order given.
    particles : tuple of int
        The particle counts asked for, ascending.
    seeds : tuple of int
        The simulator and filter seeds.
    skipped : dict
        algorithm -> particle counts not run because a smaller count had a run longer than
        ``max_seconds``.
    settings : dict
        ``loops``, ``steps`` (control steps per log), ``max_seconds``, ``machine``, ...
    """

    runs: list
    algorithms: tuple = ()
    particles: tuple = ()
    seeds: tuple = ()
    skipped: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)

    # -- per (algorithm, N) ----------------------------------------------------------

    def _cell_runs(self, algorithm: str, n: int) -> list[dict]:
        return sorted((r for r in self.runs if r["algorithm"] == algorithm and r["particles"] == n), key=lambda r: r["seed"])

    def cells(self) -> list[dict]:
        """Per (algorithm, N) that was run: error and time over seeds.

        Returns
        -------
        list of dict
            In algorithm then N order: ``algorithm``, ``particles``, ``runs``,
            ``mean_localization_error`` (mean over seeds, m), ``ci95`` (half-width of its 95%
            Student-t interval; NaN with one seed), ``ci_low``, ``ci_high``,
            ``time_median_s``, ``time_min_s``, ``time_max_s``.
        """
        out = []
        for alg in self.algorithms:
            for n in self.particles:
                rows = self._cell_runs(alg, n)
                if not rows:
                    continue
                mean, half = mean_ci(np.array([r["mean_localization_error"] for r in rows]))
                times = [r["time_s"] for r in rows]
                out.append({
                    "algorithm": alg, "particles": n, "runs": len(rows),
                    "mean_localization_error": mean, "ci95": half, "ci_low": mean - half, "ci_high": mean + half,
                    # The median: robust to the odd run slowed by the machine (a page fault
                    # storm, another process), which the mean would carry.
                    "time_median_s": statistics.median(times), "time_min_s": min(times), "time_max_s": max(times),
                })
        return out

    # -- per budget ------------------------------------------------------------------

    def budget_table(self, budgets: Sequence[float] = DEFAULT_BUDGETS) -> list[dict]:
        """Per time budget: each algorithm's pick and the most accurate of them.

        An algorithm's pick is its largest N whose median time per run is within the
        budget; it has none when even its smallest N is over.

        Parameters
        ----------
        budgets : sequence of float
            Time budgets per run (s), > 0.

        Returns
        -------
        list of dict
            One per budget, in the order given: ``budget_s``; ``picks``: algorithm -> its
            cell (as :meth:`cells`) or None; ``best``: the pick with the lowest mean error
            (None if no algorithm fits); ``runner_up`` (None with fewer than two picks);
            ``beyond_intervals``: True if the best's 95% interval lies wholly below every
            other pick's, False if it overlaps one (listed in ``overlapping``), None when
            there is nothing to compare or an interval is undefined (one seed);
            ``paired_difference`` and ``paired_ci95``: mean over common seeds of the
            runner-up's error minus the best's (positive: the best is better) and its 95%
            half-width, which is tighter than comparing the two intervals since both run
            on the same logs.
        """
        budgets = _check_budgets(budgets)
        cells = self.cells()
        out = []
        for budget in budgets:
            picks: dict[str, dict | None] = {}
            for alg in self.algorithms:
                fitting = [c for c in cells if c["algorithm"] == alg and c["time_median_s"] <= budget]
                picks[alg] = max(fitting, key=lambda c: c["particles"]) if fitting else None
            ranked = sorted((c for c in picks.values() if c is not None), key=lambda c: c["mean_localization_error"])
            row: dict[str, Any] = {"budget_s": budget, "picks": picks, "best": None, "runner_up": None,
                                   "beyond_intervals": None, "overlapping": [],
                                   "paired_difference": math.nan, "paired_ci95": math.nan}
            if ranked:
                best = ranked[0]
                row["best"] = best["algorithm"]
            if len(ranked) > 1:
                others = ranked[1:]
                row["runner_up"] = others[0]["algorithm"]
                # Without every interval (one seed) there is no overlap to speak of either way.
                if all(math.isfinite(c["ci95"]) for c in ranked):
                    row["overlapping"] = [c["algorithm"] for c in others if not best["ci_high"] < c["ci_low"]]
                    row["beyond_intervals"] = not row["overlapping"]
                row["paired_difference"], row["paired_ci95"] = self._paired(others[0], best)
            out.append(row)
        return out

    def _paired(self, worse: dict, better: dict) -> tuple[float, float]:
        a = {r["seed"]: r["mean_localization_error"] for r in self._cell_runs(worse["algorithm"], worse["particles"])}
        b = {r["seed"]: r["mean_localization_error"] for r in self._cell_runs(better["algorithm"], better["particles"])}
        common = sorted(set(a) & set(b))
        return mean_ci(np.array([a[s] - b[s] for s in common], dtype=float))

    # -- text ------------------------------------------------------------------------

    def format_tables(self, budgets: Sequence[float] = DEFAULT_BUDGETS) -> str:
        """The per-(algorithm, N) table and the budget table as aligned text.

        Parameters
        ----------
        budgets : sequence of float
            Time budgets per run (s).

        Returns
        -------
        str
        """
        s = self.settings
        parts = [f"{len(self.runs)} runs, seeds {_seed_range(self.seeds)} (same logs for every algorithm), "
                 f"{s.get('loops', 1)} loop(s), {s.get('steps', '?')} steps per run, 1 thread; "
                 "'+-' is the 95% t-interval half-width over seeds"]
        parts.append(text_table(
            "Mean localization error (m) and filter time per run (s)",
            ["algorithm", "N", "runs", "mean loc. error", "95% interval", "median s", "min s", "max s"],
            [[label(c["algorithm"]), c["particles"], c["runs"], pm(c["mean_localization_error"], c["ci95"]),
              f"{num(c['ci_low'], 3)} to {num(c['ci_high'], 3)}",
              _sec(c["time_median_s"]), _sec(c["time_min_s"]), _sec(c["time_max_s"])] for c in self.cells()]))
        skipped = {a: ns for a, ns in self.skipped.items() if ns}
        if skipped:
            parts.append(f"not run (a smaller N took over {s.get('max_seconds')} s): "
                         + "; ".join(f"{label(a)} N = {', '.join(map(str, ns))}" for a, ns in skipped.items()))
        rows = []
        for b in self.budget_table(budgets):
            line = [_sec(b["budget_s"])]
            for alg in self.algorithms:
                c = b["picks"][alg]
                line.append("-" if c is None else f"N={c['particles']}: {pm(c['mean_localization_error'], c['ci95'])}")
            line.append(label(b["best"]) if b["best"] else "-")
            line.append({True: "yes", False: "no", None: "-"}[b["beyond_intervals"]]
                        + (f" (overlaps {', '.join(label(a) for a in b['overlapping'])})" if b["overlapping"] else ""))
            line.append("-" if b["runner_up"] is None else f"{pm(b['paired_difference'], b['paired_ci95'])} vs {label(b['runner_up'])}")
            rows.append(line)
        parts.append(text_table(
            "Most accurate for a time budget per run: each algorithm at its largest N whose median time fits",
            ["budget s", *(label(a) for a in self.algorithms), "best", "beyond intervals", "paired lead (m)"], rows))
        return "\n\n".join(parts)

    # -- output ----------------------------------------------------------------------

    def plot(self, ax: Any = None, budgets: Sequence[float] = ()) -> Any:
        """Mean error against median time per run, one line per algorithm, N annotated.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Drawn into; default a new off-screen figure.
        budgets : sequence of float
            Drawn as dotted vertical lines.

        Returns
        -------
        matplotlib Axes
        """
        from ..viz.plot import ensure_axes

        ax = ensure_axes(ax, (8, 5))
        cells = self.cells()
        for alg in self.algorithms:
            sel = [c for c in cells if c["algorithm"] == alg]
            if not sel:
                continue
            t = np.array([c["time_median_s"] for c in sel])
            y = np.array([c["mean_localization_error"] for c in sel])
            # One seed leaves the half-width NaN: draw no bar rather than none of the line.
            e = np.nan_to_num(np.array([c["ci95"] for c in sel]))
            line = ax.errorbar(t, y, yerr=e, marker="o", capsize=3, label=label(alg))
            for c in sel:
                ax.annotate(str(c["particles"]), (c["time_median_s"], c["mean_localization_error"]), textcoords="offset points",
                            xytext=(4, 4), fontsize=7, color=line[0].get_color())
        ax.set_xscale("log")
        # Budget lines inside the data's time range only: a far budget would stretch the
        # axis and squeeze the curves, and it picks the same as the nearest one inside.
        xlim = ax.get_xlim()
        for b in budgets:
            if xlim[0] <= b <= xlim[1]:
                ax.axvline(b, color="0.7", linestyle=":", linewidth=0.8, zorder=0)
        ax.set_xlim(xlim)
        ax.set(xlabel="median filter time per run (s, 1 thread)", ylabel="mean localization error (m)",
               title=f"Accuracy against time, {len(self.seeds)} seeds, 95% intervals; labels: particles")
        ax.legend()
        return ax

    def save(self, folder: str | os.PathLike, budgets: Sequence[float] = DEFAULT_BUDGETS) -> list[Path]:
        """Write the CSV files, the JSON summary and the PNG figure.

        Parameters
        ----------
        folder : path
            Created if missing.
        budgets : sequence of float
            Time budgets per run (s) of the budget table.

        Returns
        -------
        list of Path
            ``tradeoff_runs.csv`` (one row per run), ``tradeoff.csv`` (one row per
            (algorithm, N)), ``tradeoff_budgets.csv`` (one row per (budget, algorithm)),
            ``tradeoff.json`` (settings and all tables) and ``tradeoff.png``.
        """
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        budget_rows = self.budget_table(budgets)
        picks = [
            {"budget_s": b["budget_s"], "algorithm": alg, "particles": c["particles"], "time_median_s": c["time_median_s"],
             "mean_localization_error": c["mean_localization_error"], "ci95": c["ci95"],
             "best": b["best"] == alg, "beyond_intervals": b["beyond_intervals"] if b["best"] == alg else ""}
            for b in budget_rows for alg, c in b["picks"].items() if c is not None
        ]
        written = [
            write_csv(folder / "tradeoff_runs.csv", _RUN_COLUMNS, self.runs),
            write_csv(folder / "tradeoff.csv", _CELL_COLUMNS, self.cells()),
            write_csv(folder / "tradeoff_budgets.csv", _PICK_COLUMNS, picks),
        ]
        summary = {
            "settings": {"algorithms": list(self.algorithms), "particles": list(self.particles), "seeds": list(self.seeds),
                         "budgets_s": list(budgets), **self.settings},
            "skipped": self.skipped,
            "cells": self.cells(),
            "budgets": [{**b, "picks": {a: (None if c is None else c["particles"]) for a, c in b["picks"].items()}} for b in budget_rows],
            "runs": self.runs,
        }
        path = folder / "tradeoff.json"
        # NaN (undefined intervals) becomes null: strict JSON, readable by any parser.
        path.write_text(json.dumps(jsonable(summary), indent=2, allow_nan=False) + "\n")
        written.append(path)
        from ..viz.plot import save

        written.append(Path(save(self.plot(budgets=budgets), folder / "tradeoff.png")))
        return written


def run_tradeoff(
    algorithms: Sequence[str] | None = None,
    particles: Sequence[int] = DEFAULT_PARTICLES,
    seeds: int = 5,
    *,
    loops: int = 1,
    first_seed: int = 1,
    max_seconds: float = 60.0,
    params: Mapping[str, dict] | None = None,
    progress: Callable[[dict], None] | None = None,
) -> TradeoffResult:
    """Run every algorithm at every particle count on every seed's log and time the filter.

    Parameters
    ----------
    algorithms : sequence of str, optional
        Names or aliases of :mod:`lsoslam.algorithms`, distinct; default every algorithm
        of the registry.
    particles : sequence of int
        Particle counts, distinct, >= 1; run in ascending order.
    seeds : int
        Number of seeds ``R`` (>= 1): seed ``first_seed + r`` simulates the log
        ``Simulator(preset="paper", seed=..., loops=loops)`` and seeds the filter.
    loops : int
        Loops of the webmap per run.
    first_seed : int
        The first seed.
    max_seconds : float
        Once a run of an algorithm takes longer (s), its larger particle counts are
        skipped (the current count still runs on every seed). ``inf`` for no limit.
    params : mapping, optional
        Algorithm -> optimiser parameters (see :func:`make_filter`); the rest keep their
        defaults.
    progress : callable, optional
        Called with each run's row (as in :attr:`TradeoffResult.runs`) when it finishes.

    Returns
    -------
    TradeoffResult
    """
    algorithms, particles, params = _check_arguments(algorithms, particles, seeds, loops, first_seed, max_seconds, params)
    seed_list = tuple(range(int(first_seed), int(first_seed) + int(seeds)))
    # Simulate once per seed, outside the timed region, and share the logs: every
    # algorithm and N sees the same data, so their differences are paired.
    logs = {s: Simulator(preset="paper", seed=s, loops=loops).run() for s in seed_list}

    runs: list[dict] = []
    skipped: dict[str, list[int]] = {a: [] for a in algorithms}
    for alg in algorithms:
        too_slow = False
        for n in particles:
            if too_slow:
                skipped[alg].append(n)
                continue
            for s in seed_list:
                slam = make_filter(alg, n, s, **params.get(alg, {}))
                start = time.perf_counter()
                res = slam.run(logs[s])
                elapsed = time.perf_counter() - start
                row = {"algorithm": alg, "particles": n, "seed": s, "time_s": elapsed,
                       "mean_localization_error": metrics.evaluate(logs[s], res)["mean_localization_error"]}
                runs.append(row)
                if progress is not None:
                    progress(row)
                too_slow = too_slow or elapsed > max_seconds
    settings = {"preset": "paper", "loops": int(loops), "steps": len(logs[seed_list[0]]), "threads": 1,
                "max_seconds": float(max_seconds), "params": {a: {**registry.get(a).parameters, **params.get(a, {})} for a in algorithms},
                "machine": machine()}
    return TradeoffResult(runs=runs, algorithms=algorithms, particles=particles, seeds=seed_list, skipped=skipped, settings=settings)


# -- helpers -------------------------------------------------------------------------------


def _check_arguments(algorithms: Sequence[str] | None, particles: Sequence[int], seeds: int, loops: int, first_seed: int,
                     max_seconds: float, params: Mapping[str, dict] | None) -> tuple[tuple, tuple, dict]:
    """:func:`run_tradeoff`'s arguments checked (before minutes of runs): the canonical
    algorithms, the sorted particle counts and the checked parameters."""
    algorithms = tuple(registry.resolve(a) for a in (registry.names() if algorithms is None else algorithms))
    if not algorithms or len(set(algorithms)) != len(algorithms):
        raise ValueError(f"algorithms: expected distinct names, got {algorithms}")
    particles = tuple(sorted(int(n) for n in particles))
    if not particles or particles[0] < 1 or len(set(particles)) != len(particles):
        raise ValueError(f"particles: expected distinct counts >= 1, got {particles}")
    if int(seeds) < 1:
        raise ValueError(f"seeds: expected >= 1, got {seeds}")
    if not max_seconds > 0:
        raise ValueError(f"max_seconds: expected > 0, got {max_seconds}")
    # Fail on bad optimiser arguments, particle counts or seeds before minutes of runs, not
    # in the middle.
    params = registry.check_params(params)
    check_filters(algorithms, particles, (int(first_seed), int(first_seed) + int(seeds) - 1), params=params)
    Simulator(preset="paper", seed=int(first_seed), loops=loops)
    return algorithms, particles, params


def _check_budgets(budgets: Sequence[float]) -> list[float]:
    out = [float(b) for b in budgets]
    if not out or not all(b > 0 for b in out):
        raise ValueError(f"budgets: expected at least one budget > 0 s, got {list(budgets)}")
    return out


def _seed_range(seeds: Sequence[int]) -> str:
    return f"{seeds[0]}..{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])


def _sec(t: float) -> str:
    # Times span 1e-3 to 1e2 s: three significant digits read better than fixed decimals.
    return f"{t:.3g}"


# -- command line --------------------------------------------------------------------------


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``lsoslam tradeoff`` options to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    """
    parser.add_argument("--algorithms", nargs="+", type=registry.cli_name, metavar="NAME", default=list(registry.names()),
                        help=f"any of {', '.join(registry.names())} or an alias (default all)")
    parser.add_argument("--particles", type=int, nargs="+", default=list(DEFAULT_PARTICLES))
    parser.add_argument("--seeds", type=int, default=5, help="number of seeds (simulated logs) per cell")
    parser.add_argument("--seed", type=int, default=1, help="first seed")
    parser.add_argument("--loops", type=int, default=1, help="loops of the webmap per run")
    parser.add_argument("--budgets", type=float, nargs="+", default=list(DEFAULT_BUDGETS), help="time budgets per run (s)")
    parser.add_argument("--out", default="runs/tradeoff", help="output folder (default runs/tradeoff)")
    parser.add_argument("--max-seconds", type=float, default=60.0,
                        help="skip an algorithm's larger N once one of its runs takes longer (s; default 60)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")


def run(args: argparse.Namespace) -> int:
    """Run ``lsoslam tradeoff``: sweep, print the tables, save the files.

    Parameters
    ----------
    args : argparse.Namespace
        As parsed with :func:`add_arguments`.

    Returns
    -------
    int
        Exit status, 0.
    """
    # Every argument and the output folder before the runs: they take minutes, the checks none.
    budgets = _check_budgets(args.budgets)
    _check_arguments(args.algorithms, args.particles, args.seeds, args.loops, args.seed, args.max_seconds, None)
    output_folder(args.out)

    def report(row: dict) -> None:
        print(f"  {row['algorithm']} N={row['particles']} seed {row['seed']}: {row['time_s']:.3g} s, "
              f"error {row['mean_localization_error']:.3f} m", file=sys.stderr, flush=True)

    res = run_tradeoff(args.algorithms, args.particles, args.seeds, loops=args.loops, first_seed=args.seed,
                       max_seconds=args.max_seconds, progress=None if args.quiet else report)
    print(f"machine: {res.settings['machine']}")
    print(res.format_tables(budgets))
    paths = res.save(args.out, budgets)
    print(f"\nsaved to {args.out}: " + ", ".join(p.name for p in paths))
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m lsoslam.studies.tradeoff``: as ``lsoslam tradeoff``."""
    parser = argparse.ArgumentParser(prog="lsoslam tradeoff", description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
