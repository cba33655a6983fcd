"""lsoslam.studies.sweep: one swarm parameter varied against a shared FastSLAM 2.0 baseline."""

import numpy as np
import pytest

import lsoslam
from lsoslam import cli
from lsoslam.studies.sweep import format_sweep, run_sweep


def test_zero_iterations_differs_from_the_baseline_by_exactly_zero_and_others_are_paired():
    rows = run_sweep("iterations", [0, 2], particles=(10,), runs=3, progress=False)
    assert [(r["value"], r["particles"]) for r in rows] == [(0, 10), (2, 10)]
    assert rows[0]["difference_vs_fastslam2"] == 0.0 and rows[0]["difference_ci95"] == 0.0
    # The difference of the swept row is the mean of per-run differences of direct runs.
    diffs = []
    for seed in (1, 2, 3):
        log = lsoslam.Simulator(seed=seed).run()
        base = lsoslam.metrics.evaluate(log, lsoslam.FastSlam2(10, seed=seed).run(log))["mean_localization_error"]
        lso = lsoslam.FastSlam2(10, seed=seed, optimizer=lsoslam.LsoOptimizer(iterations=2, seed=seed)).run(log)
        diffs.append(lsoslam.metrics.evaluate(log, lso)["mean_localization_error"] - base)
    assert rows[1]["difference_vs_fastslam2"] == pytest.approx(np.mean(diffs), rel=1e-12)
    text = format_sweep(rows)
    assert "iterations swept" in text and len(text.splitlines()) == 5


def test_gfa_parameters_and_string_values():
    no_rotation = {"rotation": 0.0, "min_radius": 0.0}
    rows = run_sweep("attraction", [0.0], algorithm="gfa-fastslam2", particles=(5,), runs=2, progress=False, base_kwargs=no_rotation)
    # No attraction, no rotation, no repulsion: every candidate is the particle itself, which
    # greedy selection never takes, so the filter is FastSLAM 2.0.
    assert rows[0]["difference_vs_fastslam2"] == 0.0
    rows = run_sweep("variant", ["invariant"], particles=(5,), runs=2, progress=False)
    assert np.isfinite(rows[0]["mean_localization_error"])


@pytest.mark.parametrize(
    "kwargs,word",
    [({"parameter": "n_lions"}, "parameter"), ({"algorithm": "fastslam2"}, "algorithm"), ({"values": []}, "values")],
)
def test_bad_sweeps_are_rejected(kwargs, word):
    args = {"parameter": "iterations", "values": [1], **kwargs}
    with pytest.raises(ValueError, match=word):
        run_sweep(args.pop("parameter"), args.pop("values"), particles=(5,), runs=1, progress=False, **args)


def test_cli_sweep(capsys):
    assert cli.main(["sweep", "--parameter", "step_fraction", "--values", "0.05", "--particles", "5", "--runs", "2", "--quiet"]) == 0
    assert "step_fraction swept" in capsys.readouterr().out
