"""The real-data readers against the shared copies of MRCLAM, Victoria Park and the Freiburg log.

The counts come from the READMEs beside the data. The shared folder is read-only: malformed
copies are written to ``tmp_path``.
"""

from __future__ import annotations

import os
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from lsoslam import datasets
from lsoslam.log import Log


def _data_root() -> Path:
    root = Path(__file__).resolve().parent.parent.parent / "shared" / "data"
    if not root.is_dir() and os.environ.get("LSOSLAM_DATA"):
        root = Path(os.environ["LSOSLAM_DATA"])
    assert root.is_dir(), f"shared data not found at {root} (set LSOSLAM_DATA)"
    return root


DATA = _data_root()
MRCLAM1 = DATA / "utias_mrclam" / "MRCLAM_Dataset1"
MRCLAM7 = DATA / "utias_mrclam" / "MRCLAM_Dataset7"
VICTORIA = DATA / "victoria_park"
FREIBURG = DATA / "freiburg_slam_course"


@pytest.fixture(scope="module")
def d7() -> Log:
    return datasets.load_mrclam(MRCLAM7, robot=1)


@pytest.fixture(scope="module")
def d1() -> Log:
    return datasets.load_mrclam(MRCLAM1, robot=1)


@pytest.fixture(scope="module")
def vp() -> Log:
    return datasets.load_victoria_park(VICTORIA)


@pytest.fixture(scope="module")
def fr() -> Log:
    return datasets.load_freiburg(FREIBURG)


@pytest.fixture(scope="module")
def d7_groundtruth() -> np.ndarray:
    return np.loadtxt(MRCLAM7 / "Robot1_Groundtruth.dat")


def _unicycle(start: np.ndarray, controls: np.ndarray, dts: np.ndarray) -> np.ndarray:
    """Midpoint unicycle integration, the model the filters use for ``motion_model="unicycle"``."""
    poses = np.empty((len(dts), 3))
    x, y, h = start
    for k, ((v, w), dt) in enumerate(zip(controls, dts)):
        hm = h + 0.5 * w * dt
        x, y, h = x + v * dt * np.cos(hm), y + v * dt * np.sin(hm), h + w * dt
        poses[k] = x, y, h
    return poses


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def _corrupt(src: Path, dst: Path, line: int, edit) -> None:
    """Copy ``src`` to ``dst`` with 1-based ``line`` replaced by ``edit(line_text)`` (bytes, keeps CRLF)."""
    lines = src.read_bytes().splitlines(keepends=True)
    body = lines[line - 1].rstrip(b"\r\n")
    ending = lines[line - 1][len(body) :]
    lines[line - 1] = edit(body) + ending
    dst.write_bytes(b"".join(lines))


def _copy_folder(src: Path, dst: Path) -> Path:
    dst.mkdir()
    for f in src.iterdir():
        shutil.copyfile(f, dst / f.name)
    return dst


# ------------------------------------------------------------------------------------------
# MRCLAM
# ------------------------------------------------------------------------------------------


def test_mrclam_d7_counts(d7: Log) -> None:
    m = d7.metadata
    assert m["source"] == "mrclam" and m["path"] == str(MRCLAM7)
    assert m["n_odometry_rows"] == 58_598 and len(d7) == 58_598  # last row kept with the median dt
    assert m["n_measurement_rows"] == 3_228
    assert m["n_landmark_measurements"] == 2_578
    assert m["n_robot_measurements_dropped"] == 650
    assert m["n_unknown_barcodes_dropped"] == 0
    assert m["n_observations"] == len(d7.observations) == 2_578 - m["n_duplicates_dropped"]
    assert 0 < m["n_duplicates_dropped"] < 100
    assert d7.landmarks.shape == (15, 2)
    assert d7.landmark_ids.tolist() == list(range(6, 21))
    assert set(np.unique(d7.observations[:, 3]).astype(int)) == set(range(6, 21))  # all 15 seen
    assert d7.motion_model == "unicycle" and np.isnan(d7.wheelbase)
    assert d7.true_controls is None and d7.waypoints.shape == (0, 2)
    assert d7.max_range == 8.0  # largest range 7.479 m, rounded up
    np.testing.assert_allclose(d7.motion_noise, datasets.MRCLAM_MOTION_NOISE)
    np.testing.assert_allclose(d7.observation_noise, datasets.MRCLAM_OBSERVATION_NOISE)


