"""Benchmarks: one table of configuration, time, per-particle-step cost and memory.

Run it with ``lsoslam bench`` (or ``python -m lsoslam.studies.bench``). Three parts:

* **whole runs** of the paper scenario (webmap, two loops by default) per algorithm,
  particle count and thread count, each configuration in a fresh process: the median and
  best of the filter's own run time (the simulation is not timed), nanoseconds per
  particle-step, the process's peak resident memory, and for multi-threaded rows the
  speed-up over the same run on one thread (the results are bit-identical, which the table
  checks);
* **the Python step loop**: ``predict``/``update``/``estimate`` called per step from
  Python against ``run()`` doing the same in Rust;
* **map size**: the cost of one observation update against a map of M landmarks, for
  the webmap's 35 and a generated map of many more.

The Rust side has the same measurements as criterion benchmarks:
``cargo bench -p lsoslam-core --bench filters``.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time
from collections.abc import Sequence

import numpy as np

from .. import algorithms as registry
from .._progress import bar
from ..filters import FastSlam2
from ..simulator import Simulator
from .report import SPREAD_LIMIT, machine

#: The reference of the ratio lines: every algorithm's time over this one's at the same N.
BASELINE = "fastslam2"


def _reset_peak_rss() -> bool:
    """Reset the kernel's peak-RSS counter of this process (Linux >= 4.0); False if unsupported."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _peak_rss_mib() -> float:
    """Peak resident memory since the last reset (VmHWM), else since the process started."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _make(algorithm: str, n: int, seed: int, threads: int):
    # The swarm filters as `lsoslam compare` builds them (optimiser defaults, seeded like
    # the filter).
    return registry.get(algorithm).make(n, seed, n_threads=threads)


def _time_config(name: str, n: int, threads: int, loops: int, repeats: int, seed: int, max_seconds: float,
                 preset: str = "paper") -> dict:
    """Runs of one configuration; meant to run in a fresh process, so that its peak RSS is
    this configuration's alone."""
    log = Simulator(preset=preset, seed=seed, loops=loops).run()
    slam = _make(name, n, seed, threads)
    times = []
    estimates = None
    for r in range(repeats):
        start = time.perf_counter()
        result = slam.run(log)
        times.append(time.perf_counter() - start)
        estimates = result.estimates
        if r == 0 and times[0] > max_seconds:
            break
    return {"times": times, "steps": len(log), "estimates": estimates, "peak_rss_mib": _peak_rss_mib()}


