"""The mine scenario (issue 21): a room-and-pillar layout, landmarks on its walls, walls that
block the sensor, and a route that explores the galleries and comes back."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import lsoslam
from lsoslam import scenarios
from lsoslam.scenarios import Scenario, line_of_sight, mine


def _wall_distance(points: np.ndarray, walls: np.ndarray) -> np.ndarray:
    a, b = walls[None, :, 0], walls[None, :, 1]
    ab = b - a
    t = np.clip(((points[:, None] - a) * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
    return np.linalg.norm(points[:, None] - (a + t[..., None] * ab), axis=-1).min(axis=1)


def _inside_pillar(points: np.ndarray, layout: dict) -> np.ndarray:
    px, py = layout["pillar_size"]
    w = layout["gallery_width"]
    out = np.zeros(len(points), dtype=bool)
    for i in range(layout["columns"]):
        for j in range(layout["rows"]):
            x0, y0 = i * (px + w) + w / 2, j * (py + w) + w / 2
            out |= (points[:, 0] > x0) & (points[:, 0] < x0 + px) & (points[:, 1] > y0) & (points[:, 1] < y0 + py)
    return out


def test_the_layout_gives_pillars_galleries_and_landmarks_on_the_walls():
    sc = mine()
    layout = sc.parameters["layout"]
    assert sc.walls.shape == (4 * layout["columns"] * layout["rows"] + 4, 2, 2)
    # Every landmark sits landmark_offset in front of a wall, in a gallery, never in a pillar.
    np.testing.assert_allclose(_wall_distance(sc.landmarks, sc.walls), layout["landmark_offset"], atol=1e-9)
    assert not _inside_pillar(sc.landmarks, layout).any()
    # Sparse: consecutive landmarks on a wall are landmark_spacing apart, so about one per 8 m
    # of the ~230 m of outer wall and the 6 x 64 m of pillar faces.
    assert 50 <= len(sc.landmarks) <= 110
    # The route runs on the galleries' centre lines and ends where it started.
    pitch = layout["pillar_size"][0] + layout["gallery_width"]
    on_line = np.isclose(np.mod(sc.waypoints, pitch), 0.0) | np.isclose(np.mod(sc.waypoints, pitch), pitch)
    assert on_line.any(axis=1).all()
    np.testing.assert_allclose(sc.waypoints[-1], sc.start_pose[:2])
    steps = np.linalg.norm(np.diff(np.vstack([sc.start_pose[:2], sc.waypoints]), axis=0), axis=1)
    assert steps.max() <= layout["waypoint_spacing"] + 1e-9
    assert 200 <= steps.sum() <= 300  # a route of a few hundred metres


def test_the_seed_moves_the_landmarks_only_and_is_reproducible():
    a, b, c = mine(seed=3), mine(seed=3), mine(seed=4)
    np.testing.assert_array_equal(a.landmarks, b.landmarks)
    np.testing.assert_array_equal(a.walls, c.walls)
    np.testing.assert_array_equal(a.waypoints, c.waypoints)
    assert a.landmarks.shape != c.landmarks.shape or not np.array_equal(a.landmarks, c.landmarks)
    # The placement's uniform stream is SplitMix64, whose first output for seed 0 is known.
    assert scenarios._SplitMix64(0).next() == 0xE220A8397B1DCDAF


def test_line_of_sight_is_blocked_by_a_crossing_wall_only():
    walls = np.array([[[0.0, -1.0], [0.0, 1.0]]])
    sensors = np.array([[-1.0, 0.0], [-1.0, 0.0], [-1.0, 2.0], [-1.0, 0.0], [0.0, -2.0]])
    targets = np.array([[1.0, 0.0], [-0.5, 0.0], [1.0, 2.0], [0.0, 0.5], [0.0, 2.0]])
    # Crossing; short of the wall; passing above it; ending on it; along it (collinear).
    assert line_of_sight(sensors, targets, walls).tolist() == [False, True, True, True, True]
    assert line_of_sight(sensors, targets, np.zeros((0, 2, 2))).all()
    with pytest.raises(ValueError, match=r"targets: expected shape \(5, 2\)"):
        line_of_sight(sensors, targets[:2], walls)


@pytest.fixture(scope="module")
def log() -> lsoslam.Log:
    return lsoslam.Simulator(preset="mine", seed=1).run()


def test_the_mine_preset_sees_only_what_is_in_sight(log):
    sc = mine()
    obs = log.observations
    assert log.metadata["preset"] == "mine" and log.metadata["scenario"] == sc.name
    np.testing.assert_array_equal(np.asarray(log.metadata["walls"]), sc.walls)
    sensors = log.true_poses[obs[:, 0].astype(int), :2]
    seen = sc.landmarks[obs[:, 3].astype(int)]
    assert line_of_sight(sensors, seen, sc.walls).all()
    assert log.metadata["n_occluded_dropped"] > 0.1 * len(obs)  # the pillars hide a good share
    assert np.linalg.norm(seen - sensors, axis=1).max() < log.max_range == 10.0  # true ranges
    # Without the walls the same run sees more of the same landmarks.
    open_sc = Scenario(sc.landmarks, sc.waypoints, sc.start_pose, name="no walls")
    open_log = lsoslam.Simulator(preset="mine", seed=1, scenario=open_sc).run()
    assert len(open_log.observations) == len(obs) + log.metadata["n_occluded_dropped"]


def test_the_robot_keeps_to_the_galleries_and_returns(log):
    sc = mine()
    assert _wall_distance(log.true_poses[:, :2], sc.walls).min() > 1.0  # galleries are 4 m wide
    assert np.linalg.norm(log.true_poses[-1, :2] - sc.start_pose[:2]) <= 1.0
    assert pickle.loads(pickle.dumps(log)).metadata["walls"] == log.metadata["walls"]


def test_dust_misses_and_clutter_are_kept_apart_from_walls():
    dusty = lsoslam.Simulator(preset="mine", seed=1, detection_probability=0.8, clutter_rate=0.5).run()
    ids = dusty.observations[:, 3]
    n_landmarks = len(mine().landmarks)
    assert (ids >= n_landmarks).sum() > 100  # clutter (dust in the air) is not occluded
    assert np.all(ids[ids < n_landmarks] >= 0)


def test_filters_run_on_the_mine_and_the_seed_gives_the_same_bits(log):
    a = lsoslam.FastSlam2(20, seed=2).run(log)
    b = lsoslam.FastSlam2(20, seed=2).run(log)
    np.testing.assert_array_equal(a.estimates, b.estimates)
    err = lsoslam.metrics.evaluate(log, a)["mean_localization_error"]
    dead = np.linalg.norm(log.dead_reckoning()[:, :2] - log.true_poses[:, :2], axis=1).mean()
    assert err < dead


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"route": [[0, 0], [1, 1]]}, r"route'\]\[1\]: expected an intersection on the same gallery"),
        ({"route": [[0, 0], [9, 0]]}, r"route'\]\[1\]: expected lines 0\.\.3 and 0\.\.2"),
        ({"route": [[0, 0]]}, "at least 2 intersections"),
        ({"gallery_width": -1.0}, "positive finite pillar_size and gallery_width"),
        ({"landmark_spacing": [5.0, 1.0]}, "0 < low <= high"),
        ({"landmark_offset": 3.0}, r"landmark_offset'\]: expected a distance in \(0, 2\) m"),
    ],
)
def test_a_bad_layout_is_refused_with_what_was_expected(change, match):
    layout = {**mine().parameters["layout"], **change}
    with pytest.raises(ValueError, match=match):
        mine(layout=layout)


def test_a_scenario_that_is_not_one_is_refused():
    with pytest.raises(ValueError, match="scenario: expected an lsoslam.scenarios.Scenario, got dict"):
        lsoslam.Simulator(scenario={"landmarks": []})
    with pytest.raises(ValueError, match=r"Scenario.walls: expected shape \(N, 2, 2\), got \(3, 4\)"):
        Scenario(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(3), walls=np.zeros((3, 4)))


def test_plot_run_draws_the_walls(log):
    import matplotlib

    matplotlib.use("Agg")
    from lsoslam.viz import plot

    ax = plot.offscreen_axes()
    plot.plot_run(log, ax=ax, confidence=None)
    walls = [line for line in ax.get_lines() if line.get_label() == "walls"]
    assert len(walls) == 1 and sum(1 for line in ax.get_lines() if line.get_color() == "0.55") == len(mine().walls)


def test_compare_on_the_mine_prints_no_paper_numbers():
    from lsoslam.studies.experiments import run_experiment

    result = run_experiment(particles=(20,), runs=2, algorithms=("fastslam2",), preset="mine", progress=False, references=())
    assert not result.published
    row = result.table2()[0]
    assert row["paper_mean_localization_error"] is None and row["mean_localization_error"] > 0
    paper = run_experiment(particles=(20,), runs=1, algorithms=("fastslam2",), preset="paper", progress=False, references=())
    assert paper.table2()[0]["paper_mean_localization_error"] == lsoslam.studies.paper.TABLE2[20]["fastslam2"][0]