def test_mrclam_d7_steps_and_times(d7: Log) -> None:
    odo = np.loadtxt(MRCLAM7 / "Robot1_Odometry.dat")
    t0 = d7.metadata["start_time_abs"]
    assert t0 == odo[0, 0]
    np.testing.assert_allclose(d7.dts[:-1], np.diff(odo[:, 0]))
    assert d7.dts[-1] == pytest.approx(np.median(np.diff(odo[:, 0])))
    np.testing.assert_allclose(d7.times, odo[:, 0] - t0 + d7.dts, atol=1e-6)
    np.testing.assert_array_equal(d7.controls, odo[:, 1:])
    assert d7.times[-1] == pytest.approx(893.8, abs=0.1)


def test_mrclam_observations_ordered_and_unique(d7: Log) -> None:
    o, at = d7.observations, d7.observation_times
    # Ordered by step, then time, then subject; one per landmark per step.
    order = np.lexsort((o[:, 3], at, o[:, 0]))
    np.testing.assert_array_equal(order, np.arange(len(o)))
    key = o[:, 0] * 100 + o[:, 3]
    assert len(np.unique(key)) == len(key)
    assert (o[:, 0] == np.round(o[:, 0])).all() and o[:, 0].min() >= 0 and o[:, 0].max() < len(d7)


def test_mrclam_measurements_attach_to_their_step(d7: Log) -> None:
    """Issue 17.4: each measurement goes to the step it was made in (the first step ending at
    or after it), not to the last step that ended before it, and keeps its own time."""
    meas = np.loadtxt(MRCLAM7 / "Robot1_Measurement.dat")
    t0 = d7.metadata["start_time_abs"]
    o, at = d7.observations, d7.observation_times
    assert at is not None and at.shape == (len(o),)
    k = o[:, 0].astype(int)
    assert ((d7.times[k] - d7.dts[k] < at) & (at <= d7.times[k])).all()
    # The first landmark observation: its own time and step.
    first = o[0]
    t_meas = meas[(meas[:, 2] == first[1]) & (meas[:, 3] == first[2]), 0][0]
    assert at[0] == pytest.approx(t_meas - t0, abs=1e-6)
    assert d7.times[int(first[0]) - 1] < at[0] <= d7.times[int(first[0])]
    # Nothing is more than a step old any more: the lag is below the step length.
    assert (d7.observation_lags() < d7.dts[k] + 1e-9).all()


def test_mrclam_d1_has_no_ground_truth(d1: Log) -> None:
    m = d1.metadata
    assert d1.true_poses is None and not m["has_ground_truth"]
    assert m["start_pose_source"] == "zeros" and d1.start_pose.tolist() == [0.0, 0.0, 0.0]
    assert len(d1) == 97_890
    assert m["n_landmark_measurements"] == 4_771 and m["n_robot_measurements_dropped"] == 952
    assert d1.landmarks.shape == (15, 2)


def test_mrclam_d7_ground_truth_interpolation(d7: Log, d7_groundtruth: np.ndarray) -> None:
    g = d7_groundtruth
    assert d7.metadata["start_pose_source"] == "ground_truth"
    ends = d7.times + d7.metadata["start_time_abs"]
    j = np.clip(np.searchsorted(g[:, 0], ends), 1, len(g) - 1)
    j = np.where(np.abs(g[j - 1, 0] - ends) < np.abs(g[j, 0] - ends), j - 1, j)
    gap = np.abs(g[j, 0] - ends)
    close = gap <= 0.05  # the Vicon stream has gaps of up to 0.32 s
    assert close.mean() > 0.99
    dist = np.hypot(*(d7.true_poses[close, :2] - g[j[close], 1:3]).T)
    assert dist.max() < 1e-2
    dh = _wrap(d7.true_poses[close, 2] - g[j[close], 3])
    assert np.abs(dh).max() < 0.05
    assert (d7.true_poses[:, 2] >= -np.pi).all() and (d7.true_poses[:, 2] < np.pi).all()
    # Between samples the interpolant lies within the bracketing samples.
    inside = (ends > g[0, 0]) & (ends < g[-1, 0])
    hi = np.searchsorted(g[:, 0], ends[inside])
    lo_x, hi_x = g[hi - 1, 1], g[hi, 1]
    x = d7.true_poses[inside, 0]
    assert ((x >= np.minimum(lo_x, hi_x) - 1e-9) & (x <= np.maximum(lo_x, hi_x) + 1e-9)).all()
    # start pose = ground truth at the first odometry time
    k = np.searchsorted(g[:, 0], d7.metadata["start_time_abs"])
    assert np.hypot(*(d7.start_pose[:2] - g[k, 1:3])) < 1e-2


