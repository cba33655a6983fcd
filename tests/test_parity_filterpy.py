"""Parity of each step of the filters with filterpy 2.x and with independent numpy
references (the paper's equations, Probabilistic Robotics, Montemerlo et al. 2003).

filterpy 2.0.0 (installed) keeps 1.4.5's ``ExtendedKalmanFilter.update(z, HJacobian, Hx,
R=None, args=(), hx_args=(), residual=np.subtract)`` and its Joseph-form covariance update
``(I - K H) P (I - K H)' + K R K'``; it does not symmetrise P afterwards (lsoslam does), so
the covariances agree to round-off, not bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter
from filterpy.monte_carlo import resampling as fp_resampling
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.stats import chi2

import lsoslam
from lsoslam import kernels

import _ref

HYPOTHESIS = settings(
    max_examples=50, deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow]
)

# Tolerance of the EKF parity: both sides do the same algebra in a different order.
RTOL = 1e-10


def assert_close(actual, desired, scale, rtol=RTOL, what=""):
    """|actual - desired| <= rtol * (|desired| + scale) elementwise."""
    actual = np.asarray(actual, dtype=float)
    desired = np.asarray(desired, dtype=float)
    assert actual.shape == desired.shape, what
    err = np.abs(actual - desired)
    bound = rtol * (np.abs(desired) + scale)
    assert (err <= bound).all(), f"{what}: max error {err.max():.3e}, bound {bound.min():.3e}\n{actual}\n{desired}"


def assert_pose_close(actual, desired, scale, rtol=RTOL, what=""):
    actual = np.asarray(actual, dtype=float)
    desired = np.asarray(desired, dtype=float)
    assert_close(actual[:2], desired[:2], scale, rtol, what + " (position)")
    assert abs(float(_ref.angle_diff(actual[2], desired[2]))) <= rtol * (np.pi + scale), what + " (heading)"
    assert -np.pi <= actual[2] < np.pi, f"{what}: heading {actual[2]} not wrapped into [-pi, pi)"


# -- strategies --------------------------------------------------------------------------------

coord = st.floats(-100.0, 100.0, allow_nan=False)
heading = st.floats(-np.pi, np.pi, allow_nan=False, exclude_max=True)
seeds = st.integers(0, 2**32 - 1)


@st.composite
def landmark_cases(draw):
    """A pose, a landmark Gaussian near a true landmark, a measurement and sensor noise."""
    pose = np.array([draw(coord), draw(coord), draw(heading)])
    rng = np.random.default_rng(draw(seeds))
    r = draw(st.floats(0.5, 60.0))
    b = draw(st.floats(-np.pi, np.pi, exclude_max=True))
    sigma = np.array([draw(st.floats(0.01, 1.0)), draw(st.floats(1e-3, 0.2))])
    cov = _ref.random_spd(rng, 2, scale=draw(st.floats(1e-4, 4.0)), min_eig=1e-2)
    mean = pose[:2] + r * np.array([np.cos(pose[2] + b), np.sin(pose[2] + b)])
    true_lm = mean + np.linalg.cholesky(cov) @ rng.normal(size=2)
    z = _ref.range_bearing(pose, true_lm) + sigma * rng.normal(size=2)
    z[0] = abs(z[0])
    z[1] = _ref.wrap(z[1])
    return pose, mean, cov, z, sigma


# -- filterpy references -----------------------------------------------------------------------


def filterpy_landmark_update(mean, cov, pose, z, sigma):
    """The landmark EKF as filterpy does it: state = landmark, H = d h / d landmark."""
    ekf = ExtendedKalmanFilter(dim_x=2, dim_z=2)
    ekf.x = np.array(mean, dtype=float)
    ekf.P = np.array(cov, dtype=float)
    ekf.R = np.diag(np.square(sigma))
    ekf.update(
        np.array(z, dtype=float),
        HJacobian=lambda x: _ref.h_landmark_jacobian(pose, x),
        Hx=lambda x: _ref.range_bearing(pose, x),
        residual=_ref.bearing_residual,
    )
    return ekf.x, ekf.P, ekf.y, ekf.S


def filterpy_pose_update(pose, pose_cov, lm_mean, lm_cov, z, sigma):
    """The FastSLAM 2.0 proposal step as a filterpy EKF on the pose with
    R = Hf Pf Hf' + diag(sigma^2)."""
    hf = _ref.h_landmark_jacobian(pose, lm_mean)
    ekf = ExtendedKalmanFilter(dim_x=3, dim_z=2)
    ekf.x = np.array(pose, dtype=float)
    ekf.P = np.array(pose_cov, dtype=float)
    ekf.R = hf @ lm_cov @ hf.T + np.diag(np.square(sigma))
    ekf.update(
        np.array(z, dtype=float),
        HJacobian=lambda x: _ref.h_pose_jacobian(x, lm_mean),
        Hx=lambda x: _ref.range_bearing(x, lm_mean),
        residual=_ref.bearing_residual,
    )
    return ekf.x, ekf.P


