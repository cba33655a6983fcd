"""lsoslam.studies.report (what the studies share to print and save) and
lsoslam.studies.paper (the paper's numbers, kept as data)."""

import json
import math
from importlib import resources

import numpy as np
import pytest

from lsoslam.studies import paper, report


def test_numbers_as_table_text():
    assert report.num(1.23456) == "1.2346" and report.num(2.0, 2) == "2.00"
    assert report.num(123456.0) == "1.235e+05" and report.num(None) == "-" and report.num(math.nan) == "nan"
    assert report.pm(1.0, 0.25) == "1.0000 +- 0.2500"


def test_text_table_aligns_algorithm_left_and_the_rest_right():
    text = report.text_table("T", ["algorithm", "N"], [["FastSLAM 2.0", 5], ["LSO", 100]])
    assert text.splitlines() == ["T", "algorithm       N", "------------  ---", "FastSLAM 2.0    5", "LSO           100"]


def test_labels_come_from_the_registry():
    assert report.label("lso") == "LSO-FastSLAM 2.0" and report.label("ekf-slam") == "EKF-SLAM" and report.label("pcrb") == "pcrb"


def test_jsonable_writes_strict_json():
    obj = {1: (np.float64(0.5), np.int64(3), np.bool_(True), math.inf, [math.nan])}
    assert json.loads(json.dumps(report.jsonable(obj), allow_nan=False)) == {"1": [0.5, 3, True, None, [None]]}


def test_write_csv_keeps_the_columns_given(tmp_path):
    path = report.write_csv(tmp_path / "a.csv", ["x", "y"], [{"x": 1, "y": 2, "z": 3}])
    assert path.read_text().splitlines() == ["x,y", "1,2"]


def test_machine_is_one_line():
    line = report.machine()
    assert "logical cores" in line and "\n" not in line


def test_the_paper_numbers_are_a_data_file_of_the_package():
    data = json.loads(resources.files("lsoslam.studies").joinpath("paper_results.json").read_text())
    assert data == paper.load()
    assert paper.ALGORITHMS == ("fastslam2", "gfa-fastslam2", "lso-fastslam2")
    assert paper.TABLE2[20]["fastslam2"] == (3.0535, 4.1399) and paper.TABLE2[100]["lso-fastslam2"] == (1.1745, 1.3279)
    assert sorted(paper.TABLE2) == [20, 50, 80, 100]
    assert paper.TABLE3["lso-fastslam2"] == (1.1867, 0.2519)
    assert paper.TABLE4["gfa-fastslam2"] == (1.6015, 1.1018, 1.5841)
    assert paper.NEFF_N20 == {"fastslam2": 13.8256, "gfa-fastslam2": 16.3859, "lso-fastslam2": 17.1674}


def test_a_paper_name_outside_the_registry_is_rejected(monkeypatch):
    text = resources.files("lsoslam.studies").joinpath("paper_results.json").read_text()
    real = json.loads

    def loads(s, *args, **kwargs):
        return real(s.replace('"lso-fastslam2"', '"lso"') if s == text else s, *args, **kwargs)

    monkeypatch.setattr(json, "loads", loads)
    with pytest.raises(ValueError, match="canonical"):
        paper.load()
