//! Chou–Kamel: rotation from the homogeneous quaternion equations by SVD;
//! then translation.
//!
//! J. C. K. Chou, M. Kamel, "Finding the position and orientation of a
//! sensor on a robot manipulator using quaternions", Int. J. Robotics
//! Research 10(3), 1991. Separable (seed 001 §4.3, ref. [59]).
//!
//! R_A R_X = R_X R_B is, with unit quaternions of consistent sign
//! (equal scalar parts, [`super::quaternion_matrices::signed_pair`]),
//! q_A ⊗ q_X = q_X ⊗ q_B, i.e. (L(q_A) − R(q_B)) q_X = 0: four homogeneous
//! equations per motion, of rank 2 (the scalar parts cancel and the axis
//! component is not seen). The stacked system is solved for the unit q_X
//! with the smallest residual — the right singular vector of the smallest
//! singular value, by streamed QR. Each motion is weighted by sin(θ/2)
//! through the quaternions' vector parts. Translation: [`super::separable`].
use nalgebra::{Isometry3, Vector4};

use super::motions::RelativeMotion;
use super::quaternion_matrices::{from_wxyz, left, right, signed_pair};
use super::separable::{complete_x, RCOND};
use super::tall_system::TallSystem;
use super::HandEyeError;

/// X = `flange_from_target` from relative motions.
pub fn solve(motions: &[RelativeMotion]) -> Result<Isometry3<f64>, HandEyeError> {
    let mut system = TallSystem::new(4);
    for m in motions {
        let (qa, qb) = signed_pair(
            &m.flange_j_from_flange_i.rotation,
            &m.target_j_from_target_i.rotation,
        );
        let k = left(&qa) - right(&qb);
        for r in 0..4 {
            system.push_row(&[k[(r, 0)], k[(r, 1)], k[(r, 2)], k[(r, 3)]]);
        }
    }
    let (null, singular) = system.null_vector()?;
    if singular[2] <= RCOND * singular[0] {
        return Err(HandEyeError::Singular(
            "the rotation of X is not determined (Chou-Kamel)",
        ));
    }
    let q = Vector4::new(null[0], null[1], null[2], null[3]);
    complete_x(motions, from_wxyz(&q))
}
