"""FastSLAM 2.0 and GFA-FastSLAM 2.0 against the batch smoother on the same runs, with and
without `observation_noise_scale`, and FastSLAM 2.0 with systematic resampling (the table "Over 100
runs, and a consistent FastSLAM 2.0" of docs/experiment.md).

    python scripts/consistency_runs.py [--preset paper] [--runs 100] [--workers 2]

Prints, per filter, the mean localization error with its 95% interval, its ratio to the
smoother's, the paired difference to the smoother and the mean fraction of steps whose pose
NEES is in its 95% band.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import lsoslam
from lsoslam import metrics, smoother
from lsoslam.stats import mean_ci

SCALES = (1.0, 1.5, 2.0)
# FastSLAM 2.0 with systematic resampling at these scales (1.25 was chosen on seeds 101-200,
# then run on the table's seeds).
SYSTEMATIC_SCALES = (1.25, 1.5, 2.0)


def one_run(preset: str, seed: int) -> dict:
    log = lsoslam.Simulator(preset=preset, seed=seed).run()
    out = {"smoother": (metrics.evaluate(log, smoother.smooth(log))["mean_localization_error"], np.nan)}
    runs = []
    for scale in SCALES:
        runs.append((f"FastSLAM 2.0, observation_noise_scale={scale:g}", {"observation_noise_scale": scale}))
        runs.append((f"GFA-FastSLAM 2.0, observation_noise_scale={scale:g}",
                     {"observation_noise_scale": scale, "optimizer": lsoslam.GfaOptimizer(seed=seed)}))
    for scale in SYSTEMATIC_SCALES:
        runs.append((f"FastSLAM 2.0, systematic, observation_noise_scale={scale:g}",
                     {"observation_noise_scale": scale, "resampling": "systematic"}))
    for name, options in runs:
        m = metrics.evaluate(log, lsoslam.FastSlam2(100, seed=seed, **options).run(log))
        out[name] = (m["mean_localization_error"], m["nees_in_band"])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="paper", choices=lsoslam.simulator.PRESETS)
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one_run, [args.preset] * args.runs, range(1, args.runs + 1)))
    floor = np.array([r["smoother"][0] for r in rows])
    mean, half = mean_ci(floor)
    print(f"batch smoother: {mean:.3f} +- {half:.3f} m over {args.runs} runs ({args.preset})")
    for key in rows[0]:
        if key == "smoother":
            continue
        err = np.array([r[key][0] for r in rows])
        band = np.array([r[key][1] for r in rows])
        m, h = mean_ci(err)
        d, dh = mean_ci(err - floor)
        print(f"{key:62s} {m:.3f} +- {h:.3f} m  x{m / mean:.3f}  paired {d:+.3f} +- {dh:.3f}  NEES in band {band.mean():.3f}")


if __name__ == "__main__":
    main()
