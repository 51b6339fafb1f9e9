//! Horaud–Dornaika: rotation as the quaternion that best maps the motion
//! axes, by a 4x4 eigenproblem; then translation.
//!
//! R. Horaud, F. Dornaika, "Hand-eye calibration", Int. J. Robotics
//! Research 14(3), 1995 (the linear quaternion formulation of §3).
//!
//! The unit axes satisfy n_A = R_X n_B, i.e. with pure quaternions
//! n_A ⊗ q = q ⊗ n_B. Minimising Σ |n_A,i ⊗ q − q ⊗ n_B,i|² over |q| = 1 is
//! qᵀ (Σ Q_iᵀ Q_i) q with Q_i = L(n_A,i) − R(n_B,i), minimised by the
//! eigenvector of the smallest eigenvalue of the 4x4 sum (built in O(n)).
//! Unlike Tsai or Chou–Kamel every motion counts equally regardless of its
//! angle. Translation: [`super::separable`].
use nalgebra::{Isometry3, Matrix4};

use super::motions::RelativeMotion;
use super::quaternion_matrices::{from_wxyz, left, pure, right};
use super::separable::complete_x;
use super::HandEyeError;

/// X = `flange_from_target` from relative motions.
pub fn solve(motions: &[RelativeMotion]) -> Result<Isometry3<f64>, HandEyeError> {
    let mut m = Matrix4::zeros();
    for motion in motions {
        let (Some(na), Some(nb)) = (
            motion.flange_j_from_flange_i.rotation.axis(),
            motion.target_j_from_target_i.rotation.axis(),
        ) else {
            continue;
        };
        let q = left(&pure(&na)) - right(&pure(&nb));
        m += q.transpose() * q;
    }
    let eig = m.symmetric_eigen();
    let mut order = [0usize, 1, 2, 3];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let (smallest, next) = (eig.eigenvalues[order[0]], eig.eigenvalues[order[1]]);
    let largest = eig.eigenvalues[order[3]].max(f64::MIN_POSITIVE);
    if next.is_nan() || next <= 1e-10 * largest || !smallest.is_finite() {
        return Err(HandEyeError::Singular(
            "the rotation of X is not determined (Horaud)",
        ));
    }
    let q = eig.eigenvectors.column(order[0]).into_owned();
    complete_x(motions, from_wxyz(&q))
}
