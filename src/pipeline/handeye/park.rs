//! Park–Martin: rotation in the Lie algebra so(3), then translation.
//!
//! F. C. Park, B. J. Martin, "Robot sensor calibration: solving AX = XB on
//! the Euclidean group", IEEE Trans. Robotics and Automation 10(5), 1994.
//! Separable (seed 001 §4.3).
//!
//! With α = log R_A and β = log R_B (rotation vectors), R_A = R_X R_B R_Xᵀ
//! gives α = R_X β. Minimising Σ |α_i − R_X β_i|² over rotations is the
//! orthogonal Procrustes problem: with H = Σ α_i β_iᵀ = U S Vᵀ,
//! R_X = U diag(1, 1, det(U Vᵀ)) Vᵀ. Park and Martin write the solution as
//! R_X = (MᵀM)^(−1/2) Mᵀ with M = Σ β_i α_iᵀ = Hᵀ, which is the same matrix
//! when M is invertible; the SVD form also covers two motions only (M of
//! rank 2) and guarantees det R_X = +1. Translation: [`super::separable`].
use nalgebra::{Isometry3, Matrix3};

use super::motions::RelativeMotion;
use super::separable::{complete_x, nearest_rotation};
use super::HandEyeError;

/// X = `flange_from_target` from relative motions.
pub fn solve(motions: &[RelativeMotion]) -> Result<Isometry3<f64>, HandEyeError> {
    let h = motions.iter().fold(Matrix3::zeros(), |acc, m| {
        acc + m.flange_j_from_flange_i.rotation.scaled_axis()
            * m.target_j_from_target_i.rotation.scaled_axis().transpose()
    });
    let rotation = nearest_rotation(&h).ok_or(HandEyeError::Singular(
        "the rotation of X is not determined (Park)",
    ))?;
    complete_x(motions, rotation)
}
