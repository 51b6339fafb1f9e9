//! The inverse normal matrix (JᵀJ)⁻¹ of a least-squares fit with column
//! equilibration, for parameter covariances Σ = s² (JᵀJ)⁻¹ when the
//! parameters have wildly different scales (focal lengths in pixels next
//! to k3 multiplying r⁶ ~ 10⁻⁸). Shared by `calibration.rs` and
//! `stereo_calibration.rs`.

use nalgebra::DMatrix;

/// (JᵀJ)⁻¹ computed on column-equilibrated J (J D with D = 1/‖J_j‖), and
/// the condition number of the equilibrated JᵀJ. Without the scaling the
/// columns of fx (~0.3 px/px) and k3 (~10⁻² px) differ by so many orders
/// of magnitude that a rank test on the raw JᵀJ calls well-determined
/// parameters unobservable. Directions with eigenvalue below 1e-14 of the
/// largest get infinite variance.
pub fn scaled_inverse_normal_matrix(jacobian: &DMatrix<f64>) -> (DMatrix<f64>, f64) {
    let n = jacobian.ncols();
    let scale: Vec<f64> = (0..n)
        .map(|j| {
            let norm = jacobian.column(j).norm();
            if norm > 0.0 {
                1.0 / norm
            } else {
                1.0
            }
        })
        .collect();
    let mut scaled = jacobian.clone();
    for (j, s) in scale.iter().enumerate() {
        scaled.column_mut(j).scale_mut(*s);
    }
    let eig = (scaled.transpose() * &scaled).symmetric_eigen();
    let max = eig.eigenvalues.iter().copied().fold(0.0f64, f64::max);
    let min = eig
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let condition = if min > 0.0 { max / min } else { f64::INFINITY };
    let mut inv = DMatrix::zeros(n, n);
    for k in 0..n {
        let lambda = eig.eigenvalues[k];
        let w = if lambda > 1e-14 * max && max > 0.0 {
            1.0 / lambda
        } else {
            f64::INFINITY
        };
        let v = eig.eigenvectors.column(k);
        for i in 0..n {
            for j in 0..n {
                let term = v[i] * v[j];
                if term != 0.0 {
                    inv[(i, j)] += w * term * scale[i] * scale[j];
                }
            }
        }
    }
    (inv, condition)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn badly_scaled_columns_are_inverted_and_null_directions_flagged() {
        // Columns 1e6 apart in scale: the raw JᵀJ has a condition number
        // of 1e12+, the equilibrated one is tiny.
        let j = DMatrix::from_row_slice(3, 2, &[1e3, 1e-3, 2e3, -1e-3, 0.0, 2e-3]);
        let (inv, condition) = scaled_inverse_normal_matrix(&j);
        let exact = (j.transpose() * &j).try_inverse().unwrap();
        for (a, b) in inv.iter().zip(exact.iter()) {
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-300), "{a} vs {b}");
        }
        assert!(condition < 10.0, "condition {condition}");
        let rank1 = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        let (inv, condition) = scaled_inverse_normal_matrix(&rank1);
        assert!(condition.is_infinite() && inv[(0, 0)].is_infinite());
    }
}