def test_mrclam_d7_dead_reckoning_follows_ground_truth(d7: Log) -> None:
    n10 = int(np.searchsorted(d7.times, 10.0))
    dr = _unicycle(d7.start_pose, d7.controls[:n10], d7.dts[:n10])
    err = np.hypot(*(dr[:, :2] - d7.true_poses[:n10, :2]).T)
    assert err.max() < 0.5  # measured 0.10 m
    n60 = int(np.searchsorted(d7.times, 60.0))
    dr = _unicycle(d7.start_pose, d7.controls[:n60], d7.dts[:n60])
    err = np.hypot(*(dr[:, :2] - d7.true_poses[:n60, :2]).T)
    travelled = np.sum(np.abs(d7.controls[:n60, 0]) * d7.dts[:n60])
    assert travelled > 3.0 and err.max() < 3.0  # a couple of metres after 60 s


def test_mrclam_d7_measurements_match_ground_truth(d7: Log) -> None:
    o = d7.observations
    lm = dict(zip(d7.landmark_ids.tolist(), d7.landmarks))
    pos = np.array([lm[int(s)] for s in o[:, 3]])
    pose = d7.true_poses[o[:, 0].astype(int)]
    true_range = np.hypot(*(pos - pose[:, :2]).T)
    true_bearing = np.arctan2(pos[:, 1] - pose[:, 1], pos[:, 0] - pose[:, 0]) - pose[:, 2]
    assert np.median(np.abs(o[:, 1] - true_range)) < 0.2
    assert np.median(np.abs(_wrap(o[:, 2] - true_bearing))) < 0.05


def test_mrclam_window_and_max_range() -> None:
    log = datasets.load_mrclam(MRCLAM7, start_time=100.0, duration=60.0, max_range=3.0)
    assert 3_000 < len(log) < 7_000  # odometry at 67-100 Hz
    assert log.times[-1] == pytest.approx(60.0, abs=0.05)
    assert log.times[0] == pytest.approx(log.dts[0])
    assert log.metadata["start_time_abs"] - 1248446188.323 == pytest.approx(100.0, abs=0.05)
    assert (log.observations[:, 1] <= 3.0).all() and log.max_range == 3.0
    assert log.metadata["n_out_of_range_dropped"] > 0
    assert log.metadata["n_outside_window_dropped"] > 0
    assert log.true_poses.shape == (len(log), 3)
    with pytest.raises(ValueError, match="no control in the window"):
        datasets.load_mrclam(MRCLAM7, start_time=5_000.0)


def test_mrclam_other_robot_numbers(tmp_path: Path) -> None:
    """Nothing is specific to Robot 1: the same files under Robot3_* load as robot=3."""
    folder = tmp_path / "MRCLAM_Dataset2"
    folder.mkdir()
    for name in ("Barcodes.dat", "Landmark_Groundtruth.dat"):
        shutil.copyfile(MRCLAM7 / name, folder / name)
    for kind in ("Odometry", "Measurement"):
        shutil.copyfile(MRCLAM7 / f"Robot1_{kind}.dat", folder / f"Robot3_{kind}.dat")
    log = datasets.load_mrclam(folder, robot=3, duration=30.0)
    assert log.metadata["robot"] == 3 and log.true_poses is None
    with pytest.raises(FileNotFoundError):
        datasets.load_mrclam(folder, robot=2)


def _mrclam_error(tmp_path: Path, name: str, line: int, edit) -> str:
    folder = tmp_path / "MRCLAM_Dataset7"
    folder.mkdir()
    for f in MRCLAM7.iterdir():
        if f.name != name:
            (folder / f.name).symlink_to(f)
    _corrupt(MRCLAM7 / name, folder / name, line, edit)
    with pytest.raises(ValueError) as info:
        datasets.load_mrclam(folder)
    return str(info.value)


