"""Log.window and lsoslam.anchored.run: a filter restarted from the batch smoother's solution
of the data so far, at fixed intervals, is still a causal estimator."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest

import lsoslam
from lsoslam import anchored, datasets, metrics

DATA = Path(os.environ.get("LSOSLAM_DATA", Path(__file__).resolve().parents[2] / "shared" / "data"))


@pytest.fixture(scope="module")
def log():
    return lsoslam.Simulator(preset="paper", seed=3).run()


def test_a_window_holds_the_steps_of_the_log(log):
    a, b = 1000, 3000
    w = log.window(a, b)
    assert len(w) == b - a and w.metadata["window"] == [a, b]
    np.testing.assert_array_equal(w.controls, log.controls[a:b])
    np.testing.assert_array_equal(w.times, log.times[a:b])
    np.testing.assert_array_equal(w.true_poses, log.true_poses[a:b])
    for j in (0, 7, 8, 1999):
        np.testing.assert_array_equal(w.observations_at(j), log.observations_at(a + j))
    assert len(w.observations) == int(((log.observations[:, 0] >= a) & (log.observations[:, 0] < b)).sum())
    np.testing.assert_array_equal(w.start_pose, log.true_poses[a - 1])
    np.testing.assert_array_equal(log.window(a, b, start_pose=[1.0, 2.0, 0.5]).start_pose, [1.0, 2.0, 0.5])
    np.testing.assert_array_equal(log.window(0, b).start_pose, log.start_pose)
    # Without ground truth the start is where dead reckoning is before the window.
    blind = dataclasses.replace(log, true_poses=None, true_controls=None)
    np.testing.assert_array_equal(blind.window(a, b).start_pose, blind.dead_reckoning()[a - 1])


def test_a_filter_on_a_leading_window_gives_the_first_steps_of_its_run(log):
    slam = lsoslam.FastSlam2(20, seed=5)
    whole = slam.run(log)
    part = slam.run(log.window(0, 2500))
    np.testing.assert_array_equal(part.estimates, whole.estimates[:2500])


def test_a_window_keeps_observation_times():
    folder = DATA / "utias_mrclam" / "MRCLAM_Dataset7"
    assert folder.is_dir(), f"MRCLAM Dataset 7 not found at {folder} (set LSOSLAM_DATA)"
    log = datasets.load_mrclam(folder, robot=2, duration=60)
    a, b = 1000, 3000
    w = log.window(a, b)
    rows = (log.observations[:, 0] >= a) & (log.observations[:, 0] < b)
    np.testing.assert_array_equal(w.observation_times, log.observation_times[rows])
    np.testing.assert_array_equal(w.observation_lags(), log.observation_lags()[rows])
    np.testing.assert_array_equal(w.truth_valid, log.truth_valid[a:b])


@pytest.mark.parametrize("args, match", [
    ((5, 5), "0 <= start < stop"), ((-1, 10), "0 <= start < stop"), ((0, 10**9), "0 <= start < stop"),
    ((1.0, 10), "start: expected an integer"), ((0, True), "stop: expected an integer"),
])
def test_a_bad_window_is_refused(log, args, match):
    with pytest.raises(ValueError, match=match):
        log.window(*args)


@pytest.mark.parametrize("cls", [lsoslam.FastSlam2, lsoslam.FastSlam1])
def test_one_segment_is_the_filter_itself(log, cls):
    slam = cls(30, seed=2)
    res = anchored.run(slam, log, every=1e6)
    plain = slam.run(log)
    for name in ("estimates", "covariances", "neff", "neff_steps", "landmarks", "landmark_ids"):
        np.testing.assert_array_equal(getattr(res, name), getattr(plain, name))
    assert res.algorithm == f"anchored-{plain.algorithm}" and res.stats["anchors"] == []
    segments = anchored.run(slam, log, every=60.0)
    assert len(segments.stats["anchors"]) == 3 and len(segments) == len(log)
    assert not np.array_equal(segments.estimates, plain.estimates)


def test_the_estimates_up_to_a_step_use_no_later_data(log):
    slam = lsoslam.FastSlam2(20, seed=1)
    whole = anchored.run(slam, log, every=20.0)
    assert len(whole.stats["anchors"]) == 10
    k = 3210  # inside the fifth segment, after four anchors
    early = anchored.run(slam, log.window(0, k), every=20.0)
    np.testing.assert_array_equal(early.estimates, whole.estimates[:k])
    assert len(early.stats["anchors"]) == 4


def test_the_run_is_reproducible_on_any_thread_count_and_leaves_the_filter_alone(log):
    slam = lsoslam.FastSlam2(40, seed=7, n_threads=1)
    slam.reset(log)
    before = slam.estimate.copy()
    one = anchored.run(slam, log, every=40.0)
    np.testing.assert_array_equal(slam.estimate, before)
    two = anchored.run(lsoslam.FastSlam2(40, seed=7, n_threads=2), log, every=40.0)
    np.testing.assert_array_equal(one.estimates, two.estimates)
    steps = one.neff_steps
    assert steps.min() >= 0 and steps.max() < len(log) and (np.diff(steps) >= 0).all()
    assert [a["step"] for a in one.stats["anchors"]] == sorted(a["step"] for a in one.stats["anchors"])


def test_anchoring_undoes_a_map_the_particles_have_agreed_on(log):
    # Seed 3 of the paper preset is FastSLAM 2.0's worst of the first runs at 100 particles.
    slam = lsoslam.FastSlam2(100, seed=3)
    plain = metrics.evaluate(log, slam.run(log))["mean_localization_error"]
    fixed = metrics.evaluate(log, anchored.run(slam, log, every=20.0))["mean_localization_error"]
    assert plain > 5.0 and fixed < 0.6 * plain


def test_bad_arguments_are_refused(log):
    slam = lsoslam.FastSlam2(10, seed=1)
    for kwargs, match in (({"every": 0.0}, "every: expected"), ({"every": float("nan")}, "every: expected"),
                          ({"landmark_variance": -1.0}, "landmark_variance: expected"),
                          ({"max_iterations": 0}, "max_iterations: expected")):
        with pytest.raises(ValueError, match=match):
            anchored.run(slam, log, **kwargs)
    with pytest.raises(ValueError, match="FastSlam2 or FastSlam1"):
        anchored.run(lsoslam.EkfSlam(), log)
    with pytest.raises(ValueError, match="data_association='known'"):
        anchored.run(lsoslam.FastSlam2(10, data_association="ml"), log)
    given = lsoslam.FastSlam2(10, landmark_map=(log.landmark_ids, log.landmarks))
    with pytest.raises(ValueError, match="without a landmark_map"):
        anchored.run(given, log)
    with pytest.raises(ValueError, match="log: expected"):
        anchored.run(slam, "log")


def test_lsoslam_dataset_runs_the_anchored_filter(capsys):
    from lsoslam import cli

    folder = DATA / "utias_mrclam" / "MRCLAM_Dataset7"
    assert folder.is_dir(), f"MRCLAM Dataset 7 not found at {folder} (set LSOSLAM_DATA)"
    assert cli.main(["dataset", "mrclam", str(folder), "--robot", "1", "--duration", "150", "--odometry", "platform",
                     "--anchor-every", "60", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "re-anchored by the smoother every 60 s" in out
    printed = float(next(line for line in out.splitlines() if line.split()[:1] == ["ape_mean"]).split()[1])
    log = datasets.load_mrclam(folder, robot=1, duration=150, odometry="platform")
    direct = metrics.ape(log, anchored.run(lsoslam.FastSlam2(100, seed=1), log, every=60.0))["mean"]
    assert printed == pytest.approx(direct, abs=5e-4)


@pytest.mark.parametrize("extra, match", [
    (["--anchor-every", "0"], "expected a duration > 0"),
    (["--anchor-every", "60", "--association", "ml"], "without --association ml"),
    (["--anchor-every", "60", "--localisation"], "without --association ml, --localisation"),
    (["--anchor-every", "60", "--algorithm", "ekf-slam"], "and ekf-slam"),
])
def test_lsoslam_dataset_refuses_anchoring_where_it_cannot_apply(extra, match, capsys):
    from lsoslam import cli

    folder = DATA / "utias_mrclam" / "MRCLAM_Dataset7"
    code = cli.main(["dataset", "mrclam", str(folder), "--robot", "1", "--duration", "30", "--quiet", *extra])
    assert code != 0
    assert match in capsys.readouterr().err
