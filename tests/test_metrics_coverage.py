"""Errors only where a reference exists (issue 17 item 2): Log.truth_valid and the metrics'
coverage."""

import dataclasses

import numpy as np
import pytest

import lsoslam
from lsoslam import metrics
from lsoslam.studies.dataset_runs import format_rows, run_dataset


@pytest.fixture(scope="module")
def padded(short_log):
    """short_log (1000 steps) whose truth after step 500 is held at step 499's pose, as a
    reader pads a ground truth that ended early: (masked log, unmasked log, result)."""
    t = len(short_log)
    half = t // 2
    poses = np.array(short_log.true_poses)
    poses[half:] = poses[half - 1]
    valid = np.arange(t) < half
    masked = dataclasses.replace(short_log, true_poses=poses, truth_valid=valid)
    unmasked = dataclasses.replace(short_log, true_poses=poses)
    res = lsoslam.FastSlam2(20, seed=4).run(short_log)
    return masked, unmasked, res


def test_masked_ape_is_the_ape_of_the_first_half_and_reports_coverage(padded):
    masked, unmasked, res = padded
    half = len(masked) // 2
    by_hand = np.hypot(*(res.estimates[:half, :2] - masked.true_poses[:half, :2]).T)
    got = metrics.ape(masked, res)
    assert got["rmse"] == pytest.approx(np.sqrt(np.mean(by_hand**2)), rel=1e-12)
    assert got["mean"] == pytest.approx(by_hand.mean(), rel=1e-12)
    assert got["max"] == pytest.approx(by_hand.max(), rel=1e-12)
    assert got["coverage"] == 0.5
    assert got["coverage_time"] == pytest.approx(masked.dts[:half].sum() / masked.dts.sum())
    full = metrics.ape(unmasked, res)
    assert full["coverage"] == 1.0
    assert abs(full["rmse"] - got["rmse"]) > 1e-3


def test_position_errors_and_nees_are_nan_without_a_reference(padded):
    masked, _, res = padded
    half = len(masked) // 2
    err = metrics.position_errors(masked, res)
    assert err.shape == (len(masked),)
    assert np.isfinite(err[:half]).all() and np.isnan(err[half:]).all()
    nees = metrics.pose_nees(masked, res)
    assert np.isnan(nees[half:]).all() and np.isfinite(nees[:half]).any()
    ref = metrics.reference_poses(masked)
    assert np.isnan(ref[half:]).all() and np.array_equal(ref[:half], masked.true_poses[:half])


def test_evaluate_scores_only_the_steps_with_a_reference(padded):
    masked, unmasked, res = padded
    half = len(masked) // 2
    first = dataclasses.replace(masked, truth_valid=None)  # the same poses, all claimed valid
    m, u = metrics.evaluate(masked, res), metrics.evaluate(unmasked, res)
    by_hand = np.hypot(*(res.estimates[:half, :2] - masked.true_poses[:half, :2]).T)
    assert m["mean_localization_error"] == pytest.approx(by_hand.mean(), rel=1e-12)
    assert m["max_localization_error"] == pytest.approx(by_hand.max(), rel=1e-12)
    assert m["final_localization_error"] == pytest.approx(by_hand[-1], rel=1e-12)
    assert m["rmse_x"] == pytest.approx(np.sqrt(np.mean((res.estimates[:half, 0] - masked.true_poses[:half, 0]) ** 2)))
    assert (m["coverage"], u["coverage"], metrics.evaluate(first, res)["coverage"]) == (0.5, 1.0, 1.0)
    assert m["mean_localization_error"] != pytest.approx(u["mean_localization_error"], rel=1e-3)
    nees = metrics.pose_nees(unmasked, res)[:half]
    assert m["nees_mean"] == pytest.approx(np.nanmean(nees), rel=1e-12)


def test_aligned_ape_fits_only_the_steps_with_a_reference(padded):
    masked, _, res = padded
    half = len(masked) // 2
    rot, t = metrics.rigid_alignment(res.estimates[:half, :2], masked.true_poses[:half, :2])
    by_hand = np.hypot(*((res.estimates[:half, :2] @ rot.T + t) - masked.true_poses[:half, :2]).T)
    got = metrics.aligned_ape(masked, res)
    assert got["rmse"] == pytest.approx(np.sqrt(np.mean(by_hand**2)), rel=1e-9)
    assert got["coverage"] == 0.5
    assert got["rmse"] <= metrics.ape(masked, res)["rmse"] + 1e-12  # the alignment minimises it


