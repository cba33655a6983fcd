"""Every swarm FastSLAM on the same runs: scenarios x algorithms x particle counts, with the
floor beside them (``lsoslam swarms``).

On each simulated scenario (the paper's preset, Bailey's, the mine) run ``r`` simulates one
log with seed ``first_seed + r`` and every configuration runs on it with the same filter seed,
so differences to FastSLAM 2.0 are paired; the PCRB, EKF-SLAM and the batch smoother run once
per log. On MRCLAM Dataset 7 (with ``mrclam=PATH``) the runs are (robot, seed) pairs on the
five robot-runs with the platform odometry model, scored where Vicon has a pose; the PCRB needs
the true controls, which real data does not have, so its row is empty there, and the smoother
starts from FastSLAM 2.0's estimate rather than from dead reckoning.

Example::

    from lsoslam.studies.swarm_table import run_swarm_table
    table = run_swarm_table(scenarios=("mine",), particles=(20,), runs=3)
    print(table.format())
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import algorithms as registry
from .. import metrics
from .._progress import bar
from ..optimizer import LITERAL_READING
from ..stats import mean_ci
from .experiments import REFERENCES, run_experiment
from .report import jsonable, num, pm, text_table, write_csv

#: The scenarios simulated by default.
SCENARIOS = ("paper", "bailey", "mine")

#: (label, registry name, parameters): FastSLAM 2.0, and consistent with a doubled sensor
#: noise; the lion swarm in the paper's mode, in the paper's words taken literally
#: (:meth:`~lsoslam.LsoOptimizer.literal`) and in two other readings (Section 3's original
#: rules; the translation-invariant perturbation); GFA, PSO and the firefly algorithm. Each at
#: its defaults otherwise.
CONFIGURATIONS: tuple[tuple[str, str, dict], ...] = (
    ("FastSLAM 2.0", "fastslam2", {}),
    ("FastSLAM 2.0, observation_noise_scale=2", "fastslam2", {"observation_noise_scale": 2.0}),
    ("LSO-FastSLAM 2.0", "lso-fastslam2", {}),
    ("LSO, the paper's literal reading", "lso-fastslam2", dict(LITERAL_READING)),
    ("LSO, original rules (Section 3)", "lso-fastslam2", {"mode": "original"}),
    ("LSO, invariant perturbation", "lso-fastslam2", {"variant": "invariant"}),
    ("GFA-FastSLAM 2.0", "gfa-fastslam2", {}),
    ("PSO-FastSLAM 2.0", "pso-fastslam2", {}),
    ("Firefly-FastSLAM 2.0", "firefly-fastslam2", {}),
)

_FLOOR_LABELS = {"pcrb": "PCRB (sqrt of the trace)", "ekf-slam": "EKF-SLAM", "smoother": "batch smoother"}


@dataclass
class SwarmTable:
    """The outcome of :func:`run_swarm_table`.

    Attributes
    ----------
    rows : list of dict
        One per (scenario, configuration, N): ``scenario``, ``label``, ``algorithm``,
        ``params``, ``particles``, ``runs``, ``mean_localization_error`` and
        ``rmse_landmarks`` with ``*_ci95`` half-widths, ``difference`` to FastSLAM 2.0 on the
        same runs with ``difference_ci95`` (NaN for FastSLAM 2.0 itself), ``nees_in_band``
        (mean fraction of steps in the 95% band) with its interval, ``neff_mean`` and
        ``time_median`` (s per run).
    floor : list of dict
        One per (scenario, reference): ``scenario``, ``reference``,
        ``mean_localization_error`` with its interval (NaN where it cannot be computed).
    settings : dict
        What ran, and the wall time of the whole table (``wall_s``).
    """

    rows: list = field(default_factory=list)
    floor: list = field(default_factory=list)
    settings: dict = field(default_factory=dict)

    def format(self) -> str:
        """The table and the floor as aligned text."""
        head = (f"{self.settings.get('runs')} runs per cell (MRCLAM: robot-runs x seeds), particles "
                f"{self.settings.get('particles')}, in {self.settings.get('wall_s', math.nan):.0f} s; '+-' is the 95% "
                f"interval over runs; difference: paired, to FastSLAM 2.0 on the same runs (negative = better)")
        table = text_table(
            "Mean localization error and landmark RMSE (m), pose NEES in its 95% band, Neff, time per run",
            ["scenario", "algorithm", "N", "loc. error", "difference", "landmark RMSE", "NEES in band", "Neff", "s/run"],
            [[r["scenario"], r["label"], r["particles"], pm(r["mean_localization_error"], r["mean_localization_error_ci95"]),
              "-" if not math.isfinite(r["difference"]) else pm(r["difference"], r["difference_ci95"]),
              pm(r["rmse_landmarks"], r["rmse_landmarks_ci95"]), pm(r["nees_in_band"], r["nees_in_band_ci95"]),
              num(r["neff_mean"], 1), num(r["time_median"], 3)] for r in self.rows])
        floor = text_table(
            "The floor on the same runs: mean localization error (m)",
            ["scenario", "reference", "loc. error"],
            [[f["scenario"], _FLOOR_LABELS.get(f["reference"], f["reference"]),
              "-" if not math.isfinite(f["mean_localization_error"]) else pm(f["mean_localization_error"], f["mean_localization_error_ci95"])]
             for f in self.floor])
        return "\n\n".join([head, table, floor])

    def save(self, folder: str | os.PathLike) -> list[Path]:
        """Write ``swarm_table.csv``, ``swarm_floor.csv``, ``swarm_table.json`` and, with
        matplotlib, ``error_vs_time.png`` (one panel per scenario). Returns the paths."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        out = [folder / "swarm_table.csv", folder / "swarm_floor.csv", folder / "swarm_table.json"]
        rows = [{**r, "params": json.dumps(r["params"])} for r in self.rows]
        write_csv(out[0], list(rows[0]) if rows else [], rows)
        write_csv(out[1], list(self.floor[0]) if self.floor else [], self.floor)
        out[2].write_text(json.dumps(jsonable({"rows": self.rows, "floor": self.floor, "settings": self.settings}), indent=2))
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            return out
        out.append(self._figure(folder / "error_vs_time.png"))
        return out

    def _figure(self, path: Path) -> Path:
        from ..viz.plot import offscreen_axes, save

        scenarios = list(dict.fromkeys(r["scenario"] for r in self.rows))
        ax = offscreen_axes(figsize=(5.5 * len(scenarios), 4.5))
        fig = ax.figure
        fig.clear()
        axes = fig.subplots(1, len(scenarios), squeeze=False)[0]
        for a, scenario in zip(axes, scenarios):
            for label in dict.fromkeys(r["label"] for r in self.rows):
                rows = sorted((r for r in self.rows if r["scenario"] == scenario and r["label"] == label), key=lambda r: r["particles"])
                if not rows:
                    continue
                t = [r["time_median"] for r in rows]
                e = [r["mean_localization_error"] for r in rows]
                h = [r["mean_localization_error_ci95"] for r in rows]
                a.errorbar(t, e, yerr=h, marker="o", capsize=3, lw=1, label=label)
            for f in self.floor:
                if f["scenario"] == scenario and f["reference"] == "smoother" and math.isfinite(f["mean_localization_error"]):
                    a.axhline(f["mean_localization_error"], color="k", ls="--", lw=1, label="batch smoother")
            a.set_xscale("log")
            a.set(xlabel="time per run (s)", ylabel="mean localization error (m)", title=scenario)
            a.legend(fontsize=7)
        save(axes[0], path)
        return path


