//! Tall linear systems streamed row by row and reduced by QR, so that every
//! linear hand-eye method is linear in the number of stations.
//!
//! A method with `n` unknowns and one block of equations per motion or
//! station builds a matrix M (m x n, m ≫ n). Forming it whole and taking its
//! SVD would cost O(m n²) memory traffic at best and O(m²) for a full U;
//! forming MᵀM squares the condition number, which costs digits on the
//! 1e-12 exact cases. Instead the rows are pushed into a buffer and
//! periodically compressed: [R_prev; rows] = Q R_new, keeping only the
//! n x n triangle R. Because Q is orthogonal, RᵀR = MᵀM and R has the same
//! singular values and right singular vectors as M, so
//!
//! - a homogeneous system M v = 0 (|v| = 1) is solved by the right singular
//!   vector of R with the smallest singular value, and
//! - a least-squares problem min |M x − b| is solved by compressing the
//!   augmented [M | b] and back-solving the triangle,
//!
//! both to the accuracy of a direct SVD/QR of M (Golub & Van Loan,
//! "Matrix Computations", 4th ed., §5.3, updating QR factorisations).
use nalgebra::{DMatrix, DVector, SVD};

use super::HandEyeError;

/// Rows kept in the buffer before a QR compression, per unknown.
const ROWS_PER_UNKNOWN: usize = 16;

/// Convergence threshold of the SVD iterations: nalgebra's own default
/// (5 ε). With 1 ε its bidiagonal iteration can stop on a wrong answer
/// instead of failing: on a 12x12 Andreff triangle of the virtual rig it
/// moved two of the singular values by 1e-4 relative and X by 1.4 mm
/// (`every_method_is_stable_under_rounding_level_changes` in
/// `rig_comparison_tests.rs` keeps that case).
const SVD_EPS: f64 = 5.0 * f64::EPSILON;

/// A tall system of equations being accumulated.
#[derive(Debug, Clone)]
pub(crate) struct TallSystem {
    cols: usize,
    triangle: Option<DMatrix<f64>>,
    buffer: Vec<f64>,
}

impl TallSystem {
    /// An empty system with `cols` columns (unknowns, plus one for the
    /// right-hand side of a least-squares problem).
    pub(crate) fn new(cols: usize) -> Self {
        Self {
            cols,
            triangle: None,
            buffer: Vec::with_capacity(cols * cols * ROWS_PER_UNKNOWN),
        }
    }

