//! FastSLAM 1.0's prediction over several control steps at once, with the per-step estimate.
//!
//! Between two observation updates every FastSLAM 1.0 particle moves on its own (its noisy
//! controls come from its own keyed stream), so a run of steps can be done particle by
//! particle, in fixed chunks of particles, in parallel: one fork per run of steps instead of
//! one per step. The estimate of each step is accumulated on the way as weighted moments
//! about a reference pose (particle 0's pose at that step, computed first), per chunk, and
//! the chunks are combined in order: the same bits on any number of threads, and the same as
//! predicting one step at a time.

use nalgebra::Matrix3;

use crate::math::angle::{wrap_angle, wrap_angle_lanes};
use crate::Pose;

/// Weighted sums over particles about a reference pose `r`: the weight, the offsets
/// `dx, dy`, the heading's sine and cosine, the heading offset `h = wrap(phi - r_phi)` and
/// the products of `dx, dy, h`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct PoseMoments {
    w: f64,
    x: f64,
    y: f64,
    sin: f64,
    cos: f64,
    h: f64,
    xx: f64,
    xy: f64,
    yy: f64,
    xh: f64,
    yh: f64,
    hh: f64,
}

impl PoseMoments {
    /// Adds another chunk's sums.
    pub fn combine(&mut self, o: &Self) {
        self.w += o.w;
        self.x += o.x;
        self.y += o.y;
        self.sin += o.sin;
        self.cos += o.cos;
        self.h += o.h;
        self.xx += o.xx;
        self.xy += o.xy;
        self.yy += o.yy;
        self.xh += o.xh;
        self.yh += o.yh;
        self.hh += o.hh;
    }

    /// The weighted mean pose (circular mean heading) and the weighted spread about it,
    /// `sum w d d' / sum w` with `d = [x - mean_x, y - mean_y, wrap(phi - mean_phi)]`.
    ///
    /// From the sums about `r`: with `m` the mean offset and `c = wrap(mean_phi - r_phi)`,
    /// `E[(dx - m_x)(h - c)] = E[dx h] - m_x E[h]` and `E[(h - c)^2] = E[h^2] - 2 c E[h] + c^2`
    /// (exact while the headings lie within pi of `r`, as a particle cloud's do).
    pub fn estimate(&self, reference: &Pose) -> (Pose, Matrix3<f64>) {
        let w = self.w;
        let (mx, my, mh) = (self.x / w, self.y / w, self.h / w);
        let heading = crate::math::trig::atan2(self.sin, self.cos);
        let c = wrap_angle(heading - reference[2]);
        let xx = self.xx / w - mx * mx;
        let xy = self.xy / w - mx * my;
        let yy = self.yy / w - my * my;
        let xh = self.xh / w - mx * mh;
        let yh = self.yh / w - my * mh;
        let hh = self.hh / w - 2.0 * c * mh + c * c;
        #[rustfmt::skip]
        let cov = Matrix3::new(
            xx, xy, xh,
            xy, yy, yh,
            xh, yh, hh,
        );
        let mean = Pose::new(reference[0] + mx, reference[1] + my, heading);
        (mean, cov)
    }
}

/// [`PoseMoments`] of `L` lanes side by side: [`LaneMoments::add`] takes one particle per
/// lane, each lane summing its particles in the order given, with no dependence between the
/// lanes (so the sums vectorise); [`LaneMoments::total`] adds the lanes in lane order. For
/// fixed lanes the result is a fixed function of the particles: the same bits wherever the
/// lanes are computed.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LaneMoments<const L: usize> {
    sums: [[f64; L]; 12],
}

impl<const L: usize> Default for LaneMoments<L> {
    fn default() -> Self {
        Self {
            sums: [[0.0; L]; 12],
        }
    }
}

