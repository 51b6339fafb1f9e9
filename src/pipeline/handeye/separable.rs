//! The steps every separable AX = XB method shares: the translation of X
//! once its rotation is known, and Y from X.
//!
//! Translation (seed 001 eq. 17, second line): for every motion
//!
//! (R_A − I) t_X = R_X t_B − t_A,
//!
//! three equations in t_X; each motion leaves t_X free along its own
//! rotation axis (R_A − I is singular there), so two motions with
//! non-parallel axes are needed. Solved as one linear least-squares
//! problem by streamed QR ([`super::tall_system`]).
//!
//! Y from X: each station gives its own estimate
//! Y_i = meas_i · X⁻¹ · robot_i⁻¹; the SE(3) mean of these (arithmetic
//! translation mean, chordal rotation mean, `geometry::pose::mean_pose`) is
//! the least-squares Y for fixed X in the chordal metric.
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::motions::RelativeMotion;
use super::stations::Station;
use super::tall_system::TallSystem;
use super::HandEyeError;
use crate::pipeline::geometry::pose::mean_pose;

/// Relative singular value below which a linear system counts as singular.
pub(crate) const RCOND: f64 = 1e-10;

/// t_X by least squares from the motions and a known R_X.
pub(crate) fn translation_from_rotation(
    motions: &[RelativeMotion],
    flange_from_target_rotation: &UnitQuaternion<f64>,
) -> Result<Vector3<f64>, HandEyeError> {
    let mut system = TallSystem::new(4);
    for m in motions {
        let ra = m
            .flange_j_from_flange_i
            .rotation
            .to_rotation_matrix()
            .into_inner();
        let rhs = flange_from_target_rotation * m.target_j_from_target_i.translation.vector
            - m.flange_j_from_flange_i.translation.vector;
        for r in 0..3 {
            let mut row = [0.0; 4];
            for c in 0..3 {
                row[c] = ra[(r, c)] - if r == c { 1.0 } else { 0.0 };
            }
            row[3] = rhs[r];
            system.push_row(&row);
        }
    }
    let t = system.least_squares(
        RCOND,
        "the translation of X is not determined (rotation axes parallel)",
    )?;
    Ok(Vector3::new(t[0], t[1], t[2]))
}

/// X from its rotation and the translation least squares.
pub(crate) fn complete_x(
    motions: &[RelativeMotion],
    rotation: UnitQuaternion<f64>,
) -> Result<Isometry3<f64>, HandEyeError> {
    let t = translation_from_rotation(motions, &rotation)?;
    Ok(Isometry3::from_parts(Translation3::from(t), rotation))
}

/// Y = `meas_from_base` as the SE(3) mean of meas_i X⁻¹ robot_i⁻¹.
pub fn meas_from_base_given_x(
    stations: &[Station],
    flange_from_target: &Isometry3<f64>,
) -> Result<Isometry3<f64>, HandEyeError> {
    let target_from_flange = flange_from_target.inverse();
    let estimates: Vec<Isometry3<f64>> = stations
        .iter()
        .map(|s| s.meas_from_target * target_from_flange * s.base_from_flange.inverse())
        .collect();
    mean_pose(&estimates, None).map_err(|_| HandEyeError::Singular("the mean of Y is undefined"))
}

/// The nearest rotation (Frobenius) to a 3x3 matrix, by SVD with the
/// determinant forced to +1 (Kabsch/Umeyama). `None` for a matrix too close
/// to zero or not finite.
pub(crate) fn nearest_rotation(m: &nalgebra::Matrix3<f64>) -> Option<UnitQuaternion<f64>> {
    if !m.iter().all(|v| v.is_finite()) || m.norm() < 1e-300 {
        return None;
    }
    let svd = m.svd(true, true);
    let u = svd.u?;
    let v_t = svd.v_t?;
    let mut d = nalgebra::Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = u * d * v_t;
    Some(UnitQuaternion::from_rotation_matrix(
        &Rotation3::from_matrix_unchecked(r),
    ))
}

/// The translations of X and Z = Y⁻¹ for known rotations, from the
/// absolute equations R_A t_X − t_Z = R_Z t_B − t_A (A_i = robot_i,
/// B_i = meas_i), by least squares; returns (X, Y). Shared by the
/// simultaneous methods (Li, Shah).
pub(crate) fn simultaneous_translations(
    stations: &[Station],
    flange_from_target_rotation: UnitQuaternion<f64>,
    base_from_meas_rotation: UnitQuaternion<f64>,
    method: &'static str,
) -> Result<(Isometry3<f64>, Isometry3<f64>), HandEyeError> {
    let mut system = TallSystem::new(7);
    for s in stations {
        let ra = s
            .base_from_flange
            .rotation
            .to_rotation_matrix()
            .into_inner();
        let rhs = base_from_meas_rotation * s.meas_from_target.translation.vector
            - s.base_from_flange.translation.vector;
        for r in 0..3 {
            let mut row = [0.0; 7];
            for c in 0..3 {
                row[c] = ra[(r, c)];
            }
            row[3 + r] = -1.0;
            row[6] = rhs[r];
            system.push_row(&row);
        }
    }
    let t = system.least_squares(RCOND, method)?;
    let x = Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        flange_from_target_rotation,
    );
    let z = Isometry3::from_parts(Translation3::new(t[3], t[4], t[5]), base_from_meas_rotation);
    Ok((x, z.inverse()))
}