# -- landmark EKF --------------------------------------------------------------------------------


@HYPOTHESIS
@given(landmark_cases())
def test_landmark_update_matches_filterpy(case):
    pose, mean, cov, z, sigma = case
    got_mean, got_cov, got_res, got_s = kernels.landmark_update(mean, cov, pose, z, observation_noise=sigma)
    ref_mean, ref_cov, ref_res, ref_s = filterpy_landmark_update(mean, cov, pose, z, sigma)
    scale = np.abs(cov).max()
    assert_close(got_mean, ref_mean, np.sqrt(scale), what="mean")
    assert_close(got_cov, ref_cov, scale, what="cov")
    assert_close(got_res, ref_res, 1e-3, what="residual")
    assert_close(got_s, ref_s, np.abs(ref_s).max(), what="innovation covariance")
    np.testing.assert_array_equal(got_cov, got_cov.T)
    assert np.linalg.eigvalsh(got_cov).min() > 0


def test_landmark_update_matches_filterpy_over_many_draws():
    """A deterministic sweep (more cases than hypothesis runs), including bearings near +-pi."""
    rng = np.random.default_rng(20240611)
    for k in range(300):
        pose = np.array([*rng.uniform(-50, 50, 2), rng.uniform(-np.pi, np.pi)])
        # Every third case puts the landmark right behind the vehicle, on the branch cut.
        b = np.pi - rng.uniform(0, 0.02) * rng.choice([-1, 1]) if k % 3 == 0 else rng.uniform(-np.pi, np.pi)
        r = rng.uniform(1, 40)
        mean = pose[:2] + r * np.array([np.cos(pose[2] + b), np.sin(pose[2] + b)])
        cov = _ref.random_spd(rng, 2, scale=rng.uniform(0.01, 2.0), min_eig=0.05)
        sigma = np.array([rng.uniform(0.05, 0.5), rng.uniform(0.005, 0.05)])
        z = _ref.range_bearing(pose, mean) + sigma * rng.normal(size=2)
        z[1] = _ref.wrap(z[1])
        got = kernels.landmark_update(mean, cov, pose, z, sigma)
        ref = filterpy_landmark_update(mean, cov, pose, z, sigma)
        scale = np.abs(cov).max()
        assert_close(got[0], ref[0], np.sqrt(scale), what=f"case {k} mean")
        assert_close(got[1], ref[1], scale, what=f"case {k} cov")


