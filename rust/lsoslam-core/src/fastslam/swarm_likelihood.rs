//! The swarm's fitness evaluated many candidate poses at a time: the log-likelihood
//! `sum_k log N(z_k - h(pose, m_k); 0, S_k)`, `S_k = Hf Pf Hf' + R`, of one particle's
//! associated observations under its own map (the paper's Section 4; Bailey's
//! `likelihood_given_xv`), for the range-bearing sensor of eq. (15).
//!
//! Per update, every particle's associated landmarks (mean, covariance) and measurements are
//! gathered once into [`Gathered`], so no candidate walks a map. Candidates are then evaluated
//! [`LANES`] at a time, one landmark after another, every step an operation on a fixed-size
//! array of lanes that the compiler keeps in vector registers. Per candidate and landmark the
//! work is one square root, one division, one atan2 (the crate's branch-free one) and one
//! wrap (by selections); per candidate, one division and one logarithm:
//!
//! - `Hf = diag(1, 1/d) Rot`, so `Hf Pf Hf'` is `Pf` turned into the landmark's direction,
//!   written from `(dx, dy)` and `1/q = 1/d^2` without forming `Hf`;
//! - `sum_k r_k' S_k^-1 r_k = sum_k n_k / det_k` is kept as one fraction `N / D`
//!   (`D = prod_k det_k`), and `sum_k log det_k = log D`: one division and one logarithm per
//!   candidate, the logarithm fdlibm's in lanes ([`crate::math::log`]). When `D` leaves the
//!   normal range (many landmarks), the candidate is redone term by term.
//!
//! The value differs from the factor-by-factor sum only by rounding. Each lane is a pure
//! function of its candidate (padding lanes are copies), so how the candidates are grouped,
//! split over threads or padded changes no bit.

// Lane loops index several arrays by the lane: the form the compiler vectorises.
#![allow(clippy::needless_range_loop)]

use nalgebra::Matrix2;

use super::association::Associated;
use super::map::LandmarkMap;
use crate::math::angle::wrap_angle_lanes;
use crate::math::log::ln_lanes;
use crate::math::trig::atan2_lanes;
#[cfg(test)]
use crate::Pose;

/// Candidates per group: four AVX2 registers' worth of doubles, enough independent work to
/// hide the latency of the divisions and the square root (measured: 8 and 4 lanes cost 10%
/// and 45% more instructions).
pub(crate) const LANES: usize = 16;

/// `ln(2 pi)`: the normaliser of a 2-D Gaussian is `-(ln(2 pi) + ln(det) / 2)`.
const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// One associated observation of one particle: the landmark's mean and covariance
/// `[[a, b], [b, e]]` and the measurement `(range, bearing)`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Row {
    mx: f64,
    my: f64,
    a: f64,
    b: f64,
    e: f64,
    range: f64,
    bearing: f64,
}

/// Landmark `k` of every lane, one array per field (so each step of the kernel is one
/// operation across the lanes).
struct RowLanes<const L: usize> {
    mx: [f64; L],
    my: [f64; L],
    a: [f64; L],
    b: [f64; L],
    e: [f64; L],
    range: [f64; L],
    bearing: [f64; L],
}

impl<const L: usize> RowLanes<L> {
    #[inline(always)]
    fn gather(rows: &[Row], starts: &[usize; L], k: usize) -> Self {
        let mut g = Self::broadcast(&Row::default());
        for l in 0..L {
            let r = &rows[starts[l] + k];
            g.mx[l] = r.mx;
            g.my[l] = r.my;
            g.a[l] = r.a;
            g.b[l] = r.b;
            g.e[l] = r.e;
            g.range[l] = r.range;
            g.bearing[l] = r.bearing;
        }
        g
    }

    #[inline(always)]
    fn broadcast(r: &Row) -> Self {
        Self {
            mx: [r.mx; L],
            my: [r.my; L],
            a: [r.a; L],
            b: [r.b; L],
            e: [r.e; L],
            range: [r.range; L],
            bearing: [r.bearing; L],
        }
    }
}