def test_a_rotated_estimate_has_zero_aligned_error(short_log):
    res = lsoslam.FastSlam2(5, seed=1).run(short_log)
    c, s = np.cos(0.3), np.sin(0.3)
    xy = short_log.true_poses[:, :2] @ np.array([[c, -s], [s, c]]).T + [2.0, -1.0]
    fake = dataclasses.replace(res, estimates=np.column_stack([xy, short_log.true_poses[:, 2]]))
    got = metrics.aligned_ape(short_log, fake)
    assert got["max"] < 1e-9 and got["rotation"] == pytest.approx(-0.3, abs=1e-12)


def test_no_step_with_a_reference_is_a_clear_error(padded):
    masked, _, res = padded
    none = dataclasses.replace(masked, truth_valid=np.zeros(len(masked), dtype=bool))
    for f in (metrics.ape, metrics.evaluate, metrics.position_errors, metrics.pose_nees, metrics.aligned_ape):
        with pytest.raises(ValueError, match=r"^log\.true_poses: expected at least one step with a pose reference"):
            f(none, res)
    with pytest.raises(ValueError, match="at least one step"):
        metrics.coverage(none)


def test_an_empty_log_is_a_clear_error_for_the_metrics(short_log):
    empty = dataclasses.replace(short_log, times=np.zeros(0), dts=np.zeros(0), true_poses=np.zeros((0, 3)),
                                controls=np.zeros((0, 2)), true_controls=np.zeros((0, 2)), observations=np.zeros((0, 4)),
                                observation_times=None)
    res = lsoslam.FastSlam2(5).run(empty)
    with pytest.raises(ValueError, match="the log has no steps"):
        metrics.evaluate(empty, res)
    with pytest.raises(ValueError, match="the log has no steps"):
        metrics.ape(empty, res)


@pytest.mark.parametrize("bad", [np.ones(999, dtype=bool), np.ones(1000), [1, 0] * 500, np.ones((1000, 1), dtype=bool)])
def test_log_refuses_a_mask_that_is_not_boolean_per_step(short_log, bad):
    with pytest.raises(ValueError, match=r"^Log\.truth_valid: expected a boolean array of shape \(1000,\)"):
        dataclasses.replace(short_log, truth_valid=bad)


def test_the_mask_is_read_only_and_dropped_without_true_poses(padded):
    masked, _, _ = padded
    with pytest.raises(ValueError):
        masked.truth_valid[0] = False
    assert dataclasses.replace(masked, true_poses=None, true_controls=None).truth_valid is None


def test_dataset_rows_carry_the_coverage(padded):
    masked, _, res = padded
    rows = run_dataset(masked, "fastslam2", 5, seeds=1)
    assert rows[0]["ape_coverage"] == 0.5
    assert rows[0]["ape_rmse"] == metrics.ape(masked, rows[0]["result"])["rmse"]
    assert "ape_coverage" in format_rows(rows)


def test_reference_errors_stay_inside_the_run_and_report_their_span(short_log):
    res = lsoslam.FastSlam2(5, seed=1).run(short_log)
    t = short_log.times
    # A reference that starts half-way and runs past the end of the log.
    ref_t = np.linspace(t[len(t) // 2], t[-1] + 100.0, 50)
    ref_xy = np.column_stack([np.interp(ref_t, t, short_log.true_poses[:, 0]), np.interp(ref_t, t, short_log.true_poses[:, 1])])
    log = dataclasses.replace(short_log, reference={"name": "gps", "times": ref_t, "positions": ref_xy})
    inside = ref_t <= t[-1]
    assert metrics.reference_errors(log, res).shape == (int(inside.sum()),)
    m = metrics.evaluate(log, res)
    assert m["reference_coverage"] == pytest.approx(np.mean(t >= ref_t[0]))


def test_plot_run_draws_the_truth_only_where_it_is_a_reference(padded):
    pytest.importorskip("matplotlib")
    from lsoslam.viz import plot

    masked, _, res = padded
    half = len(masked) // 2
    ax = plot.plot_run(masked, res)
    truth = next(l for l in ax.get_lines() if l.get_label() == "true trajectory")
    x = np.asarray(truth.get_xdata(), dtype=float)
    assert np.isfinite(x[:half]).all() and np.isnan(x[half:]).all()