def test_landmark_update_parity_is_sensitive():
    """The parity tests would catch a missing bearing wrap, a noise given as variances
    instead of standard deviations, or a wrong Jacobian sign.

    (A non-Joseph update ``(I - K H) P`` is *not* distinguishable at this tolerance: with the
    optimal gain it equals the Joseph form up to round-off, so it is checked to agree.)
    """
    pose = np.array([1.0, 2.0, 0.3])
    b = np.pi - 0.004  # the landmark is behind, its predicted bearing just below +pi
    mean = pose[:2] + 12.0 * np.array([np.cos(pose[2] + b), np.sin(pose[2] + b)])
    cov = np.array([[0.4, 0.1], [0.1, 0.3]])
    sigma = np.array([0.1, np.deg2rad(1.0)])
    z = np.array([12.05, _ref.wrap(b + 0.01)])  # measured just across the cut: about -pi + 0.006
    assert z[1] < 0 < b

    got_mean, got_cov, _, _ = kernels.landmark_update(mean, cov, pose, z, sigma)
    ref_mean, ref_cov, _, _ = filterpy_landmark_update(mean, cov, pose, z, sigma)
    assert_close(got_mean, ref_mean, 1.0)
    assert_close(got_cov, ref_cov, 1.0)

    def wrong(residual=_ref.bearing_residual, r=np.diag(np.square(sigma)), hsign=1.0, joseph=True):
        h = _ref.h_landmark_jacobian(pose, mean) * np.array([[1.0], [hsign]])
        s = h @ cov @ h.T + r
        k = cov @ h.T @ np.linalg.inv(s)
        x = mean + k @ residual(z, _ref.range_bearing(pose, mean))
        i_kh = np.eye(2) - k @ h
        p = i_kh @ cov @ i_kh.T + k @ r @ k.T if joseph else i_kh @ cov
        return x, p

    no_wrap = wrong(residual=lambda a, b: np.asarray(a) - np.asarray(b))
    assert np.abs(no_wrap[0] - got_mean).max() > 1.0  # a 2 pi innovation throws the landmark
    variances = wrong(r=np.diag(sigma))
    assert np.abs(variances[1] - got_cov).max() > 1e-3
    flipped = wrong(hsign=-1.0)
    assert np.abs(flipped[0] - got_mean).max() > 1e-3
    # The standard form agrees with the Joseph form for the optimal gain, to round-off.
    standard = wrong(joseph=False)
    assert_close(standard[0], got_mean, 1.0, rtol=1e-12)
    assert_close(standard[1], got_cov, 1.0, rtol=1e-9)


# -- FastSLAM 2.0 proposal -------------------------------------------------------------------


@st.composite
def proposal_cases(draw):
    pose, lm_mean, lm_cov, z, sigma = draw(landmark_cases())
    rng = np.random.default_rng(draw(seeds))
    pose_cov = _ref.random_spd(rng, 3, scale=draw(st.floats(1e-4, 2.0)), min_eig=1e-2)
    pose_cov[2, :] *= 0.1  # heading variance smaller than position variance, as in practice
    pose_cov[:, 2] *= 0.1
    return pose, pose_cov, lm_mean, lm_cov, z, sigma


@HYPOTHESIS
@given(proposal_cases())
def test_pose_proposal_update_matches_filterpy(case):
    pose, pose_cov, lm_mean, lm_cov, z, sigma = case
    got_pose, got_cov = kernels.pose_proposal_update(pose, pose_cov, lm_mean, lm_cov, z, sigma)
    ref_pose, ref_cov = filterpy_pose_update(pose, pose_cov, lm_mean, lm_cov, z, sigma)
    scale = np.abs(pose_cov).max()
    assert_pose_close(got_pose, ref_pose, np.sqrt(scale))
    assert_close(got_cov, ref_cov, scale, what="pose cov")
    np.testing.assert_array_equal(got_cov, got_cov.T)


@HYPOTHESIS
@given(proposal_cases())
def test_pose_proposal_update_matches_information_form(case):
    """Montemerlo et al. 2003 eqs. (13)-(14) / Bailey's sample_proposal, for invertible Pv:
    ``Pv' = inv(Hv' inv(Sf) Hv + inv(Pv))``, ``xv' = xv + Pv' Hv' inv(Sf) v``."""
    pose, pv, lm_mean, lm_cov, z, sigma = case
    hv = _ref.h_pose_jacobian(pose, lm_mean)
    hf = _ref.h_landmark_jacobian(pose, lm_mean)
    sf = hf @ lm_cov @ hf.T + np.diag(np.square(sigma))
    sf_inv = np.linalg.inv(sf)
    v = _ref.bearing_residual(z, _ref.range_bearing(pose, lm_mean))
    p_new = np.linalg.inv(hv.T @ sf_inv @ hv + np.linalg.inv(pv))
    x_new = pose + p_new @ hv.T @ sf_inv @ v
    got_pose, got_cov = kernels.pose_proposal_update(pose, pv, lm_mean, lm_cov, z, sigma)
    # The information form inverts Pv (condition number up to ~1e3 here): looser tolerance.
    scale = np.abs(pv).max()
    assert_pose_close(got_pose, x_new, np.sqrt(scale), rtol=1e-8)
    assert_close(got_cov, p_new, scale, rtol=1e-8, what="information form")


