"""Unknown data association (per-particle maximum likelihood with NIS gates), feature
management, clutter and missed detections, and the vehicle models behind the real data."""

import dataclasses

import numpy as np
import pytest

import lsoslam
from lsoslam import _core, metrics


def mean_error(log, **kwargs):
    res = lsoslam.FastSlam2(100, **kwargs).run(log)
    return metrics.evaluate(log, res), res


@pytest.fixture(scope="module")
def seeds():
    return [lsoslam.Simulator(seed=s).run() for s in range(1, 21)]


def test_unknown_association_is_close_to_known_over_20_seeds(seeds):
    known = [mean_error(log, seed=s)[0]["mean_localization_error"] for s, log in enumerate(seeds, 1)]
    ml = [mean_error(log, seed=s, data_association="ml")[0]["mean_localization_error"] for s, log in enumerate(seeds, 1)]
    assert np.isfinite(ml).all()
    # Measured: known 2.5 m, ml about the same on average; allow a factor of 1.5.
    assert np.mean(ml) < 1.5 * np.mean(known), (np.mean(known), np.mean(ml))


def test_ml_never_reads_the_id_column(seeds):
    log = seeds[0]
    scrambled_ids = log.observations.copy()
    scrambled_ids[:, 3] = np.arange(len(scrambled_ids))  # every detection a different "id"
    scrambled = dataclasses.replace(log, observations=scrambled_ids)
    a = lsoslam.FastSlam2(50, seed=1, data_association="ml").run(log)
    b = lsoslam.FastSlam2(50, seed=1, data_association="ml").run(scrambled)
    np.testing.assert_array_equal(a.estimates, b.estimates)
    np.testing.assert_array_equal(a.landmarks, b.landmarks)
    # ...whereas known association does read it.
    c = lsoslam.FastSlam2(50, seed=1).run(scrambled)
    assert len(c.landmarks) == len(log.observations)


def test_ml_maps_each_true_landmark_once_without_clutter(seeds):
    m, res = mean_error(seeds[0], seed=1, data_association="ml")
    assert res.data_association == "ml"
    # Every one of the 30 seen landmarks mapped once: no duplicates, none lost (most also lie
    # within the 5 m matching radius of the truth despite the drift).
    assert m["n_landmarks_mapped"] == 30
    assert m["n_landmarks_matched"] >= 20


def test_clutter_is_mapped_then_deleted_by_feature_management():
    log = lsoslam.Simulator(seed=2, clutter_rate=1.0).run()
    spurious = int((log.observations[:, 3] >= 35).sum())
    assert spurious > 800  # about one per observation instant
    without = lsoslam.FastSlam2(50, seed=2, data_association="ml").run(log)
    with_fm = lsoslam.FastSlam2(50, seed=2, data_association="ml", feature_management=True).run(log)
    # Without feature management nearly every clutter detection stays in the map.
    assert len(without.landmarks) > 0.8 * spurious
    # With it, spurious landmarks are deleted once predicted visible and not seen again; the
    # true ones stay.
    assert len(with_fm.landmarks) < 0.2 * spurious
    m = metrics.evaluate(log, with_fm)
    assert m["n_landmarks_matched"] >= 15
    assert np.isfinite(with_fm.estimates).all()


def test_feature_management_evidence_is_configurable():
    # With half the detections missed, a landmark that loses a lot per miss is deleted
    # (and later re-created); one that loses nothing never is.
    log = lsoslam.Simulator(seed=3, detection_probability=0.5).run()
    harsh = lsoslam.FastSlam2(20, seed=3, data_association="ml", feature_management={"missed": 10.0}).run(log)
    never = lsoslam.FastSlam2(20, seed=3, data_association="ml", feature_management={"missed": 0.0}).run(log)
    off = lsoslam.FastSlam2(20, seed=3, data_association="ml").run(log)
    assert len(harsh.landmarks) < len(never.landmarks)
    # Losing nothing per miss deletes nothing: the same map as without feature management.
    assert len(never.landmarks) == len(off.landmarks)
    assert len(never.landmarks) >= 25


def test_missed_detections_run_with_both_associations():
    log = lsoslam.Simulator(seed=4, detection_probability=0.7).run()
    full = lsoslam.Simulator(seed=4).run()
    assert 0.65 < len(log.observations) / len(full.observations) < 0.75
    for da in ("known", "ml"):
        res = lsoslam.FastSlam2(50, seed=4, data_association=da, feature_management=(da == "ml")).run(log)
        assert np.isfinite(res.estimates).all()


@pytest.mark.parametrize(
    "kwargs,word",
    [
        ({"data_association": "nn"}, "data_association"),
        ({"gate_reject": 0.0}, "gate_reject"),
        ({"gate_reject": 9.0, "gate_augment": 4.0}, "gate_augment"),
        ({"feature_management": {"nope": 1}}, "feature_management"),
        ({"feature_management": {"missed": float("nan")}}, "missed"),
        ({"new_landmark_log_likelihood": float("inf")}, "new_landmark_log_likelihood"),
    ],
)
def test_association_parameters_are_validated(kwargs, word):
    with pytest.raises(ValueError, match=word):
        lsoslam.FastSlam2(10, **kwargs)


