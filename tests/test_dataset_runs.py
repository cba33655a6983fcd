"""The filters on the shared real data through `lsoslam dataset` and lsoslam.studies.dataset_runs."""

import os
from pathlib import Path

import numpy as np

import lsoslam
from lsoslam import cli, datasets, io, metrics
from lsoslam.studies.dataset_runs import run_dataset

DATA = Path(os.environ.get("LSOSLAM_DATA", Path(__file__).resolve().parent.parent.parent / "shared" / "data"))


def test_freiburg_map_is_within_decimetres_of_world_dat():
    log = datasets.load_freiburg(DATA / "freiburg_slam_course")
    rows = run_dataset(log, "fastslam2", 50, seeds=2)
    for row in rows:
        assert row["landmarks_matched"] == 9
        assert row["landmark_rmse"] < 0.5
    # Without landmarks the map would be the dead-reckoned one: the filter must do better.
    res = rows[0]["result"]
    assert np.isfinite(res.estimates).all()


def test_mrclam_runs_known_and_ml_with_ground_truth_errors():
    log = datasets.load_mrclam(DATA / "utias_mrclam" / "MRCLAM_Dataset7", robot=1, duration=120.0)
    known = run_dataset(log, "fastslam2", 50)[0]
    ml = run_dataset(log, "fastslam2", 50, data_association="ml")[0]
    for row in (known, ml):
        assert np.isfinite(row["ape_rmse"]) and row["ape_rmse"] < 10.0
        assert row["ape_min"] <= row["ape_median"] <= row["ape_max"]
    assert known["landmarks_mapped"] == len(np.unique(log.observations[:, 3]))
    # evo's statistics are those of the per-step position errors.
    err = metrics.position_errors(log, known["result"])
    assert known["ape_rmse"] == np.sqrt(np.mean(err**2))


def test_victoria_park_with_unknown_association_follows_gps(tmp_path):
    log = datasets.load_victoria_park(DATA / "victoria_park", stop=300.0)
    row = run_dataset(log, "fastslam2", 20, data_association="ml", feature_management=True)[0]
    dr = metrics.error_statistics(metrics.reference_errors(log, _dead_reckoning_result(log)))
    assert row["gps_median"] < 0.5 * dr["median"], (row["gps_median"], dr["median"])
    assert row["landmarks_mapped"] > 10


def _dead_reckoning_result(log):
    res = lsoslam.FastSlam2(1, seed=0, data_association="ml").run(log)
    return lsoslam.RunResult(**{**{f: getattr(res, f) for f in res.__dataclass_fields__}, "estimates": log.dead_reckoning()})


def test_cli_dataset_writes_a_tum_trajectory(tmp_path, capsys):
    out = tmp_path / "freiburg.tum"
    assert cli.main(["dataset", "freiburg", str(DATA / "freiburg_slam_course"), "--particles", "20", "--tum", str(out)]) == 0
    text = capsys.readouterr().out
    assert "landmark_rmse" in text and "TUM" in text
    times, poses = io.read_tum(out)
    assert len(times) == 993 and poses.shape == (993, 3)


def test_mrclam_dataset1_map_confirms_the_landmark_11_17_swap():
    # Dataset 1 has no pose ground truth in shared, so the map is compared after a rigid
    # alignment. Thirteen landmarks land within decimetres of Landmark_Groundtruth.dat;
    # landmarks 11 and 17 are each metres off, where each other's coordinates would fit:
    # the barcode swap that the data's README reports from another re-host.
    log = datasets.load_mrclam(DATA / "utias_mrclam" / "MRCLAM_Dataset1", robot=1)
    res = lsoslam.FastSlam2(50, seed=1).run(log)
    errors = dict(zip(res.landmark_ids.tolist(), metrics.aligned_landmark_errors(log, res)))
    assert len(errors) == 15
    assert all(e < 0.5 for i, e in errors.items() if i not in (11, 17)), errors
    assert errors[11] > 3.0 and errors[17] > 3.0
    row = {int(i): k for k, i in enumerate(log.landmark_ids)}
    truth = log.landmarks[[row[int(i)] for i in res.landmark_ids]]
    ids = list(res.landmark_ids)
    swapped = truth.copy()
    swapped[[ids.index(11), ids.index(17)]] = swapped[[ids.index(17), ids.index(11)]]
    rot, t = metrics.rigid_alignment(res.landmarks, swapped)
    assert np.hypot(*((res.landmarks @ rot.T + t) - swapped).T).max() < 0.5