def test_pose_proposal_update_accepts_singular_prior():
    """After one prediction the pose covariance has rank 2 (Gu Q Gu'): the covariance form
    is still defined, matches filterpy, and keeps the null direction."""
    pose = np.array([3.0, -1.0, 0.2])
    gv, gu = _ref.bicycle_jacobians(np.zeros(3), [3.0, 0.1], 0.025, 4.0)
    q = np.diag(np.square([0.3, np.deg2rad(1.5)]))
    pv = gu @ q @ gu.T
    assert np.linalg.matrix_rank(pv) == 2
    lm_mean, lm_cov = np.array([15.0, 4.0]), np.diag([0.2, 0.3])
    z = _ref.range_bearing(pose, lm_mean) + np.array([0.05, 0.01])
    sigma = np.array([0.1, np.deg2rad(1.0)])
    got_pose, got_cov = kernels.pose_proposal_update(pose, pv, lm_mean, lm_cov, z, sigma)
    ref_pose, ref_cov = filterpy_pose_update(pose, pv, lm_mean, lm_cov, z, sigma)
    assert_pose_close(got_pose, ref_pose, 1e-3)
    assert_close(got_cov, ref_cov, np.abs(pv).max())
    null = np.linalg.svd(pv)[2][-1]
    assert abs(null @ got_cov @ null) <= 1e-12 * np.abs(pv).max()


# -- new landmark ---------------------------------------------------------------------------------


@HYPOTHESIS
@given(
    st.tuples(coord, coord, heading),
    st.floats(0.1, 80.0),
    st.floats(-np.pi, np.pi, exclude_max=True),
    st.floats(0.01, 1.0),
    st.floats(1e-3, 0.2),
)
def test_new_landmark_matches_inverse_measurement(pose, r, b, sigma_r, sigma_b):
    """Probabilistic Robotics Table 13.2: mean = pose + r [cos(phi + b), sin(phi + b)],
    cov = inv(Hf) R inv(Hf)'."""
    pose = np.array(pose)
    sigma = np.array([sigma_r, sigma_b])
    mean, cov = kernels.new_landmark(pose, [r, b], sigma)
    ref_mean = pose[:2] + r * np.array([np.cos(pose[2] + b), np.sin(pose[2] + b)])
    g = np.linalg.inv(_ref.h_landmark_jacobian(pose, ref_mean))
    ref_cov = g @ np.diag(np.square(sigma)) @ g.T
    assert_close(mean, ref_mean, 1.0, rtol=1e-12, what="mean")
    assert_close(cov, ref_cov, np.abs(ref_cov).max(), rtol=1e-9, what="cov")
    # The range variance is sigma_r^2 along the line of sight, r^2 sigma_b^2 across it.
    los = np.array([np.cos(pose[2] + b), np.sin(pose[2] + b)])
    across = np.array([-los[1], los[0]])
    assert los @ cov @ los == pytest.approx(sigma_r**2, rel=1e-9)
    assert across @ cov @ across == pytest.approx((r * sigma_b) ** 2, rel=1e-9)


# -- models and Jacobians ------------------------------------------------------------------------


@HYPOTHESIS
@given(
    st.tuples(coord, coord, heading),
    st.floats(-10.0, 10.0),
    st.floats(-1.2, 1.2),
    st.floats(1e-3, 1.0),
    st.floats(0.5, 10.0),
)
def test_bicycle_predict_matches_equation_14(pose, speed, steer, dt, wheelbase):
    pose = np.array(pose)
    got = kernels.bicycle_predict(pose, [speed, steer], dt, wheelbase)
    ref = _ref.bicycle_predict(pose, [speed, steer], dt, wheelbase)
    assert_pose_close(got, ref, 1.0, rtol=1e-12)