def test_simulator_detection_parameters_are_validated():
    with pytest.raises(ValueError, match="detection_probability"):
        lsoslam.Simulator(detection_probability=0.0)
    with pytest.raises(ValueError, match="clutter_rate"):
        lsoslam.Simulator(clutter_rate=-1.0)


def test_unicycle_and_ackermann_models_match_their_equations():
    pose, dt = np.array([1.0, 2.0, 0.4]), 0.1
    v, w = 0.5, 0.3
    got = _core.motion_predict("unicycle", float("nan"), None, pose, np.array([v, w]), dt)
    mid = pose[2] + 0.5 * w * dt
    np.testing.assert_allclose(got, [1 + v * dt * np.cos(mid), 2 + v * dt * np.sin(mid), 0.4 + w * dt], rtol=1e-15)
    # Victoria Park: L = 2.83, H = 0.76, laser a = 0.95 ahead of the front axle, b = 0.5 left.
    L, H, a, b = 2.83, 0.76, 2.83 + 0.95, 0.5
    ve, alpha = 3.0, 0.1
    params = {"encoder_offset": H, "sensor_offset": (0.95, 0.5)}
    got = _core.motion_predict("ackermann", L, params, pose, np.array([ve, alpha]), dt)
    vc = ve / (1 - np.tan(alpha) * H / L)
    phi = pose[2]
    want = [
        pose[0] + dt * (vc * np.cos(phi) - vc / L * np.tan(alpha) * (a * np.sin(phi) + b * np.cos(phi))),
        pose[1] + dt * (vc * np.sin(phi) + vc / L * np.tan(alpha) * (a * np.cos(phi) - b * np.sin(phi))),
        phi + dt * vc / L * np.tan(alpha),
    ]
    np.testing.assert_allclose(got, want, rtol=1e-14)
    with pytest.raises(ValueError, match="steer"):
        _core.motion_predict("ackermann", L, params, pose, np.array([ve, 1.6]), dt)


def test_a_unicycle_log_runs_and_dead_reckons_with_its_own_model():
    # A small unicycle world: constant speed, a slowly varying turn, landmarks around the path.
    rng = np.random.default_rng(0)
    steps, dt = 2000, 0.1
    controls = np.stack([np.full(steps, 1.0), 0.15 * np.sin(np.arange(steps) * dt / 20)], axis=1)
    truth = np.empty((steps, 3))
    pose = np.zeros(3)
    for k in range(steps):
        pose = _core.motion_predict("unicycle", float("nan"), None, pose, controls[k], dt)
        truth[k] = pose
    landmarks = truth[::100, :2] + rng.normal(scale=4.0, size=(20, 2))
    rows = []
    for k in range(4, steps, 5):
        for j, lm in enumerate(landmarks):
            d = lm - truth[k, :2]
            r, b = np.hypot(*d), np.angle(np.exp(1j * (np.arctan2(d[1], d[0]) - truth[k, 2])))
            if r < 15 and abs(b) < np.pi / 2:
                rows.append([k, r + rng.normal(scale=0.1), b + rng.normal(scale=0.01), j])
    noisy = controls + rng.normal(scale=[0.05, 0.02], size=controls.shape)
    log = lsoslam.Log(
        times=dt * np.arange(1, steps + 1), dts=np.full(steps, dt), true_poses=truth, controls=noisy, true_controls=controls,
        observations=np.array(rows), landmarks=landmarks, waypoints=np.zeros((0, 2)), start_pose=np.zeros(3),
        wheelbase=float("nan"), motion_noise=[0.05, 0.02], observation_noise=[0.1, 0.01], max_range=15.0, motion_model="unicycle",
    )
    exact = dataclasses.replace(log, controls=controls)
    np.testing.assert_array_equal(exact.dead_reckoning(), truth)
    res = lsoslam.FastSlam2(50, seed=1).run(log)
    err = metrics.evaluate(log, res)["mean_localization_error"]
    drift = np.hypot(*(log.dead_reckoning()[:, :2] - truth[:, :2]).T).mean()
    assert np.isfinite(res.estimates).all()
    assert err < drift, (err, drift)


def test_the_grid_index_finds_what_an_exhaustive_search_finds(seeds):
    # A search radius covering the whole map makes the index return every landmark: the run
    # must be the same as with the default 10 m radius on this map.
    log = seeds[1]
    a = lsoslam.FastSlam2(40, seed=2, data_association="ml", feature_management=True).run(log)
    b = lsoslam.FastSlam2(40, seed=2, data_association="ml", feature_management=True, search_radius=1e6).run(log)
    np.testing.assert_array_equal(a.estimates, b.estimates)
    np.testing.assert_array_equal(a.landmarks, b.landmarks)
    with pytest.raises(ValueError, match="search_radius"):
        lsoslam.FastSlam2(10, search_radius=0.0)


def test_association_cost_stays_low_on_a_map_of_thousands():
    # Not a timing test: it checks the result on a dense generated map is sane (each true
    # landmark seen is mapped about once) so the benchmark numbers mean something.
    rng = np.random.default_rng(0)
    lm = rng.uniform([-130, -100], [100, 90], size=(3000, 2))
    log = lsoslam.Simulator(seed=1, landmarks=lm, max_range=10.0).run()
    res = lsoslam.FastSlam2(10, seed=1, data_association="ml").run(log)
    seen = len(np.unique(log.observations[:, 3]))
    assert 0.8 * seen <= len(res.landmarks) <= 1.3 * seen