def run_benchmark(
    particles: Sequence[int] = (100, 1000, 10000),
    algorithms: Sequence[str] = (BASELINE, "fastslam1"),
    loops: int = 2,
    repeats: int = 3,
    threads: Sequence[int] = (1, 2),
    seed: int = 1,
    max_seconds: float = 30.0,
    isolate: bool = True,
    preset: str = "paper",
    rounds: int = 1,
    extra: Sequence[tuple[str, int, int]] = (),
    progress: bool = True,
) -> list[dict]:
    """Time whole runs of the paper scenario; one row per (algorithm, N, threads).

    Parameters
    ----------
    particles : sequence of int
        Particle counts.
    algorithms : sequence of str
        Names of :mod:`lsoslam.algorithms` (``fastslam2``, ``lso``, ...); rows name them
        by their short names.
    loops : int
        Loops of the webmap (1 loop = 8,779 control steps; 2 = 17,382).
    repeats : int
        Runs per configuration; the median and the best are reported. A configuration whose
        first run takes longer than ``max_seconds`` is not repeated.
    threads : sequence of int
        Thread counts. Every row but the one with the fewest threads of its (algorithm, N)
        reports the speed-up over that row (one thread, normally) and whether the results
        were identical; the rows of an (algorithm, N) come in order of threads.
    seed : int
        Seed of the simulator and the filters.
    preset : str
        Simulator preset: ``"paper"`` (Table 1) or ``"bailey"`` (Bailey's ``configfile.m``,
        the configuration the third-party timings in ``benchmarks/thirdparty`` use).
    isolate : bool
        Run each configuration in a fresh process, so the peak RSS column is that
        configuration's (default). Otherwise in this process, where the column is the peak
        since the last reset the kernel allows and may include memory kept from before.
    rounds : int
        How many times the whole set of configurations runs, one configuration after the
        other (default 1). On a machine whose speed drifts, more rounds spread every
        configuration's runs over the whole benchmark, so the ratios between rows (thread
        speed-ups, the swarm's cost) compare runs made at about the same times. Each row then
        reports the median and best of all its rounds' runs (``runs`` of them) and the largest
        peak RSS of its rounds.
    extra : sequence of (algorithm, N, threads)
        Further configurations, timed in the same rounds (``lsoslam bench`` times the swarm
        filters at their own N this way), after the ones above.
    progress : bool
        A progress bar on stderr over the configurations timed (only when stderr is a
        terminal). Default True.

    Returns
    -------
    list of dict
    """
    for name, value in (("rounds", rounds), ("repeats", repeats)):
        if not isinstance(value, int) or value < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    # Each configuration once, in order: the grid, then the extra ones it does not hold.
    grid = [(registry.resolve(name), n, t) for name in algorithms for n in particles for t in threads]
    configs = list(dict.fromkeys([*grid, *((registry.resolve(a), n, t) for a, n, t in extra)]))
    outs: dict[tuple, dict] = {}
    shown = bar(total=rounds * len(configs), desc="bench", unit="config", enabled=progress)
    for _ in range(rounds):
        for name, n, t in configs:
            shown.set_postfix_str(f"{registry.label(name)} N={n} threads={t}")
            args = (name, n, t, loops, repeats, seed, max_seconds, preset)
            if isolate:
                import multiprocessing as mp
                from concurrent.futures import ProcessPoolExecutor

                with ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn")) as pool:
                    out = pool.submit(_time_config, *args).result()
            else:
                _reset_peak_rss()
                out = _time_config(*args)
            kept = outs.setdefault((name, n, t), {"times": [], "peak_rss_mib": out["peak_rss_mib"],
                                                  "steps": out["steps"], "estimates": out["estimates"]})
            kept["times"] += out["times"]
            kept["peak_rss_mib"] = max(kept["peak_rss_mib"], out["peak_rss_mib"])
            shown.update(1)
    shown.close()
    # Rows grouped by (algorithm, N) in first-timed order, by threads within a group; the
    # first row of a group (the fewest threads) is the reference of the group's speed-ups.
    group = {}
    for name, n, _ in configs:
        group.setdefault((name, n), len(group))
    reference = {}
    rows = []
    for name, n, t in sorted(configs, key=lambda c: (group[(c[0], c[1])], c[2])):
        out = outs[(name, n, t)]
        times = out["times"]
        med = statistics.median(times)
        row = {
            "algorithm": registry.get(name).short,
            "particles": n,
            "threads": t,
            "steps": out["steps"],
            "runs": len(times),
            "time_s": med,
            "best_s": min(times),
            "ns_per_particle_step": 1e9 * med / (n * out["steps"]),
            "peak_rss_mib": out["peak_rss_mib"],
            "speedup": None,
            "identical": None,
        }
        ref = reference.setdefault((name, n), (name, n, t))
        if ref != (name, n, t):
            base = outs[ref]
            row["speedup"] = statistics.median(base["times"]) / med
            row["identical"] = bool(np.array_equal(base["estimates"], out["estimates"]))
        rows.append(row)
    return rows


