"""`lsoslam swarms` (issue 21): every swarm FastSLAM on the same runs, the floor beside them."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from lsoslam import cli
from lsoslam.studies import swarm_table
from lsoslam.studies.experiments import run_experiment
from _data import needs

CONFIGS = (
    ("FastSLAM 2.0", "fastslam2", {}),
    ("LSO, invariant perturbation", "lso", {"variant": "invariant", "iterations": 2}),
    ("Firefly-FastSLAM 2.0", "firefly", {"iterations": 2}),
)


@pytest.fixture(scope="module")
def table():
    return swarm_table.run_swarm_table(scenarios=("mine",), particles=(5,), runs=3, configurations=CONFIGS, progress=False)


def test_rows_are_paired_against_fastslam2_on_the_same_runs(table):
    rows = {r["label"]: r for r in table.rows}
    assert list(rows) == [c[0] for c in CONFIGS] and all(r["runs"] == 3 and r["scenario"] == "mine" for r in rows.values())
    assert math.isnan(rows["FastSLAM 2.0"]["difference"])
    # The same runs as compare's: FastSLAM 2.0's figure, and the paired difference recomputed.
    base = run_experiment(particles=(5,), runs=3, algorithms=("fastslam2",), preset="mine", progress=False, references=())
    lso = run_experiment(particles=(5,), runs=3, algorithms=("lso",), preset="mine", progress=False, references=(),
                         params={"lso": {"variant": "invariant", "iterations": 2}})
    b, l = base.values("fastslam2", 5, "mean_localization_error"), lso.values("lso-fastslam2", 5, "mean_localization_error")
    assert rows["FastSLAM 2.0"]["mean_localization_error"] == pytest.approx(b.mean(), rel=1e-12)
    assert rows["LSO, invariant perturbation"]["difference"] == pytest.approx((l - b).mean(), rel=1e-12)
    assert rows["LSO, invariant perturbation"]["params"] == {"variant": "invariant", "iterations": 2}
    for r in rows.values():
        assert 0 <= r["nees_in_band"] <= 1 and 0 < r["neff_mean"] <= 5 and r["time_median"] > 0


def test_the_floor_is_on_the_same_runs(table):
    floor = {f["reference"]: f for f in table.floor}
    assert set(floor) == {"pcrb", "ekf-slam", "smoother"}
    assert all(f["scenario"] == "mine" and f["mean_localization_error"] > 0 for f in floor.values())
    text = table.format()
    for label, _, _ in CONFIGS:
        assert label in text
    assert "batch smoother" in text and "PCRB" in text


def test_save_writes_the_table_the_floor_and_the_figure(table, tmp_path):
    paths = table.save(tmp_path)
    assert {p.name for p in paths} == {"swarm_table.csv", "swarm_floor.csv", "swarm_table.json", "error_vs_time.png"}
    summary = json.loads((tmp_path / "swarm_table.json").read_text())
    assert len(summary["rows"]) == 3 and summary["settings"]["runs"] == 3
    assert (tmp_path / "swarm_table.csv").read_text().count("\n") == 4


def test_bad_configurations_and_scenarios_are_refused():
    with pytest.raises(ValueError, match="FastSLAM 2.0 at its defaults first"):
        swarm_table.run_swarm_table(scenarios=("mine",), particles=(5,), runs=1, configurations=CONFIGS[1:])
    with pytest.raises(ValueError, match="distinct labels"):
        swarm_table.run_swarm_table(scenarios=("mine",), particles=(5,), runs=1, configurations=(CONFIGS[0], CONFIGS[0]))
    with pytest.raises(ValueError, match="scenarios: expected names among"):
        swarm_table.run_swarm_table(scenarios=("moon",), particles=(5,), runs=1)
    assert cli.main(["swarms", "--runs", "0"]) == 2


def test_the_command_runs_every_configuration(tmp_path, capsys):
    assert cli.main(["swarms", "--scenarios", "mine", "--particles", "3", "--runs", "1", "--out", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    for label, _, _ in swarm_table.CONFIGURATIONS:
        assert label in out
    assert (tmp_path / "error_vs_time.png").exists()


DATA = Path(os.environ.get("LSOSLAM_DATA", Path(__file__).resolve().parent.parent.parent / "shared" / "data"))


@needs(DATA / "utias_mrclam" / "MRCLAM_Dataset7")
def test_mrclam_robot_runs_are_a_scenario():
    t = swarm_table.run_swarm_table(scenarios=(), particles=(5,), runs=1, mrclam=DATA / "utias_mrclam" / "MRCLAM_Dataset7",
                                    mrclam_seeds=1, mrclam_duration=20.0, configurations=CONFIGS[:2], progress=False)
    assert [r["runs"] for r in t.rows] == [5, 5]  # five robot-runs, one seed each
    floor = {f["reference"]: f["mean_localization_error"] for f in t.floor}
    assert math.isnan(floor["pcrb"]) and np.isfinite(floor["smoother"]) and np.isfinite(floor["ekf-slam"])


def test_algorithms_choose_the_configurations(tmp_path, capsys):
    args = ["swarms", "--scenarios", "mine", "--particles", "3", "--runs", "1", "--out", str(tmp_path), "--quiet"]
    assert cli.main([*args, "--algorithms", "firefly"]) == 0
    out = capsys.readouterr().out
    assert "Firefly-FastSLAM 2.0" in out and "FastSLAM 2.0" in out and "LSO" not in out
    assert cli.main([*args, "--algorithms", "fastslam1"]) == 2
    assert "--algorithms: expected algorithms among" in capsys.readouterr().err
