"""The ``lsoslam`` command: ``run``, ``bench``, ``compare``, ``sweep``, ``tradeoff`` and ``dataset``.

Every subcommand checks its arguments, inputs and outputs before any work
(:mod:`lsoslam.studies.checks`); a refusal is one line on stderr and exit status 2, usage
errors included.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from . import algorithms, metrics
from .simulator import PRESETS, Simulator
from .studies import bench, checks
from .stats import mean_ci

_SHOWN = (
    "mean_localization_error",
    "localization_error_variance",
    "rmse_x",
    "rmse_y",
    "rmse_landmarks",
    "neff_mean",
    "nees_mean",
    "n_landmarks_mapped",
    "elapsed",
)


class _Parser(argparse.ArgumentParser):
    """argparse's parser with a one-line usage error (argparse prints the usage first)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _run(args: argparse.Namespace) -> int:
    overrides = {} if args.loops is None else {"loops": args.loops}
    if args.clutter_rate:
        overrides["clutter_rate"] = args.clutter_rate
    filter_kwargs = {"data_association": args.association} if args.association == "ml" else {}
    if args.feature_management:
        filter_kwargs["feature_management"] = True
    entry = algorithms.get(args.algorithm)
    # Everything checked before the first simulation: the seeds, the simulator's and the
    # filter's arguments.
    checks.at_least(args.seeds, "--seeds", 1)
    seeds = range(args.seed, args.seed + args.seeds)
    for seed in (seeds[0], seeds[-1]):
        Simulator(preset=args.preset, seed=seed, **overrides)
    checks.filters([args.algorithm], [args.particles], [seeds[0], seeds[-1]], **filter_kwargs)
    per_seed = []
    for seed in seeds:
        log = Simulator(preset=args.preset, seed=seed, **overrides).run()
        res = entry.make(args.particles, seed, **filter_kwargs).run(log)
        per_seed.append(metrics.evaluate(log, res))
    print(f"{args.algorithm}, {args.particles} particles, preset {args.preset!r}, {len(log)} steps, seeds {args.seed}..{args.seed + args.seeds - 1}")
    if args.seeds == 1:
        for key in _SHOWN:
            print(f"  {key:<28} {per_seed[0][key]:.4f}")
    else:
        print(f"  {'metric':<28} {'mean':>9} {'95% CI +-':>10}   per seed")
        for key in _SHOWN:
            values = np.array([m[key] for m in per_seed])
            mean, half = mean_ci(values)
            print(f"  {key:<28} {mean:>9.4f} {half:>10.4f}   " + " ".join(f"{v:.3f}" for v in values))
    return 0


def _compare(args: argparse.Namespace) -> int:
    from .studies.experiments import run_experiment

    # Only the iterations given: the others keep their optimiser's default.
    params = {e.name: {"iterations": getattr(args, _iterations_dest(e))} for e in _swarm_entries()
              if getattr(args, _iterations_dest(e)) is not None}
    _check_study(args, params)
    checks.output_folder(args.out)
    res = run_experiment(
        particles=args.particles,
        runs=args.runs,
        algorithms=args.algorithms,
        preset=args.preset,
        first_seed=args.seed,
        workers=args.workers,
        params=params,
        progress=not args.quiet,
    )
    print(res.format_tables())
    paths = res.save(args.out)
    print(f"\nsaved to {args.out}: " + ", ".join(p.name for p in paths))
    return 0


