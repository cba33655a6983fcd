"""How the swarm filters' errors move as one optimiser parameter varies.

Each value of the parameter is run on the same simulated runs as one FastSLAM 2.0 baseline
(common random numbers), so every row reports the paired difference against FastSLAM 2.0
with its 95% interval. ``lsoslam sweep`` prints the table.

Example::

    from lsoslam.sweep import run_sweep, format_sweep
    rows = run_sweep("iterations", [0, 2, 5, 10, 20], particles=(20, 100), runs=20)
    print(format_sweep(rows))
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from typing import Any

from .experiments import ExperimentResult, _pm, _text_table, run_experiment

#: The parameters that can be swept, per algorithm (the optimiser's keyword arguments).
SWEEPABLE = {
    "lso-fastslam2": ("iterations", "adult_fraction", "step_fraction", "crossover", "king_step_fraction", "king_step_max", "variant", "mode"),
    "gfa-fastslam2": ("iterations", "attraction", "rotation", "min_radius"),
}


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

    Returns
    -------
    list of dict
        One row per (value, N): ``parameter``, ``value``, ``particles``, the mean
        localization error and its 95% half-width, the paired difference against FastSLAM 2.0
        and its half-width, ``significant`` (the interval excludes 0), the mean Neff and the
        median filter time per run (s).
    """
    if algorithm not in SWEEPABLE:
        raise ValueError(f"algorithm: expected one of {tuple(SWEEPABLE)}, got {algorithm!r}")
    if parameter not in SWEEPABLE[algorithm]:
        raise ValueError(f"parameter: expected one of {SWEEPABLE[algorithm]} for {algorithm}, got {parameter!r}")
    if not values:
        raise ValueError("values: expected at least one value")
    common = dict(particles=particles, runs=runs, preset=preset, first_seed=first_seed, workers=workers, executor=executor, progress=progress)
    baseline = run_experiment(algorithms=("fastslam2",), **common)
    key = "lso_kwargs" if algorithm == "lso-fastslam2" else "gfa_kwargs"
    rows = []
    for value in values:
        kwargs = {**(base_kwargs or {}), parameter: value}
        swept = run_experiment(algorithms=(algorithm,), **{key: kwargs}, **common)
        merged = ExperimentResult(runs=baseline.runs + swept.runs, particles=baseline.particles, algorithms=("fastslam2", algorithm))
        diffs = {d["particles"]: d for d in merged.paired_differences()}
        for n in merged.particles:
            err, err_half = merged._ci(algorithm, n, "mean_localization_error")
            neff, _ = merged._ci(algorithm, n, "neff_mean")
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
    title = f"{rows[0]['parameter']} swept; difference = this setting minus FastSLAM 2.0 on the same runs (m; negative = better)"
    header = ["value", "N", "mean loc. error", "difference", "CI excludes 0", "mean Neff", "time/run s"]
    body = [
        [r["value"], r["particles"], _pm(r["mean_localization_error"], r["mean_localization_error_ci95"]),
         _pm(r["difference_vs_fastslam2"], r["difference_ci95"]), "yes" if r["significant"] else "no",
         f"{r['neff_mean']:.1f}", f"{r['time_s']:.3f}"]
        for r in rows
    ]
    return _text_table(title, header, body)