@pytest.mark.parametrize(
    ("name", "line", "edit", "why"),
    [
        ("Robot1_Odometry.dat", 50, lambda b: b"\t".join(b.split()[:2]), "3 columns"),
        ("Robot1_Odometry.dat", 77, lambda b: b.replace(b"0", b"x", 1), "number"),
        ("Robot1_Odometry.dat", 100, lambda b: b"1248446100.000 " + b" ".join(b.split()[1:]), "increasing"),
        ("Robot1_Measurement.dat", 30, lambda b: b + b" 7", "4 columns"),
        ("Robot1_Measurement.dat", 12, lambda b: b.split()[0] + b" 61.5 1.0 0.1", "integer"),
        ("Robot1_Groundtruth.dat", 1_000, lambda b: b"\t".join(b.split()[:3]), "4 columns"),
        ("Robot1_Groundtruth.dat", 2_000, lambda b: b"nan 1 2 3", "finite"),
        ("Landmark_Groundtruth.dat", 9, lambda b: b"  3 " + b" ".join(b.split()[1:]), "landmark subject"),
        ("Landmark_Groundtruth.dat", 10, lambda b: b"  99 " + b" ".join(b.split()[1:]), "landmark subject"),
        ("Barcodes.dat", 7, lambda b: b"3", "2 columns"),
    ],
)
def test_mrclam_malformed(tmp_path: Path, name: str, line: int, edit, why: str) -> None:
    msg = _mrclam_error(tmp_path, name, line, edit)
    assert f"{name}:{line}: expected" in msg, msg
    assert why in msg, msg


# ------------------------------------------------------------------------------------------
# Victoria Park
# ------------------------------------------------------------------------------------------


def test_victoria_park_counts(vp: Log) -> None:
    m = vp.metadata
    assert m["source"] == "victoria_park" and m["path"] == str(VICTORIA)
    assert m["n_controls"] == 61_945 and len(vp) == 61_945
    assert m["n_scans"] == 7_249 and m["n_scans_with_detections"] == 7_230
    assert m["n_detections"] == 52_974
    assert m["n_gps_fixes"] == 4_466 and vp.reference["positions"].shape == (4_466, 2)
    assert m["n_observations"] + m["n_out_of_range_dropped"] + m["n_outside_window_dropped"] == 52_974
    # The first scan (21.819 s) precedes the first control sample (21.94 s): dropped.
    assert m["n_scans_outside_window_dropped"] == 1 and m["n_after_last_step_dropped"] == 0
    assert 0 < m["n_before_first_step_dropped"] == m["n_outside_window_dropped"] <= 18
    assert len(vp.observations) == m["n_observations"] and len(m["diameters"]) == m["n_observations"]


def test_victoria_park_model(vp: Log) -> None:
    assert vp.motion_model == "ackermann" and vp.wheelbase == 2.83
    assert vp.motion_params == {"encoder_offset": 0.76, "sensor_offset": (0.95, 0.5)}
    assert vp.true_poses is None and vp.true_controls is None
    assert vp.landmarks.shape == (0, 2) and vp.landmark_ids.shape == (0,)
    assert vp.reference["name"] == "gps"
    assert vp.max_range == 30.0
    np.testing.assert_allclose(vp.dts, 0.025, atol=1e-9)
    np.testing.assert_allclose(vp.times[:3], [0.025, 0.05, 0.075], atol=1e-9)
    np.testing.assert_allclose(vp.motion_noise, datasets.VICTORIA_PARK_MOTION_NOISE)
    np.testing.assert_allclose(vp.observation_noise, datasets.VICTORIA_PARK_OBSERVATION_NOISE)


def test_victoria_park_observations(vp: Log) -> None:
    o = vp.observations
    assert (o[:, 1] <= 30.0).all() and (o[:, 1] > 0).all()
    assert (np.abs(o[:, 2]) <= np.pi / 2).all()  # laser 0..pi -> vehicle -pi/2..pi/2
    ids = o[:, 3]
    assert (ids >= 0).all() and (ids == np.round(ids)).all() and len(np.unique(ids)) == len(ids)
    assert (np.diff(o[:, 0]) >= 0).all()
    # Issue 17.4: a scan goes to the step it was made in and keeps its own time.
    import scipy.io

    raw = scipy.io.loadmat(str(VICTORIA / "VictoriaParkSinSincronizar.mat"))
    tl = raw["TLsr"].ravel()
    counts = np.array([z.shape[1] if z.size else 0 for z in raw["zt"].ravel()])
    scan_of = np.repeat(np.arange(len(tl)), counts)[o[:, 3].astype(int)]
    assert scan_of.min() == 1  # scan 0 is before the first step
    at = vp.observation_times
    np.testing.assert_allclose(at, tl[scan_of] - vp.metadata["start_time_abs"], atol=1e-9)
    k = o[:, 0].astype(int)
    assert ((vp.times[k] - vp.dts[k] < at) & (at <= vp.times[k])).all()
    z1 = raw["zt"][0, 1]
    first = o[scan_of == 1]
    np.testing.assert_allclose(first[:, 2], z1[1, first[:, 3].astype(int) - counts[0]] - np.pi / 2)


