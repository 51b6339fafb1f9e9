//! Shah: X and Y together from the top singular vectors of a sum of
//! Kronecker products, then translations by least squares.
//!
//! M. Shah, "Solving the robot-world/hand-eye calibration problem using
//! the Kronecker product", J. Mechanisms and Robotics 5(3), 2013.
//!
//! With A_i = `base_from_flange_i`, B_i = `meas_from_target_i` and
//! Z = Y⁻¹ = `base_from_meas`: R_A R_X = R_Z R_B, i.e. R_A R_X R_Bᵀ = R_Z.
//! With the column-major vec(P Q S) = (Sᵀ ⊗ P) vec(Q):
//! (R_B ⊗ R_A) vec R_X = vec R_Z for every station. Each R_B ⊗ R_A is
//! orthogonal, so K = Σ_i R_B,i ⊗ R_A,i has largest singular value n
//! exactly when all stations agree, with right singular vector vec R_X/√3
//! and left singular vector vec R_Z/√3. The 9x9 K is built in O(n); its
//! top singular pair gives R_X and R_Z up to a common sign (fixed by
//! det > 0) and each is projected onto the nearest rotation. Then
//! R_A t_X − t_Z = R_Z t_B − t_A by least squares.
//!
//! Shah's rotations equal Li's ([`super::li`]) up to rounding: Li's
//! homogeneous matrix M = [R_A ⊗ I, −I ⊗ R_Bᵀ] has
//! MᵀM = [nI, −K'; −K'ᵀ, nI] with K' a row-major rearrangement of K, whose
//! smallest eigenvector is K's top singular pair. Shah needs a 9x9 SVD
//! instead of an 18-column QR; the tests show both agree.
use nalgebra::{Isometry3, Matrix3, SMatrix};

use super::separable::{nearest_rotation, simultaneous_translations, RCOND};
use super::stations::Station;
use super::HandEyeError;

/// (X, Y) = (`flange_from_target`, `meas_from_base`) from the stations.
pub fn solve(stations: &[Station]) -> Result<(Isometry3<f64>, Isometry3<f64>), HandEyeError> {
    let mut k = SMatrix::<f64, 9, 9>::zeros();
    for s in stations {
        let ra = s
            .base_from_flange
            .rotation
            .to_rotation_matrix()
            .into_inner();
        let rb = s
            .meas_from_target
            .rotation
            .to_rotation_matrix()
            .into_inner();
        k += rb.kronecker(&ra);
    }
    let svd = k.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(HandEyeError::Singular("the SVD did not converge (Shah)"));
    };
    // A second singular value equal to the first: rotations undetermined.
    let sv = svd.singular_values;
    if sv[0] - sv[1] <= RCOND * sv[0] {
        return Err(HandEyeError::Singular(
            "the rotations of X and Y are not determined (Shah)",
        ));
    }
    let vx = Matrix3::from_column_slice(v_t.row(0).transpose().as_slice());
    let vz = Matrix3::from_column_slice(u.column(0).as_slice());
    let sign = (vx.determinant() + vz.determinant()).signum();
    let rx = nearest_rotation(&(vx * sign)).ok_or(HandEyeError::Singular(
        "the rotation of X is degenerate (Shah)",
    ))?;
    let rz = nearest_rotation(&(vz * sign)).ok_or(HandEyeError::Singular(
        "the rotation of Y is degenerate (Shah)",
    ))?;

    simultaneous_translations(
        stations,
        rx,
        rz,
        "the translations of X and Y are not determined (Shah)",
    )
}
