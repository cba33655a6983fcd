"""Regression tests for issue 18's input defects: an empty Log, a Log that no consumer can
run (negative steps, range-0 observations, repeated landmark ids, a negative sensor range),
TUM files that are not trajectories, floats in messages and motion parameters."""

from __future__ import annotations

import dataclasses
import math
import re
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import lsoslam
from lsoslam import io as lio
from lsoslam import smoother
from lsoslam.log import Log


def _log(t: int = 5, **overrides) -> Log:
    """A small straight-line log with T steps and two observations of landmark 0."""
    dt = 0.1
    fields = dict(
        times=dt * np.arange(1, t + 1),
        dts=np.full(t, dt),
        true_poses=np.zeros((t, 3)),
        controls=np.tile([1.0, 0.0], (t, 1)),
        true_controls=np.tile([1.0, 0.0], (t, 1)),
        observations=np.array([[0, 5.0, 0.1, 0], [t - 1, 4.0, 0.2, 0]]) if t else np.zeros((0, 4)),
        landmarks=np.array([[5.0, 0.5]]),
        waypoints=np.zeros((0, 2)),
        start_pose=np.zeros(3),
        wheelbase=2.5,
        motion_noise=[0.1, 0.01],
        observation_noise=[0.1, 0.01],
        max_range=30.0,
    )
    fields.update(overrides)
    return Log(**fields)


# -- 15: an empty Log --------------------------------------------------------------------


@pytest.mark.parametrize("make", [lambda: lsoslam.FastSlam1(5), lambda: lsoslam.FastSlam2(5), lambda: lsoslam.EkfSlam()])
def test_an_empty_log_runs_to_an_empty_result(make):
    log = _log(0)
    assert not log  # an empty Log is falsy: the filters must not treat it as "no log"
    res = make().run(log)
    assert res.estimates.shape == (0, 3)
    assert len(res) == 0


def test_an_empty_log_takes_its_models_not_the_presets():
    log = _log(0, motion_noise=[0.3, 0.03], wheelbase=1.5)
    f = lsoslam.FastSlam2(5)
    f.run(log)
    assert f._models_in_force["motion_noise"] == [0.3, 0.03]
    assert f._models_in_force["wheelbase"] == 1.5


def test_an_empty_log_is_refused_by_the_smoother_with_a_value_error():
    with pytest.raises(ValueError, match="at least one control step"):
        smoother.smooth(_log(0))


# -- 13: a Log's contents ----------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(k=st.integers(0, 4), dt=st.one_of(st.floats(max_value=0.0, allow_nan=False, allow_infinity=False), st.floats(min_value=1.000001e6, allow_infinity=False)))
def test_a_log_with_a_step_out_of_range_is_refused(k, dt):
    dts = np.full(5, 0.1)
    dts[k] = dt
    with pytest.raises(ValueError, match=rf"^Log\.dts: expected time steps in \(0, 1e\+06\] s, got .* at index {k}$"):
        _log(5, dts=dts)


def test_negative_steps_no_longer_reach_the_smoother_or_dead_reckoning():
    good = _log(5)
    for consumer in (lambda log: log.dead_reckoning(), smoother.smooth):
        consumer(good)  # the valid log runs
        with pytest.raises(ValueError, match="Log.dts"):
            consumer(dataclasses.replace(good, dts=-good.dts))


@settings(max_examples=40, deadline=None)
@given(r=st.one_of(st.just(0.0), st.just(-0.0), st.floats(max_value=0.0, allow_nan=False, allow_infinity=False)))
def test_a_log_with_a_range_that_is_not_positive_is_refused(r):
    obs = np.array([[0, 5.0, 0.1, 0], [4, r, 0.2, 0]])
    with pytest.raises(ValueError, match=r"^Log\.observations: row 1: expected a range > 0 m"):
        _log(5, observations=obs)


@pytest.mark.parametrize(
    "row,match",
    [([0.5, 5.0, 0.1, 0], "row 0: expected a step index that is an integer"),
     ([0, 5.0, 0.1, -1], "row 0: expected a landmark id that is an integer >= 0"),
     ([0, 5.0, 0.1, 2.5], "row 0: expected a landmark id that is an integer >= 0")],
)
def test_a_log_with_a_malformed_observation_row_is_refused(row, match):
    with pytest.raises(ValueError, match=match):
        _log(5, observations=np.array([row]))