def python_loop_benchmark(n_particles: int = 100, loops: int = 1, repeats: int = 3, seed: int = 1) -> dict:
    """A FastSLAM 2.0 run stepped from Python (``predict``, ``update``, ``estimate`` per
    step) against ``run()`` on the same log; both single-threaded.

    Returns
    -------
    dict
        ``python_s``, ``rust_s`` (medians), their ratio, and whether the final estimates are
        identical (they must be: stepping is the same computation).
    """
    log = Simulator(preset="paper", seed=seed, loops=loops).run()
    steps = len(log)
    obs_steps = log.observations[:, 0].astype(np.int64)
    # The observation batches, cut once: slicing is the caller's business, not the filter's.
    bounds = np.searchsorted(obs_steps, np.arange(steps + 1))
    batches = [np.ascontiguousarray(log.observations[bounds[k] : bounds[k + 1], 1:]) for k in range(steps)]
    controls = [np.ascontiguousarray(c) for c in log.controls]
    dts = [float(d) for d in log.dts]

    def stepped() -> np.ndarray:
        slam = FastSlam2(n_particles, seed=seed, n_threads=1)
        slam.reset(log)
        estimate = None
        for k in range(steps):
            slam.predict(controls[k], dts[k])
            if len(batches[k]):
                slam.update(batches[k])
            estimate = slam.estimate
        return estimate

    def whole() -> np.ndarray:
        return FastSlam2(n_particles, seed=seed, n_threads=1).run(log).estimates[-1]

    py, rs = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        a = stepped()
        py.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        b = whole()
        rs.append(time.perf_counter() - t0)
    p, r = statistics.median(py), statistics.median(rs)
    return {"particles": n_particles, "steps": steps, "python_s": p, "rust_s": r, "ratio": p / r,
            "identical": bool(np.array_equal(a, b))}


def map_size_benchmark(sizes: Sequence[int] = (35, 10000), n_particles: int = 100, updates: int = 400,
                       seed: int = 1) -> list[dict]:
    """The cost of one observation update against maps of ``sizes`` landmarks.

    Every particle first maps the M landmarks of a generated map (one update with M new
    observations); then each timed step predicts and observes two of them, with resampling
    at every update (``neff_threshold=1``), so every update writes to maps that resampling
    has just shared between particles.

    Returns
    -------
    list of dict
        Per size: microseconds per update and the ratio to the first size.
    """
    rng = np.random.default_rng(seed)
    rows = []
    for m in sizes:
        # Landmarks on a ring 5-25 m around the start, so every one is in sensor range.
        r = rng.uniform(5.0, 25.0, m)
        b = rng.uniform(-np.pi, np.pi, m)
        first = np.column_stack([r, b, np.arange(m)])
        slam = FastSlam2(n_particles, seed=seed, n_threads=1, neff_threshold=1.0,
                         motion_noise=[0.3, np.radians(3.0)], observation_noise=[0.1, np.radians(1.0)])
        slam.update(first)
        control = np.array([0.0, 0.0])
        times = []
        for k in range(updates):
            ids = np.array([(7 * k) % m, (7 * k + 3) % m])
            z = np.column_stack([r[ids] + rng.normal(0, 0.1, 2), b[ids] + rng.normal(0, 0.01, 2), ids])
            slam.predict(control, 0.025)
            t0 = time.perf_counter()
            slam.update(z)
            times.append(time.perf_counter() - t0)
        rows.append({"landmarks": m, "particles": n_particles, "us_per_update": 1e6 * statistics.median(times)})
    for row in rows:
        row["ratio"] = row["us_per_update"] / rows[0]["us_per_update"]
    return rows


def format_table(rows: list[dict]) -> str:
    """The whole-run rows as an aligned text table."""
    # Rows keep the registry's short name (as the saved reports do); the table shows its label.
    head = (f"{'algorithm':<16} {'particles':>9} {'threads':>7} {'steps':>6} {'median s':>9} {'best s':>8} "
            f"{'ns/particle-step':>17} {'peak RSS MiB':>13} {'speed-up':>9} {'same bits':>9}")
    lines = [head, "-" * len(head)]
    for r in rows:
        speed = "" if r["speedup"] is None else f"{r['speedup']:.2f}x"
        same = "" if r["identical"] is None else ("yes" if r["identical"] else "NO")
        lines.append(
            f"{registry.label(r['algorithm']):<16} {r['particles']:>9} {r['threads']:>7} {r['steps']:>6} {r['time_s']:>9.4f} "
            f"{r['best_s']:>8.4f} {r['ns_per_particle_step']:>17.1f} {r['peak_rss_mib']:>13.1f} {speed:>9} {same:>9}"
        )
    return "\n".join(lines)


