"""Benchmark of whole runs: one table of configuration, time, per-particle-step cost and memory.

Run it with ``lsoslam bench`` (or ``python -m lsoslam.bench``). Times are the median over
repeats of the filter's own run time (the simulation is not timed), single-threaded unless
``--threads`` says otherwise.
"""

from __future__ import annotations

import argparse
import platform
import resource
import statistics
import time

from .filters import FILTERS
from .simulator import Simulator



def _peak_rss_mib() -> float:
    # ru_maxrss is in KiB on Linux.
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_benchmark(particles=(20, 100, 1000), algorithms=("fastslam2",), loops=1, repeats=5, threads=1, seed=1) -> list[dict]:
    """Time full runs on the paper preset; returns one row per configuration."""
    log = Simulator(preset="paper", seed=seed, loops=loops).run()
    rows = []
    for name in algorithms:
        for n in particles:
            slam = FILTERS[name](n_particles=n, seed=seed, n_threads=threads)
            times = []
            for _ in range(repeats):
                start = time.perf_counter()
                slam.run(log)
                times.append(time.perf_counter() - start)
            t = statistics.median(times)
            rows.append(
                {
                    "algorithm": name,
                    "particles": n,
                    "steps": len(log),
                    "threads": threads,
                    "time_s": t,
                    "best_s": min(times),
                    "ns_per_particle_step": 1e9 * t / (n * len(log)),
                    "peak_rss_mib": _peak_rss_mib(),
                }
            )
    return rows


def format_table(rows: list[dict]) -> str:
    """The rows as an aligned text table."""
    head = f"{'algorithm':<10} {'particles':>9} {'steps':>6} {'threads':>7} {'median s':>9} {'best s':>8} {'ns/particle-step':>17} {'peak RSS MiB':>13}"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['algorithm']:<10} {r['particles']:>9} {r['steps']:>6} {r['threads']:>7} {r['time_s']:>9.4f} {r['best_s']:>8.4f} "
            f"{r['ns_per_particle_step']:>17.1f} {r['peak_rss_mib']:>13.1f}"
        )
    return "\n".join(lines)


def machine() -> str:
    """A one-line description of this machine."""
    import os

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), cpu)
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} logical cores, Python {platform.python_version()}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="lsoslam bench", description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--particles", type=int, nargs="+", default=[20, 100, 1000])
    parser.add_argument("--algorithms", nargs="+", choices=sorted(FILTERS), default=["fastslam2"])
    parser.add_argument("--loops", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1)


def run(args: argparse.Namespace) -> int:
    rows = run_benchmark(args.particles, args.algorithms, args.loops, args.repeats, args.threads)
    print(f"machine: {machine()}")
    print(format_table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
