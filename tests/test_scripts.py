"""The scripts the docs quote for their tables run and print the rows the docs show."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import lsoslam
from lsoslam import datasets, metrics

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
DATA = Path(os.environ.get("LSOSLAM_DATA", SCRIPTS.parents[1] / "shared" / "data"))


def test_floor_runs_prints_every_estimator_and_the_causal_floor():
    # The script imports lsoslam as the tests do (the installed package, or PYTHONPATH's).
    done = subprocess.run(
        [sys.executable, str(SCRIPTS / "floor_runs.py"), "--runs", "2", "--first-seed", "3", "--particles", "20",
         "--workers", "1"],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert "seeds 3-4" in out.splitlines()[0]
    rows = {line.split("|")[1].strip(): line for line in out.splitlines() if line.startswith("| ") and "---" not in line}
    for name in ("batch smoother", "FastSLAM 2.0, N = 20", "GFA-FastSLAM 2.0, N = 20", "EKF-SLAM",
                 "FastSLAM 2.0, N = 20, re-anchored every 20 s", "PCRB expected error (causal floor)"):
        assert name in rows, out
    # The causal floor on the paper preset (one value for every seed) is the one the docs quote.
    floor = float(rows["PCRB expected error (causal floor)"].split("|")[2])
    assert 2.2 < floor < 2.45


def test_mrclam_smoother_prints_a_row_per_robot():
    folder = DATA / "utias_mrclam" / "MRCLAM_Dataset7"
    assert folder.is_dir(), f"MRCLAM Dataset 7 not found at {folder} (set LSOSLAM_DATA)"
    done = subprocess.run(
        [sys.executable, str(SCRIPTS / "mrclam_smoother.py"), str(folder), "--robots", "1", "2", "--duration", "60",
         "--max-iterations", "3"],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr
    rows = [line.split("|")[1:-1] for line in done.stdout.splitlines()[2:]]
    assert [r[0].strip() for r in rows] == ["1", "2"], done.stdout
    for robot, row in zip((1, 2), rows):
        # The filter column is FastSLAM 2.0 (100 particles, seed 1) on the same window.
        log = datasets.load_mrclam(folder, robot=robot, odometry="platform", duration=60)
        assert float(row[1]) == pytest.approx(metrics.ape(log, lsoslam.FastSlam2(100, seed=1).run(log))["mean"], abs=5e-4)
        assert float(row[2].split("(")[0]) > 0 and float(row[3].split("(")[0]) > 0


def test_consistency_runs_prints_each_option_with_the_value_of_a_direct_run():
    done = subprocess.run(
        [sys.executable, str(SCRIPTS / "consistency_runs.py"), "--runs", "2", "--workers", "1"],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr
    rows = {line[:62].strip(): line[62:].split() for line in done.stdout.splitlines()[1:]}
    assert len(rows) == 9, done.stdout
    name = "FastSLAM 2.0, systematic, observation_noise_scale=1.25"
    errors = []
    for seed in (1, 2):
        log = lsoslam.Simulator(preset="paper", seed=seed).run()
        res = lsoslam.FastSlam2(100, seed=seed, resampling="systematic", observation_noise_scale=1.25).run(log)
        errors.append(metrics.evaluate(log, res)["mean_localization_error"])
    assert float(rows[name][0]) == pytest.approx(sum(errors) / 2, abs=5e-4)
    assert 0.0 <= float(rows[name][-1]) <= 1.0


def test_mrclam_anchored_prints_the_plain_and_the_anchored_filter():
    from lsoslam import anchored

    folder = DATA / "utias_mrclam" / "MRCLAM_Dataset7"
    assert folder.is_dir(), f"MRCLAM Dataset 7 not found at {folder} (set LSOSLAM_DATA)"
    done = subprocess.run(
        [sys.executable, str(SCRIPTS / "mrclam_anchored.py"), str(folder), "--robots", "2", "--seeds", "2",
         "--duration", "150", "--every", "60", "--workers", "1"],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr
    row = next(line for line in done.stdout.splitlines() if line.startswith("| 2 |")).split("|")
    log = datasets.load_mrclam(folder, robot=2, odometry="platform", duration=150)
    plain = [metrics.ape(log, lsoslam.FastSlam2(100, seed=s).run(log))["mean"] for s in (1, 2)]
    fixed = [metrics.ape(log, anchored.run(lsoslam.FastSlam2(100, seed=s), log, every=60.0))["mean"] for s in (1, 2)]
    assert float(row[2].split()[0]) == pytest.approx(sum(plain) / 2, abs=5e-4)
    assert float(row[4].split()[0]) == pytest.approx(sum(fixed) / 2, abs=5e-4)