def format_ratios(rows: list[dict]) -> str:
    """Each algorithm's single-thread time over FastSLAM 2.0's at the same N (when both ran)."""
    ref = registry.get(BASELINE).short
    base = {r["particles"]: r["time_s"] for r in rows if r["algorithm"] == ref and r["threads"] == 1}
    out = []
    for r in rows:
        if r["algorithm"] != ref and r["threads"] == 1 and r["particles"] in base:
            out.append(f"{registry.label(r['algorithm'])} / {registry.label(ref)} at N={r['particles']}: {r['time_s'] / base[r['particles']]:.2f}x")
    return "\n".join(out)


def format_spread(rows: list[dict], limit: float = SPREAD_LIMIT) -> str:
    """A warning that names the rows whose median is more than ``limit`` times their best
    (widest first), or ``""`` when there are none.

    Such a spread means the machine ran at different speeds during the row's runs (other
    work, a virtual machine's host): its median, and the speed-ups and ratios taken from it,
    then say more about the machine than about the code.
    """
    wide = sorted((r for r in rows if r.get("runs", 1) > 1 and r["time_s"] > limit * r["best_s"] > 0),
                  key=lambda r: r["best_s"] / r["time_s"])
    if not wide:
        return ""
    named = ", ".join(
        f"{registry.label(r['algorithm'])} N={r['particles']} threads={r['threads']}: {r['time_s'] / r['best_s']:.2f}x"
        for r in wide
    )
    return (f"warning: the median is more than {limit:.2f}x the best in {len(wide)} of {len(rows)} rows ({named}). "
            "The machine's speed changed while they ran, so their medians, and the speed-ups and ratios taken "
            "from them, are not reliable: rerun when the machine is quiet, or with more --rounds.")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="lsoslam bench", description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--particles", type=int, nargs="+", default=[100, 1000, 10000], help="particle counts of the plain filters")
    # Default: every algorithm, the baseline of the ratios first.
    default = [BASELINE, *(n for n in registry.names(particles=True) if n != BASELINE)]
    parser.add_argument("--algorithms", nargs="+", type=registry.cli_name, metavar="NAME", default=default,
                        help=f"any of {', '.join(registry.names())} or an alias")
    parser.add_argument("--swarm-particles", type=int, nargs="+", default=[100],
                        help="particle counts for the algorithms with an optimiser")
    parser.add_argument("--loops", type=int, default=2, help="loops of the webmap per run")
    parser.add_argument("--preset", choices=["paper", "bailey"], default=None,
                        help="simulator preset; 'bailey' is the configuration of benchmarks/thirdparty "
                             "(default 'paper', or 'bailey' with --peers)")
    parser.add_argument("--repeats", type=int, default=3, help="runs of a configuration in a row")
    parser.add_argument("--rounds", type=int, default=1,
                        help="run the whole set of configurations this many times, interleaved; each row "
                             "reports the median of all its runs")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="thread counts")
    parser.add_argument("--max-seconds", type=float, default=30.0, help="do not repeat a run longer than this")
    parser.add_argument("--map-sizes", type=int, nargs="+", default=[35, 10000], help="landmark counts of the map-size case")
    parser.add_argument("--skip-extras", action="store_true", help="whole runs only (no Python loop, no map size)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--peers", action="store_true",
                        help="also time the public implementations built by benchmarks/thirdparty/build_*.sh "
                             "(under $LSOSLAM_THIRDPARTY, default /tmp/thirdparty) on the same configuration "
                             "(--preset bailey, two loops) and print them beside lsoslam's rows")
    parser.add_argument("--in-process", action="store_true",
                        help="run every configuration in this process (faster to start; peak RSS less precise)")


