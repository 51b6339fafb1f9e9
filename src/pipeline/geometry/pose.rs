//! Rigid poses: `Isometry3<f64>` and their file and angle representations.
//!
//! A pose `a_from_b` maps coordinates in frame b to frame a:
//! p_a = R p_b + t (FORMATS.md, "pose `T_A<-B`").
//!
//! Representations handled here:
//! - the FORMATS.md record `x, y, z` (mm) + unit quaternion `qw, qx, qy, qz`
//!   (Hamilton, w first). A quaternion whose norm is off by more than
//!   [`QUATERNION_NORM_TOLERANCE`] is an error, never silently normalised,
//!   because a wrong norm almost always means a wrong column order upstream;
//! - ZYX Euler angles a, b, c about the fixed X, Y, Z axes,
//!   R = Rz(c) Ry(b) Rx(a) (ISO 9283 and seed 000's R = R(Z,Δγ) R(Y,Δθ) R(X,Δα));
//! - rotation vectors (axis x angle, rad), the Lie algebra so(3).
//!
//! The mean of several rotations is Markley's quaternion average: the
//! eigenvector of M = Σ w_i q_i q_iᵀ with the largest eigenvalue, which is
//! the rotation minimising Σ w_i ‖R − R_i‖²_F (chordal L2 mean) and is
//! insensitive to the ±q sign ambiguity (Markley et al., "Averaging
//! Quaternions", J. Guidance 30(4), 2007).

use nalgebra::{Isometry3, Matrix4, Quaternion, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Largest accepted deviation of a quaternion's norm from 1.
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-6;

/// Errors of pose construction and averaging.
#[derive(Debug, Error, PartialEq)]
pub enum PoseError {
    /// A component is NaN or infinite.
    #[error("pose component {name} is not a finite number")]
    NotFinite {
        /// The component's name (x, y, z, qw, qx, qy, qz).
        name: &'static str,
    },
    /// The quaternion is not of unit norm.
    #[error("quaternion norm is {norm:.9}, not 1 (tolerance {QUATERNION_NORM_TOLERANCE})")]
    NotUnit {
        /// The norm found.
        norm: f64,
    },
    /// An average over nothing.
    #[error("cannot average an empty set of poses")]
    Empty,
    /// Weights that are negative, not finite or sum to zero.
    #[error("pose weights must be finite, non-negative and not all zero")]
    BadWeights,
    /// The rotations are spread so evenly that no mean exists.
    #[error("the rotation mean is not unique (rotations spread too evenly)")]
    AmbiguousMean,
}

/// A pose as stored in CSV/JSON: translation in mm, Hamilton quaternion w first.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseRecord {
    /// Translation x (mm).
    pub x: f64,
    /// Translation y (mm).
    pub y: f64,
    /// Translation z (mm).
    pub z: f64,
    /// Quaternion scalar part.
    pub qw: f64,
    /// Quaternion i part.
    pub qx: f64,
    /// Quaternion j part.
    pub qy: f64,
    /// Quaternion k part.
    pub qz: f64,
}

impl PoseRecord {
    /// The record of an isometry. The quaternion is given with qw ≥ 0 so that
    /// equal poses print equally.
    pub fn from_isometry(pose: &Isometry3<f64>) -> Self {
        let mut q = *pose.rotation.quaternion();
        if q.w < 0.0 {
            q = -q;
        }
        let t = pose.translation.vector;
        Self {
            x: t.x,
            y: t.y,
            z: t.z,
            qw: q.w,
            qx: q.i,
            qy: q.j,
            qz: q.k,
        }
    }

    /// The isometry of a record; refuses non-finite numbers and non-unit
    /// quaternions.
    pub fn to_isometry(&self) -> Result<Isometry3<f64>, PoseError> {
        let fields = [
            ("x", self.x),
            ("y", self.y),
            ("z", self.z),
            ("qw", self.qw),
            ("qx", self.qx),
            ("qy", self.qy),
            ("qz", self.qz),
        ];
        if let Some((name, _)) = fields.iter().find(|(_, v)| !v.is_finite()) {
            return Err(PoseError::NotFinite { name });
        }
        let q = Quaternion::new(self.qw, self.qx, self.qy, self.qz);
        let norm = q.norm();
        if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
            return Err(PoseError::NotUnit { norm });
        }
        // Renormalising a quaternion already within 1e-6 of unit norm only
        // removes rounding, it cannot hide a column mix-up.
        Ok(Isometry3::from_parts(
            Translation3::new(self.x, self.y, self.z),
            UnitQuaternion::from_quaternion(q),
        ))
    }
}

