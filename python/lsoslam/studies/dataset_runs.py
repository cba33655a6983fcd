"""Filters on real data: ``lsoslam dataset {mrclam,victoria-park,freiburg} PATH``.

Runs a filter over a data set for a number of seeds and prints what the data can tell:
the absolute position error against the pose ground truth (evo's APE statistics, no
alignment beyond the known start; also after a rigid alignment of the trajectory; both only
over the steps with a ground truth, whose share is ``ape_coverage``), against a position reference such as GPS, the landmark
error against the landmark ground truth (by id with known association, one-to-one within 5 m
with "ml"), the number of landmarks mapped and the time; with more than one seed, each
figure's mean and 95% interval over seeds.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from .. import algorithms as registry
from .. import datasets, io, metrics
from ..log import Log
from ..stats import mean_ci


def run_dataset(log: Log, algorithm: str = "fastslam2", n_particles: int = 100, seeds: int = 1, first_seed: int = 1, **filter_kwargs: Any) -> list[dict]:
    """One row of figures per seed (see the module docstring), with the run's result.

    ``algorithm`` is any name :func:`lsoslam.algorithms.get` accepts; ``filter_kwargs`` go
    to :meth:`~lsoslam.algorithms.Algorithm.make` (filter arguments such as
    ``data_association``, or optimiser parameters).
    """
    entry = registry.get(algorithm)
    rows = []
    for seed in range(first_seed, first_seed + seeds):
        start = time.perf_counter()
        res = entry.make(n_particles, seed, **filter_kwargs).run(log)
        wall = time.perf_counter() - start
        m = metrics.evaluate(log, res)
        row: dict[str, Any] = {"seed": seed, "time_s": wall, "landmarks_mapped": m["n_landmarks_mapped"], "result": res}
        if log.true_poses is not None:
            # Scored only where the ground truth exists; ape_coverage says how much of the run.
            row.update({f"ape_{k}": v for k, v in metrics.ape(log, res).items()})
            if metrics.coverage(log)["steps"] >= 2:
                aligned = metrics.aligned_ape(log, res)
                row.update({f"aligned_ape_{k}": aligned[k] for k in ("rmse", "mean", "max")})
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
    lines = [f"  {'figure':<22} " + " ".join(f"{'seed ' + str(r['seed']):>10}" for r in rows) + ("   mean +- 95% CI" if len(rows) > 1 else "")]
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
        p.add_argument("path")
        p.add_argument("--algorithm", type=registry.cli_name, metavar="NAME", default="fastslam2",
                       help=f"any of {', '.join(registry.names())} or an alias (default fastslam2)")
        p.add_argument("--particles", type=int, default=100)
        p.add_argument("--seeds", type=int, default=1)
        p.add_argument("--seed", type=int, default=1, help="first seed")
        default_association = "ml" if name == "victoria-park" else "known"
        p.add_argument("--association", choices=("known", "ml"), default=default_association)
        p.add_argument("--feature-management", action="store_true", help="with --association ml: delete landmarks not seen when expected")
        p.add_argument("--tum", help="write the first seed's trajectory to this TUM file")
        if name == "mrclam":
            p.add_argument("--robot", type=int, default=1)
            p.add_argument("--start", type=float, default=None, help="seconds after the first odometry row")
            p.add_argument("--duration", type=float, default=None, help="seconds")
        if name == "victoria-park":
            p.add_argument("--start", type=float, default=None, help="seconds after the first control")
            p.add_argument("--stop", type=float, default=None, help="seconds after the first control")


def run(args: argparse.Namespace) -> int:
    if args.dataset == "mrclam":
        log = datasets.load_mrclam(args.path, robot=args.robot, start_time=args.start, duration=args.duration)
    elif args.dataset == "victoria-park":
        log = datasets.load_victoria_park(args.path, start=args.start, stop=args.stop)
    else:
        log = datasets.load_freiburg(args.path)
    kwargs: dict[str, Any] = {"data_association": args.association}
    if args.feature_management:
        kwargs["feature_management"] = True
    rows = run_dataset(log, args.algorithm, args.particles, args.seeds, args.seed, **kwargs)
    print(f"{args.dataset} {args.path}: {len(log)} steps, {len(log.observations)} observations, {len(log.landmarks)} true landmarks; "
          f"{args.algorithm}, {args.particles} particles, association {args.association}{', feature management' if args.feature_management else ''}")
    print(format_rows(rows))
    if args.tum:
        io.write_tum_result(args.tum, log, rows[0]["result"])
        print(f"trajectory of seed {rows[0]['seed']} written to {args.tum} (TUM format)")
    return 0
