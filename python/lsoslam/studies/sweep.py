"""How a swarm filter's errors move as one optimiser parameter varies.

Each value of the parameter is run on the same simulated runs as one FastSLAM 2.0 baseline
(common random numbers), so every row reports the paired difference against FastSLAM 2.0
with its 95% interval. ``lsoslam sweep`` prints the table.

Example::

    from lsoslam.studies.sweep import run_sweep, format_sweep
    rows = run_sweep("iterations", [0, 2, 5, 10, 20], particles=(20, 100), runs=20)
    print(format_sweep(rows))
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from typing import Any

from .. import algorithms as registry
from .experiments import ExperimentResult, run_experiment
from .report import label, pm, text_table


def sweepable() -> tuple[str, ...]:
    """The algorithms with parameters to sweep (an optimiser), canonical names in registry order."""
    return tuple(e.name for e in registry.entries() if e.optimizer_name is not None)


def run_sweep(
    parameter: str,
    values: Sequence[Any],
    *,
    algorithm: str = "lso-fastslam2",
    particles: Sequence[int] = (20, 100),
    runs: int = 20,
    preset: str = "paper",
    first_seed: int = 1,
    workers: int | None = None,
    executor: Any = None,
    base_kwargs: dict | None = None,
    progress: bool = True,
) -> list[dict]:
    """Run ``algorithm`` with ``parameter`` set to each of ``values`` and the FastSLAM 2.0
    baseline once, on the same runs.

    Parameters
    ----------
    parameter : str
        A key of the algorithm's :attr:`~lsoslam.algorithms.Algorithm.parameters`.
    values : sequence
        The values to run, at least one.
    algorithm : str
        An algorithm with an optimiser (:func:`sweepable`), any name the registry accepts.
    base_kwargs : dict, optional
        Further optimiser parameters held fixed across the sweep.
    particles, runs, preset, first_seed, workers, executor, progress
        As :func:`~lsoslam.studies.experiments.run_experiment`.

    Returns
    -------
    list of dict
        One row per (value, N): ``parameter``, ``value``, ``particles``, the mean
        localization error and its 95% half-width, the paired difference against FastSLAM 2.0
        and its half-width, ``significant`` (the interval excludes 0), the mean Neff and the
        median filter time per run (s).
    """
    entry = registry.get(algorithm)
    algorithm = entry.name
    if entry.optimizer_name is None:
        raise ValueError(f"algorithm: expected one with an optimiser to sweep ({', '.join(sweepable())}), got {algorithm!r}")
    if parameter not in entry.parameters:
        raise ValueError(f"parameter: expected one of {', '.join(entry.parameters)} for {algorithm}, got {parameter!r}")
    if not values:
        raise ValueError("values: expected at least one value")
    # Every value before the baseline's runs: a bad last value must not cost the others' time.
    for value in values:
        registry.check_params({algorithm: {**(base_kwargs or {}), parameter: value}})
    common = dict(particles=particles, runs=runs, preset=preset, first_seed=first_seed, workers=workers, executor=executor, progress=progress)
    baseline = run_experiment(algorithms=("fastslam2",), **common)
    rows = []
    for value in values:
        kwargs = {**(base_kwargs or {}), parameter: value}
        swept = run_experiment(algorithms=(algorithm,), params={algorithm: kwargs}, **common)
        merged = ExperimentResult(runs=baseline.runs + swept.runs, particles=baseline.particles, algorithms=("fastslam2", algorithm))
        diffs = {d["particles"]: d for d in merged.paired_differences()}
        for n in merged.particles:
            err, err_half = merged.ci(algorithm, n, "mean_localization_error")
            neff, _ = merged.ci(algorithm, n, "neff_mean")
            times = [t for (a, m, _), t in swept.elapsed.items() if a == algorithm and m == n]
            d = diffs[n]
            rows.append({
                "parameter": parameter, "value": value, "particles": n,
                "mean_localization_error": err, "mean_localization_error_ci95": err_half,
                "difference_vs_fastslam2": d["mean_difference"], "difference_ci95": d["ci95"],
                "significant": d["significant"], "neff_mean": neff, "time_s": statistics.median(times),
            })
    return rows


def format_sweep(rows: list[dict]) -> str:
    """The rows of :func:`run_sweep` as a text table."""
    if not rows:
        return "(no rows)"
    title = (f"{rows[0]['parameter']} swept; difference = this setting minus {label('fastslam2')} on the same runs "
             "(m; negative = better)")
    header = ["value", "N", "mean loc. error", "difference", "CI excludes 0", "mean Neff", "time/run s"]
    body = [
        [r["value"], r["particles"], pm(r["mean_localization_error"], r["mean_localization_error_ci95"]),
         pm(r["difference_vs_fastslam2"], r["difference_ci95"]), "yes" if r["significant"] else "no",
         f"{r['neff_mean']:.1f}", f"{r['time_s']:.3f}"]
        for r in rows
    ]
    return text_table(title, header, body)
