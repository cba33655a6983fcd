"""The ``lsoslam`` command: ``run``, ``bench``, ``compare``, ``sweep``, ``tradeoff``, ``swarms`` and ``dataset``.

Every subcommand checks its arguments, inputs and outputs before any work
(:mod:`lsoslam.studies.checks`); a refusal is one line on stderr and exit status 2, usage
errors included.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from . import algorithms, metrics
from ._core import __version__
from ._progress import bar
from .simulator import PRESETS, Simulator
from .studies import bench, checks
from .stats import mean_ci

# The metrics `lsoslam run` prints, each with its unit ("" for a pure number).
_SHOWN = {
    "mean_localization_error": "m",
    "localization_error_variance": "m^2",
    "rmse_x": "m",
    "rmse_y": "m",
    "rmse_landmarks": "m",
    "neff_mean": "",
    "nees_mean": "",
    "n_landmarks_mapped": "",
    "elapsed": "s",
}


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """argparse's defaults-in-help formatter, without the uninformative ones: a flag's
    ``False`` and an unset ``None`` (whose help says what applies instead)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default is None or isinstance(action, (argparse._StoreTrueAction, argparse._StoreFalseAction)):
            return action.help or ""
        return super()._get_help_string(action) or ""


class _Parser(argparse.ArgumentParser):
    """argparse's parser with a one-line usage error (argparse prints the usage first), and
    every option's default in ``--help``. Subcommand parsers are of this class too."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _run(args: argparse.Namespace) -> int:
    checks.feature_management(args.association, args.feature_management)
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
    for seed in bar(seeds, desc=entry.label, unit="seed", enabled=not args.quiet):
        log = Simulator(preset=args.preset, seed=seed, **overrides).run()
        res = entry.make(args.particles, seed, **filter_kwargs).run(log)
        per_seed.append(metrics.evaluate(log, res))
    size = f"{args.particles} particles" if entry.particle_filter else "one Gaussian"
    print(f"{entry.label} ({entry.name}), {size}, preset {args.preset!r}, {len(log)} steps, "
          f"seeds {args.seed}..{args.seed + args.seeds - 1}")
    if args.seeds == 1:
        for key, unit in _SHOWN.items():
            print(f"  {key:<28} {_number(key, per_seed[0][key])} {unit}".rstrip())
    else:
        print(f"  {'metric':<28} {'mean':>9} {'95% CI +-':>10} {'unit':<4}  per seed")
        for key, unit in _SHOWN.items():
            values = np.array([m[key] for m in per_seed])
            mean, half = mean_ci(values)
            print(f"  {key:<28} {mean:>9.4f} {half:>10.4f} {unit:<4}  " + " ".join(f"{v:.3f}" for v in values))
    return 0


def _number(key: str, value: float) -> str:
    """A metric as ``lsoslam run`` prints it: the time in hundredths of a second, the map
    size as a count, the rest with four decimals."""
    if key == "elapsed":
        return f"{value:.2f}"
    if key == "n_landmarks_mapped":
        return f"{value:.0f}"
    return f"{value:.4f}"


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


def _names_help() -> str:
    return f"any of {', '.join(algorithms.names())} or an alias (case, spaces, '-' and '_' ignored)"


def build_parser() -> argparse.ArgumentParser:
    """The ``lsoslam`` parser with every subcommand (the tests read its names from it)."""
    parser = _Parser(prog="lsoslam", description="Landmark SLAM with particle filters.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate the paper's scenario and print a filter's errors")
    run.add_argument("--algorithm", type=algorithms.cli_name, metavar="NAME", default="fastslam2", help=_names_help())
    run.add_argument("--particles", type=int, default=100, help="particles (EKF-SLAM: ignored)")
    run.add_argument("--preset", choices=PRESETS, default="paper", help="simulator preset")
    run.add_argument("--loops", type=int, default=None, help="override the preset's number of loops")
    run.add_argument("--seed", type=int, default=1, help="first seed (simulator and filter)")
    run.add_argument("--seeds", type=int, default=1, help="number of seeds; > 1 prints mean and 95%% CI")
    run.add_argument("--association", choices=("known", "ml"), default="known", help="data association")
    run.add_argument("--feature-management", action="store_true", help="delete landmarks not seen when expected (needs --association ml)")
    run.add_argument("--clutter-rate", type=float, default=0.0, help="spurious detections per observation instant")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_run)
    b = sub.add_parser("bench", help="time full runs and print a table")
    bench.add_arguments(b)
    b.set_defaults(func=bench.run)
    from .studies.experiments import ALGORITHMS

    c = sub.add_parser("compare", help="the paper's experiment: FastSLAM 2.0, GFA- and LSO-FastSLAM 2.0 over particle counts and runs")
    c.add_argument("--particles", type=int, nargs="+", default=[20, 50, 80, 100], help="particle counts")
    c.add_argument("--runs", type=int, default=20, help="Monte Carlo runs per algorithm and particle count")
    c.add_argument("--algorithms", nargs="+", type=algorithms.cli_name, metavar="NAME", default=list(ALGORITHMS),
                   help=_names_help() + "; default the paper's")
    c.add_argument("--workers", type=int, default=None, help="worker threads (None: all cores)")
    c.add_argument("--out", default="runs/compare", help="output folder")
    for e in _swarm_entries():
        c.add_argument(f"--{e.short}-iterations", dest=_iterations_dest(e), type=int, default=None,
                       help=f"iterations of {e.label}'s swarm step (None: {e.optimizer_name}'s default)")
    c.add_argument("--preset", choices=PRESETS, default="paper", help="simulator preset")
    c.add_argument("--seed", type=int, default=1, help="seed of the first run (run r uses seed + r)")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.set_defaults(func=_compare)
    w = sub.add_parser("sweep", help="vary one swarm parameter; paired differences against FastSLAM 2.0")
    w.add_argument("--algorithm", type=algorithms.cli_name, metavar="NAME", default="lso-fastslam2",
                   help="an algorithm with an optimiser: " + ", ".join(e.name for e in _swarm_entries()) + ", or an alias")
    w.add_argument("--parameter", required=True, help="e.g. iterations, adult_fraction, step_fraction, variant")
    w.add_argument("--values", nargs="+", required=True, help="the values to run")
    w.add_argument("--particles", type=int, nargs="+", default=[20, 100], help="particle counts")
    w.add_argument("--runs", type=int, default=20, help="Monte Carlo runs per value and particle count")
    w.add_argument("--workers", type=int, default=None, help="worker threads (None: all cores)")
    w.add_argument("--preset", choices=PRESETS, default="paper", help="simulator preset")
    w.add_argument("--seed", type=int, default=1, help="seed of the first run")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.set_defaults(func=_sweep)
    from .studies import tradeoff

    t = sub.add_parser("tradeoff", help="accuracy against time: the most accurate algorithm for each time budget per run")
    tradeoff.add_arguments(t)
    t.set_defaults(func=tradeoff.run)
    from .studies import swarm_table

    s = sub.add_parser("swarms", help="every swarm FastSLAM on the same runs of every scenario, with the floor beside them")
    swarm_table.add_arguments(s)
    s.set_defaults(func=swarm_table.run)
    from .studies import dataset_runs

    d = sub.add_parser("dataset", help="run a filter on real data (MRCLAM, Victoria Park, Freiburg) and print its errors")
    dataset_runs.add_arguments(d)
    d.set_defaults(func=dataset_runs.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``lsoslam`` command with ``argv`` (default ``sys.argv[1:]``); returns the exit
    status."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ValueError as exc:
        print(f"lsoslam: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader (e.g. `head`) closed the pipe; nothing left to say.
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        # Ctrl-C: one line and the shell's code for SIGINT (128 + 2), no traceback.
        print("lsoslam: interrupted", file=sys.stderr)
        return 130


def entry() -> None:
    """The ``lsoslam`` command: :func:`main`, then exit with its code. After Ctrl-C the process
    ends at once, without waiting for native runs still going on worker threads (which never
    see the signal); output written so far is flushed first."""
    code = main()
    if code == 130:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(130)
    raise SystemExit(code)


if __name__ == "__main__":
    entry()