    /// Appends one equation (its coefficients, `cols` of them).
    pub(crate) fn push_row(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), self.cols);
        self.buffer.extend_from_slice(row);
        if self.buffer.len() >= self.cols * self.cols * ROWS_PER_UNKNOWN {
            self.compress();
        }
    }

    fn compress(&mut self) {
        let new_rows = self.buffer.len() / self.cols;
        if new_rows == 0 {
            return;
        }
        let old_rows = self.triangle.as_ref().map_or(0, |t| t.nrows());
        let mut m = DMatrix::zeros(old_rows + new_rows, self.cols);
        if let Some(t) = &self.triangle {
            m.view_mut((0, 0), (old_rows, self.cols)).copy_from(t);
        }
        for (k, row) in self.buffer.chunks_exact(self.cols).enumerate() {
            for (j, v) in row.iter().enumerate() {
                m[(old_rows + k, j)] = *v;
            }
        }
        self.buffer.clear();
        self.triangle = Some(m.qr().r());
    }

    /// The square n x n triangle with RᵀR = MᵀM (zero rows padded).
    fn square_triangle(mut self) -> DMatrix<f64> {
        self.compress();
        let mut square = DMatrix::zeros(self.cols, self.cols);
        if let Some(t) = &self.triangle {
            let k = t.nrows().min(self.cols);
            square
                .view_mut((0, 0), (k, self.cols))
                .copy_from(&t.view((0, 0), (k, self.cols)));
        }
        square
    }

    /// All right singular vectors of M (rows of Vᵀ) and the singular
    /// values, both in descending order of the singular values.
    pub(crate) fn right_singular_vectors(
        self,
    ) -> Result<(DMatrix<f64>, DVector<f64>), HandEyeError> {
        let square = self.square_triangle();
        if !square.iter().all(|v| v.is_finite()) {
            return Err(HandEyeError::NotFinite);
        }
        let svd = SVD::try_new(square, false, true, SVD_EPS, 0)
            .ok_or(HandEyeError::Singular("the SVD did not converge"))?;
        let v_t = svd
            .v_t
            .ok_or(HandEyeError::Singular("no right singular vectors"))?;
        Ok((v_t, svd.singular_values))
    }

    /// The unit vector v minimising |M v| and all singular values of M in
    /// descending order.
    pub(crate) fn null_vector(self) -> Result<(DVector<f64>, DVector<f64>), HandEyeError> {
        let cols = self.cols;
        let (v_t, singular) = self.right_singular_vectors()?;
        Ok((v_t.row(cols - 1).transpose(), singular))
    }

    /// The least-squares solution x of [M | b]: the last column is the
    /// right-hand side. Refuses a rank-deficient M (relative singular value
    /// below `rcond`) with `what` as the reason.
    pub(crate) fn least_squares(
        self,
        rcond: f64,
        what: &'static str,
    ) -> Result<DVector<f64>, HandEyeError> {
        let n = self.cols - 1;
        let square = self.square_triangle();
        if !square.iter().all(|v| v.is_finite()) {
            return Err(HandEyeError::NotFinite);
        }
        let r = square.view((0, 0), (n, n)).into_owned();
        let z = square.view((0, n), (n, 1)).into_owned();
        let svd = SVD::try_new(r, true, true, SVD_EPS, 0)
            .ok_or(HandEyeError::Singular("the SVD did not converge"))?;
        let max = svd.singular_values.max();
        let min = svd.singular_values.min();
        if max.is_nan() || max <= 0.0 || min <= rcond * max {
            return Err(HandEyeError::Singular(what));
        }
        let x = svd
            .solve(&z, 0.0)
            .map_err(|_| HandEyeError::Singular(what))?;
        Ok(x.column(0).into_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn streamed_least_squares_matches_the_direct_solution() {
        // 5000 rows force many compressions; the exact right-hand side makes
        // the solution exact up to rounding (1e-12 relative).
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let truth = [1.5, -2.0, 0.25];
        let mut system = TallSystem::new(4);
        for _ in 0..5000 {
            let a: Vec<f64> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
            let b: f64 = a.iter().zip(truth).map(|(x, t)| x * t).sum();
            system.push_row(&[a[0], a[1], a[2], b]);
        }
        let x = system.least_squares(1e-12, "test").unwrap();
        for (x, t) in x.iter().zip(truth) {
            assert!((x - t).abs() < 1e-12, "expected {t}, got {x}");
        }
    }

    #[test]
    fn null_vector_of_a_rank_deficient_system() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let v = DVector::from_vec(vec![1.0, 2.0, -2.0]).normalize();
        let mut system = TallSystem::new(3);
        for _ in 0..1000 {
            // Rows orthogonal to v.
            let a = DVector::from_fn(3, |_, _| rng.random_range(-1.0..1.0));
            let a = &a - &v * v.dot(&a);
            system.push_row(a.as_slice());
        }
        let (null, sv) = system.null_vector().unwrap();
        assert!((null.dot(&v).abs() - 1.0).abs() < 1e-14);
        assert!(sv[2] < 1e-12 * sv[0]);
    }

    #[test]
    fn rank_deficient_least_squares_is_refused() {
        let mut system = TallSystem::new(3);
        for k in 0..10 {
            system.push_row(&[k as f64, 2.0 * k as f64, 1.0]);
        }
        assert_eq!(
            system.least_squares(1e-10, "collinear"),
            Err(HandEyeError::Singular("collinear"))
        );
    }
}
