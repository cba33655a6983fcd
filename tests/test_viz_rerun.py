"""lsoslam.viz.rerun: write .rrd files of a run and of a live filter loop, read them back
with rerun's own reader (``rerun.chunk.RrdReader``), and check what is in them."""

from __future__ import annotations

import importlib
import sys
from collections import defaultdict

import numpy as np
import pytest

import rerun as rr
from rerun.chunk import RrdReader

import lsoslam
import lsoslam.viz.rerun as lviz
from lsoslam import metrics

import _ref

N_STEPS = 1500


class Recording:
    """The chunks of the first recording store of an .rrd, by entity path."""

    def __init__(self, path):
        reader = RrdReader(path)
        self.blueprints = reader.blueprints()
        self.chunks = defaultdict(list)
        for chunk in reader.stream().to_chunks():
            self.chunks[chunk.entity_path.lstrip("/")].append(chunk)

    def entities(self):
        return set(self.chunks)

    def rows(self, entity, component, *, static=False, index="step"):
        """``(index values, component values)`` of the non-static rows (or the static ones)
        that carry ``component``, ordered by ``index``."""
        idx, vals = [], []
        for chunk in self.chunks[entity]:
            if chunk.is_static != static:
                continue
            batch = chunk.to_record_batch()
            if component not in batch.schema.names:
                continue
            vals += batch.column(component).to_pylist()
            idx += [None] * chunk.num_rows if static else batch.column(index).to_pylist()
        if not static:
            order = np.argsort(idx, kind="stable")
            idx, vals = [idx[i] for i in order], [vals[i] for i in order]
        return idx, vals


@pytest.fixture(scope="module")
def short_run():
    log = _ref.truncate_log(lsoslam.Simulator(preset="paper", seed=1).run(), N_STEPS)
    res = lsoslam.FastSlam2(100, seed=1).run(log)
    return log, res


@pytest.fixture(scope="module")
def run_rrd(short_run, tmp_path_factory):
    log, res = short_run
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    rec = lviz.log_run(log, res, path=path)
    assert isinstance(rec, rr.RecordingStream)
    return Recording(path)


def test_log_run_entities(run_rrd):
    expected = {
        lviz.TRUE_TRAJECTORY,
        lviz.ESTIMATED_TRAJECTORY,
        lviz.ESTIMATED_POSE,
        lviz.DEAD_RECKONING_TRAJECTORY,
        lviz.TRUE_LANDMARKS,
        lviz.ESTIMATED_LANDMARKS,
        lviz.LANDMARK_ELLIPSES,
        lviz.OBSERVATIONS,
        lviz.NEFF,
        lviz.POSITION_ERROR,
        lviz.HEADING_ERROR,
        lviz.NEES,
    }
    assert expected <= run_rrd.entities()
    assert not run_rrd.entities() & {lviz.SWARM_BEST, lviz.SWARM_MEAN, lviz.SWARM_DIVERSITY, lviz.PARTICLES}
    assert len(run_rrd.blueprints) == 1  # the default blueprint went into the file


def test_log_run_series(short_run, run_rrd):
    log, res = short_run
    steps, values = run_rrd.rows(lviz.POSITION_ERROR, "Scalars:scalars")
    assert len(values) == N_STEPS
    assert steps == list(range(N_STEPS))
    # Scalars are stored as float64: the values round-trip exactly.
    np.testing.assert_array_equal(np.concatenate(values), metrics.position_errors(log, res))
    _, times = run_rrd.rows(lviz.POSITION_ERROR, "time")
    np.testing.assert_allclose([t.total_seconds() for t in times], log.times, atol=1e-6)

    steps, values = run_rrd.rows(lviz.NEFF, "Scalars:scalars")
    assert len(values) == len(res.neff) > 0
    np.testing.assert_array_equal(steps, res.neff_steps)
    np.testing.assert_array_equal(np.concatenate(values), res.neff)

    nees = metrics.pose_nees(log, res)
    steps, values = run_rrd.rows(lviz.NEES, "Scalars:scalars")
    np.testing.assert_array_equal(steps, np.flatnonzero(np.isfinite(nees)))
    np.testing.assert_array_equal(np.concatenate(values), nees[np.isfinite(nees)])

    steps, values = run_rrd.rows(lviz.HEADING_ERROR, "Scalars:scalars")
    assert len(values) == N_STEPS and np.all(np.abs(np.concatenate(values)) <= np.pi)

    _, style = run_rrd.rows(lviz.POSITION_ERROR, "SeriesLines:names", static=True)
    assert style == [["position error (m)"]]


