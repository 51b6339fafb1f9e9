//! Centre uncertainty of an algebraic conic fit, from its own residuals.
//!
//! # Model
//!
//! An algebraic fit minimises ‖Mθ‖² = θᵀSθ over the direction of θ (its
//! scale is fixed by a constraint and does not matter). To first order a
//! perturbation of the data moves θ only orthogonally to θ; with
//! U (6x5) an orthonormal basis of θ⊥ and residual rows of equal variance
//! σ², the covariance of θ is
//!
//! ```text
//! Σθ = σ² U (UᵀSU)⁻¹ Uᵀ,     σ² = ‖Mθ‖² / (rows − 5)
//! ```
//!
//! (the classical linear least-squares covariance on the 5-dimensional
//! manifold of conics; Kanatani's first-order analysis). The centre
//! c = (x0, y0) solves [2A B; B 2C] c = −(D, E)ᵀ; with Δ = 4AC − B² its
//! Jacobian J = ∂c/∂θ is
//!
//! ```text
//! ∂x0/∂(A,B,C,D,E,F) = (−4C x0, E + 2B x0, −2D − 4A x0, −2C, B, 0)/Δ
//! ∂y0/∂(A,B,C,D,E,F) = (−2E − 4C y0, D + 2B y0, −4A y0, B, −2A, 0)/Δ
//! ```
//!
//! and Σc = J Σθ Jᵀ. J is homogeneous of degree −1 in θ and Σθ of
//! degree 2, so Σc does not depend on the scale of θ. U is the Householder
//! reflection mapping θ/‖θ‖ to a unit vector e_k, without θ's column.
//!
//! The *reported* 1-sigma is σ_c = sqrt(trace Σc / 2), the RMS of the two
//! axis sigmas, so that it compares with the RMS of (dx, dy) over trials.
//!
//! # Correlated residuals
//!
//! Neighbouring pixels share noise through the 3x3 gradient operator and
//! the sub-pixel interpolation, so the residuals are not independent and
//! the formula above is optimistic by √(number of rows per independent
//! observation). Each method passes its own correlation factor (calibrated
//! against Monte-Carlo runs in `mod.rs`'s tests and explained there).

use nalgebra::{Matrix2, Matrix6, SMatrix};

/// The Jacobian of the conic centre with respect to θ, or `None` for a
/// conic without a centre.
pub fn centre_jacobian(theta: &[f64; 6]) -> Option<[[f64; 6]; 2]> {
    let [a, b, c, d, e, _] = *theta;
    let det = 4.0 * a * c - b * b;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let x0 = (b * e - 2.0 * c * d) / det;
    let y0 = (b * d - 2.0 * a * e) / det;
    Some([
        [
            -4.0 * c * x0 / det,
            (e + 2.0 * b * x0) / det,
            (-2.0 * d - 4.0 * a * x0) / det,
            -2.0 * c / det,
            b / det,
            0.0,
        ],
        [
            (-2.0 * e - 4.0 * c * y0) / det,
            (d + 2.0 * b * y0) / det,
            -4.0 * a * y0 / det,
            b / det,
            -2.0 * a / det,
            0.0,
        ],
    ])
}

/// Σc (see the module essay) of a fit with scatter matrix `s`, solution
/// `theta`, residual sum of squares `rss` over `rows` rows. Coordinates are
/// those of the fit (normalised); scale with [`scale_covariance`].
pub fn conic_centre_covariance(
    s: &Matrix6<f64>,
    theta: &[f64; 6],
    rss: f64,
    rows: usize,
) -> Option<Matrix2<f64>> {
    if rows <= 5 || !rss.is_finite() {
        return None;
    }
    let norm = theta.iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm.is_nan() || norm <= 0.0 {
        return None;
    }
    let t: Vec<f64> = theta.iter().map(|v| v / norm).collect();
    // Householder v = t − sign(t_k) e_k with k the largest |t_k|.
    let k = (0..6)
        .max_by(|&i, &j| t[i].abs().total_cmp(&t[j].abs()))
        .unwrap_or(0);
    let mut v = [0.0; 6];
    v.copy_from_slice(&t);
    v[k] += t[k].signum();
    let vv: f64 = v.iter().map(|x| x * x).sum();
    let mut u = SMatrix::<f64, 6, 5>::zeros();
    let mut col = 0;
    for j in 0..6 {
        if j == k {
            continue;
        }
        for i in 0..6 {
            let id = if i == j { 1.0 } else { 0.0 };
            u[(i, col)] = id - 2.0 * v[i] * v[j] / vv;
        }
        col += 1;
    }
    let reduced = u.transpose() * s * u;
    let inv = reduced.cholesky()?.inverse();
    let jac = centre_jacobian(theta)?;
    let mut j = SMatrix::<f64, 2, 6>::zeros();
    for r in 0..2 {
        for c in 0..6 {
            // Jacobian at unit norm: J(θ/‖θ‖) = ‖θ‖ J(θ).
            j[(r, c)] = jac[r][c] * norm;
        }
    }
    let ju = j * u;
    let sigma2 = rss / (rows - 5) as f64;
    let cov = ju * inv * ju.transpose() * sigma2;
    cov.iter().all(|x| x.is_finite()).then_some(cov)
}

