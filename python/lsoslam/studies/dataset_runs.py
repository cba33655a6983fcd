"""Filters on real data: ``lsoslam dataset {mrclam,victoria-park,freiburg} PATH``.

Runs a filter over a data set for a number of seeds and prints what the data can tell:
the absolute position error against the pose ground truth (evo's APE statistics, no
alignment beyond the known start; also after a rigid alignment of the trajectory; both only
over the steps with a ground truth, whose share is ``ape_coverage``), against a position reference such as GPS, the landmark
error against the landmark ground truth (by id with known association, one-to-one within 5 m
with "ml"), the number of landmarks mapped and the time; with more than one seed, each
figure's mean and 95% interval over seeds. With ``--smooth``, the batch smoother started from
each run's estimates too (``smoothed_ape_*``): what all the data of the run allow.

``lsoslam dataset mrclam PATH --robot all`` runs every robot of a ``MRCLAM_DatasetN``
folder (PATH may also be a folder of such folders) and prints one row per robot-run, each
figure the mean over seeds, and the mean over robot-runs. Every input and output is checked,
and every log loaded, before the first filter runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import algorithms as registry
from .. import anchored, datasets, io, metrics, smoother
from .._progress import bar
from ..log import Log
from ..stats import mean_ci
from . import checks
from .report import num, pm, text_table


# Linear solves of ``--smooth``: from FastSLAM 2.0's estimates four of Dataset 7's five
# robot-runs (55,000-62,000 steps) converged within 35, robot 4 not within 100 (docs/datasets.md).
SMOOTHER_ITERATIONS = 100


def run_dataset(log: Log, algorithm: str = "fastslam2", n_particles: int = 100, seeds: int = 1, first_seed: int = 1, *,
                progress: bool = True, smooth: bool = False, anchor_every: float | None = None,
                **filter_kwargs: Any) -> list[dict]:
    """One row of figures per seed (see the module docstring), with the run's result.

    ``algorithm`` is any name :func:`lsoslam.algorithms.get` accepts; ``filter_kwargs`` go
    to :meth:`~lsoslam.algorithms.Algorithm.make` (filter arguments such as
    ``data_association``, or optimiser parameters). ``progress``: a bar on stderr over the
    seeds (only when stderr is a terminal). ``smooth``: also run :func:`lsoslam.smoother.smooth`
    from each run's estimates (known association; the start that keeps it out of the local
    minima dead reckoning leads to on real data) and add ``smoothed_ape_*``,
    ``smoother_converged`` (1 or 0) and ``smoother_time_s``. ``anchor_every``: run each filter
    through :func:`lsoslam.anchored.run` with segments of that many seconds instead.
    """
    entry = registry.get(algorithm)
    rows = []
    for seed in bar(range(first_seed, first_seed + seeds), desc=f"{entry.name} seeds", unit="seed", enabled=progress):
        start = time.perf_counter()
        slam = entry.make(n_particles, seed, **filter_kwargs)
        res = slam.run(log) if anchor_every is None else anchored.run(slam, log, every=anchor_every)
        wall = time.perf_counter() - start
        m = metrics.evaluate(log, res)
        row: dict[str, Any] = {"seed": seed, "time_s": wall, "landmarks_mapped": m["n_landmarks_mapped"], "result": res}
        if log.true_poses is not None:
            # Scored only where the ground truth exists; ape_coverage says how much of the run.
            row.update({f"ape_{k}": v for k, v in metrics.ape(log, res).items()})
            if metrics.coverage(log)["steps"] >= 2:
                aligned = metrics.aligned_ape(log, res)
                row.update({f"aligned_ape_{k}": aligned[k] for k in ("rmse", "mean", "max")})
        if smooth:
            start = time.perf_counter()
            smoothed = smoother.smooth(log, initial=res.estimates, max_iterations=SMOOTHER_ITERATIONS)
            row["smoother_time_s"] = time.perf_counter() - start
            row["smoother_converged"] = float(smoothed.stats["converged"])
            if log.true_poses is not None:
                row.update({f"smoothed_ape_{k}": v for k, v in metrics.ape(log, smoothed).items() if k in ("rmse", "mean", "max")})
        if log.reference is not None:
            row.update({f"{log.reference['name']}_{k}": v for k, v in metrics.error_statistics(metrics.reference_errors(log, res)).items()})
        if len(log.landmarks):
            _, lm = metrics.landmark_errors(log, res)
            row.update({"landmarks_matched": len(lm), **{f"landmark_{k}": v for k, v in metrics.error_statistics(lm).items()}})
            if log.true_poses is None and res.data_association == "known" and len(res.landmarks) >= 2:
                # The start pose is not in the ground truth's frame: compare shapes after a
                # rigid alignment of the map.
                aligned = metrics.aligned_landmark_errors(log, res)
                row.update({f"aligned_landmark_{k}": v for k, v in metrics.error_statistics(aligned).items() if k in ("rmse", "mean", "max")})
        rows.append(row)
    return rows


def format_rows(rows: list[dict]) -> str:
    """Per-seed figures, and their mean and 95% interval when there are several seeds."""
    keys = [k for k in rows[0] if k not in ("seed", "result")]
    lines = [f"  {'metric':<22} " + " ".join(f"{'seed ' + str(r['seed']):>10}" for r in rows) + ("   mean +- 95% CI" if len(rows) > 1 else "")]
    for k in keys:
        values = np.array([float(r[k]) for r in rows])
        line = f"  {k:<22} " + " ".join(f"{v:>10.3f}" for v in values)
        if len(rows) > 1:
            mean, half = mean_ci(values)
            line += f"   {mean:.3f} +- {half:.3f}"
        lines.append(line)
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="dataset", required=True)
    for name, help_text in [
        ("mrclam", "UTIAS MRCLAM: a MRCLAM_DatasetN folder"),
        ("victoria-park", "ACFR Victoria Park: the folder with VictoriaParkSinSincronizar.mat and aa3_gpsx.mat"),
        ("freiburg", "Freiburg robot-mapping course: the folder with sensor_data.dat and world.dat"),
    ]:
        p = sub.add_parser(name, help=help_text)
        p.add_argument("path", help="the data folder")
        p.add_argument("--algorithm", type=registry.cli_name, metavar="NAME", default="fastslam2",
                       help=f"any of {', '.join(registry.names())} or an alias")
        p.add_argument("--particles", type=int, default=100, help="particles (EKF-SLAM: ignored)")
        p.add_argument("--seeds", type=int, default=1, help="number of seeds")
        p.add_argument("--seed", type=int, default=1, help="first seed")
        default_association = "ml" if name == "victoria-park" else "known"
        p.add_argument("--association", choices=("known", "ml"), default=default_association, help="data association")
        p.add_argument("--feature-management", action="store_true", help="with --association ml: delete landmarks not seen when expected")
        p.add_argument("--quiet", action="store_true", help="no progress bar")
        p.add_argument("--smooth", action="store_true",
                       help="also run the batch smoother from each run's estimates (known association): what all "
                            "the data allow")
        p.add_argument("--anchor-every", type=float, default=None, metavar="SECONDS",
                       help="restart the filter every SECONDS from the batch smoother's solution of the data so far "
                            "(lsoslam.anchored.run; known association, particle filters)")
        if name in ("mrclam", "freiburg"):
            p.add_argument("--localisation", action="store_true",
                           help="localise against the data set's surveyed landmark map (fixed) instead of SLAM")
        if name == "mrclam":
            p.add_argument("--calibrate", type=float, default=None, metavar="SECONDS",
                           help="fit the odometry's scales and lag on the first SECONDS against the ground truth "
                                "(lsoslam.calibration), correct the controls, and score only after them")
            p.add_argument("--odometry", choices=("recorded", "platform"), default="recorded",
                           help="'platform': correct the commands by the MRCLAM platform's scales and lag "
                                "(lsoslam.datasets.MRCLAM_ODOMETRY, measured on Dataset 7) before filtering")
        p.add_argument("--tum", help="write the first seed's trajectory to this TUM file (with --robot all: "
                                     "one file per robot-run, NAME_DatasetN_robotR.tum)")
        if name == "mrclam":
            p.add_argument("--robot", type=_robot, default=1,
                           help="robot number, or 'all' for every robot of the folder; with a folder of MRCLAM_DatasetN "
                                "folders, that robot of each")
            p.add_argument("--start", type=float, default=None, help="seconds after the first odometry row")
            p.add_argument("--duration", type=float, default=None, help="seconds")
        if name == "victoria-park":
            p.add_argument("--start", type=float, default=None, help="seconds after the first control")
            p.add_argument("--stop", type=float, default=None, help="seconds after the first control")


def _robot(text: str) -> int | str:
    """``--robot``: a robot number >= 1, or ``all``."""
    if text.strip().lower() == "all":
        return "all"
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a robot number >= 1 or 'all', got {text!r}")
    return value


_ROBOT_FILE = re.compile(r"Robot(\d+)_Odometry\.dat")


def mrclam_runs(path: str | Path, robot: int | str = 1) -> list[tuple[Path, int]]:
    """The (data set folder, robot) pairs a MRCLAM path and ``--robot`` name.

    Parameters
    ----------
    path : path
        A ``MRCLAM_DatasetN`` folder (one with ``Barcodes.dat``), or a folder of them.
    robot : int or "all"
        A robot number, or every robot with a ``Robot<N>_Odometry.dat`` file.

    Returns
    -------
    list of (Path, int)
        In folder then robot order.

    Raises
    ------
    ValueError
        If the path is not such a folder, or no data set in it has the robot.
    """
    folder = checks.input_folder(path)
    if (folder / "Barcodes.dat").is_file():
        sets = [folder]
    else:
        sets = sorted(d for d in folder.iterdir() if d.is_dir() and (d / "Barcodes.dat").is_file())
    if not sets:
        raise ValueError(f"path: expected a MRCLAM_DatasetN folder (with Barcodes.dat) or a folder of them, got {str(folder)!r}")
    found = {d: sorted(int(m.group(1)) for f in d.iterdir() if (m := _ROBOT_FILE.fullmatch(f.name))) for d in sets}
    pairs = [(d, r) for d in sets for r in found[d] if robot == "all" or r == robot]
    if not pairs:
        have = "; ".join(f"{d.name}: {', '.join(map(str, rs)) or 'none'}" for d, rs in found.items())
        raise ValueError(f"--robot: expected a robot with a Robot<N>_Odometry.dat file ({have}), got {robot}")
    return pairs


def _run_name(folder: Path, robot: int) -> str:
    return f"{folder.name} robot {robot}"


def _load(args: argparse.Namespace, pairs: list[tuple[Path, int]]) -> list[tuple[str, Log]]:
    """(name, log) of every run the arguments name (``pairs`` for MRCLAM), all loaded (and
    so checked) up front."""
    try:
        if args.dataset == "mrclam":
            return [(_run_name(folder, r), datasets.load_mrclam(folder, robot=r, start_time=args.start, duration=args.duration,
                                                                      odometry=args.odometry))
                    for folder, r in pairs]
        checks.input_folder(args.path)
        if args.dataset == "victoria-park":
            return [(str(args.path), datasets.load_victoria_park(args.path, start=args.start, stop=args.stop))]
        return [(str(args.path), datasets.load_freiburg(args.path))]
    except OSError as exc:
        # A file the folder lacks or that cannot be read: one line, as for a bad value.
        what = f"{exc.filename!r} ({exc.strerror})" if exc.filename else str(exc)
        raise ValueError(f"path: cannot read {what}") from None


def _calibrated(log: Log, duration: float) -> Log:
    """The log with its odometry corrected by a fit on its first ``duration`` s, its truth
    marked valid only after them (so nothing is scored where the fit saw the reference)."""
    from .. import calibration

    fit = calibration.fit_odometry(log, duration)
    out = calibration.apply_odometry_calibration(log, fit)
    valid = calibration.after_window(out, duration)
    if out.truth_valid is not None:
        valid &= out.truth_valid
    return dataclasses.replace(out, truth_valid=valid)


def _tum_path(tum: str, name: str) -> Path:
    """Per robot-run TUM file: ``out.tum`` -> ``out_MRCLAM_Dataset7_robot2.tum``."""
    p = Path(tum)
    return p.with_name(f"{p.stem}_{name.replace(' ', '_')}{p.suffix or '.tum'}")


def summary_row(name: str, log: Log, rows: list[dict]) -> dict:
    """One robot-run's figures, each the mean over its seeds (``rows`` of
    :func:`run_dataset`), with the dead-reckoning APE of the log and its coverage."""
    out: dict[str, Any] = {"run": name, "steps": len(log), "seeds": len(rows)}
    keys = [k for k in rows[0] if k not in ("seed", "result")]
    for k in keys:
        values = np.array([float(r[k]) for r in rows])
        out[k], out[f"{k}_ci95"] = mean_ci(values)
    if log.true_poses is not None:
        dr = dataclasses.replace(rows[0]["result"], estimates=log.dead_reckoning())
        out["dead_reckoning_ape_rmse"] = metrics.ape(log, dr)["rmse"]
    return out


# Columns of the robot-run table: (key, header); those a run lacks are left out.
_TABLE = (
    ("ape_rmse", "APE rmse m"),
    ("ape_mean", "APE mean m"),
    ("aligned_ape_rmse", "aligned APE rmse m"),
    ("dead_reckoning_ape_rmse", "dead reckoning m"),
    ("smoothed_ape_mean", "smoothed APE mean m"),
    ("ape_coverage", "coverage"),
    ("landmark_rmse", "landmark rmse m"),
    ("aligned_landmark_rmse", "aligned landmark rmse m"),
    ("landmarks_mapped", "mapped"),
    ("time_s", "time s"),
)


def format_summary(summaries: list[dict]) -> str:
    """One row per robot-run (mean +- 95% interval over seeds where there are several) and
    a last row with the mean over robot-runs."""
    cols = [(k, h) for k, h in _TABLE if any(k in s for s in summaries)]
    several = any(s["seeds"] > 1 for s in summaries)

    def cell(s: dict, k: str) -> str:
        if k not in s:
            return "-"
        if k == "landmarks_mapped":
            return f"{s[k]:.1f}"
        return pm(s[k], s[f"{k}_ci95"]) if several and k.startswith(("ape_", "aligned_ape")) and k != "ape_coverage" else num(s[k], 3)

    rows = [[s["run"], s["steps"], *(cell(s, k) for k, _ in cols)] for s in summaries]
    mean = ["mean", int(np.mean([s["steps"] for s in summaries]))]
    for k, _ in cols:
        values = [s[k] for s in summaries if k in s]
        mean.append(("-" if not values else f"{np.mean(values):.1f}" if k == "landmarks_mapped" else num(float(np.mean(values)), 3)))
    rows.append(mean)
    note = f"; '+-': 95% interval over {summaries[0]['seeds']} seeds" if several else ""
    return text_table(f"{len(summaries)} robot-runs, figures the mean over seeds{note}",
                      ["run", "steps", *(h for _, h in cols)], rows)


def run(args: argparse.Namespace) -> int:
    """Run ``lsoslam dataset``: check everything, load every log, run, print."""
    checks.feature_management(args.association, args.feature_management)
    kwargs: dict[str, Any] = {"data_association": args.association, "progress": not args.quiet}
    if args.feature_management:
        kwargs["feature_management"] = True
    # Arguments and outputs first (no file touched), then every log (loading checks the
    # data), then the runs.
    checks.at_least(args.seeds, "--seeds", 1)
    checks.filters([args.algorithm], [args.particles], [args.seed, args.seed + args.seeds - 1],
                   **{k: v for k, v in kwargs.items() if k != "progress"})
    pairs = mrclam_runs(args.path, args.robot) if args.dataset == "mrclam" else []
    multi = args.dataset == "mrclam" and (args.robot == "all" or len(pairs) > 1)
    if args.tum and not multi:
        checks.output_file(args.tum, "--tum")
    if args.tum and multi:
        for folder, r in pairs:
            checks.output_file(_tum_path(args.tum, _run_name(folder, r)), "--tum")
    localise = getattr(args, "localisation", False)
    if localise and args.algorithm == "ekf-slam":
        raise ValueError("--localisation: applies to the particle filters, not to ekf-slam")
    calibrate = getattr(args, "calibrate", None)
    if calibrate is not None and not calibrate > 0:
        raise ValueError(f"--calibrate: expected a duration > 0 s, got {calibrate!r}")
    platform = getattr(args, "odometry", "recorded") == "platform"
    if calibrate is not None and platform:
        raise ValueError("--calibrate: fits the odometry itself; give it without --odometry platform")
    smooth = getattr(args, "smooth", False)
    if smooth and args.association != "known":
        raise ValueError("--smooth: the batch smoother needs known association; give it with --association known")
    if smooth and localise:
        raise ValueError("--smooth: the smoother maps the landmarks itself; give it without --localisation")
    if smooth:
        kwargs["smooth"] = True
    anchor_every = getattr(args, "anchor_every", None)
    if anchor_every is not None:
        if not anchor_every > 0:
            raise ValueError(f"--anchor-every: expected a duration > 0 s, got {anchor_every!r}")
        if args.association != "known" or localise or args.algorithm == "ekf-slam":
            raise ValueError("--anchor-every: re-anchors a particle filter with known association on a map of its own; "
                             "give it without --association ml, --localisation and ekf-slam")
        kwargs["anchor_every"] = anchor_every
    logs = _load(args, pairs)
    if calibrate is not None:
        logs = [(name, _calibrated(log, calibrate)) for name, log in logs]
    setting = (f"{registry.label(args.algorithm)}, {args.particles} particles, association {args.association}"
               f"{', feature management' if args.feature_management else ''}"
               f"{', localisation on the surveyed map' if localise else ''}"
               f"{', platform odometry model' if platform else ''}"
               f"{f', odometry calibrated on the first {calibrate:g} s (scored after them)' if calibrate else ''}"
               f"{f', re-anchored by the smoother every {anchor_every:g} s' if anchor_every else ''}"
               f"{', then the batch smoother from its estimates' if smooth else ''}")

    def log_kwargs(log: Log) -> dict[str, Any]:
        return {**kwargs, "landmark_map": (log.landmark_ids, log.landmarks)} if localise else kwargs

    if not multi:
        (_, log), = logs
        rows = run_dataset(log, args.algorithm, args.particles, args.seeds, args.seed, **log_kwargs(log))
        print(f"{args.dataset} {args.path}: {len(log)} steps, {len(log.observations)} observations, {len(log.landmarks)} true landmarks; {setting}")
        print(format_rows(rows))
        if args.tum:
            io.write_tum_result(args.tum, log, rows[0]["result"])
            print(f"trajectory of seed {rows[0]['seed']} written to {args.tum} (TUM format)")
        return 0
    print(f"{args.dataset} {args.path}: {len(logs)} robot-runs; {setting}")
    summaries = []
    for name, log in bar(logs, desc="robot-runs", unit="log", enabled=not args.quiet):
        rows = run_dataset(log, args.algorithm, args.particles, args.seeds, args.seed, **log_kwargs(log))
        summaries.append(summary_row(name, log, rows))
        if args.tum:
            io.write_tum_result(_tum_path(args.tum, name), log, rows[0]["result"])
    print(format_summary(summaries))
    if args.tum:
        print(f"trajectories of seed {args.seed} written to {_tum_path(args.tum, '<run>')} (TUM format)")
    return 0