def test_log_run_map_is_flipped(short_run, run_rrd):
    log, res = short_run
    _, (true_lm,) = run_rrd.rows(lviz.TRUE_LANDMARKS, "Points2D:positions", static=True)
    true_lm = np.array(true_lm)
    assert true_lm.shape == (len(log.landmarks), 2)
    # positions are float32 in rerun; y is negated for the y-down 2D view
    np.testing.assert_allclose(true_lm, log.landmarks * [1, -1], rtol=1e-6, atol=1e-4)
    assert (log.landmarks[:, 1] != 0).any()

    _, (strips,) = run_rrd.rows(lviz.TRUE_TRAJECTORY, "LineStrips2D:strips", static=True)
    np.testing.assert_allclose(np.array(strips[0]), log.true_poses[:, :2] * [1, -1], rtol=1e-6, atol=1e-3)

    _, (est_lm,) = run_rrd.rows(lviz.ESTIMATED_LANDMARKS, "Points2D:positions", static=True)
    np.testing.assert_allclose(np.array(est_lm), res.landmarks * [1, -1], rtol=1e-6, atol=1e-3)

    _, (ellipses,) = run_rrd.rows(lviz.LANDMARK_ELLIPSES, "LineStrips2D:strips", static=True)
    assert len(ellipses) == len(res.landmark_ids)
    # every ellipse point sits on the 95% contour of its landmark's Gaussian (Mahalanobis k)
    for pts, mean, cov in zip(ellipses, res.landmarks, res.landmark_covariances):
        d = np.array(pts, dtype=float) * [1, -1] - mean
        m2 = np.einsum("pi,ij,pj->p", d, np.linalg.inv(cov), d)
        np.testing.assert_allclose(np.sqrt(m2), lviz.ELLIPSE_SCALE_95, rtol=1e-3)

    steps, poses = run_rrd.rows(lviz.ESTIMATED_POSE, "Points2D:positions")
    assert len(poses) == N_STEPS
    np.testing.assert_allclose(np.array(poses)[:, 0], res.estimates[:, :2] * [1, -1], rtol=1e-6, atol=1e-3)


def test_log_run_observation_rays(short_run, run_rrd):
    log, _ = short_run
    steps, rays = run_rrd.rows(lviz.OBSERVATIONS, "LineStrips2D:strips")
    obs_steps, counts = np.unique(log.observations[:, 0].astype(int), return_counts=True)
    np.testing.assert_array_equal(steps, obs_steps)
    assert [len(r) for r in rays] == counts.tolist()
    # each ray starts at the true pose
    k = int(obs_steps[0])
    np.testing.assert_allclose(np.array(rays[0])[:, 0], np.tile(log.true_poses[k, :2] * [1, -1], (counts[0], 1)), atol=1e-3)


def test_log_run_swarm(tmp_path):
    log = _ref.truncate_log(lsoslam.Simulator(preset="paper", seed=2).run(), 400)
    res = lsoslam.FastSlam2(30, seed=1, optimizer=lsoslam.LsoOptimizer(iterations=3, seed=1)).run(log)
    history = res.swarm_history
    assert len(history) > 0
    path = tmp_path / "swarm.rrd"
    lviz.log_run(log, res, path=path, dead_reckoning=False)
    rec = Recording(path)
    assert lviz.DEAD_RECKONING_TRAJECTORY not in rec.entities()
    for entity, col in ((lviz.SWARM_BEST, 2), (lviz.SWARM_MEAN, 3), (lviz.SWARM_DIVERSITY, 4)):
        iters, values = rec.rows(entity, "Scalars:scalars", index="swarm_iteration")
        assert iters == list(range(len(history)))
        np.testing.assert_array_equal(np.concatenate(values), history[:, col])
        _, steps = rec.rows(entity, "step", index="swarm_iteration")
        np.testing.assert_array_equal(steps, history[:, 0].astype(int))