/// The observation noise's entries (symmetrised).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Noise {
    r00: f64,
    r01: f64,
    r11: f64,
}

impl Noise {
    pub(crate) fn new(r: &Matrix2<f64>) -> Self {
        Self {
            r00: r[(0, 0)],
            r01: 0.5 * (r[(0, 1)] + r[(1, 0)]),
            r11: r[(1, 1)],
        }
    }
}

/// The rows of one particle's associated observations, in the association's order.
pub(crate) fn rows_of<'a>(
    map: &'a LandmarkMap,
    assoc: &'a Associated,
) -> impl Iterator<Item = Row> + 'a {
    assoc.known.iter().map(move |(z, slot)| {
        let lm = &map[*slot];
        Row {
            mx: lm.mean[0],
            my: lm.mean[1],
            a: lm.cov[(0, 0)],
            b: 0.5 * (lm.cov[(0, 1)] + lm.cov[(1, 0)]),
            e: lm.cov[(1, 1)],
            range: z[0],
            bearing: z[1],
        }
    })
}

/// Every particle's rows, gathered once per update: particle `i` owns
/// `rows[starts[i]..starts[i + 1]]`.
pub(crate) struct Gathered {
    starts: Vec<usize>,
    rows: Vec<Row>,
}

impl Gathered {
    /// The rows of `maps[i]` under `associations[i]`, for every particle.
    pub(crate) fn new<'m>(
        maps: impl Iterator<Item = &'m LandmarkMap>,
        associations: &[&Associated],
    ) -> Self {
        let total = associations.iter().map(|a| a.known.len()).sum();
        let mut starts = Vec::with_capacity(associations.len() + 1);
        let mut rows = Vec::with_capacity(total);
        starts.push(0);
        for (map, assoc) in maps.zip(associations) {
            rows.extend(rows_of(map, assoc));
            starts.push(rows.len());
        }
        Self { starts, rows }
    }

    /// Particle `owner`'s rows.
    #[cfg(test)]
    pub(crate) fn rows(&self, owner: usize) -> &[Row] {
        &self.rows[self.starts[owner]..self.starts[owner + 1]]
    }

    /// Every particle's rows, one after another.
    #[inline]
    pub(crate) fn all(&self) -> &[Row] {
        &self.rows
    }

    /// Where particle `owner`'s rows start in [`Gathered::all`], and how many it has.
    #[inline]
    pub(crate) fn span(&self, owner: usize) -> (usize, usize) {
        let start = self.starts[owner];
        (start, self.starts[owner + 1] - start)
    }
}

/// The log-likelihood of one pose (heading already wrapped): [`log_likelihood_lanes`] with
/// one lane.
#[cfg(test)]
pub(crate) fn log_likelihood(noise: &Noise, rows: &[Row], pose: &Pose) -> f64 {
    log_likelihood_lanes::<1>(
        noise,
        rows,
        [0],
        rows.len(),
        [pose[0]],
        [pose[1]],
        [pose[2]],
    )[0]
}

/// The log-likelihood of `L` poses (headings wrapped), lane `l` under the `count` rows from
/// `rows[starts[l]]`. `-inf` where an `S_k` is not positive definite (as a factor without a
/// density); NaN only from NaN input.
#[inline(always)]
pub(crate) fn log_likelihood_lanes<const L: usize>(
    noise: &Noise,
    rows: &[Row],
    starts: [usize; L],
    count: usize,
    x: [f64; L],
    y: [f64; L],
    heading: [f64; L],
) -> [f64; L] {
    sum_over_rows(
        noise,
        count,
        |k| RowLanes::gather(rows, &starts, k),
        [x, y, heading],
        |l| {
            let own = &rows[starts[l]..starts[l] + count];
            term_by_term(noise, own, x[l], y[l], heading[l])
        },
    )
}

