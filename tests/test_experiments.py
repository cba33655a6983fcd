"""The paper-experiment runner (lsoslam.studies.experiments) and ``lsoslam compare``."""

from __future__ import annotations

import csv
import importlib.util
import json
import math

import numpy as np
import pytest

import lsoslam
from lsoslam import cli, metrics
from lsoslam.studies.experiments import ALGORITHMS, nees_band, run_experiment

PARTICLES = (10, 20)
RUNS = 3
HAS_MPL = importlib.util.find_spec("matplotlib") is not None


@pytest.fixture(scope="module")
def exp2() -> lsoslam.studies.experiments.ExperimentResult:
    return run_experiment(particles=PARTICLES, runs=RUNS, workers=2, progress=False)


@pytest.fixture(scope="module")
def exp1() -> lsoslam.studies.experiments.ExperimentResult:
    return run_experiment(particles=PARTICLES, runs=RUNS, workers=1, progress=False)


def _same(a, b) -> bool:
    """Equality of nested rows, NaN equal to NaN."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return isinstance(b, (list, tuple)) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def _row(exp, algorithm, n, run):
    (row,) = [r for r in exp.runs if r["algorithm"] == algorithm and r["particles"] == n and r["run"] == run]
    return row


def test_every_run_present_and_finite(exp2):
    keys = [(r["algorithm"], r["particles"], r["run"]) for r in exp2.runs]
    assert keys == [(a, n, r) for a in ALGORITHMS for n in PARTICLES for r in range(RUNS)]
    for r in exp2.runs:
        assert r["seed"] == 1 + r["run"]
        for key in ("mean_localization_error", "localization_error_variance", "rmse_x", "rmse_y", "rmse_landmarks", "neff_mean"):
            assert math.isfinite(r[key]) and r[key] >= 0, (r["algorithm"], r["particles"], r["run"], key)
        assert 0 < r["neff_mean"] <= r["particles"]


def test_independent_of_workers(exp1, exp2):
    assert _same(exp1.runs, exp2.runs)
    assert _same(exp1.traces, exp2.traces)


def test_custom_executor_and_subset_match():
    """Any object with submit() works; a smaller experiment reproduces the same cells."""

    class Inline:
        def __init__(self):
            self.calls = 0

        def submit(self, fn, *args):
            self.calls += 1
            value = fn(*args)

            class Done:
                def result(self):
                    return value

            return Done()

    ex = Inline()
    small = run_experiment(particles=(10,), runs=2, algorithms=("fastslam2",), executor=ex, progress=False, references=())
    assert ex.calls == 2
    full = run_experiment(particles=(10,), runs=2, algorithms=("lso-fastslam2", "fastslam2"), workers=2, progress=False)
    assert _same(small.runs, [r for r in full.runs if r["algorithm"] == "fastslam2"])


@pytest.mark.parametrize("run", [0, 2])
def test_common_random_numbers(exp2, run):
    seed = 1 + run
    log = lsoslam.Simulator(preset="paper", seed=seed).run()
    n = PARTICLES[-1]
    direct = {
        "fastslam2": lsoslam.FastSlam2(n_particles=n, seed=seed),
        "lso-fastslam2": lsoslam.FastSlam2(n_particles=n, seed=seed, optimizer=lsoslam.LsoOptimizer(iterations=10, seed=seed)),
        "gfa-fastslam2": lsoslam.FastSlam2(n_particles=n, seed=seed, optimizer=lsoslam.GfaOptimizer(iterations=5, seed=seed)),
    }
    for alg, filt in direct.items():
        res = filt.run(log)
        want = metrics.evaluate(log, res)
        got = _row(exp2, alg, n, run)
        for key in ("mean_localization_error", "localization_error_variance", "rmse_x", "rmse_y", "rmse_landmarks", "neff_mean"):
            assert got[key] == want[key], (alg, key)
        if run == 0:  # the figure traces are the first run's, at the largest N
            np.testing.assert_array_equal(exp2.traces["error"][alg], metrics.position_errors(log, res))
            np.testing.assert_array_equal(exp2.traces["map"][alg]["estimates"], res.estimates)
    np.testing.assert_array_equal(exp2.traces["truth"]["true_poses"], lsoslam.Simulator(preset="paper", seed=1).run().true_poses)


def test_paired_differences(exp2):
    rows = exp2.paired_differences("fastslam2")
    assert {(r["particles"], r["algorithm"]) for r in rows} == {(n, a) for n in PARTICLES for a in ALGORITHMS if a != "fastslam2"}
    for r in rows:
        diffs = np.array([
            _row(exp2, r["algorithm"], r["particles"], k)["mean_localization_error"]
            - _row(exp2, "fastslam2", r["particles"], k)["mean_localization_error"]
            for k in range(RUNS)
        ])
        assert r["n_runs"] == RUNS
        assert r["mean_difference"] == pytest.approx(diffs.mean(), rel=1e-12, abs=1e-12)
        half = 4.303 * diffs.std(ddof=1) / math.sqrt(RUNS)  # t(0.975, 2 dof)
        assert r["ci95"] == pytest.approx(half, rel=1e-9)
    with pytest.raises(ValueError):
        run_experiment(particles=(10,), runs=1, algorithms=("lso-fastslam2",), progress=False).paired_differences()


def test_tables(exp2):
    t2 = exp2.table2()
    assert len(t2) == len(PARTICLES) * len(ALGORITHMS)
    for r in t2:
        vals = [_row(exp2, r["algorithm"], r["particles"], k)["mean_localization_error"] for k in range(RUNS)]
        assert r["mean_localization_error"] == pytest.approx(np.mean(vals))
        assert r["mean_localization_error_ci95"] > 0
    assert {r["particles"] for r in exp2.table3()} == {max(PARTICLES)}
    assert [r["paper_rmse_x"] for r in exp2.table4()] == [2.0447, 1.6015, 0.6932]
    neff = {(r["algorithm"], r["particles"]): r for r in exp2.neff_summary()}
    assert neff[("lso-fastslam2", 20)]["paper_neff_mean"] == 17.1674 and neff[("lso-fastslam2", 10)]["paper_neff_mean"] is None
    for r in exp2.nees_summary():
        assert 0 <= r["fraction_in_band"] <= 1
    lo, hi = nees_band(3)
    assert lo == pytest.approx(0.216, abs=1e-3) and hi == pytest.approx(9.348, abs=1e-3)
    text = exp2.format_tables()
    for needle in ("Table 2", "Table 3", "Table 4", "Paired", "NEES", "Neff", "3.0535", "17.1674", "LSO-FastSLAM 2.0"):
        assert needle in text


def test_save(exp2, tmp_path):
    paths = exp2.save(tmp_path / "out")
    out = tmp_path / "out"
    with (out / "runs.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(exp2.runs)
    assert float(rows[0]["mean_localization_error"]) == pytest.approx(exp2.runs[0]["mean_localization_error"])
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["tables"]) >= {"table2", "table3", "table4", "paired_differences", "nees_summary", "neff_summary"}
    pngs = ["figure4_neff.png", "figure5_trajectories.png", "figure6_error.png", "comparison_error.png"]
    if HAS_MPL:
        for name in pngs:
            assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert summary["figures"] == pngs
    else:
        assert summary["figures"] == [] and "matplotlib" in summary["figures_note"]
    assert all(p.exists() for p in paths)


def test_bad_arguments():
    with pytest.raises(ValueError):
        run_experiment(particles=(10,), runs=1, algorithms=("fastslam9",), progress=False)
    with pytest.raises(ValueError):
        run_experiment(particles=(), runs=1, progress=False)


def test_cli_compare(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert cli.main(["compare", "--particles", "10", "--runs", "2", "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr()
    assert "Table 2" in printed.out and str(out) in printed.out
    assert printed.err == ""
    assert (out / "runs.csv").exists() and (out / "summary.json").exists()
    with (out / "runs.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) == 2 * len(ALGORITHMS)
    if HAS_MPL:
        assert (out / "figure5_trajectories.png").exists()


def test_a_dask_local_cluster_gives_the_local_numbers():
    # The runner takes any executor with submit/result; a two-worker Dask cluster (separate
    # processes, so tasks and results cross a pickle boundary) must reproduce the local run.
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, Client(cluster) as client:
        remote = run_experiment(particles=(10,), runs=2, executor=client, progress=False)
        assert len(client.scheduler_info()["workers"]) == 2
    local = run_experiment(particles=(10,), runs=2, workers=1, progress=False)
    assert remote.runs == local.runs
    np.testing.assert_array_equal(remote.traces["error"]["lso-fastslam2"], local.traces["error"]["lso-fastslam2"])


def test_references_beside_the_filters():
    from lsoslam import bounds
    from lsoslam.ekf_slam import EkfSlam

    res = run_experiment(particles=(10,), runs=2, algorithms=("fastslam2",), progress=False)
    names = [r["reference"] for r in res.references]
    assert names == ["pcrb", "pcrb", "ekf-slam", "ekf-slam", "smoother", "smoother"]
    log = lsoslam.Simulator(seed=2).run()
    p = bounds.pcrb(log)
    pcrb = next(r for r in res.references if r["reference"] == "pcrb" and r["run"] == 1)
    assert pcrb["mean_square_position"] == pytest.approx(float(np.mean(p[:, 0, 0] + p[:, 1, 1])), rel=1e-12)
    ekf = next(r for r in res.references if r["reference"] == "ekf-slam" and r["run"] == 1)
    m = metrics.evaluate(log, EkfSlam().run(log))
    assert ekf["mean_localization_error"] == m["mean_localization_error"]
    table = {r["method"]: r for r in res.reference_table()}
    assert table["pcrb"]["ratio_to_bound"] == pytest.approx(1.0)
    assert set(table) == {"fastslam2", "pcrb", "ekf-slam", "smoother"}
    assert "Errors and their limits" in res.format_tables()
    with pytest.raises(ValueError, match="references"):
        run_experiment(particles=(10,), runs=1, references=("kalman",), progress=False)