def run_swarm_table(
    scenarios: Sequence[str] = SCENARIOS,
    particles: Sequence[int] = (20, 100),
    runs: int = 20,
    *,
    mrclam: str | os.PathLike | None = None,
    mrclam_seeds: int = 5,
    mrclam_duration: float | None = None,
    configurations: Sequence[tuple[str, str, dict]] = CONFIGURATIONS,
    first_seed: int = 1,
    workers: int | None = None,
    progress: bool = True,
) -> SwarmTable:
    """Run every configuration on every scenario (see the module docstring).

    Parameters
    ----------
    scenarios : sequence of str
        Simulator presets among ``"paper"``, ``"bailey"``, ``"mine"``.
    particles : sequence of int
        Particle counts.
    runs : int
        Runs (logs) per simulated scenario.
    mrclam : path, optional
        A ``MRCLAM_Dataset7`` folder (or any MRCLAM data set): adds its robot-runs as a
        scenario, ``mrclam_seeds`` seeds each, on the first ``mrclam_duration`` seconds of
        each (default: the whole run).
    configurations : sequence of (label, algorithm, params)
        Default :data:`CONFIGURATIONS`; the first must be FastSLAM 2.0 at its defaults (the
        baseline of the differences).
    first_seed : int
        Seed of the first run.
    workers : int, optional
        Threads for the simulated scenarios' runs (default: all cores).
    progress : bool
        Progress bars on stderr (only on a terminal).

    Returns
    -------
    SwarmTable
    """
    configurations = [(str(l), registry.resolve(a), dict(p)) for l, a, p in configurations]
    if not configurations or configurations[0][1:] != ("fastslam2", {}):
        raise ValueError("configurations: expected FastSLAM 2.0 at its defaults first (the baseline), "
                         f"got {configurations[0] if configurations else 'none'}")
    if len({c[0] for c in configurations}) != len(configurations):
        raise ValueError("configurations: expected distinct labels")
    bad = [s for s in scenarios if s not in SCENARIOS]
    if bad:
        raise ValueError(f"scenarios: expected names among {SCENARIOS}, got {bad}")
    particles = tuple(int(n) for n in particles)
    start = time.perf_counter()
    table = SwarmTable(settings={"scenarios": list(scenarios), "particles": list(particles), "runs": int(runs),
                                 "first_seed": int(first_seed), "configurations": [list(c) for c in configurations],
                                 "mrclam": None if mrclam is None else str(mrclam), "mrclam_seeds": int(mrclam_seeds)})
    for scenario in scenarios:
        samples = _simulated(scenario, configurations, particles, runs, first_seed, workers, progress, table.floor)
        table.rows += _summarise(scenario, configurations, particles, samples)
    if mrclam is not None:
        samples = _mrclam(Path(mrclam), configurations, particles, mrclam_seeds, mrclam_duration, first_seed, progress, table.floor)
        table.rows += _summarise("MRCLAM " + Path(mrclam).name, configurations, particles, samples)
    table.settings["wall_s"] = time.perf_counter() - start
    return table


