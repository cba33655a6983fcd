"""The `lsoslam` command checks its inputs and outputs before any work (issue 18 item 16):
one line on stderr, exit 2, no traceback, no output started, nothing run."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import lsoslam
from lsoslam import cli, datasets
from lsoslam.studies import checks, experiments, tradeoff

DATA = Path(os.environ.get("LSOSLAM_DATA", Path(__file__).resolve().parent.parent.parent / "shared" / "data"))
FREIBURG = DATA / "freiburg_slam_course"


def _fails(argv, capsys, match):
    """Run the command; assert exit 2 and one stderr line containing ``match``."""
    try:
        code = cli.main([str(a) for a in argv])
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert match in err, err
    return err


@pytest.fixture
def no_work(monkeypatch):
    """Every study entry point fails the test if it is reached."""

    def forbidden(*args, **kwargs):
        raise AssertionError("work started before the arguments were checked")

    monkeypatch.setattr(lsoslam.simulator.Simulator, "run", forbidden)
    monkeypatch.setattr(experiments, "run_experiment", forbidden)
    monkeypatch.setattr(tradeoff, "run_tradeoff", forbidden)
    for name in ("load_mrclam", "load_freiburg", "load_victoria_park"):
        monkeypatch.setattr(datasets, name, forbidden)
    return forbidden


@pytest.fixture
def a_file(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    return f


@pytest.fixture
def fake_mrclam(tmp_path):
    folder = tmp_path / "MRCLAM_Dataset9"
    folder.mkdir()
    for name in ("Barcodes.dat", "Landmark_Groundtruth.dat", "Robot1_Odometry.dat", "Robot2_Odometry.dat"):
        (folder / name).write_text("# empty\n")
    return folder


@pytest.mark.parametrize("argv, match", [
    (["run", "--seeds", "0"], "--seeds: expected an integer >= 1, got 0"),
    (["run", "--seeds", "-3", "--particles", "5"], "--seeds"),
    (["run", "--particles", "0"], "n_particles"),
    (["run", "--particles", "20000000"], "n_particles"),
    (["run", "--loops", "0"], "loops"),
    (["run", "--clutter-rate", "-1"], "clutter_rate"),
    (["run", "--seed", "-1"], "seed"),
    (["run", "--preset", "nope"], "invalid choice"),
    (["run", "--particles", "many"], "invalid int value"),
    (["compare", "--particles", "0", "--runs", "1"], "particles"),
    (["compare", "--particles", "20000000", "--runs", "1"], "n_particles"),
    (["compare", "--runs", "0"], "--runs"),
    (["compare", "--workers", "0", "--runs", "1"], "--workers"),
    (["compare", "--lso-iterations", "-1", "--runs", "1"], "iterations"),
    (["sweep", "--parameter", "iterations", "--values", "5", "-1", "--runs", "1"], "iterations: expected an integer >= 0, got -1"),
    (["sweep", "--parameter", "nothing", "--values", "1", "--runs", "1"], "parameter"),
    (["sweep", "--parameter", "iterations", "--values", "1", "--runs", "0"], "--runs"),
    (["tradeoff", "--seeds", "0"], "seeds"),
    (["tradeoff", "--particles", "10", "20000000"], "n_particles"),
    (["tradeoff", "--budgets", "-1"], "budgets"),
    (["bench", "--max-seconds", "-1"], "--max-seconds"),
    (["bench", "--map-sizes", "3"], "--map-sizes"),
    (["bench", "--threads", "0"], "n_threads"),
    (["bench", "--particles", "0"], "n_particles"),
    (["bench", "--loops", "0"], "loops"),
    (["bench", "--repeats", "0"], "--repeats"),
    (["dataset", "freiburg", FREIBURG, "--seeds", "0"], "--seeds"),
    (["dataset", "freiburg", FREIBURG, "--particles", "0"], "n_particles"),
    (["dataset", "freiburg", "/nonexistent/folder"], "path: expected an existing folder"),
    (["dataset", "victoria-park", "/nonexistent/folder"], "path: expected an existing folder"),
    (["dataset", "mrclam", "/nonexistent/folder"], "path: expected an existing folder"),
    (["dataset", "mrclam", FREIBURG, "--robot", "x"], "argument --robot"),
    (["dataset", "mrclam", FREIBURG, "--robot", "0"], "argument --robot"),
    (["dataset", "mrclam", FREIBURG], "expected a MRCLAM_DatasetN folder"),
])
def test_bad_arguments_fail_in_one_line_before_any_work(argv, match, capsys, no_work, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a default --out would land here
    _fails(argv, capsys, match)
    assert list(tmp_path.iterdir()) == []  # no output folder or file started


def test_outputs_under_a_file_fail_before_any_work(a_file, capsys, no_work):
    _fails(["compare", "--runs", "1", "--particles", "5", "--out", a_file / "sub"], capsys, "which is under the file")
    _fails(["compare", "--runs", "1", "--particles", "5", "--out", a_file], capsys, "which is a file")
    _fails(["dataset", "freiburg", FREIBURG, "--tum", a_file / "x.tum"], capsys, "is a file")
    assert a_file.read_text() == "x"


def test_tradeoff_out_under_a_file_fails_before_anything_runs(a_file, capsys, monkeypatch):
    # Not timed: the study (minutes of runs) and the simulator must not be reached at all.
    called = []
    monkeypatch.setattr(tradeoff, "run_tradeoff", lambda *a, **k: called.append("run_tradeoff"))
    monkeypatch.setattr(lsoslam.simulator.Simulator, "run", lambda *a, **k: called.append("simulate"))
    _fails(["tradeoff", "--out", a_file / "x"], capsys, "--out: expected a folder, got")
    assert called == []


def test_tum_output_that_is_a_folder_or_in_a_missing_folder_fails_before_loading(tmp_path, capsys, no_work):
    _fails(["dataset", "freiburg", FREIBURG, "--tum", tmp_path], capsys, "--tum: expected a file name")
    _fails(["dataset", "freiburg", FREIBURG, "--tum", tmp_path / "none" / "x.tum"], capsys, "does not exist")
    assert list(tmp_path.iterdir()) == []


def test_unwritable_output_folders_fail_before_any_work(tmp_path, capsys, no_work, monkeypatch):
    # Tests may run as root, for whom every folder is writable: ask os.access instead.
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if mode & os.W_OK else real(p, mode, **kw))
    _fails(["compare", "--runs", "1", "--particles", "5", "--out", tmp_path / "new" / "deeper"], capsys, "is not writable")
    _fails(["tradeoff", "--out", tmp_path], capsys, "is not writable")
    _fails(["dataset", "freiburg", FREIBURG, "--tum", tmp_path / "x.tum"], capsys, "is not writable")
    assert list(tmp_path.iterdir()) == []


def test_a_robot_the_folder_lacks_names_the_robots_it_has(fake_mrclam, capsys, no_work):
    err = _fails(["dataset", "mrclam", fake_mrclam, "--robot", "9"], capsys, "--robot")
    assert "MRCLAM_Dataset9: 1, 2" in err and "got 9" in err


def test_a_folder_without_a_needed_file_is_one_line(tmp_path, capsys):
    # The reader itself is reached here: its missing-file error becomes one line.
    _fails(["dataset", "freiburg", tmp_path], capsys, "path: cannot read")
    _fails(["dataset", "victoria-park", tmp_path], capsys, "path: cannot read")


def test_output_folder_accepts_new_and_existing_folders(tmp_path):
    assert checks.output_folder(tmp_path) == tmp_path
    assert checks.output_folder(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert not (tmp_path / "a").exists()  # checking creates nothing


def test_the_command_line_prints_no_traceback(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(Path(lsoslam.__file__).resolve().parent.parent)}
    for argv in (["run", "--seeds", "0"], ["dataset", "mrclam", str(tmp_path / "none")]):
        proc = subprocess.run([sys.executable, "-m", "lsoslam", *argv], capture_output=True, text=True, env=env, timeout=120)
        assert proc.returncode == 2, proc.stderr
        assert len(proc.stderr.splitlines()) == 1 and proc.stderr.startswith("lsoslam: error: "), proc.stderr
        assert proc.stdout == ""