def test_victoria_park_start_pose_and_gps(vp: Log) -> None:
    ref = vp.reference
    assert vp.metadata["start_pose_source"] == "gps"
    np.testing.assert_allclose(vp.start_pose[:2], ref["positions"][0])
    assert np.degrees(vp.start_pose[2]) == pytest.approx(40.8, abs=0.5)  # ezamorag tuned 35.5 deg
    assert ref["times"][0] == pytest.approx(20.967 - 21.94)
    assert (np.diff(ref["times"]) > 0).all()


def test_victoria_park_window() -> None:
    log = datasets.load_victoria_park(VICTORIA, start=10.0, stop=40.0)
    assert len(log) == 1_200
    assert log.metadata["start_time_abs"] == pytest.approx(31.94)
    ref_t = log.reference["times"]
    assert (ref_t >= 0).all() and (ref_t <= log.times[-1]).all() and len(ref_t) > 50
    assert log.metadata["start_pose_source"] == "gps"
    assert len(log.observations) > 0 and log.metadata["n_outside_window_dropped"] > 0


def test_victoria_park_needs_no_scipy(monkeypatch: pytest.MonkeyPatch) -> None:
    """The .mat files are read by the package's own level-5 reader (scipy crashes on corrupt
    files, issue 18.7), so scipy is no longer needed."""
    monkeypatch.setitem(sys.modules, "scipy.io", None)
    monkeypatch.setitem(sys.modules, "scipy", None)
    log = datasets.load_victoria_park(VICTORIA, stop=10.0)
    assert len(log) == 400


def _vp_copy(tmp_path: Path) -> tuple[Path, dict]:
    import scipy.io

    folder = tmp_path / "vp"
    folder.mkdir()
    shutil.copyfile(VICTORIA / "aa3_gpsx.mat", folder / "aa3_gpsx.mat")
    raw = scipy.io.loadmat(str(VICTORIA / "VictoriaParkSinSincronizar.mat"))
    return folder, {k: v for k, v in raw.items() if not k.startswith("__")}


def _vp_error(folder: Path, variables: dict) -> str:
    import scipy.io

    scipy.io.savemat(str(folder / "VictoriaParkSinSincronizar.mat"), variables)
    with pytest.raises(ValueError) as info:
        datasets.load_victoria_park(folder)
    return str(info.value)


def test_victoria_park_malformed(tmp_path: Path) -> None:
    folder, v = _vp_copy(tmp_path)
    name = "VictoriaParkSinSincronizar.mat"

    t = v["time"].copy()
    t[0, 49] = t[0, 48] - 1.0  # sample 50 goes back in time
    msg = _vp_error(folder, {**v, "time": t})
    assert re.search(rf"{name}: time\[50\]: expected time increasing", msg), msg

    zt = v["zt"].copy()
    zt[0, 99] = np.ones((2, 4))  # scan 100 lacks the diameter row
    msg = _vp_error(folder, {**v, "zt": zt})
    assert f"{name}: zt[100]: expected a 3 x n matrix" in msg, msg

    msg = _vp_error(folder, {**v, "u": v["u"][:, :-1]})
    assert f"{name}: u: expected shape (2, 61945)" in msg, msg

    msg = _vp_error(folder, {k: x for k, x in v.items() if k != "TLsr"})
    assert f"{name}: expected a variable 'TLsr'" in msg, msg

    (folder / "aa3_gpsx.mat").write_bytes(b"not a mat file")
    with pytest.raises(ValueError, match="aa3_gpsx.mat: expected a MATLAB .mat file"):
        datasets.load_victoria_park(folder)


# ------------------------------------------------------------------------------------------
# Freiburg
# ------------------------------------------------------------------------------------------