def _value(text: str) -> int | float | str:
    """A swept value as typed: an integer, else a float (``inf`` too), else a string."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _check_study(args: argparse.Namespace, params: dict) -> None:
    """The options ``compare`` and ``sweep`` share, before any run."""
    checks.at_least(args.runs, "--runs", 1)
    if args.workers is not None:
        checks.at_least(args.workers, "--workers", 1)
    algs = getattr(args, "algorithms", None) or [args.algorithm]
    seeds = [args.seed, args.seed + args.runs - 1]
    for seed in seeds:
        Simulator(preset=args.preset, seed=seed)
    checks.filters(algs, args.particles, seeds, params=params)


def _sweep(args: argparse.Namespace) -> int:
    from .studies.sweep import format_sweep, run_sweep

    values = [_value(v) for v in args.values]
    _check_study(args, {})
    rows = run_sweep(
        args.parameter,
        values,
        algorithm=args.algorithm,
        particles=args.particles,
        runs=args.runs,
        preset=args.preset,
        first_seed=args.seed,
        workers=args.workers,
        progress=not args.quiet,
    )
    print(format_sweep(rows))
    return 0


def _swarm_entries() -> list[algorithms.Algorithm]:
    return [e for e in algorithms.entries() if e.optimizer_name is not None]


def _iterations_dest(entry: algorithms.Algorithm) -> str:
    return f"{entry.short.replace('-', '_')}_iterations"


def _names_help(default: str) -> str:
    return f"any of {', '.join(algorithms.names())} or an alias (default {default})"


def main(argv: list[str] | None = None) -> int:
    parser = _Parser(prog="lsoslam", description="Landmark SLAM with particle filters.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate the paper's scenario and print a filter's errors")
    run.add_argument("--algorithm", type=algorithms.cli_name, metavar="NAME", default="fastslam2", help=_names_help("fastslam2"))
    run.add_argument("--particles", type=int, default=100)
    run.add_argument("--preset", choices=PRESETS, default="paper")
    run.add_argument("--loops", type=int, default=None, help="override the preset's number of loops")
    run.add_argument("--seed", type=int, default=1, help="first seed (simulator and filter)")
    run.add_argument("--seeds", type=int, default=1, help="number of seeds; > 1 prints mean and 95%% CI")
    run.add_argument("--association", choices=("known", "ml"), default="known", help="data association")
    run.add_argument("--feature-management", action="store_true", help="with --association ml")
    run.add_argument("--clutter-rate", type=float, default=0.0, help="spurious detections per observation instant")
    run.set_defaults(func=_run)
    b = sub.add_parser("bench", help="time full runs and print a table")
    bench.add_arguments(b)
    b.set_defaults(func=bench.run)
    from .studies.experiments import ALGORITHMS

    c = sub.add_parser("compare", help="the paper's experiment: FastSLAM 2.0, GFA- and LSO-FastSLAM 2.0 over particle counts and runs")
    c.add_argument("--particles", type=int, nargs="+", default=[20, 50, 80, 100])
    c.add_argument("--runs", type=int, default=20, help="Monte Carlo runs per algorithm and particle count")
    c.add_argument("--algorithms", nargs="+", type=algorithms.cli_name, metavar="NAME", default=list(ALGORITHMS),
                   help=_names_help("the paper's: " + " ".join(ALGORITHMS)))
    c.add_argument("--workers", type=int, default=None, help="worker threads (default: all cores)")
    c.add_argument("--out", default="runs/compare", help="output folder (default runs/compare)")
    for e in _swarm_entries():
        c.add_argument(f"--{e.short}-iterations", dest=_iterations_dest(e), type=int, default=None,
                       help=f"iterations of {e.label}'s swarm step (default: {e.optimizer_name}'s)")
    c.add_argument("--preset", choices=PRESETS, default="paper")
    c.add_argument("--seed", type=int, default=1, help="seed of the first run (run r uses seed + r)")
    c.add_argument("--quiet", action="store_true", help="no progress line")
    c.set_defaults(func=_compare)
    w = sub.add_parser("sweep", help="vary one swarm parameter; paired differences against FastSLAM 2.0")
    w.add_argument("--algorithm", type=algorithms.cli_name, metavar="NAME", default="lso-fastslam2",
                   help="an algorithm with an optimiser: " + ", ".join(e.name for e in _swarm_entries()) + " (default lso-fastslam2)")
    w.add_argument("--parameter", required=True, help="e.g. iterations, adult_fraction, step_fraction, variant")
    w.add_argument("--values", nargs="+", required=True)
    w.add_argument("--particles", type=int, nargs="+", default=[20, 100])
    w.add_argument("--runs", type=int, default=20)
    w.add_argument("--workers", type=int, default=None)
    w.add_argument("--preset", choices=PRESETS, default="paper")
    w.add_argument("--seed", type=int, default=1)
    w.add_argument("--quiet", action="store_true", help="no progress line")
    w.set_defaults(func=_sweep)
    from .studies import tradeoff

    t = sub.add_parser("tradeoff", help="accuracy against time: the most accurate algorithm for each time budget per run")
    tradeoff.add_arguments(t)
    t.set_defaults(func=tradeoff.run)
    from .studies import dataset_runs

    d = sub.add_parser("dataset", help="run a filter on real data (MRCLAM, Victoria Park, Freiburg) and print its errors")
    dataset_runs.add_arguments(d)
    d.set_defaults(func=dataset_runs.run)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as exc:
        print(f"lsoslam: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader (e.g. `head`) closed the pipe; nothing left to say.
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
