"""No silent NaN (issue 18, items 9-12): model magnitudes bounded at construction, tampered
filter states refused on load, EKF-SLAM pickled and its belief validated, and the kernels
refusing the inputs where a step is undefined."""

import copy
import math
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import lsoslam
from lsoslam import kernels as K
from _ref import truncate_log


@pytest.fixture(scope="module")
def log(paper_log):
    return truncate_log(paper_log, 1500)


def expect_value_error(call, *fragments):
    with pytest.raises(ValueError) as info:
        call()
    message = str(info.value)
    assert "\n" not in message, message
    for fragment in fragments:
        assert fragment in message, message
    return message


def step(f, log, ks):
    for k in ks:
        f.predict(log.controls[k], log.dts[k])
        z = log.observations_at(k)
        if len(z):
            f.update(z)


# -- 9: model magnitudes -----------------------------------------------------------------

HUGE = st.floats(min_value=1.0000001e6, max_value=1e308, allow_nan=False)
TINY = st.floats(min_value=1e-320, max_value=9.99999e-7, allow_nan=False)
CLASSES = [lsoslam.FastSlam1, lsoslam.FastSlam2]


@pytest.mark.parametrize("cls", CLASSES)
@pytest.mark.parametrize("name", ["motion_noise", "observation_noise"])
@settings(max_examples=25, deadline=None)
@given(bad=st.one_of(HUGE, TINY), index=st.integers(0, 1))
def test_noise_beyond_the_limits_is_refused_at_construction(cls, name, bad, index):
    noise = [0.1, 0.01]
    noise[index] = bad
    msg = expect_value_error(lambda: cls(4, **{name: noise}), name)
    assert len(msg) < 300, msg  # floats print as numbers, not 300-digit integers


@pytest.mark.parametrize("cls", CLASSES)
@settings(max_examples=25, deadline=None)
@given(bad=st.one_of(HUGE, TINY))
def test_wheelbase_beyond_the_limits_is_refused_at_construction(cls, bad):
    expect_value_error(lambda: cls(4, wheelbase=bad), "wheelbase")


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(motion_noise=[1e200, 1e200]), "motion_noise"),
        (dict(observation_noise=[1e200] * 2), "observation_noise"),
        (dict(wheelbase=1e-300), "wheelbase"),
    ],
)
def test_the_issue_reproducers_are_value_errors(kwargs, name):
    expect_value_error(lambda: lsoslam.FastSlam2(20, **kwargs), name)
    expect_value_error(lambda: lsoslam.EkfSlam(**kwargs), name)


def test_the_simulator_bounds_its_noise():
    expect_value_error(lambda: lsoslam.Simulator(motion_noise=[1e200, 0.1]), "motion_noise")
    expect_value_error(lambda: lsoslam.Simulator(observation_noise=[0.1, 1e7]), "observation_noise")
    # Zero noise is still a valid simulation.
    assert len(lsoslam.Simulator(observation_noise=[0.0, 0.0], waypoints=[[40.0, 0.0]]).run().controls)


@pytest.mark.parametrize("kwargs", [dict(motion_noise=[1e6, 1e6]), dict(observation_noise=[1e6, 1e6]), dict(wheelbase=1e-6), dict(wheelbase=1e6)])
def test_at_the_limits_the_filters_stay_finite(log, kwargs):
    out = lsoslam.FastSlam2(10, seed=1, **kwargs).run(log)
    assert np.isfinite(out.estimates).all() and np.isfinite(out.covariances).all()


def test_ackermann_offsets_and_wheelbase_are_bounded():
    expect_value_error(lambda: K.motion_predict("ackermann", [0, 0, 0], [1, 0.1], 0.1, 2.0, {"encoder_offset": 1e200}), "encoder_offset")
    expect_value_error(lambda: K.motion_predict("ackermann", [0, 0, 0], [1, 0.1], 0.1, 1e-300), "wheelbase")
    assert np.isfinite(K.motion_predict("ackermann", [0, 0, 0], [1, 0.1], 0.1, 2.0, {"encoder_offset": 0.5})).all()