def test_log_run_to_given_recording(short_run):
    log, res = short_run
    rec = rr.RecordingStream("lsoslam-test")
    mem = rec.memory_recording()
    assert lviz.log_run(log, res, recording=rec, blueprint=False) is rec
    assert len(mem.drain_as_bytes()) > 0
    with pytest.raises(ValueError, match="either recording or path"):
        lviz.log_run(log, res, recording=rec, path="x.rrd")


def test_log_filter_particles(tmp_path):
    log = _ref.truncate_log(lsoslam.Simulator(preset="paper", seed=3).run(), 600)
    log = _ref.truncate_log(log, int(log.observations[-1, 0]) + 1)  # ends at an observation
    slam = lsoslam.FastSlam2(50, seed=4)
    path = tmp_path / "live.rrd"
    out = lviz.log_filter(log, slam, path=path, every=3)
    ref = lsoslam.FastSlam2(50, seed=4).run(log)
    np.testing.assert_array_equal(out["estimates"], ref.estimates)
    np.testing.assert_array_equal(out["neff"], ref.neff)
    np.testing.assert_array_equal(out["landmark_ids"], ref.landmark_ids)

    rec = Recording(path)
    assert {lviz.PARTICLES, lviz.ESTIMATED_POSE, lviz.OBSERVATIONS, lviz.NEFF, lviz.ESTIMATED_LANDMARKS} <= rec.entities()
    steps, clouds = rec.rows(lviz.PARTICLES, "Points2D:positions")
    n_obs = len(np.unique(log.observations[:, 0]))
    assert len(clouds) == len(out["particle_steps"]) == -(-n_obs // 3) + ((n_obs - 1) % 3 != 0)
    np.testing.assert_array_equal(steps, out["particle_steps"])
    assert all(len(c) == 50 for c in clouds)
    _, radii = rec.rows(lviz.PARTICLES, "Points2D:radii")
    assert all(len(r) == 50 and min(r) > 0 for r in radii)
    # the last cloud is the final particle set, y flipped
    np.testing.assert_allclose(np.array(clouds[-1]), slam.particles[:, :2] * [1, -1], rtol=1e-6, atol=1e-3)
    steps, values = rec.rows(lviz.NEFF, "Scalars:scalars")
    np.testing.assert_array_equal(steps, ref.neff_steps)

    with pytest.raises(ValueError, match="every"):
        lviz.log_filter(log, slam, every=0)


def test_blueprint():
    assert isinstance(lviz.blueprint(), rr.blueprint.Blueprint)


def test_version_check_message(monkeypatch):
    # The version is checked when a function first needs rerun-sdk.
    fresh = importlib.reload(lviz)
    monkeypatch.setattr(rr, "__version__", "0.40.2")
    with pytest.raises(ImportError, match=r"rerun-sdk >=0\.41,<0\.42, found 0\.40\.2"):
        fresh.blueprint()
    monkeypatch.setattr(rr, "__version__", "0.42.0")
    with pytest.raises(ImportError, match="found 0.42.0"):
        fresh.blueprint()
    monkeypatch.undo()
    assert isinstance(fresh.blueprint(), rr.blueprint.Blueprint)  # back to a working module


def test_missing_rerun_message(monkeypatch):
    monkeypatch.setitem(sys.modules, "rerun", None)
    monkeypatch.delitem(sys.modules, "lsoslam.viz.rerun")
    bare = importlib.import_module("lsoslam.viz.rerun")  # importing needs no rerun-sdk
    with pytest.raises(ImportError, match=r"needs rerun-sdk: pip install 'lsoslam\[viz\]'"):
        bare.log_run(None, None)
    monkeypatch.undo()
    assert sys.modules["lsoslam.viz.rerun"] is lviz
