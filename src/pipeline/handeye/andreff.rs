//! Andreff–Horaud–Espiau: rotation and translation of X from one linear
//! system built with the Kronecker product.
//!
//! N. Andreff, R. Horaud, B. Espiau, "On-line hand-eye calibration",
//! Proc. 2nd Int. Conf. 3-D Digital Imaging and Modeling, 1999.
//!
//! With the row-major vec(·) and vec(P Q S) = (P ⊗ Sᵀ) vec(Q), the two
//! lines of seed 001 eq. 17 become, per motion,
//!
//! (I₉ − R_A ⊗ R_B) vec R_X = 0,
//! (I₃ ⊗ t_Bᵀ) vec R_X + (I₃ − R_A) t_X = t_A,
//!
//! twelve equations linear in the twelve entries of (vec R_X, t_X). The
//! translation rows fix the scale of vec R_X, so the whole system is an
//! ordinary least-squares problem (streamed QR). The 3x3 block is then
//! projected onto the nearest rotation; t_X is kept from the linear solve,
//! as Andreff et al. do.
use nalgebra::{Isometry3, Matrix3, Translation3};

use super::motions::RelativeMotion;
use super::separable::{nearest_rotation, RCOND};
use super::tall_system::TallSystem;
use super::HandEyeError;

/// X = `flange_from_target` from relative motions.
pub fn solve(motions: &[RelativeMotion]) -> Result<Isometry3<f64>, HandEyeError> {
    let mut system = TallSystem::new(13);
    for m in motions {
        let ra = m
            .flange_j_from_flange_i
            .rotation
            .to_rotation_matrix()
            .into_inner();
        let rb = m
            .target_j_from_target_i
            .rotation
            .to_rotation_matrix()
            .into_inner();
        let ta = m.flange_j_from_flange_i.translation.vector;
        let tb = m.target_j_from_target_i.translation.vector;
        for i in 0..3 {
            for j in 0..3 {
                let mut row = [0.0; 13];
                row[3 * i + j] += 1.0;
                for k in 0..3 {
                    for l in 0..3 {
                        // (R_A ⊗ R_B)_{(i,j),(k,l)} = R_A[i,k] R_B[j,l]
                        row[3 * k + l] -= ra[(i, k)] * rb[(j, l)];
                    }
                }
                system.push_row(&row);
            }
        }
        for i in 0..3 {
            let mut row = [0.0; 13];
            for l in 0..3 {
                row[3 * i + l] = tb[l];
                row[9 + l] = if i == l { 1.0 } else { 0.0 } - ra[(i, l)];
            }
            row[12] = ta[i];
            system.push_row(&row);
        }
    }
    let v = system.least_squares(RCOND, "X is not determined (Andreff)")?;
    let r = Matrix3::from_row_slice(&v.as_slice()[0..9]);
    let rotation = nearest_rotation(&r).ok_or(HandEyeError::Singular(
        "the rotation of X is degenerate (Andreff)",
    ))?;
    Ok(Isometry3::from_parts(
        Translation3::new(v[9], v[10], v[11]),
        rotation,
    ))
}