@settings(max_examples=50, deadline=None)
@given(ids=st.lists(st.integers(-5, 5), min_size=2, max_size=8).filter(lambda v: len(set(v)) < len(v)))
def test_repeated_landmark_ids_are_refused_at_the_first_repeat(ids):
    first_repeat = next(k for k in range(len(ids)) if ids[k] in ids[:k])
    first = ids.index(ids[first_repeat])
    lms = np.zeros((len(ids), 2))
    want = f"Log.landmark_ids: expected distinct ids, got id {ids[first_repeat]} at rows {first} and {first_repeat}"
    with pytest.raises(ValueError, match=re.escape(want)):
        _log(5, landmarks=lms, landmark_ids=ids)


def test_distinct_landmark_ids_are_kept():
    log = _log(5, landmarks=np.zeros((3, 2)), landmark_ids=[7, 3, 9])
    assert log.landmark_ids.tolist() == [7, 3, 9]


@pytest.mark.parametrize("name", ["max_range", "field_of_view"])
@pytest.mark.parametrize("value", [-1.0, 0.0, math.nan, math.inf, "x"])
def test_a_sensor_limit_that_is_not_a_positive_number_is_refused(name, value):
    with pytest.raises(ValueError, match=rf"^Log\.{name}: expected a"):
        _log(5, **{name: value})


def test_the_smoother_refuses_what_the_filters_refuse():
    obs = np.array([[0, 2e6, 0.1, 0]])
    with pytest.raises(ValueError, match=r"log\.observations: row 0: expected a range <= 1e6 m"):
        smoother.smooth(_log(5, observations=obs))
    with pytest.raises(ValueError, match="observations"):
        lsoslam.FastSlam1(5).run(_log(5, observations=obs))
    controls = np.tile([1.0, 0.0], (5, 1))
    controls[2, 0] = 1e300
    with pytest.raises(ValueError, match=r"log\.controls: row 2: expected components within \+-1e6"):
        smoother.smooth(_log(5, controls=controls))


def test_the_simulated_logs_pass_the_checks(short_log):
    # The simulator's and the test fixtures' logs are valid: rebuilding one re-runs them.
    again = dataclasses.replace(short_log)
    np.testing.assert_array_equal(again.dts, short_log.dts)


# -- 13: TUM files -----------------------------------------------------------------------


def _tum_line(t: float) -> str:
    return f"{t} 1 2 0 0 0 0 1\n"


def test_read_tum_refuses_decreasing_timestamps(tmp_path):
    p = tmp_path / "t.txt"
    p.write_text("# header\n" + _tum_line(1.0) + _tum_line(2.0) + _tum_line(1.5))
    with pytest.raises(ValueError, match=re.escape(f"{p}:4: expected non-decreasing timestamps, got 1.5 after 2.0 (line 3)")):
        lio.read_tum(p)


@settings(max_examples=30, deadline=None)
@given(ts=st.lists(st.floats(-1e9, 1e9, allow_nan=False), min_size=1, max_size=6))
def test_read_tum_accepts_exactly_the_non_decreasing_timestamps(tmp_path_factory, ts):
    p = tmp_path_factory.mktemp("tum") / "t.txt"
    p.write_text("".join(_tum_line(t) for t in ts))
    if all(b >= a for a, b in zip(ts, ts[1:])):
        times, _ = lio.read_tum(p)
        np.testing.assert_array_equal(times, ts)
    else:
        with pytest.raises(ValueError, match=rf"^{re.escape(str(p))}:\d+: expected non-decreasing timestamps"):
            lio.read_tum(p)


@settings(max_examples=30, deadline=None)
@given(prefix=st.binary(max_size=40), bad=st.sampled_from([b"\xff", b"\xc3\x28", b"\x80", b"\xfe\xfe"]))
def test_read_tum_refuses_binary_input_with_its_path(tmp_path_factory, prefix, bad):
    p = tmp_path_factory.mktemp("tum") / "b.bin"
    p.write_bytes(prefix + bad + b"\x00\x01")
    with pytest.raises(ValueError, match=rf"^{re.escape(str(p))}:\d+: "):
        lio.read_tum(p)


def test_read_tum_names_the_line_of_the_bad_byte(tmp_path):
    p = tmp_path / "b.txt"
    p.write_bytes(_tum_line(1.0).encode() + b"2.0 \xff\n")
    with pytest.raises(ValueError, match=re.escape(f"{p}:2: expected UTF-8 text, got byte 0xff")):
        lio.read_tum(p)