def test_freiburg_counts(fr: Log) -> None:
    m = fr.metadata
    assert m["source"] == "freiburg" and m["path"] == str(FREIBURG)
    assert m["n_odometry_lines"] == 331 and len(fr) == 993
    assert m["n_sensor_lines"] == 1_212
    assert m["n_nonpositive_range_dropped"] >= 1  # README: range -0.035 .. 5.23 m
    assert len(fr.observations) == 1_212 - m["n_nonpositive_range_dropped"]
    assert (fr.observations[:, 1] > 0).all()
    assert fr.landmarks.shape == (9, 2) and fr.landmark_ids.tolist() == list(range(1, 10))
    assert set(fr.observations[:, 3].astype(int)) == set(range(1, 10))
    assert fr.true_poses is None and fr.start_pose.tolist() == [0.0, 0.0, 0.0]
    np.testing.assert_allclose(fr.motion_noise, datasets.FREIBURG_MOTION_NOISE)
    np.testing.assert_allclose(fr.observation_noise, datasets.FREIBURG_OBSERVATION_NOISE)


def test_freiburg_steps(fr: Log) -> None:
    first = (FREIBURG / "sensor_data.dat").read_text().splitlines()[0].split()
    r1, t, r2 = map(float, first[1:])
    np.testing.assert_array_equal(fr.controls[:3], [[0, r1], [t, 0], [0, r2]])
    np.testing.assert_array_equal(fr.dts, 1.0)
    np.testing.assert_array_equal(fr.times, np.arange(1, 994))
    assert (fr.observations[:, 0] % 3 == 2).all()
    assert fr.motion_model == "unicycle"
    # The unicycle with midpoint integration reproduces the odometry model exactly.
    pose = _unicycle(np.zeros(3), fr.controls[:3], fr.dts[:3])[-1]
    np.testing.assert_allclose(pose, [t * np.cos(r1), t * np.sin(r1), r1 + r2], atol=1e-12)
    assert np.sum(fr.controls[:, 0]) == pytest.approx(33.1, abs=0.1)  # README: 33.1 m


def test_freiburg_measurements_match_dead_reckoning(fr: Log) -> None:
    poses = _unicycle(fr.start_pose, fr.controls, fr.dts)
    o = fr.observations[fr.observations[:, 0] < 60]  # the first 20 time steps: little drift
    lm = dict(zip(fr.landmark_ids.tolist(), fr.landmarks))
    pos = np.array([lm[int(s)] for s in o[:, 3]])
    p = poses[o[:, 0].astype(int)]
    assert np.median(np.abs(o[:, 1] - np.hypot(*(pos - p[:, :2]).T))) < 0.2
    bearing = np.arctan2(pos[:, 1] - p[:, 1], pos[:, 0] - p[:, 0]) - p[:, 2]
    assert np.median(np.abs(_wrap(o[:, 2] - bearing))) < 0.1


@pytest.mark.parametrize(
    ("name", "line", "edit", "why"),
    [
        ("sensor_data.dat", 50, lambda b: b" ".join(b.split()[:3]), "4 fields"),
        ("sensor_data.dat", 7, lambda b: b.split()[0] + b" 1 abc 0.1", "number"),
        ("sensor_data.dat", 1, lambda b: b"SENSOR 1 1.0 0.1", "ODOMETRY line before"),
        ("sensor_data.dat", 2, lambda b: b"SENSOR 42 1.0 0.1", "landmark id"),
        ("sensor_data.dat", 3, lambda b: b"ODOM 0.1 0.1 0.1", "ODOMETRY or SENSOR"),
        ("world.dat", 4, lambda b: b"4 9", "3 columns"),
        ("world.dat", 5, lambda b: b"1 3 3", "once"),
    ],
)
def test_freiburg_malformed(tmp_path: Path, name: str, line: int, edit, why: str) -> None:
    folder = _copy_folder(FREIBURG, tmp_path / "freiburg")
    _corrupt(FREIBURG / name, folder / name, line, edit)
    with pytest.raises(ValueError) as info:
        datasets.load_freiburg(folder)
    msg = str(info.value)
    assert f"{name}:{line}: expected" in msg, msg
    assert why in msg, msg


def test_numpy_only_at_import() -> None:
    import subprocess

    code = "import sys, lsoslam.datasets; print('scipy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
