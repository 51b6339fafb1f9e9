//! Li–Wang–Wu: X and Y together from absolute poses by the Kronecker
//! product (the method seed 001 uses, §3.4 and §4.1, ref. [56]).
//!
//! A. Li, L. Wang, D. Wu, "Simultaneous robot-world and hand-eye
//! calibration using dual-quaternions and Kronecker product", Int. J.
//! Physical Sciences 5(10), 2010.
//!
//! With A_i = `base_from_flange_i`, B_i = `meas_from_target_i` and
//! Z = Y⁻¹ = `base_from_meas`, the model meas_i = Y robot_i X reads
//! A_i X = Z B_i, i.e.
//!
//! R_A R_X = R_Z R_B,  R_A t_X + t_A = R_Z t_B + t_Z.
//!
//! With the row-major vec(·) and vec(P Q S) = (P ⊗ Sᵀ) vec(Q):
//!
//! (R_A ⊗ I₃) vec R_X − (I₃ ⊗ R_Bᵀ) vec R_Z = 0    (9 equations per station),
//!
//! homogeneous in the 18 entries of R_X and R_Z. Its null vector (smallest
//! right singular vector, streamed QR) is c·(vec R_X, vec R_Z); the common
//! sign of c is fixed by det > 0 and each 3x3 block is projected onto the
//! nearest rotation. Then the translation equations
//!
//! R_A t_X − t_Z = R_Z t_B − t_A
//!
//! are linear least squares in (t_X, t_Z). Unlike the AX = XB methods this
//! uses each station once and gives Y directly. The null space is
//! one-dimensional only if the stations' relative rotations have two
//! non-parallel axes.
use nalgebra::{Isometry3, Matrix3};

use super::separable::{nearest_rotation, simultaneous_translations, RCOND};
use super::stations::Station;
use super::tall_system::TallSystem;
use super::HandEyeError;

/// (X, Y) = (`flange_from_target`, `meas_from_base`) from the stations.
pub fn solve(stations: &[Station]) -> Result<(Isometry3<f64>, Isometry3<f64>), HandEyeError> {
    let mut rotations = TallSystem::new(18);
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
        for i in 0..3 {
            for j in 0..3 {
                let mut row = [0.0; 18];
                for k in 0..3 {
                    // (R_A ⊗ I)_{(i,j),(k,j)} = R_A[i,k]
                    row[3 * k + j] += ra[(i, k)];
                    // (I ⊗ R_Bᵀ)_{(i,j),(i,l)} = R_B[l,j]
                    row[9 + 3 * i + k] -= rb[(k, j)];
                }
                rotations.push_row(&row);
            }
        }
    }
    let (null, singular) = rotations.null_vector()?;
    // A second (near-)zero singular value means a family of solutions.
    if singular[16] <= RCOND * singular[0] {
        return Err(HandEyeError::Singular(
            "the rotations of X and Y are not determined (Li)",
        ));
    }
    let vx = Matrix3::from_row_slice(&null.as_slice()[0..9]);
    let vz = Matrix3::from_row_slice(&null.as_slice()[9..18]);
    let sign = (vx.determinant() + vz.determinant()).signum();
    let rx = nearest_rotation(&(vx * sign)).ok_or(HandEyeError::Singular(
        "the rotation of X is degenerate (Li)",
    ))?;
    let rz = nearest_rotation(&(vz * sign)).ok_or(HandEyeError::Singular(
        "the rotation of Y is degenerate (Li)",
    ))?;

    simultaneous_translations(
        stations,
        rx,
        rz,
        "the translations of X and Y are not determined (Li)",
    )
}
