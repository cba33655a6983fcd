"""TUM trajectory files."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from lsoslam import io


def _poses(n: int = 50, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(0.01, 0.1, n)) + 1.25e9
    poses = np.column_stack([rng.normal(0, 50, n), rng.normal(0, 50, n), rng.uniform(-np.pi, np.pi, n)])
    return times, poses


def test_round_trip(tmp_path: Path) -> None:
    times, poses = _poses()
    path = tmp_path / "traj.txt"
    io.write_tum(path, times, poses)
    lines = path.read_text().splitlines()
    assert lines[0].startswith("#") and len(lines) == len(times) + 1
    assert all(len(line.split()) == 8 for line in lines[1:])
    t, p = io.read_tum(path)
    np.testing.assert_array_equal(t, times)
    np.testing.assert_allclose(p[:, :2], poses[:, :2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (p[:, 2] - poses[:, 2]))), 0, atol=1e-12)
    assert (p[:, 2] >= -np.pi).all() and (p[:, 2] < np.pi).all()


def test_round_trip_without_header_and_wrapped_heading(tmp_path: Path) -> None:
    path = tmp_path / "traj.tum"
    io.write_tum(path, [0.0, 1.0], [[1, 2, 3 * np.pi / 2], [3, 4, -0.5]], header=False)
    assert not path.read_text().startswith("#")
    t, p = io.read_tum(path)
    np.testing.assert_allclose(p, [[1, 2, -np.pi / 2], [3, 4, -0.5]], atol=1e-12)


def test_quaternion_of_heading(tmp_path: Path) -> None:
    path = tmp_path / "q.txt"
    io.write_tum(path, [2.5], [[1.0, -2.0, np.pi / 2]])
    row = np.array(path.read_text().splitlines()[1].split(), dtype=float)
    np.testing.assert_allclose(row[:4], [2.5, 1.0, -2.0, 0.0])
    np.testing.assert_allclose(row[4:], [0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(row[4:]), 1.0)


def test_read_general_quaternion(tmp_path: Path) -> None:
    """Yaw of a quaternion that is not normalized and has a small roll is still the heading."""
    h = 0.7
    roll = 0.01
    qz, qw = np.sin(h / 2), np.cos(h / 2)
    qx, qy = np.sin(roll / 2) * qw, np.sin(roll / 2) * qz  # q_yaw * q_roll (roll about x)
    s = np.cos(roll / 2)
    path = tmp_path / "evo.txt"
    path.write_text(f"# evo\n\n0.0 1 2 0.5 {2 * qx} {2 * qy} {2 * qz * s} {2 * qw * s}\n")
    t, p = io.read_tum(path)
    assert t.tolist() == [0.0]
    np.testing.assert_allclose(p, [[1, 2, h]], atol=1e-4)


@pytest.mark.parametrize(
    ("times", "poses", "match"),
    [
        (np.zeros(3), np.zeros((3, 2)), r"poses: expected shape \(3, 3\)"),
        (np.zeros(3), np.zeros((4, 3)), r"poses: expected shape \(3, 3\)"),
        (np.zeros((3, 1)), np.zeros((3, 3)), r"times: expected shape"),
        (np.zeros(2), np.array([[0, 0, np.nan], [0, 0, 0]]), "poses: expected finite"),
        (["a", "b"], np.zeros((2, 3)), "times: expected a real numeric array"),
    ],
)
def test_bad_shapes_rejected(tmp_path: Path, times, poses, match: str) -> None:
    path = tmp_path / "bad.txt"
    with pytest.raises(ValueError, match=match):
        io.write_tum(path, times, poses)
    assert not path.exists()


@pytest.mark.parametrize(
    ("text", "line", "match"),
    [
        ("# h\n0 1 2 0 0 0 0 1\n0 1 2 0 0 0 1\n", 3, "expected 8 columns"),
        ("0 1 2 0 0 0 0 1\n\n1 1 x 0 0 0 0 1\n", 3, "expected a number, got 'x'"),
        ("0 1 2 0 0 0 0 0\n", 1, "non-zero quaternion"),
        ("0 1 2 0 0 0 0 1\n1 inf 2 0 0 0 0 1\n", 2, "finite"),
    ],
)
def test_read_malformed(tmp_path: Path, text: str, line: int, match: str) -> None:
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        io.read_tum(path)
    assert f"bad.txt:{line}: " in str(info.value) and match in str(info.value)


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.txt"
    io.write_tum(path, np.zeros(0), np.zeros((0, 3)))
    t, p = io.read_tum(path)
    assert t.shape == (0,) and p.shape == (0, 3)


def test_write_tum_result(tmp_path: Path) -> None:
    times, poses = _poses(20)
    log = SimpleNamespace(times=times)
    path = tmp_path / "result.txt"
    io.write_tum_result(path, log, SimpleNamespace(estimates=poses))
    t, p = io.read_tum(path)
    np.testing.assert_array_equal(t, times)
    np.testing.assert_allclose(p[:, :2], poses[:, :2])
    with pytest.raises(ValueError, match=r"result.estimates: expected shape \(20, 3\)"):
        io.write_tum_result(path, log, SimpleNamespace(estimates=poses[:-1]))


def test_write_tum_result_with_real_log_and_result(tmp_path: Path) -> None:
    import lsoslam

    log = lsoslam.Simulator(preset="paper", seed=1).run()
    res = SimpleNamespace(estimates=log.true_poses)
    io.write_tum_result(tmp_path / "sim.txt", log, res)
    t, p = io.read_tum(tmp_path / "sim.txt")
    np.testing.assert_array_equal(t, log.times)
    np.testing.assert_allclose(np.angle(np.exp(1j * (p[:, 2] - log.true_poses[:, 2]))), 0, atol=1e-12)
