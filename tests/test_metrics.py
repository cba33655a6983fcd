"""lsoslam.metrics.pose_nees against its definition (eigenvalue condition, then a solve)."""

import numpy as np
import pytest

import lsoslam
from lsoslam import _core, metrics
from lsoslam.kernels import wrap_angle


def _nees_by_definition(err: np.ndarray, covs: np.ndarray) -> np.ndarray:
    finite = np.isfinite(covs).all(axis=(1, 2)) & np.isfinite(err).all(axis=1)
    eig = np.zeros((len(err), 3))
    eig[finite] = np.linalg.eigvalsh(covs[finite])
    ok = finite & (eig[:, 0] > 1e-12 * np.maximum(eig[:, -1], np.finfo(float).tiny))
    out = np.full(len(err), np.nan)
    out[ok] = np.einsum("ij,ij->i", err[ok], np.linalg.solve(covs[ok], err[ok][..., None])[..., 0])
    return out


def test_pose_nees_of_a_run_matches_the_definition(short_log):
    res = lsoslam.FastSlam2(20, seed=4).run(short_log)
    err = res.estimates - short_log.true_poses
    err[:, 2] = wrap_angle(err[:, 2])
    ours = metrics.pose_nees(short_log, res)
    reference = _nees_by_definition(err, res.covariances)
    np.testing.assert_array_equal(np.isnan(ours), np.isnan(reference))
    np.testing.assert_allclose(ours, reference, rtol=1e-10, equal_nan=True)


def test_pose_nees_decides_singular_and_non_finite_covariances():
    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    spectra = [(2.0, 0.5, 0.01), (1.0, 1e-3, 1e-9), (1.0, 0.1, 1e-11), (1.0, 0.1, 1e-13), (1.0, 0.1, -1e-3), (1.0, 0.0, 0.0)]
    covs = np.stack([q @ np.diag(s) @ q.T for s in spectra] + [np.full((3, 3), np.nan), np.zeros((3, 3))])
    err = rng.normal(size=(len(covs), 3))
    ours = _core.pose_nees(err, covs)
    reference = _nees_by_definition(err, covs)
    np.testing.assert_array_equal(np.isnan(ours), [False, False, False, True, True, True, True, True])
    np.testing.assert_allclose(ours, reference, rtol=1e-6, equal_nan=True)


def test_pose_nees_kernel_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match=r"covariances: expected shape \(2, 3, 3\)"):
        _core.pose_nees(np.zeros((2, 3)), np.zeros((3, 3, 3)))
    with pytest.raises(ValueError, match=r"errors: expected shape \(n, 3\)"):
        _core.pose_nees(np.zeros((2, 2)), np.zeros((2, 3, 3)))