/// R = Rz(c) Ry(b) Rx(a) from ZYX Euler angles in degrees (FORMATS.md).
pub fn rotation_from_euler_deg(a_deg: f64, b_deg: f64, c_deg: f64) -> UnitQuaternion<f64> {
    // nalgebra's roll-pitch-yaw is exactly Rz(yaw) Ry(pitch) Rx(roll).
    UnitQuaternion::from_euler_angles(a_deg.to_radians(), b_deg.to_radians(), c_deg.to_radians())
}

/// The ZYX Euler angles (a, b, c) in degrees of a rotation, with b in
/// [-90, 90] and a, c in (-180, 180]. At b = ±90° (gimbal lock) a and c are
/// not separately defined; nalgebra puts the whole rotation into c.
pub fn euler_deg_from_rotation(rotation: &UnitQuaternion<f64>) -> (f64, f64, f64) {
    let (a, b, c) = rotation.euler_angles();
    (a.to_degrees(), b.to_degrees(), c.to_degrees())
}

/// A pose from translation (mm) and ZYX Euler angles (deg).
pub fn pose_from_xyz_abc(xyz_mm: Vector3<f64>, abc_deg: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(xyz_mm),
        rotation_from_euler_deg(abc_deg.x, abc_deg.y, abc_deg.z),
    )
}

/// The rotation vector (axis · angle, rad, angle in [0, π]) of a rotation.
pub fn rotation_vector(rotation: &UnitQuaternion<f64>) -> Vector3<f64> {
    rotation.scaled_axis()
}

/// The rotation of a rotation vector (axis · angle, rad).
pub fn rotation_from_vector(vector: Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(vector)
}

/// The geodesic distance between two rotations: the angle (rad, in [0, π])
/// of R_aᵀ R_b.
pub fn rotation_distance(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    a.angle_to(b)
}

/// The rotation matrix of a unit quaternion (convenience for callers that
/// need the direction cosines r_ij of seed 000).
pub fn rotation_matrix(rotation: &UnitQuaternion<f64>) -> Rotation3<f64> {
    rotation.to_rotation_matrix()
}

/// The weighted chordal mean of rotations (Markley's eigenvector method).
pub fn mean_rotation(
    rotations: &[UnitQuaternion<f64>],
    weights: Option<&[f64]>,
) -> Result<UnitQuaternion<f64>, PoseError> {
    if rotations.is_empty() {
        return Err(PoseError::Empty);
    }
    let weight = |i: usize| weights.map_or(1.0, |w| w[i]);
    if let Some(w) = weights {
        let ok = w.len() == rotations.len()
            && w.iter().all(|v| v.is_finite() && *v >= 0.0)
            && w.iter().sum::<f64>() > 0.0;
        if !ok {
            return Err(PoseError::BadWeights);
        }
    }
    let mut m = Matrix4::<f64>::zeros();
    for (i, q) in rotations.iter().enumerate() {
        let v = q.quaternion().coords;
        m += weight(i) * v * v.transpose();
    }
    let eig = m.symmetric_eigen();
    let mut order: Vec<usize> = (0..4).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let (top, second) = (eig.eigenvalues[order[0]], eig.eigenvalues[order[1]]);
    // Equal top eigenvalues: a whole circle of rotations is equally "mean".
    if top - second <= 1e-12 * top.abs().max(1e-300) {
        return Err(PoseError::AmbiguousMean);
    }
    let v = eig.eigenvectors.column(order[0]);
    // Coordinates are stored (i, j, k, w).
    Ok(UnitQuaternion::from_quaternion(Quaternion::new(
        v[3], v[0], v[1], v[2],
    )))
}