def test_bicycle_heading_uses_sin_of_steer_over_wheelbase():
    """phi += V dt sin(G) / WB, not V dt sin(G / WB): the two differ by ~4% at G = 0.5."""
    pose, u, dt, wb = np.array([0.0, 0.0, 0.1]), np.array([3.0, 0.5]), 1.0, 4.0
    got = kernels.bicycle_predict(pose, u, dt, wb)
    assert got[2] == pytest.approx(0.1 + 3.0 * np.sin(0.5) / 4.0, abs=1e-14)
    assert abs(got[2] - (0.1 + 3.0 * np.sin(0.5 / 4.0))) > 1e-3


def test_bicycle_predict_wraps_heading():
    got = kernels.bicycle_predict([0.0, 0.0, np.pi - 0.01], [10.0, 0.5], 0.1, 2.0)
    ref = np.pi - 0.01 + 10.0 * 0.1 * np.sin(0.5) / 2.0 - 2 * np.pi
    assert -np.pi <= got[2] < np.pi
    assert got[2] == pytest.approx(ref, abs=1e-12)
    back = kernels.bicycle_predict([0.0, 0.0, -np.pi + 0.01], [-10.0, 0.5], 0.1, 2.0)
    assert back[2] == pytest.approx(-np.pi + 0.01 - 10.0 * 0.1 * np.sin(0.5) / 2.0 + 2 * np.pi, abs=1e-12)


def central_difference(f, x, h, angular_rows=()):
    x = np.asarray(x, dtype=float)
    cols = []
    for j in range(x.size):
        dx = np.zeros_like(x)
        dx[j] = h
        d = f(x + dx) - f(x - dx)
        for i in angular_rows:
            d[i] = _ref.wrap(d[i])
        cols.append(d / (2 * h))
    return np.stack(cols, axis=1)