def _simulated(scenario, configurations, particles, runs, first_seed, workers, progress, floor) -> dict:
    """(label, N) -> {run: (metrics, seconds)} on one preset; appends its floor rows."""
    samples: dict = {}
    for k, (label, algorithm, params) in enumerate(configurations):
        res = run_experiment(particles=particles, runs=runs, algorithms=(algorithm,), preset=scenario,
                             first_seed=first_seed, workers=workers, params={algorithm: params} if params else None,
                             progress=progress, references=REFERENCES if k == 0 else ())
        for r in res.runs:
            samples.setdefault((label, r["particles"]), {})[r["run"]] = (r, res.elapsed[(algorithm, r["particles"], r["run"])])
        for name in REFERENCES if k == 0 else ():
            values = np.array([x["mean_localization_error"] for x in res.references if x["reference"] == name], dtype=float)
            mean, half = mean_ci(values)
            floor.append({"scenario": scenario, "reference": name, "mean_localization_error": mean, "mean_localization_error_ci95": half})
    return samples


def _mrclam(folder, configurations, particles, seeds, duration, first_seed, progress, floor) -> dict:
    """As :func:`_simulated` on the robot-runs of a MRCLAM folder (platform odometry)."""
    from .. import datasets, smoother
    from ..ekf_slam import EkfSlam
    from .dataset_runs import mrclam_runs

    logs = [datasets.load_mrclam(f, robot=r, odometry="platform", duration=duration) for f, r in mrclam_runs(folder, "all")]
    samples: dict = {}
    jobs = [(label, algorithm, params, n, i, s) for label, algorithm, params in configurations for n in particles
            for i in range(len(logs)) for s in range(first_seed, first_seed + seeds)]
    for label, algorithm, params, n, i, s in bar(jobs, desc="MRCLAM", unit="run", enabled=progress):
        t0 = time.perf_counter()
        res = registry.get(algorithm).make(n, s, **params).run(logs[i])
        wall = time.perf_counter() - t0
        samples.setdefault((label, n), {})[(i, s)] = (metrics.evaluate(logs[i], res), wall)
    # The smoother starts from FastSLAM 2.0's estimate (100 particles, the first seed): from
    # dead reckoning, a minute-long run's rotation leaves Gauss-Newton in a worse minimum.
    def smoothed(log):
        start = registry.get("fastslam2").make(100, first_seed).run(log).estimates
        return metrics.evaluate(log, smoother.smooth(log, initial=start))["mean_localization_error"]

    refs = {"ekf-slam": [metrics.evaluate(log, EkfSlam().run(log))["mean_localization_error"] for log in logs],
            "smoother": [smoothed(log) for log in logs]}
    name = "MRCLAM " + folder.name
    floor.append({"scenario": name, "reference": "pcrb", "mean_localization_error": math.nan, "mean_localization_error_ci95": math.nan})
    for ref, values in refs.items():
        mean, half = mean_ci(np.array(values, dtype=float))
        floor.append({"scenario": name, "reference": ref, "mean_localization_error": mean, "mean_localization_error_ci95": half})
    return samples