def test_read_tum_still_reads_what_write_tum_writes(tmp_path):
    p = tmp_path / "w.txt"
    poses = np.array([[1.0, 2.0, 0.5], [3.0, 4.0, -0.5]])
    lio.write_tum(p, [0.0, 0.1], poses)
    times, back = lio.read_tum(p)
    np.testing.assert_allclose(back, poses)


# -- 4: a large update is validated in linear time ------------------------------------------


def test_a_large_update_with_a_repeated_id_is_refused_quickly():
    # 10^5 distinct ids, then a repeat of the first: the pairwise scan took ~40 s here.
    k = 100_000
    rows = np.column_stack([np.full(k + 1, 5.0), np.zeros(k + 1), np.r_[np.arange(k), 0]])
    slam = lsoslam.FastSlam1(1)
    start = time.perf_counter()
    with pytest.raises(ValueError, match=f"row {k}: landmark id 0 appears twice in one update"):
        slam.update(rows)
    assert time.perf_counter() - start < 2.0


# -- 17: floats in messages, motion parameters ------------------------------------------------


_LONG_NUMBER = re.compile(r"\d{20,}")


@settings(max_examples=40, deadline=None)
@given(v=st.one_of(st.floats(min_value=1e6 + 1, max_value=1e308), st.floats(min_value=-1e308, max_value=-1e6 - 1)))
def test_huge_controls_are_printed_compactly(v):
    with pytest.raises(ValueError) as info:
        lsoslam.FastSlam2(5).predict([v, 0.0], 0.1)
    message = str(info.value)
    assert not _LONG_NUMBER.search(message), message
    assert "control" in message and "e" in message.split("got")[-1]


@pytest.mark.parametrize(
    "call",
    [lambda: lsoslam.FastSlam1(5).predict([1.0, 0.0], 1e300),
     lambda: lsoslam.FastSlam1(5).update([[1e300, 0.0, 0]]),
     lambda: lsoslam.FastSlam1(5, observation_noise=[-1e300, 0.1]),
     lambda: lsoslam.FastSlam1(5, motion_noise=[-1e300, 0.1]),
     lambda: lsoslam.EkfSlam(observation_noise=[-1e300, 0.1])],
)
def test_other_huge_values_are_printed_compactly(call):
    with pytest.raises(ValueError) as info:
        call()
    message = str(info.value)
    assert not _LONG_NUMBER.search(message), message
    assert "e300" in message or "e+300" in message, message


def _ackermann(params: dict) -> Log:
    return _log(5, motion_model="ackermann", motion_params=params)


@pytest.mark.parametrize(
    "params,name",
    [({"encoder_offset": "x"}, "encoder_offset"),
     ({"encoder_offset": True}, "encoder_offset"),
     ({"encoder_offset": [1.0]}, "encoder_offset"),
     ({"sensor_offset": "ab"}, "sensor_offset"),
     ({"sensor_offset": (1.0,)}, "sensor_offset"),
     ({"sensor_offset": (1.0, None)}, "sensor_offset"),
     ({"sensor_offset": (1.0, False)}, "sensor_offset")],
)
@pytest.mark.parametrize("consumer", ["fastslam", "ekf", "dead_reckoning"])
def test_a_wrong_typed_motion_parameter_is_a_value_error_naming_it(params, name, consumer):
    log = _ackermann(params)
    run = {"fastslam": lambda: lsoslam.FastSlam2(5).run(log), "ekf": lambda: lsoslam.EkfSlam().run(log),
           "dead_reckoning": log.dead_reckoning}[consumer]
    with pytest.raises(ValueError, match=rf"^motion_params\[\"{name}\"\]: expected "):
        run()


def test_an_unknown_motion_parameter_is_refused():
    with pytest.raises(ValueError, match=r"motion_params: the \"ackermann\" model takes only .*encoder_offset.*got key 'encoder_ofset'"):
        lsoslam.FastSlam2(5).run(_ackermann({"encoder_ofset": 0.5}))
    with pytest.raises(ValueError, match=r"motion_params: the \"bicycle\" model takes no parameters, got key 'wheelbase'"):
        _log(5, motion_params={"wheelbase": 2.0}).dead_reckoning()


def test_well_typed_motion_parameters_still_work():
    for offset in [(0.95, 0.5), [0.95, 0.5]]:
        poses = _ackermann({"encoder_offset": 0.76, "sensor_offset": offset}).dead_reckoning()
        assert np.isfinite(poses).all()
    np.testing.assert_array_equal(
        _ackermann({"encoder_offset": 1}).dead_reckoning(), _ackermann({"encoder_offset": 1.0}).dead_reckoning()
    )