impl<const L: usize> LaneMoments<L> {
    /// Adds lane `l`'s particle `[x[l], y[l], phi[l]]` (heading sine and cosine `sin[l]`,
    /// `cos[l]`) with weight `w[l]` to lane `l`: the weight, `w dx`, `w dy`, `w sin`, `w cos`,
    /// `w h` and the products `w dx dx`, ..., `w h h`, with `h = wrap(phi - r_phi)`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &mut self,
        reference: &Pose,
        x: &[f64; L],
        y: &[f64; L],
        phi: &[f64; L],
        sin: &[f64; L],
        cos: &[f64; L],
        w: &[f64; L],
    ) {
        let mut offsets = [0.0; L];
        for l in 0..L {
            offsets[l] = phi[l] - reference[2];
        }
        let h = wrap_angle_lanes(offsets);
        let s = &mut self.sums;
        for l in 0..L {
            let dx = x[l] - reference[0];
            let dy = y[l] - reference[1];
            let (h, w) = (h[l], w[l]);
            s[0][l] += w;
            s[1][l] += w * dx;
            s[2][l] += w * dy;
            s[3][l] += w * sin[l];
            s[4][l] += w * cos[l];
            s[5][l] += w * h;
            s[6][l] += w * dx * dx;
            s[7][l] += w * dx * dy;
            s[8][l] += w * dy * dy;
            s[9][l] += w * dx * h;
            s[10][l] += w * dy * h;
            s[11][l] += w * h * h;
        }
    }

    /// The lanes' sums added in lane order.
    pub fn total(&self) -> PoseMoments {
        let t = |k: usize| self.sums[k].iter().fold(0.0, |acc, v| acc + v);
        PoseMoments {
            w: t(0),
            x: t(1),
            y: t(2),
            sin: t(3),
            cos: t(4),
            h: t(5),
            xx: t(6),
            xy: t(7),
            yy: t(8),
            xh: t(9),
            yh: t(10),
            hh: t(11),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::Vector3;

    #[test]
    fn moments_about_any_nearby_reference_give_the_definition() {
        let poses: Vec<Pose> = (0..9)
            .map(|i| {
                let f = f64::from(i);
                // Headings straddling the branch cut.
                Pose::new(
                    3.0 + 0.2 * f,
                    -1.0 + 0.05 * f * f,
                    wrap_angle(3.0 + 0.04 * f),
                )
            })
            .collect();
        let w: Vec<f64> = (0..9).map(|i| 1.0 + f64::from(i % 4)).collect();
        let total: f64 = w.iter().sum();
        let (mut x, mut y, mut s, mut c) = (0.0, 0.0, 0.0, 0.0);
        for (p, wi) in poses.iter().zip(&w) {
            x += wi * p[0] / total;
            y += wi * p[1] / total;
            s += wi * p[2].sin() / total;
            c += wi * p[2].cos() / total;
        }
        let heading = s.atan2(c);
        let mut expected = Matrix3::zeros();
        for (p, wi) in poses.iter().zip(&w) {
            let d = Vector3::new(p[0] - x, p[1] - y, wrap_angle(p[2] - heading));
            expected += d * d.transpose() * (wi / total);
        }
        for reference in [poses[0], poses[5], Pose::new(2.0, 0.0, -3.1)] {
            // Four lanes (the ninth particle alone in the last group, beside weight-0 lanes),
            // and the lanes' totals combined as chunks are.
            let mut m = PoseMoments::default();
            for (group, ws) in poses.chunks(4).zip(w.chunks(4)) {
                let mut lanes = LaneMoments::<4>::default();
                let mut v = [[0.0; 4]; 6];
                for (l, (p, wi)) in group.iter().zip(ws).enumerate() {
                    let (sin, cos) = crate::math::trig::sin_cos(p[2]);
                    (v[0][l], v[1][l], v[2][l]) = (p[0], p[1], p[2]);
                    (v[3][l], v[4][l], v[5][l]) = (sin, cos, *wi);
                }
                lanes.add(&reference, &v[0], &v[1], &v[2], &v[3], &v[4], &v[5]);
                m.combine(&lanes.total());
            }
            let (mean, cov) = m.estimate(&reference);
            assert_relative_eq!(mean[0], x, epsilon = 1e-12);
            assert_relative_eq!(mean[1], y, epsilon = 1e-12);
            assert_relative_eq!(wrap_angle(mean[2] - heading), 0.0, epsilon = 1e-12);
            assert_relative_eq!(cov, expected, epsilon = 1e-12);
        }
    }
}