def _check_arguments(args: argparse.Namespace) -> None:
    """Every option before the first timed run (the extras come last, minutes later)."""
    from ..simulator import Simulator
    from . import checks

    if args.preset is None:
        args.preset = "bailey" if args.peers else "paper"
    if args.peers and (args.preset != "bailey" or args.loops != 2):
        raise ValueError("--peers: the peers run Bailey's configuration, two loops; expected --preset bailey "
                         f"and --loops 2, got --preset {args.preset} and --loops {args.loops}")
    checks.filters(args.algorithms, [*args.particles, *args.swarm_particles], threads=args.threads)
    Simulator(preset=args.preset, loops=args.loops)
    for name in ("repeats", "rounds"):
        checks.at_least(getattr(args, name), f"--{name}", 1)
    if not args.max_seconds > 0:
        raise ValueError(f"--max-seconds: expected a number > 0 s, got {args.max_seconds!r}")
    # map_size_benchmark observes landmarks 7k and 7k + 3 (mod M), distinct for M >= 4; a
    # map beyond a million landmarks per particle is out of a benchmark's reach.
    bad = [m for m in args.map_sizes if not 4 <= m <= 10**6]
    if bad and not args.skip_extras:
        raise ValueError(f"--map-sizes: expected landmark counts in [4, 1000000], got {bad[0]}")


def run(args: argparse.Namespace) -> int:
    _check_arguments(args)
    # Plain filters over the whole grid; the swarm filters, slower by their iterations, at
    # their own particle counts.
    plain = [a for a in args.algorithms if registry.get(a).optimizer_name is None]
    swarm = [a for a in args.algorithms if registry.get(a).optimizer_name is not None]
    iso = not args.in_process
    common = dict(max_seconds=args.max_seconds, isolate=iso, preset=args.preset, rounds=args.rounds, progress=not args.quiet)
    # The swarm filters and their FastSLAM 2.0 reference at the swarm's N, one thread, in the
    # same rounds as the rest.
    extra = [(name, n, 1) for name in [BASELINE, *swarm] for n in args.swarm_particles] if swarm else []
    rows = run_benchmark(args.particles, plain, args.loops, args.repeats, args.threads, extra=extra, **common)
    print(f"machine: {machine()}")
    runs = f"{args.repeats} x {args.rounds} rounds" if args.rounds > 1 else f"{args.repeats}"
    print(f"whole runs, webmap, preset {args.preset!r}, {args.loops} loop(s), median of {runs}:")
    print(format_table(rows))
    ratios = format_ratios(rows)
    if ratios:
        print(ratios)
    spread = format_spread(rows)
    if spread:
        print(spread)
    if args.peers:
        from . import peers

        compared = peers.compare(rows, args.repeats * args.rounds, args.max_seconds, args.loops, isolate=iso)
        print(f"\npublic implementations on the same configuration (preset {args.preset!r}, {args.loops} loops, "
              "one thread), median and best of whole runs:")
        print(peers.format_peers(compared))
    if not args.skip_extras:
        loop = python_loop_benchmark(repeats=args.repeats)
        print(f"\nPython step loop, {registry.label(BASELINE)}, {loop['particles']} particles, {loop['steps']} steps: "
              f"{loop['python_s']:.4f} s stepped from Python, {loop['rust_s']:.4f} s run() "
              f"({loop['ratio']:.2f}x; same estimate: {'yes' if loop['identical'] else 'NO'})")
        maps = map_size_benchmark(args.map_sizes)
        print(f"\nobservation update against a map of M landmarks ({registry.label(BASELINE)}, 100 particles, resampling every update):")
        for m in maps:
            print(f"  M = {m['landmarks']:>6}: {m['us_per_update']:8.1f} us per update ({m['ratio']:.2f}x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