/// [`log_likelihood_lanes`] with every lane on the same `rows` (the king's line search): each
/// row is broadcast instead of gathered lane by lane, the same values, so the same bits.
#[inline(always)]
pub(crate) fn log_likelihood_one_particle<const L: usize>(
    noise: &Noise,
    rows: &[Row],
    x: [f64; L],
    y: [f64; L],
    heading: [f64; L],
) -> [f64; L] {
    sum_over_rows(
        noise,
        rows.len(),
        |k| RowLanes::broadcast(&rows[k]),
        [x, y, heading],
        |l| term_by_term(noise, rows, x[l], y[l], heading[l]),
    )
}

/// The fraction of `count` landmarks' factors at the poses `[x, y, heading]`, landmark `k` of
/// every lane from `row(k)`, finished; a lane whose `D` is not a normal number is redone by
/// `fallback`.
#[inline(always)]
fn sum_over_rows<const L: usize>(
    noise: &Noise,
    count: usize,
    row: impl Fn(usize) -> RowLanes<L>,
    [x, y, heading]: [[f64; L]; 3],
    fallback: impl Fn(usize) -> f64,
) -> [f64; L] {
    let mut fraction = Fraction::<L>::new();
    for k in 0..count {
        let row = row(k);
        let position = position_part(noise, &row, &x, &y);
        fraction.add(&heading_part(&row, &position, &heading));
    }
    fraction.finish(count, fallback)
}

/// [`log_likelihood_lanes`] for `L` headings at one position `(x, y)` (the king's search along
/// the heading): the position's part is worked out once, with the same operations as in every
/// lane, so each lane has the bits [`log_likelihood_lanes`] gives it.
#[inline(always)]
pub(crate) fn log_likelihood_headings<const L: usize>(
    noise: &Noise,
    rows: &[Row],
    x: f64,
    y: f64,
    heading: [f64; L],
) -> [f64; L] {
    let mut fraction = Fraction::<L>::new();
    for row in rows {
        let one = position_part(noise, &RowLanes::broadcast(row), &[x], &[y]);
        let position = Position {
            range: [one.range[0]; L],
            direction: [one.direction[0]; L],
            s00: [one.s00[0]; L],
            s01: [one.s01[0]; L],
            s11: [one.s11[0]; L],
            det: [one.det[0]; L],
        };
        fraction.add(&heading_part(
            &RowLanes::broadcast(row),
            &position,
            &heading,
        ));
    }
    // One denominator for every lane: its logarithm once.
    let shared = fraction.log_denominator(0);
    fraction.finish_with(
        rows.len(),
        |_| shared,
        |l| term_by_term(noise, rows, x, y, heading[l]),
    )
}

/// What a landmark's factor takes from the position: range, world-frame direction and `S`.
struct Position<const L: usize> {
    range: [f64; L],
    direction: [f64; L],
    s00: [f64; L],
    s01: [f64; L],
    s11: [f64; L],
    det: [f64; L],
}

