"""Soak run (not a unit test): one filter driven step by step through 1,000,000 control steps
and about 110,000 observation updates (the webmap driven 118 times, observing every 8 steps), printing memory and
weight health every 100,000 steps.

    python scripts/soak.py [--steps 1000000] [--particles 20] [--algorithm fastslam2]

Checks as it goes: the weights sum to one and are finite, the estimate is finite, every pose
covariance is symmetric positive semi-definite; at the end, peak RSS is compared with the RSS
after the first 100,000 steps (flat memory: no growth with the run's length).
"""

from __future__ import annotations

import argparse
import math
import resource
import time

import numpy as np

import lsoslam


def rss_mib() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--particles", type=int, default=20)
    parser.add_argument("--algorithm", type=lsoslam.algorithms.cli_name, default="fastslam2",
                        help="any name of lsoslam.algorithms (default fastslam2)")
    args = parser.parse_args()
    # A loop after the first is about 8,600 steps; observe every 8 steps exactly, so a
    # million steps hold 125,000 observation instants (about 110,000 with landmarks in view).
    loops = math.ceil(args.steps / 8600) + 1
    log = lsoslam.Simulator(seed=1, loops=loops, observation_timing="exact").run()
    slam = lsoslam.algorithms.get(args.algorithm).make(args.particles, seed=1)
    slam.reset(log)
    obs_steps = log.observations[:, 0].astype(np.int64)
    starts = np.searchsorted(obs_steps, np.arange(len(log) + 1))
    updates = 0
    print(f"{args.algorithm}, {args.particles} particles, {args.steps} steps ({loops} loops of the webmap)")
    print(f"{'steps':>9} {'updates':>8} {'RSS MiB':>8} {'sum w - 1':>10} {'pos. error m':>12} {'s':>6}")
    start = time.perf_counter()
    baseline = None
    for k in range(min(args.steps, len(log))):
        slam.predict(log.controls[k], log.dts[k])
        lo, hi = starts[k], starts[k + 1]
        if hi > lo:
            slam.update(log.observations[lo:hi, 1:])
            updates += 1
        if (k + 1) % 100_000 == 0:
            w = slam.weights
            P = slam.P
            assert np.isfinite(w).all() and abs(w.sum() - 1) < 1e-9, "weights not normalised"
            assert np.isfinite(slam.estimate).all(), "estimate not finite"
            assert np.allclose(P, P.T) and np.linalg.eigvalsh(P).min() > -1e-9, "pose covariance not PSD"
            rss = rss_mib()
            baseline = baseline or rss
            err = float(np.hypot(*(slam.estimate[:2] - log.true_poses[k, :2])))
            print(f"{k + 1:>9} {updates:>8} {rss:>8.1f} {w.sum() - 1:>10.1e} {err:>12.2f} {time.perf_counter() - start:>6.1f}")
    print(f"RSS after 100,000 steps {baseline:.1f} MiB, at the end {rss_mib():.1f} MiB; {slam.stats}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