@HYPOTHESIS
@given(st.tuples(coord, coord, heading), st.floats(1.0, 60.0), st.floats(-np.pi, np.pi, exclude_max=True))
def test_range_bearing_jacobians_match_finite_differences(pose, r, b):
    pose = np.array(pose)
    lm = pose[:2] + r * np.array([np.cos(pose[2] + b), np.sin(pose[2] + b)])
    z, hv, hf = kernels.range_bearing_jacobians(pose, lm)
    np.testing.assert_allclose(z, kernels.range_bearing(pose, lm), rtol=1e-14, atol=1e-14)
    assert z[0] == pytest.approx(r, rel=1e-10)
    assert abs(float(_ref.angle_diff(z[1], b))) < 1e-9
    fd_pose = central_difference(lambda p: kernels.range_bearing(p, lm), pose, 1e-5, angular_rows=(1,))
    fd_lm = central_difference(lambda m: kernels.range_bearing(pose, m), lm, 1e-5, angular_rows=(1,))
    np.testing.assert_allclose(hv, fd_pose, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(hf, fd_lm, rtol=1e-6, atol=1e-8)
    # and the analytic references the filterpy parity uses
    np.testing.assert_allclose(hv, _ref.h_pose_jacobian(pose, lm), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(hf, _ref.h_landmark_jacobian(pose, lm), rtol=1e-12, atol=1e-15)


@HYPOTHESIS
@given(
    st.tuples(coord, coord, heading),
    st.floats(-10.0, 10.0),
    st.floats(-1.2, 1.2),
    st.floats(1e-3, 1.0),
    st.floats(0.5, 10.0),
)
def test_bicycle_jacobians_match_finite_differences(pose, speed, steer, dt, wheelbase):
    pose = np.array(pose)
    u = np.array([speed, steer])
    gv, gu = kernels.bicycle_jacobians(pose, u, dt, wheelbase)
    fd_pose = central_difference(lambda p: kernels.bicycle_predict(p, u, dt, wheelbase), pose, 1e-6, angular_rows=(2,))
    fd_u = central_difference(lambda c: kernels.bicycle_predict(pose, c, dt, wheelbase), u, 1e-6, angular_rows=(2,))
    np.testing.assert_allclose(gv, fd_pose, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(gu, fd_u, rtol=1e-6, atol=1e-7)
    ref_gv, ref_gu = _ref.bicycle_jacobians(pose, u, dt, wheelbase)
    np.testing.assert_allclose(gv, ref_gv, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(gu, ref_gu, rtol=1e-12, atol=1e-15)


def test_wrap_angle_arrays_match_numpy():
    rng = np.random.default_rng(5)
    a = np.concatenate([rng.uniform(-50, 50, 1000), [np.pi, -np.pi, 3 * np.pi, -3 * np.pi, 0.0, 1e6]])
    got = kernels.wrap_angle(a)
    assert ((got >= -np.pi) & (got < np.pi)).all()
    np.testing.assert_allclose(_ref.angle_diff(got, a), 0.0, atol=1e-9)
    assert got[1000] == -np.pi and got[1001] == -np.pi
    inside = np.abs(a) < 3.0
    np.testing.assert_array_equal(got[inside], a[inside])  # in range: unchanged, bit for bit
    m = kernels.wrap_angle(a.reshape(2, -1)[:, :500])
    assert m.shape == (2, 500)


def test_wrap_angle_scalar():
    assert kernels.wrap_angle(3 * np.pi / 2) == pytest.approx(-np.pi / 2, abs=1e-12)
    assert isinstance(kernels.wrap_angle(0.5), float)


# -- resampling -----------------------------------------------------------------------------------

FILTERPY_SCHEMES = {
    "systematic": fp_resampling.systematic_resample,
    "stratified": fp_resampling.stratified_resample,
    "multinomial": fp_resampling.multinomial_resample,
}


class UniformSupply:
    """Stands in for ``numpy.random.random`` inside filterpy.monte_carlo.resampling, serving a
    known array in order and counting what was consumed."""

    def __init__(self, uniforms):
        self.uniforms = np.asarray(uniforms, dtype=float)
        self.used = 0

    def __call__(self, size=None):
        n = 1 if size is None else int(size)
        assert self.used + n <= self.uniforms.size, "filterpy asked for more uniforms than supplied"
        out = self.uniforms[self.used : self.used + n].copy()
        self.used += n
        return float(out[0]) if size is None else out


def random_weights(rng, n, kind):
    if kind == "flat":
        w = rng.uniform(0.5, 1.5, n)
    elif kind == "peaked":
        w = np.exp(rng.normal(0.0, 3.0, n))
    elif kind == "sparse":
        w = rng.uniform(0.0, 1.0, n) * (rng.uniform(size=n) < 0.2)
        w[rng.integers(n)] += 1.0
    else:  # one particle dominates
        w = np.full(n, 1e-6)
        w[rng.integers(n)] = 1.0
    return w / w.sum()


WEIGHT_KINDS = ("flat", "peaked", "sparse", "dominant")


@pytest.mark.parametrize("scheme", sorted(FILTERPY_SCHEMES))
def test_resample_matches_filterpy_exactly(scheme, monkeypatch):
    rng = np.random.default_rng(sorted(FILTERPY_SCHEMES).index(scheme) + 100)
    for trial in range(400):
        n = int(rng.choice([1, 2, 3, 7, 10, 64, 100, 257, 1000]))
        w = random_weights(rng, n, WEIGHT_KINDS[trial % 4])
        supply = UniformSupply(rng.uniform(size=n))
        monkeypatch.setattr(fp_resampling, "random", supply)
        ref = FILTERPY_SCHEMES[scheme](w)
        used = supply.uniforms[: supply.used]
        assert supply.used == (1 if scheme == "systematic" else n)
        got = kernels.resample(w, scheme, used)
        assert got.shape == (n,)
        np.testing.assert_array_equal(got, ref, err_msg=f"{scheme}, trial {trial}, n={n}")


def corrected_residual_resample(weights, uniforms):
    """Residual resampling (Liu and Chen 1998) as filterpy intends it.

    filterpy 2.0.0's ``residual_resample`` (like 1.4.5's) computes the residuals as
    ``weights - num_copies`` instead of ``N * weights - num_copies``: for every particle with
    a copy the "residual" is negative, the normalised residuals do not form a distribution and
    ``searchsorted`` runs on a non-monotonic cumulative sum (and divides by zero when the
    residuals sum to 0). It does consume ``N - sum(floor(N w))`` draws in order. This is the
    same algorithm with ``N * weights``.
    """
    w = np.asarray(weights, dtype=float)
    n = w.size
    num_copies = np.floor(n * w).astype(int)
    indexes = np.repeat(np.arange(n), num_copies)[:n]
    k = indexes.size
    if k == n:
        return indexes.astype(np.int64), 0
    residual = n * w - num_copies
    residual = residual / np.cumsum(residual)[-1]  # a sequential sum, as the Rust core does
    cumulative = np.cumsum(residual)
    cumulative[-1] = 1.0
    drawn = np.searchsorted(cumulative, np.asarray(uniforms[: n - k]))
    return np.concatenate([indexes, drawn]).astype(np.int64), n - k


def test_resample_residual_matches_corrected_reference():
    rng = np.random.default_rng(404)
    for trial in range(400):
        n = int(rng.choice([1, 2, 3, 7, 10, 64, 100, 257, 1000]))
        w = random_weights(rng, n, WEIGHT_KINDS[trial % 4])
        u = rng.uniform(size=n)
        ref, n_draws = corrected_residual_resample(w, u)
        got = kernels.resample(w, "residual", u[:n_draws])
        np.testing.assert_array_equal(got, ref, err_msg=f"trial {trial}, n={n}")
        counts = np.bincount(got, minlength=n)
        assert (counts >= np.floor(n * w)).all()


def test_filterpy_residual_resample_is_not_the_reference(monkeypatch):
    """Records why the residual scheme is not compared with filterpy: on a plain input
    filterpy's draw lands on a particle whose residual N w - floor(N w) is not the one the
    uniform selects."""
    w = np.array([0.45, 0.3, 0.15, 0.1])  # N w = [1.8, 1.2, 0.6, 0.4]: copies [1, 1, 0, 0]
    u = np.array([0.1, 0.5])  # residuals [0.8, 0.2, 0.6, 0.4] / 2: cdf [0.4, 0.5, 0.8, 1]
    monkeypatch.setattr(fp_resampling, "random", UniformSupply(u))
    filterpy_out = fp_resampling.residual_resample(w)
    ref, _ = corrected_residual_resample(w, u)
    np.testing.assert_array_equal(ref, [0, 1, 0, 1])
    np.testing.assert_array_equal(kernels.resample(w, "residual", u), [0, 1, 0, 1])
    assert not np.array_equal(filterpy_out, ref)


def test_resample_distribution_is_unbiased():
    """Each scheme's expected copy count is N w (checked over many draws)."""
    rng = np.random.default_rng(77)
    n = 20
    w = random_weights(rng, n, "peaked")
    for scheme in ("systematic", "stratified", "multinomial", "residual"):
        counts = np.zeros(n)
        reps = 3000
        for _ in range(reps):
            counts += np.bincount(kernels.resample(w, scheme, rng.uniform(size=n)), minlength=n)
        mean = counts / reps
        # multinomial has the largest variance: N w (1 - w) per rep
        se = np.sqrt(n * w * (1 - w) / reps) + 1e-12
        assert (np.abs(mean - n * w) <= 5 * se + 1e-9).all(), scheme


# -- FastSLAM 2.0 proposal samples -----------------------------------------------------------------


def _proposal_experiment(weighting, seed, n_particles=20000, n_final=1):
    """Map landmarks at the start pose (every particle identical), predict a few steps, then
    observe the mapped landmarks; returns the filter and the reference proposal."""
    motion_noise = np.array([0.6, np.deg2rad(6.0)])
    obs_noise = np.array([0.05, np.deg2rad(0.5)])
    wheelbase, dt, control = 4.0, 0.25, np.array([3.0, 0.05])
    slam = lsoslam.FastSlam2(
        n_particles=n_particles,
        seed=seed,
        neff_threshold=0.0,
        weighting=weighting,
        motion_noise=motion_noise,
        noise_dt=dt,  # the reference adds this noise per step of dt
        observation_noise=obs_noise,
        wheelbase=wheelbase,
        start_pose=[0.0, 0.0, 0.0],
    )
    first = np.array([[9.0, 0.5, 3.0], [11.0, -0.4, 8.0]])
    report = slam.update(first)
    assert report["n_new"] == 2 and report["n_known"] == 0
    np.testing.assert_array_equal(slam.particles, np.zeros((n_particles, 3)))

    # Reference, in numpy and filterpy only.
    r = np.diag(np.square(obs_noise))
    landmarks = []
    for rng_, b_, _ in first:
        m = np.array([rng_ * np.cos(b_), rng_ * np.sin(b_)])
        g = np.linalg.inv(_ref.h_landmark_jacobian(np.zeros(3), m))
        landmarks.append((m, g @ r @ g.T))
    np.testing.assert_allclose(slam.landmarks, [m for m, _ in landmarks], rtol=1e-12, atol=1e-12)
    pose, pv = np.zeros(3), np.zeros((3, 3))
    q = np.diag(np.square(motion_noise))
    for _ in range(6):
        slam.predict(control, dt)
        gv, gu = _ref.bicycle_jacobians(pose, control, dt, wheelbase)
        pv = gv @ pv @ gv.T + gu @ q @ gu.T
        pose = _ref.bicycle_predict(pose, control, dt, wheelbase)
    prior_pose, prior_cov = pose.copy(), pv.copy()
    offsets = [np.array([0.08, 0.02]), np.array([-0.05, -0.015])]
    obs = []
    for k in range(n_final):
        m, pf = landmarks[k]
        z = _ref.range_bearing(prior_pose, m) + offsets[k]
        obs.append([z[0], z[1], first[k, 2]])
        pose, pv = filterpy_pose_update(pose, pv, m, pf, z, obs_noise)
    before_update = slam.particles
    report = slam.update(np.array(obs))
    assert report["n_known"] == n_final and not report["resampled"]
    return slam, pose, pv, prior_pose, prior_cov, before_update


@pytest.mark.parametrize("n_final", [1, 2])
def test_fastslam2_proposal_samples_have_the_proposal_moments(n_final):
    n = 20000
    slam, mu, sigma, prior_mu, prior_sigma, before = _proposal_experiment("marginal", seed=11, n_particles=n, n_final=n_final)
    # Every particle was predicted identically: the prediction is the reference's.
    assert_pose_close(before[0], prior_mu, 1.0, rtol=1e-12)
    assert np.ptp(before, axis=0).max() == 0.0
    assert np.isfinite(slam.P).all()
    x = slam.particles
    d = x - mu
    d[:, 2] = _ref.wrap(d[:, 2])
    mean_d = d.mean(axis=0)
    # Mean: n (m - mu)' Sigma^-1 (m - mu) ~ chi2(3)
    stat = n * mean_d @ np.linalg.solve(sigma, mean_d)
    assert stat < chi2.ppf(1 - 1e-6, 3), f"sample mean off by chi2 statistic {stat:.1f}"
    # Covariance: whitened sample covariance ~ I (entries have s.e. ~ sqrt(2 / n) = 1%).
    ell = np.linalg.cholesky(sigma)
    white = np.linalg.solve(ell, np.linalg.solve(ell, (d.T @ d) / n).T)
    assert np.abs(white - np.eye(3)).max() < 0.05, white
    # The test can tell: the samples are not distributed as the prediction.
    dp = x - prior_mu
    dp[:, 2] = _ref.wrap(dp[:, 2])
    ellp = np.linalg.cholesky(prior_sigma)
    white_p = np.linalg.solve(ellp, np.linalg.solve(ellp, np.cov(dp.T, bias=True)).T)
    assert np.abs(white_p - np.eye(3)).max() > 0.3
    # Identical priors give identical marginal likelihoods: uniform weights.
    np.testing.assert_allclose(slam.weights, 1.0 / n, rtol=1e-12)


def test_fastslam2_weighting_changes_weights_not_samples():
    """The proposal draw does not depend on the weighting; with weighting="sample" the weights
    are likelihood * prior / proposal at each sample and so vary between particles."""
    a, *_ = _proposal_experiment("marginal", seed=5, n_particles=2000)
    b, *_ = _proposal_experiment("sample", seed=5, n_particles=2000)
    np.testing.assert_array_equal(a.particles, b.particles)
    assert np.ptp(b.weights) > 0
    assert 0.5 * 2000 < b.neff <= 2000