/// `S = Hf Pf Hf' + R` from the offset `(dx, dy)` to the landmark: with `c, s` the direction's
/// cosine and sine, `Rot Pf Rot'` has entries `(dx^2 a + 2 dx dy b + dy^2 e) / q`,
/// `(dx dy (e - a) + (dx^2 - dy^2) b) / q` and `(dy^2 a - 2 dx dy b + dx^2 e) / q`, and
/// `diag(1, 1/d)` scales the second row and column.
#[inline(always)]
fn position_part<const L: usize>(
    noise: &Noise,
    row: &RowLanes<L>,
    x: &[f64; L],
    y: &[f64; L],
) -> Position<L> {
    let mut dx = [0.0; L];
    let mut dy = [0.0; L];
    let mut p = Position {
        range: [0.0; L],
        direction: [0.0; L],
        s00: [0.0; L],
        s01: [0.0; L],
        s11: [0.0; L],
        det: [0.0; L],
    };
    for l in 0..L {
        let (a, b, e) = (row.a[l], row.b[l], row.e[l]);
        dx[l] = row.mx[l] - x[l];
        dy[l] = row.my[l] - y[l];
        let (xx, yy, xy) = (dx[l] * dx[l], dy[l] * dy[l], dx[l] * dy[l]);
        let q = xx + yy;
        let d = q.sqrt();
        let inv_d = 1.0 / d;
        let inv_q = inv_d * inv_d;
        let m00 = xx * a + 2.0 * xy * b + yy * e;
        let m01 = xy * (e - a) + (xx - yy) * b;
        let m11 = yy * a - 2.0 * xy * b + xx * e;
        let s00 = m00 * inv_q + noise.r00;
        let s01 = m01 * (inv_q * inv_d) + noise.r01;
        let s11 = m11 * (inv_q * inv_q) + noise.r11;
        p.range[l] = d;
        p.s00[l] = s00;
        p.s01[l] = s01;
        p.s11[l] = s11;
        p.det[l] = s00 * s11 - s01 * s01;
    }
    p.direction = atan2_lanes(dy, dx);
    p
}

/// One landmark's quadratic-form numerator `n = [vr vb] adj(S) [vr vb]'` and `det S`, with
/// the residual `vr = z_r - d`, `vb = wrap(z_b - (direction - heading))`.
struct Term<const L: usize> {
    numerator: [f64; L],
    det: [f64; L],
    valid: [bool; L],
}

#[inline(always)]
fn heading_part<const L: usize>(row: &RowLanes<L>, p: &Position<L>, heading: &[f64; L]) -> Term<L> {
    // wrap(z_b - wrap(direction - heading)) is wrap((z_b + heading) - direction): one wrap.
    let mut turn = [0.0; L];
    for l in 0..L {
        turn[l] = (row.bearing[l] + heading[l]) - p.direction[l];
    }
    let vb = wrap_angle_lanes(turn);
    let mut t = Term {
        numerator: [0.0; L],
        det: p.det,
        valid: [false; L],
    };
    for l in 0..L {
        let vr = row.range[l] - p.range[l];
        t.numerator[l] =
            p.s11[l] * vr * vr - 2.0 * p.s01[l] * vr * vb[l] + p.s00[l] * vb[l] * vb[l];
        // As `Gaussian2::new`: S positive definite with a finite determinant.
        t.valid[l] = p.det[l] > 0.0 && p.s00[l] > 0.0 && p.det[l].is_finite();
    }
    t
}

/// `sum_k n_k / det_k` as `numerator / denominator`, the product of the determinants.
struct Fraction<const L: usize> {
    numerator: [f64; L],
    denominator: [f64; L],
    valid: [bool; L],
}

impl<const L: usize> Fraction<L> {
    fn new() -> Self {
        Self {
            numerator: [0.0; L],
            denominator: [1.0; L],
            valid: [true; L],
        }
    }

    #[inline(always)]
    fn add(&mut self, t: &Term<L>) {
        for l in 0..L {
            self.numerator[l] = self.numerator[l] * t.det[l] + t.numerator[l] * self.denominator[l];
            self.denominator[l] *= t.det[l];
            self.valid[l] &= t.valid[l];
        }
    }

    /// `-N / (2 D) - ln(D) / 2 - count ln(2 pi)`; lanes whose `D` is not a normal number
    /// (under- or overflow of the product) are redone by `fallback`.
    #[inline(always)]
    fn finish(&self, count: usize, fallback: impl Fn(usize) -> f64) -> [f64; L] {
        let log_d = ln_lanes(self.denominator);
        self.finish_with(count, |l| log_d[l], fallback)
    }

    /// `ln D` of lane `l` (garbage where `D` is not a positive normal number: that lane is
    /// redone).
    #[inline(always)]
    fn log_denominator(&self, l: usize) -> f64 {
        ln_lanes([self.denominator[l]])[0]
    }

