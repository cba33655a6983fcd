"""The paper's Monte Carlo experiment: FastSLAM 2.0, GFA- and LSO-FastSLAM 2.0 (or any
algorithms of :mod:`lsoslam.algorithms`) over particle counts and runs, with common random
numbers, and the paper's Tables 2-4 and Figures 4-6 with its numbers beside ours.

Run ``r`` (0-based) simulates the log ``Simulator(preset, seed=first_seed + r)`` and runs every
algorithm and particle count on that same log, with filter and optimiser seed
``first_seed + r``, so differences between algorithms on one run are paired.

Example::

    from lsoslam.studies.experiments import run_experiment
    res = run_experiment(particles=(20, 100), runs=10)
    print(res.format_tables())
    res.save("runs/compare")
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import algorithms as registry
from .. import metrics
from .._progress import bar
from ..metrics import nees_band
from ..simulator import Simulator
from ..stats import mean_ci
from . import paper
from .checks import filters as check_filters
from .report import jsonable, label, num, pm, text_table, write_csv

#: The algorithms run by default: the paper's, in its order. Any name of
#: :mod:`lsoslam.algorithms` may be run.
ALGORITHMS = paper.ALGORITHMS

# Metrics kept per run (``elapsed`` is kept apart: it is the only non-deterministic one).
_RUN_KEYS = (
    "mean_localization_error",
    "localization_error_variance",
    "rmse_x",
    "rmse_y",
    "rmse_landmarks",
    "neff_mean",
    "nees_mean",
    "nees_median",
    "nees_in_band",
    "rmse_position",
    "rmse_heading",
    "max_localization_error",
    "final_localization_error",
    "n_landmarks_mapped",
)


def run_task(
    algorithm: str,
    n_particles: int,
    run: int,
    seed: int,
    preset: str,
    params: dict | None,
    keep: tuple[str, ...],
) -> dict:
    """One (algorithm, N, run): simulate the run's log, filter it, return its metrics.

    A top-level function of plain arguments, so any executor (threads, processes, a
    ``dask.distributed.Client``) can run it. ``params`` are keyword arguments of
    :meth:`lsoslam.algorithms.Algorithm.make` (optimiser parameters, filter arguments).
    ``keep`` names the traces to return besides the metrics: ``"neff"`` (neff_steps, neff),
    ``"error"`` (per-step position error), ``"map"`` (estimates, landmarks, landmark_ids).
    """
    log = Simulator(preset=preset, seed=seed).run()
    res = registry.get(algorithm).make(n_particles, seed, **(params or {})).run(log)
    m = metrics.evaluate(log, res)
    row = {"algorithm": algorithm, "particles": int(n_particles), "run": int(run), "seed": int(seed)}
    row.update({k: m[k] for k in _RUN_KEYS})
    traces: dict[str, Any] = {}
    if "neff" in keep:
        traces["neff_steps"] = np.asarray(res.neff_steps).copy()
        traces["neff"] = np.asarray(res.neff).copy()
    if "error" in keep:
        traces["error"] = metrics.position_errors(log, res)
    if "map" in keep:
        traces["estimates"] = np.asarray(res.estimates).copy()
        traces["landmarks"] = np.asarray(res.landmarks).copy()
        traces["landmark_ids"] = np.asarray(res.landmark_ids).copy()
        traces["landmark_covariances"] = np.asarray(res.landmark_covariances).copy()
    return {"row": row, "elapsed": float(m["elapsed"]), "traces": traces}


#: The references run beside the filters on every run (``references=`` of run_experiment).
REFERENCES = ("pcrb", "ekf-slam", "smoother")
_REFERENCE_LABELS = {"pcrb": "PCRB (bound)", "ekf-slam": "EKF-SLAM", "smoother": "batch smoother"}


def run_reference(name: str, run: int, seed: int, preset: str) -> dict:
    """One reference on one run's log: the posterior Cramer-Rao bound, EKF-SLAM or the batch
    smoother. Returns the mean square position error over steps (for the bound: the mean trace
    of its position block), the mean localization error (for the bound: the mean of
    ``sqrt(trace)``), and for the bound its per-step ``sqrt(trace)`` when ``run == 0``."""
    from .. import bounds, smoother
    from ..ekf_slam import EkfSlam

    log = Simulator(preset=preset, seed=seed).run()
    row: dict[str, Any] = {"reference": name, "run": int(run), "seed": int(seed)}
    trace = None
    if name == "pcrb":
        p = bounds.pcrb(log)
        t = p[:, 0, 0] + p[:, 1, 1]
        row.update(mean_square_position=float(t.mean()), mean_localization_error=float(np.sqrt(t).mean()), rmse_landmarks=math.nan)
        trace = np.sqrt(t) if run == 0 else None
    else:
        res = EkfSlam().run(log) if name == "ekf-slam" else smoother.smooth(log)
        m = metrics.evaluate(log, res)
        row.update(mean_square_position=m["rmse_position"] ** 2, mean_localization_error=m["mean_localization_error"], rmse_landmarks=m["rmse_landmarks"])
        trace = metrics.position_errors(log, res) if run == 0 else None
    return {"row": row, "trace": trace}


@dataclass
class ExperimentResult:
    """The outcome of :func:`run_experiment`.

    Attributes
    ----------
    runs : list of dict
        One per (algorithm, N, run), sorted by (algorithm order, N, run): ``algorithm``,
        ``particles``, ``run``, ``seed`` and the metrics. Independent of workers and
        completion order.
    particles, algorithms, n_runs, preset, first_seed : the settings.
    traces : dict
        ``"neff"``: algorithm -> (steps, neff) at the Figure 4 particle count, first run;
        ``"error"``: algorithm -> per-step position error, first run, largest N;
        ``"map"``: algorithm -> dict(estimates, landmarks, landmark_ids), first run, largest N;
        ``"truth"``: dict(true_poses, landmarks) of the first run's log.
    elapsed : dict
        (algorithm, N, run) -> filter wall time (s).
    """

    runs: list
    particles: tuple = ()
    algorithms: tuple = ()
    n_runs: int = 0
    preset: str = "paper"
    first_seed: int = 1
    traces: dict = field(default_factory=dict)
    elapsed: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    references: list = field(default_factory=list)

    # -- helpers ----------------------------------------------------------------------

    @property
    def largest(self) -> int:
        return max(self.particles)

    @property
    def neff_particles(self) -> int:
        """The particle count of Figure 4: 20 if run, else the smallest."""
        return 20 if 20 in self.particles else min(self.particles)

    def values(self, algorithm: str, n: int, key: str) -> np.ndarray:
        """Metric ``key`` of ``algorithm`` at ``n`` particles, one value per run in run order."""
        rows = sorted((r for r in self.runs if r["algorithm"] == algorithm and r["particles"] == n), key=lambda r: r["run"])
        return np.array([r[key] for r in rows], dtype=float)

    def ci(self, algorithm: str, n: int, key: str) -> tuple[float, float]:
        """Mean over runs of metric ``key`` and its 95% Student-t half-width."""
        return mean_ci(self.values(algorithm, n, key))

    # -- tables -----------------------------------------------------------------------

    @property
    def published(self) -> bool:
        """Whether the paper's numbers apply: its tables are for its own scenario (Table 1's
        noise, the webmap, one loop), the ``"paper"`` preset; beside another they would mislead."""
        return self.preset == "paper"

    def table2(self) -> list[dict]:
        """Per N and algorithm: mean localization error and landmark RMSE, mean and 95% CI half-width."""
        out = []
        for n in self.particles:
            for alg in self.algorithms:
                e, eh = self.ci(alg, n, "mean_localization_error")
                lm, lmh = self.ci(alg, n, "rmse_landmarks")
                published = paper.TABLE2.get(n, {}).get(alg, (None, None)) if self.published else (None, None)
                out.append({
                    "particles": n, "algorithm": alg,
                    "mean_localization_error": e, "mean_localization_error_ci95": eh,
                    "rmse_landmarks": lm, "rmse_landmarks_ci95": lmh,
                    "paper_mean_localization_error": published[0], "paper_rmse_landmarks": published[1],
                })
        return out

    def table3(self) -> list[dict]:
        """At the largest N: mean and variance of the localization error (each averaged over runs)."""
        n = self.largest
        out = []
        for alg in self.algorithms:
            e, eh = self.ci(alg, n, "mean_localization_error")
            v, vh = self.ci(alg, n, "localization_error_variance")
            published = paper.TABLE3.get(alg, (None, None)) if self.published else (None, None)
            out.append({
                "particles": n, "algorithm": alg,
                "mean_localization_error": e, "mean_localization_error_ci95": eh,
                "localization_error_variance": v, "localization_error_variance_ci95": vh,
                "paper_mean": published[0], "paper_variance": published[1],
            })
        return out

    def table4(self) -> list[dict]:
        """At the largest N: RMSE of x, y and the landmarks, mean and 95% CI half-width."""
        n = self.largest
        out = []
        for alg in self.algorithms:
            row: dict[str, Any] = {"particles": n, "algorithm": alg}
            for key in ("rmse_x", "rmse_y", "rmse_landmarks"):
                row[key], row[key + "_ci95"] = self.ci(alg, n, key)
            published = paper.TABLE4.get(alg, (None, None, None)) if self.published else (None, None, None)
            row.update({"paper_rmse_x": published[0], "paper_rmse_y": published[1], "paper_rmse_landmarks": published[2]})
            out.append(row)
        return out

    def paired_differences(self, baseline: str = "fastslam2", key: str = "mean_localization_error") -> list[dict]:
        """Per N and non-baseline algorithm: mean over runs of ``key(algorithm) - key(baseline)``
        on the same run, with its 95% CI half-width (a paired comparison)."""
        if baseline not in self.algorithms:
            raise ValueError(f"baseline: {baseline!r} was not run (algorithms: {self.algorithms})")
        out = []
        for n in self.particles:
            base = {r["run"]: r[key] for r in self.runs if r["algorithm"] == baseline and r["particles"] == n}
            for alg in self.algorithms:
                if alg == baseline:
                    continue
                other = {r["run"]: r[key] for r in self.runs if r["algorithm"] == alg and r["particles"] == n}
                common = sorted(set(base) & set(other))
                diffs = np.array([other[r] - base[r] for r in common], dtype=float)
                mean, half = mean_ci(diffs)
                out.append({
                    "particles": n, "algorithm": alg, "baseline": baseline, "metric": key,
                    "mean_difference": mean, "ci95": half, "n_runs": len(common),
                    "significant": bool(np.isfinite(half) and abs(mean) > half),
                })
        return out

    def nees_summary(self) -> list[dict]:
        """Per algorithm and N: mean pose NEES (3 if consistent; over runs, of each run's mean over steps),
        the median NEES (each run's median, robust to near-singular covariances) and the mean fraction
        of steps in the 95% chi-square(3) band."""
        lo, hi = nees_band(3)
        out = []
        for alg in self.algorithms:
            for n in self.particles:
                m, h = self.ci(alg, n, "nees_mean")
                md, mdh = self.ci(alg, n, "nees_median")
                f, fh = self.ci(alg, n, "nees_in_band")
                out.append({"algorithm": alg, "particles": n, "nees_mean": m, "nees_mean_ci95": h,
                            "nees_median": md, "nees_median_ci95": mdh,
                            "fraction_in_band": f, "fraction_in_band_ci95": fh, "band_low": lo, "band_high": hi})
        return out

    def neff_summary(self) -> list[dict]:
        """Per algorithm and N: mean effective sample size over weighted updates, mean over runs."""
        out = []
        for alg in self.algorithms:
            for n in self.particles:
                m, h = self.ci(alg, n, "neff_mean")
                out.append({"algorithm": alg, "particles": n, "neff_mean": m, "neff_mean_ci95": h,
                            "paper_neff_mean": paper.NEFF_N20.get(alg) if n == 20 and self.published else None})
        return out

    def reference_table(self) -> list[dict]:
        """Errors beside their limits, as RMS over every step of every run (the bound's
        trace bounds each step's mean square error, so this is the comparison it allows):
        the algorithms per N, EKF-SLAM, the batch smoother (all data, past and future) and
        the filtering PCRB; with the mean localization error for reference."""
        out = []
        bound = [r for r in self.references if r["reference"] == "pcrb"]
        bound_rms = math.sqrt(np.mean([r["mean_square_position"] for r in bound])) if bound else math.nan
        for n in self.particles:
            for alg in self.algorithms:
                sq = self.values(alg, n, "rmse_position") ** 2
                out.append({"method": alg, "particles": n, "rms_position_error": float(math.sqrt(sq.mean())),
                            "rms_ci95": _rms_interval(sq),
                            "mean_localization_error": float(self.values(alg, n, "mean_localization_error").mean()),
                            "ratio_to_bound": float(math.sqrt(sq.mean()) / bound_rms) if bound else math.nan})
        for name in REFERENCES:
            rows = [r for r in self.references if r["reference"] == name]
            if rows:
                sq = np.array([r["mean_square_position"] for r in rows])
                rms = math.sqrt(sq.mean())
                out.append({"method": name, "particles": None, "rms_position_error": rms, "rms_ci95": _rms_interval(sq),
                            "mean_localization_error": float(np.mean([r["mean_localization_error"] for r in rows])),
                            "ratio_to_bound": rms / bound_rms if bound else math.nan})
        return out

    def tables(self) -> dict:
        """Every table, by name."""
        out = {
            "table2": self.table2(),
            "table3": self.table3(),
            "table4": self.table4(),
            "nees_summary": self.nees_summary(),
            "neff_summary": self.neff_summary(),
        }
        if "fastslam2" in self.algorithms:
            out["paired_differences"] = self.paired_differences("fastslam2")
        if self.references:
            out["references"] = self.reference_table()
        return out

    def format_tables(self) -> str:
        """All tables as aligned text, with the paper's numbers beside ours where it has them."""
        refs = f" and {len(self.references)} reference runs" if self.references else ""
        parts = [f"{len(self.runs)} filter runs{refs}: {self.n_runs} per cell, preset {self.preset!r}, seeds "
                 f"{self.first_seed}..{self.first_seed + self.n_runs - 1} (common random numbers); "
                 f"'+-' is the 95% CI half-width over runs"]
        parts.append(text_table(
            "Table 2: mean localization error and landmark RMSE (m)",
            ["N", "algorithm", "loc. error", "paper", "landmark RMSE", "paper"],
            [[r["particles"], label(r["algorithm"]), pm(r["mean_localization_error"], r["mean_localization_error_ci95"]),
              num(r["paper_mean_localization_error"]), pm(r["rmse_landmarks"], r["rmse_landmarks_ci95"]), num(r["paper_rmse_landmarks"])]
             for r in self.table2()]))
        parts.append(text_table(
            f"Table 3: localization error at N = {self.largest}: mean (m) and variance (m^2)",
            ["algorithm", "mean", "paper", "variance", "paper"],
            [[label(r["algorithm"]), pm(r["mean_localization_error"], r["mean_localization_error_ci95"]), num(r["paper_mean"]),
              pm(r["localization_error_variance"], r["localization_error_variance_ci95"]), num(r["paper_variance"])]
             for r in self.table3()]))
        parts.append(text_table(
            f"Table 4: RMSE at N = {self.largest} (m)",
            ["algorithm", "x", "paper", "y", "paper", "landmarks", "paper"],
            [[label(r["algorithm"]), pm(r["rmse_x"], r["rmse_x_ci95"]), num(r["paper_rmse_x"]),
              pm(r["rmse_y"], r["rmse_y_ci95"]), num(r["paper_rmse_y"]),
              pm(r["rmse_landmarks"], r["rmse_landmarks_ci95"]), num(r["paper_rmse_landmarks"])]
             for r in self.table4()]))
        if "fastslam2" in self.algorithms and len(self.algorithms) > 1:
            parts.append(text_table(
                f"Paired differences of the mean localization error vs {label('fastslam2')} (m; negative = better)",
                ["N", "algorithm", "mean difference", "runs", "CI excludes 0"],
                [[r["particles"], label(r["algorithm"]), pm(r["mean_difference"], r["ci95"]), r["n_runs"],
                  "yes" if r["significant"] else "no"] for r in self.paired_differences()]))
        if self.references:
            parts.append(text_table(
                "Errors and their limits: RMS position error over all steps and runs (m), its ratio to the PCRB, and the mean localization error",
                ["method", "N", "RMS error", "95% interval", "/ PCRB", "mean loc. error"],
                [[_REFERENCE_LABELS.get(r["method"], label(r["method"])), r["particles"] or "-", num(r["rms_position_error"]),
                  f"{num(r['rms_ci95'][0], 2)} to {num(r['rms_ci95'][1], 2)}",
                  num(r["ratio_to_bound"], 2), num(r["mean_localization_error"])] for r in self.reference_table()]))
        lo, hi = nees_band(3)
        parts.append(text_table(
            f"Pose NEES (3 if consistent) and fraction of steps in the 95% chi-square(3) band [{lo:.3f}, {hi:.3f}]",
            ["algorithm", "N", "mean NEES", "median NEES", "in band"],
            [[label(r["algorithm"]), r["particles"], pm(r["nees_mean"], r["nees_mean_ci95"]),
              pm(r["nees_median"], r["nees_median_ci95"]),
              pm(r["fraction_in_band"], r["fraction_in_band_ci95"])] for r in self.nees_summary()]))
        parts.append(text_table(
            "Mean effective sample size over weighted updates (paper: N = 20 only)",
            ["algorithm", "N", "mean Neff", "paper"],
            [[label(r["algorithm"]), r["particles"], pm(r["neff_mean"], r["neff_mean_ci95"]), num(r["paper_neff_mean"])]
             for r in self.neff_summary()]))
        return "\n\n".join(parts)

    # -- output -----------------------------------------------------------------------

    def save(self, folder: str | os.PathLike) -> list[Path]:
        """Write ``runs.csv``, ``summary.json`` and, with matplotlib, the PNG figures. Returns the paths."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        written = []
        columns = ["algorithm", "particles", "run", "seed", *_RUN_KEYS, "elapsed"]
        rows = [{**r, "elapsed": self.elapsed.get((r["algorithm"], r["particles"], r["run"]), "")} for r in self.runs]
        written.append(write_csv(folder / "runs.csv", columns, rows))
        try:
            figures = self._figures(folder)
            figure_note = None
        except ImportError as exc:
            figures, figure_note = [], f"figures skipped: matplotlib is not importable ({exc})"
        summary = {
            "settings": {"particles": list(self.particles), "algorithms": list(self.algorithms), "runs": self.n_runs,
                         "preset": self.preset, "first_seed": self.first_seed, **self.settings},
            "tables": self.tables(),
            "figures": [p.name for p in figures],
        }
        if figure_note:
            summary["figures_note"] = figure_note
        path = folder / "summary.json"
        path.write_text(json.dumps(jsonable(summary), indent=2, allow_nan=False) + "\n")
        written.append(path)
        return written + figures

    def _figures(self, folder: Path) -> list[Path]:
        from ..viz import plot

        labels = {alg: label(alg) for alg in self.algorithms}
        out = []
        if self.traces.get("neff"):
            ax = plot.plot_neff({labels[a]: neff for a, (_steps, neff) in self.traces["neff"].items()}, n_particles=self.neff_particles,
                                ax=plot.offscreen_axes((8, 4)), title=f"Figure 4: effective sample size, N = {self.neff_particles}, run 1")
            out.append(plot.save(ax, folder / "figure4_neff.png"))
        if self.traces.get("map"):
            truth = self.traces["truth"]
            estimates = {labels[a]: {"poses": m["estimates"], "landmarks": m["landmarks"], "landmark_covariances": m.get("landmark_covariances")}
                         for a, m in self.traces["map"].items()}
            ax = plot.plot_map(truth["true_poses"], truth["landmarks"], estimates, ax=plot.offscreen_axes((8, 8)),
                               title=f"Figure 5: trajectories and maps, N = {self.largest}, run 1")
            out.append(plot.save(ax, folder / "figure5_trajectories.png"))
        if self.traces.get("error"):
            errors = {labels[a]: err for a, err in self.traces["error"].items()}
            refs = self.traces.get("reference_error", {})
            errors.update({_REFERENCE_LABELS[k]: v for k, v in refs.items() if k != "pcrb"})
            ax = plot.plot_error(errors, bound=refs.get("pcrb"), bound_label="PCRB (RMS bound)", ax=plot.offscreen_axes((8, 4)), title=f"Figure 6: localization error, N = {self.largest}, run 1; "
                                 "dashed: PCRB, sqrt(trace) of its position block")
            out.append(plot.save(ax, folder / "figure6_error.png"))
        if len(self.particles) > 1:
            rows = [{**r, "algorithm": labels[r["algorithm"]]} for r in self.table2()]
            ax = plot.plot_comparison(rows, ylabel="mean localization error (m)", ax=plot.offscreen_axes((7, 4.5)),
                                      title=f"mean localization error over {self.n_runs} runs, 95% intervals")
            out.append(plot.save(ax, folder / "comparison_error.png"))
        return out


def run_experiment(
    particles: Sequence[int] = (20, 50, 80, 100),
    runs: int = 20,
    algorithms: Sequence[str] = ALGORITHMS,
    preset: str = "paper",
    first_seed: int = 1,
    workers: int | None = None,
    executor: Any = None,
    params: Mapping[str, dict] | None = None,
    progress: bool = True,
    references: Sequence[str] = REFERENCES,
) -> ExperimentResult:
    """Run every (algorithm, N, run) and collect the results.

    Parameters
    ----------
    particles : sequence of int
        Particle counts.
    runs : int
        Monte Carlo runs per (algorithm, N).
    algorithms : sequence of str
        Names of :mod:`lsoslam.algorithms` (aliases too), distinct; default the paper's
        ``"fastslam2"``, ``"gfa-fastslam2"``, ``"lso-fastslam2"``. Results use the
        canonical names.
    preset : str
        Simulator preset.
    first_seed : int
        Run ``r`` uses seed ``first_seed + r`` for the simulator, the filter and the optimiser.
    workers : int, optional
        Threads of the default executor (default ``os.cpu_count()``). Ignored with ``executor``.
    executor : object, optional
        Anything with ``submit(fn, *args)`` returning futures with ``.result()``
        (``concurrent.futures`` executors, ``dask.distributed.Client``).
    params : mapping, optional
        Algorithm -> keyword arguments of :meth:`~lsoslam.algorithms.Algorithm.make`: its
        optimiser's parameters (e.g. ``{"lso": {"iterations": 5}}``) or filter arguments;
        ``seed`` is set per run. The rest keep their defaults.
    progress : bool
        A progress bar on stderr over the filter and reference runs (only when stderr is a
        terminal). Default True.
    references : sequence of str
        Among ``"pcrb"``, ``"ekf-slam"``, ``"smoother"``: run on each run's log beside the
        algorithms (once per run, not per N). Default all; ``()`` for none.
    """
    particles = tuple(int(n) for n in particles)
    algorithms = tuple(registry.resolve(a) for a in algorithms)
    if not particles or min(particles) < 1 or len(set(particles)) != len(particles):
        raise ValueError(f"particles: expected distinct counts >= 1, got {particles}")
    if not algorithms or len(set(algorithms)) != len(algorithms):
        raise ValueError(f"algorithms: expected distinct names, got {algorithms}")
    references = tuple(references)
    if any(r not in REFERENCES for r in references) or len(set(references)) != len(references):
        raise ValueError(f"references: expected distinct names among {REFERENCES}, got {references}")
    runs = int(runs)
    if runs < 1:
        raise ValueError(f"runs: expected >= 1, got {runs}")
    if workers is not None and int(workers) < 1:
        raise ValueError(f"workers: expected >= 1, got {workers}")
    # Fails early on bad arguments (and particle counts, seeds), not inside a worker.
    params = registry.check_params(params)
    check_filters(algorithms, particles, (int(first_seed), int(first_seed) + runs - 1), params=params)
    # Every parameter in force, defaults included, so the summary says what ran.
    settings = {"params": {a: {**registry.get(a).parameters, **params.get(a, {})} for a in algorithms}}
    result = ExperimentResult(runs=[], particles=particles, algorithms=algorithms, n_runs=runs, preset=preset,
                              first_seed=first_seed, settings=settings)
    neff_n, largest = result.neff_particles, result.largest
    tasks = []
    for alg in algorithms:
        for n in particles:
            for r in range(runs):
                keep = []
                if r == 0 and n == neff_n:
                    keep.append("neff")
                if r == 0 and n == largest:
                    keep += ["error", "map"]
                tasks.append((alg, n, r, first_seed + r, preset, params.get(alg), tuple(keep)))
    # Longest first for load balance; results are sorted afterwards.
    cost = {a: registry.get(a).cost for a in algorithms}
    order = sorted(range(len(tasks)), key=lambda i: -cost[tasks[i][0]] * tasks[i][1])

    own = executor is None
    if own:
        from concurrent.futures import ThreadPoolExecutor

        executor = ThreadPoolExecutor(max_workers=int(workers) if workers else (os.cpu_count() or 1))
    outputs: list[Any] = [None] * len(tasks)
    reference_tasks = [(name, r, first_seed + r, preset) for name in references for r in range(runs)]
    total = len(tasks) + len(reference_tasks)
    finished = False
    try:
        futures = [(i, executor.submit(run_task, *tasks[i])) for i in order]
        reference_futures = [executor.submit(run_reference, *t) for t in reference_tasks]
        # One bar over filter and reference runs alike: the summary counts both the same way.
        with bar(total=total, desc="compare", unit="run", enabled=progress) as shown:
            for i, fut in futures:
                outputs[i] = fut.result()
                shown.update(1)
            reference_outputs = []
            for fut in reference_futures:
                reference_outputs.append(fut.result())
                shown.update(1)
        finished = True
    finally:
        if own:
            # On Ctrl-C or an error, do not wait for the runs in flight (worker threads never
            # see the signal): drop the queued ones and return at once.
            executor.shutdown(wait=finished, cancel_futures=True)

    alg_rank = {a: k for k, a in enumerate(algorithms)}
    items = sorted(zip(tasks, outputs), key=lambda t: (alg_rank[t[0][0]], t[0][1], t[0][2]))
    traces: dict[str, dict] = {"neff": {}, "error": {}, "map": {}}
    for task, out in items:
        alg, n, r = task[0], task[1], task[2]
        result.runs.append(out["row"])
        result.elapsed[(alg, n, r)] = out["elapsed"]
        tr = out["traces"]
        if "neff" in tr:
            traces["neff"][alg] = (tr["neff_steps"], tr["neff"])
        if "error" in tr:
            traces["error"][alg] = tr["error"]
        if "estimates" in tr:
            traces["map"][alg] = {k: tr[k] for k in ("estimates", "landmarks", "landmark_ids", "landmark_covariances")}
    result.references = [out["row"] for out in reference_outputs]
    traces["reference_error"] = {out["row"]["reference"]: out["trace"] for out in reference_outputs if out["trace"] is not None}
    truth_log = Simulator(preset=preset, seed=first_seed).run()
    traces["truth"] = {"true_poses": truth_log.true_poses, "landmarks": truth_log.landmarks}
    result.traces = traces
    return result


def _rms_interval(mean_squares: np.ndarray) -> tuple[float, float]:
    """95% interval of an RMS over runs: the t-interval of the runs' mean square errors,
    square-rooted (clipped at 0)."""
    mean, half = mean_ci(np.asarray(mean_squares, dtype=float))
    if not math.isfinite(half):
        return (math.nan, math.nan)
    return (math.sqrt(max(mean - half, 0.0)), math.sqrt(mean + half))

