//! Lu–Chou: X from one homogeneous linear system in eight quaternion
//! unknowns (rotation and translation together).
//!
//! Y.-C. Lu, J. C. K. Chou, "Eight-space quaternion approach for robotic
//! hand-eye calibration", Proc. IEEE Int. Conf. Systems, Man and
//! Cybernetics, 1995 (seed 001 §4.3, ref. [63]).
//!
//! Unknowns: q = q_X and p = t_X ⊗ q_X (t_X as a pure quaternion). With
//! consistently signed q_A, q_B ([`super::quaternion_matrices::signed_pair`]):
//!
//! - rotation: q_A ⊗ q = q ⊗ q_B;
//! - translation: t_A + q_A t_X q̄_A = t_X + q t_B q̄. Multiplying on the
//!   right by q and using q̄_A ⊗ q = q ⊗ q̄_B (from the rotation equation):
//!   t_A ⊗ q + q_A ⊗ p ⊗ q̄_B − p − q ⊗ t_B = 0.
//!
//! Both are linear and homogeneous in (q, p):
//!
//! [ L(q_A) − R(q_B)      0                   ] (q)
//! [ L(t_A) − R(t_B)      L(q_A) R(q̄_B) − I   ] (p) = 0,
//!
//! eight equations per motion. Its null space is two-dimensional, not
//! one: besides (q_X, t_X ⊗ q_X) it holds (0, q_X), because
//! q_A ⊗ q_X ⊗ q̄_B = q_X. (This is the same freedom Daniilidis removes
//! with his quadratic.) The missing condition is that t_X = p ⊗ q̄ be a pure
//! quaternion, i.e. qᵀp = 0. So: take the two right singular vectors of
//! the smallest singular values (streamed QR); their q-parts are both
//! parallel to q_X (noise-free), so q_X is the dominant direction of the
//! two q-parts (a 4x2 SVD) and the matching combination gives p; then
//! |q| = 1, p ← p − (qᵀp) q, and t_X = p ⊗ q̄. The translation rows are in
//! mm and outweigh the rotation rows with noise; this is the method as
//! formulated (no reweighting).
use nalgebra::{Isometry3, Matrix4x2, Translation3, Vector4};

use super::motions::RelativeMotion;
use super::quaternion_matrices::{conjugate, from_wxyz, left, pure, right, signed_pair};
use super::separable::RCOND;
use super::tall_system::TallSystem;
use super::HandEyeError;

/// X = `flange_from_target` from relative motions.
pub fn solve(motions: &[RelativeMotion]) -> Result<Isometry3<f64>, HandEyeError> {
    let mut system = TallSystem::new(8);
    for m in motions {
        let (qa, qb) = signed_pair(
            &m.flange_j_from_flange_i.rotation,
            &m.target_j_from_target_i.rotation,
        );
        let rot = left(&qa) - right(&qb);
        let tr = left(&pure(&m.flange_j_from_flange_i.translation.vector))
            - right(&pure(&m.target_j_from_target_i.translation.vector));
        let pp = left(&qa) * right(&conjugate(&qb)) - nalgebra::Matrix4::identity();
        for r in 0..4 {
            let mut row = [0.0; 8];
            for c in 0..4 {
                row[c] = rot[(r, c)];
            }
            system.push_row(&row);
        }
        for r in 0..4 {
            let mut row = [0.0; 8];
            for c in 0..4 {
                row[c] = tr[(r, c)];
                row[4 + c] = pp[(r, c)];
            }
            system.push_row(&row);
        }
    }
    let (v_t, singular) = system.right_singular_vectors()?;
    if singular[5] <= RCOND * singular[0] {
        return Err(HandEyeError::Singular("X is not determined (Lu-Chou)"));
    }
    let v7 = v_t.row(6).transpose();
    let v8 = v_t.row(7).transpose();
    let parts = Matrix4x2::from_fn(|r, c| if c == 0 { v7[r] } else { v8[r] });
    let svd = parts.svd(false, true);
    let v_small = svd
        .v_t
        .ok_or(HandEyeError::Singular("X is not determined (Lu-Chou)"))?;
    let (c1, c2) = (v_small[(0, 0)], v_small[(0, 1)]);
    let v = v7 * c1 + v8 * c2;
    let q = Vector4::new(v[0], v[1], v[2], v[3]);
    let p = Vector4::new(v[4], v[5], v[6], v[7]);
    let scale = q.norm();
    if scale.is_nan() || scale <= 0.0 {
        return Err(HandEyeError::Singular("X is not determined (Lu-Chou)"));
    }
    let (q, p) = (q / scale, p / scale);
    let p = p - q * q.dot(&p);
    let t = left(&p) * conjugate(&q);
    Ok(Isometry3::from_parts(
        Translation3::new(t[1], t[2], t[3]),
        from_wxyz(&q),
    ))
}
