"""FastSLAM 2.0 and the same filter re-anchored by the batch smoother, on every robot of an MRCLAM
data set (the table "FastSLAM 2.0 re-anchored by the smoother" of docs/datasets.md).

    python scripts/mrclam_anchored.py PATH/MRCLAM_Dataset7 [--robots 1 2 3 4 5] [--seeds 5]
                                      [--every 100] [--odometry platform] [--duration SECONDS]
                                      [--workers 2]

Prints, per robot-run, the mean APE of FastSLAM 2.0 (100 particles, known association) and of
`lsoslam.anchored.run` on the same seeds, each with its 95% interval, the runs above 1 m, the
paired difference, and the anchored run's mean time.
"""

from __future__ import annotations

import argparse
import time
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import lsoslam
from lsoslam import anchored, datasets, metrics
from lsoslam.stats import mean_ci


def one_run(folder: str, robot: int, seed: int, every: float, odometry: str, duration: float | None) -> tuple:
    log = datasets.load_mrclam(folder, robot=robot, odometry=odometry, duration=duration)
    plain = metrics.ape(log, lsoslam.FastSlam2(100, seed=seed).run(log))["mean"]
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = anchored.run(lsoslam.FastSlam2(100, seed=seed), log, every=every)
    return robot, plain, metrics.ape(log, res)["mean"], time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder")
    parser.add_argument("--robots", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--seeds", type=int, default=5, help="seeds 1..SEEDS")
    parser.add_argument("--every", type=float, default=100.0, help="segment length (s)")
    parser.add_argument("--odometry", default="platform", choices=["recorded", "platform"])
    parser.add_argument("--duration", type=float, default=None, help="only the first SECONDS of each run")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    jobs = [(args.folder, r, s, args.every, args.odometry, args.duration) for r in args.robots for s in range(1, args.seeds + 1)]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one_run, *zip(*jobs)))
    print(f"every {args.every:g} s, {args.odometry} odometry, seeds 1-{args.seeds}")
    print("| robot | FastSLAM 2.0 | above 1 m | anchored | above 1 m | paired difference | s per anchored run |")
    print("|---|---|---|---|---|---|---|")
    means = [[], []]
    for robot in args.robots:
        plain = np.array([r[1] for r in rows if r[0] == robot])
        anch = np.array([r[2] for r in rows if r[0] == robot])
        secs = np.mean([r[3] for r in rows if r[0] == robot])
        (pm, ph), (am, ah), (dm, dh) = mean_ci(plain), mean_ci(anch), mean_ci(anch - plain)
        means[0].append(pm)
        means[1].append(am)
        print(f"| {robot} | {pm:.3f} +- {ph:.3f} | {int((plain > 1).sum())} | {am:.3f} +- {ah:.3f} | {int((anch > 1).sum())} "
              f"| {dm:+.3f} +- {dh:.3f} | {secs:.0f} |")
    print(f"| mean | {np.mean(means[0]):.3f} | | {np.mean(means[1]):.3f} | | | |")


if __name__ == "__main__":
    main()
