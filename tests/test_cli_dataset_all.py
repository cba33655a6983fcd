"""`lsoslam dataset mrclam PATH --robot all`: every robot-run of a folder in one command
(issue 17), one row per robot-run and their mean."""

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest

import lsoslam
from lsoslam import cli, datasets, io
from lsoslam.studies import dataset_runs

import _ref
from _data import needs


def _mrclam_folder(root, name, robots):
    folder = root / name
    folder.mkdir()
    for f in ("Barcodes.dat", "Landmark_Groundtruth.dat", *(f"Robot{r}_Odometry.dat" for r in robots)):
        (folder / f).write_text("# placeholder: the reader is replaced in these tests\n")
    return folder


@pytest.fixture
def fake_loader(monkeypatch):
    """datasets.load_mrclam replaced by short simulated logs, one per (folder, robot); robot
    2's truth is marked valid for its first half only."""
    calls = []

    def load(folder, robot=1, *, start_time=None, duration=None, **kwargs):
        calls.append((folder.name, robot))
        log = _ref.truncate_log(lsoslam.Simulator(seed=robot).run(), 400)
        if robot == 2:
            log = dataclasses.replace(log, truth_valid=np.arange(len(log)) < len(log) // 2)
        return log

    monkeypatch.setattr(datasets, "load_mrclam", load)
    return calls


def test_mrclam_runs_lists_every_robot_of_a_folder_or_of_its_data_sets(tmp_path):
    a = _mrclam_folder(tmp_path, "MRCLAM_Dataset1", [1])
    b = _mrclam_folder(tmp_path, "MRCLAM_Dataset7", [1, 2, 10])
    (tmp_path / "notes").mkdir()  # not a data set: skipped
    assert dataset_runs.mrclam_runs(b, "all") == [(b, 1), (b, 2), (b, 10)]
    assert dataset_runs.mrclam_runs(b, 2) == [(b, 2)]
    assert dataset_runs.mrclam_runs(tmp_path, "all") == [(a, 1), (b, 1), (b, 2), (b, 10)]
    assert dataset_runs.mrclam_runs(tmp_path, 1) == [(a, 1), (b, 1)]
    with pytest.raises(ValueError, match=r"^--robot: .*MRCLAM_Dataset1: 1; MRCLAM_Dataset7: 1, 2, 10\), got 3$"):
        dataset_runs.mrclam_runs(tmp_path, 3)
    with pytest.raises(ValueError, match="expected a MRCLAM_DatasetN folder"):
        dataset_runs.mrclam_runs(tmp_path / "notes", "all")


def test_robot_all_prints_one_row_per_robot_run_and_the_mean(tmp_path, fake_loader, capsys):
    folder = _mrclam_folder(tmp_path, "MRCLAM_Dataset7", [1, 2, 3])
    tum = tmp_path / "out.tum"
    assert cli.main(["dataset", "mrclam", str(folder), "--robot", "all", "--particles", "10", "--seeds", "2", "--tum", str(tum)]) == 0
    assert fake_loader == [("MRCLAM_Dataset7", 1), ("MRCLAM_Dataset7", 2), ("MRCLAM_Dataset7", 3)]
    lines = capsys.readouterr().out.splitlines()
    rows = {l.split(" robot ")[1].split()[0]: l for l in lines if l.startswith("MRCLAM_Dataset7 robot")}
    assert sorted(rows) == ["1", "2", "3"]
    mean = next(l for l in lines if l.startswith("mean "))
    header = next(l for l in lines if l.startswith("run "))
    assert "APE rmse m" in header and "coverage" in header and "aligned APE rmse m" in header
    # The coverage column: robot 2's truth covers half its steps.
    summaries = [dataset_runs.summary_row(f"r{r}", fake(r), dataset_runs.run_dataset(fake(r), "fastslam2", 10, 2)) for r in (1, 2, 3)]
    assert [s["ape_coverage"] for s in summaries] == [1.0, 0.5, 1.0]
    assert f"{np.mean([s['ape_rmse'] for s in summaries]):.3f}" in mean
    # One TUM file per robot-run, named after it.
    for r in (1, 2, 3):
        times, poses = io.read_tum(tmp_path / f"out_MRCLAM_Dataset7_robot_{r}.tum")
        assert poses.shape == (400, 3)


def fake(robot):
    log = _ref.truncate_log(lsoslam.Simulator(seed=robot).run(), 400)
    return dataclasses.replace(log, truth_valid=np.arange(400) < 200) if robot == 2 else log


def test_a_robot_that_fails_to_load_stops_before_any_run(tmp_path, monkeypatch, capsys):
    folder = _mrclam_folder(tmp_path, "MRCLAM_Dataset7", [1, 2])
    ran = []
    monkeypatch.setattr(dataset_runs, "run_dataset", lambda *a, **k: ran.append(a))

    def load(folder, robot=1, **kwargs):
        if robot == 2:
            raise ValueError(f"{folder}/Robot2_Odometry.dat:7: expected time increasing")
        return fake(1)

    monkeypatch.setattr(datasets, "load_mrclam", load)
    assert cli.main(["dataset", "mrclam", str(folder), "--robot", "all"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "Robot2_Odometry.dat:7" in err
    assert ran == []


DATA = Path(os.environ.get("LSOSLAM_DATA", Path(__file__).resolve().parent.parent.parent / "shared" / "data"))


@needs(DATA / "utias_mrclam")
def test_a_folder_of_data_sets_runs_that_robot_of_each_on_real_data(capsys):
    # Dataset 1 has no pose ground truth in the shared copy, Dataset 7 has: the table shows
    # APE for one and '-' for the other, and the mean over the runs that have it.
    assert cli.main(["dataset", "mrclam", str(DATA / "utias_mrclam"), "--robot", "1", "--duration", "20", "--particles", "10"]) == 0
    lines = capsys.readouterr().out.splitlines()
    d1 = next(l for l in lines if l.startswith("MRCLAM_Dataset1 robot 1"))
    d7 = next(l for l in lines if l.startswith("MRCLAM_Dataset7 robot 1"))
    header = next(l for l in lines if l.startswith("run "))
    col = header.index("APE rmse m") + len("APE rmse m")
    assert d1[:col].rstrip().endswith("-")
    assert float(d7[:col].split()[-1]) > 0
    mean = next(l for l in lines if l.startswith("mean "))
    assert mean[:col].split()[-1] == d7[:col].split()[-1]  # the only run with an APE


@needs(DATA / "utias_mrclam")
def test_localisation_keeps_the_surveyed_map_fixed(capsys):
    path = str(DATA / "utias_mrclam" / "MRCLAM_Dataset7")
    args = ["dataset", "mrclam", path, "--robot", "1", "--duration", "120", "--particles", "20", "--quiet"]
    assert cli.main([*args, "--localisation"]) == 0
    out = capsys.readouterr().out
    assert "localisation on the surveyed map" in out
    rmse = [line for line in out.splitlines() if line.strip().startswith("landmark_rmse")]
    assert rmse and float(rmse[0].split()[1]) == 0.0  # the given landmarks never move
    assert cli.main([*args, "--localisation", "--algorithm", "ekf-slam"]) == 2
    assert "--localisation" in capsys.readouterr().err


@needs(DATA / "utias_mrclam")
def test_calibration_scores_only_after_its_window():
    log = datasets.load_mrclam(DATA / "utias_mrclam" / "MRCLAM_Dataset7", robot=1, duration=200)
    out = dataset_runs._calibrated(log, 60.0)
    assert not out.truth_valid[out.times <= 60.0].any() and out.truth_valid[out.times > 61.0].all()
    fit = out.metadata["odometry_calibration"]
    assert 0.8 < fit["turn_scale"] < 1.0  # the robot turns less than its odometry says
    assert not np.array_equal(out.controls, log.controls)


def test_platform_odometry_reaches_the_reader_and_excludes_calibrate(tmp_path, monkeypatch, capsys):
    folder = _mrclam_folder(tmp_path, "MRCLAM_Dataset7", [1])
    asked = []

    def load(folder, robot=1, *, odometry="recorded", **kwargs):
        asked.append(odometry)
        return fake(1)

    monkeypatch.setattr(datasets, "load_mrclam", load)
    assert cli.main(["dataset", "mrclam", str(folder), "--particles", "5", "--quiet", "--odometry", "platform"]) == 0
    assert asked == ["platform"] and "platform odometry model" in capsys.readouterr().out
    assert cli.main(["dataset", "mrclam", str(folder), "--particles", "5", "--quiet"]) == 0
    assert asked[-1] == "recorded"
    assert cli.main(["dataset", "mrclam", str(folder), "--quiet", "--odometry", "platform", "--calibrate", "60"]) == 2
    assert "--calibrate" in capsys.readouterr().err


@needs(DATA / "utias_mrclam")
def test_the_platform_model_is_what_dataset_7_measures():
    # Each robot's whole-run fit against Vicon lies near the platform constants (the median
    # of the five fits): the constant describes the robots, not one of them.
    model = datasets.MRCLAM_ODOMETRY
    for robot in (2, 4):
        log = datasets.load_mrclam(DATA / "utias_mrclam" / "MRCLAM_Dataset7", robot=robot)
        fit = lsoslam.calibration.fit_odometry(log, duration=float(log.times[-1]))
        assert abs(fit.speed_scale - model.speed_scale) < 0.02
        assert abs(fit.turn_scale - model.turn_scale) < 0.015
        assert abs(fit.lag - model.lag) < 0.05


def test_smooth_adds_the_smoother_started_from_each_run(tmp_path, fake_loader, capsys):
    folder = _mrclam_folder(tmp_path, "MRCLAM_Dataset7", [1, 3])
    assert cli.main(["dataset", "mrclam", str(folder), "--robot", "all", "--particles", "10", "--smooth", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "then the batch smoother from its estimates" in out and "smoothed APE mean m" in out
    # One robot-run: the per-seed figures, against the smoother run here from the same start.
    assert cli.main(["dataset", "mrclam", str(folder), "--robot", "3", "--particles", "10", "--smooth", "--quiet"]) == 0
    lines = {ln.split()[0]: ln.split() for ln in capsys.readouterr().out.splitlines()[1:] if ln.strip()}
    log = datasets.load_mrclam(folder, robot=3)
    res = lsoslam.FastSlam2(10, seed=1).run(log)
    smoothed = lsoslam.smoother.smooth(log, initial=res.estimates, max_iterations=dataset_runs.SMOOTHER_ITERATIONS)
    expected = lsoslam.metrics.ape(log, smoothed)["mean"]
    assert float(lines["smoothed_ape_mean"][1]) == pytest.approx(expected, abs=5e-4)
    assert float(lines["smoother_converged"][1]) == float(smoothed.stats["converged"])


@pytest.mark.parametrize("extra, message", [(["--association", "ml"], "needs known association"),
                                            (["--localisation"], "without --localisation")])
def test_smooth_refuses_what_the_smoother_cannot_do(tmp_path, fake_loader, extra, message):
    folder = _mrclam_folder(tmp_path, "MRCLAM_Dataset7", [1])
    with pytest.raises(ValueError, match=f"^--smooth: .*{message}"):
        dataset_runs.run(cli.build_parser().parse_args(["dataset", "mrclam", str(folder), "--smooth", *extra]))
    assert fake_loader == []   # refused before any log is read
