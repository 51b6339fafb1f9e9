//! Scatter matrices S = Σ w r rᵀ of the algebraic conic fits, accumulated
//! row by row without allocation.
//!
//! Every fit of this module (point, corrected-point, line, point-line)
//! spends most of its time here, once per edge point or gradient pixel, so
//! the accumulation is written for the compiler: a fixed, fully unrolled
//! list of the 21 upper-triangle products instead of a nested loop.
//!
//! # Point rows as moments
//!
//! The point row of eq. (5), r = [x², xy, y², x, y, 1], has products
//! r_i r_j that are the monomials x^p y^q with p + q ≤ 4, and only 15 of
//! the 21 upper-triangle entries are distinct: S_point = Σ w r rᵀ is fully
//! given by the weighted moments m_pq = Σ w x^p y^q. [`PointMoments`]
//! accumulates those (9 products and 15 additions per point instead of 21
//! products and 21 additions) and expands them into a [`Scatter`].
//!
//! # Four rows at a time
//!
//! Both accumulators are generic over the [`Lane`] type: `f64` adds one
//! row per call, a [`Lanes4`] type four rows (four pixels) per call into
//! four sets of partial sums, which [`Scatter::reduce`] and
//! [`PointMoments::reduce`] add up in a fixed order (`lanes.rs`).

use nalgebra::Matrix6;

use super::lanes::{Lane, Lanes4};

/// The design row of eq. (5) for a (normalised) point.
#[inline]
pub fn point_row(x: f64, y: f64) -> [f64; 6] {
    [x * x, x * y, y * y, x, y, 1.0]
}

/// The (row, column) of each of the 21 upper-triangle entries, row-major.
const PAIRS: [(usize, usize); 21] = [
    (0, 0),
    (0, 1),
    (0, 2),
    (0, 3),
    (0, 4),
    (0, 5),
    (1, 1),
    (1, 2),
    (1, 3),
    (1, 4),
    (1, 5),
    (2, 2),
    (2, 3),
    (2, 4),
    (2, 5),
    (3, 3),
    (3, 4),
    (3, 5),
    (4, 4),
    (4, 5),
    (5, 5),
];

/// A symmetric 6x6 scatter matrix Σ w rrᵀ accumulated row by row (upper
/// triangle only; no allocation), one row per call (`T = f64`) or four
/// (`T: Lanes4`).
#[derive(Debug, Clone, Copy, Default)]
pub struct Scatter<T = f64> {
    upper: [T; 21],
    rows: usize,
}

impl<T: Lane> Scatter<T> {
    /// Adds the row `r` with weight `w`.
    #[inline(always)]
    pub fn add(&mut self, r: &[T; 6], w: T) {
        let [r0, r1, r2, r3, r4, r5] = *r;
        let [w0, w1, w2, w3, w4, w5] = r.map(|v| v * w);
        let u = &mut self.upper;
        // The 21 entries of PAIRS, written out (see the module essay).
        u[0] += w0 * r0;
        u[1] += w0 * r1;
        u[2] += w0 * r2;
        u[3] += w0 * r3;
        u[4] += w0 * r4;
        u[5] += w0 * r5;
        u[6] += w1 * r1;
        u[7] += w1 * r2;
        u[8] += w1 * r3;
        u[9] += w1 * r4;
        u[10] += w1 * r5;
        u[11] += w2 * r2;
        u[12] += w2 * r3;
        u[13] += w2 * r4;
        u[14] += w2 * r5;
        u[15] += w3 * r3;
        u[16] += w3 * r4;
        u[17] += w3 * r5;
        u[18] += w4 * r4;
        u[19] += w4 * r5;
        u[20] += w5 * r5;
        self.rows += 1;
    }

    /// Adds a row whose last entry is zero (the tangent rows of eq. 10):
    /// 15 products instead of 21.
    #[inline(always)]
    pub fn add_without_last(&mut self, r: &[T; 5], w: T) {
        let [r0, r1, r2, r3, r4] = *r;
        let [w0, w1, w2, w3, w4] = r.map(|v| v * w);
        let u = &mut self.upper;
        u[0] += w0 * r0;
        u[1] += w0 * r1;
        u[2] += w0 * r2;
        u[3] += w0 * r3;
        u[4] += w0 * r4;
        u[6] += w1 * r1;
        u[7] += w1 * r2;
        u[8] += w1 * r3;
        u[9] += w1 * r4;
        u[11] += w2 * r2;
        u[12] += w2 * r3;
        u[13] += w2 * r4;
        u[15] += w3 * r3;
        u[16] += w3 * r4;
        u[18] += w4 * r4;
        self.rows += 1;
    }
}

