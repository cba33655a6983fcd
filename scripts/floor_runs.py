"""FastSLAM 2.0 and GFA-FastSLAM 2.0 at several particle counts, and EKF-SLAM against the floor on
the same runs: the batch smoother and the causal bound (the table "How far the filters are from
the floor" of docs/experiment.md).

    python scripts/floor_runs.py [--preset paper] [--runs 100] [--first-seed 1] [--particles 100 300 1000]
                                 [--anchor-every 20] [--workers 2]

Prints, per estimator, the mean localization error with its 95% interval, its ratio to the
smoother's mean, the paired difference to the smoother and the mean fraction of steps whose pose
NEES is in its 95% band (one of the estimators is FastSLAM 2.0 at the first particle count
re-anchored by the smoother, `lsoslam.anchored.run`); then the PCRB's expected error
(`bounds.pcrb_mean_error`, the mean error of an efficient unbiased filter), averaged over the runs
(on the paper and mine presets every seed drives the same true trajectory past the same map, so it
is one value).
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import lsoslam
from lsoslam import anchored, bounds, metrics, smoother
from lsoslam.stats import mean_ci


def one_run(preset: str, seed: int, particles: tuple[int, ...], anchor_every: float) -> dict:
    log = lsoslam.Simulator(preset=preset, seed=seed).run()
    out = {"batch smoother": (metrics.evaluate(log, smoother.smooth(log))["mean_localization_error"], np.nan)}
    runs = [(f"FastSLAM 2.0, N = {n}", lsoslam.FastSlam2(n, seed=seed)) for n in particles]
    runs += [(f"GFA-FastSLAM 2.0, N = {n}", lsoslam.FastSlam2(n, seed=seed, optimizer=lsoslam.GfaOptimizer(seed=seed))) for n in particles]
    runs.append(("EKF-SLAM", lsoslam.EkfSlam()))
    for name, slam in runs:
        m = metrics.evaluate(log, slam.run(log))
        out[name] = (m["mean_localization_error"], m["nees_in_band"])
    n = particles[0]
    m = metrics.evaluate(log, anchored.run(lsoslam.FastSlam2(n, seed=seed), log, every=anchor_every))
    out[f"FastSLAM 2.0, N = {n}, re-anchored every {anchor_every:g} s"] = (m["mean_localization_error"], m["nees_in_band"])
    out["PCRB expected error"] = (float(bounds.pcrb_mean_error(log).mean()), np.nan)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="paper", choices=lsoslam.simulator.PRESETS)
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--first-seed", type=int, default=1, help="runs use seeds first-seed .. first-seed + runs - 1")
    parser.add_argument("--particles", type=int, nargs="+", default=[100, 300, 1000])
    parser.add_argument("--anchor-every", type=float, default=20.0, help="segment length of the re-anchored row (s)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    seeds = range(args.first_seed, args.first_seed + args.runs)
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one_run, [args.preset] * args.runs, seeds, [tuple(args.particles)] * args.runs,
                             [args.anchor_every] * args.runs))
    floor = np.array([r["batch smoother"][0] for r in rows])
    mean, half = mean_ci(floor)
    print(f"{args.preset}, {args.runs} runs (seeds {seeds[0]}-{seeds[-1]})")
    print("| estimator | mean localization error (m) | / smoother | paired difference to the smoother | pose NEES in its 95% band |")
    print("|---|---|---|---|---|")
    print(f"| batch smoother | {mean:.2f} +- {half:.2f} | 1 | | |")
    for key in rows[0]:
        if key in ("batch smoother", "PCRB expected error"):
            continue
        err = np.array([r[key][0] for r in rows])
        band = np.array([r[key][1] for r in rows])
        m, h = mean_ci(err)
        d, dh = mean_ci(err - floor)
        print(f"| {key} | {m:.2f} +- {h:.2f} | {m / mean:.3f} | {d:+.2f} +- {dh:.2f} | {100 * band.mean():.0f}% |")
    pcrb = float(np.mean([r["PCRB expected error"][0] for r in rows]))
    print(f"| PCRB expected error (causal floor) | {pcrb:.2f} | {pcrb / mean:.3f} | | |")


if __name__ == "__main__":
    main()
