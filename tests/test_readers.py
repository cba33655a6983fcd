"""The readers on what real files hold and on what they must refuse (issues 17.1, 17.4, 17
Deliver 1, 18.6, 18.7, 18.13, 18.14).

Tests that need the shared data skip when it is absent; the others build their files in
``tmp_path``.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lsoslam import datasets, metrics
from lsoslam import io as lio
from lsoslam.datasets import _mat, _text
from lsoslam.calibration import OdometryModel, apply_odometry_calibration
from _data import needs

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get("LSOSLAM_DATA", ROOT.parent / "shared" / "data"))
MRCLAM = DATA / "utias_mrclam"
VICTORIA = DATA / "victoria_park"
FREIBURG = DATA / "freiburg_slam_course"
FINDINGS = ROOT / "fuzz" / "findings"

needs_data = needs(MRCLAM)


# ------------------------------------------------------------------------------------------
# Every published robot-run loads (17.1)
# ------------------------------------------------------------------------------------------


def _robot_runs() -> list[tuple[str, int]]:
    if not MRCLAM.is_dir():
        return []
    runs = []
    for folder in sorted(MRCLAM.glob("MRCLAM_Dataset*")):
        for odo in sorted(folder.glob("Robot*_Odometry.dat")):
            runs.append((folder.name, int(odo.name[5 : odo.name.index("_")])))
    return runs


@needs_data
def test_the_robot_runs_are_found() -> None:
    runs = _robot_runs()
    assert ("MRCLAM_Dataset1", 1) in runs and all(("MRCLAM_Dataset7", r) in runs for r in range(1, 6))


@needs_data
@pytest.mark.parametrize(("dataset", "robot"), _robot_runs() or [("none", 0)])
def test_every_mrclam_robot_run_loads(dataset: str, robot: int) -> None:
    folder = MRCLAM / dataset
    log = datasets.load_mrclam(folder, robot)
    m = log.metadata
    odo = np.loadtxt(folder / f"Robot{robot}_Odometry.dat")
    repeats = int((np.diff(odo[:, 0]) == 0).sum())
    # One step per distinct odometry time; the merged rows are counted.
    assert m["merged_odometry_rows"] == repeats and len(log) == len(odo) - repeats
    if (dataset, robot) in {("MRCLAM_Dataset7", 2), ("MRCLAM_Dataset7", 3), ("MRCLAM_Dataset7", 4), ("MRCLAM_Dataset7", 5)}:
        assert repeats == {2: 4, 3: 7, 4: 7, 5: 11}[robot]  # the README's counts
    assert (log.dts > 0).all()
    # Every landmark measurement is accounted for.
    accounted = (
        m["n_observations"]
        + m["n_duplicates_dropped"]
        + m["n_outside_window_dropped"]
        + m["n_outside_field_of_view_dropped"]
        + m["n_out_of_range_dropped"]
    )
    assert accounted == m["n_landmark_measurements"]
    assert m["n_landmark_measurements"] + m["n_robot_measurements_dropped"] + m["n_unknown_barcodes_dropped"] == m["n_measurement_rows"]
    # Each observation in the step it was made in.
    k = log.observations[:, 0].astype(int)
    at = log.observation_times
    assert ((log.times[k] - log.dts[k] < at) & (at <= log.times[k])).all()
    if log.true_poses is not None:
        lo, hi = m["ground_truth_span"]
        assert m["n_true_poses_extrapolated"] == int(((log.times < lo) | (log.times > hi)).sum())


@needs_data
def test_dataset7_robot3_unknown_barcodes_are_skipped_and_counted() -> None:
    log = datasets.load_mrclam(MRCLAM / "MRCLAM_Dataset7", 3)
    assert log.metadata["n_unknown_barcodes_dropped"] == 9  # barcodes 34 and 52


# ------------------------------------------------------------------------------------------
# MRCLAM on small files: merging, time going back, attachment, refusals
# ------------------------------------------------------------------------------------------

_BARCODES = "# Subject # Barcode #\n" + "".join(f"{s} {s * 10}\n" for s in range(1, 9))
_LANDMARKS = "".join(f"{s} {s}.0 1.0 0.001 0.001\n" for s in range(6, 9))


def _mrclam(tmp_path: Path, odometry: str, measurements: str, groundtruth: str | None = None) -> Path:
    folder = tmp_path / "MRCLAM_DatasetX"
    folder.mkdir(exist_ok=True)
    (folder / "Barcodes.dat").write_text(_BARCODES)
    (folder / "Landmark_Groundtruth.dat").write_text(_LANDMARKS)
    (folder / "Robot1_Odometry.dat").write_bytes(odometry.encode() if isinstance(odometry, str) else odometry)
    (folder / "Robot1_Measurement.dat").write_bytes(measurements.encode() if isinstance(measurements, str) else measurements)
    if groundtruth is not None:
        (folder / "Robot1_Groundtruth.dat").write_text(groundtruth)
    return folder


_ODO = "# header\n100.00 0.1 0.0\n100.01 0.2 0.0\n100.01 0.3 0.1\n100.02 0.4 0.0\n100.03 0.5 0.0\n"


def test_mrclam_repeated_odometry_time_keeps_the_later_command(tmp_path: Path) -> None:
    log = datasets.load_mrclam(_mrclam(tmp_path, _ODO, "100.015 60 2.0 0.1\n"))
    assert log.metadata["merged_odometry_rows"] == 1 and len(log) == 4
    np.testing.assert_allclose(log.controls, [[0.1, 0.0], [0.3, 0.1], [0.4, 0.0], [0.5, 0.0]])
    np.testing.assert_allclose(log.dts, [0.01, 0.01, 0.01, 0.01], atol=1e-9)
    # The measurement at 100.015 s is made during step 1 (100.01, 100.02].
    assert log.observations[:, 0].tolist() == [1.0]
    assert log.observation_times[0] == pytest.approx(0.015)


def test_mrclam_odometry_time_going_back_is_refused(tmp_path: Path) -> None:
    odo = _ODO + "100.025 0.1 0.0\n"
    with pytest.raises(ValueError, match=r"Robot1_Odometry\.dat:7: expected time increasing .*got 100\.025 after 100\.03 \(line 6\)"):
        datasets.load_mrclam(_mrclam(tmp_path, odo, "100.015 60 2.0 0.1\n"))


def test_mrclam_measurement_time_going_back_is_refused(tmp_path: Path) -> None:
    meas = "100.015 60 2.0 0.1\n100.015 70 2.0 0.1\n100.012 80 2.0 0.1\n"
    with pytest.raises(ValueError, match=r"Robot1_Measurement\.dat:3: expected time not decreasing"):
        datasets.load_mrclam(_mrclam(tmp_path, _ODO, meas))


def test_mrclam_groundtruth_repeats_merged_and_going_back_refused(tmp_path: Path) -> None:
    gt = "100.0 0 0 0\n100.01 1 0 0\n100.01 2 0 0\n100.05 3 0 0\n"
    log = datasets.load_mrclam(_mrclam(tmp_path, _ODO, "100.015 60 2.0 0.1\n", gt))
    assert log.metadata["merged_ground_truth_rows"] == 1
    assert log.true_poses[0, 0] == pytest.approx(2.0)  # at 100.01: the later row
    bad = "100.0 0 0 0\n100.01 1 0 0\n100.005 2 0 0\n"
    with pytest.raises(ValueError, match=r"Robot1_Groundtruth\.dat:3: expected time increasing"):
        datasets.load_mrclam(_mrclam(tmp_path, _ODO, "100.015 60 2.0 0.1\n", bad))


def test_mrclam_measurements_outside_the_steps_are_dropped_and_counted(tmp_path: Path) -> None:
    # Steps span (100.00, 100.04] (the last step gets the median dt, 0.01 s).
    meas = "99.5 60 2.0 0.1\n100.0 70 2.0 0.1\n100.04 60 2.0 0.1\n100.5 80 2.0 0.1\n"
    log = datasets.load_mrclam(_mrclam(tmp_path, _ODO, meas))
    m = log.metadata
    assert m["n_before_first_step_dropped"] == 2 and m["n_after_last_step_dropped"] == 1
    assert log.observations[:, 0].tolist() == [3.0]  # 100.04 ends the last step


def test_mrclam_other_robots_unknown_barcodes_and_field_of_view(tmp_path: Path) -> None:
    meas = "100.015 10 2.0 0.1\n100.015 990 2.0 0.1\n100.015 60 2.0 0.7\n100.015 70 2.0 -0.1\n"
    log = datasets.load_mrclam(_mrclam(tmp_path, _ODO, meas))
    m = log.metadata
    assert m["n_robot_measurements_dropped"] == 1  # barcode 10 = subject 1, a robot
    assert m["n_unknown_barcodes_dropped"] == 1  # 990 is not in Barcodes.dat
    assert m["n_outside_field_of_view_dropped"] == 1  # 0.7 rad > 0.6 rad
    assert log.observations[:, 3].tolist() == [7.0]


@pytest.mark.parametrize(
    ("line", "why"),
    [
        ("100.015 60 0.0 0.1", "expected a range (m) in (0, 1e+06], got 0.0"),
        ("100.015 60 -1.0 0.1", "expected a range (m) in (0, 1e+06]"),
        ("100.015 60 2e6 0.1", "within +-1e+06 for range"),
        ("100.015 60 2.0 3.5", "expected a bearing (rad) in [-3.14159, 3.14159], got 3.5"),
        ("100.015 60 2.0 nan", "expected a finite number"),
        ("100.015 60 2.0 inf", "expected a finite number"),
        ("100.015 6_0 2.0 0.1", "expected a number, got '6_0' for barcode"),
        ("100.015 \u0666\u0660 2.0 0.1", "expected a number, got '\u0666\u0660' for barcode"),
        ("100.015 \uff16\uff10 2.0 0.1", "for barcode"),
        ("100.015 60.5 2.0 0.1", "expected an integer for barcode"),
        ("100.015 60 2.0 0.1 7", "expected 4 columns"),
        ("100.015 60 2.0\x0c0.1", "expected 4 columns (time barcode range bearing), got 3"),
    ],
)
def test_mrclam_malformed_measurements_refused_at_their_line(tmp_path: Path, line: str, why: str) -> None:
    meas = "# c\n100.015 70 2.0 0.1\n" + line + "\n100.02 70 2.0 0.1\n"
    with pytest.raises(ValueError) as info:
        datasets.load_mrclam(_mrclam(tmp_path, _ODO, meas.encode()))
    msg = str(info.value)
    assert re.search(r"Robot1_Measurement\.dat:3: expected", msg) and why in msg, msg
    assert "\n" not in msg


@pytest.mark.parametrize(
    ("text", "line"),
    [
        ("100.0 0.1 0.0\n100.01 2e6 0.0\n", 2),  # a speed no filter takes
        ("100.0 0.1 0.0\n2e12 0.1 0.0\n", 2),  # a time beyond 1e12 s
        ("-1e308 0 0\n1e308 0 0\n", 1),  # fuzz finding: differences overflow
        ("100.0 0.1 0.0\n3e6 0.1 0.0\n", 2),  # a gap over 1e6 s
    ],
)
def test_mrclam_odometry_values_no_filter_takes_are_refused(tmp_path: Path, text: str, line: int) -> None:
    with pytest.raises(ValueError, match=rf"Robot1_Odometry\.dat:{line}: expected"):
        datasets.load_mrclam(_mrclam(tmp_path, text, "100.005 60 2.0 0.1\n"))


def test_mrclam_groundtruth_heading_overflow_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"Robot1_Groundtruth\.dat:1: expected a finite number within \+-12\.5664 for theta"):
        datasets.load_mrclam(_mrclam(tmp_path, _ODO, "100.015 60 2.0 0.1\n", "0 0 0 1e308\n1 0 0 -1e308\n"))


# ------------------------------------------------------------------------------------------
# Text: BOM, line endings, comments (18.14)
# ------------------------------------------------------------------------------------------


def test_bom_crlf_and_odd_bytes_in_comments_keep_line_numbers(tmp_path: Path) -> None:
    odo = (
        b"\xef\xbb\xbf# a comment after a byte-order mark\r\n"
        b"# form feed \x0c and U+2028 \xe2\x80\xa8 and NEL \xc2\x85 and a lone \r in a comment\r\n"
        b"   \t\r\n"
        b"100.00 0.1 0.0\r\n100.01\t0.2\t0.0   \r\n100.02 0.3 0.0\r\n100.03 x 0.0\r\n"
    )
    with pytest.raises(ValueError, match=r"Robot1_Odometry\.dat:7: expected a number, got 'x' for v"):
        datasets.load_mrclam(_mrclam(tmp_path, odo, "100.005 60 2.0 0.1\n"))
    good = odo.replace(b" x ", b" 0.4 ")
    log = datasets.load_mrclam(_mrclam(tmp_path, good, "100.005 60 2.0 0.1\n"))
    np.testing.assert_allclose(log.controls[:, 0], [0.1, 0.2, 0.3, 0.4])


def test_a_lone_carriage_return_does_not_end_a_data_line(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"Robot1_Odometry\.dat:2: expected 3 columns \(time v omega\), got 5"):
        datasets.load_mrclam(_mrclam(tmp_path, b"100.00 0.1 0.0\n100.01 0.2 0.0\r100.02 0.3 0.0\n", "100.005 60 2.0 0.1\n"))


def _reference_table(data: bytes, c: int):
    """The definition of the format, written independently: split at b"\\n" only."""
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    rows, numbers = [], []
    parts = data.split(b"\n")
    if parts and parts[-1] == b"":
        parts.pop()
    for n, line in enumerate(parts, start=1):
        if line.endswith(b"\r"):
            line = line[:-1]
        s = line.strip(b" \t")
        if not s or s[:1] == b"#":
            continue
        f = re.split(rb"[ \t]+", s)
        if len(f) != c or not all(re.fullmatch(rb"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?", x) for x in f):
            return n
        v = [float(x) for x in f]
        if not all(abs(x) <= 1e12 for x in v):
            return n
        rows.append(v)
        numbers.append(n)
    return np.asarray(rows).reshape(-1, c), numbers


_PIECES = st.sampled_from(
    [b"1", b"-2.5", b"3e2", b".5", b"7.", b"1e", b"+-1", b"1_0", b"nan", b"\xd9\xa3", b"1e400", b"#", b" ", b"\t",
     b"\n", b"\r\n", b"\r", b"\x0c", b"\xe2\x80\xa8", b"x", b"\xef\xbb\xbf", b"2 3", b"4\t5\t6\n"]
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(pieces=st.lists(_PIECES, max_size=30), c=st.integers(1, 3))
def test_the_fast_reader_agrees_with_the_definition(tmp_path: Path, pieces: list[bytes], c: int) -> None:
    data = b"".join(pieces)
    path = tmp_path / "t.dat"
    path.write_bytes(data)
    expected = _reference_table(data, c)
    if isinstance(expected, int):
        with pytest.raises(ValueError, match=rf"^{re.escape(str(path))}:{expected}: expected"):
            _text.read_table(path, tuple("abc"[:c]))
    else:
        values, numbers = _text.read_table(path, tuple("abc"[:c]))
        np.testing.assert_array_equal(values, expected[0])
        assert numbers.tolist() == expected[1]


def test_a_large_table_takes_the_fast_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    rows = np.column_stack([np.arange(20_000) * 0.01, np.sin(np.arange(20_000)), np.cos(np.arange(20_000))])
    path = tmp_path / "big.dat"
    path.write_text("# h\n" + "".join(f"{a:.3f} \t {b:.6f} \t {c:.6f} \r\n" for a, b, c in rows))

    def slow(*args, **kwargs):
        raise AssertionError("the line-by-line reader ran on a valid file")

    monkeypatch.setattr(_text, "_slow_table", slow)
    values, numbers = _text.read_table(path, ("t", "a", "b"))
    np.testing.assert_allclose(values, np.round(rows, 6), atol=1e-6)
    assert numbers[0] == 2 and numbers[-1] == 20_001


# ------------------------------------------------------------------------------------------
# TUM (18.13, 18.14)
# ------------------------------------------------------------------------------------------


def test_read_tum_bom_comment_and_ascii_only(tmp_path: Path) -> None:
    p = tmp_path / "t.txt"
    p.write_bytes(b"\xef\xbb\xbf# timestamp tx ty tz qx qy qz qw\n0 1 2 0 0 0 0 1\n1,1,2,0,0,0,0,1\n")
    t, poses = lio.read_tum(p)
    assert t.tolist() == [0.0, 1.0] and poses.shape == (2, 3)
    p.write_text("0 1 2 0 0 0 0 1\n1 \uff11 2 0 0 0 0 1\n", encoding="utf-8")
    with pytest.raises(ValueError, match=rf"^{re.escape(str(p))}:2: expected a number, got '\uff11' for tx"):
        lio.read_tum(p)
    p.write_bytes(b"0 1 2 0 0 0 0 1\n\x00\x01\x02\x03\n")
    with pytest.raises(ValueError, match=rf"^{re.escape(str(p))}:2: expected 8 columns"):
        lio.read_tum(p)


# ------------------------------------------------------------------------------------------
# Freiburg variants (trailing blank lines, comments, CRLF, BOM)
# ------------------------------------------------------------------------------------------


@needs(FREIBURG)
@pytest.mark.parametrize(
    "variant",
    [
        lambda b: b + b"\n\n\n",
        lambda b: b"# Freiburg course log\n" + b.replace(b"\n", b"\r\n"),
        lambda b: b"\xef\xbb\xbf" + b.replace(b" ", b"\t"),
        lambda b: b.rstrip(b"\n"),
    ],
)
def test_freiburg_published_variants_load_the_same(tmp_path: Path, variant) -> None:
    base = datasets.load_freiburg(FREIBURG)
    folder = tmp_path / "fr"
    folder.mkdir()
    (folder / "sensor_data.dat").write_bytes(variant((FREIBURG / "sensor_data.dat").read_bytes()))
    (folder / "world.dat").write_bytes(variant((FREIBURG / "world.dat").read_bytes()))
    log = datasets.load_freiburg(folder)
    np.testing.assert_array_equal(log.observations, base.observations)
    np.testing.assert_array_equal(log.controls, base.controls)


@needs(FREIBURG)
def test_freiburg_refuses_non_ascii_digits(tmp_path: Path) -> None:
    folder = tmp_path / "fr"
    shutil.copytree(FREIBURG, folder)
    text = (folder / "sensor_data.dat").read_bytes().split(b"\n")
    text[1] = b"SENSOR 1 \xd9\xa3.0 0.1"
    (folder / "sensor_data.dat").write_bytes(b"\n".join(text))
    with pytest.raises(ValueError, match=r"sensor_data\.dat:2: expected a number, got '\u0663\.0' for range"):
        datasets.load_freiburg(folder)


# ------------------------------------------------------------------------------------------
# MAT files (18.7)
# ------------------------------------------------------------------------------------------


@needs(VICTORIA)
@pytest.mark.parametrize("finding", sorted(p.name for p in FINDINGS.glob("*.raw.mat")) or ["none"])
def test_victoria_park_fuzz_findings_are_one_line_value_errors(tmp_path: Path, finding: str) -> None:
    """scipy.io.loadmat crashed (SIGSEGV, SIGBUS) or hung on these; run in a child so that a
    crash fails this test instead of killing pytest."""
    folder = tmp_path / "vp"
    folder.mkdir()
    for name in ("VictoriaParkSinSincronizar.mat", "aa3_gpsx.mat"):
        shutil.copyfile(VICTORIA / name, folder / name)
    # The findings are mutated copies of either file; each is tried in both places.
    code = (
        "import sys, shutil; from lsoslam import datasets\n"
        "for target in ('VictoriaParkSinSincronizar.mat', 'aa3_gpsx.mat'):\n"
        f"    shutil.copyfile({str(FINDINGS / finding)!r}, {str(folder)!r} + '/' + target)\n"
        "    try:\n"
        f"        datasets.load_victoria_park({str(folder)!r})\n"
        "    except ValueError as exc:\n"
        "        msg = str(exc); assert target in msg and '\\n' not in msg, msg; print('refused:', msg)\n"
        f"    shutil.copyfile({str(VICTORIA)!r} + '/' + target, {str(folder)!r} + '/' + target)\n"
    )
    env = dict(os.environ, PYTHONPATH=str(Path(datasets.__file__).resolve().parents[2]))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 0, (out.returncode, out.stderr[-2000:])
    assert out.stdout.count("refused:") >= 1, out.stdout


def _small_mat() -> bytes:
    import io

    scipy_io = pytest.importorskip("scipy.io")
    zt = np.empty((1, 3), dtype=object)
    zt[0, 0] = np.array([[5.0, 6.0], [1.0, 2.0], [0.3, 0.4]])
    zt[0, 1] = np.zeros((0, 0))
    zt[0, 2] = np.array([[7.0], [1.5], [0.2]])
    buf = io.BytesIO()
    scipy_io.savemat(buf, {"time": np.arange(5.0)[None] * 0.025, "u": np.ones((2, 5)), "TLsr": np.array([[0.01, 0.03, 0.06]]), "zt": zt}, do_compression=True)
    return buf.getvalue()


def test_mat_reader_matches_scipy_on_a_small_file(tmp_path: Path) -> None:
    p = tmp_path / "s.mat"
    p.write_bytes(_small_mat())
    d = _mat.read_mat(p, {"time", "u", "TLsr", "zt"})
    np.testing.assert_array_equal(d["time"], np.arange(5.0)[None] * 0.025)
    assert d["zt"].shape == (1, 3) and d["zt"][0, 1].size == 0
    np.testing.assert_array_equal(d["zt"][0, 2], [[7.0], [1.5], [0.2]])


_SMALL = None


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits=st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255), st.sampled_from(["set", "insert", "delete", "cut"])), min_size=1, max_size=6))
def test_mat_reader_refuses_random_corruptions_with_one_line(tmp_path: Path, edits) -> None:
    global _SMALL
    if _SMALL is None:
        _SMALL = _small_mat()
    buf = bytearray(_SMALL)
    for pos, byte, op in edits:
        pos %= max(len(buf), 1)
        if op == "set" and buf:
            buf[pos] = byte
        elif op == "insert":
            buf[pos:pos] = bytes([byte])
        elif op == "delete":
            del buf[pos : pos + 1 + byte % 16]
        else:
            del buf[pos:]
    p = tmp_path / "c.mat"
    p.write_bytes(bytes(buf))
    try:
        _mat.read_mat(p, {"time", "u", "TLsr", "zt"})
    except ValueError as exc:
        assert str(exc).startswith(f"{p}: expected") and "\n" not in str(exc)


@needs(VICTORIA)
def test_mat_reader_matches_scipy_on_the_published_files() -> None:
    scipy_io = pytest.importorskip("scipy.io")
    for name, names in (
        ("VictoriaParkSinSincronizar.mat", {"time", "u", "TLsr", "zt"}),
        ("aa3_gpsx.mat", {"timeGps", "Lo_m", "La_m"}),
        ("aa3_dr.mat", {"time", "speed", "steering"}),
    ):
        mine = _mat.read_mat(VICTORIA / name, names)
        ref = scipy_io.loadmat(str(VICTORIA / name))
        for k in names:
            if mine[k].dtype == object:
                assert mine[k].shape == ref[k].shape
                for a, b in zip(mine[k].ravel(), ref[k].ravel()):
                    assert np.asarray(a).size == np.asarray(b).size and (a.size == 0 or np.array_equal(a, b))
            else:
                np.testing.assert_array_equal(mine[k], ref[k].astype(float))


def _vp_with(tmp_path: Path, **changes) -> Path:
    scipy_io = pytest.importorskip("scipy.io")
    folder = tmp_path / "vp"
    folder.mkdir(exist_ok=True)
    shutil.copyfile(VICTORIA / "aa3_gpsx.mat", folder / "aa3_gpsx.mat")
    raw = scipy_io.loadmat(str(VICTORIA / "VictoriaParkSinSincronizar.mat"))
    v = {k: x for k, x in raw.items() if not k.startswith("__")}
    v.update(changes)
    scipy_io.savemat(str(folder / "VictoriaParkSinSincronizar.mat"), v)
    return folder


@needs(VICTORIA)
def test_victoria_park_refuses_what_no_filter_takes(tmp_path: Path) -> None:
    import scipy.io

    raw = scipy.io.loadmat(str(VICTORIA / "VictoriaParkSinSincronizar.mat"))
    cases = []
    for row, value, why in ((0, 0.0, "ranges in (0, 1e6] m"), (1, -0.2, "bearings in [0, pi]"), (2, -1.0, "diameters")):
        zt = raw["zt"].copy()
        z = zt[0, 9].copy()
        z[row, 0] = value
        zt[0, 9] = z
        cases.append(({"zt": zt}, f"zt[10]: expected {why}"))
    u = raw["u"].copy()
    u[1, 4] = 1.4
    cases.append(({"u": u}, "u[2,5]: expected a steering angle (rad) within +-1.31"))
    for changes, why in cases:
        folder = _vp_with(tmp_path, **changes)
        with pytest.raises(ValueError) as info:
            datasets.load_victoria_park(folder)
        assert f"VictoriaParkSinSincronizar.mat: {why}" in str(info.value), str(info.value)


@needs(VICTORIA)
def test_victoria_park_controls_from_the_original_dr_file_or_transposed(tmp_path: Path) -> None:
    """The published variants: the derived file without time/u beside the original
    aa3_dr.mat (time in ms), and u saved N x 2; both give the same log."""
    scipy_io = pytest.importorskip("scipy.io")
    base = datasets.load_victoria_park(VICTORIA, stop=30.0)
    raw = scipy_io.loadmat(str(VICTORIA / "VictoriaParkSinSincronizar.mat"))
    folder = tmp_path / "dr"
    folder.mkdir()
    for name in ("aa3_gpsx.mat", "aa3_dr.mat"):
        shutil.copyfile(VICTORIA / name, folder / name)
    scipy_io.savemat(str(folder / "VictoriaParkSinSincronizar.mat"), {"TLsr": raw["TLsr"], "zt": raw["zt"]})
    log = datasets.load_victoria_park(folder, stop=30.0)
    assert log.metadata["controls_source"] == "aa3_dr.mat"
    np.testing.assert_allclose(log.controls, base.controls)
    np.testing.assert_allclose(log.times, base.times, atol=1e-9)
    np.testing.assert_array_equal(log.observations, base.observations)
    folder = _vp_with(tmp_path, u=raw["u"].T)
    np.testing.assert_array_equal(datasets.load_victoria_park(folder, stop=30.0).controls, base.controls)


def test_many_comment_lines_and_a_lone_cr_in_a_comment(tmp_path: Path) -> None:
    """Past 10,000 comment lines, or with a lone \\r in a comment, the byte check looks each
    odd byte up to its line; the result is the same."""
    body = "".join(f"# note {i} \u00e9\n{i}.5 {i} -{i}e-3\n" for i in range(12_000))
    path = tmp_path / "c.dat"
    path.write_text(body, encoding="utf-8")
    values, numbers = _text.read_table(path, ("a", "b", "c"))
    assert values.shape == (12_000, 3) and numbers[0] == 2 and numbers[-1] == 24_000
    assert values[-1].tolist() == [11_999.5, 11_999.0, -11.999]
    path.write_bytes(b"# a lone \r here\n1 2 3\n")
    values, numbers = _text.read_table(path, ("a", "b", "c"))
    assert values.tolist() == [[1.0, 2.0, 3.0]] and numbers.tolist() == [2]
    path.write_text(body.replace("11999.5", "11999.5\u00e9"), encoding="utf-8")
    with pytest.raises(ValueError, match=rf"^{re.escape(str(path))}:24000: expected a number, got '11999.5\u00e9' for a"):
        _text.read_table(path, ("a", "b", "c"))


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=st.lists(st.floats(-1e12, 1e12, allow_nan=False), min_size=1, max_size=200))
def test_the_fast_reader_parses_numbers_exactly_as_python(tmp_path: Path, values: list[float]) -> None:
    path = tmp_path / "f.dat"
    text = "".join(f"{v!r} {v:.6e} {v:.17g}\n" for v in values)
    path.write_text(text)
    got, _ = _text.read_table(path, ("a", "b", "c"))
    want = [[float(x) for x in line.split()] for line in text.splitlines()]
    np.testing.assert_array_equal(got, want)
    assert (np.signbit(got) == np.signbit(np.asarray(want))).all()


def test_mrclam_truth_that_ends_early_is_marked_and_not_scored(tmp_path: Path) -> None:
    # Vicon stops after 100.015 s: the later steps have no reference, and the metrics score
    # only the steps inside the recording.
    gt = "100.00 0.0 0.0 0.0\n100.015 0.003 0.0 0.0\n"
    log = datasets.load_mrclam(_mrclam(tmp_path, _ODO, "100.015 60 2.0 0.1\n", gt))
    assert log.truth_valid.tolist() == [True, False, False, False]
    assert metrics.coverage(log)["coverage"] == pytest.approx(0.25)


def test_mrclam_platform_odometry_is_the_recorded_commands_corrected(tmp_path: Path) -> None:
    odo = "".join(f"{100 + 0.01 * k:.2f} {0.1 + 0.01 * k:.3f} {0.2 - 0.02 * k:.3f}\n" for k in range(60))
    folder = _mrclam(tmp_path, odo, "100.015 60 2.0 0.1\n")
    recorded = datasets.load_mrclam(folder)
    platform = datasets.load_mrclam(folder, odometry="platform")
    expected = apply_odometry_calibration(recorded, datasets.MRCLAM_ODOMETRY).controls
    np.testing.assert_array_equal(platform.controls, expected)
    # The commands are followed MRCLAM_ODOMETRY.lag s late and scaled: not the file's numbers.
    lag_steps = round(datasets.MRCLAM_ODOMETRY.lag / 0.01)
    np.testing.assert_allclose(platform.controls[lag_steps + 1:, 0], 0.91 * recorded.controls[1:-lag_steps, 0], atol=1e-9)
    assert recorded.metadata["odometry"] == "recorded"
    assert "Dataset 7" in platform.metadata["odometry"]
    own = datasets.load_mrclam(folder, odometry=OdometryModel(1.0, 0.5, 0.0))
    np.testing.assert_allclose(own.controls, np.asarray(recorded.controls) * [1.0, 0.5], atol=1e-12)
    with pytest.raises(ValueError, match="odometry: expected 'recorded', 'platform' or an lsoslam.calibration.OdometryModel, got 'vicon'"):
        datasets.load_mrclam(folder, odometry="vicon")