    /// [`Fraction::finish`] with `ln D` of each lane from `log_d`.
    #[inline(always)]
    fn finish_with(
        &self,
        count: usize,
        log_d: impl Fn(usize) -> f64,
        fallback: impl Fn(usize) -> f64,
    ) -> [f64; L] {
        let constant = count as f64 * LN_2PI;
        let mut out = [0.0; L];
        for l in 0..L {
            let d = self.denominator[l];
            out[l] = if !self.valid[l] {
                f64::NEG_INFINITY
            } else if d.is_normal() && self.numerator[l].is_finite() {
                -0.5 * (self.numerator[l] / d) - 0.5 * log_d(l) - constant
            } else {
                fallback(l)
            };
        }
        out
    }
}

/// The log-likelihood summed factor by factor (one division and one logarithm per landmark),
/// for the candidates whose product of determinants leaves the normal range.
#[cold]
fn term_by_term(noise: &Noise, rows: &[Row], x: f64, y: f64, heading: f64) -> f64 {
    let mut total = 0.0;
    for row in rows {
        let lanes = RowLanes::broadcast(row);
        let p = position_part(noise, &lanes, &[x], &[y]);
        let t = heading_part(&lanes, &p, &[heading]);
        if !t.valid[0] {
            return f64::NEG_INFINITY;
        }
        total += -0.5 * (t.numerator[0] / t.det[0]) - 0.5 * t.det[0].ln() - LN_2PI;
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sixteen lanes, the one-particle and heading-only forms and one lane give the same bits
    /// for every candidate: random landmarks, covariances, measurements and poses (headings
    /// across the branch cut, residuals of any size).
    #[test]
    fn every_grouping_gives_the_same_bits() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut uniform = move || {
            state = crate::rng::mix64(state);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let noise = Noise::new(&Matrix2::new(0.01, 0.0, 0.0, 0.0003));
        for trial in 0..200 {
            let count = trial % 5;
            let rows: Vec<Row> = (0..16 * count)
                .map(|_| Row {
                    mx: 60.0 * uniform() - 30.0,
                    my: 60.0 * uniform() - 30.0,
                    a: 0.01 + uniform(),
                    b: 0.02 * uniform() - 0.01,
                    e: 0.01 + uniform(),
                    range: 30.0 * uniform(),
                    bearing: 6.4 * uniform() - 3.2,
                })
                .collect();
            let starts: [usize; LANES] = std::array::from_fn(|l| l * count);
            let x: [f64; LANES] = std::array::from_fn(|_| 10.0 * uniform() - 5.0);
            let y: [f64; LANES] = std::array::from_fn(|_| 10.0 * uniform() - 5.0);
            let h: [f64; LANES] =
                std::array::from_fn(|_| crate::wrap_angle(6.3 * uniform() - 3.15));
            let lanes = log_likelihood_lanes(&noise, &rows, starts, count, x, y, h);
            let own = &rows[..count];
            let headings = log_likelihood_headings(&noise, own, x[0], y[0], h);
            let one_particle = log_likelihood_one_particle(&noise, own, x, y, h);
            for l in 0..LANES {
                let rows_l = &rows[starts[l]..starts[l] + count];
                let one = log_likelihood(&noise, rows_l, &Pose::new(x[l], y[l], h[l]));
                assert_eq!(lanes[l].to_bits(), one.to_bits(), "trial {trial} lane {l}");
                let on_own = log_likelihood(&noise, own, &Pose::new(x[l], y[l], h[l]));
                assert_eq!(
                    one_particle[l].to_bits(),
                    on_own.to_bits(),
                    "trial {trial} lane {l}"
                );
                let at_first = log_likelihood(&noise, own, &Pose::new(x[0], y[0], h[l]));
                assert_eq!(
                    headings[l].to_bits(),
                    at_first.to_bits(),
                    "trial {trial} lane {l}"
                );
            }
        }
    }
}
