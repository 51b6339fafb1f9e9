//! Daniilidis: X as a unit dual quaternion from the two-dimensional null
//! space of a linear system, rotation and translation at once.
//!
//! K. Daniilidis, "Hand-eye calibration using dual quaternions", Int. J.
//! Robotics Research 18(3), 1999 (seed 001 §4.3, ref. [62]).
//!
//! A rigid motion (R, t) is the unit dual quaternion q̂ = q + ε q' with
//! q' = ½ t ⊗ q. A X = X B is q̂_A q̂_X = q̂_X q̂_B. Writing a, a', b, b' for
//! the vector parts of q_A, q'_A, q_B, q'_B, and using that the scalar
//! parts agree (equal angle and, by screw congruence, equal pitch — this is
//! where the quaternion signs must be consistent: both q_A and q_B are taken
//! with w ≥ 0, and the dual parts follow from them), the vector parts give
//! per motion six equations in the eight unknowns (q_X, q'_X):
//!
//! [ a − b    [a + b]×    0        0       ] (q_X )
//! [ a' − b'  [a' + b']×  a − b    [a + b]×] (q'_X) = 0.
//!
//! The stacked matrix has (noise-free) a two-dimensional null space,
//! spanned by the right singular vectors v₇ = (u₁, w₁), v₈ = (u₂, w₂) of the
//! two smallest singular values. The solution λ₁v₇ + λ₂v₈ must satisfy
//! |q|² = 1 and qᵀq' = 0:
//!
//! λ₁² u₁ᵀw₁ + λ₁λ₂ (u₁ᵀw₂ + u₂ᵀw₁) + λ₂² u₂ᵀw₂ = 0,
//!
//! a quadratic in s = λ₁/λ₂ (or its reciprocal, whichever has the larger
//! leading coefficient, so that neither degenerates); of its two roots the
//! one with the larger |λ₁u₁ + λ₂u₂|² is taken and then scaled to |q| = 1.
//! Finally t_X = 2 q'_X ⊗ q̄_X.
use nalgebra::{DVector, Isometry3, Translation3, Vector3, Vector4};

use super::motions::RelativeMotion;
use super::quaternion_matrices::{conjugate, from_wxyz, left, pure, signed_pair};
use super::separable::RCOND;
use super::tall_system::TallSystem;
use super::HandEyeError;

/// The 3x4 block [c − d | [c + d]×] acting on a (w, x, y, z) quaternion.
fn block(c: &Vector3<f64>, d: &Vector3<f64>) -> [[f64; 4]; 3] {
    let diff = c - d;
    let s = (c + d).cross_matrix();
    let mut b = [[0.0; 4]; 3];
    for r in 0..3 {
        b[r][0] = diff[r];
        for k in 0..3 {
            b[r][1 + k] = s[(r, k)];
        }
    }
    b
}

fn vec_part(q: &Vector4<f64>) -> Vector3<f64> {
    Vector3::new(q[1], q[2], q[3])
}

/// X = `flange_from_target` from relative motions.
pub fn solve(motions: &[RelativeMotion]) -> Result<Isometry3<f64>, HandEyeError> {
    let mut system = TallSystem::new(8);
    for m in motions {
        let (qa, qb) = signed_pair(
            &m.flange_j_from_flange_i.rotation,
            &m.target_j_from_target_i.rotation,
        );
        let da = 0.5 * left(&pure(&m.flange_j_from_flange_i.translation.vector)) * qa;
        let db = 0.5 * left(&pure(&m.target_j_from_target_i.translation.vector)) * qb;
        let (a, a1, b, b1) = (vec_part(&qa), vec_part(&da), vec_part(&qb), vec_part(&db));
        let real = block(&a, &b);
        let dual = block(&a1, &b1);
        for real_row in &real {
            let mut row = [0.0; 8];
            row[..4].copy_from_slice(real_row);
            system.push_row(&row);
        }
        for (dual_row, real_row) in dual.iter().zip(&real) {
            let mut row = [0.0; 8];
            row[..4].copy_from_slice(dual_row);
            row[4..].copy_from_slice(real_row);
            system.push_row(&row);
        }
    }
    let (v_t, singular) = system.right_singular_vectors()?;
    if singular[5] <= RCOND * singular[0] {
        return Err(HandEyeError::Singular(
            "X is not determined (Daniilidis: null space wider than two)",
        ));
    }
    let v7: DVector<f64> = v_t.row(6).transpose();
    let v8: DVector<f64> = v_t.row(7).transpose();
    let u1 = Vector4::from_iterator(v7.iter().take(4).copied());
    let w1 = Vector4::from_iterator(v7.iter().skip(4).copied());
    let u2 = Vector4::from_iterator(v8.iter().take(4).copied());
    let w2 = Vector4::from_iterator(v8.iter().skip(4).copied());
    let a = u1.dot(&w1);
    let b = u1.dot(&w2) + u2.dot(&w1);
    let c = u2.dot(&w2);
    // Roots (λ₁, λ₂) up to scale of a λ₁² + b λ₁λ₂ + c λ₂² = 0.
    let roots: Vec<(f64, f64)> = if a.abs() >= c.abs() {
        let disc = (b * b - 4.0 * a * c).max(0.0).sqrt();
        if a == 0.0 {
            return Err(HandEyeError::Singular("X is not determined (Daniilidis)"));
        }
        vec![
            ((-b + disc) / (2.0 * a), 1.0),
            ((-b - disc) / (2.0 * a), 1.0),
        ]
    } else {
        let disc = (b * b - 4.0 * a * c).max(0.0).sqrt();
        vec![
            (1.0, (-b + disc) / (2.0 * c)),
            (1.0, (-b - disc) / (2.0 * c)),
        ]
    };
    let (l1, l2) = roots
        .into_iter()
        .map(|(l1, l2)| {
            let q = u1 * l1 + u2 * l2;
            (q.norm_squared(), l1, l2)
        })
        .max_by(|x, y| x.0.total_cmp(&y.0))
        .map(|(n2, l1, l2)| (l1 / n2.sqrt(), l2 / n2.sqrt()))
        .ok_or(HandEyeError::NotFinite)?;
    let q = u1 * l1 + u2 * l2;
    let q_dual = w1 * l1 + w2 * l2;
    if !q.iter().chain(q_dual.iter()).all(|v| v.is_finite()) {
        return Err(HandEyeError::NotFinite);
    }
    let t = 2.0 * left(&q_dual) * conjugate(&q);
    Ok(Isometry3::from_parts(
        Translation3::new(t[1], t[2], t[3]),
        from_wxyz(&q),
    ))
}