/// The mean of several poses: arithmetic mean of the translations and the
/// chordal mean of the rotations. For the small spreads of metrology data
/// (a repeatability scatter, a calibration's station set) this equals the
/// Karcher mean on SE(3) to far below measurement noise.
pub fn mean_pose(
    poses: &[Isometry3<f64>],
    weights: Option<&[f64]>,
) -> Result<Isometry3<f64>, PoseError> {
    let rotations: Vec<_> = poses.iter().map(|p| p.rotation).collect();
    let rotation = mean_rotation(&rotations, weights)?;
    let total: f64 = weights.map_or(poses.len() as f64, |w| w.iter().sum());
    let t = poses
        .iter()
        .enumerate()
        .fold(Vector3::zeros(), |acc, (i, p)| {
            acc + weights.map_or(1.0, |w| w[i]) * p.translation.vector
        })
        / total;
    Ok(Isometry3::from_parts(Translation3::from(t), rotation))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_pose(rng: &mut ChaCha8Rng) -> Isometry3<f64> {
        let axis = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let angle = rng.random_range(0.0..std::f64::consts::PI);
        Isometry3::from_parts(
            Translation3::new(
                rng.random_range(-2000.0..2000.0),
                rng.random_range(-2000.0..2000.0),
                rng.random_range(-2000.0..2000.0),
            ),
            UnitQuaternion::from_scaled_axis(axis.normalize() * angle),
        )
    }

    #[test]
    fn record_round_trip_of_1000_random_poses() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..1000 {
            let p = random_pose(&mut rng);
            let back = PoseRecord::from_isometry(&p).to_isometry().unwrap();
            assert_relative_eq!(
                back.translation.vector,
                p.translation.vector,
                epsilon = 1e-9
            );
            assert!(rotation_distance(&back.rotation, &p.rotation) < 1e-12);
        }
    }

    #[test]
    fn euler_is_rz_ry_rx_about_fixed_axes() {
        let (a, b, c) = (10.0f64, -20.0f64, 30.0f64);
        let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), a.to_radians());
        let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), b.to_radians());
        let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), c.to_radians());
        let expected = rz * ry * rx;
        let got = rotation_from_euler_deg(a, b, c).to_rotation_matrix();
        assert_relative_eq!(got.matrix(), expected.matrix(), epsilon = 1e-15);
        let (a2, b2, c2) = euler_deg_from_rotation(&rotation_from_euler_deg(a, b, c));
        assert_relative_eq!(a2, a, epsilon = 1e-12);
        assert_relative_eq!(b2, b, epsilon = 1e-12);
        assert_relative_eq!(c2, c, epsilon = 1e-12);
    }

    #[test]
    fn rotation_vector_round_trip() {
        let v = Vector3::new(0.3, -1.1, 0.4);
        assert_relative_eq!(
            rotation_vector(&rotation_from_vector(v)),
            v,
            epsilon = 1e-14
        );
        let a = rotation_from_vector(Vector3::new(0.0, 0.0, 0.25));
        let b = rotation_from_vector(Vector3::new(0.0, 0.0, -0.5));
        assert_relative_eq!(rotation_distance(&a, &b), 0.75, epsilon = 1e-14);
    }

    #[test]
    fn bad_records_are_refused_with_the_reason() {
        let good = PoseRecord {
            x: 1.0,
            y: 2.0,
            z: 3.0,
            qw: 1.0,
            qx: 0.0,
            qy: 0.0,
            qz: 0.0,
        };
        assert!(good.to_isometry().is_ok());
        let unnormalised = PoseRecord { qw: 0.9, ..good };
        assert!(matches!(
            unnormalised.to_isometry(),
            Err(PoseError::NotUnit { .. })
        ));
        let nan = PoseRecord {
            qy: f64::NAN,
            ..good
        };
        assert_eq!(nan.to_isometry(), Err(PoseError::NotFinite { name: "qy" }));
        let inf = PoseRecord {
            z: f64::INFINITY,
            ..good
        };
        assert_eq!(inf.to_isometry(), Err(PoseError::NotFinite { name: "z" }));
    }

    #[test]
    fn mean_of_scatter_recovers_centre_and_ignores_quaternion_sign() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let centre = random_pose(&mut rng);
        let mut poses = Vec::new();
        for i in 0..500 {
            let d = Isometry3::from_parts(
                Translation3::new(
                    rng.random_range(-0.05..0.05),
                    rng.random_range(-0.05..0.05),
                    rng.random_range(-0.05..0.05),
                ),
                UnitQuaternion::from_scaled_axis(Vector3::new(
                    rng.random_range(-1e-3..1e-3),
                    rng.random_range(-1e-3..1e-3),
                    rng.random_range(-1e-3..1e-3),
                )),
            );
            let mut p = centre * d;
            if i % 2 == 0 {
                // The same rotation with the opposite quaternion sign.
                p.rotation = UnitQuaternion::new_unchecked(-p.rotation.into_inner());
            }
            poses.push(p);
        }
        let mean = mean_pose(&poses, None).unwrap();
        // Uniform ±0.05 mm: sigma 0.029 mm, standard error over 500 about
        // 1.3e-3 mm per axis; ±1 mrad: standard error 2.6e-5 rad.
        assert!((mean.translation.vector - centre.translation.vector).norm() < 8e-3);
        assert!(rotation_distance(&mean.rotation, &centre.rotation) < 1.5e-4);
    }

    #[test]
    fn mean_bad_input() {
        assert_eq!(mean_pose(&[], None), Err(PoseError::Empty));
        let p = [Isometry3::identity(), Isometry3::identity()];
        assert_eq!(mean_pose(&p, Some(&[1.0])), Err(PoseError::BadWeights));
        assert_eq!(mean_pose(&p, Some(&[0.0, 0.0])), Err(PoseError::BadWeights));
        assert_eq!(
            mean_pose(&p, Some(&[1.0, f64::NAN])),
            Err(PoseError::BadWeights)
        );
        // Identity and a half turn about z, equally weighted: any rotation
        // about z by ±90° is as "mean" as the other.
        let half = [
            UnitQuaternion::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI),
        ];
        assert_eq!(mean_rotation(&half, None), Err(PoseError::AmbiguousMean));
    }
}
