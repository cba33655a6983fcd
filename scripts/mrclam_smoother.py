"""The batch smoother on every robot of an MRCLAM data set, started from dead reckoning and from
FastSLAM 2.0's estimates (the table "The batch smoother on Dataset 7" of docs/datasets.md).

    python scripts/mrclam_smoother.py PATH/MRCLAM_Dataset7 [--robots 1 2 3 4 5] [--odometry platform]
                                      [--max-iterations 100] [--duration SECONDS]

Prints, per robot-run, FastSLAM 2.0's mean APE (100 particles, seed 1), then for each start the
smoother's mean APE, its final cost, whether it converged and its time.
"""

from __future__ import annotations

import argparse
import time

import lsoslam
from lsoslam import datasets, metrics, smoother


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder")
    parser.add_argument("--robots", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--odometry", default="platform", choices=["recorded", "platform"])
    parser.add_argument("--max-iterations", type=int, default=100)
    parser.add_argument("--duration", type=float, default=None, help="only the first SECONDS of each run")
    args = parser.parse_args()
    print("| robot | FastSLAM 2.0 | smoother from dead reckoning (cost, converged, s) "
          "| smoother from FastSLAM 2.0 (cost, converged, s) |")
    print("|---|---|---|---|")
    for robot in args.robots:
        log = datasets.load_mrclam(args.folder, robot=robot, odometry=args.odometry, duration=args.duration)
        filtered = lsoslam.FastSlam2(100, seed=1).run(log)
        cells = [f"{robot}", f"{metrics.ape(log, filtered)['mean']:.3f}"]
        for initial in (None, filtered.estimates):
            start = time.perf_counter()
            res = smoother.smooth(log, initial=initial, max_iterations=args.max_iterations)
            st = res.stats
            cells.append(f"{metrics.ape(log, res)['mean']:.3f} ({st['final_cost']:.3g}, "
                         f"{'yes' if st['converged'] else 'no'}, {time.perf_counter() - start:.0f})")
        print("| " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
