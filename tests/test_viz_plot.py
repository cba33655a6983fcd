"""lsoslam.viz.plot: the ellipse geometry, and that each figure draws what it says."""

import numpy as np
import pytest

import lsoslam
from lsoslam.viz import plot
from _ref import truncate_log


def test_ellipse_scale_is_the_chi_square_2_quantile():
    # chi2.ppf(0.95, 2) = 5.991464547107979 (tables); the scale is its square root.
    assert plot.ellipse_scale(0.95) == pytest.approx(np.sqrt(5.991464547107979), rel=1e-12)
    assert plot.ellipse_scale(0.3935) == pytest.approx(1.0, abs=1e-3)  # 1-sigma in 2-D
    with pytest.raises(ValueError, match="confidence"):
        plot.ellipse_scale(1.0)


def test_ellipse_points_lie_on_the_confidence_contour():
    rng = np.random.default_rng(4)
    a = rng.normal(size=(2, 2))
    cov = a @ a.T + 0.1 * np.eye(2)
    mean = np.array([3.0, -7.0])
    pts = plot.covariance_ellipse(mean, cov, 0.95, points=50)
    assert pts.shape == (51, 2)
    d = pts - mean
    q = np.einsum("ij,jk,ik->i", d, np.linalg.inv(cov), d)
    np.testing.assert_allclose(q, 5.991464547107979, rtol=1e-9)
    np.testing.assert_allclose(pts[0], pts[-1])


@pytest.fixture(autouse=True)
def _own_figures():
    # Without ``ax`` the functions draw on pyplot's current Axes: each test starts clean.
    import matplotlib.pyplot as plt

    plt.close("all")
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def short(paper_log):
    log = truncate_log(paper_log, 1500)
    return log, lsoslam.FastSlam2(30, seed=1).run(log)


def test_plot_run_draws_truth_estimate_map_and_ellipses(short, tmp_path):
    log, res = short
    ax = plot.plot_run(log, res, dead_reckoning=True)
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels[:2] == ["true trajectory", "true landmarks"]
    assert "dead reckoning trajectory" in labels and "FastSLAM 2.0 trajectory" in labels and "FastSLAM 2.0 map" in labels
    # One ellipse per mapped landmark, on top of the labelled lines.
    unlabelled = [line for line in ax.get_lines() if line.get_label().startswith("_")]
    assert len(unlabelled) == len(res.landmarks)
    est = next(line for line in ax.get_lines() if line.get_label() == "FastSLAM 2.0 trajectory")
    np.testing.assert_array_equal(est.get_xydata(), res.estimates[:, :2])
    assert ax.get_aspect() == 1.0
    path = plot.save(ax, tmp_path / "map.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_neff_error_and_comparison_plots(short):
    log, res = short
    import matplotlib.pyplot as plt

    ax = plot.plot_neff({"a": res.neff}, n_particles=30)
    line = ax.get_lines()[0]
    np.testing.assert_array_equal(line.get_ydata(), res.neff)
    assert line.get_xdata()[0] == 1 and len(line.get_xdata()) == len(res.neff)
    assert "mean" in line.get_label()
    err = lsoslam.metrics.position_errors(log, res)
    plt.figure()
    ax = plot.plot_error({"fs2": err}, times=log.times, bound=0.5 * err)
    np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), err)
    assert ax.get_xlabel() == "time (s)"
    rows = [{"algorithm": "x", "particles": n, "mean_localization_error": v, "mean_localization_error_ci95": 0.1} for n, v in [(20, 2.0), (10, 3.0)]]
    plt.figure()
    ax = plot.plot_comparison(rows)
    np.testing.assert_array_equal(ax.get_lines()[0].get_xdata(), [10, 20])


def test_dead_reckoning_with_the_true_controls_is_the_truth(paper_log):
    import dataclasses

    exact = dataclasses.replace(paper_log, controls=paper_log.true_controls)
    np.testing.assert_array_equal(exact.dead_reckoning(), paper_log.true_poses)
    assert np.abs(paper_log.dead_reckoning() - paper_log.true_poses).max() > 0.1


def test_without_ax_a_plot_draws_on_pyplots_current_axes(short, tmp_path):
    import matplotlib.pyplot as plt

    log, res = short
    fig, ax = plt.subplots()
    assert plot.plot_neff({"a": res.neff}) is ax
    assert plot.plot_run(log, res) is ax and plt.gcf() is fig
    plt.close("all")
    # No figure open: one is made, and it is pyplot's (so plt.show() shows it).
    ax = plot.plot_error({"a": lsoslam.metrics.position_errors(log, res)})
    assert plt.get_fignums() == [ax.figure.number] and ax.get_lines()
    ax.figure.savefig(tmp_path / "error.png")
    assert (tmp_path / "error.png").read_bytes()[:4] == b"\x89PNG"
    # The studies draw outside pyplot.
    off = plot.offscreen_axes()
    plot.plot_neff({"a": res.neff}, ax=off)
    assert plt.get_fignums() == [ax.figure.number]