def _summarise(scenario, configurations, particles, samples) -> list[dict]:
    rows = []
    for label, algorithm, params in configurations:
        for n in particles:
            cell = samples.get((label, n), {})
            base = samples.get((configurations[0][0], n), {})
            keys = sorted(cell)
            m = {k: np.array([cell[r][0][k] for r in keys], dtype=float)
                 for k in ("mean_localization_error", "rmse_landmarks", "nees_in_band", "neff_mean")}
            common = [r for r in keys if r in base]
            diff = np.array([cell[r][0]["mean_localization_error"] - base[r][0]["mean_localization_error"] for r in common])
            row: dict[str, Any] = {"scenario": scenario, "label": label, "algorithm": algorithm, "params": params,
                                   "particles": n, "runs": len(keys)}
            for k in ("mean_localization_error", "rmse_landmarks", "nees_in_band"):
                row[k], row[k + "_ci95"] = mean_ci(m[k])
            row["neff_mean"] = float(np.nanmean(m["neff_mean"])) if len(keys) else math.nan
            if label == configurations[0][0]:
                row["difference"], row["difference_ci95"] = math.nan, math.nan
            else:
                row["difference"], row["difference_ci95"] = mean_ci(diff)
            row["time_median"] = float(np.median([cell[r][1] for r in keys])) if keys else math.nan
            rows.append(row)
    return rows


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``lsoslam swarms`` options to ``parser``."""
    parser.add_argument("--scenarios", nargs="+", choices=SCENARIOS, default=list(SCENARIOS), help="simulated scenarios")
    parser.add_argument("--algorithms", nargs="+", type=registry.cli_name, metavar="NAME", default=None,
                        help="only the configurations of these algorithms (FastSLAM 2.0, the baseline, always runs); "
                             f"default all of: {', '.join(dict.fromkeys(c[1] for c in CONFIGURATIONS))}")
    parser.add_argument("--particles", type=int, nargs="+", default=[20, 100], help="particle counts")
    parser.add_argument("--runs", type=int, default=20, help="runs (logs) per simulated scenario")
    parser.add_argument("--mrclam", default=None, metavar="PATH",
                        help="a MRCLAM_DatasetN folder: add its robot-runs (platform odometry) as a scenario")
    parser.add_argument("--mrclam-seeds", type=int, default=5, help="seeds per MRCLAM robot-run")
    parser.add_argument("--seed", type=int, default=1, help="seed of the first run")
    parser.add_argument("--workers", type=int, default=None, help="worker threads (None: all cores)")
    parser.add_argument("--out", default="runs/swarms", help="output folder")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Run ``lsoslam swarms``: every configuration on every scenario; print and save the table."""
    from . import checks

    if args.runs < 1 or args.mrclam_seeds < 1:
        raise ValueError(f"--runs and --mrclam-seeds: expected >= 1, got {args.runs} and {args.mrclam_seeds}")
    if args.mrclam is not None:
        checks.input_folder(args.mrclam)
    configurations = CONFIGURATIONS
    if args.algorithms is not None:
        wanted = {registry.resolve(a) for a in args.algorithms} | {"fastslam2"}
        known = dict.fromkeys(c[1] for c in CONFIGURATIONS)
        missing = sorted(wanted - set(known))
        if missing:
            raise ValueError(f"--algorithms: expected algorithms among {', '.join(known)}, got {', '.join(missing)}")
        configurations = tuple(c for c in CONFIGURATIONS if c[1] in wanted)
    table = run_swarm_table(args.scenarios, args.particles, args.runs, mrclam=args.mrclam, mrclam_seeds=args.mrclam_seeds,
                            configurations=configurations, first_seed=args.seed, workers=args.workers, progress=not args.quiet)
    print(table.format())
    paths = table.save(args.out)
    print(f"\nsaved to {args.out}: {', '.join(p.name for p in paths)}")
    return 0