/// A covariance in pixel units from one in normalised units p' = s·(p − m).
pub fn scale_covariance(cov: &Matrix2<f64>, scale: f64) -> Matrix2<f64> {
    cov / (scale * scale)
}

/// The reported 1-sigma centre uncertainty: sqrt(trace/2).
pub fn sigma_of(cov: &Matrix2<f64>) -> f64 {
    (0.5 * (cov[(0, 0)] + cov[(1, 1)])).max(0.0).sqrt()
}

/// The centre's first-order response G (2x6) to a perturbation δ(Sθ) of
/// a constrained fit min θᵀSθ, θᵀNθ = const (Fitzgibbon's N): from the
/// bordered system [S − λN, −Nθ; −(Nθ)ᵀ, 0][δθ; δλ] = [−δSθ; 0],
/// δc = J δθ = −J P δSθ with P the top-left block of its inverse.
pub fn constrained_centre_response(
    s: &Matrix6<f64>,
    theta: &[f64; 6],
) -> Option<SMatrix<f64, 2, 6>> {
    let t = nalgebra::Vector6::from_column_slice(theta);
    let mut n = Matrix6::zeros();
    n[(0, 2)] = 2.0;
    n[(2, 0)] = 2.0;
    n[(1, 1)] = -1.0;
    let nt = n * t;
    let lambda = (t.transpose() * s * t)[(0, 0)] / (t.dot(&nt));
    let mut k = SMatrix::<f64, 7, 7>::zeros();
    k.fixed_view_mut::<6, 6>(0, 0).copy_from(&(s - n * lambda));
    for i in 0..6 {
        k[(i, 6)] = -nt[i];
        k[(6, i)] = -nt[i];
    }
    let inv = k.try_inverse()?;
    let p: Matrix6<f64> = inv.fixed_view::<6, 6>(0, 0).into();
    let jac = centre_jacobian(theta)?;
    let j = SMatrix::<f64, 2, 6>::from_fn(|r, c| jac[r][c]);
    Some(-(j * p))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::targets::conic::{Conic, Ellipse};

    #[test]
    fn jacobian_matches_finite_differences() {
        let theta = Conic::from_ellipse(&Ellipse {
            x: 1.3,
            y: -0.7,
            semi_major: 2.0,
            semi_minor: 1.2,
            angle_deg: 25.0,
        })
        .theta;
        let jac = centre_jacobian(&theta).unwrap();
        let c0 = Conic { theta }.centre().unwrap();
        for i in 0..6 {
            let mut t = theta;
            t[i] += 1e-7;
            let c1 = Conic { theta: t }.centre().unwrap();
            assert!(((c1.0 - c0.0) / 1e-7 - jac[0][i]).abs() < 1e-4, "x {i}");
            assert!(((c1.1 - c0.1) / 1e-7 - jac[1][i]).abs() < 1e-4, "y {i}");
        }
        assert!(centre_jacobian(&[0.0; 6]).is_none());
    }

    #[test]
    fn too_few_rows_give_no_covariance() {
        assert!(conic_centre_covariance(
            &Matrix6::identity(),
            &[1.0, 0.0, 1.0, 0.0, 0.0, -1.0],
            1.0,
            5
        )
        .is_none());
        let cov = conic_centre_covariance(
            &Matrix6::identity(),
            &[1.0, 0.0, 1.0, 0.0, 0.0, -1.0],
            1.0,
            10,
        )
        .unwrap();
        assert!(sigma_of(&cov) > 0.0);
    }
}
