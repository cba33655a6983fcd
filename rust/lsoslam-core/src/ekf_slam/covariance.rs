//! EKF-SLAM's covariance recursion on the dense joint covariance: prediction, the Joseph
//! update of one observation, augmentation by a new landmark. Shared by the filter and the
//! posterior Cramér-Rao bound, which runs the same recursion at the truth.

use nalgebra::{DMatrix, Dyn, Matrix2, Matrix2x3, Matrix3, OMatrix, U2};

use crate::models::MotionJacobians;

/// `P H'` of one observation: n x 2.
pub(crate) type Pht = OMatrix<f64, Dyn, U2>;

/// `(p + p') / 2`.
pub(super) fn symmetrised_dyn(p: &DMatrix<f64>) -> DMatrix<f64> {
    (p + p.transpose()) * 0.5
}

/// Bailey's `predict` on the covariance: `P_vv = G P_vv G' + Gu Q Gu'`, `P_vm = G P_vm`.
pub(crate) fn predict_covariance(p: &mut DMatrix<f64>, jac: &MotionJacobians, q: &Matrix2<f64>) {
    let g = jac.pose;
    let pvv: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
    let pvv = g * pvv * g.transpose() + jac.control * q * jac.control.transpose();
    p.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&((pvv + pvv.transpose()) * 0.5));
    let n = p.nrows();
    if n > 3 {
        let pvm = g * p.view((0, 3), (3, n - 3));
        p.view_mut((0, 3), (3, n - 3)).copy_from(&pvm);
        p.view_mut((3, 0), (n - 3, 3)).copy_from(&pvm.transpose());
    }
}

/// `S = H P H' + R` for the landmark at row `fm`, with `H = [Hv 0 .. Hf .. 0]`.
pub(super) fn innovation_covariance(
    p: &DMatrix<f64>,
    fm: usize,
    hv: &Matrix2x3<f64>,
    hf: &Matrix2<f64>,
    r: &Matrix2<f64>,
) -> Matrix2<f64> {
    let pvv: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
    let pvm = p.fixed_view::<3, 2>(0, fm).into_owned();
    let pmm: Matrix2<f64> = p.fixed_view::<2, 2>(fm, fm).into_owned();
    let cross = hv * pvm * hf.transpose();
    let s = hv * pvv * hv.transpose() + cross + cross.transpose() + hf * pmm * hf.transpose() + r;
    (s + s.transpose()) * 0.5
}

/// The covariance part of one EKF update (Probabilistic Robotics Table 10.1 lines 17-19 for
/// one feature), Joseph form: returns the gain `K` (n x 2) and `S^-1`, or `None` (untouched)
/// when `S` is not invertible.
pub(crate) fn update_covariance(
    p: &mut DMatrix<f64>,
    fm: usize,
    hv: &Matrix2x3<f64>,
    hf: &Matrix2<f64>,
    r: &Matrix2<f64>,
) -> Option<(Pht, Matrix2<f64>)> {
    let pht: Pht = p.columns(0, 3) * hv.transpose() + p.columns(fm, 2) * hf.transpose();
    let s = innovation_covariance(p, fm, hv, hf, r);
    let s_inv = s.try_inverse()?;
    let gain: Pht = &pht * s_inv;
    // (I - K H) P (I - K H)' + K R K' = P - K (P H')' - (P H') K' + K S K'.
    let kpt = &gain * pht.transpose();
    let ksk = &gain * s * gain.transpose();
    let updated = &*p - &kpt - kpt.transpose() + ksk;
    *p = symmetrised_dyn(&updated);
    Some((gain, s_inv))
}

/// Bailey's `augment` on the covariance: `P_mm = Gv P_vv Gv' + Gz R Gz'`, `P_mx = Gv P_v.`.
pub(crate) fn augment_covariance(
    p: &mut DMatrix<f64>,
    gv: &Matrix2x3<f64>,
    gz: &Matrix2<f64>,
    r: &Matrix2<f64>,
) {
    let n = p.nrows();
    let pvv: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
    let pmm = gv * pvv * gv.transpose() + gz * r * gz.transpose();
    let pmx = gv * p.rows(0, 3);
    let old = std::mem::replace(p, DMatrix::zeros(0, 0));
    *p = old.resize(n + 2, n + 2, 0.0);
    p.view_mut((n, 0), (2, n)).copy_from(&pmx);
    p.view_mut((0, n), (n, 2)).copy_from(&pmx.transpose());
    p.fixed_view_mut::<2, 2>(n, n)
        .copy_from(&((pmm + pmm.transpose()) * 0.5));
}