impl<T: Lanes4> Scatter<T> {
    /// The sum of the four lanes' matrices, as `rows` rows (the number of
    /// real pixels among the groups of four added).
    pub fn reduce(&self, rows: usize) -> Scatter {
        Scatter {
            upper: self.upper.map(T::sum),
            rows,
        }
    }
}

impl Scatter {
    /// Adds another scatter matrix (stacking design matrices, eq. 12).
    pub fn add_scatter(&mut self, other: &Scatter) {
        for (a, b) in self.upper.iter_mut().zip(other.upper.iter()) {
            *a += b;
        }
        self.rows += other.rows;
    }

    /// Number of rows added.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The full symmetric matrix.
    pub fn matrix(&self) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        for (&u, &(i, j)) in self.upper.iter().zip(PAIRS.iter()) {
            m[(i, j)] = u;
            m[(j, i)] = u;
        }
        m
    }
}

/// Weighted moments m_pq = Σ w x^p y^q, p + q ≤ 4, of point rows (see the
/// module essay).
#[derive(Debug, Clone, Copy, Default)]
pub struct PointMoments<T = f64> {
    /// [m00, m10, m01, m20, m11, m02, m30, m21, m12, m03, m40, m31, m22,
    /// m13, m04].
    m: [T; 15],
    rows: usize,
}

/// For each of [`PAIRS`] the index into [`PointMoments::m`] of the
/// monomial r_i r_j of the point row [x², xy, y², x, y, 1].
const POINT_MONOMIAL: [usize; 21] = [
    10, 11, 12, 6, 7, 3, // x⁴ x³y x²y² x³ x²y x²
    12, 13, 7, 8, 4, // x²y² xy³ x²y xy² xy
    14, 8, 9, 5, // y⁴ xy² y³ y²
    3, 4, 1, // x² xy x
    5, 2, // y² y
    0, // 1
];

impl<T: Lane> PointMoments<T> {
    /// Adds the point (x, y) (normalised coordinates) with weight `w`.
    #[inline(always)]
    pub fn add(&mut self, x: T, y: T, w: T) {
        let (wx, wy) = (w * x, w * y);
        let (wxx, wxy, wyy) = (wx * x, wx * y, wy * y);
        let (wxxx, wxxy, wxyy, wyyy) = (wxx * x, wxx * y, wxy * y, wyy * y);
        let terms = [
            w,
            wx,
            wy,
            wxx,
            wxy,
            wyy,
            wxxx,
            wxxy,
            wxyy,
            wyyy,
            wxxx * x,
            wxxx * y,
            wxxy * y,
            wxyy * y,
            wyyy * y,
        ];
        self.m = std::array::from_fn(|k| self.m[k] + terms[k]);
        self.rows += 1;
    }
}

impl<T: Lanes4> PointMoments<T> {
    /// The sum of the four lanes' moments, as `rows` points.
    pub fn reduce(&self, rows: usize) -> PointMoments {
        PointMoments {
            m: self.m.map(T::sum),
            rows,
        }
    }
}

impl PointMoments {
    /// The scatter matrix Σ w r rᵀ of the point rows.
    pub fn scatter(&self) -> Scatter {
        Scatter {
            upper: POINT_MONOMIAL.map(|k| self.m[k]),
            rows: self.rows,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_moments_equal_the_row_scatter() {
        let pts = [(0.3, -1.2, 0.5), (1.7, 0.4, 2.0), (-0.8, 0.9, 1.0)];
        let (mut direct, mut moments) = (Scatter::default(), PointMoments::default());
        for &(x, y, w) in &pts {
            direct.add(&point_row(x, y), w);
            moments.add(x, y, w);
        }
        let (a, b) = (direct.matrix(), moments.scatter().matrix());
        for (u, v) in a.iter().zip(b.iter()) {
            assert!((u - v).abs() <= 1e-12 * u.abs().max(1.0), "{a} {b}");
        }
        assert_eq!(moments.scatter().rows(), 3);
    }

    #[test]
    fn short_rows_equal_rows_with_a_zero() {
        let r = [0.5, -1.5, 2.0, 0.25, 3.0];
        let (mut a, mut b) = (Scatter::default(), Scatter::default());
        a.add(&[r[0], r[1], r[2], r[3], r[4], 0.0], 1.5);
        b.add_without_last(&r, 1.5);
        assert_eq!(a.matrix(), b.matrix());
        let mut c = a;
        c.add_scatter(&b);
        assert_eq!(c.matrix(), a.matrix() * 2.0);
        assert_eq!(c.rows(), 2);
    }
}
