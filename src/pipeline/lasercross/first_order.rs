//! The seed's direction-cosine formulas, corrected: a first-order estimate
//! of the deviation between a reference and a current set of crosses, used
//! as the starting point of the exact inverse.
//!
//! # The seed's formulas and what is wrong with them
//!
//! Seed 000 ("Theoretical Foundation") gives, with R = (r_ij) from the
//! Euler angles read off the cross tilts,
//!
//! Δx = (k1x − k0x) + l_x r21/r11 = (q1x − q0x) + l_z r23/r33,
//! Δy = (p1y − p0y) + l_y r12/r22 = (q1y − q0y) + l_z r13/r33,
//! Δz = (k1z − k0z) + l_x r31/r11 = (p1z − p0z) + l_y r32/r22.
//!
//! The X beam's screen k is perpendicular to X: it cannot see Δx. Its hit
//! point for a pose (R, t) is exactly (ray–plane, see [`super::forward`])
//! y = t_y + (l_x − t_x) r21/r11, z = t_z + (l_x − t_x) r31/r11, so k
//! measures Δy and Δz, and the lever term enters with a minus sign. The
//! corrected pairs, with (u, v) the screen axes (Y, Z) on k, (Z, X) on p,
//! (X, Y) on q, are
//!
//! Δy = Δk_u − l_x r21/r11 = Δq_v − l_z r23/r33,
//! Δz = Δk_v − l_x r31/r11 = Δp_u − l_y r32/r22,
//! Δx = Δp_v − l_y r12/r22 = Δq_u − l_z r13/r33,
//!
//! and the angles are the changes of the cross rotations (mean of the two
//! line tilts): Δα on k, Δθ on p, Δγ on q.
//!
//! # Truncation
//!
//! Still first order: the lever is l_i, not l_i − t_i (error t_i r_ji/r_ii,
//! up to several mm for 70 mm and 5° together); a cross tilt equals its
//! Euler angle only for a rotation about that beam alone (under combined
//! rotations the tilts mix at second order, ~ αθ); the reference pose is
//! taken as the nominal one; the screens are taken as ideal (axes = {Om}
//! axes, the beams exactly orthogonal). For single-axis moves from the
//! nominal pose it is exact; the exact inverse removes the rest. The
//! truncation error is printed by the tests of [`super::inverse`].

use nalgebra::{Rotation3, Vector3};

use super::image_from_screen::ScreenCross;

/// The first-order deviation with the redundant pairs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrderDeviation {
    /// (Δα, Δθ, Δγ) (rad).
    pub euler_rad: Vector3<f64>,
    /// Two estimates of each of Δx, Δy, Δz (mm): x from (p, q), y from
    /// (k, q), z from (k, p).
    pub translation_pairs_mm: [[f64; 2]; 3],
}

impl FirstOrderDeviation {
    /// The mean of each pair: the first-order translation (mm).
    pub fn translation_mm(&self) -> Vector3<f64> {
        Vector3::from_fn(|k, _| {
            0.5 * (self.translation_pairs_mm[k][0] + self.translation_pairs_mm[k][1])
        })
    }
}

fn rotation_of(cross: &ScreenCross) -> f64 {
    0.5 * (cross.h_tilt_rad + cross.v_tilt_rad)
}

/// The corrected first-order deviation from reference crosses (k0, p0, q0)
/// to current crosses (k1, p1, q1), with screen distances (l_x, l_y, l_z).
pub fn first_order_deviation(
    distances_mm: [f64; 3],
    reference: &[ScreenCross; 3],
    current: &[ScreenCross; 3],
) -> FirstOrderDeviation {
    let euler = Vector3::from_fn(|i, _| rotation_of(&current[i]) - rotation_of(&reference[i]));
    let r = Rotation3::from_euler_angles(euler.x, euler.y, euler.z);
    let r = r.matrix();
    let shift = |i: usize, k: usize| current[i].center_mm[k] - reference[i].center_mm[k];
    let [lx, ly, lz] = distances_mm;
    // r(j, i): component j of the rotated beam i (0-based r_{j+1,i+1}).
    let dy_k = shift(0, 0) - lx * r[(1, 0)] / r[(0, 0)];
    let dz_k = shift(0, 1) - lx * r[(2, 0)] / r[(0, 0)];
    let dz_p = shift(1, 0) - ly * r[(2, 1)] / r[(1, 1)];
    let dx_p = shift(1, 1) - ly * r[(0, 1)] / r[(1, 1)];
    let dx_q = shift(2, 0) - lz * r[(0, 2)] / r[(2, 2)];
    let dy_q = shift(2, 1) - lz * r[(1, 2)] / r[(2, 2)];
    FirstOrderDeviation {
        euler_rad: euler,
        translation_pairs_mm: [[dx_p, dx_q], [dy_k, dy_q], [dz_k, dz_p]],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::geometry::pose::pose_from_xyz_abc;
    use crate::pipeline::lasercross::forward::screen_crosses;
    use crate::pipeline::lasercross::rig::LaserCrossRig;
    use nalgebra::Isometry3;

    #[test]
    fn single_axis_moves_from_nominal_are_exact() {
        // Pure translations and rotations about one axis: the corrected
        // formulas have no truncation error there (see the module doc).
        let g = LaserCrossRig::ideal(300.0, 10.0).geometry().unwrap();
        let reference = screen_crosses(&g, &Isometry3::identity()).unwrap();
        for axis in 0..3 {
            let mut t = Vector3::zeros();
            t[axis] = 35.0;
            let mut e = Vector3::zeros();
            e[axis] = 5.0;
            for (t, e) in [(t, Vector3::zeros()), (Vector3::zeros(), e)] {
                let current = screen_crosses(&g, &pose_from_xyz_abc(t, e)).unwrap();
                let d = first_order_deviation([300.0; 3], &reference, &current);
                assert!(
                    (d.euler_rad - e.map(f64::to_radians)).norm() < 1e-14,
                    "{axis}: {:?}",
                    d.euler_rad
                );
                for k in 0..3 {
                    for est in d.translation_pairs_mm[k] {
                        assert!((est - t[k]).abs() < 1e-11, "axis {axis} comp {k}: {est}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_seeds_uncorrected_pairing_would_be_wrong() {
        // The seed's Δx = (k1x − k0x) + l_x r21/r11 reads a coordinate of
        // screen k, which never moves under a pure X translation.
        let g = LaserCrossRig::ideal(300.0, 10.0).geometry().unwrap();
        let reference = screen_crosses(&g, &Isometry3::identity()).unwrap();
        let current = screen_crosses(
            &g,
            &pose_from_xyz_abc(Vector3::new(10.0, 0.0, 0.0), Vector3::zeros()),
        )
        .unwrap();
        let k_shift = current[0].center_mm[0] - reference[0].center_mm[0];
        assert!(k_shift.abs() < 1e-12);
        let d = first_order_deviation([300.0; 3], &reference, &current);
        assert!((d.translation_mm().x - 10.0).abs() < 1e-12);
    }
}
