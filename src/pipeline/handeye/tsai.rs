//! Tsai–Lenz: rotation from modified Rodrigues vectors, then translation.
//!
//! R. Y. Tsai, R. K. Lenz, "A new technique for fully autonomous and
//! efficient 3D robotics hand/eye calibration", IEEE Trans. Robotics and
//! Automation 5(3), 1989. Separable (seed 001 §4.3).
//!
//! For a rotation of angle θ about the unit axis n let P = 2 sin(θ/2) n
//! (the vector part of its quaternion, doubled). R_A = R_X R_B R_Xᵀ means
//! P_A = R_X P_B. With the Cayley vector of X, c = tan(θ_X/2) n_X,
//! R_X = (I − [c]×)⁻¹ (I + [c]×), so (I − [c]×) P_A = (I + [c]×) P_B, i.e.
//!
//! [P_A + P_B]× c = P_B − P_A,
//!
//! three linear equations in c per motion (rank 2: the component of c along
//! P_A + P_B is not seen). Stacked over motions and solved by least
//! squares; then q_X ∝ (1, c). Tsai's P weights each motion by sin(θ/2),
//! so small motions count less, as they should. The Cayley vector is
//! infinite at θ_X = π, so an X that is a half-turn cannot be found this
//! way; that is a limitation of the method, kept as published.
//! Translation: [`super::separable`].
use nalgebra::{Isometry3, Quaternion, UnitQuaternion, Vector3};

use super::motions::RelativeMotion;
use super::quaternion_matrices::signed_pair;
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
        let pa = 2.0 * Vector3::new(qa[1], qa[2], qa[3]);
        let pb = 2.0 * Vector3::new(qb[1], qb[2], qb[3]);
        let s = (pa + pb).cross_matrix();
        let rhs = pb - pa;
        for r in 0..3 {
            system.push_row(&[s[(r, 0)], s[(r, 1)], s[(r, 2)], rhs[r]]);
        }
    }
    let c = system.least_squares(RCOND, "the rotation of X is not determined (Tsai)")?;
    let rotation = UnitQuaternion::from_quaternion(Quaternion::new(1.0, c[0], c[1], c[2]));
    complete_x(motions, rotation)
}
